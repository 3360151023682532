//! The library's one error type. The binary wraps it in `anyhow` to print it; library callers
//! match on it.
//!
//! Every message names the value and what to change, so it can be printed as it is. Errors from
//! the engine crates keep their own types inside ([`Error::Lbm`], [`Error::Dem`], [`Error::Io`]).

/// What went wrong in an analysis, a generator, a scene or a pack.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written, or its contents are not what they claim.
    #[error(transparent)]
    Io(#[from] rockvox_io::Error),
    /// A value a user wrote does not parse.
    #[error(transparent)]
    Parse(#[from] rockvox_io::ParseError),
    /// The lattice Boltzmann engine refused the sample or a setting, or the run diverged.
    #[error(transparent)]
    Lbm(#[from] rockvox_lbm::Error),
    /// The DEM engine refused a setting, or a pack did not reach its target.
    #[error(transparent)]
    Dem(#[from] rockvox_dem::Error),
    /// An input or setting this analysis cannot use (an empty volume, a missing stage, a range
    /// that is not ascending).
    #[error("{0}")]
    Invalid(String),
    /// An error inside a named part of a run (a scene stage, an option, a file), kept whole.
    /// The field is not a `source` so that a printed chain does not repeat the inner message.
    #[error("{what}: {inner}")]
    In { what: String, inner: Box<Error> },
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The same error, said to come from `what` (a stage, an option).
    pub fn within(self, what: impl Into<String>) -> Error {
        Error::In { what: what.into(), inner: Box::new(self) }
    }
    /// A file-system error on `path`, naming the path and, where it can tell, the fix.
    pub fn file(path: impl AsRef<std::path::Path>, e: std::io::Error) -> Error {
        Error::Io(rockvox_io::Error::io(path, e))
    }
}

impl From<serde_json::Error> for Error {
    fn from(e: serde_json::Error) -> Self {
        Error::Invalid(format!("JSON: {e}"))
    }
}

/// Say which part of a run an error came from: `.within("stage 'rev'")`.
pub trait Within<T> {
    fn within(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<Error>> Within<T> for std::result::Result<T, E> {
    fn within(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| e.into().within(what()))
    }
}

/// `return Err(Error::Invalid(format!(...)))`.
macro_rules! fail {
    ($($arg:tt)*) => {
        return Err($crate::error::Error::Invalid(format!($($arg)*)))
    };
}
pub(crate) use fail;

impl From<rockvox_morphology::drainage::ParseFaceError> for Error {
    fn from(e: rockvox_morphology::drainage::ParseFaceError) -> Self {
        Error::Parse(rockvox_io::ParseError(e.to_string()))
    }
}

impl From<toml::de::Error> for Error {
    fn from(e: toml::de::Error) -> Self {
        // toml's message spans several lines (a caret under the offending key); keep it whole.
        Error::Invalid(e.to_string())
    }
}
