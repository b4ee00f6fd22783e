//! Gaussian process latent variable model (Lawrence 2003) with exact gradients.
//!
//! The negative log posterior of the paper's eqns. 1-2,
//!
//! ```text
//! L = D/2 ln|K| + 1/2 tr(K⁻¹ Y W² Yᵀ) − N ln|W| + 1/2 Σ_i |x_i|² + const,   K = k_Y(X, X)
//! ```
//!
//! is minimised jointly over the latents X, the observation kernel's free
//! hyperparameters and optionally Wang's per-dimension scales W, starting from PCA.
//!
//! Modules: [`gaussian`] (the shared dense Gaussian term, also used by the GPDM and the
//! CGPDM), [`sparse`] (its inducing-point counterpart, the collapsed bound of Titsias 2009,
//! linear in N), [`term`] (the Gaussian term of one GP through its kernel, dense or sparse by
//! a [`Sparsity`] setting: the GPLVM's observation term and the GPDM's two terms),
//! [`inducing`] (initial inducing inputs), [`pca`], [`prior`] (hyperpriors), [`model`] (the
//! GPLVM), [`predict`] (posteriors, Y at new latents), [`infer`] (latents for new Y). The
//! setting [`Threads`] says how many threads an objective evaluation of the GPDM and CGPDM may
//! use; the packing of flat parameter vectors and the two-term thread split are plumbing
//! shared with those crates (hidden modules, not part of the documented API).
//!
//! For more than a few thousand observations, make the observation term sparse:
//! `GplvmSettings { sparsity: Sparsity::Inducing(64), ..Default::default() }` (64 inducing
//! inputs, from k-means on the PCA latents, learned with the rest).
//!
//! ```
//! use faer::Mat;
//! use gplvm::{Gplvm, GplvmSettings};
//! use gp_optim::{Optimizer, ScgOptions};
//!
//! // 30 points on a circle, embedded in 4-D.
//! let y = Mat::from_fn(30, 4, |i, j| {
//!     let t = i as f64 * 0.2;
//!     [t.cos(), t.sin(), 0.5 * t.cos(), 0.3 * t.sin()][j]
//! });
//! let mut model = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
//! let before = model.objective().unwrap();
//! let opt = Optimizer::Scg(ScgOptions { max_iterations: 30, ..Default::default() });
//! model.fit(&opt).unwrap();
//! assert!(model.objective().unwrap() < before);
//! let pred = model.predict(model.latents()).unwrap();
//! assert!((pred.mean[(0, 0)] - y[(0, 0)]).abs() < 0.2);
//! ```
#![warn(missing_docs)]

pub mod compress;
mod error;
pub mod gaussian;
pub mod inducing;
pub mod infer;
pub mod model;
#[doc(hidden)]
pub mod params;
pub mod pca;
pub mod predict;
pub mod prior;
pub mod simd;
pub mod sparse;
pub mod term;
#[doc(hidden)]
pub mod threads;

pub use error::{GaussianError, GplvmError};
pub use gaussian::{GaussianEval, GaussianTerm};
pub use model::{Gplvm, GplvmObjective, GplvmSettings};
pub use predict::{GpPosterior, ObservationPredictor, SparseStatistics, YPrediction};
pub use prior::Hyperprior;
pub use simd::clear_upper_simd_state;
pub use sparse::SparseTerm;
pub use term::{DenseTerm, GpTerm, Sparsity, TermGrads};
pub use threads::{PARALLEL_MIN_FRAMES, Threads};

// Runs the README's code blocks as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
