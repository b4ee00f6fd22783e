//! Typed errors of the Gaussian term and of the GPLVM model.

use gp_kernels::KernelError;
use thiserror::Error;

/// What went wrong in [`crate::gaussian::GaussianTerm`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GaussianError {
    /// K stayed not positive definite after the whole jitter schedule.
    #[error(
        "the {n}x{n} covariance matrix is not positive definite, even with jitter {max_jitter:e} added to its diagonal"
    )]
    NotPositiveDefinite {
        /// Size of K.
        n: usize,
        /// The largest jitter tried.
        max_jitter: f64,
    },
    /// A NaN or infinite entry in an input.
    #[error("{what} has a non-finite entry at ({row}, {col})")]
    NonFinite {
        /// Which input (`"K"`, `"Y"`, `"w"`).
        what: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// A per-column scale w_d that is not positive.
    #[error("scale w[{index}] = {value} is not positive")]
    NonPositiveScale {
        /// Index of the scale.
        index: usize,
        /// Its value.
        value: f64,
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
    /// A prediction or solve was asked for before any successful factorisation.
    #[error("no covariance matrix has been factorised yet")]
    NotFactored,
}

/// What went wrong in the GPLVM model, its observation term or its predictor.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GplvmError {
    /// The Gaussian term failed (not positive definite, bad shape...).
    #[error(transparent)]
    Gaussian(#[from] GaussianError),
    /// A kernel failed (bad parameters, wrong input width...).
    #[error(transparent)]
    Kernel(#[from] KernelError),
    /// The optimiser refused the start point.
    #[error("optimiser: {0}")]
    Optim(#[from] gp_optim::OptimError),
    /// A data matrix with a NaN or infinite entry.
    #[error("{what} has a non-finite entry at row {row}, column {col}")]
    NonFiniteData {
        /// Which matrix.
        what: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// Latent dimension 0 or larger than the data dimension.
    #[error("latent dimension q = {q} must be in 1..={d} (the data dimension)")]
    LatentDim {
        /// Requested latent dimension.
        q: usize,
        /// Data dimension D.
        d: usize,
    },
    /// Too few observations to fit a model.
    #[error("{n} observations are too few (need at least {min})")]
    TooFewPoints {
        /// Observations given.
        n: usize,
        /// Minimum needed.
        min: usize,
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
    /// A setting outside its allowed range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
}

/// Checks that every entry of `m` is finite.
pub(crate) fn check_finite(what: &'static str, m: faer::MatRef<'_, f64>) -> Result<(), GplvmError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(GplvmError::NonFiniteData {
                    what,
                    row: i,
                    col: j,
                });
            }
        }
    }
    Ok(())
}

/// Checks the shape of a matrix argument.
pub(crate) fn check_shape(
    what: &'static str,
    m: (usize, usize),
    rows: usize,
    cols: usize,
) -> Result<(), GplvmError> {
    if m != (rows, cols) {
        return Err(GplvmError::Shape {
            what,
            rows,
            cols,
            got_rows: m.0,
            got_cols: m.1,
        });
    }
    Ok(())
}
