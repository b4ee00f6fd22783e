//! Rasmussen's `minimize.m`: Polak-Ribière conjugate gradients with a Wolfe-Powell line
//! search by cubic extrapolation and quadratic/cubic interpolation.

use crate::convergence::Monitor;
use crate::evaluator::Evaluator;
use crate::vector::{dot, negate_into, scale_sub, step_into};
use crate::{Control, Convergence, Objective, Observer, OptimError, Progress, Report, StopReason};

/// Don't re-evaluate within `INT` times the current bracket of its ends.
const INT: f64 = 0.1;
/// Extrapolate at most `EXT` times the current step.
const EXT: f64 = 3.0;
/// At most `MAX` function evaluations per line search.
const MAX: usize = 20;
/// The next initial step is scaled by the slope ratio, but by at most `RATIO`.
const RATIO: f64 = 10.0;
/// Curvature condition of the Wolfe-Powell conditions: |φ'(t)| ≤ −SIG φ'(0).
const SIG: f64 = 0.1;
/// Sufficient-decrease condition: φ(t) ≤ φ(0) + RHO t φ'(0).
const RHO: f64 = SIG / 2.0;

/// How long [`minimize`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Length {
    /// At most this many line searches (minimize.m's positive `length`).
    LineSearches(usize),
    /// At most this many function evaluations, counting the one at `x0`
    /// (minimize.m's negative `length`). Must be at least 1.
    Evaluations(usize),
}

/// Options of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeOptions {
    /// The run length, as line searches or as function evaluations.
    pub length: Length,
    /// minimize.m's `red`: the first line search tries the step `red / (1 + |∇f(x0)|²)`
    /// along −∇f(x0), i.e. the value is expected to drop by about `red`. Positive, finite.
    pub reduction: f64,
    /// A windowed convergence rule tested after every line search ([`Convergence`]; `None`:
    /// run to the limit unless the line search fails or the gradient vanishes).
    pub convergence: Option<Convergence>,
}

impl Default for MinimizeOptions {
    /// 100 line searches, `reduction` 1, no convergence rule.
    fn default() -> Self {
        MinimizeOptions {
            length: Length::LineSearches(100),
            reduction: 1.0,
            convergence: None,
        }
    }
}

impl MinimizeOptions {
    /// minimize.m's sign convention: a positive `length` is a number of line searches, a
    /// negative one minus a number of function evaluations (0 means no line search).
    /// `reduction` is 1.
    pub fn from_length(length: i64) -> Self {
        let n = usize::try_from(length.unsigned_abs()).unwrap_or(usize::MAX);
        let length = if length < 0 {
            Length::Evaluations(n)
        } else {
            Length::LineSearches(n)
        };
        MinimizeOptions {
            length,
            reduction: 1.0,
            convergence: None,
        }
    }

    /// The same options with another initial reduction `red`.
    pub fn with_reduction(mut self, reduction: f64) -> Self {
        self.reduction = reduction;
        self
    }
}

/// The per-run buffers, allocated once.
struct Buffers {
    /// Current point X.
    x: Vec<f64>,
    /// ∇f(X).
    df0: Vec<f64>,
    /// Search direction s.
    s: Vec<f64>,
    /// Best point of the current line search (X0), and its gradient.
    x_ls: Vec<f64>,
    df_ls: Vec<f64>,
    /// Trial point X + x3·s and its gradient.
    xt: Vec<f64>,
    df3: Vec<f64>,
}

