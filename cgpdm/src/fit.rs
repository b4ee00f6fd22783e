//! Joint MAP learning of a CGPDM with `optim` (SCG by default).

use optim::{Observer, Optimizer, Report, ScgOptions};

use crate::layout::Learn;
use crate::{Cgpdm, CgpdmError};

/// How to fit.
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// The optimiser and its limits (default: SCG with [`ScgOptions::default`]).
    pub optimizer: Optimizer,
    /// Which parameters are learned (default: all, jointly).
    pub learn: Learn,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            optimizer: Optimizer::Scg(ScgOptions::default()),
            learn: Learn::All,
        }
    }
}

impl FitOptions {
    /// SCG with at most `iterations` iterations, learning everything.
    pub fn scg(iterations: usize) -> Self {
        Self {
            optimizer: Optimizer::Scg(ScgOptions {
                max_iterations: iterations,
                ..ScgOptions::default()
            }),
            learn: Learn::All,
        }
    }

    /// The same options learning `learn`.
    #[must_use]
    pub fn with_learn(mut self, learn: Learn) -> Self {
        self.learn = learn;
        self
    }
}

/// What a fit did.
#[derive(Debug, Clone)]
pub struct FitReport {
    /// The optimiser's report (trace, counts, why it stopped) over the free parameters.
    pub optim: Report,
    /// Negative log posterior before the fit.
    pub initial_value: f64,
    /// Negative log posterior after the fit.
    pub final_value: f64,
    /// Number of free parameters.
    pub n_free: usize,
    /// Largest diagonal jitter the final model's factorisations needed (0 if none).
    pub jitter: f64,
}

impl Cgpdm {
    /// Fits the model by MAP: minimises the negative log posterior of [`crate::CgpdmObjective`]
    /// over the parameters `options.learn` selects, starting from the current values, and keeps
    /// the best point. If the couplings were learned they become the new learned couplings
    /// (what the presets start from).
    ///
    /// # Errors
    /// An objective that fails at the start (for example a matrix that is not positive definite
    /// even with the largest jitter), or an optimiser error.
    pub fn fit(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        let (report, theta, initial_value, n_free) = {
            let mut objective = self.objective(options.learn)?;
            let x0 = objective.initial();
            let mut g = vec![0.0; x0.len()];
            let initial_value = objective.evaluate(&x0, &mut g)?;
            if let Some(i) = g.iter().position(|v| !v.is_finite()) {
                return Err(CgpdmError::NonFiniteObjective(format!(
                    "the start (gradient entry {i})"
                )));
            }
            let n_free = x0.len();
            let report = if n_free == 0 {
                Report {
                    x: Vec::new(),
                    value: initial_value,
                    trace: vec![initial_value],
                    iterations: 0,
                    evaluations: 1,
                    stop: optim::StopReason::ZeroGradient,
                }
            } else {
                options.optimizer.run(&mut objective, &x0, observer)?
            };
            let theta = objective.full_params(&report.x)?;
            (report, theta, initial_value, n_free)
        };
        let learned_before = self.learned.clone();
        self.set_params(&theta)?;
        if matches!(options.learn, Learn::FixedCouplings) {
            self.learned = learned_before;
        } else {
            self.learned = self.couplings.clone();
        }
        let final_value = self.objective_value()?;
        Ok(FitReport {
            optim: report,
            initial_value,
            final_value,
            n_free,
            jitter: self.predictor_jitter(),
        })
    }
}
