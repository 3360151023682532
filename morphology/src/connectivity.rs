//! Connected components of a binary voxel mask, and percolation along an axis.
//!
//! **Algorithm.** Each row (fixed z, y) is cut into runs of `true` voxels. Runs, not voxels, are
//! the nodes of a union–find (union by smaller index, so each root is its component's first run
//! in raster order): a run is joined to the runs it touches in the backward neighbour rows, found
//! by merging the two sorted run lists (exact overlap for face neighbours, overlap widened by one
//! voxel where edges or corners count). Slabs of z-planes are joined in parallel, then the slab
//! seams and periodic wraps sequentially. One ordered pass numbers the roots, so components are
//! numbered in order of first appearance, as `scipy.ndimage.label` numbers them, and the runs
//! are written out in parallel. With a periodic axis, neighbours wrap around it, so a pore that
//! leaves the right face and enters the left is one component. Memory: 4 bytes per voxel for the
//! labels plus 12 bytes per run.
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
        // The smaller index becomes the root, so the root is the component's first run.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Runs of `true` voxels, row by row: row `r = z·ny + y` holds runs `start[r]..start[r + 1]`,
/// each `[x0, x1]` inclusive.
struct Runs {
    start: Vec<u32>,
    x0: Vec<u32>,
    x1: Vec<u32>,
}

fn runs_of(m: &[bool], nz: usize, ny: usize, nx: usize) -> Runs {
    use rayon::prelude::*;
    let planes: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> = (0..nz)
        .into_par_iter()
        .map(|z| {
            let (mut cnt, mut a, mut b) = (Vec::with_capacity(ny), Vec::new(), Vec::new());
            for y in 0..ny {
                let row = &m[(z * ny + y) * nx..(z * ny + y + 1) * nx];
                let before = a.len();
                let mut x = 0;
                while x < nx {
                    if row[x] {
                        let s = x;
                        while x < nx && row[x] {
                            x += 1;
                        }
                        a.push(s as u32);
                        b.push(x as u32 - 1);
                    } else {
                        x += 1;
                    }
                }
                cnt.push((a.len() - before) as u32);
            }
            (cnt, a, b)
        })
        .collect();
    let total: usize = planes.iter().map(|p| p.1.len()).sum();
    assert!(total < u32::MAX as usize, "too many runs for u32 component labels");
    let mut r = Runs { start: Vec::with_capacity(nz * ny + 1), x0: Vec::with_capacity(total), x1: Vec::with_capacity(total) };
    r.start.push(0);
    for (cnt, a, b) in planes {
        for c in cnt {
            let last = *r.start.last().unwrap();
            r.start.push(last + c);
        }
        r.x0.extend(a);
        r.x1.extend(b);
    }
    r
}

/// The backward neighbour rows `(dz, dy)` of a row, with the widening `d` of the x-overlap test
/// (0: a face neighbour, the runs must share an x; 1: an edge or corner also counts).
fn row_offsets(conn: Connectivity) -> &'static [(isize, isize, u32)] {
    match conn {
        Connectivity::Six => &[(0, -1, 0), (-1, 0, 0)],
        Connectivity::Eighteen => &[(0, -1, 1), (-1, 0, 1), (-1, -1, 0), (-1, 1, 0)],
        Connectivity::TwentySix => &[(0, -1, 1), (-1, -1, 1), (-1, 0, 1), (-1, 1, 1)],
    }
}

