//! The linear contact law (PFC's linear model, the seed's): F_n = k_n δ n and ΔF_s = −k_s ΔU_s.
//!
//! Stiffness comes from the materials by PFC's *deformability* method: each body is a column of
//! cross-section A = π r̄², r̄ = min(r₁, r₂), and length equal to its radius, of Young's modulus E,
//! the two in series: k_n = A / (r₁/E₁ + r₂/E₂). Two equal grains give k_n = π r E / 2. A wall is a
//! column of the grain's radius of the wall's material. The shear stiffness is k_s = k_n/κ with the
//! materials' mean ratio κ. The law's E is a contact modulus: the pack's bulk stiffness follows
//! from it, and users calibrate it against a measured stress–strain curve where they have one.

use crate::contact::{Normal, PairProps};
use crate::material::Material;

/// (k_n, k_s) of two grains.
pub fn stiffness(r1: f64, a: &Material, r2: f64, b: &Material) -> (f64, f64) {
    stiffness_of(r1, a.youngs_modulus, r2, b.youngs_modulus, 0.5 * (a.stiffness_ratio + b.stiffness_ratio))
}

/// (k_n, k_s) from the two bodies' radii and Young's moduli and the mean stiffness ratio κ.
#[inline]
pub fn stiffness_of(r1: f64, e1: f64, r2: f64, e2: f64, kappa: f64) -> (f64, f64) {
    let rbar = r1.min(r2);
    let kn = std::f64::consts::PI * rbar * rbar / (r1 / e1 + r2 / e2);
    (kn, kn / kappa)
}

/// (k_n, k_s) of a grain against a wall.
pub fn wall_stiffness(r: f64, grain: &Material, wall: &Material) -> (f64, f64) {
    stiffness(r, grain, r, wall)
}

pub fn normal(p: &PairProps, overlap: f64) -> Normal {
    Normal { force: p.kn * overlap, stiffness: p.kn, shear_stiffness: p.ks, energy: 0.5 * p.kn * overlap * overlap }
}

/// Duration of an undamped head-on collision: half a period of the spring, π √(m*/k_n).
pub fn collision_time(p: &PairProps) -> f64 {
    std::f64::consts::PI * (p.mass / p.kn).sqrt()
}
