//! Reading a volume a run of z layers at a time, for a rank of a decomposed run that holds only
//! its own slab: the file's header gives the shape and metadata, and each read seeks to its
//! layers (raw, MetaImage and C-order npy: one seek; HDF5: a hyperslab; a folder of one-slice
//! TIFFs: those files). Formats whose layers cannot be reached without decoding the rest
//! (multi-page TIFF, Fortran-order npy) say so: read them whole, or convert them once
//! (`rockvox convert IN OUT.h5`).

use crate::error::{Error, Result};
use crate::format::{Format, ReadOptions};
use crate::raw::RawLayout;
use crate::volume::{Metadata, Volume, VoxelData};
use std::ops::Range;
use std::path::{Path, PathBuf};

#[derive(Clone)]
enum Source {
    Raw(RawLayout),
    Hdf5 { path: PathBuf, dataset: Option<String> },
    Slices(Vec<PathBuf>),
}

/// A volume file opened for reading by layers.
///
/// ```
/// use ndarray::Array3;
/// use rockvox_io::{layers::LayerReader, write_volume, Legend, LengthUnit, ReadOptions, Volume, VoxelSize, WriteOptions};
/// let dir = tempfile::tempdir().unwrap();
/// let labels = Array3::from_shape_fn((6, 4, 5), |(z, y, x)| ((z + y + x) % 2) as u8);
/// let vol = Volume::labels(labels.clone(), Legend::default(), VoxelSize::isotropic(2.0, LengthUnit::Um));
/// let path = dir.path().join("rock.h5");
/// write_volume(&path, &vol, &WriteOptions::default()).unwrap();
/// let r = LayerReader::open(&path, &ReadOptions::default()).unwrap();
/// assert_eq!(r.shape(), [6, 4, 5]);
/// let part = r.read(2..4).unwrap();
/// assert_eq!(part.label_data().unwrap(), labels.slice(ndarray::s![2..4, .., ..]));
/// assert_eq!(part.meta.voxel_size, vol.meta.voxel_size);
/// ```
#[derive(Clone)]
pub struct LayerReader {
    source: Source,
    shape: [usize; 3],
    meta: Metadata,
    opts: ReadOptions,
    path: PathBuf,
}

impl LayerReader {
    /// Open `path` (its header only). Refuses a format whose layers cannot be read alone, with
    /// what to do instead.
    pub fn open(path: &Path, opts: &ReadOptions) -> Result<LayerReader> {
        if !path.exists() {
            return Err(Error::new(path, "no such file or folder"));
        }
        let whole = |why: &str| -> Error { Error::new(path, format!("{why}: its layers cannot be read one slab at a time; convert it once (`rockvox convert {} OUT.h5`) and read that", path.display())) };
        let (source, shape, meta) = match Format::of(path)? {
            Format::Raw => {
                let spec = match opts.raw {
                    Some(s) => s,
                    None => crate::sidecar::raw_spec(path)?
                        .ok_or_else(|| Error::new(path, "headerless raw needs its shape and type: give --shape NX,NY,NZ --dtype u8|u16|f32"))?,
                };
                let l = crate::raw::raw_layout(path, &spec)?;
                (Source::Raw(l.clone()), l.shape, l.meta)
            }
            Format::MetaImage => {
                let l = crate::raw::metaimage_layout(path)?;
                (Source::Raw(l.clone()), l.shape, l.meta)
            }
            Format::Npy => match crate::npy::npy_layout(path)? {
                Some(l) => (Source::Raw(l.clone()), l.shape, l.meta),
                None => return Err(whole("a Fortran-order npy")),
            },
            Format::Hdf5 => {
                let (shape, meta) = crate::hdf5_file::hdf5_header(path, opts.dataset.as_deref())?;
                (Source::Hdf5 { path: path.to_path_buf(), dataset: opts.dataset.clone() }, shape, meta)
            }
            Format::Tiff if path.is_dir() => {
                let files = crate::tiff_stack::list_slices(path)?;
                let first = crate::tiff_stack::read_tiff(&files[0])?;
                let [n, ny, nx] = first.shape();
                if n != 1 {
                    return Err(whole("a folder of multi-page TIFFs"));
                }
                let mut meta = first.meta;
                meta.provenance.source = Some(path.display().to_string());
                (Source::Slices(files.clone()), [files.len(), ny, nx], meta)
            }
            Format::Tiff => return Err(whole("a multi-page TIFF")),
            Format::Vti | Format::Png => return Err(Error::new(path, "this format is written for viewing only; read the volume from TIFF, HDF5, MetaImage, raw or npy")),
        };
        Ok(LayerReader { source, shape, meta, opts: opts.clone(), path: path.to_path_buf() })
    }

    /// `[nz, ny, nx]` of the whole volume.
    pub fn shape(&self) -> [usize; 3] {
        self.shape
    }

    /// The metadata of the whole volume.
    pub fn meta(&self) -> &Metadata {
        &self.meta
    }

