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
//! serde type of a saved model. Every one of them is a [`Kernel`] of its own. Errors are typed
//! ([`KernelError`]) and name the kernel. Kernels the crate lacks can be added by users
//! ([`CustomKernel`], a new [`Profile`]; see [Adding a kernel](#adding-a-kernel)) and
//! checked with the crate's own tests ([`testing`]).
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
//!
//! # Adding a kernel
//!
//! A covariance function the crate lacks is a [`CustomKernel`]: its name and hyperparameters,
//! the values of a cross matrix and their back-propagation (the Gram matrix, the diagonal,
//! fixed marks and every check are derived). [`AnyKernel::custom`] puts it into a tree next
//! to the built-in kernels, and with it into every model that takes an `AnyKernel`; such a
//! model cannot be saved (serialising a user kernel is an error naming it, see
//! [`AnyKernel::Boxed`]). A new radial profile f(s²) is a [`Profile`] instead: the
//! [`Stationary`] kernel on it is a `Kernel`, and [`AnyKernel::boxed`] puts it into a tree.
//!
//! Here is the periodic kernel k(x, x') = exp(−2 Σ_d sin²(π (x_d − x'_d)/p) / ℓ²) with the
//! parameters `[ln p, ln ℓ]`. On one input column it is exp(−2 sin²(π|x − x'|/p)/ℓ²); the sum
//! over columns (a product of one-column periodic kernels) keeps it positive semi-definite
//! for every input width, which the Euclidean |x − x'| would not. With u_d = π(a_d − b_d)/p
//! and S = Σ_d sin² u_d, its derivatives are ∂k/∂ln p = (2k/ℓ²) Σ_d u_d sin 2u_d,
//! ∂k/∂ln ℓ = 4kS/ℓ² and ∂k/∂a_d = −(2πk/(pℓ²)) sin 2u_d. The example combines it with the
//! built-in kernels into a locally periodic kernel with noise and runs the checks the
//! crate's own kernels pass (gradients against central differences, positive
//! semi-definiteness, the derived forms) on it.
//!
//! ```
//! use std::f64::consts::PI;
//!
//! use faer::{Mat, MatMut, MatRef};
//! use gp_kernels::testing::{Tolerance, check_consistency, check_gradients, check_psd};
//! use gp_kernels::{AnyKernel, CustomKernel, Kernel, KernelError};
//!
//! #[derive(Debug, Clone, PartialEq)]
//! struct Periodic {
//!     log_period: f64,
//!     log_lengthscale: f64,
//! }
//!
//! impl Periodic {
//!     fn new(period: f64, lengthscale: f64) -> Self {
//!         Self { log_period: period.ln(), log_lengthscale: lengthscale.ln() }
//!     }
//!
//!     /// (k, p, ℓ², S) of the pair (a_i, b_j), with u_d written into `u`.
//!     fn pair(&self, a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize, u: &mut [f64])
//!         -> (f64, f64, f64, f64) {
//!         let (p, l2) = (self.log_period.exp(), (2.0 * self.log_lengthscale).exp());
//!         let mut s = 0.0;
//!         for (d, ud) in u.iter_mut().enumerate() {
//!             *ud = PI * (a[(i, d)] - b[(j, d)]) / p;
//!             s += ud.sin().powi(2);
//!         }
//!         ((-2.0 * s / l2).exp(), p, l2, s)
//!     }
//! }
//!
//! impl CustomKernel for Periodic {
//!     fn name(&self) -> &'static str {
//!         "periodic"
//!     }
//!     fn n_params(&self) -> usize {
//!         2
//!     }
//!     fn param_name(&self, index: usize) -> String {
//!         ["period", "lengthscale"][index].to_string()
//!     }
//!     fn params_into(&self, out: &mut [f64]) {
//!         out.copy_from_slice(&[self.log_period, self.log_lengthscale]);
//!     }
//!     fn set_params(&mut self, params: &[f64]) {
//!         (self.log_period, self.log_lengthscale) = (params[0], params[1]);
//!     }
//!     fn add_cross(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64,
//!                  mut out: MatMut<'_, f64>) -> Result<(), KernelError> {
//!         let mut u = vec![0.0; a.ncols()];
//!         for j in 0..b.nrows() {
//!             for i in 0..a.nrows() {
//!                 out[(i, j)] += alpha * self.pair(a, i, b, j, &mut u).0;
//!             }
//!         }
//!         Ok(())
//!     }
//!     fn backprop_cross(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>, g: MatRef<'_, f64>,
//!                       alpha: f64, dtheta: &mut [f64], mut da: MatMut<'_, f64>)
//!                       -> Result<(), KernelError> {
//!         let mut u = vec![0.0; a.ncols()];
//!         for j in 0..b.nrows() {
//!             for i in 0..a.nrows() {
//!                 let (k, p, l2, s) = self.pair(a, i, b, j, &mut u);
//!                 let w = alpha * g[(i, j)] * k;
//!                 dtheta[0] += w * 2.0 / l2 * u.iter().map(|u| u * (2.0 * u).sin()).sum::<f64>();
//!                 dtheta[1] += w * 4.0 * s / l2;
//!                 for (d, ud) in u.iter().enumerate() {
//!                     da[(i, d)] -= w * 2.0 * PI / (p * l2) * (2.0 * ud).sin();
//!                 }
//!             }
//!         }
//!         Ok(())
//!     }
//! }
//!
//! // Locally periodic with noise: c · periodic · RBF + white.
//! let k = AnyKernel::scale(1.5, AnyKernel::custom(Periodic::new(2.0, 0.8)))
//!     * AnyKernel::rbf(1.0, 3.0)
//!     + AnyKernel::white(1e-2);
//! assert_eq!(k.param_names()[1], "sum[0].product[0].scale.periodic.period");
//!
//! // The value on one column: 1.5 exp(−2 sin²(π r/p)/ℓ²) exp(−r²/(2 · 3²)), r = |x − x'|.
//! let x = Mat::from_fn(8, 1, |i, _| 0.37 * i as f64 - 1.2);
//! let kk = k.gram(x.as_ref())?;
//! let r = (x[(1, 0)] - x[(6, 0)]).abs();
//! let want = 1.5 * (-2.0 * (PI * r / 2.0).sin().powi(2) / 0.64).exp() * (-r * r / 18.0).exp();
//! assert!((kk[(1, 6)] - want).abs() < 1e-14);
//!
//! // The crate's own checks, on one and on three input columns.
//! for d in [1, 3] {
//!     let x = Mat::from_fn(8, d, |i, c| 2.0 * (0.7 * i as f64 + c as f64).sin());
//!     check_gradients(&k, x.as_ref(), &Tolerance::default())?;
//!     check_psd(&k, x.as_ref())?;
//!     check_consistency(&k, x.as_ref())?;
//! }
//!
//! // No saved form: serialising the tree (a model's save) is an error naming the kernel.
//! let err = serde_json::to_string(&k).unwrap_err();
//! assert!(err.to_string().contains("kernel `periodic`"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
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
pub mod spec;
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
pub use spec::{KERNEL_TERMS, KernelSpecError};
pub use stationary::{
    Matern32, Matern32Profile, Matern52, Matern52Profile, Profile, Rbf, RbfProfile, Stationary,
};
pub use sum::Sum;

// Runs the README's code blocks as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
