//! VTK ImageData (`.vti`, XML) for ParaView: each voxel is a cell, so the grid has one more point
//! than voxels per axis and the samples are cell data. Written with `vtkio`.

use crate::error::{Error, Result};
use crate::volume::{Volume, VoxelData};
use vtkio::model::{Attribute, Attributes, ByteOrder, DataSet, Extent, ImageDataPiece, Piece, Version, Vtk};

/// Write `vol` as a `.vti`, with `name` for the data array ("labels" or "gray" if `None`).
pub fn write_vti(path: &Path, vol: &Volume, name: Option<&str>) -> Result<()> {
    let [nz, ny, nx] = vol.shape();
    let name = name.unwrap_or(if vol.is_labels() { "labels" } else { "gray" });
    let buf: vtkio::IOBuffer = match &vol.data {
        VoxelData::U8(a) => a.as_standard_layout().iter().copied().collect::<Vec<u8>>().into(),
        VoxelData::U16(a) => a.as_standard_layout().iter().copied().collect::<Vec<u16>>().into(),
        VoxelData::F32(a) => a.as_standard_layout().iter().copied().collect::<Vec<f32>>().into(),
    };
    let extent = Extent::Ranges([0..=nx as i32, 0..=ny as i32, 0..=nz as i32]);
    let vs = vol.meta.voxel_size;
    let o = vol.meta.origin;
    let vtk = Vtk {
        version: Version::XML { major: 1, minor: 0 },
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::ImageData {
            extent: extent.clone(),
            origin: [o[0] as f32, o[1] as f32, o[2] as f32],
            spacing: [vs.x as f32, vs.y as f32, vs.z as f32],
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes { point: vec![], cell: vec![Attribute::scalars(name, 1).with_data(buf)] },
            }))],
        },
    };
    crate::atomic::write_file(path, |w| vtk.write_xml(w).map_err(|e| Error::new(path, format!("writing VTI: {e}"))))
}

use std::path::Path;
