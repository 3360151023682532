//! `rockvox sim fines`: Monte Carlo migration and deposition of fines through the pore space's
//! flow field, swept over particle diameter, against the Rajagopalan–Tien correlation.

use super::ReadArgs;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use rockvox::transport::deposition_sweep::{collector_diameter, geometric_diameters, scale_to_darcy, sweep_with_progress, SweepConfig};
use rockvox::transport::fines_migration::{wall_distance, Medium, TrackConfig};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
pub struct FinesArgs {
    pub file: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Particle diameters FROM:TO with units, spaced geometrically (e.g. 0.001um:100um).
    #[arg(long, default_value = "0.01um:10um")]
    pub diameters: String,
    /// How many diameters.
    #[arg(long, default_value_t = 9)]
    pub count: usize,
    #[arg(long, default_value_t = 10_000)]
    pub particles: usize,
    /// Superficial (Darcy) velocity the flow field is scaled to, m/s.
    #[arg(long, default_value_t = 1e-4)]
    pub darcy_velocity: f64,
    /// Particle density, kg/m³.
    #[arg(long, default_value_t = 2650.0)]
    pub particle_density: f64,
    /// Hamaker constant, J.
    #[arg(long, default_value_t = 1e-20)]
    pub hamaker: f64,
    /// Distance along the flow after which a particle counts as passed, in sample lengths.
    #[arg(long, default_value_t = 10.0)]
    pub lengths: f64,
    /// Flow axis: x, y or z (gravity is along −z).
    #[arg(long, default_value = "x")]
    pub axis: String,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A flow field computed on this volume by another solver (or `sim perm --fields h5`): a folder
    /// of ux/uy/uz .h5 or .tif volumes, or one .h5 file with those datasets, in any velocity unit
    /// (it is scaled to --darcy-velocity). Default: a creeping-flow run of this LBM.
    #[arg(long)]
    pub field: Option<PathBuf>,
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

fn diameters(s: &str, n: usize) -> Result<Vec<f64>> {
    let (a, b) = s.split_once(':').ok_or_else(|| anyhow!("--diameters '{s}' must be FROM:TO with units, e.g. 0.01um:10um"))?;
    let p = |t: &str| rockvox::units::parse_length_m(t).map_err(|e| anyhow!("--diameters '{s}': {e}"));
    let (a, b) = (p(a)?, p(b)?);
    if !(a > 0.0 && b >= a) || n == 0 {
        bail!("--diameters {s} must be positive and ascending, with --count at least 1");
    }
    Ok(geometric_diameters(a, b, n))
}

pub fn fines(args: FinesArgs) -> Result<()> {
    let ds = diameters(&args.diameters, args.count)?;
    let axis = rockvox::units::parse_axis(&args.axis).map_err(|e| anyhow!("--axis: {e}"))?;
    if args.particles == 0 || !(args.lengths > 0.0) {
        bail!("--particles ({}) and --lengths ({}) must be positive", args.particles, args.lengths);
    }
    if !(args.darcy_velocity > 0.0) {
        bail!("--darcy-velocity {} must be positive (m/s)", args.darcy_velocity);
    }
    let vol = args.read.read(&args.file)?;
    let voxel_m = rockvox::flow_output::voxel_metres(&vol.meta)?
        .ok_or_else(|| anyhow!("{}: no voxel size; fines need physical lengths: give --voxel-size (e.g. 5um)", args.file.display()))?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| args.file.display().to_string())?;
    let tty = std::io::stderr().is_terminal() && !args.json;
    // The flow field: another solver's, or one creeping-flow run of this LBM.
    let raw = match &args.field {
        Some(f) => {
            let field = rockvox::flow_output::read_velocity_field(f)?;
            if field.velocity.dim() != pore.dim() {
                bail!("{}: the field's shape {:?} (z, y, x) differs from {}'s {:?}; give the field computed on this volume", f.display(), field.velocity.dim(), args.file.display(), pore.dim());
            }
            field.velocity
        }
        None => {
            // `sim perm`'s defaults (TRT, τ chosen from the geometry, extrapolated convergence).
            let cfg = rockvox::lbm::permeability::PermOptions::default().config()?;
            let (_, fields) = rockvox::progress::step("simulating flow", || rockvox::lbm::permeability::permeability_tensor(&pore, &[axis], Some(voxel_m), &cfg, true))
                .with_context(|| args.file.display().to_string())?;
            fields.expect("fields asked for").velocity
        }
    };
    let velocity = scale_to_darcy(raw.view(), axis, args.darcy_velocity).with_context(|| args.field.as_ref().unwrap_or(&args.file).display().to_string())?;
    let wd = wall_distance(pore.view(), voxel_m, [true; 3]);
    let medium = Medium { velocity: velocity.view(), wall_distance: wd.view(), voxel_m, periodic: [true; 3] };
    let grain = collector_diameter(&pore, voxel_m).with_context(|| args.file.display().to_string())?;
    let cfg = SweepConfig {
        diameters_m: ds,
        particle_density_kg_m3: args.particle_density,
        hamaker_j: args.hamaker,
        darcy_velocity_m_s: args.darcy_velocity,
        lengths: args.lengths,
        track: TrackConfig { particles: args.particles, flow_axis: axis, seed: args.seed, ..Default::default() },
        ..Default::default()
    };
    let dir = rockvox::io::atomic::OutputDir::create(&args.output)?;
    let s = sweep_with_progress(&medium, pore.view(), grain, &cfg, &mut |i, n, p| {
        if tty {
            eprintln!("{i}/{n}: d_p {:.3e} m: λ {} (correlation {:.3e}) 1/m, {:.1} % deposited, {:.1} s", p.diameter_m, p.lambda_mc_per_m.map_or("—".into(), |l| format!("{l:.3e}")), p.correlation.lambda_per_m, 100.0 * p.deposited_fraction, p.seconds);
        }
    })
    .with_context(|| args.file.display().to_string())?;
    let doc = serde_json::json!({
        "input": args.file.display().to_string(), "field": args.field.as_ref().map(|f| f.display().to_string()), "voxel_m": voxel_m, "config": cfg, "fines": s,
    });
    dir.write("fines.csv", s.csv().as_bytes())?;
    dir.write("fines.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    for (name, png) in s.figures() {
        dir.write(name, &png)?;
    }
    dir.commit()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{:>12} {:>12} {:>12} {:>10}", "d_p (µm)", "λ MC (1/m)", "λ R–T (1/m)", "deposited");
    for p in &s.points {
        println!("{:>12.4} {:>12} {:>12.4e} {:>9.1}%", p.diameter_m * 1e6, p.lambda_mc_per_m.map_or("—".into(), |v| format!("{v:.4e}")), p.correlation.lambda_per_m, 100.0 * p.deposited_fraction);
    }
    if let Some(d) = s.minimum_deposition_diameter_m {
        println!("least deposition at d_p = {:.4} µm (correlation: {:.4} µm)", d * 1e6, s.minimum_correlation_diameter_m.unwrap_or(f64::NAN) * 1e6);
    }
    println!("wrote {}", args.output.display());
    Ok(())
}
