//! Coupled Gaussian process dynamical models (CGPDM) with product-of-experts kernels
//! (Velychko, Endres, Taubert, Giese, ICANN 2014).
#![warn(missing_docs)]

mod config;
mod coupling;
mod error;
mod fit;
mod init;
pub mod layout;
mod model;
mod modulate;
mod objective;
pub mod poe;
pub mod predict;
pub mod rollout;
pub mod save;
pub mod toy;

pub use config::{
    CgpdmConfig, DynamicsKernels, PartSpec, Priors, default_dynamics_kernel,
    default_observation_kernel,
};
pub use coupling::Couplings;
pub use error::CgpdmError;
pub use fit::{FitOptions, FitReport};
pub use layout::{Layout, Learn};
pub use model::{Cgpdm, Part};
pub use modulate::CouplingPreset;
pub use objective::CgpdmObjective;
pub use rollout::{InitialState, Rollout};
pub use save::{SavedCgpdm, SavedPart};
