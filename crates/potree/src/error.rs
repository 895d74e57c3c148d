//! Errors of the converter and the reader: each names the point, chunk or file at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("input chunk {chunk}: {message}")]
    Input { chunk: u64, message: String },
    #[error("point {index}: coordinate {axis} is not finite ({value})")]
    NonFinite { index: u64, axis: char, value: f64 },
    #[error("point {index} at {position:?} lies outside the given bounds {min:?}..{max:?}")]
    OutsideBounds {
        index: u64,
        position: [f64; 3],
        min: [f64; 3],
        max: [f64; 3],
    },
    #[error("bounds: min {min:?} is not below max {max:?} on every axis, or is not finite")]
    BadBounds { min: [f64; 3], max: [f64; 3] },
    #[error("the input holds no points")]
    Empty,
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", path.display())]
    Format { path: PathBuf, message: String },
}

impl Error {
    /// Wraps an I/O error with the file it concerns.
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
        move |source| Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
