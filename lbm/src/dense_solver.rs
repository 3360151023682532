//! The index-free dense layout: every voxel of the box holds 19 populations, neighbours are
//! found by address arithmetic, and a 4-byte mask per voxel marks the directions whose neighbour
//! is solid (or outside a non-periodic face): 154 B per update in f32 (populations read and
//! written, the mask read), and a batch of 16 nodes along x whose neighbourhood is all fluid and
//! away from the x faces streams with contiguous (vectorized) loads and stores.
//!
//! The benchmark reference for the sparse lattice, which streams runs of consecutive slots
//! index-free too and is faster than this layout on every medium measured (docs/benchmarks.md);
//! permeability runs do not use it.
//!
//! The streaming is the same AA pattern as [`super::aa_solver`] (see there), with the slot of
//! node n and direction j computed instead of looked up:
//! - read for direction i at the odd step: `opp(i)·N + (n − e_i)` when that neighbour is fluid,
//!   else `i·N + n` (halfway bounce-back);
//! - write f*_i: `i·N + (n + e_i)` when fluid, else `opp(i)·N + n`.
//!
//! Solid voxels keep populations that are never read. Memory: 80 B per voxel in f32, so the
//! dense layout is also the smaller one above a porosity of about 0.53.

use crate::error::{Result};
use super::aa_solver::{SharedMut, accumulate, collide_local_batch, collide_local_node, first_touch_zeros, node_fields, Isa, StepSums};
use super::sparse_lattice::{fluid_nodes, neighbour_voxel, padded_stride};
use super::collision::{Batch, Collide, Real, LANES};
use super::d3q19::{E, OPP, Q};
use ndarray::ArrayView3;
use rayon::prelude::*;


/// Bit j of `wall[n]` (j = 1..18): the neighbour n + e_j is solid or outside. Bit 0: n is solid.
const SOLID: u32 = 1;

/// Private fields: the kernels index `f` by `wall` and `shape` without bounds checks.
pub struct DenseSolver<T: Real> {
    /// `(nz, ny, nx)`.
    pub(crate) shape: [usize; 3],
    pub(crate) wall: Vec<u32>,
    /// Linear voxel index of each fluid node, increasing (for fields and sums).
    pub(crate) nodes: Vec<u32>,
    /// Zero-centred populations `f[i·S + v]` over all N voxels (S: `padded_stride(N)`).
    pub(crate) f: super::aa_solver::Cells<T>,
    pub(crate) step: u64,
}

impl<T: Real> DenseSolver<T> {
    pub fn new(fluid: ArrayView3<bool>, periodic: [bool; 3]) -> Result<Self> {
        let (nz, ny, nx) = fluid.dim();
        let fluid = fluid.as_standard_layout();
        let m = fluid.as_slice().unwrap();
        let total = m.len();
        let nodes = fluid_nodes(m)?;
        let dims = [nx, ny, nz];
        let wall: Vec<u32> = (0..total)
            .into_par_iter()
            .map(|v| {
                if !m[v] {
                    return SOLID;
                }
                let mut w = 0u32;
                for j in 1..Q {
                    if !neighbour_voxel(v, j, dims, periodic).is_some_and(|u| m[u]) {
                        w |= 1 << j;
                    }
                }
                w
            })
            .collect();
        Ok(DenseSolver { shape: [nz, ny, nx], wall, nodes, f: first_touch_zeros(Q * padded_stride(total)), step: 0 })
    }

    /// Number of fluid nodes.
    pub fn fluid_nodes(&self) -> usize {
        self.nodes.len()
    }
    pub fn voxels(&self) -> usize {
        self.wall.len()
    }

    /// Advance two steps (one even, one odd); measure during the odd one when asked.
    pub fn step_pair<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool) -> Option<StepSums> {
        let [nz, ny, nx] = self.shape;
        let n = padded_stride(self.voxels()); // the population stride
        let p = SharedMut(self.f.as_mut_ptr());
        let wall = &self.wall;
        let shape = self.shape;
        let isa = Isa::detect();
        // Even step: local, row by row.
        (0..nz * ny).into_par_iter().for_each(|r| {
            // The whole Send wrapper moves in: a 2021 closure would otherwise capture only
            // its raw-pointer field, which is not Send.
            #[allow(clippy::redundant_locals)]
            let p = p;
            // SAFETY: rows are disjoint and node v touches only slots (i, v).
            unsafe { isa.dense_even(p.0, n, r * nx, nx, wall, op, &force) }
        });
        let run_row = |r: usize| -> StepSums {
            // The whole Send wrapper moves in: a 2021 closure would otherwise capture only
            // its raw-pointer field, which is not Send.
            #[allow(clippy::redundant_locals)]
            let p = p;
            // SAFETY: in the odd step every slot is read and written by one node only.
            unsafe { isa.dense_odd(p.0, wall, shape, r, op, &force, measure) }
        };
        let out = if measure {
            // Per z-plane partial sums, added in order: the same numbers on every run.
            let parts: Vec<StepSums> = (0..nz)
                .into_par_iter()
                .map(|z| {
                    let mut t = StepSums { finite: true, ..Default::default() };
                    for y in 0..ny {
                        t.add(&run_row(z * ny + y));
                    }
                    t
                })
                .collect();
            let mut t = StepSums { finite: true, ..Default::default() };
            for s in &parts {
                t.add(s);
            }
            Some(t)
        } else {
            (0..nz * ny).into_par_iter().for_each(|r| {
                run_row(r);
            });
            None
        };
        self.step += 2;
        out
    }

    /// Density and velocity (half-force) per fluid node (in `nodes` order), natural layout.
    pub fn fields(&self, force: [f64; 3]) -> (Vec<f32>, Vec<[f32; 3]>) {
        let n = padded_stride(self.voxels()); // the population stride
        let f = &self.f;
        self.nodes.par_iter().map(|&v| node_fields(f, n, v as usize, force)).unzip()
    }

    /// Total mass Σρ over the fluid nodes.
    pub fn mass(&self) -> f64 {
        let n = padded_stride(self.voxels()); // the population stride
        self.nodes.len() as f64 + self.nodes.par_iter().map(|&v| (0..Q).map(|i| self.f[i * n + v as usize].f64()).sum::<f64>()).sum::<f64>()
    }
}

