//! One error type for every reader and writer: it always names the file (when there is one) and,
//! where we can tell, what the user should do about it.

use std::fmt;
use std::path::{Path, PathBuf};

/// An I/O or format error, naming the file it concerns.
#[derive(Debug)]
pub struct Error {
    pub path: Option<PathBuf>,
    pub message: String,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn new(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error { path: Some(path.as_ref().to_path_buf()), message: message.into() }
    }
    /// An error that concerns no particular file (a bad option value, say).
    pub fn msg(message: impl Into<String>) -> Self {
        Error { path: None, message: message.into() }
    }
    /// Attach a path to an error that had none.
    pub fn at(mut self, path: impl AsRef<Path>) -> Self {
        if self.path.is_none() {
            self.path = Some(path.as_ref().to_path_buf());
        }
        self
    }
    pub fn io(path: impl AsRef<Path>, e: std::io::Error) -> Self {
        let hint = match e.kind() {
            std::io::ErrorKind::NotFound => " (check the path)",
            std::io::ErrorKind::PermissionDenied => " (check the file permissions)",
            std::io::ErrorKind::UnexpectedEof => " (the file is truncated)",
            _ => "",
        };
        Error::new(path, format!("{e}{hint}"))
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}: {}", p.display(), self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for Error {}

/// A value a user wrote (an option, a label map, a length with its unit) that does not parse;
/// the message names the value and the forms that are accepted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParseError(pub String);

impl From<ParseError> for Error {
    fn from(e: ParseError) -> Self {
        Error::msg(e.0)
    }
}
