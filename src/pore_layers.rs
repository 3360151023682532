//! A volume file's pore mask read layer by layer: the input of one rank of a decomposed run,
//! which reads only its own slab (and a layer either side) of the image.

use rockvox_io::layers::LayerReader;
use rockvox_io::{Metadata, ReadOptions};
use rockvox_lbm::slab_input::PoreLayers;
use std::ops::Range;
use std::path::Path;

/// The pore voxels (by the volume's legend) of a label volume file, read by layers.
///
/// ```
/// use ndarray::Array3;
/// use rockvox::pore_layers::FilePoreLayers;
/// use rockvox_io::{write_volume, Legend, LengthUnit, ReadOptions, Volume, VoxelSize, WriteOptions};
/// use rockvox_lbm::slab_input::PoreLayers;
/// let dir = tempfile::tempdir().unwrap();
/// // Label 0 is pore by the default legend.
/// let labels = Array3::from_shape_fn((4, 3, 3), |(z, _, _)| (z % 2) as u8);
/// let path = dir.path().join("rock.raw");
/// write_volume(&path, &Volume::labels(labels, Legend::default(), VoxelSize::isotropic(1.0, LengthUnit::Um)), &WriteOptions::default()).unwrap();
/// let f = FilePoreLayers::open(&path, &ReadOptions::default()).unwrap();
/// assert_eq!(f.shape(), (4, 3, 3));
/// assert!(f.layers(2..3).unwrap().iter().all(|&p| p) && f.layers(3..4).unwrap().iter().all(|&p| !p));
/// ```
pub struct FilePoreLayers {
    reader: LayerReader,
    /// `None`: the pore voxels; else the voxels of this label only.
    label: Option<u8>,
}

impl FilePoreLayers {
    /// Open `path` for reading by layers (its header only); a format that cannot be read so is
    /// refused with what to do.
    pub fn open(path: &Path, opts: &ReadOptions) -> rockvox_io::Result<FilePoreLayers> {
        let reader = LayerReader::open(path, opts)?;
        // A gray volume has no pore label: say so now, not on the first read of every rank.
        let probe = reader.read(0..1)?;
        crate::metrics::pore_mask(&probe).map_err(|e| e.at(path))?;
        Ok(FilePoreLayers { reader, label: None })
    }

    /// The voxels of the same file that hold `phase` (the non-wetting fluid of a two-phase
    /// initial state, say), read by layers; an error naming the legend when it has no such label.
    pub fn phase(&self, phase: &rockvox_io::Phase) -> rockvox_io::Result<FilePoreLayers> {
        let legend = self.reader.meta().legend.clone().unwrap_or_default();
        let Some(code) = legend.label_of(phase) else {
            return Err(rockvox_io::Error::msg(format!("the volume has no {} label (legend: {legend:?}); label it, or give --sw S for a morphological initial state", phase.name())));
        };
        Ok(FilePoreLayers { reader: self.reader.clone(), label: Some(code) })
    }

    /// The whole volume's metadata.
    pub fn meta(&self) -> &Metadata {
        self.reader.meta()
    }
}

impl PoreLayers for FilePoreLayers {
    fn shape(&self) -> (usize, usize, usize) {
        let [nz, ny, nx] = self.reader.shape();
        (nz, ny, nx)
    }
    fn layers(&self, z: Range<usize>) -> rockvox_lbm::Result<ndarray::Array3<bool>> {
        let v = self.reader.read(z)?;
        match self.label {
            None => Ok(crate::metrics::pore_mask(&v)?),
            Some(code) => {
                let pore = crate::metrics::pore_mask(&v)?;
                Ok(ndarray::Zip::from(v.label_data()?).and(&pore).map_collect(|&l, &p| p && l == code))
            }
        }
    }
}
