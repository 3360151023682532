//! The permeability protocol: drive a body force along an axis through the percolating pore space,
//! run to steady state, and read Darcy's law, k_ij = μ v_i / F_j, with v the mean of u over the
//! whole domain (superficial velocity) and μ = ρν.
//!
//! Boundaries: periodic on every axis by default; optionally the sample mirrored along the flow
//! axis (so that a non-periodic sample meets itself at matching faces), and optionally solid walls
//! on the four lateral faces (halfway bounce-back at the domain edge). Only the pore voxels of the
//! clusters that connect the two faces normal to the flow axis (18-connected, the D3Q19 links) are
//! stored; a sample with none is refused before any step is run.

use super::aa_solver::AaSolver;
use super::communicator::{any, Communicator, Solo};
use super::domain_decomposition::{DecomposedSolver, Subdomain};
use super::slab_input::{even_slabs, percolating_subdomain, pore_counts, MirroredLayers, PoreLayers};
use super::collision::{Bgk, Collide, Mrt, Operator, Real, Trt};
use super::d3q19::{viscosity, Q, W};
use super::geometry::{Mirrored, WallDistance};
use super::interpolated_bounce_back::CurvedLinks;
use super::lattice_units::{permeability, PermeabilityUnits};
use super::sparse_lattice::SparseLattice;
use crate::error::{fail, Error, ParseError, Result};
use ndarray::{Array3, Axis as NdAxis};
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

impl std::str::FromStr for Precision {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s {
            "f32" => Ok(Precision::F32),
            "f64" => Ok(Precision::F64),
            o => Err(ParseError(format!("precision '{o}' must be f32 or f64"))),
        }
    }
}

/// Accuracy/cost presets, drawn from the trade table in docs/lbm.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    Draft,
    Standard,
    High,
}

impl std::str::FromStr for Fidelity {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s {
            "draft" => Ok(Fidelity::Draft),
            "standard" => Ok(Fidelity::Standard),
            "high" => Ok(Fidelity::High),
            o => Err(ParseError(format!("fidelity '{o}' must be draft, standard or high"))),
        }
    }
}

impl Fidelity {
    /// (tolerance, precision) of the preset.
    pub fn settings(self) -> (f64, Precision) {
        match self {
            Fidelity::Draft => (1e-3, Precision::F32),
            Fidelity::Standard => (1e-5, Precision::F32),
            Fidelity::High => (1e-7, Precision::F64),
        }
    }
    /// Convergence error expected of the preset (relative, on k), from docs/lbm.md.
    pub fn expected_convergence_error(self) -> f64 {
        match self {
            Fidelity::Draft => 1e-3,
            Fidelity::Standard => 1e-4,
            Fidelity::High => 1e-7,
        }
    }
}

/// The relaxation time when none is given and the geometry is not consulted ([`auto_tau`] is
/// the default of the CLI and scenes).
pub const DEFAULT_TAU: f64 = 1.5;

/// Check intervals over which the change of the Darcy velocity is averaged before it is compared
/// with the tolerance. A single interval can sit at a turning point of a wandering velocity: a
/// 160³ Berea crop at τ 0.55 stopped at step 1 400, 0.03 % off the end value. Most of that wander
/// (10⁻⁴ in f32) came from rounding ρ − 1, which `mrt_moments::hydrodynamics` avoids; weakly
/// damped sound waves at small τ remain, and the mean over ten intervals is the rate of a smooth
/// approach with such oscillation averaged out.
pub const CHECK_WINDOW: usize = 10;

/// Check intervals between the three Darcy velocities of an Aitken extrapolation.
pub const EXTRAPOLATION_SPAN: usize = 5;

/// How a run decides it has converged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Convergence {
    /// The Darcy velocity's relative change per check interval, averaged over the last
    /// [`CHECK_WINDOW`] intervals, below the tolerance; k from the last velocity.
    Plain,
    /// The same test on the Aitken-extrapolated limit of the velocity (see [`aitken_limit`]) as
    /// well: the run stops at whichever passes first, and k is taken from the limit whenever
    /// one is valid then (a monotone, contracting approach with a gap below 1 %; otherwise from
    /// the measured velocity).
    Extrapolated,
}

impl std::str::FromStr for Convergence {
    type Err = ParseError;
    fn from_str(s: &str) -> std::result::Result<Self, ParseError> {
        match s {
            "plain" => Ok(Convergence::Plain),
            "extrapolated" => Ok(Convergence::Extrapolated),
            o => Err(ParseError(format!("convergence '{o}' must be plain or extrapolated"))),
        }
    }
}

/// The limit of the Darcy velocity from the checks `n − 2s`, `n − s`, `n` (s =
/// [`EXTRAPOLATION_SPAN`]) by Aitken's Δ²: for v_k = v∞ + A rᵏ it is exact. `None` unless the
/// approach is monotone and contracting (0 < r < 0.9 over the span).
///
/// Why: on rock the slowest mode (Darcy diffusion of pressure across the domain) decays with a
/// time constant of some 1 700 steps on Berea 400³, so when the change per interval has fallen
/// to the tolerance the velocity is still 1.3·10⁻⁴ from its limit (about (time constant /
/// interval) × tolerance), and getting there took 10 900 steps. The extrapolated limit met the same test at
/// 6 100 steps, 6·10⁻⁵ from the limit (docs/lbm.md, "Extrapolated convergence").
pub fn aitken_limit(history: &[[f64; 2]], n: usize) -> Option<f64> {
    let s = EXTRAPOLATION_SPAN;
    if n < 2 * s || n >= history.len() {
        return None;
    }
    let (a, b, c) = (history[n - 2 * s][1], history[n - s][1], history[n][1]);
    let e = aitken(a, b, c)?;
    (((c - e) / e).abs() < 1e-2).then_some(e)
}

/// Aitken's Δ² limit of three equally spaced values a, b, c of v∞ + A rᵏ, when their approach
/// is monotone and contracting (0 < r < 0.9); c itself when the last step did not move.
pub fn aitken(a: f64, b: f64, c: f64) -> Option<f64> {
    let (d1, d2) = (b - a, c - b);
    if d2 == 0.0 && d1 != 0.0 {
        return Some(c);
    }
    let r = d2 / d1;
    if !(r > 0.0 && r < 0.9) {
        return None;
    }
    Some(c + d2 * r / (1.0 - r))
}

