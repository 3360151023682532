//! Outputs appear whole or not at all: everything is written to a temporary file beside the target
//! and renamed over it only after the writer succeeded.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A temporary path in the same folder as `target` (so that the final rename is atomic).
pub fn temp_path_for(target: &Path) -> PathBuf {
    let name = target.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = format!(".{name}.partial-{}", std::process::id());
    target.with_file_name(tmp)
}

/// `target` as a path with a last name, which the staging folder beside it needs: `.` or a path
/// ending in `..` becomes the folder it names (so `-o .` writes into the current folder); the
/// root has no folder beside it and is refused.
pub fn named_folder(target: &Path) -> Result<PathBuf> {
    if target.file_name().is_some() {
        return Ok(target.to_path_buf());
    }
    match std::fs::canonicalize(target) {
        Ok(p) if p.file_name().is_some() => Ok(p),
        Ok(_) => Err(Error::new(target, "is the root folder, which rockvox does not write into; name an output folder below it (e.g. -o out)")),
        Err(e) => Err(Error::new(target, format!("cannot resolve the output folder ({e}); name it (e.g. -o out)"))),
    }
}

/// Remove the temporaries [`temp_path_for`] made for `target` that a process no longer alive
/// left (a SIGKILL mid-write skips every cleanup): `.NAME.partial-PID` beside `target`, PID not
/// running. A live process's temporary is kept, whoever it is. Where the system cannot say which
/// processes run (no `/proc`), nothing is removed.
pub fn remove_stale_temporaries(target: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Some(name) = target.file_name().map(|s| s.to_string_lossy().into_owned()) else { return };
    let prefix = format!(".{name}.partial-");
    let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let p = e.path();
            let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
        }
    }
}

/// Run `f` on a temporary path, then rename it to `target`; on failure the temporary is removed.
/// For libraries that open files by path themselves (HDF5).
pub fn with_temp_path<T>(target: &Path, f: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
    if target.is_dir() {
        return Err(Error::new(target, "is a folder; give this output a file name (e.g. out.csv)"));
    }
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(Error::new(target, format!("output folder {} does not exist", dir.display())));
        }
    }
    let tmp = temp_path_for(target);
    match f(&tmp) {
        Ok(v) => {
            std::fs::rename(&tmp, target).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                Error::io(target, e)
            })?;
            Ok(v)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e.at(target))
        }
    }
}

/// Write `target` through a buffered writer on a temporary file, renamed on success.
pub fn write_file<T>(target: &Path, f: impl FnOnce(&mut BufWriter<File>) -> Result<T>) -> Result<T> {
    with_temp_path(target, |tmp| {
        let file = File::create(tmp).map_err(|e| Error::io(target, e))?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        let v = f(&mut w)?;
        w.flush().map_err(|e| Error::io(target, e))?;
        Ok(v)
    })
}

/// Write bytes atomically.
pub fn write_bytes(target: &Path, bytes: &[u8]) -> Result<()> {
    write_file(target, |w| w.write_all(bytes).map_err(|e| Error::io(target, e)))
}

/// Exclusive use of an output path (a folder or a file) for one run: a second run given the same
/// output while the first holds it is refused, instead of both staging and renaming files into
/// it in turn. The lock is an advisory `flock` on a hidden `.NAME.lock` file beside the output,
/// which the operating system releases when the process ends in any way, SIGKILL included, so
/// a killed run never leaves the output locked (only the empty lock file, which the next run
/// takes over). A finished run removes the file while still holding its lock; a run that locked
/// the removed file in between sees that the path no longer names it and tries again.
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

/// Whether `path` still names the open `file` (not a file created after it was removed).
fn names(path: &Path, file: &File) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(path), file.metadata()) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

impl OutputLock {
    /// Lock `target`. Where its parent folder does not exist yet nothing can be written there
    /// by anyone, and no lock is taken (`None`); the run creates the folder or reports it.
    ///
    /// Every spelling of one output takes the same lock: the lock file sits in the output's
    /// parent folder, and a path whose last part names no entry (`.`, `..`, `out/..`) is first
    /// resolved to the folder it means.
    pub fn acquire(target: &Path) -> Result<Option<OutputLock>> {
        // The root, or a folder that does not exist: nothing can be locked beside it.
        let Ok(resolved) = named_folder(target) else { return Ok(None) };
        let target = resolved.as_path();
        let parent = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Ok(None);
        }
        let name = target.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "output".into());
        let lock = parent.join(format!(".{name}.lock"));
        loop {
            // A lock file left by another user's killed run may not be writable by this one:
            // flock needs only a readable descriptor.
            let file = std::fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&lock)
                .or_else(|e| if lock.is_file() { File::open(&lock) } else { Err(e) })
                .map_err(|e| Error::new(target, format!("cannot write in {} ({e}); choose a writable output folder", parent.display())))?;
            match file.try_lock() {
                Ok(()) if names(&lock, &file) => return Ok(Some(OutputLock { file, path: lock })),
                Ok(()) => continue,
                Err(std::fs::TryLockError::WouldBlock) => {
                    return Err(Error::new(target, "another rockvox run is writing this output now; wait for it to finish, or give this run another output path"))
                }
                // A filesystem without locks (some network mounts: ENOLCK, EOPNOTSUPP) runs
                // unguarded rather than not at all.
                Err(std::fs::TryLockError::Error(_)) => return Ok(None),
            }
        }
    }
}

