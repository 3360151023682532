//! Morphology against analytic shapes and against PoreSpy 3.2 / scipy on committed fixtures
//! (tests/fixtures/porespy, made by make_porespy_fixtures.py).

use ndarray::Array3;
use rockvox::io::{read_volume, ReadOptions, VoxelData};
use rockvox::morphology::connectivity::{label, Connectivity};
use rockvox::morphology::distance::squared_distance;
use rockvox::morphology::drainage::{drainage, Face};
use rockvox::morphology::thickness::{local_thickness, Radii};
use std::path::PathBuf;

fn fixture(name: &str) -> Array3<u16> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/porespy").join(name);
    match read_volume(&p, &ReadOptions::default()).unwrap().data {
        VoxelData::U8(a) => a.mapv(|v| v as u16),
        VoxelData::U16(a) => a,
        _ => panic!("{name}: unexpected type"),
    }
}

fn blobs() -> Array3<bool> {
    fixture("blobs.npy").mapv(|v| v == 1)
}

/// Squared EDT equals scipy's exactly (integers).
#[test]
fn edt_equals_scipy() {
    let pore = blobs();
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
    let want = fixture("edt_squared.npy");
    let bad = d2.iter().zip(want.iter()).filter(|(a, b)| **a != **b as f32).count();
    assert_eq!(bad, 0, "{bad} voxels differ from scipy");
}

/// Integer local thickness equals PoreSpy's `local_thickness(sizes=[6..1])` voxel for voxel.
#[test]
fn local_thickness_equals_porespy() {
    let pore = blobs();
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
    let lt = local_thickness(pore.view(), &d2, Radii::Integer, [false; 3]);
    let want = fixture("local_thickness.npy");
    let diff: Vec<_> = lt.iter().zip(want.iter()).filter(|(a, b)| **a != **b as f32).collect();
    assert!(diff.is_empty(), "{} voxels differ, e.g. {:?}", diff.len(), &diff[..diff.len().min(5)]);
}

/// Drainage from x = 0 equals PoreSpy's `porosimetry(sizes=[6..1], inlets=x0 face)`.
#[test]
fn drainage_equals_porespy_porosimetry() {
    let pore = blobs();
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
    let inv = drainage(pore.view(), &d2, &[Face::XMin]);
    let want = fixture("porosimetry.npy");
    let diff = inv.iter().zip(want.iter()).filter(|(a, b)| **a != **b as f32).count();
    assert_eq!(diff, 0, "{diff} voxels differ from PoreSpy");
}

/// Component counts equal scipy.ndimage.label for 6, 18 and 26 connectivity, and so do the
/// size histograms (numbering is first-voxel C order in both).
#[test]
fn components_equal_scipy_label() {
    let sparse = fixture("sparse.npy").mapv(|v| v == 1);
    for (conn, file) in [(Connectivity::Six, "labels_6.npy"), (Connectivity::Eighteen, "labels_18.npy"), (Connectivity::TwentySix, "labels_26.npy")] {
        let c = label(sparse.view(), conn, [false; 3]);
        let want = fixture(file);
        let nmax = *want.iter().max().unwrap() as usize;
        assert_eq!(c.count, nmax, "{file}");
        assert!(c.labels.iter().zip(want.iter()).all(|(a, b)| *a == *b as u32), "{file}: labels differ");
    }
}

fn thickness_of(pore: &Array3<bool>, radii: Radii, periodic: [bool; 3]) -> Array3<f32> {
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], periodic);
    local_thickness(pore.view(), &d2, radii, periodic)
}

