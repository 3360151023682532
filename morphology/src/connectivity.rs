//! Connected components of a binary voxel mask, and percolation along an axis.
//!
//! **Algorithm.** One raster pass of union–find (path halving, union by smaller root) over the
//! backward half of the chosen neighbourhood, then a pass that gives each root a compact label in
//! order of first appearance (so labels are numbered as `scipy.ndimage.label` numbers them). With a
//! periodic axis, neighbours wrap around it, so a pore that leaves the right face and enters the left
//! is one component. Memory: 4 bytes per voxel for the forest plus 4 for the labels.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::connectivity::{label, Connectivity};
//! let mut m = Array3::from_elem((1, 1, 5), false);
//! m[[0, 0, 0]] = true;
//! m[[0, 0, 4]] = true;
//! assert_eq!(label(m.view(), Connectivity::Six, [false; 3]).count, 2);
//! // Periodic along x, the two ends touch.
//! assert_eq!(label(m.view(), Connectivity::Six, [true, false, false]).count, 1);
//! ```

use ndarray::{Array3, ArrayView3};

/// Which neighbours touch: faces (6), faces and edges (18), or faces, edges and corners (26).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Connectivity {
    #[default]
    Six,
    Eighteen,
    TwentySix,
}

impl Connectivity {
    pub fn from_count(n: u32) -> Option<Self> {
        match n {
            6 => Some(Connectivity::Six),
            18 => Some(Connectivity::Eighteen),
            26 => Some(Connectivity::TwentySix),
            _ => None,
        }
    }
    /// The neighbour offsets `(dz, dy, dx)` that come earlier in raster order.
    pub fn backward_offsets(self) -> Vec<(isize, isize, isize)> {
        let mut v = Vec::new();
        for dz in -1isize..=1 {
            for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    let n = dz.abs() + dy.abs() + dx.abs();
                    let ok = match self {
                        Connectivity::Six => n == 1,
                        Connectivity::Eighteen => n == 1 || n == 2,
                        Connectivity::TwentySix => n >= 1,
                    };
                    // Backward: lexicographically before (0,0,0).
                    if ok && (dz, dy, dx) < (0, 0, 0) {
                        v.push((dz, dy, dx));
                    }
                }
            }
        }
        v
    }
}

