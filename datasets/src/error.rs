//! Errors of the readers and writers: each names the file, and where it applies the line
//! (1-based, blank lines counted), the field and what was expected. Values quoted back are cut
//! to [`crate::text::EXCERPT_CHARS`] characters.
//!
//! Every message is complete in itself: an I/O error's message includes the operating system's
//! words, and [`std::error::Error::source`] is `None`, so that printing the chain of causes
//! (`{:#}` of `anyhow`) does not say them twice.

use crate::text::{bounded, excerpt_str};
use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong reading or writing data files.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be opened, read or written.
    #[error("{path}: {error}", path = path.display())]
    Io {
        path: PathBuf,
        /// The operating system's error (in the message; not a `source`, see the module docs).
        error: std::io::Error,
    },
    /// A required column is absent from the header.
    #[error(
        "{path}:{line}: missing required column `{column}` in the header{found}",
        path = path.display(),
        found = Found(found, *header_len)
    )]
    MissingColumn {
        path: PathBuf,
        /// The header's line.
        line: u64,
        column: String,
        /// The header's first columns (at most 30, each cut), to show what the file has.
        found: Vec<String>,
        /// How many columns the header has.
        header_len: usize,
    },
    /// A value could not be parsed.
    #[error(
        "{path}:{line}: column `{column}`: cannot parse {value:?}: {reason}",
        path = path.display(),
        value = bounded(value)
    )]
    Parse {
        path: PathBuf,
        line: u64,
        column: String,
        value: String,
        /// What was expected.
        reason: String,
    },
    /// The file has no header or no data rows.
    #[error("{path}: empty file ({what})", path = path.display())]
    Empty { path: PathBuf, what: String },
    /// The file is well-formed but its content is inconsistent (with itself or a sibling file),
    /// or it is not the kind of file expected.
    #[error("{path}: {message}", path = path.display())]
    Inconsistent { path: PathBuf, message: String },
    /// A parameter of the extraction is out of range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter { name: String, message: String },
    /// A malformed row (wrong number of fields, bad quoting, bad encoding).
    #[error("{path}:{line}: {message}", path = path.display())]
    Record {
        path: PathBuf,
        line: u64,
        message: String,
    },
}

/// The most header columns a [`DataError::MissingColumn`] keeps.
const FOUND_MAX: usize = 30;

/// The header's columns in a [`DataError::MissingColumn`] message, and their number.
struct Found<'a>(&'a [String], usize);

impl fmt::Display for Found<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return Ok(());
        }
        f.write_str(" (the header has ")?;
        for (i, c) in self.0.iter().take(FOUND_MAX).enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{:?}", bounded(c))?;
        }
        let shown = self.0.len().min(FOUND_MAX);
        if self.1 > shown {
            write!(f, " and {} more", self.1 - shown)?;
        }
        f.write_str(")")
    }
}

impl DataError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        DataError::Io {
            path: path.into(),
            error,
        }
    }

    /// A missing column of the header at `line` of `path`, which has the columns `header`.
    pub fn missing_column(
        path: impl Into<PathBuf>,
        line: u64,
        column: &str,
        header: &[String],
    ) -> Self {
        DataError::MissingColumn {
            path: path.into(),
            line,
            column: column.to_string(),
            found: header
                .iter()
                .take(FOUND_MAX)
                .map(|h| excerpt_str(h))
                .collect(),
            header_len: header.len(),
        }
    }

    /// The file the error is about, if any.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            DataError::Io { path, .. }
            | DataError::MissingColumn { path, .. }
            | DataError::Parse { path, .. }
            | DataError::Empty { path, .. }
            | DataError::Inconsistent { path, .. }
            | DataError::Record { path, .. } => Some(path),
            DataError::InvalidParameter { .. } => None,
        }
    }

    /// The line the error is about, if any.
    pub fn line(&self) -> Option<u64> {
        match self {
            DataError::MissingColumn { line, .. }
            | DataError::Parse { line, .. }
            | DataError::Record { line, .. } => Some(*line),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_error_is_said_once() {
        let e = std::fs::File::open("/nonexistent/w.csv").unwrap_err();
        let err = DataError::io("/nonexistent/w.csv", e);
        let msg = err.to_string();
        assert!(
            msg.starts_with("/nonexistent/w.csv: ") && msg.contains("os error 2"),
            "{msg}"
        );
        assert_eq!(msg.matches("os error 2").count(), 1, "{msg}");
        assert!(std::error::Error::source(&err).is_none());
    }

    #[test]
    fn long_values_and_headers_are_cut() {
        let err = DataError::Parse {
            path: "f.csv".into(),
            line: 3,
            column: "x".into(),
            value: "y".repeat(10_000),
            reason: "expected a number".into(),
        };
        let msg = err.to_string();
        assert!(msg.len() < 200 && msg.contains("… (10000 bytes)"), "{msg}");
        let header: Vec<String> = (0..100).map(|i| format!("c{i}")).collect();
        let msg = DataError::missing_column("f.csv", 1, "Vehicle_ID", &header).to_string();
        assert!(
            msg.starts_with("f.csv:1: missing required column `Vehicle_ID`")
                && msg.contains("\"c0\", \"c1\"")
                && msg.contains("and 70 more"),
            "{msg}"
        );
    }
}
