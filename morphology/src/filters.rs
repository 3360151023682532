//! Linear filters on plain arrays.
//!
//! [`gaussian`]: separable 3-D Gaussian, kernel truncated at 4σ and normalized, applied along x,
//! then y, then z; each axis either wraps (periodic) or reflects at the edges (`scipy.ndimage`'s
//! `mode='reflect'`, the half-sample symmetric extension). Parallel over lines with rayon.

use ndarray::{Array3, Axis};

fn kernel(sigma: f64) -> Vec<f32> {
    let r = (4.0 * sigma).ceil().max(1.0) as isize;
    let mut k: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k.into_iter().map(|v| v as f32).collect()
}

/// Index `i` folded into `0..n`: wrapped, or reflected half-sample symmetrically.
#[inline]
fn fold(i: isize, n: usize, periodic: bool) -> usize {
    let n = n as isize;
    if periodic {
        return i.rem_euclid(n) as usize;
    }
    let p = 2 * n;
    let mut j = i.rem_euclid(p);
    if j >= n {
        j = p - 1 - j;
    }
    j as usize
}

fn filter_axis(a: &mut Array3<f32>, axis: usize, k: &[f32], periodic: bool) {
    let r = (k.len() / 2) as isize;
    let n = a.len_of(Axis(axis));
    if n <= 1 {
        return;
    }
    ndarray::Zip::from(a.lanes_mut(Axis(axis))).par_for_each(|mut lane| {
        let src: Vec<f32> = lane.iter().copied().collect();
        for i in 0..n {
            let mut acc = 0.0f32;
            for (t, &w) in k.iter().enumerate() {
                acc += w * src[fold(i as isize + t as isize - r, n, periodic)];
            }
            lane[i] = acc;
        }
    });
}

/// Gaussian blur with standard deviation `sigma` (voxels) per axis `[x, y, z]`; `periodic` per
/// axis `[x, y, z]`. A σ of 0 leaves that axis alone.
///
/// ```
/// use ndarray::Array3;
/// let mut a = Array3::<f32>::zeros((9, 9, 9));
/// a[[4, 4, 4]] = 1.0;
/// let b = rockvox_morphology::filters::gaussian(&a, [1.0; 3], [false; 3]);
/// assert!((b.sum() - 1.0).abs() < 1e-5); // mass is kept
/// assert!(b[[4, 4, 4]] < 0.07);
/// ```
pub fn gaussian(a: &Array3<f32>, sigma: [f64; 3], periodic: [bool; 3]) -> Array3<f32> {
    let mut out = a.as_standard_layout().into_owned();
    // Array axes are (z, y, x): x is axis 2.
    for (i, ax) in [(0usize, 2usize), (1, 1), (2, 0)] {
        if sigma[i] > 0.0 {
            filter_axis(&mut out, ax, &kernel(sigma[i]), periodic[i]);
        }
    }
    out
}
