//! Validation of the colour-gradient model against analytic results (issue: two-phase LBM).

use ndarray::Array3;
use rockvox_lbm::collision::Real;
use rockvox_lbm::color_gradient::{ColorParams, Relaxation};
use rockvox_lbm::color_solver::{ColorSolver, PhaseSums, Wetting};

/// A drop of non-wetting fluid at rest in a periodic box: a disc of radius `r` extruded along z
/// (`nz` = 2, a cylinder: Δp = σ/R) or a sphere (`nz` = `n`: Δp = 2σ/R). Returns (R measured
/// from the drop's volume, Δp between the bulk inside and the bulk outside).
fn static_drop<T: Real>(n: usize, nz: usize, r: f64, p: ColorParams, steps: u64) -> (f64, f64) {
    let c = n as f64 / 2.0;
    let sphere = nz > 2;
    let d = |z: usize, y: usize, x: usize| {
        let (dx, dy) = (x as f64 + 0.5 - c, y as f64 + 0.5 - c);
        let dz = if sphere { z as f64 + 0.5 - c } else { 0.0 };
        (dx * dx + dy * dy + dz * dz).sqrt()
    };
    let fluid = Array3::from_elem((nz, n, n), true);
    let nw = Array3::from_shape_fn((nz, n, n), |(z, y, x)| d(z, y, x) < r);
    let mut s = ColorSolver::<T>::new(fluid.view(), nw.view(), [true; 3], &Wetting::Uniform(0.0), p).unwrap();
    let measure = |s: &ColorSolver<T>| {
        let f = s.fields();
        let (mut vin, mut nin, mut vout, mut nout, mut vol) = (0.0, 0, 0.0, 0, 0.0);
        for (k, &v) in s.lattice().nodes().iter().enumerate() {
            let v = v as usize;
            let (x, y, z) = (v % n, (v / n) % n, v / (n * n));
            let dist = d(z, y, x);
            vol += 0.5 * (1.0 + f.phi[k] as f64);
            if dist < r - 4.0 {
                vin += f.pressure[k] as f64;
                nin += 1;
            } else if dist > r + 5.0 {
                vout += f.pressure[k] as f64;
                nout += 1;
            }
        }
        let rm = if sphere { (3.0 * vol / (4.0 * std::f64::consts::PI)).cbrt() } else { (vol / (nz as f64 * std::f64::consts::PI)).sqrt() };
        (rm, vin / nin as f64 - vout / nout as f64)
    };
    // Until Δp changes by less than 0.1 % over `steps` (the slowest capillary mode grows as R²).
    let mut last = f64::NAN;
    loop {
        for _ in 0..steps {
            s.step(false);
        }
        let (rm, dp) = measure(&s);
        if ((dp - last) / dp).abs() < 1e-3 || s.steps() > 40 * steps {
            return (rm, dp);
        }
        last = dp;
    }
}

/// Co-current flow in a slit of `h` pore nodes between fully wetting walls normal to z: wetting
/// films of `film` nodes on each wall (none: one fluid), a non-wetting core, the force along x,
/// τ_w = 1 and M = μ_n/μ_w. Runs until the x flux changes by less than 1e-9 relative over 500
/// steps; returns the final sums.
fn slit_flow<T: Real>(h: usize, film: Option<usize>, m: f64) -> PhaseSums {
    slit_flow_tol::<T>(h, film, m, 1e-8)
}

fn slit_flow_tol<T: Real>(h: usize, film: Option<usize>, m: f64, tol: f64) -> PhaseSums {
    slit_flow_with::<T>(h, film, m, tol, Relaxation::Mrt)
}

