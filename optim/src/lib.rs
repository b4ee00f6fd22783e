//! Gradient-based optimisers: minimize.m conjugate gradients and scaled conjugate gradients.
#![warn(missing_docs)]

mod objective;

pub use objective::{Control, Objective, Observer, Progress, Report, StopReason};
