//! Hertz–Mindlin contact: normal force F_n = (4/3) E* √R* δ^{3/2}, tangent normal stiffness
//! k_n = 2 E* √(R* δ), Mindlin's no-slip shear stiffness k_s = 8 G* √(R* δ) applied incrementally
//! (ΔF_s = −k_s ΔU_s, as in PFC's Hertz model and LAMMPS's hertz/history), capped by Coulomb.
//!
//! 1/E* = (1 − ν₁²)/E₁ + (1 − ν₂²)/E₂ and 1/G* = 2(2 − ν₁)(1 + ν₁)/E₁ + 2(2 − ν₂)(1 + ν₂)/E₂.

use crate::contact::{Normal, PairProps};
use crate::material::Material;

pub fn e_star(a: &Material, b: &Material) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus)
}

pub fn g_star(a: &Material, b: &Material) -> f64 {
    let f = |m: &Material| 2.0 * (2.0 - m.poisson_ratio) * (1.0 + m.poisson_ratio) / m.youngs_modulus;
    1.0 / (f(a) + f(b))
}

pub fn normal(p: &PairProps, overlap: f64) -> Normal {
    let a = (p.radius * overlap).sqrt();
    Normal {
        force: 4.0 / 3.0 * p.e_star * a * overlap,
        stiffness: 2.0 * p.e_star * a,
        shear_stiffness: 8.0 * p.g_star * a,
        energy: 8.0 / 15.0 * p.e_star * a * overlap * overlap,
    }
}

/// Duration of an undamped head-on Hertz collision at approach speed `v`: the maximum overlap is
/// δ_m = (5 m* v² / (4 k))^{2/5} with k = (4/3) E* √R*, and the contact lasts
/// (δ_m / v) · 2∫₀¹ dx / √(1 − x^{5/2}) = 2.9433 δ_m / v.
pub fn collision_time(p: &PairProps, v: f64) -> f64 {
    let k = 4.0 / 3.0 * p.e_star * p.radius.sqrt();
    let dm = (5.0 * p.mass * v * v / (4.0 * k)).powf(0.4);
    2.943_275_18 * dm / v
}

/// Rayleigh-wave time step of a grain: π r √(ρ/G) / (0.1631 ν + 0.8766). Hertz stiffness grows with
/// overlap, so the step is bounded by the surface wave, not by a spring constant.
pub fn rayleigh_time(radius: f64, m: &Material) -> f64 {
    std::f64::consts::PI * radius * (m.density / m.shear_modulus()).sqrt() / (0.1631 * m.poisson_ratio + 0.8766)
}