fn slit_flow_with<T: Real>(h: usize, film: Option<usize>, m: f64, tol: f64, relaxation: Relaxation) -> PhaseSums {
    let shape = (h + 2, 2, 2);
    let fluid = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    let core = Array3::from_shape_fn(shape, |(z, _, _)| film.is_some_and(|f| z > f && z <= h - f));
    let p = ColorParams { force: [1e-6, 0.0, 0.0], relaxation, ..ColorParams::default().with_viscosity_ratio(1.0, m) };
    let mut s = ColorSolver::<T>::new(fluid.view(), core.view(), [true, true, false], &Wetting::Uniform(-1.0), p).unwrap();
    let mut last = f64::NAN;
    loop {
        for _ in 0..499 {
            s.step(false);
        }
        let sums = s.step(true).unwrap();
        let q = sums.flux_n[0] + sums.flux_w[0];
        if ((q - last) / q).abs() < tol || s.steps() > 400_000 {
            return sums;
        }
        last = q;
    }
}

/// (S_w, k_rw, k_rn) of the layered slit against the same lattice's single-phase flux `q1`.
fn layered_kr<T: Real>(h: usize, film: usize, m: f64, q1: f64) -> (f64, f64, f64) {
    let two = slit_flow::<T>(h, Some(film), m);
    let sw = 1.0 - two.volume_n / (h as f64 * 4.0);
    (sw, two.flux_w[0] / q1, m * two.flux_n[0] / q1)
}

fn krw_exact(sw: f64) -> f64 {
    sw * sw * (3.0 - sw) / 2.0
}
fn krn_exact(sw: f64, m: f64) -> f64 {
    let sn = 1.0 - sw;
    sn * (1.5 * m + sn * sn * (1.0 - 1.5 * m))
}

/// Layered co-current flow (issue §2.3): k_rw = S_w²(3 − S_w)/2 and
/// k_rn = S_n[3M/2 + S_n²(1 − 3M/2)] within 3 % for M = 1 and M = 0.25 over S_w 0.2–0.8, and
/// k_rn > 1 for M > 1 (steady to 1e-8 per 500 steps). At 80 nodes across, the diffuse interface (≈ 3 nodes) costs k_rw 4.6 %
/// at S_w = 0.2, M = 0.25 (the film is 8 nodes thick) and converges at second order (20 % at
/// 40 nodes), so that point is checked at 120 nodes; all others are within 1.3 % at 80.
#[test]
fn layered_slit_relative_permeability() {
    let h = 80;
    let q1 = slit_flow::<f64>(h, None, 1.0).flux_w[0];
    let check = |h: usize, film: usize, m: f64, q1: f64| {
        let (sw, krw, krn) = layered_kr::<f64>(h, film, m, q1);
        let (ew, en) = (krw_exact(sw), krn_exact(sw, m));
        eprintln!("h {h} M {m} S_w {sw:.3}: k_rw {krw:.4} ({ew:.4}), k_rn {krn:.4} ({en:.4})");
        assert!((krw - ew).abs() / ew < 0.03, "k_rw at S_w {sw}, M {m}: {krw} vs {ew}");
        assert!((krn - en).abs() / en < 0.03, "k_rn at S_w {sw}, M {m}: {krn} vs {en}");
        krn
    };
    for film in [8, 16, 24, 32] {
        check(h, film, 1.0, q1);
    }
    for film in [16, 24, 32] {
        check(h, film, 0.25, q1);
    }
    // k_rn > 1: a more viscous core lubricated by the wetting films.
    assert!(check(h, 16, 4.0, q1) > 2.0);
    let h = 120;
    let q1 = slit_flow::<f64>(h, None, 1.0).flux_w[0];
    check(h, 12, 0.25, q1);
}

