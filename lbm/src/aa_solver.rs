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

use super::collision::{Batch, Collide, Real, LANES};
use super::d3q19::{E, OPP, Q};
use super::interpolated_bounce_back::{self as ibb, CurvedLinks, Link};
use super::lane_io::{LaneIo, Portable, AVX512_MAX_SLOTS};
use super::sparse_lattice::{SparseLattice, Table};
use aligned_vec::{AVec, ConstAlign};
use rayon::prelude::*;
use std::ops::Range;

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

/// A population array's base pointer shared by the threads of one pass. Every solver of this
/// crate writes through it only at slots that a single node owns within the pass (the AA
/// pattern's disjointness; the dense layout's per-voxel slots), and parallel passes end before
/// the array is touched otherwise.
#[derive(Clone, Copy)]
pub(crate) struct SharedMut<T>(pub(crate) *mut T);
// SAFETY: the threads that receive the pointer write disjoint slots (see above), so moving it to
// another thread races on nothing.
unsafe impl<T> Send for SharedMut<T> {}
// SAFETY: as for Send: concurrent users read and write disjoint slots only.
unsafe impl<T> Sync for SharedMut<T> {}

/// The fields are private to the crate: the kernels write through the lattice's table into `f`
/// without bounds checks, so the two must stay as built (read them through the accessors).
pub struct AaSolver<T: Real> {
    pub(crate) lattice: SparseLattice,
    /// Zero-centred populations g = f − w, `f[i·S + n]` (S = `lattice.stride`).
    pub(crate) f: Cells<T>,
    /// Steps done (always even between calls).
    pub(crate) step: u64,
    /// Links with interpolated bounce-back; `None`: every wall halfway.
    pub(crate) curved: Option<CurvedLinks>,
}

impl<T: Real> AaSolver<T> {
    /// A solver at rest (ρ = 1, u = 0).
    pub fn new(lattice: SparseLattice) -> Self {
        // These kernels read explicit rows only; split rows are the colour model's.
        assert!(lattice.table.splits.is_empty(), "a lattice with split rows (SparseLattice::into_split_rows) cannot run the single-phase kernels");
        let f = first_touch_zeros(Q * lattice.stride);
        AaSolver { lattice, f, step: 0, curved: None }
    }

    pub fn lattice(&self) -> &SparseLattice {
        &self.lattice
    }
    /// The populations (zero-centred, natural order after a step pair).
    pub fn populations(&self) -> &[T] {
        &self.f
    }
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Interpolated bounce-back on these links (built for this lattice by
    /// [`CurvedLinks::build`]); `None`: every wall halfway.
    pub fn set_curved(&mut self, curved: Option<CurvedLinks>) {
        self.curved = curved;
    }

    /// Advance two steps (one even, one odd); measure during the odd one when asked.
    pub fn step_pair<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool) -> Option<StepSums> {
        self.even_step(op, force);
        self.odd_step(op, force, measure)
    }

    /// The even AA step: local to each node (no neighbour is read), so a subdomain's halo is
    /// not needed until the odd step.
    pub fn even_step<C: Collide<T>>(&mut self, op: &C, force: [T; 3]) {
        self.even_nodes(op, force, 0..self.lattice.len());
    }

    /// The even step of the owned nodes `nodes` only (`nodes.start` a multiple of the batch
    /// width): a decomposed step splits it between boundary and interior nodes.
    pub fn even_nodes<C: Collide<T>>(&mut self, op: &C, force: [T; 3], nodes: Range<usize>) {
        let (start, n) = (nodes.start, nodes.end.min(self.lattice.len()));
        assert!(start % LANES == 0, "node ranges start at a batch");
        let stride = self.lattice.stride;
        let p = SharedMut(self.f.as_mut_ptr());
        let nchunks = n.saturating_sub(start).div_ceil(CHUNK);
        let isa = Isa::detect().for_slots(Q * stride);
        let curved = self.curved.as_ref().filter(|c| !c.is_empty());
        (0..nchunks).into_par_iter().for_each(|c| {
            // The whole Send wrapper moves in: a 2021 closure would otherwise capture only
            // its raw-pointer field, which is not Send.
            #[allow(clippy::redundant_locals)]
            let p = p;
            let (lo, hi) = (start + c * CHUNK, (start + (c + 1) * CHUNK).min(n));
            // SAFETY: chunks are disjoint and node k touches only slots (i, k).
            unsafe { isa.even(p.0, stride, lo, hi, op, &force, curved) }
        });
    }

