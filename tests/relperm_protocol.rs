//! The relative-permeability protocol on the layered slit: wetting films on both walls, a
//! non-wetting core, given as a fluid state (the layered state that an opening cannot make).
//! Analytic (co-current Poiseuille layers): k_rw = S_w²(3 − S_w)/2,
//! k_rn = S_n[3M/2 + S_n²(1 − 3M/2)], within the 3 %. Measured at 48 nodes across: 0.4 %
//! (M = 1, S_w 0.5) and 0.7 % (M = 0.25, S_w 0.67); the diffuse interface's error falls at second
//! order with the width (docs/color.md), so a thinner slit would approach the bound.

use ndarray::Array3;
use rockvox::analysis::relperm::{point, reference};
use rockvox::lbm::two_phase::TwoPhaseConfig;

#[test]
fn layered_slit_through_the_protocol() {
    let h = 48;
    let shape = (h + 2, 2, 2);
    let pore = Array3::from_shape_fn(shape, |(z, _, _)| z >= 1 && z <= h);
    for (film, m) in [(12usize, 1.0f64), (16, 0.25)] {
        let cfg = TwoPhaseConfig {
            contact_angle_deg: 0.0,
            viscosity_ratio: m,
            force: [1e-6, 0.0, 0.0],
            periodic: [true, true, false],
            max_steps: 300_000,
            check_interval: 1000,
            tol: 1e-7,
            ..Default::default()
        };
        let rf = reference(&pore, &cfg).unwrap();
        assert!(rf.converged);
        let core = Array3::from_shape_fn(shape, |(z, _, _)| z > film && z <= h - film);
        let p = point(&pore, &core, &cfg, &rf, None, "layers", |_| {}).unwrap();
        let sw = p.s_w;
        let (ew, en) = (sw * sw * (3.0 - sw) / 2.0, (1.0 - sw) * (1.5 * m + (1.0 - sw).powi(2) * (1.0 - 1.5 * m)));
        eprintln!("M {m} S_w {sw:.4}: k_rw {:.4} ({ew:.4}), k_rn {:.4} ({en:.4}), {} steps, converged {}", p.k_rw, p.k_rn, p.steps, p.converged);
        assert!(p.converged, "not steady in {} steps", p.steps);
        assert!((p.k_rw - ew).abs() / ew < 0.03, "k_rw {} vs {ew}", p.k_rw);
        assert!((p.k_rn - en).abs() / en < 0.03, "k_rn {} vs {en}", p.k_rn);
    }
}
