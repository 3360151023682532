//! What two touching bodies exert on each other: the normal law (linear or Hertz–Mindlin), the
//! shear spring with its Coulomb cap, and the optional viscous dashpot. The laws are pure functions
//! of the overlap and the pair's effective properties; the engine owns the geometry and the state.

use crate::hertz_mindlin;
use crate::linear;
use crate::material::Material;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub type V3 = Vector3<f64>;

/// The normal law of every contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// PFC's linear spring F_n = k_n δ, shear ΔF_s = −k_s ΔU_s, stiffness by the deformability
    /// method ([`linear`]).
    Linear,
    /// Hertz normal force with Mindlin's no-slip shear stiffness ([`hertz_mindlin`]).
    HertzMindlin,
}

/// The effective properties of one contact, from its two bodies. A wall is a body of infinite mass
/// and radius.
#[derive(Clone, Copy, Debug)]
pub struct PairProps {
    /// Effective radius R* = r₁r₂/(r₁ + r₂) (r₁ for a wall).
    pub radius: f64,
    /// Effective mass m* = m₁m₂/(m₁ + m₂) (m₁ for a wall).
    pub mass: f64,
    /// Linear law: normal and shear stiffness, N/m.
    pub kn: f64,
    pub ks: f64,
    /// Hertz–Mindlin: E* and G* (Pa).
    pub e_star: f64,
    pub g_star: f64,
    pub friction: f64,
}

impl PairProps {
    /// Two grains of radii `r1`, `r2`, masses `m1`, `m2`.
    pub fn grains(r1: f64, m1: f64, a: &Material, r2: f64, m2: f64, b: &Material) -> PairProps {
        let (kn, ks) = linear::stiffness(r1, a, r2, b);
        PairProps {
            radius: r1 * r2 / (r1 + r2),
            mass: m1 * m2 / (m1 + m2),
            kn,
            ks,
            e_star: hertz_mindlin::e_star(a, b),
            g_star: hertz_mindlin::g_star(a, b),
            friction: a.friction.min(b.friction),
        }
    }
    /// A grain against a flat wall.
    pub fn wall(r: f64, m: f64, grain: &Material, wall: &Material) -> PairProps {
        let (kn, ks) = linear::wall_stiffness(r, grain, wall);
        PairProps {
            radius: r,
            mass: m,
            kn,
            ks,
            e_star: hertz_mindlin::e_star(grain, wall),
            g_star: hertz_mindlin::g_star(grain, wall),
            friction: grain.friction.min(wall.friction),
        }
    }
}

/// What a pair of materials gives every contact between them, whatever the radii: computed for
/// each pair of materials once per force pass instead of once per contact (the divisions of E*
/// and G* were a fifth of a contact's cost). The values are bit for bit those of [`PairProps::grains`].
#[derive(Clone, Copy, Debug)]
pub struct MaterialPair {
    e_star: f64,
    g_star: f64,
    friction: f64,
    youngs: [f64; 2],
    mean_stiffness_ratio: f64,
}

impl MaterialPair {
    pub fn new(a: &Material, b: &Material) -> MaterialPair {
        MaterialPair {
            e_star: hertz_mindlin::e_star(a, b),
            g_star: hertz_mindlin::g_star(a, b),
            friction: a.friction.min(b.friction),
            youngs: [a.youngs_modulus, b.youngs_modulus],
            mean_stiffness_ratio: 0.5 * (a.stiffness_ratio + b.stiffness_ratio),
        }
    }
    /// The table of every ordered pair of `materials`, `[a·n + b]`.
    pub fn table(materials: &[Material]) -> Vec<MaterialPair> {
        materials.iter().flat_map(|a| materials.iter().map(move |b| MaterialPair::new(a, b))).collect()
    }
    /// [`PairProps::grains`] for bodies of these materials; the linear stiffness only where the
    /// law uses it.
    #[inline]
    pub fn grains(&self, law: Law, r1: f64, m1: f64, r2: f64, m2: f64) -> PairProps {
        let (kn, ks) = match law {
            Law::Linear => linear::stiffness_of(r1, self.youngs[0], r2, self.youngs[1], self.mean_stiffness_ratio),
            Law::HertzMindlin => (0.0, 0.0),
        };
        PairProps { radius: r1 * r2 / (r1 + r2), mass: m1 * m2 / (m1 + m2), kn, ks, e_star: self.e_star, g_star: self.g_star, friction: self.friction }
    }
    /// [`PairProps::wall`] for a grain of the first material against a wall of the second.
    #[inline]
    pub fn wall(&self, law: Law, r: f64, m: f64) -> PairProps {
        let (kn, ks) = match law {
            Law::Linear => linear::stiffness_of(r, self.youngs[0], r, self.youngs[1], self.mean_stiffness_ratio),
            Law::HertzMindlin => (0.0, 0.0),
        };
        PairProps { radius: r, mass: m, kn, ks, e_star: self.e_star, g_star: self.g_star, friction: self.friction }
    }
}

