//! Checkpoints of a running solver: a small JSON header line (what run it belongs to, the step,
//! the convergence history) followed by the raw little-endian populations. Written atomically
//! (temporary file, then rename), so a crash mid-write leaves the previous checkpoint.

use super::collision::Real;
use crate::error::{Error, Result};
use std::io::{BufRead, Read, Write};
use std::path::Path;

/// FNV-1a over the bytes that decide a run's answer: what a checkpoint (or a curve's progress)
/// is keyed by, so a resume into another geometry or setting is refused. Fast enough to hash a
/// lattice's every node (1 ns a byte), and stable across builds and machines, unlike `std`'s
/// hasher.
#[derive(Clone, Copy, Debug)]
pub struct RunKey(u64);

impl Default for RunKey {
    fn default() -> Self {
        RunKey(0xcbf29ce484222325)
    }
}

impl RunKey {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn byte(&mut self, b: u8) {
        self.0 ^= b as u64;
        self.0 = self.0.wrapping_mul(0x100000001b3);
    }
    pub fn bytes(&mut self, b: &[u8]) {
        b.iter().for_each(|&b| self.byte(b));
    }
    pub fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.bytes(&v.to_le_bytes());
    }
    /// A value's JSON text (settings structs).
    pub fn json(&mut self, v: &serde_json::Value) {
        self.bytes(v.to_string().as_bytes());
    }
    /// `prefix-` and the hash in 16 hex digits.
    pub fn finish(&self, prefix: &str) -> String {
        format!("{prefix}-{:016x}", self.0)
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    key: String,
    step: u64,
    /// The convergence history `[step, Darcy velocity]`, so a resumed run checks as before.
    history: Vec<[f64; 2]>,
    len: usize,
    bytes_per_value: usize,
    /// A model's own state beyond the populations (e.g. the two-phase checks).
    #[serde(default)]
    extra: serde_json::Value,
}

pub fn save<T: Real>(path: &Path, key: &str, step: u64, history: &[[f64; 2]], f: &[T]) -> Result<()> {
    save_with(path, key, step, history, serde_json::Value::Null, f)
}

/// [`save`] with a model's own state in the header.
pub fn save_with<T: Real>(path: &Path, key: &str, step: u64, history: &[[f64; 2]], extra: serde_json::Value, f: &[T]) -> Result<()> {
    let h = Header { key: key.into(), step, history: history.to_vec(), len: f.len(), bytes_per_value: std::mem::size_of::<T>(), extra };
    rockvox_io::atomic::write_file(path, |w| {
        let mut line = serde_json::to_string(&h).unwrap();
        line.push('\n');
        (|| -> std::io::Result<()> {
            w.write_all(line.as_bytes())?;
            let mut buf = Vec::with_capacity(1 << 20);
            for chunk in f.chunks(1 << 18) {
                buf.clear();
                for v in chunk {
                    if std::mem::size_of::<T>() == 4 {
                        buf.extend_from_slice(&(v.f64() as f32).to_le_bytes());
                    } else {
                        buf.extend_from_slice(&v.f64().to_le_bytes());
                    }
                }
                w.write_all(&buf)?;
            }
            Ok(())
        })()
        .map_err(|e| rockvox_io::Error::io(path, e))
    })?;
    Ok(())
}

/// A loaded checkpoint: the step, the convergence history and the populations.
pub type Loaded<T> = (u64, Vec<[f64; 2]>, Vec<T>);
/// [`Loaded`] with the model's own state between the history and the populations.
pub type LoadedWith<T> = (u64, Vec<[f64; 2]>, serde_json::Value, Vec<T>);

/// Load a checkpoint made by the same run (same key and size); `None` if there is none.
pub fn load<T: Real>(path: &Path, key: &str, len: usize) -> Result<Option<Loaded<T>>> {
    Ok(load_with(path, key, len)?.map(|(s, h, _, f)| (s, h, f)))
}

