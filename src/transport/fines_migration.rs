//! Monte Carlo migration and deposition of fine particles in a pore-scale velocity field.
//!
//! **Step.** x(t + Δt) = x + v(x)Δt + v_s Δt + √(2DΔt) ξ, ξ three independent standard normals
//! (so the mean-square Brownian displacement is 6DΔt), where
//! - v is the fluid velocity, trilinearly interpolated between voxel centres (solid voxels hold
//!   0, so it falls to 0 at the walls);
//! - v_s = 2(ρ_p − ρ_f) g r²/(9μ) is the Stokes settling velocity, along gravity;
//! - D = k_B T/(6π r μ) is the Stokes–Einstein diffusivity.
//!
//! **Time step.** Each particle's own: the largest Δt whose displacement |v + v_s|Δt + √(6DΔt)
//! stays below [`TrackConfig::step_voxels`] of a voxel, so no step jumps a wall.
//!
//! **Deposition.** When the particle's surface touches solid: the wall distance at its centre,
//! interpolated from the distance map (voxel centres to the nearest solid voxel centre, less half
//! a voxel, so it is 0 on the voxel faces between pore and solid), is at most its radius.
//!
//! **Where particles start and end.** On the inlet face (the low face normal to the flow axis),
//! at pore voxels drawn in proportion to their flux; or anywhere in the pore space (uniform).
//! A particle ends deposited, or passed (its distance along the flow axis reaches
//! [`TrackConfig::max_distance_m`], or it leaves a non-periodic face), or timed out
//! ([`TrackConfig::max_time_s`]). Periodic axes wrap, with the distance unwrapped.
//!
//! **Determinism.** Each particle draws from its own generator, seeded by (seed, index), so the
//! outcomes do not depend on the thread count.

use crate::error::{fail, Result};
use ndarray::{Array3, ArrayView3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;

/// Boltzmann's constant, J/K.
pub const BOLTZMANN: f64 = 1.380_649e-23;

#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize)]
pub struct Fluid {
    pub viscosity_pa_s: f64,
    pub density_kg_m3: f64,
    pub temperature_k: f64,
}

impl Default for Fluid {
    /// Water at 20 °C.
    fn default() -> Self {
        Fluid { viscosity_pa_s: 1.002e-3, density_kg_m3: 998.2, temperature_k: 293.15 }
    }
}

#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize)]
pub struct Particle {
    pub diameter_m: f64,
    /// Kaolinite and quartz fines: about 2 650 kg/m³.
    pub density_kg_m3: f64,
}

/// Stokes settling speed 2(ρ_p − ρ_f) g r²/(9μ), m/s (negative: the particle rises).
pub fn settling_speed(p: &Particle, f: &Fluid, g: f64) -> f64 {
    let r = 0.5 * p.diameter_m;
    2.0 * (p.density_kg_m3 - f.density_kg_m3) * g * r * r / (9.0 * f.viscosity_pa_s)
}

/// Stokes–Einstein diffusivity k_B T/(6π r μ), m²/s.
pub fn brownian_diffusivity(p: &Particle, f: &Fluid) -> f64 {
    BOLTZMANN * f.temperature_k / (6.0 * std::f64::consts::PI * 0.5 * p.diameter_m * f.viscosity_pa_s)
}

/// A velocity field on the voxel grid with the geometry it lives in.
pub struct Medium<'a> {
    /// Fluid velocity at voxel centres, m/s, `[z][y][x]`, components x y z; 0 in solid.
    pub velocity: ArrayView3<'a, [f32; 3]>,
    /// Distance from each voxel centre to the nearest solid surface, m (see [`wall_distance`]).
    pub wall_distance: ArrayView3<'a, f32>,
    pub voxel_m: f64,
    /// x y z.
    pub periodic: [bool; 3],
}

