//! Format dispatch by file name: one `read_volume` and one `write_volume` for every format.

use crate::error::{Error, Result};
use crate::hdf5_file;
use crate::npy;
use crate::png_slice::{self, Axis, Colormap};
use crate::raw::{self, RawSpec};
use crate::tiff_stack::{self, TiffCompression};
use crate::volume::{LabelMap, Volume};
use crate::vti;
use std::path::Path;

/// The formats rockvox knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Multi-page TIFF, or a folder of TIFF slices.
    Tiff,
    /// MetaImage header + raw data (`.mhd`), or inline (`.mha`).
    MetaImage,
    /// Headerless raw (`.raw`), with shape and type given.
    Raw,
    Npy,
    Hdf5,
    /// Write only.
    Vti,
    /// Write only: one slice.
    Png,
}

impl Format {
    /// The format of `path` from its extension (a folder is a TIFF stack).
    pub fn of(path: &Path) -> Result<Format> {
        if path.is_dir() {
            return Ok(Format::Tiff);
        }
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        Ok(match ext.as_str() {
            "tif" | "tiff" => Format::Tiff,
            "mhd" | "mha" => Format::MetaImage,
            "raw" | "bin" | "vol" => Format::Raw,
            "npy" => Format::Npy,
            "h5" | "hdf5" | "hdf" => Format::Hdf5,
            "vti" => Format::Vti,
            "png" => Format::Png,
            _ => {
                return Err(Error::new(
                    path,
                    format!("unknown format '.{ext}' (use .tif, .mhd/.mha, .raw, .npy, .h5, .vti or .png)"),
                ))
            }
        })
    }
}

/// Options for reading.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Shape and type of a headerless raw file (else taken from its sidecar).
    pub raw: Option<RawSpec>,
    /// HDF5 dataset path.
    pub dataset: Option<String>,
    /// Map file values to labels (makes the result a label volume).
    pub labels: Option<LabelMap>,
}

/// Options for writing.
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    pub tiff_compression: TiffCompression,
    pub dataset: Option<String>,
    /// PNG: the slice to draw (axis, index; middle z-slice if `None`) and its colour map.
    pub png_slice: Option<(Axis, usize)>,
    pub colormap: Colormap,
}

/// Read any supported volume file.
pub fn read_volume(path: &Path, opts: &ReadOptions) -> Result<Volume> {
    if !path.exists() {
        return Err(Error::new(path, "no such file or folder"));
    }
    let mut vol = match Format::of(path)? {
        Format::Tiff => tiff_stack::read_tiff(path)?,
        Format::MetaImage => raw::read_metaimage(path)?,
        Format::Raw => {
            let spec = match opts.raw {
                Some(s) => s,
                None => crate::sidecar::raw_spec(path)?.ok_or_else(|| {
                    Error::new(path, "headerless raw needs its shape and type: give --shape NX,NY,NZ --dtype u8|u16|f32")
                })?,
            };
            raw::read_raw(path, &spec)?
        }
        Format::Npy => npy::read_npy(path)?,
        Format::Hdf5 => hdf5_file::read_hdf5(path, opts.dataset.as_deref())?,
        Format::Vti | Format::Png => {
            return Err(Error::new(path, "this format is written for viewing only; read the volume from TIFF, HDF5, MetaImage, raw or npy"))
        }
    };
    if let Some(map) = &opts.labels {
        vol.relabel(map).map_err(|e| e.at(path))?;
    }
    Ok(vol)
}

/// Write a volume in the format its file name says (atomically).
pub fn write_volume(path: &Path, vol: &Volume, opts: &WriteOptions) -> Result<()> {
    match Format::of(path)? {
        Format::Tiff => tiff_stack::write_tiff(path, vol, opts.tiff_compression),
        Format::MetaImage => raw::write_metaimage(path, vol),
        Format::Raw => raw::write_raw(path, vol),
        Format::Npy => npy::write_npy(path, vol),
        Format::Hdf5 => hdf5_file::write_hdf5(path, vol, opts.dataset.as_deref()),
        Format::Vti => vti::write_vti(path, vol, None),
        Format::Png => {
            let (axis, idx) = opts.png_slice.unwrap_or((Axis::Z, vol.shape()[0] / 2));
            png_slice::write_slice_png(path, vol, axis, idx, opts.colormap)
        }
    }
}
