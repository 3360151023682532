//! `rockvox sim forchheimer`: non-Darcy flow of a pore space, β from single-phase runs at rising
//! Reynolds number; points.csv, forchheimer.json and the seed's three plots.

use super::ReadArgs;
use anyhow::{anyhow, Context, Result};
use clap::Args;
use rockvox::flow_output::{forchheimer_csv, forchheimer_figures};
use rockvox::lbm::forchheimer::{forchheimer_with_progress, ForchheimerConfig, ForchheimerOptions};
use rockvox::lbm::permeability::Precision;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Args)]
pub struct ForchheimerArgs {
    pub file: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
    /// The first and last target Reynolds numbers, Re = ρ D_e |v| / μ with D_e = 6(1 − φ)V/S
    /// and v the superficial velocity; the runs are spaced geometrically between them.
    #[arg(long, default_value = "0.01:100")]
    pub re: String,
    #[arg(long, default_value_t = 12)]
    pub points: usize,
    /// x, y or z.
    #[arg(long, default_value = "x")]
    pub axis: String,
    /// trt, mrt or bgk.
    #[arg(long, default_value = "trt")]
    pub collision: String,
    /// One relaxation time for every run (default: the largest that keeps the last target's
    /// peak Mach number at 0.07, from a pilot run; see docs/flow.md).
    #[arg(long)]
    pub tau: Option<f64>,
    #[arg(long, default_value = "f64")]
    pub precision: Precision,
    /// Convergence tolerance of each run.
    #[arg(long, default_value_t = 1e-6)]
    pub tol: f64,
    /// Peak Mach number that ends the sweep.
    #[arg(long, default_value_t = 0.1)]
    pub mach: f64,
    #[arg(long, default_value_t = 200_000)]
    pub max_steps: u64,
    /// Mirror the sample along the flow axis (a non-periodic sample).
    #[arg(long)]
    pub mirror: bool,
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

impl ForchheimerArgs {
    pub fn config(&self) -> Result<ForchheimerConfig> {
        let o = ForchheimerOptions {
            re: Some(self.re.clone()),
            points: Some(self.points),
            axis: Some(self.axis.clone()),
            collision: Some(self.collision.clone()),
            tau: self.tau,
            precision: Some(self.precision),
            tol: Some(self.tol),
            mach: Some(self.mach),
            max_steps: Some(self.max_steps),
            mirror: self.mirror,
        };
        o.config().map_err(|e| anyhow!("--{e}"))
    }
}

pub fn forchheimer(args: ForchheimerArgs) -> Result<()> {
    let cfg = args.config()?;
    let vol = args.read.read(&args.file)?;
    let pore = rockvox::metrics::pore_mask(&vol).with_context(|| args.file.display().to_string())?;
    let voxel_m = rockvox::flow_output::voxel_metres(&vol.meta)?;
    let dir = rockvox::io::atomic::OutputDir::create(&args.output)?;
    let tty = std::io::stderr().is_terminal() && !args.json;
    let r = forchheimer_with_progress(&pore, None, voxel_m, &cfg, &mut |i, n, p| {
        if tty {
            eprintln!("run {i}/{n}: Re {:.3}, k_app {:.5e} voxel² ({} steps, Mach {:.3}, {:.1} s)", p.reynolds, p.k_apparent, p.steps, p.max_mach, p.wall_time_s);
        }
    })
    .with_context(|| args.file.display().to_string())?;
    let de = r.equivalent_diameter;
    let doc = serde_json::json!({
        "input": args.file.display().to_string(),
        "voxel_size": vol.meta.voxel_size,
        "equivalent_diameter_m": voxel_m.map(|d| de * d),
        "beta_per_m": r.beta_per_m,
        "k": r.k,
        "forchheimer": r,
    });
    dir.write("points.csv", forchheimer_csv(&r.points, de, voxel_m).as_bytes())?;
    dir.write("forchheimer.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    for (name, png) in forchheimer_figures(&r) {
        dir.write(name, &png)?;
    }
    dir.commit()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{:>9} {:>7} {:>12} {:>9} {:>8} {:>7} {:>9} {:>7}", "Re", "τ", "k_app/D_e²", "k/k₀", "E", "Mach", "Δρ/ρ", "steps");
    for p in &r.points {
        println!("{:>9.4} {:>7.4} {:>12.5e} {:>9.5} {:>8.4} {:>7.3} {:>9.1e} {:>7}{}", p.reynolds, p.tau, p.k_apparent_over_de2, p.k_ratio, p.non_darcy, p.max_mach, p.density_variation, p.steps, if p.fitted { "" } else { "  (not fitted)" });
    }
    match &r.fit {
        Some(f) => {
            let phys = match (r.k, r.beta_per_m) {
                (Some(k), Some(b)) => format!("; k = {:.4e} m² ({:.1} mD), β = {:.4e} 1/m", k.m2, k.millidarcy, b),
                _ => " (no voxel size: give --voxel-size for physical units)".into(),
            };
            println!("β = {:.4e} ± {:.1e} per voxel, k = {:.5e} voxel², β√k = {:.4}, R² {:.4} over {} runs{phys}", f.beta, f.beta_stderr, f.k, f.beta_sqrt_k, f.r2, f.points);
        }
        None => println!("no fit: fewer than 3 usable runs"),
    }
    if let Some(o) = r.onset_reynolds {
        println!("k_app 1 % below the first run's at Re {o:.3}");
    }
    if let Some(s) = &r.stopped {
        println!("the sweep stopped early: {s}");
    }
    println!("D_e {:.3} voxels, porosity {:.4}, {:.1} s; wrote {}", de, r.porosity, r.wall_time_s, args.output.display());
    Ok(())
}
