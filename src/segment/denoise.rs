//! Denoising filters for gray CT volumes.
//!
//! - **Median** over a cube of side 2r + 1 (r = 1 or 2), the classic impulse-noise filter.
//! - **Gaussian**, from the morphology crate.
//! - **Anisotropic diffusion** (Perona & Malik 1990), the edge-preserving choice: it smooths within
//!   phases and stops at grain boundaries, where the gradient is large compared with κ. Chosen over
//!   non-local means for its cost (6 neighbours per iteration, streaming) and over the bilateral
//!   filter because its single parameter κ maps directly onto the phase contrast; measured in
//!   docs/segmentation.md. Conductance g = exp(−(|∇I|/κ)²), explicit steps with λ = 1/7 (stable in
//!   3-D for λ ≤ 1/6).

use ndarray::Array3;
use rayon::prelude::*;

/// Median over the (2r + 1)³ cube, edges clamped. Generic over the sample type, so a u16 scan
/// stays u16 (the median only reorders values).
pub fn median<S: ndarray::Data<Elem = T> + Sync, T: Copy + PartialOrd + Default + Send + Sync>(a: &ndarray::ArrayBase<S, ndarray::Ix3>, r: usize) -> Array3<T> {
    let (nz, ny, nx) = a.dim();
    let ri = r as isize;
    let mut out = Array3::<T>::default((nz, ny, nx));
    out.outer_iter_mut().into_par_iter().enumerate().for_each(|(z, mut slice)| {
        let mut buf = Vec::with_capacity((2 * r + 1).pow(3));
        for y in 0..ny {
            for x in 0..nx {
                buf.clear();
                for dz in -ri..=ri {
                    let zz = (z as isize + dz).clamp(0, nz as isize - 1) as usize;
                    for dy in -ri..=ri {
                        let yy = (y as isize + dy).clamp(0, ny as isize - 1) as usize;
                        for dx in -ri..=ri {
                            let xx = (x as isize + dx).clamp(0, nx as isize - 1) as usize;
                            buf.push(a[[zz, yy, xx]]);
                        }
                    }
                }
                let m = buf.len() / 2;
                let (_, v, _) = buf.select_nth_unstable_by(m, |p, q| p.partial_cmp(q).unwrap());
                slice[[y, x]] = *v;
            }
        }
    });
    out
}

pub fn anisotropic_diffusion(a: &Array3<f32>, iterations: usize, kappa: f32) -> Array3<f32> {
    let (nz, ny, nx) = a.dim();
    let mut cur = a.clone();
    let lambda = 1.0f32 / 7.0;
    let k2 = kappa * kappa;
    for _ in 0..iterations {
        let src = &cur;
        let mut next = Array3::<f32>::zeros((nz, ny, nx));
        next.outer_iter_mut().into_par_iter().enumerate().for_each(|(z, mut slice)| {
            for y in 0..ny {
                for x in 0..nx {
                    let c = src[[z, y, x]];
                    let mut flux = 0.0f32;
                    let mut add = |v: f32| {
                        let d = v - c;
                        flux += d * (-(d * d) / k2).exp();
                    };
                    if z > 0 { add(src[[z - 1, y, x]]) }
                    if z + 1 < nz { add(src[[z + 1, y, x]]) }
                    if y > 0 { add(src[[z, y - 1, x]]) }
                    if y + 1 < ny { add(src[[z, y + 1, x]]) }
                    if x > 0 { add(src[[z, y, x - 1]]) }
                    if x + 1 < nx { add(src[[z, y, x + 1]]) }
                    slice[[y, x]] = c + lambda * flux;
                }
            }
        });
        cur = next;
    }
    cur
}
