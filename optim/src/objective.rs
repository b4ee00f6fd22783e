//! The [`Objective`] trait, the [`Observer`] hook and the [`Report`] both optimisers return.

/// A differentiable function of a flat parameter vector.
///
/// `value_and_gradient` writes ∂f/∂x into `grad` (same length as `x`) and returns f(x).
/// A non-finite return value (NaN or ±∞) means "this point is not allowed": the
/// optimisers treat it as infinitely bad and back off, they never step onto it.
pub trait Objective {
    /// Evaluates f(x) and writes its gradient into `grad`.
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64;
}

impl<F> Objective for F
where
    F: FnMut(&[f64], &mut [f64]) -> f64,
{
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        self(x, grad)
    }
}

/// What an optimiser tells its observer after each iteration.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// Iterations (line searches for `minimize`, accepted or rejected steps for `scg`) so far.
    pub iteration: usize,
    /// Function evaluations so far.
    pub evaluations: usize,
    /// Best value so far.
    pub value: f64,
    /// The current point.
    pub x: &'a [f64],
}

/// Whether the optimiser should go on after an observer call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now and report the best point so far ([`StopReason::Observer`]).
    Stop,
}

/// A per-iteration callback, for progress bars and logging.
pub trait Observer {
    /// Called once per iteration.
    fn observe(&mut self, progress: &Progress<'_>) -> Control;
}

/// The observer that does nothing.
impl Observer for () {
    fn observe(&mut self, _: &Progress<'_>) -> Control {
        Control::Continue
    }
}

/// Any `FnMut(&Progress) -> Control` is an observer.
impl<F> Observer for F
where
    F: FnMut(&Progress<'_>) -> Control,
{
    fn observe(&mut self, progress: &Progress<'_>) -> Control {
        self(progress)
    }
}

/// Why an optimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The iteration (line-search) limit was reached.
    MaxIterations,
    /// The function-evaluation limit was reached.
    MaxEvaluations,
    /// Converged: the step and the change in value fell below the tolerances (SCG).
    Converged,
    /// Converged by the windowed rule of [`crate::Convergence`]: the best value fell by less
    /// than the relative tolerance over the window.
    RelativeChange,
    /// Converged by the gradient test of [`crate::Convergence`]: the RMS gradient fell below its
    /// tolerance.
    SmallGradient,
    /// The gradient vanished (exactly, or below machine precision).
    ZeroGradient,
    /// The line search failed twice in a row, or no progress is possible (minimize.m's exit).
    LineSearchFailed,
    /// The observer asked to stop.
    Observer,
}

impl StopReason {
    /// Whether the run stopped because it converged ([`StopReason::Converged`],
    /// [`StopReason::RelativeChange`], [`StopReason::SmallGradient`] or
    /// [`StopReason::ZeroGradient`]) rather than at a limit, a failed line search or the
    /// observer's request.
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            StopReason::Converged
                | StopReason::RelativeChange
                | StopReason::SmallGradient
                | StopReason::ZeroGradient
        )
    }
}

/// The outcome of an optimisation run.
#[derive(Debug, Clone)]
pub struct Report {
    /// The best point seen (never worse than the start).
    pub x: Vec<f64>,
    /// f at `x`.
    pub value: f64,
    /// The value after each iteration, starting with f(x0).
    pub trace: Vec<f64>,
    /// Iterations performed.
    pub iterations: usize,
    /// Function evaluations performed.
    pub evaluations: usize,
    /// Why it stopped.
    pub stop: StopReason,
}
