//! A conductivity sweep as users write it (strings with units), shared by `rockvox sim
//! conductivity` and the scene input `[input.proppant]`, and its resolution into a [`Sweep`].

use crate::error::{fail, Result, Within};
use super::fracture::Rock;
use super::sweep::{Preset, Sweep};
use crate::proppant;
use crate::units::{parse_concentration, parse_length_m, parse_pressure};
use rockvox_dem::compaction::Programme;
use rockvox_dem::proppant_pack::{Amount, PackSpec};
use rockvox_lbm::permeability::{Fidelity, PermeabilityConfig};
use serde::{Deserialize, Serialize};

fn d_dist() -> String {
    "uniform:20/40mesh".into()
}
fn d_material() -> String {
    "ceramic".into()
}
fn d_area() -> String {
    "5mmx5mm".into()
}
fn d_stress() -> Vec<String> {
    vec!["2000psi".into(), "6000psi".into()]
}
fn d_seating() -> String {
    "100psi".into()
}
fn d_rock() -> String {
    "steel".into()
}
fn d_lateral() -> String {
    "periodic".into()
}
fn d_law() -> String {
    "hertz".into()
}
fn d_preset() -> Preset {
    Preset::Design
}
fn d_fidelity() -> Fidelity {
    Fidelity::Draft
}
fn d_seed() -> u64 {
    1
}
fn d_coupling() -> String {
    "two-way".into()
}

/// Everything a sweep needs, as text with units. Defaults: 20/40 ceramic on 5 × 5 mm, 2 000 and
/// 6 000 psi after 100 psi seating, rigid faces, periodic sides, Hertz, the design preset, LBM
/// draft, seed 1, elastic faces coupled two-way.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    #[serde(default = "d_dist")]
    pub dist: String,
    #[serde(default = "d_material")]
    pub material: String,
    pub concentration: Vec<String>,
    #[serde(default = "d_area")]
    pub area: String,
    #[serde(default = "d_stress")]
    pub stress: Vec<String>,
    #[serde(default = "d_seating")]
    pub seating: String,
    #[serde(default = "d_preset")]
    pub preset: Preset,
    #[serde(default)]
    pub resolution: Option<String>,
    #[serde(default = "d_rock")]
    pub rock: String,
    #[serde(default = "d_lateral")]
    pub lateral: String,
    #[serde(default = "d_law")]
    pub law: String,
    #[serde(default = "d_fidelity")]
    pub fidelity: Fidelity,
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Elastic faces: `two-way` (each grain meets the face where the other grains' loads have
    /// depressed it, in the DEM too) or `one-way` (the grains meet the faces' planes; the
    /// neighbours' share shows only in the voxelized surface).
    #[serde(default = "d_coupling")]
    pub coupling: String,
    /// Friction while the grains grow into each pack and first seat, then the materials' own
    /// (denser packs; `rockvox pack --prep-friction`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prep_friction: Option<f64>,
    /// `growth` (the default) or `deposition` (`rockvox pack --placement`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement: Option<String>,
}

impl SweepSpec {
    /// Parse every field; errors name the field and the fix.
    pub fn resolve(&self) -> Result<Sweep> {
        let dist = proppant::parse_dist(&self.dist).within(|| "dist".into())?;
        let (materials, components) = proppant::grain_materials(&self.material, &dist, None, None, None, None).within(|| "material".into())?;
        if self.concentration.is_empty() {
            fail!("concentration: give at least one, e.g. 1lb/ft2");
        }
        let concentrations = self.concentration.iter().map(|s| parse_concentration(s)).collect::<Result<Vec<_>, _>>().within(|| "concentration".into())?;
        let area = crate::units::parse_area_m(&self.area).within(|| "area".into())?;
        let stresses = self.stress.iter().map(|s| parse_pressure(s)).collect::<Result<Vec<_>, _>>().within(|| "stress".into())?;
        let seating = parse_pressure(&self.seating).within(|| "seating".into())?;
        let rock = Rock::parse(&self.rock).within(|| "rock".into())?;
        let two_way = match self.coupling.as_str() {
            "two-way" => true,
            "one-way" => false,
            o => fail!("coupling '{o}': two-way or one-way"),
        };
        let programme = Programme { seating, stresses, elastic_faces: two_way && matches!(rock, Rock::Elastic(_)), ..Programme::default() };
        programme.validate().within(|| "stress/seating".into())?;
        let (tol, precision) = self.fidelity.settings();
        let perm = PermeabilityConfig { tol, precision, auto_tau: true, fidelity: Some(self.fidelity), ..Default::default() };
        if let Some(mu) = self.prep_friction {
            if !(mu >= 0.0 && mu.is_finite()) {
                fail!("prep_friction {mu}: must be a friction coefficient ≥ 0 (e.g. 0.12), or left out");
            }
        }
        let spec = PackSpec {
            components,
            materials,
            wall: rock.dem_face(),
            amount: Amount::Count(0),
            area,
            lateral: proppant::lateral(&self.lateral).within(|| "lateral".into())?,
            law: proppant::law(&self.law).within(|| "law".into())?,
            seed: self.seed,
            growth_rate: 2e-5,
            placement: proppant::placement(self.placement.as_deref()).within(|| "placement".into())?,
            prep_friction: self.prep_friction,
        };
        let voxel_mm = match &self.resolution {
            Some(r) => parse_length_m(r).within(|| "resolution".into())? * 1e3,
            None => self.preset.voxel_mm(&spec),
        };
        if !(voxel_mm > 0.0 && voxel_mm.is_finite()) {
            fail!("resolution {:?}: must be a positive length, e.g. 0.03mm", self.resolution);
        }
        Ok(Sweep { spec, concentrations, programme, rock, voxel_mm, perm })
    }

    /// What makes two runs' points interchangeable: every field but the concentrations (each is
    /// its own pack).
    pub fn settings(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("plain fields serialize");
        v.as_object_mut().expect("an object").remove("concentration");
        v
    }
}
