//! Each rank's input: the layers of its own slab, read from the volume, and which of their pore
//! voxels belong to the clusters that connect the driven faces, found without any rank holding
//! the whole image.
//!
//! A permeability run keeps only the percolating pore space (closed pores and dead-end clusters
//! that touch one face only carry no flow). On one process that is a labelling of the whole
//! mask ([`rockvox_morphology::connectivity::percolating_mask`]). Here each rank labels its own
//! layers, and the clusters are joined across the slab interfaces:
//!
//! 1. each rank labels its slab (18-connectivity, periodic in-plane as the run is, never in z)
//!    and marks, per label, whether it touches the inlet and the outlet face of the driven axis;
//! 2. each rank sends its top layer's labels to the rank above, and pairs every label of its
//!    own bottom layer with the labels of the rank below that touch it across the interface
//!    (the five 18-neighbours one layer down), wrapping from the top slab to the bottom one when
//!    z is periodic and not the driven axis;
//! 3. the labels on slab boundaries, their face marks and the pairs are gathered on every rank,
//!    joined by union–find, and every rank keeps the voxels whose cluster touches both faces.
//!
//! Labels that touch neither boundary layer of their slab are decided locally, so what travels
//! is one layer of labels to one neighbour, and the boundary clusters (few: most boundary voxels
//! belong to the one connected pore space). The result equals the whole-image labelling voxel
//! for voxel (tested on 1–4 slabs).

use crate::communicator::Communicator;
use crate::domain_decomposition::{balanced_slabs, Subdomain};
use crate::error::{fail, Result};
use crate::sparse_lattice::SparseLattice;
use ndarray::{concatenate, s, Array3, ArrayView3, Axis};
use rockvox_morphology::connectivity::{label, Connectivity};
use std::collections::HashMap;
use std::ops::Range;

/// A volume's pore mask, read layer by layer: all a rank reads of its input is the layers of its
/// slab and one more on either side. A file format that can seek to a layer (raw, MetaImage,
/// npy, HDF5 hyperslabs) implements it in the I/O layer; an array in memory implements it here.
pub trait PoreLayers: Sync {
    /// `(nz, ny, nx)` of the whole volume.
    fn shape(&self) -> (usize, usize, usize);
    /// The pore mask (`true` = pore) of the global layers `z`, `[z][y][x]`.
    fn layers(&self, z: Range<usize>) -> Result<Array3<bool>>;
}

impl PoreLayers for ArrayView3<'_, bool> {
    fn shape(&self) -> (usize, usize, usize) {
        self.dim()
    }
    fn layers(&self, z: Range<usize>) -> Result<Array3<bool>> {
        Ok(self.slice(s![z, .., ..]).to_owned())
    }
}

impl PoreLayers for Array3<bool> {
    fn shape(&self) -> (usize, usize, usize) {
        self.dim()
    }
    fn layers(&self, z: Range<usize>) -> Result<Array3<bool>> {
        self.view().layers(z)
    }
}

/// The sample followed by its mirror image along array axis `ax` (0 = z, 1 = y, 2 = x): the
/// mirrored domain of a run along that axis, read as its layers are asked for.
pub struct MirroredLayers<'a> {
    pub inner: &'a dyn PoreLayers,
    pub ax: usize,
}

