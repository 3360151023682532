//! Domain decomposition of the sparse lattice: slabs along z, balanced by fluid-node count, each
//! stored as its owned nodes plus one ghost layer on either side, and the halo exchange that
//! makes the AA step on the pieces equal to the step on the whole.
//!
//! **Why two exchanges per step pair.** The even AA step is local. In the odd step a node n
//! reads, for each direction j with neighbour m = n + e_j, the slot (j, m) that m wrote in the
//! even step, and writes its own post-collision f*_j back to that slot for m to read at the next
//! even step (see [`crate::sparse_lattice`]). Where m belongs to another subdomain it is a ghost
//! here, so:
//! 1. after the even step, each subdomain sends the slots (j, m) of its own boundary nodes that a
//!    neighbour's nodes read, and stores what it receives in its ghost slots;
//! 2. after the odd step, it sends back the ghost slots its nodes wrote, and stores what it
//!    receives in its own boundary nodes' slots.
//!
//! Both sides list the links of an interface in the same order (by the position of m in its
//! layer, then by j), so a halo message is a packed run of populations with no index in it. A
//! link carries one population each way per step pair: the halo is `4 × links` bytes per step in
//! f32 ([`Subdomain::halo_links`]).
//!
//! Every node does the same arithmetic on the same inputs however the lattice is cut, so the
//! populations, and the fields, are bit-identical for any number of subdomains. The sums a
//! convergence test reads (Darcy velocity, mass) are added per subdomain and then in rank
//! order, so they agree to round-off (about 10⁻¹⁶ relative), not bit for bit.

use crate::aa_solver::{AaSolver, StepSums};
use crate::collision::{Collide, Real};
use crate::color_gradient::ColorParams;
use crate::color_solver::{ColorSolver, PhaseSums, Wetting};
use crate::communicator::{all_gather_f64, Communicator};
use crate::d3q19::{E, OPP, Q};
use crate::error::{fail, Result};
use crate::geometry::WallDistance;
use crate::slab_input::PoreLayers;
use crate::sparse_lattice::{neighbour_voxel, SparseLattice};
use ndarray::{s, Array3, ArrayView3};
use std::ops::Range;

/// The z ranges of `parts` slabs with about equal fluid-node counts (`per_layer[z]`: the fluid
/// nodes of layer z). A rock's porosity varies along a core, so equal thicknesses would leave
/// some ranks waiting for others. Each slab gets at least one layer.
///
/// ```
/// use rockvox_lbm::domain_decomposition::balanced_slabs;
/// // Dense at the bottom, sparse at the top: the lower slab is the thinner.
/// let per_layer = [8, 8, 8, 8, 2, 2, 2, 2, 2, 2, 2, 2];
/// assert_eq!(balanced_slabs(&per_layer, 2).unwrap(), vec![0..3, 3..12]);
/// ```
pub fn balanced_slabs(per_layer: &[usize], parts: usize) -> Result<Vec<Range<usize>>> {
    let nz = per_layer.len();
    if parts == 0 || parts > nz {
        fail!(Parameter, "{parts} subdomains for {nz} layers along z: use between 1 and {nz} ranks");
    }
    let total: usize = per_layer.iter().sum();
    // cum[z] = nodes below layer z.
    let mut cum = vec![0usize; nz + 1];
    for z in 0..nz {
        cum[z + 1] = cum[z] + per_layer[z];
    }
    let mut cuts = vec![0usize];
    for k in 1..parts {
        let target = total as f64 * k as f64 / parts as f64;
        // The cut whose count below is nearest the target, leaving a layer for each slab.
        let lo = cuts[k - 1] + 1;
        let hi = nz - (parts - k);
        let best = (lo..=hi).min_by(|&a, &b| (cum[a] as f64 - target).abs().total_cmp(&(cum[b] as f64 - target).abs())).unwrap();
        cuts.push(best);
    }
    cuts.push(nz);
    Ok(cuts.windows(2).map(|w| w[0]..w[1]).collect())
}

/// The largest slab's fluid-node count over the mean: 1 is perfect balance; the step of a
/// decomposed run takes as long as its largest slab's.
pub fn imbalance(per_layer: &[usize], slabs: &[Range<usize>]) -> f64 {
    let counts: Vec<usize> = slabs.iter().map(|r| per_layer[r.clone()].iter().sum()).collect();
    let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    *counts.iter().max().unwrap() as f64 / mean
}

