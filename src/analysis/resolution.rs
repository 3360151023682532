//! How wrong is k at this image's resolution? The same labels refined (each voxel split into f³,
//! nearest neighbour), the permeability rerun, and the runs extrapolated to zero voxel size.
//!
//! Segmented images of tight rocks have throats 1–3 voxels wide, where halfway bounce-back is
//! only first-order accurate and D3Q19's diagonal links conduct through voxels that touch along
//! an edge. Refining keeps the staircase geometry and changes only the discretization, so the
//! limit of the refined runs is the permeability of these labels, and the native run's distance
//! from it is its resolution error.
//!
//! **Richardson extrapolation.** With k(h) = k∞ + C h^p (h = 1/f in native voxels): from three
//! runs the observed order p solves (k₁ − k₂)/(k₂ − k₃) = (h₁^p − h₂^p)/(h₂^p − h₃^p), clamped to
//! 1–2; from two, p = 1 (the first order of halfway walls in such throats) is assumed and said
//! so. Either way the limits at order 1 and 2 bracket it.
//!
//! ```
//! use rockvox::analysis::resolution::richardson;
//! // k = 2 − 0.5 h exactly (first order): three runs observe p = 1 and find k∞ = 2.
//! let e = richardson(&[(1.0, 1.5), (0.5, 1.75), (1.0 / 3.0, 2.0 - 0.5 / 3.0)]).unwrap();
//! assert!((e.order_observed.unwrap() - 1.0).abs() < 1e-6 && (e.k - 2.0).abs() < 1e-9);
//! assert!(e.bracket[0] <= 2.0 + 1e-12 && 2.0 <= e.bracket[1] + 1e-12);
//! ```

use crate::error::{fail, Result};
use ndarray::{Array3, ArrayView3};
use rockvox_lbm::permeability::{permeability_tensor, PermeabilityConfig, PermeabilityResult};
use serde::Serialize;

/// Each voxel of `mask` split into `f`³ voxels of the same label.
pub fn refine(mask: ArrayView3<bool>, f: usize) -> Array3<bool> {
    let (nz, ny, nx) = mask.dim();
    Array3::from_shape_fn((nz * f, ny * f, nx * f), |(z, y, x)| mask[[z / f, y / f, x / f]])
}

/// A partial-volume image (solid fraction per voxel, `[z][y][x]`) refined `f`×: the fraction
/// interpolated trilinearly between voxel centres (`periodic` axes x y z wrap, the others hold
/// their edge value) at each fine voxel's centre, pore where it is under ½. Unlike [`refine`]
/// the walls move towards the shape the image blurs, so the refined runs approach the
/// permeability of that shape rather than of the staircase.
pub fn refine_partial_volume(solid: ArrayView3<f32>, f: usize, periodic: [bool; 3]) -> Array3<bool> {
    let (nz, ny, nx) = solid.dim();
    let n = [nx, ny, nz];
    // Coarse index pair and weight of the upper one, per axis, at fine index k.
    let taps = |a: usize, k: usize| -> (usize, usize, f64) {
        let x = (k as f64 + 0.5) / f as f64 - 0.5;
        let lo = x.floor();
        let w = x - lo;
        let m = n[a] as isize;
        let wrap = |c: isize| if periodic[a] { c.rem_euclid(m) as usize } else { c.clamp(0, m - 1) as usize };
        (wrap(lo as isize), wrap(lo as isize + 1), w)
    };
    let tx: Vec<_> = (0..nx * f).map(|k| taps(0, k)).collect();
    let ty: Vec<_> = (0..ny * f).map(|k| taps(1, k)).collect();
    let tz: Vec<_> = (0..nz * f).map(|k| taps(2, k)).collect();
    Array3::from_shape_fn((nz * f, ny * f, nx * f), |(z, y, x)| {
        let ((x0, x1, wx), (y0, y1, wy), (z0, z1, wz)) = (tx[x], ty[y], tz[z]);
        let g = |zz: usize, yy: usize, xx: usize| solid[[zz, yy, xx]] as f64;
        let lerp = |a: f64, b: f64, w: f64| a + (b - a) * w;
        let v = lerp(
            lerp(lerp(g(z0, y0, x0), g(z0, y0, x1), wx), lerp(g(z0, y1, x0), g(z0, y1, x1), wx), wy),
            lerp(lerp(g(z1, y0, x0), g(z1, y0, x1), wx), lerp(g(z1, y1, x0), g(z1, y1, x1), wx), wy),
            wz,
        );
        v < 0.5
    })
}

