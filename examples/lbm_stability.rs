//! Stability at the extremes (docs/lbm.md): τ from 0.505 to 5 and body forces up to Mach 0.3 on a
//! square duct (a = 16), TRT and BGK. Each run either converges, or stops with the divergence
//! message at the check interval where it happened. Run: `cargo run --release --example lbm_stability`.

use rockvox::generate::channels;
use rockvox::lbm::collision::Operator;
use rockvox::lbm::permeability::{permeability_tensor, PermeabilityConfig, Precision};

fn main() {
    let l = channels::square_duct(16, 2, 1);
    let pore = l.mapv(|v| v == 0);
    println!("| operator | τ | force | outcome | steps or stop | max Mach | k/a² (area) |\n|---|---|---|---|---|---|---|");
    for tau in [0.505, 0.51, 0.55, 1.0, 2.0, 5.0] {
        for force in [1e-6, 1e-4, 1e-3, 1e-2] {
            for (name, op) in [("TRT", Operator::Trt { tau, magic: 3.0 / 16.0 }), ("BGK", Operator::Bgk { tau })] {
                let cfg = PermeabilityConfig { operator: op, precision: Precision::F32, tol: 1e-6, force: Some(force), max_steps: 100_000, ..Default::default() };
                match permeability_tensor(&pore, &[0], None, &cfg, false) {
                    Ok((r, _)) => {
                        let a = &r.axes[0];
                        let k = a.k_column[0] * 18.0 * 18.0 / 256.0 / 256.0;
                        println!("| {name} | {tau} | {force:.0e} | {} | {} | {:.3} | {k:.6} |", if a.converged { "converged" } else { "step cap" }, a.steps, a.max_mach);
                    }
                    Err(e) => {
                        let m = e.to_string();
                        let short = if m.contains("Mach") { "stopped: Mach limit" } else if m.contains("NaN") { "stopped: NaN" } else { "error" };
                        let at = m.split("by step ").nth(1).and_then(|s| s.split(|c: char| !c.is_ascii_digit()).next()).unwrap_or("?");
                        println!("| {name} | {tau} | {force:.0e} | {short} | {at} | — | — |");
                    }
                }
            }
        }
    }
}