/// A voxelized ball of radius R centred on a voxel: the exact local thickness inside is R ± 0.5
/// (the voxelized surface is within half a voxel of the sphere); a cylinder of radius R likewise;
/// a slit of width h gives h/2 ± 0.5. (Centred on a voxel corner, the largest inscribed ball is
/// smaller, e.g. √19 = 4.36 for R = 5: the shape itself differs.)
#[test]
fn analytic_shapes() {
    for r in [5.0f64, 8.5, 12.0] {
        let n = 2 * (r.ceil() as usize) + 5; // odd: the centre is a voxel centre
        let c = n as f64 / 2.0;
        let ball = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
            let d2 = (x as f64 + 0.5 - c).powi(2) + (y as f64 + 0.5 - c).powi(2) + (z as f64 + 0.5 - c).powi(2);
            d2 <= r * r
        });
        let lt = thickness_of(&ball, Radii::Exact, [false; 3]);
        let vals: Vec<f32> = lt.iter().zip(ball.iter()).filter(|(_, &b)| b).map(|(&v, _)| v).collect();
        let (lo, hi) = vals.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((lo as f64 - r).abs() <= 0.5 && (hi as f64 - r).abs() <= 0.5, "ball R={r}: {lo}..{hi}");
        // Cylinder along x (periodic along its axis).
        let cyl = Array3::from_shape_fn((n, n, 6), |(z, y, x)| {
            let _ = x;
            (y as f64 + 0.5 - c).powi(2) + (z as f64 + 0.5 - c).powi(2) <= r * r
        });
        let lt = thickness_of(&cyl, Radii::Exact, [true, false, false]);
        let vals: Vec<f32> = lt.iter().zip(cyl.iter()).filter(|(_, &b)| b).map(|(&v, _)| v).collect();
        let (lo, hi) = vals.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((lo as f64 - r).abs() <= 0.5 && (hi as f64 - r).abs() <= 0.5, "cylinder R={r}: {lo}..{hi}");
    }
    for h in [6usize, 9, 14] {
        let slit = Array3::from_shape_fn((h + 2, 5, 5), |(z, _, _)| z >= 1 && z <= h);
        let lt = thickness_of(&slit, Radii::Exact, [true, true, false]);
        for z in 1..=h {
            let v = lt[[z, 2, 2]] as f64;
            assert!((v - h as f64 / 2.0).abs() <= 0.5, "slit h={h}: {v}");
        }
    }
}

/// A bundle of separate tubes of known radii, entered from x = 0: the drainage curve is a
/// staircase. Each tube's bulk is invaded at one radius, its inscribed integer radius r_i (the
/// voxels along its wall follow at smaller radii, as corners and edges keep wetting films), so the
/// large steps of S_w sit at exactly r_i and P_c = 2σ cos θ / r_i there.
#[test]
fn tube_bundle_gives_staircase() {
    let radii = [3.0f64, 5.0, 8.0];
    let n = 20;
    let nz = n * radii.len();
    let pore = Array3::from_shape_fn((nz, n, 12), |(z, y, _)| {
        let k = z / n;
        let (cz, cy) = ((k * n) as f64 + n as f64 / 2.0, n as f64 / 2.0);
        (z as f64 + 0.5 - cz).powi(2) + (y as f64 + 0.5 - cy).powi(2) <= radii[k] * radii[k]
    });
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
    let inv = drainage(pore.view(), &d2, &[Face::XMin]);
    let mut inscribed = Vec::new();
    for (k, &r) in radii.iter().enumerate() {
        let vals: Vec<f32> = inv.indexed_iter().filter(|(i, _)| i.0 / n == k && pore[*i]).map(|(_, &v)| v).collect();
        let max_r = d2.indexed_iter().filter(|(i, _)| i.0 / n == k && pore[*i]).map(|(_, &d)| d.sqrt().floor()).fold(0.0f32, f32::max);
        assert!((max_r as f64 - r).abs() <= 1.0, "tube {k}: inscribed {max_r} for R {r}");
        let at_max = vals.iter().filter(|&&v| v == max_r).count() as f64 / vals.len() as f64;
        assert_eq!(vals.iter().cloned().fold(0.0f32, f32::max), max_r);
        assert!(at_max > 0.5, "tube {k}: only {at_max} of its voxels invaded at r = {max_r}");
        inscribed.push(max_r as f64);
    }
    let sigma = 0.03;
    let (_, curve) = rockvox::analysis::pore_size::drainage_curve(&pore, &d2, &[Face::XMin], Some(1e-6), sigma, 0.0).unwrap();
    let total = pore.iter().filter(|&&p| p).count() as f64;
    let sw_at = |r: f64| curve.points.iter().find(|p| p.radius_voxels == r).map(|p| p.s_w).unwrap_or(1.0);
    // Nothing enters above the largest inscribed radius.
    let rmax = inscribed.iter().cloned().fold(0.0, f64::max);
    assert_eq!(sw_at(rmax + 1.0), 1.0);
    for (k, &ri) in inscribed.iter().enumerate() {
        // The step at r_i takes at least half of tube k's volume.
        let tube = pore.indexed_iter().filter(|(i, &p)| p && i.0 / n == k).count() as f64 / total;
        let drop = sw_at(ri + 1.0) - sw_at(ri);
        assert!(drop >= 0.5 * tube, "tube {k}: S_w falls by {drop} at r = {ri}, tube holds {tube}");
        let p = curve.points.iter().find(|p| p.radius_voxels == ri).unwrap();
        let pc = 2.0 * sigma / (ri * 1e-6);
        assert!((p.pc_pa.unwrap() - pc).abs() < 1e-9 * pc, "P_c at r_i");
    }
}

