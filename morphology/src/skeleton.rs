//! Medial axis of the pore space by topology-preserving thinning.
//!
//! **Algorithm.** Lee, Kashyap & Chu (1994) directional thinning, the method behind
//! scikit-image's 3-D `skeletonize`: in each of six sub-iterations (one per face direction) the
//! border voxels of that direction that are *simple* and not line ends are collected in parallel,
//! then deleted one by one in raster order, each re-tested against the neighbourhood the earlier
//! deletions left. Repeats until a full round deletes nothing. A voxel is simple (deleting it
//! changes neither the number of 26-connected foreground components nor the number of
//! 6-connected background components, nor makes or fills a tunnel) exactly when its 26-neighbours
//! in the foreground form one 26-connected set and the background among its 18-neighbours has one
//! 6-connected component touching its faces (Bertrand & Malandain 1994: T₂₆ = T̄₆ = 1). That test
//! runs on 27-bit neighbourhood masks with bit-parallel floods. Outside the volume is background.
//! Cost: one pass over the remaining foreground per sub-iteration (the thickest pore's radius
//! sets the number of rounds); memory one byte per voxel plus 4 bytes per foreground voxel.
//!
//! ```
//! use ndarray::Array3;
//! use rockvox_morphology::skeleton::skeletonize;
//! // A 5 × 5 square bar along x thins to a line one voxel wide.
//! let bar = Array3::from_shape_fn((7, 7, 20), |(z, y, _)| (1..6).contains(&z) && (1..6).contains(&y));
//! let s = skeletonize(bar.view());
//! assert!(s.iter().filter(|&&v| v).count() >= 10);
//! assert!(s.indexed_iter().all(|((z, y, _), &v)| !v || (z == 3 && y == 3)));
//! ```

use ndarray::{Array3, ArrayView3};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Bit `k` of a neighbourhood mask is the voxel at offset `(k / 9 − 1, k / 3 % 3 − 1, k % 3 − 1)`
/// in `(z, y, x)`; bit 13 is the centre and is never set.
const CENTRE: usize = 13;

fn offset(k: usize) -> (isize, isize, isize) {
    ((k / 9) as isize - 1, (k / 3 % 3) as isize - 1, (k % 3) as isize - 1)
}

struct Tables {
    /// 26-adjacency among the 26 neighbours.
    adj26: [u32; 27],
    /// 6-adjacency among the 18 neighbours (corners excluded).
    adj6: [u32; 27],
    n6: u32,
    n18: u32,
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = Tables { adj26: [0; 27], adj6: [0; 27], n6: 0, n18: 0 };
        let l1 = |(a, b, c): (isize, isize, isize)| a.abs() + b.abs() + c.abs();
        for k in 0..27 {
            if k == CENTRE {
                continue;
            }
            let o = offset(k);
            if l1(o) == 1 {
                t.n6 |= 1 << k;
            }
            if l1(o) <= 2 {
                t.n18 |= 1 << k;
            }
            for j in 0..27 {
                if j == CENTRE || j == k {
                    continue;
                }
                let p = offset(j);
                let d = (o.0 - p.0, o.1 - p.1, o.2 - p.2);
                if d.0.abs() <= 1 && d.1.abs() <= 1 && d.2.abs() <= 1 {
                    t.adj26[k] |= 1 << j;
                    if l1(d) == 1 && l1(o) <= 2 && l1(p) <= 2 {
                        t.adj6[k] |= 1 << j;
                    }
                }
            }
        }
        t
    })
}

/// The component of `set` holding `seed`, under the adjacency `adj`.
fn flood(seed: u32, set: u32, adj: &[u32; 27]) -> u32 {
    let mut comp = seed;
    loop {
        let mut grow = comp;
        let mut bits = comp;
        while bits != 0 {
            let b = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            grow |= adj[b] & set;
        }
        if grow == comp {
            return comp;
        }
        comp = grow;
    }
}

/// Is the centre of this 26-neighbourhood (foreground bits set) a simple voxel?
pub fn is_simple(fg: u32) -> bool {
    let t = tables();
    let fg = fg & !(1 << CENTRE) & ((1 << 27) - 1);
    if fg == 0 {
        return false; // an isolated voxel: deleting it removes a component
    }
    // T26: the foreground neighbours are one 26-connected set.
    if flood(1 << fg.trailing_zeros(), fg, &t.adj26) != fg {
        return false;
    }
    // T̄6: the background 18-neighbours hold exactly one 6-component that touches a face.
    let bg = !fg & t.n18 & !(1 << CENTRE);
    let faces = bg & t.n6;
    if faces == 0 {
        return false; // an interior voxel: deleting it makes a cavity
    }
    let c = flood(1 << faces.trailing_zeros(), bg, &t.adj6);
    faces & !c == 0
}