/// One interface side's halo: which rank is across it and what is exchanged.
#[derive(Clone, Debug, Default)]
struct Side {
    peer: Option<usize>,
    /// Slots (j·S + m) of owned nodes m that the peer's nodes read and write.
    own: Vec<u32>,
    /// Slots of ghost nodes that this subdomain's nodes read and write.
    ghost: Vec<u32>,
    /// The same for a D3Q7 lattice on the same table (the directions j ≤ 6 of `own`, `ghost`).
    own7: Vec<u32>,
    ghost7: Vec<u32>,
    /// Nodes of the owned layer next to this side and of its ghost layer (the same voxels on
    /// the two ranks, in raster order): a per-node field such as φ goes from the first to the
    /// neighbour's second.
    layer_own: Vec<u32>,
    layer_ghost: Vec<u32>,
}

/// What a halo exchange moves (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Halo {
    /// After an even step: own boundary slots out, ghost slots in.
    AfterEven,
    /// After an odd step: ghost slots out, own boundary slots in.
    AfterOdd,
    /// A per-node field of the boundary layers into the neighbours' ghost nodes.
    Layer,
}

impl Side {
    /// The indices sent from and stored into by `h`, for a D3Q19 (`q7` false) or D3Q7 array.
    fn lists(&self, h: Halo, q7: bool) -> (&[u32], &[u32]) {
        match (h, q7) {
            (Halo::AfterEven, false) => (&self.own, &self.ghost),
            (Halo::AfterOdd, false) => (&self.ghost, &self.own),
            (Halo::AfterEven, true) => (&self.own7, &self.ghost7),
            (Halo::AfterOdd, true) => (&self.ghost7, &self.own7),
            (Halo::Layer, _) => (&self.layer_own, &self.layer_ghost),
        }
    }
}

/// One rank's piece of the lattice: a slab of whole z layers, and its halo lists. Its lattice
/// (built with it by [`Subdomain::new`]) holds the owned nodes first and the two ghost layers
/// after them (see [`SparseLattice::with_ghost_layers`]). With one part it is the whole
/// lattice, with no ghosts and nothing to exchange.
#[derive(Clone, Debug)]
pub struct Subdomain {
    /// This rank's global layers.
    pub z: Range<usize>,
    /// The global grid `(nz, ny, nx)` and its periodicity `[x, y, z]`.
    pub global_shape: [usize; 3],
    pub global_periodic: [bool; 3],
    /// Per-layer fluid-node counts of the whole lattice and the slabs cut from them.
    pub slabs: Vec<Range<usize>>,
    pub imbalance: f64,
    sides: [Side; 2],
}

impl Subdomain {
    /// Rank `rank`'s slab of `parts` of the fluid mask `fluid` (`[z][y][x]`, the whole domain:
    /// every rank holds it while the lattice is built), with its lattice.
    pub fn new(fluid: ArrayView3<bool>, periodic: [bool; 3], rank: usize, parts: usize) -> Result<(Subdomain, SparseLattice)> {
        let nz = fluid.dim().0;
        let per_layer: Vec<usize> = (0..nz).map(|z| fluid.slice(s![z, .., ..]).iter().filter(|&&f| f).count()).collect();
        let slabs = balanced_slabs(&per_layer, parts)?;
        if rank >= parts {
            fail!(Parameter, "rank {rank} of {parts}");
        }
        // The owned layers between a copy of the layer below and of the layer above (solid
        // beyond a walled face).
        let ext = if parts == 1 { fluid.to_owned() } else { crate::slab_input::with_ghost_layers(&fluid, slabs[rank].clone(), periodic[2])? };
        Self::from_layers(ext, &per_layer, slabs, rank, periodic)
    }

