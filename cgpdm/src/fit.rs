//! Joint MAP learning of a CGPDM with `gp-optim` (SCG by default).

use gp_optim::{Convergence, Observer, Optimizer, Report, ScgOptions};

use crate::BackConstraint;
use crate::layout::Learn;
use crate::{Cgpdm, CgpdmError};

/// The default iteration cap of a fit: a safety net; fits are meant to stop by
/// [`default_convergence`] long before it.
pub const DEFAULT_MAX_ITERATIONS: usize = 5000;

/// The default convergence rule of a fit: stop when the best negative log posterior fell by at
/// most 10⁻⁴ of its magnitude over the last 100 SCG iterations (see [`gp_optim::Convergence`];
/// for the CMU walks and the treadmill recording, |L| ≈ 1.8·10⁴–3.2·10⁴, that is less than
/// 2–3 nats in 100 iterations; they stop after 860 and 2500 iterations). At 10⁻⁵ the treadmill
/// fit still creeps on at 5000 iterations (1.3 nats per 100) with the same roll-outs.
pub fn default_convergence() -> Convergence {
    Convergence::relative(100, 1e-4)
}

/// How to fit.
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// The optimiser and its limits (default: SCG with at most [`DEFAULT_MAX_ITERATIONS`]
    /// iterations and the rule [`default_convergence`]).
    pub optimizer: Optimizer,
    /// Which parameters are learned (default: all, jointly).
    pub learn: Learn,
    /// Annealing of the dynamics weight: before the fit at the model's own weight, one fit
    /// (with the same optimiser, cap and rule) at each of these weights λ in turn, as
    /// [`crate::DynamicsWeight::Custom`] (default: none). Weights below 1 let the latents
    /// first follow the data and only then the dynamics.
    pub anneal: Vec<f64>,
    /// Learn each part's latents as a function of its data ([`BackConstraint`]; default
    /// [`BackConstraint::Linear`]: each part's latents an affine map of its centred data, which
    /// keeps a part whose data repeat from unrolling into a drifting latent path; `None`: free
    /// latents, as the first releases fitted them). Ignored by [`Learn::CouplingsOnly`], which
    /// learns no latents.
    pub back_constraint: Option<BackConstraint>,
    /// How the parts are trained: jointly (default, the paper), each alone, or each alone and
    /// then the couplings ([`TrainingMode`]).
    pub mode: TrainingMode,
}

/// How the parts of a CGPDM are trained (the three modes of the vCGPDM, Velychko, Knopp &
/// Endres, Entropy 2018).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum TrainingMode {
    /// Every part and coupling together (the paper's learning).
    #[default]
    Joint,
    /// Each part alone: every cross expert k_{m,r} (m ≠ r) cut, the parts' own GPDMs learned
    /// (latents, observation kernels, self-experts, σ²_{r,r}, gains). The result is a
    /// decoupled model.
    Separate,
    /// [`TrainingMode::Separate`], then the cross experts restored at a relative coupling of
    /// [`COUPLINGS_ONLY_START`] and only the couplings and gains learned
    /// ([`Cgpdm::fit_couplings`], [`Learn::CouplingsOnly`]), the parts' latents, observation
    /// kernels and experts as the separate fit left them.
    CouplingsOnly,
}

/// The relative coupling σ²_{r,r}/σ²_{m,r} at which [`TrainingMode::CouplingsOnly`] restores
/// every cross expert after the separate fit, and a composition on a clip starts its cross
/// experts ([`crate::compose`]): 1, every expert of a part at the same weight, so that the
/// data decide which one predicts it. A weak start (0.1, the first choice) stays where it
/// starts: on the CMU 35 walks (leave one trial out, `cargo xtask paper modular`) the
/// couplings-only fit then had held-out DTW-MSE 0.264, as the separate fit, against 0.180 from
/// 1 (joint fit 0.168).
pub const COUPLINGS_ONLY_START: f64 = 1.0;

