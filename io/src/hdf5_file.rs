//! HDF5 volumes: one 3-D dataset at a path the user chooses (default `/volume`), `[z][y][x]`.
//!
//! Writes are chunked (64³ or smaller) and deflate-compressed. Attributes on the dataset:
//! `voxel_size` (f64 ×3, x y z), `voxel_unit` (string: um, mm, …), `origin` (f64 ×3), `legend`
//! (JSON object of label → phase name) and `rockvox_meta` (the whole metadata as JSON). Readers take
//! `voxel_size`/`voxel_unit`/`legend` when `rockvox_meta` is absent, so files from h5py need only
//! those three.

use crate::error::{Error, Result};
use crate::memory;
use crate::units::LengthUnit;
use crate::volume::{Legend, Metadata, Volume, VoxelData, VoxelSize};
use hdf5::types::{FloatSize, IntSize, TypeDescriptor, VarLenUnicode};
use ndarray::Ix3;
use std::path::Path;

pub const DEFAULT_DATASET: &str = "volume";

fn herr<'a>(path: &'a Path, what: &str) -> impl Fn(hdf5::Error) -> Error + 'a {
    let what = what.to_string();
    move |e| Error::new(path, format!("{what}: {e}"))
}

fn string_attr(ds: &hdf5::Dataset, name: &str) -> Option<String> {
    let a = ds.attr(name).ok()?;
    if let Ok(s) = a.read_scalar::<VarLenUnicode>() {
        return Some(s.as_str().to_string());
    }
    if let Ok(s) = a.read_scalar::<hdf5::types::VarLenAscii>() {
        return Some(s.as_str().to_string());
    }
    match a.dtype().ok()?.to_descriptor().ok()? {
        TypeDescriptor::FixedAscii(n) | TypeDescriptor::FixedUnicode(n) => {
            let raw: Vec<u8> = a.read_raw::<u8>().ok().filter(|v| v.len() == n)?;
            Some(String::from_utf8_lossy(&raw).trim_end_matches('\0').to_string())
        }
        _ => None,
    }
}

