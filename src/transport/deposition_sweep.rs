//! Fines deposition swept over particle diameter: the Monte Carlo deposition rate λ at each
//! diameter beside the Rajagopalan–Tien correlation (seed eq. 7.13), the migration-distance
//! CDFs, and the diameter of least deposition (seed Figs. 7.4–7.5).
//!
//! The flow field is any velocity field on the voxel grid (this crate's LBM, or another solver's
//! read from files). Creeping flow is linear in the drive, so the field is scaled to the
//! requested superficial velocity ([`scale_to_darcy`]) and one flow solution serves every
//! velocity.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox::transport::deposition_sweep::{geometric_diameters, scale_to_darcy, sweep, SweepConfig};
//! use rockvox::transport::fines_migration::{wall_distance, Medium, TrackConfig};
//! // A slit 8 voxels high (solid at z = 0 and 9) with a plug flow along x, 10 µm voxels.
//! let pore = Array3::from_shape_fn((10, 4, 16), |(z, _, _)| z > 0 && z < 9);
//! let u = Array3::from_shape_fn((10, 4, 16), |(z, _, _)| if z > 0 && z < 9 { [1.0f32, 0.0, 0.0] } else { [0.0; 3] });
//! let u = scale_to_darcy(u.view(), 0, 1e-4).unwrap();
//! let wd = wall_distance(pore.view(), 10e-6, [true; 3]);
//! let medium = Medium { velocity: u.view(), wall_distance: wd.view(), voxel_m: 10e-6, periodic: [true; 3] };
//! let cfg = SweepConfig {
//!     diameters_m: geometric_diameters(1e-7, 1e-5, 3),
//!     lengths: 2.0,
//!     track: TrackConfig { particles: 200, ..Default::default() },
//!     ..Default::default()
//! };
//! let s = sweep(&medium, pore.view(), 20e-6, &cfg).unwrap();
//! assert_eq!(s.points.len(), 3);
//! assert!(s.points.iter().all(|p| p.correlation.lambda_per_m > 0.0));
//! ```

use crate::error::{fail, Result};
use super::fines_migration::{deposition_rate, track, Fate, Fluid, Medium, Particle, TrackConfig};
use super::rajagopalan_tien::{deposition, Bed, Deposition};
use ndarray::{Array3, ArrayView3};
use serde::Serialize;

/// `n` diameters from `a` to `b` (m), spaced geometrically.
pub fn geometric_diameters(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| if n == 1 { a } else { a * (b / a).powf(i as f64 / (n - 1) as f64) }).collect()
}

/// `velocity` scaled so that its superficial velocity along `axis` (the mean of that component
/// over every voxel, solid ones counting 0) is `darcy_m_s`. Refuses a field with no net flow
/// along the axis.
pub fn scale_to_darcy(velocity: ArrayView3<[f32; 3]>, axis: usize, darcy_m_s: f64) -> Result<Array3<[f32; 3]>> {
    if axis > 2 || !(darcy_m_s > 0.0) {
        fail!("flow axis {axis} must be 0–2 and the Darcy velocity {darcy_m_s} positive");
    }
    let n = velocity.len().max(1) as f64;
    let mean = velocity.iter().map(|u| u[axis] as f64).sum::<f64>() / n;
    if !(mean > 0.0) || !mean.is_finite() {
        fail!("the velocity field has no net flow along {} (mean {mean:e}); give the axis it was driven along", ["x", "y", "z"][axis]);
    }
    let s = (darcy_m_s / mean) as f32;
    Ok(velocity.mapv(|u| u.map(|c| c * s)))
}

/// The collector (grain) diameter of the correlation: D_e = 6(1 − φ)V/S of a pore mask, S by
/// counting pore–solid faces, in m. Refuses a volume with no solid surface (nothing to deposit on).
pub fn collector_diameter(pore: &Array3<bool>, voxel_m: f64) -> Result<f64> {
    let faces = rockvox_lbm::permeability::interface_faces(pore);
    if faces == 0 {
        fail!("the volume has no solid surface: fines deposit on grains");
    }
    let phi = pore.iter().filter(|&&p| p).count() as f64 / pore.len() as f64;
    Ok(6.0 * (1.0 - phi) * pore.len() as f64 / faces as f64 * voxel_m)
}

