//! Periodic arrays of equal spheres: simple cubic (SC), body-centred cubic (BCC) and face-centred
//! cubic (FCC), the classic validation media for permeability (Zick & Homsy 1982 for SC).
//!
//! A unit cell of `cell` voxels per side holds 1 (SC), 2 (BCC) or 4 (FCC) spheres, so the solid
//! fraction is c = m·(4/3)πr³ / a³. Spheres may touch (c up to π/6, √3π/8, √2π/6) but not
//! overlap, which keeps the analytic porosity 1 − c exact in the continuum.

use crate::error::{fail, Result};
use rockvox_io::ParseError;
use super::voxelize::{spheres_mask, Sphere};
use ndarray::Array3;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lattice {
    Sc,
    Bcc,
    Fcc,
}

impl std::str::FromStr for Lattice {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s.to_ascii_lowercase().as_str() {
            "sc" | "simple-cubic" | "cubic" => Ok(Lattice::Sc),
            "bcc" => Ok(Lattice::Bcc),
            "fcc" => Ok(Lattice::Fcc),
            o => Err(ParseError(format!("lattice '{o}' must be sc, bcc or fcc"))),
        }
    }
}

impl Lattice {
    /// Sphere centres in one unit cell, in units of the cell size. SC's sphere sits at the cell
    /// centre, so a one-cell volume holds it whole.
    pub fn basis(self) -> &'static [[f64; 3]] {
        match self {
            Lattice::Sc => &[[0.5, 0.5, 0.5]],
            Lattice::Bcc => &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            Lattice::Fcc => &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]],
        }
    }
    /// Largest radius, over the cell size, at which spheres touch.
    pub fn touching_radius(self) -> f64 {
        match self {
            Lattice::Sc => 0.5,
            Lattice::Bcc => 3f64.sqrt() / 4.0,
            Lattice::Fcc => 2f64.sqrt() / 4.0,
        }
    }
    /// Solid fraction of spheres of radius `r` in a cell of size `a`.
    pub fn solid_fraction(self, r: f64, a: f64) -> f64 {
        self.basis().len() as f64 * 4.0 / 3.0 * PI * r.powi(3) / a.powi(3)
    }
    /// Radius that gives solid fraction `c` in a cell of size `a`.
    pub fn radius_for(self, c: f64, a: f64) -> f64 {
        (c * a.powi(3) * 3.0 / (4.0 * PI * self.basis().len() as f64)).cbrt()
    }
}

/// Size either by radius or by solid fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SphereSize {
    Radius(f64),
    SolidFraction(f64),
}

/// A periodic sphere array of `cells` unit cells per axis, each `cell` voxels wide.
/// Returns labels (0 pore, 1 solid) and the sphere radius in voxels.
pub fn sphere_array(lattice: Lattice, cell: usize, cells: [usize; 3], size: SphereSize) -> Result<(Array3<u8>, f64)> {
    if cell < 2 {
        fail!("cell size {cell} voxels is too small (at least 2)");
    }
    let a = cell as f64;
    let r = match size {
        SphereSize::Radius(r) => r,
        SphereSize::SolidFraction(c) => {
            if !(c > 0.0 && c < 1.0) {
                fail!("solid fraction {c} must be between 0 and 1");
            }
            lattice.radius_for(c, a)
        }
    };
    let rmax = lattice.touching_radius() * a;
    if !(r > 0.0) || r > rmax * (1.0 + 1e-9) {
        fail!(
            "radius {r:.3} voxels: {lattice:?} spheres in a {cell}-voxel cell overlap beyond r = {rmax:.3} (solid fraction {:.4}); choose a smaller radius or solid fraction",
            lattice.solid_fraction(rmax, a)
        );
    }
    let spheres = lattice_spheres(lattice, cell, cells, r);
    let shape = [cells[2] * cell, cells[1] * cell, cells[0] * cell];
    let mask = spheres_mask(shape, &spheres, [true; 3]);
    Ok((mask.mapv(u8::from), r))
}

/// The spheres of `cells` unit cells of `cell` voxels, radius `r`, in voxel coordinates.
pub fn lattice_spheres(lattice: Lattice, cell: usize, cells: [usize; 3], r: f64) -> Vec<Sphere> {
    let a = cell as f64;
    let mut spheres = Vec::new();
    for cz in 0..cells[2] {
        for cy in 0..cells[1] {
            for cx in 0..cells[0] {
                for b in lattice.basis() {
                    spheres.push(Sphere {
                        centre: [(cx as f64 + b[0]) * a, (cy as f64 + b[1]) * a, (cz as f64 + b[2]) * a],
                        radius: r,
                    });
                }
            }
        }
    }
    spheres
}
