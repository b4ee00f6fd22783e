//! Møller's scaled conjugate gradients, as in Netlab's `scg.m`.

use crate::convergence::Monitor;
use crate::evaluator::Evaluator;
use crate::vector::{diff_dot, dot, negate_into, scale_sub, step_into};
use crate::{Control, Convergence, Objective, Observer, OptimError, Progress, Report, StopReason};

/// Step of the finite-difference Hessian-vector product: σ = σ₀/|d|.
const SIGMA0: f64 = 1.0e-4;
/// Smallest scale (Levenberg-Marquardt parameter) λ.
const BETA_MIN: f64 = 1.0e-15;
/// Largest scale λ.
const BETA_MAX: f64 = 1.0e100;

/// Options of [`scg`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScgOptions {
    /// Maximum number of iterations (accepted or rejected steps). Each costs one or two
    /// evaluations.
    pub max_iterations: usize,
    /// Convergence needs the largest step component `max |α d|` of an accepted step below
    /// `tol_x` (scg.m's `options(2)`) ...
    pub tol_x: f64,
    /// ... and the change of value `|Δf|` of that step below `tol_f` (scg.m's `options(3)`).
    pub tol_f: f64,
    /// A windowed convergence rule tested after every iteration ([`Convergence`]; `None`:
    /// only the tests above).
    pub convergence: Option<Convergence>,
}

impl Default for ScgOptions {
    /// 1000 iterations, `tol_x` = 1e-8, `tol_f` = 1e-8 (Netlab's defaults are 1e-4: tighter
    /// here because GP objectives are flat near their optima), no windowed rule.
    fn default() -> Self {
        ScgOptions {
            max_iterations: 1000,
            tol_x: 1e-8,
            tol_f: 1e-8,
            convergence: None,
        }
    }
}

/// Per-run buffers, allocated once.
struct Buffers {
    x: Vec<f64>,
    d: Vec<f64>,
    grad_new: Vec<f64>,
    grad_old: Vec<f64>,
    x_plus: Vec<f64>,
    grad_plus: Vec<f64>,
    x_new: Vec<f64>,
    grad_trial: Vec<f64>,
}

