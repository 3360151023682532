//! Exact Euclidean distance transform.
//!
//! **Algorithm.** Felzenszwalb & Huttenlocher (2012): the squared distance is separable, so a 1-D
//! lower envelope of parabolas runs along x, then y, then z, each pass taking the previous one's
//! squared distances as input. Each pass is O(n) per line and lines run in parallel. Anisotropic
//! voxels enter as the squared spacing in each pass. A periodic axis is handled by running its
//! lines on three copies (the minimal image is always within one period) and keeping the middle.
//!
//! Squared distances are exact for isotropic unit voxels (integers, held exactly in f32 up to
//! 2²⁴, i.e. distances up to 4096 voxels).
//!
//! Convention (as `scipy.ndimage.distance_transform_edt`): the distance of a voxel centre to the
//! nearest centre of a *background* voxel; background voxels get 0; outside a non-periodic image
//! is not background. A volume without background gets +∞.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::distance::squared_distance;
//! let mut solid = Array3::from_elem((1, 1, 7), false);
//! solid[[0, 0, 0]] = true;
//! let d2 = squared_distance(solid.view(), [1.0; 3], [false; 3]);
//! assert_eq!(d2[[0, 0, 6]], 36.0);
//! ```

use ndarray::{Array3, ArrayView3, Axis, Zip};
use rayon::prelude::*;

/// Lower envelope of parabolas w2·(q − v)² + f[v] sampled at q = 0..n (in place into `out`).
/// With `arg`, also the sample index of the parabola that gives each output (the nearest
/// feature's position along the line).
fn dt1d(f: &[f32], out: &mut [f32], w2: f64, v: &mut Vec<usize>, z: &mut Vec<f64>) {
    dt1d_arg(f, out, w2, v, z, None)
}

fn dt1d_arg(f: &[f32], out: &mut [f32], w2: f64, v: &mut Vec<usize>, z: &mut Vec<f64>, mut arg: Option<&mut [usize]>) {
    let n = f.len();
    v.clear();
    z.clear();
    let first = match f.iter().position(|x| x.is_finite()) {
        Some(q) => q,
        None => {
            out.iter_mut().for_each(|o| *o = f32::INFINITY);
            return;
        }
    };
    v.push(first);
    z.push(f64::NEG_INFINITY);
    z.push(f64::INFINITY);
    let val = |q: usize| f[q] as f64 + w2 * (q * q) as f64;
    for q in first + 1..n {
        if !f[q].is_finite() {
            continue;
        }
        let mut k = v.len() - 1;
        let mut s;
        loop {
            let p = v[k];
            s = (val(q) - val(p)) / (2.0 * w2 * (q - p) as f64);
            if s <= z[k] && k > 0 {
                v.pop();
                z.pop();
                k -= 1;
            } else {
                break;
            }
        }
        if s <= z[k] {
            // k == 0 and the new parabola dominates the whole line.
            v[0] = q;
            z[1] = f64::INFINITY;
            continue;
        }
        v.push(q);
        z[k + 1] = s;
        z.push(f64::INFINITY);
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = (w2 * d * d + f[v[k]] as f64) as f32;
        if let Some(a) = arg.as_deref_mut() {
            a[q] = v[k];
        }
    }
}

/// Run the 1-D transform on one line (periodic lines on three copies, keeping the middle).
#[allow(clippy::too_many_arguments)]
fn line(src: &[f32], out: &mut [f32], w2: f64, periodic: bool, v: &mut Vec<usize>, z: &mut Vec<f64>, ext: &mut Vec<f32>, eout: &mut Vec<f32>) {
    let n = src.len();
    if periodic && n > 1 {
        ext.clear();
        for k in 0..3 * n {
            ext.push(src[k % n]);
        }
        eout.resize(3 * n, 0.0);
        dt1d(ext, eout, w2, v, z);
        out.copy_from_slice(&eout[n..2 * n]);
    } else {
        dt1d(src, out, w2, v, z);
    }
}

/// The first pass, along x on the binary input: the distance to the nearest background voxel of
/// the same row, by a forward and a backward scan.
fn pass_x(background: &ArrayView3<bool>, a: &mut Array3<f32>, w2: f64, periodic: bool) {
    let nx = a.dim().2;
    Zip::from(a.lanes_mut(Axis(2))).and(background.lanes(Axis(2))).par_for_each(|mut out, bg| {
        let reps = if periodic { 2 } else { 1 };
        let mut d = vec![f64::INFINITY; nx];
        let mut last: Option<isize> = None;
        for r in 0..reps {
            for x in 0..nx {
                if bg[x] {
                    last = Some((r * nx + x) as isize);
                }
                if let Some(l) = last {
                    d[x] = d[x].min(((r * nx + x) as isize - l) as f64);
                }
            }
        }
        last = None;
        for r in 0..reps {
            for x in (0..nx).rev() {
                let pos = (reps * nx - 1 - (r * nx + (nx - 1 - x))) as isize;
                if bg[x] {
                    last = Some(pos);
                }
                if let Some(l) = last {
                    d[x] = d[x].min((l - pos) as f64);
                }
            }
        }
        for x in 0..nx {
            out[x] = if d[x].is_finite() { (w2 * d[x] * d[x]) as f32 } else { f32::INFINITY };
        }
    });
}

