//! Steady-state relative permeability from two-phase runs (the first slice of the protocol).
//!
//! Each point starts from a fluid state (an invasion-sequence state at a target S_w, or given
//! labels), drives both fluids with the same body force F along one axis, fully periodic, and
//! runs the colour-gradient model until its steady test holds or the step cap. Then
//! k_ri = μ_i q_i / (k F) with q_i phase i's superficial velocity along the axis. The reference
//! k is the same model with one fluid (S_w = 1) on the same voxels at the same force, so
//! k_ri = q_w / q₁ and k_rn = M q_n / q₁ with q₁ that run's flux and M = μ_n/μ_w: the operator,
//! the walls and the resolution error of k cancel in the ratio.
//!
//! With capillary-number control (`TwoPhaseConfig::ca_control`) each point ends at its own
//! force F_i, and the reference flux is scaled to it (q₁ ∝ F for one fluid in creeping flow).
//!
//! Not yet: extrapolation of the steady state, continuation from the
//! previous point, per-point checkpoints, directions and sub-volumes (see docs/relperm.md).

use anyhow::{anyhow, Result};
use ndarray::Array3;
use rockvox_lbm::two_phase::{simulate, Check, TwoPhaseConfig};
use serde::Serialize;

/// One point of a curve.
#[derive(Clone, Debug, Serialize)]
pub struct PointResult {
    /// The target S_w of the initial state (none: given labels).
    pub target_s_w: Option<f64>,
    /// S_w of the initial state and at the last check.
    pub s_w_start: f64,
    pub s_w: f64,
    pub k_rw: f64,
    pub k_rn: f64,
    /// Bulk P_c = p_n − p_w (lattice units).
    pub p_c_lattice: f64,
    /// The model's interfacial tension (lattice units), which scales P_c to physical units:
    /// P_c = (p_c_lattice / σ_lattice) · σ / Δx.
    pub sigma_lattice: f64,
    /// P_c in Pa for the interfacial tension and voxel size given to [`with_physical_pc`].
    pub p_c_pa: Option<f64>,
    /// Capillary number μ_n u_t / σ at the last check.
    pub ca: f64,
    /// The body force at the last check (lattice units, along the axis): the controller's, or
    /// the configured one.
    pub force_lattice: f64,
    /// With capillary-number control: the target, and "reached", "unreachable" (below what the
    /// run resolves: see `rockvox_lbm::ca_control`) or "not reached" (the step cap came first).
    pub ca_target: Option<f64>,
    pub ca_status: Option<String>,
    pub steps: u64,
    pub converged: bool,
    pub seconds: f64,
    /// How the initial state was made.
    pub initial_state: String,
}

/// The single-fluid reference: its flux along the axis and k in lattice units (voxel²).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Reference {
    pub flux: f64,
    /// The force it ran at (along the axis); its flux scales linearly with the force.
    pub force: f64,
    pub k_lattice: f64,
    pub steps: u64,
    pub converged: bool,
}

fn axis_of(cfg: &TwoPhaseConfig) -> Result<usize> {
    let nz: Vec<usize> = (0..3).filter(|&a| cfg.force[a] != 0.0).collect();
    match nz.as_slice() {
        [a] => Ok(*a),
        _ => Err(anyhow!("relative permeability needs a body force along exactly one axis (got {:?})", cfg.force)),
    }
}

/// The one-fluid run at `cfg`'s force (without capillary-number control: one fluid has no
/// capillary number): q₁ and k = ν_w q₁ / F.
pub fn reference(pore: &Array3<bool>, cfg: &TwoPhaseConfig) -> Result<Reference> {
    let a = axis_of(cfg)?;
    let none = Array3::from_elem(pore.dim(), false);
    let cfg = &TwoPhaseConfig { ca_control: None, ..cfg.clone() };
    let r = simulate(pore.view(), none.view(), cfg, |_| {}).map_err(|e| anyhow!("single-fluid reference: {e}"))?;
    let c = r.checks.last().ok_or_else(|| anyhow!("single-fluid reference: no check"))?;
    let nu_w = (cfg.tau_w - 0.5) / 3.0;
    let flux = c.q_w[a] + c.q_n[a];
    Ok(Reference { flux, force: cfg.force[a], k_lattice: nu_w * flux / cfg.force[a], steps: r.steps, converged: r.steady })
}

