//! Errors of kernel evaluation and parameter handling.

use thiserror::Error;

/// What went wrong in a kernel: always names the kernel and what it expected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KernelError {
    /// The input matrix has fewer columns than the kernel reads.
    #[error("kernel `{kernel}`: input has {got} columns, but the kernel reads {expected}")]
    InputDim {
        /// Kernel name.
        kernel: &'static str,
        /// Columns the kernel needs.
        expected: usize,
        /// Columns the input has.
        got: usize,
    },
    /// A hyperparameter slice of the wrong length.
    #[error("kernel `{kernel}`: expected {expected} hyperparameters, got {got}")]
    ParamLength {
        /// Kernel name.
        kernel: &'static str,
        /// Number of hyperparameters the kernel has.
        expected: usize,
        /// Length of the slice given.
        got: usize,
    },
    /// A hyperparameter that is NaN or infinite.
    #[error("kernel `{kernel}`: hyperparameter `{name}` is not finite ({value})")]
    NonFiniteParam {
        /// Kernel name.
        kernel: &'static str,
        /// Parameter name.
        name: String,
        /// The offending value.
        value: f64,
    },
    /// An output or gradient buffer of the wrong shape.
    #[error("kernel `{kernel}`: {what} is {got_rows}x{got_cols}, expected {rows}x{cols}")]
    Shape {
        /// Kernel name.
        kernel: &'static str,
        /// Which buffer.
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
    /// A construction argument that makes no kernel (empty column list, non-positive variance...).
    #[error("kernel `{kernel}`: {reason}")]
    Invalid {
        /// Kernel name.
        kernel: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An input value that is NaN or infinite.
    #[error("kernel `{kernel}`: input {what} has a non-finite value at row {row}, column {col}")]
    NonFiniteInput {
        /// Kernel name.
        kernel: &'static str,
        /// Which input (`"x"`, `"a"` or `"b"`).
        what: &'static str,
        /// Row of the value.
        row: usize,
        /// Column of the value.
        col: usize,
    },
    /// A flat parameter index past the end of the parameter vector.
    #[error("kernel `{kernel}`: parameter index {index} out of range (the kernel has {n_params})")]
    ParamIndex {
        /// Kernel name.
        kernel: &'static str,
        /// The index given.
        index: usize,
        /// Number of hyperparameters.
        n_params: usize,
    },
}
