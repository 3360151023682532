//! Argument parsing and command dispatch for the `rockvox` binary.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};

mod bench_relperm;
mod capillary;
mod conductivity;
mod contact_angle;
mod fines;
mod forchheimer;
mod pack;
mod velocity;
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
    Convert {
        input: PathBuf,
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Crop box x0:x1,y0:y1,z0:z1 (voxels, half-open).
        #[arg(long)]
        crop: Option<String>,
        /// TIFF compression: none, lzw, deflate, packbits.
        #[arg(long, default_value = "none")]
        compression: TiffCompression,
        /// PNG output: the slice to draw, AXIS:INDEX (default: middle z).
        #[arg(long)]
        slice: Option<String>,
        /// PNG output: gray, viridis or labels.
        #[arg(long, default_value = "gray")]
        colormap: Colormap,
        /// HDF5 output dataset path.
        #[arg(long)]
        out_dataset: Option<String>,
    },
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
    Segment {
        input: PathBuf,
        /// Output label volume.
        #[arg(short, long)]
        output: PathBuf,
        /// HDF5 dataset of the input.
        #[arg(long)]
        dataset: Option<String>,
        /// Crop box x0:x1,y0:y1,z0:z1 first.
        #[arg(long)]
        crop: Option<String>,
        /// Denoisers in order: median1, median2, gaussian:SIGMA, diffusion:ITER[:KAPPA].
        #[arg(long, value_delimiter = ',')]
        denoise: Vec<String>,
        /// otsu, multi-otsu:K, manual:T[:T2], hysteresis:LOW:HIGH.
        #[arg(long, default_value = "otsu")]
        method: String,
        /// Pore clusters smaller than this many voxels become solid.
        #[arg(long, default_value_t = 0)]
        min_cluster: usize,
        /// Pore to keep: all, percolating-x|y|z, faces.
        #[arg(long, default_value = "all")]
        keep: String,
        /// Solid not connected to any face becomes pore.
        #[arg(long)]
        remove_floating_solid: bool,
        /// Connectivity for the clean-up: 6, 18 or 26.
        #[arg(long, default_value_t = 6)]
        connectivity: u32,
        /// Ground-truth labels: report accuracy, Dice per phase and porosity error.
        #[arg(long)]
        truth: Option<PathBuf>,
        /// Label map of the truth file.
        #[arg(long)]
        truth_labels: Option<String>,
        /// Write PNG previews (middle slices, segmentation outlined on the gray image, and the
        /// histogram with the thresholds marked) here.
        #[arg(long)]
        preview: Option<PathBuf>,
        /// Find a cylindrical core along z and crop to the largest box inside it.
        #[arg(long, conflicts_with = "core_mask")]
        core_crop: bool,
        /// Find a cylindrical core along z and mask its outside (label 9, "outside core"): the
        /// whole core is kept, and the histogram and porosities are taken inside it.
        #[arg(long)]
        core_mask: bool,
        #[arg(long)]
        json: bool,
    },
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
    Run {
        scene: Option<PathBuf>,
        /// Output folder (overrides the scene's).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Print the default scene and exit.
        #[arg(long)]
        print_default: bool,
        #[arg(long)]
        json: bool,
    },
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
    Perm {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// x, y, z or all (the full tensor).
        #[arg(long, default_value = "x")]
        axis: String,
        /// trt, bgk or mrt.
        #[arg(long, default_value = "trt")]
        collision: String,
        /// Relaxation time (default: TRT picks it from the geometry for the fewest steps, 0.6–1.5, see docs/lbm.md; BGK and MRT 1.5).
        #[arg(long)]
        tau: Option<f64>,
        /// TRT magic parameter Λ (default 3/16).
        #[arg(long)]
        magic: Option<f64>,
        /// Convergence tolerance on the Darcy velocity per check interval.
        #[arg(long)]
        tol: Option<f64>,
        /// extrapolated (default: the tolerance applies to the Aitken-extrapolated limit of the
        /// Darcy velocity, and k is taken from it) or plain (to the measured velocity).
        #[arg(long)]
        convergence: Option<rockvox::lbm::permeability::Convergence>,
        #[arg(long)]
        precision: Option<rockvox::lbm::permeability::Precision>,
        /// draft, standard or high: tolerance and precision presets (see docs/lbm.md).
        #[arg(long)]
        fidelity: Option<rockvox::lbm::permeability::Fidelity>,
        /// Body-force density, lattice units (default: the force that gives a pore Reynolds number of 0.01).
        #[arg(long)]
        force: Option<f64>,
        /// Mirror the sample along the flow axis.
        #[arg(long)]
        mirror: bool,
        /// Solid walls on the four lateral faces.
        #[arg(long)]
        walls: bool,
        #[arg(long)]
        max_steps: Option<u64>,
        /// Field outputs, comma-separated: vti, h5, png.
        #[arg(long, value_delimiter = ',')]
        fields: Vec<String>,
        /// Checkpoint interval in minutes (0: none).
        #[arg(long, default_value_t = 10.0)]
        checkpoint_minutes: f64,
        /// Continue from the checkpoint in the output folder.
        #[arg(long)]
        resume: bool,
        /// Also run the first axis on the labels refined by these factors (each voxel split into
        /// f³), e.g. 2 or 2,3, and extrapolate k to zero voxel size (Richardson): the native
        /// run's resolution error. Memory is checked before each.
        #[arg(long, value_delimiter = ',')]
        refine: Vec<usize>,
        /// The gray image the labels were segmented from (same shape): its partial-volume values
        /// place the walls between voxel centres (interpolated bounce-back), and `--refine`
        /// smooths the refined labels from it. Needs --gray-levels.
        #[arg(long)]
        gray: Option<PathBuf>,
        /// The gray levels of pure pore and pure solid, PORE:SOLID (e.g. the two histogram peaks,
        /// 40:200): s = (g − pore)/(solid − pore) is the solid fraction of a voxel.
        #[arg(long)]
        gray_levels: Option<String>,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Steady-state relative permeability: one two-phase run per target S_w (states from the
    /// invasion sequence, or continued from the previous point) against a one-fluid run on the
    /// same voxels; points.csv, relperm.json, a Corey fit and its plot, each point's phases and
    /// convergence.
    Relperm {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Target wetting saturations: FROM:TO:STEP (e.g. 0.2:0.9:0.1) or a list; default: one
        /// point from the volume's fluid labels (2 wetting, 3 non-wetting).
        #[arg(long)]
        sw: Option<String>,
        #[command(flatten)]
        run: TwoPhaseArgs,
        /// Interfacial tension, for P_c in Pa (with the voxel size), e.g. 30mN/m.
        #[arg(long, default_value = "30mN/m")]
        sigma: String,
        /// Flow directions, each a curve: "all" (±x, ±y, ±z) or a list such as +x,-x; the
        /// drainage enters from the face the flow comes in through. Default: +--axis.
        #[arg(long)]
        directions: Option<String>,
        /// Also cut the sample into N slabs along --subvolume-axis (3: bottom, middle and top
        /// thirds) and run a curve on each.
        #[arg(long)]
        subvolumes: Option<usize>,
        #[arg(long, default_value = "z")]
        subvolume_axis: String,
        /// Where each point after the first starts: "previous" (the previous point's steady
        /// distribution, brought to the next S_w by invasion from its interfaces) or "fresh"
        /// (its own drainage state).
        #[arg(long, default_value = "fresh")]
        continuation: rockvox::analysis::relperm::Continuation,
        /// A three-phase image of the same sample (solid, wetting, non-wetting: a segmented CT)
        /// to compare with: one point at its S_w, from the --init state, then per-phase Dice,
        /// the pore sizes each fluid occupies in both, and a slice of both (compare_ct.*).
        #[arg(long)]
        compare_ct: Option<PathBuf>,
        /// Labels of the --compare-ct image where it has no fluid legend, e.g.
        /// 0=nonwetting,1=wetting,2=solid.
        #[arg(long)]
        compare_ct_labels: Option<String>,
        /// Save the running point's state this often (minutes; 0: never); finished points are
        /// kept as they finish. Both live in the output folder until the curve is written.
        #[arg(long, default_value_t = 10.0)]
        checkpoint_minutes: f64,
        /// Continue a killed curve from the progress in the output folder (finished points kept,
        /// the running one resumed bit for bit).
        #[arg(long)]
        resume: bool,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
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
    Porosity {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        #[arg(long)]
        json: bool,
    },
    /// Local thickness (maximal inscribed sphere radius covering each pore voxel), as a volume.
    Thickness {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Sub-voxel radii instead of whole voxels.
        #[arg(long)]
        exact: bool,
        /// Output volume (f32 radii in voxels).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Pore-size distribution (volume-weighted, from local thickness).
    Psd {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
        /// Local thickness radii: `exact` (sub-voxel, bins of half a voxel) or `integer` (one
        /// bin per radius).
        #[arg(long, value_enum, default_value = "exact")]
        radii: RadiiArg,
        /// CSV output (radius, fraction).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// PNG of the pore-size histogram.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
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
    /// Contact angle through the wetting fluid, degrees (0 water-wet … 180 oil-wet).
    #[arg(long, default_value_t = 45.0)]
    contact_angle: f64,
    /// Mixed wettability: angles drawn uniformly from MIN:MAX degrees (e.g. 8.6:104.2) instead
    /// of --contact-angle, per --wettability-per unit.
    #[arg(long)]
    contact_angle_range: Option<String>,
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
}

impl TwoPhaseArgs {
    /// The model's configuration and how a target S_w's state is made.
    fn resolve(&self) -> Result<(rockvox::lbm::two_phase::TwoPhaseConfig, rockvox::analysis::two_phase::InitMethod)> {
        let a = rockvox::units::parse_axis(&self.axis).map_err(|e| anyhow!("--axis: {e}"))?;
        let mut force = [0.0; 3];
        force[a] = self.force;
        let mixed = match &self.contact_angle_range {
            None => None,
            Some(r) => {
                let (lo, hi) = r.split_once(':').ok_or_else(|| anyhow!("--contact-angle-range {r}: write MIN:MAX in degrees, e.g. 8.6:104.2"))?;
                let p = |v: &str| v.trim().parse::<f64>().map_err(|_| anyhow!("--contact-angle-range {r}: '{v}' is not a number of degrees"));
                Some(rockvox::lbm::two_phase::MixedWettability { min_deg: p(lo)?, max_deg: p(hi)?, per: self.wettability_per, seed: self.seed })
            }
        };
        let cfg = rockvox::lbm::two_phase::TwoPhaseConfig {
            alpha: self.alpha,
            beta: self.beta,
            tau_w: self.tau_w,
            viscosity_ratio: self.viscosity_ratio,
            contact_angle_deg: self.contact_angle,
            mixed,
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
        let init = match self.init {
            InitArg::Invasion => rockvox::analysis::two_phase::InitMethod::Invasion(vec![rockvox::morphology::drainage::Face::min_of_axis(a)]),
            InitArg::Opening => rockvox::analysis::two_phase::InitMethod::Opening,
        };
        Ok((cfg, init))
    }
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
            return Some(PathBuf::from(v));
        }
    }
    None
}

pub fn main() -> Result<()> {
    let cli = Cli::parse();
    // One run per output at a time; the scene runner locks the folder it resolves itself.
    let _lock = match (&cli.cmd, output_arg()) {
        (Cmd::Run { .. }, _) | (_, None) => None,
        (_, Some(o)) => rockvox::io::atomic::OutputLock::acquire(&o)?,
    };
    match cli.cmd {
        Cmd::Info { file, read, json } => info(&file, &read, json),
        Cmd::Convert { input, output, read, crop, compression, slice, colormap, out_dataset } => {
            let mut vol = read.read(&input)?;
            if let Some(c) = crop {
                let b: CropBox = c.parse().map_err(|e: String| anyhow!("--crop: {e}"))?;
                vol = vol.crop(&b).map_err(|e| anyhow!("--crop: {e}"))?;
            }
            let png_slice = match slice {
                Some(s) => {
                    let (a, i) = s.split_once(':').ok_or_else(|| anyhow!("--slice '{s}' must be AXIS:INDEX, e.g. z:40"))?;
                    Some((a.parse::<Axis>().map_err(|e| anyhow!(e))?, i.parse::<usize>().map_err(|_| anyhow!("--slice index '{i}'"))?))
                }
                None => None,
            };
            vol.record(format!("convert {} -> {}", input.display(), output.display()));
            let opts = WriteOptions { tiff_compression: compression, dataset: out_dataset, png_slice, colormap };
            rockvox::progress::step("writing", || rockvox::io::write_volume(&output, &vol, &opts))?;
            Ok(())
        }
        Cmd::Generate { kind, output, voxel_size, json } => generate(kind, output, voxel_size, json),
        Cmd::Segment { input, output, dataset, crop, denoise, method, min_cluster, keep, remove_floating_solid, connectivity, truth, truth_labels, preview, core_crop, core_mask, json } => {
            use rockvox::segment::{score, segment, SegmentParams};
            let mut gray = ReadArgs { dataset, ..Default::default() }.read(&input)?;
            if let Some(c) = crop {
                let b: CropBox = c.parse().map_err(|e: String| anyhow!("--crop: {e}"))?;
                gray = gray.crop(&b).map_err(|e| anyhow!("--crop: {e}"))?;
            }
            let mut core = None;
            if core_crop {
                let c = rockvox::segment::detect_core(&gray).with_context(|| input.display().to_string())?;
                let b = rockvox::segment::core_box(&c, gray.shape());
                gray = gray.crop(&b).map_err(|e| anyhow!("core crop: {e}"))?;
                core = Some(serde_json::json!({ "core": c, "box": [b.x0, b.x1, b.y0, b.y1, b.z0, b.z1] }));
            }
            let mut mask = None;
            if core_mask {
                let c = rockvox::segment::detect_core(&gray).with_context(|| input.display().to_string())?;
                core = Some(serde_json::json!({ "core": c, "masked_outside_as_label": rockvox::segment::OUTSIDE_CORE }));
                mask = Some(c);
            }
            let params = SegmentParams {
                denoise: denoise.iter().map(|d| d.parse().map_err(|e: String| anyhow!("--denoise: {e}"))).collect::<Result<_>>()?,
                method: method.parse().map_err(|e: String| anyhow!("--method: {e}"))?,
                min_pore_cluster: min_cluster,
                keep: keep.parse().map_err(|e: String| anyhow!("--keep: {e}"))?,
                remove_floating_solid,
                connectivity: rockvox::morphology::Connectivity::from_count(connectivity).ok_or_else(|| anyhow!("--connectivity {connectivity}: use 6, 18 or 26"))?,
                core_mask: mask,
                ..Default::default()
            };
            let (labels, rep) = rockvox::progress::step("segmenting", || segment(&gray, &params)).with_context(|| input.display().to_string())?;
            let sc = match truth {
                Some(t) => {
                    let map = truth_labels.map(|m| m.parse::<LabelMap>()).transpose().map_err(|e| anyhow!("--truth-labels: {e}"))?;
                    let tv = read_volume(&t, &ReadOptions { labels: map, ..Default::default() })?;
                    Some(score(&labels, &tv).with_context(|| t.display().to_string())?)
                }
                None => None,
            };
            if let Some(dir) = &preview {
                std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
                for axis in [Axis::Z, Axis::X] {
                    let img = rockvox::segment::preview(&gray, &labels, axis)?;
                    let name = format!("preview_{}.png", format!("{axis:?}").to_lowercase());
                    rockvox::io::atomic::write_bytes(&dir.join(name), &rockvox::io::png_slice::png_bytes(&img))?;
                }
                rockvox::io::atomic::write_bytes(&dir.join("histogram.png"), &rockvox::segment::histogram_png(&gray, &rep.thresholds)?)?;
            }
            rockvox::io::write_volume(&output, &labels, &WriteOptions::default())?;
            let doc = serde_json::json!({ "segmentation": rep, "score": sc, "core_crop": core, "output": output.display().to_string() });
            if json {
                println!("{}", serde_json::to_string_pretty(&doc)?);
            } else {
                println!("thresholds {:?}; porosity {:.5} (connected along x {:.5}){}", rep.thresholds, rep.porosity_total, rep.porosity_connected[0], rep.saturation.map(|(w, n)| format!("; S_w {w:.4}, S_nw {n:.4}")).unwrap_or_default());
                if let Some(s) = sc {
                    println!("against truth: accuracy {:.5}, porosity error {:+.5}, Dice {:?}", s.accuracy, s.porosity_error, s.dice);
                }
                println!("wrote {}", output.display());
            }
            Ok(())
        }
        Cmd::Pack(args) => pack::pack(args),
        Cmd::Sim { what } => match what {
            SimCmd::Conductivity(args) => conductivity::conductivity(args),
            SimCmd::Forchheimer(args) => forchheimer::forchheimer(args),
            SimCmd::Fines(args) => fines::fines(args),
            SimCmd::Perm { file, read, axis, collision, tau, magic, tol, convergence, precision, fidelity, force, mirror, walls, max_steps, fields, checkpoint_minutes, resume, refine, gray, gray_levels, output, json } => {
                let opts = rockvox::lbm::permeability::PermOptions {
                    axis: Some(axis), collision: Some(collision), tau, magic, tol, convergence, precision, fidelity, force, mirror, walls, max_steps, check_interval: None, fields, bounce_back: None,
                };
                let gray = gray_image(gray.as_deref(), gray_levels.as_deref())?;
                sim_perm(&file, &read, &opts, checkpoint_minutes, resume, &refine, gray, &output, json)
            }
            SimCmd::Relperm { file, read, sw, run, sigma, directions, subvolumes, subvolume_axis, continuation, compare_ct, compare_ct_labels, checkpoint_minutes, resume, output, json } => {
                let (cfg, init) = run.resolve()?;
                let targets = match &sw {
                    Some(s) => Some(rockvox::analysis::relperm::parse_targets(s).map_err(|e| anyhow!("--sw {e}"))?),
                    None => None,
                };
                if compare_ct.is_some() && (sw.is_some() || directions.is_some() || subvolumes.is_some()) {
                    bail!("--compare-ct runs one point at the image's S_w: drop --sw, --directions and --subvolumes");
                }
                let compare = compare_ct.as_deref().map(|ct| (ct, compare_ct_labels.as_deref()));
                let sigma = rockvox::units::parse_tension(&sigma).map_err(|e| anyhow!("--sigma: {e}"))?;
                let dirs = match &directions {
                    Some(d) => rockvox::analysis::relperm::parse_directions(d).map_err(|e| anyhow!("--directions: {e}"))?,
                    None => vec![rockvox::analysis::relperm::Direction { axis: rockvox::units::parse_axis(&run.axis).map_err(|e| anyhow!("--axis: {e}"))?, positive: true }],
                };
                let sub = match subvolumes {
                    Some(n) => Some((n, rockvox::units::parse_axis(&subvolume_axis).map_err(|e| anyhow!("--subvolume-axis: {e}"))?)),
                    None => None,
                };
                if sub.is_some() && targets.is_none() {
                    bail!("--subvolumes needs --sw: the fluid labels of the whole volume are not a state of each slab");
                }
                let _ = init;
                let cp = (checkpoint_minutes > 0.0 || resume).then_some((checkpoint_minutes.max(0.0) * 60.0, resume));
                sim_relperm(&file, &read, targets, &run, &cfg, &dirs, sub, cp, continuation, compare, sigma, &output, json)
            }
            SimCmd::Color { file, read, sw, run, fields, checkpoint_minutes, resume, output, json } => {
                let (cfg, init) = run.resolve()?;
                let cp = (checkpoint_minutes > 0.0 || resume).then(|| rockvox::lbm::two_phase::ColorCheckpoint { path: output.join("checkpoint-color"), every_steps: None, every_s: checkpoint_minutes.max(0.01) * 60.0, resume });
                sim_color(&file, &read, sw, &init, &cfg, cp.as_ref(), &fields, &output, json)
            }
        },
        Cmd::Analyze { what } => match what {
            AnalyzeCmd::Velocity(args) => velocity::velocity(args),
            AnalyzeCmd::ContactAngle { file, read, sigma, periodic, output, json } => {
                let vol = read.read(&file)?;
                contact_angle::contact_angle(&file, &vol, sigma, [periodic; 3], output.as_deref(), json)
            }
            AnalyzeCmd::Porosity { file, read, json } => {
                let vol = read.read(&file)?;
                let mask = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
                let comps = rockvox::metrics::pore_components(&mask);
                let p = rockvox::metrics::porosity(&vol, &comps)?;
                if json {
                    println!("{}", serde_json::to_string_pretty(&p)?);
                } else {
                    println!("total porosity      {:.5}", p.total);
                    println!("connected x, y, z   {:.5}, {:.5}, {:.5}", p.connected[0], p.connected[1], p.connected[2]);
                    println!("face-connected      {:.5}", p.face_connected);
                    println!("pore clusters       {}", p.clusters);
                }
                Ok(())
            }
            AnalyzeCmd::Thickness { file, read, exact, output } => {
                let (vol, _, lt, _) = thickness_of(&file, &read, exact)?;
                let mut meta = vol.meta.clone();
                meta.legend = None;
                meta.provenance.operations.push(format!("local thickness ({} radii, voxels)", if exact { "exact" } else { "integer" }));
                rockvox::io::write_volume(&output, &Volume::new(rockvox::io::VoxelData::F32(lt), meta), &WriteOptions::default())?;
                println!("wrote {}", output.display());
                Ok(())
            }
            AnalyzeCmd::Psd { file, read, radii, output, plot, json } => {
                let (vol, pore, lt, radii) = thickness_of(&file, &read, radii == RadiiArg::Exact)?;
                let um = vol.meta.voxel_size.in_unit(rockvox::io::LengthUnit::Um).map(|v| v.x);
                let psd = rockvox::analysis::pore_size::pore_size_distribution(&lt, &pore, um, radii);
                if let Some(o) = &output {
                    let mut csv = String::from("radius_voxels,radius_um,volume_fraction\n");
                    for (i, r) in psd.radius_voxels.iter().enumerate() {
                        let ru = psd.radius_um.as_ref().map(|v| v[i].to_string()).unwrap_or_default();
                        csv += &format!("{r},{ru},{}\n", psd.volume_fraction[i]);
                    }
                    rockvox::io::atomic::write_bytes(o, csv.as_bytes())?;
                }
                if let Some(p) = &plot {
                    let w = psd.bin_width_voxels;
                    // Bars at the bin centres.
                    let (scale, xl) = match um {
                        Some(u) => (u, "local thickness radius (µm)"),
                        None => (1.0, "local thickness radius (voxels)"),
                    };
                    let x: Vec<f64> = psd.radius_voxels.iter().map(|r| (r + w / 2.0) * scale).collect();
                    let png = rockvox::plots::bars_png(&x, &psd.volume_fraction, &format!("Pore-size distribution (volume-weighted, {} radii)", psd.radii), xl, "fraction of pore volume per bin");
                    rockvox::io::atomic::write_bytes(p, &png)?;
                }
                if json {
                    println!("{}", serde_json::to_string_pretty(&psd)?);
                } else {
                    println!("mean radius {:.2} voxels, median {:.2} voxels{}", psd.mean_radius_voxels, psd.median_radius_voxels, um.map(|u| format!(" ({:.2} µm mean)", psd.mean_radius_voxels * u)).unwrap_or_default());
                }
                Ok(())
            }
            AnalyzeCmd::Drainage { file, read, method, free, cap } => capillary::drainage(&file, &read, method == DrainMethod::Sweep || free, free, &cap),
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
        Cmd::Bench { what: BenchCmd::Dem { grains, ratio, steps, json } } => {
            let mut rows = Vec::new();
            if !json {
                println!("{:>8} {:>6} {:>7} {:>8} {:>14} {:>6} {:>16} {:>8}", "grains", "ratio", "steps", "s", "grain-steps/s", "Z", "contact-steps/s", "rebuilds");
            }
            for &n in &grains {
                for &r in &ratio {
                    let t = rockvox::bench::dem_throughput(n, r, steps).map_err(anyhow::Error::msg)?;
                    if !json {
                        println!("{:>8} {:>6} {:>7} {:>8.2} {:>14.3e} {:>6.2} {:>16.3e} {:>8}", t.grains, t.size_ratio, t.steps, t.seconds, t.grain_steps_per_s, t.contacts_per_grain, t.contact_steps_per_s, t.list_rebuilds);
                    }
                    rows.push(t);
                }
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            }
            Ok(())
        }
        Cmd::Bench { what: BenchCmd::Morphology { size, input, labels, save_npy, reps, invasion_only, json } } => bench_morphology(size, input, labels, save_npy, reps, invasion_only, json),
        Cmd::Run { scene, output, print_default, json } => {
            if print_default {
                print!("{}", rockvox::scene::DEFAULT_SCENE);
                return Ok(());
            }
            let (text, origin, base) = match &scene {
                Some(p) => (
                    std::fs::read_to_string(p).map_err(|e| anyhow!("{}: {e}", p.display()))?,
                    p.display().to_string(),
                    p.parent().map(Path::to_path_buf).unwrap_or_default(),
                ),
                None => (rockvox::scene::DEFAULT_SCENE.to_string(), "default scene".to_string(), PathBuf::from(".")),
            };
            let sc = rockvox::scene::Scene::parse(&text, &origin)?;
            let t = std::time::Instant::now();
            let (report, folder) = rockvox::scene::run_scene(&sc, &base, output.as_deref())?;
            if json {
                println!("{}", serde_json::to_string_pretty(&serde_json::Value::Object(report.json.clone()))?);
            } else {
                println!("{}: report written to {} in {:.1} s", report.title, folder.join("report.html").display(), t.elapsed().as_secs_f64());
                if let Some(p) = report.json.get("porosity") {
                    println!("porosity {:.4} (connected along x {:.4})", p["total"].as_f64().unwrap_or(f64::NAN), p["connected"][0].as_f64().unwrap_or(f64::NAN));
                }
            }
            Ok(())
        }
    }
}

fn info(file: &Path, read: &ReadArgs, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let [nz, ny, nx] = vol.shape();
    let hist = rockvox::metrics::histogram(&vol.data, 64);
    let (lo, hi) = vol.data.min_max();
    let mut out = serde_json::json!({
        "file": file.display().to_string(),
        "shape_xyz": [nx, ny, nz],
        "sample_type": vol.data.sample_type(),
        "bytes": vol.data.len() * vol.data.sample_type().bytes(),
        "min": lo, "max": hi,
        "metadata": vol.meta,
        "histogram": hist,
    });
    let porosity = if vol.is_labels() {
        let mask = rockvox::metrics::pore_mask(&vol)?;
        let comps = rockvox::metrics::pore_components(&mask);
        let p = rockvox::metrics::porosity(&vol, &comps)?;
        out["porosity"] = serde_json::to_value(&p)?;
        Some(p)
    } else {
        None
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("file         {}", file.display());
    println!("shape        {nx} × {ny} × {nz} (x × y × z), {}", vol.data.sample_type());
    println!("voxel size   {}", vol.meta.voxel_size);
    println!("origin       {:?} {}", vol.meta.origin, vol.meta.voxel_size.unit);
    println!("range        {lo} – {hi}");
    if hist.non_finite > 0 {
        println!("non-finite   {} samples (NaN/Inf)", hist.non_finite);
    }
    match &vol.meta.legend {
        Some(l) => {
            let s: Vec<String> = l.0.iter().map(|(k, p)| format!("{k}={}", p.name())).collect();
            println!("legend       {}", s.join(", "));
        }
        None => println!("legend       none (gray volume{})", if matches!(vol.data, rockvox::io::VoxelData::U8(_)) { "; give --labels to read it as labels" } else { "" }),
    }
    if let Some(src) = &vol.meta.provenance.source {
        println!("source       {src}");
    }
    for op in &vol.meta.provenance.operations {
        println!("operation    {op}");
    }
    // A compact histogram: the most populated values for u8, else 8 coarse bins.
    if let rockvox::io::VoxelData::U8(_) = vol.data {
        let mut v: Vec<(usize, u64)> = hist.counts.iter().copied().enumerate().filter(|(_, c)| *c > 0).collect();
        v.sort_by_key(|&(_, c)| std::cmp::Reverse(c));
        let s: Vec<String> = v.iter().take(8).map(|(k, c)| format!("{k}: {c}")).collect();
        println!("values       {}{}", s.join(", "), if v.len() > 8 { format!(" (+{} more)", v.len() - 8) } else { String::new() });
    } else {
        let w = hist.counts.len() / 8;
        let s: Vec<String> = (0..8).map(|i| hist.counts[i * w..(i + 1) * w].iter().sum::<u64>().to_string()).collect();
        println!("histogram    8 bins over the range: {}", s.join(" "));
    }
    if let Some(p) = porosity {
        println!("porosity     {:.5} total; connected along x, y, z: {:.5}, {:.5}, {:.5}", p.total, p.connected[0], p.connected[1], p.connected[2]);
    }
    Ok(())
}

fn generate(kind: GenKind, output: Option<PathBuf>, voxel_size: Option<String>, json: bool) -> Result<()> {
    let vs = voxel_size_arg(&voxel_size)?;
    let output = output.ok_or_else(|| anyhow!("give the output file with -o FILE (e.g. -o pack.tif)"))?;
    let (vol, info) = match kind {
        GenKind::Ct { labels_file, labels, dataset, snr, blur, rings, beam_hardening, levels, out_dtype: dtype, seed } => {
            let read = ReadArgs { labels, dataset, ..Default::default() };
            let lv = read.read(&labels_file)?;
            let labels = lv.label_data().with_context(|| labels_file.display().to_string())?;
            let mut p = CtParams { snr, blur_sigma: blur, ring_amplitude: rings, beam_hardening, output: dtype, seed, ..Default::default() };
            if let Some(l) = levels {
                p.levels = l
                    .split(',')
                    .map(|kv| {
                        let (k, v) = kv.split_once('=').ok_or_else(|| anyhow!("--levels item '{kv}' must be LABEL=LEVEL"))?;
                        Ok((k.trim().parse::<u8>()?, v.trim().parse::<f32>()?))
                    })
                    .collect::<Result<_>>()?;
            }
            let g = rockvox::progress::step("making CT image", || synthetic_ct(labels, &p)).map_err(|e| anyhow!(e))?;
            let mut meta = lv.meta.clone();
            meta.legend = None;
            meta.provenance.operations.push(format!("synthetic-ct snr={snr} blur={blur} rings={rings} beam_hardening={beam_hardening} seed={seed}"));
            if let Some(vs) = vs {
                meta.voxel_size = vs;
            }
            (Volume::new(g, meta), None)
        }
        GenKind::DemPack { file, supersample } => {
            let um = match vs {
                Some(v) => v.metres().map(|m| m[0] * 1e6).ok_or_else(|| anyhow!("--voxel-size needs a physical unit for a DEM pack, e.g. 10um"))?,
                None => bail!("generate dem-pack needs --voxel-size (e.g. 10um)"),
            };
            let (rows, bx) = rockvox::io::sphere_list::read_csv(&file)?;
            let bx = bx.ok_or_else(|| anyhow!("{}: no '# box_mm' line; write snapshots with rockvox pack, or add '# box_mm X Y Z periodic 1 1 0'", file.display()))?;
            let (v, i) = rockvox::progress::step("voxelizing", || rockvox::generate::dem_pack::voxelize_pack(&rows, &bx, um, supersample)).map_err(|e| anyhow!("{}: {e}", file.display()))?;
            (v, Some(i))
        }
        other => {
            let spec = match other {
                GenKind::Slit { aperture, length, width } => GeneratorSpec::Slit { aperture, length, width, wall: 1 },
                GenKind::Duct { side, length } => GeneratorSpec::Duct { side, length, wall: 1 },
                GenKind::Tube { radius, length } => GeneratorSpec::Tube { radius: voxels(&radius, vs)?, length, wall: 1 },
                GenKind::SphereArray { lattice, cell, cells, radius, solid_fraction, supersample } => GeneratorSpec::SphereArray {
                    lattice,
                    cell,
                    cells: parse_xyz(&cells, "--cells")?,
                    radius: radius.map(|r| voxels(&r, vs)).transpose()?,
                    solid_fraction,
                    supersample,
                },
                GenKind::RandomPack { size, porosity, diameters, walled, seed, supersample } => GeneratorSpec::RandomPack {
                    size: parse_xyz(&size, "--size")?,
                    porosity,
                    diameters: parse_diameters(&diameters, vs)?,
                    periodic: !walled,
                    seed,
                    max_attempts: 20_000,
                    supersample,
                },
                GenKind::OverlappingSpheres { size, radius, porosity, seed } => {
                    GeneratorSpec::OverlappingSpheres { size: parse_xyz(&size, "--size")?, radius: voxels(&radius, vs)?, porosity, seed }
                }
                GenKind::Blobs { size, porosity, blobiness, non_periodic, seed } => {
                    GeneratorSpec::Blobs { size: parse_xyz(&size, "--size")?, porosity, blobiness, periodic: !non_periodic, seed }
                }
                GenKind::Ct { .. } | GenKind::DemPack { .. } => unreachable!(),
            };
            let (v, i) = rockvox::progress::step("generating", || spec.generate(vs.unwrap_or_default())).map_err(|e| anyhow!("generate {}: {e}", spec.name()))?;
            (v, Some(i))
        }
    };
    rockvox::progress::step("writing", || rockvox::io::write_volume(&output, &vol, &WriteOptions::default()))?;
    let [nz, ny, nx] = vol.shape();
    let porosity = if vol.is_labels() { Some(vol.porosity()?) } else { None };
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({
            "file": output.display().to_string(), "shape_xyz": [nx, ny, nz], "porosity": porosity, "generated": info,
        }))?);
    } else {
        print!("wrote {} ({nx} × {ny} × {nz}, {})", output.display(), vol.data.sample_type());
        if let Some(p) = porosity {
            print!(", porosity {p:.5}");
        }
        if let Some(a) = info.as_ref().and_then(|i| i.analytic_porosity) {
            print!(" (continuum {a:.5})");
        }
        println!();
    }
    Ok(())
}

/// The solid fraction of `--gray` by `--gray-levels`, with the file's name for messages.
fn gray_image(gray: Option<&Path>, levels: Option<&str>) -> Result<Option<(PathBuf, ndarray::Array3<f32>)>> {
    let (g, l) = match (gray, levels) {
        (None, None) => return Ok(None),
        (Some(g), Some(l)) => (g, l),
        (Some(_), None) => bail!("--gray needs --gray-levels PORE:SOLID, the gray levels of pure pore and pure solid (e.g. 40:200)"),
        (None, Some(_)) => bail!("--gray-levels needs --gray FILE, the gray image the labels came from"),
    };
    let (a, b) = l.split_once(':').ok_or_else(|| anyhow!("--gray-levels '{l}' must be PORE:SOLID, e.g. 40:200"))?;
    let p = |t: &str| t.trim().parse::<f64>().map_err(|_| anyhow!("--gray-levels '{l}': '{t}' is not a number"));
    let v = read_volume(g, &ReadOptions::default())?;
    // The macro expands for every voxel type, f32 among them.
    #[allow(clippy::unnecessary_cast)]
    let f = rockvox_io::with_data!(&v.data, a => a.mapv(|x| x as f32));
    let s = rockvox::analysis::resolution::solid_fraction(f.view(), p(a)?, p(b)?).map_err(|e| anyhow!("--gray-levels: {e}"))?;
    Ok(Some((g.to_path_buf(), s)))
}

#[allow(clippy::too_many_arguments)]
fn sim_perm(
    file: &Path,
    read: &ReadArgs,
    opts: &rockvox::lbm::permeability::PermOptions,
    checkpoint_minutes: f64,
    resume: bool,
    refine: &[usize],
    gray: Option<(PathBuf, ndarray::Array3<f32>)>,
    output: &Path,
    json: bool,
) -> Result<()> {
    rockvox::analysis::resolution::check_factors(refine).map_err(|e| anyhow!("--refine: {e}"))?;
    let axes = opts.axes()?;
    let cfg = opts.config()?;
    let vol = read.read(file)?;
    let mask = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    let voxel_m = rockvox::flow_output::voxel_metres(&vol.meta)?;
    if let Some((g, s)) = &gray {
        if s.dim() != mask.dim() {
            bail!("--gray {}: its shape {:?} (z, y, x) differs from {}'s {:?}; give the gray image the labels were segmented from", g.display(), s.dim(), file.display(), mask.dim());
        }
    }
    let created = !output.exists();
    std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder", output.display()))?;
    let result = sim_perm_into(output, file, &vol, &mask, voxel_m, &axes, cfg, opts, checkpoint_minutes, resume, refine, gray.as_ref().map(|g| &g.1), json);
    if result.is_err() && created {
        // Nothing partial: a folder this run made is removed when the run fails before writing.
        if std::fs::read_dir(output).map(|mut d| d.next().is_none()).unwrap_or(false) {
            let _ = std::fs::remove_dir(output);
        }
    }
    result
}

#[allow(clippy::too_many_arguments)]
fn sim_perm_into(
    output: &Path,
    file: &Path,
    vol: &Volume,
    mask: &ndarray::Array3<bool>,
    voxel_m: Option<f64>,
    axes: &[usize],
    mut cfg: rockvox::lbm::permeability::PermeabilityConfig,
    opts: &rockvox::lbm::permeability::PermOptions,
    checkpoint_minutes: f64,
    resume: bool,
    refine: &[usize],
    solid: Option<&ndarray::Array3<f32>>,
    json: bool,
) -> Result<()> {
    use rockvox::lbm::geometry::{PartialVolumeWalls, WallDistance};
    use rockvox::lbm::permeability::{permeability_tensor_with_walls, CheckpointConfig};
    if checkpoint_minutes > 0.0 || resume {
        cfg.checkpoint = Some(CheckpointConfig { path: output.join("checkpoint"), every_s: checkpoint_minutes.max(0.01) * 60.0, every_steps: None, resume });
    }
    let want_fields = !opts.fields.is_empty();
    cfg.node_flux = true;
    // Lateral walls (--walls) meet no solid voxel of the image across the edge, so they keep
    // halfway bounce-back with the image wrapping too.
    let periodic = [true; 3];
    let pv = solid.map(|s| PartialVolumeWalls::new(s.view(), periodic));
    let (res, fields) = rockvox::progress::step("simulating flow", || permeability_tensor_with_walls(mask, pv.as_ref().map(|w| w as &dyn WallDistance), axes, voxel_m, &cfg, want_fields))?;
    let throats = res.axes.last().and_then(|a| a.node_flux.as_ref().map(|f| (a.axis, f))).map(|(axis, f)| {
        let (nz, ny, nx) = mask.dim();
        let n = [nx, ny, nz];
        // Voxels of the mirrored domain map back onto the sample.
        let mut m = n;
        if res.config.mirror {
            m[axis] *= 2;
        }
        let back = move |i: usize| {
            let mut c = [i % m[0], (i / m[0]) % m[1], i / (m[0] * m[1])];
            if c[axis] >= n[axis] {
                c[axis] = 2 * n[axis] - 1 - c[axis];
            }
            (c[2] * n[1] + c[1]) * n[0] + c[0]
        };
        let periodic = if res.config.walls { let mut p = [false; 3]; p[axis] = true; p } else { [true; 3] };
        rockvox::analysis::resolution::throat_indicator(mask.view(), periodic, None, f.voxel.iter().zip(&f.u).map(|(&v, &u)| (back(v as usize), u)))
    });
    let mut written = Vec::new();
    if let Some(f) = &fields {
        let drive = res.axes.last().zip(res.config.force).map(|(a, force)| (a.axis, force));
        written = rockvox::flow_output::write_fields(output, f, &vol.meta, &opts.fields, drive, None)?;
    }
    let refinement = if refine.is_empty() {
        None
    } else {
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr()) && !json;
        let mut plain = cfg.clone();
        plain.checkpoint = None;
        plain.node_flux = false;
        // With gray walls the native run is not the halfway run the refinements extend, so the
        // study makes its own.
        let native = if solid.is_some() { None } else { Some(&res) };
        let st = rockvox::analysis::resolution::refinement_study(mask, axes[0], refine, voxel_m, &plain, native, solid.map(|s| (s.view(), periodic)), |r| {
            if tty {
                eprintln!("refined ×{}: k {:.5e} native voxel² ({} steps, {:.1} s)", r.factor, r.k_native_voxel2, r.steps, r.wall_time_s);
            }
        })?;
        Some(st)
    };
    let doc = serde_json::json!({ "input": file.display().to_string(), "voxel_size": vol.meta.voxel_size, "permeability": res, "throats": throats, "refinement": refinement, "field_files": written });
    rockvox::io::atomic::write_bytes(&output.join("permeability.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    // A finished run needs no checkpoint.
    for a in ["x", "y", "z"] {
        let _ = std::fs::remove_file(output.join(format!("checkpoint-{a}")));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    for a in &res.axes {
        let ax = ["x", "y", "z"][a.axis];
        match voxel_m {
            Some(_) => println!("k_{ax}{ax} = {:.4e} m² = {:.2} mD ({} steps, residual {:.1e}{}{}, {:.1} s, {:.0} MLUPS)", a.k.m2, a.k.millidarcy, a.steps, a.residual, if a.extrapolated { " of the extrapolated limit" } else { "" }, if a.converged { "" } else { ", NOT converged" }, a.wall_time_s, a.mlups),
            None => println!("k_{ax}{ax} = {:.5e} voxel² (no voxel size: give --voxel-size for physical units; {} steps)", a.k.lattice, a.steps),
        }
    }
    if let Some(t) = &throats {
        println!(
            "pore widths: median {} voxels by flux, {} by viscous resistance; under {} voxels: {:.1} % of the flux, {:.1} % of the resistance; {:.1} % of the flux through edge-only contacts",
            t.median_width, t.median_resistance_width, rockvox::analysis::resolution::NARROW_VOXELS, 100.0 * t.narrow_fraction, 100.0 * t.narrow_resistance_fraction, 100.0 * t.edge_contact_fraction
        );
        if let Some(w) = &t.warning {
            println!("warning: {w}");
        }
    }
    if let Some(st) = &refinement {
        println!("{:>7} {:>14} {:>8} {:>10} {:>9}", "refine", "k (voxel²)", "steps", "memory", "seconds");
        for r in &st.runs {
            println!("{:>6}× {:>14.6e} {:>8} {:>10} {:>9.1}", r.factor, r.k_native_voxel2, r.steps, rockvox_io::memory::human_bytes(r.memory_bytes), r.wall_time_s);
        }
        if let Some(e) = &st.extrapolation {
            println!(
                "extrapolated to zero voxel size: k = {:.6e} voxel²{} (order {:.2}, {}); between {:.6e} (order 1) and {:.6e} (order 2); the native k is {:+.1} % off it",
                e.k, st.k_extrapolated_m2.map(|m| format!(" = {:.2} mD", rockvox::units::m2_to_md(m))).unwrap_or_default(),
                e.order, match e.order_observed { Some(p) if (p - e.order).abs() < 1e-9 => "observed".to_string(), Some(p) => format!("observed {p:.2}, clamped"), None => "assumed: give two factors to observe it".into() },
                e.bracket[0], e.bracket[1], 100.0 * e.native_error.unwrap_or(f64::NAN)
            );
        }
    }
    let c = &res.config;
    println!(
        "{} τ {:.3}{}, porosity {:.4}, D_e {:.2} voxels; report in {}",
        c.operator.name().to_uppercase(), c.operator.tau(), if c.auto_tau { " (chosen from the geometry)" } else { "" },
        res.porosity_total, res.equivalent_diameter, output.join("permeability.json").display()
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn sim_relperm(
    file: &Path,
    read: &ReadArgs,
    targets: Option<Vec<f64>>,
    run: &TwoPhaseArgs,
    cfg: &rockvox::lbm::two_phase::TwoPhaseConfig,
    dirs: &[rockvox::analysis::relperm::Direction],
    sub: Option<(usize, usize)>,
    checkpoint: Option<(f64, bool)>,
    continuation: rockvox::analysis::relperm::Continuation,
    compare: Option<(&Path, Option<&str>)>,
    sigma: f64,
    output: &Path,
    json: bool,
) -> Result<()> {
    use rockvox::analysis::relperm::{curve_with, subvolumes, Curve, CurveCheckpoint, CurveOptions};
    use rockvox::analysis::two_phase::{initial_states, labelled_state, InitMethod, InitialState};
    cfg.check().map_err(|e| anyhow!("{e}"))?;
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    // With an image to compare, one point at its S_w.
    let compare = match compare {
        Some((ct, labels)) => Some(ct_state(file, &vol, &pore, read, ct, labels)?),
        None => None,
    };
    let targets = match &compare {
        Some((_, s_w, _)) => Some(vec![*s_w]),
        None => targets,
    };
    let fmag = cfg.force.iter().map(|f| f * f).sum::<f64>().sqrt();
    // The cases (sample or slab, direction) and their states first, so that bad input fails
    // before any simulation; one drainage per case serves all its targets.
    let pieces: Vec<(String, ndarray::Array3<bool>)> = match sub {
        Some((n, axis)) => subvolumes(&pore, n, axis)?,
        None => vec![(String::new(), pore.clone())],
    };
    type Case = (String, ndarray::Array3<bool>, rockvox::lbm::two_phase::TwoPhaseConfig, Vec<(Option<f64>, InitialState)>);
    let mut cases: Vec<Case> = Vec::new();
    for (pname, p) in &pieces {
        for d in dirs {
            let c = rockvox::lbm::two_phase::TwoPhaseConfig { force: d.force(fmag), ..cfg.clone() };
            let init = match run.init {
                InitArg::Invasion => InitMethod::Invasion(vec![d.inlet()]),
                InitArg::Opening => InitMethod::Opening,
            };
            let states: Vec<(Option<f64>, InitialState)> = match &targets {
                None => vec![(None, labelled_state(&vol, p).with_context(|| file.display().to_string())?)],
                Some(ts) => ts.iter().copied().map(Some).zip(initial_states(p, ts, &init, None)?).collect(),
            };
            let name = if pname.is_empty() { d.name() } else { format!("{pname}, {}", d.name()) };
            cases.push((name, p.clone(), c, states));
        }
    }
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let dir = rockvox::io::atomic::OutputDir::create(output)?;
    let voxel_m = vol.meta.voxel_size.metres().map(|m| m[0]);
    let t0 = std::time::Instant::now();
    let total: usize = cases.iter().map(|c| c.3.len()).sum();
    let many = cases.len() > 1;
    let mut curves: Vec<(String, Curve)> = Vec::new();
    let mut finished = 0usize;
    let mut checkpoints = Vec::new();
    for (k, (name, p, c, states)) in cases.iter().enumerate() {
        let cp = match checkpoint {
            Some((every_s, resume)) => {
                std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder for the checkpoints", output.display()))?;
                Some(CurveCheckpoint { dir: output.to_path_buf(), tag: if many { format!("-{k}") } else { String::new() }, every_s: if every_s > 0.0 { every_s } else { f64::INFINITY }, resume })
            }
            None => None,
        };
        let mut done = Vec::new();
        let file_name = if many { format!("points_{}.csv", name.replace([' ', ',', ':'], "_").replace('−', "-").replace('+', "p")) } else { "points.csv".into() };
        let opts = CurveOptions { checkpoint: cp.clone(), continuation, ..CurveOptions::new(voxel_m, sigma) };
        let cv = curve_with(p, states, c, &opts, |i, n, q| {
            done.push(q.clone());
            rockvox::io::atomic::write_bytes(&dir.path(&file_name), Curve::csv(&done).as_bytes())?;
            finished += 1;
            if tty {
                let left = t0.elapsed().as_secs_f64() / finished as f64 * (total - finished) as f64;
                eprintln!("{name} point {i}/{n}: S_w {:.4} k_rw {:.4} k_rn {:.4} ({} steps{}), ETA {:.0} s", q.s_w, q.k_rw, q.k_rn, q.steps, if q.converged { "" } else { ", NOT steady" }, left);
            }
            Ok(())
        })
        .with_context(|| format!("{}{}", file.display(), if many { format!(" ({name})") } else { String::new() }))?;
        if tty {
            eprintln!("{name} reference: k = {:.4e} voxel²{} ({} steps)", cv.reference.k_lattice, cv.k_md.map(|k| format!(" = {k:.1} mD")).unwrap_or_default(), cv.reference.steps);
        }
        checkpoints.extend(cp.map(|c| (c, states.len())));
        // Each point's phases and convergence, named after the case where there are several.
        let case = if many { format!("{}_", file_name.trim_start_matches("points_").trim_end_matches(".csv")) } else { String::new() };
        for (i, png) in cv.phase_slices.iter().enumerate() {
            if let Some(png) = png {
                rockvox::io::atomic::write_bytes(&dir.path(&format!("{case}point{}_phases.png", i + 1)), png)?;
            }
        }
        rockvox::io::atomic::write_bytes(&dir.path(&format!("{case}convergence.png")), &cv.convergence_figure())?;
        curves.push((name.clone(), cv));
    }
    let (_, c) = &curves[0];
    let comparison = match &compare {
        Some((ct_path, _, ct_nw)) => {
            let Some(sim_nw) = &c.last_nonwetting else { bail!("--compare-ct: the point came from a resumed curve's progress, so its fluids are gone; run it again without --resume") };
            let pore = &cases[0].1;
            let d2 = rockvox::analysis::pore_size::solid_distance2(pore);
            let lt = rockvox::morphology::thickness::local_thickness(pore.view(), &d2, rockvox::morphology::thickness::Radii::Exact, [false; 3]);
            let cmp = rockvox::analysis::two_phase::compare_states(pore, ct_nw, sim_nw, &lt, 12).with_context(|| ct_path.display().to_string())?;
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct.png"), &rockvox::analysis::two_phase::compare_slice_png(pore, ct_nw, sim_nw)?)?;
            let ct_line: Vec<(f64, f64)> = cmp.occupancy.iter().map(|b| ((b.diameter_lo + b.diameter_hi) / 2.0, b.nonwetting_ct)).collect();
            let sim_line: Vec<(f64, f64)> = cmp.occupancy.iter().map(|b| ((b.diameter_lo + b.diameter_hi) / 2.0, b.nonwetting_sim)).collect();
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct_occupancy.png"), &rockvox::plots::lines_png(&[("image", ct_line), ("simulation", sim_line)], "non-wetting fluid by pore size", "pore diameter, local thickness (voxels)", "share of the voxels non-wetting"))?;
            rockvox::io::atomic::write_bytes(&dir.path("compare_ct.json"), serde_json::to_string_pretty(&serde_json::json!({ "image": ct_path.display().to_string(), "comparison": cmp }))?.as_bytes())?;
            Some(cmp)
        }
        None => None,
    };
    if !many && c.corey.is_some() {
        rockvox::io::atomic::write_bytes(&dir.path("relperm.png"), &c.figure())?;
    }
    if many {
        // The curves overlaid: k_rw and k_rn of each case against S_w.
        let mut series = Vec::new();
        for (name, cv) in &curves {
            series.push((format!("k_rw {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rw)).collect::<Vec<_>>()));
            series.push((format!("k_rn {name}"), cv.points.iter().map(|q| (q.s_w, q.k_rn)).collect::<Vec<_>>()));
        }
        let refs: Vec<(&str, Vec<(f64, f64)>)> = series.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
        rockvox::io::atomic::write_bytes(&dir.path("relperm_cases.png"), &rockvox::plots::lines_png(&refs, "relative permeability by direction and sub-volume", "S_w", "k_r"))?;
    }
    let cases_json: Vec<serde_json::Value> = curves.iter().map(|(n, cv)| serde_json::json!({ "case": n, "reference": cv.reference, "k_md": cv.k_md, "points": cv.points, "corey": cv.corey })).collect();
    let doc = serde_json::json!({ "input": file.display().to_string(), "config": cfg, "reference": c.reference, "k_md": c.k_md, "points": c.points, "corey": c.corey, "cases": cases_json, "compare_ct": comparison });
    rockvox::io::atomic::write_bytes(&dir.path("relperm.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    dir.commit()?;
    // The curve is written: its progress is no longer needed.
    for (c, n) in &checkpoints {
        c.clear(*n);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("| {}S_w | k_rw | k_rn | P_c (lattice) | P_c (kPa) | Ca | steps | steady |\n|{}---|---|---|---|---|---|---|---|", if many { "case | " } else { "" }, if many { "---|" } else { "" });
        for (name, cv) in &curves {
            for p in &cv.points {
                println!(
                    "| {}{:.4} | {:.4} | {:.4} | {:.3e} | {} | {:.2e}{} | {} | {} |",
                    if many { format!("{name} | ") } else { String::new() }, p.s_w, p.k_rw, p.k_rn, p.p_c_lattice, p.p_c_pa.map(|v| format!("{:.3}", v / 1e3)).unwrap_or("—".into()), p.ca,
                    p.ca_status.as_ref().map(|s| format!(" ({s})")).unwrap_or_default(), p.steps, p.converged
                );
            }
        }
        if let Some(m) = &comparison {
            println!("against the image: S_w {:.4} (image {:.4}), Dice wetting {:.3}, non-wetting {:.3}, {:.1} % of the pore voxels agree", m.s_w_sim, m.s_w_ct, m.dice_wetting, m.dice_nonwetting, 100.0 * m.agreement);
        }
        println!("written to {}", output.display());
    }
    Ok(())
}

/// An image's non-wetting fluid for `sim relperm --compare-ct`: (path, S_w, mask on the input's
/// pore space).
type CtState = (PathBuf, f64, ndarray::Array3<bool>);

fn ct_state(input: &Path, vol: &Volume, pore: &ndarray::Array3<bool>, read: &ReadArgs, ct: &Path, labels: Option<&str>) -> Result<CtState> {
    let r = ReadArgs { labels: labels.map(str::to_string), ..read.clone() };
    let img = r.read(ct)?;
    if img.shape() != vol.shape() {
        bail!("{}: {:?} voxels, but {} is {:?}: the image to compare must be the same sample", ct.display(), img.shape(), input.display(), vol.shape());
    }
    let st = rockvox::analysis::two_phase::labelled_state(&img, pore).with_context(|| format!("{}: give its fluid labels with --compare-ct-labels, e.g. 0=nonwetting,1=wetting,2=solid", ct.display()))?;
    Ok((ct.to_path_buf(), st.s_w, st.nonwetting))
}

#[allow(clippy::too_many_arguments)]
fn sim_color(file: &Path, read: &ReadArgs, sw: Option<f64>, init: &rockvox::analysis::two_phase::InitMethod, cfg: &rockvox::lbm::two_phase::TwoPhaseConfig, cp: Option<&rockvox::lbm::two_phase::ColorCheckpoint>, fields: &[String], output: &Path, json: bool) -> Result<()> {
    use rockvox::analysis::two_phase::{initial_state, write_two_phase};
    for f in fields {
        if !["vti", "h5", "png"].contains(&f.as_str()) {
            bail!("--fields {f}: use vti, h5 or png");
        }
    }
    cfg.check().map_err(|e| anyhow!("{e}"))?;
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    let init = initial_state(&vol, &pore, sw, init, None).with_context(|| file.display().to_string())?;
    // Progress lines only on a terminal (as the spinners): pipes and logs get the one-line
    // summary or error, and checks.csv has every check.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    if tty {
        eprintln!("initial state: {}", init.method);
    }
    let dir = rockvox::io::atomic::OutputDir::create(output)?;
    let created = !output.exists();
    if cp.is_some() {
        std::fs::create_dir_all(output).with_context(|| format!("{}: cannot create the output folder", output.display()))?;
    }
    let r = rockvox::progress::step("two-phase flow", || {
        rockvox::lbm::two_phase::simulate_with(pore.view(), init.nonwetting.view(), cfg, cp, |c| {
            if tty && !json {
                eprintln!("step {:>7}  S_w {:.4}  q_w {:+.3e}  q_n {:+.3e}  P_c {:+.3e}  Ca {:.2e}  max|u| {:.2e}", c.step, c.s_w, c.q_w.iter().sum::<f64>(), c.q_n.iter().sum::<f64>(), c.p_c, c.ca, c.max_u);
            }
        })
    })
    .map_err(|e| {
        // Nothing partial: a folder this run made for its checkpoint goes when the run fails
        // before saving one (a saved checkpoint stays, to resume from).
        if created && std::fs::read_dir(output).map(|mut d| d.next().is_none()).unwrap_or(false) {
            let _ = std::fs::remove_dir(output);
        }
        anyhow!("{}: {e}", file.display())
    })?;
    let extra = serde_json::json!({ "input": file.display().to_string(), "voxel_size": vol.meta.voxel_size, "initial_state": init });
    let written = write_two_phase(&dir.path(""), &r, &vol.meta, fields, extra)?;
    dir.commit()?;
    // A finished run needs no checkpoint.
    if let Some(c) = cp {
        let _ = std::fs::remove_file(&c.path);
    }
    let last = r.checks.last().expect("at least one check");
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "two_phase": r, "initial_state": init, "field_files": written }))?);
    } else {
        println!(
            "S_w {:.4} (start {:.4}: {}), Ca {:.2e}, P_c {:.3e} (lattice), θ {:.1}° (φ_s {:.3}); {} steps{}, {:.1} s, {:.1} MLUPS; written to {}",
            last.s_w, init.s_w, init.method, last.ca, last.p_c, r.calibrated_angle_deg, r.phi_s, r.steps, if r.steady { ", steady" } else { ", NOT steady" }, r.seconds, r.mlups, output.display()
        );
        if let Some(c) = &r.ca_control {
            let fa = last.force.iter().map(|f| f * f).sum::<f64>().sqrt();
            if c.unreachable {
                println!("Ca target {:.2e} is below what this run resolves (the flow stopped scaling with the force: spurious currents or capillary-held fluid); kept force {fa:.3e}. Raise --ca, or lower --alpha to shrink the spurious currents", c.control.target);
            } else {
                println!("Ca target {:.2e}: {} at force {fa:.3e} after {} force changes", c.control.target, if (last.ca / c.control.target - 1.0).abs() < c.control.tolerance { "reached" } else { "NOT reached" }, c.updates);
            }
        }
    }
    Ok(())
}

fn bench_color(steps: u64, rock: Option<PathBuf>, rock_labels: &str, pack_size: usize, json: bool) -> Result<()> {
    use rockvox::bench::{color_mlups, stream_triad};
    let threads = rayon::current_num_threads();
    let bw = stream_triad(1 << 26, 5);
    eprintln!("STREAM-like triad: {bw:.1} GB/s ({threads} threads)");
    let spec = GeneratorSpec::OverlappingSpheres { size: [pack_size; 3], radius: 6.0, porosity: 0.4, seed: 1 };
    let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
    let pack = rockvox::metrics::pore_mask(&v)?;
    let (name, mask) = match &rock {
        Some(p) => {
            let map: LabelMap = rock_labels.parse().map_err(|e| anyhow!("--rock-labels: {e}"))?;
            let v = read_volume(p, &ReadOptions { labels: Some(map), ..Default::default() })?;
            (p.file_name().unwrap().to_string_lossy().into_owned(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::OverlappingSpheres { size: [160, 160, 160], radius: 8.0, porosity: 0.2, seed: 1 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            ("overlapping spheres 160³, φ 0.2".to_string(), rockvox::metrics::pore_mask(&v)?)
        }
    };
    let perc = |m: &ndarray::Array3<bool>| rockvox::morphology::percolating_mask(m.view(), 0, rockvox::morphology::Connectivity::Eighteen, [true; 3]);
    let (pack, mask) = (perc(&pack), perc(&mask));
    let pname = format!("overlapping spheres {pack_size}³, φ 0.4");
    use rockvox::lbm::color_gradient::Relaxation::{Mrt, Trt};
    let mut rows = Vec::new();
    for (case, m) in [(&pname, &pack), (&name, &mask)] {
        for rel in [Mrt, Trt] {
            rows.push(color_mlups::<f32>(case, m, steps, rel));
            rows.push(color_mlups::<f64>(case, m, steps, rel));
        }
    }
    let isa = format!("{:?}", rockvox::lbm::aa_solver::Isa::detect());
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"threads": threads, "isa": isa, "triad_gbs": bw, "timings": rows}))?);
        return Ok(());
    }
    println!("threads {threads}, kernel ISA {isa}, triad bandwidth {bw:.1} GB/s");
    println!("| case | operator | precision | pore nodes | MLUPS | B/update | GB/s | roofline MLUPS | fraction of roofline |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let roof = bw * 1e9 / r.bytes_per_update / 1e6;
        println!("| {} | {} | {} | {} | {:.1} | {:.0} | {:.1} | {:.0} | {:.0} % |", r.case, r.layout, r.precision, r.fluid_nodes, r.mlups, r.bytes_per_update, r.bandwidth_gbs, roof, 100.0 * r.mlups / roof);
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn bench_fines(rock: Option<PathBuf>, rock_labels: &str, voxel_size: &str, field: Option<PathBuf>, particles: usize, diameters: &[String], lengths: f64, json: bool) -> Result<()> {
    use rockvox::transport::deposition_sweep::{scale_to_darcy, sweep, SweepConfig};
    use rockvox::transport::fines_migration::{wall_distance, Medium, TrackConfig};
    let threads = rayon::current_num_threads();
    let ds = diameters.iter().map(|d| rockvox::units::parse_length_m(d).map_err(|e| anyhow!("--diameters '{d}': {e}"))).collect::<Result<Vec<f64>>>()?;
    let mut voxel_m = rockvox::units::parse_length_m(voxel_size).map_err(|e| anyhow!("--voxel-size: {e}"))?;
    let (name, pore) = match &rock {
        Some(p) => {
            let map: LabelMap = rock_labels.parse().map_err(|e| anyhow!("--rock-labels: {e}"))?;
            let v = read_volume(p, &ReadOptions { labels: Some(map), ..Default::default() })?;
            if let Some(m) = rockvox::flow_output::voxel_metres(&v.meta)? {
                voxel_m = m;
            }
            (p.file_name().unwrap().to_string_lossy().into_owned(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::OverlappingSpheres { size: [128; 3], radius: 8.0, porosity: 0.3, seed: 1 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            ("overlapping spheres 128³, φ 0.3".to_string(), rockvox::metrics::pore_mask(&v)?)
        }
    };
    let t = std::time::Instant::now();
    let (u, flow) = match &field {
        Some(f) => (rockvox::flow_output::read_velocity_field(f)?.velocity, serde_json::json!({"read": f.display().to_string(), "seconds": t.elapsed().as_secs_f64()})),
        None => {
            // `sim perm`'s defaults (τ chosen from the geometry) at a looser tolerance.
            let cfg = rockvox::lbm::permeability::PermOptions { tol: Some(1e-4), precision: Some(rockvox::lbm::permeability::Precision::F32), ..Default::default() }.config()?;
            let (r, f) = rockvox::progress::step("simulating flow", || rockvox::lbm::permeability::permeability_tensor(&pore, &[0], Some(voxel_m), &cfg, true))?;
            (f.expect("fields asked for").velocity, serde_json::json!({"steps": r.axes[0].steps, "mlups": r.axes[0].mlups, "seconds": t.elapsed().as_secs_f64()}))
        }
    };
    if u.dim() != pore.dim() {
        bail!("--field: its shape {:?} differs from the rock's {:?}", u.dim(), pore.dim());
    }
    let u = scale_to_darcy(u.view(), 0, 1e-4)?;
    let wd = wall_distance(pore.view(), voxel_m, [true; 3]);
    let medium = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m, periodic: [true; 3] };
    let phi = pore.iter().filter(|&&p| p).count() as f64 / pore.len() as f64;
    let grain = rockvox::transport::deposition_sweep::collector_diameter(&pore, voxel_m)?;
    let cfg = SweepConfig { diameters_m: ds, lengths, track: TrackConfig { particles, ..Default::default() }, ..Default::default() };
    let r = sweep(&medium, pore.view(), grain, &cfg)?;
    let rows: Vec<serde_json::Value> = r.points.iter().map(|p| serde_json::json!({
        "diameter_m": p.diameter_m, "particles": particles, "seconds": p.seconds, "particle_steps": p.particle_steps,
        "particle_steps_per_s": p.particle_steps as f64 / p.seconds, "steps_per_particle": p.particle_steps as f64 / particles as f64,
        "deposited_fraction": p.deposited_fraction, "timed_out": p.timed_out,
    })).collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"case": name, "shape": pore.dim(), "voxel_m": voxel_m, "threads": threads, "flow": flow, "lengths": lengths, "timings": rows}))?);
        return Ok(());
    }
    println!("{name}: {} voxels, φ {phi:.3}, voxel {:.3} µm, {threads} threads; flow field {:.1} s; passed after {lengths} sample lengths", pore.len(), voxel_m * 1e6, flow["seconds"].as_f64().unwrap_or(0.0));
    println!("| d_p (µm) | particles | s | particle-steps | particle-steps/s | steps/particle | deposited |");
    println!("|---|---|---|---|---|---|---|");
    for (p, row) in r.points.iter().zip(&rows) {
        println!("| {:.3} | {particles} | {:.2} | {:.3e} | {:.3e} | {:.0} | {:.1} % |", p.diameter_m * 1e6, p.seconds, p.particle_steps as f64, row["particle_steps_per_s"].as_f64().unwrap(), row["steps_per_particle"].as_f64().unwrap(), 100.0 * p.deposited_fraction);
    }
    Ok(())
}

fn bench_lbm(box_size: usize, steps: u64, rock: Option<PathBuf>, rock_labels: &str, converge: bool, json: bool) -> Result<()> {
    use rockvox::bench::{lbm_mlups, lbm_mlups_dense, stream_triad};
    let threads = rayon::current_num_threads();
    let bw = stream_triad(1 << 26, 5);
    eprintln!("STREAM-like triad: {bw:.1} GB/s ({threads} threads)");
    let mut rows = Vec::new();
    let boxm = ndarray::Array3::from_elem((box_size, box_size, box_size), true);
    rows.push(lbm_mlups::<f32>(&format!("empty box {box_size}³"), &boxm, steps));
    rows.push(lbm_mlups_dense::<f32>(&format!("empty box {box_size}³"), &boxm, steps));
    rows.push(lbm_mlups::<f64>(&format!("empty box {box_size}³"), &boxm, steps));
    rows.push(lbm_mlups_dense::<f64>(&format!("empty box {box_size}³"), &boxm, steps));
    drop(boxm);
    let (name, mask) = match &rock {
        Some(p) => {
            let map: LabelMap = rock_labels.parse().map_err(|e| anyhow!("--rock-labels: {e}"))?;
            let v = read_volume(p, &ReadOptions { labels: Some(map), ..Default::default() })?;
            (p.file_name().unwrap().to_string_lossy().into_owned(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::OverlappingSpheres { size: [200, 200, 200], radius: 8.0, porosity: 0.2, seed: 1 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            ("overlapping spheres 200³, φ 0.2".to_string(), rockvox::metrics::pore_mask(&v)?)
        }
    };
    // Time only the percolating pore space, as a permeability run stores it.
    let fluid = rockvox::morphology::percolating_mask(mask.view(), 0, rockvox::morphology::Connectivity::Eighteen, [true; 3]);
    rows.push(lbm_mlups::<f32>(&name, &fluid, steps));
    rows.push(lbm_mlups_dense::<f32>(&name, &fluid, steps));
    rows.push(lbm_mlups::<f64>(&name, &fluid, steps));
    let mut conv = None;
    if converge {
        // The settings `sim perm` uses by default (τ from the geometry).
        let cfg = rockvox::lbm::permeability::PermOptions::default().config()?;
        let t = std::time::Instant::now();
        let (r, _) = rockvox::lbm::permeability::permeability_tensor(&mask, &[0], None, &cfg, false)?;
        conv = Some(serde_json::json!({"case": name, "seconds_total": t.elapsed().as_secs_f64(), "tau": r.config.operator.tau(), "run": r.axes[0]}));
    }
    let isa = format!("{:?}", rockvox::lbm::aa_solver::Isa::detect());
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"threads": threads, "isa": isa, "triad_gbs": bw, "timings": rows, "converged_run": conv}))?);
        return Ok(());
    }
    println!("threads {threads}, kernel ISA {isa}, triad bandwidth {bw:.1} GB/s");
    println!("| case | layout | precision | fluid nodes | table rows that are runs | MLUPS | B/update | GB/s | roofline MLUPS | fraction of roofline |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let roof = bw * 1e9 / r.bytes_per_update / 1e6;
        let runs = r.run_fraction.map_or("—".to_string(), |f| format!("{:.0} %", 100.0 * f));
        println!("| {} | {} | {} | {} | {runs} | {:.1} | {:.0} | {:.1} | {:.0} | {:.0} % |", r.case, r.layout, r.precision, r.fluid_nodes, r.mlups, r.bytes_per_update, r.bandwidth_gbs, roof, 100.0 * r.mlups / roof);
    }
    if let Some(c) = conv {
        println!(
            "converged permeability of {}: {:.1} s total, {} steps, {:.1} MLUPS, TRT τ {:.3} (chosen from the geometry)",
            c["case"], c["seconds_total"].as_f64().unwrap_or(0.0), c["run"]["steps"], c["run"]["mlups"].as_f64().unwrap_or(0.0), c["tau"].as_f64().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

fn bench_morphology(size: usize, input: Option<PathBuf>, labels: Option<String>, save_npy: Option<PathBuf>, reps: usize, invasion_only: bool, json: bool) -> Result<()> {
    use rockvox::bench::time_op;
    use rockvox::morphology::{distance::squared_distance, drainage::Face, thickness::{local_thickness, Radii}};
    let (name, pore) = match input {
        Some(p) => {
            let read = ReadArgs { labels, ..Default::default() };
            let v = read.read(&p)?;
            (p.display().to_string(), rockvox::metrics::pore_mask(&v)?)
        }
        None => {
            let spec = GeneratorSpec::Blobs { size: [size; 3], porosity: 0.6, blobiness: 1.0, periodic: false, seed: 7 };
            let (v, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
            (format!("blobs {size}³, porosity 0.6"), rockvox::metrics::pore_mask(&v)?)
        }
    };
    if let Some(p) = save_npy {
        let v = Volume::new(rockvox::io::VoxelData::U8(pore.mapv(u8::from)), Default::default());
        rockvox::io::write_volume(&p, &v, &WriteOptions::default())?;
    }
    let solid = pore.mapv(|p| !p);
    let mut rows = Vec::new();
    let (t, d2) = time_op("edt (squared, exact)", reps, || squared_distance(solid.view(), [1.0; 3], [false; 3]));
    rows.push(t);
    if !invasion_only {
        bench_thickness_and_sweep(&pore, &solid, &d2, reps, &mut rows);
    }
    let (t, inv) = time_op("drainage invasion sequence from x- (from the distance map)", reps, || rockvox::morphology::invasion::drainage_sequence(pore.view(), &d2, &[Face::XMin], None));
    rows.push(t);
    eprintln!("invasion: {} steps that invade voxels", inv.nonempty_steps());
    drop(inv);
    let (t, _) = time_op("drainage invasion sequence from x-, trapping at x+ (from the distance map)", reps, || {
        let mut s = rockvox::morphology::invasion::drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
        s.trap(&[Face::XMax]);
        s
    });
    rows.push(t);
    let lt = local_thickness(pore.view(), &d2, Radii::Exact, [false; 3]);
    let (t, _) = time_op("imbibition invasion sequence from x-, trapping at x+ (from the exact local thickness)", reps, || {
        let mut s = rockvox::morphology::invasion::imbibition_sequence(pore.view(), &lt, &[Face::XMin], None);
        s.trap(&[Face::XMax]);
        s
    });
    rows.push(t);
    drop(lt);
    if !invasion_only {
        let (t, sk) = time_op("skeleton (Lee thinning)", reps.min(2), || rockvox::morphology::skeleton::skeletonize(pore.view()));
        rows.push(t);
        eprintln!("skeleton: {} voxels", sk.iter().filter(|&&v| v).count());
        let dist = d2.mapv(f32::sqrt);
        let (t, net) = time_op("pore network from the skeleton (bodies, throats)", reps, || rockvox::morphology::network::pore_network(&sk, &dist));
        rows.push(t);
        eprintln!("network: {} bodies, {} throats", net.bodies.len(), net.throats.len());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({"case": name, "threads": rayon::current_num_threads(), "timings": rows}))?);
        return Ok(());
    }
    println!("{name}, {} threads, best of {reps}", rayon::current_num_threads());
    println!("| operation | time (s) | peak RSS (MiB) |\n|---|---|---|");
    for r in rows {
        println!("| {} | {:.3} | {} |", r.op, r.seconds, r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or("—".into()));
    }
    Ok(())
}

fn bench_thickness_and_sweep(pore: &ndarray::Array3<bool>, solid: &ndarray::Array3<bool>, d2: &ndarray::Array3<f32>, reps: usize, rows: &mut Vec<rockvox::bench::OpTiming>) {
    use rockvox::bench::time_op;
    use rockvox::morphology::{distance::squared_distance, drainage::{drainage, Face}, thickness::{local_thickness, Radii}};
    let (t, _) = time_op("local thickness, integer radii (from the distance map)", reps, || local_thickness(pore.view(), d2, Radii::Integer, [false; 3]));
    rows.push(t);
    let (t, _) = time_op("local thickness, integer radii (distance map included)", reps, || {
        let d = squared_distance(solid.view(), [1.0; 3], [false; 3]);
        local_thickness(pore.view(), &d, Radii::Integer, [false; 3])
    });
    rows.push(t);
    let (t, _) = time_op("local thickness, exact radii (from the distance map)", reps, || local_thickness(pore.view(), d2, Radii::Exact, [false; 3]));
    rows.push(t);
    let (t, _) = time_op("drainage from x-, integer radii (distance map included)", reps, || {
        let d = squared_distance(solid.view(), [1.0; 3], [false; 3]);
        drainage(pore.view(), &d, &[Face::XMin])
    });
    rows.push(t);
}

fn bench_segment(size: usize, save_npy: Option<PathBuf>, reps: usize) -> Result<()> {
    use rockvox::bench::time_op;
    use rockvox::segment::{denoise::median, histogram, threshold::{multi_otsu, otsu}};
    let spec = GeneratorSpec::Blobs { size: [size; 3], porosity: 0.3, blobiness: 0.5, periodic: false, seed: 7 };
    let (t, _) = spec.generate(VoxelSize::default()).map_err(|e| anyhow!(e))?;
    let p = CtParams { snr: 8.0, blur_sigma: 0.8, seed: 1, output: SampleType::U16, ..Default::default() };
    let g = synthetic_ct(t.label_data()?, &p).map_err(|e| anyhow!(e))?;
    drop(t);
    let rockvox::io::VoxelData::U16(u) = g else { unreachable!() };
    if let Some(path) = save_npy {
        rockvox::io::write_volume(&path, &Volume::new(rockvox::io::VoxelData::U16(u.clone()), Default::default()), &WriteOptions::default())?;
    }
    // The pipeline keeps a u16 scan as u16 through the median and the thresholds.
    let a = u;
    let mut rows = Vec::new();
    let (r, _) = time_op("median, 3×3×3 cube (u16)", reps, || median(&a, 1));
    rows.push(r);
    let (r, thr) = time_op("Otsu (histogram of 256 bins included)", reps, || {
        let h = histogram(&a, 256).unwrap();
        h.upper_edge(otsu(&h).unwrap())
    });
    rows.push(r);
    let (r, _) = time_op("multi-Otsu, 3 classes (histogram included)", reps, || {
        let h = histogram(&a, 256).unwrap();
        multi_otsu(&h, 3).unwrap()
    });
    rows.push(r);
    let pore = a.mapv(|v| (v as f64) <= thr);
    drop(a);
    for (name, conn) in [("labelling, 6-connected", rockvox::morphology::Connectivity::Six), ("labelling, 26-connected", rockvox::morphology::Connectivity::TwentySix)] {
        let (r, c) = time_op(name, reps, || rockvox::morphology::label(pore.view(), conn, [false; 3]));
        eprintln!("{name}: {} components", c.count);
        rows.push(r);
    }
    println!("u16 CT {size}³ (blobs φ 0.3, SNR 8), {} threads", rayon::current_num_threads());
    println!("| operation | time (s) | peak RSS (MiB) |\n|---|---|---|");
    for r in rows {
        println!("| {} | {:.3} | {} |", r.op, r.seconds, r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or("—".into()));
    }
    Ok(())
}

fn analyze_fit(model: rockvox::analysis::fits::Model, a: &FitArgs) -> Result<()> {
    use rockvox::analysis::fits::{fit_relperm, read_points};
    let text = std::fs::read_to_string(&a.points).with_context(|| format!("reading {}", a.points.display()))?;
    let pts = read_points(&text).with_context(|| a.points.display().to_string())?;
    let mut fixed: Vec<(String, f64)> = Vec::new();
    for f in &a.fix {
        let (k, v) = f.split_once('=').ok_or_else(|| anyhow!("--fix {f}: write NAME=VALUE, e.g. s_wir=0.2"))?;
        let v: f64 = v.trim().parse().map_err(|_| anyhow!("--fix {f}: '{v}' is not a number"))?;
        fixed.push((k.trim().to_string(), v));
    }
    let fixed_ref: Vec<(&str, f64)> = fixed.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let fit = fit_relperm(model, &pts, &fixed_ref).with_context(|| a.points.display().to_string())?;
    if let Some(p) = &a.plot {
        // The fitted curves over the mobile range [S_wir, 1 − S_orw].
        let (lo, hi) = (fit.fit.params[0], 1.0 - fit.fit.params[1]);
        let curve: Vec<(f64, f64, f64)> = (0..=200).map(|i| {
            let s = lo + (hi - lo) * i as f64 / 200.0;
            let (w, n) = fit.eval(s);
            (s, w, n)
        }).collect();
        let png = rockvox::plots::relperm_png(&pts.iter().map(|p| (p.s_w, p.k_rw, p.k_rn)).collect::<Vec<_>>(), &curve, &format!("{model:?} fit"));
        rockvox::io::atomic::write_bytes(p, &png)?;
    }
    if a.json {
        let params: serde_json::Map<String, serde_json::Value> = fit.names.iter().enumerate().map(|(i, n)| (n.to_string(), serde_json::json!({ "value": fit.fit.params[i], "std_error": fit.fit.std_errors[i], "fixed": fit.fit.fixed[i] }))).collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "model": model, "params": params, "rms_residual": fit.fit.rms_residual, "points": pts.len(), "iterations": fit.fit.iterations, "converged": fit.fit.converged }))?);
    } else {
        println!("{model:?} fit of {} points: rms residual {:.3e}{}", pts.len(), fit.fit.rms_residual, if fit.fit.converged { "" } else { " (NOT converged)" });
        println!("| parameter | value | ± 1σ |\n|---|---|---|");
        for (i, n) in fit.names.iter().enumerate() {
            let e = if fit.fit.fixed[i] { "fixed".to_string() } else { format!("{:.4}", fit.fit.std_errors[i]) };
            println!("| {n} | {:.4} | {e} |", fit.fit.params[i]);
        }
    }
    Ok(())
}

