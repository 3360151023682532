//! A proppant pack in a fracture: grains drawn from mesh cuts or distributions, placed between two
//! fracture walls, grown to their drawn sizes and seated, ready for [`crate::compaction`].
//!
//! **Amount** is a count, a mass, an areal concentration (the industry's lb/ft², converted by the
//! caller) or a pack height (grains to fill the area to that height at a solid fraction of 0.6,
//! about a seated pack's). **Placement**: a pack that covers less than half the floor is laid as
//! one layer of non-overlapping grains on the lower wall (a partial monolayer); anything more is
//! placed by RSA at 0.77 of its size in a box it fills loosely at full size (solid fraction 0.45), then grown back to its
//! drawn sizes at a steady rate while the top wall is servo-controlled to the seating stress, so
//! the pack settles into a dense random state without ever being squeezed by an imposed height
//! ([`Placement::Growth`]); or it is deposited grain by grain at full size
//! ([`Placement::Deposition`]), already near its seated density, and only seated.
//! A preparation friction ([`PackSpec::prep_friction`]) lets the grains slide while they grow and
//! first seat, for denser packs; the materials' own friction holds from the seating on.

use crate::error::{fail, Result};
use crate::compaction::{mean_diameter_and_density, servo_velocity, Cell, Programme};
use crate::contact::Law;
use crate::material::Material;
use crate::deposition::deposit;
use crate::placement::rsa;
use crate::size_distribution::{self, Component, Draw};
use crate::system::{Settings, System};
use crate::wall::Wall;
use crate::Domain;
use serde::{Deserialize, Serialize};

/// How much proppant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Amount {
    Count(usize),
    /// kg.
    Mass(f64),
    /// kg/m² of fracture face (1 lb/ft² = 4.8824 kg/m²).
    Concentration(f64),
    /// m: the pack height at a solid fraction of 0.6.
    Height(f64),
}

/// Sides of the cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lateral {
    Periodic,
    /// Fixed frictional walls of the face material, as in a conductivity cell.
    Walls,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackSpec {
    pub components: Vec<Component>,
    /// Grain materials, indexed by the components.
    pub materials: Vec<Material>,
    /// The fracture faces' material.
    pub wall: Material,
    pub amount: Amount,
    /// Face extent x, y, m.
    pub area: [f64; 2],
    pub lateral: Lateral,
    pub law: Law,
    pub seed: u64,
    /// Radius growth per step while seating.
    pub growth_rate: f64,
    /// Friction coefficient every material (the faces' too) takes while the grains grow and first
    /// come to rest at the seating stress, each keeping its own where that is lower; then the
    /// materials' own is restored and the pack seated again. `None`: the materials' own.
    /// Lower values give denser packs ([`crate::packing::Growth::friction`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prep_friction: Option<f64>,
    /// Placement of a multilayer pack (a partial monolayer is always laid on the floor).
    #[serde(default, skip_serializing_if = "Placement::is_growth")]
    pub placement: Placement,
}

/// How a pack of more than one layer is placed before it is seated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// Random sequential addition at 0.77 of the drawn sizes in a box the grains fill loosely
    /// (solid fraction 0.45), then grown back to size against the seating servo: an isotropic
    /// dense random pack, at the cost of closing the loose fill by a quarter of its height.
    #[default]
    Growth,
    /// Sequential gravity deposition at the drawn sizes ([`crate::deposition`]): a solid fraction
    /// of about 0.58 before any dynamics, with the fabric of grains settled one by one.
    Deposition,
}

impl Placement {
    pub fn is_growth(&self) -> bool {
        *self == Placement::Growth
    }
}

/// A seated pack.
pub struct Pack {
    pub system: System,
    pub cell: Cell,
    pub draw: Draw,
    /// Laid as one layer on the floor.
    pub monolayer: bool,
    /// Steps spent placing and growing.
    pub steps: u64,
}

const RSA_SHRINK: f64 = 0.77;

