//! [`Optimizer`]: one setting that selects either optimiser, for models to take.

use crate::{MinimizeOptions, Objective, Observer, OptimError, Report, ScgOptions, minimize, scg};

/// Which optimiser to run, with its options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Optimizer {
    /// Møller's scaled conjugate gradients ([`scg`]).
    Scg(ScgOptions),
    /// Rasmussen's minimize.m conjugate gradients ([`minimize`]).
    Minimize(MinimizeOptions),
}

impl Default for Optimizer {
    /// [`Optimizer::Scg`] with [`ScgOptions::default`].
    fn default() -> Self {
        Optimizer::Scg(ScgOptions::default())
    }
}

impl Optimizer {
    /// Runs the selected optimiser on `f` from `x0`.
    ///
    /// # Errors
    /// As [`scg`] or [`minimize`].
    pub fn run<F, O>(&self, f: &mut F, x0: &[f64], observer: &mut O) -> Result<Report, OptimError>
    where
        F: Objective + ?Sized,
        O: Observer + ?Sized,
    {
        match self {
            Optimizer::Scg(opts) => scg(f, x0, opts, observer),
            Optimizer::Minimize(opts) => minimize(f, x0, opts, observer),
        }
    }
}