/// The extrapolated limit at the last check and its relative change per check interval over
/// the last span.
fn extrapolated_residual(history: &[[f64; 2]]) -> Option<(f64, f64)> {
    let n = history.len().checked_sub(1)?;
    let e = aitken_limit(history, n)?;
    let e0 = aitken_limit(history, n.checked_sub(EXTRAPOLATION_SPAN)?)?;
    Some((e, ((e - e0) / (EXTRAPOLATION_SPAN as f64 * e)).abs()))
}

/// Bounds of the automatic τ: below 0.6 sound waves are so weakly damped that the Darcy velocity
/// oscillates for thousands of steps (and at 0.52 k was 0.5 % off on a Berea crop), and
/// above 1.5 the gain in open media is small against the lattice's O(τ²) terms.
pub const AUTO_TAU_RANGE: (f64, f64) = (0.6, 1.5);

/// The automatic τ's upper bound with interpolated bounce-back: its wall position depends on τ
/// (TRT's Λ = 3/16 makes only the halfway wall exact). On simple-cubic spheres of radius 16 the
/// error grows from +0.4 % at τ 0.8 and +0.8 % at 1.0 to +1.6 % at 1.5 (c = 0.343; docs/lbm.md).
pub const AUTO_TAU_MAX_INTERPOLATED: f64 = 1.0;

/// The τ that reaches steady state in the fewest steps for a pore space of hydraulic diameter
/// `dh` (= 4φV/S, voxels) in a domain whose longest periodic extent is `l` voxels (TRT, whose k
/// does not depend on τ).
///
/// Two processes set the steps (docs/lbm.md, "Steps to convergence"): the flow starts up in a
/// pore in about ℓ²/ν steps, and the pressure field redistributes across the domain by Darcy
/// diffusion, D = c_s² k/(νφ), in about L²νφ/(c_s² k) steps. The first falls with ν, the second
/// grows with it; their sum is least at ν² ∝ k ℓ²/(φ L²). With Kozeny–Carman's k ≈ φ D_h²/80
/// and ℓ ∝ D_h this gives ν = C D_h²/L, with C = 0.28 fitted on a 160³ Berea crop (steps
/// A/ν + Bν measured at τ 0.6–1.5). Tight rock in a large domain gets the lower bound (4×
/// fewer steps than τ 1.5 on the crop); open media with L ≈ D_h (sphere arrays) get the upper.
pub fn auto_tau(dh: f64, l: f64) -> f64 {
    let nu = 0.28 * dh * dh / l;
    (0.5 + 3.0 * nu).clamp(AUTO_TAU_RANGE.0, AUTO_TAU_RANGE.1)
}

#[derive(Clone, Debug, Serialize)]
pub struct PermeabilityConfig {
    pub operator: Operator,
    /// Replace the operator's τ by [`auto_tau`] of the geometry (TRT only; the report's
    /// `operator` then holds the τ used).
    pub auto_tau: bool,
    pub precision: Precision,
    /// Stop when the relative change of the Darcy velocity per check interval, averaged over the
    /// last [`CHECK_WINDOW`] intervals, is below this.
    pub tol: f64,
    /// Which velocity the tolerance is applied to (default [`Convergence::Extrapolated`]).
    pub convergence: Convergence,
    pub max_steps: u64,
    /// Steps between convergence checks (even).
    pub check_interval: u64,
    /// Body-force density in lattice units; `None`: chosen for `reynolds_target`.
    pub force: Option<f64>,
    /// With no force given, F = 32 ν² Re / D_h³ (Hagen–Poiseuille in the pore hydraulic diameter
    /// D_h = 4φV/S), so that the pore Reynolds number is about this: creeping flow at any τ and
    /// pore size.
    pub reynolds_target: f64,
    pub mirror: bool,
    /// Solid walls on the four lateral faces.
    pub walls: bool,
    /// Stop as diverged above this Mach number.
    pub mach_limit: f64,
    /// Put the mass that interpolated links leak back at every check, spread over the rest
    /// populations. The leak grows with the velocity: −2.3 % of the mass over 19 000 steps at
    /// Re 20 on a sphere array, which moved k (μ = ρ̄ν) as much; in creeping flow it is
    /// 10⁻⁴–10⁻³. Without interpolated links it does nothing (halfway walls conserve mass).
    pub conserve_mass: bool,
    /// Keep each axis's velocity along the drive per fluid node ([`AxisRun::node_flux`]): 8
    /// bytes per node, for flux-weighted statistics without the dense fields.
    pub node_flux: bool,
    /// Where and how often to checkpoint; `None`: never.
    pub checkpoint: Option<CheckpointConfig>,
    /// The preset these settings came from, if any.
    pub fidelity: Option<Fidelity>,
}

/// Checkpoints are written atomically at convergence checks, when `every_s` seconds have passed
/// since the last one (or every `every_steps` steps, for tests). With `resume`, a matching
/// checkpoint is loaded and the run continues bit-identically.
#[derive(Clone, Debug, Serialize)]
pub struct CheckpointConfig {
    pub path: std::path::PathBuf,
    pub every_s: f64,
    pub every_steps: Option<u64>,
    pub resume: bool,
}

impl Default for PermeabilityConfig {
    fn default() -> Self {
        PermeabilityConfig {
            operator: Operator::Trt { tau: DEFAULT_TAU, magic: 3.0 / 16.0 },
            auto_tau: false,
            precision: Precision::F32,
            tol: 1e-5,
            convergence: Convergence::Extrapolated,
            max_steps: 200_000,
            check_interval: 100,
            force: None,
            reynolds_target: 0.01,
            mirror: false,
            walls: false,
            mach_limit: 0.3,
            conserve_mass: false,
            node_flux: false,
            checkpoint: None,
            fidelity: None,
        }
    }
}