    /// Rank `rank`'s subdomain from its own layers only: `ext` holds the owned layers
    /// `slabs[rank]` between a copy of the neighbours' boundary layers (solid beyond a walled
    /// face; [`crate::slab_input::exchange_ghost_layers`] makes it), or the whole fluid mask when
    /// there is one slab. `per_layer` is the whole domain's fluid nodes per layer, from which the
    /// slabs were cut. No rank needs the whole image.
    pub fn from_layers(ext: Array3<bool>, per_layer: &[usize], slabs: Vec<Range<usize>>, rank: usize, periodic: [bool; 3]) -> Result<(Subdomain, SparseLattice)> {
        let parts = slabs.len();
        let nz = per_layer.len();
        let (nze, ny, nx) = ext.dim();
        let z = slabs[rank].clone();
        let want = if parts == 1 { nz } else { z.len() + 2 };
        if nze != want || slabs.last().map(|r| r.end) != Some(nz) {
            fail!(Parameter, "rank {rank}'s layers: {nze} given, {want} expected for slab {z:?} of {nz} layers");
        }
        let imbalance = imbalance(per_layer, &slabs);
        let base = Subdomain { z: z.clone(), global_shape: [nz, ny, nx], global_periodic: periodic, slabs, imbalance, sides: Default::default() };
        if parts == 1 {
            return Ok((base, SparseLattice::new(ext.view(), periodic)?));
        }
        let nzl = z.len();
        let lattice = SparseLattice::with_ghost_layers(ext.view(), periodic)?;
        let ghost_of = |g: isize| -> Option<usize> {
            if (0..nz as isize).contains(&g) {
                Some(g as usize)
            } else if periodic[2] {
                Some(g.rem_euclid(nz as isize) as usize)
            } else {
                None
            }
        };
        let peer = |g: isize| ghost_of(g).map(|g| base.slabs.iter().position(|r| r.contains(&g)).unwrap());
        let lower_peer = peer(z.start as isize - 1);
        let upper_peer = peer(z.end as isize);
        let (a_lo, b_lo) = interface_links(&lattice, 0);
        let (a_hi, b_hi) = interface_links(&lattice, nzl);
        let st = lattice.stride as u32;
        let q7 = |v: &[u32]| -> Vec<u32> { v.iter().copied().filter(|&s| s / st <= 6).collect() };
        let layer = |lz: usize| -> Vec<u32> { (0..lattice.nodes.len() as u32).filter(|&k| lattice.nodes[k as usize] as usize / (nx * ny) == lz).collect() };
        // At its lower interface this slab is the upper layer: it owns the links whose slot
        // node is in the upper layer (A). At its upper interface it is the lower layer (B).
        let side = |peer, own: Vec<u32>, ghost: Vec<u32>, lo: usize, gh: usize| Side { peer, own7: q7(&own), ghost7: q7(&ghost), own, ghost, layer_own: layer(lo), layer_ghost: layer(gh) };
        let sides = [side(lower_peer, a_lo, b_lo, 1, 0), side(upper_peer, b_hi, a_hi, nzl, nzl + 1)];
        Ok((Subdomain { sides, ..base }, lattice))
    }

    /// Links crossing this subdomain's two interfaces (each exchanged once per step, both ways).
    pub fn halo_links(&self) -> usize {
        self.sides.iter().map(|s| s.own.len() + s.ghost.len()).sum()
    }

    /// The global z of local layer 0 (a ghost layer when decomposed, so one below the first
    /// owned layer; 0 for a whole lattice).
    fn local_z0(&self) -> isize {
        if self.is_whole() {
            0
        } else {
            self.z.start as isize - 1
        }
    }

    pub fn is_whole(&self) -> bool {
        self.z.len() == self.global_shape[0]
    }

    /// The global layer of each layer of this subdomain's lattice: its owned layers between the
    /// two ghost layers (`None` for a solid one beyond a walled face), or every layer of a whole
    /// lattice.
    pub fn local_layers(&self) -> Vec<Option<usize>> {
        let nz = self.global_shape[0];
        if self.is_whole() {
            return (0..nz).map(Some).collect();
        }
        (0..self.z.len() + 2)
            .map(|lz| {
                let g = self.z.start as isize + lz as isize - 1;
                if (0..nz as isize).contains(&g) {
                    Some(g as usize)
                } else {
                    self.global_periodic[2].then(|| g.rem_euclid(nz as isize) as usize)
                }
            })
            .collect()
    }

