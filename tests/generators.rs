//! Generated geometries have their known answers.

use ndarray::Array3;
use rockvox::generate::random_pack::{pack_labels, random_pack, Diameters, PackParams};
use rockvox::generate::sphere_array::{sphere_array, Lattice, SphereSize};
use rockvox::generate::synthetic_ct::{synthetic_ct, CtParams};
use rockvox::generate::voxelize::{spheres_fraction, Sphere};
use rockvox::generate::{channels, porous_media, GeneratorSpec};
use rockvox::io::{SampleType, VoxelData, VoxelSize};

fn porosity(l: &Array3<u8>) -> f64 {
    l.iter().filter(|&&v| v == 0).count() as f64 / l.len() as f64
}

/// Sphere arrays: the voxel porosity converges to 1 − c as the cell is resolved more finely.
///
/// Tolerance: a voxel is misclassified only if its centre lies within half a voxel diagonal
/// (h = √3/2) of a sphere surface, so |Δφ| ≤ m·(4π/3)((r+h)³ − (r−h)³)/a³, a rigorous bound that
/// falls as 1/a. Lattice-point theory says the real error falls faster; we require the bound at
/// every resolution and a fall by at least 4× from a = 8–16 to a = 64 (observed: far more).
#[test]
fn sphere_array_porosity_converges_with_resolution() {
    let h = 3f64.sqrt() / 2.0;
    for lattice in [Lattice::Sc, Lattice::Bcc, Lattice::Fcc] {
        for c in [0.125, 0.3, lattice.solid_fraction(lattice.touching_radius(), 1.0)] {
            let mut errs = Vec::new();
            for a in [8usize, 16, 32, 64] {
                let (l, r) = sphere_array(lattice, a, [1, 1, 1], SphereSize::SolidFraction(c)).unwrap();
                let err = (porosity(&l) - (1.0 - c)).abs();
                let m = lattice.basis().len() as f64;
                let bound = m * 4.0 / 3.0 * std::f64::consts::PI * ((r + h).powi(3) - (r - h).max(0.0).powi(3)) / (a as f64).powi(3);
                assert!(err <= bound, "{lattice:?} c={c} a={a}: error {err} above the bound {bound}");
                errs.push(err);
            }
            // A coarse grid can be exact by luck, so compare with the worse of the two coarsest.
            assert!(errs[3] * 4.0 < errs[0].max(errs[1]), "{lattice:?} c={c}: errors {errs:?} do not converge");
            assert!(errs[3] < 2e-3, "{lattice:?} c={c}: error {} at a = 64", errs[3]);
        }
    }
}

#[test]
fn sphere_array_refuses_overlap_and_tiles_cells() {
    assert!(sphere_array(Lattice::Sc, 16, [1, 1, 1], SphereSize::SolidFraction(0.6)).is_err());
    let (one, _) = sphere_array(Lattice::Bcc, 12, [1, 1, 1], SphereSize::Radius(4.0)).unwrap();
    let (many, _) = sphere_array(Lattice::Bcc, 12, [2, 1, 3], SphereSize::Radius(4.0)).unwrap();
    assert_eq!(many.dim(), (36, 12, 24));
    assert!((porosity(&one) - porosity(&many)).abs() < 1e-12);
}

#[test]
fn channels_have_exact_porosity() {
    let s = channels::slit(10, 4, 3, 1);
    assert_eq!(s.dim(), (12, 3, 4));
    assert!((porosity(&s) - 10.0 / 12.0).abs() < 1e-12);
    let d = channels::square_duct(8, 3, 1);
    assert!((porosity(&d) - 64.0 / 100.0).abs() < 1e-12);
    // Tube: pixel count in a disc of radius R differs from πR² by O(R) at most.
    for r in [5.0, 10.5, 20.0] {
        let t = channels::circular_tube(r, 2, 1);
        let n = t.dim().1 as f64;
        let area = porosity(&t) * n * n;
        let exact = std::f64::consts::PI * r * r;
        assert!((area - exact).abs() < 2.0 * std::f64::consts::PI * r * 0.71, "R={r}: {area} vs {exact}");
    }
}

