//! Single-phase LBM against analytical and published permeabilities. Each tolerance is argued where
//! it is set.

use ndarray::Array3;
use rockvox::generate::channels;
use rockvox::generate::sphere_array::{lattice_spheres, sphere_array, Lattice, SphereSize};
use rockvox::lbm::collision::Operator;
use rockvox::lbm::geometry::{SphereWalls, TubeWall, WallDistance};
use rockvox::lbm::permeability::{permeability_tensor, permeability_tensor_with_walls, PermeabilityConfig, Precision};

fn pore(labels: &Array3<u8>) -> Array3<bool> {
    labels.mapv(|l| l == 0)
}

fn cfg(op: Operator, precision: Precision, tol: f64) -> PermeabilityConfig {
    PermeabilityConfig { operator: op, precision, tol, max_steps: 400_000, ..Default::default() }
}

fn trt(tau: f64) -> Operator {
    Operator::Trt { tau, magic: 3.0 / 16.0 }
}

/// Plane Poiseuille between walls h voxels apart (halfway bounce-back puts the walls at the outer
/// faces of the last pore voxels). TRT with Λ = 3/16 reproduces the parabola
/// u(z) = F/(2ν) z (h − z) at the nodes z = j + ½ exactly, for any τ, so the tolerance is
/// round-off plus the convergence tolerance: 1e-9 relative in f64 with tol = 1e-13.
#[test]
fn plane_poiseuille_is_exact_with_trt() {
    let h = 8usize;
    let l = channels::slit(h, 2, 2, 1);
    for tau in [0.6, 1.0, 1.5, 3.0] {
        // The profile is checked, so the fields must be converged: the plain criterion (the
        // extrapolated one converges k, not the field).
        let c = PermeabilityConfig { force: Some(1e-6), convergence: rockvox::lbm::permeability::Convergence::Plain, ..cfg(trt(tau), Precision::F64, 1e-13) };
        let (r, f) = permeability_tensor(&pore(&l), &[0], None, &c, true).unwrap();
        let f = f.unwrap();
        let nu = r.viscosity;
        let mut worst: f64 = 0.0;
        for j in 0..h {
            let zc = j as f64 + 0.5;
            let exact = 1e-6 / (2.0 * nu) * zc * (h as f64 - zc);
            let got = f.velocity[[j + 1, 0, 0]][0] as f64;
            worst = worst.max(((got - exact) / exact).abs());
        }
        // The f32 field output limits the profile check to f32 round-off (6e-8).
        assert!(worst < 2e-7, "τ={tau}: profile error {worst}");
        // The node-average k is h²/12 (1 + 1/(2h²)); the domain average adds the wall voxels.
        let k_nodes = r.axes[0].k_column[0] * (h + 2) as f64 / h as f64;
        let exact = (h * h) as f64 / 12.0 * (1.0 + 1.0 / (2.0 * (h * h) as f64));
        assert!(((k_nodes - exact) / exact).abs() < 1e-9, "τ={tau}: k {k_nodes} vs {exact}");
        assert!(r.axes[0].mass_drift.abs() < 1e-12, "mass drift {}", r.axes[0].mass_drift);
    }
}