/// The wall-distance map of a pore mask (`[z][y][x]`, true = pore), m: the Euclidean distance
/// from each voxel centre to the nearest solid voxel centre less half a voxel (−½ voxel in
/// solid). With no solid anywhere it is infinite.
pub fn wall_distance(pore: ArrayView3<bool>, voxel_m: f64, periodic: [bool; 3]) -> Array3<f32> {
    if pore.iter().all(|&p| p) {
        return Array3::from_elem(pore.dim(), f32::INFINITY);
    }
    let d = rockvox_morphology::distance::distance_to_complement(pore, [1.0; 3], periodic);
    d.mapv(|v| ((v as f64 - 0.5) * voxel_m) as f32)
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Injection {
    /// On the inlet face, at pore voxels in proportion to their flux.
    Inlet,
    /// Uniformly over the pore space.
    Uniform,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrackConfig {
    pub particles: usize,
    /// 0 = x, 1 = y, 2 = z.
    pub flow_axis: usize,
    /// Gravity, m/s², x y z.
    pub gravity: [f64; 3],
    pub injection: Injection,
    /// A particle that has travelled this far along the flow axis has passed; `None`: never.
    pub max_distance_m: Option<f64>,
    pub max_time_s: Option<f64>,
    /// The largest displacement of one step, in voxels.
    pub step_voxels: f64,
    pub max_steps: u64,
    pub brownian: bool,
    pub settling: bool,
    /// Particles deposit on walls (off: they are only tracked).
    pub deposition: bool,
    pub seed: u64,
}

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            particles: 10_000,
            flow_axis: 0,
            gravity: [0.0, 0.0, -9.81],
            injection: Injection::Inlet,
            max_distance_m: None,
            max_time_s: None,
            step_voxels: 0.25,
            max_steps: 10_000_000,
            brownian: true,
            settling: true,
            deposition: true,
            seed: 1,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Fate {
    Deposited,
    /// Reached the distance limit or left through a non-periodic face.
    Passed,
    /// Reached the time or step limit.
    TimedOut,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct Outcome {
    pub fate: Fate,
    pub start_m: [f64; 3],
    /// Unwrapped displacement from the start, m.
    pub displacement_m: [f64; 3],
    pub time_s: f64,
    pub steps: u64,
}

impl Outcome {
    /// Distance travelled along the flow axis.
    pub fn distance(&self, axis: usize) -> f64 {
        self.displacement_m[axis]
    }
}

/// Trilinear interpolation of `get` between voxel centres at position `p` (voxel units, x y z;
/// the centre of voxel i is at i + ½). Outside a non-periodic edge the edge voxel holds.
fn trilinear<T: Copy>(dims: [usize; 3], periodic: [bool; 3], p: [f64; 3], get: impl Fn(usize, usize, usize) -> T, mut acc: impl FnMut(T, f64)) {
    let mut idx = [[0usize; 2]; 3];
    let mut w = [[0.0f64; 2]; 3];
    for a in 0..3 {
        let n = dims[a] as i64;
        let s = p[a] - 0.5;
        let i0 = s.floor();
        let t = s - i0;
        let i0 = i0 as i64;
        let wrap = |i: i64| if periodic[a] { i.rem_euclid(n) as usize } else { i.clamp(0, n - 1) as usize };
        idx[a] = [wrap(i0), wrap(i0 + 1)];
        w[a] = [1.0 - t, t];
    }
    for (cz, wz) in idx[2].iter().zip(w[2]) {
        for (cy, wy) in idx[1].iter().zip(w[1]) {
            for (cx, wx) in idx[0].iter().zip(w[0]) {
                let ww = wx * wy * wz;
                if ww != 0.0 {
                    acc(get(*cz, *cy, *cx), ww);
                }
            }
        }
    }
}

impl Medium<'_> {
    fn dims(&self) -> [usize; 3] {
        let (nz, ny, nx) = self.velocity.dim();
        [nx, ny, nz]
    }
    /// Velocity (m/s) and wall distance (m) at `p` (voxel units, x y z, wrapped).
    fn sample(&self, p: [f64; 3]) -> ([f64; 3], f64) {
        let mut u = [0.0; 3];
        let mut d = 0.0;
        trilinear(self.dims(), self.periodic, p, |z, y, x| (self.velocity[[z, y, x]], self.wall_distance[[z, y, x]]), |(v, wd), w| {
            for a in 0..3 {
                u[a] += v[a] as f64 * w;
            }
            d += wd as f64 * w;
        });
        if d <= 0.0 {
            u = [0.0; 3];
        }
        (u, d)
    }
}

/// Draw the start positions (voxel units, x y z).
fn starts(m: &Medium, cfg: &TrackConfig, rng: &mut ChaCha8Rng, r_m: f64) -> Result<Vec<[f64; 3]>> {
    let ax = cfg.flow_axis;
    // Candidate voxels and their weights.
    let mut cand: Vec<([usize; 3], f64)> = Vec::new();
    for ((z, y, x), &d) in m.wall_distance.indexed_iter() {
        let v = [x, y, z];
        let ok = (d as f64) > r_m && (cfg.injection == Injection::Uniform || v[ax] == 0);
        if ok {
            let w = match cfg.injection {
                Injection::Uniform => 1.0,
                Injection::Inlet => (m.velocity[[z, y, x]][ax] as f64).max(0.0),
            };
            if w > 0.0 {
                cand.push((v, w));
            }
        }
    }
    if cand.is_empty() {
        fail!(
            "no pore voxel to inject particles of diameter {:.3e} m into ({}): the inlet face has no flow, or every pore is narrower than the particle",
            2.0 * r_m,
            if cfg.injection == Injection::Inlet { "inlet face, flux-weighted" } else { "uniform" }
        );
    }
    let total: f64 = cand.iter().map(|c| c.1).sum();
    let mut cum = Vec::with_capacity(cand.len());
    let mut s = 0.0;
    for c in &cand {
        s += c.1 / total;
        cum.push(s);
    }
    Ok((0..cfg.particles)
        .map(|_| {
            let u: f64 = rng.random();
            let i = cum.partition_point(|&c| c < u).min(cand.len() - 1);
            let v = cand[i].0;
            let mut p = [0.0; 3];
            for a in 0..3 {
                p[a] = v[a] as f64 + rng.random::<f64>();
            }
            if cfg.injection == Injection::Inlet {
                // On the face itself, but not on the wrap-around edge.
                p[ax] = 1e-9;
            }
            p
        })
        .collect())
}

/// Track `cfg.particles` particles of one kind through `m`.
pub fn track(m: &Medium, particle: &Particle, fluid: &Fluid, cfg: &TrackConfig) -> Result<Vec<Outcome>> {
    let dims = m.dims();
    if m.wall_distance.dim() != m.velocity.dim() {
        fail!("the wall-distance map ({:?}) and the velocity field ({:?}) differ in shape", m.wall_distance.dim(), m.velocity.dim());
    }
    if cfg.flow_axis > 2 {
        fail!("flow axis {} must be 0, 1 or 2 (x, y, z)", cfg.flow_axis);
    }
    if !(m.voxel_m > 0.0) || !(particle.diameter_m > 0.0) || !(fluid.viscosity_pa_s > 0.0) || !(cfg.step_voxels > 0.0) {
        fail!("voxel size, particle diameter, viscosity and step must be positive");
    }
    let dx = m.voxel_m;
    let r = 0.5 * particle.diameter_m;
    let g = cfg.gravity;
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let vs_mag = if cfg.settling { settling_speed(particle, fluid, gn) } else { 0.0 };
    let vs = if gn > 0.0 { g.map(|c| c / gn * vs_mag) } else { [0.0; 3] };
    let diff = if cfg.brownian { brownian_diffusivity(particle, fluid) } else { 0.0 };
    let mut rng0 = ChaCha8Rng::seed_from_u64(cfg.seed);
    let starts = starts(m, cfg, &mut rng0, if cfg.deposition { r } else { f64::NEG_INFINITY })?;
    let size = dims.map(|n| n as f64);
    let lim = cfg.step_voxels * dx;
    Ok(starts
        .par_iter()
        .enumerate()
        .map(|(i, &p0)| {
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i as u64 + 1)));
            // Position in voxel units: wrapped `p` for sampling, unwrapped displacement `dsp`.
            let mut p = p0;
            let mut dsp = [0.0f64; 3];
            let mut t = 0.0;
            let mut steps = 0u64;
            let fate = loop {
                let (u, wd) = m.sample(p);
                if cfg.deposition && wd <= r {
                    break Fate::Deposited;
                }
                if steps >= cfg.max_steps || cfg.max_time_s.is_some_and(|tm| t >= tm) {
                    break Fate::TimedOut;
                }
                if cfg.max_distance_m.is_some_and(|l| dsp[cfg.flow_axis] * dx >= l) {
                    break Fate::Passed;
                }
                let v = [u[0] + vs[0], u[1] + vs[1], u[2] + vs[2]];
                let a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let b = (6.0 * diff).sqrt();
                // a Δt + b √Δt = lim, solved for √Δt.
                let sq = if a > 0.0 { (-b + (b * b + 4.0 * a * lim).sqrt()) / (2.0 * a) } else if b > 0.0 { lim / b } else { f64::INFINITY };
                let mut dt = sq * sq;
                if let Some(tm) = cfg.max_time_s {
                    dt = dt.min(tm - t);
                }
                if !dt.is_finite() {
                    break Fate::TimedOut;
                }
                let sd = (2.0 * diff * dt).sqrt();
                let mut out = false;
                for k in 0..3 {
                    let xi: f64 = if diff > 0.0 { StandardNormal.sample(&mut rng) } else { 0.0 };
                    let step = (v[k] * dt + sd * xi) / dx;
                    dsp[k] += step;
                    p[k] += step;
                    if m.periodic[k] {
                        p[k] = p[k].rem_euclid(size[k]);
                    } else if p[k] < 0.0 || p[k] >= size[k] {
                        out = true;
                    }
                }
                t += dt;
                steps += 1;
                if out {
                    break Fate::Passed;
                }
            };
            Outcome { fate, start_m: p0.map(|c| c * dx), displacement_m: dsp.map(|c| c * dx), time_s: t, steps }
        })
        .collect())
}