/// The solid fraction of a gray image by linear partial volume between the pore and solid gray
/// levels: s = (g − pore)/(solid − pore), clamped to [0, 1].
pub fn solid_fraction(gray: ArrayView3<f32>, pore_level: f64, solid_level: f64) -> Result<Array3<f32>> {
    if !(pore_level.is_finite() && solid_level.is_finite()) || pore_level == solid_level {
        fail!("the pore ({pore_level}) and solid ({solid_level}) gray levels must be two different numbers");
    }
    Ok(gray.mapv(|g| ((g as f64 - pore_level) / (solid_level - pore_level)).clamp(0.0, 1.0) as f32))
}

/// The extrapolated limit of runs `(h, k)`, h the voxel size relative to the native one.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Extrapolation {
    /// k∞ at the order used, in the runs' units.
    pub k: f64,
    /// The order used: the observed one clamped to 1–2, or 1 with two runs.
    pub order: f64,
    /// The order the last three runs show, when they show one in 0.25–4.
    pub order_observed: Option<f64>,
    /// k∞ from the last two runs at order 1 and at order 2, ascending: halfway walls are first
    /// order at worst and second order at best, so a monotone approach ends between them.
    pub bracket: [f64; 2],
    /// (k(h = 1) − k∞)/k∞: the native run's resolution error, when a native run is among them.
    pub native_error: Option<f64>,
}