    /// The global linear voxel index `(z·ny + y)·nx + x` of each owned node of `lattice` (this
    /// subdomain's).
    pub fn global_voxels(&self, lattice: &SparseLattice) -> Vec<u32> {
        let [_, ny, nx] = self.global_shape;
        let shift = self.local_z0();
        lattice.nodes().iter().map(|&v| (v as isize + shift * (nx * ny) as isize) as u32).collect()
    }

    /// `walls` (in the global domain's coordinates) seen from this subdomain's local ones.
    pub fn walls<'a>(&self, walls: &'a dyn WallDistance) -> SubdomainWalls<'a> {
        SubdomainWalls { inner: walls, dz: self.local_z0() as f64, nz: self.global_shape[0] as f64, periodic_z: self.global_periodic[2] }
    }
}

/// The slots of the links across the interface between local layers `zl` (lower) and `zl + 1`
/// (upper), in the order both neighbours list them: A, the links whose slot node m is in the
/// upper layer (e_j pointing up from the reader n = m − e_j), and B, those whose m is in the
/// lower layer, each ordered by m's position in its layer, then j.
fn interface_links(lat: &SparseLattice, zl: usize) -> (Vec<u32>, Vec<u32>) {
    let [nz, ny, nx] = lat.shape;
    let layer = nx * ny;
    let dims = [nx, ny, nz];
    let per = lat.periodic;
    // Node index of each voxel of the two layers (u32::MAX: solid).
    let mut node = vec![u32::MAX; 2 * layer];
    for (k, &v) in lat.nodes.iter().enumerate() {
        let v = v as usize;
        if (zl * layer..(zl + 2) * layer).contains(&v) {
            node[v - zl * layer] = k as u32;
        }
    }
    let st = lat.stride;
    let links = |m_layer: usize, up: i32| -> Vec<u32> {
        let mut out = Vec::new();
        for xy in 0..layer {
            let m = node[m_layer * layer + xy];
            if m == u32::MAX {
                continue;
            }
            for j in (1..Q).filter(|&j| E[j][2] == up) {
                let v = (zl + m_layer) * layer + xy;
                let Some(n) = neighbour_voxel(v, OPP[j], dims, per) else { continue };
                if node[n - zl * layer] != u32::MAX {
                    out.push((j * st) as u32 + m);
                }
            }
        }
        out
    };
    (links(1, 1), links(0, -1))
}

/// A global geometry seen from a subdomain: local z shifted by the slab's start, and links that
/// leave a walled global face in z unknown (halfway), as on the whole lattice.
pub struct SubdomainWalls<'a> {
    inner: &'a dyn WallDistance,
    dz: f64,
    nz: f64,
    periodic_z: bool,
}

impl WallDistance for SubdomainWalls<'_> {
    fn link_fraction(&self, x: [f64; 3], e: [f64; 3]) -> Option<f64> {
        let x = [x[0], x[1], x[2] + self.dz];
        let end = x[2] + e[2];
        if !self.periodic_z && !(0.0..=self.nz).contains(&end) {
            return None;
        }
        self.inner.link_fraction(x, e)
    }
}

/// Tags of the halo messages: the exchange and the side of the receiver the message arrives on
/// (0 lower, 1 upper).
fn tag(h: Halo, receiver_side: usize) -> u32 {
    2 * h as u32 + receiver_side as u32
}

/// Reused message buffers, per side: outgoing and incoming.
#[derive(Debug)]
pub struct HaloBuffers<T> {
    out: [Vec<T>; 2],
    inc: [Vec<T>; 2],
}

impl<T> Default for HaloBuffers<T> {
    fn default() -> Self {
        HaloBuffers { out: [Vec::new(), Vec::new()], inc: [Vec::new(), Vec::new()] }
    }
}

impl Subdomain {
    /// One halo exchange of `arrays` (each flagged whether it is a D3Q7 lattice), packed into one
    /// message per side. Every rank calls it at the same point of the step.
    pub fn exchange<T: Real>(&self, comm: &dyn Communicator, h: Halo, arrays: &mut [(&mut [T], bool)], buf: &mut HaloBuffers<T>) -> Result<()> {
        if comm.size() == 1 {
            return Ok(());
        }
        let shared: Vec<(&[T], bool)> = arrays.iter().map(|(a, q7)| (&**a, *q7)).collect();
        self.pack(h, &shared, buf);
        self.transfer(comm, h, buf, &mut || {})?;
        self.unpack(h, arrays, buf);
        Ok(())
    }

