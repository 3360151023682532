//! Segmentation of synthetic CT images scored against the labels they were made from.

use ndarray::Array3;
use rockvox::generate::synthetic_ct::{synthetic_ct, CtParams};
use rockvox::generate::GeneratorSpec;
use rockvox::io::{Legend, Metadata, Phase, SampleType, Volume, VoxelData, VoxelSize};
use rockvox::segment::{score, segment, Denoise, Keep, Method, SegmentParams};
use std::collections::BTreeMap;

fn truth(spec: GeneratorSpec) -> Volume {
    spec.generate(VoxelSize::isotropic(5.0, rockvox::io::LengthUnit::Um)).unwrap().0
}

fn ct(labels: &Volume, snr: f64, seed: u64) -> Volume {
    let p = CtParams { snr, blur_sigma: 0.8, seed, output: SampleType::U16, ..Default::default() };
    Volume::new(synthetic_ct(labels.label_data().unwrap(), &p).unwrap(), Metadata { voxel_size: labels.meta.voxel_size, ..Default::default() })
}

/// The bar: at SNR ≥ 5 (with partial-volume blur σ = 0.8 voxel) porosity within 0.01 and
/// pore Dice ≥ 0.97, on blobs and on a sphere pack, with a radius-1 median or a σ = 1 Gaussian and
/// Otsu. The media must be resolved: features several voxels across (blobs of blobiness 0.5 at 96³,
/// spheres of 10–18 voxels). docs/segmentation.md shows where it breaks (finer media, lower SNR).
#[test]
fn two_phase_at_snr_5_and_10() {
    let media = [
        GeneratorSpec::Blobs { size: [96, 96, 96], porosity: 0.35, blobiness: 0.5, periodic: false, seed: 3 },
        GeneratorSpec::RandomPack {
            size: [64, 64, 64],
            porosity: 0.65,
            diameters: rockvox::generate::random_pack::Diameters::Uniform { min: 10.0, max: 18.0 },
            periodic: true,
            seed: 5,
            max_attempts: 20_000,
            supersample: None,
        },
    ];
    for spec in media {
        let t = truth(spec.clone());
        for snr in [5.0, 10.0] {
            let g = ct(&t, snr, 11);
            for dn in [Denoise::Median(1), Denoise::Gaussian(1.0)] {
            let p = SegmentParams { denoise: vec![dn.clone()], method: Method::Otsu, ..Default::default() };
            let (seg, rep) = segment(&g, &p).unwrap();
            let s = score(&seg, &t).unwrap();
            let dice_pore = s.dice.iter().find(|d| d.0 == 0).unwrap().1;
            assert!(s.porosity_error.abs() < 0.01, "{} SNR {snr} {dn:?}: porosity error {}", spec.name(), s.porosity_error);
            assert!(dice_pore >= 0.97, "{} SNR {snr} {dn:?}: pore Dice {dice_pore}", spec.name());
            assert_eq!(rep.thresholds.len(), 1);
            }
        }
    }
}

/// Three phases (solid, brine, CO2 or oil): multi-Otsu with 3 classes recovers each fluid's
/// saturation within 0.02 at SNR 8.
#[test]
fn three_phase_saturations() {
    // A resolved medium (features ~10 voxels across): where non-wetting fluid meets solid, the blur
    // makes a shell of brine-gray voxels, and a finer medium has proportionally more of them
    // (S_w error 0.028 at blobiness 0.4, within 0.02 here; docs/segmentation.md).
    let t2 = truth(GeneratorSpec::Blobs { size: [96, 96, 96], porosity: 0.4, blobiness: 0.25, periodic: false, seed: 9 });
    let pore = rockvox::metrics::pore_mask(&t2).unwrap();
    let d2 = rockvox::analysis::pore_size::solid_distance2(&pore);
    let inv = rockvox::morphology::drainage::drainage(pore.view(), &d2, &[]);
    let (l3, sw) = rockvox::analysis::pore_size::labels_at_saturation(&pore, &inv, 0.5);
    let legend = Legend(BTreeMap::from([(1, Phase::Solid), (2, Phase::Wetting), (3, Phase::NonWetting)]));
    let t3 = Volume::labels(l3, legend, t2.meta.voxel_size);
    let g = ct(&t3, 8.0, 4);
    let (seg, rep) = segment(&g, &SegmentParams { denoise: vec![Denoise::Median(1)], method: Method::MultiOtsu(3), ..Default::default() }).unwrap();
    let (w, nw) = rep.saturation.unwrap();
    assert!((w - sw).abs() < 0.02 && (nw - (1.0 - sw)).abs() < 0.02, "S_w {w} vs {sw}");
    assert!((seg.porosity().unwrap() - t3.porosity().unwrap()).abs() < 0.01);
}

