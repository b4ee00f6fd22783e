//! Gaussian process dynamical model (Wang, Fleet, Hertzmann 2008) with exact gradients.
//!
//! A GPDM explains a sequence of observations Y (N×D) by latent points X (N×q) with
//! two Gaussian processes: an observation GP from X to Y (the GPLVM term, paper eqn. 2)
//! and a dynamics GP from the lagged latents [x_{t-1}, …, x_{t-p}] to x_t (eqns. 3-4).
//! The negative log posterior minimised jointly over X, both kernels' free
//! hyperparameters and optionally Wang's per-dimension scales W is
//!
//! ```text
//! L = D/2 ln|K_Y| + 1/2 tr(K_Y⁻¹ Y W² Yᵀ) − N ln|W|                  (observation term, eqn. 2)
//!   + λ [ q/2 ln|K_X| + 1/2 tr(K_X⁻¹ X_out X_outᵀ) ]                  (dynamics term, eqns. 3-4)
//!   + Σ_{first p frames of each sequence} |x|² / (2ε²)                  (prior on the initial states)
//!   + Σ_i ln α_i                                                        (Wang's hyperprior p(α) ∝ Π 1/α_i)
//! ```
//!
//! with λ = 1 (plain GPDM) or λ = D/q (balanced GPDM), see [`model`] for the details
//! and constants. Generation (eqn. 5) iterates the dynamics GP's predictive mean
//! (mean roll-outs) or samples it with a caller-given RNG; latents map back to Y
//! with mean and variance ([`Gpdm::predict_y`]).
//!
//! Modules: [`model`] (the model, its settings and objective), [`dynamics`] (the
//! dynamics term), [`lagged`] (which rows are inputs and outputs), [`generate`]
//! (roll-outs), [`save`] (JSON with a format version), [`synthetic`] (the closed-curve
//! test data).
//!
//! ```
//! use gpdm::synthetic::{ClosedCurve, rmse};
//! use gpdm::{DynamicsWeight, Gpdm, GpdmSettings, Sequences};
//! use gp_optim::{Optimizer, ScgOptions};
//!
//! // Two periods of a closed curve seen in 10-D.
//! let curve = ClosedCurve::new(10, 20.0, 1);
//! let y = curve.noisy(40, 0.02, 2);
//! let settings = GpdmSettings {
//!     order: 2,
//!     dynamics_weight: DynamicsWeight::Balanced,
//!     ..Default::default()
//! };
//! let mut model = Gpdm::new(y.as_ref(), 2, Sequences::single(40), settings).unwrap();
//! let before = model.objective().unwrap();
//! let opt = Optimizer::Scg(ScgOptions { max_iterations: 60, ..Default::default() });
//! model.fit(&opt).unwrap();
//! assert!(model.objective().unwrap() < before);
//!
//! // Generate 40 frames from the first two training states (they are the first two of the 40)
//! // and map them to Y.
//! let roll = model.rollout_mean(None, 40).unwrap();
//! let y_gen = model.predict_y(roll.x.as_ref()).unwrap();
//! assert_eq!(y_gen.mean.nrows(), 40);
//! assert!(y_gen.variance[(5, 0)] > 0.0);
//!
//! // Save and load: the same model, the same objective.
//! let back = Gpdm::from_json(&model.to_json().unwrap()).unwrap();
//! assert_eq!(back.objective().unwrap(), model.objective().unwrap());
//! ```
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
pub use generate::{DynamicsPredictor, Rollout};
pub use model::{
    DynamicsWeight, Gpdm, GpdmObjective, GpdmParts, GpdmSettings, fixed_dynamics_kernel,
    learned_dynamics_kernel,
};
pub use save::SavedGpdm;
pub use sequences::Sequences;

// Runs the README's code blocks as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
