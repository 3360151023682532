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
    let st = refinement_study(&mask, 0, &[2, 3], None, &cfg, None, |_| {}).unwrap();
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
