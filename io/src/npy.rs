//! NumPy `.npy` (format versions 1–3), C and Fortran order.
//!
//! A 3-D array `a` is read as `a[z, y, x]`: in C order the last axis is fastest, which is rockvox's
//! x. A 2-D array is one slice (nz = 1). Supported dtypes: `u1`, `b1` (as u8), `u2`, `f4`, either
//! byte order. Metadata goes to a `FILE.npy.json` sidecar, since `.npy` has no place for it.

use crate::error::{Error, Result};
use crate::memory;
use crate::raw::Endian;
use crate::volume::{SampleType, Volume, VoxelData};
use ndarray::{Array3, ShapeBuilder};
use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::Path;

struct Header {
    sample: SampleType,
    endian: Endian,
    fortran: bool,
    shape: Vec<usize>,
    data_offset: u64,
}

fn parse_header(path: &Path, r: &mut impl Read) -> Result<Header> {
    let mut magic = [0u8; 8];
    r.read_exact(&mut magic).map_err(|e| Error::io(path, e))?;
    if &magic[..6] != b"\x93NUMPY" {
        return Err(Error::new(path, "not a .npy file (bad magic)"));
    }
    let (hlen, pre) = match magic[6] {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b).map_err(|e| Error::io(path, e))?;
            (u16::from_le_bytes(b) as usize, 10)
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b).map_err(|e| Error::io(path, e))?;
            (u32::from_le_bytes(b) as usize, 12)
        }
        v => return Err(Error::new(path, format!(".npy format version {v} not supported"))),
    };
    if hlen > 1 << 20 {
        return Err(Error::new(path, "npy header is implausibly long"));
    }
    let mut h = vec![0u8; hlen];
    r.read_exact(&mut h).map_err(|e| Error::io(path, e))?;
    let h = String::from_utf8_lossy(&h).to_string();
    let field = |key: &str| -> Option<String> {
        let i = h.find(&format!("'{key}'"))?;
        let rest = h[i + key.len() + 2..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest.to_string())
    };
    let descr = field("descr").ok_or_else(|| Error::new(path, "npy header has no descr"))?;
    let descr = descr.trim_start_matches(['\'', '"']);
    let descr: String = descr.chars().take_while(|c| *c != '\'' && *c != '"').collect();
    let (endian, code) = match descr.chars().next() {
        Some('<') | Some('|') | Some('=') => (Endian::Little, &descr[1..]),
        Some('>') => (Endian::Big, &descr[1..]),
        _ => (Endian::Little, descr.as_str()),
    };
    let sample = match code {
        "u1" | "b1" => SampleType::U8,
        "u2" => SampleType::U16,
        "f4" => SampleType::F32,
        other => {
            return Err(Error::new(
                path,
                format!("npy dtype '{other}' not supported; save as uint8, uint16, bool or float32 (e.g. a.astype('float32'))"),
            ))
        }
    };
    let fortran = field("fortran_order").map(|v| v.starts_with("True")).unwrap_or(false);
    let shape_s = field("shape").ok_or_else(|| Error::new(path, "npy header has no shape"))?;
    let inner = shape_s
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| Error::new(path, "npy shape is not a tuple"))?;
    let shape: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.trim_end_matches('L').parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::new(path, format!("npy shape ({inner}) is not integers")))?;
    Ok(Header { sample, endian, fortran, shape, data_offset: (pre + hlen) as u64 })
}

fn to_array<T: Clone>(v: Vec<T>, shape: (usize, usize, usize), fortran: bool) -> Array3<T> {
    if fortran {
        let a = Array3::from_shape_vec(shape.f(), v).unwrap();
        a.as_standard_layout().into_owned()
    } else {
        Array3::from_shape_vec(shape, v).unwrap()
    }
}

