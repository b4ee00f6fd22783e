//! Gaussian process dynamical model (Wang, Fleet, Hertzmann 2008) with exact gradients.
#![warn(missing_docs)]

pub mod dynamics;
mod error;
pub mod generate;
pub mod lagged;
pub mod model;
pub mod save;
mod sequences;
pub mod synthetic;

pub use error::GpdmError;
pub use model::{DynamicsWeight, Gpdm, GpdmObjective, GpdmParts, GpdmSettings};
pub use sequences::Sequences;
