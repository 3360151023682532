//! Corey and LET fits recover known parameters from synthetic noisy points within their stated
//! uncertainty.
//!
//! Method: for each of 40 seeded noise draws (Gaussian, σ = 0.005 absolute on every k_r), fit and
//! count the free parameters whose error exceeds 3 standard errors. For a linearised fit the
//! chance of that is 0.27 % per parameter. So more than 5 % of (draw, parameter) pairs outside 3σ
//! would mean the errors are understated; the mean |error|/σ must lie near 0.8 (the mean of a
//! half-normal). A fit whose uncertainties were made up, or whose optimum is off, fails.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rockvox::analysis::fits::{corey, fit_relperm, let_model, Model, RelpermPoint};

fn synthetic(model: Model, truth: &[f64], n: usize, noise: f64, seed: u64) -> Vec<RelpermPoint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = Normal::new(0.0, noise).unwrap();
    (0..n)
        .map(|i| {
            let s_w = truth[0] + 0.01 + (1.0 - truth[0] - truth[1] - 0.02) * i as f64 / (n - 1) as f64;
            let (w, o) = match model {
                Model::Corey => corey::eval(truth, s_w),
                Model::Let => let_model::eval(truth, s_w),
            };
            let _ = rng.random::<u32>();
            RelpermPoint { s_w, k_rw: w + g.sample(&mut rng), k_rn: o + g.sample(&mut rng) }
        })
        .collect()
}

fn check(model: Model, truth: &[f64], names: &[&str], fixed: &[(&str, f64)], n: usize) {
    let (mut outside, mut total, mut zsum) = (0, 0, 0.0);
    for seed in 0..40 {
        let pts = synthetic(model, truth, n, 0.005, seed);
        let f = fit_relperm(model, &pts, fixed).unwrap();
        assert!(f.fit.converged, "{model:?} seed {seed} fixed {fixed:?}: not converged: {:?}", f.fit);
        for (i, name) in names.iter().enumerate() {
            if fixed.iter().any(|(n, _)| n == name) {
                assert_eq!(f.value(name), truth[i], "{name} was held fixed");
                assert_eq!(f.std_error(name), 0.0);
                continue;
            }
            let z = (f.value(name) - truth[i]).abs() / f.std_error(name);
            assert!(z.is_finite(), "{model:?} seed {seed}: {name} σ = {}", f.std_error(name));
            zsum += z;
            total += 1;
            if z > 3.0 {
                outside += 1;
            }
        }
    }
    let mean_z = zsum / total as f64;
    assert!((outside as f64) <= 0.05 * total as f64, "{model:?}: {outside} of {total} parameters outside 3σ");
    assert!((0.5..1.2).contains(&mean_z), "{model:?}: mean |error|/σ = {mean_z}");
}

#[test]
fn corey_recovers_its_parameters_within_their_uncertainty() {
    let truth = [0.2, 0.15, 0.35, 3.0, 0.85, 2.2];
    // Endpoints held (as from the data's end points), and everything free.
    check(Model::Corey, &truth, &corey::NAMES, &[("s_wir", 0.2), ("s_orw", 0.15)], 12);
    check(Model::Corey, &truth, &corey::NAMES, &[], 16);
}

#[test]
fn let_recovers_its_parameters_within_their_uncertainty() {
    let truth = [0.2, 0.15, 0.4, 2.5, 1.5, 1.2, 0.9, 2.0, 0.8, 1.8];
    check(Model::Let, &truth, &let_model::NAMES, &[("s_wir", 0.2), ("s_orw", 0.15)], 30);
}

#[test]
fn bad_points_and_names_are_refused() {
    let pts = vec![RelpermPoint { s_w: 0.3, k_rw: 0.1, k_rn: 0.5 }, RelpermPoint { s_w: 1.3, k_rw: 0.2, k_rn: 0.1 }];
    assert!(fit_relperm(Model::Corey, &pts, &[]).unwrap_err().to_string().contains("S_w = 1.3"));
    let pts = vec![RelpermPoint { s_w: 0.3, k_rw: 0.1, k_rn: 0.5 }, RelpermPoint { s_w: 0.5, k_rw: 0.2, k_rn: 0.1 }];
    assert!(fit_relperm(Model::Corey, &pts, &[("n_x", 2.0)]).unwrap_err().to_string().contains("no parameter 'n_x'"));
    assert!(fit_relperm(Model::Let, &pts, &[]).unwrap_err().to_string().contains("free parameters"));
}