#[test]
fn clean_up_and_bad_input() {
    let t = truth(GeneratorSpec::Blobs { size: [40, 40, 40], porosity: 0.3, blobiness: 2.0, periodic: false, seed: 2 });
    let g = ct(&t, 20.0, 1);
    // Keeping only percolating pore leaves only spanning clusters.
    let (seg, rep) = segment(&g, &SegmentParams { keep: Keep::Percolating(0), min_pore_cluster: 10, ..Default::default() }).unwrap();
    assert!((rep.porosity_connected[0] - rep.porosity_total).abs() < 1e-12, "{rep:?}");
    let (plain, _) = segment(&g, &SegmentParams::default()).unwrap();
    assert!(seg.porosity().unwrap() <= plain.porosity().unwrap());
    let err = |v: &Volume, p: &SegmentParams| segment(v, p).unwrap_err().to_string();
    // NaN in a float image.
    let mut f = Array3::<f32>::from_elem((4, 4, 4), 1.0);
    f[[1, 2, 3]] = f32::NAN;
    f[[0, 0, 0]] = 0.0;
    let e = err(&Volume::new(VoxelData::F32(f), Metadata::default()), &SegmentParams::default());
    assert!(e.contains("non-finite") && e.contains("x=3, y=2, z=1"), "{e}");
    // Constant image.
    let e = err(&Volume::new(VoxelData::U16(Array3::from_elem((4, 4, 4), 7)), Metadata::default()), &SegmentParams::default());
    assert!(e.contains("constant"), "{e}");
    // More classes than gray values.
    let two = Array3::from_shape_fn((4, 4, 4), |(z, _, _)| if z < 2 { 10u16 } else { 20 });
    let e = err(&Volume::new(VoxelData::U16(two), Metadata::default()), &SegmentParams { method: Method::MultiOtsu(3), ..Default::default() });
    assert!(e.contains("3 classes") && e.contains("only 2"), "{e}");
    // A label volume.
    let e = err(&t, &SegmentParams::default());
    assert!(e.contains("label volume"), "{e}");
    // A clean-up that removes everything.
    let closed = Array3::from_shape_fn((10, 10, 10), |(z, y, x)| if (4..6).contains(&z) && (4..6).contains(&y) && (4..6).contains(&x) { 100u16 } else { 1000 });
    let e = err(&Volume::new(VoxelData::U16(closed), Metadata::default()), &SegmentParams { keep: Keep::Percolating(0), ..Default::default() });
    assert!(e.contains("no pore voxel"), "{e}");
}

