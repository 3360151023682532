//! Global thresholds from a gray-level histogram: Otsu (1979), multi-Otsu (k classes, exhaustive
//! search over the histogram bins maximizing the between-class variance), manual, and hysteresis.

pub use crate::metrics::Histogram;

/// Otsu's threshold: the bin index t maximizing the between-class variance of {0..=t} and
/// {t+1..}. Returns `None` for a histogram with fewer than two occupied bins.
pub fn otsu(h: &Histogram) -> Option<usize> {
    multi_otsu(h, 2).map(|v| v[0])
}

/// Multi-Otsu: k − 1 bin indices t₁ < … splitting the histogram into k classes with the largest
/// between-class variance Σ ω_c μ_c². Exhaustive over bins (k ≤ 5 on ≤ 256 bins), with prefix sums
/// so each candidate costs O(k).
pub fn multi_otsu(h: &Histogram, k: usize) -> Option<Vec<usize>> {
    let n = h.counts.len();
    if k < 2 || h.occupied_bins() < k {
        return None;
    }
    // Prefix sums of counts and count × centre.
    let mut p0 = vec![0.0f64; n + 1];
    let mut p1 = vec![0.0f64; n + 1];
    for i in 0..n {
        p0[i + 1] = p0[i] + h.counts[i] as f64;
        p1[i + 1] = p1[i] + h.counts[i] as f64 * h.centre(i);
    }
    // Class [a, b): ω μ² = S1² / S0.
    let term = |a: usize, b: usize| -> f64 {
        let w = p0[b] - p0[a];
        if w <= 0.0 { 0.0 } else { (p1[b] - p1[a]).powi(2) / w }
    };
    let mut best = (f64::NEG_INFINITY, Vec::new());
    let mut cuts = vec![0usize; k - 1];
    fn rec(level: usize, start: usize, cuts: &mut Vec<usize>, n: usize, term: &dyn Fn(usize, usize) -> f64, best: &mut (f64, Vec<usize>), acc: f64) {
        let k1 = cuts.len();
        let prev = if level == 0 { 0 } else { cuts[level - 1] + 1 };
        if level == k1 {
            let v = acc + term(prev, n);
            if v > best.0 {
                *best = (v, cuts.clone());
            }
            return;
        }
        for t in start..n - (k1 - level) {
            cuts[level] = t;
            rec(level + 1, t + 1, cuts, n, term, best, acc + term(prev, t + 1));
        }
    }
    rec(0, 0, &mut cuts, n, &term, &mut best, 0.0);
    Some(best.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn two_peaks_split_between() {
        let mut counts = vec![0u64; 100];
        for i in 10..20 {
            counts[i] = 50;
        }
        for i in 70..80 {
            counts[i] = 50;
        }
        let h = Histogram::from_edges(0.0, 1.0, counts);
        let t = otsu(&h).unwrap();
        assert!((19..70).contains(&t), "{t}");
        let m = multi_otsu(&h, 3).unwrap();
        assert_eq!(m.len(), 2);
        assert!(otsu(&Histogram::from_edges(0.0, 1.0, vec![0, 5, 0])).is_none());
    }
}