    /// Layers `z` as a volume of `z.len()` layers, with the whole volume's metadata (and the
    /// label map of the read options applied).
    pub fn read(&self, z: Range<usize>) -> Result<Volume> {
        let nz = self.shape[0];
        if z.start >= z.end || z.end > nz {
            return Err(Error::new(&self.path, format!("layers {z:?} are outside its {nz} layers")));
        }
        let data = match &self.source {
            Source::Raw(l) => l.read_layers(z)?,
            Source::Hdf5 { path, dataset } => crate::hdf5_file::read_hdf5_layers(path, dataset.as_deref(), z)?,
            Source::Slices(files) => {
                let mut parts = Vec::with_capacity(z.len());
                for f in &files[z] {
                    let v = crate::tiff_stack::read_tiff(f)?;
                    if v.shape() != [1, self.shape[1], self.shape[2]] || parts.first().is_some_and(|p: &VoxelData| p.sample_type() != v.data.sample_type()) {
                        return Err(Error::new(f, format!("slice is {:?} (z, y, x) of {}, unlike the stack's first: every slice of a stack has one size and type", v.shape(), v.data.sample_type())));
                    }
                    parts.push(v.data);
                }
                concat_z(parts)
            }
        };
        let mut v = Volume::new(data, self.meta.clone());
        if let Some(map) = &self.opts.labels {
            v.relabel(map).map_err(|e| e.at(&self.path))?;
        }
        Ok(v)
    }
}

/// Single layers of one sample type, stacked along z.
fn concat_z(parts: Vec<VoxelData>) -> VoxelData {
    macro_rules! stack {
        ($variant:ident) => {{
            let views: Vec<_> = parts.iter().map(|p| match p {
                VoxelData::$variant(a) => a.view(),
                _ => unreachable!("checked: one sample type"),
            }).collect();
            VoxelData::$variant(ndarray::concatenate(ndarray::Axis(0), &views).unwrap())
        }};
    }
    match &parts[0] {
        VoxelData::U8(_) => stack!(U8),
        VoxelData::U16(_) => stack!(U16),
        VoxelData::F32(_) => stack!(F32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{write_volume, Legend, LengthUnit, VoxelSize, WriteOptions};
    use ndarray::{s, Array3};

    fn sample() -> Volume {
        let labels = Array3::from_shape_fn((7, 5, 4), |(z, y, x)| ((3 * z + 2 * y + x) % 3 == 0) as u8);
        Volume::labels(labels, Legend::default(), VoxelSize::isotropic(3.5, LengthUnit::Um))
    }

    #[test]
    fn every_seekable_format_reads_the_layers_of_the_whole() {
        let dir = tempfile::tempdir().unwrap();
        let vol = sample();
        let mut paths = Vec::new();
        for name in ["a.raw", "a.mhd", "a.mha", "a.npy", "a.h5"] {
            let p = dir.path().join(name);
            write_volume(&p, &vol, &WriteOptions::default()).unwrap();
            paths.push(p);
        }
        // A folder of one-slice TIFFs.
        let stack = dir.path().join("slices");
        std::fs::create_dir(&stack).unwrap();
        for z in 0..7 {
            let one = Volume::new(VoxelData::U8(vol.label_data().unwrap().slice(s![z..z + 1, .., ..]).to_owned()), vol.meta.clone());
            write_volume(&stack.join(format!("s{z}.tif")), &one, &WriteOptions::default()).unwrap();
        }
        paths.push(stack);
        for p in &paths {
            let whole = crate::read_volume(p, &ReadOptions::default()).unwrap();
            let r = LayerReader::open(p, &ReadOptions::default()).unwrap();
            assert_eq!(r.shape(), [7, 5, 4], "{}", p.display());
            for (a, b) in [(0, 7), (0, 1), (3, 5), (6, 7)] {
                let part = r.read(a..b).unwrap();
                assert_eq!(part.data, VoxelData::U8(whole.label_data().unwrap().slice(s![a..b, .., ..]).to_owned()), "{} layers {a}..{b}", p.display());
                assert_eq!(part.meta.voxel_size, whole.meta.voxel_size, "{}", p.display());
                assert_eq!(part.meta.legend, whole.meta.legend, "{}", p.display());
            }
            let e = r.read(5..8).unwrap_err().to_string();
            assert!(e.contains("outside its 7 layers"), "{e}");
        }
    }

    #[test]
    fn formats_without_layer_access_say_what_to_do() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("stack.tif");
        write_volume(&p, &sample(), &WriteOptions::default()).unwrap();
        let e = LayerReader::open(&p, &ReadOptions::default()).err().unwrap().to_string();
        assert!(e.contains("multi-page TIFF") && e.contains("rockvox convert"), "{e}");
        // A Fortran-order npy (z fastest).
        let mut head = "{'descr': '|u1', 'fortran_order': True, 'shape': (2, 2, 2), }".to_string();
        while !(10 + head.len() + 1).is_multiple_of(64) {
            head.push(' ');
        }
        head.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend((head.len() as u16).to_le_bytes());
        bytes.extend(head.as_bytes());
        bytes.extend([0u8; 8]);
        let f = dir.path().join("f.npy");
        std::fs::write(&f, bytes).unwrap();
        crate::read_volume(&f, &ReadOptions::default()).unwrap();
        let e = LayerReader::open(&f, &ReadOptions::default()).err().unwrap().to_string();
        assert!(e.contains("Fortran-order"), "{e}");
    }
}
