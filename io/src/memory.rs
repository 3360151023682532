//! Checks made before any large allocation: declared sizes are multiplied with overflow checks and
//! compared with the memory this machine has available, so that a corrupt header or a typo in a
//! shape gives a message rather than an abort.

use crate::error::{Error, Result};

/// Bytes of memory available for new allocations: `ROCKVOX_MEMORY_LIMIT` (bytes) if set, else
/// `MemAvailable` from `/proc/meminfo`, else unknown (`None`, no check is made).
pub fn available_bytes() -> Option<u64> {
    if let Ok(v) = std::env::var("ROCKVOX_MEMORY_LIMIT") {
        if let Ok(b) = v.trim().parse::<u64>() {
            return Some(b);
        }
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The number of bytes of a `shape` of elements of `elem_bytes` each, or an error if the product
/// overflows 64 bits.
pub fn checked_bytes(shape: &[usize], elem_bytes: usize) -> Result<u64> {
    let mut n: u64 = elem_bytes as u64;
    for &d in shape {
        n = n.checked_mul(d as u64).ok_or_else(|| {
            Error::msg(format!(
                "dimensions {shape:?} overflow: their product exceeds 2^64 bytes (a corrupt header?)"
            ))
        })?;
    }
    if n > isize::MAX as u64 {
        return Err(Error::msg(format!("dimensions {shape:?} need {n} bytes, more than any address space")));
    }
    Ok(n)
}

/// Refuse to allocate `bytes` for `what` when it exceeds the memory available.
pub fn ensure_fits(bytes: u64, what: &str) -> Result<()> {
    if let Some(avail) = available_bytes() {
        if bytes > avail {
            return Err(Error::msg(format!(
                "{what} needs {} but only {} of memory is available; crop the volume (e.g. `rockvox convert --crop`) or use a machine with more memory",
                human_bytes(bytes),
                human_bytes(avail)
            )));
        }
    }
    Ok(())
}

/// Both checks at once: the bytes of `shape`, refused if they overflow or do not fit.
pub fn check_shape(shape: &[usize], elem_bytes: usize, what: &str) -> Result<u64> {
    let b = checked_bytes(shape, elem_bytes)?;
    ensure_fits(b, what)?;
    Ok(b)
}

pub fn human_bytes(b: u64) -> String {
    const U: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = b as f64;
    let mut i = 0;
    while v >= 1024.0 && i < U.len() - 1 {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 { format!("{b} B") } else { format!("{v:.1} {}", U[i]) }
}
