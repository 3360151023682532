//! Checkpoints of a running solver: a small JSON header line (what run it belongs to, the step,
//! the convergence history, the model's own state) followed by one row per owned node (its voxel
//! in the whole domain, then its populations, little-endian), in voxel order, so that a
//! checkpoint does not depend on how the lattice was cut among ranks. Written atomically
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
    /// The hash so far.
    pub fn value(&self) -> u64 {
        self.0
    }
    /// `prefix-` and the hash in 16 hex digits.
    pub fn finish(&self, prefix: &str) -> String {
        format!("{prefix}-{:016x}", self.0)
    }
}

/// The older of a rank's two checkpoints.
fn previous(path: &Path) -> std::path::PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".prev");
    p.into()
}

/// Remove a rank's checkpoints (after a finished run).
pub fn remove_ranked(path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(previous(path));
}

/// The file of one rank's checkpoint at `base`: `base` itself alone, `base-rankRofP` among
/// several ranks.
pub fn rank_path(base: &Path, rank: usize, size: usize) -> std::path::PathBuf {
    if size == 1 {
        return base.to_path_buf();
    }
    let name = base.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    base.with_file_name(format!("{name}-rank{rank}of{size}"))
}

/// Remove every checkpoint at `base`, of any rank count (after a finished run).
pub fn remove_all(base: &Path) {
    remove_ranked(base);
    for p in rank_counts(base) {
        (0..p).for_each(|r| remove_ranked(&rank_path(base, r, p)));
    }
}

/// The rank counts (above one) of the files `base-rankRofP` (or their `.prev`) found.
fn rank_counts(base: &Path) -> Vec<usize> {
    let name = base.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = base.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut counts: Vec<usize> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let f = e.file_name().to_string_lossy().into_owned();
            let rest = f.strip_prefix(&format!("{name}-rank"))?.trim_end_matches(".prev").to_string();
            rest.split_once("of")?.1.parse::<usize>().ok()
        })
        .filter(|&p| p > 1)
        .collect();
    counts.sort_unstable();
    counts.dedup();
    counts
}

#[derive(serde::Serialize, serde::Deserialize)]
struct NodeHeader {
    key: String,
    step: u64,
    history: Vec<[f64; 2]>,
    #[serde(default)]
    extra: serde_json::Value,
    /// Rows that follow: one per owned node, its global voxel (u32) then `columns` values.
    nodes: usize,
    columns: usize,
    bytes_per_value: usize,
    /// The least and the largest voxel of the rows, so a rank skips files of other slabs.
    voxels: [u32; 2],
}

/// Save this rank's part of a solver state by node: `state` is `columns × stride` values
/// (column c of node k at `c·stride + k`, as the solvers keep their populations), `voxels[k]` is
/// owned node k's voxel in the whole domain. The rows go in voxel order, so the checkpoint does
/// not depend on how the lattice was cut: [`load_nodes`] resumes it on any number of ranks. The
/// rank's previous checkpoint is kept beside (`….prev`) when there are several ranks, so a job
/// killed while its ranks were writing still has a step that every rank holds.
#[allow(clippy::too_many_arguments)]
pub fn save_nodes<T: Real>(base: &Path, key: &str, step: u64, history: &[[f64; 2]], extra: serde_json::Value, state: &[T], stride: usize, voxels: &[u32], comm: &dyn crate::communicator::Communicator) -> Result<()> {
    let path = rank_path(base, comm.rank(), comm.size());
    if comm.size() > 1 && path.is_file() {
        std::fs::rename(&path, previous(&path)).map_err(|e| Error::Checkpoint { path: path.clone(), why: format!("cannot keep the previous checkpoint: {e}") })?;
    }
    let columns = state.len() / stride;
    let mut order: Vec<usize> = (0..voxels.len()).collect();
    order.sort_unstable_by_key(|&k| voxels[k]);
    let range = [order.first().map_or(0, |&k| voxels[k]), order.last().map_or(0, |&k| voxels[k])];
    let h = NodeHeader { key: key.into(), step, history: history.to_vec(), extra, nodes: voxels.len(), columns, bytes_per_value: std::mem::size_of::<T>(), voxels: range };
    rockvox_io::atomic::write_file(&path, |w| {
        let mut line = serde_json::to_string(&h).unwrap();
        line.push('\n');
        (|| -> std::io::Result<()> {
            w.write_all(line.as_bytes())?;
            let mut buf = Vec::with_capacity(1 << 20);
            for chunk in order.chunks(1 << 14) {
                buf.clear();
                for &k in chunk {
                    buf.extend_from_slice(&voxels[k].to_le_bytes());
                    for c in 0..columns {
                        let v = state[c * stride + k].f64();
                        if std::mem::size_of::<T>() == 4 {
                            buf.extend_from_slice(&(v as f32).to_le_bytes());
                        } else {
                            buf.extend_from_slice(&v.to_le_bytes());
                        }
                    }
                }
                w.write_all(&buf)?;
            }
            Ok(())
        })()
        .map_err(|e| rockvox_io::Error::io(&path, e))
    })?;
    Ok(())
}

/// The checkpoint files at `base` of each rank count found: `(P, the P files in rank order)`,
/// complete sets only (`base` itself is the one-rank set).
fn rank_sets(base: &Path) -> Vec<(usize, Vec<std::path::PathBuf>)> {
    let mut sets = Vec::new();
    if base.is_file() || previous(base).is_file() {
        sets.push((1, vec![base.to_path_buf()]));
    }
    for p in rank_counts(base) {
        let files: Vec<_> = (0..p).map(|r| rank_path(base, r, p)).collect();
        if files.iter().all(|f| f.is_file() || previous(f).is_file()) {
            sets.push((p, files));
        }
    }
    sets
}

