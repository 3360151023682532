//! Steady-state relative permeability from two-phase runs (the first slice of the protocol).
//!
//! Each point starts from a fluid state (an invasion-sequence state at a target S_w, or given
//! labels), drives both fluids with the same body force F along one axis, fully periodic, and
//! runs the colour-gradient model until its steady test holds or the step cap. Then
//! k_ri = μ_i q_i / (k F) with q_i phase i's superficial velocity along the axis. The reference
//! k is the same momentum operator with one fluid (S_w = 1) on the same voxels at the same force
//! ([`reference()`]), so k_ri = q_w / q₁ and k_rn = M q_n / q₁ with q₁ that run's flux and
//! M = μ_n/μ_w: the operator, the walls and the resolution error of k cancel in the ratio.
//!
//! With capillary-number control (`TwoPhaseConfig::ca_control`) each point ends at its own
//! force F_i, and the reference flux is scaled to it (q₁ ∝ F for one fluid in creeping flow).
//!
//! With [`Continuation::Previous`] each point after the first starts from the previous point's
//! steady fluid distribution, brought to its target S_w by invasion from its own interfaces
//! ([`crate::analysis::two_phase::continued_state`]) instead of a fresh morphological state:
//! the fluids keep the arrangement the flow gave them. On a sphere pack it saved no steps and
//! moved k_r by 4–21 % (path dependence; docs/relperm.md), so `Fresh` is the default.

use crate::error::{fail, Error, Result, Within};
use rockvox_io::ParseError;
use ndarray::Array3;
use rockvox_lbm::two_phase::{simulate_on, Check, ColorCheckpoint, TwoPhaseConfig};
use serde::Serialize;

/// One point of a curve.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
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
    /// The effective pore diameter 4σ/P_c (voxels; Young–Laplace for a tube at θ = 0), to set
    /// beside the pore-size distribution (seed Fig. 2.12); `None` where P_c ≤ 0.
    pub effective_diameter_voxels: Option<f64>,
    /// The contact angle the run's wall value gives back through the calibration (with mixed
    /// wettability: that of the mean angle), degrees; `None` in progress saved before it was kept.
    #[serde(default)]
    pub calibrated_angle_deg: Option<f64>,
    /// Capillary number μ_n u_t / σ at the last check.
    pub ca: f64,
    /// The body force at the last check (lattice units, along the axis): the controller's, or
    /// the configured one.
    pub force_lattice: f64,
    /// With extrapolated convergence and a valid limit: k_rw and k_rn are the limits', and this
    /// is their gap from the last measured fluxes (relative to the total).
    #[serde(default)]
    pub extrapolation_gap: Option<f64>,
    /// With capillary-number control: the target, and "reached", "unreachable" (below what the
    /// run resolves: see `rockvox_lbm::ca_control`) or "not reached" (the step cap came first).
    pub ca_target: Option<f64>,
    pub ca_status: Option<String>,
    pub steps: u64,
    pub converged: bool,
    pub seconds: f64,
    /// How the initial state was made.
    pub initial_state: String,
    /// Every check: (step, S_w, k_rw, k_rn) from the measured fluxes, to show how the point
    /// converged.
    #[serde(default)]
    pub history: Vec<[f64; 4]>,
}

/// The single-fluid reference: its flux along the axis and k in lattice units (voxel²).
#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize)]
pub struct Reference {
    pub flux: f64,
    /// The force it ran at (along the axis); its flux scales linearly with the force.
    pub force: f64,
    pub k_lattice: f64,
    pub steps: u64,
    pub converged: bool,
    /// The step its checkpoint was resumed at (0: run from rest).
    #[serde(default)]
    pub resumed_from: u64,
}

fn axis_of(cfg: &TwoPhaseConfig) -> Result<usize> {
    let nz: Vec<usize> = (0..3).filter(|&a| cfg.force[a] != 0.0).collect();
    match nz.as_slice() {
        [a] => Ok(*a),
        _ => Err(Error::Invalid(format!("relative permeability needs a body force along exactly one axis (got {:?})", cfg.force))),
    }
}

/// The one-fluid reference at `cfg`'s force: q₁ and k = ν_w q₁ / F, from the single-phase
/// solver with the colour model's momentum operator (D3Q19 MRT at τ_w, halfway walls), which a
/// one-fluid colour run steps exactly as (to 10⁻¹⁰ per step, `lbm/tests/color_validation.rs`),
/// converged by its extrapolated test: faster than a colour run, and free of the wall colour
/// gradient a one-fluid colour run feels at a contact angle other than 0°.
pub fn reference(pore: &Array3<bool>, cfg: &TwoPhaseConfig) -> Result<Reference> {
    reference_on(pore, cfg, &rockvox_lbm::communicator::Solo)
}

/// [`reference()`] with the lattice cut among the ranks of `comm`.
pub fn reference_on(pore: &Array3<bool>, cfg: &TwoPhaseConfig, comm: &dyn rockvox_lbm::communicator::Communicator) -> Result<Reference> {
    reference_with(pore, cfg, comm, None, &|_| {})
}

/// [`reference_on`] with a checkpoint of its run: on a large sample the reference runs as long as
/// a point (tens of minutes to hours on the whole Berea 400³), so a curve killed in it resumes it
/// bit for bit instead of starting it again. The single-phase solver appends the driven axis to
/// the path (`checkpoint-reference-z`). `on_check` sees each of its convergence checks.
pub fn reference_with(
    pore: &Array3<bool>,
    cfg: &TwoPhaseConfig,
    comm: &dyn rockvox_lbm::communicator::Communicator,
    checkpoint: Option<rockvox_lbm::permeability::CheckpointConfig>,
    on_check: &dyn Fn(&rockvox_lbm::permeability::CheckProgress),
) -> Result<Reference> {
    use rockvox_lbm::collision::Operator;
    use rockvox_lbm::permeability::{permeability_tensor_reporting, PermeabilityConfig};
    let a = axis_of(cfg)?;
    if !cfg.periodic[a] {
        return Err(Error::Invalid(format!("relative permeability drives the fluids along {}, which must be periodic", ["x", "y", "z"][a])));
    }
    // A non-periodic lateral face is a halfway wall in the colour model: a solid layer beyond it
    // puts the single-phase wall in the same place.
    let (nz, ny, nx) = pore.dim();
    let pad = [0, 1, 2].map(|b| usize::from(b != a && !cfg.periodic[b]));
    let padded = Array3::from_shape_fn((nz + 2 * pad[2], ny + 2 * pad[1], nx + 2 * pad[0]), |(z, y, x)| {
        let (z, y, x) = (z as isize - pad[2] as isize, y as isize - pad[1] as isize, x as isize - pad[0] as isize);
        (0..nz as isize).contains(&z) && (0..ny as isize).contains(&y) && (0..nx as isize).contains(&x) && pore[[z as usize, y as usize, x as usize]]
    });
    // Stokes flow is odd in the force: the run at |F| gives k for either sign.
    let pc = PermeabilityConfig { operator: Operator::Mrt { tau: cfg.tau_w }, precision: cfg.precision, tol: REFERENCE_TOL, force: Some(cfg.force[a].abs()), checkpoint, ..Default::default() };
    let (r, _) = permeability_tensor_reporting(&padded, None, &[a], None, &pc, false, comm, on_check).within(|| "single-fluid reference".into())?;
    let run = &r.axes[0];
    let nu_w = (cfg.tau_w - 0.5) / 3.0;
    // k per voxel of the given box, not of the padded one.
    let k_lattice = run.k_column[a] * padded.len() as f64 / pore.len() as f64;
    Ok(Reference { flux: k_lattice * cfg.force[a] / nu_w, force: cfg.force[a], k_lattice, steps: run.steps, converged: run.converged, resumed_from: run.resumed_from })
}

