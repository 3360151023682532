//! Validation of the refinement study (issue: flow analyses, the resolution error of k).

use ndarray::Array3;
use rockvox::analysis::resolution::refinement_study;
use rockvox::lbm::permeability::PermeabilityConfig;

/// A square duct a voxels wide, walls one voxel thick, periodic along x: its staircase is its
/// exact shape at every refinement, so the refined runs converge to the analytic k. Poiseuille
/// flow in a square duct: Q = (a⁴G/12μ)[1 − (192/π⁵) Σ_{n odd} tanh(nπ/2)/n⁵], so per unit
/// cross-section of the duct k = 0.0351443 a², and per voxel of the domain φ times that.
#[test]
fn refining_a_coarse_square_duct_extrapolates_to_the_analytic_k() {
    let a = 2;
    let n = a + 2;
    let mask = Array3::from_shape_fn((n, n, 2), |(z, y, _)| (1..=a).contains(&z) && (1..=a).contains(&y));
    let phi = (a * a) as f64 / (n * n) as f64;
    let exact = 0.035_144_253_7 * (a * a) as f64 * phi;
    let cfg = PermeabilityConfig { tol: 1e-9, precision: rockvox::lbm::permeability::Precision::F64, ..Default::default() };
    let st = refinement_study(&mask, 0, &[2, 3], None, &cfg, None, None, |_| {}).unwrap();
    let err = |k: f64| k / exact - 1.0;
    for r in &st.runs {
        eprintln!("×{}: k {:.6} ({:+.2} %), {} steps", r.factor, r.k_native_voxel2, 100.0 * err(r.k_native_voxel2), r.steps);
    }
    let e = st.extrapolation.unwrap();
    eprintln!(
        "extrapolated {:.6} ({:+.3} %), order {:.2} (observed {:?}), bracket {:+.2} % to {:+.2} %, native error {:+.2} %",
        e.k, 100.0 * err(e.k), e.order, e.order_observed, 100.0 * err(e.bracket[0]), 100.0 * err(e.bracket[1]), 100.0 * e.native_error.unwrap()
    );
    let native = err(st.runs[0].k_native_voxel2).abs();
    // The duct two voxels wide is 11 % off (most of it the voxel average of the velocity, a
    // midpoint rule: a slit of the same width gives +1/(2w²) = 12.5 %); its errors at ×1, ×2, ×3
    // fall faster than any one order (11.2, 4.9, 2.4 %), so the observed order (0.74) is clamped
    // to 1. The analytic k lies in the bracket of orders 1–2, and the extrapolation is four times
    // closer than the native run.
    assert!(native > 0.05, "native error {native}: the test needs a coarse duct");
    assert!(e.bracket[0] <= exact && exact <= e.bracket[1], "{:?} does not hold {exact}", e.bracket);
    assert!(err(e.k).abs() < native / 4.0, "extrapolated error {} against native {native}", err(e.k));
}

/// The indicator flags the duct 2 voxels wide (all its flux through pores under 3 voxels) and
/// clears the same duct refined ×3.
#[test]
fn the_throat_indicator_flags_the_coarse_duct_only() {
    use rockvox::analysis::resolution::{refine, throat_indicator};
    use rockvox::lbm::permeability::permeability_tensor;
    let mask = Array3::from_shape_fn((4, 4, 2), |(z, y, _)| (1..=2).contains(&z) && (1..=2).contains(&y));
    let cfg = PermeabilityConfig { node_flux: true, ..Default::default() };
    for (m, narrow) in [(mask.clone(), true), (refine(mask.view(), 3), false)] {
        let (r, _) = permeability_tensor(&m, &[0], None, &cfg, false).unwrap();
        let f = r.axes[0].node_flux.as_ref().unwrap();
        let t = throat_indicator(m.view(), [true; 3], None, f.voxel.iter().zip(&f.u).map(|(&v, &u)| (v as usize, u)));
        assert_eq!(t.warning.is_some(), narrow, "{t:?}");
        assert!((t.narrow_fraction - if narrow { 1.0 } else { 0.0 }).abs() < 1e-9, "{t:?}");
    }
}

