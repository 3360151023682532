//! Planar walls: the fracture faces that compact a pack, and the lateral walls of a cell.

use crate::contact::V3;
use serde::{Deserialize, Serialize};

/// An infinite plane {x : n·x = offset}; grains live on the side n points to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Unit normal into the grains.
    pub normal: [f64; 3],
    /// Position along the normal, m.
    pub offset: f64,
    /// Speed along the normal, m/s (positive moves the wall into the grains).
    pub velocity: f64,
    /// Index into the system's materials.
    pub material: usize,
}

impl Wall {
    /// The wall z = `z` facing up (+z) or down.
    pub fn horizontal(z: f64, facing_up: bool, material: usize) -> Wall {
        if facing_up {
            Wall { normal: [0.0, 0.0, 1.0], offset: z, velocity: 0.0, material }
        } else {
            Wall { normal: [0.0, 0.0, -1.0], offset: -z, velocity: 0.0, material }
        }
    }
    /// The wall x_axis = `at` facing `+axis` (`facing_plus`) or `−axis`.
    pub fn axis(axis: usize, at: f64, facing_plus: bool, material: usize) -> Wall {
        let mut n = [0.0; 3];
        n[axis] = if facing_plus { 1.0 } else { -1.0 };
        Wall { normal: n, offset: n[axis] * at, velocity: 0.0, material }
    }
    pub fn n(&self) -> V3 {
        V3::new(self.normal[0], self.normal[1], self.normal[2])
    }
    /// Where the plane is along its axis (for axis-aligned walls): the coordinate itself.
    pub fn position(&self) -> f64 {
        let n = self.n();
        let a = (0..3).max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs())).unwrap();
        self.offset / n[a]
    }
    /// Distance from `x` to the plane, positive on the grains' side.
    #[inline]
    pub fn gap(&self, x: &V3) -> f64 {
        self.normal[0] * x[0] + self.normal[1] * x[1] + self.normal[2] * x[2] - self.offset
    }
}