/// Join the runs of rows `ra` and `rb` that touch. `base` is the first run id held by `parent`.
#[allow(clippy::too_many_arguments)]
fn join_rows(runs: &Runs, parent: &mut [u32], base: u32, ra: usize, rb: usize, d: u32, xwrap: bool, nx: u32) {
    let (a0, a1) = (runs.start[ra] as usize, runs.start[ra + 1] as usize);
    let (b0, b1) = (runs.start[rb] as usize, runs.start[rb + 1] as usize);
    if a0 == a1 || b0 == b1 {
        return;
    }
    let (mut i, mut j) = (a0, b0);
    while i < a1 && j < b1 {
        let (ai0, ai1, bj0, bj1) = (runs.x0[i], runs.x1[i], runs.x0[j], runs.x1[j]);
        if bj1 + d < ai0 {
            j += 1;
        } else if ai1 + d < bj0 {
            i += 1;
        } else {
            union(parent, i as u32 - base, j as u32 - base);
            if ai1 < bj1 {
                i += 1;
            } else {
                j += 1;
            }
        }
    }
    if xwrap && d > 0 {
        // Diagonal neighbours across the periodic x seam: x = 0 touches x = nx − 1.
        if runs.x0[a0] == 0 && runs.x1[b1 - 1] == nx - 1 {
            union(parent, a0 as u32 - base, (b1 - 1) as u32 - base);
        }
        if runs.x1[a1 - 1] == nx - 1 && runs.x0[b0] == 0 {
            union(parent, (a1 - 1) as u32 - base, b0 as u32 - base);
        }
    }
}

/// Label the `true` voxels of `mask` (indexed `[z][y][x]`) into connected components.
/// `periodic` is `[x, y, z]`.
///
/// # Panics
/// If the volume has 2³² voxels or more (labels are `u32`).
/// Calls `f` with the flat index (x fastest) of each face neighbour of voxel `i` inside a
/// non-periodic volume of `dims` = (nz, ny, nx).
#[inline]
pub fn for_face_neighbours(i: usize, dims: (usize, usize, usize), mut f: impl FnMut(usize)) {
    let (nz, ny, nx) = dims;
    let (z, y, x) = (i / (nx * ny), (i / nx) % ny, i % nx);
    if x > 0 {
        f(i - 1)
    }
    if x + 1 < nx {
        f(i + 1)
    }
    if y > 0 {
        f(i - nx)
    }
    if y + 1 < ny {
        f(i + nx)
    }
    if z > 0 {
        f(i - nx * ny)
    }
    if z + 1 < nz {
        f(i + nx * ny)
    }
}

