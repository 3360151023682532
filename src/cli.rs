//! Argument parsing and command dispatch for the `rockvox` binary.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};

mod analyze;
mod bench;
mod bench_relperm;
mod capillary;
mod conductivity;
mod contact_angle;
mod fines;
mod forchheimer;
mod pack;
mod ranks;
mod segment;
mod sim;
mod velocity;
mod volume;
use analyze::*;
use bench::*;
use sim::*;
use volume::*;
use rockvox::generate::random_pack::Diameters;
use rockvox::generate::sphere_array::Lattice;
use rockvox::generate::synthetic_ct::{synthetic_ct, CtParams};
use rockvox::generate::GeneratorSpec;
use rockvox::io::{
    parse_length, read_volume, Axis, Colormap, CropBox, Endian, LabelMap, RawSpec, ReadOptions, SampleType, TiffCompression,
    Volume, VoxelSize, WriteOptions,
};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "rockvox", version, about = "Digital rock physics from voxel volumes", propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Shape, type, voxel size, legend, histogram and (for labels) porosity of a volume file.
    Info {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        #[arg(long)]
        json: bool,
    },
    /// Convert between formats (by extension), keeping metadata; optionally crop and relabel.
    Convert(ConvertArgs),
    /// Generate a synthetic geometry (or a synthetic CT image of a label volume).
    Generate {
        #[command(subcommand)]
        kind: GenKind,
        /// Output volume file (format by extension).
        #[arg(short, long, global = true)]
        output: Option<PathBuf>,
        /// Voxel size with unit, e.g. 5um (default: lengths in voxels).
        #[arg(long, global = true)]
        voxel_size: Option<String>,
        #[arg(long, global = true)]
        json: bool,
    },
    /// Segment a gray CT volume into labels; score against ground truth with --truth.
    Segment(segment::SegmentArgs),
    /// Simulate flow.
    Sim {
        #[command(subcommand)]
        what: SimCmd,
    },
    /// Pore-space analyses.
    Analyze {
        #[command(subcommand)]
        what: AnalyzeCmd,
    },
    /// A DEM proppant pack compacted between fracture walls: stress–closure, porosity and
    /// coordination records, and sphere snapshots at each stress.
    Pack(pack::PackArgs),
    /// Benchmarks (see docs/benchmarks.md).
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
    /// Run a scene file (TOML); with no file, the embedded default scene.
    Run(RunArgs),
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Two-phase colour-gradient speed (pore-MLUPS, f32 and f64) on a sphere pack and a rock,
    /// against the triad roofline.
    Color {
        #[arg(long, default_value_t = 40)]
        steps: u64,
        /// A segmented rock (e.g. the Berea 400³ TIFF); default: overlapping spheres 160³, φ 0.2.
        #[arg(long)]
        rock: Option<PathBuf>,
        #[arg(long, default_value = "0=pore,255=solid")]
        rock_labels: String,
        /// Edge of the random sphere pack (porosity ≈ 0.4).
        #[arg(long, default_value_t = 128)]
        pack_size: usize,
        #[arg(long)]
        json: bool,
    },
    /// The cost of a relative-permeability curve: a drainage curve on an overlapping-sphere
    /// pack, steps and wall time per point, against the peer's defaults; `--scales 1,0.5` adds the
    /// same spheres at half the resolution (docs/relperm.md).
    Relperm(bench_relperm::BenchRelpermArgs),
    /// Segmentation speed: median (r 1), Otsu, multi-Otsu (3), labelling (6, 26) on a u16 CT.
    Segment {
        /// Edge of the generated CT volume (blobs, porosity 0.3, blobiness 0.5, SNR 8).
        #[arg(long, default_value_t = 512)]
        size: usize,
        /// Write the volume as .npy (u16) for docs/bench/skimage_segment.py.
        #[arg(long)]
        save_npy: Option<PathBuf>,
        #[arg(long, default_value_t = 1)]
        reps: usize,
    },
    /// DEM step rate against grain count and size ratio (docs/dem.md).
    Dem {
        /// Grain counts to time.
        #[arg(long, value_delimiter = ',', default_value = "1000,4000,16000")]
        grains: Vec<usize>,
        /// Largest-to-smallest diameter ratios (1:1 by number mixtures).
        #[arg(long, value_delimiter = ',', default_value = "1,4")]
        ratio: Vec<f64>,
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        #[arg(long)]
        json: bool,
    },
    /// The decomposed lattice on many MPI ranks, modelled: time per step, parallel efficiency and
    /// time to a converged k and to a relative-permeability point, from rates and halos measured
    /// on this machine (defaults: docs/mpi.md) and a stated network.
    Scaling(ScalingArgs),
    /// Fines-tracking speed: particle-steps per second through a pore space's creeping flow
    /// (docs/flow.md).
    Fines {
        /// A segmented rock (e.g. the Berea 400³ TIFF); default: overlapping spheres 128³, φ 0.3.
        #[arg(long)]
        rock: Option<PathBuf>,
        #[arg(long, default_value = "0=pore,255=solid")]
        rock_labels: String,
        /// Voxel edge with unit (a rock file's own size is used when it has one).
        #[arg(long, default_value = "5.345um")]
        voxel_size: String,
        /// A flow field of the rock (`sim perm --fields h5` output); default: a creeping-flow
        /// run (`sim perm`'s settings at f32, tolerance 1e-4), timed apart.
        #[arg(long)]
        field: Option<PathBuf>,
        #[arg(long, default_value_t = 10_000)]
        particles: usize,
        /// Particle diameters with units.
        #[arg(long, value_delimiter = ',', default_value = "0.1um,1um,10um")]
        diameters: Vec<String>,
        /// Sample lengths a particle travels before it counts as passed.
        #[arg(long, default_value_t = 10.0)]
        lengths: f64,
        #[arg(long)]
        json: bool,
    },
    /// Morphology speed: distance map, local thickness, drainage (docs/benchmarks.md).
    Morphology {
        /// Edge of the generated blobs volume (porosity 0.6, blobiness 1, seed 7).
        #[arg(long, default_value_t = 200)]
        size: usize,
        /// A label volume instead of generated blobs.
        #[arg(long)]
        input: Option<PathBuf>,
        #[arg(long)]
        labels: Option<String>,
        /// Also write the volume used as .npy (pore = 1), for the PoreSpy comparison script.
        #[arg(long)]
        save_npy: Option<PathBuf>,
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// Only the distance map and the invasion sequences (for the PoreSpy qbip comparison).
        #[arg(long)]
        invasion_only: bool,
        #[arg(long)]
        json: bool,
    },
    /// LBM speed: MLUPS on an empty periodic box and on a rock, against the memory roofline.
    Lbm {
        /// Edge of the empty periodic box.
        #[arg(long, default_value_t = 256)]
        box_size: usize,
        /// Steps per timing.
        #[arg(long, default_value_t = 20)]
        steps: u64,
        /// A segmented rock (e.g. the Berea 400³ TIFF); default: a generated pack of similar porosity.
        #[arg(long)]
        rock: Option<PathBuf>,
        /// Label map of the rock file.
        #[arg(long, default_value = "0=pore,255=solid")]
        rock_labels: String,
        /// Also time a converged permeability of the rock (tolerance 1e-5, x axis).
        #[arg(long)]
        converge: bool,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum SimCmd {
    /// Fracture conductivity (md-ft) of DEM proppant packs against areal concentration and
    /// closure stress: pack, compact, embed, voxelize, LBM; curves, landmarks and plots, resumable.
    Conductivity(conductivity::ConductivityArgs),
    /// Non-Darcy (Forchheimer) flow: single-phase runs at rising Reynolds number, β and k from
    /// 1/k_app = 1/k + βρ|v|/μ; points.csv, forchheimer.json, plots.
    Forchheimer(forchheimer::ForchheimerArgs),
    /// Fines migration: Monte Carlo particles (advection, Stokes settling, Brownian motion)
    /// through the creeping-flow field, deposition rate λ against particle diameter, with the
    /// Rajagopalan–Tien correlation beside it.
    Fines(fines::FinesArgs),
    /// Single-phase permeability (D3Q19 LBM, body force, periodic).
    Perm(PermArgs),
    /// Steady-state relative permeability: one two-phase run per target S_w (states from the
    /// invasion sequence, or continued from the previous point) against a one-fluid run on the
    /// same voxels; points.csv, relperm.json, a Corey fit and its plot, each point's phases and
    /// convergence.
    Relperm(RelpermArgs),
    /// One two-phase simulation (colour-gradient LBM): from a morphological state at --sw, or
    /// from the volume's wetting (2) and non-wetting (3) labels; writes checks.csv,
    /// two_phase.json and fields.
    Color {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Target wetting saturation of the initial state (drainage, see --init); default: the
        /// fluid labels of the volume.
        #[arg(long)]
        sw: Option<f64>,
        #[command(flatten)]
        run: TwoPhaseArgs,
        /// Field outputs, comma-separated: vti, h5, png.
        #[arg(long, value_delimiter = ',', default_value = "png")]
        fields: Vec<String>,
        /// Checkpoint interval in minutes (0: none); the checkpoint lives in the output folder.
        #[arg(long, default_value_t = 10.0)]
        checkpoint_minutes: f64,
        /// Continue from the checkpoint in the output folder (bit-identical to an uninterrupted run).
        #[arg(long)]
        resume: bool,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum AnalyzeCmd {
    /// Pore-velocity and transit-time statistics of a flow field (`sim perm --fields h5`):
    /// PDFs, the power-law tail exponent of transit times, a slice map of |u|.
    Velocity(velocity::VelocityArgs),
    /// Several conductivity sweeps (`sim conductivity -o DIR`, e.g. one per mixture, mesh, rock
    /// or seed) overlaid: conductivity against stress per sweep, against concentration, width,
    /// k/D_e²; each sweep named by the settings that differ.
    Conductivity(conductivity::CompareArgs),
    /// Contact angles along the three-phase contact line of a solid / wetting / non-wetting
    /// label volume: mean, median, spread and histogram (through the wetting fluid). Each point
    /// needs the interface to rise 3σ + 2 voxels above the solid; mean within 4° on voxelized
    /// caps of radius 10–24 voxels (docs/morphology.md).
    ContactAngle {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Gaussian σ of the fluid indicator, voxels.
        #[arg(long, default_value_t = 1.25)]
        sigma: f64,
        /// Periodic along x, y and z.
        #[arg(long)]
        periodic: bool,
        /// Folder for contact_angle.json, contact_points.csv and the histogram.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Total, connected and per-phase porosity of a label volume.
    Porosity(PorosityArgs),
    /// Local thickness (maximal inscribed sphere radius covering each pore voxel), as a volume.
    Thickness(ThicknessArgs),
    /// Pore-size distribution (volume-weighted, from local thickness).
    Psd(PsdArgs),
    /// Drainage: S_w against P_c = 2σcosθ/r. `invasion` (default) orders every pore voxel, so a
    /// state exists at nearly any S_w; `sweep` gives one state per integer radius (fast, coarse).
    Drainage {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        #[arg(long, value_enum, default_value = "invasion")]
        method: DrainMethod,
        /// No access restriction: the pure opening (sweep only).
        #[arg(long, conflicts_with = "outlet")]
        free: bool,
        #[command(flatten)]
        cap: CapillaryArgs,
    },
    /// Imbibition as an invasion sequence: wetting fluid from the inlets into the smallest
    /// accessible pores first; non-wetting fluid cut off from every outlet is trapped.
    Imbibition {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        cap: CapillaryArgs,
    },
    /// Primary drainage, imbibition and secondary drainage in one run (invasion sequences, each
    /// starting from the end of the one before), with the hysteresis of the three curves.
    Cycle {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        cap: CapillaryArgs,
        /// Which branch --at-sw takes its state from.
        #[arg(long, value_enum, default_value = "imbibition")]
        branch: Branch,
    },
    /// Corey fit of relative-permeability points (CSV with s_w, k_rw, k_rn): parameters with
    /// standard errors, and a plot of the points with the fitted curves.
    Corey {
        #[command(flatten)]
        fit: FitArgs,
    },
    /// LET (Lomeland–Ebeltoft–Thomas) fit of relative-permeability points, as `corey`.
    Let {
        #[command(flatten)]
        fit: FitArgs,
    },
    /// Medial axis and pore network: skeleton volume, bodies.csv, throats.csv, network.json,
    /// body/throat size and coordination histograms and a skeleton overlay (PNG).
    Skeleton {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Minkowski functionals, Crofton specific surface, D_e, two-point correlation and porosity
    /// profiles (structure.json, CSVs and PNGs in the output folder).
    Structure {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Largest two-point correlation lag, voxels (default: a quarter of the smallest side).
        #[arg(long)]
        max_lag: Option<usize>,
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// REV: a quantity in a window of growing diameter centred in the domain (the sREV too).
    Rev {
        #[command(flatten)]
        args: RevArgs,
    },
    /// Statistical REV: windows of each diameter over the whole domain, mean ± std, sREV size.
    Srev {
        #[command(flatten)]
        args: RevArgs,
    },
}

#[derive(Args, Clone)]
struct RevArgs {
    file: PathBuf,
    #[command(flatten)]
    read: ReadArgs,
    /// A per-voxel field (e.g. a velocity component from `sim perm --fields`) to average instead
    /// of the porosity; same shape as FILE.
    #[arg(long)]
    field: Option<PathBuf>,
    /// HDF5 dataset of the field.
    #[arg(long)]
    field_dataset: Option<String>,
    /// Window diameters in voxels, comma-separated (default: 12 from 4 to the smallest side).
    #[arg(long, value_delimiter = ',')]
    diameters: Vec<usize>,
    /// Cubic windows instead of spheres.
    #[arg(long)]
    cube: bool,
    /// sREV window centres per axis.
    #[arg(long, default_value_t = 6)]
    per_axis: usize,
    /// sREV threshold on std/mean.
    #[arg(long, default_value_t = 0.03)]
    threshold: f64,
    /// Output folder (rev.csv, rev.json, rev.png).
    #[arg(short, long)]
    output: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum RadiiArg {
    Exact,
    Integer,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum InitArg {
    Invasion,
    Opening,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum DrainMethod {
    Invasion,
    Sweep,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Branch {
    Primary,
    Imbibition,
    Secondary,
}

/// The two-phase run settings `sim color` and `sim relperm` share.
#[derive(Args, Clone)]
struct TwoPhaseArgs {
    /// How --sw makes its state: `invasion` (drainage as an invasion sequence from the --axis
    /// inlet face, a state within one ball of any S_w) or `opening` (non-wetting fluid in the
    /// largest pores anywhere, integer radii: coarse).
    #[arg(long, value_enum, default_value = "invasion")]
    init: InitArg,
    /// With --init invasion: wetting fluid cut off from the outlet face (across the sample from
    /// the inlet) stays, as in a core flood, so the drainage ends at an irreducible S_wi; with
    /// --reverse the non-wetting fluid is trapped likewise (its residual S_nr).
    #[arg(long)]
    trapping: bool,
    /// With --init invasion: the imbibition states instead, the displacement reversed (a primary
    /// drainage from the inlet to its end, then the wetting fluid back in through the same face,
    /// thinnest places first), for the imbibition branch of k_r and P_c.
    #[arg(long)]
    reverse: bool,
    /// Contact angle through the wetting fluid, degrees (0 water-wet … 180 oil-wet); or, where
    /// the wettability is mixed, MIN:MAX (as --contact-angle-range), a CSV of measured points
    /// (as --contact-angle-points) or an angle map volume (as --contact-angle-map).
    #[arg(long, default_value = "45")]
    contact_angle: String,
    /// Mixed wettability: angles drawn uniformly from MIN:MAX degrees (e.g. 8.6:104.2) instead
    /// of --contact-angle, per --wettability-per unit.
    #[arg(long)]
    contact_angle_range: Option<String>,
    /// Mixed wettability from measured angles: a CSV with columns x, y, z (voxel coordinates of
    /// this image) and theta_deg, such as `analyze contact-angle`'s contact_points.csv. Per grain,
    /// a grain with points takes their mean and the rest draw from the measured values; per
    /// voxel, each wall voxel takes its nearest point's angle.
    #[arg(long, conflicts_with = "contact_angle_range")]
    contact_angle_points: Option<PathBuf>,
    /// Mixed wettability from a map: a volume of this image's grid (TIFF, raw, NumPy, HDF5) with
    /// an angle in degrees per voxel (values above 180, e.g. 255 in a byte image, mean none).
    /// Per voxel, each wall voxel takes its own value and needs one; per grain, a grain takes
    /// its voxels' mean.
    #[arg(long, conflicts_with_all = ["contact_angle_range", "contact_angle_points"])]
    contact_angle_map: Option<PathBuf>,
    /// grain (6-connected solid component) or voxel.
    #[arg(long, default_value = "grain")]
    wettability_per: rockvox::lbm::two_phase::WettabilityUnit,
    /// Seed of the mixed-wettability draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// M = μ_n/μ_w.
    #[arg(long, default_value_t = 1.0)]
    viscosity_ratio: f64,
    /// Body-force density on both fluids along --axis, lattice units (with --ca: the start).
    #[arg(long, default_value_t = 1e-5)]
    force: f64,
    /// Target capillary number μ_n u_t/σ: the force is adjusted between checks until Ca is
    /// within 5 % of it (a run that cannot get there says so).
    #[arg(long)]
    ca: Option<f64>,
    /// x, y or z.
    #[arg(long, default_value = "x")]
    axis: String,
    /// Interfacial tension parameter α (σ = α in lattice units).
    #[arg(long, default_value_t = 5e-3)]
    alpha: f64,
    /// Segregation parameter β.
    #[arg(long, default_value_t = 0.95)]
    beta: f64,
    /// Relaxation time of the wetting fluid (τ_n = 0.5 + M (τ_w − 0.5)).
    #[arg(long, default_value_t = 1.0)]
    tau_w: f64,
    #[arg(long, default_value_t = 20000)]
    max_steps: u64,
    #[arg(long, default_value_t = 500)]
    check_interval: u64,
    /// Steady-state tolerance on S_w and the phase fluxes between checks (0: run max-steps).
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// extrapolated (the steady test also on the fluxes' Aitken limits, which then give k_r;
    /// about half the steps on the layered slit, docs/relperm.md) or plain.
    #[arg(long, default_value = "extrapolated")]
    convergence: rockvox::lbm::permeability::Convergence,
    #[arg(long, default_value = "f64")]
    precision: rockvox::lbm::permeability::Precision,
    /// Momentum collision: mrt (the seed's model) or trt (about 13 % faster on f32; its own
    /// contact-angle calibration, docs/color.md).
    #[arg(long, default_value = "mrt")]
    collision: rockvox::lbm::color_gradient::Relaxation,
}

impl TwoPhaseArgs {
    /// The model's configuration and how a target S_w's state is made.
    fn resolve(&self) -> Result<(rockvox::lbm::two_phase::TwoPhaseConfig, rockvox::analysis::two_phase::InitMethod)> {
        let a = rockvox::units::parse_axis(&self.axis).map_err(|e| anyhow!("--axis: {e}"))?;
        let mut force = [0.0; 3];
        force[a] = self.force;
        // --contact-angle takes one angle, or what the three mixed-wettability flags take.
        let (angle, given) = parse_contact_angle(&self.contact_angle)?;
        let explicit = self.contact_angle_range.is_some() || self.contact_angle_points.is_some() || self.contact_angle_map.is_some();
        if given.is_some() && explicit {
            bail!("--contact-angle {}: a mixed wettability is given twice; keep it in --contact-angle or in --contact-angle-range/-points/-map, not both", self.contact_angle);
        }
        let (range, points, map) = match &given {
            Some(MixedAngle::Range(r)) => (Some(r.as_str()), None, None),
            Some(MixedAngle::Points(p)) => (None, Some(p.as_path()), None),
            Some(MixedAngle::Map(p)) => (None, None, Some(p.as_path())),
            None => (self.contact_angle_range.as_deref(), self.contact_angle_points.as_deref(), self.contact_angle_map.as_deref()),
        };
        let input = rockvox::analysis::two_phase::WettabilityInput { range, points, map };
        let mixed = rockvox::analysis::two_phase::mixed_wettability(input, self.wettability_per, self.seed).map_err(|e| {
            if given.is_some() {
                anyhow!("--contact-angle {e}")
            } else if self.contact_angle_map.is_some() {
                anyhow!("--contact-angle-map {e}")
            } else if self.contact_angle_points.is_some() {
                anyhow!("--contact-angle-points {e}")
            } else {
                anyhow!("--contact-angle-range: {e}")
            }
        })?;
        let cfg = rockvox::lbm::two_phase::TwoPhaseConfig {
            alpha: self.alpha,
            beta: self.beta,
            tau_w: self.tau_w,
            viscosity_ratio: self.viscosity_ratio,
            contact_angle_deg: angle,
            mixed,
            relaxation: self.collision,
            force,
            max_steps: self.max_steps,
            check_interval: self.check_interval,
            tol: self.tol,
            precision: self.precision,
            ca_control: self.ca.map(|target| rockvox::lbm::ca_control::CaControl { target, ..Default::default() }),
            convergence: self.convergence,
            ..Default::default()
        };
        cfg.check().map_err(|e| anyhow!("{e}"))?;
        let init = self.init_method(rockvox::morphology::drainage::Face::min_of_axis(a))?;
        Ok((cfg, init))
    }

    /// `--trapping` and `--reverse` shape the states of targets: refused where there is none.
    fn needs_targets(&self, has_targets: bool) -> Result<()> {
        if !has_targets && (self.trapping || self.reverse) {
            bail!("--trapping and --reverse shape the states of --sw targets, and without --sw the volume's own fluid labels are the state: add --sw, or drop them");
        }
        Ok(())
    }

    /// How a target S_w's state is made, the invasion entering at `inlet`.
    fn init_method(&self, inlet: rockvox::morphology::drainage::Face) -> Result<rockvox::analysis::two_phase::InitMethod> {
        use rockvox::analysis::two_phase::InitMethod;
        Ok(match self.init {
            InitArg::Invasion if self.reverse => InitMethod::imbibition(inlet, self.trapping),
            InitArg::Invasion => InitMethod::drainage(inlet, self.trapping),
            InitArg::Opening if self.trapping || self.reverse => bail!("--trapping and --reverse follow an invasion from a face: use them with --init invasion (the default), not opening"),
            InitArg::Opening => InitMethod::Opening,
        })
    }
}

/// A mixed wettability given through `--contact-angle`.
enum MixedAngle {
    Range(String),
    Points(PathBuf),
    Map(PathBuf),
}

/// `--contact-angle`: an angle in degrees (the one angle, or the default of a mixed run), or
/// MIN:MAX, a CSV of measured points, or an angle-map volume.
fn parse_contact_angle(v: &str) -> Result<(f64, Option<MixedAngle>)> {
    let degrees = |t: &str| t.trim().trim_end_matches("deg").trim().parse::<f64>().ok();
    if let Some(a) = degrees(v) {
        if !a.is_finite() {
            bail!("--contact-angle {v}: give an angle in degrees between 0 and 180");
        }
        return Ok((a, None));
    }
    let default = 45.0;
    let p = PathBuf::from(v);
    if p.is_file() {
        let csv = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        return Ok((default, Some(if csv { MixedAngle::Points(p) } else { MixedAngle::Map(p) })));
    }
    if let Some((lo, hi)) = v.split_once(':') {
        if let (Some(lo), Some(hi)) = (degrees(lo), degrees(hi)) {
            return Ok((default, Some(MixedAngle::Range(format!("{lo}:{hi}")))));
        }
    }
    bail!("--contact-angle {v}: not an angle in degrees, a MIN:MAX range, or a file that exists (a CSV of measured points, or an angle map); e.g. 45, 8.6:104.2 or contact_points.csv")
}

#[derive(Args, Clone)]
struct FitArgs {
    /// CSV of points with a header naming s_w, k_rw and k_rn (or k_ro).
    points: PathBuf,
    /// Parameters held fixed, e.g. s_wir=0.2,s_orw=0.15 (Corey: s_wir s_orw k_rw0 n_w k_rn0 n_n;
    /// LET: s_wir s_orw k_rw0 l_w e_w t_w k_rn0 l_n e_n t_n).
    #[arg(long, value_delimiter = ',')]
    fix: Vec<String>,
    /// PNG of the points and fitted curves (linear and log k_r).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

/// What the capillary-pressure commands share.
#[derive(Args, Clone)]
struct CapillaryArgs {
    /// Inlet faces of the invading fluid (x-, x+, y-, y+, z-, z+), comma-separated.
    #[arg(long, default_value = "x-", value_delimiter = ',')]
    inlet: Vec<String>,
    /// Outlet faces of the defending fluid: defending fluid cut off from all of them is trapped.
    /// Default: none for drainage and imbibition, x+ for the cycle.
    #[arg(long, value_delimiter = ',')]
    outlet: Vec<String>,
    /// Points of the curve (spaced evenly in log P_c); 0: every distinct pressure.
    #[arg(long, default_value_t = 40)]
    points: usize,
    /// PNG of the S_w–P_c curve (S_w against r where the voxel size is unknown).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Interfacial tension, e.g. 30mN/m.
    #[arg(long, default_value = "72mN/m")]
    sigma: String,
    /// Contact angle through the wetting phase, e.g. 0deg.
    #[arg(long, default_value = "0deg")]
    theta: String,
    /// CSV output of the curve.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write the fluid labels (1 solid, 2 wetting, 3 non-wetting) of the state closest to
    /// this wetting saturation (needs --labels-out).
    #[arg(long)]
    at_sw: Option<f64>,
    #[arg(long)]
    labels_out: Option<PathBuf>,
    /// Write the invasion step of every voxel (0 solid, −1 never reached, −2 trapped, −3 held
    /// from the start) as an f32 volume.
    #[arg(long)]
    sequence_out: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Clone, Default)]
struct ReadArgs {
    /// Map file values to labels, e.g. 0=pore,255=solid.
    #[arg(long)]
    labels: Option<String>,
    /// HDF5 dataset path (default /volume).
    #[arg(long)]
    dataset: Option<String>,
    /// Headerless raw: shape NX,NY,NZ.
    #[arg(long)]
    shape: Option<String>,
    /// Headerless raw: sample type u8, u16 or f32.
    #[arg(long)]
    dtype: Option<SampleType>,
    /// Headerless raw: big-endian samples.
    #[arg(long)]
    big_endian: bool,
    /// Headerless raw: bytes to skip before the data.
    #[arg(long, default_value_t = 0)]
    header_bytes: u64,
    /// Voxel size with unit (e.g. 5.345um), overriding the file's.
    #[arg(long)]
    voxel_size: Option<String>,
}

#[derive(Subcommand)]
enum GenKind {
    /// Plane slit normal to z: APERTURE pore voxels between walls, flow along x.
    Slit {
        #[arg(long)]
        aperture: usize,
        #[arg(long, default_value_t = 8)]
        length: usize,
        #[arg(long, default_value_t = 8)]
        width: usize,
    },
    /// Square duct along x.
    Duct {
        #[arg(long)]
        side: usize,
        #[arg(long, default_value_t = 8)]
        length: usize,
    },
    /// Circular tube along x.
    Tube {
        /// Radius in voxels, or with a unit (needs --voxel-size).
        #[arg(long)]
        radius: String,
        #[arg(long, default_value_t = 8)]
        length: usize,
    },
    /// Periodic SC/BCC/FCC sphere array.
    SphereArray {
        #[arg(long, default_value = "sc")]
        lattice: Lattice,
        /// Unit cell size in voxels.
        #[arg(long)]
        cell: usize,
        /// Cells per axis: N or NX,NY,NZ.
        #[arg(long, default_value = "1")]
        cells: String,
        /// Sphere radius in voxels (or with a unit).
        #[arg(long, conflicts_with = "solid_fraction")]
        radius: Option<String>,
        #[arg(long)]
        solid_fraction: Option<f64>,
        /// Output the solid fraction per voxel from K³ sub-samples (f32 partial-volume gray).
        #[arg(long)]
        supersample: Option<usize>,
    },
    /// Random pack of non-overlapping polydisperse spheres (RSA).
    RandomPack {
        /// NX,NY,NZ voxels.
        #[arg(long)]
        size: String,
        #[arg(long)]
        porosity: f64,
        /// constant:D, uniform:MIN:MAX, normal:MEAN:SD or lognormal:MEAN:SD (voxels, or with units).
        #[arg(long)]
        diameters: String,
        /// Walls instead of periodic boundaries.
        #[arg(long)]
        walled: bool,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output the solid fraction per voxel from K³ sub-samples (f32 partial-volume gray).
        #[arg(long)]
        supersample: Option<usize>,
    },
    /// Overlapping spheres at a target porosity (periodic).
    OverlappingSpheres {
        #[arg(long)]
        size: String,
        #[arg(long)]
        radius: String,
        #[arg(long)]
        porosity: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// A DEM pack snapshot (`rockvox pack`'s snapshot_*.csv) voxelized at --voxel-size, with a
    /// solid layer for each fracture wall.
    DemPack {
        /// Sphere CSV with its `# box_mm` line.
        file: PathBuf,
        /// Output the solid fraction per voxel from K³ sub-samples (f32 partial-volume gray).
        #[arg(long)]
        supersample: Option<usize>,
    },
    /// Gaussian blobs at a target porosity.
    Blobs {
        #[arg(long)]
        size: String,
        #[arg(long)]
        porosity: f64,
        #[arg(long, default_value_t = 1.0)]
        blobiness: f64,
        #[arg(long)]
        non_periodic: bool,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// A synthetic CT-like gray image of a label volume.
    Ct {
        labels_file: PathBuf,
        /// Map file values to labels, e.g. 0=pore,255=solid.
        #[arg(long)]
        labels: Option<String>,
        /// HDF5 dataset path.
        #[arg(long)]
        dataset: Option<String>,
        /// Signal-to-noise ratio (contrast / noise σ); 'inf' for none.
        #[arg(long, default_value_t = 10.0)]
        snr: f64,
        /// Partial-volume blur σ in voxels.
        #[arg(long, default_value_t = 0.8)]
        blur: f64,
        /// Ring-artefact amplitude (fraction of contrast).
        #[arg(long, default_value_t = 0.0)]
        rings: f64,
        /// Beam-hardening cupping strength (fraction).
        #[arg(long, default_value_t = 0.0)]
        beam_hardening: f64,
        /// Gray level per label: LABEL=LEVEL,... (default 0=15000,1=40000,2=25000,3=8000).
        #[arg(long)]
        levels: Option<String>,
        /// Output sample type: u8, u16 or f32.
        #[arg(long, default_value = "u16")]
        out_dtype: SampleType,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

fn parse_xyz(s: &str, what: &str) -> Result<[usize; 3]> {
    let v: Vec<usize> = s
        .split(',')
        .map(|t| t.trim().parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow!("{what} '{s}' must be N or NX,NY,NZ (voxels)"))?;
    match v.as_slice() {
        [n] => Ok([*n; 3]),
        [x, y, z] => Ok([*x, *y, *z]),
        _ => bail!("{what} '{s}' must be N or NX,NY,NZ"),
    }
}

fn voxel_size_arg(s: &Option<String>) -> Result<Option<VoxelSize>> {
    match s {
        None => Ok(None),
        Some(s) => {
            let (v, u) = parse_length(s).map_err(|e| anyhow!("--voxel-size: {e}"))?;
            Ok(Some(VoxelSize::isotropic(v, u)))
        }
    }
}

/// A length in voxels: a bare number is voxels; a number with a unit is converted by the voxel size.
fn voxels(s: &str, vs: Option<VoxelSize>) -> Result<f64> {
    if let Ok(v) = s.trim().parse::<f64>() {
        return Ok(v);
    }
    let (v, u) = parse_length(s).map_err(|e| anyhow!(e))?;
    let vs = vs.ok_or_else(|| anyhow!("'{s}' has a physical unit; give --voxel-size to convert it to voxels"))?;
    let m = u.metres().ok_or_else(|| anyhow!("'{s}': unknown physical size"))?;
    let vm = vs.metres().ok_or_else(|| anyhow!("--voxel-size has no physical unit"))?[0];
    Ok(v * m / vm)
}

fn parse_diameters(s: &str, vs: Option<VoxelSize>) -> Result<Diameters> {
    let parts: Vec<&str> = s.split(':').collect();
    let num = |i: usize| -> Result<f64> { voxels(parts.get(i).ok_or_else(|| anyhow!("--diameters '{s}': missing value"))?, vs) };
    Ok(match parts[0] {
        "constant" => Diameters::Constant { d: num(1)? },
        "uniform" => Diameters::Uniform { min: num(1)?, max: num(2)? },
        "normal" => Diameters::Normal { mean: num(1)?, sd: num(2)? },
        "lognormal" => Diameters::Lognormal { mean: num(1)?, sd: num(2)? },
        o => bail!("--diameters '{o}': use constant:D, uniform:MIN:MAX, normal:MEAN:SD or lognormal:MEAN:SD"),
    })
}

impl ReadArgs {
    fn options(&self) -> Result<ReadOptions> {
        let labels = match &self.labels {
            Some(m) => Some(m.parse::<LabelMap>().map_err(|e| anyhow!("--labels: {e}"))?),
            None => None,
        };
        let raw = match (&self.shape, self.dtype) {
            (Some(s), Some(t)) => {
                let [nx, ny, nz] = parse_xyz(s, "--shape")?;
                Some(RawSpec { nx, ny, nz, sample: t, endian: if self.big_endian { Endian::Big } else { Endian::Little }, header_bytes: self.header_bytes })
            }
            (None, None) => None,
            _ => bail!("a headerless raw file needs both --shape and --dtype"),
        };
        Ok(ReadOptions { labels, dataset: self.dataset.clone(), raw })
    }
    fn read(&self, path: &Path) -> Result<Volume> {
        let mut v = rockvox::progress::step("reading", || read_volume(path, &self.options()?).map_err(anyhow::Error::from))?;
        if let Some(vs) = voxel_size_arg(&self.voxel_size)? {
            v.meta.voxel_size = vs;
        }
        Ok(v)
    }
}

/// The path given with `-o`/`--output` (every command names its output so), if any.
fn output_arg() -> Option<PathBuf> {
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    for (i, a) in args.iter().enumerate() {
        let s = a.to_string_lossy();
        if s == "--" {
            break;
        }
        if s == "-o" || s == "--output" {
            return args.get(i + 1).map(PathBuf::from);
        }
        if let Some(v) = s.strip_prefix("--output=") {
            return Some(PathBuf::from(v));
        }
        if let Some(v) = s.strip_prefix("-o").filter(|v| !v.is_empty() && !s.starts_with("--")) {
            // clap reads `-o=out` as `out`.
            return Some(PathBuf::from(v.strip_prefix('=').unwrap_or(v)));
        }
    }
    None
}

/// The arguments, or the reason they are refused as one line (the same shape as every other
/// error, and exit code 1 from `main`); help and the version print as clap writes them.
fn parse_args() -> Result<Option<Cli>> {
    match Cli::try_parse() {
        Ok(cli) => Ok(Some(cli)),
        Err(e) if !e.use_stderr() => {
            e.print()?;
            Ok(None)
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            e.print()?;
            Err(anyhow!("a command is missing: the list is above"))
        }
        Err(e) => {
            let text = e.to_string();
            let mut msg = String::new();
            for l in text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with("For more information")) {
                if !msg.is_empty() {
                    msg.push_str(if msg.ends_with(':') { " " } else { "; " });
                }
                msg.push_str(l);
            }
            Err(anyhow!("{}; see --help", msg.strip_prefix("error: ").unwrap_or(&msg)))
        }
    }
}

pub fn main() -> Result<()> {
    let Some(cli) = parse_args()? else { return Ok(()) };
    // One run per output at a time; the scene runner locks the folder it resolves itself. Of
    // the ranks of an MPI job, the first writes the outputs and holds the lock.
    let _lock = match (&cli.cmd, output_arg()) {
        (Cmd::Run(_), _) | (_, None) => None,
        _ if !ranks::is_first() => None,
        (_, Some(o)) => rockvox::io::atomic::OutputLock::acquire(&o)?,
    };
    match cli.cmd {
        Cmd::Info { file, read, json } => info(&file, &read, json),
        Cmd::Convert(a) => volume::convert(a),        Cmd::Generate { kind, output, voxel_size, json } => generate(kind, output, voxel_size, json),
        Cmd::Segment(args) => segment::segment(args),
        Cmd::Pack(args) => pack::pack(args),
        Cmd::Sim { what } => match what {
            SimCmd::Conductivity(args) => conductivity::conductivity(args),
            SimCmd::Forchheimer(args) => forchheimer::forchheimer(args),
            SimCmd::Fines(args) => fines::fines(args),
            SimCmd::Perm(a) => sim::perm(a),            SimCmd::Relperm(a) => sim::relperm(a),            SimCmd::Color { file, read, sw, run, fields, checkpoint_minutes, resume, output, json } => {
                let (cfg, init) = run.resolve()?;
                run.needs_targets(sw.is_some())?;
                let cp = (checkpoint_minutes > 0.0 || resume).then(|| rockvox::lbm::two_phase::ColorCheckpoint { path: output.join("checkpoint-color"), every_steps: None, every_s: checkpoint_minutes.max(0.01) * 60.0, resume });
                sim_color(&file, &read, sw, &init, &cfg, cp.as_ref(), &fields, &output, json)
            }
        },
        Cmd::Analyze { what } => match what {
            AnalyzeCmd::Velocity(args) => velocity::velocity(args),
            AnalyzeCmd::Conductivity(args) => conductivity::compare(args),
            AnalyzeCmd::ContactAngle { file, read, sigma, periodic, output, json } => {
                let vol = read.read(&file)?;
                contact_angle::contact_angle(&file, &vol, sigma, [periodic; 3], output.as_deref(), json)
            }
            AnalyzeCmd::Porosity(a) => analyze::porosity(a),            AnalyzeCmd::Thickness(a) => analyze::thickness(a),            AnalyzeCmd::Psd(a) => analyze::psd(a),            AnalyzeCmd::Drainage { file, read, method, free, cap } => capillary::drainage(&file, &read, method == DrainMethod::Sweep || free, free, &cap),
            AnalyzeCmd::Imbibition { file, read, cap } => capillary::imbibition(&file, &read, &cap),
            AnalyzeCmd::Cycle { file, read, cap, branch } => capillary::cycle(&file, &read, &cap, branch),
            AnalyzeCmd::Corey { fit } => analyze_fit(rockvox::analysis::fits::Model::Corey, &fit),
            AnalyzeCmd::Let { fit } => analyze_fit(rockvox::analysis::fits::Model::Let, &fit),
            AnalyzeCmd::Skeleton { file, read, output, json } => analyze_skeleton(&file, &read, &output, json),
            AnalyzeCmd::Structure { file, read, max_lag, output, json } => analyze_structure(&file, &read, max_lag, output.as_deref(), json),
            AnalyzeCmd::Rev { args } => analyze_rev(&args, false),
            AnalyzeCmd::Srev { args } => analyze_rev(&args, true),
        },
        Cmd::Bench { what: BenchCmd::Lbm { box_size, steps, rock, rock_labels, converge, json } } => bench_lbm(box_size, steps, rock, &rock_labels, converge, json),
        Cmd::Bench { what: BenchCmd::Color { steps, rock, rock_labels, pack_size, json } } => bench_color(steps, rock, &rock_labels, pack_size, json),
        Cmd::Bench { what: BenchCmd::Segment { size, save_npy, reps } } => bench_segment(size, save_npy, reps),
        Cmd::Bench { what: BenchCmd::Relperm(args) } => bench_relperm::bench_relperm(args),
        Cmd::Bench { what: BenchCmd::Fines { rock, rock_labels, voxel_size, field, particles, diameters, lengths, json } } => bench_fines(rock, &rock_labels, &voxel_size, field, particles, &diameters, lengths, json),
        Cmd::Bench { what: BenchCmd::Dem { grains, ratio, steps, json } } => bench_dem(&grains, &ratio, steps, json),
        Cmd::Bench { what: BenchCmd::Scaling(a) } => bench_scaling(a),
        Cmd::Bench { what: BenchCmd::Morphology { size, input, labels, save_npy, reps, invasion_only, json } } => bench_morphology(size, input, labels, save_npy, reps, invasion_only, json),
        Cmd::Run(a) => volume::run(a),    }
}
