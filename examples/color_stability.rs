//! Stability and spurious currents of the colour-gradient model (docs/color.md): one parameter at
//! a time around the defaults on a sphere pack, in f32 and f64, and static drops at rest across
//! α and M.
//!
//! `cargo run --release --example color_stability [extremes|map]`: `map` crosses M 0.1/1/10 with
//! force 10⁻⁶…10⁻³ (Ca ~10⁻⁵…10⁻²) and θ 0°/90°/180°, then α 0.001/0.05 and β 0.3/1.0 at the
//! corners of M and force, each in f32 and f64.
use ndarray::Array3;
use rockvox::generate::GeneratorSpec;
use rockvox::io::VoxelSize;
use rockvox::lbm::permeability::Precision;
use rockvox::lbm::two_phase::{simulate, TwoPhaseConfig};

fn main() {
    let spec = GeneratorSpec::OverlappingSpheres { size: [48, 48, 48], radius: 5.0, porosity: 0.4, seed: 2 };
    let (v, _) = spec.generate(VoxelSize::default()).unwrap();
    let pore = rockvox::metrics::pore_mask(&v).unwrap();
    let pore = rockvox::morphology::percolating_mask(pore.view(), 0, rockvox::morphology::Connectivity::Eighteen, [true; 3]);
    let nw = Array3::from_shape_fn(pore.dim(), |(_, _, x)| x < 24);
    let base = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], max_steps: 3000, check_interval: 250, tol: 0.0, contact_angle_deg: 45.0, ..Default::default() };
    let mut cases: Vec<(String, TwoPhaseConfig)> = Vec::new();
    let extremes = std::env::args().nth(1).as_deref() == Some("extremes");
    let map = std::env::args().nth(1).as_deref() == Some("map");
    if map {
        for m in [0.1, 1.0, 10.0] {
            for f in [1e-6, 1e-5, 1e-4, 1e-3] {
                for t in [0.0, 90.0, 180.0] {
                    cases.push((format!("M {m}, force {f:e}, θ {t}°"), TwoPhaseConfig { viscosity_ratio: m, force: [f, 0.0, 0.0], contact_angle_deg: t, ..base.clone() }));
                }
            }
        }
        for m in [0.1, 10.0] {
            for f in [1e-6, 1e-3] {
                for (a, b) in [(0.001, 0.95), (0.05, 0.95), (0.005, 0.3), (0.005, 1.0)] {
                    cases.push((format!("M {m}, force {f:e}, α {a}, β {b}"), TwoPhaseConfig { viscosity_ratio: m, force: [f, 0.0, 0.0], alpha: a, beta: b, ..base.clone() }));
                }
            }
        }
    }
    if extremes {
        for f in [3e-3, 1e-2, 3e-2, 1e-1] {
            cases.push((format!("force {f:e}"), TwoPhaseConfig { force: [f, 0.0, 0.0], ..base.clone() }));
        }
        for (t, m) in [(0.51, 0.1), (0.55, 0.1), (1.0, 30.0), (1.0, 0.03)] {
            cases.push((format!("τ_w {t}, M {m}"), TwoPhaseConfig { tau_w: t, viscosity_ratio: m, ..base.clone() }));
        }
        cases.push(("α 0.09".into(), TwoPhaseConfig { alpha: 0.09, ..base.clone() }));
        cases.push(("α 0.05, θ 0°".into(), TwoPhaseConfig { alpha: 0.05, contact_angle_deg: 0.0, ..base.clone() }));
        cases.push(("α 0.05, τ_w 0.55, M 0.1".into(), TwoPhaseConfig { alpha: 0.05, tau_w: 0.55, viscosity_ratio: 0.1, ..base.clone() }));
    }
    let one_at_a_time = !(extremes || map);
    for m in if !one_at_a_time { vec![] } else { vec![0.1, 0.3, 1.0, 3.0, 10.0] } {
        cases.push((format!("M {m}"), TwoPhaseConfig { viscosity_ratio: m, ..base.clone() }));
    }
    for f in if !one_at_a_time { vec![] } else { vec![1e-6, 1e-5, 1e-4, 1e-3] } {
        cases.push((format!("force {f:e}"), TwoPhaseConfig { force: [f, 0.0, 0.0], ..base.clone() }));
    }
    for t in if !one_at_a_time { vec![] } else { vec![0.0, 45.0, 90.0, 135.0, 180.0] } {
        cases.push((format!("θ {t}°"), TwoPhaseConfig { contact_angle_deg: t, ..base.clone() }));
    }
    for a in if !one_at_a_time { vec![] } else { vec![0.001, 0.005, 0.02, 0.05] } {
        cases.push((format!("α {a}"), TwoPhaseConfig { alpha: a, ..base.clone() }));
    }
    for b in if !one_at_a_time { vec![] } else { vec![0.3, 0.7, 0.95, 1.0] } {
        cases.push((format!("β {b}"), TwoPhaseConfig { beta: b, ..base.clone() }));
    }
    for t in if !one_at_a_time { vec![] } else { vec![0.52, 0.55, 0.6] } {
        cases.push((format!("τ_w {t}"), TwoPhaseConfig { tau_w: t, ..base.clone() }));
    }
    println!("| case | precision | outcome | max |u| | Ca | S_w drift | seconds |");
    println!("|---|---|---|---|---|---|---|");
    for (name, cfg) in &cases {
        for precision in [Precision::F32, Precision::F64] {
            let cfg = TwoPhaseConfig { precision, ..cfg.clone() };
            let t = std::time::Instant::now();
            let p = if precision == Precision::F32 { "f32" } else { "f64" };
            match simulate(pore.view(), nw.view(), &cfg, |_| {}) {
                Ok(r) => {
                    let (c0, c1) = (r.checks.first().unwrap(), r.checks.last().unwrap());
                    println!("| {name} | {p} | stable, {} steps | {:.2e} | {:.1e} | {:.1e} | {:.1} |", r.steps, c1.max_u, c1.ca, c1.s_w - c0.s_w, t.elapsed().as_secs_f64());
                }
                Err(e) => println!("| {name} | {p} | {e} | — | — | — | {:.1} |", t.elapsed().as_secs_f64()),
            }
        }
    }
    if !one_at_a_time {
        return;
    }
    // Spurious currents: a static 2D drop (R 12) at rest, max |u| after 4000 steps.
    println!("\n| α | M | max |u| at rest | Δp |");
    println!("|---|---|---|---|");
    let n = 48;
    let fluid = Array3::from_elem((2, n, n), true);
    let drop = Array3::from_shape_fn((2, n, n), |(_, y, x)| ((x as f64 + 0.5 - 24.0).powi(2) + (y as f64 + 0.5 - 24.0).powi(2)).sqrt() < 12.0);
    for a in [0.001, 0.005, 0.02] {
        for m in [0.1, 1.0, 10.0] {
            let cfg = TwoPhaseConfig { alpha: a, viscosity_ratio: m, max_steps: 4000, check_interval: 4000, tol: 0.0, ..Default::default() };
            match simulate(fluid.view(), drop.view(), &cfg, |_| {}) {
                Ok(r) => {
                    let c = r.checks.last().unwrap();
                    println!("| {a} | {m} | {:.2e} | {:.3e} |", c.max_u, c.p_c);
                }
                Err(e) => println!("| {a} | {m} | {e} | — |"),
            }
        }
    }
}