/// Richardson extrapolation of `(h, k)` pairs (h descending). `None` with fewer than two runs.
///
/// An observed order outside 1–2 is a sign that the coarsest run is not yet in the asymptotic
/// range (a duct 2 voxels wide refined ×2 and ×3 shows 0.74 while its errors fall ever faster);
/// it is clamped, and the bracket says how much the order matters.
pub fn richardson(runs: &[(f64, f64)]) -> Option<Extrapolation> {
    let n = runs.len();
    if n < 2 {
        return None;
    }
    let native = runs.iter().find(|r| (r.0 - 1.0).abs() < 1e-12).map(|r| r.1);
    let ((h1, k1), (h2, k2)) = (runs[n - 2], runs[n - 1]);
    // k1 = k∞ + C h1^p, k2 = k∞ + C h2^p.
    let at = |p: f64| k2 - (k1 - k2) / (h1.powf(p) - h2.powf(p)) * h2.powf(p);
    let mut observed = None;
    if n >= 3 {
        let (h0, k0) = runs[n - 3];
        let r = (k0 - k1) / (k1 - k2);
        let g = |p: f64| (h0.powf(p) - h1.powf(p)) / (h1.powf(p) - h2.powf(p)) - r;
        let (mut lo, mut hi) = (0.25, 4.0);
        if r.is_finite() && r > 0.0 && g(lo) * g(hi) < 0.0 {
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if g(lo) * g(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            observed = Some(0.5 * (lo + hi));
        }
    }
    let order = observed.map_or(1.0, |p| p.clamp(1.0, 2.0));
    let k = at(order);
    let (a, b) = (at(1.0), at(2.0));
    Some(Extrapolation { k, order, order_observed: observed, bracket: [a.min(b), a.max(b)], native_error: native.map(|kn| (kn - k) / k) })
}

/// Refinement factors must ascend from 2.
pub fn check_factors(factors: &[usize]) -> Result<()> {
    let mut last = 1;
    for &f in factors {
        if f <= last {
            fail!("refinement factors must be ascending integers of 2 or more (got {factors:?}), e.g. 2,3");
        }
        last = f;
    }
    Ok(())
}

/// One run of a refinement study.
#[derive(Clone, Debug, Serialize)]
pub struct RefinedRun {
    pub factor: usize,
    /// k along the axis, in native voxels² (the refined run's k / f²).
    pub k_native_voxel2: f64,
    pub k_m2: Option<f64>,
    pub steps: u64,
    pub converged: bool,
    pub tau: f64,
    pub fluid_nodes: usize,
    pub memory_bytes: u64,
    pub wall_time_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RefinementStudy {
    pub axis: usize,
    pub runs: Vec<RefinedRun>,
    /// In native voxels².
    pub extrapolation: Option<Extrapolation>,
    pub k_extrapolated_m2: Option<f64>,
}

/// Permeability along `axis` of `mask` at the native resolution (factor 1, always run first)
/// and at each factor of `factors` (ascending, 2 or more), then extrapolated. The memory of
/// each refined run is estimated from the native run's bytes per fluid node and refused before
/// it is allocated when it does not fit.
///
/// `native`: a run already made on `mask` with `cfg` (its axis `axis`), used as the factor-1 run
/// instead of running it again.
///
/// `partial_volume`: the image's solid fraction (and which axes wrap); the refined labels are
/// then [`refine_partial_volume`]'s, smoothed from it, instead of nearest-neighbour copies. Every
/// run keeps halfway walls, so the runs differ only in resolution.
#[allow(clippy::too_many_arguments)]
pub fn refinement_study(
    mask: &Array3<bool>,
    axis: usize,
    factors: &[usize],
    voxel_m: Option<f64>,
    cfg: &PermeabilityConfig,
    native: Option<&PermeabilityResult>,
    partial_volume: Option<(ArrayView3<f32>, [bool; 3])>,
    mut progress: impl FnMut(&RefinedRun),
) -> Result<RefinementStudy> {
    check_factors(factors)?;
    let fs: Vec<usize> = std::iter::once(1).chain(factors.iter().copied()).collect();
    let mut runs: Vec<RefinedRun> = Vec::new();
    for &f in &fs {
        let fine;
        let m = if f == 1 {
            mask
        } else {
            let native = &runs[0];
            let bytes_per_node = native.memory_bytes as f64 / native.fluid_nodes.max(1) as f64;
            let voxels = (mask.len() * f * f * f) as u64;
            // The refined mask, its percolating copy and the lattice.
            let need = 2 * voxels + (bytes_per_node * (native.fluid_nodes * f * f * f) as f64) as u64;
            let (nz, ny, nx) = mask.dim();
            rockvox_io::memory::ensure_fits(need, &format!("refining {nx} × {ny} × {nz} by {f} (to {} × {} × {}) and its flow solve", nx * f, ny * f, nz * f))?;
            fine = match partial_volume {
                Some((s, periodic)) => refine_partial_volume(s, f, periodic),
                None => refine(mask.view(), f),
            };
            &fine
        };
        let owned;
        let res = match native.filter(|r| f == 1 && r.axes.iter().any(|a| a.axis == axis)) {
            Some(r) => r,
            None => {
                owned = permeability_tensor(m, &[axis], voxel_m.map(|d| d / f as f64), cfg, false)?.0;
                &owned
            }
        };
        let a = res.axes.iter().find(|a| a.axis == axis).expect("the driven axis");
        let k = a.k_column[axis] / (f * f) as f64;
        let run = RefinedRun {
            factor: f,
            k_native_voxel2: k,
            k_m2: voxel_m.map(|d| k * d * d),
            steps: a.steps,
            converged: a.converged,
            tau: res.config.operator.tau(),
            fluid_nodes: a.fluid_nodes,
            memory_bytes: a.memory_bytes,
            wall_time_s: a.wall_time_s,
        };
        progress(&run);
        runs.push(run);
    }
    let pairs: Vec<(f64, f64)> = runs.iter().map(|r| (1.0 / r.factor as f64, r.k_native_voxel2)).collect();
    let extrapolation = richardson(&pairs);
    Ok(RefinementStudy { axis, k_extrapolated_m2: extrapolation.and_then(|e| voxel_m.map(|d| e.k * d * d)), extrapolation, runs })
}

/// Below this many voxels a throat is resolution-limited (the issue's limestone: throats of 1–3
/// voxels, k 50 % above its refined limit).
pub const NARROW_VOXELS: f64 = 3.0;
/// The share of the flux through narrow throats above which a report warns.
pub const NARROW_FLUX_WARNING: f64 = 0.1;

/// The resolution indicator of a permeability run: the width (local thickness, as a diameter
/// 2r with integer radii, in voxels) of the pore each unit of flux passes through.
#[derive(Clone, Debug, Serialize)]
pub struct ThroatIndicator {
    /// (width in voxels, share of the flux), ascending widths.
    pub flux_by_width: Vec<(f64, f64)>,
    /// The width below which half the flux passes.
    pub median_width: f64,
    /// The share of the flux through widths under [`NARROW_VOXELS`] (integer radius 1: pores one
    /// or two voxels across).
    pub narrow_fraction: f64,
    /// The share of the viscous resistance in pores under [`NARROW_VOXELS`]: Σu² over their
    /// voxels over Σu² over all (u the velocity along the drive; the dissipation, and so the
    /// pressure drop, goes as u²). The flux share counts each voxel a path crosses once, so a
    /// short narrow throat that every path must pass weighs little in it; the resistance share
    /// weighs the throat by what it costs the flow.
    pub narrow_resistance_fraction: f64,
    /// The width below which half the resistance lies.
    pub median_resistance_width: f64,
    /// The share of the flux through pore voxels that touch another pore voxel only along an
    /// edge (a diagonal neighbour whose two shared face neighbours are solid): D3Q19's diagonal
    /// link conducts there, where the continuum has a line of contact that carries nothing.
    /// Refinement shrinks that link's share, so this flux is resolution error in the making.
    pub edge_contact_fraction: f64,
    /// Set when the narrow share of the flux or of the resistance passes
    /// [`NARROW_FLUX_WARNING`], or the edge-contact share
    /// passes [`EDGE_FLUX_WARNING`].
    pub warning: Option<String>,
}

/// The share of the flux through edge-contact voxels above which a report warns.
pub const EDGE_FLUX_WARNING: f64 = 0.1;

/// Whether pore voxel (z, y, x) has a diagonal pore neighbour that it touches only along an
/// edge (both voxels sharing a face with the two are solid).
fn edge_contact(pore: &ArrayView3<bool>, periodic: [bool; 3], z: usize, y: usize, x: usize) -> bool {
    let (nz, ny, nx) = pore.dim();
    let n = [nx, ny, nz];
    let at = |c: [isize; 3]| -> Option<bool> {
        let mut i = [0usize; 3];
        for a in 0..3 {
            let m = n[a] as isize;
            i[a] = if (0..m).contains(&c[a]) { c[a] as usize } else if periodic[a] { c[a].rem_euclid(m) as usize } else { return None };
        }
        Some(pore[[i[2], i[1], i[0]]])
    };
    let p = [x as isize, y as isize, z as isize];
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        for (sa, sb) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let mut d = p;
            d[a] += sa;
            d[b] += sb;
            let (mut fa, mut fb) = (p, p);
            fa[a] += sa;
            fb[b] += sb;
            if at(d) == Some(true) && at(fa) != Some(true) && at(fb) != Some(true) {
                return true;
            }
        }
    }
    false
}

