//! Pore bodies, throats and coordination from the medial axis.
//!
//! **Algorithm.** On the skeleton (see [`crate::skeleton`]):
//! 1. *Junction* voxels have three or more skeleton 26-neighbours; 26-connected junction voxels
//!    form a junction cluster.
//! 2. Clusters closer than the larger of their inscribed radii are merged into one pore body
//!    (thinning splits a wide intersection into several nearby junctions); a k-d tree (kiddo)
//!    finds the candidate pairs.
//! 3. The remaining skeleton voxels form branches (26-connected). A branch that ends on two
//!    different bodies is a throat between them; one that joins a body to a face of the volume
//!    (ending within its inscribed radius of the face, where thinning retracts it) is a boundary
//!    throat; dead ends inside the volume and loops on one body are not throats.
//! 4. The body radius is the largest distance-map value on its junction voxels (the maximal
//!    inscribed sphere, as in Sheppard et al. 2005 and Dong & Blunt 2009); the throat radius is
//!    the smallest value along its branch; a body's coordination is its number of throats.
//!
//! Radii are in the units of the distance map passed in (voxels for unit spacing).

use crate::connectivity::{label, Connectivity};
use crate::skeleton::neighbour_counts;
use ndarray::Array3;

#[derive(Clone, Debug, PartialEq)]
pub struct PoreBody {
    /// Voxel `(x, y, z)` of the largest inscribed sphere among the body's junction voxels.
    pub centre: [usize; 3],
    pub radius: f64,
    pub junction_voxels: usize,
    pub coordination: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Throat {
    /// The bodies it joins; `None` for the second when it leaves through a face of the volume.
    pub bodies: (usize, Option<usize>),
    pub radius: f64,
    /// Skeleton voxels along the branch.
    pub length: usize,
}

#[derive(Clone, Debug, Default)]
pub struct PoreNetwork {
    pub bodies: Vec<PoreBody>,
    pub throats: Vec<Throat>,
    /// Branches that end inside the volume without reaching a second body.
    pub dead_ends: usize,
}

fn find(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

/// Extract the pore network from a skeleton and the distance map `dist` (distance to solid, not
/// squared) of the same shape.
pub fn pore_network(skel: &Array3<bool>, dist: &Array3<f32>) -> PoreNetwork {
    let (nz, ny, nx) = skel.dim();
    let counts = neighbour_counts(skel);
    let junction = counts.mapv(|c| c >= 3);
    let jc = label(junction.view(), Connectivity::TwentySix, [false; 3]);
    let nj = jc.count;
    // Per cluster: the voxel of largest distance.
    let mut best: Vec<(f32, [usize; 3])> = vec![(f32::NEG_INFINITY, [0; 3]); nj];
    for ((z, y, x), &l) in jc.labels.indexed_iter() {
        if l > 0 {
            let b = &mut best[l as usize - 1];
            if dist[[z, y, x]] > b.0 {
                *b = (dist[[z, y, x]], [x, y, z]);
            }
        }
    }
    // Merge clusters whose centres are closer than the larger inscribed radius.
    let mut parent: Vec<usize> = (0..nj).collect();
    if nj > 1 {
        use kiddo::{KdTree, SquaredEuclidean};
        let mut tree: KdTree<f64, 3> = KdTree::with_capacity(nj);
        let pt = |b: &(f32, [usize; 3])| [b.1[0] as f64, b.1[1] as f64, b.1[2] as f64];
        for (i, b) in best.iter().enumerate() {
            tree.add(&pt(b), i as u64);
        }
        let rmax = best.iter().map(|b| b.0 as f64).fold(0.0, f64::max);
        for (i, b) in best.iter().enumerate() {
            // Candidates within the largest radius anywhere; the pair test uses the pair's own radii.
            for nb in tree.within_unsorted::<SquaredEuclidean>(&pt(b), rmax * rmax) {
                let j = nb.item as usize;
                if j <= i {
                    continue;
                }
                let r = (b.0 as f64).max(best[j].0 as f64);
                if nb.distance < r * r {
                    let (a, c) = (find(&mut parent, i), find(&mut parent, j));
                    if a != c {
                        parent[a.max(c)] = a.min(c);
                    }
                }
            }
        }
    }
    // Body ids in order of their first cluster.
    let mut body_of = vec![usize::MAX; nj];
    let mut bodies: Vec<PoreBody> = Vec::new();
    for i in 0..nj {
        let r = find(&mut parent, i);
        if body_of[r] == usize::MAX {
            body_of[r] = bodies.len();
            bodies.push(PoreBody { centre: best[r].1, radius: f64::NEG_INFINITY, junction_voxels: 0, coordination: 0 });
        }
        body_of[i] = body_of[r];
        let b = &mut bodies[body_of[i]];
        b.junction_voxels += jc.sizes[i] as usize;
        if best[i].0 as f64 > b.radius {
            b.radius = best[i].0 as f64;
            b.centre = best[i].1;
        }
    }
    // Branches.
    let branch = ndarray::Zip::from(skel).and(&junction).map_collect(|&s, &j| s && !j);
    let bc = label(branch.view(), Connectivity::TwentySix, [false; 3]);
    let nb = bc.count;
    let mut touches: Vec<Vec<usize>> = vec![Vec::new(); nb];
    let mut min_r = vec![f64::INFINITY; nb];
    let mut on_face = vec![false; nb];
    for ((z, y, x), &l) in bc.labels.indexed_iter() {
        if l == 0 {
            continue;
        }
        let k = l as usize - 1;
        min_r[k] = min_r[k].min(dist[[z, y, x]] as f64);
        // Thinning retracts a line's end from a face by about the local radius, so a branch
        // ending within its radius (plus a voxel) of a face leaves through it.
        let to_face = [z, y, x, nz - 1 - z, ny - 1 - y, nx - 1 - x].into_iter().min().unwrap() as f32;
        if to_face <= dist[[z, y, x]] + 1.0 {
            on_face[k] = true;
        }
        for dz in -1isize..=1 {
            for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    let (zz, yy, xx) = (z as isize + dz, y as isize + dy, x as isize + dx);
                    if zz < 0 || yy < 0 || xx < 0 || zz as usize >= nz || yy as usize >= ny || xx as usize >= nx {
                        continue;
                    }
                    let j = jc.labels[[zz as usize, yy as usize, xx as usize]];
                    if j > 0 {
                        let b = body_of[j as usize - 1];
                        if !touches[k].contains(&b) {
                            touches[k].push(b);
                        }
                    }
                }
            }
        }
    }
    let mut throats = Vec::new();
    let mut dead_ends = 0;
    for k in 0..nb {
        let t = &touches[k];
        let throat = match (t.len(), on_face[k]) {
            (0, _) => None,
            (1, true) => Some((t[0], None)),
            (1, false) => {
                dead_ends += 1;
                None
            }
            _ => Some((t[0], Some(t[1]))),
        };
        if let Some(b) = throat {
            throats.push(Throat { bodies: b, radius: min_r[k], length: bc.sizes[k] as usize });
        }
    }
    // Junction clusters of one body that touch each other directly need no throat; two bodies
    // whose junction voxels touch (no branch between) share a zero-length throat.
    for t in &throats {
        bodies[t.bodies.0].coordination += 1;
        if let Some(b) = t.bodies.1 {
            bodies[b].coordination += 1;
        }
    }
    PoreNetwork { bodies, throats, dead_ends }
}

/// A histogram of `values` in `bins` equal bins over `[0, max]`, optionally weighted.
/// Returns `(bin upper edges, fraction per bin)`.
pub fn distribution(values: &[f64], weights: Option<&[f64]>, bins: usize) -> (Vec<f64>, Vec<f64>) {
    let max = values.iter().cloned().fold(0.0, f64::max).max(1e-12);
    let w = max / bins as f64;
    let mut h = vec![0.0; bins];
    for (i, &v) in values.iter().enumerate() {
        let k = ((v / w) as usize).min(bins - 1);
        h[k] += weights.map_or(1.0, |ws| ws[i]);
    }
    let tot: f64 = h.iter().sum::<f64>().max(1e-300);
    ((1..=bins).map(|k| k as f64 * w).collect(), h.into_iter().map(|c| c / tot).collect())
}