impl Default for FitOptions {
    fn default() -> Self {
        Self::scg(DEFAULT_MAX_ITERATIONS)
    }
}

impl FitOptions {
    /// SCG with at most `iterations` iterations and the convergence rule
    /// [`default_convergence`], learning everything, latents through the default
    /// back-constraint ([`FitOptions::back_constraint`]).
    pub fn scg(iterations: usize) -> Self {
        Self::with_rule(iterations, Some(default_convergence()))
    }

    /// SCG that runs to exactly `iterations` iterations unless scg.m's own test
    /// ([`ScgOptions::tol_x`], [`ScgOptions::tol_f`]) stops it: no windowed convergence rule.
    /// This is how fits were run before the rule existed (the old behaviour, which relies on
    /// stopping early; the first releases also learned free latents:
    /// `FitOptions::scg_fixed(n).with_back_constraint(None)` with [`crate::CgpdmConfig::legacy`]).
    pub fn scg_fixed(iterations: usize) -> Self {
        Self::with_rule(iterations, None)
    }

    /// SCG with at most `iterations` iterations and the convergence rule `rule`.
    pub fn with_rule(iterations: usize, rule: Option<Convergence>) -> Self {
        Self {
            optimizer: Optimizer::Scg(ScgOptions {
                max_iterations: iterations,
                convergence: rule,
                ..ScgOptions::default()
            }),
            learn: Learn::All,
            anneal: Vec::new(),
            back_constraint: Some(BackConstraint::Linear),
            mode: TrainingMode::Joint,
        }
    }

    /// The same options with training mode `mode` ([`TrainingMode`]).
    #[must_use]
    pub fn with_mode(mut self, mode: TrainingMode) -> Self {
        self.mode = mode;
        self
    }

    /// The same options learning `learn`.
    #[must_use]
    pub fn with_learn(mut self, learn: Learn) -> Self {
        self.learn = learn;
        self
    }

    /// The same options with the annealing stages `weights` (see [`FitOptions::anneal`]).
    #[must_use]
    pub fn with_anneal(mut self, weights: Vec<f64>) -> Self {
        self.anneal = weights;
        self
    }

    /// The same options with the back-constraint `bc` (see [`FitOptions::back_constraint`]).
    #[must_use]
    pub fn with_back_constraint(mut self, bc: Option<BackConstraint>) -> Self {
        self.back_constraint = bc;
        self
    }

    /// The convergence rule of the optimiser, if any.
    pub fn convergence(&self) -> Option<Convergence> {
        match &self.optimizer {
            Optimizer::Scg(o) => o.convergence,
            Optimizer::Minimize(o) => o.convergence,
        }
    }
}

/// One annealing stage of a fit: its weight, its iterations and why it stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct AnnealStage {
    /// The dynamics weight λ of the stage.
    pub weight: f64,
    /// Iterations of the stage.
    pub iterations: usize,
    /// Why the stage stopped.
    pub stop: gp_optim::StopReason,
}

/// What a fit did.
#[derive(Debug, Clone)]
pub struct FitReport {
    /// The annealing stages before the final fit (empty without annealing); `optim` is the
    /// final fit's.
    pub anneal: Vec<AnnealStage>,
    /// The convergence rule the fit ran with (`None`: none, it ran to its cap).
    pub convergence: Option<Convergence>,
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

impl FitReport {
    /// Whether the fit stopped by a convergence test rather than at its iteration cap.
    pub fn converged(&self) -> bool {
        self.optim.stop.is_converged()
    }