fn analyze_skeleton(file: &Path, read: &ReadArgs, out: &Path, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    if !pore.iter().any(|&p| p) {
        bail!("{}: no pore voxel, nothing to skeletonize", file.display());
    }
    let (sp, unit) = rockvox::analysis::spacing_um(&vol);
    let net = rockvox::progress::step("skeleton and network", || rockvox::analysis::network::network(&pore, sp));
    let files = rockvox::io::atomic::OutputDir::create(out)?;
    let mut sk = Volume::labels(net.skeleton.mapv(|v| if v { 0u8 } else { 1u8 }), rockvox::io::Legend::default(), vol.meta.voxel_size);
    sk.meta.provenance = vol.meta.provenance.clone();
    sk.record("skeleton of the pore space (label 0), Lee-Kashyap-Chu thinning".to_string());
    rockvox::io::write_volume(&files.path("skeleton.tif"), &sk, &WriteOptions::default())?;
    files.write("bodies.csv", net.bodies_csv().as_bytes())?;
    files.write("throats.csv", net.throats_csv().as_bytes())?;
    files.write("network.json", serde_json::to_string_pretty(&net.report)?.as_bytes())?;
    let r = &net.report;
    files.write("body_sizes.png", &rockvox::plots::bars_png(&rockvox::plots::centres_of_upper_edges(&r.body_radius_um), &r.body_number_fraction, "Pore-body radius (maximal inscribed sphere)", &format!("radius ({unit})"), "fraction of bodies"))?;
    files.write("throat_sizes.png", &rockvox::plots::bars_png(&rockvox::plots::centres_of_upper_edges(&r.throat_radius_um), &r.throat_number_fraction, "Throat radius (narrowest along the branch)", &format!("radius ({unit})"), "fraction of throats"))?;
    let (zc, zf, over) = r.coordination_fractions();
    let zcap = over.map(|c| format!(" (last bar: {c} or more)")).unwrap_or_default();
    files.write("coordination.png", &rockvox::plots::bars_png(&zc, &zf, "Coordination number", &format!("throats per body{zcap}"), "fraction of bodies"))?;
    files.write("skeleton_overlay.png", &net.overlay_png(&pore, 3))?;
    files.commit()?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{} bodies, {} throats (+{} to faces), mean coordination {:.2}; mean body radius {:.2} {unit}, mean throat radius {:.2} {unit}; written to {}", r.bodies, r.throats, r.boundary_throats, r.mean_coordination, r.mean_body_radius_um, r.mean_throat_radius_um, out.display());
    }
    Ok(())
}

