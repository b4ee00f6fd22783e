//! Gradient-based optimisers: minimize.m conjugate gradients and scaled conjugate gradients.
//!
//! - [`minimize`]: Rasmussen's `minimize.m`, Polak-Ribière conjugate gradients with a
//!   Wolfe-Powell line search (cubic extrapolation, quadratic/cubic interpolation), limited
//!   by line searches or by function evaluations ([`Length`]).
//! - [`scg`]: Møller's scaled conjugate gradients as in Netlab's `scg.m`.
//! - [`Optimizer`]: one value selecting either, for models that take "an optimiser".
//! - [`Convergence`]: an optional stopping rule for both, over a window of iterations
//!   (relative change of the objective, RMS gradient).
//!
//! Objectives are any `FnMut(&[f64], &mut [f64]) -> f64` (value returned, gradient written)
//! or an implementation of [`Objective`]. A non-finite value or gradient means "not allowed
//! here": the optimisers back off. Both return the best point seen in a [`Report`].
//!
//! ```
//! use gp_optim::{minimize, scg, MinimizeOptions, ScgOptions, StopReason};
//!
//! // Rosenbrock's function, minimum 0 at (1, 1).
//! let mut rosenbrock = |x: &[f64], g: &mut [f64]| {
//!     let (a, b) = (1.0 - x[0], x[1] - x[0] * x[0]);
//!     g[0] = -2.0 * a - 400.0 * x[0] * b;
//!     g[1] = 200.0 * b;
//!     a * a + 100.0 * b * b
//! };
//! let x0 = [-1.2, 1.0];
//!
//! let cg = minimize(&mut rosenbrock, &x0, &MinimizeOptions::from_length(200), &mut ())?;
//! assert!(cg.value < 1e-10);
//!
//! let sc = scg(&mut rosenbrock, &x0, &ScgOptions::default(), &mut ())?;
//! assert!(sc.value < 1e-10 && (sc.x[0] - 1.0).abs() < 1e-4);
//! assert_eq!(sc.stop, StopReason::Converged);
//! assert!(sc.value <= cg.trace[0] && sc.evaluations < 200);
//! # Ok::<(), gp_optim::OptimError>(())
//! ```
#![warn(missing_docs)]

mod convergence;
mod error;
mod evaluator;
mod minimize;
mod objective;
mod optimizer;
mod scg;
mod vector;

pub use convergence::Convergence;
pub use error::OptimError;
pub use minimize::{Length, MinimizeOptions, minimize};
pub use objective::{Control, Objective, Observer, Progress, Report, StopReason};
pub use optimizer::Optimizer;
pub use scg::{ScgOptions, scg};

// Runs the README's code blocks as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
