//! Pore-velocity statistics of a flow field: the distributions of the speed and of each
//! component, normalized by the mean speed, and the transit-time distribution with its power-law
//! tail (the seed's chapters 5 and 7).
//!
//! **Transit time.** Per pore voxel, t = δx/|u|, the time to cross it; in units of the mean
//! speed's, t* = t/(δx/⟨|u|⟩) = ⟨|u|⟩/|u|. Slow voxels (dead ends, near walls) make its tail,
//! φ(t*) ∝ t*^{−α}: the seed reports α ≈ 2.38–2.55 for compacted packs (its Table 7.1).
//!
//! **Tail exponent** by maximum likelihood above t_min (the continuous power law's estimator,
//! α = 1 + n/Σ ln(t_i/t_min), standard error (α − 1)/√n), with t_min the candidate (a quantile of
//! t*, 50 % to 98 %, at least 50 voxels above it) whose fitted law is closest to the data in the
//! Kolmogorov–Smirnov distance (Clauset, Shalizi & Newman 2009).
//!
//! Voxels with |u| = 0 (stagnant to the solver's precision) have no finite transit time: they
//! are counted, not binned.

use ndarray::ArrayView3;
use serde::Serialize;

/// A histogram: bin edges (n + 1) and the probability density in each bin.
#[derive(Clone, Debug, Serialize)]
pub struct Pdf {
    pub edges: Vec<f64>,
    pub density: Vec<f64>,
}

impl Pdf {
    /// Density of `values` on `edges` (values outside are left out of the counts but not of the
    /// normalization: the density integrates to the fraction inside).
    pub fn new(values: &[f64], edges: Vec<f64>) -> Pdf {
        let n = edges.len() - 1;
        let mut counts = vec![0u64; n];
        for &v in values {
            let i = edges.partition_point(|&e| e <= v);
            if i >= 1 && i <= n && v <= edges[n] {
                counts[(i - 1).min(n - 1)] += 1;
            }
        }
        let total = values.len().max(1) as f64;
        let density = (0..n).map(|i| counts[i] as f64 / total / (edges[i + 1] - edges[i])).collect();
        Pdf { edges, density }
    }
    pub fn centres(&self) -> Vec<f64> {
        self.edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
    }
}

/// A power-law tail fitted above `t_min`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PowerTail {
    pub alpha: f64,
    pub alpha_stderr: f64,
    pub t_min: f64,
    /// Samples at or above t_min.
    pub count: usize,
    /// Kolmogorov–Smirnov distance of the fit over the tail.
    pub ks: f64,
}

/// The continuous power law's maximum-likelihood exponent above `t_min` of ascending `sorted`.
fn tail_at(sorted: &[f64], t_min: f64) -> Option<PowerTail> {
    let start = sorted.partition_point(|&t| t < t_min);
    let tail = &sorted[start..];
    let n = tail.len();
    if n < 50 {
        return None;
    }
    let s: f64 = tail.iter().map(|&t| (t / t_min).ln()).sum();
    if !(s > 0.0) {
        return None;
    }
    let alpha = 1.0 + n as f64 / s;
    // KS distance between the empirical and fitted CDFs over the tail.
    let ks = tail
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let model = 1.0 - (t / t_min).powf(1.0 - alpha);
            ((i as f64 / n as f64) - model).abs().max(((i + 1) as f64 / n as f64 - model).abs())
        })
        .fold(0.0, f64::max);
    Some(PowerTail { alpha, alpha_stderr: (alpha - 1.0) / (n as f64).sqrt(), t_min, count: n, ks })
}

/// The power-law tail of `samples` with t_min chosen by the least KS distance.
pub fn power_tail(samples: &[f64]) -> Option<PowerTail> {
    let mut s: Vec<f64> = samples.iter().copied().filter(|t| t.is_finite() && *t > 0.0).collect();
    s.sort_by(f64::total_cmp);
    if s.len() < 100 {
        return None;
    }
    (0..=24)
        .filter_map(|k| {
            let q = 0.5 + 0.02 * k as f64;
            tail_at(&s, s[((s.len() - 1) as f64 * q) as usize])
        })
        .min_by(|a, b| a.ks.total_cmp(&b.ks))
}

#[derive(Clone, Debug, Serialize)]
pub struct VelocityStats {
    pub pore_voxels: usize,
    /// Voxels with |u| = 0.
    pub stagnant_voxels: usize,
    /// ⟨|u|⟩ over the pore voxels, in the field's units.
    pub mean_speed: f64,
    /// The mean of each component.
    pub mean_velocity: [f64; 3],
    /// PDF of |u|/⟨|u|⟩, 0 to the largest, 50 bins.
    pub speed: Pdf,
    /// PDFs of u_i/⟨|u|⟩ (x y z), over ± the largest |u_i|, 50 bins.
    pub components: [Pdf; 3],
    /// PDF of t* = ⟨|u|⟩/|u| on 60 logarithmic bins from its least to its largest value.
    pub transit: Pdf,
    pub transit_tail: Option<PowerTail>,
}

