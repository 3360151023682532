//! The colour-gradient model's loop: three lattices (D3Q19 momentum, two D3Q7 masses) on one
//! sparse pore-node list and one neighbour table, streamed in place by the AA pattern.
//!
//! **One step, two passes.** The colour gradient at a node needs φ at its neighbours after
//! streaming, so a step is
//! 1. *densities:* every node sums its incoming D3Q7 populations into ρ_n, ρ_w and φ;
//! 2. *collision:* every node gathers its incoming D3Q19 populations, takes C = ∇φ from its
//!    neighbours' φ (solid neighbours at the node's wetting value), collides momentum
//!    ([`ColorCollision::collide`]), sets its mass populations from ρ_n, ρ_w, u and C
//!    ([`ColorCollision::mass_populations`]) and writes all three where the AA pattern puts them.
//!
//! A node writes exactly the slots it read (see [`crate::aa_solver`]), so both passes run in
//! parallel without locks. The D3Q7 arrays have the D3Q19 arrays' stride and use the table's rows
//! 1–6 (D3Q7's directions are D3Q19's first seven, [`crate::stencil`]).
//!
//! **Wetting.** A solid neighbour enters the gradient with the phase value φ_s of the wall: −1
//! is fully wetting (θ = 0°), +1 fully non-wetting (θ = 180°). Each node keeps one φ_s, the
//! w-weighted mean over its solid neighbours, so a node touching two grains of different
//! wettability sees their mean.
//!
//! **Reductions** are summed per chunk in chunk order: the same numbers on any thread count.

use crate::error::{fail, Result};
use crate::aa_solver::{first_touch_zeros, Cells, Isa, SharedMut};
use crate::collision::{Batch, Real, LANES};
use crate::color_gradient::{ColorCollision, ColorParams};
use crate::d3q19::{E, OPP, Q, W};
use crate::lane_io::{LaneIo, Portable};
use crate::sparse_lattice::{neighbour_voxel, SparseLattice, Table};
use ndarray::ArrayView3;
use rayon::prelude::*;

const CHUNK: usize = 1024;

/// Wettability of the solid, as the phase value φ_s ∈ [−1, 1] its voxels show the fluid.
#[derive(Clone, Debug, PartialEq)]
pub enum Wetting {
    /// One value for every solid voxel.
    Uniform(f64),
    /// A value per voxel of the grid (`[z][y][x]`, read at solid voxels), and the value for
    /// links that leave through a non-periodic face of the domain (or meet a NaN voxel).
    PerVoxel { phi_s: Vec<f32>, face: f64 },
}

/// Sums over all nodes of one step (pre-collision moments), in f64.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseSums {
    /// Σ ρ_n and Σ ρ_w.
    pub mass_n: f64,
    pub mass_w: f64,
    /// Σ s_n u and Σ s_w u with s_n = (1 + φ)/2, s_w = (1 − φ)/2: each fluid's volumetric flux
    /// summed over nodes (divide by the voxel count for the superficial velocity).
    pub flux_n: [f64; 3],
    pub flux_w: [f64; 3],
    /// Σ s_n (the non-wetting volume in nodes).
    pub volume_n: f64,
    /// Σ ρu of the momentum lattice.
    pub momentum: [f64; 3],
    /// max |u|².
    pub max_u2: f64,
    pub finite: bool,
}

impl PhaseSums {
    pub fn add(&mut self, o: &PhaseSums) {
        self.mass_n += o.mass_n;
        self.mass_w += o.mass_w;
        self.volume_n += o.volume_n;
        for a in 0..3 {
            self.flux_n[a] += o.flux_n[a];
            self.flux_w[a] += o.flux_w[a];
            self.momentum[a] += o.momentum[a];
        }
        self.max_u2 = self.max_u2.max(o.max_u2);
        self.finite &= o.finite;
    }
}

/// Per-node fields in the natural order of [`SparseLattice::nodes`].
#[derive(Clone, Debug)]
pub struct PhaseFields {
    pub phi: Vec<f32>,
    /// Pressure p = ρ/3 of the momentum lattice (lattice units).
    pub pressure: Vec<f32>,
    pub velocity: Vec<[f32; 3]>,
}


/// The colour-gradient solver. Its lattice and arrays are private and built together: the kernels
/// write through the table's slots, which are valid only for that table and arrays of the lengths
/// built here.
pub struct ColorSolver<T: Real> {
    lattice: SparseLattice,
    op: ColorCollision<T>,
    /// Zero-centred momentum populations (f − w), `f[i·S + n]`.
    f: Cells<T>,
    /// Non-wetting and wetting D3Q7 populations (not centred: ρ ≈ 0 in the other fluid).
    a: Cells<T>,
    b: Cells<T>,
    phi: Cells<T>,
    rho_n: Cells<T>,
    rho_w: Cells<T>,
    /// The wetting value each node's solid neighbours show.
    phi_solid: Cells<T>,
    step: u64,
    /// The kernels' instruction set, chosen once for this lattice's slot count.
    isa: Isa,
}

impl<T: Real> ColorSolver<T> {
    /// A solver at rest on the pore mask `fluid` (`[z][y][x]`), with the non-wetting fluid where
    /// `nonwetting` is true and the wetting fluid elsewhere in the pore space.
    pub fn new(fluid: ArrayView3<bool>, nonwetting: ArrayView3<bool>, periodic: [bool; 3], wetting: &Wetting, params: ColorParams) -> Result<Self> {
        params.check()?;
        if fluid.dim() != nonwetting.dim() {
            fail!(Geometry, "phase volume {:?} differs from the pore volume {:?}", nonwetting.dim(), fluid.dim());
        }
        let lattice = SparseLattice::new(fluid, periodic)?;
        let nw = nonwetting.as_standard_layout();
        let nw = nw.as_slice().unwrap();
        let phi0: Vec<f64> = lattice.nodes.iter().map(|&v| if nw[v as usize] { 1.0 } else { -1.0 }).collect();
        Self::with_phase(lattice, &phi0, wetting, params)
    }