/// The skeleton of the `true` voxels/// The skeleton of the `true` voxels: a subset one voxel wide with the same topology (components,
/// tunnels, cavities), centred in the pore space.
pub fn skeletonize(mask: ArrayView3<bool>) -> Array3<bool> {
    let (nz, ny, nx) = mask.dim();
    // A one-voxel background frame, so that neighbourhoods never leave the array.
    let (pz, py, px) = (nz + 2, ny + 2, nx + 2);
    let mut img = vec![0u8; pz * py * px];
    let idx = |z: usize, y: usize, x: usize| (z * py + y) * px + x;
    let mut list: Vec<u32> = Vec::new();
    for ((z, y, x), &v) in mask.indexed_iter() {
        if v {
            let i = idx(z + 1, y + 1, x + 1);
            img[i] = 1;
            list.push(i as u32);
        }
    }
    let offs: Vec<isize> = (0..27).map(|k| {
        let (dz, dy, dx) = offset(k);
        (dz * py as isize + dy) * px as isize + dx
    }).collect();
    let neighbourhood = |img: &[u8], i: usize| -> u32 {
        let mut m = 0u32;
        for (k, &o) in offs.iter().enumerate() {
            if k != CENTRE && img[(i as isize + o) as usize] != 0 {
                m |= 1 << k;
            }
        }
        m
    };
    // Face directions in the order N, S, E, W, U, B: bits of the (y−), (y+), (x+), (x−), (z+), (z−) neighbours.
    let dirs = [offs[10], offs[16], offs[14], offs[12], offs[22], offs[4]];
    loop {
        let mut changed = false;
        for &d in &dirs {
            let cand: Vec<u32> = list
                .par_iter()
                .copied()
                .filter(|&i| {
                    let i = i as usize;
                    if img[(i as isize + d) as usize] != 0 {
                        return false; // not a border voxel in this direction
                    }
                    let m = neighbourhood(&img, i);
                    m.count_ones() != 1 && is_simple(m)
                })
                .collect();
            for &i in &cand {
                let i = i as usize;
                if is_simple(neighbourhood(&img, i)) {
                    img[i] = 0;
                    changed = true;
                }
            }
            if !cand.is_empty() {
                list.retain(|&i| img[i as usize] != 0);
            }
        }
        if !changed {
            break;
        }
    }
    Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| img[idx(z + 1, y + 1, x + 1)] != 0)
}

