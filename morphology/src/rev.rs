//! Representative elementary volume (REV) and statistical REV (sREV) of any per-voxel field.
//!
//! - **REV:** the window mean of a field in a sphere (or cube) of growing diameter centred in
//!   the domain. The REV is reached where the curve stops changing.
//! - **sREV:** windows of one diameter moved over the domain on a grid of centres (every window
//!   wholly inside), giving the mean and standard deviation per diameter. The sREV size is the
//!   smallest diameter whose coefficient of variation std/mean falls below a threshold (3 % by
//!   default) and stays below for every larger diameter tested.
//!
//! The field is anything per voxel: the pore indicator (porosity), a velocity component
//! (sub-volume Darcy velocity, hence sub-volume permeability), a DEM stress. A window's value is
//! the mean over all its voxels.
//!
//! **Algorithm.** Prefix sums along x of each row make any row segment's sum O(1); a sphere of
//! diameter d is a set of about (π/4)d² row segments, a cube d² of them. Windows run in parallel.
//! A sphere of diameter d holds the voxels whose centres lie within d/2 of the window centre.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::rev::{Sampler, Window};
//! let field = Array3::from_elem((20, 20, 20), 0.25f32);
//! let s = Sampler::new(field.view());
//! let st = s.srev(8, Window::Sphere, 4);
//! assert!((st.mean - 0.25).abs() < 1e-9 && st.std < 1e-9);
//! ```

use ndarray::ArrayView3;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    Sphere,
    Cube,
}

/// Window statistics at one diameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowStats {
    /// Diameter in voxels.
    pub diameter: usize,
    pub mean: f64,
    pub std: f64,
    /// 10th and 90th percentiles of the window values (nearest rank): a band that stays within
    /// the values' range, where mean ± σ of a skewed positive quantity can go below zero.
    pub p10: f64,
    pub p90: f64,
    /// Number of windows.
    pub windows: usize,
    /// Voxels per window.
    pub voxels: usize,
}

impl WindowStats {
    /// std / |mean| (∞ for a zero mean with spread).
    pub fn cv(&self) -> f64 {
        if self.mean == 0.0 {
            if self.std == 0.0 { 0.0 } else { f64::INFINITY }
        } else {
            self.std / self.mean.abs()
        }
    }
}

/// Row prefix sums of a field, for window means.
pub struct Sampler {
    dims: (usize, usize, usize),
    /// `prefix[(z·ny + y)·(nx + 1) + x]` = Σ field[z][y][0..x].
    prefix: Vec<f64>,
}

impl Sampler {
    pub fn new<T: Copy + Into<f64> + Sync>(field: ArrayView3<T>) -> Sampler {
        let (nz, ny, nx) = field.dim();
        let mut prefix = vec![0.0; nz * ny * (nx + 1)];
        prefix.par_chunks_mut((nx + 1) * ny.max(1)).enumerate().for_each(|(z, plane)| {
            for y in 0..ny {
                let row = &mut plane[y * (nx + 1)..(y + 1) * (nx + 1)];
                let mut s = 0.0;
                for x in 0..nx {
                    s += field[[z, y, x]].into();
                    row[x + 1] = s;
                }
            }
        });
        Sampler { dims: (nz, ny, nx), prefix }
    }

    /// The indicator of `set` as a field (its window means are porosities).
    pub fn of_set(set: ArrayView3<bool>) -> Sampler {
        Sampler::new(set.mapv(|v| v as u8).view())
    }

    fn row_sum(&self, z: usize, y: usize, x0: usize, x1: usize) -> f64 {
        let (_, ny, nx) = self.dims;
        let b = (z * ny + y) * (nx + 1);
        self.prefix[b + x1] - self.prefix[b + x0]
    }