/// One point from the non-wetting start `nonwetting`, against `reference`.
pub fn point(pore: &Array3<bool>, nonwetting: &Array3<bool>, cfg: &TwoPhaseConfig, reference: &Reference, target_s_w: Option<f64>, initial_state: &str, on_check: impl FnMut(&Check)) -> Result<PointResult> {
    let a = axis_of(cfg)?;
    let n = pore.iter().filter(|&&p| p).count().max(1) as f64;
    let s_w_start = 1.0 - ndarray::Zip::from(pore).and(nonwetting).fold(0usize, |acc, &p, &w| acc + usize::from(p && w)) as f64 / n;
    let r = simulate(pore.view(), nonwetting.view(), cfg, on_check).map_err(|e| anyhow!("S_w {s_w_start:.3}: {e}"))?;
    let c = r.checks.last().ok_or_else(|| anyhow!("no check"))?;
    // The reference's flux at this point's force (Stokes flow is linear in the force).
    let force = if c.force[a] != 0.0 { c.force[a] } else { cfg.force[a] };
    let q1 = reference.flux * force / reference.force;
    let ca_status = r.ca_control.as_ref().map(|ctl| {
        let reached = cfg.ca_control.is_some_and(|cc| (c.ca / cc.target - 1.0).abs() < cc.tolerance);
        if ctl.unreachable { "unreachable" } else if reached { "reached" } else { "not reached" }.to_string()
    });
    Ok(PointResult {
        target_s_w,
        s_w_start,
        s_w: c.s_w,
        k_rw: c.q_w[a] / q1,
        k_rn: cfg.viscosity_ratio * c.q_n[a] / q1,
        p_c_lattice: c.p_c,
        sigma_lattice: r.sigma,
        p_c_pa: None,
        ca: c.ca,
        force_lattice: force,
        ca_target: cfg.ca_control.map(|c| c.target),
        ca_status,
        steps: r.steps,
        converged: r.steady,
        seconds: r.seconds,
        initial_state: initial_state.to_string(),
    })
}

/// Sets `p_c_pa` from the physical interfacial tension `sigma` (N/m) and voxel size `dx` (m):
/// capillary pressure scales as σ/length, so P_c = (p_c_lattice / σ_lattice) · σ / Δx.
pub fn with_physical_pc(p: &mut PointResult, sigma: f64, dx: f64) {
    p.p_c_pa = Some(p.p_c_lattice / p.sigma_lattice * sigma / dx);
}

/// Targets from "A:B:STEP" (inclusive, to within a hundredth of a step) or "A,B,C".
pub fn parse_targets(s: &str) -> Result<Vec<f64>, String> {
    let num = |v: &str| v.trim().parse::<f64>().map_err(|_| format!("'{v}' is not a saturation"));
    let t: Vec<f64> = if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            return Err(format!("'{s}': write FROM:TO:STEP, e.g. 0.2:0.9:0.1, or a list 0.3,0.5,0.7"));
        }
        let (a, b, d) = (num(p[0])?, num(p[1])?, num(p[2])?);
        if !(d > 0.0) || b < a {
            return Err(format!("'{s}': needs FROM ≤ TO and STEP > 0"));
        }
        let n = ((b - a) / d + 0.01).floor() as usize;
        (0..=n).map(|i| ((a + i as f64 * d) * 1e9).round() / 1e9).collect()
    } else {
        s.split(',').map(num).collect::<Result<_, _>>()?
    };
    if let Some(v) = t.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(format!("S_w {v} must lie between 0 and 1"));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    #[test]
    fn targets_parse() {
        assert_eq!(super::parse_targets("0.2:0.9:0.1").unwrap(), vec![0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]);
        assert_eq!(super::parse_targets("0.3,0.6").unwrap(), vec![0.3, 0.6]);
        assert!(super::parse_targets("0.2:1.2:0.5").unwrap_err().contains("1.2"));
        assert!(super::parse_targets("0.9:0.2:0.1").is_err());
    }
}