/// Minimises `f` from `x0` with Rasmussen's `minimize.m` algorithm.
///
/// Polak-Ribière conjugate gradients, s ← (|g₁|² − g₀·g₁)/|g₀|² · s − g₁ (falling back to
/// steepest descent when that is not a descent direction), with a line search along s that
/// extrapolates by cubic fits (at most `EXT` = 3 times the current step, at least `INT` = 0.1
/// beyond it) until the Wolfe-Powell conditions can be bracketed, then interpolates
/// (quadratic if the bracket's far value is above φ(0), otherwise cubic, never within `INT`
/// of the bracket's ends) until
/// φ(t) ≤ φ(0) + ρ t φ'(0) and |φ'(t)| ≤ −σ φ'(0), with σ = 0.1, ρ = σ/2, using at most
/// 20 evaluations per search. The next initial step is the last one times the slope ratio
/// φ'₀(old)/φ'₀(new), at most 10. A line search that fails restarts from the best point it saw
/// along steepest descent; two failures in a row stop the run.
///
/// A trial point where f or ∇f is not finite is treated as "not allowed": while
/// extrapolating the step is halved and re-tried; while interpolating the point becomes the
/// new upper end of the bracket and the next trial bisects the bracket. The returned point is
/// the best one evaluated.
///
/// The observer is called after every line search. Stops with
/// [`StopReason::MaxIterations`] / [`StopReason::MaxEvaluations`] at the limit,
/// [`StopReason::ZeroGradient`] when the gradient is exactly zero (at once if it is zero at
/// `x0`), [`StopReason::RelativeChange`] / [`StopReason::SmallGradient`] by the rule
/// `convergence`, [`StopReason::LineSearchFailed`] after two failed line searches in a row, or
/// [`StopReason::Observer`].
///
/// Where the objective is finite and ∇f never exactly zero, it evaluates the points that
/// minimize.m (2006 version) evaluates: `tests/reference_traces.rs` checks them against runs
/// of the original under GNU Octave, to 1e-10 relative (they agree to the bit). It differs
/// on purpose in four places:
/// - at an exactly zero gradient it stops; minimize.m goes on with direction 0, evaluating the
///   same point until two line searches have failed;
/// - it backs off from non-finite trial points as described above; minimize.m means to bisect
///   while extrapolating, but its guard `error('')` raises nothing (an empty message is a
///   no-op in MATLAB and Octave), so it extrapolates on from a NaN, and it has no guard while
///   interpolating;
/// - [`Report::trace`] has an entry after every line search, a failed one included (the best
///   value it saw); minimize.m's `fX` has entries for successful ones only;
/// - it returns the best point evaluated; minimize.m its current point.
///
/// # Errors
/// [`OptimError`] if `x0` is empty or not finite, f or ∇f is not finite at `x0`, or
/// `reduction` is not positive and finite, the limit is `Evaluations(0)`, or the convergence
/// rule is invalid ([`Convergence::check`]).
pub fn minimize<F, O>(
    f: &mut F,
    x0: &[f64],
    opts: &MinimizeOptions,
    observer: &mut O,
) -> Result<Report, OptimError>
where
    F: Objective + ?Sized,
    O: Observer + ?Sized,
{
    if !(opts.reduction.is_finite() && opts.reduction > 0.0) {
        return Err(OptimError::InvalidOption {
            name: "MinimizeOptions::reduction",
            value: opts.reduction,
            expected: "a positive finite number",
        });
    }
    let (count_evaluations, limit) = match opts.length {
        Length::LineSearches(n) => (false, n),
        Length::Evaluations(0) => {
            return Err(OptimError::InvalidOption {
                name: "MinimizeOptions::length (Evaluations)",
                value: 0.0,
                expected: "at least 1 evaluation (the one at x0)",
            });
        }
        Length::Evaluations(n) => (true, n),
    };
    let limit_reason = if count_evaluations {
        StopReason::MaxEvaluations
    } else {
        StopReason::MaxIterations
    };

    let n = x0.len();
    let mut b = Buffers {
        x: x0.to_vec(),
        df0: vec![0.0; n],
        s: vec![0.0; n],
        x_ls: vec![0.0; n],
        df_ls: vec![0.0; n],
        xt: vec![0.0; n],
        df3: vec![0.0; n],
    };
    let (mut ev, mut f0) = Evaluator::start(f, x0, &mut b.df0)?;
    let mut monitor = Monitor::new(opts.convergence, f0)?;
    let mut trace = vec![f0];
    // `i` is minimize.m's run-length counter: line searches or evaluations.
    let mut i: usize = usize::from(count_evaluations);
    let mut iterations = 0;

    let stop = 'run: {
        if dot(&b.df0, &b.df0) == 0.0 {
            break 'run StopReason::ZeroGradient;
        }
        negate_into(&mut b.s, &b.df0);
        let mut d0 = -dot(&b.s, &b.s);
        let mut x3 = opts.reduction / (1.0 - d0);
        let mut ls_failed = false;

        while i < limit {
            i += usize::from(!count_evaluations);
            b.x_ls.copy_from_slice(&b.x);
            b.df_ls.copy_from_slice(&b.df0);
            let mut f_ls = f0;
            let mut m = if count_evaluations {
                MAX.min(limit - i)
            } else {
                MAX
            };

            // Extrapolation. Point 2 is reset to the origin of the line each round, as in
            // minimize.m, so each cubic fit uses φ(0), φ'(0) and the latest trial.
            let (mut x2, mut f2, mut d2);
            let mut f3;
            let mut d3;
            loop {
                x2 = 0.0;
                f2 = f0;
                d2 = d0;
                f3 = f0;
                let mut success = false;
                while !success && m > 0 {
                    m -= 1;
                    i += usize::from(count_evaluations);
                    step_into(&mut b.xt, &b.x, x3, &b.s);
                    match ev.eval(&b.xt, &mut b.df3) {
                        Some(v) => {
                            f3 = v;
                            success = true;
                        }
                        None => x3 = (x2 + x3) / 2.0, // not allowed: halve and retry
                    }
                }
                if success {
                    if f3 < f_ls {
                        b.x_ls.copy_from_slice(&b.xt);
                        b.df_ls.copy_from_slice(&b.df3);
                        f_ls = f3;
                    }
                    d3 = dot(&b.df3, &b.s);
                } else {
                    // Every trial was rejected: keep φ(0) so that the search fails below.
                    b.df3.copy_from_slice(&b.df0);
                    d3 = d0;
                }
                if d3 > SIG * d0 || f3 > f0 + x3 * RHO * d0 || m == 0 {
                    break;
                }
                let (x1, f1, d1) = (x2, f2, d2);
                x2 = x3;
                f2 = f3;
                d2 = d3;
                let a = 6.0 * (f1 - f2) + 3.0 * (d2 + d1) * (x2 - x1);
                let bb = 3.0 * (f2 - f1) - (2.0 * d1 + d2) * (x2 - x1);
                let disc = bb * bb - a * d1 * (x2 - x1);
                // (x2 − x1)² first, as minimize.m's `d1*(x2-x1)^2`: the grouping sets the
                // last bit, and the reference traces pin it.
                x3 = x1 - d1 * ((x2 - x1) * (x2 - x1)) / (bb + disc.sqrt());
                if disc < 0.0 || !x3.is_finite() || x3 < 0.0 || x3 > x2 * EXT {
                    x3 = x2 * EXT; // numerical problem, wrong sign or too far: maximum step
                } else if x3 < x2 + INT * (x2 - x1) {
                    x3 = x2 + INT * (x2 - x1); // too close to the previous point
                }
            }

            // Interpolation inside the bracket [x2, x4].
            let (mut x4, mut f4, mut d4) = (x3, f3, d3);
            while (d3.abs() > -SIG * d0 || f3 > f0 + x3 * RHO * d0) && m > 0 {
                if d3 > 0.0 || f3 > f0 + x3 * RHO * d0 {
                    x4 = x3;
                    f4 = f3;
                    d4 = d3;
                } else {
                    x2 = x3;
                    f2 = f3;
                    d2 = d3;
                }
                let w = x4 - x2;
                if f4 == f64::INFINITY {
                    x3 = (x2 + x4) / 2.0; // the far end was not allowed: bisect
                } else if f4 > f0 {
                    x3 = x2 - (0.5 * d2 * (w * w)) / (f4 - f2 - d2 * w); // quadratic
                } else {
                    let a = 6.0 * (f2 - f4) / w + 3.0 * (d4 + d2); // cubic
                    let bb = 3.0 * (f4 - f2) - (2.0 * d2 + d4) * w;
                    x3 = x2 + ((bb * bb - a * d2 * (w * w)).sqrt() - bb) / a;
                }
                if !x3.is_finite() {
                    x3 = (x2 + x4) / 2.0;
                }
                x3 = x3.min(x4 - INT * w).max(x2 + INT * w);
                step_into(&mut b.xt, &b.x, x3, &b.s);
                match ev.eval(&b.xt, &mut b.df3) {
                    Some(v) => {
                        f3 = v;
                        d3 = dot(&b.df3, &b.s);
                        if f3 < f_ls {
                            b.x_ls.copy_from_slice(&b.xt);
                            b.df_ls.copy_from_slice(&b.df3);
                            f_ls = f3;
                        }
                    }
                    None => {
                        // Not allowed: infinitely bad, rising; becomes the bracket's far end.
                        f3 = f64::INFINITY;
                        d3 = f64::INFINITY;
                    }
                }
                m -= 1;
                i += usize::from(count_evaluations);
            }

            iterations += 1;
            let line_search_ok = d3.abs() < -SIG * d0 && f3 < f0 + x3 * RHO * d0;
            let mut finished = None;
            if line_search_ok {
                b.x.copy_from_slice(&b.xt);
                f0 = f3;
                let g33 = dot(&b.df3, &b.df3);
                let g03 = dot(&b.df0, &b.df3);
                let g00 = dot(&b.df0, &b.df0);
                scale_sub(&mut b.s, (g33 - g03) / g00, &b.df3); // Polak-Ribière
                std::mem::swap(&mut b.df0, &mut b.df3);
                let d_old = d0;
                d0 = dot(&b.df0, &b.s);
                if d0 > 0.0 {
                    negate_into(&mut b.s, &b.df0);
                    d0 = -dot(&b.s, &b.s);
                }
                x3 *= RATIO.min(d_old / (d0 - f64::MIN_POSITIVE));
                ls_failed = false;
                if g33 == 0.0 {
                    finished = Some(StopReason::ZeroGradient);
                }
            } else {
                // Restore the best point of this line search and try steepest descent.
                std::mem::swap(&mut b.x, &mut b.x_ls);
                std::mem::swap(&mut b.df0, &mut b.df_ls);
                f0 = f_ls;
                if ls_failed || i > limit {
                    finished = Some(StopReason::LineSearchFailed);
                } else if dot(&b.df0, &b.df0) == 0.0 {
                    finished = Some(StopReason::ZeroGradient);
                } else {
                    negate_into(&mut b.s, &b.df0);
                    d0 = -dot(&b.s, &b.s);
                    x3 = 1.0 / (1.0 - d0);
                    ls_failed = true;
                }
            }
            trace.push(f0);
            if finished.is_none() {
                finished = monitor.after_iteration(ev.best_value(), &b.df0);
            }
            let progress = Progress {
                iteration: iterations,
                evaluations: ev.evaluations(),
                value: ev.best_value(),
                x: &b.x,
            };
            let control = observer.observe(&progress);
            if let Some(reason) = finished {
                break 'run reason;
            }
            if control == Control::Stop {
                break 'run StopReason::Observer;
            }
        }
        limit_reason
    };

    let evaluations = ev.evaluations();
    let (x, value) = ev.into_best();
    Ok(Report {
        x,
        value,
        trace,
        iterations,
        evaluations,
        stop,
    })
}
