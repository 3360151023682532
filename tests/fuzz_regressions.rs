//! Inputs the fuzzers (`fuzz/`, scripts/fuzz.sh) found to crash, hang or over-allocate, kept
//! after the fix: each must now read as a volume or an error. One folder per fuzz target under
//! `tests/fixtures/fuzz/`, read as that target reads it (on stable, without sanitizers: an
//! over-allocation aborts this test binary, a panic fails the test).

use std::path::Path;

fn inputs(target: &str) -> Vec<std::path::PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz").join(target);
    let mut v: Vec<_> = std::fs::read_dir(&d).map(|r| r.map(|e| e.unwrap().path()).collect()).unwrap_or_default();
    v.sort();
    v
}

/// Read `bytes` as a file named `name` through `read_volume`, as the fuzz target does.
fn read_as(name: &str, bytes: &[u8]) -> Result<rockvox::io::Volume, String> {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    rockvox::io::read_volume(&p, &rockvox::io::ReadOptions::default()).map_err(|e| e.to_string())
}

#[test]
fn tiff_findings_read_as_errors() {
    let found = inputs("tiff");
    assert!(!found.is_empty(), "the tiff findings are missing");
    for f in found {
        let e = read_as("input.tif", &std::fs::read(&f).unwrap()).expect_err("a corrupt TIFF read as a volume");
        assert!(e.contains("input.tif"), "{}: {e}", f.display());
    }
}

#[test]
fn hdf5_findings_read_as_errors() {
    let found = inputs("hdf5");
    assert!(!found.is_empty(), "the hdf5 findings are missing");
    for f in found {
        let e = read_as("input.h5", &std::fs::read(&f).unwrap()).expect_err("a corrupt HDF5 file read as a volume");
        // The superblock findings are refused by rockvox's check; the deeper ones by libhdf5:
        // once the allocator has refused its impossible request (btree-*), or with a leak of
        // its own on the error path, found by LeakSanitizer (leak-*).
        let name = f.file_name().unwrap().to_string_lossy();
        assert!(e.contains("input.h5") && (name.starts_with("btree") || name.starts_with("leak") || e.contains("truncated or corrupt")), "{name}: {e}");
    }
    // The check passes h5py's files (this one keeps its volume at /scan/labels, not the default
    // dataset, so it is refused for that reason only).
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/volume.h5");
    let e = read_as("good.h5", &std::fs::read(good).unwrap()).unwrap_err();
    assert!(e.contains("has no dataset") && e.contains("scan"), "{e}");
    // And the newest layout (superblock version 3, h5py's libver="latest"): read whole, with its
    // 110 pore voxels of 210, and refused by the check once cut short of the end it declares.
    let v3 = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/volume_v3.h5")).unwrap();
    assert_eq!(v3[8], 3, "the fixture's superblock version");
    let vol = read_as("v3.h5", &v3).unwrap();
    assert_eq!(vol.shape(), [5, 6, 7]);
    let pore = rockvox::metrics::pore_mask(&vol).unwrap();
    assert_eq!(pore.iter().filter(|&&p| p).count(), 110);
    let e = read_as("cut.h5", &v3[..v3.len() / 2]).unwrap_err();
    assert!(e.contains("cut.h5") && e.contains("truncated or corrupt") && e.contains("ends at byte"), "{e}");
}
