//! The loop that makes it fast: AA-pattern streaming in place over the sparse lattice, one copy of
//! the populations, parallel over chunks of nodes with rayon.
//!
//! **AA pattern** (Bailey et al. 2009). An even step is purely local: read f_i from slot (i, n),
//! collide, write f*_i to slot (opp i, n). An odd step reads f_i from the slot its neighbour wrote
//! at the even step and writes f*_i where its neighbour will read it at the next even step; both
//! are the table's slot (see [`SparseLattice`]). Every slot is read and written by one node only
//! within a step, so nodes are independent and the step parallelizes without locks.
//!
//! After an odd step the populations are in natural order (slot (i, n) holds f_i at n), which is
//! when fields are read and checkpoints written.

use super::collision::{Collide, Real};
use super::d3q19::{E, OPP, Q};
use super::sparse_lattice::SparseLattice;
use rayon::prelude::*;

const CHUNK: usize = 2048;

/// Sums over all nodes measured during an odd step (pre-collision moments).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepSums {
    pub mass: f64,
    /// Σ ρu (half-force velocity), x y z.
    pub momentum: [f64; 3],
    /// max |u|².
    pub max_u2: f64,
    pub finite: bool,
}

#[derive(Clone, Copy)]
struct SharedMut<T>(*mut T);
unsafe impl<T> Send for SharedMut<T> {}
unsafe impl<T> Sync for SharedMut<T> {}

pub struct AaSolver<T: Real> {
    pub lattice: SparseLattice,
    /// Zero-centred populations g = f − w, `f[i·N + n]`.
    pub f: Vec<T>,
    /// Steps done (always even between calls).
    pub step: u64,
}

impl<T: Real> AaSolver<T> {
    /// A solver at rest (ρ = 1, u = 0).
    pub fn new(lattice: SparseLattice) -> Self {
        let n = lattice.len();
        AaSolver { lattice, f: vec![T::zero(); Q * n], step: 0 }
    }

    /// Advance two steps (one even, one odd); measure during the odd one when asked.
    pub fn step_pair<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool) -> Option<StepSums> {
        let n = self.lattice.len();
        let p = SharedMut(self.f.as_mut_ptr());
        let nchunks = n.div_ceil(CHUNK);
        // Even step: local.
        (0..nchunks).into_par_iter().for_each(|c| {
            let p = p;
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let mut g = [T::zero(); Q];
            for k in lo..hi {
                // SAFETY: node k reads and writes only slots (i, k); chunks are disjoint.
                unsafe {
                    for i in 0..Q {
                        g[i] = *p.0.add(i * n + k);
                    }
                    op.collide(&mut g, &force);
                    for i in 0..Q {
                        *p.0.add(OPP[i] * n + k) = g[i];
                    }
                }
            }
        });
        // Odd step: through the table.
        let table = &self.lattice.table;
        let run_odd = |c: usize| -> StepSums {
            let p = p;
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let mut g = [T::zero(); Q];
            let mut s = StepSums { finite: true, ..Default::default() };
            for k in lo..hi {
                // SAFETY: the slots node k touches (its own rest slot and table[(j−1)·N + k]) are
                // touched by no other node in this step (each slot has one reader-writer).
                let (rho, ju) = unsafe {
                    g[0] = *p.0.add(k);
                    for i in 1..Q {
                        g[i] = *p.0.add(*table.get_unchecked((OPP[i] - 1) * n + k) as usize);
                    }
                    let m = op.collide(&mut g, &force);
                    *p.0.add(k) = g[0];
                    for i in 1..Q {
                        *p.0.add(*table.get_unchecked((i - 1) * n + k) as usize) = g[i];
                    }
                    m
                };
                if measure {
                    let r = rho.f64();
                    let j = [ju[0].f64(), ju[1].f64(), ju[2].f64()];
                    s.mass += r;
                    for a in 0..3 {
                        s.momentum[a] += j[a];
                    }
                    let u2 = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]) / (r * r);
                    if !u2.is_finite() || !r.is_finite() {
                        s.finite = false;
                    } else if u2 > s.max_u2 {
                        s.max_u2 = u2;
                    }
                }
            }
            s
        };
        self.step += 2;
        if measure {
            // Partial sums in chunk order, added sequentially: the same numbers on every run.
            let parts: Vec<StepSums> = (0..nchunks).into_par_iter().map(run_odd).collect();
            let mut t = StepSums { finite: true, ..Default::default() };
            for s in parts {
                t.mass += s.mass;
                for a in 0..3 {
                    t.momentum[a] += s.momentum[a];
                }
                t.max_u2 = t.max_u2.max(s.max_u2);
                t.finite &= s.finite;
            }
            Some(t)
        } else {
            (0..nchunks).into_par_iter().for_each(|c| {
                run_odd(c);
            });
            None
        }
    }

    /// Density and velocity (half-force) per node, from the natural layout after an odd step.
    pub fn fields(&self, force: [f64; 3]) -> (Vec<f32>, Vec<[f32; 3]>) {
        let n = self.lattice.len();
        let f = &self.f;
        (0..n)
            .into_par_iter()
            .map(|k| {
                let mut rho = 1.0f64;
                let mut j = [0.5 * force[0], 0.5 * force[1], 0.5 * force[2]];
                for i in 0..Q {
                    let v = f[i * n + k].f64();
                    rho += v;
                    for a in 0..3 {
                        j[a] += v * E[i][a] as f64;
                    }
                }
                (rho as f32, [(j[0] / rho) as f32, (j[1] / rho) as f32, (j[2] / rho) as f32])
            })
            .unzip()
    }

    /// Total mass Σρ (natural layout, any step: mass per slot is order-free).
    pub fn mass(&self) -> f64 {
        self.lattice.len() as f64 + self.f.par_iter().map(|v| v.f64()).sum::<f64>()
    }
}