/// The odd step on row `r`: clean batches (16 fluid nodes, all neighbours fluid, no wrap)
/// stream contiguously; the rest node by node through the mask.
#[inline(always)]
unsafe fn odd_row<T: Real, C: Collide<T>>(p: *mut T, wall: &[u32], shape: [usize; 3], r: usize, op: &C, force: &[T; 3], measure: bool) -> StepSums {
    let [nz, ny, nx] = shape;
    let n = padded_stride(wall.len()); // the population stride
    let (y, z) = (r % ny, r / ny);
    let interior = y > 0 && y + 1 < ny && z > 0 && z + 1 < nz;
    let row0 = r * nx;
    let mut s = StepSums { finite: true, ..Default::default() };
    let lin: [isize; Q] = std::array::from_fn(|i| (E[i][2] as isize * ny as isize + E[i][1] as isize) * nx as isize + E[i][0] as isize);
    // For the node-by-node path: the start of the row holding each neighbour (y and z wrapped
    // once per row), and x wrapped by comparison.
    let wrap = |c: usize, d: i32, n: usize| -> usize {
        let c = c as isize + d as isize;
        (if c < 0 { c + n as isize } else if c >= n as isize { c - n as isize } else { c }) as usize
    };
    let nb_row: [usize; Q] = std::array::from_fn(|j| (wrap(z, E[j][2], nz) * ny + wrap(y, E[j][1], ny)) * nx);
    let neighbour = |x: usize, j: usize| nb_row[j] + wrap(x, E[j][0], nx);
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut rho = [T::zero(); LANES];
    let mut ju = [[T::zero(); LANES]; 3];
    let mut x = 0;
    while x < nx {
        let v0 = row0 + x;
        let clean = interior && x >= 1 && x + LANES < nx && wall[v0..v0 + LANES].iter().all(|&w| w == 0);
        if clean {
            for l in 0..LANES {
                g[0][l] = *p.add(v0 + l);
            }
            for i in 1..Q {
                let src = p.add(OPP[i] * n).offset(v0 as isize - lin[i]);
                for l in 0..LANES {
                    g[i][l] = *src.add(l);
                }
            }
            op.collide_batch(&mut g, force, &mut rho, &mut ju);
            for l in 0..LANES {
                *p.add(v0 + l) = g[0][l];
            }
            for i in 1..Q {
                let dst = p.add(i * n).offset(v0 as isize + lin[i]);
                for l in 0..LANES {
                    *dst.add(l) = g[i][l];
                }
            }
            if measure {
                for l in 0..LANES {
                    accumulate(&mut s, rho[l], [ju[0][l], ju[1][l], ju[2][l]]);
                }
            }
            x += LANES;
            continue;
        }
        // One node through the mask.
        let v = v0;
        let xv = x;
        let w = wall[v];
        x += 1;
        if w & SOLID != 0 {
            continue;
        }
        let mut one = [T::zero(); Q];
        one[0] = *p.add(v);
        for i in 1..Q {
            // The population arriving in direction i comes from v − e_i = v + e_opp(i).
            one[i] = if w & (1 << OPP[i]) != 0 { *p.add(i * n + v) } else { *p.add(OPP[i] * n + neighbour(xv, OPP[i])) };
        }
        let (rr, j) = op.collide(&mut one, force);
        *p.add(v) = one[0];
        for i in 1..Q {
            if w & (1 << i) != 0 {
                *p.add(OPP[i] * n + v) = one[i];
            } else {
                *p.add(i * n + neighbour(xv, i)) = one[i];
            }
        }
        if measure {
            accumulate(&mut s, rr, j);
        }
    }
    s
}