/// An output folder filled as a whole: files go into a hidden staging folder beside the target
/// and move into the target only at [`OutputDir::commit`]; dropped uncommitted (an error on the
/// way), the staging folder is removed and the target is untouched. Files already in the target
/// with other names are kept; same-named ones are replaced.
pub struct OutputDir {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl OutputDir {
    pub fn create(target: &Path) -> Result<OutputDir> {
        let target = &named_folder(target)?;
        if target.exists() && !target.is_dir() {
            return Err(Error::new(target, "exists and is not a folder; choose a folder path for the output"));
        }
        remove_stale_temporaries(target);
        let staging = temp_path_for(target);
        let _ = std::fs::remove_dir_all(&staging);
        std::fs::create_dir_all(&staging).map_err(|e| Error::io(target, e))?;
        Ok(OutputDir { target: target.to_path_buf(), staging, committed: false })
    }
    /// Where to write `name` now (in the staging folder).
    pub fn path(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        std::fs::write(self.path(name), bytes).map_err(|e| Error::io(self.target.join(name), e))
    }
    /// Move every staged file into the target folder.
    pub fn commit(mut self) -> Result<()> {
        std::fs::create_dir_all(&self.target).map_err(|e| Error::io(&self.target, e))?;
        for entry in std::fs::read_dir(&self.staging).map_err(|e| Error::io(&self.target, e))? {
            let entry = entry.map_err(|e| Error::io(&self.target, e))?;
            let to = self.target.join(entry.file_name());
            std::fs::rename(entry.path(), &to).map_err(|e| Error::io(&to, e))?;
        }
        let _ = std::fs::remove_dir_all(&self.staging);
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A second lock on the same output is refused while the first is held (two opens of the
    /// lock file conflict even within one process), and taken once it is released; the lock
    /// file goes with the lock.
    #[test]
    fn an_output_is_locked_by_one_holder_at_a_time() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let a = OutputLock::acquire(&out).unwrap().expect("the parent exists");
        let e = OutputLock::acquire(&out).unwrap_err().to_string();
        assert!(e.contains("another rockvox run") && e.contains("out"), "{e}");
        drop(a);
        assert!(!d.path().join(".out.lock").exists());
        let b = OutputLock::acquire(&out).unwrap();
        assert!(b.is_some());
        // A stale lock file (a killed run's) is taken over.
        drop(b);
        std::fs::write(d.path().join(".out.lock"), b"").unwrap();
        assert!(OutputLock::acquire(&out).unwrap().is_some());
        // No parent folder: nothing to guard.
        assert!(OutputLock::acquire(&d.path().join("missing/out")).unwrap().is_none());
    }

    /// A staging folder left by a killed run (its process gone) is removed when the output is
    /// staged again; a live process's is kept.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_dead_runs_staging_folder_goes_and_a_live_ones_stays() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        // Above any pid_max (at most 2²²), so no process has it.
        let dead = d.path().join(".out.partial-4000000000");
        let live = d.path().join(format!(".out.partial-{}", std::os::unix::process::parent_id()));
        for p in [&dead, &live] {
            std::fs::create_dir_all(p).unwrap();
            std::fs::write(p.join("big.raw"), b"partial").unwrap();
        }
        std::fs::write(d.path().join(".out.partial-x"), b"not a pid").unwrap();
        let staged = OutputDir::create(&out).unwrap();
        assert!(!dead.exists(), "a dead run's staging folder stayed");
        assert!(live.join("big.raw").exists(), "a live process's staging folder went");
        assert!(d.path().join(".out.partial-x").exists());
        staged.write("a.txt", b"a").unwrap();
        staged.commit().unwrap();
        assert!(out.join("a.txt").exists());
    }

    /// An output folder spelled with `..` (or `.`) is staged beside the folder it names and
    /// committed into it; the root is refused, and a file output named by a folder is refused
    /// with the fix instead of the system's "device or resource busy".
    #[test]
    fn a_folder_spelled_with_dots_is_the_folder_it_names() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        std::fs::create_dir_all(out.join("sub")).unwrap();
        let staged = OutputDir::create(&out.join("sub/..")).unwrap();
        assert!(staged.path("a.txt").starts_with(d.path()) && staged.path("a.txt").to_string_lossy().contains(".out.partial-"), "{}", staged.path("a.txt").display());
        staged.write("a.txt", b"a").unwrap();
        staged.commit().unwrap();
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"a");
        assert!(std::fs::read_dir(d.path()).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains("partial")));
        let e = named_folder(Path::new("/")).unwrap_err().to_string();
        assert!(e.contains("root folder") && e.contains("-o out"), "{e}");
        let e = write_bytes(&out, b"x").unwrap_err().to_string();
        assert!(e.contains("is a folder") && e.contains("file name"), "{e}");
        assert!(out.join("sub").is_dir());
    }

    /// `out`, `out/.` and `out/sub/..` name one output and share its lock.
    #[test]
    fn every_spelling_of_an_output_takes_one_lock() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        std::fs::create_dir_all(out.join("sub")).unwrap();
        let _held = OutputLock::acquire(&out).unwrap().expect("the parent exists");
        for other in [out.join("."), out.join("sub/.."), out.join("sub").join("..")] {
            let e = OutputLock::acquire(&other).unwrap_err().to_string();
            assert!(e.contains("another rockvox run"), "{}: {e}", other.display());
        }
        assert!(OutputLock::acquire(&d.path().join("out2")).unwrap().is_some(), "another output is free");
    }
}