/// The indicator from the velocity along the drive at pore voxels: `flux` yields (linear voxel
/// index `(z·ny + y)·nx + x` of `pore`, velocity); negative velocities count by magnitude.
/// `thickness`: the pore space's local thickness with integer radii, when already made (else it
/// is computed: one distance map and one local thickness).
pub fn throat_indicator(pore: ArrayView3<bool>, periodic: [bool; 3], thickness: Option<&Array3<f32>>, flux: impl Iterator<Item = (usize, f32)>) -> ThroatIndicator {
    use rockvox_morphology::thickness::{local_thickness, Radii};
    let own;
    let lt = match thickness {
        Some(t) => t,
        None => {
            let d2 = rockvox_morphology::distance::squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], periodic);
            own = local_thickness(pore, &d2, Radii::Integer, periodic);
            &own
        }
    };
    let lts = lt.as_slice().expect("standard layout");
    let mut by: std::collections::BTreeMap<u32, f64> = Default::default();
    let mut by2: std::collections::BTreeMap<u32, f64> = Default::default();
    let mut total = 0.0;
    let mut total2 = 0.0;
    let mut edge = 0.0;
    let (_, ny, nx) = pore.dim();
    for (i, u) in flux {
        if let Some(&r) = lts.get(i) {
            let w = (u as f64).abs();
            *by.entry((2.0 * r).round() as u32).or_insert(0.0) += w;
            *by2.entry((2.0 * r).round() as u32).or_insert(0.0) += w * w;
            total += w;
            total2 += w * w;
            if edge_contact(&pore, periodic, i / (nx * ny), (i / nx) % ny, i % nx) {
                edge += w;
            }
        }
    }
    let total = if total > 0.0 { total } else { 1.0 };
    let flux_by_width: Vec<(f64, f64)> = by.into_iter().map(|(w, f)| (w as f64, f / total)).collect();
    let mut acc = 0.0;
    let median_width = flux_by_width.iter().find(|(_, f)| {
        acc += f;
        acc >= 0.5
    }).map_or(f64::NAN, |p| p.0);
    let narrow_fraction: f64 = flux_by_width.iter().filter(|(w, _)| *w < NARROW_VOXELS).map(|p| p.1).sum();
    let total2 = if total2 > 0.0 { total2 } else { 1.0 };
    let narrow_resistance_fraction: f64 = by2.iter().filter(|(&w, _)| (w as f64) < NARROW_VOXELS).map(|(_, f)| f / total2).sum();
    let mut acc2 = 0.0;
    let median_resistance_width = by2.iter().find(|(_, &f)| {
        acc2 += f / total2;
        acc2 >= 0.5
    }).map_or(f64::NAN, |(&w, _)| w as f64);
    let edge_contact_fraction = edge / total;
    let mut why = Vec::new();
    if narrow_fraction.max(narrow_resistance_fraction) > NARROW_FLUX_WARNING {
        why.push(format!(
            "{:.0} % of the flux and {:.0} % of the viscous resistance lie in pores under {NARROW_VOXELS} voxels wide (median widths {median_width} and {median_resistance_width} voxels)",
            100.0 * narrow_fraction,
            100.0 * narrow_resistance_fraction
        ));
    }
    if edge_contact_fraction > EDGE_FLUX_WARNING {
        why.push(format!("{:.0} % of the flux passes voxels that touch another pore voxel only along an edge, where the lattice's diagonal links conduct and the continuum does not", 100.0 * edge_contact_fraction));
    }
    let warning = (!why.is_empty()).then(|| format!("{}: k is likely resolution-limited; estimate the error with `rockvox sim perm --refine 2,3`", why.join("; and ")));
    ThroatIndicator { flux_by_width, median_width, narrow_fraction, narrow_resistance_fraction, median_resistance_width, edge_contact_fraction, warning }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refine_splits_each_voxel() {
        let m = Array3::from_shape_fn((1, 1, 2), |(_, _, x)| x == 1);
        let r = refine(m.view(), 3);
        assert_eq!(r.dim(), (3, 3, 6));
        assert_eq!(r.iter().filter(|&&p| p).count(), 27);
        assert!(r[[2, 2, 3]] && !r[[0, 0, 2]]);
    }

    #[test]
    fn two_runs_assume_first_order() {
        let e = richardson(&[(1.0, 1.0), (0.5, 1.5)]).unwrap();
        assert!(e.order_observed.is_none() && (e.k - 2.0).abs() < 1e-12 && (e.native_error.unwrap() + 0.5).abs() < 1e-12);
        // Second-order data seen through three runs.
        let k = |h: f64| 3.0 + 2.0 * h * h;
        let e = richardson(&[(1.0, k(1.0)), (0.5, k(0.5)), (0.25, k(0.25))]).unwrap();
        assert!((e.order_observed.unwrap() - 2.0).abs() < 1e-6 && (e.order - 2.0).abs() < 1e-6 && (e.k - 3.0).abs() < 1e-9);
    }

    #[test]
    fn a_throat_in_series_weighs_by_its_resistance() {
        // A channel along x (slab in y): bodies 8 voxels high and 6 long, throats 2 high and 2
        // long, one flux Q per cross-section: plug speeds Q/8 and Q/2. Flux share of the throat
        // voxels 2·2·½ / (2·2·½ + 8·6/8) = 0.25; resistance share 2·2·¼ / (2·2·¼ + 8·6/64) = 4/7.
        let (nz, nx) = (10, 8);
        let throat = |x: usize| x >= 6;
        let pore = Array3::from_shape_fn((nz, 1, nx), |(z, _, x)| if throat(x) { (4..6).contains(&z) } else { (1..9).contains(&z) });
        let flux: Vec<(usize, f32)> = pore.indexed_iter().filter(|(_, &p)| p).map(|((z, _, x), _)| (z * nx + x, if throat(x) { 0.5 } else { 0.125 })).collect();
        let t = throat_indicator(pore.view(), [true, true, false], None, flux.into_iter());
        assert!((t.narrow_fraction - 0.25).abs() < 1e-6, "{t:?}");
        assert!((t.narrow_resistance_fraction - 4.0 / 7.0).abs() < 1e-6, "{t:?}");
        assert!(t.warning.is_some());
    }

    #[test]
    fn edge_contacts_are_found_and_weighed() {
        // Two pore voxels touching along an edge (x, y diagonal), and a third joined by a face.
        let mut pore = Array3::from_elem((1, 4, 4), false);
        pore[[0, 0, 0]] = true;
        pore[[0, 1, 1]] = true;
        pore[[0, 3, 3]] = true;
        pore[[0, 3, 2]] = true;
        let idx = |y: usize, x: usize| y * 4 + x;
        let flux = [(idx(0, 0), 1.0f32), (idx(1, 1), 1.0), (idx(3, 3), 1.0), (idx(3, 2), 1.0)];
        let t = throat_indicator(pore.view(), [false; 3], None, flux.into_iter());
        assert!((t.edge_contact_fraction - 0.5).abs() < 1e-12, "{t:?}");
        // Filling one of the two shared face neighbours joins them by faces: no edge contact.
        pore[[0, 0, 1]] = true;
        let t = throat_indicator(pore.view(), [false; 3], None, flux.into_iter());
        assert_eq!(t.edge_contact_fraction, 0.0);
        // Periodic wrap: voxels at opposite corners touch along an edge across the boundary.
        let mut p = Array3::from_elem((1, 4, 4), false);
        p[[0, 0, 0]] = true;
        p[[0, 3, 3]] = true;
        let t = throat_indicator(p.view(), [true; 3], None, [(0, 1.0f32)].into_iter());
        assert_eq!(t.edge_contact_fraction, 1.0);
        assert!(t.warning.as_deref().is_some_and(|w| w.contains("edge")), "{t:?}");
    }

    #[test]
    fn the_indicator_weighs_widths_by_flux() {
        // Two slits side by side along y, 2 and 8 voxels wide, walls between, flow along x with
        // the plane-Poiseuille speeds w²/12 (per unit force): the narrow one carries
        // 2·4/12 of 2·4/12 + 8·64/12 = 1.5 % of the flux.
        let (w1, w2) = (2usize, 8usize);
        let nz = w1 + w2 + 3;
        let pore = Array3::from_shape_fn((nz, 1, 4), |(z, _, _)| (1..=w1).contains(&z) || (w1 + 2..=w1 + 1 + w2).contains(&z));
        let flux = pore.indexed_iter().filter(|(_, &p)| p).map(|((z, y, x), _)| {
            let w = if z <= w1 { w1 } else { w2 };
            (((z + y) * 4 + x), (w * w) as f32 / 12.0)
        });
        let t = throat_indicator(pore.view(), [true, true, false], None, flux);
        let expect = (w1 * w1 * w1) as f64 / ((w1 * w1 * w1) + (w2 * w2 * w2)) as f64;
        assert!((t.narrow_fraction - expect).abs() < 1e-6, "{} vs {expect}", t.narrow_fraction);
        assert_eq!(t.median_width, 8.0);
        assert!(t.warning.is_none());
    }
}