mod partial_volume {
    use ndarray::Array3;
    use rockvox::analysis::resolution::{refine, refine_partial_volume, refinement_study, richardson};
    use rockvox::generate::sphere_array::{lattice_spheres, sphere_array, Lattice, SphereSize};
    use rockvox::lbm::collision::Operator;
    use rockvox::lbm::geometry::{PartialVolumeWalls, SphereWalls, TubeWall, WallDistance};
    use rockvox::lbm::permeability::{permeability_tensor_with_walls, PermeabilityConfig, Precision};

    fn cfg() -> PermeabilityConfig {
        PermeabilityConfig { operator: Operator::Trt { tau: 1.0, magic: 3.0 / 16.0 }, precision: Precision::F64, tol: 1e-8, ..Default::default() }
    }

    fn k(mask: &Array3<bool>, walls: Option<&dyn WallDistance>) -> f64 {
        permeability_tensor_with_walls(mask, walls, &[0], None, &cfg(), false).unwrap().0.axes[0].k_column[0]
    }

    /// The solid fraction of each voxel of `inside_solid` by 12³ sub-samples: the image a CT
    /// of the exact shape gives with a linear partial-volume response.
    fn partial_volume(dim: (usize, usize, usize), inside_solid: impl Fn(f64, f64, f64) -> bool + Sync) -> Array3<f32> {
        let m = 12;
        Array3::from_shape_fn(dim, |(z, y, x)| {
            let mut n = 0;
            for a in 0..m {
                for b in 0..m {
                    for c in 0..m {
                        let s = |i: usize, o: usize| i as f64 + (o as f64 + 0.5) / m as f64;
                        n += usize::from(inside_solid(s(x, c), s(y, b), s(z, a)));
                    }
                }
            }
            n as f32 / (m * m * m) as f32
        })
    }

    /// A circular tube of radius 3.3 voxels in a 10 × 10 cross-section (periodic along x):
    /// k = (πR²/A)·R²/8 per domain area. Measured (TRT τ 1, f64): the staircase (halfway) −15.0 %,
    /// walls from the partial-volume image −3.0 %, the exact circle's walls −0.8 %. The walls
    /// from the image must cut the staircase's error at least threefold and stay within 4 %.
    ///
    /// Refinement, for contrast: nearest-neighbour refinement keeps the staircase, so its runs go
    /// to the staircase's k (−15.0, −19.0, −20.1 % at ×1, 2, 3), not the tube's; refining from the
    /// image moves the walls but not monotonically at this size (−15.0, −10.4, −12.4 %), and
    /// further out (×4, 6, 8, 12: −4.9, −8.8, −9.4, −8.2 %) it settles near −8 %: the ½ level of
    /// the trilinearly interpolated image is a smaller circle than the tube, so refinement from
    /// the image converges to the image's shape, not the tube's. On a curved wall this coarse the
    /// image's walls are the fix.
    #[test]
    fn tube_walls_from_the_partial_volume_image() {
        let (r, n) = (3.3, 10usize);
        let c = n as f64 / 2.0;
        let outside = |_x: f64, y: f64, z: f64| (y - c).powi(2) + (z - c).powi(2) > r * r;
        let s = partial_volume((n, n, 2), outside);
        let mask = s.mapv(|v| v < 0.5);
        let exact = std::f64::consts::PI * r * r / (n * n) as f64 * r * r / 8.0;
        let err = |k: f64| k / exact - 1.0;
        let halfway = err(k(&mask, None));
        let pv = err(k(&mask, Some(&PartialVolumeWalls::new(s.view(), [true; 3]))));
        let circle = err(k(&mask, Some(&TubeWall { radius: r, centre_y: c, centre_z: c })));
        let nn: Vec<f64> = [1usize, 2, 3].iter().map(|&f| k(&refine(mask.view(), f), None) / (f * f) as f64).collect();
        let sm: Vec<f64> = [2usize, 3].iter().map(|&f| k(&refine_partial_volume(s.view(), f, [true; 3]), None) / (f * f) as f64).collect();
        let lim = richardson(&[(1.0, nn[0]), (0.5, nn[1]), (1.0 / 3.0, nn[2])]).unwrap();
        eprintln!("tube R {r}: halfway {:+.2} %, partial-volume walls {:+.2} %, circle walls {:+.2} %", 100.0 * halfway, 100.0 * pv, 100.0 * circle);
        eprintln!("  nearest-neighbour ×1,2,3 {:+.2} {:+.2} {:+.2} % → {:+.2} %; from the image ×2,3 {:+.2} {:+.2} %", 100.0 * err(nn[0]), 100.0 * err(nn[1]), 100.0 * err(nn[2]), 100.0 * err(lim.k), 100.0 * err(sm[0]), 100.0 * err(sm[1]));
        assert!(pv.abs() < halfway.abs() / 3.0 && pv.abs() < 0.04, "walls from the image {pv:+.4} against halfway {halfway:+.4}");
        assert!(circle.abs() < 0.015, "the exact circle's walls {circle:+.4}");
        assert!(err(lim.k) < -0.1, "nearest-neighbour refinement converges to the staircase ({:+.4}), not the tube", err(lim.k));
    }

