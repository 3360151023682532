//! Dense random packs by radius expansion: grains placed loose (RSA) grow in place, pushing each
//! other apart under local damping, until the pack carries a target mean stress. Frictionless
//! equal spheres jam at random close packing (solid fraction ≈ 0.64); friction jams them looser.
//! Also the solid volume of a pack with its small contact overlaps taken out, for porosities.

use crate::error::{fail, Error, Result};
use crate::love_weber;
use crate::system::System;

/// Rules of a radius expansion.
#[derive(Clone, Debug, PartialEq)]
pub struct Growth {
    /// Mean stress p = tr σ / 3 to reach, Pa.
    pub pressure: f64,
    /// The pack is accepted with p within this relative tolerance of the target.
    pub tolerance: f64,
    /// Relative radius growth per step while the pack carries less than a tenth of the target.
    pub rate: f64,
    /// Fraction of every grain's velocity removed per step while growing (a quench that keeps
    /// the growing pack from turning into a granular gas; it exerts no force at rest).
    pub drag: f64,
    /// Unbalanced-force ratio below which the pack counts as at rest (10⁻³: at 10⁻² a frictionless
    /// pack stopped while it still crept, 0.01 below random close packing).
    pub balance: f64,
    pub max_steps: u64,
    /// Friction coefficient every material takes while the pack grows (`None`: their own; a
    /// material whose own is lower keeps its own). Grains that slide easily while they grow
    /// settle denser (Silbert 2010: φ_J ≈ 0.64 frictionless, ≈ 0.55–0.56 at μ 0.5); once the pack
    /// is at rest at the target, the materials' own friction is restored and the pack comes to
    /// rest again. The preparation friction of PFC and Yade users, who tune a specimen's density
    /// this way.
    pub friction: Option<f64>,
}