    /// The outgoing values of `h` from `arrays`, one message per side, into `buf` (and the
    /// incoming messages sized).
    pub fn pack<T: Real>(&self, h: Halo, arrays: &[(&[T], bool)], buf: &mut HaloBuffers<T>) {
        for k in 0..2 {
            buf.out[k].clear();
            let mut incoming = 0;
            for (a, q7) in arrays {
                let (from, to) = self.sides[k].lists(h, *q7);
                buf.out[k].extend(from.iter().map(|&i| a[i as usize]));
                incoming += to.len();
            }
            buf.inc[k].resize(incoming, T::zero());
        }
    }

    /// Send the packed messages of `h` and receive the neighbours', running `work` while they
    /// travel.
    pub fn transfer<T: Real>(&self, comm: &dyn Communicator, h: Halo, buf: &mut HaloBuffers<T>, work: &mut dyn FnMut()) -> Result<()> {
        let sides = &self.sides;
        let sends: Vec<(usize, u32, &[u8])> = (0..2).filter_map(|k| sides[k].peer.map(|p| (p, tag(h, 1 - k), to_bytes(&buf.out[k])))).collect();
        let [i0, i1] = &mut buf.inc;
        let mut recvs: Vec<(usize, u32, &mut [u8])> = Vec::with_capacity(2);
        if let Some(p) = sides[0].peer {
            recvs.push((p, tag(h, 0), to_bytes_mut(i0)));
        }
        if let Some(p) = sides[1].peer {
            recvs.push((p, tag(h, 1), to_bytes_mut(i1)));
        }
        comm.exchange_overlapped(&sends, &mut recvs, work)
    }

    /// Store the received messages of `h` into `arrays`.
    pub fn unpack<T: Real>(&self, h: Halo, arrays: &mut [(&mut [T], bool)], buf: &HaloBuffers<T>) {
        for k in 0..2 {
            let mut at = 0;
            for (a, q7) in arrays.iter_mut() {
                let (_, to) = self.sides[k].lists(h, *q7);
                for (&i, &v) in to.iter().zip(&buf.inc[k][at..]) {
                    a[i as usize] = v;
                }
                at += to.len();
            }
        }
    }
}

/// An AA solver on one subdomain, stepping in lockstep with its neighbours: every rank calls
/// the same methods in the same order. On a whole lattice (one rank) it is the plain solver.
pub struct DecomposedSolver<'c, T: Real> {
    pub solver: AaSolver<T>,
    pub sub: Subdomain,
    comm: &'c dyn Communicator,
    /// Fluid nodes of all subdomains.
    global_nodes: usize,
    buf: HaloBuffers<T>,
}

/// Populations as bytes, for a message.
fn to_bytes<T: Real>(v: &[T]) -> &[u8] {
    // SAFETY: `Real` is f32 or f64 (plain data, no padding, any bit pattern valid as bytes); the
    // byte slice covers exactly the same memory and borrows `v`.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u8, std::mem::size_of_val(v)) }
}

fn to_bytes_mut<T: Real>(v: &mut [T]) -> &mut [u8] {
    // SAFETY: as in `to_bytes`; f32 and f64 accept any bit pattern, so writing arbitrary bytes
    // leaves valid values.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut u8, std::mem::size_of_val(v)) }
}

impl<'c, T: Real> DecomposedSolver<'c, T> {
    /// A solver at rest on `lattice`, the one [`Subdomain::new`] built with `sub`.
    pub fn new(sub: Subdomain, lattice: SparseLattice, comm: &'c dyn Communicator) -> Result<Self> {
        if comm.size() != sub.slabs.len() {
            fail!(Parameter, "a lattice cut in {} subdomains run on {} ranks", sub.slabs.len(), comm.size());
        }
        let global_nodes = if comm.size() == 1 {
            lattice.len()
        } else {
            all_gather_f64(comm, &[lattice.len() as f64])?.iter().map(|c| c[0] as usize).sum()
        };
        // The populations, allocated next: refused with the sizes rather than aborted.
        let need = lattice.len() as u64 * (crate::d3q19::Q * std::mem::size_of::<T>()) as u64;
        rockvox_io::memory::ensure_fits(need, &format!("the flow solve's populations for {} pore nodes ({} B each; {}MPI ranks on other machines share them)", lattice.len(), crate::d3q19::Q * std::mem::size_of::<T>(), if std::mem::size_of::<T>() == 8 { "f32 halves them, " } else { "" }))?;
        Ok(DecomposedSolver { solver: AaSolver::new(lattice), sub, comm, global_nodes, buf: HaloBuffers::default() })
    }

