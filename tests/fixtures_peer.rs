//! Files written by Python's tifffile, numpy and h5py (tests/fixtures, made by make_fixtures.py)
//! read with the right samples, order and voxel sizes.

use rockvox::io::*;
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn sums(v: &Volume) -> (f64, f64, f64) {
    let [nz, ny, nx] = v.shape();
    let (mut s, mut zs, mut xs) = (0.0, 0.0, 0.0);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                // Sum in f64 of each sample's exact value (f32 → f64 is exact).
                let val = v.data.get_f64(z, y, x);
                s += val;
                zs += val * (z + 1) as f64;
                xs += val * (x + 1) as f64;
            }
        }
    }
    (s, zs, xs)
}

#[test]
fn every_fixture_matches_expected() {
    let exp: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir().join("expected.json")).unwrap()).unwrap();
    let mut checked = 0;
    for (name, e) in exp.as_object().unwrap() {
        let p = dir().join(name);
        let opts = ReadOptions { dataset: name.ends_with(".h5").then(|| "scan/labels".to_string()), ..Default::default() };
        if e.get("error").is_some() {
            assert!(read_volume(&p, &opts).is_err(), "{name} should fail");
            continue;
        }
        let v = read_volume(&p, &opts).unwrap_or_else(|err| panic!("{name}: {err}"));
        let [nz, ny, nx] = v.shape();
        let shape: Vec<usize> = e["shape_xyz"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect();
        assert_eq!(vec![nx, ny, nz], shape, "{name}: shape");
        assert_eq!(v.data.sample_type().to_string(), e["dtype"].as_str().unwrap(), "{name}: dtype");
        let (s, zs, xs) = sums(&v);
        // Sums of f32 values in f64 agree to rounding of the Python side's summation order.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        assert!(close(s, e["sum"].as_f64().unwrap()), "{name}: sum {s} vs {}", e["sum"]);
        assert!(close(zs, e["zsum"].as_f64().unwrap()), "{name}: zsum {zs} (slice order)");
        assert!(close(xs, e["xsum"].as_f64().unwrap()), "{name}: xsum {xs} (axis order)");
        if let Some(vs) = e.get("voxel_size") {
            let um = v.meta.voxel_size.in_unit(LengthUnit::Um).unwrap_or_else(|| panic!("{name}: voxel size has no unit"));
            for (axis, got) in [("x", um.x), ("y", um.y), ("z", um.z)] {
                if let Some(want) = vs.get(axis).and_then(|w| w.as_f64()) {
                    // Resolution tags are rationals: 200/1069 px/µm is 5.345 µm exactly.
                    assert!((got - want).abs() < 1e-9 * want, "{name}: voxel {axis} {got} vs {want}");
                }
            }
        }
        checked += 1;
    }
    assert!(checked >= 9, "only {checked} fixtures checked");
}

#[test]
fn hdf5_fixture_legend_from_attributes() {
    let v = read_volume(&dir().join("volume.h5"), &ReadOptions { dataset: Some("scan/labels".into()), ..Default::default() }).unwrap();
    assert_eq!(v.meta.legend, Some(Legend::default()));
    assert!((v.porosity().unwrap() - 0.375).abs() < 1e-12);
}

#[test]
fn plain_tifffile_resolution_is_not_a_voxel_size() {
    let v = read_volume(&dir().join("packbits_u8.tif"), &ReadOptions::default()).unwrap();
    assert_eq!(v.meta.voxel_size.unit, LengthUnit::Voxel);
}