/// The one-fluid reference's tolerance on the change of its Darcy velocity per check: a
/// hundredth of a point's default (docs/relperm.md).
pub const REFERENCE_TOL: f64 = 1e-6;

/// One point from the non-wetting start `nonwetting`, against `reference`.
pub fn point(pore: &Array3<bool>, nonwetting: &Array3<bool>, cfg: &TwoPhaseConfig, reference: &Reference, target_s_w: Option<f64>, initial_state: &str, on_check: impl FnMut(&Check)) -> Result<PointResult> {
    point_with(pore, nonwetting, cfg, reference, target_s_w, initial_state, None, on_check)
}

/// [`point`] with a checkpoint of its run (resumed bit for bit, `rockvox_lbm::two_phase`).
#[allow(clippy::too_many_arguments)]
pub fn point_with(
    pore: &Array3<bool>,
    nonwetting: &Array3<bool>,
    cfg: &TwoPhaseConfig,
    reference: &Reference,
    target_s_w: Option<f64>,
    initial_state: &str,
    checkpoint: Option<&ColorCheckpoint>,
    on_check: impl FnMut(&Check),
) -> Result<PointResult> {
    Ok(run_point(pore, nonwetting, cfg, reference, target_s_w, initial_state, checkpoint, &rockvox_lbm::communicator::Solo, on_check)?.0)
}

/// [`point_with`], with the run's result (its final fields).
#[allow(clippy::too_many_arguments)]
fn run_point(
    pore: &Array3<bool>,
    nonwetting: &Array3<bool>,
    cfg: &TwoPhaseConfig,
    reference: &Reference,
    target_s_w: Option<f64>,
    initial_state: &str,
    checkpoint: Option<&ColorCheckpoint>,
    comm: &dyn rockvox_lbm::communicator::Communicator,
    on_check: impl FnMut(&Check),
) -> Result<(PointResult, rockvox_lbm::two_phase::TwoPhaseResult)> {
    let a = axis_of(cfg)?;
    let n = pore.iter().filter(|&&p| p).count().max(1) as f64;
    let s_w_start = 1.0 - ndarray::Zip::from(pore).and(nonwetting).fold(0usize, |acc, &p, &w| acc + usize::from(p && w)) as f64 / n;
    let r = simulate_on(pore.view(), nonwetting.view(), cfg, checkpoint, comm, on_check).within(|| format!("S_w {s_w_start:.3}"))?;
    let c = r.checks.last().ok_or_else(|| Error::Invalid("no check".to_string()))?;
    // The reference's flux at this point's force (Stokes flow is linear in the force).
    let force = if c.force[a] != 0.0 { c.force[a] } else { cfg.force[a] };
    let q1 = reference_flux(c, cfg, reference, a);
    // The extrapolated fluxes are along the force, whose sign the controller keeps.
    let sign = cfg.force[a].signum();
    let ca_status = r.ca_control.as_ref().map(|ctl| {
        let reached = cfg.ca_control.is_some_and(|cc| (c.ca / cc.target - 1.0).abs() < cc.tolerance);
        if ctl.unreachable { "unreachable" } else if reached { "reached" } else { "not reached" }.to_string()
    });
    let history = r.checks.iter().map(|c| {
        let (k_rw, k_rn) = check_kr(c, cfg, reference, a);
        [c.step as f64, c.s_w, k_rw, k_rn]
    }).collect();
    let p = PointResult {
        target_s_w,
        s_w_start,
        s_w: c.s_w,
        k_rw: r.extrapolated.map_or(c.q_w[a], |e| e.q_w * sign) / q1,
        k_rn: cfg.viscosity_ratio * r.extrapolated.map_or(c.q_n[a], |e| e.q_n * sign) / q1,
        extrapolation_gap: r.extrapolated.map(|e| e.gap),
        p_c_lattice: c.p_c,
        sigma_lattice: r.sigma,
        p_c_pa: None,
        effective_diameter_voxels: (c.p_c > 0.0).then(|| 4.0 * r.sigma / c.p_c),
        calibrated_angle_deg: Some(r.calibrated_angle_deg),
        ca: c.ca,
        force_lattice: force,
        ca_target: cfg.ca_control.map(|c| c.target),
        ca_status,
        steps: r.steps,
        converged: r.steady,
        seconds: r.seconds,
        initial_state: initial_state.to_string(),
        history,
    };
    Ok((p, r))
}

/// k_rw and k_rn from one check's measured fluxes along axis `a` (not extrapolated), against
/// the reference's flux at the force of the interval that ended there.
fn check_kr(c: &Check, cfg: &TwoPhaseConfig, reference: &Reference, a: usize) -> (f64, f64) {
    let q1 = reference_flux(c, cfg, reference, a);
    (c.q_w[a] / q1, cfg.viscosity_ratio * c.q_n[a] / q1)
}

/// The one-fluid flux at the force of the interval that ended at check `c` (Stokes flow is
/// linear in the force; a check saved before the force was kept ran at the configured one).
fn reference_flux(c: &Check, cfg: &TwoPhaseConfig, reference: &Reference, a: usize) -> f64 {
    reference.flux * if c.force[a] != 0.0 { c.force[a] } else { cfg.force[a] } / reference.force
}

/// Sets `p_c_pa` from the physical interfacial tension `sigma` (N/m) and voxel size `dx` (m):
/// capillary pressure scales as σ/length, so P_c = (p_c_lattice / σ_lattice) · σ / Δx.
pub fn with_physical_pc(p: &mut PointResult, sigma: f64, dx: f64) {
    p.p_c_pa = Some(p.p_c_lattice / p.sigma_lattice * sigma / dx);
}