    /// A simple-cubic array of spheres of radius 7.8 voxels at solid fraction 0.216 against
    /// Zick & Homsy (1982), k = 2a²/(9cK), K = 7.442. Measured (TRT τ 1, f64): halfway +3.2 %,
    /// walls from the partial-volume image +4.05 %, the exact spheres' walls +4.4 % (at this
    /// radius the staircase's error partly cancels; docs/lbm.md has the exact walls winning from
    /// r ≈ 16). The claim tested: the image's walls give what the exact surface gives (within
    /// 1 %), and refining from the image (×2, halfway) extrapolates to a bracket (−0.84 … +0.50 %)
    /// that holds the published k.
    #[test]
    fn sphere_array_walls_from_the_partial_volume_image() {
        let c0 = 0.216;
        let cell = (8.0 * (4.0 * std::f64::consts::PI / (3.0 * c0)).cbrt()).round() as usize;
        let (l, r) = sphere_array(Lattice::Sc, cell, [1, 1, 1], SphereSize::SolidFraction(c0)).unwrap();
        let a = cell as f64;
        // The sphere at the cell's centre.
        let inside = |x: f64, y: f64, z: f64| (x - a / 2.0).powi(2) + (y - a / 2.0).powi(2) + (z - a / 2.0).powi(2) < r * r;
        let s = partial_volume(l.dim(), inside);
        let mask = s.mapv(|v| v < 0.5);
        let exact = 2.0 * r * r / (9.0 * c0 * 7.442);
        let err = |k: f64| k / exact - 1.0;
        let spheres = SphereWalls::new(lattice_spheres(Lattice::Sc, cell, [1, 1, 1], r), [a; 3], [true; 3]);
        let halfway = err(k(&mask, None));
        let pv = err(k(&mask, Some(&PartialVolumeWalls::new(s.view(), [true; 3]))));
        let exact_walls = err(k(&mask, Some(&spheres)));
        let st = refinement_study(&mask, 0, &[2], None, &cfg(), None, Some((s.view(), [true; 3])), |_| {}).unwrap();
        let e = st.extrapolation.unwrap();
        eprintln!("SC c {c0}, r {r:.2}: halfway {:+.2} %, partial-volume walls {:+.2} %, sphere walls {:+.2} %", 100.0 * halfway, 100.0 * pv, 100.0 * exact_walls);
        eprintln!("  refined from the image {:?} → {:+.2} % [{:+.2}, {:+.2}]", st.runs.iter().map(|r| format!("{:+.2}", 100.0 * err(r.k_native_voxel2))).collect::<Vec<_>>(), 100.0 * err(e.k), 100.0 * err(e.bracket[0]), 100.0 * err(e.bracket[1]));
        assert!((pv - exact_walls).abs() < 0.01, "image walls {pv:+.4} against the spheres' {exact_walls:+.4}");
        assert!(e.bracket[0] <= exact && exact <= e.bracket[1], "bracket {:?} against {exact}", e.bracket);
    }
}
