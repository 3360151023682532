//! Structure metrics of the pore space in physical units: Minkowski functionals (volume, Crofton
//! surface area, integral of mean curvature, Euler characteristic), specific surface, the
//! equivalent diameter D_e = 6(1 − φ)V/S, the two-point correlation and porosity profiles.
//!
//! ```
//! use ndarray::Array3;
//! // A slit 6 voxels wide (z 3..9) in a 12 × 16 × 16 box, 2 µm voxels.
//! let pore = Array3::from_shape_fn((12, 16, 16), |(z, _, _)| (3..9).contains(&z));
//! let s = rockvox::analysis::structure::structure(&pore, [2.0; 3], 8);
//! assert!((s.porosity - 0.5).abs() < 1e-12);
//! assert_eq!(s.euler, 1);
//! ```

use ndarray::Array3;
use rockvox_morphology::correlation::{profile, two_point};
use rockvox_morphology::minkowski::{euler_characteristic, face_count_area, mean_curvature_integral, surface_area};
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Structure {
    /// Voxel spacing `[x, y, z]` in µm (1 where the file gives none: then "µm" reads "voxels").
    pub spacing_um: [f64; 3],
    pub porosity: f64,
    pub pore_volume_um3: f64,
    /// Pore–solid interface area inside the volume, Crofton estimate (13 directions).
    pub surface_um2: f64,
    /// The same interface by counting voxel faces (for comparison; ~1.5× too high on curved
    /// surfaces).
    pub surface_face_count_um2: f64,
    /// Interface area per bulk volume, 1/µm.
    pub specific_surface_per_um: f64,
    /// Interface area per solid volume (the S₀ of Kozeny–Carman), 1/µm.
    pub specific_surface_solid_per_um: f64,
    /// D_e = 6(1 − φ)V/S, µm.
    pub equivalent_diameter_um: f64,
    pub mean_curvature_integral_um: f64,
    /// Euler characteristic of the pore space (26-connected): components − tunnels + cavities.
    pub euler: i64,
    /// Euler characteristic per bulk volume, 1/µm³ (negative: a well-connected pore network).
    pub euler_density_per_um3: f64,
    /// Two-point correlation of the pore phase: lag in voxels, S₂ along x, y, z and their mean.
    pub two_point_lag_voxels: Vec<usize>,
    pub two_point: [Vec<f64>; 3],
    pub two_point_mean: Vec<f64>,
    /// Porosity of each slice normal to x, y and z.
    pub profile: [Vec<f64>; 3],
}

/// All structure metrics of `pore` (`[z][y][x]`), spacing `[x, y, z]` µm, S₂ up to `r_max` voxels.
pub fn structure(pore: &Array3<bool>, spacing_um: [f64; 3], r_max: usize) -> Structure {
    let n = pore.len().max(1) as f64;
    let cell = spacing_um[0] * spacing_um[1] * spacing_um[2];
    let npore = pore.iter().filter(|&&p| p).count() as f64;
    let phi = npore / n;
    let bulk = n * cell;
    let s = surface_area(pore.view(), spacing_um);
    let chi = euler_characteristic(pore.view());
    let s2 = two_point(pore.view(), r_max, [false; 3]);
    Structure {
        spacing_um,
        porosity: phi,
        pore_volume_um3: npore * cell,
        surface_um2: s,
        surface_face_count_um2: face_count_area(pore.view(), spacing_um),
        specific_surface_per_um: s / bulk,
        specific_surface_solid_per_um: s / ((1.0 - phi) * bulk).max(1e-300),
        equivalent_diameter_um: 6.0 * (1.0 - phi) * bulk / s.max(1e-300),
        mean_curvature_integral_um: mean_curvature_integral(pore.view(), spacing_um),
        euler: chi,
        euler_density_per_um3: chi as f64 / bulk,
        two_point_lag_voxels: (0..=r_max).collect(),
        two_point: s2.axis,
        two_point_mean: s2.mean,
        profile: [profile(pore.view(), 0), profile(pore.view(), 1), profile(pore.view(), 2)],
    }
}

impl Structure {
    /// S₂ along x, y and z as plot series, lag in µm (voxels without a voxel size).
    pub fn two_point_series(&self) -> Vec<(&'static str, Vec<(f64, f64)>)> {
        ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(a, n)| (*n, self.two_point_lag_voxels.iter().zip(&self.two_point[a]).filter(|(_, v)| v.is_finite()).map(|(&l, &v)| (l as f64 * self.spacing_um[a], v)).collect()))
            .collect()
    }
    /// Slice porosity along x, y and z as plot series, position in µm (or voxels).
    pub fn profile_series(&self) -> Vec<(&'static str, Vec<(f64, f64)>)> {
        ["x", "y", "z"].iter().enumerate().map(|(a, n)| (*n, self.profile[a].iter().enumerate().map(|(i, &v)| (i as f64 * self.spacing_um[a], v)).collect())).collect()
    }
}
