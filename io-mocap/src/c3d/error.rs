//! The error type of the C3D reader and writer.

use thiserror::Error;

/// What went wrong while reading or writing a C3D file, and at which byte offset.
///
/// Every variant that comes from reading names the byte offset (from the start of the file)
/// where the problem was found, so a broken file can be inspected with a hex viewer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum C3dError {
    /// The file ends before a field that the header or the parameters say must be there.
    #[error(
        "truncated file: {what} needs {needed} bytes at byte offset {offset}, but only {available} remain"
    )]
    Truncated {
        /// The field that could not be read.
        what: String,
        /// Byte offset where the field starts.
        offset: usize,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left in the file from `offset`.
        available: usize,
    },
    /// The processor-type byte of the parameter header is not 84 (Intel), 85 (DEC) or 86 (MIPS).
    #[error(
        "unknown processor type {value} at byte offset {offset} (expected 84 Intel, 85 DEC or 86 MIPS)"
    )]
    UnknownProcessor {
        /// The byte found.
        value: u8,
        /// Byte offset of the processor byte.
        offset: usize,
    },
    /// A field holds a value that is impossible for a valid file.
    #[error("invalid {what} at byte offset {offset}: {reason}")]
    Invalid {
        /// The field.
        what: String,
        /// Byte offset of the field (of the parameter record for parameter values).
        offset: usize,
        /// Why the value is rejected.
        reason: String,
    },
    /// A floating-point value in the data section is NaN or infinite.
    #[error("non-finite {what} value at byte offset {offset}")]
    NonFinite {
        /// Which kind of sample (point coordinate, residual, analog).
        what: &'static str,
        /// Byte offset of the value.
        offset: usize,
    },
    /// A requested label (point or analog channel) is not in the file.
    #[error("no {kind} labelled {label:?} in the file")]
    MissingLabel {
        /// "point" or "analog channel".
        kind: &'static str,
        /// The label asked for.
        label: String,
    },
    /// The in-memory recording cannot be written in the requested format.
    #[error("cannot write C3D: {0}")]
    Write(String),
    /// Reading the file from disk failed.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The operating-system message.
        message: String,
    },
}

/// Shorthand for results of this module.
pub type Result<T> = std::result::Result<T, C3dError>;

/// Most bytes of a raw name or string shown in a message.
const SHOWN_BYTES: usize = 40;
/// Most dimensions listed in a message.
const SHOWN_DIMS: usize = 6;

/// Raw bytes from a file for a message: ASCII escapes for control and non-ASCII bytes
/// (`\x1b`, `\xff`), in backquotes, shortened to [`SHOWN_BYTES`] bytes with `…`.
pub(crate) fn shown_bytes(bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(SHOWN_BYTES)];
    let more = if bytes.len() > SHOWN_BYTES { "…" } else { "" };
    format!("`{}{more}`", head.escape_ascii())
}

/// A dimension list for a message: `[2, 255]`, or for long lists the first entries and the
/// count, `[255, 255, 255, 255, 255, 255, … (255 dimensions)]`.
pub(crate) fn shown_dims(dims: &[u8]) -> String {
    let head: Vec<String> = dims
        .iter()
        .take(SHOWN_DIMS)
        .map(|d| d.to_string())
        .collect();
    if dims.len() > SHOWN_DIMS {
        format!("[{}, … ({} dimensions)]", head.join(", "), dims.len())
    } else {
        format!("[{}]", head.join(", "))
    }
}
