//! The sparse lattice: only fluid nodes are stored, in raster order, with a neighbour table built
//! for in-place AA streaming in which solid neighbours encode halfway bounce-back.
//!
//! **Table.** Populations live in one flat array `f[j·S + n]` (structure of arrays, N nodes, each
//! direction's array S ≥ N long: see [`padded_stride`]). For each moving direction j and node n,
//! `table.`[`slot`](Table::slot)`(j, n)` is the flat slot that the odd AA step both reads f_{opp(j)}
//! from and writes f*_j to:
//! - `j·S + m` when the neighbour m = n + e_j is fluid (streaming), or
//! - `opp(j)·S + n` when it is solid or outside a non-periodic face (bounce-back: the population
//!   leaving towards the wall comes back reversed to the same node one step later).
//!
//! The table is stored per batch of [`LANES`] nodes and compressed ([`Table`]): a batch's row of
//! 16 slots for one direction is either a run of consecutive slots (16 nodes of one fluid run
//! whose neighbours form one run too: most rows in open pore space, all but the wrap-around rows
//! of an empty box), kept as its first slot, or an explicit row of 16 slots. So open pore space is
//! streamed index-free, as a dense layout would, and walls pay for indirection where they are.
//!
//! The colour model's lattice goes one step further ([`SparseLattice::into_split_rows`]): an
//! explicit row that is at most three runs plus bounce-back lanes (94 % of them on a sphere pack)
//! is kept as those runs' first slots and lane masks ([`SplitRow`], 20 B instead of 64 B), read by
//! contiguous loads where the array is not being written; where it is, by masked loads and stores
//! of the row's own lanes (AVX-512), else expanded to slots for a gather and a scatter.
//!
//! Table bytes per node: 4.75 where every row is a run (descriptors and the run mask), 76.75
//! where none is (the explicit slots added); plus 19 populations (76 B in f32, 152 B in f64).
//! Slots are flat u32 indices, which bounds N·19 below 2³² (about 226 M fluid nodes).

use crate::error::{fail, Result};
use super::collision::LANES;
use super::d3q19::{E, OPP, Q};
use ndarray::{Array3, ArrayView3};
use rayon::prelude::*;

/// The length of each direction's population array for `n` nodes: rounded up to 64 values and
/// offset by 80 more, so that the 19 arrays never start a multiple of 4 KiB apart. Equal
/// offsets (a 256³ box has N = 2²⁴) put all 19 streams of a node in the same cache sets and
/// halved the speed.
pub fn padded_stride(n: usize) -> usize {
    n.div_ceil(64) * 64 + 80
}

/// The neighbour table, compressed per batch of [`LANES`] nodes (see the module docs). For batch
/// b and row r = j − 1 (moving direction j): bit r of `runs[b]` says whether the row is a run;
/// `desc[b·18 + r]` is then its first slot, else the index of its 16 slots in `explicit`.
///
/// The fields are private to the crate: the kernels write through these slots without bounds
/// checks, so only tables built by [`SparseLattice::new`] may exist.
///
/// A table converted by [`SparseLattice::into_split_rows`] keeps most explicit rows as
/// [`SplitRow`]s instead: bit r of `splits[b]` then says that `desc[b·18 + r]` indexes `split`.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub(crate) runs: Vec<u32>,
    pub(crate) desc: Vec<u32>,
    pub(crate) explicit: Vec<u32>,
    /// Per batch, the rows kept as split rows (empty: none).
    pub(crate) splits: Vec<u32>,
    pub(crate) split: Vec<SplitRow>,
    /// S, for the bounce-back slots of split rows.
    pub(crate) stride: usize,
}

/// An explicit row as at most three runs and its bounce-back lanes: the lanes of piece p have
/// slot `base[p] + l`, the bounce-back lanes the node's own `opp(j)·S + n`. 20 B instead of
/// 64 B, and read as a few contiguous loads where the array is not written meanwhile
/// ([`crate::lane_io::LaneIo::load_split`]). On a sphere pack of porosity 0.4, 94 % of the rows that are
/// not runs are one run with bounce-back lanes (a wall inside the batch, 23 %), two runs (the
/// batch crosses a gap of its line, 48 %) or three (23 %).
///
/// Every piece's 16-lane window `base[p] − j·S ..+ 16` lies inside the node list (unused pieces
/// repeat piece 0 with no lanes), so a window can be loaded whole.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SplitRow {
    pub(crate) base: [u32; 3],
    pub(crate) lanes: [u16; 3],
    pub(crate) bounce: u16,
}