    /// A solver at rest on `lattice` with the phase value `phi0[k]` at owned node k (a
    /// subdomain's lattice too: its ghost nodes get φ from the halo). A per-voxel wetting map
    /// covers the lattice's own grid.
    pub fn with_phase(lattice: SparseLattice, phi0: &[f64], wetting: &Wetting, params: ColorParams) -> Result<Self> {
        params.check()?;
        let n = lattice.len();
        if phi0.len() != n {
            fail!(Geometry, "{} phase values for {n} pore nodes", phi0.len());
        }
        let [nz, ny, nx] = lattice.shape;
        if let Wetting::PerVoxel { phi_s, .. } = wetting {
            if phi_s.len() != nx * ny * nz {
                fail!(Geometry, "wetting map of {} voxels for a {nx}x{ny}x{nz} domain", phi_s.len());
            }
        }
        let st = lattice.stride;
        let dims = [nx, ny, nz];
        // Written in place: an aligned copy of a collected Vec would double the array's peak.
        let mut phi_solid = first_touch_zeros::<T>(n);
        phi_solid.par_iter_mut().enumerate().for_each(|(k, out)| {
            let (mut sw, mut s) = (0.0, 0.0);
            for j in 1..Q {
                if lattice.table.slot(j, k) as usize / st != j {
                    let v = match wetting {
                        Wetting::Uniform(p) => *p,
                        Wetting::PerVoxel { phi_s, face } => {
                            // NaN marks voxels beyond the domain's face (a subdomain's solid ghost layer).
                            neighbour_voxel(lattice.nodes[k] as usize, j, dims, lattice.periodic).map(|u| phi_s[u]).filter(|v| !v.is_nan()).map_or(*face, |v| v as f64)
                        }
                    };
                    sw += W[j];
                    s += W[j] * v;
                }
            }
            *out = T::c(if sw > 0.0 { (s / sw).clamp(-1.0, 1.0) } else { 0.0 })
        });
        let lattice = lattice.into_split_rows();
        let f = first_touch_zeros(Q * st);
        let mut a = first_touch_zeros(7 * st);
        let mut b = first_touch_zeros(7 * st);
        let w7 = <crate::stencil::D3Q7 as crate::stencil::Stencil>::W;
        for k in 0..n {
            let p = phi0[k].clamp(-1.0, 1.0);
            let (rn, rw) = (0.5 * (1.0 + p), 0.5 * (1.0 - p));
            for q in 0..7 {
                a[q * st + k] = T::c(w7[q] * rn);
                b[q * st + k] = T::c(w7[q] * rw);
            }
        }
        // φ and the densities of the ghost nodes too: the gradient reads them.
        let z = first_touch_zeros(lattice.nodes.len());
        let isa = Isa::detect().for_gather_slots(Q * st);
        Ok(ColorSolver { op: ColorCollision::new(params), f, a, b, phi: z.clone(), rho_n: z.clone(), rho_w: z, phi_solid, lattice, step: 0, isa })
    }

    pub fn lattice(&self) -> &SparseLattice {
        &self.lattice
    }
    pub fn params(&self) -> &ColorParams {
        &self.op.params
    }
    /// Change the body force from the next step on.
    pub fn set_force(&mut self, force: [f64; 3]) {
        self.op.set_force(force);
    }
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Bytes per pore node: three lattices, φ, ρ_n, ρ_w, φ_s, the table and the node list.
    pub fn bytes_per_node(&self) -> f64 {
        let n = self.lattice.len() as f64;
        let rb = std::mem::size_of::<T>();
        ((Q + 14) * rb * self.lattice.stride) as f64 / n + (4 * rb) as f64 + (self.lattice.table.bytes() + 4 * self.lattice.len()) as f64 / n
    }

    /// Advance one step; return the step's sums when `measure`.
    pub fn step(&mut self, measure: bool) -> Option<PhaseSums> {
        self.densities_pass();
        self.collide_pass(measure)
    }

    /// The arrays a halo exchange moves: the momentum and the two mass lattices, and φ.
    pub(crate) fn halo_arrays(&mut self) -> (&mut [T], &mut [T], &mut [T], &mut [T]) {
        (&mut self.f, &mut self.a, &mut self.b, &mut self.phi)
    }

    /// Pass 1 of a step: each node's densities and φ from its incoming mass populations.
    pub(crate) fn densities_pass(&mut self) {
        let odd = self.step % 2 == 1;
        let n = self.lattice.len();
        let isa = self.isa;
        let nchunks = n.div_ceil(CHUNK);
        // Pass 1: densities and φ from the incoming mass populations.
        {
            let (a, b) = (&self.a, &self.b);
            let lat = &self.lattice;
            let phi = SharedMut(self.phi.as_mut_ptr());
            let (rn, rw) = (SharedMut(self.rho_n.as_mut_ptr()), SharedMut(self.rho_w.as_mut_ptr()));
            (0..nchunks).into_par_iter().for_each(|c| {
                let (phi, rn, rw) = (phi, rn, rw);
                let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                // SAFETY: chunks are disjoint, so each writes its own entries of φ, ρ_n, ρ_w
                // (length N); the reads are slots of the table (below 7·S).
                unsafe { isa_densities(isa, lat, a.as_ptr(), b.as_ptr(), phi.0, rn.0, rw.0, odd, lo, hi) }
            });
        }
    }

