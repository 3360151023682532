//! The one error type of the DEM crate.

/// What went wrong in building or running a pack. The message names the value and what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting or input that is not physical or not defined (a negative radius, damping ≥ 1, an
    /// unknown material or mesh, a material index that does not exist).
    #[error("{0}")]
    Parameter(String),
    /// A pack too large for the engine's tables or too crowded for its box (too many grains, a
    /// box narrower than a grain, a placement grid past its size limit, grains that would not fit).
    #[error("{0}")]
    Capacity(String),
    /// A target the dynamics did not reach in the steps allowed (a pressure, a state of rest).
    #[error("{0}")]
    NotReached(String),
}

/// The DEM crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `return Err(Error::$kind(format!(...)))`.
macro_rules! fail {
    ($kind:ident, $($arg:tt)*) => {
        return Err($crate::error::Error::$kind(format!($($arg)*)))
    };
}
pub(crate) use fail;
