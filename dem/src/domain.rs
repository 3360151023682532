//! The simulation box: its extent, and which axes wrap around.

use crate::contact::V3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Lower and upper corners, m. On a periodic axis they are the period; on a walled axis only
    /// the neighbour grid uses them (walls bound the grains).
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub periodic: [bool; 3],
}

impl Domain {
    pub fn length(&self, a: usize) -> f64 {
        self.hi[a] - self.lo[a]
    }

    /// The shortest vector from `a` to `b` (minimum image on periodic axes).
    #[inline]
    pub fn delta(&self, a: &V3, b: &V3) -> V3 {
        let mut d = b - a;
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.hi[k] - self.lo[k];
                d[k] -= l * nearest_image(d[k] / l);
            }
        }
        d
    }

    /// Bring a position back into the box on periodic axes.
    #[inline]
    pub fn wrap(&self, x: &mut V3) {
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.hi[k] - self.lo[k];
                if x[k] < self.lo[k] || x[k] >= self.hi[k] {
                    x[k] = self.lo[k] + (x[k] - self.lo[k]).rem_euclid(l);
                    if x[k] >= self.hi[k] {
                        x[k] = self.lo[k];
                    }
                }
            }
        }
    }
}

/// `q.round()` (half away from zero), without the library call for the near neighbours' |q| < 1.5
/// that every pair has: the baseline x86-64 build has no rounding instruction, and this runs for
/// every pair every step.
#[inline]
fn nearest_image(q: f64) -> f64 {
    if q.abs() < 1.5 {
        if q >= 0.5 {
            1.0
        } else if q <= -0.5 {
            -1.0
        } else {
            0.0_f64.copysign(q)
        }
    } else {
        q.round()
    }
}