    /// Sum and voxel count of the window of diameter `d` whose bounding box starts at `lo`
    /// (`[x, y, z]`).
    fn window(&self, lo: [usize; 3], d: usize, w: Window) -> (f64, usize) {
        let (mut s, mut n) = (0.0, 0usize);
        match w {
            Window::Cube => {
                for z in lo[2]..lo[2] + d {
                    for y in lo[1]..lo[1] + d {
                        s += self.row_sum(z, y, lo[0], lo[0] + d);
                    }
                }
                n = d * d * d;
            }
            Window::Sphere => {
                let r = d as f64 / 2.0;
                let c = [lo[0] as f64 + r, lo[1] as f64 + r, lo[2] as f64 + r];
                for z in lo[2]..lo[2] + d {
                    let dz = z as f64 + 0.5 - c[2];
                    for y in lo[1]..lo[1] + d {
                        let dy = y as f64 + 0.5 - c[1];
                        let h2 = r * r - dz * dz - dy * dy;
                        if h2 < 0.0 {
                            continue;
                        }
                        // x with (x + 0.5 − cx)² ≤ h²: x in [cx − 0.5 − h, cx − 0.5 + h].
                        let h = h2.sqrt();
                        let x0 = (c[0] - 0.5 - h).ceil().max(lo[0] as f64) as usize;
                        let x1 = ((c[0] - 0.5 + h).floor() as usize + 1).min(lo[0] + d);
                        if x1 > x0 {
                            s += self.row_sum(z, y, x0, x1);
                            n += x1 - x0;
                        }
                    }
                }
            }
        }
        (s, n)
    }

    /// The window mean of diameter `d` centred in the domain (REV curve point).
    pub fn centred(&self, d: usize, w: Window) -> Option<f64> {
        let (nz, ny, nx) = self.dims;
        if d == 0 || d > nx || d > ny || d > nz {
            return None;
        }
        let lo = [(nx - d) / 2, (ny - d) / 2, (nz - d) / 2];
        let (s, n) = self.window(lo, d, w);
        (n > 0).then(|| s / n as f64)
    }

    /// REV curve: (diameter, window mean) for each diameter that fits.
    pub fn rev(&self, diameters: &[usize], w: Window) -> Vec<(usize, f64)> {
        diameters.iter().filter_map(|&d| self.centred(d, w).map(|m| (d, m))).collect()
    }

