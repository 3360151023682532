//! Grain diameter distributions and mixtures, and drawing a pack's grains from them.
//!
//! A pack is one or more *components*, each a diameter distribution, a material and a share of the
//! solid mass. Grains are drawn per component, from its own seeded stream, until the component's
//! mass reaches its share of the total: mass ratios (20:40 at 1:9, say) hold to one grain, not
//! only on average, and the draw is the same for a seed whatever else changes.

use crate::error::{fail, Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, LogNormal, Normal};
use serde::{Deserialize, Serialize};

/// A diameter distribution, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Diameters {
    Constant { d: f64 },
    /// Uniform in diameter between `min` and `max` (a mesh cut).
    Uniform { min: f64, max: f64 },
    /// Normal with mean and coefficient of variation, truncated at ±2.5σ (and above 0.1 × mean).
    Normal { mean: f64, cov: f64 },
    /// Log-normal with this arithmetic mean and COV, truncated to [0.1, 4] × mean.
    Lognormal { mean: f64, cov: f64 },
}

impl Diameters {
    pub fn validate(&self) -> Result<()> {
        let ok = match *self {
            Diameters::Constant { d } => d > 0.0 && d.is_finite(),
            Diameters::Uniform { min, max } => min > 0.0 && max >= min && max.is_finite(),
            Diameters::Normal { mean, cov } | Diameters::Lognormal { mean, cov } => mean > 0.0 && mean.is_finite() && (0.0..=1.0).contains(&cov),
        };
        if ok { Ok(()) } else { Err(Error::Parameter(format!("diameter distribution {self:?} is not valid (sizes must be positive, COV in [0, 1])"))) }
    }

    pub fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Diameters::Constant { d } => d,
            Diameters::Uniform { min, max } => {
                if max > min {
                    rng.random_range(min..max)
                } else {
                    min
                }
            }
            Diameters::Normal { mean, cov } => {
                let sd = mean * cov;
                if sd == 0.0 {
                    return mean;
                }
                let n = Normal::new(mean, sd).unwrap();
                loop {
                    let d: f64 = n.sample(rng);
                    if (d - mean).abs() <= 2.5 * sd && d >= 0.1 * mean {
                        return d;
                    }
                }
            }
            Diameters::Lognormal { mean, cov } => {
                if cov == 0.0 {
                    return mean;
                }
                let s2 = (1.0 + cov * cov).ln();
                let ln = LogNormal::new(mean.ln() - s2 / 2.0, s2.sqrt()).unwrap();
                loop {
                    let d: f64 = ln.sample(rng);
                    if (0.1 * mean..=4.0 * mean).contains(&d) {
                        return d;
                    }
                }
            }
        }
    }

    /// The largest diameter it can draw.
    pub fn max(&self) -> f64 {
        match *self {
            Diameters::Constant { d } => d,
            Diameters::Uniform { max, .. } => max,
            Diameters::Normal { mean, cov } => mean * (1.0 + 2.5 * cov),
            Diameters::Lognormal { mean, .. } => 4.0 * mean,
        }
    }

    /// ⟨D³⟩, m³, by a fixed-seed draw of 20 000 (exact for constant and uniform).
    pub fn mean_cube(&self) -> f64 {
        match *self {
            Diameters::Constant { d } => d.powi(3),
            Diameters::Uniform { min, max } if max > min => (max.powi(4) - min.powi(4)) / (4.0 * (max - min)),
            _ => {
                let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
                (0..20_000).map(|_| self.sample(&mut rng).powi(3)).sum::<f64>() / 20_000.0
            }
        }
    }
}

/// One component of a pack.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Component {
    pub diameters: Diameters,
    /// Index of the grains' material in the system.
    pub material: usize,
    /// Share of the solid mass (any positive weights; normalised over the components).
    pub mass_share: f64,
}

/// Grains drawn for a pack: diameter (m) and material index, largest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    pub diameters: Vec<f64>,
    pub materials: Vec<usize>,
}

impl Draw {
    /// Mass of the drawn solid, kg, with `densities[material]`.
    pub fn mass(&self, densities: &[f64]) -> f64 {
        self.diameters.iter().zip(&self.materials).map(|(d, &m)| densities[m] * std::f64::consts::PI / 6.0 * d.powi(3)).sum()
    }
    pub fn len(&self) -> usize {
        self.diameters.len()
    }
    pub fn is_empty(&self) -> bool {
        self.diameters.is_empty()
    }
    /// Mean, coefficient of variation and skewness of the diameters.
    pub fn moments(&self) -> (f64, f64, f64) {
        let n = self.diameters.len() as f64;
        let m = self.diameters.iter().sum::<f64>() / n;
        let v = self.diameters.iter().map(|d| (d - m).powi(2)).sum::<f64>() / n;
        let s = self.diameters.iter().map(|d| (d - m).powi(3)).sum::<f64>() / n;
        let sd = v.sqrt();
        (m, sd / m, if sd > 1e-9 * m { s / sd.powi(3) } else { 0.0 })
    }
}

/// Expected mass per grain of a mixture, kg.
pub fn mean_grain_mass(components: &[Component], densities: &[f64]) -> f64 {
    let w: f64 = components.iter().map(|c| c.mass_share).sum();
    // Number fractions are mass shares over mean grain masses.
    let per: Vec<f64> = components.iter().map(|c| densities[c.material] * std::f64::consts::PI / 6.0 * c.diameters.mean_cube()).collect();
    let grains: f64 = components.iter().zip(&per).map(|(c, m)| c.mass_share / w / m).sum();
    1.0 / grains
}

/// Draw grains until the solid mass reaches `total_mass` (kg), each component its share.
pub fn draw(components: &[Component], densities: &[f64], total_mass: f64, seed: u64) -> Result<Draw> {
    if components.is_empty() {
        fail!(Parameter, "a pack needs at least one component");
    }
    let w: f64 = components.iter().map(|c| c.mass_share).sum();
    for c in components {
        c.diameters.validate()?;
        if !(c.mass_share > 0.0 && c.mass_share.is_finite()) {
            fail!(Parameter, "mass share {} must be positive", c.mass_share);
        }
        if c.material >= densities.len() {
            fail!(Parameter, "component material {} does not exist", c.material);
        }
    }
    if !(total_mass > 0.0 && total_mass.is_finite()) {
        fail!(Parameter, "pack mass {total_mass} kg must be positive");
    }
    let mut out: Vec<(f64, usize)> = Vec::new();
    for (k, c) in components.iter().enumerate() {
        let target = total_mass * c.mass_share / w;
        let rho = densities[c.material];
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(0x9e37_79b9_7f4a_7c15u64.wrapping_mul(k as u64 + 1)));
        let mut m = 0.0;
        loop {
            let d = c.diameters.sample(&mut rng);
            let mg = rho * std::f64::consts::PI / 6.0 * d.powi(3);
            // Take the grain if it brings the mass closer to the target than stopping would.
            if m + mg - target > target - m {
                break;
            }
            out.push((d, c.material));
            m += mg;
            if out.len() > 50_000_000 {
                fail!(Capacity, "more than 50 million grains: reduce the amount or the area");
            }
        }
    }
    // Largest first (placement packs big grains before small ones); ties by material, stable.
    out.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    Ok(Draw { diameters: out.iter().map(|g| g.0).collect(), materials: out.iter().map(|g| g.1).collect() })
}