/// One driven axis.
#[derive(Clone, Debug, Serialize)]
pub struct AxisRun {
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Column j of the tensor: k_ij for i = x, y, z, lattice units (voxels²).
    pub k_column: [f64; 3],
    pub k: PermeabilityUnits,
    pub steps: u64,
    pub residual: f64,
    pub converged: bool,
    /// k is from the Aitken-extrapolated limit of the Darcy velocity (the last measured one is in
    /// `darcy_velocity` and `history`).
    pub extrapolated: bool,
    /// How far the last measured Darcy velocity, and so the fields, are from the limit k is
    /// taken from (relative; 0 when not extrapolated).
    pub field_gap: f64,
    pub wall_time_s: f64,
    /// Million fluid-node updates per second.
    pub mlups: f64,
    pub max_mach: f64,
    /// Pore Reynolds number Re = (|v|/φ) D_h / ν: interstitial velocity, hydraulic diameter.
    pub reynolds: f64,
    /// Superficial (Darcy) velocity, lattice units.
    pub darcy_velocity: [f64; 3],
    pub fluid_nodes: usize,
    pub memory_bytes: u64,
    /// Populations, compressed table and node index per fluid node.
    pub bytes_per_node: f64,
    /// Relative mass change from the start: round-off with halfway bounce-back; with
    /// interpolated links also their leak (see [`super::interpolated_bounce_back`]).
    pub mass_drift: f64,
    /// (ρ_max − ρ_min)/ρ̄ over the fluid nodes at the end: the weak compressibility of the LBM
    /// fluid, which must stay small (≲ 1 %) for k, and for a Forchheimer β, to mean anything.
    pub density_variation: f64,
    /// Wall links with interpolated bounce-back (0: all halfway).
    pub interpolated_links: usize,
    /// Ranks the lattice was cut among (slabs along z), the largest slab's fluid nodes over
    /// the mean, and the populations all ranks sent each other per step, in bytes.
    pub ranks: usize,
    pub imbalance: f64,
    pub halo_bytes_per_step: u64,
    /// The step a resumed run's checkpoint was at (0: started from rest or a warm start).
    pub resumed_from: u64,
    /// The Darcy velocity along the driven axis at each convergence check: `[step, v]`.
    pub history: Vec<[f64; 2]>,
    /// With [`PermeabilityConfig::node_flux`]: the velocity along the drive at each fluid node.
    #[serde(skip)]
    pub node_flux: Option<NodeFlux>,
}

/// The velocity along the drive per fluid node, with the node's voxel: linear index
/// `(z·ny + y)·nx + x` of the simulated domain (the mirrored one when mirrored).
#[derive(Clone, Debug, Default)]
pub struct NodeFlux {
    pub voxel: Vec<u32>,
    pub u: Vec<f32>,
}

