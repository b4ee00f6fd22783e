//! Gaussian process latent variable model (Lawrence 2003) with exact gradients.
#![warn(missing_docs)]

mod error;
pub mod gaussian;

pub use error::{GaussianError, GplvmError};
pub use gaussian::{GaussianEval, GaussianTerm};
