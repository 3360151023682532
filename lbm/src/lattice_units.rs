//! Lattice ↔ physical units, in one place. The simulators work in lattice units (voxel = 1,
//! step = 1, ρ ≈ 1); permeability has units of length², so k_phys = k_lattice · Δx², whatever the
//! fluid and time step.

/// One darcy in m².
pub const DARCY_M2: f64 = 9.869_233e-13;

/// Permeability in lattice units (voxels²) converted with the voxel size in metres.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PermeabilityUnits {
    pub lattice: f64,
    pub m2: f64,
    pub darcy: f64,
    pub millidarcy: f64,
}

pub fn permeability(k_lattice: f64, voxel_m: Option<f64>) -> PermeabilityUnits {
    let m2 = voxel_m.map(|dx| k_lattice * dx * dx).unwrap_or(f64::NAN);
    PermeabilityUnits { lattice: k_lattice, m2, darcy: m2 / DARCY_M2, millidarcy: m2 / DARCY_M2 * 1e3 }
}

/// A coefficient per unit length (Forchheimer's β) from per voxel to per metre.
pub fn per_metre(per_voxel: f64, voxel_m: Option<f64>) -> Option<f64> {
    voxel_m.map(|dx| per_voxel / dx)
}