    /// sREV statistics at diameter `d`: windows on a grid of at most `per_axis` positions per
    /// axis, evenly spread from one face to the other.
    pub fn srev(&self, d: usize, w: Window, per_axis: usize) -> WindowStats {
        let (nz, ny, nx) = self.dims;
        let n = [nx, ny, nz];
        let pos = |len: usize| -> Vec<usize> {
            if d > len {
                return vec![];
            }
            let span = len - d;
            let k = per_axis.max(1).min(span + 1);
            if k == 1 {
                return vec![span / 2];
            }
            (0..k).map(|i| i * span / (k - 1)).collect()
        };
        let (px, py, pz) = (pos(n[0]), pos(n[1]), pos(n[2]));
        let mut los: Vec<[usize; 3]> = Vec::with_capacity(px.len() * py.len() * pz.len());
        for &z in &pz {
            for &y in &py {
                for &x in &px {
                    los.push([x, y, z]);
                }
            }
        }
        let vals: Vec<(f64, usize)> = los.par_iter().map(|&lo| {
            let (s, c) = self.window(lo, d, w);
            (s / c.max(1) as f64, c)
        }).collect();
        let m = vals.len().max(1) as f64;
        let mean = vals.iter().map(|v| v.0).sum::<f64>() / m;
        let var = vals.iter().map(|v| (v.0 - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
        let mut sorted: Vec<f64> = vals.iter().map(|v| v.0).collect();
        sorted.sort_by(f64::total_cmp);
        let q = |f: f64| sorted.get(((sorted.len().max(1) - 1) as f64 * f).round() as usize).copied().unwrap_or(f64::NAN);
        WindowStats { diameter: d, mean, std: var.sqrt(), p10: q(0.1), p90: q(0.9), windows: vals.len(), voxels: vals.first().map_or(0, |v| v.1) }
    }
}

/// The smallest diameter from which on std/mean stays below `threshold`.
pub fn srev_size(stats: &[WindowStats], threshold: f64) -> Option<usize> {
    let mut sorted: Vec<&WindowStats> = stats.iter().filter(|s| s.windows > 1).collect();
    sorted.sort_by_key(|s| s.diameter);
    let mut best = None;
    for s in sorted.iter().rev() {
        if s.cv() < threshold {
            best = Some(s.diameter);
        } else {
            break;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    /// A sparse 0/1 field: small windows' mean − σ goes below zero, their percentile band never
    /// leaves [0, 1].
    #[test]
    fn percentile_band_stays_in_the_values_range() {
        let mut r: u64 = 5;
        let f = Array3::from_shape_fn((24, 24, 24), |_| {
            r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            u8::from((r >> 33).is_multiple_of(20))
        });
        let st = Sampler::new(f.view()).srev(2, Window::Cube, 6);
        assert!(st.mean - st.std < 0.0, "{st:?}");
        assert!(st.p10 >= 0.0 && st.p90 <= 1.0 && st.p10 <= st.mean.max(st.p10) && st.p90 >= st.p10, "{st:?}");
    }

    /// Window means equal brute-force sums, for spheres and cubes.
    #[test]
    fn windows_equal_brute_force() {
        let f = Array3::from_shape_fn((17, 15, 19), |(z, y, x)| ((z * 7 + y * 3 + x * 11) % 13) as f32);
        let s = Sampler::new(f.view());
        for d in [1usize, 4, 7, 10] {
            for w in [Window::Sphere, Window::Cube] {
                let lo = [3, 2, 4];
                let (sum, n) = s.window(lo, d, w);
                let (mut bs, mut bn) = (0.0, 0);
                let r = d as f64 / 2.0;
                for z in lo[2]..lo[2] + d {
                    for y in lo[1]..lo[1] + d {
                        for x in lo[0]..lo[0] + d {
                            let inside = match w {
                                Window::Cube => true,
                                Window::Sphere => {
                                    let q = |v: usize, l: usize| v as f64 + 0.5 - (l as f64 + r);
                                    q(x, lo[0]).powi(2) + q(y, lo[1]).powi(2) + q(z, lo[2]).powi(2) <= r * r
                                }
                            };
                            if inside {
                                bs += f[[z, y, x]] as f64;
                                bn += 1;
                            }
                        }
                    }
                }
                assert_eq!(n, bn, "d {d} {w:?}");
                assert!((sum - bs).abs() < 1e-9);
            }
        }
    }

    /// Independent voxels of probability φ: the window std falls as √(φ(1 − φ)/N) with the
    /// window's voxel count N, so the sREV size follows from the threshold.
    #[test]
    fn srev_of_a_random_medium_follows_binomial_statistics() {
        let mut st: u64 = 7;
        let a = Array3::from_shape_simple_fn((60, 60, 60), || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 33) % 100 < 20
        });
        let s = Sampler::of_set(a.view());
        let stats: Vec<WindowStats> = [4usize, 8, 16, 24].iter().map(|&d| s.srev(d, Window::Cube, 6)).collect();
        for w in &stats {
            let expect = (0.2 * 0.8 / w.voxels as f64).sqrt();
            assert!((w.mean - 0.2).abs() < 0.01, "{w:?}");
            // 216 windows: the sample std is within ~25 % of the true one.
            assert!((w.std / expect - 1.0).abs() < 0.3, "d {}: std {} against {expect}", w.diameter, w.std);
        }
        // cv at d = 16 is √(0.16/4096)/0.2 ≈ 0.031, at 24 ≈ 0.017: the 3 % sREV lies at 24 (or 16).
        let size = srev_size(&stats, 0.03).unwrap();
        assert!(size == 24 || size == 16, "{size}");
        let rev = s.rev(&[4, 20, 60], Window::Sphere);
        assert_eq!(rev.len(), 3);
        assert!((rev[2].1 - 0.2).abs() < 0.01);
    }
}
