//! Two-point correlation and porosity profiles.
//!
//! **Two-point correlation** S₂(r) = P(x ∈ X and x + r·e ∈ X), along each axis e, averaged over
//! every pair inside the volume (or wrapped, on a periodic axis). S₂(0) is the volume fraction φ;
//! for a medium without long-range order S₂(r) → φ² as r grows, and the slope at 0 gives the
//! specific surface (S₂'(0) = −S_V/4 in 3-D for isotropic media). Cost O(n · r_max) per axis,
//! parallel over z-planes.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::correlation::two_point;
//! // Lamellae along x: 4 voxels in the set, 4 out, period 8.
//! let a = Array3::from_shape_fn((4, 4, 64), |(_, _, x)| x % 8 < 4);
//! let s2 = two_point(a.view(), 8, [true; 3]);
//! assert_eq!(s2.axis[0][0], 0.5);
//! assert_eq!(s2.axis[0][4], 0.0);  // half a period: never both in the set
//! assert_eq!(s2.axis[0][8], 0.5);
//! assert_eq!(s2.axis[1][5], 0.5);  // along y the lamellae do not change
//! ```

use ndarray::{ArrayView3, Axis};
use rayon::prelude::*;

#[derive(Clone, Debug, PartialEq)]
pub struct TwoPoint {
    /// `axis[a][r]`: S₂ at lag r voxels along axis a (0 = x, 1 = y, 2 = z).
    pub axis: [Vec<f64>; 3],
    /// The mean of the three axes.
    pub mean: Vec<f64>,
}

/// S₂(r) for r = 0..=r_max along x, y and z. `periodic` is `[x, y, z]`; along a non-periodic
/// axis only pairs inside the volume count (lags beyond the length give NaN).
pub fn two_point(set: ArrayView3<bool>, r_max: usize, periodic: [bool; 3]) -> TwoPoint {
    let (nz, ny, nx) = set.dim();
    let dims = [nx, ny, nz];
    let mut axis: [Vec<f64>; 3] = Default::default();
    for a in 0..3 {
        let n = dims[a];
        let row: Vec<f64> = (0..=r_max)
            .into_par_iter()
            .map(|r| {
                if n == 0 || (!periodic[a] && r >= n) {
                    return f64::NAN;
                }
                let (mut hit, mut tot) = (0u64, 0u64);
                for z in 0..nz {
                    for y in 0..ny {
                        for x in 0..nx {
                            let p = [x, y, z];
                            let mut q = p;
                            q[a] += r;
                            if q[a] >= n {
                                if !periodic[a] {
                                    continue;
                                }
                                q[a] %= n;
                            }
                            tot += 1;
                            hit += (set[[z, y, x]] && set[[q[2], q[1], q[0]]]) as u64;
                        }
                    }
                }
                hit as f64 / tot.max(1) as f64
            })
            .collect();
        axis[a] = row;
    }
    let mean = (0..=r_max).map(|r| (axis[0][r] + axis[1][r] + axis[2][r]) / 3.0).collect();
    TwoPoint { axis, mean }
}

/// The fraction of `true` voxels in each slice normal to `axis` (0 = x, 1 = y, 2 = z), in order.
pub fn profile(set: ArrayView3<bool>, axis: usize) -> Vec<f64> {
    let ax = Axis(2 - axis.min(2));
    set.axis_iter(ax)
        .into_par_iter()
        .map(|s| s.iter().filter(|&&v| v).count() as f64 / s.len().max(1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    /// Independent voxels with probability φ: S₂(0) = φ and S₂(r ≥ 1) = φ² within sampling error
    /// (σ ≈ √(φ²(1 − φ²)/n) ≈ 0.0004 for n = 48³; the bound is 5σ).
    #[test]
    fn bernoulli_medium() {
        let mut s: u64 = 99;
        let a = Array3::from_shape_simple_fn((48, 48, 48), || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) % 1000 < 300
        });
        let phi = a.iter().filter(|&&v| v).count() as f64 / a.len() as f64;
        let t = two_point(a.view(), 5, [false; 3]);
        assert!((t.mean[0] - phi).abs() < 1e-12);
        for r in 1..=5 {
            assert!((t.mean[r] - phi * phi).abs() < 0.002, "r {r}: {} against {}", t.mean[r], phi * phi);
        }
        let p = profile(a.view(), 2);
        assert_eq!(p.len(), 48);
        assert!((p.iter().sum::<f64>() / 48.0 - phi).abs() < 1e-12);
    }

    /// Lamellae of width w and period P (periodic): S₂(r) = φ − r/P for r ≤ w, exactly.
    #[test]
    fn lamellae_triangle_wave() {
        let (w, p) = (6usize, 16usize);
        let a = Array3::from_shape_fn((3, 3, 4 * p), |(_, _, x)| x % p < w);
        let t = two_point(a.view(), p, [true; 3]);
        for r in 0..=w {
            assert!((t.axis[0][r] - (w - r) as f64 / p as f64).abs() < 1e-12, "r {r}");
        }
    }
}
