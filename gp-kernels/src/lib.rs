//! Covariance functions for Gaussian processes, with exact gradients.
//!
//! A [`Kernel`] maps inputs given as the rows of a faer matrix X (N×D) to a Gram matrix
//! K_ij = k(x_i, x_j), a cross matrix between two input sets, or the diagonal. Its
//! hyperparameters θ form one flat vector in an unconstrained space (logarithms of variances,
//! length-scales and factors), with a name and a "fixed" mark for each. Back-propagation takes
//! dL/dK of any scalar L and adds dL/dθ = Σ_ij (dL/dK_ij) ∂K_ij/∂θ and
//! dL/dX = Σ_ij (dL/dK_ij) ∂K_ij/∂X to caller-provided buffers, so a model's gradient costs
//! one pass over K once dL/dK is known (for the GP negative log likelihood of D output
//! columns Y, L = D/2 ln|K| + ½ tr(K⁻¹YYᵀ), it is dL/dK = ½(D K⁻¹ − K⁻¹YYᵀK⁻¹)).
//!
//! Base kernels ([`Rbf`] isotropic/ARD, [`Linear`] with ARD variances, [`Bias`], [`White`],
//! [`Matern32`], [`Matern52`]) and combinators ([`Sum`], [`Product`], [`Scale`] by a learnable
//! or fixed factor, [`OnColumns`]) compose to any depth in [`AnyKernel`], which is also the
//! serde type of a saved model. Errors are typed ([`KernelError`]) and name the kernel.
//!
//! ```
//! use faer::Mat;
//! use gp_kernels::{AnyKernel, Kernel, KernelError};
//!
//! // k = σ² exp(−|x − x'|²/2ℓ²) + v xᵀx' + σ²_n δ, the GPDM's dynamics kernel.
//! let mut k = AnyKernel::rbf(1.0, 0.5) + AnyKernel::linear(0.1) + AnyKernel::white(1e-2);
//! assert_eq!(k.param_names()[1], "sum[0].rbf.lengthscale");
//! k.set_fixed(3, true)?; // hold the noise still while learning
//!
//! let x = Mat::from_fn(5, 2, |i, j| (i as f64 * 0.7 + j as f64).sin());
//! let kk = k.gram(x.as_ref())?;
//! let rbf_01 = (-(0..2).map(|j| (x[(0, j)] - x[(1, j)]).powi(2)).sum::<f64>() / 0.5).exp();
//! let lin_01 = 0.1 * (x[(0, 0)] * x[(1, 0)] + x[(0, 1)] * x[(1, 1)]);
//! assert!((kk[(0, 1)] - rbf_01 - lin_01).abs() < 1e-14);
//! assert!((kk[(2, 2)] - 1.0 - 0.1 * (x[(2, 0)].powi(2) + x[(2, 1)].powi(2)) - 1e-2).abs() < 1e-14);
//!
//! // L = Σ K_ij: dL/dK is all ones; dL/d ln σ²_n = σ²_n · N (the white term's trace).
//! let ones = Mat::<f64>::from_fn(5, 5, |_, _| 1.0);
//! let mut dtheta = vec![0.0; k.n_params()];
//! let mut dx = Mat::zeros(5, 2);
//! k.backprop_gram(x.as_ref(), ones.as_ref(), &mut dtheta, dx.as_mut())?;
//! assert!((dtheta[3] - 1e-2 * 5.0).abs() < 1e-14);
//!
//! // Inputs narrower than a kernel reads are a typed error, not a panic.
//! let on_col_3 = AnyKernel::on_columns(vec![3], AnyKernel::bias(1.0))?;
//! assert!(matches!(on_col_3.gram(x.as_ref()), Err(KernelError::InputDim { .. })));
//! # Ok::<(), KernelError>(())
//! ```
#![warn(missing_docs)]

mod any;
mod boxed;
mod constant;
mod custom;
mod error;
mod eval;
mod exp;
mod kernel;
mod linear;
mod on_columns;
mod pairs;
mod product;
mod scale;
mod simd;
mod stationary;
mod sum;
pub mod testing;

pub use any::AnyKernel;
pub use boxed::BoxedKernel;
pub use constant::{Bias, Constant, EveryPair, SameEvaluation, White};
pub use custom::{Custom, CustomKernel};
pub use error::KernelError;
pub use kernel::Kernel;
pub use linear::Linear;
pub use on_columns::OnColumns;
pub use product::Product;
pub use scale::Scale;
/// Not part of the supported API: the models of this workspace (gplvm) call it after their
/// own faer products. Every public [`Kernel`] method already calls it, so a user of the
/// kernels never needs to (see `simd.rs` for the measurement behind it).
#[doc(hidden)]
pub use simd::clear_upper_simd_state;
pub use stationary::{
    Matern32, Matern32Profile, Matern52, Matern52Profile, Profile, Rbf, RbfProfile, Stationary,
};
pub use sum::Sum;
