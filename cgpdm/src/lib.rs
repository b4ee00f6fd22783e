//! Coupled Gaussian process dynamical models (CGPDM) with product-of-experts kernels
//! (Velychko, Endres, Taubert, Giese, ICANN 2014).
//!
//! M parts, each with its own observations Y^m, latents X^m and observation GP; for every ordered
//! pair (m, r) an expert kernel k_{m,r} on part m's lagged latents and a coupling variance
//! σ²_{m,r}. The dynamics GP of part r has the product-of-experts kernel ([`poe`])
//!
//! ```text
//! σ_r² = (Σ_m σ_{m,r}⁻²)⁻¹                                                 (6)
//! k_r(z, z') = σ_r² δ(z, z') + σ_r⁴ Σ_m k_{m,r}(z^m, z'^m)/σ⁴_{m,r}          (9)
//! ```
//!
//! whose Gram matrix is eqn. 8. [`Cgpdm::fit`] learns everything jointly (MAP, SCG); the
//! relative coupling matrix σ²_{r,r}/σ²_{m,r} is Fig. 3's ([`Cgpdm::relative_coupling_matrix`]).
//! After learning, couplings are changed without re-training ([`Cgpdm::set_coupling`],
//! [`Cgpdm::apply_preset`]) and the model generates at once ([`Cgpdm::rollout_mean`]).
//! Fitted models are saved as versioned JSON ([`save`]). The stability of the learned or
//! modulated mean dynamics (its Jacobian, Lyapunov spectrum and attractor) is in [`stability`].
//!
//! Fitting a two-part CGPDM to one's own N×4 matrix (one sequence), turning the coupling off
//! without training again and generating 200 frames of all four columns:
//!
//! ```
//! use cgpdm::{faer::Mat, Cgpdm, CgpdmConfig, CouplingPreset, FitOptions, PartSpec};
//!
//! let y = Mat::from_fn(60, 4, |t, c| (0.3 * t as f64 + c as f64).sin()); // your N×4 data
//! let parts = vec![PartSpec::new("upper", vec![0, 1], 1), PartSpec::new("lower", vec![2, 3], 1)];
//! let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts))?;
//! model.fit(&FitOptions::scg(30))?;
//! model.apply_preset(CouplingPreset::Decoupled)?;
//! let frames = model.rollout_mean(&model.training_start(), 200)?.to_matrix(&model)?;
//! assert_eq!((frames.nrows(), frames.ncols()), (200, 4));
//! # Ok::<(), cgpdm::CgpdmError>(())
//! ```
//!
//! The same with the couplings inspected, parts started out of phase, and a save and load:
//!
//! ```
//! use cgpdm::{faer::Mat, Cgpdm, CgpdmConfig, CouplingPreset, FitOptions, InitialState, PartSpec};
//!
//! // 40 frames of two parts, two channels each.
//! let y = Mat::from_fn(40, 4, |t, c| ((t as f64) * 0.3 + c as f64).sin());
//! let parts = vec![PartSpec::new("upper", vec![0, 1], 1), PartSpec::new("lower", vec![2, 3], 1)];
//! let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts))?;
//! let report = model.fit(&FitOptions::scg(20))?;
//! assert!(report.final_value < report.initial_value);
//! let relative = model.relative_coupling_matrix();
//! assert_eq!(relative[0][0], 1.0);
//!
//! // Decouple the parts without re-training, start them 10 frames out of phase, generate.
//! model.apply_preset(CouplingPreset::Decoupled)?;
//! assert!(!model.couplings().is_active(0, 1));
//! let start = [InitialState::training_start(0), InitialState::FromTraining { sequence: 0, frame: 10 }];
//! let motion = model.rollout_mean(&start, 100)?;
//! assert_eq!(motion.observations[1].nrows(), 100);
//!
//! // Save and load: the same model, bit for bit.
//! let back = Cgpdm::from_json(&model.to_json()?)?;
//! assert_eq!(back.objective()?.to_bits(), model.objective()?.to_bits());
//! # Ok::<(), cgpdm::CgpdmError>(())
//! ```
#![warn(missing_docs)]

/// The dense linear algebra crate of the model's inputs and outputs, re-exported so that a
/// user's matrices are always of the version this crate was built with.
pub use faer;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub mod backconstraint;
pub mod columns;
pub mod compact;
pub mod compose;
mod config;
mod coupling;
mod error;
pub mod evaluate;
mod fit;
pub mod inducing;
pub mod infer;
mod init;
pub mod interval;
pub mod layout;
mod model;
mod modulate;
mod objective;
mod one_part;
pub mod poe;
pub mod predict;
pub mod primitive;
pub mod profile;
pub mod rollout;
pub mod save;
pub mod stability;
mod valid;

pub use backconstraint::{BackConstrainedObjective, BackConstraint};
pub use columns::{Columns, ConstantColumn, drop_constant_columns};
pub use compact::COMPACT_START_FRAMES;
pub use compose::Clip;
pub use config::{
    AUTO_DENSE_MAX_FRAMES, AUTO_INDUCING, CgpdmConfig, DynamicsKernels, DynamicsWeight,
    ModelSparsity, PartSpec, Priors, Sparsity, default_observation_kernel, fixed_dynamics_kernel,
    learned_dynamics_kernel,
};
pub use coupling::Couplings;
pub use error::CgpdmError;
pub use fit::{
    AnnealStage, COUPLINGS_ONLY_START, DEFAULT_MAX_ITERATIONS, FitOptions, FitReport, TrainingMode,
    default_convergence,
};
pub use init::{LATENT_VARIANCE_FRACTION, latent_dim_from_spectrum};
pub use interval::CouplingInterval;
pub use layout::{Layout, Learn};
pub use model::{Cgpdm, Part};
pub use modulate::CouplingPreset;
pub use objective::CgpdmObjective;
pub use primitive::{Primitive, PrimitiveSource, SavedPrimitive};
pub use profile::{LEGACY_ITERATIONS, Profile};
pub use rollout::{InitialState, Rollout};
pub use save::{SavedCgpdm, SavedColumns, SavedCompactPart, SavedMatrix, SavedPart};
pub use valid::ValidConfig;