#[derive(Clone, Debug, Serialize)]
pub struct SweepConfig {
    pub diameters_m: Vec<f64>,
    pub particle_density_kg_m3: f64,
    pub fluid: Fluid,
    /// Hamaker constant of the correlation, J.
    pub hamaker_j: f64,
    /// The superficial velocity the field was scaled to, m/s (the correlation's U).
    pub darcy_velocity_m_s: f64,
    /// A particle has passed after this many sample lengths along the flow.
    pub lengths: f64,
    /// Tracking settings; the particle count, axis and seed are the sweep's.
    pub track: TrackConfig,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            diameters_m: geometric_diameters(1e-8, 1e-5, 9),
            particle_density_kg_m3: 2650.0,
            fluid: Fluid::default(),
            hamaker_j: 1e-20,
            darcy_velocity_m_s: 1e-4,
            lengths: 10.0,
            track: TrackConfig::default(),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub diameter_m: f64,
    /// Monte Carlo λ and its standard error, 1/m; `None` when nothing deposited.
    pub lambda_mc_per_m: Option<f64>,
    pub lambda_mc_stderr_per_m: Option<f64>,
    pub correlation: Deposition,
    pub deposited_fraction: f64,
    /// Mean forward migration distance of all particles, m.
    pub mean_distance_m: f64,
    pub timed_out: usize,
    /// Particle steps taken, summed over the particles.
    pub particle_steps: u64,
    pub seconds: f64,
    /// The migration-distance CDF: (distance m, fraction of particles), 51 quantiles, passed
    /// particles at their limit.
    pub migration_cdf: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FinesSweep {
    pub porosity: f64,
    /// The correlation's collector diameter: D_e = 6(1 − φ)V/S, m.
    pub grain_diameter_m: f64,
    pub sample_length_m: f64,
    pub points: Vec<SweepPoint>,
    /// The diameter of least Monte Carlo deposition, m.
    pub minimum_deposition_diameter_m: Option<f64>,
    /// The diameter of least deposition by the correlation (on the same diameters), m.
    pub minimum_correlation_diameter_m: Option<f64>,
}

/// Track `cfg.track.particles` particles of each diameter through `m` (whose pore mask is `pore`
/// and whose grain diameter D_e is `grain_diameter_m`), and compare with the correlation.
pub fn sweep(m: &Medium, pore: ArrayView3<bool>, grain_diameter_m: f64, cfg: &SweepConfig) -> Result<FinesSweep> {
    sweep_with_progress(m, pore, grain_diameter_m, cfg, &mut |_, _, _| {})
}

/// [`sweep`], calling `progress(i, n, point)` after each diameter.
pub fn sweep_with_progress(m: &Medium, pore: ArrayView3<bool>, grain_diameter_m: f64, cfg: &SweepConfig, progress: &mut dyn FnMut(usize, usize, &SweepPoint)) -> Result<FinesSweep> {
    if cfg.diameters_m.is_empty() || cfg.diameters_m.iter().any(|&d| !(d > 0.0)) {
        fail!("the diameters must be positive, at least one");
    }
    if cfg.track.particles == 0 || !(cfg.lengths > 0.0) || !(grain_diameter_m > 0.0) {
        fail!("the particle count ({}), the lengths ({}) and the grain diameter ({grain_diameter_m} m) must be positive", cfg.track.particles, cfg.lengths);
    }
    if pore.dim() != m.velocity.dim() {
        fail!("the pore mask ({:?}) and the velocity field ({:?}) differ in shape", pore.dim(), m.velocity.dim());
    }
    let axis = cfg.track.flow_axis;
    let (nz, ny, nx) = pore.dim();
    let length = [nx, ny, nz].get(axis).copied().unwrap_or(0) as f64 * m.voxel_m;
    let porosity = pore.iter().filter(|&&p| p).count() as f64 / pore.len().max(1) as f64;
    let bed = Bed { porosity, grain_diameter_m, velocity_m_s: cfg.darcy_velocity_m_s, hamaker_j: cfg.hamaker_j, gravity_m_s2: 9.81 };
    let tc = TrackConfig { max_distance_m: Some(cfg.lengths * length), ..cfg.track.clone() };
    let mut points = Vec::new();
    for (i, &d) in cfg.diameters_m.iter().enumerate() {
        let t0 = std::time::Instant::now();
        let p = Particle { diameter_m: d, density_kg_m3: cfg.particle_density_kg_m3 };
        let out = track(m, &p, &cfg.fluid, &tc)?;
        let lam = deposition_rate(&out, axis);
        let deposited = out.iter().filter(|o| o.fate == Fate::Deposited).count();
        let mut dist: Vec<f64> = out.iter().map(|o| o.distance(axis).max(0.0)).collect();
        let mean_distance_m = dist.iter().sum::<f64>() / dist.len() as f64;
        dist.sort_by(f64::total_cmp);
        let migration_cdf = (0..=50).map(|k| (dist[((dist.len() - 1) as f64 * k as f64 / 50.0) as usize], k as f64 / 50.0)).collect();
        let point = SweepPoint {
            diameter_m: d,
            lambda_mc_per_m: lam.map(|l| l.0),
            lambda_mc_stderr_per_m: lam.map(|l| l.1),
            correlation: deposition(&bed, &p, &cfg.fluid),
            deposited_fraction: deposited as f64 / out.len() as f64,
            mean_distance_m,
            timed_out: out.iter().filter(|o| o.fate == Fate::TimedOut).count(),
            particle_steps: out.iter().map(|o| o.steps).sum(),
            seconds: t0.elapsed().as_secs_f64(),
            migration_cdf,
        };
        progress(i + 1, cfg.diameters_m.len(), &point);
        points.push(point);
    }
    let argmin = |f: &dyn Fn(&SweepPoint) -> Option<f64>| points.iter().filter_map(|p| Some((p.diameter_m, f(p)?))).min_by(|a, b| a.1.total_cmp(&b.1)).map(|m| m.0);
    let minimum_deposition_diameter_m = argmin(&|p| p.lambda_mc_per_m);
    let minimum_correlation_diameter_m = argmin(&|p| Some(p.correlation.lambda_per_m));
    Ok(FinesSweep { porosity, grain_diameter_m, sample_length_m: length, points, minimum_deposition_diameter_m, minimum_correlation_diameter_m })
}

impl FinesSweep {
    /// One row per diameter.
    pub fn csv(&self) -> String {
        let mut csv = String::from("diameter_m,lambda_mc_per_m,lambda_mc_stderr_per_m,lambda_correlation_per_m,deposited_fraction,mean_distance_m,timed_out,particle_steps,seconds\n");
        let o = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        for p in &self.points {
            csv += &format!(
                "{},{},{},{},{},{},{},{},{}\n",
                p.diameter_m, o(p.lambda_mc_per_m), o(p.lambda_mc_stderr_per_m), p.correlation.lambda_per_m, p.deposited_fraction, p.mean_distance_m, p.timed_out, p.particle_steps, p.seconds
            );
        }
        csv
    }