impl SplitRow {
    /// Row j of the batch starting at node `first` (its 16 slots as the table defines them), if it
    /// has at most three pieces whose windows lie within `nodes` nodes.
    fn of(row: &[u32; LANES], j: usize, first: usize, stride: usize, nodes: usize) -> Option<SplitRow> {
        let mut s = SplitRow::default();
        let own = (OPP[j] * stride + first) as u32;
        let mut used = 0;
        for (l, &slot) in row.iter().enumerate() {
            if slot == own + l as u32 {
                s.bounce |= 1 << l;
                continue;
            }
            // A piece whose lane 0 would sit before slot 0 starts its window outside the list.
            let base = slot.checked_sub(l as u32)?;
            match s.base[..used].iter().position(|&b| b == base) {
                Some(p) => s.lanes[p] |= 1 << l,
                None if used < 3 => {
                    let m0 = base as i64 - (j * stride) as i64;
                    if m0 < 0 || m0 + LANES as i64 > nodes as i64 {
                        return None;
                    }
                    s.base[used] = base;
                    s.lanes[used] = 1 << l;
                    used += 1;
                }
                None => return None,
            }
        }
        if used == 0 {
            return None;
        }
        for p in used..3 {
            s.base[p] = s.base[0];
        }
        Some(s)
    }
    /// The 16 slots, the bounce-back lanes' from `own` (the slot of lane 0's node there).
    #[inline(always)]
    pub(crate) fn slots(&self, own: u32) -> [u32; LANES] {
        let mut idx: [u32; LANES] = std::array::from_fn(|l| own + l as u32);
        for p in 0..3 {
            for (l, v) in idx.iter_mut().enumerate() {
                if self.lanes[p] >> l & 1 != 0 {
                    *v = self.base[p] + l as u32;
                }
            }
        }
        idx
    }
}

impl Table {
    /// The slot of moving direction j (1..=18) of node n (bounds-checked: the hot loop reads
    /// the arrays through [`Table::batch`]).
    #[inline]
    pub fn slot(&self, j: usize, n: usize) -> u32 {
        let (b, r, l) = (n / LANES, j - 1, n % LANES);
        let d = self.desc[b * (Q - 1) + r];
        if self.runs[b] >> r & 1 != 0 {
            d + l as u32
        } else if self.splits.get(b).is_some_and(|m| m >> r & 1 != 0) {
            let s = &self.split[d as usize];
            match (0..3).find(|&p| s.lanes[p] >> l & 1 != 0) {
                Some(p) => s.base[p] + l as u32,
                None => (OPP[j] * self.stride + n) as u32,
            }
        } else {
            self.explicit[d as usize * LANES + l]
        }
    }
    /// Batch b's split-row mask (0 for a table without split rows).
    ///
    /// # Safety
    /// `b` must be below the number of batches.
    #[inline(always)]
    pub unsafe fn splits(&self, b: usize) -> u32 {
        if self.splits.is_empty() {
            0
        } else {
            *self.splits.get_unchecked(b)
        }
    }
    /// Batch b's run mask and the start of its 18 descriptors.
    ///
    /// # Safety
    /// `b` must be below the number of batches.
    #[inline(always)]
    pub unsafe fn batch(&self, b: usize) -> (u32, *const u32) {
        (*self.runs.get_unchecked(b), self.desc.as_ptr().add(b * (Q - 1)))
    }
    pub fn bytes(&self) -> usize {
        4 * (self.runs.len() + self.desc.len() + self.explicit.len() + self.splits.len()) + std::mem::size_of::<SplitRow>() * self.split.len()
    }
}

/// The voxel index of v + e_j (`dims` = `[nx, ny, nz]`), wrapped on periodic axes; `None` outside
/// a non-periodic face.
#[inline]
pub fn neighbour_voxel(v: usize, j: usize, dims: [usize; 3], periodic: [bool; 3]) -> Option<usize> {
    let [nx, ny, _] = dims;
    let p = [v % nx, (v / nx) % ny, v / (nx * ny)];
    let mut c = [0usize; 3];
    for a in 0..3 {
        let d = dims[a] as isize;
        let q = p[a] as isize + E[j][a] as isize;
        c[a] = if (0..d).contains(&q) {
            q as usize
        } else if periodic[a] {
            q.rem_euclid(d) as usize
        } else {
            return None;
        };
    }
    Some((c[2] * ny + c[1]) * nx + c[0])
}