fn node_header(path: &Path) -> Result<Option<(NodeHeader, u64)>> {
    if !path.is_file() {
        return Ok(None);
    }
    let bad = |why: String| Error::Checkpoint { path: path.to_path_buf(), why };
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot open checkpoint: {e}")))?;
    let mut r = std::io::BufReader::new(file);
    let mut line = String::new();
    r.read_line(&mut line).map_err(|e| bad(format!("cannot read checkpoint: {e}")))?;
    let h: NodeHeader = serde_json::from_str(line.trim()).map_err(|e| bad(format!("not a rockvox checkpoint, or one written by an older version ({e}); remove it or drop --resume")))?;
    Ok(Some((h, line.len() as u64)))
}

/// What a resume restores: the step, the convergence history (step, value) and the model's own state.
pub type Resumed = (u64, Vec<[f64; 2]>, serde_json::Value);

/// Resume what [`save_nodes`] saved, on this rank's nodes (`voxels`, as given to it) of any cut
/// of the same lattice, from the checkpoints of whatever rank count wrote them: the latest step
/// that every rank of that run holds (its newest or its previous file). Fills the owned nodes'
/// columns of `state` and returns the step, the history and the model's own state; `None` when
/// there is no checkpoint. Every rank calls it together, on a file system they share.
pub fn load_nodes<T: Real>(base: &Path, key: &str, state: &mut [T], stride: usize, voxels: &[u32], comm: &dyn crate::communicator::Communicator) -> Result<Option<Resumed>> {
    let columns = state.len() / stride;
    // Per set, per rank: the steps held (newest, previous).
    let mut best: Option<(u64, usize, Vec<std::path::PathBuf>)> = None;
    for (p, files) in rank_sets(base) {
        let mut held: Vec<Vec<(u64, std::path::PathBuf)>> = Vec::new();
        for f in &files {
            let mut mine = Vec::new();
            for path in [f.clone(), previous(f)] {
                if let Some((h, _)) = node_header(&path)? {
                    if h.key != key || h.columns != columns || h.bytes_per_value != std::mem::size_of::<T>() {
                        return Err(Error::Checkpoint { path, why: "this checkpoint belongs to another run (geometry, axis, precision or settings differ); remove it or drop --resume".into() });
                    }
                    mine.push((h.step, path));
                }
            }
            held.push(mine);
        }
        let common = held[0].iter().map(|(s, _)| *s).filter(|s| held.iter().all(|h| h.iter().any(|(t, _)| t == s))).max();
        if let Some(step) = common {
            let pick: Vec<_> = held.iter().map(|h| h.iter().find(|(t, _)| *t == step).unwrap().1.clone()).collect();
            // The latest step; on a tie, the files of this rank count.
            let better = best.as_ref().is_none_or(|(s, q, _)| step > *s || (step == *s && p == comm.size() && *q != comm.size()));
            if better {
                best = Some((step, p, pick));
            }
        } else if !held.iter().all(|h| h.is_empty()) {
            return Err(Error::Checkpoint { path: base.to_path_buf(), why: format!("the {p} ranks' checkpoints hold no common step: remove them (every rank's file and its .prev) or drop --resume") });
        }
    }
    let Some((step, _, files)) = best else { return Ok(None) };
    let mut slot: Vec<(u32, usize)> = voxels.iter().enumerate().map(|(k, &v)| (v, k)).collect();
    slot.sort_unstable();
    let (lo, hi) = (slot.first().map_or(0, |s| s.0), slot.last().map_or(0, |s| s.0));
    let mut filled = 0usize;
    let mut found = None;
    for path in &files {
        let (h, skip) = node_header(path)?.expect("listed above");
        if found.is_none() {
            found = Some((h.step, h.history.clone(), h.extra.clone()));
        }
        if h.nodes == 0 || h.voxels[1] < lo || h.voxels[0] > hi {
            continue;
        }
        let bad = |why: &str| Error::Checkpoint { path: path.clone(), why: why.into() };
        let mut r = std::io::BufReader::new(std::fs::File::open(path).map_err(|e| bad(&format!("cannot open checkpoint: {e}")))?);
        std::io::Seek::seek(&mut r, std::io::SeekFrom::Start(skip)).map_err(|_| bad("cannot read checkpoint"))?;
        let row = 4 + columns * h.bytes_per_value;
        let mut buf = vec![0u8; row * 4096];
        let mut left = h.nodes;
        while left > 0 {
            let m = left.min(4096);
            r.read_exact(&mut buf[..m * row]).map_err(|_| bad("checkpoint is truncated; remove it or drop --resume"))?;
            for rw in buf[..m * row].chunks_exact(row) {
                let v = u32::from_le_bytes(rw[..4].try_into().unwrap());
                let Ok(i) = slot.binary_search_by_key(&v, |s| s.0) else { continue };
                let k = slot[i].1;
                for (c, b) in rw[4..].chunks_exact(h.bytes_per_value).enumerate() {
                    state[c * stride + k] = if h.bytes_per_value == 4 { T::c(f32::from_le_bytes(b.try_into().unwrap()) as f64) } else { T::c(f64::from_le_bytes(b.try_into().unwrap())) };
                }
                filled += 1;
            }
            left -= m;
        }
    }
    if filled != voxels.len() {
        return Err(Error::Checkpoint { path: base.to_path_buf(), why: format!("the checkpoint at step {step} holds {filled} of this rank's {} nodes: it is of another geometry; remove it or drop --resume", voxels.len()) });
    }
    Ok(found)
}