/// A curve: the reference, one point per state, and a Corey fit (from 4 points on).
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub reference: Reference,
    /// k of the reference in mD, with a voxel size.
    pub k_md: Option<f64>,
    pub points: Vec<PointResult>,
    pub corey: Option<crate::analysis::fits::RelpermFit>,
    /// The LET fit (ten parameters, fitted from 6 points on; `None` below that or where it
    /// fails to converge).
    #[serde(rename = "let")]
    pub let_fit: Option<crate::analysis::fits::RelpermFit>,
    /// Each point's phases on the middle z slice at its last check (PNG: grey solid, blue
    /// wetting, red non-wetting); `None` for a point taken from a resumed curve's progress.
    #[serde(skip)]
    pub phase_slices: Vec<Option<Vec<u8>>>,
    /// The last point's non-wetting fluid at its last check (φ > 0), to compare with an image;
    /// `None` when that point came from the progress of a resumed fresh curve (only continued
    /// curves keep their fluids on disk).
    #[serde(skip)]
    pub last_nonwetting: Option<Array3<bool>>,
}

/// Where each point after the first starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Continuation {
    /// Each point from its own state, as given.
    #[default]
    Fresh,
    /// From the previous point's last distribution, brought to this point's target S_w by
    /// invasion from its interfaces ([`crate::analysis::two_phase::continued_state`]); a point
    /// without a target starts from its own state. A previous point that was not steady still
    /// hands on the arrangement its flow reached, which a fresh state would have to rebuild.
    Previous,
}

impl std::str::FromStr for Continuation {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "fresh" => Ok(Self::Fresh),
            "previous" => Ok(Self::Previous),
            v => Err(ParseError(format!("'{v}': use fresh or previous"))),
        }
    }
}

/// How close to its target a continued state must come; a point whose previous fluids cannot be
/// grown or shrunk that far starts from its own state.
const CONTINUATION_REACH: f64 = 0.01;

/// What a running curve reports between its finished points (which go to `progress`), so a
/// caller can show a run of hours as it goes.
#[derive(Clone, Copy, Debug)]
pub enum CurveEvent<'a> {
    /// The one-fluid reference is known: run now, or taken from a resumed curve's progress
    /// (`from_progress`), which also kept the first `kept_points` points (reported to
    /// `progress` next, as they were).
    Reference { reference: &'a Reference, from_progress: bool, kept_points: usize },
    /// A convergence check of the running one-fluid reference: `residual` is the change per
    /// check its tolerance ([`REFERENCE_TOL`]) is applied to.
    ReferenceCheck { step: u64, residual: f64 },
    /// A check of point `point` (1-based) of `of`, with k_r from its measured fluxes.
    Check { point: usize, of: usize, check: &'a Check, k_rw: f64, k_rn: f64 },
}

/// How a curve runs, besides the model's settings.
#[derive(Clone)]
pub struct CurveOptions<'a> {
    /// The voxel size (m), for k in mD and P_c in Pa.
    pub voxel_m: Option<f64>,
    /// The interfacial tension (N/m), for P_c in Pa.
    pub sigma: f64,
    pub checkpoint: Option<CurveCheckpoint>,
    pub continuation: Continuation,
    /// The squared distance to solid and the exact local thickness of the pore space, where the
    /// caller has them (continuation needs them; they are computed once otherwise).
    pub dist2: Option<&'a Array3<f32>>,
    pub thickness: Option<&'a Array3<f32>>,
    /// The ranks the lattice is cut among ([`rockvox_lbm::communicator`]); every rank runs the
    /// curve with the same arguments, and only the first writes the progress files.
    pub comm: &'a dyn rockvox_lbm::communicator::Communicator,
    /// Called with each [`CurveEvent`] (none: not reported).
    pub on_event: Option<&'a dyn Fn(&CurveEvent)>,
}

impl CurveOptions<'_> {
    pub fn new(voxel_m: Option<f64>, sigma: f64) -> Self {
        Self { voxel_m, sigma, checkpoint: None, continuation: Continuation::Fresh, dist2: None, thickness: None, comm: &rockvox_lbm::communicator::Solo, on_event: None }
    }
}

/// Run a curve: the one-fluid reference, then one point per state in order (`states`: the
/// target S_w, if any, and the initial state), calling `progress(i, n, point)` after each, so
/// a caller can write the points as they come. P_c is given in Pa with `voxel_m` and the
/// interfacial tension `sigma` (N/m).
pub fn curve(
    pore: &Array3<bool>,
    states: &[(Option<f64>, crate::analysis::two_phase::InitialState)],
    cfg: &TwoPhaseConfig,
    voxel_m: Option<f64>,
    sigma: f64,
    progress: impl FnMut(usize, usize, &PointResult) -> Result<()>,
) -> Result<Curve> {
    curve_with(pore, states, cfg, &CurveOptions::new(voxel_m, sigma), progress)
}

/// Where a curve keeps its progress: the one-fluid reference and the finished points
/// (`relperm-progress{tag}.json`, written once the reference is done and after each point, and
/// the finished points as CSV beside it, `relperm-progress{tag}.csv`, to read while it runs), the
/// finished points' fluid distributions for continuation (`relperm-state{tag}-{i}.bin`), and the
/// running reference's or point's checkpoint (`checkpoint-reference{tag}-{axis}`,
/// `checkpoint-point{tag}-{i}`, every `every_s` seconds) in `dir`. Resumed, a finished reference
/// and the finished points are taken as they were (the reference is not run again: on a large
/// sample it costs as much as a point) and a running reference or point continues bit for bit, so
/// a killed curve ends as the uninterrupted one would. The progress is keyed by the
/// geometry, every state and every setting; another run's is refused.
#[derive(Clone, Debug)]
pub struct CurveCheckpoint {
    pub dir: std::path::PathBuf,
    pub tag: String,
    pub every_s: f64,
    pub resume: bool,
}

impl CurveCheckpoint {
    fn progress_path(&self) -> std::path::PathBuf {
        self.dir.join(format!("relperm-progress{}.json", self.tag))
    }
    fn progress_csv_path(&self) -> std::path::PathBuf {
        self.dir.join(format!("relperm-progress{}.csv", self.tag))
    }
    fn state_path(&self, i: usize) -> std::path::PathBuf {
        self.dir.join(format!("relperm-state{}-{i}.bin", self.tag))
    }
    fn point_path(&self, i: usize) -> std::path::PathBuf {
        self.dir.join(format!("checkpoint-point{}-{i}", self.tag))
    }
    /// The one-fluid reference's checkpoint path given to the single-phase solver.
    fn reference_base(&self) -> std::path::PathBuf {
        self.dir.join(format!("checkpoint-reference{}", self.tag))
    }
    /// That checkpoint's file, as the single-phase solver names it for `axis`.
    fn reference_path(&self, axis: usize) -> std::path::PathBuf {
        self.dir.join(format!("checkpoint-reference{}-{}", self.tag, ["x", "y", "z"][axis]))
    }
    /// Remove what the curve left (after it has finished and its results are written).
    pub fn clear(&self, points: usize) {
        let _ = std::fs::remove_file(self.progress_path());
        let _ = std::fs::remove_file(self.progress_csv_path());
        (0..3).for_each(|a| rockvox_lbm::checkpoint::remove_all(&self.reference_path(a)));
        for i in 0..points {
            let _ = std::fs::remove_file(self.state_path(i));
            let _ = std::fs::remove_file(self.point_path(i));
        }
    }
}

