//! `rockvox sim fines`: Monte Carlo migration and deposition of fines through the pore space's
//! flow field, swept over particle diameter, against the Rajagopalan–Tien correlation.

use super::ReadArgs;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use rockvox::transport::fines_migration::{deposition_rate, track, wall_distance, Fate, Fluid, Medium, Particle, TrackConfig};
use rockvox::transport::rajagopalan_tien::{deposition, Bed};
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
    Ok((0..n).map(|i| if n == 1 { a } else { a * (b / a).powf(i as f64 / (n - 1) as f64) }).collect())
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
    let dir = rockvox::io::atomic::OutputDir::create(&args.output)?;
    let tty = std::io::stderr().is_terminal() && !args.json;
    // The flow field: one creeping-flow run, scaled to the Darcy velocity (Stokes flow is linear).
    let cfg = rockvox::lbm::permeability::PermeabilityConfig::default();
    let (res, fields) = rockvox::progress::step("simulating flow", || rockvox::lbm::permeability::permeability_tensor(&pore, &[axis], Some(voxel_m), &cfg, true))
        .with_context(|| args.file.display().to_string())?;
    let fields = fields.expect("fields asked for");
    let v_lat = res.axes[0].darcy_velocity[axis];
    let scale = (args.darcy_velocity / v_lat) as f32;
    let velocity = fields.velocity.mapv(|u| [u[0] * scale, u[1] * scale, u[2] * scale]);
    let wd = wall_distance(pore.view(), voxel_m, [true; 3]);
    let medium = Medium { velocity: velocity.view(), wall_distance: wd.view(), voxel_m, periodic: [true; 3] };
    let fluid = Fluid::default();
    let (nz, ny, nx) = pore.dim();
    let length = [nx, ny, nz][axis] as f64 * voxel_m;
    let grain = res.equivalent_diameter * voxel_m;
    let bed = Bed { porosity: res.porosity_total, grain_diameter_m: grain, velocity_m_s: args.darcy_velocity, hamaker_j: args.hamaker, gravity_m_s2: 9.81 };
    let tc = TrackConfig { particles: args.particles, flow_axis: axis, max_distance_m: Some(args.lengths * length), seed: args.seed, ..Default::default() };
    let mut rows = Vec::new();
    let mut csv = String::from("diameter_m,lambda_mc_per_m,lambda_mc_stderr_per_m,lambda_correlation_per_m,deposited_fraction,mean_distance_m,timed_out,seconds\n");
    let mut cdfs = Vec::new();
    for (i, &d) in ds.iter().enumerate() {
        let t0 = std::time::Instant::now();
        let p = Particle { diameter_m: d, density_kg_m3: args.particle_density };
        let out = track(&medium, &p, &fluid, &tc).with_context(|| args.file.display().to_string())?;
        let lam = deposition_rate(&out, axis);
        let corr = deposition(&bed, &p, &fluid);
        let dep: Vec<f64> = out.iter().filter(|o| o.fate == Fate::Deposited).map(|o| o.distance(axis).max(0.0)).collect();
        let frac = dep.len() as f64 / out.len() as f64;
        let mean = out.iter().map(|o| o.distance(axis).max(0.0)).sum::<f64>() / out.len() as f64;
        let timed = out.iter().filter(|o| o.fate == Fate::TimedOut).count();
        let secs = t0.elapsed().as_secs_f64();
        csv += &format!("{d},{},{},{},{frac},{mean},{timed},{secs}\n", lam.map_or(String::new(), |l| l.0.to_string()), lam.map_or(String::new(), |l| l.1.to_string()), corr.lambda_per_m);
        // The CDF of the migration distance of all particles (passed ones at the limit).
        let mut all: Vec<f64> = out.iter().map(|o| o.distance(axis).max(0.0) * 1e3).collect();
        all.sort_by(f64::total_cmp);
        let cdf: Vec<(f64, f64)> = (0..=50).map(|k| {
            let idx = ((all.len() - 1) as f64 * k as f64 / 50.0) as usize;
            (all[idx], k as f64 / 50.0)
        }).collect();
        cdfs.push((format!("{:.3} µm", d * 1e6), cdf));
        if tty {
            eprintln!("{}/{}: d_p {:.3e} m: λ {} (correlation {:.3e}) 1/m, {:.1} % deposited, {:.1} s", i + 1, ds.len(), d, lam.map_or("—".into(), |l| format!("{:.3e}", l.0)), corr.lambda_per_m, 100.0 * frac, secs);
        }
        rows.push(serde_json::json!({"diameter_m": d, "lambda_mc_per_m": lam.map(|l| l.0), "lambda_mc_stderr_per_m": lam.map(|l| l.1), "correlation": corr, "deposited_fraction": frac, "mean_distance_m": mean, "timed_out": timed, "seconds": secs}));
    }
    let min = rows.iter().filter_map(|r| Some((r["diameter_m"].as_f64()?, r["lambda_mc_per_m"].as_f64()?))).min_by(|a, b| a.1.total_cmp(&b.1));
    let doc = serde_json::json!({
        "input": args.file.display().to_string(), "voxel_m": voxel_m, "porosity": res.porosity_total, "grain_diameter_m": grain,
        "darcy_velocity_m_s": args.darcy_velocity, "fluid": fluid, "tracking": tc, "hamaker_j": args.hamaker,
        "minimum_deposition_diameter_m": min.map(|m| m.0), "points": rows,
    });
    let lg = |v: f64| v.log10();
    let mc: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((lg(r["diameter_m"].as_f64()? * 1e6), lg(r["lambda_mc_per_m"].as_f64()?)))).collect();
    let co: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((lg(r["diameter_m"].as_f64()? * 1e6), lg(r["correlation"]["lambda_per_m"].as_f64()?)))).collect();
    dir.write("fines.csv", csv.as_bytes())?;
    dir.write("fines.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    dir.write("lambda_diameter.png", &rockvox::plots::lines_png(&[("Monte Carlo", mc), ("Rajagopalan–Tien (seed eq. 7.13)", co)], "Deposition rate against particle diameter", "log10 d_p (µm)", "log10 λ (1/m)"))?;
    let refs: Vec<(&str, Vec<(f64, f64)>)> = cdfs.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    dir.write("migration_cdf.png", &rockvox::plots::lines_png(&refs, "Migration distance", "distance along the flow (mm)", "fraction of particles"))?;
    dir.commit()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{:>12} {:>12} {:>12} {:>10}", "d_p (µm)", "λ MC (1/m)", "λ R–T (1/m)", "deposited");
    for r in &rows {
        println!("{:>12.4} {:>12} {:>12.4e} {:>9.1}%", r["diameter_m"].as_f64().unwrap() * 1e6, r["lambda_mc_per_m"].as_f64().map_or("—".into(), |v| format!("{v:.4e}")), r["correlation"]["lambda_per_m"].as_f64().unwrap(), 100.0 * r["deposited_fraction"].as_f64().unwrap());
    }
    if let Some((d, l)) = min {
        println!("least deposition at d_p = {:.4} µm (λ {l:.4e} 1/m)", d * 1e6);
    }
    println!("wrote {}", args.output.display());
    Ok(())
}