/// Dense fields of the last driven axis: velocity (solid 0) and pressure deviation p − p̄ (solid NaN),
/// lattice units.
#[derive(Debug)]
pub struct Fields {
    pub velocity: Array3<[f32; 3]>,
    pub pressure: Array3<f32>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PermeabilityResult {
    pub axes: Vec<AxisRun>,
    /// Full tensor (lattice units) when all three axes ran; `k[i][j]` = k_ij.
    pub tensor: Option<[[f64; 3]; 3]>,
    pub porosity_total: f64,
    /// Per driven axis, the porosity of the percolating clusters kept.
    pub porosity_connected: Vec<f64>,
    /// D_e = 6(1 − φ)V/S, S by face counting, lattice units (voxels).
    pub equivalent_diameter: f64,
    pub k_over_de2: Vec<f64>,
    /// The largest over the driven axes (each axis stores its own percolating cluster).
    pub bytes_per_node: f64,
    /// `halfway`, or `interpolated` where the walls were placed from the geometry's surface.
    pub bounce_back: &'static str,
    pub viscosity: f64,
    pub config: PermeabilityConfig,
    pub shape_xyz: [usize; 3],
    /// Relative convergence error expected of the settings (docs/lbm.md), by the tolerance and
    /// precision: the resolution error comes on top.
    pub expected_convergence_error: f64,
}

/// A run's final populations (zero-centred, natural layout), to start another run on the same
/// voxels and axis from: a warm start.
#[derive(Clone, Debug)]
pub struct FlowState {
    axis: usize,
    nodes: usize,
    populations: Populations,
}

#[derive(Clone, Debug)]
enum Populations {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl FlowState {
    pub fn axis(&self) -> usize {
        self.axis
    }
    pub fn bytes(&self) -> usize {
        match &self.populations {
            Populations::F32(v) => v.len() * 4,
            Populations::F64(v) => v.len() * 8,
        }
    }
    /// Write the populations scaled about the mean density into `out`, a fresh solver's
    /// populations (zeros) of `nodes` nodes, when they fit it; false, and `out` untouched,
    /// when not. g_i ← s (g_i − w_i δ̄), δ̄ = Σg/N the mean density deviation. Scaling g alone
    /// would scale the mass too (interpolated links leak a little of it), and the run's k,
    /// μ = ρ̄ν, with it: a 3× warm start moved k by 0.75 % on a sphere array. This way the new
    /// run starts, like a run from rest, at ρ̄ = 1.
    fn scale_into<T: Real>(&self, nodes: usize, scale: f64, out: &mut [T]) -> bool {
        // Read in the saved precision: a widened copy would add a whole state to the peak.
        match &self.populations {
            Populations::F32(g) => self.scale_slots(g, |v| v as f64, nodes, scale, out),
            Populations::F64(g) => self.scale_slots(g, |v| v, nodes, scale, out),
        }
    }
    fn scale_slots<S: Copy, T: Real>(&self, g: &[S], wide: impl Fn(S) -> f64, nodes: usize, scale: f64, out: &mut [T]) -> bool {
        let len = out.len();
        if nodes != self.nodes || g.len() != len || nodes == 0 {
            return false;
        }
        // Slots beyond the nodes (padding) hold zeros and stay so.
        let stride = len / Q;
        let mean = (0..Q).map(|i| g[i * stride..i * stride + nodes].iter().map(|&v| wide(v)).sum::<f64>()).sum::<f64>() / nodes as f64;
        for i in 0..Q {
            for k in 0..nodes {
                out[i * stride + k] = T::c(scale * (wide(g[i * stride + k]) - W[i] * mean));
            }
        }
        true
    }
}

/// Where a run starts: from an earlier run's state, every population deviation g = f − w times
/// `scale`. In creeping flow the state is linear in the force, so the ratio of the new force to
/// the old gives nearly the new steady state; with inertia it is still closer than rest.
#[derive(Clone, Copy, Debug)]
pub struct Start<'a> {
    pub state: &'a FlowState,
    pub scale: f64,
}

/// The solid–pore interface area, by counting faces (voxel² units). Periodic faces included.
pub fn interface_faces(pore: &Array3<bool>) -> usize {
    let (nz, ny, nx) = pore.dim();
    let mut n = 0;
    for ((z, y, x), &p) in pore.indexed_iter() {
        if !p {
            continue;
        }
        for (dz, dy, dx) in [(1, 0, 0), (nz - 1, 0, 0), (0, 1, 0), (0, ny - 1, 0), (0, 0, 1), (0, 0, nx - 1)] {
            if !pore[[(z + dz) % nz, (y + dy) % ny, (x + dx) % nx]] {
                n += 1;
            }
        }
    }
    n
}

/// A checkpoint's key: the fluid nodes and their wall links (the geometry), the axis, the
/// precision and every setting that changes the populations at a given step. The stopping rule
/// (`tol`, `convergence`, `max_steps`) is left out: a run may be resumed to a tighter tolerance
/// or a higher step limit.
fn checkpoint_key<T: Real>(s: &AaSolver<T>, sub: &Subdomain, axis: usize, cfg: &PermeabilityConfig, comm: &dyn Communicator) -> Result<String> {
    // The nodes and their wall links, each node hashed apart and the hashes added, so that every
    // cut of the lattice gives the same key (a checkpoint resumes on any rank count).
    let voxels = sub.global_voxels(s.lattice());
    let node = |v: u32, link: Option<&super::interpolated_bounce_back::Link>| -> u64 {
        let mut h = super::checkpoint::RunKey::new();
        h.bytes(&v.to_le_bytes());
        if let Some(l) = link {
            h.bytes(&[l.dir, l.before as u8]);
            h.f64(l.a);
        }
        h.value()
    };
    let mut sum = voxels.iter().fold(0u64, |a, &v| a.wrapping_add(node(v, None)));
    if let Some(c) = &s.curved {
        for b in 0..c.batches() {
            for l in c.batch(b) {
                sum = sum.wrapping_add(node(voxels[b * super::collision::LANES + l.lane as usize], Some(l)));
            }
        }
    }
    let total = comm.all_gather(&sum.to_le_bytes())?.iter().fold(0u64, |a, b| a.wrapping_add(u64::from_le_bytes(b[..8].try_into().unwrap())));
    let mut h = super::checkpoint::RunKey::new();
    sub.global_shape.iter().for_each(|&d| h.u64(d as u64));
    sub.global_periodic.iter().for_each(|&p| h.byte(p as u8));
    h.u64(total);
    h.u64(axis as u64);
    h.u64(std::mem::size_of::<T>() as u64);
    h.json(&serde_json::json!({
        "operator": cfg.operator, "force": cfg.force, "mirror": cfg.mirror, "walls": cfg.walls,
        "check_interval": cfg.check_interval, "conserve_mass": cfg.conserve_mass, "layout": 3,
    }));
    Ok(h.finish("perm"))
}

/// Where a running axis is, at each convergence check ([`permeability_tensor_reporting`]).
#[derive(Clone, Copy, Debug)]
pub struct CheckProgress {
    pub axis: usize,
    pub step: u64,
    /// The change per check interval the tolerance is applied to: the smaller of the measured
    /// velocity's and, where valid, the extrapolated limit's (infinite before the first window).
    /// The run's `residual` in its result is the one that stopped it, or the measured velocity's
    /// where it ran to `max_steps`.
    pub residual: f64,
}

/// A [`CheckProgress::residual`] for a progress line: "change per check 1.23e-5", or that the
/// first window of checks is not full yet.
pub fn residual_words(residual: f64) -> String {
    if residual.is_finite() {
        format!("change per check {residual:.2e}")
    } else {
        format!("fewer than {} checks so far", CHECK_WINDOW + 1)
    }
}

/// The fluid nodes of a run (the global grid `(nz, ny, nx)` and each node's voxel there) with
/// their density and velocity.
type NodeFields = ([usize; 3], Vec<u32>, Vec<f32>, Vec<[f32; 3]>);

#[allow(clippy::too_many_arguments)]
fn run_axis<T: Real, C: Collide<T>>(
    op: &C,
    (sub, lattice): (Subdomain, SparseLattice),
    comm: &dyn Communicator,
    curved: Option<CurvedLinks>,
    axis: usize,
    cfg: &PermeabilityConfig,
    nu: f64,
    total_voxels: usize,
    dh: f64,
    porosity: f64,
    want_fields: bool,
    start: Option<Start>,
    keep_state: bool,
    on_check: &dyn Fn(&CheckProgress),
) -> Result<(AxisRun, Option<NodeFields>, Option<FlowState>)> {
    let n_local = lattice.len();
    let links_here = curved.as_ref().map_or(0, |c| c.len());
    // All ranks' links: whether mass is put back is decided for all at once.
    let interpolated_links = if comm.size() > 1 { super::communicator::all_gather_f64(comm, &[links_here as f64])?.iter().map(|v| v[0] as usize).sum() } else { links_here };
    let bytes_per_node = lattice.bytes_per_node(std::mem::size_of::<T>()) + curved.as_ref().map_or(0, |c| c.bytes()) as f64 / n_local as f64;
    let mut d = DecomposedSolver::<T>::new(sub, lattice, comm)?;
    let halo_links = if comm.size() > 1 { super::communicator::all_gather_f64(comm, &[d.sub.halo_links() as f64])?.iter().map(|v| v[0] as u64).sum() } else { 0 };
    // Every node of the whole lattice; `s` is this rank's part.
    let n = d.global_nodes();
    let memory_bytes = (bytes_per_node * n as f64).round() as u64;
    d.solver.curved = curved;
    if let Some(st) = start.filter(|st| st.state.axis == axis) {
        st.state.scale_into(n_local, st.scale, &mut d.solver.f);
    }
    let mut fvec = [0.0f64; 3];
    let force_value = cfg.force.expect("force resolved by permeability_tensor");
    fvec[axis] = force_value;
    let force = fvec.map(T::c);
    let mass0 = d.mass()?;
    let t0 = Instant::now();
    let mut history: Vec<[f64; 2]> = Vec::new();
    // Hashing every node is needed only to match a checkpoint.
    let key = if cfg.checkpoint.is_some() { checkpoint_key(&d.solver, &d.sub, axis, cfg, comm)? } else { String::new() };
    // One checkpoint per driven axis (a file per rank), resumable on any number of ranks.
    let cp_base = cfg.checkpoint.as_ref().map(|c| {
        let name = c.path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "checkpoint".into());
        c.path.with_file_name(format!("{name}-{}", ["x", "y", "z"][axis]))
    });
    let voxels = if cfg.checkpoint.is_some() { d.sub.global_voxels(d.solver.lattice()) } else { Vec::new() };
    if let (Some(_), Some(base)) = (cfg.checkpoint.as_ref().filter(|c| c.resume), cp_base.as_ref()) {
        let stride = d.solver.lattice().stride();
        if let Some((step, h, _)) = super::checkpoint::load_nodes::<T>(base, &key, &mut d.solver.f, stride, &voxels, comm)? {
            if step >= cfg.max_steps {
                return Err(Error::Checkpoint {
                    path: base.clone(),
                    why: format!("this checkpoint is at step {step}, at or past max_steps {}: raise the step limit to continue the run, or remove the checkpoint", cfg.max_steps),
                });
            }
            d.solver.step = step;
            history = h;
        }
        // Every rank resumes from the same step, or none does.
        let steps = super::communicator::all_gather_f64(comm, &[d.solver.step as f64])?;
        if steps.iter().any(|v| v[0] != d.solver.step as f64) {
            fail!(Parameter, "the ranks' checkpoints are at different steps ({:?}): remove them, or resume with the files of one run", steps.iter().map(|v| v[0]).collect::<Vec<_>>());
        }
    }
    let resumed_from = d.solver.step;
    let s = &mut d;
    let mut last_cp = Instant::now();
    let mut last_cp_step = s.solver.step;
    let mut residual = f64::INFINITY;
    let mut converged = false;
    let mut limit: Option<f64> = None;
    let mut last = Default::default();
    let interval = cfg.check_interval.max(2) & !1;
    while s.solver.step < cfg.max_steps {
        let mut sums = None;
        for k in 0..interval / 2 {
            sums = s.step_pair(op, force, k + 1 == interval / 2)?;
        }
        let sm: super::aa_solver::StepSums = sums.unwrap();
        let mach = sm.max_u2.sqrt() * 3f64.sqrt();
        if !sm.finite {
            fail!(Diverged, 
                "the simulation diverged (NaN) by step {}; lower the body force (now {:.2e}) or use a τ further from 0.5 (now {})",
                s.solver.step, force_value, cfg.operator.tau()
            );
        }
        if mach > cfg.mach_limit {
            fail!(Diverged, 
                "the flow reached Mach {mach:.3} (limit {}) by step {}: too fast for a Darcy measurement; lower the body force (now {:.2e}) by at least {:.0}×",
                cfg.mach_limit, s.solver.step, force_value, (mach / (0.1 * cfg.mach_limit)).ceil()
            );
        }
        let v = sm.momentum[axis] / total_voxels as f64;
        history.push([s.solver.step as f64, v]);
        if cfg.conserve_mass && interpolated_links > 0 {
            let dm = (mass0 - s.mass()?) / n as f64;
            s.solver.add_rest_mass(dm);
        }
        let mut plain_ok = false;
        if history.len() > CHECK_WINDOW {
            // The change per check interval, averaged over the window.
            let then = history[history.len() - 1 - CHECK_WINDOW][1];
            residual = ((v - then) / (CHECK_WINDOW as f64 * v)).abs();
            plain_ok = residual < cfg.tol;
        }
        // Whichever test passes first stops the run; k comes from the extrapolated limit
        // whenever one is valid at the stop.
        let ext = if cfg.convergence == Convergence::Extrapolated { extrapolated_residual(&history) } else { None };
        let ext_ok = ext.is_some_and(|(_, r)| r < cfg.tol);
        on_check(&CheckProgress { axis, step: s.solver.step, residual: ext.map_or(residual, |(_, r)| r.min(residual)) });
        if plain_ok || ext_ok {
            if let Some((e, r)) = ext {
                limit = Some(e);
                if ext_ok {
                    residual = r;
                }
            }
            converged = true;
            last = sm;
            break;
        }
        last = sm;
        if let Some(cp) = &cfg.checkpoint {
            let due = match cp.every_steps {
                Some(k) => s.solver.step - last_cp_step >= k,
                None => last_cp.elapsed().as_secs_f64() >= cp.every_s,
            };
            // One rank's clock decides for all, so that their checkpoints are of one step.
            if any(comm, due && comm.rank() == 0)? {
                let stride = s.solver.lattice().stride();
                super::checkpoint::save_nodes(cp_base.as_ref().unwrap(), &key, s.solver.step, &history, serde_json::Value::Null, &s.solver.f, stride, &voxels, comm)?;
                last_cp = Instant::now();
                last_cp_step = s.solver.step;
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let v: [f64; 3] = last.momentum.map(|m| m / total_voxels as f64);
    // Darcy: μ v_i = k_ij F_j with μ = ρ̄ν and F_j the force density. An extrapolated limit
    // scales the whole column (the components approach together).
    let rho_mean = last.mass / n as f64;
    let scale = limit.map_or(1.0, |e| e / v[axis]);
    let k_column = v.map(|vi| rho_mean * nu * vi * scale / force_value);
    let mass_drift = (s.mass()? - mass0) / mass0;
    let (rho_min, rho_max) = s.density_range()?;
    let run = AxisRun {
        axis,
        k_column,
        k: permeability(k_column[axis], None),
        steps: s.solver.step,
        residual,
        converged,
        extrapolated: limit.is_some(),
        field_gap: limit.map_or(0.0, |e| ((v[axis] - e) / e).abs()),
        wall_time_s: wall,
        mlups: n as f64 * s.solver.step as f64 / wall / 1e6,
        max_mach: last.max_u2.sqrt() * 3f64.sqrt(),
        reynolds: v[axis].abs() / porosity * dh / nu,
        darcy_velocity: v,
        fluid_nodes: n,
        memory_bytes,
        bytes_per_node,
        mass_drift,
        density_variation: (rho_max - rho_min) / rho_mean,
        interpolated_links,
        ranks: comm.size(),
        imbalance: s.sub.imbalance,
        halo_bytes_per_step: halo_links * std::mem::size_of::<T>() as u64 / 2,
        resumed_from,
        history,
        node_flux: None,
    };
    let mut run = run;
    if cfg.node_flux {
        let (sf, st) = (&s.solver.f, s.solver.lattice.stride);
        let u: Vec<f32> = (0..n_local).map(|k| super::aa_solver::node_fields(sf, st, k, fvec).1[axis]).collect();
        let (voxel, u) = s.gather(&u, 1)?;
        run.node_flux = Some(NodeFlux { voxel, u });
    }
    let state = keep_state.then(|| FlowState {
        axis,
        nodes: n_local,
        populations: if std::mem::size_of::<T>() == 4 {
            Populations::F32(s.solver.f.iter().map(|g| g.f64() as f32).collect())
        } else {
            Populations::F64(s.solver.f.iter().map(|g| g.f64()).collect())
        },
    });
    let fields = if want_fields {
        let (rho, u) = s.solver.fields(fvec);
        let (voxels, rho) = s.gather(&rho, 1)?;
        let (_, u) = s.gather(&u.iter().flatten().copied().collect::<Vec<f32>>(), 3)?;
        let u = u.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        Some((s.sub.global_shape, voxels, rho, u))
    } else {
        None
    };
    Ok((run, fields, state))
}

/// Compute permeability along each of `axes` (0 = x, 1 = y, 2 = z) of a pore mask (`[z][y][x]`,
/// true = pore), halfway bounce-back on every wall. `voxel_m` converts to physical units.
/// Returns the fields of the last axis when `want_fields`.
pub fn permeability_tensor(
    pore: &Array3<bool>,
    axes: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    want_fields: bool,
) -> Result<(PermeabilityResult, Option<Fields>)> {
    permeability_tensor_with_walls(pore, None, axes, voxel_m, cfg, want_fields)
}

/// [`permeability_tensor`] with the walls placed where `walls` says along each link
/// (interpolated bounce-back, [`super::interpolated_bounce_back`]), for media whose surface is
/// known: generated sphere arrays and packs, tubes. Links it does not know stay halfway.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_lbm::geometry::{Sphere, SphereWalls};
/// use rockvox_lbm::permeability::{permeability_tensor_with_walls, PermeabilityConfig};
/// // A simple-cubic array of spheres, solid fraction 0.125: one sphere per periodic 26³ cell.
/// let (n, c) = (26usize, 0.125);
/// let r = (c * (n * n * n) as f64 * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
/// let centre = [n as f64 / 2.0; 3];
/// let pore = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
///     let d2: f64 = [x, y, z].iter().zip(centre).map(|(&i, c)| (i as f64 + 0.5 - c).powi(2)).sum();
///     d2 >= r * r
/// });
/// let walls = SphereWalls::new(vec![Sphere { centre, radius: r }], [n as f64; 3], [true; 3]);
/// let cfg = PermeabilityConfig { tol: 1e-6, auto_tau: true, ..Default::default() };
/// let (res, _) = permeability_tensor_with_walls(&pore, Some(&walls), &[0], None, &cfg, false).unwrap();
/// // Zick & Homsy (1982): K = 4.292, k = 2a²/(9cK); +0.6 % measured (halfway walls: −5.6 %).
/// let exact = 2.0 * r * r / (9.0 * c * 4.292);
/// assert!((res.axes[0].k_column[0] / exact - 1.0).abs() < 0.01);
/// ```
pub fn permeability_tensor_with_walls(
    pore: &Array3<bool>,
    walls: Option<&dyn WallDistance>,
    axes: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    want_fields: bool,
) -> Result<(PermeabilityResult, Option<Fields>)> {
    permeability_tensor_on(pore, walls, axes, voxel_m, cfg, want_fields, &Solo)
}

/// [`permeability_tensor_with_walls`] with the lattice cut among the ranks of `comm` (slabs
/// along z, see [`super::domain_decomposition`]). Every rank calls it with the same arguments
/// and gets the same result; the fields are gathered on every rank.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_lbm::communicator::ThreadGroup;
/// use rockvox_lbm::permeability::{permeability_tensor_on, PermeabilityConfig};
/// // A slit between walls normal to y, cut in two slabs along z, run on two threads.
/// let pore = Array3::from_shape_fn((8, 10, 4), |(_, y, _)| y >= 1 && y <= 8);
/// let cfg = PermeabilityConfig::default();
/// let k: Vec<f64> = std::thread::scope(|s| {
///     let runs: Vec<_> = ThreadGroup::new(2).into_iter().map(|c| {
///         let (pore, cfg) = (&pore, &cfg);
///         s.spawn(move || permeability_tensor_on(pore, None, &[0], None, cfg, false, &c).unwrap().0.axes[0].k_column[0])
///     }).collect();
///     runs.into_iter().map(|h| h.join().unwrap()).collect()
/// });
/// let exact = 64.0 / 12.0 * (1.0 + 1.0 / (2.0 * 64.0)) * 8.0 / 10.0;
/// assert!((k[0] - exact).abs() / exact < 1e-3 && k[0] == k[1]);
/// ```
pub fn permeability_tensor_on(
    pore: &dyn PoreLayers,
    walls: Option<&dyn WallDistance>,
    axes: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    want_fields: bool,
    comm: &dyn Communicator,
) -> Result<(PermeabilityResult, Option<Fields>)> {
    permeability_tensor_reporting(pore, walls, axes, voxel_m, cfg, want_fields, comm, &|_| {})
}

/// [`permeability_tensor_on`], calling `on_check` at every convergence check of every axis (on
/// every rank), so that a caller can show a run of hours as it goes.
#[allow(clippy::too_many_arguments)]
pub fn permeability_tensor_reporting(
    pore: &dyn PoreLayers,
    walls: Option<&dyn WallDistance>,
    axes: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    want_fields: bool,
    comm: &dyn Communicator,
    on_check: &dyn Fn(&CheckProgress),
) -> Result<(PermeabilityResult, Option<Fields>)> {
    tensor(pore, walls, axes, voxel_m, cfg, want_fields, None, false, comm, on_check).map(|(r, f, _)| (r, f))
}

/// Per-node values into a dense `(nz, ny, nx)` grid at their voxels (solid = `fill`).
fn scatter<V: Copy>(shape: [usize; 3], voxels: &[u32], values: &[V], fill: V) -> Array3<V> {
    let [nz, ny, nx] = shape;
    let mut out = Array3::from_elem((nz, ny, nx), fill);
    let s = out.as_slice_mut().unwrap();
    for (&v, &x) in voxels.iter().zip(values) {
        s[v as usize] = x;
    }
    out
}

/// One axis of [`permeability_tensor_with_walls`], started from an earlier run's state (a
/// start whose axis or lattice does not match is ignored: the run starts at rest), returning
/// its own final state for the next. Series of runs on the same voxels (the Forchheimer sweep)
/// use it to skip most of each run's start-up.
pub fn permeability_run(
    pore: &Array3<bool>,
    walls: Option<&dyn WallDistance>,
    axis: usize,
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    start: Option<Start>,
) -> Result<(PermeabilityResult, FlowState)> {
    let (r, _, s) = tensor(pore, walls, &[axis], voxel_m, cfg, false, start, true, &Solo, &|_| {})?;
    Ok((r, s.expect("state kept")))
}

#[allow(clippy::too_many_arguments)]
fn tensor(
    src: &dyn PoreLayers,
    walls: Option<&dyn WallDistance>,
    axes: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    want_fields: bool,
    start: Option<Start>,
    keep_state: bool,
    comm: &dyn Communicator,
    on_check: &dyn Fn(&CheckProgress),
) -> Result<(PermeabilityResult, Option<Fields>, Option<FlowState>)> {
    if let Some(&a) = axes.iter().find(|&&a| a > 2) {
        fail!(Parameter, "axis {a}: the flow axis is 0 (x), 1 (y) or 2 (z)");
    }
    if axes.is_empty() {
        fail!(Parameter, "no flow axis given: drive at least one of 0 (x), 1 (y), 2 (z)");
    }
    let interval = cfg.check_interval.max(2) & !1;
    if cfg.max_steps < interval {
        fail!(Parameter, "max_steps {} is below one convergence check ({interval} steps): no velocity would be measured; raise it", cfg.max_steps);
    }
    let (nz, ny, nx) = src.shape();
    let total_voxels = nz * ny * nx;
    // Each rank counts its own layers: no rank needs the whole image.
    let (pores, faces) = pore_counts(src, even_slabs(nz, comm.size())?[comm.rank()].clone(), comm)?;
    let phi = pores as f64 / total_voxels as f64;
    let faces = faces as usize;
    if faces == 0 && !cfg.walls && pores as usize == total_voxels {
        fail!(Geometry, "the sample has no solid (every voxel is pore): between periodic faces nothing resists a driven flow, so k is unbounded; check the segmentation and its label map, or add side walls (--walls)");
    }
    let de = if faces > 0 { 6.0 * (1.0 - phi) * total_voxels as f64 / faces as f64 } else { f64::NAN };
    let dh = if faces > 0 { 4.0 * phi * total_voxels as f64 / faces as f64 } else { nz.min(ny).min(nx) as f64 };
    let mut operator = cfg.operator;
    if let (true, Operator::Trt { magic, .. }) = (cfg.auto_tau, operator) {
        // The longest periodic extent of the simulated domain (mirroring doubles the flow axis).
        let dims = [nx, ny, nz];
        let l = (0..3).map(|a| if cfg.mirror && axes.contains(&a) { 2 * dims[a] } else { dims[a] }).max().unwrap_or(1);
        let mut tau = auto_tau(dh, l as f64);
        if walls.is_some() {
            tau = tau.min(AUTO_TAU_MAX_INTERPOLATED);
        }
        operator = Operator::Trt { tau, magic };
    }
    let tau = operator.tau();
    if !(tau > 0.5) {
        fail!(Parameter, "τ = {tau} is unstable: it must exceed 0.5 (ν = (2τ − 1)/6 > 0); use e.g. τ = 1");
    }
    let nu = viscosity(tau);
    let force = cfg.force.unwrap_or(32.0 * nu * nu * cfg.reynolds_target / dh.powi(3));
    if !(force > 0.0 && force.is_finite()) {
        fail!(Parameter, "body force {force} must be positive and finite");
    }
    let cfg = &PermeabilityConfig { force: Some(force), operator, ..cfg.clone() };
    let mut runs = Vec::new();
    let mut phic = Vec::new();
    let mut fields = None;
    let mut state = None;
    for (idx, &axis) in axes.iter().enumerate() {
        let ax_nd = 2 - axis;
        let mirror = MirroredLayers { inner: src, ax: ax_nd };
        let domain: &dyn PoreLayers = if cfg.mirror { &mirror } else { src };
        let (dz, dy, dx) = domain.shape();
        let mut periodic = [true; 3];
        if cfg.walls {
            periodic = [false; 3];
            periodic[axis] = true;
        }
        let Some((sub, lattice, nf)) = percolating_subdomain(domain, axis, periodic, comm)? else {
            fail!(Geometry,
                "no pore path connects the two faces normal to {}: permeability along {} is zero; check the segmentation, or drive another axis",
                ["x", "y", "z"][axis], ["x", "y", "z"][axis]
            );
        };
        phic.push(nf as f64 / (dz * dy * dx) as f64);
        let curved = walls.map(|w| {
            if cfg.mirror {
                CurvedLinks::build(&lattice, &sub.walls(&Mirrored { inner: w, axis, n: [nx, ny, nz][axis] as f64 }))
            } else {
                CurvedLinks::build(&lattice, &sub.walls(w))
            }
        });
        let part = (sub, lattice);
        let last = want_fields && idx + 1 == axes.len();
        let tv = dz * dy * dx;
        let (mut run, f, st) = match (cfg.precision, cfg.operator) {
            (Precision::F32, Operator::Trt { tau, magic }) => run_axis::<f32, _>(&Trt::new(tau, magic), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
            (Precision::F64, Operator::Trt { tau, magic }) => run_axis::<f64, _>(&Trt::new(tau, magic), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
            (Precision::F32, Operator::Bgk { tau }) => run_axis::<f32, _>(&Bgk::new(tau), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
            (Precision::F64, Operator::Bgk { tau }) => run_axis::<f64, _>(&Bgk::new(tau), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
            (Precision::F32, Operator::Mrt { tau }) => run_axis::<f32, _>(&Mrt::new(tau), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
            (Precision::F64, Operator::Mrt { tau }) => run_axis::<f64, _>(&Mrt::new(tau), part, comm, curved, axis, cfg, nu, tv, dh, phi, last, start, keep_state, on_check)?,
        };
        state = st.or(state);
        run.k = permeability(run.k_column[axis], voxel_m);
        if let Some((shape, voxels, rho, u)) = f {
            let mut vel = scatter(shape, &voxels, &u, [0.0f32; 3]);
            // Pressure as the deviation p − p̄ = (ρ − ρ̄)/3 (its mean carries no information in a
            // body-force run), NaN in solid so that plots scale over the fluid.
            let rho_mean = rho.iter().map(|&r| r as f64).sum::<f64>() / rho.len() as f64;
            let mut p = scatter(shape, &voxels, &rho.iter().map(|&r| ((r as f64 - rho_mean) / 3.0) as f32).collect::<Vec<_>>(), f32::NAN);
            if cfg.mirror {
                // Report the fields of the original sample, not its mirror image.
                let n = [nz, ny, nx][ax_nd];
                vel = vel.slice_axis(NdAxis(ax_nd), (0..n).into()).to_owned();
                p = p.slice_axis(NdAxis(ax_nd), (0..n).into()).to_owned();
            }
            fields = Some(Fields { velocity: vel, pressure: p });
        }
        runs.push(run);
    }
    let tensor = if axes.len() == 3 && (0..3).all(|a| axes.contains(&a)) {
        let mut t = [[0.0; 3]; 3];
        for r in &runs {
            for i in 0..3 {
                t[i][r.axis] = r.k_column[i];
            }
        }
        Some(t)
    } else {
        None
    };
    let k_over_de2 = runs.iter().map(|r| r.k_column[r.axis] / (de * de)).collect();
    let bytes_per_node = runs.iter().map(|r| r.bytes_per_node).fold(0.0, f64::max);
    let bounce_back = if runs.iter().any(|r| r.interpolated_links > 0) { "interpolated" } else { "halfway" };
    Ok((
        PermeabilityResult {
            axes: runs,
            tensor,
            porosity_total: phi,
            porosity_connected: phic,
            equivalent_diameter: de,
            k_over_de2,
            bytes_per_node,
            bounce_back,
            viscosity: nu,
            expected_convergence_error: match cfg.precision {
                // A bound, not a floor: Berea 400³ at tol 1e-5 in f32 ended 6e-5 from its limit
                // (docs/lbm.md, presets).
                Precision::F32 => cfg.tol.max(1e-4),
                Precision::F64 => cfg.tol,
            },
            config: cfg.clone(),
            shape_xyz: [nx, ny, nz],
        },
        fields,
        state,
    ))
}

/// The user-facing options of a permeability run, shared by `rockvox sim perm` and the scene stage
/// `permeability`. Unset values take the preset's (fidelity) or the defaults.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PermOptions {
    /// x, y, z or all.
    pub axis: Option<String>,
    /// trt, bgk or mrt.
    pub collision: Option<String>,
    pub tau: Option<f64>,
    /// TRT's Λ.
    pub magic: Option<f64>,
    pub tol: Option<f64>,
    /// plain or extrapolated (default).
    pub convergence: Option<Convergence>,
    pub precision: Option<Precision>,
    pub fidelity: Option<Fidelity>,
    pub force: Option<f64>,
    #[serde(default)]
    pub mirror: bool,
    #[serde(default)]
    pub walls: bool,
    pub max_steps: Option<u64>,
    pub check_interval: Option<u64>,
    /// Field outputs: vti, h5, png.
    #[serde(default)]
    pub fields: Vec<String>,
    /// `halfway` or `interpolated` bounce-back; default: interpolated where the geometry's
    /// surface is known (generated sphere media in a scene), else halfway.
    pub bounce_back: Option<String>,
}

impl PermOptions {
    /// Whether to interpolate the walls, given whether the geometry's surface is known.
    pub fn interpolated(&self, surface_known: bool) -> Result<bool> {
        match (self.bounce_back.as_deref(), surface_known) {
            (None, k) => Ok(k),
            (Some("halfway"), _) => Ok(false),
            (Some("interpolated"), true) => Ok(true),
            (Some("interpolated"), false) => fail!(Parameter, 
                "bounce_back = \"interpolated\" needs the solid surface, which only a generated sphere medium (sphere-array or random-pack, not supersampled or cropped) provides: a segmented image has none below the voxel; use \"halfway\""
            ),
            (Some(o), _) => fail!(Parameter, "bounce_back '{o}' must be halfway or interpolated"),
        }
    }
    pub fn axes(&self) -> Result<Vec<usize>> {
        Ok(match self.axis.as_deref().unwrap_or("x") {
            "x" => vec![0],
            "y" => vec![1],
            "z" => vec![2],
            "all" | "xyz" => vec![0, 1, 2],
            o => fail!(Parameter, "axis '{o}' must be x, y, z or all"),
        })
    }
    pub fn config(&self) -> Result<PermeabilityConfig> {
        let mut c = PermeabilityConfig { fidelity: self.fidelity, ..Default::default() };
        if let Some(f) = self.fidelity {
            let (tol, prec) = f.settings();
            c.tol = tol;
            c.precision = prec;
        }
        if let Some(t) = self.tol {
            if !(t > 0.0) {
                fail!(Parameter, "tolerance {t} must be positive");
            }
            c.tol = t;
        }
        if let Some(p) = self.precision {
            c.precision = p;
        }
        if let Some(v) = self.convergence {
            c.convergence = v;
        }
        let tau = self.tau.unwrap_or(DEFAULT_TAU);
        // TRT's k does not depend on τ, so without a given τ the geometry picks the fastest.
        c.auto_tau = self.tau.is_none() && self.collision.as_deref().unwrap_or("trt") == "trt";
        c.operator = match self.collision.as_deref().unwrap_or("trt") {
            "trt" => Operator::Trt { tau, magic: self.magic.unwrap_or(3.0 / 16.0) },
            "bgk" => Operator::Bgk { tau },
            "mrt" => Operator::Mrt { tau },
            o => fail!(Parameter, "collision '{o}' must be trt, bgk or mrt"),
        };
        if let Some(f) = self.force {
            c.force = Some(f);
        }
        c.mirror = self.mirror;
        c.walls = self.walls;
        if let Some(m) = self.max_steps {
            c.max_steps = m;
        }
        if let Some(k) = self.check_interval {
            c.check_interval = k.max(2);
        }
        Ok(c)
    }
}

#[cfg(test)]
mod warm_start_tests {
    use super::*;

    /// A saved state is scaled about its mean density into a fresh solver's populations of the
    /// same lattice (padding left at zero), and refused, untouched, by another lattice.
    #[test]
    fn a_state_is_scaled_into_a_lattice_of_its_size_only() {
        let (nodes, stride) = (3, 4);
        let g: Vec<f64> = (0..Q * stride).map(|s| if s % stride < nodes { 1e-3 * (s as f64 + 1.0) } else { 0.0 }).collect();
        let mean = (0..Q).map(|i| g[i * stride..i * stride + nodes].iter().sum::<f64>()).sum::<f64>() / nodes as f64;
        let state = FlowState { axis: 0, nodes, populations: Populations::F64(g.clone()) };
        let mut out = vec![0.0f64; Q * stride];
        assert!(state.scale_into(nodes, 3.0, &mut out));
        for i in 0..Q {
            for k in 0..stride {
                let s = i * stride + k;
                let want = if k < nodes { 3.0 * (g[s] - W[i] * mean) } else { 0.0 };
                assert!((out[s] - want).abs() < 1e-15, "slot {s}: {} against {want}", out[s]);
            }
        }
        // The scaled state has the rest density: Σ over the nodes of g is zero.
        assert!(out.iter().sum::<f64>().abs() < 1e-12);
        let mut other = vec![0.0f32; Q * (stride + 1)];
        assert!(!state.scale_into(nodes, 3.0, &mut other) && other.iter().all(|&v| v == 0.0));
        let mut fewer = vec![0.0f32; Q * stride];
        assert!(!state.scale_into(nodes - 1, 3.0, &mut fewer) && fewer.iter().all(|&v| v == 0.0));
    }
}