    /// Pass 2 of a step (after [`densities_pass`](Self::densities_pass) and, on a subdomain,
    /// the φ halo): gradient, collisions, mass populations; the step count advances.
    pub(crate) fn collide_pass(&mut self, measure: bool) -> Option<PhaseSums> {
        let odd = self.step % 2 == 1;
        let n = self.lattice.len();
        let isa = self.isa;
        let nchunks = n.div_ceil(CHUNK);
        let ctx = Ctx {
            lat: &self.lattice,
            op: &self.op,
            f: SharedMut(self.f.as_mut_ptr()),
            a: SharedMut(self.a.as_mut_ptr()),
            b: SharedMut(self.b.as_mut_ptr()),
            phi: &self.phi,
            rho_n: &self.rho_n,
            rho_w: &self.rho_w,
            phis: &self.phi_solid,
            odd,
        };
        let chunk = |c: usize| -> PhaseSums {
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            // SAFETY: node k writes only the slots it read (AA), which no other node touches in
            // this pass; chunks are disjoint.
            unsafe { isa_collide(isa, &ctx, lo, hi, measure) }
        };
        self.step += 1;
        if measure {
            let parts: Vec<PhaseSums> = (0..nchunks).into_par_iter().map(chunk).collect();
            let mut t = PhaseSums { finite: true, ..Default::default() };
            for p in &parts {
                t.add(p);
            }
            Some(t)
        } else {
            (0..nchunks).into_par_iter().for_each(|c| {
                chunk(c);
            });
            None
        }
    }

    /// The state a checkpoint needs (the three lattices' populations; φ and the densities are
    /// recomputed from them at the next step), in a fixed order.
    pub fn state(&self) -> Vec<T> {
        let mut v = Vec::with_capacity(self.f.len() + self.a.len() + self.b.len());
        v.extend_from_slice(&self.f);
        v.extend_from_slice(&self.a);
        v.extend_from_slice(&self.b);
        v
    }
    /// Length of [`ColorSolver::state`].
    pub fn state_len(&self) -> usize {
        self.f.len() + self.a.len() + self.b.len()
    }
    /// Continue from a saved [`ColorSolver::state`] at `step`.
    pub fn restore(&mut self, step: u64, state: &[T]) -> Result<()> {
        if state.len() != self.state_len() {
            fail!(Parameter, "state of {} values for a solver of {}", state.len(), self.state_len());
        }
        let (nf, na) = (self.f.len(), self.a.len());
        self.f.copy_from_slice(&state[..nf]);
        self.a.copy_from_slice(&state[nf..nf + na]);
        self.b.copy_from_slice(&state[nf + na..]);
        self.step = step;
        Ok(())
    }

    /// Total mass of each fluid, Σρ_n and Σρ_w over the owned nodes' slots (any step:
    /// order-free; a subdomain's ghost columns are left out).
    pub fn masses(&self) -> (f64, f64) {
        let (n, st) = (self.lattice.len(), self.lattice.stride);
        let sum = |v: &[T]| v.par_chunks(st).map(|d| d[..n].iter().map(|x| x.f64()).sum::<f64>()).sum::<f64>();
        (sum(&self.a), sum(&self.b))
    }

    /// φ, pressure and velocity (half-force) per node, from the populations as they stand.
    pub fn fields(&self) -> PhaseFields {
        let odd = self.step % 2 == 1;
        let lat = &self.lattice;
        let force = self.op.params.force;
        let v: Vec<(f32, f32, [f32; 3])> = (0..lat.len())
            .into_par_iter()
            .map(|k| {
                let (mut sn, mut sw) = (0.0, 0.0);
                for q in 0..7 {
                    let s = read_slot(lat, odd, q, k);
                    sn += self.a[s].f64();
                    sw += self.b[s].f64();
                }
                let mut rho = 1.0;
                let mut j = [0.5 * force[0], 0.5 * force[1], 0.5 * force[2]];
                for i in 0..Q {
                    let g = self.f[read_slot(lat, odd, i, k)].f64();
                    rho += g;
                    for ax in 0..3 {
                        j[ax] += g * E[i][ax] as f64;
                    }
                }
                let phi = phase(sn, sw);
                (phi as f32, (rho / 3.0) as f32, [(j[0] / rho) as f32, (j[1] / rho) as f32, (j[2] / rho) as f32])
            })
            .collect();
        let mut out = PhaseFields { phi: Vec::with_capacity(v.len()), pressure: Vec::with_capacity(v.len()), velocity: Vec::with_capacity(v.len()) };
        for (p, pr, u) in v {
            out.phi.push(p);
            out.pressure.push(pr);
            out.velocity.push(u);
        }
        out
    }
}

/// The slot that population i of node k is read from at a step of parity `odd` (AA: even steps
/// read in place, odd steps through the table).
#[inline(always)]
fn read_slot(lattice: &SparseLattice, odd: bool, i: usize, k: usize) -> usize {
    if i == 0 {
        k
    } else if odd {
        lattice.table.slot(OPP[i], k) as usize
    } else {
        i * lattice.stride + k
    }
}

/// The slot that node k writes its post-collision population i to.
#[inline(always)]
fn write_slot(lattice: &SparseLattice, odd: bool, i: usize, k: usize) -> usize {
    if i == 0 {
        k
    } else if odd {
        lattice.table.slot(i, k) as usize
    } else {
        OPP[i] * lattice.stride + k
    }
}

/// What pass 2 reads and writes.
struct Ctx<'a, T: Real> {
    lat: &'a SparseLattice,
    op: &'a ColorCollision<T>,
    f: SharedMut<T>,
    a: SharedMut<T>,
    b: SharedMut<T>,
    phi: &'a [T],
    rho_n: &'a [T],
    rho_w: &'a [T],
    phis: &'a [T],
    odd: bool,
}

