//! Benchmarks run by `rockvox bench`: measured here, in one run, against this machine's memory
//! bandwidth (a STREAM-like triad). Results and how to rerun them are in docs/benchmarks.md.

use crate::error::Result;
use crate::lbm::aa_solver::AaSolver;
use crate::lbm::collision::{Real, Trt};
use crate::lbm::sparse_lattice::SparseLattice;
use ndarray::Array3;
use rayon::prelude::*;
use std::time::Instant;

/// Best-of-`reps` bandwidth of `a[i] = b[i] + s·c[i]` over `n` f64 (STREAM counts 24 B per
/// element), in GB/s, using all rayon threads.
pub fn stream_triad(n: usize, reps: usize) -> f64 {
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let mut a = vec![0.0f64; n];
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        a.par_chunks_mut(1 << 16).zip(b.par_chunks(1 << 16)).zip(c.par_chunks(1 << 16)).for_each(|((a, b), c)| {
            for i in 0..a.len() {
                a[i] = b[i] + 3.0 * c[i];
            }
        });
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    24.0 * n as f64 / best / 1e9
}

/// Bytes moved per fluid-node update by the AA scheme, averaged over an even and an odd step:
/// both read and write 19 populations; the odd step also reads the compressed table
/// (`table_bytes_per_node`: 76.75 B where no row is a run, 4.75 B where all are).
pub fn bytes_per_update(real_bytes: usize, table_bytes_per_node: f64) -> f64 {
    let pops = 2.0 * 19.0 * real_bytes as f64;
    (pops + pops + table_bytes_per_node) / 2.0
}

/// Bytes per fluid-node update of the dense layout: populations read and written each step, the
/// 4-byte wall mask read at the odd step (an empty box: every voxel is a fluid node).
pub fn dense_bytes_per_update(real_bytes: usize) -> f64 {
    (2.0 * 19.0 * real_bytes as f64 * 2.0 + 4.0) / 2.0
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct LbmTiming {
    pub case: String,
    /// "sparse" (node list and neighbour table, TRT), "sparse MRT" or "dense" (index-free box,
    /// TRT); the colour model's rows name their operator too.
    pub layout: &'static str,
    pub fluid_nodes: usize,
    pub precision: &'static str,
    pub steps: u64,
    pub seconds: f64,
    pub mlups: f64,
    pub build_seconds: f64,
    pub bytes_per_update: f64,
    /// Achieved bandwidth at `bytes_per_update`, GB/s.
    pub bandwidth_gbs: f64,
    /// Sparse layout: the fraction of table rows that are runs (streamed index-free).
    pub run_fraction: Option<f64>,
}

/// MLUPS of TRT stepping (no measurement steps) on a fluid mask, periodic.
pub fn lbm_mlups<T: Real>(case: &str, fluid: &Array3<bool>, steps: u64) -> LbmTiming {
    lbm_mlups_with(case, fluid, steps, &Trt::<T>::new(1.5, 3.0 / 16.0), "sparse")
}

/// As [`lbm_mlups`] with MRT (d'Humières' rates at τ 1, the colour model's one-fluid reference
/// operator).
pub fn lbm_mlups_mrt<T: Real>(case: &str, fluid: &Array3<bool>, steps: u64) -> LbmTiming {
    lbm_mlups_with(case, fluid, steps, &crate::lbm::collision::Mrt::<T>::new(1.0), "sparse MRT")
}

fn lbm_mlups_with<T: Real>(case: &str, fluid: &Array3<bool>, steps: u64, op: &impl crate::lbm::collision::Collide<T>, layout: &'static str) -> LbmTiming {
    let t = Instant::now();
    let lat = SparseLattice::new(fluid.view(), [true; 3]).expect("lattice");
    let build = t.elapsed().as_secs_f64();
    let n = lat.len();
    let table_bytes = lat.table().bytes() as f64 / n as f64;
    let runs = lat.run_fraction();
    let mut s = AaSolver::<T>::new(lat);
    let f = [T::c(1e-6), T::zero(), T::zero()];
    let secs = time_pairs(steps, || {
        s.step_pair(op, f, false);
    });
    LbmTiming { run_fraction: Some(runs), ..timing::<T>(case, layout, n, steps, secs, build, bytes_per_update(std::mem::size_of::<T>(), table_bytes)) }
}

/// Seconds for `steps / 2` calls of a step pair, after one untimed pair (first touch, caches).
fn time_pairs(steps: u64, mut pair: impl FnMut()) -> f64 {
    pair();
    let t = Instant::now();
    for _ in 0..steps / 2 {
        pair();
    }
    t.elapsed().as_secs_f64()
}

fn timing<T: Real>(case: &str, layout: &'static str, n: usize, steps: u64, secs: f64, build: f64, bpu: f64) -> LbmTiming {
    let mlups = n as f64 * (steps / 2 * 2) as f64 / secs / 1e6;
    LbmTiming {
        case: case.into(),
        layout,
        fluid_nodes: n,
        precision: if std::mem::size_of::<T>() == 4 { "f32" } else { "f64" },
        steps: steps / 2 * 2,
        seconds: secs,
        mlups,
        build_seconds: build,
        bytes_per_update: bpu,
        bandwidth_gbs: mlups * 1e6 * bpu / 1e9,
        run_fraction: None,
    }
}

/// Reset the process's peak resident set (Linux `clear_refs` 5), so the next reading of
/// [`peak_rss_bytes`] covers only what follows.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Peak resident set size (VmHWM) in bytes, where the system tells it.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(l.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct OpTiming {
    pub op: String,
    pub seconds: f64,
    pub peak_rss_mib: Option<f64>,
}