/// Static drops (issue §2.1): Δp = σ/R for cylinders (2D drops) of radius 8–24 and 2σ/R for a
/// sphere give one σ. σ/α tends to 1.00 as R grows, as the stress Q = (α|C|/2)(nn − I)
/// integrates to (module docs of `color_gradient`); the diffuse interface adds ≈ 0.24/R (3 %
/// at R = 8, 0.3 % at R = 24), so R ≥ 12 must agree within 2 % and R = 8 within 3.5 %.
#[test]
fn laplace_law() {
    let p = ColorParams { alpha: 0.005, beta: 0.95, ..Default::default() };
    let mut sig = Vec::new();
    for r in [8.0, 12.0, 16.0, 24.0] {
        let n = (3.0 * r) as usize + 12;
        let (rm, dp) = static_drop::<f64>(n, 2, r, p, 1000);
        eprintln!("cylinder R {rm:.3}: Δp {dp:.4e}, σ/α {:.4}", dp * rm / p.alpha);
        sig.push((r, dp * rm / p.alpha));
    }
    let (rm, dp) = static_drop::<f64>(32, 32, 9.0, p, 500);
    let s3 = dp * rm / (2.0 * p.alpha);
    eprintln!("sphere R {rm:.3}: Δp {dp:.4e}, σ/α {s3:.4}");
    let reference = sig.last().unwrap().1;
    assert!((reference - rockvox_lbm::color_gradient::SIGMA_PER_ALPHA).abs() < 0.01, "σ/α at R 24: {reference}");
    for &(r, s) in &sig {
        let tol = if r < 10.0 { 0.035 } else { 0.02 };
        assert!((s - reference).abs() / reference < tol, "σ/α at R {r}: {s} vs {reference}");
    }
    assert!((s3 - reference).abs() / reference < 0.035, "sphere σ/α {s3} vs {reference}");
}

/// σ is linear in α (issue §1, §2.1): at α 0.0025, 0.005 and 0.01 the cylinders R 8, 12, 16
/// and 24 (the 8–24) give Δp on a line in 1/R, within 1 % of Δp at every drop, and the
/// lines' slopes σ/α agree within the 2 % (measured 1.0447, 1.0452, 1.0456: within
/// 0.1 %). Over R ≥ 12 alone the slopes are 1.0237–1.0244. Either slope sits above the per-drop
/// σ/α of R 24 (1.003, `laplace_law`) because the line's intercept (−1.7 % of Δp at R 8) takes
/// the diffuse interface's ≈ 0.24/R share; `SIGMA_PER_ALPHA` is the large-drop limit.
#[test]
fn surface_tension_is_linear_in_alpha() {
    let mut per_alpha = Vec::new();
    for alpha in [0.0025, 0.005, 0.01] {
        let p = ColorParams { alpha, beta: 0.95, ..Default::default() };
        let pts: Vec<(f64, f64)> = [8.0, 12.0, 16.0, 24.0]
            .iter()
            .map(|&r| {
                let (rm, dp) = static_drop::<f64>((3.0 * r) as usize + 12, 2, r, p, 1000);
                (1.0 / rm, dp)
            })
            .collect();
        // Least-squares line Δp = a + σ (1/R).
        let n = pts.len() as f64;
        let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        let a = my - slope * mx;
        for &(x, y) in &pts {
            assert!((a + slope * x - y).abs() < 0.01 * y, "α {alpha}, R {:.2}: Δp {y:e} off the line {a:e} + {slope:e}/R", 1.0 / x);
        }
        eprintln!("α {alpha}: σ/α {:.4} (intercept {:.2e} of Δp at R 8)", slope / alpha, a / pts[0].1);
        per_alpha.push(slope / alpha);
    }
    let mean = per_alpha.iter().sum::<f64>() / per_alpha.len() as f64;
    for s in &per_alpha {
        assert!((s / mean - 1.0).abs() < 0.02, "σ/α {per_alpha:?} not one constant");
    }
    // The slope carries the interface's share over this range, a few % above the per-drop limit.
    assert!((mean / rockvox_lbm::color_gradient::SIGMA_PER_ALPHA - 1.0).abs() < 0.06, "σ/α {mean} against the calibrated {}", rockvox_lbm::color_gradient::SIGMA_PER_ALPHA);
}

