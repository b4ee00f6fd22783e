//! The error type of both optimisers.

use thiserror::Error;

/// Why an optimiser refused to start.
///
/// Once a run has started it never fails: non-finite values at trial points make the
/// line search back off, and the best point seen so far is always returned.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum OptimError {
    /// The start point has no coordinates.
    #[error("the start point x0 is empty: there is nothing to optimise")]
    EmptyStart,
    /// A coordinate of the start point is NaN or infinite.
    #[error("the start point x0[{index}] = {value} is not finite")]
    NonFiniteStart {
        /// Index of the offending coordinate.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The objective returned a non-finite value at the start point.
    #[error("the objective is not finite at the start point: f(x0) = {value}")]
    NonFiniteValueAtStart {
        /// The value returned.
        value: f64,
    },
    /// The objective returned a non-finite gradient component at the start point.
    #[error("the gradient is not finite at the start point: df/dx[{index}] = {value}")]
    NonFiniteGradientAtStart {
        /// Index of the offending component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An option is out of its allowed range.
    #[error("invalid option {name} = {value}: {expected}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
}