/// A mask as bits, eight voxels a byte.
fn pack_bits(m: &Array3<bool>) -> Vec<u8> {
    let v: Vec<bool> = m.iter().copied().collect();
    v.chunks(8).map(|c| c.iter().enumerate().fold(0u8, |b, (k, &on)| b | (u8::from(on) << k))).collect()
}

fn unpack_bits(bytes: &[u8], dim: (usize, usize, usize)) -> Option<Array3<bool>> {
    let n = dim.0 * dim.1 * dim.2;
    (bytes.len() == n.div_ceil(8)).then(|| Array3::from_shape_fn(dim, |(z, y, x)| {
        let i = (z * dim.1 + y) * dim.2 + x;
        bytes[i / 8] >> (i % 8) & 1 == 1
    }))
}

/// The progress key: what decides a curve's points; and its parts (the geometry's and the
/// states' own hashes, the settings), kept beside it so a refused resume can say what changed.
fn curve_key(pore: &Array3<bool>, states: &[(Option<f64>, crate::analysis::two_phase::InitialState)], cfg: &TwoPhaseConfig, opts: &CurveOptions) -> (String, serde_json::Value) {
    let mut h = rockvox_lbm::checkpoint::RunKey::new();
    let (mut hg, mut hs) = (rockvox_lbm::checkpoint::RunKey::new(), rockvox_lbm::checkpoint::RunKey::new());
    for d in pore.shape() {
        h.u64(*d as u64);
        hg.u64(*d as u64);
    }
    pore.iter().for_each(|&p| {
        h.byte(p as u8);
        hg.byte(p as u8);
    });
    for (t, st) in states {
        h.f64(t.unwrap_or(-1.0));
        hs.f64(t.unwrap_or(-1.0));
        st.nonwetting.iter().for_each(|&p| {
            h.byte(p as u8);
            hs.byte(p as u8);
        });
    }
    // Fresh curves keep the key they had before continuation existed.
    let mut what = serde_json::json!({ "config": cfg, "voxel_m": opts.voxel_m, "sigma": opts.sigma });
    if opts.continuation != Continuation::Fresh {
        what["continuation"] = serde_json::json!(opts.continuation);
    }
    h.json(&what);
    let parts = serde_json::json!({ "geometry": hg.finish("geometry"), "states": hs.finish("states"), "settings": what });
    (h.finish("relperm"), parts)
}

/// What differs between a saved curve's key parts and this run's, in words ("the geometry",
/// "the initial states", the settings by name); empty where the saved progress has no parts.
fn key_difference(saved: &serde_json::Value, now: &serde_json::Value) -> String {
    if !saved.is_object() {
        return String::new();
    }
    let mut what = Vec::new();
    if saved["geometry"] != now["geometry"] {
        what.push("the geometry (another sample, slab or --mirror)".to_string());
    }
    if saved["states"] != now["states"] {
        what.push("the initial states (targets, --init, --trapping, --reverse or the inlet)".to_string());
    }
    let (a, b) = (&saved["settings"], &now["settings"]);
    let mut keys: Vec<String> = Vec::new();
    if let (Some(ca), Some(cb)) = (a["config"].as_object(), b["config"].as_object()) {
        keys.extend(cb.keys().filter(|k| ca.get(*k) != cb.get(*k)).cloned());
        keys.extend(ca.keys().filter(|k| !cb.contains_key(*k)).cloned());
    }
    for k in ["voxel_m", "sigma", "continuation"] {
        if a.get(k) != b.get(k) {
            keys.push(k.to_string());
        }
    }
    if !keys.is_empty() {
        what.push(format!("the settings {}", keys.join(", ")));
    }
    what.join(", ")
}

