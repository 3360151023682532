//! Formats with no place for metadata (NumPy `.npy`, headerless raw) keep it in a JSON sidecar,
//! `FILE.json` beside `FILE`, so that a round trip loses nothing.

use crate::error::{Error, Result};
use crate::volume::{Metadata, Volume};
use std::path::{Path, PathBuf};

pub fn path_for(file: &Path) -> PathBuf {
    let mut s = file.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Sidecar {
    /// (nx, ny, nz), for a person reading the file and for headerless raw.
    shape_xyz: [usize; 3],
    sample_type: crate::volume::SampleType,
    metadata: Metadata,
}

pub fn write(file: &Path, vol: &Volume) -> Result<()> {
    let [nz, ny, nx] = vol.shape();
    let s = Sidecar { shape_xyz: [nx, ny, nz], sample_type: vol.data.sample_type(), metadata: vol.meta.clone() };
    let text = serde_json::to_string_pretty(&s).unwrap();
    crate::atomic::write_bytes(&path_for(file), text.as_bytes())
}

/// The sidecar's metadata, if a sidecar exists.
pub fn read(file: &Path) -> Result<Option<Metadata>> {
    let p = path_for(file);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
    let s: Sidecar = serde_json::from_str(&text).map_err(|e| Error::new(&p, format!("bad metadata sidecar: {e}")))?;
    Ok(Some(s.metadata))
}

/// Shape and type from a raw file's sidecar, so that `rockvox info vol.raw` needs no flags.
pub fn raw_spec(file: &Path) -> Result<Option<crate::raw::RawSpec>> {
    let p = path_for(file);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
    let s: Sidecar = serde_json::from_str(&text).map_err(|e| Error::new(&p, format!("bad metadata sidecar: {e}")))?;
    Ok(Some(crate::raw::RawSpec {
        nx: s.shape_xyz[0],
        ny: s.shape_xyz[1],
        nz: s.shape_xyz[2],
        sample: s.sample_type,
        endian: crate::raw::Endian::Little,
        header_bytes: 0,
    }))
}