/// Expand a batch's split rows into slots for a gather and a scatter, on an odd step (the even
/// step reads and writes in place), where the instruction set does not move them in place
/// ([`LaneIo::SPLIT_IN_PLACE`]): each expanded once, serving the load of f_opp(j) and the stores
/// of f_j, a_j and b_j that share its row. Explicit rows are read from the table itself, and the
/// other rows of `slots` keep what an earlier batch left there, unread: one buffer per chunk,
/// not one zeroed per batch (a 1 152 B memset, whose call also spilled the kernel's registers).
///
/// # Safety
/// `k / LANES` is a full batch of `t` and `d` its descriptors; the instruction set of `IO` is
/// enabled (as for [`LaneIo::split_slots`]).
#[inline(always)]
unsafe fn expand_split_rows<IO: LaneIo>(slots: &mut [[u32; LANES]; Q - 1], t: &Table, st: usize, splits: u32, d: *const u32, k: usize) {
    if IO::SPLIT_IN_PLACE {
        return;
    }
    let mut m = splits;
    while m != 0 {
        let r = m.trailing_zeros() as usize;
        m &= m - 1;
        // Row j's bounce-back lanes: the node's own slot of direction opp(j).
        // SAFETY: r < 18 (a bit of the batch's split mask), so `d.add(r)` is one of the batch's
        // descriptors, and a split row's descriptor indexes `t.split`; the caller's contract
        // enables IO's instruction set for `split_slots`.
        slots[r] = IO::split_slots(t.split.get_unchecked(*d.add(r) as usize), (OPP[r + 1] * st + k) as u32);
    }
}

/// The slots of row r of a batch on an odd step, for a row that is neither a run nor a split
/// row moved in place.
///
/// # Safety
/// As [`expand_split_rows`], which filled `slots` for this batch; row r is not a run (its
/// descriptor would be a slot, not an index of `t.explicit`), nor a split row when
/// [`LaneIo::SPLIT_IN_PLACE`].
#[inline(always)]
unsafe fn row_slots<IO: LaneIo>(t: &Table, splits: u32, d: *const u32, slots: &[[u32; LANES]; Q - 1], r: usize) -> *const u32 {
    debug_assert!(!(IO::SPLIT_IN_PLACE && splits >> r & 1 != 0));
    if !IO::SPLIT_IN_PLACE && splits >> r & 1 != 0 {
        slots[r].as_ptr()
    } else {
        // SAFETY: the row is neither a run nor a split row (the contract), so it is explicit and
        // its descriptor indexes one of `t.explicit`'s 16-slot rows.
        t.explicit.as_ptr().add(*d.add(r) as usize * LANES)
    }
}

/// Load the incoming row of direction i of the batch at node k (see [`read_slot`]) in pass 1,
/// which only reads `p`: a split row loads whole windows.
///
/// # Safety
/// `k..k + LANES` are nodes of a full batch of `t`; `p` holds at least as many slots as the
/// table addresses for direction i (whole windows of split rows included: every array has all
/// its directions' strides); no thread writes `p` meanwhile.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn load_row<T: Real, IO: LaneIo>(p: *const T, st: usize, t: &Table, (runs, splits): (u32, u32), d: *const u32, odd: bool, i: usize, k: usize, out: &mut [T; LANES]) {
    let src = if i == 0 {
        p.add(k)
    } else if !odd {
        p.add(i * st + k)
    } else {
        let r = OPP[i] - 1;
        if runs >> r & 1 == 0 {
            let e = *d.add(r) as usize;
            if splits >> r & 1 != 0 {
                // Row OPP[i]'s bounce-back lanes read the node's own slot of direction i.
                IO::load_split(p, t.split.get_unchecked(e), p.add(i * st + k), out);
            } else {
                IO::gather(p, t.explicit.as_ptr().add(e * LANES), out);
            }
            return;
        }
        p.add(*d.add(r) as usize)
    };
    for l in 0..LANES {
        out[l] = *src.add(l);
    }
}

/// Load row i in pass 2: explicit rows by their slots, split rows too unless the instruction
/// set moves them in place ([`LaneIo::SPLIT_IN_PLACE`]; else [`expand_split_rows`]).
///
/// # Safety
/// As [`load_row`], but `p` may be written meanwhile (only the row's own slots are read); on an
/// odd step, [`expand_split_rows`] filled `slots` for this batch.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn load_row_at<T: Real, IO: LaneIo>(p: *const T, st: usize, t: &Table, (runs, splits): (u32, u32), d: *const u32, slots: &[[u32; LANES]; Q - 1], odd: bool, i: usize, k: usize, out: &mut [T; LANES]) {
    let src = if i == 0 {
        p.add(k)
    } else if !odd {
        p.add(i * st + k)
    } else {
        let r = OPP[i] - 1;
        if runs >> r & 1 == 0 {
            if IO::SPLIT_IN_PLACE && splits >> r & 1 != 0 {
                IO::load_split_exact(p, t.split.get_unchecked(*d.add(r) as usize), p.add(i * st + k), out);
            } else {
                // SAFETY: row r is not a run (checked above) nor an in-place split row, and
                // `slots` was filled for this batch (this function's contract).
                IO::gather(p, row_slots::<IO>(t, splits, d, slots, r), out);
            }
            return;
        }
        p.add(*d.add(r) as usize)
    };
    for l in 0..LANES {
        out[l] = *src.add(l);
    }
}