    pub fn comm(&self) -> &'c dyn Communicator {
        self.comm
    }

    /// Fluid nodes of the whole lattice.
    pub fn global_nodes(&self) -> usize {
        self.global_nodes
    }

    /// Two steps on every subdomain, with the halo exchanged after each; the step sums (when
    /// `measure`) of the whole lattice, added in rank order.
    ///
    /// The halo of the even step travels while the interior nodes (those that read no ghost:
    /// [`SparseLattice::interior`]) take both their steps: the boundary nodes' even step goes
    /// first, their slots are sent, the interior steps, and the boundary nodes' odd step waits
    /// for the neighbours' slots. The odd step's halo, which the next even step needs at once,
    /// is exchanged before returning.
    pub fn step_pair<C: Collide<T>>(&mut self, op: &C, force: [T; 3], measure: bool) -> Result<Option<StepSums>> {
        if self.comm.size() == 1 {
            return Ok(self.solver.step_pair(op, force, measure));
        }
        let (n, b) = (self.solver.lattice().len(), self.solver.lattice().interior());
        self.solver.even_nodes(op, force, b..n);
        self.sub.pack(Halo::AfterEven, &[(&self.solver.f, false)], &mut self.buf);
        let mut inner = None;
        let solver = &mut self.solver;
        self.sub.transfer(self.comm, Halo::AfterEven, &mut self.buf, &mut || {
            solver.even_nodes(op, force, 0..b);
            inner = solver.odd_nodes(op, force, measure, 0..b);
        })?;
        self.sub.unpack(Halo::AfterEven, &mut [(&mut self.solver.f, false)], &self.buf);
        let outer = self.solver.odd_nodes(op, force, measure, b..n);
        self.solver.count_step_pair();
        self.sub.exchange(self.comm, Halo::AfterOdd, &mut [(&mut self.solver.f, false)], &mut self.buf)?;
        let sums = inner.zip(outer).map(|(mut a, o)| {
            a.add(&o);
            a
        });
        match sums {
            Some(s) if self.comm.size() > 1 => {
                let all = all_gather_f64(self.comm, &[s.mass, s.momentum[0], s.momentum[1], s.momentum[2], s.max_u2, s.finite as u8 as f64])?;
                let mut t = StepSums { finite: true, ..Default::default() };
                for v in &all {
                    t.add(&StepSums { mass: v[0], momentum: [v[1], v[2], v[3]], max_u2: v[4], finite: v[5] != 0.0 });
                }
                Ok(Some(t))
            }
            s => Ok(s),
        }
    }

    /// Total mass of the whole lattice (natural layout).
    pub fn mass(&self) -> Result<f64> {
        let m = self.solver.mass();
        if self.comm.size() == 1 {
            return Ok(m);
        }
        Ok(all_gather_f64(self.comm, &[m])?.iter().map(|v| v[0]).sum())
    }

    /// The least and largest node density of the whole lattice.
    pub fn density_range(&self) -> Result<(f64, f64)> {
        let (lo, hi) = self.solver.density_range();
        if self.comm.size() == 1 {
            return Ok((lo, hi));
        }
        Ok(all_gather_f64(self.comm, &[lo, hi])?.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| (a.0.min(v[0]), a.1.max(v[1]))))
    }

    /// Per-node values of width `w` (`values.len() = w · len()`) of every subdomain, in rank
    /// order, which is the whole lattice's node order (slabs follow z, nodes are raster-ordered
    /// within each), with their global voxel indices.
    pub fn gather(&self, values: &[f32], w: usize) -> Result<(Vec<u32>, Vec<f32>)> {
        gather_nodes(self.comm, &self.sub, self.solver.lattice(), values, w)
    }
}