/// A straight tube (radius 4) thins to one 26-connected line one voxel wide along its axis.
#[test]
fn skeleton_of_a_tube_is_one_thin_line() {
    use rockvox::morphology::skeleton::{neighbour_counts, skeletonize};
    let tube = Array3::from_shape_fn((13, 13, 40), |(z, y, _)| {
        let (dz, dy) = (z as f64 - 6.0, y as f64 - 6.0);
        dz * dz + dy * dy <= 16.0
    });
    let s = skeletonize(tube.view());
    let n = s.iter().filter(|&&v| v).count();
    let c = label(s.view(), Connectivity::TwentySix, [false; 3]);
    assert_eq!(c.count, 1);
    // One voxel per x along most of the length (the ends retract by about the radius).
    assert!((30..=40).contains(&n), "{n} voxels");
    let counts = neighbour_counts(&s);
    assert!(counts.iter().all(|&k| k <= 2), "a branch point on a tube's skeleton");
    for x in 0..40 {
        let in_slice = (0..13).flat_map(|z| (0..13).map(move |y| (z, y))).filter(|&(z, y)| s[[z, y, x]]).count();
        assert!(in_slice <= 1, "x {x}: {in_slice} voxels");
    }
    assert!(s.indexed_iter().all(|((z, y, _), &v)| !v || (z == 6 && y == 6)), "off the axis");
}

/// A 3-D lattice of square channels (3 × 3 × 3 nodes): the skeleton has a junction at every
/// node, the network has 27 bodies, every interior body has coordination 6, and the channels
/// between nodes are throats whose radius is the channel's inscribed radius.
#[test]
fn channel_lattice_network() {
    use rockvox::morphology::network::pore_network;
    use rockvox::morphology::skeleton::skeletonize;
    let (period, w, nodes) = (14usize, 5usize, 3usize);
    let n = period * nodes;
    // Channels of width w centred at 7 + 14k along each axis.
    let inside = |v: usize| (v % period) >= (period - w) / 2 && (v % period) < (period - w) / 2 + w;
    let pore = Array3::from_shape_fn((n, n, n), |(z, y, x)| {
        let (a, b, c) = (inside(x), inside(y), inside(z));
        // At least two of the three coordinates inside: the three crossing bars.
        #[allow(clippy::nonminimal_bool)]
        let on = (a && b) || (b && c) || (a && c);
        on
    });
    let s = skeletonize(pore.view());
    let d = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]).mapv(f32::sqrt);
    let net = pore_network(&s, &d);
    assert_eq!(net.bodies.len(), 27, "bodies {:?}", net.bodies.iter().map(|b| b.centre).collect::<Vec<_>>());
    let centre = period / 2;
    for b in &net.bodies {
        let near = |v: usize| (v as isize - ((v / period) * period + centre) as isize).abs() <= 1;
        assert!(b.centre.iter().all(|&c| near(c)), "body off a node: {:?}", b.centre);
        // Every node has six channels: to neighbours or out through a face.
        assert_eq!(b.coordination, 6, "body at {:?}", b.centre);
    }
    let inner: Vec<_> = net.throats.iter().filter(|t| t.bodies.1.is_some()).collect();
    assert_eq!(inner.len(), 3 * nodes * nodes * (nodes - 1));
    // Inscribed radius of a 5-wide square channel: distance 3 from its centre line to solid.
    assert!(inner.iter().all(|t| (t.radius - 3.0).abs() < 1e-6), "{:?}", inner.iter().map(|t| t.radius).collect::<Vec<_>>());
}