/// Store the outgoing row of direction i of the batch at node k (see [`write_slot`]).
///
/// # Safety
/// As [`load_row_at`], for writing.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn store_row<T: Real, IO: LaneIo>(p: *mut T, st: usize, t: &Table, (runs, splits): (u32, u32), d: *const u32, slots: &[[u32; LANES]; Q - 1], odd: bool, i: usize, k: usize, v: &[T; LANES]) {
    let dst = if i == 0 {
        p.add(k)
    } else if !odd {
        p.add(OPP[i] * st + k)
    } else {
        let r = i - 1;
        if runs >> r & 1 == 0 {
            if IO::SPLIT_IN_PLACE && splits >> r & 1 != 0 {
                // Row i's bounce-back lanes: the node's own slot of direction opp(i).
                IO::store_split(p, t.split.get_unchecked(*d.add(r) as usize), p.add(OPP[i] * st + k), v);
            } else {
                // SAFETY: as in `load_row_at`: an explicit row, or a split row expanded for
                // this batch.
                IO::scatter(p, row_slots::<IO>(t, splits, d, slots, r), v);
            }
            return;
        }
        p.add(*d.add(r) as usize)
    };
    for l in 0..LANES {
        *dst.add(l) = v[l];
    }
}

/// Pass 1 over nodes `lo..hi`: ρ_n, ρ_w and φ.
///
/// # Safety
/// `phi`, `rn`, `rw` are valid for N entries, of which this call alone writes `lo..hi`; `a` and
/// `b` hold 7·S slots.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn densities<T: Real, IO: LaneIo>(lat: &SparseLattice, a: *const T, b: *const T, phi: *mut T, rn: *mut T, rw: *mut T, odd: bool, lo: usize, hi: usize) {
    let (st, t) = (lat.stride, &lat.table);
    let mut k = lo;
    let (mut ra, mut rb) = ([T::zero(); LANES], [T::zero(); LANES]);
    let nb = t.runs.len();
    while k + LANES <= hi {
        if odd && k / LANES + AHEAD < nb {
            // SAFETY: batch k / LANES + AHEAD exists (checked above).
            prefetch_mass_rows(t, st, a, b, k + AHEAD * LANES);
        }
        let (runs, d) = t.batch(k / LANES);
        let rows = (runs, t.splits(k / LANES));
        let (mut sn, mut sw) = ([T::zero(); LANES], [T::zero(); LANES]);
        for q in 0..7 {
            // Pass 2 writes the mass lattices, this pass only reads them.
            load_row::<T, IO>(a, st, t, rows, d, odd, q, k, &mut ra);
            load_row::<T, IO>(b, st, t, rows, d, odd, q, k, &mut rb);
            for l in 0..LANES {
                sn[l] = sn[l] + ra[l];
                sw[l] = sw[l] + rb[l];
            }
        }
        for l in 0..LANES {
            *rn.add(k + l) = sn[l];
            *rw.add(k + l) = sw[l];
            *phi.add(k + l) = phase(sn[l], sw[l]);
        }
        k += LANES;
    }
    for k in k..hi {
        let (mut sn, mut sw) = (T::zero(), T::zero());
        for q in 0..7 {
            let s = read_slot(lat, odd, q, k);
            sn = sn + *a.add(s);
            sw = sw + *b.add(s);
        }
        *rn.add(k) = sn;
        *rw.add(k) = sw;
        *phi.add(k) = phase(sn, sw);
    }
}

/// Prefetch the line at `p` into L1. The address is formed by wrapping arithmetic and may lie
/// past an array's end (the last, partial batch): a prefetch never faults.
#[inline(always)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE is part of x86_64; a prefetch reads nothing the program sees and never faults,
    // whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Prefetch 16 lanes from `p`: one line in f32, two in f64.
#[inline(always)]
fn prefetch_lanes<T>(p: *const T) {
    prefetch(p);
    if std::mem::size_of::<T>() > 4 {
        prefetch(p.wrapping_add(LANES / 2));
    }
}

/// The first and last slot of row r of a batch on an odd step (a run's, a split row's first
/// and last piece windows, an explicit row's first and last slot): the lines to prefetch.
///
/// # Safety
/// `runs`, `splits` and `d` are a batch's masks and descriptors, r < 18.
#[inline(always)]
unsafe fn row_span(t: &Table, runs: u32, splits: u32, d: *const u32, r: usize) -> (usize, usize) {
    // SAFETY: r < 18 indexes the batch's descriptors; a run row's descriptor is a slot, a split
    // row's an index of `t.split`, an explicit row's an index of `t.explicit`'s 16-slot rows
    // (the last, partial batch has explicit rows only).
    let e = *d.add(r) as usize;
    if runs >> r & 1 != 0 {
        (e, e + LANES - 1)
    } else if splits >> r & 1 != 0 {
        let sp = t.split.get_unchecked(e);
        (sp.base[0] as usize, sp.base[2] as usize + LANES - 1)
    } else {
        let row = t.explicit.as_ptr().add(e * LANES);
        (*row as usize, *row.add(LANES - 1) as usize)
    }
}

/// Prefetch the mass populations that pass 1 reads at the batch of node `k` on an odd step:
/// rows 1–6 through the table (first and last line of each, and the node's own line of a row
/// that is not a run, which its bounce-back lanes read), some twenty streams the hardware does
/// not follow.
///
/// # Safety
/// `k / LANES` is a batch of `t`.
#[inline(always)]
unsafe fn prefetch_mass_rows<T: Real>(t: &Table, st: usize, a: *const T, b: *const T, k: usize) {
    // SAFETY: batch k / LANES exists (the contract).
    let (runs, d) = t.batch(k / LANES);
    let splits = t.splits(k / LANES);
    for r in 0..6 {
        // SAFETY: the batch's masks and descriptors, r < 18.
        let (first, last) = row_span(t, runs, splits, d, r);
        for p in [a, b] {
            prefetch(p.wrapping_add(first));
            prefetch(p.wrapping_add(last));
            if runs >> r & 1 == 0 {
                prefetch_lanes(p.wrapping_add(OPP[r + 1] * st + k));
            }
        }
    }
}

