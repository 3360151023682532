//! Sphere voxelization. A voxel belongs to a sphere when its centre is inside it (voxel `i` spans
//! `[i, i+1)`, centre `i + 0.5`, in voxel units). With supersampling, each voxel is sampled at k³
//! sub-voxel centres, giving the solid fraction for partial-volume gray values.

use ndarray::Array3;
use rayon::prelude::*;

pub use rockvox_lbm::geometry::Sphere;

/// The range of voxel indices whose centre may lie within `[c - r, c + r]` along one axis,
/// unwrapped (may run outside `0..n` on a periodic axis).
fn span(c: f64, r: f64) -> (isize, isize) {
    ((c - r - 0.5).ceil() as isize, (c + r - 0.5).floor() as isize)
}

/// Sets `mask[z][y][x] = true` for every voxel centre inside any sphere; `periodic` is `[x, y, z]`,
/// and on a periodic axis a sphere crossing a face reappears on the opposite face.
pub fn spheres_mask(shape: [usize; 3], spheres: &[Sphere], periodic: [bool; 3]) -> Array3<bool> {
    let [nz, ny, nx] = shape;
    let n = [nx, ny, nz];
    let mut mask = Array3::from_elem((nz, ny, nx), false);
    // Parallel over z-slices: each slice tests the spheres whose z-span covers it.
    let mut by_slice: Vec<Vec<(usize, isize)>> = vec![Vec::new(); nz];
    for (k, s) in spheres.iter().enumerate() {
        let (z0, z1) = span(s.centre[2], s.radius);
        for zu in z0..=z1 {
            let z = if periodic[2] { zu.rem_euclid(nz as isize) } else { zu };
            if z >= 0 && (z as usize) < nz {
                by_slice[z as usize].push((k, zu));
            }
        }
    }
    mask.outer_iter_mut().into_par_iter().zip(by_slice.par_iter()).for_each(|(mut slice, list)| {
        for &(k, zu) in list {
            let s = spheres[k];
            let dz = zu as f64 + 0.5 - s.centre[2];
            let r2 = s.radius * s.radius - dz * dz;
            if r2 < 0.0 {
                continue;
            }
            let ry = r2.sqrt();
            let (y0, y1) = span(s.centre[1], ry);
            for yu in y0..=y1 {
                let Some(y) = wrap(yu, n[1], periodic[1]) else { continue };
                let dy = yu as f64 + 0.5 - s.centre[1];
                let rx2 = r2 - dy * dy;
                if rx2 < 0.0 {
                    continue;
                }
                let rx = rx2.sqrt();
                let (x0, x1) = span(s.centre[0], rx);
                for xu in x0..=x1 {
                    let dx = xu as f64 + 0.5 - s.centre[0];
                    if dx * dx <= rx2 {
                        if let Some(x) = wrap(xu, n[0], periodic[0]) {
                            slice[[y, x]] = true;
                        }
                    }
                }
            }
        }
    });
    mask
}

#[inline]
fn wrap(i: isize, n: usize, periodic: bool) -> Option<usize> {
    if periodic {
        Some(i.rem_euclid(n as isize) as usize)
    } else if i >= 0 && (i as usize) < n {
        Some(i as usize)
    } else {
        None
    }
}

/// Solid fraction per voxel from `k`³ sub-samples (k ≥ 1; k = 1 equals [`spheres_mask`]).
pub fn spheres_fraction(shape: [usize; 3], spheres: &[Sphere], periodic: [bool; 3], k: usize) -> Array3<f32> {
    let k = k.max(1);
    let [nz, ny, nx] = shape;
    // Sample the fine grid, then average k³ blocks: memory k³ bits per voxel, fine for k ≤ 4.
    let scaled: Vec<Sphere> = spheres
        .iter()
        .map(|s| Sphere { centre: [s.centre[0] * k as f64, s.centre[1] * k as f64, s.centre[2] * k as f64], radius: s.radius * k as f64 })
        .collect();
    let fine = spheres_mask([nz * k, ny * k, nx * k], &scaled, periodic);
    let inv = 1.0 / (k * k * k) as f32;
    Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| {
        let mut c = 0u32;
        for a in 0..k {
            for b in 0..k {
                for d in 0..k {
                    c += fine[[z * k + a, y * k + b, x * k + d]] as u32;
                }
            }
        }
        c as f32 * inv
    })
}

/// A mask as labels: `true` → `solid_label`, else `pore_label`.
pub fn mask_to_labels(mask: &Array3<bool>, solid_label: u8, pore_label: u8) -> Array3<u8> {
    mask.mapv(|s| if s { solid_label } else { pore_label })
}
