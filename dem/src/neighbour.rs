//! Verlet neighbour lists built on a cell grid. The list holds every pair closer than the sum of
//! radii plus a skin; it stays valid until the particles have moved (or grown) by half a skin, so it
//! is rebuilt rarely in quasi-static runs. Cells are at least 2 r_max + skin wide, so a grain's
//! neighbours lie in the 27 cells around its own.
//!
//! Pairs come out sorted by (i, j) with i < j, built per grain in parallel and joined in grain
//! order: the list, and everything summed over it, is the same on any thread count.

use crate::error::{fail, Result};
use crate::contact::V3;
use crate::domain::Domain;
use rayon::prelude::*;

/// Pairs within reach, and each grain's pairs (CSR), for gathering forces in a fixed order.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    pub pairs: Vec<[u32; 2]>,
    /// `start[i]..start[i + 1]` indexes `entries`: pair index × 2 + side (0: the grain is `i` of
    /// the pair, 1: it is `j`), in increasing pair order.
    pub start: Vec<u32>,
    pub entries: Vec<u32>,
    /// Candidate pairs tested when the list was built (the cost of the build).
    pub candidates: u64,
}

/// Build the pair list of grains at `pos` with radii `radius`.
pub fn build(domain: &Domain, pos: &[V3], radius: &[f64], skin: f64) -> Result<PairList> {
    let n = pos.len();
    if n == 0 {
        return Ok(PairList { start: vec![0], ..Default::default() });
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let reach = 2.0 * rmax + skin;
    let mut lo = [0.0; 3];
    let mut cells = [1usize; 3];
    let mut size = [0.0; 3];
    for a in 0..3 {
        if domain.periodic[a] {
            let l = domain.length(a);
            if l < 2.0 * reach {
                fail!(Capacity, 
                    "the periodic box is {l:.4e} m along axis {a}, less than twice the largest grain's reach {reach:.4e} m: make the box wider"
                );
            }
            lo[a] = domain.lo[a];
            cells[a] = ((l / reach).floor() as usize).max(1);
            size[a] = l / cells[a] as f64;
        } else {
            let (mn, mx) = pos.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a0, a1), p| (a0.min(p[a]), a1.max(p[a])));
            lo[a] = mn;
            let l = (mx - mn).max(reach);
            cells[a] = ((l / reach).floor() as usize).clamp(1, 1 << 20);
            size[a] = l / cells[a] as f64;
        }
    }
    let ncell = cells[0] * cells[1] * cells[2];
    let cell_of = |p: &V3| -> [usize; 3] {
        let mut c = [0; 3];
        for a in 0..3 {
            c[a] = (((p[a] - lo[a]) / size[a]).floor().max(0.0) as usize).min(cells[a] - 1);
        }
        c
    };
    let flat = |c: [usize; 3]| (c[2] * cells[1] + c[1]) * cells[0] + c[0];
    // Counting sort of grains into cells.
    let mut count = vec![0u32; ncell + 1];
    let home: Vec<usize> = pos.iter().map(|p| flat(cell_of(p))).collect();
    for &h in &home {
        count[h + 1] += 1;
    }
    for c in 0..ncell {
        count[c + 1] += count[c];
    }
    let mut fill = count.clone();
    let mut members = vec![0u32; n];
    for (i, &h) in home.iter().enumerate() {
        members[fill[h] as usize] = i as u32;
        fill[h] += 1;
    }
    let per_grain: Vec<(Vec<u32>, u64)> = (0..n)
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            let c = cell_of(&pos[i]);
            let mut stencil = Vec::with_capacity(27);
            for dz in -1isize..=1 {
                for dy in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let d = [dx, dy, dz];
                        let mut k = [0usize; 3];
                        let mut ok = true;
                        for a in 0..3 {
                            let m = cells[a] as isize;
                            let v = c[a] as isize + d[a];
                            if domain.periodic[a] {
                                k[a] = v.rem_euclid(m) as usize;
                            } else if v >= 0 && v < m {
                                k[a] = v as usize;
                            } else {
                                ok = false;
                            }
                        }
                        if ok {
                            stencil.push(flat(k));
                        }
                    }
                }
            }
            // With fewer than three cells on a periodic axis the stencil visits a cell twice.
            stencil.sort_unstable();
            stencil.dedup();
            let mut out = Vec::new();
            let mut tested = 0u64;
            for &s in &stencil {
                for &j in &members[count[s] as usize..count[s + 1] as usize] {
                    if (j as usize) <= i {
                        continue;
                    }
                    tested += 1;
                    let d = domain.delta(&pos[i], &pos[j as usize]);
                    let cut = radius[i] + radius[j as usize] + skin;
                    if d.norm_squared() < cut * cut {
                        out.push(j);
                    }
                }
            }
            out.sort_unstable();
            (out, tested)
        })
        .collect();
    let total: usize = per_grain.iter().map(|(v, _)| v.len()).sum();
    let mut pairs = Vec::with_capacity(total);
    let mut candidates = 0;
    for (i, (js, t)) in per_grain.iter().enumerate() {
        candidates += t;
        pairs.extend(js.iter().map(|&j| [i as u32, j]));
    }
    let mut start = vec![0u32; n + 1];
    for p in &pairs {
        start[p[0] as usize + 1] += 1;
        start[p[1] as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut at = start.clone();
    let mut entries = vec![0u32; 2 * pairs.len()];
    for (k, p) in pairs.iter().enumerate() {
        for (side, &g) in p.iter().enumerate() {
            let g = g as usize;
            entries[at[g] as usize] = (2 * k + side) as u32;
            at[g] += 1;
        }
    }
    Ok(PairList { pairs, start, entries, candidates })
}

/// Carry per-pair state from an old sorted list to a new one: pairs in both keep theirs, new pairs
/// start from `V3::zeros()`.
pub fn carry_state(old_pairs: &[[u32; 2]], old: &[V3], new_pairs: &[[u32; 2]]) -> Vec<V3> {
    let mut out = vec![V3::zeros(); new_pairs.len()];
    let mut k = 0;
    for (m, p) in new_pairs.iter().enumerate() {
        while k < old_pairs.len() && old_pairs[k] < *p {
            k += 1;
        }
        if k < old_pairs.len() && old_pairs[k] == *p {
            out[m] = old[k];
        }
    }
    out
}