/// Add direction j's term 3 w_j e_j φ(x + e_j) of the colour gradient, for a batch of
/// neighbour values `pn`.
#[inline(always)]
fn gradient_row<T: Real>(cg: &mut [[T; LANES]; 3], j: usize, pn: &[T; LANES]) {
    let w = T::c(3.0) * T::c(W[j]);
    for ax in 0..3 {
        let we = match E[j][ax] {
            1 => w,
            -1 => -w,
            _ => continue,
        };
        for l in 0..LANES {
            cg[ax][l] = we.mul_add(pn[l], cg[ax][l]);
        }
    }
}

/// Add one node's contribution to the step sums.
#[inline(always)]
fn accumulate<T: Real>(s: &mut PhaseSums, phi: T, rho_n: T, rho_w: T, rho: T, u: [T; 3]) {
    let p = phi.f64();
    let (sn, sw) = (0.5 * (1.0 + p), 0.5 * (1.0 - p));
    let r = rho.f64();
    let u = [u[0].f64(), u[1].f64(), u[2].f64()];
    s.mass_n += rho_n.f64();
    s.mass_w += rho_w.f64();
    s.volume_n += sn;
    for ax in 0..3 {
        s.flux_n[ax] += sn * u[ax];
        s.flux_w[ax] += sw * u[ax];
        s.momentum[ax] += r * u[ax];
    }
    let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    if !u2.is_finite() || !r.is_finite() || !p.is_finite() || !rho_n.f64().is_finite() || !rho_w.f64().is_finite() {
        s.finite = false;
    } else if u2 > s.max_u2 {
        s.max_u2 = u2;
    }
}

/// φ from the two densities, clamped to [−1, 1] (a density dipping below zero would otherwise
/// push it outside); NaN stays NaN, so divergence is seen.
#[inline(always)]
fn phase<T: Real>(sn: T, sw: T) -> T {
    let tot = sn + sw;
    if tot > T::zero() {
        ((sn - sw) / tot).max(-T::one()).min(T::one())
    } else if tot.is_nan() {
        tot
    } else {
        T::zero()
    }
}

/// Batches ahead that pass 2 prefetches: it walks some sixty streams (three lattices, φ, ρ_n,
/// ρ_w, φ_s, the table), more than the hardware prefetchers follow.
const AHEAD: usize = 6;

/// Prefetch what pass 2 will touch at the batch of node `k`: its per-node values, and every row
/// of the three lattices (in place on even steps; on odd ones through the table, the first and
/// last line of each row, and the node's own line of each row that is not a run, which its
/// bounce-back lanes read and write), and φ at the neighbours of the directions with e_z = +1,
/// a plane ahead: the leading edge of the gradient's reads.
///
/// # Safety
/// `k / LANES` is a batch of the table.
#[inline(always)]
unsafe fn prefetch_batch<T: Real>(cx: &Ctx<T>, k: usize) {
    // Addresses by wrapping arithmetic: a prefetch may point past an array's end (the last,
    // partial batch), which `add` would make undefined.
    let (pf, line) = (prefetch::<T>, prefetch_lanes::<T>);
    line(cx.phi.as_ptr().wrapping_add(k));
    line(cx.rho_n.as_ptr().wrapping_add(k));
    line(cx.rho_w.as_ptr().wrapping_add(k));
    line(cx.phis.as_ptr().wrapping_add(k));
    let (st, t) = (cx.lat.stride, &cx.lat.table);
    let (f, a, b) = (cx.f.0 as *const T, cx.a.0 as *const T, cx.b.0 as *const T);
    if !cx.odd {
        for i in 0..Q {
            line(f.wrapping_add(i * st + k));
        }
        for q in 0..7 {
            line(a.wrapping_add(q * st + k));
            line(b.wrapping_add(q * st + k));
        }
        return;
    }
    line(f.wrapping_add(k));
    line(a.wrapping_add(k));
    line(b.wrapping_add(k));
    // SAFETY: batch k / LANES exists (the contract).
    let (runs, d) = t.batch(k / LANES);
    let splits = t.splits(k / LANES);
    for r in 0..Q - 1 {
        // SAFETY: the batch's masks and descriptors, r < 18.
        let (first, last) = row_span(t, runs, splits, d, r);
        pf(f.wrapping_add(first));
        pf(f.wrapping_add(last));
        if E[r + 1][2] == 1 && first >= (r + 1) * st && last < (r + 2) * st {
            // The gradient's neighbours one plane ahead: the leading edge of the φ reads.
            let m = cx.phi.as_ptr().wrapping_sub((r + 1) * st);
            pf(m.wrapping_add(first));
            pf(m.wrapping_add(last));
        }
        if runs >> r & 1 == 0 {
            // A row that is not a run may have bounce-back lanes, which read the node's own slot.
            line(f.wrapping_add(OPP[r + 1] * st + k));
        }
    }
    // The mass lattices' rows 1–6, as pass 1 prefetches them.
    // SAFETY: batch k / LANES exists (the contract).
    prefetch_mass_rows(t, st, a, b, k);
}