impl PoreLayers for MirroredLayers<'_> {
    fn shape(&self) -> (usize, usize, usize) {
        let (nz, ny, nx) = self.inner.shape();
        match self.ax {
            0 => (2 * nz, ny, nx),
            1 => (nz, 2 * ny, nx),
            _ => (nz, ny, 2 * nx),
        }
    }
    fn layers(&self, z: Range<usize>) -> Result<Array3<bool>> {
        if self.ax != 0 {
            let a = self.inner.layers(z)?;
            let mut r = a.clone();
            r.invert_axis(Axis(self.ax));
            return Ok(concatenate(Axis(self.ax), &[a.view(), r.view()]).unwrap());
        }
        // Layer g of the doubled z is layer g below nz, and layer 2nz − 1 − g above.
        let nz = self.inner.shape().0;
        let lower = z.start.min(nz)..z.end.min(nz);
        let upper = z.start.max(nz)..z.end.max(nz);
        let mut parts = Vec::new();
        if !lower.is_empty() {
            parts.push(self.inner.layers(lower)?);
        }
        if !upper.is_empty() {
            let mut r = self.inner.layers(2 * nz - upper.end..2 * nz - upper.start)?;
            r.invert_axis(Axis(0));
            parts.push(r);
        }
        let views: Vec<_> = parts.iter().map(|p| p.view()).collect();
        Ok(concatenate(Axis(0), &views).unwrap())
    }
}

/// `parts` slabs of `nz` layers of about equal thickness (the first cut, before the pore counts
/// per layer are known).
pub fn even_slabs(nz: usize, parts: usize) -> Result<Vec<Range<usize>>> {
    if parts == 0 || parts > nz {
        fail!(Parameter, "{parts} subdomains for {nz} layers along z: use between 1 and {nz} ranks");
    }
    Ok((0..parts).map(|r| r * nz / parts..(r + 1) * nz / parts).collect())
}

/// The layers `z` with one more on either side: the neighbouring layers where they exist (or
/// across a periodic z face), solid beyond a walled one.
pub fn with_ghost_layers(src: &dyn PoreLayers, z: Range<usize>, periodic_z: bool) -> Result<Array3<bool>> {
    let (nz, ny, nx) = src.shape();
    let owned = src.layers(z.clone())?;
    let ghost = |g: isize| -> Result<Array3<bool>> {
        if (0..nz as isize).contains(&g) || periodic_z {
            let g = g.rem_euclid(nz as isize) as usize;
            src.layers(g..g + 1)
        } else {
            Ok(Array3::from_elem((1, ny, nx), false))
        }
    };
    let (lo, hi) = (ghost(z.start as isize - 1)?, ghost(z.end as isize)?);
    Ok(concatenate(Axis(0), &[lo.view(), owned.view(), hi.view()]).unwrap())
}

/// Pore voxels and pore–solid voxel faces (periodic wrap on every axis, as
/// [`crate::permeability::interface_faces`] counts them) of the whole volume, each rank
/// counting its own slab `z`, summed in rank order.
pub fn pore_counts(src: &dyn PoreLayers, z: Range<usize>, comm: &dyn Communicator) -> Result<(u64, u64)> {
    let ext = with_ghost_layers(src, z, true)?;
    let (nze, ny, nx) = ext.dim();
    let (mut pores, mut faces) = (0u64, 0u64);
    for zl in 1..nze - 1 {
        for y in 0..ny {
            for x in 0..nx {
                if !ext[[zl, y, x]] {
                    continue;
                }
                pores += 1;
                let n = [ext[[zl + 1, y, x]], ext[[zl - 1, y, x]], ext[[zl, (y + 1) % ny, x]], ext[[zl, (y + ny - 1) % ny, x]], ext[[zl, y, (x + 1) % nx]], ext[[zl, y, (x + nx - 1) % nx]]];
                faces += n.iter().filter(|&&p| !p).count() as u64;
            }
        }
    }
    let all = comm.all_gather(&[pores.to_le_bytes(), faces.to_le_bytes()].concat())?;
    let sum = |k: usize| all.iter().map(|b| u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().unwrap())).sum::<u64>();
    Ok((sum(0), sum(1)))
}

/// The ranks below and above slab `rank` (across a periodic z face from the first and the last
/// slab when `periodic_z`; `None` at a walled face).
fn neighbours(slabs: &[Range<usize>], rank: usize, periodic_z: bool) -> (Option<usize>, Option<usize>) {
    let (z, parts, nz) = (&slabs[rank], slabs.len(), slabs.last().map_or(0, |r| r.end));
    let lower = if z.start > 0 { Some(rank - 1) } else if periodic_z { Some(parts - 1) } else { None };
    let upper = if z.end < nz { Some(rank + 1) } else if periodic_z { Some(0) } else { None };
    (lower, upper)
}