fn analyze_structure(file: &Path, read: &ReadArgs, max_lag: Option<usize>, out: Option<&Path>, json: bool) -> Result<()> {
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    if !pore.iter().any(|&p| p) || pore.iter().all(|&p| p) {
        bail!("{}: the volume is all one phase; structure metrics need both pore and solid", file.display());
    }
    let (sp, unit) = rockvox::analysis::spacing_um(&vol);
    let (nz, ny, nx) = pore.dim();
    let lag = max_lag.unwrap_or((nx.min(ny).min(nz) / 4).max(1));
    let st = rockvox::progress::step("structure metrics", || rockvox::analysis::structure::structure(&pore, sp, lag));
    if let Some(o) = out {
        let files = rockvox::io::atomic::OutputDir::create(o)?;
        files.write("structure.json", serde_json::to_string_pretty(&st)?.as_bytes())?;
        let mut csv = String::from("lag_voxels,s2_x,s2_y,s2_z,s2_mean\n");
        for (i, &l) in st.two_point_lag_voxels.iter().enumerate() {
            csv += &format!("{l},{},{},{},{}\n", st.two_point[0][i], st.two_point[1][i], st.two_point[2][i], st.two_point_mean[i]);
        }
        files.write("two_point.csv", csv.as_bytes())?;
        let mut csv = String::from("axis,slice,porosity\n");
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            for (i, v) in st.profile[a].iter().enumerate() {
                csv += &format!("{name},{i},{v}\n");
            }
        }
        files.write("profile.csv", csv.as_bytes())?;
        files.write("two_point.png", &rockvox::plots::lines_png(&st.two_point_series(), "Two-point correlation of the pore phase", &format!("lag ({unit})"), "S₂"))?;
        files.write("profile.png", &rockvox::plots::lines_png(&st.profile_series(), "Porosity profiles", &format!("position ({unit})"), "slice porosity"))?;
        files.commit()?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&st)?);
    } else {
        println!("porosity {:.5}; S (Crofton) {:.4e} {unit}² (faces {:.4e}); S_V {:.5} 1/{unit}; D_e {:.3} {unit}; M {:.4e} {unit}; Euler χ {} ({:.3e} per {unit}³)", st.porosity, st.surface_um2, st.surface_face_count_um2, st.specific_surface_per_um, st.equivalent_diameter_um, st.mean_curvature_integral_um, st.euler, st.euler_density_per_um3);
    }
    Ok(())
}

