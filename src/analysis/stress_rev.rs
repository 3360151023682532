//! REV and statistical REV of the grain stress of a DEM pack, with the voxel REV machinery of
//! [`super::rev`].
//!
//! Love–Weber gives the stress of a window as σ_ij = (1/V) Σ_p M_p,ij over the grains whose
//! centres lie in it (M_p: each grain's moment tensor, [`rockvox_dem::love_weber`]). Deposit each
//! grain's M_p,ij, divided by the voxel volume, in the voxel that holds its centre: the mean of
//! that field over any window of whole voxels is then exactly the window's Love–Weber stress. So
//! [`super::rev::rev_study`] on the field is the stress REV (centred windows of growing size) and
//! sREV (the spread over many windows of each size, and the size from which std/mean stays below
//! the threshold), as the seed does for its compacted packs (Figs 2.8–2.9).

use super::rev::{rev_study, RevOptions, RevStudy};
use crate::error::{fail, Result};
use ndarray::Array3;
use serde::Serialize;

/// A stress REV study of one tensor component.
#[derive(Clone, Debug, Serialize)]
pub struct StressRev {
    /// The component, e.g. `"zz"`.
    pub component: &'static str,
    /// The deposit voxel edge per axis (x, y, z), m: the box split into whole voxels, so the
    /// edges differ from the asked size by less than one voxel over the box.
    pub voxel_m: [f64; 3],
    /// The whole box's stress (Pa), the mean of the field.
    pub box_stress_pa: f64,
    /// Window sizes in voxels and µm (by the mean voxel edge); means in Pa.
    pub study: RevStudy,
}

/// The field whose window means are the windows' stresses: each `values[p]` (a moment component,
/// N·m) divided by the voxel volume, summed into the voxel of `centres[p]` (m) in the box
/// `lo`–`hi` (m), split into voxels of about `voxel` (m). Centres outside the box are left out.
/// Returns the field (`[z][y][x]`) and the voxel edges (x, y, z).
pub fn deposit_field(centres: &[[f64; 3]], values: &[f64], lo: [f64; 3], hi: [f64; 3], voxel: f64) -> Result<(Array3<f32>, [f64; 3])> {
    if centres.len() != values.len() {
        fail!("{} centres for {} values", centres.len(), values.len());
    }
    if !(voxel > 0.0 && voxel.is_finite()) {
        fail!("deposit voxel {voxel} m must be positive");
    }
    let mut n = [0usize; 3];
    let mut edge = [0.0; 3];
    for a in 0..3 {
        let l = hi[a] - lo[a];
        if !(l > 0.0) {
            fail!("the box is empty along axis {a} ({} to {} m)", lo[a], hi[a]);
        }
        n[a] = ((l / voxel).round() as usize).max(1);
        if n[a] > 4096 {
            fail!("a {voxel:e} m voxel splits the box into {} voxels along axis {a}: use a larger voxel", n[a]);
        }
        edge[a] = l / n[a] as f64;
    }
    let vol = edge[0] * edge[1] * edge[2];
    // Sum in f64 in grain order (fixed), then store: the field is the same on any thread count.
    let mut acc = vec![0.0f64; n[0] * n[1] * n[2]];
    for (c, &v) in centres.iter().zip(values) {
        let mut idx = [0usize; 3];
        let inside = (0..3).all(|a| {
            let f = (c[a] - lo[a]) / edge[a];
            idx[a] = f.floor() as usize;
            f >= 0.0 && idx[a] < n[a]
        });
        if inside {
            acc[(idx[2] * n[1] + idx[1]) * n[0] + idx[0]] += v / vol;
        }
    }
    let field = Array3::from_shape_vec((n[2], n[1], n[0]), acc.into_iter().map(|v| v as f32).collect()).expect("shape");
    Ok((field, edge))
}