/// The linear voxel indices of the fluid nodes of a mask (standard layout, as a slice), in
/// increasing order; an error where the box needs more than 32-bit indices or has no fluid.
pub fn fluid_nodes(m: &[bool]) -> Result<Vec<u32>> {
    let total = m.len();
    if total >= u32::MAX as usize {
        fail!(Geometry, "domain of {total} voxels is too large for 32-bit voxel indices");
    }
    let nodes: Vec<u32> = (0..total).filter(|&i| m[i]).map(|i| i as u32).collect();
    if nodes.is_empty() {
        fail!(Geometry, "no fluid nodes");
    }
    Ok(nodes)
}

/// A lattice is built only by [`SparseLattice::new`] and read through its accessors: solvers
/// index their populations by its table without bounds checks, which a changed node list, table
/// or stride would turn into out-of-bounds writes.
pub struct SparseLattice {
    /// `(nz, ny, nx)` of the voxel grid.
    pub(crate) shape: [usize; 3],
    /// Periodic per axis `[x, y, z]`.
    pub(crate) periodic: [bool; 3],
    /// Linear voxel index `(z·ny + y)·nx + x` of each fluid node: the owned ones (increasing),
    /// then the ghosts of a subdomain (none otherwise).
    pub(crate) nodes: Vec<u32>,
    /// How many of `nodes` are owned (collided, with table rows).
    pub(crate) owned: usize,
    /// How many of the owned nodes read no ghost node ([`SparseLattice::interior`]).
    pub(crate) interior: usize,
    /// The neighbour table, see the module docs.
    pub(crate) table: Table,
    /// S: the length of each direction's population array.
    pub(crate) stride: usize,
}

impl SparseLattice {
    /// Build from a fluid mask (`[z][y][x]`, true = fluid node).
    pub fn new(fluid: ArrayView3<bool>, periodic: [bool; 3]) -> Result<Self> {
        let fluid = fluid.as_standard_layout();
        let nodes = fluid_nodes(fluid.as_slice().unwrap())?;
        let owned = nodes.len();
        Self::build(fluid.dim(), periodic, nodes, owned)
    }

    /// A subdomain's lattice (see [`crate::domain_decomposition`]): `fluid` holds the owned
    /// layers `1..nz − 1` between two ghost layers (z = 0 and z = nz − 1, copies of the
    /// neighbouring subdomains' layers, or solid beyond a walled face), and z is not periodic
    /// here (`periodic[2]` is ignored). The owned nodes come first, and are the only ones with
    /// table rows: [`len`](Self::len) counts them. Among them the interior layers' nodes (those
    /// with no ghost neighbour) come before the two boundary layers', each in raster order, so
    /// that a step can run the interior while the halo travels ([`interior`](Self::interior)). The ghost nodes follow (the
    /// lower layer's, then the upper's): they hold populations that the halo exchange fills and
    /// empties, and are never collided.
    pub fn with_ghost_layers(fluid: ArrayView3<bool>, periodic: [bool; 3]) -> Result<Self> {
        let fluid = fluid.as_standard_layout();
        let (nz, ny, nx) = fluid.dim();
        if nz < 3 {
            fail!(Geometry, "a subdomain needs one owned layer between its two ghost layers, not {nz} layers in all");
        }
        let m = fluid.as_slice().unwrap();
        let layer = nx * ny;
        if m.len() >= u32::MAX as usize {
            fail!(Geometry, "subdomain of {} voxels is too large for 32-bit voxel indices", m.len());
        }
        let pick = |r: std::ops::Range<usize>| r.filter(|&i| m[i]).map(|i| i as u32);
        // Interior first: the owned layers that touch no ghost layer, then the two boundary
        // layers (one, if the slab is one layer thick).
        let mut nodes: Vec<u32> = if nz > 4 { pick(2 * layer..(nz - 2) * layer).collect() } else { Vec::new() };
        let interior = nodes.len() / LANES * LANES;
        nodes.extend(pick(layer..2 * layer));
        if nz > 3 {
            nodes.extend(pick((nz - 2) * layer..(nz - 1) * layer));
        }
        let owned = nodes.len();
        if owned == 0 {
            fail!(Geometry, "a subdomain owns no fluid node: use fewer ranks for this sample");
        }
        nodes.extend(pick(0..layer));
        nodes.extend(pick((nz - 1) * layer..nz * layer));
        let mut lat = Self::build((nz, ny, nx), [periodic[0], periodic[1], false], nodes, owned)?;
        lat.interior = interior;
        Ok(lat)
    }