#[test]
fn random_pack_is_seeded_non_overlapping_and_matches_its_spheres() {
    let p = PackParams {
        size: [64, 64, 64],
        diameters: Diameters::Uniform { min: 8.0, max: 16.0 },
        solid_fraction: 0.3,
        periodic: true,
        seed: 42,
        max_attempts: 20_000,
    };
    let a = random_pack(&p).unwrap();
    let b = random_pack(&p).unwrap();
    assert_eq!(a.spheres, b.spheres, "same seed, same pack");
    let c = random_pack(&PackParams { seed: 43, ..p.clone() }).unwrap();
    assert_ne!(a.spheres, c.spheres);
    for (i, s) in a.spheres.iter().enumerate() {
        for t in &a.spheres[..i] {
            let d2: f64 = (0..3)
                .map(|k| {
                    let d = (s.centre[k] - t.centre[k]).abs();
                    d.min(64.0 - d).powi(2)
                })
                .sum();
            assert!(d2.sqrt() >= s.radius + t.radius - 1e-9, "overlap");
        }
    }
    assert!(a.solid_fraction >= 0.3);
    // Voxelized porosity vs the spheres' continuum porosity: within the surface-shell bound,
    // in practice far closer (0.3 %).
    let l = pack_labels(&p, &a);
    assert!((porosity(&l) - (1.0 - a.solid_fraction)).abs() < 0.005, "{} vs {}", porosity(&l), 1.0 - a.solid_fraction);
    // Walled: every sphere inside the box.
    let w = random_pack(&PackParams { periodic: false, ..p.clone() }).unwrap();
    assert!(w.spheres.iter().all(|s| (0..3).all(|k| s.centre[k] >= s.radius && s.centre[k] <= 64.0 - s.radius)));
    // Impossible targets fail with advice.
    let e = random_pack(&PackParams { solid_fraction: 0.6, diameters: Diameters::Constant { d: 10.0 }, max_attempts: 200, ..p }).unwrap_err();
    assert!(e.to_string().contains("jammed"), "{e}");
}

#[test]
fn porous_media_reach_target_porosity() {
    let (l, s) = porous_media::overlapping_spheres([48, 48, 48], 4.0, 0.4, 1).unwrap();
    // One sphere is 268 voxels of 110592: the stopping rule lands within a batch of that.
    assert!((porosity(&l) - 0.4).abs() < 0.01, "{}", porosity(&l));
    assert!(porosity(&l) <= 0.4);
    assert!(!s.is_empty());
    for periodic in [true, false] {
        let b = porous_media::blobs([40, 40, 40], 0.35, 1.5, periodic, 9).unwrap();
        assert!((porosity(&b) - 0.35).abs() < 1.0 / 64000.0 + 1e-12);
        assert_eq!(b, porous_media::blobs([40, 40, 40], 0.35, 1.5, periodic, 9).unwrap());
    }
}

#[test]
fn supersampled_fraction_approaches_sphere_volume() {
    let s = [Sphere { centre: [10.3, 9.7, 10.1], radius: 6.2 }];
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 6.2f64.powi(3);
    let e1 = (spheres_fraction([20, 20, 20], &s, [false; 3], 1).sum() as f64 - exact).abs();
    let e4 = (spheres_fraction([20, 20, 20], &s, [false; 3], 4).sum() as f64 - exact).abs();
    assert!(e4 < e1.max(1.0) && e4 / exact < 0.01, "k=1 {e1}, k=4 {e4}");
}