/// BGK's wall position depends on τ (k grows with τ); TRT's does not. In the slit the TRT spread
/// is round-off; BGK's is a known O((τ−½)²/h²) wall slip, several percent at τ = 2, h = 8.
#[test]
fn tau_dependence_bgk_vs_trt() {
    let l = channels::square_duct(8, 2, 1);
    let p = pore(&l);
    let k = |op| permeability_tensor(&p, &[0], None, &cfg(op, Precision::F64, 1e-10), false).unwrap().0.axes[0].k_column[0];
    let trt_k: Vec<f64> = [0.6, 1.0, 2.0].iter().map(|&t| k(trt(t))).collect();
    let bgk_k: Vec<f64> = [0.6, 1.0, 2.0].iter().map(|&t| k(Operator::Bgk { tau: t })).collect();
    let spread = |v: &[f64]| (v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)) / v[1];
    // Issue target: TRT within 0.5 % over τ ∈ [0.6, 2]; in a duct it is far better.
    assert!(spread(&trt_k) < 1e-4, "TRT spread {} ({trt_k:?})", spread(&trt_k));
    assert!(spread(&bgk_k) > 0.02, "BGK spread {} ({bgk_k:?}) should show the τ-dependent wall", spread(&bgk_k));
    // MRT with the magic s_q puts plane walls in place too, but in the duct's 2-D cross-flow its
    // other free rates (s_e, s_ε, s_π, s_m) enter the steady state: 0.9 % apart at a = 8.
    let mrt = k(Operator::Mrt { tau: 1.0 });
    assert!(((mrt - trt_k[1]) / trt_k[1]).abs() < 0.015, "MRT {mrt} vs TRT {}", trt_k[1]);
}

/// Square duct of side a: k/a² = 0.0351442537 (the series (1/12)[1 − (192/π⁵) Σ tanh(nπ/2)/n⁵]),
/// k per duct area. The staircase-free duct still has an O(1/a²) discretization error; the issue
/// requires 1 % at a = 32 and a falling error.
#[test]
fn square_duct_converges_to_series() {
    let series = {
        let mut s = 0.0;
        let mut n = 1.0f64;
        while n < 200.0 {
            s += (n * std::f64::consts::PI / 2.0).tanh() / n.powi(5);
            n += 2.0;
        }
        (1.0 - 192.0 / std::f64::consts::PI.powi(5) * s) / 12.0
    };
    assert!((series - 0.0351442537).abs() < 1e-9);
    let mut errs = Vec::new();
    for a in [8usize, 16, 32] {
        let l = channels::square_duct(a, 2, 1);
        let (r, _) = permeability_tensor(&pore(&l), &[0], None, &cfg(trt(1.5), Precision::F32, 1e-7), false).unwrap();
        let k_area = r.axes[0].k_column[0] * ((a + 2) * (a + 2)) as f64 / (a * a) as f64;
        errs.push(((k_area / (a * a) as f64 - series) / series).abs());
    }
    assert!(errs[2] < 0.01, "a = 32: {} (errors {errs:?})", errs[2]);
    assert!(errs[2] < errs[0], "errors {errs:?} do not fall");
}

/// Circular tube of radius R: k = R²/8 per tube area πR². The staircase boundary error falls with R
/// (non-monotonically, as the staircase changes); the issue requires 2 % at R = 20.
#[test]
fn circular_tube_within_two_percent_at_r20() {
    let r = 20.0;
    let l = channels::circular_tube(r, 2, 1);
    let (res, _) = permeability_tensor(&pore(&l), &[0], None, &cfg(trt(1.5), Precision::F32, 1e-7), false).unwrap();
    let n = l.dim().1 as f64;
    let k_area = res.axes[0].k_column[0] * n * n / (std::f64::consts::PI * r * r);
    let err = (k_area - r * r / 8.0) / (r * r / 8.0);
    assert!(err.abs() < 0.02, "tube R=20: k/(R²/8) − 1 = {err}");
}