    /// Why the fit stopped, for people: `"converged: relative change of the objective ≤ 1e-4
    /// over 100 iterations"`, `"converged: scg.m's step and value tolerances"`, `"converged:
    /// zero gradient"`, `"iteration limit"` and so on.
    pub fn stop_description(&self) -> String {
        use gp_optim::StopReason::*;
        match self.optim.stop {
            RelativeChange | SmallGradient => format!(
                "converged: {}",
                self.convergence
                    .map(|c| c.describe(self.optim.stop))
                    .unwrap_or_else(|| format!("{:?}", self.optim.stop))
            ),
            Converged => "converged: step and change of value below scg's tolerances".into(),
            ZeroGradient => "converged: zero gradient".into(),
            MaxIterations => "iteration limit".into(),
            MaxEvaluations => "evaluation limit".into(),
            LineSearchFailed => "no further progress possible (line search failed)".into(),
            Observer => "stopped by the observer".into(),
        }
    }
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
    ///
    /// With [`FitOptions::anneal`], the model is first fitted at each annealing weight in turn
    /// and then at its own weight, which it keeps; the report's `initial_value` is the
    /// objective at the start at the model's own weight.
    pub fn fit(&mut self, options: &FitOptions) -> Result<FitReport, CgpdmError> {
        self.fit_observed(options, &mut ())
    }

    /// [`Cgpdm::fit`], reporting every iteration to `observer` (a progress bar, a log, a
    /// stop request).
    ///
    /// # Errors
    /// As [`Cgpdm::fit`].
    pub fn fit_observed(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        match options.mode {
            TrainingMode::Joint => self.fit_annealed(options, observer),
            TrainingMode::Separate => self.fit_separate(options, observer),
            TrainingMode::CouplingsOnly => {
                let initial_value = self.objective()?;
                let separate = self.fit_separate(options, observer)?;
                let mut report = self.fit_couplings_observed(options, observer)?;
                let mut trace = separate.optim.trace.clone();
                trace.extend_from_slice(&report.optim.trace);
                report.optim.trace = trace;
                report.optim.iterations += separate.optim.iterations;
                report.optim.evaluations += separate.optim.evaluations;
                if !separate.converged() {
                    report.optim.stop = separate.optim.stop;
                }
                report.initial_value = initial_value;
                report.anneal = separate.anneal;
                Ok(report)
            }
        }
    }

    /// The second stage of [`TrainingMode::CouplingsOnly`]: every cut cross expert k_{m,r}
    /// (m ≠ r) restored at σ²_{m,r} = σ²_{r,r}/[`COUPLINGS_ONLY_START`], then a fit of
    /// [`Learn::CouplingsOnly`] (every coupling and gain) with the optimiser, cap and rule of
    /// `options` (its `learn`, annealing, back-constraint and mode are not used). Cross experts
    /// already active keep their couplings as the start.
    ///
    /// # Errors
    /// As [`Cgpdm::fit`].
    pub fn fit_couplings(&mut self, options: &FitOptions) -> Result<FitReport, CgpdmError> {
        self.fit_couplings_observed(options, &mut ())
    }

    fn fit_couplings_observed(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        let n = self.n_parts();
        let mut c = self.couplings.clone();
        for r in 0..n {
            let own = c.variance(r, r)?;
            for m in (0..n).filter(|&m| m != r) {
                if own.is_finite() && !c.is_active(m, r) {
                    c.set_variance(m, r, own / COUPLINGS_ONLY_START)?;
                }
            }
        }
        self.set_couplings(c)?;
        let couplings = FitOptions {
            learn: Learn::CouplingsOnly,
            anneal: Vec::new(),
            back_constraint: None,
            mode: TrainingMode::Joint,
            ..options.clone()
        };
        self.fit_stage(&couplings, observer)
    }

    /// The separate fit: every cross expert cut, then the joint fit of what is left.
    fn fit_separate(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        let initial_value = self.objective()?;
        self.apply_preset(crate::CouplingPreset::Decoupled)?;
        let mut report = self.fit_annealed(options, observer)?;
        report.initial_value = initial_value;
        Ok(report)
    }