/// Spurious currents at rest (issue §2.5): a static cylinder, R 12 in a 48² box, 4 000 steps,
/// f64. max |u| scales with α and is bounded: docs/color.md measures 0.032α at M 1 and 0.11α at
/// M 0.1; the bounds are 0.05α and 0.16α (half as much again), and four times α must give
/// three to five times the current.
#[test]
fn spurious_currents_are_bounded() {
    let max_u = |alpha: f64, m: f64| -> f64 {
        let (n, r) = (48usize, 12.0);
        let c = n as f64 / 2.0;
        let fluid = Array3::from_elem((2, n, n), true);
        let nw = Array3::from_shape_fn((2, n, n), |(_, y, x)| ((x as f64 + 0.5 - c).powi(2) + (y as f64 + 0.5 - c).powi(2)).sqrt() < r);
        let p = ColorParams { alpha, beta: 0.95, ..ColorParams::default().with_viscosity_ratio(1.0, m) };
        let mut s = ColorSolver::<f64>::new(fluid.view(), nw.view(), [true; 3], &Wetting::Uniform(0.0), p).unwrap();
        for _ in 0..4000 {
            s.step(false);
        }
        s.fields().velocity.iter().map(|u| (u[0] as f64).hypot(u[1] as f64).hypot(u[2] as f64)).fold(0.0, f64::max)
    };
    let (lo, hi) = (max_u(0.005, 1.0), max_u(0.02, 1.0));
    let slow = max_u(0.005, 0.1);
    eprintln!("max |u|: α 0.005 {lo:.3e} ({:.3}α), α 0.02 {hi:.3e} ({:.3}α), M 0.1 {slow:.3e} ({:.3}α)", lo / 0.005, hi / 0.02, slow / 0.005);
    assert!(lo > 0.0 && lo < 0.05 * 0.005 && hi < 0.05 * 0.02, "M 1: {lo:e}, {hi:e}");
    assert!((3.0..5.0).contains(&(hi / lo)), "α ×4 gave the current ×{}", hi / lo);
    assert!(slow < 0.16 * 0.005 && slow > lo, "M 0.1: {slow:e} against M 1's {lo:e}");
}

/// A small walled box with a solid block, a non-wetting drop and a driving force.
fn mixed_box() -> (Array3<bool>, Array3<bool>) {
    let shape = (8, 8, 10);
    let fluid = Array3::from_shape_fn(shape, |(z, y, x)| !((2..5).contains(&z) && (3..6).contains(&y) && (4..7).contains(&x)));
    let nw = Array3::from_shape_fn(shape, |(z, y, x)| {
        let (dx, dy, dz) = (x as f64 - 2.0, y as f64 - 4.0, z as f64 - 5.0);
        dx * dx + dy * dy + dz * dz < 6.0
    });
    (fluid, nw)
}

fn relative_mass_drift<T: Real>(steps: u64) -> (f64, f64) {
    let (fluid, nw) = mixed_box();
    let p = ColorParams { force: [2e-5, 1e-5, 0.0], ..ColorParams::default().with_viscosity_ratio(0.8, 0.5) };
    let mut s = ColorSolver::<T>::new(fluid.view(), nw.view(), [true, true, false], &Wetting::Uniform(0.3), p).unwrap();
    let (n0, w0) = s.masses();
    for _ in 0..steps {
        s.step(false);
    }
    let (n1, w1) = s.masses();
    assert!(s.step(true).unwrap().finite);
    (((n1 - n0) / n0).abs(), ((w1 - w0) / w0).abs())
}

/// Each fluid's mass is conserved to round-off (issue §2.4): 10⁵ steps of flow past a block
/// with walls, a drop and partial wetting. f64: the sums of ~10⁴ slots move by a few ulps per
/// step at most, so 1e-11 bounds 10⁵ steps (measured 3·10⁻¹³). f32 drifts by rounding bias,
/// not a leak: 1.2·10⁻⁴ of the wetting mass over 2·10⁴ steps (6·10⁻⁹ per step), bounded at
/// 3·10⁻⁴; long f32 runs drift in proportion (docs/color.md).
#[test]
fn each_fluid_conserves_mass() {
    let (dn, dw) = relative_mass_drift::<f64>(100_000);
    eprintln!("f64 drift over 1e5 steps: {dn:.2e} {dw:.2e}");
    assert!(dn < 1e-11 && dw < 1e-11, "f64 drift {dn:e} {dw:e}");
    let (dn, dw) = relative_mass_drift::<f32>(20_000);
    eprintln!("f32 drift over 2e4 steps: {dn:.2e} {dw:.2e}");
    assert!(dn < 3e-4 && dw < 3e-4, "f32 drift {dn:e} {dw:e}");
}