/// Draw the grains of a spec (their number and sizes), without placing them.
pub fn draw_grains(spec: &PackSpec) -> Result<Draw> {
    let densities: Vec<f64> = spec.materials.iter().map(|m| m.density).collect();
    for m in &spec.materials {
        m.validate()?;
    }
    let area = spec.area[0] * spec.area[1];
    if !(spec.area[0] > 0.0 && spec.area[1] > 0.0) {
        fail!(Parameter, "fracture face {} × {} m must have a positive area", spec.area[0], spec.area[1]);
    }
    let w: f64 = spec.components.iter().map(|c| c.mass_share).sum();
    // Solid density of the mixture (mass over volume).
    let rho = w / spec.components.iter().map(|c| c.mass_share / densities.get(c.material).copied().unwrap_or(f64::NAN)).sum::<f64>();
    let mass = match spec.amount {
        Amount::Count(n) => n as f64 * size_distribution::mean_grain_mass(&spec.components, &densities),
        Amount::Mass(m) => m,
        Amount::Concentration(c) => c * area,
        Amount::Height(h) => 0.6 * area * h * rho,
    };
    size_distribution::draw(&spec.components, &densities, mass, spec.seed)
}

/// Build and seat a pack at `seating` stress (Pa).
pub fn build(spec: &PackSpec, seating: f64, mut progress: impl FnMut(&str, f64)) -> Result<Pack> {
    let mut draw = draw_grains(spec)?;
    if draw.is_empty() {
        fail!(Parameter, "the amount asked for is less than one grain");
    }
    let [lx, ly] = spec.area;
    let dmax = draw.diameters.iter().cloned().fold(0.0, f64::max);
    let periodic = spec.lateral == Lateral::Periodic;
    let projected: f64 = draw.diameters.iter().map(|d| std::f64::consts::PI * 0.25 * d * d).sum::<f64>() / (lx * ly);
    let monolayer = projected < 0.5;
    let solid: f64 = draw.diameters.iter().map(|d| std::f64::consts::PI / 6.0 * d.powi(3)).sum();
    let (pos, shrink, h0) = if monolayer {
        let p = rsa(&draw.diameters, [0.0; 3], [lx, ly, dmax], [periodic, periodic, false], Some(0.0), spec.seed, 5000)?;
        (p, 1.0, dmax * 1.000_001)
    } else if spec.placement == Placement::Deposition {
        let p = deposit(&draw.diameters, [lx, ly], periodic, spec.seed)?;
        let top = p.iter().zip(&draw.diameters).map(|(c, d)| c[2] + 0.5 * d).fold(dmax, f64::max);
        // Grains numbered layer by layer, row by row: a grain's contacts are then near it in
        // memory, which the force pass, reading its neighbours' state, needs once the pack
        // outgrows the caches (the draw's order is random in space).
        let cell = |c: &[f64; 3]| [(c[2] / dmax) as u64, (c[1] / dmax) as u64, (c[0] / dmax) as u64];
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by_key(|&k| (cell(&p[k]), k));
        draw = Draw { diameters: order.iter().map(|&k| draw.diameters[k]).collect(), materials: order.iter().map(|&k| draw.materials[k]).collect() };
        (order.iter().map(|&k| p[k]).collect(), 1.0, top * (1.0 + 1e-6))
    } else {
        let small: Vec<f64> = draw.diameters.iter().map(|d| d * RSA_SHRINK).collect();
        // Tall enough that the grown grains fill it loosely (solid fraction 0.45): growth then
        // hardly pushes on the walls, and the top wall comes down to seat the pack.
        let h = (solid / (0.45 * lx * ly)).max(dmax);
        let p = rsa(&small, [0.0; 3], [lx, ly, h], [periodic, periodic, false], None, spec.seed, 5000)?;
        (p, RSA_SHRINK, h)
    };
    let mut materials = spec.materials.clone();
    materials.push(spec.wall.clone());
    let wall_mat = materials.len() - 1;
    let domain = Domain { lo: [0.0, 0.0, 0.0], hi: [lx, ly, h0], periodic: [periodic, periodic, false] };
    let settings = Settings { law: spec.law, skin: 0.4, ..Settings::default() };
    let mut sys = System::new(domain, materials, settings)?;
    for ((p, d), &m) in pos.iter().zip(&draw.diameters).zip(&draw.materials) {
        sys.add_grain(*p, 0.5 * d * shrink, m)?;
    }
    let bottom = sys.add_wall(Wall::horizontal(0.0, true, wall_mat))?;
    let top = sys.add_wall(Wall::horizontal(h0, false, wall_mat))?;
    if !periodic {
        sys.add_wall(Wall::axis(0, 0.0, true, wall_mat))?;
        sys.add_wall(Wall::axis(0, lx, false, wall_mat))?;
        sys.add_wall(Wall::axis(1, 0.0, true, wall_mat))?;
        sys.add_wall(Wall::axis(1, ly, false, wall_mat))?;
    }
    let cell = Cell { bottom, top, area: lx * ly };
    let own = crate::packing::cap_friction(&mut sys, spec.prep_friction)?;
    // The time step of the full-size grains is longer than the shrunk ones': take the shrunk one.
    sys.refresh()?;
    let dt = sys.dt();
    let start = sys.steps;
    // Grow back to the drawn sizes, the top wall holding the seating stress (or rising freely
    // while nothing touches it: the servo only pushes once it carries load).
    let mut grown = shrink;
    // The speed cap uses the drawn (full) sizes, not the shrunk ones growing now.
    let d_mean = draw.diameters.iter().sum::<f64>() / draw.len() as f64;
    let (_, rho) = mean_diameter_and_density(&sys);
    let prog = Programme::default();
    while grown < 1.0 {
        // Growth pauses while either face carries more than the seating stress, so the servo can
        // let the pack expand: a pack grown against a stuck wall would carry a stress history
        // (and, with friction, a fabric) far above the seating stress.
        let (st, sb) = cell.stresses(&sys);
        if st.max(sb) < seating {
            let f = (1.0 + spec.growth_rate).min(1.0 / grown);
            sys.scale_radii(f);
            grown *= f;
        }
        if sys.steps - start > 20_000_000 {
            fail!(NotReached, "seating the pack took more than 2·10⁷ steps: lower the seating stress or the amount");
        }
        let v = servo_velocity(&sys, &cell, prog.gain, prog.seating_inertial_number, seating, dt, d_mean, rho);
        sys.walls[cell.top].velocity = v;
        sys.step()?;
        if (sys.steps - start) % 500 == 0 {
            progress("growing", (grown - shrink) / (1.0 - shrink));
        }
    }
    sys.walls[cell.top].velocity = 0.0;
    if spec.prep_friction.is_some() {
        // Grown loose, the pack jams while the top wall seats it: that too at the preparation
        // friction, to rest, before the materials' own friction comes back.
        // It only prepares the pack: rest at a ratio of 10⁻² and within 2 % of the stress is
        // enough (the seating that follows holds the strict criteria; 2·10⁻³ and 0.5 % here cost
        // 6 % more steps for a porosity 0.0004 lower).
        let prep = Programme { seating, balance: 1e-2, stress_tolerance: 2e-2, ..Programme::default() };
        crate::compaction::compact(&mut sys, &cell, &prep, |r| progress("preparing", (r.stress_top / seating).clamp(0.0, 1.0)), |_, _| {})?;
    }
    crate::packing::restore_friction(&mut sys, &own);
    let steps = sys.steps - start;
    Ok(Pack { system: sys, cell, draw, monolayer, steps })
}

/// Areal concentration (kg/m²) of a full monolayer of grains of diameter `d` (m) and density
/// `rho`: a hexagonally close-packed layer, 1/(2√3 r²) grains per area, ρ · 2π/(3√3) · r.
pub fn full_monolayer_concentration(d: f64, rho: f64) -> f64 {
    rho * 2.0 * std::f64::consts::PI / (3.0 * 3f64.sqrt()) * 0.5 * d
}
