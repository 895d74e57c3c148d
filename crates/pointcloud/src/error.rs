//! Reader errors: each names the file and what is wrong with it.

use std::path::PathBuf;

pub type Result<T> = std::result::Result<T, Error>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(
        "{path}: unknown point-cloud format (extension {ext:?}); expected .las, .laz, .ply, .e57, .xyz, .pts or .txt"
    )]
    UnknownFormat { path: PathBuf, ext: String },
    #[error("{path}: bad header: {problem}")]
    Header { path: PathBuf, problem: String },
    #[error("{path}: line {line}: {problem}")]
    Line { path: PathBuf, line: u64, problem: String },
    #[error("{path}: truncated: header declares {declared} points but the data ends after {read}")]
    Truncated { path: PathBuf, declared: u64, read: u64 },
    #[error("{path}: {problem}")]
    Format { path: PathBuf, problem: String },
}

impl Error {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn header(path: &std::path::Path, problem: impl Into<String>) -> Self {
        Error::Header {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }
    pub(crate) fn format(path: &std::path::Path, problem: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }
    pub(crate) fn line(path: &std::path::Path, line: u64, problem: impl Into<String>) -> Self {
        Error::Line {
            path: path.to_path_buf(),
            line,
            problem: problem.into(),
        }
    }
}
