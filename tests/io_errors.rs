//! Bad input gets a clear error naming the file, and nothing half-written.

use ndarray::Array3;
use rockvox::io::*;

fn labels() -> Volume {
    Volume::labels(Array3::from_shape_fn((6, 8, 10), |(z, y, x)| ((x + y + z) % 2) as u8), Legend::default(), VoxelSize::isotropic(2.0, LengthUnit::Um))
}

fn err_of(p: &std::path::Path, opts: &ReadOptions) -> String {
    match read_volume(p, opts) {
        Ok(_) => panic!("{} should not read", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn truncated_tiff_names_file_and_page() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("t.tif");
    write_volume(&p, &labels(), &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 3, 100] {
        let q = d.path().join(format!("cut{cut}.tif"));
        std::fs::write(&q, &bytes[..cut]).unwrap();
        let e = err_of(&q, &ReadOptions::default());
        assert!(e.contains(&format!("cut{cut}.tif")), "{e}");
    }
}

#[test]
fn slices_of_different_sizes() {
    let d = tempfile::tempdir().unwrap();
    let v = labels();
    write_volume(&d.path().join("s1.tif"), &v.crop(&CropBox { x0: 0, x1: 10, y0: 0, y1: 8, z0: 0, z1: 1 }).unwrap(), &WriteOptions::default()).unwrap();
    write_volume(&d.path().join("s2.tif"), &v.crop(&CropBox { x0: 0, x1: 9, y0: 0, y1: 8, z0: 1, z1: 2 }).unwrap(), &WriteOptions::default()).unwrap();
    let e = err_of(d.path(), &ReadOptions::default());
    assert!(e.contains("s2.tif") && e.contains("slice 1") && e.contains("9×8"), "{e}");
}

#[test]
fn raw_size_mismatch() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("v.raw");
    std::fs::write(&p, vec![0u8; 999]).unwrap();
    let spec = RawSpec { nx: 10, ny: 10, nz: 10, sample: SampleType::U8, endian: Endian::Little, header_bytes: 0 };
    let e = err_of(&p, &ReadOptions { raw: Some(spec), ..Default::default() });
    assert!(e.contains("v.raw") && e.contains("999") && e.contains("1000"), "{e}");
}

#[test]
fn mhd_pointing_to_missing_file() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("v.mhd");
    std::fs::write(&p, "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = gone.raw\n").unwrap();
    let e = err_of(&p, &ReadOptions::default());
    assert!(e.contains("v.mhd") && e.contains("gone.raw"), "{e}");
}

#[test]
fn overflowing_dimensions() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("o.mhd");
    std::fs::write(&p, "NDims = 3\nDimSize = 4294967296 4294967296 4294967296\nElementType = MET_FLOAT\nElementDataFile = o.raw\n").unwrap();
    let e = err_of(&p, &ReadOptions::default());
    assert!(e.contains("o.mhd") && e.contains("overflow"), "{e}");
    // The same through a raw spec and an npy header.
    let r = d.path().join("o.raw");
    std::fs::write(&r, b"x").unwrap();
    let spec = RawSpec { nx: usize::MAX / 2, ny: 3, nz: 1, sample: SampleType::U16, endian: Endian::Little, header_bytes: 0 };
    let e = err_of(&r, &ReadOptions { raw: Some(spec), ..Default::default() });
    assert!(e.contains("overflow"), "{e}");
    let n = d.path().join("o.npy");
    let mut h = b"\x93NUMPY\x01\x00".to_vec();
    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (18446744073709551615, 2, 2), }\n";
    h.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    std::fs::write(&n, &h).unwrap();
    let e = err_of(&n, &ReadOptions::default());
    assert!(e.contains("o.npy") && e.contains("overflow"), "{e}");
}

#[test]
fn volume_larger_than_memory() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("big.mhd");
    std::fs::write(&p, "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_USHORT\nElementDataFile = big.raw\n").unwrap();
    std::fs::write(d.path().join("big.raw"), b"").unwrap();
    let e = err_of(&p, &ReadOptions::default());
    assert!(e.contains("big.mhd") && e.contains("memory"), "{e}");
}

#[test]
fn unknown_label_in_relabel_map() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.tif");
    let mut v = labels();
    v.meta.legend = None;
    if let VoxelData::U8(a) = &mut v.data {
        a.mapv_inplace(|x| x * 255);
        a[[3, 2, 1]] = 128;
    }
    write_volume(&p, &v, &WriteOptions::default()).unwrap();
    let map: LabelMap = "0=pore,255=solid".parse().unwrap();
    let e = err_of(&p, &ReadOptions { labels: Some(map), ..Default::default() });
    assert!(e.contains("g.tif") && e.contains("unknown label 128") && e.contains("x=1, y=2, z=3"), "{e}");
}

#[test]
fn failed_write_leaves_nothing() {
    let d = tempfile::tempdir().unwrap();
    // A PNG of a slice that does not exist fails after the name was chosen: no file may appear.
    let p = d.path().join("s.png");
    let e = write_volume(&p, &labels(), &WriteOptions { png_slice: Some((Axis::Z, 99)), ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("s.png"), "{e}");
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0, "partial output left behind");
    // Into a folder that does not exist.
    let e = write_volume(&d.path().join("no/such/v.tif"), &labels(), &WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("does not exist"), "{e}");
}

#[test]
fn wrong_kind_of_volume() {
    let g = Volume::new(VoxelData::F32(Array3::zeros((2, 2, 2))), Metadata::default());
    assert!(g.label_data().unwrap_err().to_string().contains("segment"));
    let u = Volume::new(VoxelData::U8(Array3::zeros((2, 2, 2))), Metadata::default());
    assert!(u.label_data().unwrap_err().to_string().contains("--labels"));
}