/// Statistics of `velocity` (`[z][y][x]`, components x y z) over the voxels where `pore` holds.
pub fn velocity_statistics(velocity: ArrayView3<[f32; 3]>, pore: ArrayView3<bool>) -> VelocityStats {
    let u: Vec<[f64; 3]> = velocity.iter().zip(pore.iter()).filter(|(_, &p)| p).map(|(v, _)| v.map(|c| c as f64)).collect();
    let speed: Vec<f64> = u.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).collect();
    let n = u.len().max(1) as f64;
    let mean_speed = speed.iter().sum::<f64>() / n;
    let mut mean_velocity = [0.0; 3];
    for v in &u {
        for a in 0..3 {
            mean_velocity[a] += v[a] / n;
        }
    }
    let norm = if mean_speed > 0.0 { mean_speed } else { 1.0 };
    let lin = |lo: f64, hi: f64, k: usize| -> Vec<f64> { (0..=k).map(|i| lo + (hi - lo) * i as f64 / k as f64).collect() };
    let s: Vec<f64> = speed.iter().map(|v| v / norm).collect();
    let smax = s.iter().copied().fold(0.0, f64::max).max(1e-300);
    let components = [0, 1, 2].map(|a| {
        let c: Vec<f64> = u.iter().map(|v| v[a] / norm).collect();
        let m = c.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
        Pdf::new(&c, lin(-m, m, 50))
    });
    let t: Vec<f64> = speed.iter().filter(|&&v| v > 0.0).map(|&v| mean_speed / v).collect();
    let (tmin, tmax) = t.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let transit = if t.is_empty() || !(tmax > tmin) {
        Pdf { edges: vec![], density: vec![] }
    } else {
        let (la, lb) = (tmin.ln(), tmax.ln());
        Pdf::new(&t, (0..=60).map(|i| (la + (lb - la) * i as f64 / 60.0).exp()).collect())
    };
    VelocityStats {
        pore_voxels: u.len(),
        stagnant_voxels: speed.iter().filter(|&&v| v == 0.0).count(),
        mean_speed,
        mean_velocity,
        speed: Pdf::new(&s, lin(0.0, smax, 50)),
        components,
        transit_tail: power_tail(&t),
        transit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_tail_exponent_of_pareto_samples_is_recovered() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Pareto above 1 with α = 2.5, below it a uniform body that the t_min search must skip.
        let mut s: Vec<f64> = (0..20_000).map(|_| (1.0 - rng.random::<f64>()).powf(-1.0 / 1.5)).collect();
        s.extend((0..20_000).map(|_| 0.2 + 0.8 * rng.random::<f64>()));
        let t = power_tail(&s).unwrap();
        assert!((t.alpha - 2.5).abs() < 3.0 * t.alpha_stderr + 0.02, "α {} ± {}", t.alpha, t.alpha_stderr);
    }

    #[test]
    fn pdf_integrates_to_the_fraction_inside() {
        let p = Pdf::new(&[0.5, 1.5, 1.5, 2.5, 9.0], vec![0.0, 1.0, 2.0, 3.0]);
        let area: f64 = p.density.iter().zip(p.edges.windows(2)).map(|(d, w)| d * (w[1] - w[0])).sum();
        assert!((area - 0.8).abs() < 1e-12 && (p.density[1] - 0.4).abs() < 1e-12);
    }

    /// Poiseuille flow in a circular tube: |u|/u_max is uniform on [0, 1] over the cross-section,
    /// so |u|/⟨|u|⟩ is uniform on [0, 2] (density ½) and P(t* > T) = 1/(2T): a tail exponent of 2.
    #[test]
    fn a_tube_has_a_uniform_speed_pdf_and_a_transit_tail_of_two() {
        let r = 40.0;
        let n = 82;
        let c = n as f64 / 2.0;
        let r2 = |y: usize, z: usize| (y as f64 + 0.5 - c).powi(2) + (z as f64 + 0.5 - c).powi(2);
        let pore = ndarray::Array3::from_shape_fn((n, n, 1), |(z, y, _)| r2(y, z) < r * r);
        let u = ndarray::Array3::from_shape_fn((n, n, 1), |(z, y, _)| [(1.0 - r2(y, z) / (r * r)).max(0.0) as f32, 0.0, 0.0]);
        let st = velocity_statistics(u.view(), pore.view());
        assert!((st.mean_speed - 0.5).abs() < 0.005, "{}", st.mean_speed);
        // The PDF's running integral is the uniform CDF x/2 (single bins of a ~5 000-voxel disc
        // scatter by ~10 % from the lattice's lumpy radii, so the integral is what is checked).
        let mut cdf = 0.0;
        for (w, d) in st.speed.edges.windows(2).zip(&st.speed.density) {
            cdf += d * (w[1] - w[0]);
            assert!((cdf - w[1] / 2.0).abs() < 0.01, "CDF {cdf} at {}", w[1]);
        }
        let tail = st.transit_tail.unwrap();
        assert!((tail.alpha - 2.0).abs() < 0.1, "α {} ± {} above t* {}", tail.alpha, tail.alpha_stderr, tail.t_min);
    }
}