/// Time `f` (best of `reps`) and the peak memory of its first run.
pub fn time_op<T>(op: &str, reps: usize, mut f: impl FnMut() -> T) -> (OpTiming, T) {
    reset_peak_rss();
    let t = Instant::now();
    let mut out = f();
    let mut best = t.elapsed().as_secs_f64();
    let peak = peak_rss_bytes().map(|b| b as f64 / 1048576.0);
    for _ in 1..reps {
        let t = Instant::now();
        out = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (OpTiming { op: op.into(), seconds: best, peak_rss_mib: peak }, out)
}

/// As [`lbm_mlups`], on the dense index-free layout. MLUPS count fluid nodes only, so the two
/// layouts compare on the same work.
#[cfg(feature = "dense-reference")]
pub fn lbm_mlups_dense<T: Real>(case: &str, fluid: &Array3<bool>, steps: u64) -> LbmTiming {
    use crate::lbm::dense_solver::DenseSolver;
    let t = Instant::now();
    let mut s = DenseSolver::<T>::new(fluid.view(), [true; 3]).expect("dense lattice");
    let build = t.elapsed().as_secs_f64();
    let n = s.fluid_nodes();
    let op = Trt::<T>::new(1.5, 3.0 / 16.0);
    let f = [T::c(1e-6), T::zero(), T::zero()];
    // Per fluid node: the box's bytes spread over its fluid nodes.
    let bpu = dense_bytes_per_update(std::mem::size_of::<T>()) * s.voxels() as f64 / n as f64;
    let secs = time_pairs(steps, || {
        s.step_pair(&op, f, false);
    });
    timing::<T>(case, "dense", n, steps, secs, build, bpu)
}

/// Colour-gradient (two-phase) speed on `fluid`: the non-wetting fluid in the half x < nx/2 of
/// the pore space, a force along x, α, β and τ at their defaults. Bytes per update: the three
/// lattices read and written (19 + 2·7 populations each way), φ, ρ_n, ρ_w written in pass 1 and
/// read in pass 2, and the table read once per pass (pass 1 uses its six axis rows).
pub fn color_mlups<T: Real>(case: &str, fluid: &Array3<bool>, steps: u64, relaxation: crate::lbm::color_gradient::Relaxation) -> LbmTiming {
    use crate::lbm::color_gradient::ColorParams;
    use crate::lbm::color_solver::{ColorSolver, Wetting};
    let nx = fluid.dim().2;
    let nw = Array3::from_shape_fn(fluid.dim(), |(_, _, x)| x < nx / 2);
    let t = Instant::now();
    let p = ColorParams { force: [1e-5, 0.0, 0.0], relaxation, ..ColorParams::default() };
    let mut s = ColorSolver::<T>::new(fluid.view(), nw.view(), [true; 3], &Wetting::Uniform(-0.5), p).expect("colour lattice");
    let build = t.elapsed().as_secs_f64();
    let lat = s.lattice();
    let n = lat.len();
    let table = lat.table().bytes() as f64 / n as f64;
    let rb = std::mem::size_of::<T>() as f64;
    let bpu = (2.0 * (19.0 + 14.0) + 6.0) * rb + table * (1.0 + 6.0 / 18.0);
    let runs = lat.run_fraction();
    let secs = time_pairs(steps, || {
        s.step(false);
        s.step(false);
    });
    let layout = match relaxation { crate::lbm::color_gradient::Relaxation::Mrt => "colour MRT", _ => "colour TRT" };
    LbmTiming { run_fraction: Some(runs), ..timing::<T>(case, layout, n, steps, secs, build, bpu) }
}

/// One DEM throughput measurement.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DemTiming {
    pub grains: usize,
    /// Largest over smallest diameter (a 1:1 mixture by number of the two sizes).
    pub size_ratio: f64,
    pub steps: u64,
    pub seconds: f64,
    pub grain_steps_per_s: f64,
    /// Touching contacts per grain during the timed steps (grain–grain, counted at both grains).
    pub contacts_per_grain: f64,
    pub contact_steps_per_s: f64,
    pub list_rebuilds: u64,
}