/// [`curve`] with options: progress kept in a checkpoint (see [`CurveCheckpoint`]) and
/// continuation from point to point ([`Continuation`]).
pub fn curve_with(
    pore: &Array3<bool>,
    states: &[(Option<f64>, crate::analysis::two_phase::InitialState)],
    cfg: &TwoPhaseConfig,
    opts: &CurveOptions,
    mut progress: impl FnMut(usize, usize, &PointResult) -> Result<()>,
) -> Result<Curve> {
    cfg.check()?;
    let (key, key_parts) = curve_key(pore, states, cfg, opts);
    let checkpoint = opts.checkpoint.as_ref();
    let mut points: Vec<PointResult> = Vec::new();
    // The last finished point's distribution: the start of the next point under continuation,
    // and the curve's `last_nonwetting`.
    let mut last: Option<Array3<bool>> = None;
    // The one-fluid reference of a resumed curve: on a large sample it costs as much as a point.
    let mut saved_reference: Option<Reference> = None;
    if let Some(cp) = checkpoint.filter(|c| c.resume && c.progress_path().is_file()) {
        let path = cp.progress_path();
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).map_err(|e| Error::file(&path, e))?).map_err(|e| Error::Invalid(format!("{}: unreadable ({e}); remove it or drop --resume", path.display())))?;
        if v["key"].as_str() != Some(key.as_str()) {
            let diff = key_difference(&v["key_parts"], &key_parts);
            let diff = if diff.is_empty() { "geometry, states or settings differ".to_string() } else { format!("{diff} differ") };
            return Err(Error::Invalid(format!("{}: the progress of another curve ({diff}); remove it or drop --resume", path.display())));
        }
        points = serde_json::from_value(v["points"].clone()).map_err(|e| Error::Invalid(format!("{}: unreadable points ({e}); remove it or drop --resume", path.display())))?;
        // Progress written before the reference was kept has none: it is computed again.
        saved_reference = serde_json::from_value(v["reference"].clone()).ok();
        if opts.continuation == Continuation::Previous && !points.is_empty() {
            let sp = cp.state_path(points.len() - 1);
            let bytes = std::fs::read(&sp).map_err(|e| Error::Invalid(format!("{}: the last point's fluid state is missing ({e}), so the next point cannot continue from it; remove {} or drop --resume", sp.display(), path.display())))?;
            last = Some(unpack_bits(&bytes, pore.dim()).ok_or_else(|| Error::Invalid(format!("{}: not this geometry's fluid state; remove it and {} or drop --resume", sp.display(), path.display())))?);
        }
    }
    if let Some(c) = checkpoint.filter(|c| !c.resume && opts.comm.rank() == 0) {
        // Another run's finished points must not read as this one's until it has its own.
        let _ = std::fs::remove_file(c.progress_csv_path());
    }
    let comm = opts.comm;
    let save_progress = |c: &CurveCheckpoint, points: &[PointResult], rf: &Reference| -> Result<()> {
        // The CSV first: the JSON is what a resumed curve reads, so it names no point the CSV lacks.
        rockvox_io::atomic::write_bytes(&c.progress_csv_path(), Curve::csv(points).as_bytes())?;
        rockvox_io::atomic::write_bytes(&c.progress_path(), serde_json::to_string(&serde_json::json!({ "key": key, "key_parts": key_parts, "points": points, "reference": rf }))?.as_bytes())?;
        Ok(())
    };
    let report = |e: CurveEvent| {
        if let Some(f) = opts.on_event {
            f(&e);
        }
    };
    let from_progress = saved_reference.is_some();
    let rf = match saved_reference {
        Some(r) => r,
        None => {
            let a = axis_of(cfg)?;
            let rcp = checkpoint.map(|c| rockvox_lbm::permeability::CheckpointConfig { path: c.reference_base(), every_s: c.every_s, every_steps: None, resume: c.resume });
            let r = crate::progress::step("one-fluid reference", || reference_with(pore, cfg, comm, rcp, &|c| report(CurveEvent::ReferenceCheck { step: c.step, residual: c.residual })))?;
            // Kept at once, so that a curve killed in its first point resumes without it; then
            // each rank removes its own reference checkpoint.
            if let Some(c) = checkpoint {
                if comm.rank() == 0 {
                    save_progress(c, &points, &r)?;
                }
                rockvox_lbm::checkpoint::remove_ranked(&rockvox_lbm::checkpoint::rank_path(&c.reference_path(a), comm.rank(), comm.size()));
            }
            r
        }
    };
    report(CurveEvent::Reference { reference: &rf, from_progress, kept_points: points.len() });
    let k_md = opts.voxel_m.map(|d| crate::units::m2_to_md(rf.k_lattice * d * d));
    let mut phase_slices = vec![None; points.len()];
    for (i, p) in points.iter().enumerate() {
        progress(i + 1, states.len(), p)?;
    }
    let (mut own_d2, mut own_lt): (Option<Array3<f32>>, Option<Array3<f32>>) = (None, None);
    for (i, (t, st)) in states.iter().enumerate().skip(points.len()) {
        let ccp = checkpoint.map(|c| ColorCheckpoint { path: c.point_path(i), every_steps: None, every_s: c.every_s, resume: c.resume });
        let continued = match (&last, t) {
            (Some(prev), Some(target)) if opts.continuation == Continuation::Previous => {
                // Drier targets need the distance map, wetter ones the thickness too: each is
                // the caller's or made once.
                let d2: &Array3<f32> = match opts.dist2 {
                    Some(d) => d,
                    None => own_d2.get_or_insert_with(|| crate::analysis::pore_size::solid_distance2(pore)),
                };
                let s_prev = 1.0 - ndarray::Zip::from(pore).and(prev).fold(0usize, |n, &p, &w| n + usize::from(p && w)) as f64 / pore.iter().filter(|&&p| p).count().max(1) as f64;
                let lt = match opts.thickness {
                    Some(t) => Some(t),
                    None if *target > s_prev => Some(&*own_lt.get_or_insert_with(|| rockvox_morphology::thickness::local_thickness(pore.view(), d2, rockvox_morphology::thickness::Radii::Exact, [false; 3]))),
                    None => None,
                };
                let c = crate::analysis::two_phase::continued_state(pore, prev, *target, Some(d2), lt)?;
                // Growth from the previous fluids cannot always get there (no non-wetting fluid
                // left to grow from, or pore clusters it never touches): the fresh state then.
                ((c.s_w - target).abs() <= CONTINUATION_REACH).then_some(c)
            }
            _ => None,
        };
        let (nw, method) = match &continued {
            Some(c) => (&c.nonwetting, c.method.as_str()),
            None => (&st.nonwetting, st.method.as_str()),
        };
        let a = axis_of(cfg)?;
        let (mut p, r) = run_point(pore, nw, cfg, &rf, *t, method, ccp.as_ref(), comm, |c| {
            let (k_rw, k_rn) = check_kr(c, cfg, &rf, a);
            report(CurveEvent::Check { point: i + 1, of: states.len(), check: c, k_rw, k_rn });
        })?;
        if let Some(dx) = opts.voxel_m {
            with_physical_pc(&mut p, opts.sigma, dx);
        }
        phase_slices.push(crate::analysis::two_phase::phase_slice_png(&r, &rockvox_io::Metadata::default()).ok().flatten().map(|(_, png)| png));
        points.push(p);
        last = r.fields.as_ref().map(|f| f.phi.mapv(|v| v > 0.0));
        if let Some(c) = checkpoint {
            // The first rank writes the curve's progress; every rank removes its own point
            // checkpoint.
            if comm.rank() == 0 {
                // Written before the progress that names its point, so a kill between the two
                // leaves a state file the resumed curve does not read.
                if let Some(m) = last.as_ref().filter(|_| opts.continuation == Continuation::Previous) {
                    rockvox_io::atomic::write_bytes(&c.state_path(i), &pack_bits(m))?;
                }
                save_progress(c, &points, &rf)?;
                if i > 0 {
                    let _ = std::fs::remove_file(c.state_path(i - 1));
                }
            }
            rockvox_lbm::checkpoint::remove_ranked(&rockvox_lbm::checkpoint::rank_path(&c.point_path(i), comm.rank(), comm.size()));
        }
        progress(i + 1, states.len(), points.last().unwrap())?;
    }
    let pts: Vec<crate::analysis::fits::RelpermPoint> = points.iter().map(|p| crate::analysis::fits::RelpermPoint { s_w: p.s_w, k_rw: p.k_rw, k_rn: p.k_rn }).collect();
    let (corey, let_fit) = fits_of(&pts);
    Ok(Curve { reference: rf, k_md, points, corey, let_fit, phase_slices, last_nonwetting: last })
}

/// The Corey fit from 4 points (6 parameters) and the LET fit from 6 (10 parameters, two
/// residuals a point), each `None` with fewer points or where it fails.
pub fn fits_of(pts: &[crate::analysis::fits::RelpermPoint]) -> (Option<crate::analysis::fits::RelpermFit>, Option<crate::analysis::fits::RelpermFit>) {
    use crate::analysis::fits::{fit_relperm, Model};
    let corey = if pts.len() >= 4 { fit_relperm(Model::Corey, pts, &[]).ok() } else { None };
    let let_fit = if pts.len() >= 6 { fit_relperm(Model::Let, pts, &[]).ok().filter(|f| f.fit.converged) } else { None };
    (corey, let_fit)
}

