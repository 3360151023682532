//! Every format reads back what it wrote, metadata included.

use ndarray::Array3;
use rockvox::io::*;
use std::collections::BTreeMap;
use std::path::Path;

fn meta(legend: bool) -> Metadata {
    Metadata {
        voxel_size: VoxelSize { x: 5.345, y: 5.345, z: 7.5, unit: LengthUnit::Um },
        origin: [10.0, 20.0, 30.0],
        legend: legend.then(|| {
            Legend(BTreeMap::from([
                (0, Phase::Pore),
                (1, Phase::Solid),
                (2, Phase::Wetting),
                (3, Phase::NonWetting),
                (7, Phase::Material("clay".into())),
            ]))
        }),
        provenance: Provenance { source: Some("test".into()), operations: vec!["made by a test".into()] },
    }
}

fn volumes() -> Vec<(&'static str, Volume)> {
    let (nz, ny, nx) = (5, 7, 9);
    let u8v = Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| [0u8, 1, 2, 3, 7][(z * 3 + y * 2 + x) % 5]);
    let u16v = Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| (z * 10000 + y * 100 + x) as u16);
    let f32v = Array3::from_shape_fn((nz, ny, nx), |(z, y, x)| z as f32 * 0.5 - y as f32 * 0.25 + x as f32 * 1e-3 + 1e-7);
    vec![
        ("labels-u8", Volume::new(VoxelData::U8(u8v), meta(true))),
        ("gray-u16", Volume::new(VoxelData::U16(u16v), meta(false))),
        ("gray-f32", Volume::new(VoxelData::F32(f32v), meta(false))),
    ]
}

fn check_same(what: &str, a: &Volume, b: &Volume) {
    assert_eq!(a.data, b.data, "{what}: samples differ");
    assert_eq!(a.meta.voxel_size, b.meta.voxel_size, "{what}: voxel size");
    assert_eq!(a.meta.origin, b.meta.origin, "{what}: origin");
    assert_eq!(a.meta.legend, b.meta.legend, "{what}: legend");
    assert_eq!(a.meta.provenance.operations, b.meta.provenance.operations, "{what}: provenance");
}

fn roundtrip(dir: &Path, name: &str, opts: &WriteOptions, ropts: &ReadOptions) {
    for (what, v) in volumes() {
        let p = dir.join(format!("{what}-{name}"));
        write_volume(&p, &v, opts).unwrap_or_else(|e| panic!("{what} {name}: write: {e}"));
        let back = read_volume(&p, ropts).unwrap_or_else(|e| panic!("{what} {name}: read: {e}"));
        check_same(&format!("{what} {name}"), &v, &back);
    }
}

#[test]
fn tiff_all_compressions() {
    let d = tempfile::tempdir().unwrap();
    for c in [TiffCompression::None, TiffCompression::Lzw, TiffCompression::Deflate, TiffCompression::PackBits] {
        roundtrip(d.path(), &format!("{c:?}.tif"), &WriteOptions { tiff_compression: c, ..Default::default() }, &ReadOptions::default());
    }
}

#[test]
fn tiff_folder_of_slices_in_natural_order() {
    let d = tempfile::tempdir().unwrap();
    let stack = d.path().join("stack");
    std::fs::create_dir(&stack).unwrap();
    let (_, v) = volumes().remove(1);
    let [nz, _, _] = v.shape();
    // Write slices named 1..nz out of order of their names' lexical sort (s10 < s2 lexically).
    for z in 0..nz {
        let sl = v.crop(&CropBox { x0: 0, x1: 9, y0: 0, y1: 7, z0: z, z1: z + 1 }).unwrap();
        let name = format!("s{}.tif", [1, 2, 10, 11, 30][z]);
        write_volume(&stack.join(name), &sl, &WriteOptions::default()).unwrap();
    }
    let back = read_volume(&stack, &ReadOptions::default()).unwrap();
    assert_eq!(back.data, v.data);
}

#[test]
fn metaimage_mhd_and_mha() {
    let d = tempfile::tempdir().unwrap();
    roundtrip(d.path(), "v.mhd", &WriteOptions::default(), &ReadOptions::default());
    roundtrip(d.path(), "v.mha", &WriteOptions::default(), &ReadOptions::default());
    // Spacing is written in mm for ITK readers.
    let h = std::fs::read_to_string(d.path().join("gray-u16-v.mhd")).unwrap();
    let sp: Vec<f64> = h.lines().find_map(|l| l.strip_prefix("ElementSpacing = ")).unwrap().split(' ').map(|t| t.parse().unwrap()).collect();
    for (a, b) in sp.iter().zip([0.005345, 0.005345, 0.0075]) {
        assert!((a - b).abs() < 1e-15, "{h}");
    }
    assert!(h.contains("DimSize = 9 7 5"));
}

