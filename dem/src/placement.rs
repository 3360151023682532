//! Placing drawn grains without overlap: random sequential addition (RSA), largest first, into a
//! box, or onto a floor as one layer. RSA jams near a solid fraction of 0.3 in 3D and an area
//! fraction of 0.55 on a floor; denser packs come from growing the grains afterwards
//! ([`crate::packing`]).

use crate::error::{fail, Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Grid {
    lo: [f64; 3],
    n: [usize; 3],
    periodic: [bool; 3],
    members: Vec<Vec<u32>>,
}

impl Grid {
    fn new(lo: [f64; 3], hi: [f64; 3], cell: f64, periodic: [bool; 3]) -> Result<Grid> {
        let mut n = [1usize; 3];
        for a in 0..3 {
            n[a] = (((hi[a] - lo[a]) / cell).floor() as usize).max(1);
        }
        let total = n[0].checked_mul(n[1]).and_then(|v| v.checked_mul(n[2])).filter(|&v| v <= 1 << 27).ok_or_else(|| Error::Capacity("placement grid too large: the box is too big for the grains".into()))?;
        // Cells (at least `cell` wide) tile each axis exactly, so periodic wrapping goes cell by cell.
        Ok(Grid { lo, n, periodic, members: vec![Vec::new(); total] })
    }
    fn coord(&self, x: &[f64; 3], hi: &[f64; 3]) -> [usize; 3] {
        let mut c = [0; 3];
        for a in 0..3 {
            let size = (hi[a] - self.lo[a]) / self.n[a] as f64;
            c[a] = (((x[a] - self.lo[a]) / size).floor().max(0.0) as usize).min(self.n[a] - 1);
        }
        c
    }
    fn flat(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }
}

/// Place grains of diameters `d` (largest first) at random in `lo`–`hi` (m) without overlap.
/// Walled axes keep each grain wholly inside; periodic axes wrap. With `floor = Some(z)` every
/// grain sits on the floor z (centre at z + r): one layer. Deterministic for a seed.
pub fn rsa(d: &[f64], lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3], floor: Option<f64>, seed: u64, attempts: usize) -> Result<Vec<[f64; 3]>> {
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    if d.is_empty() {
        return Ok(Vec::new());
    }
    for a in 0..3 {
        if floor.is_some() && a == 2 {
            continue;
        }
        if hi[a] - lo[a] < dmax {
            fail!(Capacity, "the box is {:.4} mm along axis {a}, smaller than the largest grain ({:.4} mm)", (hi[a] - lo[a]) * 1e3, dmax * 1e3);
        }
    }
    let mut hi_grid = hi;
    let mut lo_grid = lo;
    if let Some(z) = floor {
        lo_grid[2] = z;
        hi_grid[2] = z + dmax;
    }
    let grid_periodic = periodic;
    let mut grid = Grid::new(lo_grid, hi_grid, dmax, grid_periodic)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<[f64; 3]> = Vec::with_capacity(d.len());
    let len = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    for (k, &dk) in d.iter().enumerate() {
        let r = 0.5 * dk;
        let mut placed = false;
        for _ in 0..attempts {
            let mut x = [0.0; 3];
            for a in 0..3 {
                x[a] = if let (2, Some(f)) = (a, floor) {
                    f + r
                } else if periodic[a] {
                    rng.random_range(lo[a]..hi[a])
                } else {
                    rng.random_range(lo[a] + r..=hi[a] - r)
                };
            }
            let c = grid.coord(&x, &hi_grid);
            let mut ok = true;
            'search: for dz in -1isize..=1 {
                for dy in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let dd = [dx, dy, dz];
                        let mut q = [0usize; 3];
                        for a in 0..3 {
                            let m = grid.n[a] as isize;
                            let v = c[a] as isize + dd[a];
                            if grid.periodic[a] {
                                q[a] = v.rem_euclid(m) as usize;
                            } else if v < 0 || v >= m {
                                continue;
                            } else {
                                q[a] = v as usize;
                            }
                        }
                        for &j in &grid.members[grid.flat(q)] {
                            let p = &out[j as usize];
                            let mut s = 0.0;
                            for a in 0..3 {
                                let mut dl = p[a] - x[a];
                                if periodic[a] {
                                    dl -= len[a] * (dl / len[a]).round();
                                }
                                s += dl * dl;
                            }
                            let reach = r + 0.5 * d[j as usize];
                            if s < reach * reach {
                                ok = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if ok {
                let f = grid.flat(c);
                grid.members[f].push(k as u32);
                out.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            let what = if floor.is_some() { "one layer on the floor" } else { "the box" };
            fail!(Capacity, 
                "placed {k} of {} grains before {what} jammed (no room after {attempts} tries): use fewer grains or a larger {}",
                d.len(),
                if floor.is_some() { "area" } else { "box" }
            );
        }
    }
    Ok(out)
}