/// Pass 2 over nodes `lo..hi`: batches of [`LANES`] nodes, then the partial batch node by node.
///
/// # Safety
/// No other call touches nodes `lo..hi` in this pass; the context's arrays have the lattice's
/// lengths.
#[inline(always)]
unsafe fn collide_chunk<T: Real, IO: LaneIo>(cx: &Ctx<T>, lo: usize, hi: usize, measure: bool) -> PhaseSums {
    let (lat, op, odd) = (cx.lat, cx.op, cx.odd);
    let (st, t) = (lat.stride, &lat.table);
    let mut s = PhaseSums { finite: true, ..Default::default() };
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut slots = [[0u32; LANES]; Q - 1];
    let mut k = lo;
    let nb = t.runs.len();
    while k + LANES <= hi {
        if k / LANES + AHEAD < nb {
            prefetch_batch(cx, k + AHEAD * LANES);
        }
        let (runs, d) = t.batch(k / LANES);
        let splits = t.splits(k / LANES);
        if odd {
            // SAFETY: a full batch with its descriptors `d`; this kernel is compiled with IO's
            // instruction set enabled.
            expand_split_rows::<IO>(&mut slots, t, st, splits, d, k);
        }
        for i in 0..Q {
            load_row_at::<T, IO>(cx.f.0, st, t, (runs, splits), d, &slots, odd, i, k, &mut g[i]);
        }
        // Colour gradient: a run row is all streaming (consecutive neighbours) or all
        // bounce-back; an explicit row is decoded lane by lane.
        let mut cg = [[T::zero(); LANES]; 3];
        let mut pn = [T::zero(); LANES];
        for j in 1..Q {
            let r = j - 1;
            let lo_s = j * st;
            if runs >> r & 1 != 0 {
                let s0 = *d.add(r) as usize;
                if s0 >= lo_s && s0 < lo_s + st {
                    let m0 = s0 - lo_s;
                    pn.copy_from_slice(&cx.phi[m0..m0 + LANES]);
                } else {
                    pn.copy_from_slice(&cx.phis[k..k + LANES]);
                }
            } else {
                let e = *d.add(r) as usize;
                let walls: &[T; LANES] = cx.phis[k..k + LANES].try_into().unwrap();
                if splits >> r & 1 != 0 {
                    // A streaming lane's slot j·S + m reads φ[m] (pass 1 wrote φ; this pass only
                    // reads it), a bounce-back lane the wall's φ_s.
                    IO::load_split(cx.phi.as_ptr().wrapping_sub(lo_s), t.split.get_unchecked(e), walls.as_ptr(), &mut pn);
                } else {
                    IO::gather_offset_or(cx.phi.as_ptr(), t.explicit.as_ptr().add(e * LANES), lo_s as u32, cx.phi.len() as u32, walls, &mut pn);
                }
            }
            gradient_row(&mut cg, j, &pn);
        }
        let phi: &[T; LANES] = cx.phi[k..k + LANES].try_into().unwrap();
        let (mut rho, mut u) = ([T::zero(); LANES], [[T::zero(); LANES]; 3]);
        let (mut ma, mut mb) = ([[T::zero(); LANES]; 7], [[T::zero(); LANES]; 7]);
        let rn: &[T; LANES] = cx.rho_n[k..k + LANES].try_into().unwrap();
        let rw: &[T; LANES] = cx.rho_w[k..k + LANES].try_into().unwrap();
        op.collide_batch(&mut g, phi, &cg, rn, rw, &mut rho, &mut u, &mut ma, &mut mb);
        for i in 0..Q {
            store_row::<T, IO>(cx.f.0, st, t, (runs, splits), d, &slots, odd, i, k, &g[i]);
        }
        for q in 0..7 {
            store_row::<T, IO>(cx.a.0, st, t, (runs, splits), d, &slots, odd, q, k, &ma[q]);
            store_row::<T, IO>(cx.b.0, st, t, (runs, splits), d, &slots, odd, q, k, &mb[q]);
        }
        if measure {
            for l in 0..LANES {
                accumulate(&mut s, phi[l], cx.rho_n[k + l], cx.rho_w[k + l], rho[l], [u[0][l], u[1][l], u[2][l]]);
            }
        }
        k += LANES;
    }
    // The last, partial batch by the batch arithmetic, its slots looked up lane by lane and
    // the missing lanes at rest, not stored: a node's result must not depend on whether it
    // falls in a full batch, so that every cut of the lattice among ranks gives the same bits.
    if k < hi {
        let valid = hi - k;
        let mut g: Batch<T> = [[T::zero(); LANES]; Q];
        for i in 0..Q {
            for l in 0..valid {
                g[i][l] = *cx.f.0.add(read_slot(lat, odd, i, k + l));
            }
        }
        let mut cg = [[T::zero(); LANES]; 3];
        let mut pn = [T::zero(); LANES];
        for j in 1..Q {
            for l in 0..valid {
                let sl = t.slot(j, k + l) as usize;
                pn[l] = if sl / st == j { cx.phi[sl - j * st] } else { cx.phis[k + l] };
            }
            gradient_row(&mut cg, j, &pn);
        }
        let lanes = |v: &[T]| {
            let mut out = [T::zero(); LANES];
            out[..valid].copy_from_slice(&v[k..hi]);
            out
        };
        let (phi, rn, rw) = (lanes(cx.phi), lanes(cx.rho_n), lanes(cx.rho_w));
        let (mut rho, mut u) = ([T::zero(); LANES], [[T::zero(); LANES]; 3]);
        let (mut ma, mut mb) = ([[T::zero(); LANES]; 7], [[T::zero(); LANES]; 7]);
        op.collide_batch(&mut g, &phi, &cg, &rn, &rw, &mut rho, &mut u, &mut ma, &mut mb);
        for l in 0..valid {
            for i in 0..Q {
                *cx.f.0.add(write_slot(lat, odd, i, k + l)) = g[i][l];
            }
            for q in 0..7 {
                let w = write_slot(lat, odd, q, k + l);
                *cx.a.0.add(w) = ma[q][l];
                *cx.b.0.add(w) = mb[q][l];
            }
            if measure {
                accumulate(&mut s, phi[l], rn[l], rw[l], rho[l], [u[0][l], u[1][l], u[2][l]]);
            }
        }
    }
    s
}

