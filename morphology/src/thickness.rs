//! Local thickness (maximal inscribed spheres), Hildebrand & Rüegsegger (1997): each pore voxel
//! gets the radius of the largest ball that fits in the pore space and covers it.
//!
//! A ball centred at pore voxel c fits with radius r_c = dt(c), the distance to the nearest solid
//! centre (from [`crate::distance`], passed in so that a caller reuses it). It covers the voxels x
//! with |x − c| < r_c (strict, as PoreSpy 3.2). Variants:
//! - [`Radii::Integer`]: r_c = ⌊dt(c)⌋, the radii PoreSpy's `local_thickness(sizes=[..., 2, 1])`
//!   uses (its ball test is `edt(~(dt ≥ r)) < r`); results are whole voxels;
//! - [`Radii::Exact`]: r_c = dt(c), sub-voxel.
//!
//! **Algorithm.** Only ridge voxels stamp. A centre c is skipped when
//! - a face neighbour n has r_n ≥ r_c + 1: c's ball lies inside n's (triangle inequality), or
//! - every face neighbour n has r_n ≥ r_c: for x in c's ball, x ≠ c, step from c one voxel along
//!   the largest component of x − c; then |x − n|² ≤ |x − c|² − 1 < r_c² ≤ r_n², so x lies in n's
//!   ball, whose radius is at least r_c. (c itself keeps its own radius.)
//!
//! Either step raises the radius or shortens the distance to x, so following them ends at a
//! stamped ball holding x with a radius at least r_c: the result is exact. In the plateaus of equal
//! integer radii only the plateau's rim stamps. Each output z-slice is then filled, in parallel, by
//! the centres whose balls reach it (a max per voxel), so no sort and no per-radius passes are
//! needed.

use ndarray::{Array3, ArrayView3};
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Radii {
    #[default]
    Integer,
    Exact,
}

/// Per-voxel ball radii of the centres: ⌊dt⌋ or dt (0 in solid).
pub fn centre_radii(pore: ArrayView3<bool>, dist2: &Array3<f32>, radii: Radii) -> Array3<f32> {
    ndarray::Zip::from(pore).and(dist2).par_map_collect(|&p, &d2| {
        if !p || !d2.is_finite() {
            0.0
        } else {
            let d = d2.sqrt();
            match radii {
                Radii::Integer => {
                    // ⌊√d2⌋ exactly for integer d2 (guard f32 rounding of the root).
                    let mut r = d.floor();
                    if (r + 1.0) * (r + 1.0) <= d2 {
                        r += 1.0;
                    }
                    if r * r > d2 {
                        r -= 1.0;
                    }
                    r
                }
                Radii::Exact => d,
            }
        }
    })
}

