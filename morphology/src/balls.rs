//! Morphology by balls, through distance maps (never loops over structuring elements). A ball of
//! radius r holds the voxel centres within distance r of its centre (|d| ≤ r, spacing-aware).
//!
//! - erosion: x stays if no background centre lies within r: d²(x, background) > r²;
//! - dilation: x joins if a foreground centre lies within r: d²(x, foreground) ≤ r²;
//! - opening = dilation(erosion), closing = erosion(dilation), same radius.
//!
//! Outside a non-periodic image counts as neither phase (the distance map's convention), so
//! erosion does not eat in from the image border.

use crate::distance::squared_distance;
use ndarray::{Array3, ArrayView3};

pub fn erode(mask: ArrayView3<bool>, r: f64, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<bool> {
    let bg = mask.mapv(|m| !m);
    let d2 = squared_distance(bg.view(), spacing, periodic);
    let r2 = (r * r) as f32;
    d2.mapv(|d| d > r2)
}

pub fn dilate(mask: ArrayView3<bool>, r: f64, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<bool> {
    let d2 = squared_distance(mask, spacing, periodic);
    let r2 = (r * r) as f32;
    d2.mapv(|d| d <= r2)
}

pub fn open(mask: ArrayView3<bool>, r: f64, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<bool> {
    let e = erode(mask, r, spacing, periodic);
    dilate(e.view(), r, spacing, periodic)
}

pub fn close(mask: ArrayView3<bool>, r: f64, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<bool> {
    let d = dilate(mask, r, spacing, periodic);
    erode(d.view(), r, spacing, periodic)
}

#[cfg(test)]
mod tests {
    use super::*;
    /// Against explicit ball loops on random masks.
    #[test]
    fn matches_structuring_element_loops() {
        let mut s: u64 = 7;
        let m = Array3::from_shape_fn((9, 10, 11), |_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) % 100 < 70
        });
        let (nz, ny, nx) = m.dim();
        for r in [1.0f64, 1.5, 2.3] {
            let ri = r.ceil() as isize;
            let er = erode(m.view(), r, [1.0; 3], [false; 3]);
            let di = dilate(m.view(), r, [1.0; 3], [false; 3]);
            for ((z, y, x), _) in m.indexed_iter() {
                let mut all = true;
                let mut any = false;
                for dz in -ri..=ri {
                    for dy in -ri..=ri {
                        for dx in -ri..=ri {
                            if ((dz * dz + dy * dy + dx * dx) as f64) > r * r {
                                continue;
                            }
                            let (a, b, c) = (z as isize + dz, y as isize + dy, x as isize + dx);
                            if a < 0 || b < 0 || c < 0 || a >= nz as isize || b >= ny as isize || c >= nx as isize {
                                continue;
                            }
                            let v = m[[a as usize, b as usize, c as usize]];
                            all &= v;
                            any |= v;
                        }
                    }
                }
                assert_eq!(er[[z, y, x]], all, "erosion r={r} at {z},{y},{x}");
                assert_eq!(di[[z, y, x]], any, "dilation r={r} at {z},{y},{x}");
            }
        }
    }
}
