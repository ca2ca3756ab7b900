//! The error type of every reader and writer in this crate.

use std::path::PathBuf;

/// A problem with a scenario file. Every variant names the file, and where it
/// applies the line (1-based, counting the CSV header as line 1) and the field.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A required column is absent from a CSV header.
    #[error("{path}: line 1: missing column `{column}`")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column that is required.
        column: String,
    },
    /// A value in a file is malformed or out of range.
    #[error("{path}: line {line}: field `{field}`: {message}")]
    Field {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the format has no lines, as in JSON without position).
        line: usize,
        /// The field or column.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A file is malformed as a whole (bad JSON, bad CSV framing, bad image).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}
