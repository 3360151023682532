//! Interpolated bounce-back: solid walls at their true position along each link, not halfway.
//!
//! **Method** (Bouzidi, Firdaouss & Lallemand 2001, linear variant). A link from fluid node x
//! along e_i meets the wall at x + q e_i, 0 < q ≤ 1 (halfway bounce-back assumes q = ½, which
//! turns a sphere into a staircase whose drag is off by a few per cent even at radius 16). With
//! f* the post-collision populations at step t and ī = opp(i), the population returning to x is
//! - q < ½: f_ī(x, t+1) = 2q f*_i(x) + (1 − 2q) f*_i(x − e_i),
//! - q ≥ ½: f_ī(x, t+1) = f*_i(x)/(2q) + (1 − 1/(2q)) f*_ī(x).
//!
//! Both are convex combinations (stable for any q), and q = ½ is plain halfway bounce-back.
//!
//! **Why it fits the AA pattern with no extra storage.** A node gathers, at either step parity,
//! its plain bounce-back value f*_i(x) as the incoming f_ī, and the incoming f_i, which is
//! f*_i(x − e_i) streamed in from the upstream fluid node. So the q < ½ rule is a mix of two
//! gathered values *before* collision. The q ≥ ½ rule mixes two of the node's own post-collision
//! values, so it is applied *after* collision to the value written back. A link is interpolated
//! only where the node's opposite neighbour is fluid (so x − e_i exists and f*_ī streams away);
//! a node walled on both sides of a direction keeps halfway bounce-back there.
//!
//! **Cost.** The links are listed per batch of [`LANES`] nodes; a batch with none pays one
//! comparison. Mass is not conserved exactly (the interpolation leaks O(u·∇f) per link); the
//! permeability uses the measured mean density, and the report gives the drift.
//!
//! **Where q comes from.** Binary segmentations carry no sub-voxel wall position: they keep
//! halfway bounce-back. Generated media (sphere arrays, DEM packs, tubes) know their surfaces
//! and implement [`WallDistance`].

use super::collision::{Batch, Real, LANES};
use super::d3q19::{E, OPP, Q};
use super::sparse_lattice::{neighbour_voxel, SparseLattice};
use crate::geometry::WallDistance;
use rayon::prelude::*;

/// One interpolated link of a batch: node `lane`, moving direction `dir` towards the wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    pub lane: u8,
    pub dir: u8,
    /// q < ½: mixed before collision, weight `a` = 2q on the bounced value; q > ½: after
    /// collision, weight `a` = 1/(2q) on f*_i.
    pub before: bool,
    pub a: f64,
}

/// The interpolated links of a lattice, grouped by batch.
#[derive(Clone, Debug, Default)]
pub struct CurvedLinks {
    start: Vec<u32>,
    links: Vec<Link>,
}

impl CurvedLinks {
    /// No links.
    pub const fn empty() -> CurvedLinks {
        CurvedLinks { start: Vec::new(), links: Vec::new() }
    }
    /// Query `walls` for every bounce-back link of `lattice` whose far end is a solid voxel
    /// inside the domain (links leaving through a walled face stay halfway).
    pub fn build(lattice: &SparseLattice, walls: &dyn WallDistance) -> CurvedLinks {
        let [nz, ny, nx] = lattice.shape;
        let dims = [nx, ny, nz];
        let n = lattice.len();
        let st = lattice.stride;
        let t = &lattice.table;
        let bounces = |j: usize, k: usize| t.slot(j, k) as usize == OPP[j] * st + k;
        let per_batch: Vec<Vec<Link>> = (0..n.div_ceil(LANES))
            .into_par_iter()
            .map(|b| {
                let mut out = Vec::new();
                for k in b * LANES..((b + 1) * LANES).min(n) {
                    let v = lattice.nodes[k] as usize;
                    let x = [(v % nx) as f64 + 0.5, ((v / nx) % ny) as f64 + 0.5, (v / (nx * ny)) as f64 + 0.5];
                    for j in 1..Q {
                        if !bounces(j, k) || bounces(OPP[j], k) || neighbour_voxel(v, j, dims, lattice.periodic).is_none() {
                            continue;
                        }
                        let e = E[j].map(|c| c as f64);
                        let Some(q) = walls.link_fraction(x, e) else { continue };
                        let q = q.clamp(1e-6, 1.0);
                        if (q - 0.5).abs() < 1e-12 {
                            continue;
                        }
                        let (before, a) = if q < 0.5 { (true, 2.0 * q) } else { (false, 0.5 / q) };
                        out.push(Link { lane: (k % LANES) as u8, dir: j as u8, before, a });
                    }
                }
                out
            })
            .collect();
        let mut start = Vec::with_capacity(per_batch.len() + 1);
        let mut links = Vec::new();
        for v in per_batch {
            start.push(links.len() as u32);
            links.extend(v);
        }
        start.push(links.len() as u32);
        CurvedLinks { start, links }
    }
    /// The links of batch `b`.
    #[inline(always)]
    pub fn batch(&self, b: usize) -> &[Link] {
        &self.links[self.start[b] as usize..self.start[b + 1] as usize]
    }
    pub fn len(&self) -> usize {
        self.links.len()
    }
    /// The number of batches the links are grouped by.
    pub fn batches(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }
    pub fn bytes(&self) -> usize {
        4 * self.start.len() + std::mem::size_of::<Link>() * self.links.len()
    }
}

#[inline(always)]
fn mix<T: Real>(a: f64, x: T, y: T) -> T {
    let a = T::c(a);
    a * x + (T::one() - a) * y
}

/// The q < ½ links of a batch, on the gathered (pre-collision) populations.
#[inline(always)]
pub fn before_collision<T: Real>(g: &mut Batch<T>, links: &[Link]) {
    for k in links.iter().filter(|k| k.before) {
        let (i, l) = (k.dir as usize, k.lane as usize);
        g[OPP[i]][l] = mix(k.a, g[OPP[i]][l], g[i][l]);
    }
}

/// The q > ½ links of a batch, on the post-collision populations about to be written.
#[inline(always)]
pub fn after_collision<T: Real>(g: &mut Batch<T>, links: &[Link]) {
    for k in links.iter().filter(|k| !k.before) {
        let (i, l) = (k.dir as usize, k.lane as usize);
        g[i][l] = mix(k.a, g[i][l], g[OPP[i]][l]);
    }
}

/// [`before_collision`] for the one node in `lane`.
#[inline(always)]
pub fn before_collision_node<T: Real>(g: &mut [T; Q], links: &[Link], lane: usize) {
    for k in links.iter().filter(|k| k.before && k.lane as usize == lane) {
        let i = k.dir as usize;
        g[OPP[i]] = mix(k.a, g[OPP[i]], g[i]);
    }
}

/// [`after_collision`] for the one node in `lane`.
#[inline(always)]
pub fn after_collision_node<T: Real>(g: &mut [T; Q], links: &[Link], lane: usize) {
    for k in links.iter().filter(|k| !k.before && k.lane as usize == lane) {
        let i = k.dir as usize;
        g[i] = mix(k.a, g[i], g[OPP[i]]);
    }
}