/// The layout of a C-order `.npy` (metadata from its sidecar), for reading runs of its z layers;
/// `None` for Fortran order, whose z layers are not contiguous in the file.
pub fn npy_layout(path: &Path) -> Result<Option<crate::raw::RawLayout>> {
    let mut r = BufReader::new(File::open(path).map_err(|e| Error::io(path, e))?);
    let h = parse_header(path, &mut r)?;
    let shape = match h.shape.as_slice() {
        [z, y, x] => [*z, *y, *x],
        [y, x] => [1, *y, *x],
        s => return Err(Error::new(path, format!("npy array has shape {s:?}; a volume needs 2 or 3 axes"))),
    };
    let bytes = memory::checked_bytes(&shape, h.sample.bytes()).map_err(|e| e.at(path))?;
    let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    if len != h.data_offset + bytes {
        return Err(Error::new(path, format!("holds {} data bytes but shape {:?} of {} needs {bytes}; the file is truncated or corrupt", len - h.data_offset.min(len), h.shape, h.sample)));
    }
    if h.fortran {
        return Ok(None);
    }
    let mut meta = crate::sidecar::read(path)?.unwrap_or_default();
    meta.provenance.source = Some(path.display().to_string());
    Ok(Some(crate::raw::RawLayout { data: path.to_path_buf(), offset: h.data_offset, shape, sample: h.sample, endian: h.endian, meta }))
}

/// Read a `.npy` array as a volume (metadata from its sidecar when present).
pub fn read_npy(path: &Path) -> Result<Volume> {
    let mut r = BufReader::new(File::open(path).map_err(|e| Error::io(path, e))?);
    let h = parse_header(path, &mut r)?;
    let shape = match h.shape.as_slice() {
        [z, y, x] => (*z, *y, *x),
        [y, x] => (1, *y, *x),
        s => return Err(Error::new(path, format!("npy array has shape {s:?}; a volume needs 2 or 3 axes"))),
    };
    let bytes = memory::checked_bytes(&[shape.0, shape.1, shape.2], h.sample.bytes()).map_err(|e| e.at(path))?;
    let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    if len != h.data_offset + bytes {
        return Err(Error::new(
            path,
            format!("holds {} data bytes but shape {:?} of {} needs {bytes}; the file is truncated or corrupt", len - h.data_offset.min(len), h.shape, h.sample),
        ));
    }
    memory::ensure_fits(bytes, "this npy array").map_err(|e| e.at(path))?;
    let mut raw = vec![0u8; bytes as usize];
    r.read_exact(&mut raw).map_err(|e| Error::io(path, e))?;
    let data = match h.sample {
        SampleType::U8 => VoxelData::U8(to_array(raw, shape, h.fortran)),
        SampleType::U16 => {
            let v = raw
                .chunks_exact(2)
                .map(|c| if h.endian == Endian::Big { u16::from_be_bytes([c[0], c[1]]) } else { u16::from_le_bytes([c[0], c[1]]) })
                .collect();
            VoxelData::U16(to_array(v, shape, h.fortran))
        }
        SampleType::F32 => {
            let v = raw
                .chunks_exact(4)
                .map(|c| {
                    let b = [c[0], c[1], c[2], c[3]];
                    if h.endian == Endian::Big { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) }
                })
                .collect();
            VoxelData::F32(to_array(v, shape, h.fortran))
        }
    };
    let mut meta = crate::sidecar::read(path)?.unwrap_or_default();
    meta.provenance.source = Some(path.display().to_string());
    Ok(Volume::new(data, meta))
}

/// Write a C-order `.npy` (version 1.0) and its metadata sidecar.
pub fn write_npy(path: &Path, vol: &Volume) -> Result<()> {
    let [nz, ny, nx] = vol.shape();
    let descr = match vol.data.sample_type() {
        SampleType::U8 => "|u1",
        SampleType::U16 => "<u2",
        SampleType::F32 => "<f4",
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({nz}, {ny}, {nx}), }}");
    // Pad so that the data starts on a 64-byte boundary, header ending in '\n'.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let body = crate::raw::sample_bytes_le(&vol.data);
    crate::atomic::write_file(path, |w| {
        (|| {
            w.write_all(b"\x93NUMPY\x01\x00")?;
            w.write_all(&(header.len() as u16).to_le_bytes())?;
            w.write_all(header.as_bytes())?;
            w.write_all(&body)
        })()
        .map_err(|e| Error::io(path, e))
    })?;
    crate::sidecar::write(path, vol)
}