/// The `model` fits of several curves side by side, like the seed's Tables 6.3/6.4: CSV with a
/// row per case and each parameter's value and standard error (`case,s_wir,s_wir_se,…,
/// rms_residual`). Empty where no curve has that fit.
pub fn fits_csv(curves: &[(&str, &Curve)], model: crate::analysis::fits::Model) -> String {
    use crate::analysis::fits::{corey, let_model, Model};
    let names: &[&str] = match model {
        Model::Corey => &corey::NAMES,
        Model::Let => &let_model::NAMES,
    };
    let rows: Vec<(&str, &crate::analysis::fits::RelpermFit)> = curves.iter().filter_map(|(n, c)| Some((*n, c.fit(model)?))).collect();
    if rows.is_empty() {
        return String::new();
    }
    let mut out = format!("case,{},rms_residual\n", names.iter().map(|n| format!("{n},{n}_se")).collect::<Vec<_>>().join(","));
    for (case, f) in rows {
        let v: Vec<String> = names.iter().map(|n| format!("{},{}", f.value(n), f.std_error(n))).collect();
        out.push_str(&format!("\"{case}\",{},{}\n", v.join(","), f.fit.rms_residual));
    }
    out
}

impl Curve {
    /// The curve's fit by `model`, where it has one.
    pub fn fit(&self, model: crate::analysis::fits::Model) -> Option<&crate::analysis::fits::RelpermFit> {
        match model {
            crate::analysis::fits::Model::Corey => self.corey.as_ref(),
            crate::analysis::fits::Model::Let => self.let_fit.as_ref(),
        }
    }

    /// The points as CSV, one row each.
    pub fn csv(points: &[PointResult]) -> String {
        let mut csv = String::from("target_s_w,s_w_start,s_w,k_rw,k_rn,p_c_lattice,p_c_pa,effective_diameter_voxels,ca,force_lattice,ca_status,steps,converged,seconds\n");
        for p in points {
            csv += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                p.target_s_w.map(|v| v.to_string()).unwrap_or_default(), p.s_w_start, p.s_w, p.k_rw, p.k_rn, p.p_c_lattice, p.p_c_pa.map(|v| v.to_string()).unwrap_or_default(),
                p.effective_diameter_voxels.map(|v| v.to_string()).unwrap_or_default(),
                p.ca, p.force_lattice, p.ca_status.clone().unwrap_or_default(), p.steps, p.converged, p.seconds
            );
        }
        csv
    }

    /// k_rw and k_rn against S_w with the Corey (solid) and LET (dashed) fits where there are
    /// some (linear and log k_r).
    pub fn figure(&self) -> Vec<u8> {
        let pts: Vec<(f64, f64, f64)> = self.points.iter().map(|p| (p.s_w, p.k_rw, p.k_rn)).collect();
        use crate::analysis::fits::Model;
        let fits: Vec<crate::plots::NamedKr> = [("Corey", Model::Corey), ("LET", Model::Let)].into_iter().filter_map(|(n, m)| Some((n, self.fit(m)?.sampled(200)))).collect();
        let title = match fits.len() {
            0 => "relative permeability".to_string(),
            _ => format!("relative permeability, {} fit", fits.iter().map(|f| f.0).collect::<Vec<_>>().join(" and ")),
        };
        crate::plots::relperm_png(&pts, &fits, &title)
    }

    /// P_c against S_w (PNG): in kPa where the voxel size is known, else in lattice units; the
    /// points in order of S_w. `None` with no point.
    pub fn pc_figure(&self) -> Option<Vec<u8>> {
        if self.points.is_empty() {
            return None;
        }
        let physical = self.points.iter().all(|p| p.p_c_pa.is_some());
        let mut pts: Vec<(f64, f64)> = self.points.iter().map(|p| (p.s_w, if physical { p.p_c_pa.unwrap_or(f64::NAN) / 1e3 } else { p.p_c_lattice })).filter(|v| v.1.is_finite()).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let unit = if physical { "P_c (kPa)" } else { "P_c (lattice units)" };
        Some(crate::plots::lines_png(&[("P_c: bulk non-wetting less bulk wetting pressure", pts)], "capillary pressure against saturation", "S_w", unit))
    }

    /// Each point's k_rw and k_rn at every check against the step (PNG): how each converged.
    pub fn convergence_figure(&self) -> Vec<u8> {
        let mut series = Vec::new();
        for p in &self.points {
            let at = p.target_s_w.map(|t| format!("S_w {t:.2}")).unwrap_or_else(|| format!("S_w {:.3}", p.s_w_start));
            series.push((format!("k_rw, {at}"), p.history.iter().map(|h| (h[0], h[2])).collect::<Vec<_>>()));
            series.push((format!("k_rn, {at}"), p.history.iter().map(|h| (h[0], h[3])).collect::<Vec<_>>()));
        }
        let refs: Vec<(&str, Vec<(f64, f64)>)> = series.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
        crate::plots::lines_png(&refs, "convergence of each point (measured fluxes)", "step", "k_r")
    }
}

/// The morphological counterpart of the points' 4σ/P_c: the share of the pore volume in pores
/// wider than d (local thickness `thickness`, radii in voxels, 0 in solid), at `n` diameters from
/// 0 to the widest. Drainage at P_c fills the pores wider than 4σ/P_c, so a point's
/// (4σ/P_c, 1 − S_w) lies on this curve where the LBM and the morphology agree.
pub fn wider_than(thickness: &Array3<f32>, pore: &Array3<bool>, n: usize) -> Vec<(f64, f64)> {
    let mut d: Vec<f64> = thickness.iter().zip(pore.iter()).filter(|(_, &p)| p).map(|(&r, _)| 2.0 * r as f64).collect();
    d.sort_by(f64::total_cmp);
    let max = d.last().copied().unwrap_or(0.0);
    let m = d.len().max(1) as f64;
    (0..=n).map(|i| max * i as f64 / n.max(1) as f64).map(|x| (x, (d.len() - d.partition_point(|&v| v <= x)) as f64 / m)).collect()
}

/// A flow direction of a curve: the axis and the sign of the body force. The drainage that makes
/// the initial states enters from the face the flow comes in through (x− for +x), so +x and −x
/// differ in their states (seed chapter 6: the heterogeneity of a sample shows between them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Direction {
    pub axis: usize,
    pub positive: bool,
}

