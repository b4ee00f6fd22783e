//! Typed errors of the GPDM.

use gp_kernels::KernelError;
use gplvm::{GaussianError, GplvmError};
use thiserror::Error;

/// What went wrong in the GPDM: bad sequences, bad data, a failed term, a bad saved model.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GpdmError {
    /// Dynamics order other than 1 or 2.
    #[error("dynamics order {order} is not supported (use 1 or 2)")]
    BadOrder {
        /// The order asked for.
        order: usize,
    },
    /// A sequence with fewer than order + 1 frames (it would give no dynamics pair).
    #[error("sequence {index} has {length} frames, but order {order} needs at least {}", order + 1)]
    SequenceTooShort {
        /// Index of the sequence.
        index: usize,
        /// Its length.
        length: usize,
        /// The dynamics order.
        order: usize,
    },
    /// Sequence lengths that do not add up to the number of frames.
    #[error("sequence lengths add up to {sum}, but the data has {n} frames")]
    LengthsMismatch {
        /// Sum of the lengths.
        sum: usize,
        /// Number of frames N.
        n: usize,
    },
    /// No sequence at all.
    #[error("no sequences given")]
    NoSequences,
    /// An error of the observation model (GPLVM part).
    #[error(transparent)]
    Gplvm(#[from] GplvmError),
    /// An error of the Gaussian dynamics term.
    #[error("dynamics term: {0}")]
    Gaussian(#[from] GaussianError),
    /// An error of the dynamics kernel.
    #[error("dynamics kernel: {0}")]
    Kernel(#[from] KernelError),
    /// A setting outside its range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A matrix or slice of the wrong shape.
    #[error("{what} is {got_rows}x{got_cols}, expected {rows}x{cols}")]
    Shape {
        /// Which argument.
        what: &'static str,
        /// Expected rows.
        rows: usize,
        /// Expected columns.
        cols: usize,
        /// Rows given.
        got_rows: usize,
        /// Columns given.
        got_cols: usize,
    },
    /// A saved model that cannot be read or whose contents disagree.
    #[error("bad saved model: {0}")]
    BadSavedModel(String),
    /// A file could not be read or written (path and reason).
    #[error("i/o: {0}")]
    Io(String),
    /// A saved model of an unknown format version.
    #[error("saved model has format version {found}, this library reads versions 1 to {supported}")]
    UnknownFormatVersion {
        /// Version in the file.
        found: u32,
        /// The newest version this library reads.
        supported: u32,
    },
}