/// The colour-gradient solver on one subdomain, cut as the single-phase one is. A step is
/// densities and φ (pass 1), the φ of the boundary layers into the neighbours' ghost nodes
/// (the gradient reads them), collisions (pass 2), and the population halo of its parity, with
/// the two D3Q7 mass lattices packed behind the D3Q19 populations in one message per side.
pub struct DecomposedColor<'c, T: Real> {
    pub solver: ColorSolver<T>,
    pub sub: Subdomain,
    comm: &'c dyn Communicator,
    buf: HaloBuffers<T>,
    global_nodes: usize,
}

impl<'c, T: Real> DecomposedColor<'c, T> {
    /// Rank `comm.rank()`'s part of a two-phase run on the whole domain's pore mask `fluid`,
    /// with the non-wetting fluid where `nonwetting` (as [`ColorSolver::new`]); a per-voxel
    /// wetting map is of the whole domain too.
    pub fn new(fluid: ArrayView3<bool>, nonwetting: ArrayView3<bool>, periodic: [bool; 3], wetting: &Wetting, params: ColorParams, comm: &'c dyn Communicator) -> Result<Self> {
        Self::from_layers(&fluid, &nonwetting, periodic, wetting, params, comm)
    }

    /// [`new`](Self::new), each rank reading only its own layers (and a ghost layer either
    /// side) of the pore space and of the non-wetting fluid. A per-voxel wetting map is still
    /// of the whole domain.
    pub fn from_layers(fluid: &dyn PoreLayers, nonwetting: &dyn PoreLayers, periodic: [bool; 3], wetting: &Wetting, params: ColorParams, comm: &'c dyn Communicator) -> Result<Self> {
        if fluid.shape() != nonwetting.shape() {
            fail!(Geometry, "phase volume {:?} differs from the pore volume {:?}", nonwetting.shape(), fluid.shape());
        }
        let (sub, lattice) = crate::slab_input::pore_subdomain(fluid, periodic, comm)?;
        let (nz, ny, nx) = fluid.shape();
        let nw = if sub.is_whole() { nonwetting.layers(0..nz)? } else { crate::slab_input::with_ghost_layers(nonwetting, sub.z.clone(), periodic[2])? };
        let nw = nw.as_standard_layout();
        let nw = nw.as_slice().unwrap();
        // Node voxels are local to the subdomain's layers, as is its copy of the fluid.
        let phi0: Vec<f64> = lattice.nodes().iter().map(|&v| if nw[v as usize] { 1.0 } else { -1.0 }).collect();
        let local_wetting = match wetting {
            Wetting::Uniform(p) => Wetting::Uniform(*p),
            Wetting::PerVoxel { phi_s, face } => {
                if phi_s.len() != nz * ny * nx {
                    fail!(Geometry, "wetting map of {} voxels for a {nx}x{ny}x{nz} domain", phi_s.len());
                }
                let layer = nx * ny;
                let layers = sub.local_layers();
                let global = |v: usize| layers[v / layer].map(|g| g * layer + v % layer);
                let n = layers.len() * layer;
                Wetting::PerVoxel { phi_s: (0..n).map(|v| global(v).map_or(f32::NAN, |g| phi_s[g])).collect(), face: *face }
            }
        };
        // Three lattices and four per-node arrays, allocated next: refused with the sizes rather
        // than aborted.
        let per_node = (crate::d3q19::Q + 14 + 4) * std::mem::size_of::<T>();
        rockvox_io::memory::ensure_fits(lattice.len() as u64 * per_node as u64, &format!("the colour model's populations for {} pore nodes ({per_node} B each; {}MPI ranks on other machines share them)", lattice.len(), if std::mem::size_of::<T>() == 8 { "--precision f32 halves them, " } else { "" }))?;
        let solver = ColorSolver::with_phase(lattice, &phi0, &local_wetting, params)?;
        let n = solver.lattice().len();
        let global_nodes = if comm.size() == 1 { n } else { all_gather_f64(comm, &[n as f64])?.iter().map(|v| v[0] as usize).sum() };
        Ok(DecomposedColor { solver, sub, comm, buf: HaloBuffers::default(), global_nodes })
    }