impl Direction {
    pub fn name(self) -> String {
        format!("{}{}", if self.positive { "+" } else { "−" }, ["x", "y", "z"][self.axis])
    }
    /// The inlet face of the drainage.
    pub fn inlet(self) -> rockvox_morphology::drainage::Face {
        use rockvox_morphology::drainage::Face::*;
        [[XMax, XMin], [YMax, YMin], [ZMax, ZMin]][self.axis][usize::from(self.positive)]
    }
    /// The body force of magnitude `f` along this direction.
    pub fn force(self, f: f64) -> [f64; 3] {
        let mut v = [0.0; 3];
        v[self.axis] = if self.positive { f.abs() } else { -f.abs() };
        v
    }
}

/// Directions from "all" (±x, ±y, ±z), or a list such as "+x,-x,z" (no sign: +).
pub fn parse_directions(s: &str) -> Result<Vec<Direction>> {
    if s.trim() == "all" {
        return Ok((0..3).flat_map(|axis| [true, false].map(|positive| Direction { axis, positive })).collect());
    }
    s.split(',')
        .map(|t| {
            let t = t.trim();
            let (positive, a) = match t.chars().next() {
                Some('-') | Some('−') => (false, t.trim_start_matches(['-', '−'])),
                Some('+') => (true, &t[1..]),
                _ => (true, t),
            };
            let axis = ["x", "y", "z"].iter().position(|n| *n == a).ok_or_else(|| Error::Invalid(format!("direction '{t}': use +x, -x, +y, -y, +z, -z, or all")))?;
            Ok(Direction { axis, positive })
        })
        .collect()
}

/// The index ranges of `n` equal slabs of `len` voxels (the last takes the remainder).
fn slab_ranges(len: usize, n: usize, axis: usize) -> Result<Vec<std::ops::Range<usize>>> {
    if n == 0 || len / n.max(1) < 4 {
        return Err(Error::Invalid(format!("{n} sub-volumes along {} of {len} voxels: each needs at least 4 voxels", ["x", "y", "z"][axis])));
    }
    Ok((0..n).map(|i| i * len / n..if i + 1 == n { len } else { (i + 1) * len / n }).collect())
}

/// `pore` cut into `n` equal slabs along `axis` (the last takes the remainder), each named by
/// its index range, e.g. "z 0:33"; for three along z these are the bottom, middle and top thirds.
pub fn subvolumes(pore: &Array3<bool>, n: usize, axis: usize) -> Result<Vec<(String, Array3<bool>)>> {
    use ndarray::Axis;
    let len = [pore.dim().2, pore.dim().1, pore.dim().0][axis];
    Ok(slab_ranges(len, n, axis)?
        .into_iter()
        .map(|r| {
            let name = format!("{} {}:{}", ["x", "y", "z"][axis], r.start, r.end);
            (name, pore.slice_axis(Axis(2 - axis), ndarray::Slice::from(r)).to_owned())
        })
        .collect())
}

/// `a` followed by its mirror image along `axis` (0 x, 1 y, 2 z; twice as long there): a sample
/// whose two faces across the flow differ becomes periodic along it with no jump at the seam.
///
/// ```
/// let a = ndarray::Array3::from_shape_fn((1, 1, 3), |(_, _, x)| x);
/// let m = rockvox::analysis::relperm::mirrored(&a, 0);
/// assert_eq!(m.iter().copied().collect::<Vec<_>>(), [0, 1, 2, 2, 1, 0]);
/// ```
pub fn mirrored<T: Clone>(a: &Array3<T>, axis: usize) -> Array3<T> {
    let ax = ndarray::Axis(2 - axis);
    let back = a.slice_axis(ax, ndarray::Slice::new(0, None, -1));
    let m = ndarray::concatenate(ax, &[a.view(), back]).expect("the two halves share every other axis");
    // Standard (z, y, x) order, as every other volume (concatenate may not keep it).
    if m.is_standard_layout() { m } else { m.as_standard_layout().into_owned() }
}

/// The wettability of [`mirrored`]`(pore, axis)`: the angles `mixed` gives `pore`'s walls
/// (periodic as `periodic`), per voxel, mirrored with it, so each wall keeps its angle in both
/// halves.
pub fn mirrored_wettability(mixed: &rockvox_lbm::two_phase::MixedWettability, pore: &Array3<bool>, periodic: [bool; 3], axis: usize) -> Result<rockvox_lbm::two_phase::MixedWettability> {
    use rockvox_lbm::two_phase::{AngleMap, AngleSource, MixedWettability, WettabilityUnit};
    let whole = mixed.angle_map(pore.view(), periodic)?;
    let [nz, ny, nx] = whole.shape;
    let grid = Array3::from_shape_vec((nz, ny, nx), whole.angles_deg).expect("an angle map holds one value per voxel");
    let m = mirrored(&grid, axis);
    let (mz, my, mx) = m.dim();
    Ok(MixedWettability { source: AngleSource::Map(AngleMap { shape: [mz, my, mx], angles_deg: m.iter().copied().collect() }), per: WettabilityUnit::Voxel, seed: mixed.seed })
}

/// The wettability of each slab of [`subvolumes`]`(pore, n, axis)`: the angles `mixed` gives the
/// whole image (periodic as `periodic`), cut to the slab and taken per voxel, so that a slab's
/// walls keep the angles they have in the whole image (a grain the cut splits keeps its whole
/// grain's angle; measured points off the slab still count as they do for the whole image).
pub fn subvolume_wettability(mixed: &rockvox_lbm::two_phase::MixedWettability, pore: &Array3<bool>, periodic: [bool; 3], n: usize, axis: usize) -> Result<Vec<rockvox_lbm::two_phase::MixedWettability>> {
    use rockvox_lbm::two_phase::{AngleSource, MixedWettability, WettabilityUnit};
    let whole = mixed.angle_map(pore.view(), periodic)?;
    let len = [pore.dim().2, pore.dim().1, pore.dim().0][axis];
    slab_ranges(len, n, axis)?
        .into_iter()
        .map(|r| Ok(MixedWettability { source: AngleSource::Map(whole.slab(axis, r)?), per: WettabilityUnit::Voxel, seed: mixed.seed }))
        .collect()
}

