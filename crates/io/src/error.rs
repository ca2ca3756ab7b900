//! The error type of every reader and writer in this crate.

use std::path::{Path, PathBuf};

/// A problem with a scenario file. Every variant names the file, and where it
/// applies the line (1-based, counting the CSV header as line 1) and the field.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened, read or written.
    #[error("{}: {source}", .path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A required column is absent from a CSV header.
    #[error("{}: line 1: missing column `{column}`", .path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column that is required.
        column: String,
    },
    /// A value in a file is malformed or out of range.
    #[error("{}", field_message(.path, *.line, .field, .message))]
    Field {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the position is unknown; the message then omits it).
        line: usize,
        /// The field or column.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A file is malformed as a whole (bad JSON, bad CSV framing, bad image).
    #[error("{}: {message}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An image whose size differs from `camera.json`.
    #[error("{}: image is {width}x{height} pixels but {} says {expected_width}x{expected_height}",
            .path.display(), .camera.display())]
    ImageSize {
        /// The image file.
        path: PathBuf,
        /// The camera file it was checked against.
        camera: PathBuf,
        /// Actual width.
        width: u32,
        /// Actual height.
        height: u32,
        /// Width from the camera file.
        expected_width: u32,
        /// Height from the camera file.
        expected_height: u32,
    },
    /// An image larger than the decoded-size limit (checked before decoding).
    #[error("{}: image is {width}x{height} pixels ({}), over the decoded-size limit of {} \
             (`run.max_image_megapixels`)", .path.display(), megapixels(u64::from(*.width) * u64::from(*.height)),
             megapixels(*.max_pixels))]
    ImageTooLarge {
        /// The image file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The limit, in pixels.
        max_pixels: u64,
    },
}

fn megapixels(pixels: u64) -> String {
    if pixels >= 100_000 {
        format!("{:.1} Mpx", pixels as f64 / 1e6)
    } else {
        format!("{pixels} px")
    }
}

/// Longest value echoed in a message, in characters; longer ones are cut
/// and end in `…`.
pub const MAX_ECHO_CHARS: usize = 80;

/// `s` as echoed in a message: at most [`MAX_ECHO_CHARS`] characters.
pub(crate) fn clip(s: &str) -> std::borrow::Cow<'_, str> {
    match s.char_indices().nth(MAX_ECHO_CHARS) {
        None => s.into(),
        Some((at, _)) => format!("{}…", &s[..at]).into(),
    }
}

fn field_message(path: &Path, line: usize, field: &str, message: &str) -> String {
    if line == 0 {
        format!("{}: field `{field}`: {message}", path.display())
    } else {
        format!(
            "{}: line {line}: field `{field}`: {message}",
            path.display()
        )
    }
}

impl IoError {
    /// Shorthand for a [`IoError::Field`].
    pub fn field(
        path: &Path,
        line: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> IoError {
        IoError::Field {
            path: path.to_path_buf(),
            line,
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for a [`IoError::Format`].
    pub fn format(path: &Path, message: impl Into<String>) -> IoError {
        IoError::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// Shorthand for a [`IoError::File`].
    pub fn file(path: &Path, source: std::io::Error) -> IoError {
        IoError::File {
            path: path.to_path_buf(),
            source,
        }
    }
}