/// Simple-cubic sphere arrays against Zick & Homsy (1982): k/a² = 2/(9cK), a the sphere radius.
///
/// With interpolated bounce-back (each link's wall where the sphere is) the 2 % at
/// r ≈ 16 holds for every c tested, and the error falls from r ≈ 8. Measured (f32, τ 1.0, the
/// automatic τ with interpolated walls): c = 0.125: +0.3 %, 0.343: +0.8 % at r 16. The staircase
/// (halfway) walls are τ-independent but worse at r 16 (−1.5 % and −2.5 %), so each case also
/// checks that the interpolation beats them. Tolerance: the 2 %, against errors of
/// ≤ 1 % measured, so that a regression of the wall placement (a sign, a branch) fails.
#[test]
fn sc_sphere_array_zick_homsy() {
    for (c, kz) in [(0.125, 4.292), (0.216, 7.442), (0.343, 15.4)] {
        let lat = Lattice::Sc;
        let mut errs = Vec::new();
        let mut halfway16 = 0.0;
        for r0 in [8.0, 16.0] {
            // A cell of whole voxels holding a sphere of radius ≈ r0 at exactly this solid fraction.
            let cell = (r0 * (4.0 * std::f64::consts::PI / (3.0 * c)).cbrt()).round() as usize;
            let (l, r) = sphere_array(lat, cell, [1, 1, 1], SphereSize::SolidFraction(c)).unwrap();
            let walls = SphereWalls::new(lattice_spheres(lat, cell, [1, 1, 1], r), [cell as f64; 3], [true; 3]);
            let c_auto = PermeabilityConfig { auto_tau: true, ..cfg(trt(1.5), Precision::F32, 1e-6) };
            let (res, _) = permeability_tensor_with_walls(&pore(&l), Some(&walls), &[0], None, &c_auto, false).unwrap();
            assert_eq!(res.config.operator.tau(), 1.0, "automatic τ with interpolated walls");
            assert!(res.axes[0].interpolated_links > 0);
            let expected = 2.0 / (9.0 * c * kz) * r * r;
            errs.push(res.axes[0].k_column[0] / expected - 1.0);
            if r0 == 16.0 {
                let (h, _) = permeability_tensor(&pore(&l), &[0], None, &cfg(trt(1.5), Precision::F32, 1e-6), false).unwrap();
                halfway16 = h.axes[0].k_column[0] / expected - 1.0;
            }
        }
        eprintln!("c={c}: interpolated {errs:?}, halfway at r 16 {halfway16:+.4}");
        assert!(errs[1].abs() < errs[0].abs(), "c={c}: errors {errs:?} do not fall with radius");
        assert!(errs[1].abs() < 0.02, "c={c}: error {:+.4} at r = 16", errs[1]);
        assert!(errs[1].abs() < halfway16.abs(), "c={c}: interpolated {:+.4} vs halfway {halfway16:+.4}", errs[1]);
    }
}

/// Plane walls normal to z at `lo` and `hi` (voxel coordinates), for the offset-wall slit.
struct PlaneWalls {
    lo: f64,
    hi: f64,
}

impl WallDistance for PlaneWalls {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let wall = if e[2] > 0.0 { self.hi } else if e[2] < 0.0 { self.lo } else { return None };
        let t = (wall - x[2]) / e[2];
        (t > 0.0 && t <= 1.0).then_some(t)
    }
}

/// Plane Poiseuille with the walls off the halfway points, at q = 0.25 to 0.9 from the nearest
/// nodes (both branches of the interpolation): the flux must be that of the channel between the
/// true walls, H = h − 2δ, summed node by node from the parabola. Halfway walls would be off by
/// about 6|δ|/h (9 % at δ = ¼, h = 16). The linear interpolation is second order but not exact
/// for a parabola: measured at h = 16, τ ≤ 1, up to 0.9 %, and 4× less at h = 32. So the test
/// holds h = 16 to 1 % and asks the error to fall at least 3× from h = 16 to 32.
#[test]
fn offset_walls_slit_poiseuille() {
    for (delta, tau) in [(0.25, 0.8), (-0.25, 0.8), (0.1, 1.0), (-0.4, 1.0)] {
        let mut errs = Vec::new();
        for h in [16usize, 32] {
            let l = channels::slit(h, 2, 2, 1);
            // The halfway walls are at z = 1 and z = h + 1; move both by δ into the channel.
            let walls = PlaneWalls { lo: 1.0 + delta, hi: (h + 1) as f64 - delta };
            let c = PermeabilityConfig { force: Some(1e-6), ..cfg(trt(tau), Precision::F64, 1e-11) };
            let (r, _) = permeability_tensor_with_walls(&pore(&l), Some(&walls), &[0], None, &c, false).unwrap();
            assert_eq!(r.axes[0].interpolated_links, 2 * 5 * 4, "5 links per wall node, 4 nodes per wall");
            let width = h as f64 - 2.0 * delta;
            // Σ over nodes of s(H − s)/2, s the distance of node j from the lower wall.
            let sum: f64 = (0..h).map(|j| 0.5 - delta + j as f64).map(|s| 0.5 * s * (width - s)).sum();
            errs.push(r.axes[0].k_column[0] * (h + 2) as f64 / sum - 1.0);
        }
        assert!(errs[0].abs() < 0.01, "offset {delta}, τ {tau}: flux error {:+.5} at h 16", errs[0]);
        assert!(errs[1].abs() < errs[0].abs() / 3.0, "offset {delta}, τ {tau}: errors {errs:?} not second order");
    }
}