/// [`load`], with the model's own state saved by [`save_with`].
pub fn load_with<T: Real>(path: &Path, key: &str, len: usize) -> Result<Option<LoadedWith<T>>> {
    if !path.is_file() {
        return Ok(None);
    }
    let bad = |why: String| Error::Checkpoint { path: path.to_path_buf(), why };
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot open checkpoint: {e}")))?;
    let mut r = std::io::BufReader::new(file);
    let mut line = String::new();
    r.read_line(&mut line).map_err(|e| bad(format!("cannot read checkpoint: {e}")))?;
    let h: Header = serde_json::from_str(line.trim())
        .map_err(|e| bad(format!("not a rockvox checkpoint, or one written by an older version ({e}); remove it or drop --resume")))?;
    if h.key != key || h.len != len || h.bytes_per_value != std::mem::size_of::<T>() {
        return Err(bad("this checkpoint belongs to another run (geometry, axis, precision or settings differ); remove it or drop --resume".into()));
    }
    let mut bytes = vec![0u8; len * h.bytes_per_value];
    r.read_exact(&mut bytes).map_err(|_| bad("checkpoint is truncated; remove it or drop --resume".into()))?;
    let f = if h.bytes_per_value == 4 {
        bytes.chunks_exact(4).map(|c| T::c(f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)).collect()
    } else {
        bytes.chunks_exact(8).map(|c| T::c(f64::from_le_bytes(c.try_into().unwrap()))).collect()
    };
    Ok(Some((h.step, h.history, h.extra, f)))
}

/// The older of a rank's two checkpoints.
fn previous(path: &Path) -> std::path::PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".prev");
    p.into()
}

/// [`save_with`] for one rank of several: the rank's last checkpoint is kept beside the new one
/// (`PATH.prev`), so that a job killed while its ranks were writing one step's files still has a
/// step that every rank holds (see [`load_ranked`]). Alone, it is [`save_with`].
#[allow(clippy::too_many_arguments)]
pub fn save_ranked<T: Real>(path: &Path, key: &str, step: u64, history: &[[f64; 2]], extra: serde_json::Value, f: &[T], comm: &dyn crate::communicator::Communicator) -> Result<()> {
    if comm.size() > 1 && path.is_file() {
        std::fs::rename(path, previous(path)).map_err(|e| Error::Checkpoint { path: path.to_path_buf(), why: format!("cannot keep the previous checkpoint: {e}") })?;
    }
    save_with(path, key, step, history, extra, f)
}

/// The checkpoint of the latest step that every rank holds (its newest or its previous one), or
/// `None` when no rank has one; an error when some have one but no step is common to all.
/// Every rank calls it together.
pub fn load_ranked<T: Real>(path: &Path, key: &str, len: usize, comm: &dyn crate::communicator::Communicator) -> Result<Option<LoadedWith<T>>> {
    if comm.size() == 1 {
        return load_with(path, key, len);
    }
    let (new, old) = (load_with::<T>(path, key, len)?, load_with::<T>(&previous(path), key, len)?);
    let step = |c: &Option<LoadedWith<T>>| c.as_ref().map_or(-1.0, |c| c.0 as f64);
    let all = crate::communicator::all_gather_f64(comm, &[step(&new), step(&old)])?;
    if all.iter().all(|v| v[0] < 0.0 && v[1] < 0.0) {
        return Ok(None);
    }
    let common = all[0].iter().copied().filter(|&s| s >= 0.0 && all.iter().all(|v| v.contains(&s))).fold(-1.0, f64::max);
    if common < 0.0 {
        return Err(Error::Checkpoint {
            path: path.to_path_buf(),
            why: format!("the ranks hold checkpoints of no common step ({all:?}): remove them (PATH and PATH.prev of every rank) or drop --resume"),
        });
    }
    Ok([new, old].into_iter().flatten().find(|c| c.0 as f64 == common))
}

/// Remove a rank's checkpoints (after a finished run).
pub fn remove_ranked(path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(previous(path));
}
