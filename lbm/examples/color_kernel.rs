//! Times the colour-gradient kernel alone, for kernel A/B comparisons that need only this crate
//! built (`rockvox bench color` is the benchmark of record, docs/benchmarks.md).
//!
//! `cargo run --release -p rockvox-lbm --example color_kernel [EDGE] [STEPS] [f32|f64] [mrt|trt] [pack|box]`
//!
//! The medium is overlapping spheres of radius 6 at porosity ≈ 0.4 (`bench color`'s pack, by a
//! simpler seeded placement), or with `box` an empty box, whose table rows are nearly all runs
//! (the kernel without the cost of a porous geometry's table); fully periodic; the timed steps
//! follow one untimed pair.
use ndarray::Array3;
use rockvox_lbm::collision::Real;
use rockvox_lbm::color_gradient::{ColorParams, Relaxation};
use rockvox_lbm::color_solver::{ColorSolver, Wetting};

fn pack(n: usize) -> Array3<bool> {
    let mut solid = Array3::from_elem((n, n, n), false);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let r = 6.0f64;
    let ri = r.ceil() as i64;
    let mut count = 0usize;
    while (count as f64) < 0.6 * (n * n * n) as f64 {
        let c = [next() * n as f64, next() * n as f64, next() * n as f64];
        for dz in -ri..=ri {
            for dy in -ri..=ri {
                for dx in -ri..=ri {
                    let v = [c[0].floor() as i64 + dx, c[1].floor() as i64 + dy, c[2].floor() as i64 + dz];
                    let d2: f64 = (0..3).map(|a| (v[a] as f64 + 0.5 - c[a]).powi(2)).sum();
                    if d2 <= r * r {
                        let w = v.map(|x| x.rem_euclid(n as i64) as usize);
                        let s = &mut solid[[w[2], w[1], w[0]]];
                        if !*s {
                            *s = true;
                            count += 1;
                        }
                    }
                }
            }
        }
    }
    solid.mapv(|s| !s)
}

fn run<T: Real>(fluid: &Array3<bool>, steps: u64, relaxation: Relaxation) {
    let nx = fluid.dim().2;
    let nw = Array3::from_shape_fn(fluid.dim(), |(_, _, x)| x < nx / 2);
    let p = ColorParams { force: [1e-5, 0.0, 0.0], relaxation, ..ColorParams::default() };
    let mut s = ColorSolver::<T>::new(fluid.view(), nw.view(), [true; 3], &Wetting::Uniform(-0.5), p).expect("colour lattice");
    s.step(false);
    s.step(false);
    // Even steps stream in place, odd ones through the table: timed apart.
    let mut parity = [0.0f64; 2];
    for k in 0..steps / 2 * 2 {
        let t = std::time::Instant::now();
        s.step(false);
        parity[(k % 2) as usize] += t.elapsed().as_secs_f64();
    }
    let secs = parity[0] + parity[1];
    let n = s.lattice().len();
    println!(
        "{} pore nodes, {} steps, {:.3} s, {:.1} pore-MLUPS (even steps {:.1}, odd {:.1})",
        n,
        steps / 2 * 2,
        secs,
        n as f64 * (steps / 2 * 2) as f64 / secs / 1e6,
        n as f64 * (steps / 2) as f64 / parity[0] / 1e6,
        n as f64 * (steps / 2) as f64 / parity[1] / 1e6
    );
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let edge: usize = arg(1).map_or(128, |v| v.parse().expect("edge"));
    let steps: u64 = arg(2).map_or(100, |v| v.parse().expect("steps"));
    assert!(steps >= 2, "STEPS: at least 2 (steps are timed in pairs)");
    let precision = arg(3).unwrap_or_else(|| "f32".into());
    let relaxation: Relaxation = arg(4).map(|v| v.parse().expect("mrt or trt")).unwrap_or_default();
    let fluid = match arg(5).as_deref() {
        None | Some("pack") => pack(edge),
        Some("box") => Array3::from_elem((edge, edge, edge), true),
        Some(other) => panic!("medium {other:?}: pack or box"),
    };
    match precision.as_str() {
        "f64" => run::<f64>(&fluid, steps, relaxation),
        "f32" => run::<f32>(&fluid, steps, relaxation),
        other => panic!("precision {other:?}: f32 or f64"),
    }
}