/// The elastic normal response at overlap δ > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normal {
    /// Force magnitude, N (repulsive).
    pub force: f64,
    /// Tangent normal stiffness dF/dδ, N/m (for dashpots, servos and time steps).
    pub stiffness: f64,
    /// Shear stiffness at this overlap, N/m.
    pub shear_stiffness: f64,
    /// Stored elastic energy of the normal spring, J.
    pub energy: f64,
}

impl Law {
    pub fn normal(self, p: &PairProps, overlap: f64) -> Normal {
        match self {
            Law::Linear => linear::normal(p, overlap),
            Law::HertzMindlin => hertz_mindlin::normal(p, overlap),
        }
    }
}

/// Critical damping ratio β of a linear dashpot that gives restitution coefficient `e` ∈ (0, 1]:
/// β = −ln e / √(π² + ln² e). The dashpot force is −2β√(m* k_n) v_n, with k_n the tangent
/// stiffness (exact for the linear law; for Hertz the restitution then depends weakly on speed).
pub fn damping_ratio(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let l = restitution.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// The result of one contact for one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForce {
    /// Total force on the first body (the second gets its negative), N.
    pub force: V3,
    /// Normal force magnitude (elastic plus dashpot), N.
    pub normal_force: f64,
    pub stiffness: f64,
    /// Elastic energy stored (normal + shear spring), J.
    pub energy: f64,
    /// Work dissipated this step by Coulomb slip and by the dashpot, J.
    pub slip_work: f64,
    pub damping_work: f64,
}

/// Update one contact: `n` is the unit normal from body 1 to body 2, `overlap` > 0, `v_rel` the
/// velocity of body 2's surface relative to body 1's at the contact point, `shear` the stored shear
/// force on body 1 (updated in place). `beta` is the dashpot's damping ratio.
#[allow(clippy::too_many_arguments)]
pub fn resolve(law: Law, p: &PairProps, n: &V3, overlap: f64, v_rel: &V3, shear: &mut V3, beta: f64, dt: f64) -> ContactForce {
    let el = law.normal(p, overlap);
    let vn = v_rel.dot(n);
    // The dashpot: body 1 feels +c v_n n (approach is v_n < 0, pushing body 1 back along −n).
    // No dashpot (the default): skip the square root; 0 either way.
    let c = if beta == 0.0 { 0.0 } else { 2.0 * beta * (p.mass * el.stiffness).sqrt() };
    let dash = c * vn;
    let fn_mag = el.force - dash;
    // The stored shear force lies in the tangent plane of the previous step: bring it into this
    // one, keeping its magnitude (a rotation, to first order), then add the increment.
    let along = shear.dot(n);
    if along != 0.0 {
        let mag = shear.norm();
        *shear -= n * along;
        let m2 = shear.norm();
        if m2 > 0.0 {
            *shear *= mag / m2;
        }
    }
    let vt = v_rel - n * vn;
    // Body 2's surface moving by Δu = vt·Δt relative to body 1 drags body 1's shear spring along +Δu.
    let ks = el.shear_stiffness;
    let du = vt * dt;
    let before = *shear;
    let mut trial = before + du * ks;
    let cap = p.friction * el.force.max(0.0);
    let t = trial.norm();
    if t > cap {
        trial = if t > 0.0 { trial * (cap / t) } else { trial };
    }
    // Slip work: what the bodies put into the spring over the step (the trapezoid of the old and
    // new force over Δu) less what the spring kept. Zero while it sticks.
    let slip_work = if ks > 0.0 {
        let put_in = 0.5 * (before + trial).dot(&du);
        let kept = (trial.norm_squared() - before.norm_squared()) / (2.0 * ks);
        (put_in - kept).max(0.0)
    } else {
        0.0
    };
    *shear = trial;
    let shear_energy = if ks > 0.0 { shear.norm_squared() / (2.0 * ks) } else { 0.0 };
    ContactForce {
        force: -n * fn_mag + *shear,
        normal_force: fn_mag,
        stiffness: el.stiffness,
        energy: el.energy + shear_energy,
        slip_work,
        damping_work: c * vn * vn * dt,
    }
}
