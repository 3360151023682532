//! Raw volumes: headerless (the user gives shape and type; the file size must match exactly) and
//! MetaImage (`.mhd` header + `.raw` data file, or `.mha` with the data inline after the header).
//!
//! MetaImage spacing is in millimetres by ITK's convention; rockvox writes it so, and adds a
//! `RockvoxMeta` line (JSON) that restores the original unit, legend and provenance exactly.

use crate::error::{Error, Result};
use crate::memory;
use crate::units::LengthUnit;
use crate::volume::{Metadata, SampleType, Volume, VoxelData, VoxelSize};
use ndarray::Array3;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Byte order of samples in a raw file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Endian {
    #[default]
    Little,
    Big,
}

/// What the user says a headerless raw file holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSpec {
    /// `(nx, ny, nz)`, as users write them.
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    pub sample: SampleType,
    pub endian: Endian,
    /// Bytes to skip at the start of the file.
    pub header_bytes: u64,
}

/// Decode `n` samples of `sample` type from `r` into a `[z][y][x]` array.
fn read_samples(r: &mut impl Read, shape: [usize; 3], sample: SampleType, endian: Endian, path: &Path) -> Result<VoxelData> {
    let n = shape[0] * shape[1] * shape[2];
    let mut bytes = vec![0u8; n * sample.bytes()];
    r.read_exact(&mut bytes).map_err(|e| Error::io(path, e))?;
    let sh = (shape[0], shape[1], shape[2]);
    Ok(match sample {
        SampleType::U8 => VoxelData::U8(Array3::from_shape_vec(sh, bytes).unwrap()),
        SampleType::U16 => {
            let v: Vec<u16> = bytes
                .chunks_exact(2)
                .map(|c| match endian {
                    Endian::Little => u16::from_le_bytes([c[0], c[1]]),
                    Endian::Big => u16::from_be_bytes([c[0], c[1]]),
                })
                .collect();
            VoxelData::U16(Array3::from_shape_vec(sh, v).unwrap())
        }
        SampleType::F32 => {
            let v: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| {
                    let b = [c[0], c[1], c[2], c[3]];
                    match endian {
                        Endian::Little => f32::from_le_bytes(b),
                        Endian::Big => f32::from_be_bytes(b),
                    }
                })
                .collect();
            VoxelData::F32(Array3::from_shape_vec(sh, v).unwrap())
        }
    })
}

