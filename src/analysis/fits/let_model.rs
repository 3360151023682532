//! LET (Lomeland, Ebeltoft & Thomas 2005):
//! k_rw = k_rw° S_w*^L_w / (S_w*^L_w + E_w (1 − S_w*)^T_w),
//! k_rn = k_rn° (1 − S_w*)^L_n / ((1 − S_w*)^L_n + E_n S_w*^T_n).

use super::{normalised, RelpermPoint};

pub const NAMES: [&str; 10] = ["s_wir", "s_orw", "k_rw0", "l_w", "e_w", "t_w", "k_rn0", "l_n", "e_n", "t_n"];

pub fn eval(p: &[f64], s_w: f64) -> (f64, f64) {
    let s = normalised(s_w, p[0], p[1]);
    let (a, b) = (s.powf(p[3]), (1.0 - s).powf(p[5]));
    let w = if a + p[4] * b > 0.0 { p[2] * a / (a + p[4] * b) } else { 0.0 };
    let (c, d) = ((1.0 - s).powf(p[7]), s.powf(p[9]));
    let n = if c + p[8] * d > 0.0 { p[6] * c / (c + p[8] * d) } else { 0.0 };
    (w, n)
}

/// Starting values and bounds: as Corey's for the endpoints; L 2, E 1, T 1.5.
pub(super) fn start(pts: &[RelpermPoint]) -> (Vec<&'static str>, Vec<f64>, Vec<(f64, f64)>) {
    let lo = pts.iter().map(|p| p.s_w).fold(1.0, f64::min);
    let hi = pts.iter().map(|p| p.s_w).fold(0.0, f64::max);
    let kw = pts.iter().map(|p| p.k_rw).fold(0.0, f64::max).max(1e-3);
    let kn = pts.iter().map(|p| p.k_rn).fold(0.0, f64::max).max(1e-3);
    let (l, e, t) = ((0.1, 20.0), (1e-3, 1e3), (0.1, 20.0));
    (
        NAMES.to_vec(),
        vec![0.5 * lo, 0.5 * (1.0 - hi), kw, 2.0, 1.0, 1.5, kn, 2.0, 1.0, 1.5],
        vec![(0.0, lo), (0.0, 1.0 - hi), (0.0, 2.0), l, e, t, (0.0, 2.0), l, e, t],
    )
}
