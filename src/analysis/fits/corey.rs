//! Corey: k_rw = k_rw° S_w*^N_w, k_rn = k_rn° (1 − S_w*)^N_n, S_w* as in [`super::normalised`].

use super::{normalised, RelpermPoint};

pub const NAMES: [&str; 6] = ["s_wir", "s_orw", "k_rw0", "n_w", "k_rn0", "n_n"];

pub fn eval(p: &[f64], s_w: f64) -> (f64, f64) {
    let s = normalised(s_w, p[0], p[1]);
    (p[2] * s.powf(p[3]), p[4] * (1.0 - s).powf(p[5]))
}

/// Starting values and bounds: endpoints inside the data's saturation range (every point
/// mobile), end-point permeabilities from the data, exponents 2.
pub(super) fn start(pts: &[RelpermPoint]) -> (Vec<&'static str>, Vec<f64>, Vec<(f64, f64)>) {
    let lo = pts.iter().map(|p| p.s_w).fold(1.0, f64::min);
    let hi = pts.iter().map(|p| p.s_w).fold(0.0, f64::max);
    let kw = pts.iter().map(|p| p.k_rw).fold(0.0, f64::max).max(1e-3);
    let kn = pts.iter().map(|p| p.k_rn).fold(0.0, f64::max).max(1e-3);
    (
        NAMES.to_vec(),
        vec![0.5 * lo, 0.5 * (1.0 - hi), kw, 2.0, kn, 2.0],
        vec![(0.0, lo), (0.0, 1.0 - hi), (0.0, 2.0), (0.3, 12.0), (0.0, 2.0), (0.3, 12.0)],
    )
}