/// Little-endian bytes of the samples, `[z][y][x]` order.
pub(crate) fn sample_bytes_le(data: &VoxelData) -> Vec<u8> {
    match data {
        VoxelData::U8(a) => a.as_standard_layout().iter().copied().collect(),
        VoxelData::U16(a) => a.as_standard_layout().iter().flat_map(|v| v.to_le_bytes()).collect(),
        VoxelData::F32(a) => a.as_standard_layout().iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

/// Where a volume's samples lie in a file, uncompressed and in `[z][y][x]` order: enough to read
/// any run of its z layers with one seek ([`RawLayout::read_layers`]).
#[derive(Clone, Debug)]
pub struct RawLayout {
    /// The file holding the samples.
    pub data: PathBuf,
    /// Where the first sample starts.
    pub offset: u64,
    /// `[nz, ny, nx]`.
    pub shape: [usize; 3],
    pub sample: SampleType,
    pub endian: Endian,
    pub meta: Metadata,
}

impl RawLayout {
    /// The samples of layers `z` (`z.len()` layers of the whole `ny × nx`).
    pub fn read_layers(&self, z: std::ops::Range<usize>) -> Result<VoxelData> {
        let [nz, ny, nx] = self.shape;
        if z.start > z.end || z.end > nz {
            return Err(Error::new(&self.data, format!("layers {z:?} are outside its {nz} layers")));
        }
        let layer = (ny * nx * self.sample.bytes()) as u64;
        let mut f = BufReader::new(File::open(&self.data).map_err(|e| Error::io(&self.data, e))?);
        f.seek(SeekFrom::Start(self.offset + z.start as u64 * layer)).map_err(|e| Error::io(&self.data, e))?;
        read_samples(&mut f, [z.len(), ny, nx], self.sample, self.endian, &self.data)
    }
}

/// The layout of a headerless raw file. Its size must equal `header_bytes + nx·ny·nz·sample
/// size` exactly.
pub fn raw_layout(path: &Path, spec: &RawSpec) -> Result<RawLayout> {
    let shape = [spec.nz, spec.ny, spec.nx];
    let bytes = memory::checked_bytes(&shape, spec.sample.bytes()).map_err(|e| e.at(path))?;
    let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    let want = bytes + spec.header_bytes;
    if len != want {
        return Err(Error::new(
            path,
            format!(
                "file is {len} bytes but shape {}×{}×{} (x×y×z) of {} plus a {}-byte header needs {want}; check the shape, type and header size",
                spec.nx, spec.ny, spec.nz, spec.sample, spec.header_bytes
            ),
        ));
    }
    let mut meta = crate::sidecar::read(path)?.unwrap_or_default();
    meta.provenance.source = Some(path.display().to_string());
    Ok(RawLayout { data: path.to_path_buf(), offset: spec.header_bytes, shape, sample: spec.sample, endian: spec.endian, meta })
}

/// Read a headerless raw file. Its size must equal `header_bytes + nx·ny·nz·sample size` exactly.
pub fn read_raw(path: &Path, spec: &RawSpec) -> Result<Volume> {
    let l = raw_layout(path, spec)?;
    let bytes = memory::checked_bytes(&l.shape, spec.sample.bytes()).map_err(|e| e.at(path))?;
    memory::ensure_fits(bytes, "this raw volume").map_err(|e| e.at(path))?;
    let data = l.read_layers(0..l.shape[0])?;
    Ok(Volume::new(data, l.meta))
}

/// Write a headerless little-endian raw file, plus a `.json` sidecar with shape and metadata.
pub fn write_raw(path: &Path, vol: &Volume) -> Result<()> {
    crate::atomic::write_bytes(path, &sample_bytes_le(&vol.data))?;
    crate::sidecar::write(path, vol)
}

fn met_type(s: SampleType) -> &'static str {
    match s {
        SampleType::U8 => "MET_UCHAR",
        SampleType::U16 => "MET_USHORT",
        SampleType::F32 => "MET_FLOAT",
    }
}

/// The layout of a MetaImage volume (`.mhd` with a separate data file, or `.mha` with
/// `ElementDataFile = LOCAL`), from its header.
pub fn metaimage_layout(path: &Path) -> Result<RawLayout> {
    layout_of_metaimage(path, false)
}

/// The layout, checking first (when `whole`) that the whole volume fits in memory: a header
/// that claims more than the machine holds is refused for that, before its data file is looked at.
fn layout_of_metaimage(path: &Path, whole: bool) -> Result<RawLayout> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = BufReader::new(file);
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut header_len = 0u64;
    loop {
        let mut line = Vec::new();
        let n = r.read_until(b'\n', &mut line).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            return Err(Error::new(path, "MetaImage header ends without ElementDataFile"));
        }
        header_len += n as u64;
        let line = String::from_utf8_lossy(&line).trim().to_string();
        if line.is_empty() {
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .ok_or_else(|| Error::new(path, format!("MetaImage header line '{line}' is not 'Key = Value'")))?;
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        let last = k == "ElementDataFile";
        keys.push((k, v));
        if last {
            break;
        }
        if header_len > 1 << 20 {
            return Err(Error::new(path, "MetaImage header longer than 1 MiB; is this a MetaImage file?"));
        }
    }
    let get = |k: &str| keys.iter().find(|(kk, _)| kk == k).map(|(_, v)| v.as_str());
    let ndims: usize = get("NDims").unwrap_or("3").parse().map_err(|_| Error::new(path, "bad NDims"))?;
    let dims: Vec<usize> = get("DimSize")
        .ok_or_else(|| Error::new(path, "MetaImage header has no DimSize"))?
        .split_whitespace()
        .map(|t| t.parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::new(path, "DimSize must be non-negative integers"))?;
    if dims.len() != ndims || !(2..=3).contains(&ndims) {
        return Err(Error::new(path, format!("DimSize {dims:?} does not match NDims {ndims} (2 or 3 supported)")));
    }
    let (nx, ny, nz) = (dims[0], dims[1], if ndims == 3 { dims[2] } else { 1 });
    if matches!(get("CompressedData"), Some(v) if v.eq_ignore_ascii_case("true")) {
        return Err(Error::new(path, "compressed MetaImage data is not supported; rewrite it uncompressed"));
    }
    if get("ElementNumberOfChannels").map(|v| v != "1").unwrap_or(false) {
        return Err(Error::new(path, "multi-channel MetaImage is not supported"));
    }
    let sample = match get("ElementType").unwrap_or("") {
        "MET_UCHAR" => SampleType::U8,
        "MET_USHORT" => SampleType::U16,
        "MET_FLOAT" => SampleType::F32,
        other => {
            return Err(Error::new(path, format!("ElementType '{other}' not supported (MET_UCHAR, MET_USHORT, MET_FLOAT)")))
        }
    };
    let endian = match get("BinaryDataByteOrderMSB").or(get("ElementByteOrderMSB")) {
        Some(v) if v.eq_ignore_ascii_case("true") => Endian::Big,
        _ => Endian::Little,
    };
    let shape = [nz, ny, nx];
    let bytes = memory::checked_bytes(&shape, sample.bytes()).map_err(|e| e.at(path))?;
    if whole {
        memory::ensure_fits(bytes, "this MetaImage volume").map_err(|e| e.at(path))?;
    }
    let data_file = get("ElementDataFile").unwrap();
    let (data, offset) = if data_file.eq_ignore_ascii_case("LOCAL") {
        let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
        if len != header_len + bytes {
            return Err(Error::new(
                path,
                format!("holds {} data bytes after its header but DimSize {nx}×{ny}×{nz} of {sample} needs {bytes}", len.saturating_sub(header_len)),
            ));
        }
        (path.to_path_buf(), header_len)
    } else {
        let dp: PathBuf = path.parent().unwrap_or(Path::new(".")).join(data_file);
        if !dp.is_file() {
            return Err(Error::new(
                path,
                format!("its ElementDataFile '{}' does not exist; put the data file beside the header or fix the header", dp.display()),
            ));
        }
        let header_skip: u64 = get("HeaderSize").and_then(|v| v.parse().ok()).unwrap_or(0);
        let len = std::fs::metadata(&dp).map_err(|e| Error::io(&dp, e))?.len();
        if len != bytes + header_skip {
            return Err(Error::new(
                &dp,
                format!("data file is {len} bytes but {} (header) says {nx}×{ny}×{nz} {sample} = {bytes} bytes", path.display()),
            ));
        }
        (dp, header_skip)
    };
    let mut meta = match get("RockvoxMeta").and_then(|j| serde_json::from_str::<Metadata>(j).ok()) {
        Some(m) => m,
        None => {
            let mut m = Metadata::default();
            if let Some(sp) = get("ElementSpacing").or(get("ElementSize")) {
                let v: Vec<f64> = sp.split_whitespace().filter_map(|t| t.parse().ok()).collect();
                if v.len() >= 2 {
                    m.voxel_size = VoxelSize { x: v[0], y: v[1], z: *v.get(2).unwrap_or(&v[0]), unit: LengthUnit::Mm };
                }
            }
            if let Some(o) = get("Offset").or(get("Position")) {
                let v: Vec<f64> = o.split_whitespace().filter_map(|t| t.parse().ok()).collect();
                if v.len() >= 3 {
                    m.origin = [v[0], v[1], v[2]];
                }
            }
            m
        }
    };
    meta.provenance.source = Some(path.display().to_string());
    Ok(RawLayout { data, offset, shape, sample, endian, meta })
}