/// Component labels (0 = background, 1..=count) and each component's voxel count.
#[derive(Clone, Debug)]
pub struct Components {
    pub labels: Array3<u32>,
    /// `sizes[k]` is the voxel count of label `k + 1`.
    pub sizes: Vec<u64>,
    pub count: usize,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // The smaller index becomes the root, so the root is the component's first voxel.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Label the `true` voxels of `mask` (indexed `[z][y][x]`) into connected components.
/// `periodic` is `[x, y, z]`.
///
/// # Panics
/// If the volume has 2³² voxels or more (labels are `u32`).
pub fn label(mask: ArrayView3<bool>, conn: Connectivity, periodic: [bool; 3]) -> Components {
    let (nz, ny, nx) = mask.dim();
    let n = nz * ny * nx;
    assert!(n < u32::MAX as usize, "volume too large for u32 component labels");
    let mask = mask.as_standard_layout();
    let m = mask.as_slice().unwrap();
    const NONE: u32 = u32::MAX;
    let mut parent: Vec<u32> = vec![NONE; n];
    let offsets = conn.backward_offsets();
    let wrap = |i: isize, len: usize, per: bool| -> Option<usize> {
        if i >= 0 && (i as usize) < len {
            Some(i as usize)
        } else if per && len > 1 {
            Some(i.rem_euclid(len as isize) as usize)
        } else {
            None
        }
    };
    // Backward neighbours as linear offsets, for voxels away from the low faces and the high x
    // face (no wrap or bounds checks there).
    let lin: Vec<isize> = offsets.iter().map(|&(dz, dy, dx)| (dz * ny as isize + dy) * nx as isize + dx).collect();
    for z in 0..nz {
        for y in 0..ny {
            let row_interior = z > 0 && y > 0 && y + 1 < ny;
            for x in 0..nx {
                let i = (z * ny + y) * nx + x;
                if !m[i] {
                    continue;
                }
                if parent[i] == NONE {
                    parent[i] = i as u32;
                }
                if row_interior && x > 0 && x + 1 < nx {
                    for &o in &lin {
                        let j = (i as isize + o) as usize;
                        if m[j] {
                            if parent[j] == NONE {
                                parent[j] = j as u32;
                            }
                            union(&mut parent, i as u32, j as u32);
                        }
                    }
                    continue;
                }
                for &(dz, dy, dx) in &offsets {
                    let (Some(zz), Some(yy), Some(xx)) = (
                        wrap(z as isize + dz, nz, periodic[2]),
                        wrap(y as isize + dy, ny, periodic[1]),
                        wrap(x as isize + dx, nx, periodic[0]),
                    ) else {
                        continue;
                    };
                    let j = (zz * ny + yy) * nx + xx;
                    // A wrapped neighbour may lie later in raster order and not be visited yet;
                    // it gets its own parent now, and unions then see this voxel.
                    if m[j] {
                        if parent[j] == NONE {
                            parent[j] = j as u32;
                        }
                        union(&mut parent, i as u32, j as u32);
                    }
                }
            }
        }
    }
    // Roots are each component's first voxel in raster order (the union keeps the smaller index),
    // so a single forward pass numbers components in order of first appearance: a root takes the
    // next label, every other voxel its root's (already numbered) label.
    let mut labels = vec![0u32; n];
    let mut sizes: Vec<u64> = Vec::new();
    for i in 0..n {
        if parent[i] == NONE {
            continue;
        }
        let r = find(&mut parent, i as u32) as usize;
        let l = if r == i {
            sizes.push(0);
            sizes.len() as u32
        } else {
            labels[r]
        };
        labels[i] = l;
        sizes[(l - 1) as usize] += 1;
    }
    Components {
        labels: Array3::from_shape_vec((nz, ny, nx), labels).unwrap(),
        count: sizes.len(),
        sizes,
    }
}

/// The labels of components that touch both faces normal to `axis` (0 = x, 1 = y, 2 = z).
pub fn spanning_labels(c: &Components, axis: usize) -> Vec<u32> {
    let (nz, ny, nx) = c.labels.dim();
    let mut lo = vec![false; c.count + 1];
    let mut hi = vec![false; c.count + 1];
    let l = &c.labels;
    match axis {
        0 => {
            for z in 0..nz {
                for y in 0..ny {
                    lo[l[[z, y, 0]] as usize] = true;
                    hi[l[[z, y, nx - 1]] as usize] = true;
                }
            }
        }
        1 => {
            for z in 0..nz {
                for x in 0..nx {
                    lo[l[[z, 0, x]] as usize] = true;
                    hi[l[[z, ny - 1, x]] as usize] = true;
                }
            }
        }
        _ => {
            for y in 0..ny {
                for x in 0..nx {
                    lo[l[[0, y, x]] as usize] = true;
                    hi[l[[nz - 1, y, x]] as usize] = true;
                }
            }
        }
    }
    (1..=c.count as u32).filter(|&k| lo[k as usize] && hi[k as usize]).collect()
}

/// For each label (index = label, 0 unused), whether the component touches any face of the volume.
pub fn face_touching(c: &Components) -> Vec<bool> {
    let (nz, ny, nx) = c.labels.dim();
    let mut t = vec![false; c.count + 1];
    for ((z, y, x), &l) in c.labels.indexed_iter() {
        if z == 0 || y == 0 || x == 0 || z == nz - 1 || y == ny - 1 || x == nx - 1 {
            t[l as usize] = true;
        }
    }
    t[0] = false;
    t
}

/// The mask of voxels in components that span the volume along `axis` (0 = x, 1 = y, 2 = z).
/// Periodicity applies across the other two axes only: along `axis` a path must run face to face.
pub fn percolating_mask(mask: ArrayView3<bool>, axis: usize, conn: Connectivity, periodic: [bool; 3]) -> Array3<bool> {
    let mut per = periodic;
    per[axis] = false;
    let c = label(mask, conn, per);
    let keep = spanning_labels(&c, axis);
    let mut table = vec![false; c.count + 1];
    for k in keep {
        table[k as usize] = true;
    }
    c.labels.mapv(|l| table[l as usize])
}

/// Does the `true` phase connect the two faces normal to `axis`?
pub fn percolates(mask: ArrayView3<bool>, axis: usize, conn: Connectivity) -> bool {
    let c = label(mask, conn, [false; 3]);
    !spanning_labels(&c, axis).is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    /// Brute-force flood fill, for checking the union–find.
    fn flood_count(m: &Array3<bool>, conn: Connectivity, periodic: [bool; 3]) -> usize {
        let (nz, ny, nx) = m.dim();
        let mut seen = Array3::from_elem(m.dim(), false);
        let mut offs = conn.backward_offsets();
        let fwd: Vec<_> = offs.iter().map(|&(a, b, c)| (-a, -b, -c)).collect();
        offs.extend(fwd);
        let mut count = 0;
        for s in m.indexed_iter().filter(|(_, &v)| v).map(|(i, _)| i) {
            if seen[s] {
                continue;
            }
            count += 1;
            let mut stack = vec![s];
            seen[s] = true;
            while let Some((z, y, x)) = stack.pop() {
                for &(dz, dy, dx) in &offs {
                    let w = |i: usize, d: isize, n: usize, p: bool| {
                        let j = i as isize + d;
                        if j >= 0 && (j as usize) < n { Some(j as usize) } else if p { Some(j.rem_euclid(n as isize) as usize) } else { None }
                    };
                    if let (Some(a), Some(b), Some(c)) =
                        (w(z, dz, nz, periodic[2]), w(y, dy, ny, periodic[1]), w(x, dx, nx, periodic[0]))
                    {
                        if m[[a, b, c]] && !seen[[a, b, c]] {
                            seen[[a, b, c]] = true;
                            stack.push((a, b, c));
                        }
                    }
                }
            }
        }
        count
    }

    #[test]
    fn matches_flood_fill_on_random_masks() {
        // A small LCG keeps this test free of dependencies and deterministic.
        let mut s: u64 = 12345;
        for trial in 0..30 {
            let dims = (3 + trial % 5, 4 + trial % 3, 5 + trial % 4);
            let m = Array3::from_shape_fn(dims, |_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 33) % 100 < 35
            });
            for conn in [Connectivity::Six, Connectivity::Eighteen, Connectivity::TwentySix] {
                for per in [[false; 3], [true, false, true], [true; 3]] {
                    let c = label(m.view(), conn, per);
                    assert_eq!(c.count, flood_count(&m, conn, per), "trial {trial} {conn:?} {per:?}");
                    assert_eq!(c.sizes.iter().sum::<u64>() as usize, m.iter().filter(|&&v| v).count());
                }
            }
        }
    }

    #[test]
    fn diagonal_connectivity() {
        let mut m = Array3::from_elem((2, 2, 2), false);
        m[[0, 0, 0]] = true;
        m[[1, 1, 1]] = true;
        assert_eq!(label(m.view(), Connectivity::Six, [false; 3]).count, 2);
        assert_eq!(label(m.view(), Connectivity::Eighteen, [false; 3]).count, 2);
        assert_eq!(label(m.view(), Connectivity::TwentySix, [false; 3]).count, 1);
        m[[0, 1, 1]] = false;
        m[[0, 0, 1]] = false;
        m[[1, 0, 0]] = false;
        m[[0, 1, 0]] = true; // shares an edge with both
        assert_eq!(label(m.view(), Connectivity::Eighteen, [false; 3]).count, 1);
    }

    #[test]
    fn percolation_along_axis() {
        let mut m = Array3::from_elem((5, 5, 5), false);
        for x in 0..5 {
            m[[2, 2, x]] = true;
        }
        m[[0, 0, 0]] = true;
        assert!(percolates(m.view(), 0, Connectivity::Six));
        assert!(!percolates(m.view(), 1, Connectivity::Six));
        let p = percolating_mask(m.view(), 0, Connectivity::Six, [false; 3]);
        assert_eq!(p.iter().filter(|&&v| v).count(), 5);
    }
}