fn analyze_rev(a: &RevArgs, srev_first: bool) -> Result<()> {
    use rockvox::analysis::rev::{rev_study, RevOptions};
    let vol = a.read.read(&a.file)?;
    let (sp, unit) = rockvox::analysis::spacing_um(&vol);
    let (field, quantity) = match &a.field {
        None => (rockvox::metrics::pore_mask(&vol).with_context(|| a.file.display().to_string())?.mapv(|p| p as u8 as f32), "porosity".to_string()),
        Some(f) => {
            let fv = read_volume(f, &ReadOptions { dataset: a.field_dataset.clone(), ..Default::default() })?;
            if fv.shape() != vol.shape() {
                bail!("{}: the field is {:?} (z, y, x) but {} is {:?}; they must match", f.display(), fv.shape(), a.file.display(), vol.shape());
            }
            let arr = match fv.data {
                rockvox::io::VoxelData::F32(x) => x,
                rockvox::io::VoxelData::U16(x) => x.mapv(|v| v as f32),
                rockvox::io::VoxelData::U8(x) => x.mapv(|v| v as f32),
            };
            if let Some(((z, y, x), v)) = arr.indexed_iter().find(|(_, v)| !v.is_finite()) {
                bail!("{}: non-finite value {v} at voxel (x={x}, y={y}, z={z})", f.display());
            }
            (arr, format!("mean of {}", f.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default()))
        }
    };
    let o = RevOptions { diameters: a.diameters.clone(), window: if a.cube { rockvox::morphology::rev::Window::Cube } else { rockvox::morphology::rev::Window::Sphere }, per_axis: a.per_axis, threshold: a.threshold };
    let st = rockvox::progress::step("REV / sREV", || rev_study(field.view(), &o, sp[0])).map_err(|e| anyhow!("--diameters/--per-axis/--threshold: {e}"))?;
    if let Some(out) = &a.output {
        let files = rockvox::io::atomic::OutputDir::create(out)?;
        files.write("rev.csv", st.csv().as_bytes())?;
        files.write("rev.json", serde_json::to_string_pretty(&st)?.as_bytes())?;
        files.write("rev.png", &st.plot(&quantity, unit == "µm").0)?;
        files.commit()?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&st)?);
        return Ok(());
    }
    if srev_first {
        println!("| diameter ({unit}) | mean | std | std/mean | windows |\n|---|---|---|---|---|");
        for p in &st.srev {
            println!("| {:.1} | {:.5} | {:.5} | {:.4} | {} |", p.diameter_um, p.mean, p.std, if p.mean != 0.0 { p.std / p.mean.abs() } else { 0.0 }, p.windows);
        }
        match st.srev_diameter_um {
            Some(d) => println!("sREV: {d:.1} {unit} (std/mean < {})", st.threshold),
            None => println!("sREV not reached: std/mean stays ≥ {} up to the largest window; a larger sample is needed", st.threshold),
        }
    } else {
        println!("| diameter ({unit}) | {quantity} (centred window) |\n|---|---|");
        for p in &st.rev {
            println!("| {:.1} | {:.5} |", p.diameter_um, p.mean);
        }
    }
    Ok(())
}

/// Read a label volume and compute its local thickness (the shared part of `analyze thickness|psd`).
fn thickness_of(
    file: &Path,
    read: &ReadArgs,
    exact: bool,
) -> Result<(Volume, ndarray::Array3<bool>, ndarray::Array3<f32>, rockvox::morphology::thickness::Radii)> {
    let vol = read.read(file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| file.display().to_string())?;
    let d2 = rockvox::analysis::pore_size::solid_distance2(&pore);
    let radii = if exact { rockvox::morphology::thickness::Radii::Exact } else { rockvox::morphology::thickness::Radii::Integer };
    let lt = rockvox::progress::step("local thickness", || rockvox::analysis::pore_size::thickness(&pore, &d2, radii));
    Ok((vol, pore, lt, radii))
}
