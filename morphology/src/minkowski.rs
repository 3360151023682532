//! Minkowski functionals of a voxel set: volume, surface area, integral of mean curvature and
//! Euler characteristic.
//!
//! - **Volume:** voxel count × voxel volume.
//! - **Surface area (Crofton):** S_V = 2 E\[P_L\], the surface per volume is twice the mean number of
//!   boundary crossings per unit length of a test line in an isotropic random direction. P_L is
//!   counted on the 13 lattice directions (3 axes, 6 face and 4 body diagonals, in physical
//!   space) and averaged with the solid angle each direction stands for (its Voronoi cell on the
//!   sphere, integrated once on a fine Fibonacci grid). Counting voxel faces instead
//!   overestimates a sphere's area by 50 % at any resolution; see the tests.
//! - **Integral of mean curvature (Crofton):** M = ∫ (κ₁ + κ₂)/2 dS = 2π · b̄, with b̄ the mean
//!   over directions of ∫ χ(X ∩ plane) d(offset): the 2-D Euler characteristics of the slices
//!   normal to x, y and z, times the slice spacing, averaged over the three axes. For a ball, 4πR.
//! - **Euler characteristic:** χ = V − E + F − C of the cubical complex of the voxels as closed
//!   unit cubes (26-connected set, 6-connected complement): components − tunnels + cavities.
//!
//! The set is `true` voxels. The surface area is the interface inside the volume (faces where
//! the image cuts the set do not count); for the Euler characteristic and the curvature, outside
//! the volume is not in the set.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::minkowski::euler_characteristic;
//! let ball = Array3::from_shape_fn((9, 9, 9), |(z, y, x)| {
//!     let d = |v: usize| v as f64 - 4.0;
//!     d(z).powi(2) + d(y).powi(2) + d(x).powi(2) <= 9.0
//! });
//! assert_eq!(euler_characteristic(ball.view()), 1);
//! let shell = ball.mapv(|b| !b);  // the complement in the 9³ box: a box with a cavity
//! assert_eq!(euler_characteristic(shell.view()), 2);
//! ```

use ndarray::{ArrayView3, Axis};
use rayon::prelude::*;

/// The four functionals, in the physical units of the spacing passed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Functionals {
    pub volume: f64,
    pub surface: f64,
    pub mean_curvature_integral: f64,
    pub euler: i64,
}

/// The 13 lattice directions `(dz, dy, dx)`, one of each ± pair.
pub const DIRECTIONS: [(isize, isize, isize); 13] = [
    (0, 0, 1), (0, 1, 0), (1, 0, 0),
    (0, 1, 1), (0, 1, -1), (1, 0, 1), (1, 0, -1), (1, 1, 0), (1, -1, 0),
    (1, 1, 1), (1, 1, -1), (1, -1, 1), (1, -1, -1),
];

/// Solid-angle weights of the 13 directions (summing to 1) for voxel spacing `[sx, sy, sz]`:
/// the share of a fine Fibonacci grid on the sphere closest to ±each direction.
pub fn direction_weights(spacing: [f64; 3]) -> [f64; 13] {
    let dirs: Vec<[f64; 3]> = DIRECTIONS
        .iter()
        .map(|&(dz, dy, dx)| {
            let v = [dx as f64 * spacing[0], dy as f64 * spacing[1], dz as f64 * spacing[2]];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        })
        .collect();
    let n = 200_000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut w = [0.0; 13];
    for i in 0..n {
        let z = 1.0 - (2 * i + 1) as f64 / n as f64;
        let r = (1.0 - z * z).sqrt();
        let (s, c) = (golden * i as f64).sin_cos();
        let p = [r * c, r * s, z];
        let (mut best, mut bd) = (0, f64::NEG_INFINITY);
        for (k, d) in dirs.iter().enumerate() {
            let dot = (p[0] * d[0] + p[1] * d[1] + p[2] * d[2]).abs();
            if dot > bd {
                bd = dot;
                best = k;
            }
        }
        w[best] += 1.0 / n as f64;
    }
    w
}

