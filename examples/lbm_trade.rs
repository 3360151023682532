//! The accuracy/cost trade of the permeability solver (docs/lbm.md): error against resolution,
//! collision operator, tolerance and precision, each with steps, time and memory; and the steps to
//! convergence against τ. Geometry: simple-cubic spheres at solid fraction 0.216 against Zick &
//! Homsy (1982), K = 7.442. Run: `cargo run --release --example lbm_trade > trade.md`.

use rockvox::generate::sphere_array::{sphere_array, Lattice, SphereSize};
use rockvox::lbm::collision::Operator;
use rockvox::lbm::permeability::{permeability_tensor, PermeabilityConfig, Precision};

const C: f64 = 0.216;
const K: f64 = 7.442;

struct Row {
    k: f64,
    err: f64,
    steps: u64,
    secs: f64,
    mib: f64,
    conv: bool,
}

fn run(r0: f64, op: Operator, prec: Precision, tol: f64) -> Row {
    let cell = (r0 * (4.0 * std::f64::consts::PI / (3.0 * C)).cbrt()).round() as usize;
    let (l, r) = sphere_array(Lattice::Sc, cell, [1, 1, 1], SphereSize::SolidFraction(C)).unwrap();
    let cfg = PermeabilityConfig { operator: op, precision: prec, tol, max_steps: 300_000, ..Default::default() };
    let (res, _) = permeability_tensor(&l.mapv(|v| v == 0), &[0], None, &cfg, false).unwrap();
    let a = &res.axes[0];
    let k = a.k_column[0] / (r * r);
    Row { k, err: k / (2.0 / (9.0 * C * K)) - 1.0, steps: a.steps, secs: a.wall_time_s, mib: a.memory_bytes as f64 / 1048576.0, conv: a.converged }
}

fn trt(tau: f64) -> Operator {
    Operator::Trt { tau, magic: 3.0 / 16.0 }
}

fn main() {
    println!("### Resolution (TRT τ = 1.5, f32, tol 1e-5)\n");
    println!("| sphere radius | k/a² | error vs Z&H | steps | time (s) | memory (MiB) |\n|---|---|---|---|---|---|");
    for r0 in [4.0, 8.0, 16.0, 32.0] {
        let x = run(r0, trt(1.5), Precision::F32, 1e-5);
        println!("| {r0} | {:.5} | {:+.2} % | {} | {:.2} | {:.1} |", x.k, x.err * 100.0, x.steps, x.secs, x.mib);
    }
    println!("\n### Collision operator (f32, tol 1e-5)\n");
    println!("| operator | radius | k/a² | error vs Z&H | steps | time (s) |\n|---|---|---|---|---|---|");
    for r0 in [8.0, 16.0] {
        for (name, op) in [("TRT τ=1.5", trt(1.5)), ("TRT τ=0.8", trt(0.8)), ("BGK τ=0.8", Operator::Bgk { tau: 0.8 }), ("BGK τ=1.5", Operator::Bgk { tau: 1.5 }), ("MRT τ=0.8", Operator::Mrt { tau: 0.8 }), ("MRT τ=1.5", Operator::Mrt { tau: 1.5 })] {
            let x = run(r0, op, Precision::F32, 1e-5);
            println!("| {name} | {r0} | {:.5} | {:+.2} % | {} | {:.2} |", x.k, x.err * 100.0, x.steps, x.secs);
        }
    }
    println!("\n### Tolerance and precision (TRT τ = 1.5, radius 16)\n");
    let reference = run(16.0, trt(1.5), Precision::F64, 1e-10);
    println!("Reference: f64, tol 1e-10: k/a² = {:.7} ({} steps).\n", reference.k, reference.steps);
    println!("| precision | tol | k/a² | convergence error (vs reference) | steps | time (s) | memory (MiB) |\n|---|---|---|---|---|---|---|");
    for prec in [Precision::F32, Precision::F64] {
        for tol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
            let x = run(16.0, trt(1.5), prec, tol);
            println!("| {:?} | {tol:.0e} | {:.7} | {:+.2e} | {} | {:.2} | {:.1} |", prec, x.k, x.k / reference.k - 1.0, x.steps, x.secs, x.mib);
        }
    }
    println!("\n### Steps to convergence against τ (TRT, f32, tol 1e-5, radius 16)\n");
    println!("| τ | ν | k/a² | steps | time (s) | converged |\n|---|---|---|---|---|---|");
    for tau in [0.55, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0] {
        let x = run(16.0, trt(tau), Precision::F32, 1e-5);
        println!("| {tau} | {:.4} | {:.5} | {} | {:.2} | {} |", (2.0 * tau - 1.0) / 6.0, x.k, x.steps, x.secs, x.conv);
    }
}