    /// The owned nodes before this index read and write no ghost node's slots in a step (a
    /// multiple of the batch width): a decomposed step runs them while the halo travels. All of
    /// them on a whole lattice.
    pub fn interior(&self) -> usize {
        self.interior
    }

    /// The table for the first `owned` of `nodes` (linear voxel indices of a `(nz, ny, nx)`
    /// grid); the rest only hold populations.
    fn build((nz, ny, nx): (usize, usize, usize), periodic: [bool; 3], nodes: Vec<u32>, owned: usize) -> Result<Self> {
        let total = nz * ny * nx;
        let all = nodes.len();
        let n = owned;
        let stride = padded_stride(all);
        if (stride as u64) * (Q as u64) >= u32::MAX as u64 {
            fail!(Geometry, "{all} fluid nodes exceed the 32-bit slot index (at most {})", u32::MAX as usize / Q - 144);
        }
        // Voxel index -> node index, only where needed: a dense u32 map (4 B per voxel) while
        // building, dropped afterwards.
        let mut node_of = vec![u32::MAX; total];
        for (k, &v) in nodes.iter().enumerate() {
            node_of[v as usize] = k as u32;
        }
        let dims = [nx, ny, nz];
        // A batch's 18 rows of slots; the lanes past N (last batch) are never read.
        let block = |b: usize| -> [[u32; LANES]; Q - 1] {
            let mut out = [[0u32; LANES]; Q - 1];
            for k in b * LANES..((b + 1) * LANES).min(n) {
                for j in 1..Q {
                    let nb = neighbour_voxel(nodes[k] as usize, j, dims, periodic).map_or(u32::MAX, |u| node_of[u]);
                    out[j - 1][k % LANES] = if nb != u32::MAX { (j * stride) as u32 + nb } else { (OPP[j] * stride + k) as u32 };
                }
            }
            out
        };
        // Only full batches take the run form: the partial last one is looked up lane by lane.
        let run_mask = |b: usize, rows: &[[u32; LANES]; Q - 1]| -> u32 {
            if (b + 1) * LANES > n {
                return 0;
            }
            (0..Q - 1).filter(|&r| rows[r].iter().enumerate().all(|(l, &t)| t == rows[r][0].wrapping_add(l as u32))).fold(0u32, |m, r| m | 1u32 << r)
        };
        // Two passes (count, then fill), so that the uncompressed table never exists whole.
        let nb = n.div_ceil(LANES);
        let runs: Vec<u32> = (0..nb).into_par_iter().map(|b| run_mask(b, &block(b))).collect();
        let mut first_row = Vec::with_capacity(nb + 1);
        let mut acc = 0usize;
        for &m in &runs {
            first_row.push(acc);
            acc += (Q - 1) - m.count_ones() as usize;
        }
        if acc >= u32::MAX as usize {
            fail!(Geometry, "{n} fluid nodes need {acc} explicit table rows, beyond 32-bit row indices");
        }
        let mut desc = vec![0u32; nb * (Q - 1)];
        let mut explicit = vec![0u32; acc * LANES];
        // Split `explicit` into per-batch pieces so the fill runs in parallel.
        let mut pieces = Vec::with_capacity(nb);
        let mut rest: &mut [u32] = &mut explicit;
        for b in 0..nb {
            let len = ((Q - 1) - runs[b].count_ones() as usize) * LANES;
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
            pieces.push(head);
            rest = tail;
        }
        desc.par_chunks_mut(Q - 1).zip(pieces.into_par_iter()).enumerate().for_each(|(b, (d, piece))| {
            let rows = block(b);
            let mut e = 0;
            for r in 0..Q - 1 {
                if runs[b] >> r & 1 != 0 {
                    d[r] = rows[r][0];
                } else {
                    d[r] = (first_row[b] + e) as u32;
                    piece[e * LANES..(e + 1) * LANES].copy_from_slice(&rows[r]);
                    e += 1;
                }
            }
        });
        let table = Table { runs, desc, explicit, splits: Vec::new(), split: Vec::new(), stride };
        Ok(SparseLattice { shape: [nz, ny, nx], periodic, nodes, owned, interior: owned, table, stride })
    }