macro_rules! isa_variant {
    ($even:ident, $odd:ident, $feat:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $even<T: Real, C: Collide<T>>(p: *mut T, n: usize, v0: usize, nx: usize, wall: &[u32], op: &C, force: &[T; 3]) {
            even_row(p, n, v0, nx, wall, op, force)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $odd<T: Real, C: Collide<T>>(p: *mut T, wall: &[u32], shape: [usize; 3], r: usize, op: &C, force: &[T; 3], measure: bool) -> StepSums {
            odd_row(p, wall, shape, r, op, force, measure)
        }
    };
}
isa_variant!(even_avx2, odd_avx2, "avx2,fma");
isa_variant!(even_avx512, odd_avx512, "avx512f,avx2,fma");

impl Isa {
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn dense_even<T: Real, C: Collide<T>>(self, p: *mut T, n: usize, v0: usize, nx: usize, wall: &[u32], op: &C, force: &[T; 3]) {
        match self {
            Isa::Generic => even_row(p, n, v0, nx, wall, op, force),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => even_avx2(p, n, v0, nx, wall, op, force),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => even_avx512(p, n, v0, nx, wall, op, force),
        }
    }
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn dense_odd<T: Real, C: Collide<T>>(self, p: *mut T, wall: &[u32], shape: [usize; 3], r: usize, op: &C, force: &[T; 3], measure: bool) -> StepSums {
        match self {
            Isa::Generic => odd_row(p, wall, shape, r, op, force, measure),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => odd_avx2(p, wall, shape, r, op, force, measure),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => odd_avx512(p, wall, shape, r, op, force, measure),
        }
    }
}

/// Even step on one row: batches of fluid nodes collide in place (slot i → slot opp(i)).
#[inline(always)]
unsafe fn even_row<T: Real, C: Collide<T>>(p: *mut T, n: usize, v0: usize, nx: usize, wall: &[u32], op: &C, force: &[T; 3]) {
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut rho = [T::zero(); LANES];
    let mut ju = [[T::zero(); LANES]; 3];
    let mut x = 0;
    while x < nx {
        let v = v0 + x;
        if x + LANES <= nx && wall[v..v + LANES].iter().all(|&w| w & SOLID == 0) {
            collide_local_batch(p, n, v, op, force, &[], &mut g, &mut rho, &mut ju);
            x += LANES;
            continue;
        }
        x += 1;
        if wall[v] & SOLID == 0 {
            collide_local_node(p, n, v, op, force, &[], 0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aa_solver::AaSolver;
    use crate::collision::Trt;
    use crate::sparse_lattice::SparseLattice;
    use ndarray::Array3;

    /// The dense layout streams exactly as the sparse one: on a random porous box (periodic in x
    /// and z, walled in y, rows long enough for clean batches) the velocity fields agree to
    /// round-off after 200 steps (f64; only the grouping of nodes into batches differs).
    #[test]
    fn dense_equals_sparse() {
        let mut s: u64 = 11;
        // Under Miri a smaller box: still a full and a partial batch along x, and walls in y.
        let shape = if cfg!(miri) { (4, 4, 20) } else { (9, 7, 40) };
        let fluid = Array3::from_shape_fn(shape, |(z, y, x)| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            // Mostly fluid, with solid sprinkled in and one all-fluid band of rows.
            (2..5).contains(&z) && (2..5).contains(&y) || (s >> 33) % 100 < 80 || x < 2
        });
        let per = [true, false, true];
        let op = Trt::<f64>::new(0.9, 3.0 / 16.0);
        let f = [1e-5, 2e-6, 0.0];
        let mut a = AaSolver::<f64>::new(SparseLattice::new(fluid.view(), per).unwrap());
        let mut d = DenseSolver::<f64>::new(fluid.view(), per).unwrap();
        let (mut sa, mut sd) = (None, None);
        // Under Miri (scripts/miri.sh) a few steps cover every raw-pointer path at 10⁶× the cost.
        for _ in 0..if cfg!(miri) { 2 } else { 100 } {
            sa = a.step_pair(&op, f, true);
            sd = d.step_pair(&op, f, true);
        }
        let (ra, ua) = a.fields([1e-5, 2e-6, 0.0]);
        let (rd, ud) = d.fields([1e-5, 2e-6, 0.0]);
        assert_eq!(a.lattice.nodes, d.nodes);
        let umax = ua.iter().map(|u| u[0].abs()).fold(0.0f32, f32::max);
        assert!(umax > 1e-6, "no flow developed");
        for k in 0..ua.len() {
            assert!((ra[k] - rd[k]).abs() < 1e-6);
            for c in 0..3 {
                assert!((ua[k][c] - ud[k][c]).abs() <= 1e-5 * umax, "node {k}: {:?} vs {:?}", ua[k], ud[k]);
            }
        }
        let (sa, sd) = (sa.unwrap(), sd.unwrap());
        assert!((sa.momentum[0] - sd.momentum[0]).abs() < 1e-9 * sa.momentum[0].abs());
        assert!((a.mass() - d.mass()).abs() < 1e-9 * a.mass());
    }
}