/// Surface area of the set by Crofton's formula on 13 directions (physical units², spacing
/// `[sx, sy, sz]`).
pub fn surface_area(set: ArrayView3<bool>, spacing: [f64; 3]) -> f64 {
    let (nz, ny, nx) = set.dim();
    let w = direction_weights(spacing);
    let cell = spacing[0] * spacing[1] * spacing[2];
    let mut s = 0.0;
    for (k, &(dz, dy, dx)) in DIRECTIONS.iter().enumerate() {
        let len = ((dx as f64 * spacing[0]).powi(2) + (dy as f64 * spacing[1]).powi(2) + (dz as f64 * spacing[2]).powi(2)).sqrt();
        // Steps (p, p + d) with both ends inside: the interface within the volume, not the
        // faces where the image is cut.
        let (cross, steps) = (0..nz)
            .into_par_iter()
            .map(|z| {
                let (mut c, mut n) = (0u64, 0u64);
                let z2 = z as isize + dz;
                if z2 < 0 || z2 as usize >= nz {
                    return (0, 0);
                }
                for y in 0..ny {
                    let y2 = y as isize + dy;
                    if y2 < 0 || y2 as usize >= ny {
                        continue;
                    }
                    for x in 0..nx {
                        let x2 = x as isize + dx;
                        if x2 < 0 || x2 as usize >= nx {
                            continue;
                        }
                        n += 1;
                        c += (set[[z, y, x]] != set[[z2 as usize, y2 as usize, x2 as usize]]) as u64;
                    }
                }
                (c, n)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        // S_V = 2 P_L on the part of the volume these steps sample (one voxel per step).
        if steps > 0 {
            s += 2.0 * w[k] * cross as f64 / len * cell;
        }
    }
    s
}

/// 2-D Euler characteristic (8-connected set) of a slice, as V − E + F of closed unit squares.
fn euler_2d(get: impl Fn(isize, isize) -> bool, nu: usize, nv: usize) -> i64 {
    let (mut v, mut e, mut f) = (0i64, 0i64, 0i64);
    for a in 0..=nv as isize {
        for b in 0..=nu as isize {
            // Vertex (a, b) is the corner shared by pixels (a−1..a, b−1..b).
            if get(a - 1, b - 1) || get(a - 1, b) || get(a, b - 1) || get(a, b) {
                v += 1;
            }
            // Edge from (a, b) to (a, b + 1), between pixel rows a − 1 and a.
            if (b as usize) < nu && (get(a - 1, b) || get(a, b)) {
                e += 1;
            }
            // Edge from (a, b) to (a + 1, b), between pixel columns b − 1 and b.
            if (a as usize) < nv && (get(a, b - 1) || get(a, b)) {
                e += 1;
            }
            if (a as usize) < nv && (b as usize) < nu && get(a, b) {
                f += 1;
            }
        }
    }
    v - e + f
}

/// Euler characteristic of the set (26-connected; its complement 6-connected).
pub fn euler_characteristic(set: ArrayView3<bool>) -> i64 {
    let (nz, ny, nx) = set.dim();
    let at = |z: isize, y: isize, x: isize| z >= 0 && y >= 0 && x >= 0 && (z as usize) < nz && (y as usize) < ny && (x as usize) < nx && set[[z as usize, y as usize, x as usize]];
    // Lattice points (z, y, x) in 0..=n; a cell is in the complex if any voxel containing it is.
    (0..=nz as isize)
        .into_par_iter()
        .map(|z| {
            let (mut v, mut e, mut f, mut c) = (0i64, 0i64, 0i64, 0i64);
            for y in 0..=ny as isize {
                for x in 0..=nx as isize {
                    let any = |zs: &[isize], ys: &[isize], xs: &[isize]| zs.iter().any(|&a| ys.iter().any(|&b| xs.iter().any(|&cc| at(a, b, cc))));
                    let (z0, y0, x0) = ([z - 1, z], [y - 1, y], [x - 1, x]);
                    if any(&z0, &y0, &x0) {
                        v += 1;
                    }
                    // Edges along x, y, z starting at this point.
                    if (x as usize) < nx && any(&z0, &y0, &[x]) {
                        e += 1;
                    }
                    if (y as usize) < ny && any(&z0, &[y], &x0) {
                        e += 1;
                    }
                    if (z as usize) < nz && any(&[z], &y0, &x0) {
                        e += 1;
                    }
                    // Faces normal to z, y, x.
                    if (y as usize) < ny && (x as usize) < nx && any(&z0, &[y], &[x]) {
                        f += 1;
                    }
                    if (z as usize) < nz && (x as usize) < nx && any(&[z], &y0, &[x]) {
                        f += 1;
                    }
                    if (z as usize) < nz && (y as usize) < ny && any(&[z], &[y], &x0) {
                        f += 1;
                    }
                    if at(z, y, x) {
                        c += 1;
                    }
                }
            }
            v - e + f - c
        })
        .sum()
}

/// Integral of mean curvature by Crofton's formula over the slices normal to each axis.
pub fn mean_curvature_integral(set: ArrayView3<bool>, spacing: [f64; 3]) -> f64 {
    let mut b = 0.0;
    // Slices normal to z (axis 0 of the array), y, x; spacing index x=0, y=1, z=2.
    for (ax, sp) in [(0usize, spacing[2]), (1, spacing[1]), (2, spacing[0])] {
        let chi: i64 = set
            .axis_iter(Axis(ax))
            .into_par_iter()
            .map(|s| {
                let (nv, nu) = s.dim();
                euler_2d(|a, b| a >= 0 && b >= 0 && (a as usize) < nv && (b as usize) < nu && s[[a as usize, b as usize]], nu, nv)
            })
            .sum();
        b += chi as f64 * sp / 3.0;
    }
    2.0 * std::f64::consts::PI * b
}

/// All four functionals.
pub fn functionals(set: ArrayView3<bool>, spacing: [f64; 3]) -> Functionals {
    let n = set.iter().filter(|&&v| v).count() as f64;
    Functionals {
        volume: n * spacing[0] * spacing[1] * spacing[2],
        surface: surface_area(set, spacing),
        mean_curvature_integral: mean_curvature_integral(set, spacing),
        euler: euler_characteristic(set),
    }
}

/// Surface area by counting voxel faces between the set and the rest, the border of the volume
/// included (the estimator Crofton replaces; kept for comparison).
pub fn face_count_area(set: ArrayView3<bool>, spacing: [f64; 3]) -> f64 {
    let (nz, ny, nx) = set.dim();
    let at = |z: isize, y: isize, x: isize| z >= 0 && y >= 0 && x >= 0 && (z as usize) < nz && (y as usize) < ny && (x as usize) < nx && set[[z as usize, y as usize, x as usize]];
    let (mut fx, mut fy, mut fz) = (0u64, 0u64, 0u64);
    for z in -1..nz as isize {
        for y in -1..ny as isize {
            for x in -1..nx as isize {
                let c = at(z, y, x);
                fx += (c != at(z, y, x + 1) && y >= 0 && z >= 0) as u64;
                fy += (c != at(z, y + 1, x) && x >= 0 && z >= 0) as u64;
                fz += (c != at(z + 1, y, x) && x >= 0 && y >= 0) as u64;
            }
        }
    }
    fx as f64 * spacing[1] * spacing[2] + fy as f64 * spacing[0] * spacing[2] + fz as f64 * spacing[0] * spacing[1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    fn ball(n: usize, r: f64) -> Array3<bool> {
        let c = n as f64 / 2.0;
        Array3::from_shape_fn((n, n, n), |(z, y, x)| {
            let d = |v: usize| v as f64 + 0.5 - c;
            d(z).powi(2) + d(y).powi(2) + d(x).powi(2) <= r * r
        })
    }

    #[test]
    fn weights_sum_to_one_and_axes_share_equally() {
        let w = direction_weights([1.0; 3]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        assert!((w[0] - w[1]).abs() < 1e-3 && (w[1] - w[2]).abs() < 1e-3);
        assert!((w[9] - w[12]).abs() < 1e-3);
    }

    /// A voxelized ball of radius R: Crofton within 2 % of 4πR² for R ≥ 10, while counting faces
    /// is 50 % high (the area projected on three axes, 6πR²).
    #[test]
    fn ball_surface_and_curvature() {
        for r in [10.0, 16.0, 24.0] {
            let b = ball((2.0 * r) as usize + 6, r);
            let s = surface_area(b.view(), [1.0; 3]);
            let exact = 4.0 * std::f64::consts::PI * r * r;
            assert!((s / exact - 1.0).abs() < 0.02, "R {r}: Crofton {s} against {exact}");
            let f = face_count_area(b.view(), [1.0; 3]);
            assert!((f / exact - 1.5).abs() < 0.05, "R {r}: faces {f}");
            let m = mean_curvature_integral(b.view(), [1.0; 3]);
            let mexact = 4.0 * std::f64::consts::PI * r;
            assert!((m / mexact - 1.0).abs() < 0.05, "R {r}: M {m} against {mexact}");
            assert_eq!(euler_characteristic(b.view()), 1);
        }
    }

    #[test]
    fn euler_of_a_torus_and_two_balls() {
        // A torus of tube radius 3 around a ring of radius 8: one component, one tunnel → χ = 0.
        let n = 28;
        let t = Array3::from_shape_fn((12, n, n), |(z, y, x)| {
            let (dx, dy, dz) = (x as f64 + 0.5 - 14.0, y as f64 + 0.5 - 14.0, z as f64 + 0.5 - 6.0);
            let rho = (dx * dx + dy * dy).sqrt() - 8.0;
            rho * rho + dz * dz <= 9.0
        });
        assert_eq!(euler_characteristic(t.view()), 0);
        let mut b2 = Array3::from_elem((10, 10, 24), false);
        for (z, y, x) in [(5usize, 5usize, 5usize), (5, 5, 17)] {
            for dz in -3isize..=3 {
                for dy in -3isize..=3 {
                    for dx in -3isize..=3 {
                        if dz * dz + dy * dy + dx * dx <= 9 {
                            b2[[(z as isize + dz) as usize, (y as isize + dy) as usize, (x as isize + dx) as usize]] = true;
                        }
                    }
                }
            }
        }
        assert_eq!(euler_characteristic(b2.view()), 2);
    }
}
