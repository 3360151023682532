//! Fits of relative-permeability curves: Corey ([`corey`]) and LET ([`let_model`]), by the
//! bounded Levenberg–Marquardt of [`levenberg_marquardt`].
//!
//! Both models use the normalised saturation S_w* = (S_w − S_wir)/(1 − S_wir − S_orw), clamped
//! to [0, 1], and fit k_rw and k_rn together (two absolute residuals per point), so the
//! endpoints S_wir and S_orw they share are fitted once. Any parameter can be held fixed.
//!
//! ```
//! use rockvox::analysis::fits::{fit_relperm, Model, RelpermPoint};
//! // Exact Corey points (S_wir 0.2, S_orw 0.1, k_rw° 0.3, N_w 3, k_rn° 0.8, N_n 2).
//! let pts: Vec<RelpermPoint> = (0..12).map(|i| {
//!     let s_w = 0.25 + 0.05 * i as f64;
//!     let s = (s_w - 0.2) / 0.7;
//!     RelpermPoint { s_w, k_rw: 0.3 * s.powi(3), k_rn: 0.8 * (1.0 - s).powi(2) }
//! }).collect();
//! let f = fit_relperm(Model::Corey, &pts, &[("s_wir", 0.2), ("s_orw", 0.1)]).unwrap();
//! assert!((f.value("n_w") - 3.0).abs() < 1e-6 && (f.value("k_rn0") - 0.8).abs() < 1e-6);
//! ```

pub mod corey;
pub mod let_model;
pub mod levenberg_marquardt;

use crate::error::{fail, Error, Result};
use serde::Serialize;

/// One relative-permeability point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RelpermPoint {
    pub s_w: f64,
    pub k_rw: f64,
    pub k_rn: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Model {
    Corey,
    Let,
}

/// A fitted model: its parameters by name, with standard errors.
#[derive(Clone, Debug, Serialize)]
pub struct RelpermFit {
    pub model: Model,
    pub names: Vec<&'static str>,
    pub fit: levenberg_marquardt::Fit,
}

impl RelpermFit {
    pub fn value(&self, name: &str) -> f64 {
        self.fit.params[self.index(name)]
    }
    pub fn std_error(&self, name: &str) -> f64 {
        self.fit.std_errors[self.index(name)]
    }
    fn index(&self, name: &str) -> usize {
        self.names.iter().position(|n| *n == name).unwrap_or_else(|| panic!("no parameter {name} in {:?}", self.model))
    }
    /// (k_rw, k_rn) at S_w.
    pub fn eval(&self, s_w: f64) -> (f64, f64) {
        eval(self.model, &self.fit.params, s_w)
    }
    /// (S_w, k_rw, k_rn) at `n + 1` saturations across the mobile range [S_wir, 1 − S_orw]:
    /// the fitted curves to draw.
    pub fn sampled(&self, n: usize) -> Vec<(f64, f64, f64)> {
        let (lo, hi) = (self.value("s_wir"), 1.0 - self.value("s_orw"));
        (0..=n)
            .map(|i| {
                let s = lo + (hi - lo) * i as f64 / n.max(1) as f64;
                let (w, r) = self.eval(s);
                (s, w, r)
            })
            .collect()
    }
}

/// S_w* = (S_w − S_wir)/(1 − S_wir − S_orw), in [0, 1].
pub fn normalised(s_w: f64, s_wir: f64, s_orw: f64) -> f64 {
    ((s_w - s_wir) / (1.0 - s_wir - s_orw).max(1e-12)).clamp(0.0, 1.0)
}

fn eval(model: Model, p: &[f64], s_w: f64) -> (f64, f64) {
    match model {
        Model::Corey => corey::eval(p, s_w),
        Model::Let => let_model::eval(p, s_w),
    }
}

/// Fit `model` to `points`, holding the named parameters at the given values (names as in
/// [`corey::NAMES`] and [`let_model::NAMES`]).
pub fn fit_relperm(model: Model, points: &[RelpermPoint], fixed: &[(&str, f64)]) -> Result<RelpermFit> {
    if points.len() < 2 {
        fail!("a fit needs at least 2 points (got {})", points.len());
    }
    if let Some(p) = points.iter().find(|p| !(p.s_w.is_finite() && (0.0..=1.0).contains(&p.s_w) && p.k_rw.is_finite() && p.k_rn.is_finite())) {
        fail!("point S_w = {}, k_rw = {}, k_rn = {}: S_w must lie in [0, 1] and k_r be finite", p.s_w, p.k_rw, p.k_rn);
    }
    let (names, mut p0, bounds) = match model {
        Model::Corey => corey::start(points),
        Model::Let => let_model::start(points),
    };
    let mut hold = vec![false; names.len()];
    for &(name, v) in fixed {
        let Some(i) = names.iter().position(|n| *n == name) else { fail!("no parameter '{name}' in the {model:?} model: its parameters are {}", names.join(", ")) };
        hold[i] = true;
        p0[i] = v;
    }
    let m = 2 * points.len();
    if m <= hold.iter().filter(|h| !**h).count() {
        fail!("{} points give {m} values for {} free parameters: hold some fixed or add points", points.len(), hold.iter().filter(|h| !**h).count());
    }
    // Fixed values may lie outside the fitting bounds (the user knows the endpoints).
    let bounds: Vec<(f64, f64)> = bounds.iter().zip(&p0).zip(&hold).map(|((&b, &v), &h)| if h { (v, v) } else { b }).collect();
    let res = |p: &[f64], out: &mut [f64]| {
        for (i, q) in points.iter().enumerate() {
            let (w, n) = eval(model, p, q.s_w);
            out[2 * i] = w - q.k_rw;
            out[2 * i + 1] = n - q.k_rn;
        }
    };
    let fit = levenberg_marquardt::fit(&res, m, &p0, &hold, &bounds);
    Ok(RelpermFit { model, names, fit })
}

/// Reads `s_w,k_rw,k_rn` points from CSV text (a header naming the columns; `k_ro`, `k_rnw`,
/// `krw`, `krn`, `sw` accepted).
pub fn read_points(csv: &str) -> Result<Vec<RelpermPoint>> {
    let mut lines = csv.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let Some(header) = lines.next() else { fail!("empty file: expected a header s_w,k_rw,k_rn and points") };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let find = |alts: &[&str]| cols.iter().position(|c| alts.contains(&c.as_str()));
    let (Some(a), Some(b), Some(c)) = (find(&["s_w", "sw"]), find(&["k_rw", "krw"]), find(&["k_rn", "krn", "k_ro", "kro", "k_rnw", "krnw"])) else {
        fail!("header '{header}': name the columns s_w, k_rw and k_rn (or k_ro)");
    };
    let mut out = Vec::new();
    for (n, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let get = |i: usize| -> Result<f64> {
            f.get(i).and_then(|v| v.trim().parse().ok()).ok_or_else(|| Error::Invalid(format!("line {}: '{l}' has no number in column {}", n + 2, i + 1)))
        };
        out.push(RelpermPoint { s_w: get(a)?, k_rw: get(b)?, k_rn: get(c)? });
    }
    Ok(out)
}
