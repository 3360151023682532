//! # rockvox-io
//!
//! Voxel volumes with their metadata, and the file formats they travel in.
//!
//! | format | read | write | metadata kept in |
//! |---|---|---|---|
//! | TIFF stack (multi-page file or folder of slices; 8/16-bit, float; none/LZW/deflate/PackBits; strips, tiles, BigTIFF) | ✓ | ✓ | ImageJ description (`unit=`, `spacing=`, `rockvox=` JSON) |
//! | MetaImage `.mhd` + `.raw`, `.mha` | ✓ | ✓ | header (`ElementSpacing` in mm, `RockvoxMeta`) |
//! | headerless raw | ✓ (shape and type given) | ✓ | `FILE.json` sidecar |
//! | NumPy `.npy` (C and Fortran order) | ✓ | ✓ | `FILE.json` sidecar |
//! | HDF5 (chosen dataset, chunked + deflate) | ✓ | ✓ | dataset attributes |
//! | VTK ImageData `.vti` | | ✓ | origin, spacing |
//! | PNG slice | | ✓ | — |
//!
//! Every reader checks declared dimensions against the file size and the memory available before
//! allocating; every writer writes a temporary file and renames it, so an output is whole or absent.
//! [`layers::LayerReader`] reads a run of z layers alone (raw, MetaImage, C-order npy, HDF5
//! hyperslabs, a folder of one-slice TIFFs), for a rank of a decomposed run that holds only its slab.
//!
//! ```
//! use rockvox_io::{Volume, Legend, VoxelSize, LengthUnit, write_volume, read_volume, ReadOptions, WriteOptions};
//! use ndarray::Array3;
//! let dir = tempfile::tempdir().unwrap();
//! let mut labels = Array3::<u8>::zeros((4, 5, 6));
//! labels[[1, 2, 3]] = 1;
//! let vol = Volume::labels(labels, Legend::default(), VoxelSize::isotropic(5.345, LengthUnit::Um));
//! let path = dir.path().join("rock.tif");
//! write_volume(&path, &vol, &WriteOptions::default()).unwrap();
//! let back = read_volume(&path, &ReadOptions::default()).unwrap();
//! assert_eq!(back.data, vol.data);
//! assert_eq!(back.meta.voxel_size, vol.meta.voxel_size);
//! ```

pub mod atomic;
pub mod error;
pub mod format;
pub mod hdf5_file;
pub mod layers;
pub mod memory;
pub mod npy;
pub mod png_slice;
pub mod raw;
pub mod sidecar;
pub mod sphere_list;
pub mod tiff_stack;
pub mod units;
pub mod volume;
pub mod vti;

pub use error::{Error, ParseError, Result};
pub use format::{read_volume, write_volume, Format, ReadOptions, WriteOptions};
pub use png_slice::{Axis, Colormap};
pub use raw::{Endian, RawSpec};
pub use tiff_stack::TiffCompression;
pub use units::{parse_length, LengthUnit};
pub use volume::{CropBox, Legend, LabelMap, Metadata, Phase, Provenance, SampleType, Volume, VoxelData, VoxelSize};
