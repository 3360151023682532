//! Synthetic CT-like gray images of a label volume, so that segmentation can be scored against the
//! labels it came from.
//!
//! **Model, in order.** (1) each label gets its gray level; (2) partial-volume blur by a Gaussian of
//! σ voxels (the scanner's point-spread function); (3) beam hardening as cupping, a brightness
//! deficit growing towards the centre of each z-slice, `g·(1 − s·(1 − ρ²))` with ρ the radius over
//! the half-diagonal; (4) ring artefacts: concentric rings about the rotation axis (z), an offset
//! drawn per integer radius with standard deviation `a`·contrast; (5) Gaussian noise of standard
//! deviation contrast / SNR, where contrast is the difference between the two extreme phase gray
//! levels. Then clamping to the output type.

use crate::error::{fail, Result};
use ndarray::Array3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rockvox_io::SampleType;
use rockvox_io::VoxelData;

#[derive(Clone, Debug, PartialEq)]
pub struct CtParams {
    /// Gray level per label value; unlisted labels get the mean of the listed levels.
    pub levels: Vec<(u8, f32)>,
    /// Partial-volume blur σ in voxels (0: none).
    pub blur_sigma: f64,
    /// Signal-to-noise ratio: contrast over noise σ (infinite: no noise).
    pub snr: f64,
    /// Ring-artefact amplitude as a fraction of the contrast (0: none).
    pub ring_amplitude: f64,
    /// Beam-hardening cupping strength, fraction of the gray level lost at the centre (0: none).
    pub beam_hardening: f64,
    pub output: SampleType,
    pub seed: u64,
}

impl Default for CtParams {
    fn default() -> Self {
        CtParams {
            levels: vec![(0, 15000.0), (1, 40000.0), (2, 25000.0), (3, 8000.0)],
            blur_sigma: 0.8,
            snr: 10.0,
            ring_amplitude: 0.0,
            beam_hardening: 0.0,
            output: SampleType::U16,
            seed: 0,
        }
    }
}

/// Make a gray image from `labels`.
pub fn synthetic_ct(labels: &Array3<u8>, p: &CtParams) -> Result<VoxelData> {
    if p.levels.is_empty() {
        fail!("no gray levels given");
    }
    if !(p.snr > 0.0) {
        fail!("SNR {} must be positive (use inf for no noise)", p.snr);
    }
    let mean = p.levels.iter().map(|l| l.1).sum::<f32>() / p.levels.len() as f32;
    let mut table = [mean; 256];
    for &(l, g) in &p.levels {
        table[l as usize] = g;
    }
    let present: Vec<f32> = {
        let mut seen = [false; 256];
        labels.iter().for_each(|&v| seen[v as usize] = true);
        (0..256).filter(|&i| seen[i]).map(|i| table[i]).collect()
    };
    let lo = present.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = present.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    let contrast = ((hi - lo) as f64).max(1e-6);
    let mut g = labels.mapv(|l| table[l as usize]);
    if p.blur_sigma > 0.0 {
        g = rockvox_morphology::filters::gaussian(&g, [p.blur_sigma; 3], [false; 3]);
    }
    let (nz, ny, nx) = g.dim();
    let (cx, cy) = (nx as f64 / 2.0, ny as f64 / 2.0);
    let rmax = (cx * cx + cy * cy).sqrt().max(1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let rings: Vec<f64> = if p.ring_amplitude > 0.0 {
        let n = Normal::new(0.0, p.ring_amplitude * contrast).unwrap();
        (0..=rmax.ceil() as usize + 1).map(|_| n.sample(&mut rng)).collect()
    } else {
        Vec::new()
    };
    let noise = if p.snr.is_finite() { Some(Normal::new(0.0, contrast / p.snr).unwrap()) } else { None };
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let dx = x as f64 + 0.5 - cx;
                let dy = y as f64 + 0.5 - cy;
                let rho = (dx * dx + dy * dy).sqrt();
                let mut v = g[[z, y, x]] as f64;
                if p.beam_hardening > 0.0 {
                    v *= 1.0 - p.beam_hardening * (1.0 - (rho / rmax).powi(2));
                }
                if !rings.is_empty() {
                    v += rings[rho.round() as usize];
                }
                if let Some(n) = &noise {
                    v += n.sample(&mut rng);
                }
                g[[z, y, x]] = v as f32;
            }
        }
    }
    Ok(match p.output {
        SampleType::U8 => VoxelData::U8(g.mapv(|v| v.round().clamp(0.0, 255.0) as u8)),
        SampleType::U16 => VoxelData::U16(g.mapv(|v| v.round().clamp(0.0, 65535.0) as u16)),
        SampleType::F32 => VoxelData::F32(g),
    })
}