/// The stress REV and sREV of moment component `component` (its per-grain `values`, N·m) in the
/// box `lo`–`hi` (m), on a deposit grid of about `voxel` (m). `o.diameters` empty: about 12 sizes
/// from 4 voxels to the box's smallest side. Refused where that side is under 4 voxels (a
/// monolayer at a voxel of a quarter grain: no window holds enough grains to mean anything).
pub fn stress_rev(component: &'static str, centres: &[[f64; 3]], values: &[f64], lo: [f64; 3], hi: [f64; 3], voxel: f64, o: &RevOptions) -> Result<StressRev> {
    let (field, edge) = deposit_field(centres, values, lo, hi, voxel)?;
    let (nz, ny, nx) = field.dim();
    if nz.min(ny).min(nx) < 4 {
        fail!("the box is {nx}×{ny}×{nz} deposit voxels: a stress REV needs at least 4 along each side");
    }
    let mean_um = (edge[0] + edge[1] + edge[2]) / 3.0 * 1e6;
    let box_stress_pa = field.iter().map(|&v| v as f64).sum::<f64>() / field.len() as f64;
    let study = rev_study(field.view(), o, mean_um)?;
    Ok(StressRev { component, voxel_m: edge, box_stress_pa, study })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field's sum over any block of whole voxels, times the voxel volume, is the sum of the
    /// values whose centres fall in that block: the Love–Weber window stress, to f32 rounding.
    #[test]
    fn window_sums_are_the_sums_of_the_grains_inside() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let (lo, hi) = ([0.0, 0.0, 1e-3], [4e-3, 3e-3, 3e-3]);
        let centres: Vec<[f64; 3]> = (0..500).map(|_| [4e-3 * rnd(), 3e-3 * rnd(), 1e-3 + 2e-3 * rnd()]).collect();
        let values: Vec<f64> = (0..500).map(|_| 1e-3 * (0.5 + rnd())).collect();
        let (f, e) = deposit_field(&centres, &values, lo, hi, 2.5e-4).unwrap();
        assert_eq!(f.dim(), (8, 12, 16));
        let vol = e[0] * e[1] * e[2];
        // The block x 4..10, y 2..7, z 1..5 (voxels).
        let block: f64 = f.slice(ndarray::s![1..5, 2..7, 4..10]).iter().map(|&v| v as f64).sum::<f64>() * vol;
        let inside: f64 = centres
            .iter()
            .zip(&values)
            .filter(|(c, _)| (4.0..10.0).contains(&(c[0] / e[0])) && (2.0..7.0).contains(&(c[1] / e[1])) && (1.0..5.0).contains(&((c[2] - 1e-3) / e[2])))
            .map(|(_, v)| v)
            .sum();
        assert!((block / inside - 1.0).abs() < 1e-6, "block {block:e}, grains inside {inside:e}");
        let all: f64 = f.iter().map(|&v| v as f64).sum::<f64>() * vol;
        assert!((all / values.iter().sum::<f64>() - 1.0).abs() < 1e-6);
    }

    /// A simple-cubic lattice of equal grain moments, one grain per deposit voxel, is homogeneous
    /// at every scale: every window of the REV and of the sREV has the stress M/D³ and the spread
    /// is zero, so the sREV size is the smallest window.
    #[test]
    fn a_uniform_lattice_has_the_same_stress_in_every_window() {
        let d = 6e-4;
        let m = 2.5e-5;
        let mut centres = Vec::new();
        for k in 0..10 {
            for j in 0..12 {
                for i in 0..12 {
                    centres.push([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, (k as f64 + 0.5) * d]);
                }
            }
        }
        let values = vec![m; centres.len()];
        let r = stress_rev("zz", &centres, &values, [0.0; 3], [12.0 * d, 12.0 * d, 10.0 * d], d, &RevOptions { window: rockvox_morphology::rev::Window::Cube, ..Default::default() }).unwrap();
        let sigma = m / d.powi(3);
        assert!((r.box_stress_pa / sigma - 1.0).abs() < 1e-6);
        for p in r.study.rev.iter().chain(&r.study.srev) {
            assert!((p.mean / sigma - 1.0).abs() < 1e-6 && p.std <= 1e-6 * sigma, "{} voxels: mean {:e}, std {:e}, expected {sigma:e}", p.diameter_voxels, p.mean, p.std);
        }
        assert_eq!(r.study.srev_diameter_voxels, Some(r.study.srev[0].diameter_voxels));
        // A box thinner than 4 voxels is refused.
        assert!(stress_rev("zz", &centres, &values, [0.0; 3], [12.0 * d, 12.0 * d, 3.0 * d], d, &RevOptions::default()).is_err());
    }
}