/// DEM step rate on a dense, jostling periodic pack: `grains` sand grains (0.63 mm, or a 1:1 by
/// number mixture of 0.63 mm and 0.63/`size_ratio` mm) placed by RSA, grown at once to a solid
/// fraction of 0.62 (overlaps of a few percent, so every grain is in contact and moving), then
/// `steps` Hertz–Mindlin steps timed after 200 untimed ones.
pub fn dem_throughput(grains: usize, size_ratio: f64, steps: u64) -> Result<DemTiming> {
    use rockvox_dem::{placement::rsa, Domain, Law, Material, Settings, System};
    let d0 = 0.63e-3;
    let d: Vec<f64> = (0..grains).map(|i| if i % 2 == 1 && size_ratio > 1.0 { d0 / size_ratio } else { d0 }).collect();
    let mut sorted = d.clone();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let solid: f64 = sorted.iter().map(|x| std::f64::consts::PI / 6.0 * x.powi(3)).sum();
    let l = (solid / 0.62).cbrt();
    let shrink = (0.3f64 / 0.62).cbrt();
    let small: Vec<f64> = sorted.iter().map(|x| x * shrink).collect();
    let pos = rsa(&small, [0.0; 3], [l; 3], [true; 3], None, 1, 100_000)?;
    let mut sys = System::new(Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] }, vec![Material::named("sand")?], Settings { law: Law::HertzMindlin, ..Settings::default() })?;
    for (p, x) in pos.iter().zip(&sorted) {
        sys.add_grain(*p, 0.5 * x, 0)?;
    }
    sys.run(200)?;
    let r0 = sys.rebuilds();
    let t = std::time::Instant::now();
    let mut contacts = 0usize;
    for k in 0..steps {
        sys.step()?;
        if k % 100 == 0 {
            contacts += sys.contact_counts().0;
        }
    }
    let seconds = t.elapsed().as_secs_f64();
    let samples = steps.div_ceil(100) as f64;
    let z = 2.0 * contacts as f64 / samples / grains as f64;
    Ok(DemTiming {
        grains,
        size_ratio,
        steps,
        seconds,
        grain_steps_per_s: grains as f64 * steps as f64 / seconds,
        contacts_per_grain: z,
        contact_steps_per_s: 0.5 * z * grains as f64 * steps as f64 / seconds,
        list_rebuilds: sys.rebuilds() - r0,
    })
}