/// A pass along y or z: each 2-D slab holding whole lines is transposed into a buffer (lines
/// contiguous), transformed, and written back, so strided lines never touch memory one float per
/// cache line.
fn pass_strided(a: &mut Array3<f32>, axis_nd: usize, w2: f64, periodic: bool) {
    // For the y pass, slabs are z-slices (y, x); for the z pass, they are y-rows (z, x).
    let slab_axis = if axis_nd == 1 { 0 } else { 1 };
    a.axis_iter_mut(Axis(slab_axis)).into_par_iter().for_each(|mut slab| {
        let (nl, nx) = slab.dim(); // nl: length of the lines (y or z), nx: number of lines
        let mut buf = vec![0.0f32; nl * nx];
        for l in 0..nl {
            for x in 0..nx {
                buf[x * nl + l] = slab[[l, x]];
            }
        }
        let (mut v, mut z, mut ext, mut eout) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut out = vec![0.0f32; nl];
        for x in 0..nx {
            line(&buf[x * nl..(x + 1) * nl], &mut out, w2, periodic, &mut v, &mut z, &mut ext, &mut eout);
            for l in 0..nl {
                slab[[l, x]] = out[l];
            }
        }
    });
}

/// Squared distance from every voxel to the nearest `background` voxel. `spacing` and `periodic`
/// are `[x, y, z]`; the result is in squared spacing units.
pub fn squared_distance(background: ArrayView3<bool>, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<f32> {
    let mut a = Array3::<f32>::zeros(background.dim());
    // Array axes are (z, y, x).
    pass_x(&background, &mut a, spacing[0] * spacing[0], periodic[0]);
    pass_strided(&mut a, 1, spacing[1] * spacing[1], periodic[1]);
    pass_strided(&mut a, 0, spacing[2] * spacing[2], periodic[2]);
    a
}

/// The squared distance map and the feature transform: for every voxel, the linear index
/// `(z·ny + y)·nx + x` of a nearest `background` voxel (`u32::MAX` where there is none).
#[derive(Clone, Debug)]
pub struct FeatureTransform {
    pub d2: Array3<f32>,
    pub index: Array3<u32>,
}

/// [`squared_distance`] together with the nearest background voxel of each voxel (ties go to
/// one of the nearest). **Algorithm:** the same three separable passes, each carrying the
/// position of the parabola that wins: after the x pass a voxel knows its nearest feature in its
/// row; the y pass picks the best row, whose feature it inherits; the z pass the best plane.
/// Costs about three times [`squared_distance`] (lines gathered one by one) plus 4 bytes per voxel.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::distance::feature_transform;
/// let mut bg = Array3::from_elem((1, 3, 6), false);
/// bg[[0, 2, 5]] = true;
/// let ft = feature_transform(bg.view(), [1.0; 3], [false; 3]);
/// assert_eq!(ft.index[[0, 0, 0]], 2 * 6 + 5);
/// assert_eq!(ft.d2[[0, 0, 0]], 29.0);
/// ```
pub fn feature_transform(background: ArrayView3<bool>, spacing: [f64; 3], periodic: [bool; 3]) -> FeatureTransform {
    let (nz, ny, nx) = background.dim();
    let mut d2 = Array3::<f32>::from_elem((nz, ny, nx), f32::INFINITY);
    let mut index = Array3::<u32>::from_elem((nz, ny, nx), u32::MAX);
    ndarray::Zip::indexed(&mut d2).and(&mut index).and(&background).for_each(|(z, y, x), d, i, &b| {
        if b {
            *d = 0.0;
            *i = ((z * ny + y) * nx + x) as u32;
        }
    });
    // Array axis 2 is x, 1 is y, 0 is z; spacing and periodic are [x, y, z].
    for (ax_nd, ax) in [(2usize, 0usize), (1, 1), (0, 2)] {
        let w2 = spacing[ax] * spacing[ax];
        let per = periodic[ax] && background.shape()[ax_nd] > 1;
        Zip::from(d2.lanes_mut(Axis(ax_nd))).and(index.lanes_mut(Axis(ax_nd))).par_for_each(|mut dl, mut il| {
            let n = dl.len();
            let reps = if per { 3 } else { 1 };
            let f: Vec<f32> = (0..reps * n).map(|k| dl[k % n]).collect();
            let ids: Vec<u32> = (0..reps * n).map(|k| il[k % n]).collect();
            let mut out = vec![0.0f32; reps * n];
            let mut arg = vec![0usize; reps * n];
            let (mut v, mut zz) = (Vec::new(), Vec::new());
            dt1d_arg(&f, &mut out, w2, &mut v, &mut zz, Some(&mut arg));
            let off = if per { n } else { 0 };
            for q in 0..n {
                dl[q] = out[off + q];
                il[q] = if out[off + q].is_finite() { ids[arg[off + q]] } else { u32::MAX };
            }
        });
    }
    FeatureTransform { d2, index }
}

/// Distance (not squared) from each `true` voxel of `mask` to the nearest `false` voxel.
pub fn distance_to_complement(mask: ArrayView3<bool>, spacing: [f64; 3], periodic: [bool; 3]) -> Array3<f32> {
    let bg = mask.mapv(|m| !m);
    squared_distance(bg.view(), spacing, periodic).mapv(f32::sqrt)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(bg: &Array3<bool>, sp: [f64; 3], per: [bool; 3]) -> Array3<f32> {
        let (nz, ny, nx) = bg.dim();
        let pts: Vec<(usize, usize, usize)> = bg.indexed_iter().filter(|(_, &b)| b).map(|(i, _)| i).collect();
        Array3::from_shape_fn(bg.dim(), |(z, y, x)| {
            let mut best = f64::INFINITY;
            for &(a, b, c) in &pts {
                let d = |i: usize, j: usize, n: usize, p: bool| {
                    let d = (i as f64 - j as f64).abs();
                    if p { d.min(n as f64 - d) } else { d }
                };
                let (dz, dy, dx) = (d(z, a, nz, per[2]), d(y, b, ny, per[1]), d(x, c, nx, per[0]));
                best = best.min(dx * dx * sp[0] * sp[0] + dy * dy * sp[1] * sp[1] + dz * dz * sp[2] * sp[2]);
            }
            best as f32
        })
    }

    #[test]
    fn equals_brute_force() {
        let mut s: u64 = 99;
        for trial in 0..40 {
            let dims = (2 + trial % 6, 3 + trial % 5, 4 + trial % 7);
            let density = [2, 10, 40][trial % 3];
            let bg = Array3::from_shape_fn(dims, |_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 33) % 100 < density
            });
            for (sp, per) in [([1.0, 1.0, 1.0], [false; 3]), ([0.5, 1.0, 2.5], [false; 3]), ([1.0; 3], [true, false, true]), ([1.3, 0.7, 1.0], [true; 3])] {
                let got = squared_distance(bg.view(), sp, per);
                let want = brute(&bg, sp, per);
                for (g, w) in got.iter().zip(want.iter()) {
                    if w.is_infinite() {
                        assert!(g.is_infinite());
                    } else {
                        assert!((g - w).abs() <= 1e-5 * w.max(1.0), "trial {trial} {sp:?} {per:?}: {g} vs {w}");
                    }
                }
                if sp == [1.0; 3] {
                    assert_eq!(got, want, "isotropic squared distances must be exact");
                }
                // The feature transform gives the same distances, and its feature is a
                // background voxel at exactly that distance.
                let ft = feature_transform(bg.view(), sp, per);
                let (nz, ny, nx) = bg.dim();
                for (((z, y, x), &i), (&d, &w)) in ft.index.indexed_iter().zip(ft.d2.iter().zip(want.iter())) {
                    if w.is_infinite() {
                        assert_eq!(i, u32::MAX);
                        continue;
                    }
                    assert!((d - w).abs() <= 1e-5 * w.max(1.0));
                    let i = i as usize;
                    let (fz, fy, fx) = (i / (nx * ny), (i / nx) % ny, i % nx);
                    assert!(bg[[fz, fy, fx]], "trial {trial}: feature is not background");
                    let dd = |a: usize, b: usize, n: usize, p: bool| {
                        let d = (a as f64 - b as f64).abs();
                        if p { d.min(n as f64 - d) } else { d }
                    };
                    let e = (dd(x, fx, nx, per[0]) * sp[0]).powi(2) + (dd(y, fy, ny, per[1]) * sp[1]).powi(2) + (dd(z, fz, nz, per[2]) * sp[2]).powi(2);
                    assert!((e as f32 - w).abs() <= 1e-4 * w.max(1.0), "trial {trial} {sp:?} {per:?}: feature at {e} vs {w}");
                }
            }
        }
    }
}