/// Targets from "A:B:STEP" (inclusive, to within a hundredth of a step) or "A,B,C".
pub fn parse_targets(s: &str) -> Result<Vec<f64>> {
    let num = |v: &str| v.trim().parse::<f64>().map_err(|_| Error::Invalid(format!("'{v}' is not a saturation")));
    let t: Vec<f64> = if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            fail!("'{s}': write FROM:TO:STEP, e.g. 0.2:0.9:0.1, or a list 0.3,0.5,0.7");
        }
        let (a, b, d) = (num(p[0])?, num(p[1])?, num(p[2])?);
        if !(d > 0.0) {
            fail!("'{s}': needs STEP > 0 (FROM above TO runs the points downward)");
        }
        // Points in the order written: 0.9:0.2:0.1 runs from 0.9 down to 0.2.
        let sign = if b < a { -1.0 } else { 1.0 };
        let n = ((b - a).abs() / d + 0.01).floor() as usize;
        (0..=n).map(|i| ((a + sign * i as f64 * d) * 1e9).round() / 1e9).collect()
    } else {
        s.split(',').map(num).collect::<Result<_, _>>()?
    };
    if let Some(v) = t.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        fail!("S_w {v} must lie between 0 and 1");
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    /// A curve of eight points on a known LET curve gets both fits (Corey from 4 points, LET
    /// from 6), `fits_csv` lists each with its parameters and errors, and the P_c figure is
    /// drawn in kPa when every point has it; three points get no fit.
    #[test]
    fn a_curve_reports_corey_and_let_fits_and_its_capillary_pressure() {
        use super::*;
        let truth = [0.15, 0.1, 0.4, 2.5, 1.5, 1.2, 0.9, 2.0, 2.0, 1.0];
        let point = |i: usize| -> PointResult {
            let s_w = 0.2 + 0.09 * i as f64;
            let (k_rw, k_rn) = crate::analysis::fits::let_model::eval(&truth, s_w);
            serde_json::from_value(serde_json::json!({
                "s_w_start": s_w, "s_w": s_w, "k_rw": k_rw, "k_rn": k_rn, "p_c_lattice": 1e-3 * (1.0 - s_w), "sigma_lattice": 5e-3,
                "p_c_pa": 4e3 * (1.0 - s_w), "ca": 1e-3, "force_lattice": 2e-5, "steps": 1000, "converged": true, "seconds": 1.0,
                "initial_state": "test", "history": []
            }))
            .unwrap()
        };
        let curve = |n: usize| {
            let points: Vec<PointResult> = (0..n).rev().map(point).collect();
            let pts: Vec<crate::analysis::fits::RelpermPoint> = points.iter().map(|p| crate::analysis::fits::RelpermPoint { s_w: p.s_w, k_rw: p.k_rw, k_rn: p.k_rn }).collect();
            let (corey, let_fit) = fits_of(&pts);
            let reference = Reference { flux: 1.0, force: 2e-5, k_lattice: 1.0, steps: 1, converged: true, resumed_from: 0 };
            Curve { reference, k_md: None, points, corey, let_fit, phase_slices: Vec::new(), last_nonwetting: None }
        };
        let c = curve(8);
        let f = c.let_fit.as_ref().expect("LET from 8 points");
        for s_w in [0.25, 0.5, 0.75] {
            let (w, n) = f.eval(s_w);
            let (tw, tn) = crate::analysis::fits::let_model::eval(&truth, s_w);
            assert!((w - tw).abs() < 1e-4 && (n - tn).abs() < 1e-4, "S_w {s_w}: LET fit {w}, {n} against {tw}, {tn}");
        }
        assert!(c.corey.is_some());
        use crate::analysis::fits::Model;
        let csv = fits_csv(&[("+x", &c), ("−x", &c)], Model::Corey);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3, "{csv}");
        assert!(lines[0].starts_with("case,s_wir,s_wir_se,s_orw,s_orw_se,k_rw0") && lines[1].starts_with("\"+x\","), "{csv}");
        assert_eq!(lines[1].split(',').count(), 1 + 2 * 6 + 1);
        let csv = fits_csv(&[("+x", &c), ("−x", &c)], Model::Let);
        let lines: Vec<&str> = csv.lines().collect();
        assert!(lines.len() == 3 && lines[0].contains("l_w,l_w_se") && lines[2].starts_with("\"−x\","), "{csv}");
        assert_eq!(lines[2].split(',').count(), 1 + 2 * 10 + 1);
        // The value columns are the fit's.
        let v: f64 = lines[1].split(',').nth(1 + 2 * 3).unwrap().parse().unwrap();
        assert_eq!(v, f.value("l_w"));
        let png = c.pc_figure().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(&c.figure()[1..4], b"PNG");
        let few = curve(3);
        assert!(few.corey.is_none() && few.let_fit.is_none() && fits_csv(&[("", &few)], Model::Corey).is_empty());
        let five = curve(5);
        assert!(five.corey.is_some() && five.let_fit.is_none());
    }

    #[test]
    fn the_wider_share_counts_pore_volume_above_each_diameter() {
        // Radii 1, 1, 3 (diameters 2, 2, 6) and one solid voxel.
        let lt = ndarray::Array3::from_shape_vec((1, 1, 4), vec![1.0f32, 1.0, 3.0, 0.0]).unwrap();
        let pore = ndarray::Array3::from_shape_vec((1, 1, 4), vec![true, true, true, false]).unwrap();
        let w = super::wider_than(&lt, &pore, 3);
        assert_eq!(w, vec![(0.0, 1.0), (2.0, 1.0 / 3.0), (4.0, 1.0 / 3.0), (6.0, 0.0)]);
    }

    #[test]
    fn directions_and_subvolumes() {
        use super::*;
        let d = parse_directions("all").unwrap();
        assert_eq!(d.len(), 6);
        assert_eq!(d[1].name(), "−x");
        assert_eq!(d[1].inlet(), rockvox_morphology::drainage::Face::XMax);
        assert_eq!(d[1].force(2e-5), [-2e-5, 0.0, 0.0]);
        assert_eq!(parse_directions("+y, -z,x").unwrap(), vec![Direction { axis: 1, positive: true }, Direction { axis: 2, positive: false }, Direction { axis: 0, positive: true }]);
        assert!(parse_directions("w").is_err());
        let pore = Array3::from_shape_fn((14, 2, 3), |(z, _, _)| z % 2 == 0);
        let s = subvolumes(&pore, 3, 2).unwrap();
        assert_eq!(s.iter().map(|v| v.0.as_str()).collect::<Vec<_>>(), ["z 0:4", "z 4:9", "z 9:14"]);
        assert_eq!(s[2].1.dim(), (5, 2, 3));
        assert!(s[1].1[[0, 0, 0]] == pore[[4, 0, 0]] && s[2].1[[0, 0, 0]] == pore[[9, 0, 0]]);
        assert!(subvolumes(&pore, 3, 0).is_err(), "3 voxels along x");
    }

    #[test]
    fn targets_parse() {
        assert_eq!(super::parse_targets("0.2:0.9:0.1").unwrap(), vec![0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]);
        assert_eq!(super::parse_targets("0.3,0.6").unwrap(), vec![0.3, 0.6]);
        assert!(super::parse_targets("0.2:1.2:0.5").unwrap_err().to_string().contains("1.2"));
        assert_eq!(super::parse_targets("0.9:0.2:0.1").unwrap(), vec![0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2]);
        assert!(super::parse_targets("0.9:0.2:-0.1").is_err());
    }
}