/// Trapping: a closed side pocket keeps its wetting fluid once the channel in front is invaded;
/// without outlets the same pocket drains at its own radius.
#[test]
fn drainage_traps_a_dead_end_pocket() {
    use rockvox::morphology::drainage::drainage_with_trapping;
    let pore = Array3::from_shape_fn((20, 27, 40), |(z, y, x)| {
        ((5..15).contains(&z) && (5..15).contains(&y)) || ((9..12).contains(&z) && (15..26).contains(&y) && (19..22).contains(&x))
    });
    let d2 = squared_distance(pore.mapv(|p| !p).view(), [1.0; 3], [false; 3]);
    let t = drainage_with_trapping(pore.view(), &d2, &[Face::XMin], &[Face::XMax]);
    let free = drainage(pore.view(), &d2, &[Face::XMin]);
    let pocket = |z: usize, y: usize, x: usize| (9..12).contains(&z) && (15..26).contains(&y) && (19..22).contains(&x);
    let (mut trapped, mut pocket_n, mut free_invaded) = (0, 0, 0);
    for ((z, y, x), &p) in pore.indexed_iter() {
        if p && pocket(z, y, x) {
            pocket_n += 1;
            trapped += t.trapped[[z, y, x]] as usize;
            free_invaded += (free[[z, y, x]] > 0.0) as usize;
        } else if p {
            assert!(!t.trapped[[z, y, x]], "channel voxel ({x}, {y}, {z}) trapped");
        }
    }
    assert_eq!(trapped, pocket_n, "the whole pocket stays wetting");
    assert!(free_invaded > pocket_n / 2, "without trapping the pocket drains ({free_invaded} of {pocket_n})");
    // Where both invade, they agree.
    for ((&a, &b), &tr) in t.radius.iter().zip(free.iter()).zip(t.trapped.iter()) {
        if !tr {
            assert_eq!(a, b);
        }
    }
}

/// The skeleton equals scikit-image 0.26's 3-D `skeletonize` (the same Lee–Kashyap–Chu thinning)
/// on the 60³ blobs fixture, voxel for voxel away from the faces
/// (tests/fixtures/skimage/make_skeleton_fixture.py).
#[test]
fn skeleton_equals_scikit_image() {
    use rockvox::morphology::skeleton::skeletonize;
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/skimage/skeleton_blobs.npy");
    let want = match read_volume(&p, &ReadOptions::default()).unwrap().data {
        VoxelData::U8(a) => a.mapv(|v| v == 1),
        _ => panic!("skeleton fixture: unexpected type"),
    };
    let got = skeletonize(blobs().view());
    // Inside the volume the two are identical; on the faces rockvox keeps 3 line ends that
    // scikit-image deletes (it treats the border rows differently; both leave one line per
    // branch), i.e. 0.05 % of the 6638 skeleton voxels.
    let (n, _, _) = got.dim();
    let mut face_diff = 0;
    for (((z, y, x), &a), &b) in got.indexed_iter().zip(want.iter()) {
        let on_face = [z, y, x].iter().any(|&c| c == 0 || c + 1 == n);
        if a != b {
            assert!(on_face, "({x}, {y}, {z}) differs from scikit-image inside the volume");
            face_diff += 1;
        }
    }
    let total = want.iter().filter(|&&v| v).count();
    assert!(face_diff * 1000 <= total, "{face_diff} face voxels differ (of {total})");
}

