//! `rockvox bench relperm`: the cost of a relative-permeability curve (docs/relperm.md, "Cost"):
//! a drainage curve on an overlapping-sphere pack, its steps and wall time per point against the
//! peer defaults, and optionally the same spheres at other resolutions beside it.

use anyhow::{anyhow, Result};
use clap::Args;
use rockvox::analysis::relperm::{curve_with, Continuation, CurveOptions};
use rockvox::analysis::two_phase::{initial_states, InitMethod};
use rockvox::lbm::two_phase::TwoPhaseConfig;

#[derive(Args)]
pub struct BenchRelpermArgs {
    /// Edge of the pack, voxels.
    #[arg(long, default_value_t = 128)]
    pub size: usize,
    /// Grain radius, voxels (at --size).
    #[arg(long, default_value_t = 8.0)]
    pub radius: f64,
    #[arg(long, default_value_t = 0.36)]
    pub porosity: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Target saturations (drainage: from wet to dry).
    #[arg(long, default_value = "0.9,0.8,0.7,0.6,0.5,0.4,0.3,0.2")]
    pub sw: String,
    #[arg(long, default_value_t = 45.0)]
    pub contact_angle: f64,
    #[arg(long, default_value_t = 1.0)]
    pub viscosity_ratio: f64,
    /// Body force along x, lattice units.
    #[arg(long, default_value_t = 2e-5)]
    pub force: f64,
    /// Step limit per point: the default lies above the 15 000–31 500 steps in which every point
    /// of the default 128³ curve is steady (docs/relperm.md), so the benchmark times a steady
    /// curve (29 minutes on two cores at ~81 pore-MLUPS in a quiet hour, 48 at ~49 in a noisy
    /// one).
    #[arg(long, default_value_t = 40000)]
    pub max_steps: u64,
    #[arg(long, default_value_t = 500)]
    pub check_interval: u64,
    #[arg(long, default_value_t = 1e-3)]
    pub tol: f64,
    #[arg(long, default_value = "f32")]
    pub precision: rockvox::lbm::permeability::Precision,
    #[arg(long, default_value = "fresh")]
    pub continuation: Continuation,
    /// Resolutions to run, as factors of --size: the same spheres voxelized at each (e.g. 1,0.5
    /// for the accuracy/cost trade). The force scales as 1/factor², so each resolution runs at
    /// the same capillary number (u ∝ F k/ν and k in voxels² scales as the factor²).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub scales: Vec<f64>,
    #[arg(long)]
    pub json: bool,
}

/// A JSON number, NaN where serde wrote a non-finite value as null.
fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The peer's default steps per point (its steady test never fires, so every point runs to it).
const PEER_STEPS: [f64; 2] = [1e5, 1e6];