/// The circular tube with interpolated walls: within 0.5 % of R²/8 at R = 10 already, where
/// the staircase needs R = 20 for 2 %.
#[test]
fn circular_tube_interpolated_walls() {
    let r = 10.0;
    let l = channels::circular_tube(r, 2, 1);
    let n = l.dim().1 as f64;
    let walls = TubeWall { radius: r, centre_y: n / 2.0, centre_z: n / 2.0 };
    let (res, _) = permeability_tensor_with_walls(&pore(&l), Some(&walls), &[0], None, &cfg(trt(1.0), Precision::F64, 1e-9), false).unwrap();
    let k_area = res.axes[0].k_column[0] * n * n / (std::f64::consts::PI * r * r);
    let err = (k_area - r * r / 8.0) / (r * r / 8.0);
    assert!(err.abs() < 0.005, "tube R=10 interpolated: k/(R²/8) − 1 = {err}");
}

/// A geometry symmetric in x, y, z gives equal diagonal permeabilities (to the convergence
/// tolerance) and a diagonal tensor.
#[test]
fn symmetric_geometry_gives_isotropic_tensor() {
    let (l, _) = sphere_array(Lattice::Bcc, 16, [1, 1, 1], SphereSize::SolidFraction(0.3)).unwrap();
    let (r, _) = permeability_tensor(&pore(&l), &[0, 1, 2], None, &cfg(trt(1.5), Precision::F64, 1e-9), false).unwrap();
    let t = r.tensor.unwrap();
    for i in 0..3 {
        assert!(((t[i][i] - t[0][0]) / t[0][0]).abs() < 1e-6, "k_{i}{i} = {} vs k_xx = {}", t[i][i], t[0][0]);
        for j in 0..3 {
            if i != j {
                assert!((t[i][j] / t[0][0]).abs() < 1e-6, "off-diagonal k_{i}{j} = {}", t[i][j]);
            }
        }
    }
}