/// A wetting drop (a sphere of radius r) meeting a flat solid z < 8 at θ: its centre lies
/// r cos θ below the surface plane z = 7.5.
fn cap_on_flat(r: f64, theta_deg: f64) -> Array3<u8> {
    let t = theta_deg.to_radians();
    let cz = 7.5 - r * t.cos();
    let w = (2.0 * r + 12.0) as usize;
    let h = (8.0 + r * (1.0 - t.cos()) + 8.0) as usize;
    let c = (w as f64 - 1.0) / 2.0;
    Array3::from_shape_fn((h, w, w), |(z, y, x)| {
        let (dx, dy, dz) = (x as f64 - c, y as f64 - c, z as f64 - cz);
        if z < 8 {
            1
        } else if dx * dx + dy * dy + dz * dz < r * r {
            2
        } else {
            3
        }
    })
}

/// A wetting drop of radius r on a solid sphere of radius rs at θ: the centres lie
/// d = √(rs² + r² − 2 rs r cos θ) apart (cos θ = n_s·n_wn at the contact circle).
fn cap_on_sphere(rs: f64, r: f64, theta_deg: f64) -> Array3<u8> {
    let d = (rs * rs + r * r - 2.0 * rs * r * theta_deg.to_radians().cos()).sqrt();
    let n = (2.0 * r + 16.0) as usize;
    let c = (n as f64 - 1.0) / 2.0;
    // The solid's centre below the box, the drop's centre d above it.
    let zs = 8.0 - rs;
    let zd = zs + d;
    let nz = (zd + r + 6.0).ceil() as usize;
    Array3::from_shape_fn((nz, n, n), |(z, y, x)| {
        let (dx, dy) = (x as f64 - c, y as f64 - c);
        let (ds, dd) = (z as f64 - zs, z as f64 - zd);
        if dx * dx + dy * dy + ds * ds < rs * rs {
            1
        } else if dx * dx + dy * dy + dd * dd < r * r {
            2
        } else {
            3
        }
    })
}

/// Contact angles of voxelized spherical caps at known angles, on a flat and on a spherical
/// solid. The error of the mean, measured per drop radius (voxels):
///
/// | solid | R | 45° | 90° | 135° | 160° |
/// |---|---|---|---|---|---|
/// | flat | 10 | — | −2.9 | +0.7 | −3.9 |
/// | flat | 16 | — | +0.9 | −2.4 | −2.8 |
/// | flat | 24 | +1.3 | −1.7 | +0.1 | −0.5 |
///
/// and on a solid sphere of radius 40 with R 20: −0.8 (60°), +1.3 (90°), −0.4 (120°).
///
/// "—": the cap rises less than about 3σ + 2 voxels (6 at the default σ) above the solid, so no
/// point is measured: small or flat drops are not resolved. The bound here is 4°, the largest
/// error above with its margin of half a degree; the spread of single points is 1–9°.
#[test]
fn contact_angles_of_spherical_caps() {
    use rockvox::morphology::contact_angle::{contact_angles, ContactAngleOptions};
    let o = ContactAngleOptions::default();
    let mut cases: Vec<(String, Array3<u8>, f64)> = Vec::new();
    for (r, thetas) in [(10.0, &[90.0, 135.0, 160.0][..]), (16.0, &[90.0, 135.0, 160.0]), (24.0, &[45.0, 90.0, 135.0, 160.0])] {
        for &t in thetas {
            cases.push((format!("flat, R {r}"), cap_on_flat(r, t), t));
        }
    }
    for t in [60.0, 90.0, 120.0] {
        cases.push(("sphere 40, R 20".into(), cap_on_sphere(40.0, 20.0, t), t));
    }
    for (what, labels, t) in &cases {
        let m = contact_angles(labels.view(), [1, 2, 3], &o);
        eprintln!("{what}, θ {t}: mean {:.2}, median {:.2}, sd {:.2}, {} points", m.mean_deg, m.median_deg, m.std_deg, m.count);
        assert!(m.count >= 50, "{what}, θ {t}: {} points", m.count);
        assert!((m.mean_deg - t).abs() < 4.0, "{what}, θ {t}: mean {}", m.mean_deg);
    }
    // Too flat a drop is not measured at all rather than measured wrong.
    let m = contact_angles(cap_on_flat(10.0, 30.0).view(), [1, 2, 3], &o);
    assert_eq!(m.count, 0, "mean {}", m.mean_deg);
}