    /// The same lattice with every explicit row of a full batch that has at most three pieces
    /// kept as a [`SplitRow`] (see [`Table`]): the colour model's table, whose φ and density
    /// passes read through them by contiguous loads. The single-phase kernels read explicit rows
    /// only, so their lattices are never converted.
    pub fn into_split_rows(mut self) -> Self {
        let t = &self.table;
        let (n, st, all) = (self.owned, self.stride, self.nodes.len());
        let nb = t.runs.len();
        type Kept = (u32, Vec<[u32; LANES]>, Vec<SplitRow>);
        let per_batch: Vec<Kept> = (0..nb)
            .into_par_iter()
            .map(|b| {
                let (mut mask, mut ex, mut sp) = (0u32, Vec::new(), Vec::new());
                let full = (b + 1) * LANES <= n;
                for r in 0..Q - 1 {
                    if t.runs[b] >> r & 1 != 0 {
                        continue;
                    }
                    let d = t.desc[b * (Q - 1) + r] as usize;
                    let row: [u32; LANES] = t.explicit[d * LANES..(d + 1) * LANES].try_into().unwrap();
                    match SplitRow::of(&row, r + 1, b * LANES, st, all).filter(|_| full) {
                        Some(s) => {
                            mask |= 1 << r;
                            sp.push(s);
                        }
                        None => ex.push(row),
                    }
                }
                (mask, ex, sp)
            })
            .collect();
        let (mut explicit, mut split, mut splits) = (Vec::new(), Vec::new(), Vec::with_capacity(nb));
        let mut desc = self.table.desc.clone();
        for (b, (mask, ex, sp)) in per_batch.into_iter().enumerate() {
            let (mut e, mut s) = (ex.into_iter(), sp.into_iter());
            for r in 0..Q - 1 {
                if self.table.runs[b] >> r & 1 != 0 {
                    continue;
                }
                if mask >> r & 1 != 0 {
                    desc[b * (Q - 1) + r] = split.len() as u32;
                    split.push(s.next().unwrap());
                } else {
                    desc[b * (Q - 1) + r] = (explicit.len() / LANES) as u32;
                    explicit.extend_from_slice(&e.next().unwrap());
                }
            }
            splits.push(mask);
        }
        self.table = Table { runs: std::mem::take(&mut self.table.runs), desc, explicit, splits, split, stride: st };
        self
    }