/// Read a MetaImage volume (`.mhd` with a separate data file, or `.mha` with `ElementDataFile = LOCAL`).
pub fn read_metaimage(path: &Path) -> Result<Volume> {
    let l = layout_of_metaimage(path, true)?;
    let data = l.read_layers(0..l.shape[0])?;
    Ok(Volume::new(data, l.meta))
}

/// Write MetaImage: `.mha` holds the data inline, otherwise a `.raw` beside the `.mhd` header.
pub fn write_metaimage(path: &Path, vol: &Volume) -> Result<()> {
    let [nz, ny, nx] = vol.shape();
    let inline = path.extension().map(|e| e.eq_ignore_ascii_case("mha")) == Some(true);
    let vs = vol.meta.voxel_size;
    let mm = vs.in_unit(LengthUnit::Mm).unwrap_or(vs);
    let to_mm = |v: f64| vs.unit.convert(v, LengthUnit::Mm).unwrap_or(v);
    let o = vol.meta.origin;
    let mut h = String::new();
    h += "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n";
    h += &format!("DimSize = {nx} {ny} {nz}\n");
    h += &format!("ElementSpacing = {} {} {}\n", mm.x, mm.y, mm.z);
    h += &format!("Offset = {} {} {}\n", to_mm(o[0]), to_mm(o[1]), to_mm(o[2]));
    h += &format!("ElementType = {}\n", met_type(vol.data.sample_type()));
    h += &format!("RockvoxMeta = {}\n", serde_json::to_string(&vol.meta).unwrap());
    let bytes = sample_bytes_le(&vol.data);
    if inline {
        h += "ElementDataFile = LOCAL\n";
        crate::atomic::write_file(path, |w| {
            w.write_all(h.as_bytes()).and_then(|_| w.write_all(&bytes)).map_err(|e| Error::io(path, e))
        })
    } else {
        let raw = path.with_extension("raw");
        let raw_name = raw.file_name().unwrap().to_string_lossy().into_owned();
        h += &format!("ElementDataFile = {raw_name}\n");
        // Data first, header last: a header never points to a missing or partial data file.
        crate::atomic::write_bytes(&raw, &bytes)?;
        crate::atomic::write_bytes(path, h.as_bytes())
    }
}