fn f64x3_attr(ds: &hdf5::Dataset, name: &str) -> Option<[f64; 3]> {
    let v: Vec<f64> = ds.attr(name).ok()?.read_raw::<f64>().ok()?;
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

/// Refuse a file whose superblock (at the start of the file) places the end of the file or the
/// driver information block beyond the file's length, before the HDF5 library reads it: the
/// library trusts those addresses and allocates for them (the fuzzer found a 62-byte file that
/// made it allocate 4 GiB). A superblock found elsewhere (after a user block) is left to the
/// library.
fn check_superblock(path: &Path) -> Result<()> {
    use std::io::Read;
    let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    let mut b = Vec::with_capacity(96);
    std::fs::File::open(path).map_err(|e| Error::io(path, e))?.take(96).read_to_end(&mut b).map_err(|e| Error::io(path, e))?;
    if b.len() < 16 || &b[..8] != b"\x89HDF\r\n\x1a\n" {
        return Ok(());
    }
    let corrupt = |what: &str| Error::new(path, format!("is not a readable HDF5 file: {what}; the file is truncated or corrupt"));
    let version = b[8];
    let size_of_offsets = if version < 2 { b[13] } else { b[9] } as usize;
    if ![2, 4, 8].contains(&size_of_offsets) {
        return Err(corrupt(&format!("its superblock gives {size_of_offsets}-byte addresses")));
    }
    let address = |at: usize| -> Option<u64> {
        let s = b.get(at..at + size_of_offsets)?;
        let v = s.iter().rev().fold(0u64, |v, &x| (v << 8) | x as u64);
        // All ones: the undefined address.
        (v != u64::MAX >> (64 - 8 * size_of_offsets)).then_some(v)
    };
    // Versions 0 and 1: base, free-space, end-of-file and driver-information addresses after
    // 24 bytes (28 in version 1); versions 2 and 3: base, extension and end-of-file after 12.
    let (eof, driver) = match version {
        0 | 1 => {
            let at = if version == 0 { 24 } else { 28 };
            (address(at + 2 * size_of_offsets), address(at + 3 * size_of_offsets))
        }
        2 | 3 => (address(12 + 2 * size_of_offsets), None),
        v => return Err(corrupt(&format!("superblock version {v} is unknown"))),
    };
    let base = match version {
        0 | 1 => address(if version == 0 { 24 } else { 28 }).unwrap_or(0),
        _ => address(12).unwrap_or(0),
    };
    // The superblock itself: the fields above, then (versions 0 and 1) the root group's symbol
    // table entry, or (versions 2 and 3) the root object header address and a checksum.
    let o = size_of_offsets as u64;
    let superblock = match version {
        0 => 24 + 4 * o + 2 * o + 24,
        1 => 28 + 4 * o + 2 * o + 24,
        _ => 12 + 4 * o + 4,
    };
    if let Some(e) = eof {
        if base.checked_add(e).is_none_or(|end| end > len || end < superblock) {
            return Err(corrupt(&format!("its superblock says the file ends at byte {e} (base {base}) but it has {len} bytes")));
        }
    }
    if let Some(d) = driver {
        // The block's 16-byte header holds the size of the information that follows it.
        let at = base.checked_add(d).filter(|&at| at >= superblock && at.checked_add(16).is_some_and(|h| h <= len));
        let size = at.and_then(|at| b.get(at as usize + 4..at as usize + 8)).map(|s| u32::from_le_bytes(s.try_into().unwrap()) as u64);
        let fits = match (at, size) {
            (Some(at), Some(size)) => at + 16 + size <= len, // at + 16 ≤ len and size < 2³²: no overflow
            // Past the bytes read here: the header is still inside the file.
            (Some(_), None) => true,
            _ => false,
        };
        if !fits {
            return Err(corrupt(&format!("its driver information block (at byte {d}) does not fit in the file's {len} bytes")));
        }
    }
    Ok(())
}

/// Open an HDF5 file after [`check_superblock`].
fn open(path: &Path) -> Result<hdf5::File> {
    check_superblock(path)?;
    hdf5::File::open(path).map_err(herr(path, "cannot open as HDF5"))
}

/// The top-level member names of an HDF5 file.
pub fn dataset_names(path: &Path) -> Result<Vec<String>> {
    let file = open(path)?;
    file.member_names().map_err(herr(path, "listing members"))
}

/// The 3-D dataset `name` of an HDF5 file, its shape and its sample size in bytes.
fn open_dataset(path: &Path, name: &str) -> Result<(hdf5::Dataset, Vec<usize>, usize)> {
    let file = open(path)?;
    let ds = file.dataset(name).map_err(|_| {
        let members = file.member_names().unwrap_or_default().join(", ");
        Error::new(path, format!("has no dataset '{name}' (top-level members: {members}); choose one with --dataset"))
    })?;
    let shape = ds.shape();
    if shape.len() != 3 {
        return Err(Error::new(path, format!("dataset '{name}' has shape {shape:?}; a volume needs 3 axes")));
    }
    let desc = ds.dtype().and_then(|t| t.to_descriptor()).map_err(herr(path, "dataset type"))?;
    let elem = match desc {
        TypeDescriptor::Unsigned(IntSize::U1) | TypeDescriptor::Boolean => 1,
        TypeDescriptor::Unsigned(IntSize::U2) => 2,
        TypeDescriptor::Float(FloatSize::U4) => 4,
        // Other solvers write float64 fields; they are read as f32 (the sample types rockvox holds).
        TypeDescriptor::Float(FloatSize::U8) => 8,
        other => {
            return Err(Error::new(path, format!("dataset '{name}' has type {other:?}; store it as uint8, uint16, float32 or float64")))
        }
    };
    Ok((ds, shape, elem))
}

/// The metadata of a dataset: rockvox's own attribute, else the plain ones other tools write.
fn dataset_meta(path: &Path, ds: &hdf5::Dataset, name: &str) -> Result<Metadata> {
    let mut meta = match string_attr(ds, "rockvox_meta").and_then(|j| serde_json::from_str::<Metadata>(&j).ok()) {
        Some(m) => m,
        None => {
            let mut m = Metadata::default();
            if let Some(v) = f64x3_attr(ds, "voxel_size") {
                let unit = match string_attr(ds, "voxel_unit") {
                    Some(u) => u.parse::<LengthUnit>().map_err(|e| Error::new(path, format!("attribute voxel_unit: {e}")))?,
                    None => LengthUnit::Voxel,
                };
                m.voxel_size = VoxelSize { x: v[0], y: v[1], z: v[2], unit };
            }
            if let Some(o) = f64x3_attr(ds, "origin") {
                m.origin = o;
            }
            if let Some(l) = string_attr(ds, "legend") {
                let legend: Legend =
                    serde_json::from_str(&l).map_err(|e| Error::new(path, format!("attribute legend is not a JSON label map: {e}")))?;
                m.legend = Some(legend);
            }
            m
        }
    };
    meta.provenance.source = Some(format!("{}:{name}", path.display()));
    Ok(meta)
}

/// Read the 3-D dataset `dataset` of an HDF5 file (float64 is read as f32).
pub fn read_hdf5(path: &Path, dataset: Option<&str>) -> Result<Volume> {
    let name = dataset.unwrap_or(DEFAULT_DATASET);
    let (ds, shape, elem) = open_dataset(path, name)?;
    memory::check_shape(&shape, elem, &format!("HDF5 dataset '{name}'")).map_err(|e| e.at(path))?;
    let data = match elem {
        1 => VoxelData::U8(ds.read::<u8, Ix3>().map_err(herr(path, "reading dataset"))?),
        2 => VoxelData::U16(ds.read::<u16, Ix3>().map_err(herr(path, "reading dataset"))?),
        4 => VoxelData::F32(ds.read::<f32, Ix3>().map_err(herr(path, "reading dataset"))?),
        _ => VoxelData::F32(ds.read::<f64, Ix3>().map_err(herr(path, "reading dataset"))?.mapv(|v| v as f32)),
    };
    Ok(Volume::new(data, dataset_meta(path, &ds, name)?))
}

/// The shape `[nz, ny, nx]` and metadata of the 3-D dataset `dataset`, read from its header only.
pub fn hdf5_header(path: &Path, dataset: Option<&str>) -> Result<([usize; 3], Metadata)> {
    let name = dataset.unwrap_or(DEFAULT_DATASET);
    let (ds, shape, _) = open_dataset(path, name)?;
    Ok(([shape[0], shape[1], shape[2]], dataset_meta(path, &ds, name)?))
}

/// Layers `z` of the 3-D dataset `dataset` (a hyperslab: only those layers are read).
pub fn read_hdf5_layers(path: &Path, dataset: Option<&str>, z: std::ops::Range<usize>) -> Result<VoxelData> {
    let name = dataset.unwrap_or(DEFAULT_DATASET);
    let (ds, shape, elem) = open_dataset(path, name)?;
    if z.start > z.end || z.end > shape[0] {
        return Err(Error::new(path, format!("layers {z:?} are outside dataset '{name}''s {} layers", shape[0])));
    }
    let sel = ndarray::s![z.start..z.end, .., ..];
    let e = herr(path, "reading a hyperslab");
    Ok(match elem {
        1 => VoxelData::U8(ds.read_slice::<u8, _, Ix3>(sel).map_err(e)?),
        2 => VoxelData::U16(ds.read_slice::<u16, _, Ix3>(sel).map_err(e)?),
        4 => VoxelData::F32(ds.read_slice::<f32, _, Ix3>(sel).map_err(e)?),
        _ => VoxelData::F32(ds.read_slice::<f64, _, Ix3>(sel).map_err(e)?.mapv(|v| v as f32)),
    })
}

/// Write a volume to `dataset` of a new HDF5 file (atomically), chunked and deflate-compressed.
pub fn write_hdf5(path: &Path, vol: &Volume, dataset: Option<&str>) -> Result<()> {
    let name = dataset.unwrap_or(DEFAULT_DATASET);
    crate::atomic::with_temp_path(path, |tmp| {
        let file = hdf5::File::create(tmp).map_err(herr(path, "cannot create HDF5 file"))?;
        let [nz, ny, nx] = vol.shape();
        let chunk = [nz.clamp(1, 64), ny.clamp(1, 64), nx.clamp(1, 64)];
        // Intermediate groups of a path such as /scan/labels are created as needed.
        let builder = file.new_dataset_builder();
        let builder = if hdf5::filters::deflate_available() { builder.deflate(4) } else { builder };
        let ds = match &vol.data {
            VoxelData::U8(a) => builder.with_data(a).chunk(chunk).create(name),
            VoxelData::U16(a) => builder.with_data(a).chunk(chunk).create(name),
            VoxelData::F32(a) => builder.with_data(a).chunk(chunk).create(name),
        }
        .map_err(herr(path, "writing dataset"))?;
        let vs = vol.meta.voxel_size;
        let w3 = |n: &str, v: [f64; 3]| -> Result<()> {
            ds.new_attr::<f64>().shape(3).create(n).and_then(|a| a.write_raw(&v)).map_err(herr(path, "writing attribute"))
        };
        w3("voxel_size", [vs.x, vs.y, vs.z])?;
        w3("origin", vol.meta.origin)?;
        let ws = |n: &str, s: &str| -> Result<()> {
            let v: VarLenUnicode = s.parse().map_err(|_| Error::new(path, "string attribute has a NUL byte"))?;
            ds.new_attr::<VarLenUnicode>().create(n).and_then(|a| a.write_scalar(&v)).map_err(herr(path, "writing attribute"))
        };
        ws("voxel_unit", unit_code(vs.unit))?;
        if let Some(l) = &vol.meta.legend {
            ws("legend", &serde_json::to_string(l).unwrap())?;
        }
        ws("rockvox_meta", &serde_json::to_string(&vol.meta).unwrap())?;
        Ok(())
    })
}

fn unit_code(u: LengthUnit) -> &'static str {
    match u {
        LengthUnit::Nm => "nm",
        LengthUnit::Um => "um",
        LengthUnit::Mm => "mm",
        LengthUnit::Cm => "cm",
        LengthUnit::M => "m",
        LengthUnit::Voxel => "voxel",
    }
}