    /// [`Cgpdm::fit_observed`] of the joint mode: the annealing stages, then the fit.
    fn fit_annealed(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        if options.anneal.is_empty() {
            return self.fit_stage(options, observer);
        }
        let own = self.dynamics_weight;
        let initial_value = self.objective()?;
        let mut stages = Vec::with_capacity(options.anneal.len());
        for &weight in &options.anneal {
            self.set_dynamics_weight(crate::DynamicsWeight::Custom(weight))?;
            let r = self.fit_stage(options, observer);
            let r = match r {
                Ok(r) => r,
                Err(e) => {
                    self.dynamics_weight = own;
                    return Err(e);
                }
            };
            stages.push(AnnealStage {
                weight,
                iterations: r.optim.iterations,
                stop: r.optim.stop,
            });
        }
        self.dynamics_weight = own;
        let mut report = self.fit_stage(options, observer)?;
        report.initial_value = initial_value;
        report.anneal = stages;
        Ok(report)
    }

    /// One fit at the model's current dynamics weight (the body of [`Cgpdm::fit`]).
    fn fit_stage(
        &mut self,
        options: &FitOptions,
        observer: &mut impl Observer,
    ) -> Result<FitReport, CgpdmError> {
        let bc = options
            .back_constraint
            .filter(|_| options.learn.learns_latents());
        let (report, theta, initial_value, n_free) = match bc {
            None => {
                let mut objective = self.objective_fn(options.learn)?;
                let x0 = objective.initial();
                let (report, initial_value) = run_from(&mut objective, &x0, options, observer)?;
                let theta = objective.full_params(&report.x)?;
                (report, theta, initial_value, x0.len())
            }
            Some(bc) => {
                let mut objective = self.back_constrained_objective(options.learn, bc)?;
                let x0 = objective.initial();
                let (report, initial_value) = run_from(&mut objective, &x0, options, observer)?;
                let theta = objective.full_params(&report.x)?;
                (report, theta, initial_value, x0.len())
            }
        };
        let learned_before = self.learned.clone();
        self.set_params(&theta)?;
        if matches!(options.learn, Learn::FixedCouplings) {
            self.learned = learned_before;
            self.learned.copy_gains_from(&self.couplings);
        } else {
            self.learned = self.couplings.clone();
        }
        let final_value = self.objective()?;
        Ok(FitReport {
            anneal: Vec::new(),
            convergence: options.convergence(),
            optim: report,
            initial_value,
            final_value,
            n_free,
            jitter: self.predictor_jitter(),
        })
    }
}

/// An objective that can be evaluated with a typed error (the model's own and the
/// back-constrained one).
trait Evaluate: gp_optim::Objective {
    fn evaluate_at(&mut self, x: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError>;
}

impl Evaluate for crate::CgpdmObjective<'_> {
    fn evaluate_at(&mut self, x: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError> {
        self.evaluate(x, grad)
    }
}

impl Evaluate for crate::BackConstrainedObjective<'_> {
    fn evaluate_at(&mut self, x: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError> {
        self.evaluate(x, grad)
    }
}

/// Checks the start `x0` (a finite value and gradient) and runs the optimiser of `options`
/// from it; returns its report and the value at the start.
fn run_from(
    objective: &mut impl Evaluate,
    x0: &[f64],
    options: &FitOptions,
    observer: &mut impl Observer,
) -> Result<(Report, f64), CgpdmError> {
    let mut g = vec![0.0; x0.len()];
    let initial_value = objective.evaluate_at(x0, &mut g)?;
    if let Some(i) = g.iter().position(|v| !v.is_finite()) {
        return Err(CgpdmError::NonFiniteObjective(format!(
            "the start (gradient entry {i})"
        )));
    }
    let report = if x0.is_empty() {
        Report {
            x: Vec::new(),
            value: initial_value,
            trace: vec![initial_value],
            iterations: 0,
            evaluations: 1,
            stop: gp_optim::StopReason::ZeroGradient,
        }
    } else {
        options.optimizer.run(objective, x0, observer)?
    };
    Ok((report, initial_value))
}
