//! Covariance functions for Gaussian processes, with exact gradients.
#![warn(missing_docs)]

mod error;
mod kernel;

pub use error::KernelError;
pub use kernel::Kernel;