    /// The odd AA step, through the table (after [`even_step`](Self::even_step)); the sums
    /// of the step's pre-collision moments when `measure`. The step count advances by two.
    pub fn odd_step<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool) -> Option<StepSums> {
        let s = self.odd_nodes(op, force, measure, 0..self.lattice.len());
        self.step += 2;
        s
    }

    /// The odd step of the owned nodes `nodes` only (`nodes.start` a multiple of the batch
    /// width), not counted: [`count_step_pair`](Self::count_step_pair) counts the pair once every
    /// range has stepped.
    pub fn odd_nodes<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool, nodes: Range<usize>) -> Option<StepSums> {
        let (start, n) = (nodes.start, nodes.end.min(self.lattice.len()));
        assert!(start % LANES == 0, "node ranges start at a batch");
        let stride = self.lattice.stride;
        let p = SharedMut(self.f.as_mut_ptr());
        let nchunks = n.saturating_sub(start).div_ceil(CHUNK);
        let isa = Isa::detect().for_slots(Q * stride);
        let curved = self.curved.as_ref().filter(|c| !c.is_empty());
        let table = &self.lattice.table;
        let run_odd = |c: usize| -> StepSums {
            // The whole Send wrapper moves in: a 2021 closure would otherwise capture only
            // its raw-pointer field, which is not Send.
            #[allow(clippy::redundant_locals)]
            let p = p;
            let (lo, hi) = (start + c * CHUNK, (start + (c + 1) * CHUNK).min(n));
            // SAFETY: each slot node k touches is touched by no other node in this step.
            unsafe { isa.odd(p.0, table, lo, hi, op, &force, measure, curved) }
        };
        if measure {
            // Partial sums in chunk order, added sequentially: the same numbers on every run.
            let parts: Vec<StepSums> = (0..nchunks).into_par_iter().map(run_odd).collect();
            let mut t = StepSums { finite: true, ..Default::default() };
            for s in &parts {
                t.add(s);
            }
            Some(t)
        } else {
            (0..nchunks).into_par_iter().for_each(|c| {
                run_odd(c);
            });
            None
        }
    }

    /// Count a step pair run range by range ([`even_nodes`](Self::even_nodes),
    /// [`odd_nodes`](Self::odd_nodes)).
    pub fn count_step_pair(&mut self) {
        self.step += 2;
    }

    /// Density and velocity (half-force) per node, from the natural layout after an odd step.
    pub fn fields(&self, force: [f64; 3]) -> (Vec<f32>, Vec<[f32; 3]>) {
        let n = self.lattice.len();
        let st = self.lattice.stride;
        (0..n).into_par_iter().map(|k| node_fields(&self.f, st, k, force)).unzip()
    }

    /// The least and the largest node density (natural layout: between step pairs). Their
    /// spread is the flow's compressibility error: a Darcy or Forchheimer measurement assumes
    /// an incompressible fluid.
    pub fn density_range(&self) -> (f64, f64) {
        let st = self.lattice.stride;
        (0..self.lattice.len())
            .into_par_iter()
            .map(|k| {
                let r = 1.0 + (0..Q).map(|i| self.f[i * st + k].f64()).sum::<f64>();
                (r, r)
            })
            .reduce(|| (f64::INFINITY, f64::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// Add `dm` to every node's density through its rest population (which does not stream,
    /// so any step's layout holds it in slot (0, n)): puts back mass that interpolated links
    /// leaked, spread evenly.
    pub fn add_rest_mass(&mut self, dm: f64) {
        let n = self.lattice.len();
        let d = T::c(dm);
        self.f[..n].par_iter_mut().for_each(|g| *g = *g + d);
    }

    /// Total mass Σρ of the owned nodes (natural layout, any step: mass per slot is
    /// order-free; a subdomain's ghost columns are left out).
    pub fn mass(&self) -> f64 {
        let (n, st) = (self.lattice.len(), self.lattice.stride);
        n as f64 + self.f.par_chunks(st).map(|d| d[..n].iter().map(|v| v.f64()).sum::<f64>()).sum::<f64>()
    }
}

/// A per-node or population array aligned to a cache line. A row of a batch (16 lanes) then
/// starts a line whenever its first slot is a multiple of 16, as in-place rows are (strides are
/// multiples of 16): one line in f32, two in f64. The allocator's own alignment for large arrays
/// (16 B past a line, glibc) made every such row straddle two lines.
pub type Cells<T> = AVec<T, ConstAlign<64>>;

/// `n` zeros, aligned ([`Cells`]). Written, not allocated zeroed: the first touch of each page
/// is then a write, so the kernel maps a fresh page once instead of the shared zero page on the
/// first read and a copy (with a TLB flush on every core) on the first write.
pub fn first_touch_zeros<T: Real>(n: usize) -> Cells<T> {
    let mut v = Cells::<T>::with_capacity(64, n);
    huge_pages(v.as_ptr() as usize, n * std::mem::size_of::<T>());
    v.resize(n, T::zero());
    v
}

/// Ask the kernel to back `len` bytes at `addr` with transparent huge pages (2 MiB on x86-64),
/// before their first touch. Where THP is in `madvise` mode (the common default) large
/// anonymous arrays otherwise get 4 KiB pages, and the odd step's table-driven accesses, spread
/// over some forty arrays and bands, miss the TLB. Advisory: where it is refused or THP is off,
/// nothing changes.
fn huge_pages(addr: usize, len: usize) {
    const HUGE: usize = 2 << 20;
    if len < 2 * HUGE {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        // The whole pages inside the array: madvise needs a page-aligned start.
        let start = addr.next_multiple_of(4096);
        let end = addr + len;
        if end > start {
            // SAFETY: madvise with MADV_HUGEPAGE changes no memory contents and no mapping the
            // program sees; the range lies within this allocation (whole pages from its first
            // page boundary to its end's page), which is still owned and not yet touched.
            unsafe {
                libc::madvise(start as *mut libc::c_void, (end - start) / 4096 * 4096, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (addr, len);
}

/// ρ and the half-force velocity of the node in slot column `k` (natural layout, stride `st`).
pub(crate) fn node_fields<T: Real>(f: &[T], st: usize, k: usize, force: [f64; 3]) -> (f32, [f32; 3]) {
    let mut rho = 1.0f64;
    let mut j = [0.5 * force[0], 0.5 * force[1], 0.5 * force[2]];
    for i in 0..Q {
        let v = f[i * st + k].f64();
        rho += v;
        for a in 0..3 {
            j[a] += v * E[i][a] as f64;
        }
    }
    (rho as f32, [(j[0] / rho) as f32, (j[1] / rho) as f32, (j[2] / rho) as f32])
}

impl StepSums {
    /// Add another part's sums (mass and momentum summed, the largest |u|², finite if both are).
    pub fn add(&mut self, s: &StepSums) {
        self.mass += s.mass;
        for a in 0..3 {
            self.momentum[a] += s.momentum[a];
        }
        self.max_u2 = self.max_u2.max(s.max_u2);
        self.finite &= s.finite;
    }
}

/// Add one node's ρ and ρu to the sums.
#[inline(always)]
pub(crate) fn accumulate<T: Real>(s: &mut StepSums, rho: T, ju: [T; 3]) {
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

/// Even step over nodes `lo..hi`: batches of LANES nodes with contiguous loads and stores
/// (`n` here is the population stride).
#[inline(always)]
unsafe fn even_chunk<T: Real, C: Collide<T>>(p: *mut T, n: usize, lo: usize, hi: usize, op: &C, force: &[T; 3], curved: Option<&CurvedLinks>) {
    match curved {
        Some(c) => even_chunk_with::<T, C, true>(p, n, lo, hi, op, force, c),
        None => even_chunk_with::<T, C, false>(p, n, lo, hi, op, force, &NO_LINKS),
    }
}

/// No interpolated links: the kernels are compiled twice (`IBB`), so that scenes without them
/// run the plain loop (a run-time test per batch cost the empty box 5–10 %).
static NO_LINKS: CurvedLinks = CurvedLinks::empty();

#[inline(always)]
unsafe fn even_chunk_with<T: Real, C: Collide<T>, const IBB: bool>(p: *mut T, n: usize, lo: usize, hi: usize, op: &C, force: &[T; 3], curved: &CurvedLinks) {
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut rho = [T::zero(); LANES];
    let mut ju = [[T::zero(); LANES]; 3];
    let mut k = lo;
    while k + LANES <= hi {
        #[cfg(target_arch = "x86_64")]
        // Past the chunk too: the next chunk's first batches are as likely to come next.
        if k + (EVEN_AHEAD + 1) * LANES <= n {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let a = k + EVEN_AHEAD * LANES;
            for i in 0..Q {
                _mm_prefetch::<_MM_HINT_T0>(p.add(i * n + a) as *const i8);
                if std::mem::size_of::<T>() > 4 {
                    _mm_prefetch::<_MM_HINT_T0>(p.add(i * n + a + LANES / 2) as *const i8);
                }
            }
        }
        let links = if IBB { curved.batch(k / LANES) } else { &[][..] };
        collide_local_batch(p, n, k, op, force, links, &mut g, &mut rho, &mut ju);
        k += LANES;
    }
    if k < hi {
        let links = if IBB { curved.batch(k / LANES) } else { &[][..] };
        collide_tail_even(p, n, k, hi - k, op, force, links, &mut g, &mut rho, &mut ju);
    }
}

/// The even step of the lattice's last, partial batch (`valid` < [`LANES`] nodes from column
/// `v`) by the batch arithmetic, the missing lanes at rest and not stored: a node's result must
/// not depend on whether it falls in a full batch, so that every cut of the lattice among ranks
/// gives the same bits (the single-node `collide` rounds differently for MRT). Kept out of line:
/// a second copy of the collision inside the hot loop's function cost the empty box 4 % (its
/// arithmetic, without fused operations, rounds the same under any instruction set).
///
/// # Safety
/// As the full batches': `p` holds the populations of the lattice whose stride is `n`, and
/// `v..v + valid` are nodes of it that no other thread touches in this pass.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
// SAFETY: unsafe because it reads and writes through `p`; sound under the contract above,
// which `even_chunk_with` (its only caller) meets for the nodes past its last whole batch.
unsafe fn collide_tail_even<T: Real, C: Collide<T>>(p: *mut T, n: usize, v: usize, valid: usize, op: &C, force: &[T; 3], links: &[Link], g: &mut Batch<T>, rho: &mut [T; LANES], ju: &mut [[T; LANES]; 3]) {
    for i in 0..Q {
        for l in 0..LANES {
            g[i][l] = if l < valid { *p.add(i * n + v + l) } else { T::zero() };
        }
    }
    if !links.is_empty() {
        ibb::before_collision(g, links);
    }
    op.collide_batch(g, force, rho, ju);
    if !links.is_empty() {
        ibb::after_collision(g, links);
    }
    for i in 0..Q {
        for l in 0..valid {
            *p.add(OPP[i] * n + v + l) = g[i][l];
        }
    }
}

/// The even AA step for the 16 nodes in columns `v..v + LANES` (population stride `n`): read
/// slot (i, v), collide, write slot (opp i, v), with the batch's interpolated bounce-back `links`
/// (none in the dense layout). Shared by the sparse and the dense layouts.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn collide_local_batch<T: Real, C: Collide<T>>(
    p: *mut T,
    n: usize,
    v: usize,
    op: &C,
    force: &[T; 3],
    links: &[Link],
    g: &mut Batch<T>,
    rho: &mut [T; LANES],
    ju: &mut [[T; LANES]; 3],
) {
    for i in 0..Q {
        for l in 0..LANES {
            g[i][l] = *p.add(i * n + v + l);
        }
    }
    if !links.is_empty() {
        ibb::before_collision(g, links);
    }
    op.collide_batch(g, force, rho, ju);
    if !links.is_empty() {
        ibb::after_collision(g, links);
    }
    for i in 0..Q {
        for l in 0..LANES {
            *p.add(OPP[i] * n + v + l) = g[i][l];
        }
    }
}

/// The even AA step for the one node in column `v`, lane `lane` of its batch's `links`.
#[cfg(feature = "dense-reference")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn collide_local_node<T: Real, C: Collide<T>>(p: *mut T, n: usize, v: usize, op: &C, force: &[T; 3], links: &[Link], lane: usize) {
    let mut one = [T::zero(); Q];
    for i in 0..Q {
        one[i] = *p.add(i * n + v);
    }
    ibb::before_collision_node(&mut one, links, lane);
    op.collide(&mut one, force);
    ibb::after_collision_node(&mut one, links, lane);
    for i in 0..Q {
        *p.add(OPP[i] * n + v) = one[i];
    }
}

/// Batches ahead whose table descriptors, explicit rows and population lines are prefetched.
const TABLE_AHEAD: usize = 12;
const ROWS_AHEAD: usize = 8;
const SLOTS_AHEAD: usize = 4;
/// Batches ahead that the even step prefetches its 19 lines (it reads 19 streams).
const EVEN_AHEAD: usize = 8;

/// Software prefetch for the odd step: the table descriptors `TABLE_AHEAD` batches ahead, the
/// explicit rows `ROWS_AHEAD` ahead (their descriptors have arrived by then), and the first and
/// last line of every slot row `SLOTS_AHEAD` batches ahead. The odd step walks 37
/// population streams and the table at once, more than the hardware prefetchers follow, so
/// without this the loads wait on memory (the 256³ box's odd step went from 94 to 138 MLUPS).
#[inline(always)]
unsafe fn prefetch_odd<T>(p: *const T, t: &Table, k: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let ahead = k + TABLE_AHEAD * LANES;
        // Bounded by the table, not the chunk, so a chunk's last batches prefetch too.
        let nb = t.runs.len();
        if ahead / LANES < nb {
            let d = t.desc.as_ptr().add(ahead / LANES * (Q - 1));
            _mm_prefetch::<_MM_HINT_T0>(d as *const i8);
            _mm_prefetch::<_MM_HINT_T0>(d.add(Q - 2) as *const i8);
        }
        let e = k + ROWS_AHEAD * LANES;
        if e / LANES < nb {
            let (runs, d) = t.batch(e / LANES);
            for r in 0..Q - 1 {
                if runs >> r & 1 == 0 {
                    _mm_prefetch::<_MM_HINT_T0>(t.explicit.as_ptr().add(*d.add(r) as usize * LANES) as *const i8);
                }
            }
        }
        let a = k + SLOTS_AHEAD * LANES;
        if a / LANES < nb {
            let (runs, d) = t.batch(a / LANES);
            for r in 0..Q - 1 {
                let (first, last) = if runs >> r & 1 != 0 {
                    (*d.add(r), *d.add(r) + LANES as u32 - 1)
                } else {
                    let row = t.explicit.as_ptr().add(*d.add(r) as usize * LANES);
                    (*row, *row.add(LANES - 1))
                };
                _mm_prefetch::<_MM_HINT_T0>(p.add(first as usize) as *const i8);
                _mm_prefetch::<_MM_HINT_T0>(p.add(last as usize) as *const i8);
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, t, k);
}

/// Odd step over nodes `lo..hi`: gather through the table, collide in batches, scatter back.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn odd_chunk<T: Real, C: Collide<T>, IO: LaneIo>(
    p: *mut T,
    t: &Table,
    lo: usize,
    hi: usize,
    op: &C,
    force: &[T; 3],
    measure: bool,
    curved: Option<&CurvedLinks>,
) -> StepSums {
    match curved {
        Some(c) => odd_chunk_with::<T, C, IO, true>(p, t, lo, hi, op, force, measure, c),
        None => odd_chunk_with::<T, C, IO, false>(p, t, lo, hi, op, force, measure, &NO_LINKS),
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn odd_chunk_with<T: Real, C: Collide<T>, IO: LaneIo, const IBB: bool>(
    p: *mut T,
    t: &Table,
    lo: usize,
    hi: usize,
    op: &C,
    force: &[T; 3],
    measure: bool,
    curved: &CurvedLinks,
) -> StepSums {
    let mut s = StepSums { finite: true, ..Default::default() };
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut rho = [T::zero(); LANES];
    let mut ju = [[T::zero(); LANES]; 3];
    let mut k = lo;
    while k + LANES <= hi {
        prefetch_odd(p, t, k);
        for l in 0..LANES {
            g[0][l] = *p.add(k + l);
        }
        let (runs, d) = t.batch(k / LANES);
        let ex = t.explicit.as_ptr();
        // Row r = j − 1 of direction j: a run starts at slot d[r], else its slots are explicit.
        for i in 1..Q {
            let r = OPP[i] - 1;
            if runs >> r & 1 != 0 {
                let src = p.add(*d.add(r) as usize);
                for l in 0..LANES {
                    g[i][l] = *src.add(l);
                }
            } else {
                IO::gather(p, ex.add(*d.add(r) as usize * LANES), &mut g[i]);
            }
        }
        let links = if IBB { curved.batch(k / LANES) } else { &[][..] };
        if IBB && !links.is_empty() {
            ibb::before_collision(&mut g, links);
        }
        op.collide_batch(&mut g, force, &mut rho, &mut ju);
        if IBB && !links.is_empty() {
            ibb::after_collision(&mut g, links);
        }
        for l in 0..LANES {
            *p.add(k + l) = g[0][l];
        }
        for i in 1..Q {
            let r = i - 1;
            if runs >> r & 1 != 0 {
                let dst = p.add(*d.add(r) as usize);
                for l in 0..LANES {
                    *dst.add(l) = g[i][l];
                }
            } else {
                IO::scatter(p, ex.add(*d.add(r) as usize * LANES), &g[i]);
            }
        }
        if measure {
            for l in 0..LANES {
                accumulate(&mut s, rho[l], [ju[0][l], ju[1][l], ju[2][l]]);
            }
        }
        k += LANES;
    }
    if k < hi {
        odd_tail::<T, C, IBB>(p, t, k, hi - k, op, force, measure, curved, &mut s);
    }
    s
}

/// The odd step of the lattice's last, partial batch by the batch arithmetic (see
/// [`collide_tail_even`]), its slots looked up lane by lane.
///
/// # Safety
/// `p` holds the populations `t` was built for, and `k..k + valid` are its last nodes, whose
/// slots no other thread touches in this pass.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
// SAFETY: unsafe because it writes through `p` at slots from `t`; sound under the contract
// above, which `odd_chunk_with` (its only caller) meets: its chunk ends at the lattice's last node.
unsafe fn odd_tail<T: Real, C: Collide<T>, const IBB: bool>(p: *mut T, t: &Table, k: usize, valid: usize, op: &C, force: &[T; 3], measure: bool, curved: &CurvedLinks, s: &mut StepSums) {
    let mut g: Batch<T> = [[T::zero(); LANES]; Q];
    let mut rho = [T::zero(); LANES];
    let mut ju = [[T::zero(); LANES]; 3];
    for l in 0..LANES {
        g[0][l] = if l < valid { *p.add(k + l) } else { T::zero() };
    }
    for i in 1..Q {
        for l in 0..LANES {
            g[i][l] = if l < valid { *p.add(t.slot(OPP[i], k + l) as usize) } else { T::zero() };
        }
    }
    let links = if IBB { curved.batch(k / LANES) } else { &[][..] };
    if IBB && !links.is_empty() {
        ibb::before_collision(&mut g, links);
    }
    op.collide_batch(&mut g, force, &mut rho, &mut ju);
    if IBB && !links.is_empty() {
        ibb::after_collision(&mut g, links);
    }
    for l in 0..valid {
        *p.add(k + l) = g[0][l];
        for i in 1..Q {
            *p.add(t.slot(i, k + l) as usize) = g[i][l];
        }
        if measure {
            accumulate(s, rho[l], [ju[0][l], ju[1][l], ju[2][l]]);
        }
    }
}

/// The instruction set the kernels are compiled for, chosen at run time: the same source is
/// compiled three times, and the widest the processor has runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Generic,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

macro_rules! isa_variant {
    ($even:ident, $odd:ident, $feat:literal, $io:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $even<T: Real, C: Collide<T>>(p: *mut T, n: usize, lo: usize, hi: usize, op: &C, force: &[T; 3], curved: Option<&CurvedLinks>) {
            even_chunk(p, n, lo, hi, op, force, curved)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $odd<T: Real, C: Collide<T>>(p: *mut T, table: &Table, lo: usize, hi: usize, op: &C, force: &[T; 3], measure: bool, curved: Option<&CurvedLinks>) -> StepSums {
            odd_chunk::<T, C, $io>(p, table, lo, hi, op, force, measure, curved)
        }
    };
}
isa_variant!(even_avx2, odd_avx2, "avx2,fma", Portable);
isa_variant!(even_avx512, odd_avx512, "avx512f,avx2,fma", super::lane_io::Avx512);

impl Isa {
    /// The widest instruction set of this processor (`ROCKVOX_ISA=generic` forces the portable
    /// kernels, `ROCKVOX_ISA=avx2` the AVX2 ones where AVX-512 is there too), decided once per
    /// process: solvers ask on every step.
    pub fn detect() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(Self::probe)
    }
    fn probe() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            let wanted = std::env::var("ROCKVOX_ISA");
            if wanted.as_deref() == Ok("generic") {
                return Isa::Generic;
            }
            // AVX2 on an AVX-512 machine: both paths of a kernel change measured on one machine.
            if wanted.as_deref() == Ok("avx2") && std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Generic
    }
    /// The widest variant that addresses `slots` populations (AVX-512 gathers take 32-bit
    /// signed indices).
    pub fn for_slots(self, slots: usize) -> Isa {
        #[cfg(target_arch = "x86_64")]
        if self == Isa::Avx512 && slots > AVX512_MAX_SLOTS {
            return Isa::Avx2;
        }
        self
    }
    /// As [`Isa::for_slots`], for kernels that gather with AVX2 too (the colour model).
    pub fn for_gather_slots(self, slots: usize) -> Isa {
        #[cfg(target_arch = "x86_64")]
        if self != Isa::Generic && slots > AVX512_MAX_SLOTS {
            return Isa::Generic;
        }
        self
    }
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn even<T: Real, C: Collide<T>>(self, p: *mut T, n: usize, lo: usize, hi: usize, op: &C, force: &[T; 3], curved: Option<&CurvedLinks>) {
        match self {
            Isa::Generic => even_chunk(p, n, lo, hi, op, force, curved),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => even_avx2(p, n, lo, hi, op, force, curved),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => even_avx512(p, n, lo, hi, op, force, curved),
        }
    }
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn odd<T: Real, C: Collide<T>>(self, p: *mut T, table: &Table, lo: usize, hi: usize, op: &C, force: &[T; 3], measure: bool, curved: Option<&CurvedLinks>) -> StepSums {
        match self {
            Isa::Generic => odd_chunk::<T, C, Portable>(p, table, lo, hi, op, force, measure, curved),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => odd_avx2(p, table, lo, hi, op, force, measure, curved),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => odd_avx512(p, table, lo, hi, op, force, measure, curved),
        }
    }
}
