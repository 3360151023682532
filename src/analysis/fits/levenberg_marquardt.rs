//! Bounded nonlinear least squares by Levenberg–Marquardt (Marquardt 1963), with parameter
//! uncertainties from the Jacobian.
//!
//! Minimises Σ rᵢ(p)² over the free parameters. Each iteration solves
//! (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr (faer's LU) with J by central differences, takes the step if it
//! lowers the sum (λ ÷ 3) and otherwise raises λ (× 4); parameters are projected onto their
//! bounds, and one on a bound that the descent pushes outward is held for that step. Converged when the relative drop of the sum or the relative step falls below 10⁻¹⁰,
//! when no λ lowers the sum, or when the gradient is zero.
//!
//! Uncertainties: the covariance s² (JᵀJ)⁻¹ at the optimum, s² = Σr²/(m − n) with m residuals
//! and n free parameters (the usual asymptotic estimate for independent errors of equal
//! variance); a parameter on a bound gets the same formula, which then understates it.

use faer::linalg::solvers::DenseSolveCore;
use faer::prelude::*;
use faer::Mat;
use serde::Serialize;

/// The result of a fit.
#[derive(Clone, Debug, Serialize)]
pub struct Fit {
    pub params: Vec<f64>,
    /// One standard error per parameter (0 for fixed ones).
    pub std_errors: Vec<f64>,
    pub fixed: Vec<bool>,
    /// √(Σr² / m).
    pub rms_residual: f64,
    pub residuals: usize,
    pub iterations: usize,
    pub converged: bool,
}

/// Fit `p` (starting values; `fixed[i]` keeps `p[i]`) within `bounds` to residuals `r(p, out)`,
/// which writes one residual per data value into `out` (length `m`).
pub fn fit(r: &dyn Fn(&[f64], &mut [f64]), m: usize, p0: &[f64], fixed: &[bool], bounds: &[(f64, f64)]) -> Fit {
    let n = p0.len();
    let free: Vec<usize> = (0..n).filter(|&i| !fixed[i]).collect();
    let k = free.len();
    let clamp = |p: &mut [f64]| {
        for i in 0..n {
            p[i] = p[i].clamp(bounds[i].0, bounds[i].1);
        }
    };
    let mut p = p0.to_vec();
    clamp(&mut p);
    let mut res = vec![0.0; m];
    let sum = |p: &[f64], res: &mut [f64]| -> f64 {
        r(p, res);
        res.iter().map(|v| v * v).sum::<f64>()
    };
    let mut s = sum(&p, &mut res);
    let jacobian = |p: &[f64]| -> Mat<f64> {
        let mut j = Mat::<f64>::zeros(m, k);
        let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
        for (c, &i) in free.iter().enumerate() {
            let h = 1e-6 * p[i].abs().max(1e-3);
            let (mut pp, mut pm) = (p.to_vec(), p.to_vec());
            pp[i] = (p[i] + h).min(bounds[i].1);
            pm[i] = (p[i] - h).max(bounds[i].0);
            let d = pp[i] - pm[i];
            r(&pp, &mut a);
            r(&pm, &mut b);
            for row in 0..m {
                j[(row, c)] = (a[row] - b[row]) / d;
            }
        }
        j
    };
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = k == 0;
    while !converged && iterations < 500 {
        iterations += 1;
        let j = jacobian(&p);
        let jtj = j.transpose() * &j;
        let rv = Mat::<f64>::from_fn(m, 1, |i, _| res[i]);
        let g = j.transpose() * &rv;
        if (0..k).all(|c| g[(c, 0)] == 0.0) {
            converged = true;
            break;
        }
        // Active bounds: a parameter on a bound that the descent direction −g pushes outward
        // stays there for this step (a projected step would only creep along the bound).
        let moving: Vec<usize> = (0..k)
            .filter(|&c| {
                let i = free[c];
                !((p[i] <= bounds[i].0 && g[(c, 0)] > 0.0) || (p[i] >= bounds[i].1 && g[(c, 0)] < 0.0))
            })
            .collect();
        if moving.is_empty() {
            converged = true;
            break;
        }
        let km = moving.len();
        let gm = Mat::<f64>::from_fn(km, 1, |x, _| g[(moving[x], 0)]);
        let mut improved = false;
        for _ in 0..30 {
            let a = Mat::<f64>::from_fn(km, km, |x, y| {
                let (cx, cy) = (moving[x], moving[y]);
                jtj[(cx, cy)] + if x == y { lambda * jtj[(cx, cx)].max(1e-12) } else { 0.0 }
            });
            let delta = a.partial_piv_lu().solve(&gm);
            let mut q = p.clone();
            for (x, &c) in moving.iter().enumerate() {
                q[free[c]] -= delta[(x, 0)];
            }
            clamp(&mut q);
            let mut rq = vec![0.0; m];
            let sq = sum(&q, &mut rq);
            if sq.is_finite() && sq < s {
                let step = free.iter().map(|&i| ((q[i] - p[i]) / p[i].abs().max(1e-8)).abs()).fold(0.0, f64::max);
                let drop = (s - sq) / s.max(1e-300);
                p = q;
                res = rq;
                s = sq;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                if drop < 1e-10 || step < 1e-10 {
                    converged = true;
                }
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            // No step lowers the sum: a minimum to the resolution of the differences.
            converged = true;
        }
    }
    let mut std_errors = vec![0.0; n];
    if k > 0 && m > k {
        let j = jacobian(&p);
        let jtj = j.transpose() * &j;
        let cov = jtj.partial_piv_lu().inverse();
        let s2 = s / (m - k) as f64;
        for (c, &i) in free.iter().enumerate() {
            std_errors[i] = (s2 * cov[(c, c)]).max(0.0).sqrt();
        }
    }
    Fit { params: p, std_errors, fixed: fixed.to_vec(), rms_residual: (s / m.max(1) as f64).sqrt(), residuals: m, iterations, converged }
}

#[cfg(test)]
mod tests {
    use super::*;
    /// An exponential decay from exact data: the parameters come back to 10⁻⁸.
    #[test]
    fn recovers_an_exponential() {
        let x: Vec<f64> = (0..20).map(|i| i as f64 * 0.25).collect();
        let y: Vec<f64> = x.iter().map(|&x| 2.5 * (-0.7 * x).exp()).collect();
        let f = fit(&|p, out| for i in 0..x.len() { out[i] = p[0] * (-p[1] * x[i]).exp() - y[i] }, x.len(), &[1.0, 0.1], &[false, false], &[(0.0, 10.0), (0.0, 10.0)]);
        assert!(f.converged && (f.params[0] - 2.5).abs() < 1e-8 && (f.params[1] - 0.7).abs() < 1e-8, "{f:?}");
    }
}
