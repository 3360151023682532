//! REV and statistical REV (sREV) curves of the porosity or of any per-voxel field, in physical
//! units, with the sREV size at a coefficient-of-variation threshold.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox::analysis::rev::{rev_study, RevOptions};
//! let pore = Array3::from_shape_fn((24, 24, 24), |(z, y, x)| (x + 2 * y + 3 * z) % 5 < 2);
//! let field = pore.mapv(|p| p as u8 as f32);
//! let r = rev_study(field.view(), &RevOptions { diameters: vec![5, 10, 20], ..Default::default() }, 1.0).unwrap();
//! assert!((r.srev[2].mean - 0.4).abs() < 0.01);
//! ```

use crate::error::{fail, Result};
use ndarray::ArrayView3;
use rockvox_morphology::rev::{srev_size, Sampler, Window};
use serde::Serialize;

#[derive(Clone, Debug)]
pub struct RevOptions {
    /// Window diameters in voxels; empty: about 12 from 4 voxels to the smallest dimension.
    pub diameters: Vec<usize>,
    pub window: Window,
    /// Window centres per axis for the sREV.
    pub per_axis: usize,
    /// sREV threshold on std/mean.
    pub threshold: f64,
}

impl Default for RevOptions {
    fn default() -> Self {
        RevOptions { diameters: Vec::new(), window: Window::Sphere, per_axis: 6, threshold: 0.03 }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct RevPoint {
    pub diameter_voxels: usize,
    pub diameter_um: f64,
    /// REV: the centred window's value. sREV: the mean over windows.
    pub mean: f64,
    /// sREV only: the standard deviation over windows and their number.
    pub std: f64,
    /// sREV only: the 10th and 90th percentiles over windows (the plotted band).
    pub p10: f64,
    pub p90: f64,
    pub windows: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct RevStudy {
    pub window: &'static str,
    pub rev: Vec<RevPoint>,
    pub srev: Vec<RevPoint>,
    pub threshold: f64,
    /// The smallest diameter from which on std/mean < threshold (None: not reached in the volume).
    pub srev_diameter_voxels: Option<usize>,
    pub srev_diameter_um: Option<f64>,
}

/// Default diameters: about 12 evenly spaced from 4 voxels to the smallest dimension.
pub fn default_diameters(dim: (usize, usize, usize)) -> Vec<usize> {
    let m = dim.0.min(dim.1).min(dim.2);
    if m < 4 {
        return vec![m.max(1)];
    }
    let step = ((m - 4) / 11).max(1);
    let mut d: Vec<usize> = (0..12).map(|i| 4 + i * step).filter(|&d| d <= m).collect();
    if *d.last().unwrap() != m {
        d.push(m);
    }
    d
}

/// REV and sREV of `field` (`[z][y][x]`), `voxel_um` µm per voxel. Every diameter must fit in
/// the volume (1 to its smallest side), so that each has both an REV and an sREV point.
pub fn rev_study(field: ArrayView3<f32>, o: &RevOptions, voxel_um: f64) -> Result<RevStudy> {
    let (nz, ny, nx) = field.dim();
    let side = nz.min(ny).min(nx);
    if let Some(&bad) = o.diameters.iter().find(|&&d| d == 0 || d > side) {
        fail!("REV window diameter {bad} voxels does not fit in the volume {nx}×{ny}×{nz} (x, y, z): use 1 to {side}");
    }
    if o.per_axis == 0 {
        fail!("sREV: per_axis 0 places no windows; use 1 or more (default 6)");
    }
    if !(o.threshold > 0.0 && o.threshold.is_finite()) {
        fail!("sREV threshold {} on std/mean must be positive (default 0.03)", o.threshold);
    }
    let s = Sampler::new(field);
    let ds = if o.diameters.is_empty() { default_diameters(field.dim()) } else { o.diameters.clone() };
    let rev = s
        .rev(&ds, o.window)
        .into_iter()
        .map(|(d, m)| RevPoint { diameter_voxels: d, diameter_um: d as f64 * voxel_um, mean: m, std: 0.0, p10: m, p90: m, windows: 1 })
        .collect();
    let stats: Vec<_> = ds.iter().map(|&d| s.srev(d, o.window, o.per_axis)).filter(|w| w.windows > 0).collect();
    let size = srev_size(&stats, o.threshold);
    Ok(RevStudy {
        window: if o.window == Window::Sphere { "sphere" } else { "cube" },
        rev,
        srev: stats.iter().map(|w| RevPoint { diameter_voxels: w.diameter, diameter_um: w.diameter as f64 * voxel_um, mean: w.mean, std: w.std, p10: w.p10, p90: w.p90, windows: w.windows }).collect(),
        threshold: o.threshold,
        srev_diameter_voxels: size,
        srev_diameter_um: size.map(|d| d as f64 * voxel_um),
    })
}

impl RevStudy {
    pub fn csv(&self) -> String {
        let mut s = String::from("kind,diameter_voxels,diameter_um,mean,std,p10,p90,windows\n");
        for (k, pts) in [("rev", &self.rev), ("srev", &self.srev)] {
            for p in pts.iter() {
                s += &format!("{k},{},{},{},{},{},{},{}\n", p.diameter_voxels, p.diameter_um, p.mean, p.std, p.p10, p.p90, p.windows);
            }
        }
        s
    }
    /// REV and sREV curves with the sREV's band of the 10th–90th percentile windows, as PNG
    /// (`svg`: as SVG text).
    pub fn plot(&self, quantity: &str, unit_um: bool) -> (Vec<u8>, String) {
        let x = |p: &RevPoint| if unit_um { p.diameter_um } else { p.diameter_voxels as f64 };
        let series = vec![
            ("sREV mean, band: 10th–90th percentile windows", self.srev.iter().map(|p| (x(p), p.mean, p.p10, p.p90)).collect::<Vec<_>>()),
            ("REV (centred window)", self.rev.iter().map(|p| (x(p), p.mean, p.mean, p.mean)).collect()),
        ];
        let xl = if unit_um { "window diameter (µm)" } else { "window diameter (voxels)" };
        let title = format!("REV and sREV of {quantity}");
        (
            crate::plots::png((640, 360), |r| crate::plots::draw_bands(r, &series, &title, xl, quantity)),
            crate::plots::svg((640, 360), |r| crate::plots::draw_bands(r, &series, &title, xl, quantity)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every diameter gets both an REV and an sREV point, or the study is refused: a diameter of
    /// 0 or one wider than the volume would leave the two lists of unequal length.
    #[test]
    fn diameters_outside_the_volume_are_refused() {
        let field = ndarray::Array3::from_shape_fn((10, 12, 14), |(z, y, x)| ((x + y + z) % 3) as f32);
        let ok = rev_study(field.view(), &RevOptions { diameters: vec![1, 4, 10], ..Default::default() }, 2.0).unwrap();
        assert_eq!(ok.rev.len(), 3);
        assert_eq!(ok.srev.len(), 3);
        for d in [0, 11] {
            let e = rev_study(field.view(), &RevOptions { diameters: vec![4, d], ..Default::default() }, 2.0).unwrap_err().to_string();
            assert!(e.contains(&format!("diameter {d} voxels")) && e.contains("1 to 10"), "{e}");
        }
        assert!(rev_study(field.view(), &RevOptions { per_axis: 0, ..Default::default() }, 1.0).is_err());
        assert!(rev_study(field.view(), &RevOptions { threshold: f64::NAN, ..Default::default() }, 1.0).is_err());
    }
}
