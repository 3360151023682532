//! Grain and wall materials: what users know of a proppant or a rock (density, Young's modulus,
//! Poisson ratio, friction), and what the contact laws derive from it.
//!
//! Defaults (override any field; they are starting points, not calibrations):
//!
//! | name | ρ kg/m³ | E GPa | ν | μ | basis |
//! |---|---|---|---|---|---|
//! | `sand` | 2650 | 70 | 0.25 | 0.5 | quartz density; E below single-crystal quartz (≈95 GPa) as is usual for rounded frac sand in DEM; μ of quartz on quartz |
//! | `ceramic` | 3200 | 100 | 0.25 | 0.4 | apparent specific gravity 3.2 of intermediate-density ceramic proppant (ISO 13503-2 range 2.7–3.6); E of porous sintered bauxite, below dense alumina's ≈370 GPa |
//! | `rock` | 2500 | 20 | 0.25 | 0.5 | a shale or tight-sandstone fracture face (walls; embedment needs a soft face) |
//! | `steel` | 7850 | 200 | 0.30 | 0.3 | the platens of an API/ISO conductivity cell |

use crate::error::{fail, Error, Result};
use serde::{Deserialize, Serialize};

/// One material. SI units throughout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    /// Density, kg/m³.
    pub density: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    /// Coulomb friction coefficient μ at contacts with this material (a contact takes the smaller of
    /// its two materials').
    pub friction: f64,
    /// Normal-to-shear stiffness ratio κ = k_n/k_s of the linear law. The default is the ratio a
    /// Hertz–Mindlin contact of two grains of this material has, (2 − ν)/(2(1 − ν)) (7/6 at
    /// ν = 0.25), so that the two laws agree in shear as well as in normal stiffness.
    pub stiffness_ratio: f64,
}

impl Material {
    fn new(name: &str, density: f64, e_gpa: f64, nu: f64, mu: f64) -> Material {
        Material {
            name: name.into(),
            density,
            youngs_modulus: e_gpa * 1e9,
            poisson_ratio: nu,
            friction: mu,
            stiffness_ratio: (2.0 - nu) / (2.0 * (1.0 - nu)),
        }
    }

    /// A named default (`sand`, `ceramic`, `rock`, `steel`).
    pub fn named(name: &str) -> Result<Material> {
        Ok(match name.to_ascii_lowercase().as_str() {
            "sand" => Material::new("sand", 2650.0, 70.0, 0.25, 0.5),
            "ceramic" => Material::new("ceramic", 3200.0, 100.0, 0.25, 0.4),
            "rock" => Material::new("rock", 2500.0, 20.0, 0.25, 0.5),
            "steel" => Material::new("steel", 7850.0, 200.0, 0.30, 0.3),
            o => fail!(Parameter, "unknown material '{o}': use sand, ceramic, rock or steel (then override density, E, ν or μ)"),
        })
    }

    /// Check the fields are physical.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str, v: f64| Err(Error::Parameter(format!("material '{}': {what} = {v} is not physical", self.name)));
        if !(self.density > 0.0 && self.density.is_finite()) {
            return bad("density", self.density);
        }
        if !(self.youngs_modulus > 0.0 && self.youngs_modulus.is_finite()) {
            return bad("Young's modulus", self.youngs_modulus);
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return bad("Poisson ratio", self.poisson_ratio);
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return bad("friction", self.friction);
        }
        if !(self.stiffness_ratio > 0.0 && self.stiffness_ratio.is_finite()) {
            return bad("stiffness ratio", self.stiffness_ratio);
        }
        Ok(())
    }

    /// Shear modulus G = E / (2(1 + ν)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}
