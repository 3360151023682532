//! Invasion-sequence drainage and imbibition against geometries whose entry radii are known:
//! a bundle of tubes, a chain of pore bodies and throats, and a dead-end pore behind a throat.

use ndarray::Array3;
use rockvox::analysis::pore_size::{capillary_cycle, solid_distance2, thickness};
use rockvox::morphology::drainage::Face;
use rockvox::morphology::invasion::{drainage_sequence, imbibition_sequence, Voxel};
use rockvox::morphology::thickness::Radii;

/// Distance from a voxel centre on a tube's axis to the nearest voxel outside the digitized
/// disk {a² + b² ≤ R²}: the smallest integer norm above R².
fn axis_distance(r: i64) -> f32 {
    let mut best = i64::MAX;
    for a in 0..=r + 1 {
        for b in 0..=r + 1 {
            let q = a * a + b * b;
            if q > r * r {
                best = best.min(q);
            }
        }
    }
    (best as f32).sqrt()
}

/// Three tubes along x of radii 6, 4 and 2 voxels in one block.
fn tube_bundle() -> (Array3<bool>, Vec<(usize, usize, i64)>) {
    let tubes = vec![(8usize, 8usize, 6i64), (8, 24, 4), (8, 36, 2)];
    let pore = Array3::from_shape_fn((17, 42, 30), |(z, y, _)| {
        tubes.iter().any(|&(cz, cy, r)| {
            let (a, b) = (z as i64 - cz as i64, y as i64 - cy as i64);
            a * a + b * b <= r * r
        })
    });
    (pore, tubes)
}

#[test]
fn tube_bundle_drains_largest_first_at_its_inscribed_radius() {
    let (pore, tubes) = tube_bundle();
    let d2 = solid_distance2(&pore);
    let inv = drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
    let nx = pore.dim().2;
    let mut last_axis_step = 0;
    for &(cz, cy, r) in &tubes {
        let entry = axis_distance(r);
        // Every axis voxel enters at the tube's inscribed radius ...
        for x in 0..nx {
            let s = inv.step_of(cz, cy, x).expect("axis invaded");
            assert_eq!(inv.step_radius(s), entry, "tube r = {r} at x = {x}");
        }
        // ... and after the whole axis of every larger tube.
        let first = (0..nx).map(|x| inv.step_of(cz, cy, x).unwrap()).min().unwrap();
        assert!(first > last_axis_step, "tube r = {r} entered before a larger one finished");
        last_axis_step = (0..nx).map(|x| inv.step_of(cz, cy, x).unwrap()).max().unwrap();
    }
    // The pressure-controlled curve has a point at each tube's entry radius.
    let c = inv.curve();
    for &(_, _, r) in &tubes {
        assert!(c.iter().any(|p| p.radius_voxels == axis_distance(r) as f64), "no curve point at tube r = {r}");
    }
    assert_eq!(inv.final_saturation(), 1.0);
}

#[test]
fn tube_bundle_imbibes_smallest_first_whole_tubes() {
    let (pore, tubes) = tube_bundle();
    let d2 = solid_distance2(&pore);
    let lt = thickness(&pore, &d2, Radii::Exact);
    let inv = imbibition_sequence(pore.view(), &lt, &[Face::XMin], None);
    let total = pore.iter().filter(|&&p| p).count() as f64;
    // Whole tubes, smallest first: after the last voxel of a tube, S_w is the volume of it and
    // the smaller tubes.
    let mut filled = 0usize;
    for &(cz, cy, r) in tubes.iter().rev() {
        let voxels: Vec<(usize, usize, usize)> = pore
            .indexed_iter()
            .filter(|&((z, y, _), &p)| p && (z as i64 - cz as i64).pow(2) + (y as i64 - cy as i64).pow(2) <= r * r)
            .map(|(i, _)| i)
            .collect();
        let last = voxels.iter().map(|&(z, y, x)| inv.step_of(z, y, x).unwrap()).max().unwrap();
        for &(z, y, x) in &voxels {
            assert_eq!(inv.step_radius(inv.step_of(z, y, x).unwrap()), axis_distance(r), "tube r = {r}");
        }
        filled += voxels.len();
        assert!((inv.s_w(last) - filled as f64 / total).abs() < 1e-12, "tube r = {r}");
    }
}

/// Spherical bodies of radius 7 along x joined by square throats 3 voxels wide (inscribed
/// distance 2), the chain opening on both x faces through throats.
fn chain() -> Array3<bool> {
    let (nz, ny, nx) = (17, 17, 64);
    let centres = [12i64, 32, 52];
    Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| {
        let (dz, dy) = (z as i64 - 8, y as i64 - 8);
        let body = centres.iter().any(|&c| dz * dz + dy * dy + (x as i64 - c).pow(2) <= 49);
        body || (dz.abs() <= 1 && dy.abs() <= 1)
    })
}