impl Default for Growth {
    fn default() -> Self {
        Growth { pressure: 0.0, tolerance: 0.1, rate: 2e-5, drag: 0.002, balance: 1e-3, max_steps: 4_000_000, friction: None }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct GrowthReport {
    pub steps: u64,
    /// Total radius factor applied.
    pub factor: f64,
    pub pressure: f64,
    pub solid_fraction: f64,
}

/// Mean stress tr σ / 3 over `volume` (m³), compression positive, Pa.
pub fn mean_stress(sys: &System, volume: f64) -> f64 {
    let m = love_weber::grain_moments(sys);
    let t: f64 = m.iter().map(|x| x.trace()).sum();
    t / (3.0 * volume)
}

/// Mean overlap over mean radius of the touching grain pairs (0 with none).
fn mean_overlap_ratio(sys: &System) -> f64 {
    let g = &sys.grains;
    let (mut s, mut n) = (0.0, 0usize);
    for (i, j, _) in sys.contacts() {
        let d = sys.domain.delta(&g.pos[i], &g.pos[j]).norm();
        s += (g.radius[i] + g.radius[j] - d) / (0.5 * (g.radius[i] + g.radius[j]));
        n += 1;
    }
    if n == 0 { 0.0 } else { s / n as f64 }
}

/// Grow every grain by one common factor until the pack, at rest, carries the mean stress
/// `g.pressure` over `volume` (a periodic box's volume), with the materials' own friction (after a
/// preparation at `g.friction` where that is set).
///
/// Far from the target the grains grow at `rate` per step. Once they carry a tenth of it, growth
/// follows the overlap instead: near jamming the stress is set by the mean overlap δ̄ (p ∝ δ̄ for
/// linear contacts, δ̄^{3/2} for Hertz), so the overlap that carries the target is known from the
/// current state, and each block of 10 steps closes a fifth of the gap, slow enough for the stress
/// to cross the pack between corrections. The drag quenches the motion growth causes.
pub fn grow_to_pressure(sys: &mut System, volume: f64, g: &Growth, on_block: impl FnMut(f64, f64, f64)) -> Result<GrowthReport> {
    if !(g.pressure > 0.0) {
        fail!(Parameter, "target pressure {} Pa must be positive", g.pressure);
    }
    let own = cap_friction(sys, g.friction)?;
    let out = grow(sys, volume, g, on_block, &own);
    // The materials' own friction comes back whatever happened (a failed step included).
    restore_friction(sys, &own);
    out
}

/// Cap every material's friction coefficient at a preparation friction `mu` (checked; `None`
/// changes nothing), returning the materials' own for [`restore_friction`].
pub(crate) fn cap_friction(sys: &mut System, mu: Option<f64>) -> Result<Vec<f64>> {
    let own = sys.materials.iter().map(|m| m.friction).collect();
    if let Some(mu) = mu {
        if !(mu >= 0.0 && mu.is_finite()) {
            fail!(Parameter, "preparation friction {mu} must be a finite coefficient ≥ 0");
        }
        for m in sys.materials.iter_mut() {
            m.friction = m.friction.min(mu);
        }
    }
    Ok(own)
}

/// Give the materials back the friction coefficients [`cap_friction`] returned.
pub(crate) fn restore_friction(sys: &mut System, own: &[f64]) {
    for (m, mu) in sys.materials.iter_mut().zip(own) {
        m.friction = *mu;
    }
}

/// [`grow_to_pressure`]'s loop: `own` holds the materials' own friction, restored (then the
/// pack brought to rest again) once a preparation at `g.friction` is at rest.
fn grow(sys: &mut System, volume: f64, g: &Growth, mut on_block: impl FnMut(f64, f64, f64), own: &[f64]) -> Result<GrowthReport> {
    sys.refresh()?;
    let exponent = match sys.settings.law {
        crate::contact::Law::Linear => 1.0,
        crate::contact::Law::HertzMindlin => 2.0 / 3.0,
    };
    let start = sys.steps;
    let mut factor = 1.0;
    let keep = 1.0 - g.drag;
    let mut preparing = g.friction.is_some();
    let mut p = mean_stress(sys, volume);
    while sys.steps - start < g.max_steps {
        let per_step = if p < 0.1 * g.pressure {
            g.rate
        } else {
            let ov = mean_overlap_ratio(sys);
            let want = ov * (g.pressure / p).powf(exponent);
            (0.5 * (want - ov) * 0.2 / 10.0).clamp(-g.rate, g.rate)
        };
        for _ in 0..10 {
            sys.scale_radii(1.0 + per_step);
            factor *= 1.0 + per_step;
            sys.step()?;
            if keep < 1.0 {
                for v in sys.grains.vel.iter_mut().chain(sys.grains.omega.iter_mut()) {
                    *v *= keep;
                }
            }
        }
        p = mean_stress(sys, volume);
        let ufr = sys.unbalanced_force_ratio();
        on_block(factor, p, ufr);
        if (p / g.pressure - 1.0).abs() <= g.tolerance && ufr < g.balance {
            if preparing {
                restore_friction(sys, own);
                preparing = false;
                continue;
            }
            return Ok(GrowthReport { steps: sys.steps - start, factor, pressure: p, solid_fraction: solid_volume(sys) / volume });
        }
    }
    Err(Error::NotReached(format!(
        "radius expansion did not reach {:.4e} Pa at rest in {} steps (p = {p:.4e} Pa, unbalanced force ratio {:.2e})",
        g.pressure,
        g.max_steps,
        sys.unbalanced_force_ratio()
    )))
}

/// Volume of solid, m³: the spheres, less the lenses where two overlap and the caps a wall cuts
/// off. (Overlaps are 10⁻³ of a radius or less in a quasi-static pack; this keeps porosity exact
/// to the next order.)
pub fn solid_volume(sys: &System) -> f64 {
    use std::f64::consts::PI;
    let g = &sys.grains;
    let mut v: f64 = g.radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    for (i, j, _) in sys.contacts() {
        let d = sys.domain.delta(&g.pos[i], &g.pos[j]).norm();
        let (a, b) = (g.radius[i], g.radius[j]);
        let h = a + b - d;
        if h > 0.0 && d > 0.0 {
            v -= PI * h * h * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b).powi(2)) / (12.0 * d);
        }
    }
    for (i, w, _) in sys.wall_contacts() {
        let r = g.radius[i];
        let h = sys.walls[w].gap(&g.pos[i]).max(-r);
        if h < r {
            v -= PI * (r - h).powi(2) * (2.0 * r + h) / 3.0;
        }
    }
    v
}
