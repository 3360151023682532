//! Quick MLUPS probe on a periodic box (profiling aid). `cargo run --release --example lbm_box N STEPS`
use rockvox::lbm::aa_solver::AaSolver;
use rockvox::lbm::collision::Trt;
use rockvox::lbm::sparse_lattice::SparseLattice;
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let steps: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let fluid = ndarray::Array3::from_elem((n, n, n), true);
    let lat = SparseLattice::new(fluid.view(), [true; 3]).unwrap();
    let mut s = AaSolver::<f32>::new(lat);
    let op = Trt::<f32>::new(1.5, 3.0 / 16.0);
    let t = std::time::Instant::now();
    for _ in 0..steps / 2 {
        s.step_pair(&op, [1e-6, 0.0, 0.0], false);
    }
    let dt = t.elapsed().as_secs_f64();
    println!("{n}³ box, {steps} steps: {:.1} MLUPS", (n * n * n) as f64 * steps as f64 / dt / 1e6);
}