#[test]
fn no_percolating_path_fails_at_once() {
    // A closed pore in solid.
    let mut p = Array3::from_elem((10, 10, 10), false);
    for z in 3..6 {
        for y in 3..6 {
            for x in 3..6 {
                p[[z, y, x]] = true;
            }
        }
    }
    let t = std::time::Instant::now();
    let e = permeability_tensor(&p, &[0], None, &PermeabilityConfig::default(), false).unwrap_err();
    assert!(e.to_string().contains("no pore path"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 1.0);
}

/// Divergence is caught within one check interval with a message naming the cause and the fix.
#[test]
fn divergence_is_detected() {
    let l = channels::square_duct(12, 2, 1);
    let c = PermeabilityConfig { force: Some(5e-3), ..cfg(trt(0.52), Precision::F32, 1e-6) };
    let e = permeability_tensor(&pore(&l), &[0], None, &c, false).unwrap_err().to_string();
    assert!(e.contains("Mach") || e.contains("diverged"), "{e}");
    assert!(e.contains("body force"), "{e}");
    let bad_tau = PermeabilityConfig { operator: Operator::Bgk { tau: 0.5 }, ..Default::default() };
    assert!(permeability_tensor(&pore(&l), &[0], None, &bad_tau, false).unwrap_err().to_string().contains("0.5"));
}

/// A run interrupted after a checkpoint and resumed gives bit-identical results.
#[test]
fn checkpoint_resume_is_bit_identical() {
    use rockvox::lbm::permeability::CheckpointConfig;
    let (l, _) = sphere_array(Lattice::Sc, 20, [1, 1, 1], SphereSize::SolidFraction(0.2)).unwrap();
    let p = pore(&l);
    let d = tempfile::tempdir().unwrap();
    let base = cfg(trt(1.5), Precision::F32, 1e-7);
    let (full, _) = permeability_tensor(&p, &[0], None, &base, false).unwrap();
    // First part: stop early (max_steps), checkpointing every 200 steps.
    let cp = CheckpointConfig { path: d.path().join("ck"), every_s: 1e9, every_steps: Some(200), resume: true };
    let part = PermeabilityConfig { max_steps: 600, checkpoint: Some(cp.clone()), ..base.clone() };
    let (first, _) = permeability_tensor(&p, &[0], None, &part, false).unwrap();
    assert!(!first.axes[0].converged && d.path().join("ck-x").is_file());
    // Resume to the end.
    let rest = PermeabilityConfig { checkpoint: Some(cp), ..base.clone() };
    let (resumed, _) = permeability_tensor(&p, &[0], None, &rest, false).unwrap();
    assert_eq!(resumed.axes[0].steps, full.axes[0].steps);
    assert_eq!(resumed.axes[0].k_column[0].to_bits(), full.axes[0].k_column[0].to_bits(), "{} vs {}", resumed.axes[0].k_column[0], full.axes[0].k_column[0]);
    // A checkpoint of another run is refused, not silently used.
    let ck = || Some(CheckpointConfig { path: d.path().join("ck"), every_s: 1e9, every_steps: Some(200), resume: true });
    let other = PermeabilityConfig { force: Some(2e-5), checkpoint: ck(), ..base.clone() };
    let e = permeability_tensor(&p, &[0], None, &other, false).unwrap_err().to_string();
    assert!(e.contains("another run"), "{e}");
    // Nor one of the same size on other voxels: the periodic sample shifted by one voxel along y
    // has the same number of nodes, at other places.
    let _ = std::fs::remove_file(d.path().join("ck-x"));
    permeability_tensor(&p, &[0], None, &part, false).unwrap();
    let ny = p.dim().1;
    let moved = ndarray::Array3::from_shape_fn(p.dim(), |(z, y, x)| p[[z, (y + 1) % ny, x]]);
    let e = permeability_tensor(&moved, &[0], None, &PermeabilityConfig { checkpoint: ck(), ..base.clone() }, false).unwrap_err().to_string();
    assert!(e.contains("another run"), "{e}");
    // Nor with the lateral walls switched on.
    let e = permeability_tensor(&p, &[0], None, &PermeabilityConfig { walls: true, checkpoint: ck(), ..base.clone() }, false).unwrap_err().to_string();
    assert!(e.contains("another run"), "{e}");
    // A checkpoint at or past the step limit is an error, not k = 0.
    let e = permeability_tensor(&p, &[0], None, &PermeabilityConfig { max_steps: 400, ..part.clone() }, false).unwrap_err().to_string();
    assert!(e.contains("max_steps 400"), "{e}");
    // A tighter tolerance resumes the same checkpoint (the stopping rule is not in the key).
    let tight = PermeabilityConfig { tol: 1e-8, checkpoint: ck(), ..base.clone() };
    assert!(permeability_tensor(&p, &[0], None, &tight, false).unwrap().0.axes[0].steps >= full.axes[0].steps);
}

/// Settings that would measure nothing are refused before any work.
#[test]
fn unmeasurable_settings_are_errors() {
    let (l, _) = sphere_array(Lattice::Sc, 8, [1, 1, 1], SphereSize::SolidFraction(0.2)).unwrap();
    let p = pore(&l);
    let base = cfg(trt(1.0), Precision::F32, 1e-4);
    let e = permeability_tensor(&p, &[3], None, &base, false).unwrap_err().to_string();
    assert!(e.contains("axis 3"), "{e}");
    assert!(permeability_tensor(&p, &[], None, &base, false).unwrap_err().to_string().contains("no flow axis"));
    let e = permeability_tensor(&p, &[0], None, &PermeabilityConfig { max_steps: 0, ..base.clone() }, false).unwrap_err().to_string();
    assert!(e.contains("max_steps 0"), "{e}");
    // No solid and no walls: nothing resists the flow (it would run into the Mach limit).
    let open = ndarray::Array3::from_elem((6, 6, 6), true);
    let e = permeability_tensor(&open, &[0], None, &base, false).unwrap_err().to_string();
    assert!(e.contains("no solid") && e.contains("unbounded"), "{e}");
    let walled = PermeabilityConfig { walls: true, ..base };
    assert!(permeability_tensor(&open, &[0], None, &walled, false).is_ok());
}

/// Determinism: the same run twice gives the same bits.
#[test]
fn runs_are_deterministic() {
    let (l, _) = sphere_array(Lattice::Bcc, 16, [1, 1, 1], SphereSize::SolidFraction(0.3)).unwrap();
    let c = cfg(trt(1.5), Precision::F32, 1e-6);
    let a = permeability_tensor(&pore(&l), &[1], None, &c, false).unwrap().0.axes[0].k_column;
    let b = permeability_tensor(&pore(&l), &[1], None, &c, false).unwrap().0.axes[0].k_column;
    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
}

/// The MRT machinery (moment matrix, inverse, forcing in moment space) with TRT's rates is TRT:
/// same k to round-off on a sphere array, where every moment matters.
#[test]
fn mrt_with_trt_rates_equals_trt() {
    use rockvox::lbm::aa_solver::AaSolver;
    use rockvox::lbm::collision::{Mrt, Trt};
    use rockvox::lbm::sparse_lattice::SparseLattice;
    let (l, _) = sphere_array(Lattice::Sc, 12, [1, 1, 1], SphereSize::SolidFraction(0.3)).unwrap();
    let p = pore(&l);
    let run = |mrt: bool| -> Vec<f64> {
        let lat = SparseLattice::new(p.view(), [true; 3]).unwrap();
        let mut s = AaSolver::<f64>::new(lat);
        let f = [1e-5, 2e-6, 0.0];
        for _ in 0..150 {
            if mrt {
                s.step_pair(&Mrt::<f64>::trt_equivalent(1.3, 3.0 / 16.0), f, false);
            } else {
                s.step_pair(&Trt::<f64>::new(1.3, 3.0 / 16.0), f, false);
            }
        }
        s.populations().to_vec()
    };
    let (a, b) = (run(false), run(true));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = a.iter().map(|x| x.abs()).fold(0.0, f64::max);
    // 300 steps of different round-off paths (19×19 matrix products vs the TRT formulas).
    assert!(worst <= 1e-10 * scale, "MRT-as-TRT differs by {worst} (scale {scale})");
}

/// The geometry-chosen τ converges in fewer steps to the same k. A tight medium in a domain long
/// against its pores (overlapping spheres of radius 5, φ 0.35, 128 voxels along x) gets a small
/// τ (0.63); TRT's k does not depend on τ on straight walls, and on these resolved grains the two
/// runs agree to 7·10⁻⁴ (f64, tol 1e-7, so the convergence error is about 10⁻⁵). The bound 0.2 %
/// allows the staircase walls' residual τ dependence: with radius-3 grains (pores 2–3 voxels)
/// it reached 1 %, inside the resolution error there. Measured: 2 600 steps against 16 500.
/// Open sphere arrays keep the upper bound.
#[test]
fn auto_tau_is_faster_for_the_same_k() {
    use rockvox::generate::porous_media::overlapping_spheres;
    use rockvox::lbm::permeability::{auto_tau, PermOptions, AUTO_TAU_RANGE};
    let (l, _) = overlapping_spheres([128, 32, 32], 5.0, 0.35, 5).unwrap();
    let p = pore(&l);
    let opts = PermOptions { tol: Some(1e-7), precision: Some(Precision::F64), ..Default::default() };
    let auto = opts.config().unwrap();
    assert!(auto.auto_tau);
    let (ra, _) = permeability_tensor(&p, &[0], None, &auto, false).unwrap();
    let fixed = PermeabilityConfig { auto_tau: false, ..auto.clone() };
    let (rf, _) = permeability_tensor(&p, &[0], None, &fixed, false).unwrap();
    let tau = ra.config.operator.tau();
    assert!(tau < 1.0, "τ {tau} chosen for a tight medium");
    let (a, f) = (&ra.axes[0], &rf.axes[0]);
    assert!(a.converged && f.converged);
    let dk = a.k_column[0] / f.k_column[0] - 1.0;
    eprintln!("auto τ {tau}: k {} steps {}; τ 1.5: k {} steps {}", a.k_column[0], a.steps, f.k_column[0], f.steps);
    assert!(dk.abs() < 2e-3, "k at τ {tau} differs by {dk:+.2e} from τ 1.5");
    assert!(a.steps * 2 < f.steps, "steps {} at τ {tau} against {} at 1.5", a.steps, f.steps);
    // A simple-cubic array of radius-16 spheres at c 0.216: D_h ≈ 50 voxels in a 43-voxel cell.
    assert_eq!(auto_tau(50.0, 43.0), AUTO_TAU_RANGE.1);
}

/// Extrapolated convergence. A medium in series along the flow axis, fine grains then coarse,
/// has a slow mode, as rock has: the flux must match in both halves, so pressure builds up and
/// redistributes by Darcy diffusion over the whole length. The plain criterion stops when the
/// change per interval reaches the tolerance, which leaves k about (time constant × tolerance)
/// short of its limit; the Aitken-extrapolated limit meets the same tolerance sooner and closer.
/// Reference: the same run to tol 1e-9 (f64, plain). Required: fewer steps than plain, and an
/// error below plain's and below 3× the tolerance.
#[test]
fn extrapolated_convergence_is_sooner_and_closer() {
    use rockvox::generate::porous_media::overlapping_spheres;
    use rockvox::lbm::permeability::Convergence;
    let (fine, _) = overlapping_spheres([64, 16, 16], 2.5, 0.4, 1).unwrap();
    let (coarse, _) = overlapping_spheres([64, 16, 16], 5.0, 0.4, 2).unwrap();
    let l = ndarray::concatenate(ndarray::Axis(2), &[fine.view(), coarse.view()]).unwrap();
    let p = pore(&l);
    let base = cfg(trt(0.6), Precision::F64, 1e-5);
    let run = |c: &PermeabilityConfig| permeability_tensor(&p, &[0], None, c, false).unwrap().0.axes[0].clone();
    let reference = run(&PermeabilityConfig { tol: 1e-9, convergence: Convergence::Plain, ..base.clone() });
    let plain = run(&PermeabilityConfig { convergence: Convergence::Plain, ..base.clone() });
    let ext = run(&base);
    let k0 = reference.k_column[0];
    let (ep, ee) = (plain.k_column[0] / k0 - 1.0, ext.k_column[0] / k0 - 1.0);
    eprintln!("reference {} steps; plain {} steps error {ep:+.2e}; extrapolated {} ({}) steps error {ee:+.2e}", reference.steps, plain.steps, ext.steps, ext.extrapolated);
    assert!(ext.extrapolated && !plain.extrapolated && ext.converged);
    assert!(ext.steps < plain.steps, "extrapolated {} steps, plain {}", ext.steps, plain.steps);
    assert!(ee.abs() < ep.abs() && ee.abs() < 3e-5, "errors: extrapolated {ee:+.2e}, plain {ep:+.2e}");
}