/// One fluid everywhere (issue §2.6): on a sphere array with fully wetting walls there is no
/// colour gradient, and the model steps exactly as the single-phase MRT solver on the same
/// lattice, so their Darcy fluxes (and k) agree to round-off at every step, not only at the end.
#[test]
fn one_fluid_is_the_single_phase_solver() {
    use rockvox_lbm::aa_solver::AaSolver;
    use rockvox_lbm::collision::Mrt;
    use rockvox_lbm::sparse_lattice::SparseLattice;
    let n = 16;
    let fluid = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
        let d = |v: usize| v as f64 + 0.5 - n as f64 / 2.0;
        d(x).powi(2) + d(y).powi(2) + d(z).powi(2) > 36.0
    });
    let none = Array3::from_elem((n, n, n), false);
    let force = [1e-5, 0.0, 0.0];
    let p = ColorParams { force, ..ColorParams::default().with_viscosity_ratio(0.9, 1.0) };
    let mut c = ColorSolver::<f64>::new(fluid.view(), none.view(), [true; 3], &Wetting::Uniform(-1.0), p).unwrap();
    let mut s = AaSolver::<f64>::new(SparseLattice::new(fluid.view(), [true; 3]).unwrap());
    let op = Mrt::<f64>::new(0.9);
    for pair in 0..300 {
        c.step(false);
        let cm = c.step(true).unwrap().momentum[0];
        let sm = s.step_pair(&op, force, true).unwrap().momentum[0];
        assert!((cm - sm).abs() <= 1e-10 * sm.abs(), "step pair {pair}: {cm} vs {sm}");
    }
}

/// Sessile drops (issue §2.2): 2D drops of radius 12 on walls at φ_s −0.6, 0, 0.6 give
/// monotone angles, each within 2° of the shipped calibration plus its measured finite-size
/// shift (50°/R): the table reproduces. And, independently of the drops it was built from, R 16
/// drops at the φ_s the inverse gives for 60° and 120° (between rows) land within 2° of the
/// asked angle plus 50/16 (measured: 0.26° and 0.27° off).
#[test]
fn sessile_drops_follow_the_calibration() {
    use rockvox_lbm::contact_angle::{angle_for_phi_s, phi_s_for_angle, simulate_sessile_drop, FINITE_SIZE_SHIFT};
    // Rows of the table, at R 12 (a regression of the drops it was built from).
    let r = 12.0;
    let mut last = 0.0;
    for phi_s in [-0.6, 0.0, 0.6] {
        let (theta, steps) = simulate_sessile_drop::<f64>(phi_s, ColorParams::default(), r, 60_000).unwrap();
        let want = angle_for_phi_s(Relaxation::Mrt, phi_s) + FINITE_SIZE_SHIFT / r;
        eprintln!("φ_s {phi_s}: θ {theta:.2}° after {steps} steps (calibration at R {r}: {want:.2}°)");
        assert!((theta - want).abs() < 2.0, "φ_s {phi_s}: {theta} vs {want}");
        assert!(theta > last + 20.0);
        last = theta;
    }
    // Independent of the table's drops: angles between its rows, asked of the inverse, on a
    // radius it was not built from.
    let r = 16.0;
    for asked in [60.0, 120.0] {
        let phi_s = phi_s_for_angle(Relaxation::Mrt, asked).unwrap();
        let (theta, steps) = simulate_sessile_drop::<f64>(phi_s, ColorParams::default(), r, 80_000).unwrap();
        let want = asked + FINITE_SIZE_SHIFT / r;
        eprintln!("asked {asked}° (φ_s {phi_s:.3}) at R {r}: θ {theta:.2}° after {steps} steps (expected {want:.2}°)");
        assert!((theta - want).abs() < 2.0, "asked {asked}°: {theta} vs {want}");
    }
}

