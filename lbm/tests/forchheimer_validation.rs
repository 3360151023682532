//! Validation of the Forchheimer protocol (issue: flow analyses, non-Darcy flow).

use ndarray::Array3;
use rockvox_lbm::forchheimer::{forchheimer, ForchheimerConfig, ForchheimerResult};
use rockvox_lbm::geometry::{Sphere, SphereWalls};

/// One sphere per periodic n³ cell at solid fraction `c` (a simple-cubic array), walls placed on
/// the true surface (interpolated bounce-back).
fn simple_cubic(n: usize, c: f64, re: [f64; 2], points: usize) -> ForchheimerResult {
    let r = (c * (n * n * n) as f64 * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
    let centre = [n as f64 / 2.0; 3];
    let pore = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
        let d2: f64 = [x, y, z].iter().zip(centre).map(|(&i, c)| (i as f64 + 0.5 - c).powi(2)).sum();
        d2 >= r * r
    });
    let walls = SphereWalls::new(vec![Sphere { centre, radius: r }], [n as f64; 3], [true; 3]);
    let cfg = ForchheimerConfig { reynolds: re, points, ..Default::default() };
    let res = forchheimer(&pore, Some(&walls), None, &cfg).unwrap();
    eprintln!("c {c}: φ {:.3}, D_e {:.2}, fit {:?}, onset {:?}, stopped {:?}, {:.1} s", res.porosity, res.equivalent_diameter, res.fit, res.onset_reynolds, res.stopped, res.wall_time_s);
    for p in &res.points {
        eprintln!(
            "  Re {:8.4} τ {:.4} k/k0 {:.6} E {:.4} n {:?} Ma {:.3} Δρ {:.1e} steps {} {:.2} s",
            p.reynolds, p.tau, p.k_ratio, p.non_darcy, p.inertial_exponent, p.max_mach, p.density_variation, p.steps, p.wall_time_s
        );
    }
    // Every point is usable: steady, below Mach 0.1 and 1 % density variation.
    assert!(res.stopped.is_none() && res.points.len() == points && res.points.iter().all(|p| p.fitted));
    res
}

/// Simple-cubic arrays, 16³ cells (sphere radius 5 and 7 voxels).
/// - Mei & Auriault (1991): in the weak-inertia regime the correction to Darcy's law is cubic in
///   the velocity, so 1/k_app − 1/k grows as Re²; then the Forchheimer regime, as Re¹. Measured:
///   a local exponent 2.11 and 1.98 at Re 0.7 and 1.7, falling to 0.92 by Re 30.
/// - The 1 % fall of k_app at Re = 2.5 (c 0.125) and 1.6 (c 0.35), inside the 1–10 that Bear
///   (1972, §5.11) gives as the grain-diameter Reynolds number where Darcy's law stops holding.
/// - β > 0, many standard errors from 0, and larger at the larger solid fraction.
#[test]
fn simple_cubic_arrays_go_from_darcy_through_weak_inertia_to_forchheimer() {
    let lo = simple_cubic(16, 0.125, [0.1, 30.0], 7);
    let hi = simple_cubic(16, 0.35, [0.1, 10.0], 4);
    let expo: Vec<f64> = lo.points.iter().filter_map(|p| p.inertial_exponent).collect();
    assert!(expo.len() >= 4, "{expo:?}");
    assert!((expo[0] - 2.0).abs() < 0.15, "weak inertia: exponent {} not 2", expo[0]);
    assert!(expo[expo.len() - 1] < 1.3, "Forchheimer regime: exponent {} not near 1", expo[expo.len() - 1]);
    for r in [&lo, &hi] {
        let onset = r.onset_reynolds.unwrap();
        assert!((1.0..10.0).contains(&onset), "onset Re {onset}");
        let f = r.fit.as_ref().unwrap();
        assert!(f.beta > 5.0 * f.beta_stderr, "β {} ± {}", f.beta, f.beta_stderr);
    }
    let (bl, bh) = (lo.fit.unwrap().beta, hi.fit.unwrap().beta);
    assert!(bh > 3.0 * bl, "β {bh} (c 0.35) not well above {bl} (c 0.125)");
}