pub fn label(mask: ArrayView3<bool>, conn: Connectivity, periodic: [bool; 3]) -> Components {
    use rayon::prelude::*;
    let (nz, ny, nx) = mask.dim();
    let n = nz * ny * nx;
    assert!(n < u32::MAX as usize, "volume too large for u32 component labels");
    let mask = mask.as_standard_layout();
    let m = mask.as_slice().unwrap();
    let runs = runs_of(m, nz, ny, nx);
    let nruns = runs.x0.len();
    let mut parent: Vec<u32> = vec![0; nruns];
    // A periodic axis of length 1 wraps onto itself and adds nothing.
    let (px, py, pz) = (periodic[0] && nx > 1, periodic[1] && ny > 1, periodic[2] && nz > 1);
    let offs = row_offsets(conn);
    // Within a row, runs touch only across a periodic x seam.
    let join_plane = |parent: &mut [u32], base: u32, z: usize, with_prev: Option<usize>| {
        for y in 0..ny {
            let r = z * ny + y;
            if px {
                let (s, e) = (runs.start[r] as usize, runs.start[r + 1] as usize);
                if e > s + 1 && runs.x0[s] == 0 && runs.x1[e - 1] == nx as u32 - 1 {
                    union(parent, s as u32 - base, (e - 1) as u32 - base);
                }
            }
            for &(dz, dy, d) in offs {
                let zz = if dz == 0 {
                    z
                } else if let Some(p) = with_prev {
                    p
                } else {
                    continue;
                };
                let yy = y as isize + dy;
                let yy = if yy >= 0 && (yy as usize) < ny {
                    yy as usize
                } else if py {
                    yy.rem_euclid(ny as isize) as usize
                } else {
                    continue;
                };
                join_rows(&runs, parent, base, r, zz * ny + yy, d, px, nx as u32);
            }
        }
    };
    // Slabs of planes in parallel, each on its own part of the forest (runs of a slab are
    // contiguous); neighbour planes only inside the slab.
    let slabs = (rayon::current_num_threads() * 4).clamp(1, nz.max(1));
    let bounds: Vec<usize> = (0..=slabs).map(|k| k * nz / slabs).collect();
    let mut pieces: Vec<(usize, usize, &mut [u32])> = Vec::with_capacity(slabs);
    let mut rest: &mut [u32] = &mut parent;
    let mut taken = 0usize;
    for k in 0..slabs {
        let end = runs.start[bounds[k + 1] * ny] as usize;
        let (head, tail) = rest.split_at_mut(end - taken);
        pieces.push((bounds[k], bounds[k + 1], head));
        rest = tail;
        taken = end;
    }
    pieces.into_par_iter().for_each(|(z0, z1, part)| {
        // The slab's forest holds local ids while it is joined, global ones after.
        let base = runs.start[z0 * ny];
        part.iter_mut().enumerate().for_each(|(k, p)| *p = k as u32);
        for z in z0..z1 {
            join_plane(part, base, z, (z > z0).then(|| z - 1));
        }
        part.iter_mut().for_each(|p| *p += base);
    });
    // Seams between slabs, and the periodic z wrap, over the whole forest. Only the neighbours
    // in the previous plane are new here; the in-plane joins are repeated harmlessly.
    for k in 1..slabs {
        let z = bounds[k];
        if z > bounds[k - 1] {
            join_plane(&mut parent, 0, z, Some(z - 1));
        }
    }
    if pz {
        join_plane(&mut parent, 0, 0, Some(nz - 1));
    }
    // Roots are each component's first run in raster order, so one forward pass numbers the
    // components in order of first appearance.
    let mut run_label = vec![0u32; nruns];
    let mut sizes: Vec<u64> = Vec::new();
    for i in 0..nruns {
        let r = find(&mut parent, i as u32) as usize;
        let l = if r == i {
            sizes.push(0);
            sizes.len() as u32
        } else {
            run_label[r]
        };
        run_label[i] = l;
        sizes[(l - 1) as usize] += (runs.x1[i] - runs.x0[i] + 1) as u64;
    }
    drop(parent);
    let mut labels = vec![0u32; n];
    labels.par_chunks_mut((ny * nx).max(1)).enumerate().for_each(|(z, plane)| {
        for y in 0..ny {
            let r = z * ny + y;
            let row = &mut plane[y * nx..(y + 1) * nx];
            for k in runs.start[r] as usize..runs.start[r + 1] as usize {
                row[runs.x0[k] as usize..=runs.x1[k] as usize].fill(run_label[k]);
            }
        }
    });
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

/// The mask of voxels in components that touch any face of the volume: applied to the pore space
/// it fills closed pores; applied to the solid it removes floating grains.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_morphology::connectivity::{face_connected_mask, Connectivity};
/// let mut pore = Array3::from_elem((5, 5, 5), false);
/// pore[[2, 2, 2]] = true; // a closed pore
/// pore[[0, 1, 1]] = true; // open to the z = 0 face
/// let open = face_connected_mask(pore.view(), Connectivity::Six);
/// assert!(!open[[2, 2, 2]] && open[[0, 1, 1]]);
/// ```
pub fn face_connected_mask(mask: ArrayView3<bool>, conn: Connectivity) -> Array3<bool> {
    let c = label(mask, conn, [false; 3]);
    let t = face_touching(&c);
    c.labels.mapv(|l| t[l as usize])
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
        for trial in 0..34 {
            // The last trials are deep enough that slabs hold several planes.
            let dims = if trial < 30 { (3 + trial % 5, 4 + trial % 3, 5 + trial % 4) } else { (37 + trial, 6, 7) };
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
