//! Gaussian process dynamical model (Wang, Fleet, Hertzmann 2008) with exact gradients.
#![warn(missing_docs)]

mod error;
pub mod lagged;
mod sequences;

pub use error::GpdmError;
pub use sequences::Sequences;