#[test]
fn cli_segment_with_truth_and_preview() {
    let d = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| std::process::Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(d.path()).args(args).output().unwrap();
    assert!(run(&["generate", "blobs", "--size", "48", "--porosity", "0.4", "--blobiness", "0.5", "-o", "t.tif"]).status.success());
    assert!(run(&["generate", "ct", "t.tif", "--snr", "8", "-o", "g.tif"]).status.success());
    let o = run(&["segment", "g.tif", "-o", "s.tif", "--denoise", "median1", "--truth", "t.tif", "--preview", "prev", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["score"]["accuracy"].as_f64().unwrap() > 0.95, "{j}");
    assert!(d.path().join("prev/preview_z.png").is_file());
    let o = run(&["segment", "g.tif", "-o", "s2.tif", "--crop", "0:100,0:5,0:5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the volume"));
    assert!(!d.path().join("s2.tif").exists());
}

/// Otsu and multi-Otsu pick the same bins as scikit-image 0.26 on the committed histograms
/// (tests/fixtures/skimage, made by make_skimage_thresholds.py).
#[test]
fn thresholds_equal_scikit_image() {
    use rockvox::segment::threshold::{multi_otsu, otsu, Histogram};
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/skimage/thresholds.json");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let (lo, width) = (j["lo"].as_f64().unwrap(), j["width"].as_f64().unwrap());
    let mut checked = 0;
    for (name, h) in j["histograms"].as_object().unwrap() {
        let counts: Vec<u64> = h["counts"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
        let gh = Histogram::from_edges(lo, width, counts);
        assert_eq!(otsu(&gh).unwrap() as u64, h["otsu"]["bin"].as_u64().unwrap(), "{name}: otsu");
        assert_eq!(gh.centre(otsu(&gh).unwrap()), h["otsu"]["threshold"].as_f64().unwrap());
        for (key, k) in [("multiotsu3", 3), ("multiotsu4", 4)] {
            if let Some(m) = h.get(key) {
                let want: Vec<u64> = m["bins"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap()).collect();
                let got: Vec<u64> = multi_otsu(&gh, k).unwrap().into_iter().map(|b| b as u64).collect();
                assert_eq!(got, want, "{name}: {key}");
                checked += 1;
            }
        }
        checked += 1;
    }
    assert!(checked >= 11, "{checked}");
}

/// An 80 × 80 × 16 blobs medium (its labels) and its CT with dark air outside a cylinder of
/// radius r centred at (cx, cy): a core in a square field of view.
fn core_scan(r: f64, cx: f64, cy: f64) -> (Volume, Volume) {
    let t = truth(GeneratorSpec::Blobs { size: [80, 80, 16], porosity: 0.3, blobiness: 0.5, periodic: false, seed: 1 });
    let g0 = ct(&t, 10.0, 3);
    let VoxelData::U16(mut a) = g0.data.clone() else { panic!() };
    for ((_, y, x), v) in a.indexed_iter_mut() {
        if (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2) > r * r {
            *v = 3000; // air: darker than pore
        }
    }
    (t, Volume::new(VoxelData::U16(a), g0.meta.clone()))
}

/// A cylindrical core in a square field of view with dark air around it: the core is found and
/// the crop box lies inside the cylinder, close to the largest inscribed square.
#[test]
fn finds_and_crops_a_cylindrical_core() {
    let (r, cx, cy) = (30.0f64, 42.0f64, 38.0f64);
    let (_, g) = core_scan(r, cx, cy);
    let core = rockvox::segment::detect_core(&g).unwrap();
    assert!((core.cx - cx).abs() < 1.0 && (core.cy - cy).abs() < 1.0 && (core.radius - r).abs() < 1.0, "{core:?}");
    let b = rockvox::segment::core_box(&core, g.shape());
    for (x, y) in [(b.x0, b.y0), (b.x1 - 1, b.y0), (b.x0, b.y1 - 1), (b.x1 - 1, b.y1 - 1)] {
        let d2 = (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2);
        assert!(d2 <= r * r, "corner ({x}, {y}) outside the core");
    }
    let side = (b.x1 - b.x0) as f64;
    assert!(side >= r * 2f64.sqrt() - 4.0, "box side {side} for r {r}");
    let png = rockvox::segment::histogram_png(&g, &[20000.0]).unwrap();
    assert!(png.len() > 100);
}

/// Masking instead of cropping keeps the whole core: the outer air becomes the "outside core"
/// label, stays out of the histogram (so Otsu still splits pore from grain, not air from rock),
/// and the porosity is taken over the core's voxels. A grain touching the sleeve is not
/// "floating", so removing floating solid keeps it.
#[test]
fn masks_the_outside_of_a_cylindrical_core() {
    let (t, g) = core_scan(30.0, 40.0, 40.0);
    let core = rockvox::segment::detect_core(&g).unwrap();
    // Without the mask, the air (a third of the field) is the darkest class and counts as pore.
    let (_, plain) = segment(&g, &SegmentParams::default()).unwrap();
    let p = SegmentParams { core_mask: Some(core), remove_floating_solid: true, ..Default::default() };
    let (seg, rep) = segment(&g, &p).unwrap();
    let inside = rockvox::segment::core_inside(&core, seg.label_data().unwrap().dim());
    let s = seg.label_data().unwrap();
    let tl = t.label_data().unwrap();
    let (mut hit, mut tot, mut truth_pore) = (0usize, 0usize, 0usize);
    for ((i, &l), &tv) in inside.iter().zip(s.iter()).zip(tl.iter()) {
        if *i {
            tot += 1;
            hit += ((l == 0) == (tv == 0)) as usize;
            truth_pore += (tv == 0) as usize;
        } else {
            assert_eq!(l, rockvox::segment::OUTSIDE_CORE);
        }
    }
    let phi_true = truth_pore as f64 / tot as f64;
    assert_eq!(rep.voxels_in_core, Some(tot as u64));
    assert!((rep.porosity_total - phi_true).abs() < 0.01, "masked porosity {} against {phi_true}", rep.porosity_total);
    assert!(hit as f64 / tot as f64 > 0.97, "accuracy inside the core {}", hit as f64 / tot as f64);
    assert!(plain.porosity_total > phi_true + 0.1, "unmasked {} should count the air", plain.porosity_total);
    assert!(seg.legend().unwrap().0.contains_key(&rockvox::segment::OUTSIDE_CORE));
}