    /// The owned (collided) fluid nodes.
    pub fn len(&self) -> usize {
        self.owned
    }
    /// `(nz, ny, nx)` of the voxel grid.
    pub fn shape(&self) -> [usize; 3] {
        self.shape
    }
    /// Periodic per axis `[x, y, z]`.
    pub fn periodic(&self) -> [bool; 3] {
        self.periodic
    }
    /// Linear voxel index `(z·ny + y)·nx + x` of each owned fluid node: increasing on a whole
    /// lattice; on a subdomain the interior layers' first, then the boundary layers'
    /// (see [`interior`](Self::interior)), each in raster order.
    pub fn nodes(&self) -> &[u32] {
        &self.nodes[..self.owned]
    }
    /// The ghost nodes of a subdomain, after the owned ones in the population arrays (their
    /// columns are `len()..`): empty but for [`with_ghost_layers`](Self::with_ghost_layers).
    pub fn ghost_nodes(&self) -> &[u32] {
        &self.nodes[self.owned..]
    }
    /// The neighbour table (read only).
    pub fn table(&self) -> &Table {
        &self.table
    }
    /// S: the length of each direction's population array.
    pub fn stride(&self) -> usize {
        self.stride
    }
    pub fn is_empty(&self) -> bool {
        self.owned == 0
    }
    /// Bytes per fluid node for populations of `real_bytes` each, the neighbour table and the
    /// node index included.
    pub fn bytes_per_node(&self, real_bytes: usize) -> f64 {
        (Q * real_bytes * self.stride + self.table.bytes() + 4 * self.len()) as f64 / self.len() as f64
    }
    /// Scatter per-node values into a dense grid (solid = `fill`).
    pub fn to_dense<T: Copy + Send + Sync>(&self, values: &[T], fill: T) -> Array3<T> {
        let [nz, ny, nx] = self.shape;
        let mut out = Array3::from_elem((nz, ny, nx), fill);
        let s = out.as_slice_mut().unwrap();
        for (k, &v) in self.nodes().iter().enumerate() {
            s[v as usize] = values[k];
        }
        out
    }
    /// The fraction of (batch of 16 nodes, direction) table rows that are runs of consecutive
    /// slots, streamed with one vector load or store (see [`super::lane_io`]).
    pub fn run_fraction(&self) -> f64 {
        let rows = self.table.runs.len() * (Q - 1);
        self.table.runs.iter().map(|m| m.count_ones() as usize).sum::<usize>() as f64 / rows.max(1) as f64
    }
    /// Fluid–solid link count per axis: how many lattice links cross a wall (diagnostics).
    pub fn wall_links(&self) -> usize {
        let n = self.len();
        let st = self.stride;
        (1..Q).map(|j| (0..n).filter(|&k| self.table.slot(j, k) as usize == OPP[j] * st + k).count()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn periodic_box_streams_to_neighbours_and_walls_bounce() {
        let fluid = Array3::from_elem((3, 4, 5), true);
        let l = SparseLattice::new(fluid.view(), [true, true, false]).unwrap();
        assert_eq!(l.len(), 60);
        // +x from (x=4,y=0,z=0) wraps to x=0.
        let k = 4;
        let st = l.stride;
        assert_eq!(l.table.slot(1, k) as usize, st);
        // +z from the top layer bounces (z is walled).
        let top = 2 * 20;
        assert_eq!(l.table.slot(5, top) as usize, 6 * st + top);
        assert_eq!(l.wall_links(), 2 * 20 * 5);
    }

    /// The compressed table gives every node's slot as the definition says, for runs and
    /// explicit rows alike, on a random porous box whose node count leaves a partial last batch.
    #[test]
    fn compressed_table_matches_definition() {
        let mut r: u64 = 3;
        let fluid = Array3::from_shape_fn((7, 9, 37), |(_, y, _)| {
            r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            y < 3 || (r >> 33) % 10 < 7
        });
        let per = [true, false, true];
        let l = SparseLattice::new(fluid.view(), per).unwrap();
        let n = l.len();
        assert!(!n.is_multiple_of(LANES), "want a partial batch");
        let m = fluid.as_standard_layout();
        let m = m.as_slice().unwrap();
        let node_of: std::collections::HashMap<usize, usize> = l.nodes.iter().enumerate().map(|(k, &v)| (v as usize, k)).collect();
        let check = |l: &SparseLattice| {
            for k in 0..n {
                for j in 1..Q {
                    let want = match neighbour_voxel(l.nodes[k] as usize, j, [37, 9, 7], per).filter(|&u| m[u]) {
                        Some(u) => j * l.stride + node_of[&u],
                        None => OPP[j] * l.stride + k,
                    };
                    assert_eq!(l.table.slot(j, k) as usize, want, "node {k} direction {j}");
                }
            }
        };
        check(&l);
        let f = l.run_fraction();
        assert!(f > 0.05 && f < 0.95, "both kinds of row present: run fraction {f}");
        // Split rows give the same slots, and take most explicit rows.
        let before = (l.table.explicit.len() / LANES, l.table.bytes());
        let l = l.into_split_rows();
        check(&l);
        let (ex, sp) = (l.table.explicit.len() / LANES, l.table.split.len());
        assert_eq!(ex + sp, before.0);
        assert!(sp > ex && ex > 0, "split {sp}, explicit {ex}");
        assert!(l.table.bytes() < before.1);
        // Every piece's whole window lies inside the node list.
        for (b, &mask) in l.table.splits.iter().enumerate() {
            for r in (0..Q - 1).filter(|r| mask >> r & 1 != 0) {
                let s = l.table.split[l.table.desc[b * (Q - 1) + r] as usize];
                for p in 0..3 {
                    let m0 = s.base[p] as usize - (r + 1) * l.stride;
                    assert!(m0 + LANES <= l.nodes.len());
                }
            }
        }
    }
}