/// The number of skeleton 26-neighbours of each skeleton voxel (0 elsewhere).
pub fn neighbour_counts(skel: &Array3<bool>) -> Array3<u8> {
    let (nz, ny, nx) = skel.dim();
    Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| {
        if !skel[[z, y, x]] {
            return 0;
        }
        let mut c = 0u8;
        for dz in -1isize..=1 {
            for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    if (dz, dy, dx) == (0, 0, 0) {
                        continue;
                    }
                    let (zz, yy, xx) = (z as isize + dz, y as isize + dy, x as isize + dx);
                    if zz >= 0 && yy >= 0 && xx >= 0 && (zz as usize) < nz && (yy as usize) < ny && (xx as usize) < nx && skel[[zz as usize, yy as usize, xx as usize]] {
                        c += 1;
                    }
                }
            }
        }
        c
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// T₂₆ alone: the foreground 26-neighbours form one connected set.
    fn foreground_connected(fg: u32) -> bool {
        let fg = fg & !(1 << CENTRE) & ((1 << 27) - 1);
        fg != 0 && flood(1 << fg.trailing_zeros(), fg, &tables().adj26) == fg
    }

    /// Does deleting the centre keep the Euler characteristic of the voxel complex? The change is
    /// the alternating count of the centre cube's cells (8 vertices, 12 edges, 6 faces, the cube)
    /// that no other foreground voxel of the neighbourhood contains.
    fn euler_invariant(fg: u32) -> bool {
        static CELLS: OnceLock<Vec<(u32, i32)>> = OnceLock::new();
        let cells = CELLS.get_or_init(|| {
            let mut v = Vec::new();
            // A cell of the centre cube is given by s ∈ {−1, 0, 1}³ (0: spans that axis); its
            // dimension is the number of zeros; the voxels holding it have offsets d with d_a ∈ {0, s_a}.
            for sz in -1i32..=1 {
                for sy in -1i32..=1 {
                    for sx in -1i32..=1 {
                        let s = [sz, sy, sx];
                        let dim = s.iter().filter(|&&c| c == 0).count();
                        if dim == 3 {
                            continue;
                        }
                        let mut mask = 0u32;
                        for k in 0..27 {
                            if k == CENTRE {
                                continue;
                            }
                            let (dz, dy, dx) = offset(k);
                            let d = [dz as i32, dy as i32, dx as i32];
                            if (0..3).all(|a| d[a] == 0 || d[a] == s[a]) {
                                mask |= 1 << k;
                            }
                        }
                        v.push((mask, if dim % 2 == 0 { 1 } else { -1 }));
                    }
                }
            }
            v
        });
        let fg = fg & !(1 << CENTRE);
        let d: i32 = cells.iter().filter(|(m, _)| fg & m == 0).map(|(_, sgn)| sgn).sum::<i32>() - 1;
        d == 0
    }

    /// Lee, Kashyap & Chu's form of the test (Euler characteristic unchanged and the foreground
    /// neighbours 26-connected) agrees with T₂₆ = T̄₆ = 1 on every one of 200 000 random
    /// neighbourhoods of varied density.
    #[test]
    fn simple_test_equals_lees_euler_form() {
        let mut s: u64 = 3;
        for i in 0..200_000u32 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut m = (s >> 20) as u32 & ((1 << 27) - 1);
            // Thin or thicken some masks, so that sparse and dense cases both occur.
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            match i % 3 {
                0 => m &= (s >> 20) as u32,
                1 => m |= (s >> 20) as u32,
                _ => {}
            }
            let m = m & ((1 << 27) - 1) & !(1 << CENTRE);
            assert_eq!(is_simple(m), euler_invariant(m) && foreground_connected(m), "mask {m:027b}");
        }
    }

    fn mask_of(bits: &[usize]) -> u32 {
        bits.iter().fold(0, |m, &b| m | 1 << b)
    }

    #[test]
    fn simple_point_cases() {
        // A line end (one neighbour) is simple; the middle of a line (two opposite neighbours) is not.
        assert!(is_simple(mask_of(&[14])));
        assert!(!is_simple(mask_of(&[12, 14])));
        // Fully surrounded: deleting would make a cavity.
        assert!(!is_simple(((1 << 27) - 1) & !(1 << CENTRE)));
        // On a flat face (the z ≥ 0 half filled), the centre is simple.
        let half: Vec<usize> = (0..27).filter(|&k| k != CENTRE && offset(k).0 >= 0).collect();
        assert!(is_simple(mask_of(&half)));
        // Isolated: not simple.
        assert!(!is_simple(0));
    }

    #[test]
    fn a_ball_thins_to_a_point_and_a_shell_keeps_its_cavity() {
        let ball = Array3::from_shape_fn((11, 11, 11), |(z, y, x)| {
            let d = |v: usize| v as f64 - 5.0;
            d(z).powi(2) + d(y).powi(2) + d(x).powi(2) <= 16.0
        });
        let s = skeletonize(ball.view());
        // A point or a two-voxel stub (each end is a line end, which thinning keeps) at the centre.
        let kept: Vec<_> = s.indexed_iter().filter(|(_, &v)| v).map(|(i, _)| i).collect();
        assert!(!kept.is_empty() && kept.len() <= 2, "{kept:?}");
        assert!(kept.iter().all(|&(z, y, x)| [z, y, x].iter().all(|&c| (4..=6).contains(&c))), "{kept:?}");
        let shell = Array3::from_shape_fn((13, 13, 13), |(z, y, x)| {
            let d = |v: usize| v as f64 - 6.0;
            let r2 = d(z).powi(2) + d(y).powi(2) + d(x).powi(2);
            (9.0..=30.0).contains(&r2)
        });
        let s = skeletonize(shell.view());
        // The cavity survives: the complement of the skeleton still has an enclosed component.
        let bg = s.mapv(|v| !v);
        let c = crate::connectivity::label(bg.view(), crate::connectivity::Connectivity::Six, [false; 3]);
        assert_eq!(c.count, 2, "the enclosed cavity must survive thinning");
    }
}