    /// The two figures: λ against d_p by both methods (seed Fig. 7.5), and the migration CDFs.
    pub fn figures(&self) -> Vec<(&'static str, Vec<u8>)> {
        let lg = f64::log10;
        let mc: Vec<(f64, f64)> = self.points.iter().filter_map(|p| Some((lg(p.diameter_m * 1e6), lg(p.lambda_mc_per_m?)))).collect();
        let co: Vec<(f64, f64)> = self.points.iter().map(|p| (lg(p.diameter_m * 1e6), lg(p.correlation.lambda_per_m))).collect();
        let names: Vec<String> = self.points.iter().map(|p| format!("{:.3} µm", p.diameter_m * 1e6)).collect();
        let cdfs: Vec<(&str, Vec<(f64, f64)>)> = self.points.iter().zip(&names).map(|(p, n)| (n.as_str(), p.migration_cdf.iter().map(|&(d, f)| (d * 1e3, f)).collect())).collect();
        vec![
            ("lambda_diameter.png", crate::plots::lines_png(&[("Monte Carlo", mc), ("Rajagopalan–Tien (seed eq. 7.13)", co)], "Deposition rate against particle diameter", "log10 d_p (µm)", "log10 λ (1/m)")),
            ("migration_cdf.png", crate::plots::lines_png(&cdfs, "Migration distance", "distance along the flow (mm)", "fraction of particles")),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_sets_the_superficial_velocity() {
        let u = Array3::from_shape_fn((2, 2, 4), |(z, _, _)| if z == 0 { [2.0f32, 1.0, 0.0] } else { [0.0; 3] });
        let s = scale_to_darcy(u.view(), 0, 3.0).unwrap();
        let mean = s.iter().map(|v| v[0] as f64).sum::<f64>() / s.len() as f64;
        assert!((mean - 3.0).abs() < 1e-6);
        assert!((s[[0, 0, 0]][1] - 3.0).abs() < 1e-6, "the other components scale alike");
        assert!(scale_to_darcy(u.view(), 2, 3.0).is_err(), "no flow along z");
    }
}