/// Minimises `f` from `x0` with Møller's scaled conjugate gradients (Møller 1993; Netlab
/// `scg.m`).
///
/// Each iteration along the direction d (μ = dᵀg, κ = dᵀd, restarting with d = −g when
/// μ ≥ 0) estimates the curvature γ = dᵀ(∇f(x + σd) − ∇f(x))/σ with σ = 10⁻⁴/√κ, scales it
/// with the trust parameter λ: δ = γ + λκ (if δ ≤ 0 then δ = λκ, λ ← λ − γ/κ), and tries
/// x + αd with α = −μ/δ. The comparison ratio Δ = 2(f(x + αd) − f(x))/(αμ) accepts the step
/// when Δ ≥ 0; λ is multiplied by 4 when Δ < 0.25 and halved when Δ > 0.75, kept in
/// [10⁻¹⁵, 10¹⁰⁰]. After an accepted step the direction is d ← ((g_old − g)ᵀg/μ)·d − g,
/// restarted as −g every `x0.len()` accepted steps.
///
/// A trial point where f or ∇f is not finite counts as a rejected step (Δ = −∞), so λ grows
/// and the step shrinks. If the curvature probe x + σd is not allowed, the backward probe
/// x − σd is used, and if that is not allowed either the curvature is taken as 0 (λ alone sets
/// the step). The returned point is the best one evaluated.
///
/// Stops with [`StopReason::Converged`] when an accepted step has `max |α d| < tol_x` and
/// `|Δf| < tol_f` (both, as scg.m), [`StopReason::RelativeChange`] or
/// [`StopReason::SmallGradient`] by the rule `convergence` (tested after every iteration, with
/// the gradient at the current point), [`StopReason::ZeroGradient`] when κ = |d|² falls below
/// machine epsilon (as scg.m; at once if ∇f(x0) is that small) or the gradient is exactly
/// zero, [`StopReason::MaxIterations`], or [`StopReason::Observer`]. The observer is called
/// after every iteration.
///
/// Where the objective is finite, it evaluates the points that Netlab 3.3's scg.m evaluates
/// (`tests/reference_traces.rs` checks them against runs of the original under GNU Octave, to
/// 1e-10 relative; they agree to the bit), with f and ∇f evaluated together where scg.m calls
/// them separately. It differs on
/// purpose at non-finite points, handled as above: at a NaN trial scg.m's Δ is NaN, which
/// leaves λ unchanged, so it tries the same point again until its iterations run out. It
/// returns the best point evaluated; scg.m its current point.
///
/// # Errors
/// [`OptimError`] if `x0` is empty or not finite, f or ∇f is not finite at `x0`, or a
/// tolerance is negative or NaN, or the convergence rule is invalid ([`Convergence::check`]).
pub fn scg<F, O>(
    f: &mut F,
    x0: &[f64],
    opts: &ScgOptions,
    observer: &mut O,
) -> Result<Report, OptimError>
where
    F: Objective + ?Sized,
    O: Observer + ?Sized,
{
    for (name, value) in [
        ("ScgOptions::tol_x", opts.tol_x),
        ("ScgOptions::tol_f", opts.tol_f),
    ] {
        if value.is_nan() || value < 0.0 {
            return Err(OptimError::InvalidOption {
                name,
                value,
                expected: "a non-negative number",
            });
        }
    }
    let n = x0.len();
    let mut b = Buffers {
        x: x0.to_vec(),
        d: vec![0.0; n],
        grad_new: vec![0.0; n],
        grad_old: vec![0.0; n],
        x_plus: vec![0.0; n],
        grad_plus: vec![0.0; n],
        x_new: vec![0.0; n],
        grad_trial: vec![0.0; n],
    };
    let (mut ev, mut f_old) = Evaluator::start(f, x0, &mut b.grad_new)?;
    let mut monitor = Monitor::new(opts.convergence, f_old)?;
    let mut trace = vec![f_old];
    let mut iterations = 0;

    negate_into(&mut b.d, &b.grad_new);
    let mut success = true;
    let mut n_success = 0;
    let mut beta = 1.0;
    let (mut mu, mut kappa, mut gamma) = (0.0, 0.0, 0.0);

    let stop = 'run: {
        for _ in 0..opts.max_iterations {
            if success {
                mu = dot(&b.d, &b.grad_new);
                if mu >= 0.0 {
                    negate_into(&mut b.d, &b.grad_new);
                    mu = dot(&b.d, &b.grad_new);
                }
                kappa = dot(&b.d, &b.d);
                if kappa < f64::EPSILON {
                    break 'run StopReason::ZeroGradient;
                }
                let sigma = SIGMA0 / kappa.sqrt();
                gamma = curvature(&mut ev, &mut b, sigma);
            }
            let mut delta = gamma + beta * kappa;
            if delta <= 0.0 {
                delta = beta * kappa;
                beta -= gamma / kappa;
            }
            let alpha = -mu / delta;
            step_into(&mut b.x_new, &b.x, alpha, &b.d);
            let f_new = ev.eval(&b.x_new, &mut b.grad_trial);
            let comparison = match f_new {
                Some(v) => {
                    let c = 2.0 * (v - f_old) / (alpha * mu);
                    if c.is_nan() {
                        // αμ underflowed: accept only a step that does not increase f.
                        if v <= f_old { 0.0 } else { f64::NEG_INFINITY }
                    } else {
                        c
                    }
                }
                None => f64::NEG_INFINITY, // not allowed: reject, so λ grows
            };
            iterations += 1;
            let mut finished = None;
            success = comparison >= 0.0;
            if let (true, Some(f_new)) = (success, f_new) {
                n_success += 1;
                std::mem::swap(&mut b.x, &mut b.x_new);
                let max_step = b.d.iter().map(|di| (alpha * di).abs()).fold(0.0, f64::max);
                if max_step < opts.tol_x && (f_new - f_old).abs() < opts.tol_f {
                    finished = Some(StopReason::Converged);
                }
                f_old = f_new;
                std::mem::swap(&mut b.grad_old, &mut b.grad_new);
                std::mem::swap(&mut b.grad_new, &mut b.grad_trial);
                if finished.is_none() && dot(&b.grad_new, &b.grad_new) == 0.0 {
                    finished = Some(StopReason::ZeroGradient);
                }
            }
            trace.push(f_old);
            if finished.is_none() {
                finished = monitor.after_iteration(ev.best_value(), &b.grad_new);
            }
            if finished.is_none() {
                if comparison < 0.25 {
                    beta = (4.0 * beta).min(BETA_MAX);
                }
                if comparison > 0.75 {
                    beta = (0.5 * beta).max(BETA_MIN);
                }
                if n_success == n {
                    negate_into(&mut b.d, &b.grad_new);
                    n_success = 0;
                } else if success {
                    // scg.m's (g_old − g)ᵀg / μ, formed as written there: expanding it to
                    // g_oldᵀg − gᵀg cancels and rounds differently.
                    let gamma_pr = diff_dot(&b.grad_old, &b.grad_new, &b.grad_new) / mu;
                    scale_sub(&mut b.d, gamma_pr, &b.grad_new);
                }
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
        StopReason::MaxIterations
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

/// The curvature dᵀ H d ≈ dᵀ(∇f(x + σd) − ∇f(x))/σ, falling back to the backward difference
/// when x + σd is not allowed, and to 0 when x − σd is not allowed either.
fn curvature<F: Objective + ?Sized>(ev: &mut Evaluator<'_, F>, b: &mut Buffers, sigma: f64) -> f64 {
    for sign in [1.0, -1.0] {
        step_into(&mut b.x_plus, &b.x, sign * sigma, &b.d);
        if ev.eval(&b.x_plus, &mut b.grad_plus).is_some() {
            return sign * diff_dot(&b.grad_plus, &b.grad_new, &b.d) / sigma;
        }
    }
    0.0
}