pub fn bench_relperm(a: BenchRelpermArgs) -> Result<()> {
    let targets = rockvox::analysis::relperm::parse_targets(&a.sw).map_err(|e| anyhow!("--sw {e}"))?;
    let (_, spheres) = rockvox::generate::porous_media::overlapping_spheres([a.size; 3], a.radius, a.porosity, a.seed).map_err(|e| anyhow!(e))?;
    let scales = a.scales.clone();
    for &s in &scales {
        let n = a.size as f64 * s;
        if !(s > 0.0 && s <= 1.0) || (n - n.round()).abs() > 1e-9 || n < 4.0 {
            anyhow::bail!("--scales {s}: each factor must lie in (0, 1] and give a whole edge of at least 4 voxels ({} × {s} = {n}), so the box holds the same periodic spheres", a.size);
        }
    }
    let cfg = TwoPhaseConfig {
        contact_angle_deg: a.contact_angle,
        viscosity_ratio: a.viscosity_ratio,
        force: [a.force, 0.0, 0.0],
        periodic: [true; 3],
        max_steps: a.max_steps,
        check_interval: a.check_interval,
        tol: a.tol,
        precision: a.precision,
        convergence: rockvox::lbm::permeability::Convergence::Extrapolated,
        ..Default::default()
    };
    cfg.check().map_err(|e| anyhow!("{e}"))?;
    let threads = rayon::current_num_threads();
    let mut runs = Vec::new();
    for &s in &scales {
        let n = ((a.size as f64) * s).round() as usize;
        let cfg = TwoPhaseConfig { force: [a.force / (s * s), 0.0, 0.0], ..cfg.clone() };
        let scaled: Vec<_> = spheres.iter().map(|sp| rockvox::generate::voxelize::Sphere { centre: sp.centre.map(|c| c * s), radius: sp.radius * s }).collect();
        let pore = rockvox::generate::voxelize::spheres_mask([n; 3], &scaled, [true; 3]).mapv(|solid| !solid);
        let nodes = pore.iter().filter(|&&p| p).count();
        let phi = nodes as f64 / pore.len() as f64;
        let t0 = std::time::Instant::now();
        let states: Vec<_> = targets.iter().copied().map(Some).zip(initial_states(&pore, &targets, &InitMethod::drainage(rockvox::morphology::drainage::Face::XMin, false), None)?).collect();
        let opts = CurveOptions { continuation: a.continuation, ..CurveOptions::new(None, 0.03) };
        let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let c = curve_with(&pore, &states, &cfg, &opts, |i, k, p| {
            if tty {
                eprintln!("{n}³ point {i}/{k}: S_w {:.3} k_rw {:.4} k_rn {:.4}, {} steps, {:.0} s{}", p.s_w, p.k_rw, p.k_rn, p.steps, p.seconds, if p.converged { "" } else { ", not steady" });
            }
            Ok(())
        })?;
        let wall = t0.elapsed().as_secs_f64();
        let steps: u64 = c.points.iter().map(|p| p.steps).sum();
        let run_s: f64 = c.points.iter().map(|p| p.seconds).sum();
        let mlups = nodes as f64 * steps as f64 / run_s.max(1e-9) / 1e6;
        let per_step = run_s / steps.max(1) as f64;
        runs.push(serde_json::json!({
            "edge": n, "grain_radius": a.radius * s, "force": a.force / (s * s), "porosity": phi, "pore_nodes": nodes, "threads": threads,
            "wall_s": wall, "points_s": run_s, "reference_steps": c.reference.steps, "mlups": mlups,
            "steady_points": c.points.iter().filter(|p| p.converged).count(), "steps": steps,
            "peer_curve_hours": PEER_STEPS.map(|k| k * per_step * targets.len() as f64 / 3600.0),
            "points": c.points,
        }));
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "config": cfg, "continuation": a.continuation, "runs": runs }))?);
        return Ok(());
    }
    println!("{} points, θ {}°, M {}, force {:.1e}, tolerance {:e}, ≤ {} steps a point, {:?}, {threads} threads", targets.len(), a.contact_angle, a.viscosity_ratio, a.force, a.tol, a.max_steps, a.precision);
    for r in &runs {
        println!(
            "\n{}³ pack (grain radius {}, force {:.1e}, φ {:.3}, {} pore nodes): {:.0} s wall ({:.0} s in the points, {:.1} MLUPS), {} of {} points steady; at the peer's 10⁵–10⁶ steps a point the curve would take {:.2}–{:.1} h",
            r["edge"], r["grain_radius"], num(&r["force"]), r["porosity"].as_f64().unwrap(), r["pore_nodes"], r["wall_s"].as_f64().unwrap(), r["points_s"].as_f64().unwrap(), r["mlups"].as_f64().unwrap(),
            r["steady_points"], targets.len(), r["peer_curve_hours"][0].as_f64().unwrap(), r["peer_curve_hours"][1].as_f64().unwrap()
        );
        println!("| target S_w | S_w | k_rw | k_rn | Ca | steps | s | steady |\n|---|---|---|---|---|---|---|---|");
        for p in r["points"].as_array().unwrap() {
            println!(
                "| {:.2} | {:.3} | {:.4} | {:.4} | {:.2e} | {} | {:.0} | {} |",
                p["target_s_w"].as_f64().unwrap_or(f64::NAN), num(&p["s_w"]), num(&p["k_rw"]), num(&p["k_rn"]), num(&p["ca"]), p["steps"], num(&p["seconds"]), p["converged"]
            );
        }
    }
    if runs.len() == 2 {
        println!("\n| target S_w | Δk_rw (second − first) | Δk_rn |\n|---|---|---|");
        let (f, h) = (runs[0]["points"].as_array().unwrap(), runs[1]["points"].as_array().unwrap());
        for (p, q) in f.iter().zip(h) {
            println!("| {:.2} | {:+.4} | {:+.4} |", p["target_s_w"].as_f64().unwrap_or(f64::NAN), num(&q["k_rw"]) - num(&p["k_rw"]), num(&q["k_rn"]) - num(&p["k_rn"]));
        }
    }
    Ok(())
}
