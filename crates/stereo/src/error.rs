//! Errors of the stereo crate: every one names the file and, where there is one, the line and the field.

use std::path::{Path, PathBuf};

/// A failure reading, checking or writing stereo input and output.
#[derive(Debug, thiserror::Error)]
pub enum StereoError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A field on a line of a text file (calibration, poses, PFM header) is wrong.
    #[error("{path}:{line}: field `{field}`: {message}")]
    Field {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    /// A whole file is wrong (bad PNG, truncated PFM, mismatched images).
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    /// The matching parameters do not fit the images.
    #[error("{0}")]
    Params(String),
}

impl StereoError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        StereoError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn field(path: &Path, line: usize, field: &str, message: impl Into<String>) -> Self {
        StereoError::Field {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        StereoError::File {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, StereoError>;