#[test]
fn synthetic_ct_levels_and_noise() {
    let labels = Array3::from_shape_fn((20, 20, 20), |(_, _, x)| u8::from(x >= 10));
    let clean = CtParams { snr: f64::INFINITY, blur_sigma: 0.0, output: SampleType::F32, ..Default::default() };
    let VoxelData::F32(g) = synthetic_ct(&labels, &clean).unwrap() else { panic!() };
    assert_eq!(g[[0, 0, 0]], 15000.0);
    assert_eq!(g[[0, 0, 19]], 40000.0);
    let noisy = CtParams { snr: 5.0, ..clean.clone() };
    let VoxelData::F32(n) = synthetic_ct(&labels, &noisy).unwrap() else { panic!() };
    let pore: Vec<f64> = n.indexed_iter().filter(|((_, _, x), _)| *x < 10).map(|(_, &v)| v as f64).collect();
    let mean = pore.iter().sum::<f64>() / pore.len() as f64;
    let sd = (pore.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / pore.len() as f64).sqrt();
    // σ = contrast / SNR = 25000 / 5; with 4000 samples the sample σ is within 5 % (≈ 4.5 standard errors).
    assert!((sd - 5000.0).abs() < 250.0, "noise σ {sd}");
    assert!((mean - 15000.0).abs() < 300.0);
    assert_eq!(synthetic_ct(&labels, &noisy).unwrap(), synthetic_ct(&labels, &noisy).unwrap());
}

#[test]
fn generator_spec_carries_legend_and_provenance() {
    let spec = GeneratorSpec::Blobs { size: [16, 16, 16], porosity: 0.5, blobiness: 1.0, periodic: true, seed: 3 };
    let (v, _) = spec.generate(VoxelSize::default()).unwrap();
    assert!(v.is_labels());
    assert!(v.meta.provenance.operations[0].contains("\"kind\":\"blobs\""));
    let bad = GeneratorSpec::Blobs { size: [0, 16, 16], porosity: 0.5, blobiness: 1.0, periodic: true, seed: 3 };
    assert!(bad.generate(VoxelSize::default()).is_err());
    let huge = GeneratorSpec::Blobs { size: [1 << 20, 1 << 20, 1 << 20], porosity: 0.5, blobiness: 1.0, periodic: true, seed: 3 };
    assert!(huge.generate(VoxelSize::default()).unwrap_err().to_string().contains("large"));
}

#[test]
fn gaussian_impulse_response_has_variance_sigma_squared() {
    let mut a = Array3::<f32>::zeros((1, 1, 41));
    a[[0, 0, 20]] = 1.0;
    let b = rockvox::morphology::filters::gaussian(&a, [2.5, 0.0, 0.0], [false; 3]);
    let var: f64 = b.indexed_iter().map(|((_, _, x), &v)| v as f64 * (x as f64 - 20.0).powi(2)).sum();
    // Truncating the kernel at ±4σ removes 0.11 % of a normal's variance; allow 0.2 %.
    assert!((var - 6.25).abs() < 0.002 * 6.25, "{var}");
}

#[test]
fn supersampled_sphere_array_is_a_partial_volume_gray() {
    let spec = GeneratorSpec::SphereArray { lattice: Lattice::Sc, cell: 12, cells: [1, 1, 1], radius: None, solid_fraction: Some(0.3), supersample: Some(4) };
    let (v, _) = spec.generate(VoxelSize::default()).unwrap();
    let VoxelData::F32(f) = &v.data else { panic!("not f32") };
    assert!(!v.is_labels());
    assert!(f.iter().all(|&x| (0.0..=1.0).contains(&x)));
    assert!(f.iter().any(|&x| x > 0.0 && x < 1.0), "no partial voxels");
    // Mean solid fraction approaches c = 0.3 better than the 1-sample voxelization at this
    // coarse cell (12 voxels): 64 samples per voxel.
    let mean = f.iter().map(|&x| x as f64).sum::<f64>() / f.len() as f64;
    let (l, _) = sphere_array(Lattice::Sc, 12, [1, 1, 1], SphereSize::SolidFraction(0.3)).unwrap();
    let coarse = 1.0 - porosity(&l);
    assert!((mean - 0.3).abs() < (coarse - 0.3).abs().max(1e-3), "supersampled {mean} vs plain {coarse}");
}