/// Stamp balls: `out[x] = max{ r_c : |x − c| < r_c }` over pore voxels c, restricted to pore voxels
/// x. `r` holds each centre's radius (0: no ball), with r_c no larger than the centre's distance
/// to solid; its buffer becomes the output. Isotropic voxels of size 1; periodic `[x, y, z]`.
pub fn stamp_balls(pore: ArrayView3<bool>, r: Array3<f32>, periodic: [bool; 3]) -> Array3<f32> {
    let (nz, ny, nx) = r.dim();
    let r = if r.is_standard_layout() { r } else { r.as_standard_layout().into_owned() };
    let mut vals = r.into_raw_vec_and_offset().0;
    let rv: &[f32] = &vals;
    let pore = pore.as_standard_layout();
    let pv = pore.as_slice().unwrap();
    let idx = |z: usize, y: usize, x: usize| (z * ny + y) * nx + x;
    // Ridge centres: not dominated by a face neighbour.
    let centres: Vec<(u32, f32)> = (0..rv.len())
        .into_par_iter()
        .filter(|&i| {
            let rc = rv[i];
            if rc <= 0.0 {
                return false;
            }
            let (z, y, x) = (i / (nx * ny), (i / nx) % ny, i % nx);
            let nb = |dz: isize, dy: isize, dx: isize| -> Option<usize> {
                let w = |v: usize, d: isize, n: usize, p: bool| -> Option<usize> {
                    let j = v as isize + d;
                    if j >= 0 && (j as usize) < n { Some(j as usize) } else if p { Some(j.rem_euclid(n as isize) as usize) } else { None }
                };
                Some(idx(w(z, dz, nz, periodic[2])?, w(y, dy, ny, periodic[1])?, w(x, dx, nx, periodic[0])?))
            };
            let mut all_at_least = true;
            for (dz, dy, dx) in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)] {
                if let Some(j) = nb(dz, dy, dx) {
                    if rv[j] >= rc + 1.0 {
                        return false;
                    }
                    all_at_least &= rv[j] >= rc;
                }
            }
            !all_at_least
        })
        .map(|i| (i as u32, rv[i]))
        .collect();
    // Each z-slice of the output is written by one task, from the centres whose balls reach it
    // (centres are in raster order, so grouped by z): plain stores, no atomics. Within a plane
    // the centres are sorted by falling radius, so a slice stops scanning a plane at the first
    // ball too small to reach it.
    let rmax = centres.iter().map(|c| c.1).fold(0.0f32, f32::max).ceil() as isize;
    let mut start = vec![0usize; nz + 1];
    for &(c, _) in &centres {
        start[c as usize / (nx * ny) + 1] += 1;
    }
    for z in 0..nz {
        start[z + 1] += start[z];
    }
    let mut centres = centres;
    {
        let mut rest: &mut [(u32, f32)] = &mut centres;
        let mut planes: Vec<&mut [(u32, f32)]> = Vec::with_capacity(nz);
        for z in 0..nz {
            let (a, b) = rest.split_at_mut(start[z + 1] - start[z]);
            planes.push(a);
            rest = b;
        }
        planes.into_par_iter().for_each(|p| p.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap().then(a.0.cmp(&b.0))));
    }
    // Integer radii give integer ry = r² − dz² − dy²: the half-width max{m : m² < ry} from a table.
    let integer = centres.iter().all(|c| c.1.fract() == 0.0);
    let rmax2 = (rmax * rmax) as usize;
    let half: Vec<isize> = if integer {
        let mut h = vec![0isize; rmax2 + 1];
        let mut m = 0isize;
        for (ry, v) in h.iter_mut().enumerate().skip(1) {
            while ((m + 1) * (m + 1)) < ry as isize {
                m += 1;
            }
            *v = m;
        }
        h
    } else {
        Vec::new()
    };
    // The output starts as the radii themselves (every centre covers itself), so the centres
    // carry their radii and the stamping reads nothing but its own slice.
    vals.par_chunks_mut((nx * ny).max(1)).enumerate().for_each(|(z, slice)| {
        let z = z as isize;
        for cz in (z - rmax)..=(z + rmax) {
            let Some(czw) = wrap(cz, nz, periodic[2]) else { continue };
            let dz = z - cz;
            for &(c, rc) in &centres[start[czw]..start[czw + 1]] {
                let c = c as usize;
                let rz = rc * rc - (dz * dz) as f32;
                if rz <= 0.0 {
                    break; // the rest of this plane's balls are no larger
                }
                let (cy, cx) = (((c / nx) % ny) as isize, (c % nx) as isize);
                let ri = rc.ceil() as isize;
                for dy in -ri..=ri {
                    let ry = rz - (dy * dy) as f32;
                    if ry <= 0.0 {
                        continue;
                    }
                    let Some(yy) = wrap(cy + dy, ny, periodic[1]) else { continue };
                    // Largest |dx| with dx² < ry.
                    let m = if integer {
                        half[ry as usize]
                    } else {
                        let mut m = ry.sqrt().ceil() as isize;
                        while m > 0 && (m * m) as f32 >= ry {
                            m -= 1;
                        }
                        m
                    };
                    // No pore test in the loop: every voxel centre closer to c than r_c ≤ dt(c)
                    // is pore, so the row segment is a plain (vectorized) max; the final pass
                    // clears anything outside the mask a caller passed.
                    let row = &mut slice[yy * nx..(yy + 1) * nx];
                    if periodic[0] {
                        for dx in -m..=m {
                            let xx = (cx + dx).rem_euclid(nx as isize) as usize;
                            row[xx] = row[xx].max(rc);
                        }
                    } else {
                        let lo = (cx - m).max(0) as usize;
                        let hi = (cx + m).min(nx as isize - 1) as usize;
                        for v in &mut row[lo..=hi] {
                            *v = v.max(rc);
                        }
                    }
                }
            }
        }
    });
    // Only pore voxels carry a radius.
    vals.par_iter_mut().zip(pv.par_iter()).for_each(|(v, &p)| {
        if !p {
            *v = 0.0;
        }
    });
    Array3::from_shape_vec((nz, ny, nx), vals).unwrap()
}

#[inline]
fn wrap(i: isize, n: usize, periodic: bool) -> Option<usize> {
    if i >= 0 && (i as usize) < n {
        Some(i as usize)
    } else if periodic {
        Some(i.rem_euclid(n as isize) as usize)
    } else {
        None
    }
}

/// Local thickness of the pore space (radii in voxels; 0 in solid). `dist2` is the squared
/// distance to solid, e.g. `squared_distance(solid)`.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::{distance::squared_distance, thickness::{local_thickness, Radii}};
/// // A slit 6 voxels wide: every pore voxel is covered by a ball of radius 3.
/// let pore = Array3::from_shape_fn((8, 4, 4), |(z, _, _)| (1..7).contains(&z));
/// let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [true, true, false]);
/// let lt = local_thickness(pore.view(), &d2, Radii::Integer, [true, true, false]);
/// assert!(lt.indexed_iter().all(|((z, _, _), &v)| if (1..7).contains(&z) { v == 3.0 } else { v == 0.0 }));
/// ```
pub fn local_thickness(pore: ArrayView3<bool>, dist2: &Array3<f32>, radii: Radii, periodic: [bool; 3]) -> Array3<f32> {
    let r = centre_radii(pore, dist2, radii);
    stamp_balls(pore, r, periodic)
}
