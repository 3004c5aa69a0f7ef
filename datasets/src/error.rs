//! Errors of the readers and writers: each names the file, and where it applies the line
//! (1-based, the header is line 1) and the field.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing data files.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A required column is absent from the header.
    #[error("{path}: missing required column `{column}`")]
    MissingColumn { path: PathBuf, column: String },
    /// A value could not be parsed.
    #[error("{path}:{line}: column `{column}`: cannot parse {value:?}: {reason}")]
    Parse {
        path: PathBuf,
        line: u64,
        column: String,
        value: String,
        reason: String,
    },
    /// The file has no header or no data rows.
    #[error("{path}: empty file ({what})")]
    Empty { path: PathBuf, what: String },
    /// The file is well-formed but its content is inconsistent (with itself or a sibling file).
    #[error("{path}: {message}")]
    Inconsistent { path: PathBuf, message: String },
    /// A parameter of the extraction is out of range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter { name: String, message: String },
    /// A malformed CSV record (wrong number of fields, bad quoting, bad UTF-8).
    #[error("{path}:{line}: {message}")]
    Record {
        path: PathBuf,
        line: u64,
        message: String,
    },
}

impl DataError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DataError::Io {
            path: path.into(),
            source,
        }
    }
}
