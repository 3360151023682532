//! Random packs of non-overlapping spheres with a chosen diameter distribution, by random sequential
//! addition (RSA): diameters are drawn until their volume reaches the target solid fraction, sorted
//! largest first, and each is placed at uniformly random positions until it overlaps none placed
//! before (checked against a uniform cell grid). Periodic on every axis, or walled (spheres kept
//! inside the box). RSA jams near a solid fraction of 0.38 for equal spheres; wider distributions
//! go further. Denser packs come from the DEM packer.

use crate::error::{fail, Error, Result};
use super::voxelize::{spheres_mask, Sphere};
use ndarray::Array3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal};

/// A distribution of sphere diameters, in voxels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Diameters {
    Constant { d: f64 },
    Uniform { min: f64, max: f64 },
    /// Normal, truncated at ±2.5σ and at a quarter of the mean.
    Normal { mean: f64, sd: f64 },
    /// Log-normal with this arithmetic mean and standard deviation, truncated at 4× the mean.
    Lognormal { mean: f64, sd: f64 },
}

impl Diameters {
    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Diameters::Constant { d } => d,
            Diameters::Uniform { min, max } => rng.random_range(min..=max),
            Diameters::Normal { mean, sd } => {
                let n = Normal::new(mean, sd.max(1e-12)).unwrap();
                loop {
                    let d: f64 = n.sample(rng);
                    if (d - mean).abs() <= 2.5 * sd && d >= 0.25 * mean {
                        return d;
                    }
                }
            }
            Diameters::Lognormal { mean, sd } => {
                let s2 = (1.0 + (sd / mean).powi(2)).ln();
                let ln = LogNormal::new(mean.ln() - s2 / 2.0, s2.sqrt()).unwrap();
                loop {
                    let d: f64 = ln.sample(rng);
                    if d <= 4.0 * mean && d >= 0.1 * mean {
                        return d;
                    }
                }
            }
        }
    }
    fn max(&self) -> f64 {
        match *self {
            Diameters::Constant { d } => d,
            Diameters::Uniform { max, .. } => max,
            Diameters::Normal { mean, sd } => mean + 2.5 * sd,
            Diameters::Lognormal { mean, .. } => 4.0 * mean,
        }
    }
    fn validate(&self) -> Result<()> {
        let ok = match *self {
            Diameters::Constant { d } => d > 0.0,
            Diameters::Uniform { min, max } => min > 0.0 && max >= min,
            Diameters::Normal { mean, sd } | Diameters::Lognormal { mean, sd } => mean > 0.0 && sd >= 0.0,
        };
        if ok { Ok(()) } else { Err(Error::Invalid(format!("invalid diameter distribution {self:?}"))) }
    }
}

/// Parameters of a random pack.
#[derive(Clone, Debug, PartialEq)]
pub struct PackParams {
    /// `(nx, ny, nz)` in voxels.
    pub size: [usize; 3],
    pub diameters: Diameters,
    /// Target solid fraction (1 − porosity) in the continuum.
    pub solid_fraction: f64,
    pub periodic: bool,
    pub seed: u64,
    /// Placement attempts per sphere before the pack is declared jammed.
    pub max_attempts: usize,
}

/// The spheres placed, and the continuum solid fraction they reach.
#[derive(Clone, Debug)]
pub struct Pack {
    pub spheres: Vec<Sphere>,
    pub solid_fraction: f64,
}

struct Grid {
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn idx(&self, c: [isize; 3], periodic: bool) -> Option<usize> {
        let mut k = [0usize; 3];
        for a in 0..3 {
            let n = self.n[a] as isize;
            k[a] = if periodic { c[a].rem_euclid(n) as usize } else if c[a] >= 0 && c[a] < n { c[a] as usize } else { return None };
        }
        Some((k[2] * self.n[1] + k[1]) * self.n[0] + k[0])
    }
}

/// Place spheres by RSA. Deterministic for a given seed.
pub fn random_pack(p: &PackParams) -> Result<Pack> {
    p.diameters.validate()?;
    if !(p.solid_fraction > 0.0 && p.solid_fraction < 0.75) {
        fail!("solid fraction {} must be in (0, 0.75)", p.solid_fraction);
    }
    let size = [p.size[0] as f64, p.size[1] as f64, p.size[2] as f64];
    let volume = size[0] * size[1] * size[2];
    if p.diameters.max() >= size.iter().cloned().fold(f64::INFINITY, f64::min) {
        fail!("largest diameter {:.1} voxels does not fit the box {:?}", p.diameters.max(), p.size);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut radii = Vec::new();
    let mut vol = 0.0;
    while vol < p.solid_fraction * volume {
        let d = p.diameters.sample(&mut rng);
        radii.push(d / 2.0);
        vol += std::f64::consts::PI / 6.0 * d.powi(3);
    }
    radii.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let rmax = radii[0];
    let cell = (2.0 * rmax).max(1.0);
    let n = [(size[0] / cell).floor().max(1.0) as usize, (size[1] / cell).floor().max(1.0) as usize, (size[2] / cell).floor().max(1.0) as usize];
    let cellsz = [size[0] / n[0] as f64, size[1] / n[1] as f64, size[2] / n[2] as f64];
    let mut grid = Grid { n, cells: vec![Vec::new(); n[0] * n[1] * n[2]] };
    let mut placed: Vec<Sphere> = Vec::with_capacity(radii.len());
    let mut solid = 0.0;
    for &r in &radii {
        let mut ok = false;
        for _ in 0..p.max_attempts {
            let c: [f64; 3] = std::array::from_fn(|a| {
                if p.periodic { rng.random_range(0.0..size[a]) } else { rng.random_range(r..(size[a] - r)) }
            });
            let ci: [isize; 3] = std::array::from_fn(|a| (c[a] / cellsz[a]).floor() as isize);
            let mut clash = false;
            // Neighbour cells within one cell cover any partner, since cells are ≥ 2·rmax wide.
            'search: for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let Some(k) = grid.idx([ci[0] + dx, ci[1] + dy, ci[2] + dz], p.periodic) else { continue };
                        for &j in &grid.cells[k] {
                            let s = &placed[j as usize];
                            let mut d2 = 0.0;
                            for a in 0..3 {
                                let mut d = (c[a] - s.centre[a]).abs();
                                if p.periodic && d > size[a] / 2.0 {
                                    d = size[a] - d;
                                }
                                d2 += d * d;
                            }
                            if d2 < (r + s.radius).powi(2) {
                                clash = true;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if !clash {
                let k = grid.idx(ci, p.periodic).unwrap();
                grid.cells[k].push(placed.len() as u32);
                placed.push(Sphere { centre: c, radius: r });
                solid += 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
                ok = true;
                break;
            }
        }
        if !ok {
            fail!(
                "random sequential addition jammed at solid fraction {:.3} (target {:.3}) after {} spheres; lower the target, widen the diameter distribution, or use the overlapping-sphere generator",
                solid / volume,
                p.solid_fraction,
                placed.len()
            );
        }
    }
    Ok(Pack { spheres: placed, solid_fraction: solid / volume })
}

/// Voxelize a pack to labels (0 pore, 1 solid).
pub fn pack_labels(p: &PackParams, pack: &Pack) -> Array3<u8> {
    let shape = [p.size[2], p.size[1], p.size[0]];
    spheres_mask(shape, &pack.spheres, [p.periodic; 3]).mapv(u8::from)
}
