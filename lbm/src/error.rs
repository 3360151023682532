//! The one error type of the lattice crate.
//!
//! Each variant is a kind a caller can act on: change a setting, change the sample, restart
//! from scratch, or fix the file system. The message names the value and what to change, so a
//! CLI can print it as it is.

use std::path::PathBuf;

/// What went wrong in a lattice Boltzmann run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting outside the range the method is defined or stable in (τ ≤ 0.5, a negative force,
    /// an axis past z, an unknown name).
    #[error("{0}")]
    Parameter(String),
    /// A sample the lattice cannot hold or a protocol cannot measure: no fluid, no path between
    /// the driven faces, no solid, shapes that differ, more nodes than the indices address.
    #[error("{0}")]
    Geometry(String),
    /// The run left the method's range while stepping (NaN, Mach above the limit, a drop that
    /// spread away).
    #[error("{0}")]
    Diverged(String),
    /// A checkpoint that cannot be read, or that another run wrote.
    #[error("{}: {why}", path.display())]
    Checkpoint { path: PathBuf, why: String },
    /// A file that could not be read or written.
    #[error(transparent)]
    Io(#[from] rockvox_io::Error),
}

/// The lattice crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `return Err(Error::$kind(format!(...)))`.
macro_rules! fail {
    ($kind:ident, $($arg:tt)*) => {
        return Err($crate::error::Error::$kind(format!($($arg)*)))
    };
}
pub(crate) use fail;

/// A name or number that does not parse, as the `FromStr` impls report it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ParseError(pub(crate) String);
