//! Random media at a target porosity: overlapping spheres (the Boolean model) and Gaussian blobs.

use crate::error::{fail, Error, Result};
use super::voxelize::{spheres_mask, Sphere};
use ndarray::Array3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Overlapping spheres of radius `radius` voxels at uniformly random centres, periodic, until the
/// voxel porosity reaches `porosity`.
///
/// **Algorithm.** In the Boolean model the porosity is φ = exp(−λ·V) for λ centres per voxel and
/// sphere volume V, so λ = −ln φ / V. We place 95 % of that count, then add spheres in batches sized
/// from the same law applied to the remaining ratio, measuring the voxelized porosity each time; we
/// stop at the first batch that reaches the target. The result is within about one sphere volume of
/// the target (|Δφ| ≲ V / N).
pub fn overlapping_spheres(size: [usize; 3], radius: f64, porosity: f64, seed: u64) -> Result<(Array3<u8>, Vec<Sphere>)> {
    if !(porosity > 0.0 && porosity < 1.0) {
        fail!("porosity {porosity} must be between 0 and 1");
    }
    if !(radius >= 0.5) {
        fail!("sphere radius {radius} voxels is below half a voxel");
    }
    let [nx, ny, nz] = size;
    let shape = [nz, ny, nx];
    let nvox = (nx * ny * nz) as f64;
    let vs = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut spheres: Vec<Sphere> = Vec::new();
    let add = |n: usize, spheres: &mut Vec<Sphere>, rng: &mut ChaCha8Rng| {
        for _ in 0..n {
            let c = [rng.random_range(0.0..nx as f64), rng.random_range(0.0..ny as f64), rng.random_range(0.0..nz as f64)];
            spheres.push(Sphere { centre: c, radius });
        }
    };
    let n0 = (-porosity.ln() / vs * nvox * 0.95).floor() as usize;
    add(n0, &mut spheres, &mut rng);
    for _ in 0..200 {
        let mask = spheres_mask(shape, &spheres, [true; 3]);
        let phi = mask.iter().filter(|&&s| !s).count() as f64 / nvox;
        if phi <= porosity {
            return Ok((mask.mapv(u8::from), spheres));
        }
        // Remaining factor exp(−Δλ V) = porosity/φ; add a fraction to approach from above.
        let dn = ((phi / porosity).ln() / vs * nvox * 0.5).ceil().max(1.0) as usize;
        add(dn, &mut spheres, &mut rng);
    }
    Err(Error::Invalid("overlapping spheres did not converge to the target porosity".into()))
}

/// Gaussian blobs: white noise smoothed by a Gaussian of σ = mean(size) / (40·blobiness) voxels,
/// thresholded at the `porosity` quantile, so the porosity is exact to one voxel. Low values are
/// pore. Periodic when asked (the filter wraps).
pub fn blobs(size: [usize; 3], porosity: f64, blobiness: f64, periodic: bool, seed: u64) -> Result<Array3<u8>> {
    if !(porosity > 0.0 && porosity < 1.0) {
        fail!("porosity {porosity} must be between 0 and 1");
    }
    if !(blobiness > 0.0) {
        fail!("blobiness {blobiness} must be positive");
    }
    let [nx, ny, nz] = size;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Array3::from_shape_simple_fn((nz, ny, nx), || StandardNormal.sample(&mut rng));
    let sigma = (nx + ny + nz) as f64 / 3.0 / (40.0 * blobiness);
    let smooth = rockvox_morphology::filters::gaussian(&noise, [sigma; 3], [periodic; 3]);
    let mut vals: Vec<f32> = smooth.iter().copied().collect();
    let k = ((porosity * vals.len() as f64).round() as usize).clamp(1, vals.len() - 1);
    let (_, &mut thr, _) = vals.select_nth_unstable_by(k, |a, b| a.partial_cmp(b).unwrap());
    Ok(smooth.mapv(|v| u8::from(v >= thr)))
}
