//! Errors of the BVH reader.

/// An error reading a BVH file: where (1-based line and column) and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhError {
    /// A token other than the one the grammar requires here.
    #[error("line {line}, column {column}: expected {expected}, found {found}")]
    Unexpected {
        /// 1-based line.
        line: usize,
        /// 1-based column (bytes).
        column: usize,
        /// What the grammar requires at this place.
        expected: String,
        /// What the file has there (`end of file` at the end).
        found: String,
    },
    /// A well-formed but invalid value (bad number, frame count mismatch, duplicate channel…).
    #[error("line {line}, column {column}: {message}")]
    Invalid {
        /// 1-based line.
        line: usize,
        /// 1-based column (bytes).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read.
    #[error("cannot read `{path}`: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
}