/// The true voxels per layer of the whole domain, from each rank's consecutive layers `mine`.
fn per_layer_counts(mine: &Array3<bool>, comm: &dyn Communicator) -> Result<Vec<usize>> {
    let bytes: Vec<u8> = mine.outer_iter().flat_map(|l| (l.iter().filter(|&&f| f).count() as u64).to_le_bytes()).collect();
    Ok(comm.all_gather(&bytes)?.iter().flat_map(|b| b.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().unwrap()) as usize).collect::<Vec<_>>()).collect())
}

/// Tags of this module's messages (apart from the halo's).
const TAG_LABELS: u32 = 100;
const TAG_LAYER: [u32; 2] = [101, 102];

/// The percolating pore space along `axis` (0 = x, 1 = y, 2 = z) of this rank's slab
/// `slabs[comm.rank()]` of `src`: the voxels of clusters that connect the two faces normal to
/// `axis`, with 18-connectivity, periodic along the other axes where `periodic` says. Equal to
/// [`rockvox_morphology::connectivity::percolating_mask`] of the whole volume, cut to the slab.
///
/// ```
/// use ndarray::{s, Array3};
/// use rockvox_lbm::communicator::Solo;
/// use rockvox_lbm::slab_input::percolating_slab;
/// // A channel along x, and a pocket that opens to the inlet only.
/// let mut pore = Array3::from_elem((3, 4, 6), false);
/// pore.slice_mut(s![1, 1, ..]).fill(true);
/// pore.slice_mut(s![0, 3, 0..2]).fill(true);
/// let kept = percolating_slab(&pore, &[0..3], 0, [false; 3], &Solo).unwrap();
/// assert!(kept[[1, 1, 3]] && !kept[[0, 3, 0]]);
/// ```
pub fn percolating_slab(src: &dyn PoreLayers, slabs: &[Range<usize>], axis: usize, periodic: [bool; 3], comm: &dyn Communicator) -> Result<Array3<bool>> {
    let (rank, parts) = (comm.rank(), comm.size());
    if slabs.len() != parts {
        fail!(Parameter, "{} slabs for {parts} ranks", slabs.len());
    }
    let nz = src.shape().0;
    let z = slabs[rank].clone();
    let m = src.layers(z.clone())?;
    let (nzl, ny, nx) = m.dim();
    let mut per = periodic;
    per[axis] = false;
    let c = label(m.view(), Connectivity::Eighteen, [per[0], per[1], false]);
    let l = &c.labels;
    // Which face of the driven axis each label touches (bit 0 inlet, bit 1 outlet).
    let mut faces = vec![0u8; c.count + 1];
    let mut mark = |lab: u32, bit: u8| faces[lab as usize] |= bit;
    match axis {
        0 => {
            for zl in 0..nzl {
                for y in 0..ny {
                    mark(l[[zl, y, 0]], 1);
                    mark(l[[zl, y, nx - 1]], 2);
                }
            }
        }
        1 => {
            for zl in 0..nzl {
                for x in 0..nx {
                    mark(l[[zl, 0, x]], 1);
                    mark(l[[zl, ny - 1, x]], 2);
                }
            }
        }
        _ => {
            for (at, zl, bit) in [(0, 0, 1u8), (nz, nzl - 1, 2u8)] {
                if (at == 0 && z.start == 0) || (at == nz && z.end == nz) {
                    l.slice(s![zl, .., ..]).iter().for_each(|&lab| mark(lab, bit));
                }
            }
        }
    }
    faces[0] = 0;
    // The neighbours across the slab's two interfaces.
    let wrap = per[2];
    let (lower, upper) = neighbours(slabs, rank, wrap);
    let layer_bytes = |zl: usize| -> Vec<u8> { l.slice(s![zl, .., ..]).iter().flat_map(|v| v.to_le_bytes()).collect() };
    let mut below = vec![0u8; if lower.is_some() { 4 * nx * ny } else { 0 }];
    match (lower, upper) {
        (Some(lo), _) if lo == rank => below = layer_bytes(nzl - 1),
        _ => {
            let top = layer_bytes(nzl - 1);
            let sends: Vec<(usize, u32, &[u8])> = upper.map(|u| (u, TAG_LABELS, top.as_slice())).into_iter().collect();
            let mut recvs: Vec<(usize, u32, &mut [u8])> = lower.map(|lo| (lo, TAG_LABELS, below.as_mut_slice())).into_iter().collect();
            comm.exchange(&sends, &mut recvs)?;
        }
    }
    let below: Vec<u32> = below.chunks_exact(4).map(|b| u32::from_le_bytes(b.try_into().unwrap())).collect();
    // Global ids: each rank's labels after those of the ranks before it.
    let counts = comm.all_gather(&(c.count as u64).to_le_bytes())?;
    let counts: Vec<u64> = counts.iter().map(|b| u64::from_le_bytes(b[..8].try_into().unwrap())).collect();
    let offset: Vec<u64> = counts.iter().scan(0u64, |acc, &n| {
        let o = *acc;
        *acc += n;
        Some(o)
    }).collect();
    // Pairs across the lower interface: (own label, the lower rank's label), deduplicated.
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    if lower.is_some() {
        let inplane = |i: usize, d: isize, n: usize, p: bool| -> Option<usize> {
            let j = i as isize + d;
            if (0..n as isize).contains(&j) {
                Some(j as usize)
            } else if p && n > 1 {
                Some(j.rem_euclid(n as isize) as usize)
            } else {
                None
            }
        };
        for y in 0..ny {
            for x in 0..nx {
                let a = l[[0, y, x]];
                if a == 0 {
                    continue;
                }
                for (dy, dx) in [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)] {
                    if let (Some(yy), Some(xx)) = (inplane(y, dy, ny, per[1]), inplane(x, dx, nx, per[0])) {
                        let b = below[yy * nx + xx];
                        if b != 0 {
                            pairs.push((a, b));
                        }
                    }
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
    }
    // The labels on either boundary layer, with their face marks.
    let mut on_boundary = vec![false; c.count + 1];
    for zl in [0, nzl - 1] {
        l.slice(s![zl, .., ..]).iter().for_each(|&lab| on_boundary[lab as usize] = true);
    }
    on_boundary[0] = false;
    let boundary: Vec<u32> = (1..=c.count as u32).filter(|&k| on_boundary[k as usize]).collect();
    let mut msg = Vec::with_capacity(8 + 5 * boundary.len() + 16 * pairs.len());
    msg.extend((boundary.len() as u64).to_le_bytes());
    for &k in &boundary {
        msg.extend((offset[rank] + k as u64).to_le_bytes());
        msg.push(faces[k as usize]);
    }
    let lower_offset = lower.map_or(0, |lo| offset[lo]);
    for &(a, b) in &pairs {
        msg.extend((offset[rank] + a as u64).to_le_bytes());
        msg.extend((lower_offset + b as u64).to_le_bytes());
    }
    let all = comm.all_gather(&msg)?;
    // Union–find over every rank's boundary labels, in rank order (so every rank builds the same).
    let mut id: HashMap<u64, usize> = HashMap::new();
    let mut mark_of: Vec<u8> = Vec::new();
    let mut edges: Vec<(u64, u64)> = Vec::new();
    for b in &all {
        let n = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
        for k in 0..n {
            let at = 8 + 9 * k;
            let g = u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
            id.insert(g, mark_of.len());
            mark_of.push(b[at + 8]);
        }
        for e in b[8 + 9 * n..].chunks_exact(16) {
            edges.push((u64::from_le_bytes(e[..8].try_into().unwrap()), u64::from_le_bytes(e[8..].try_into().unwrap())));
        }
    }
    let mut parent: Vec<usize> = (0..mark_of.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (a, b) in edges {
        let (ra, rb) = (root(&mut parent, id[&a]), root(&mut parent, id[&b]));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            parent[hi] = lo;
            mark_of[lo] |= mark_of[hi];
        }
    }
    let mut keep: Vec<bool> = faces.iter().map(|&f| f == 3).collect();
    for &k in &boundary {
        let r = root(&mut parent, id[&(offset[rank] + k as u64)]);
        keep[k as usize] = mark_of[r] == 3;
    }
    Ok(l.mapv(|lab| keep[lab as usize]))
}

/// `owned` (this rank's layers of a mask) with its neighbours' boundary layers around it: the
/// ghost layers of [`crate::domain_decomposition::Subdomain::from_layers`], solid beyond a
/// walled z face.
pub fn exchange_ghost_layers(owned: &Array3<bool>, slabs: &[Range<usize>], periodic_z: bool, comm: &dyn Communicator) -> Result<Array3<bool>> {
    let (rank, parts) = (comm.rank(), comm.size());
    let (nzl, ny, nx) = owned.dim();
    let (lower, upper) = neighbours(slabs, rank, periodic_z);
    let bytes = |zl: usize| -> Vec<u8> { owned.slice(s![zl, .., ..]).iter().map(|&b| b as u8).collect() };
    let (first, last) = (bytes(0), bytes(nzl - 1));
    let mut got = [vec![0u8; nx * ny], vec![0u8; nx * ny]];
    if parts == 1 {
        if periodic_z {
            got = [last.clone(), first.clone()];
        }
    } else {
        // Side 0 (the ghost below) receives the lower rank's last layer; side 1 the upper's first.
        let mut sends: Vec<(usize, u32, &[u8])> = Vec::new();
        if let Some(lo) = lower {
            sends.push((lo, TAG_LAYER[1], &first));
        }
        if let Some(up) = upper {
            sends.push((up, TAG_LAYER[0], &last));
        }
        let [g0, g1] = &mut got;
        let mut recvs: Vec<(usize, u32, &mut [u8])> = Vec::new();
        if let Some(lo) = lower {
            recvs.push((lo, TAG_LAYER[0], g0.as_mut_slice()));
        }
        if let Some(up) = upper {
            recvs.push((up, TAG_LAYER[1], g1.as_mut_slice()));
        }
        comm.exchange(&sends, &mut recvs)?;
    }
    let mut ext = Array3::from_elem((nzl + 2, ny, nx), false);
    ext.slice_mut(s![1..nzl + 1, .., ..]).assign(owned);
    for (k, zl) in [(0, 0), (1, nzl + 1)] {
        let present = if k == 0 { lower.is_some() } else { upper.is_some() };
        if present {
            for (v, &b) in ext.slice_mut(s![zl, .., ..]).iter_mut().zip(&got[k]) {
                *v = b != 0;
            }
        }
    }
    Ok(ext)
}

/// Rank `comm.rank()`'s subdomain of the percolating pore space of `src` along `axis`, from its
/// own layers only, and the whole domain's count of percolating nodes; `None` when no cluster
/// connects the driven faces.
///
/// The slabs are balanced by percolating nodes, which are known only after the clusters are:
/// so the clusters are found once on slabs of equal thickness, for the counts per layer, and
/// again on the balanced slabs (reading is cheap beside the lattice; moving layers between
/// arbitrary ranks is not what the ranks' neighbour exchange does).
pub fn percolating_subdomain(src: &dyn PoreLayers, axis: usize, periodic: [bool; 3], comm: &dyn Communicator) -> Result<Option<(Subdomain, SparseLattice, usize)>> {
    let (rank, parts) = (comm.rank(), comm.size());
    let nz = src.shape().0;
    let even = even_slabs(nz, parts)?;
    let first = percolating_slab(src, &even, axis, periodic, comm)?;
    let per_layer = per_layer_counts(&first, comm)?;
    let nf: usize = per_layer.iter().sum();
    if nf == 0 {
        return Ok(None);
    }
    let slabs = balanced_slabs(&per_layer, parts)?;
    let owned = if slabs == even { first } else { percolating_slab(src, &slabs, axis, periodic, comm)? };
    let ext = if parts == 1 { owned } else { exchange_ghost_layers(&owned, &slabs, periodic[2], comm)? };
    let (sub, lattice) = Subdomain::from_layers(ext, &per_layer, slabs, rank, periodic)?;
    Ok(Some((sub, lattice, nf)))
}

/// Rank `comm.rank()`'s subdomain of every pore voxel of `src` (a two-phase run keeps them all),
/// from its own layers: the slabs balanced by pore voxels, counted on slabs of equal thickness
/// first, and the rank's layers read with a ghost layer either side.
pub fn pore_subdomain(src: &dyn PoreLayers, periodic: [bool; 3], comm: &dyn Communicator) -> Result<(Subdomain, SparseLattice)> {
    let (rank, parts) = (comm.rank(), comm.size());
    let nz = src.shape().0;
    let even = even_slabs(nz, parts)?;
    let per_layer = per_layer_counts(&src.layers(even[rank].clone())?, comm)?;
    if per_layer.iter().all(|&c| c == 0) {
        fail!(Geometry, "no pore voxel: a flow run needs pore space");
    }
    let slabs = balanced_slabs(&per_layer, parts)?;
    let ext = if parts == 1 { src.layers(0..nz)? } else { with_ghost_layers(src, slabs[rank].clone(), periodic[2])? };
    Subdomain::from_layers(ext, &per_layer, slabs, rank, periodic)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::communicator::ThreadGroup;
    use rockvox_morphology::connectivity::percolating_mask;

    fn random_mask(shape: (usize, usize, usize), fill: f64, seed: u64) -> Array3<bool> {
        let mut s = seed;
        Array3::from_shape_simple_fn(shape, || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f64 / (1u64 << 31) as f64) < fill
        })
    }

    fn on_ranks<T: Send>(parts: usize, f: impl Fn(&dyn Communicator) -> T + Sync) -> Vec<T> {
        std::thread::scope(|s| {
            let hs: Vec<_> = ThreadGroup::new(parts).into_iter().map(|c| {
                let f = &f;
                s.spawn(move || f(&c))
            }).collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        })
    }

    #[test]
    fn equals_the_whole_image_labelling_on_any_cut() {
        // Near the percolation threshold of 18-connectivity, so clusters are many and long.
        for (seed, fill) in [(1u64, 0.16), (2, 0.2), (3, 0.25)] {
            let m = random_mask((13, 9, 10), fill, seed);
            for axis in 0..3 {
                for periodic in [[true; 3], [false; 3], [false, true, true]] {
                    let whole = percolating_mask(m.view(), axis, Connectivity::Eighteen, periodic);
                    for parts in 1..=4 {
                        let slabs = even_slabs(13, parts).unwrap();
                        let got = on_ranks(parts, |c| percolating_slab(&m, &slabs, axis, periodic, c).unwrap());
                        let views: Vec<_> = got.iter().map(|a| a.view()).collect();
                        let joined = concatenate(Axis(0), &views).unwrap();
                        assert_eq!(joined, whole, "seed {seed} axis {axis} periodic {periodic:?} on {parts} slabs");
                    }
                }
            }
        }
    }

    #[test]
    fn a_path_through_every_slab_and_back() {
        // A channel along x that exists only as a U: in at x = 0 on the top layer, down through
        // every slab at x = 2, out at the last x on the bottom layer; and a dead end hanging off it.
        let (nz, ny, nx) = (12, 3, 6);
        let mut m = Array3::from_elem((nz, ny, nx), false);
        m.slice_mut(s![nz - 1, 1, 0..3]).fill(true);
        m.slice_mut(s![.., 1, 2]).fill(true);
        m.slice_mut(s![0, 1, 2..]).fill(true);
        m[[5, 0, 2]] = true;
        let whole = percolating_mask(m.view(), 0, Connectivity::Eighteen, [false; 3]);
        // 3 on top, 12 down, 4 at the bottom, 2 of them shared, and the dead end.
        assert_eq!(whole.iter().filter(|&&k| k).count(), 3 + 12 + 4 - 2 + 1);
        for parts in 1..=4 {
            let slabs = even_slabs(nz, parts).unwrap();
            let got = on_ranks(parts, |c| percolating_slab(&m, &slabs, 0, [false; 3], c).unwrap());
            let views: Vec<_> = got.iter().map(|a| a.view()).collect();
            assert_eq!(concatenate(Axis(0), &views).unwrap(), whole, "{parts} slabs");
        }
        // Cut the U at one slab interface: nothing percolates.
        m[[6, 1, 2]] = false;
        let slabs = even_slabs(nz, 2).unwrap();
        let got = on_ranks(2, |c| percolating_slab(&m, &slabs, 0, [false; 3], c).unwrap());
        assert!(got.iter().all(|a| a.iter().all(|&k| !k)));
    }

    #[test]
    fn joined_only_through_the_periodic_z_face() {
        // Inlet half at the bottom, outlet half at the top, touching only across z = 0 / nz.
        let (nz, ny, nx) = (8, 2, 6);
        let mut m = Array3::from_elem((nz, ny, nx), false);
        m.slice_mut(s![0, 0, 0..3]).fill(true);
        m.slice_mut(s![nz - 1, 0, 2..]).fill(true);
        for (periodic, expect) in [([true; 3], 7), ([true, true, false], 0)] {
            assert_eq!(percolating_mask(m.view(), 0, Connectivity::Eighteen, periodic).iter().filter(|&&k| k).count(), expect);
            for parts in 1..=3 {
                let slabs = even_slabs(nz, parts).unwrap();
                let got = on_ranks(parts, |c| percolating_slab(&m, &slabs, 0, periodic, c).unwrap());
                assert_eq!(got.iter().map(|a| a.iter().filter(|&&k| k).count()).sum::<usize>(), expect, "{parts} slabs, {periodic:?}");
            }
        }
    }

    #[test]
    fn counts_and_ghosts_match_the_whole_volume() {
        let m = random_mask((11, 7, 5), 0.4, 9);
        let faces = crate::permeability::interface_faces(&m) as u64;
        let pores = m.iter().filter(|&&p| p).count() as u64;
        for parts in 1..=4 {
            let slabs = even_slabs(11, parts).unwrap();
            let got = on_ranks(parts, |c| pore_counts(&m, slabs[c.rank()].clone(), c).unwrap());
            assert!(got.iter().all(|&g| g == (pores, faces)), "{parts} slabs: {got:?}");
            for periodic_z in [true, false] {
                let ext = on_ranks(parts, |c| exchange_ghost_layers(&m.layers(slabs[c.rank()].clone()).unwrap(), &slabs, periodic_z, c).unwrap());
                for (r, e) in ext.iter().enumerate() {
                    assert_eq!(*e, with_ghost_layers(&m, slabs[r].clone(), periodic_z).unwrap(), "{parts} slabs, rank {r}, periodic z {periodic_z}");
                }
            }
        }
    }

    #[test]
    fn mirrored_layers_read_the_doubled_domain() {
        let m = random_mask((5, 4, 3), 0.5, 4);
        for ax in 0..3 {
            let mut r = m.clone();
            r.invert_axis(Axis(ax));
            let full = concatenate(Axis(ax), &[m.view(), r.view()]).unwrap();
            let mm = MirroredLayers { inner: &m, ax };
            assert_eq!(mm.shape(), full.dim());
            let nz = full.dim().0;
            for a in 0..nz {
                for b in a + 1..=nz {
                    assert_eq!(mm.layers(a..b).unwrap(), full.slice(s![a..b, .., ..]), "axis {ax}, layers {a}..{b}");
                }
            }
        }
    }
}