macro_rules! color_isa_variant {
    ($dens:ident, $coll:ident, $feat:literal, $io:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $dens<T: Real>(lat: &SparseLattice, a: *const T, b: *const T, phi: *mut T, rn: *mut T, rw: *mut T, odd: bool, lo: usize, hi: usize) {
            densities::<T, $io>(lat, a, b, phi, rn, rw, odd, lo, hi)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $coll<T: Real>(cx: &Ctx<T>, lo: usize, hi: usize, measure: bool) -> PhaseSums {
            collide_chunk::<T, $io>(cx, lo, hi, measure)
        }
    };
}
color_isa_variant!(densities_avx2, collide_avx2, "avx2,fma", crate::lane_io::Avx2);
color_isa_variant!(densities_avx512, collide_avx512, "avx512f,avx2,fma", crate::lane_io::Avx512);

/// Pass 1 compiled for the instruction set `isa`.
///
/// # Safety
/// As [`densities`].
#[allow(clippy::too_many_arguments)]
unsafe fn isa_densities<T: Real>(isa: Isa, lat: &SparseLattice, a: *const T, b: *const T, phi: *mut T, rn: *mut T, rw: *mut T, odd: bool, lo: usize, hi: usize) {
    match isa {
        Isa::Generic => densities::<T, Portable>(lat, a, b, phi, rn, rw, odd, lo, hi),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => densities_avx2(lat, a, b, phi, rn, rw, odd, lo, hi),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => densities_avx512(lat, a, b, phi, rn, rw, odd, lo, hi),
    }
}

/// Pass 2 compiled for the instruction set `isa`.
///
/// # Safety
/// As [`collide_chunk`].
unsafe fn isa_collide<T: Real>(isa: Isa, cx: &Ctx<T>, lo: usize, hi: usize, measure: bool) -> PhaseSums {
    match isa {
        Isa::Generic => collide_chunk::<T, Portable>(cx, lo, hi, measure),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => collide_avx2(cx, lo, hi, measure),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => collide_avx512(cx, lo, hi, measure),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    /// Both steps of the colour model, with walls, a solid block, a wetting wall and a drop:
    /// every raw-pointer path of the solver (the shared population and φ arrays, the table-driven
    /// odd step) on a box small enough for Miri, and each fluid's mass conserved to round-off.
    #[test]
    fn a_few_steps_on_a_walled_box_conserve_each_fluid() {
        let shape = (5, 4, 6);
        let fluid = Array3::from_shape_fn(shape, |(z, y, x)| !(z == 2 && y == 1 && (2..4).contains(&x)));
        let nw = Array3::from_shape_fn(shape, |(z, _, x)| z >= 3 && x < 3);
        let p = ColorParams { force: [1e-5, 0.0, 0.0], ..Default::default() };
        let mut s = ColorSolver::<f64>::new(fluid.view(), nw.view(), [true, true, false], &Wetting::Uniform(0.3), p).unwrap();
        // Rows of in-place batches start a cache line (`Cells`).
        for v in [&s.f, &s.a, &s.b, &s.phi, &s.rho_n, &s.rho_w, &s.phi_solid] {
            assert_eq!(v.as_ptr() as usize % 64, 0);
        }
        assert_eq!(s.lattice.stride % LANES, 0);
        let (n0, w0) = s.masses();
        let mut sums = None;
        for k in 0..if cfg!(miri) { 2 } else { 20 } {
            sums = s.step(k % 2 == 1);
        }
        let (n1, w1) = s.masses();
        assert!(((n1 - n0) / n0).abs() < 1e-12 && ((w1 - w0) / w0).abs() < 1e-12, "{n0} → {n1}, {w0} → {w1}");
        assert!(sums.is_some());
        assert!(s.fields().phi.iter().all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-6));
    }

    /// The portable kernels and every instruction set this machine has give the same bits over
    /// even and odd steps on a pack whose batches hold runs, split rows and explicit rows: the
    /// vector paths (gathers, masked moves of split rows) move exactly what the lane loop moves.
    #[test]
    #[cfg_attr(miri, ignore)]
    fn every_instruction_set_gives_the_same_bits() {
        fn run<T: Real>(isa: Isa) -> (Vec<T>, Vec<T>, Vec<T>) {
            let n = 20;
            let centres = [[4.0, 5.0, 6.0], [14.0, 12.0, 9.0], [8.0, 15.0, 16.0], [16.0, 3.0, 15.0]];
            let fluid = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
                centres.iter().all(|c| (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) + (z as f64 - c[2]).powi(2) > 16.0)
            });
            let nw = Array3::from_shape_fn((n, n, n), |(z, y, _)| z > 6 && z < 14 && y < 12);
            let p = ColorParams { force: [2e-5, 1e-5, 0.0], ..Default::default() };
            let mut s = ColorSolver::<T>::new(fluid.view(), nw.view(), [true; 3], &Wetting::Uniform(0.4), p).unwrap();
            assert!(!s.lattice.table.split.is_empty(), "the pack has split rows");
            s.isa = isa;
            for k in 0..6 {
                s.step(k % 2 == 1);
            }
            (s.f.to_vec(), s.a.to_vec(), s.b.to_vec())
        }
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let mut isas = vec![Isa::Generic];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                isas.push(Isa::Avx2);
            }
            if Isa::detect() == Isa::Avx512 {
                isas.push(Isa::Avx512);
            }
        }
        let (f32_ref, f64_ref) = (run::<f32>(Isa::Generic), run::<f64>(Isa::Generic));
        let bits32 = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let bits64 = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for &isa in &isas[1..] {
            let (f, a, b) = run::<f32>(isa);
            assert!(bits32(&f) == bits32(&f32_ref.0) && bits32(&a) == bits32(&f32_ref.1) && bits32(&b) == bits32(&f32_ref.2), "f32, {isa:?}");
            let (f, a, b) = run::<f64>(isa);
            assert!(bits64(&f) == bits64(&f64_ref.0) && bits64(&a) == bits64(&f64_ref.1) && bits64(&b) == bits64(&f64_ref.2), "f64, {isa:?}");
        }
        eprintln!("compared {:?} against the portable kernels", &isas[1..]);
    }
}