/// The deposition rate λ (1/m) of C = C₀e^{−λx} from outcomes, by maximum likelihood with the
/// passed and timed-out particles as right-censored: λ = (deposited) / Σ distance travelled
/// (only forward travel counts; a particle that ends behind its start contributes 0). Its
/// standard error is λ/√(deposited). `None` with no deposition.
pub fn deposition_rate(outcomes: &[Outcome], axis: usize) -> Option<(f64, f64)> {
    let k = outcomes.iter().filter(|o| o.fate == Fate::Deposited).count();
    let s: f64 = outcomes.iter().map(|o| o.distance(axis).max(0.0)).sum();
    (k > 0 && s > 0.0).then(|| {
        let l = k as f64 / s;
        (l, l / (k as f64).sqrt())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stokes_settling_and_diffusivity_by_hand() {
        let f = Fluid { viscosity_pa_s: 1e-3, density_kg_m3: 1000.0, temperature_k: 300.0 };
        let p = Particle { diameter_m: 2e-6, density_kg_m3: 2650.0 };
        // 2·1650·9.81·(1e-6)²/(9e-3) = 3.597e-6 m/s.
        assert!((settling_speed(&p, &f, 9.81) / 3.597e-6 - 1.0).abs() < 1e-3);
        // 1.380649e-23·300/(6π·1e-6·1e-3) = 2.1973e-13 m²/s.
        assert!((brownian_diffusivity(&p, &f) / 2.1973e-13 - 1.0).abs() < 1e-4);
    }

    #[test]
    fn trilinear_is_exact_for_linear_fields() {
        let dims = [4, 3, 2];
        let mut s = 0.0;
        trilinear(dims, [false; 3], [1.7, 1.2, 1.0], |_, y, x| 2.0 * x as f64 + 3.0 * y as f64, |v, w| s += v * w);
        // Centres at i + ½: x = 1.2, y = 0.7 in index units.
        assert!((s - (2.0 * 1.2 + 3.0 * 0.7)).abs() < 1e-12);
    }
}