    pub fn comm(&self) -> &'c dyn Communicator {
        self.comm
    }

    /// Fluid nodes of the whole domain.
    pub fn global_nodes(&self) -> usize {
        self.global_nodes
    }

    /// Per-node values of width `w` of every subdomain in the whole domain's node order, with
    /// their voxels (see [`DecomposedSolver::gather`]).
    pub fn gather(&self, values: &[f32], w: usize) -> Result<(Vec<u32>, Vec<f32>)> {
        gather_nodes(self.comm, &self.sub, self.solver.lattice(), values, w)
    }

    /// One step of every subdomain; the whole domain's sums when `measure`, added in rank
    /// order.
    pub fn step(&mut self, measure: bool) -> Result<Option<PhaseSums>> {
        let odd = self.solver.steps() % 2 == 1;
        self.solver.densities_pass();
        {
            let (_, _, _, phi) = self.solver.halo_arrays();
            self.sub.exchange(self.comm, Halo::Layer, &mut [(phi, false)], &mut self.buf)?;
        }
        let sums = self.solver.collide_pass(measure);
        {
            let (f, a, b, _) = self.solver.halo_arrays();
            let h = if odd { Halo::AfterOdd } else { Halo::AfterEven };
            self.sub.exchange(self.comm, h, &mut [(f, false), (a, true), (b, true)], &mut self.buf)?;
        }
        match sums {
            Some(s) if self.comm.size() > 1 => {
                let mine = [s.mass_n, s.mass_w, s.volume_n, s.flux_n[0], s.flux_n[1], s.flux_n[2], s.flux_w[0], s.flux_w[1], s.flux_w[2], s.momentum[0], s.momentum[1], s.momentum[2], s.max_u2, s.finite as u8 as f64];
                let mut t = PhaseSums { finite: true, ..Default::default() };
                for v in all_gather_f64(self.comm, &mine)? {
                    t.add(&PhaseSums { mass_n: v[0], mass_w: v[1], volume_n: v[2], flux_n: [v[3], v[4], v[5]], flux_w: [v[6], v[7], v[8]], momentum: [v[9], v[10], v[11]], max_u2: v[12], finite: v[13] != 0.0 });
                }
                Ok(Some(t))
            }
            s => Ok(s),
        }
    }

    /// Each fluid's mass over the whole domain.
    pub fn masses(&self) -> Result<(f64, f64)> {
        let (n, w) = self.solver.masses();
        if self.comm.size() == 1 {
            return Ok((n, w));
        }
        Ok(all_gather_f64(self.comm, &[n, w])?.iter().fold((0.0, 0.0), |a, v| (a.0 + v[0], a.1 + v[1])))
    }

    /// φ per fluid node of the whole domain, in its node order, with the nodes' voxels.
    pub fn phase_field(&self) -> Result<(Vec<u32>, Vec<f32>)> {
        self.gather(&self.solver.fields().phi, 1)
    }
}

/// Per-node values of width `w` of every subdomain, in rank order (the whole lattice's node
/// order: slabs follow z, nodes are raster-ordered within each), with their global voxels.
fn gather_nodes(comm: &dyn Communicator, sub: &Subdomain, lattice: &SparseLattice, values: &[f32], w: usize) -> Result<(Vec<u32>, Vec<f32>)> {
    let voxels = sub.global_voxels(lattice);
    if comm.size() == 1 {
        return Ok((voxels, values.to_vec()));
    }
    // A subdomain holds its interior nodes before its boundary layers': sent in raster order,
    // the slabs in rank order are the whole lattice's node order.
    let mut order: Vec<usize> = (0..voxels.len()).collect();
    order.sort_unstable_by_key(|&k| voxels[k]);
    let mut mine: Vec<u8> = Vec::with_capacity(voxels.len() * (4 + 4 * w));
    mine.extend(order.iter().flat_map(|&k| voxels[k].to_le_bytes()));
    mine.extend(order.iter().flat_map(|&k| values[k * w..(k + 1) * w].iter().flat_map(|v| v.to_le_bytes())));
    let (mut vox, mut val) = (Vec::new(), Vec::new());
    for b in comm.all_gather(&mine)? {
        let n = b.len() / (4 + 4 * w);
        let (a, c) = b.split_at(4 * n);
        vox.extend(a.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())));
        val.extend(c.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())));
    }
    Ok((vox, val))
}