/// A run stopped after a checkpoint and resumed ends bit for bit where the uninterrupted run
/// ends: fields and checks (issue §5).
#[test]
fn checkpoint_resume_is_bit_identical() {
    use rockvox_lbm::two_phase::{simulate, simulate_with, ColorCheckpoint, TwoPhaseConfig};
    let (fluid, nw) = mixed_box();
    let cfg = TwoPhaseConfig { force: [2e-5, 0.0, 0.0], periodic: [true, true, false], max_steps: 1200, check_interval: 200, tol: 0.0, contact_angle_deg: 60.0, ..Default::default() };
    let whole = simulate(fluid.view(), nw.view(), &cfg, |_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cp = ColorCheckpoint { path: dir.path().join("cp"), every_steps: Some(400), every_s: f64::INFINITY, resume: true };
    // Stopped at step 1000 (last save at 800), then resumed to 1200.
    let first = simulate_with(fluid.view(), nw.view(), &TwoPhaseConfig { max_steps: 1000, ..cfg.clone() }, Some(&cp), |_| {}).unwrap();
    assert_eq!(first.steps, 1000);
    let resumed = simulate_with(fluid.view(), nw.view(), &cfg, Some(&cp), |_| {}).unwrap();
    assert_eq!(resumed.steps, 1200);
    assert_eq!(resumed.checks, whole.checks);
    let (a, b) = (whole.fields.unwrap(), resumed.fields.unwrap());
    let same = |x: &ndarray::Array3<f32>, y: &ndarray::Array3<f32>| x.iter().zip(y.iter()).all(|(p, q)| p.to_bits() == q.to_bits());
    assert!(same(&a.phi, &b.phi) && same(&a.pressure, &b.pressure));
    // A different setting does not resume from it.
    let other = TwoPhaseConfig { contact_angle_deg: 61.0, ..cfg };
    let fresh = simulate_with(fluid.view(), nw.view(), &other, Some(&cp), |_| {});
    assert!(fresh.is_err(), "a checkpoint of another run must be refused");
}

/// f32 is good enough for these two-phase results (issue §4): the Laplace pressure of a drop
/// within 0.5 % of f64, and layered-slit k_r within 3 % of the analytic values as in f64.
#[test]
fn f32_laplace_and_slit() {
    let p = ColorParams { alpha: 0.005, beta: 0.95, ..Default::default() };
    let (r64, dp64) = static_drop::<f64>(48, 2, 12.0, p, 1000);
    let (r32, dp32) = static_drop::<f32>(48, 2, 12.0, p, 1000);
    eprintln!("cylinder R 12: f64 Δp {dp64:.5e} (R {r64:.3}), f32 Δp {dp32:.5e} (R {r32:.3})");
    assert!((dp32 * r32 / (dp64 * r64) - 1.0).abs() < 0.005);
    let h = 80;
    let q1 = slit_flow_tol::<f32>(h, None, 1.0, 1e-6).flux_w[0];
    for (film, m) in [(16, 1.0), (24, 0.25)] {
        let two = slit_flow_tol::<f32>(h, Some(film), m, 1e-6);
        let sw = 1.0 - two.volume_n / (h as f64 * 4.0);
        let (krw, krn) = (two.flux_w[0] / q1, m * two.flux_n[0] / q1);
        eprintln!("f32 slit M {m} S_w {sw:.3}: k_rw {krw:.4} ({:.4}), k_rn {krn:.4} ({:.4})", krw_exact(sw), krn_exact(sw, m));
        assert!((krw / krw_exact(sw) - 1.0).abs() < 0.03 && (krn / krn_exact(sw, m) - 1.0).abs() < 0.03);
    }
}

/// A run past stability stops at the first check after its last sound one (within one check
/// interval, issue §3) instead of running on with NaN, and its message puts the likeliest change
/// first: the force for a flow driven too hard (0.2), τ_w for a nearly inviscid fluid (τ_w 0.505
/// at M 0.1: τ_n 0.5005), α for a strong interface (0.09 at τ 0.51), as docs/color.md's limits.
#[test]
fn divergence_is_caught_and_named() {
    use rockvox_lbm::two_phase::{simulate, TwoPhaseConfig};
    let (fluid, nw) = mixed_box();
    let base = TwoPhaseConfig { force: [1e-5, 0.0, 0.0], periodic: [true, true, false], max_steps: 20_000, check_interval: 50, tol: 0.0, ..Default::default() };
    // (settings, the advice that must come first)
    let cases = [
        (TwoPhaseConfig { force: [0.2, 0.0, 0.0], ..base.clone() }, "most likely lower the force"),
        (TwoPhaseConfig { tau_w: 0.505, viscosity_ratio: 0.1, ..base.clone() }, "most likely raise tau_w"),
        (TwoPhaseConfig { alpha: 0.09, tau_w: 0.51, ..base.clone() }, "most likely lower alpha"),
    ];
    for (cfg, first) in cases {
        let last_good = std::cell::Cell::new(0u64);
        let e = simulate(fluid.view(), nw.view(), &cfg, |c| last_good.set(c.step)).unwrap_err();
        assert!(matches!(e, rockvox_lbm::Error::Diverged(_)), "{e:?}");
        let e = e.to_string();
        eprintln!("{e}");
        assert!(e.contains(first) && e.contains("force") && e.contains("tau_w") && e.contains("alpha"), "{e}");
        // Caught at the first check after the last one that was still finite and slow.
        let step: u64 = e.split("step ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert_eq!(step, last_good.get() + cfg.check_interval, "{e}");
    }
}

/// TRT (`--collision trt`): sessile drops follow its own calibration within 2° (as MRT's test),
/// the layered slit gives the analytic k_r within 3 % (M 1 and 0.25), and drops give the MRT's
/// σ/α (R 24 within 0.01 of the constant, R 12 within 2 % of R 24, as `laplace_law`): the
/// interfacial stress is in the equilibrium, which both collisions share.
#[test]
fn trt_calibration_slit_and_laplace() {
    use rockvox_lbm::contact_angle::{angle_for_phi_s, simulate_sessile_drop, FINITE_SIZE_SHIFT};
    let p = ColorParams { relaxation: Relaxation::Trt, ..ColorParams::default() };
    let r = 12.0;
    for phi_s in [-0.6, 0.0, 0.6] {
        let (theta, steps) = simulate_sessile_drop::<f64>(phi_s, p, r, 60_000).unwrap();
        let want = angle_for_phi_s(Relaxation::Trt, phi_s) + FINITE_SIZE_SHIFT / r;
        eprintln!("TRT φ_s {phi_s}: θ {theta:.2}° after {steps} steps (calibration at R {r}: {want:.2}°)");
        assert!((theta - want).abs() < 2.0, "φ_s {phi_s}: {theta} vs {want}");
    }
    let h = 80;
    let q1 = slit_flow_with::<f64>(h, None, 1.0, 1e-8, Relaxation::Trt).flux_w[0];
    for (film, m) in [(16, 1.0), (24, 0.25)] {
        let two = slit_flow_with::<f64>(h, Some(film), m, 1e-8, Relaxation::Trt);
        let sw = 1.0 - two.volume_n / (h as f64 * 4.0);
        let (krw, krn) = (two.flux_w[0] / q1, m * two.flux_n[0] / q1);
        eprintln!("TRT slit M {m} S_w {sw:.3}: k_rw {krw:.4} ({:.4}), k_rn {krn:.4} ({:.4})", krw_exact(sw), krn_exact(sw, m));
        assert!((krw / krw_exact(sw) - 1.0).abs() < 0.03 && (krn / krn_exact(sw, m) - 1.0).abs() < 0.03);
    }
    let sigma = |r: f64| {
        let (rm, dp) = static_drop::<f64>((3.0 * r) as usize + 12, 2, r, ColorParams { alpha: 0.005, ..p }, 1000);
        eprintln!("TRT cylinder R {rm:.3}: σ/α {:.4}", dp * rm / 0.005);
        dp * rm / 0.005
    };
    let (s24, s12) = (sigma(24.0), sigma(12.0));
    assert!((s24 - rockvox_lbm::color_gradient::SIGMA_PER_ALPHA).abs() < 0.01, "σ/α at R 24: {s24}");
    assert!((s12 / s24 - 1.0).abs() < 0.02, "σ/α at R 12: {s12} against {s24} at R 24");
}