#[test]
fn pore_throat_chain_drains_at_the_throat_and_imbibes_at_the_body() {
    let pore = chain();
    let d2 = solid_distance2(&pore);
    let throat = 2.0f64; // centre of a 3 × 3 square to the nearest outside voxel
    let body = axis_distance(7) as f64;
    // Drainage: nothing beyond the inlet throat until the pressure reaches the throat's entry
    // radius; then every body fills at once.
    let dr = drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
    let c = dr.curve();
    let before = c.iter().filter(|p| p.radius_voxels > throat).map(|p| 1.0 - p.s_w).fold(0.0, f64::max);
    let at = c.iter().filter(|p| p.radius_voxels >= throat).map(|p| 1.0 - p.s_w).fold(0.0, f64::max);
    assert_eq!(before, 0.0, "invaded before the throat's entry pressure");
    assert!(at > 0.9, "bodies not invaded at the throat's entry pressure: {at}");
    // Imbibition from a pore space full of non-wetting fluid: the first throat fills at its own
    // radius, the first body only when the pressure falls to the body's radius — and the rest
    // of the chain behind it then too.
    let lt = thickness(&pore, &d2, Radii::Exact);
    let im = imbibition_sequence(pore.view(), &lt, &[Face::XMin], None);
    // The inlet throat snaps off at its own radius, first of all.
    assert_eq!(im.step_of(8, 8, 0), Some(1));
    assert_eq!(im.step_radius(1) as f64, throat);
    let c = im.curve();
    let below = c.iter().filter(|p| p.radius_voxels < body).map(|p| p.s_w).fold(0.0, f64::max);
    let at = c.iter().filter(|p| p.radius_voxels <= body).map(|p| p.s_w).fold(0.0, f64::max);
    assert!(below < 0.1, "bodies imbibed below their radius: S_w = {below}");
    assert!(at > 0.999, "chain not imbibed at the body radius: S_w = {at}");
    assert!(c.iter().any(|p| p.radius_voxels == body), "no imbibition point at the body radius {body}");
}

#[test]
fn dead_end_pore_behind_a_throat_keeps_its_wetting_fluid() {
    // A square channel along x (10 × 10) with a spherical pore (radius 5) beside it, joined by a
    // throat 3 voxels wide and 4 long.
    let pore = Array3::from_shape_fn((20, 34, 40), |(z, y, x)| {
        let channel = (5..15).contains(&z) && (5..15).contains(&y);
        let throat = (9..12).contains(&z) && (15..19).contains(&y) && (19..22).contains(&x);
        let (dz, dy, dx) = (z as i64 - 10, y as i64 - 24, x as i64 - 20);
        channel || throat || dz * dz + dy * dy + dx * dx <= 25
    });
    let d2 = solid_distance2(&pore);
    let mut inv = drainage_sequence(pore.view(), &d2, &[Face::XMin], None);
    let untrapped = inv.final_saturation();
    inv.trap(&[Face::XMax]);
    let sphere: Vec<_> = pore.indexed_iter().filter(|&((z, y, x), &p)| p && (z as i64 - 10).pow(2) + (y as i64 - 24).pow(2) + (x as i64 - 20).pow(2) <= 25).map(|(i, _)| i).collect();
    for &(z, y, x) in &sphere {
        assert_eq!(inv.voxel(z, y, x), Voxel::Trapped, "pore voxel {z},{y},{x}");
    }
    assert_eq!(untrapped, 1.0);
    assert!(inv.final_saturation() <= 1.0 - sphere.len() as f64 / inv.pore_voxels() as f64);
    // The channel's core reaches the outlet.
    assert!(matches!(inv.voxel(10, 10, 39), Voxel::Step(_)));
}

#[test]
fn cycle_shows_hysteresis_and_a_residual() {
    // The chain beside a dead-end body: the cycle leaves wetting fluid behind (the dead end)
    // after drainage and non-wetting fluid after imbibition where a body loses its outlet.
    let pore = chain();
    let d2 = solid_distance2(&pore);
    let lt = thickness(&pore, &d2, Radii::Exact);
    let c = capillary_cycle(&pore, &d2, &lt, &rockvox::analysis::pore_size::InvasionOptions { inlets: vec![Face::XMin], outlets: vec![Face::XMax], points: 0, voxel_m: Some(1e-6), sigma: 0.03, theta: 0.0 }).unwrap();
    // Drainage through throats needs a higher pressure (smaller radius) than imbibition
    // through bodies gives back: at equal S_w the drainage radius is the smaller.
    let r_at = |pts: &[rockvox::analysis::pore_size::CurvePoint], sw: f64, drain: bool| -> f64 {
        pts.iter().filter(|p| if drain { p.s_w <= sw } else { p.s_w >= sw }).map(|p| p.radius_voxels).next().unwrap()
    };
    let rd = r_at(&c.primary.curve.points, 0.5, true);
    let ri = r_at(&c.imbibition.curve.points, 0.5, false);
    assert!(rd < ri, "no hysteresis: drainage radius {rd} vs imbibition {ri}");
    assert!(c.s_wi >= 0.0 && c.s_wi < 0.2, "S_wi = {}", c.s_wi);
    // Imbibition starts where drainage ended; secondary drainage where imbibition ended.
    assert!((c.imbibition.curve.points[0].s_w - c.s_wi).abs() < 1e-12);
    assert!((c.secondary.curve.points[0].s_w - (1.0 - c.s_nr)).abs() < 1e-12);
}