#[test]
fn raw_with_sidecar_and_with_spec() {
    let d = tempfile::tempdir().unwrap();
    roundtrip(d.path(), "v.raw", &WriteOptions::default(), &ReadOptions::default());
    // Headerless, described by the user instead of the sidecar.
    let (_, v) = volumes().remove(1);
    let p = d.path().join("bare.raw");
    std::fs::write(&p, v.data.shape().iter().product::<usize>().to_string()).unwrap();
    let bytes: Vec<u8> = match &v.data {
        VoxelData::U16(a) => a.iter().flat_map(|s| s.to_le_bytes()).collect(),
        _ => unreachable!(),
    };
    std::fs::write(&p, &bytes).unwrap();
    let spec = RawSpec { nx: 9, ny: 7, nz: 5, sample: SampleType::U16, endian: Endian::Little, header_bytes: 0 };
    let back = read_volume(&p, &ReadOptions { raw: Some(spec), ..Default::default() }).unwrap();
    assert_eq!(back.data, v.data);
}

#[test]
fn npy_roundtrip() {
    let d = tempfile::tempdir().unwrap();
    roundtrip(d.path(), "v.npy", &WriteOptions::default(), &ReadOptions::default());
}

#[test]
fn hdf5_roundtrip_default_and_nested_dataset() {
    let d = tempfile::tempdir().unwrap();
    roundtrip(d.path(), "v.h5", &WriteOptions::default(), &ReadOptions::default());
    let ds = Some("scan/labels".to_string());
    roundtrip(d.path(), "n.h5", &WriteOptions { dataset: ds.clone(), ..Default::default() }, &ReadOptions { dataset: ds, ..Default::default() });
}

#[test]
fn vti_is_valid_imagedata() {
    let d = tempfile::tempdir().unwrap();
    let (_, v) = volumes().remove(0);
    let p = d.path().join("v.vti");
    write_volume(&p, &v, &WriteOptions::default()).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("<ImageData"), "{text}");
    assert!(text.contains("WholeExtent=\"0 9 0 7 0 5\""), "{text}");
    assert!(text.contains("Spacing=\"5.345 5.345 7.5\""), "{text}");
    // Read it back with vtkio's parser: one cell value per voxel, in x-fastest order.
    let vtk = vtkio::Vtk::import(&p).unwrap();
    let vtkio::model::DataSet::ImageData { pieces, .. } = vtk.data else { panic!("not image data") };
    let vtkio::model::Piece::Inline(piece) = &pieces[0] else { panic!("not inline") };
    let vtkio::model::Attribute::DataArray(arr) = &piece.data.cell[0] else { panic!("no cell array") };
    let vals: Vec<u8> = arr.data.clone().cast_into::<u8>().unwrap();
    let VoxelData::U8(a) = &v.data else { unreachable!() };
    assert_eq!(vals, a.iter().copied().collect::<Vec<u8>>());
}

#[test]
fn png_slice_has_slice_dimensions() {
    let d = tempfile::tempdir().unwrap();
    let (_, v) = volumes().remove(2);
    for (axis, w, h) in [(Axis::Z, 9, 7), (Axis::Y, 9, 5), (Axis::X, 7, 5)] {
        let p = d.path().join(format!("{axis:?}.png"));
        write_volume(&p, &v, &WriteOptions { png_slice: Some((axis, 1)), colormap: Colormap::Viridis, ..Default::default() }).unwrap();
        let img = image::open(&p).unwrap();
        assert_eq!((img.width(), img.height()), (w, h));
    }
}

#[test]
fn crop_moves_origin_and_relabel_maps_values() {
    let (_, mut v) = volumes().remove(0);
    v.meta.legend = None;
    let c = v.crop(&CropBox { x0: 2, x1: 5, y0: 1, y1: 3, z0: 0, z1: 2 }).unwrap();
    assert_eq!(c.shape(), [2, 2, 3]);
    assert_eq!(c.meta.origin, [10.0 + 2.0 * 5.345, 20.0 + 5.345, 30.0]);
    assert!(v.crop(&CropBox { x0: 0, x1: 10, y0: 0, y1: 1, z0: 0, z1: 1 }).is_err());
    let map: LabelMap = "0=pore,1=solid,2=solid,3=pore,7=clay".parse().unwrap();
    v.relabel(&map).unwrap();
    let l = v.label_data().unwrap();
    assert!(l.iter().all(|&x| x <= 1 || x == 4));
    assert_eq!(v.legend().unwrap().0.get(&4), Some(&Phase::Material("clay".into())));
}
