//! Covariance functions for Gaussian processes, with exact gradients.
#![warn(missing_docs)]

mod any;
mod bias;
mod error;
mod eval;
mod kernel;
mod linear;
mod on_columns;
mod product;
mod scale;
mod stationary;
mod sum;
mod white;

pub use any::AnyKernel;
pub use bias::Bias;
pub use error::KernelError;
pub use kernel::Kernel;
pub use linear::Linear;
pub use on_columns::OnColumns;
pub use product::Product;
pub use scale::Scale;
pub use stationary::{
    Matern32, Matern32Profile, Matern52, Matern52Profile, Profile, Rbf, RbfProfile, Stationary,
};
pub use sum::Sum;
pub use white::White;
