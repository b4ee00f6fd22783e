//! A convergence rule over a window of iterations, shared by both optimisers ([`Convergence`]).

use crate::{OptimError, StopReason};

/// When an optimiser stops before its iteration limit.
///
/// After iteration k (with f*_k the best value so far and g_k the gradient at the current
/// point, n coordinates) the run stops as converged when either test that is switched on holds:
///
/// ```text
/// relative change:  k ≥ W  and  f*_{k−W} − f*_k ≤ τ_f · max(|f*_k|, 1)     (StopReason::RelativeChange)
/// gradient:         √(|g_k|²/n) ≤ τ_g                                       (StopReason::SmallGradient)
/// ```
///
/// The first says "the last W iterations together bought less than a fraction τ_f of the
/// objective" (the `max(·, 1)` keeps it meaningful for objectives near 0); the second is an
/// RMS gradient test. A tolerance of 0 switches its test off. Both are tested after every
/// iteration (SCG: accepted or rejected step; minimize: line search), before the iteration
/// limit.
///
/// ```
/// use gp_optim::{scg, Convergence, ScgOptions, StopReason};
///
/// // f(x) = Σ i·x_i², minimum 0 at the origin.
/// let mut f = |x: &[f64], g: &mut [f64]| {
///     let mut v = 0.0;
///     for (i, (xi, gi)) in x.iter().zip(g.iter_mut()).enumerate() {
///         v += (i + 1) as f64 * xi * xi;
///         *gi = 2.0 * (i + 1) as f64 * xi;
///     }
///     v
/// };
/// let opts = ScgOptions {
///     tol_x: 0.0,
///     tol_f: 0.0,
///     convergence: Some(Convergence::relative(5, 0.0).with_gradient_rms(1e-6)),
///     ..ScgOptions::default()
/// };
/// let r = scg(&mut f, &[1.0, -2.0, 0.5], &opts, &mut ())?;
/// assert_eq!(r.stop, StopReason::SmallGradient);
/// assert!(r.stop.is_converged() && r.value < 1e-12);
/// # Ok::<(), gp_optim::OptimError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convergence {
    /// W, the number of iterations the relative change is measured over (≥ 1).
    pub window: usize,
    /// τ_f: stop when the best value fell by at most τ_f · max(|f|, 1) over the last W
    /// iterations (0: off).
    pub relative_change: f64,
    /// τ_g: stop when the RMS gradient √(|∇f|²/n) at the current point is at most τ_g (0: off).
    pub gradient_rms: f64,
}

impl Convergence {
    /// The rule with window `window`, relative change `relative_change` and no gradient test.
    pub fn relative(window: usize, relative_change: f64) -> Self {
        Self {
            window,
            relative_change,
            gradient_rms: 0.0,
        }
    }

    /// The same rule with the RMS-gradient test at `gradient_rms`.
    #[must_use]
    pub fn with_gradient_rms(mut self, gradient_rms: f64) -> Self {
        self.gradient_rms = gradient_rms;
        self
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`OptimError::InvalidOption`] for a window of 0 or a tolerance that is negative, NaN or
    /// infinite.
    pub fn check(&self) -> Result<(), OptimError> {
        if self.window == 0 {
            return Err(OptimError::InvalidOption {
                name: "Convergence::window",
                value: 0.0,
                expected: "at least 1 iteration",
            });
        }
        for (name, value) in [
            ("Convergence::relative_change", self.relative_change),
            ("Convergence::gradient_rms", self.gradient_rms),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(OptimError::InvalidOption {
                    name,
                    value,
                    expected: "a finite number ≥ 0 (0 switches the test off)",
                });
            }
        }
        Ok(())
    }

    /// A one-line description, e.g. "relative change ≤ 1e-5 over 50 iterations".
    pub fn describe(&self, reason: StopReason) -> String {
        match reason {
            StopReason::RelativeChange => format!(
                "relative change of the objective ≤ {:e} over {} iterations",
                self.relative_change, self.window
            ),
            StopReason::SmallGradient => {
                format!("RMS gradient ≤ {:e}", self.gradient_rms)
            }
            other => format!("{other:?}"),
        }
    }
}

/// Applies a [`Convergence`] rule during a run: a ring buffer of the last W best values,
/// allocated once.
#[derive(Debug)]
pub(crate) struct Monitor {
    rule: Option<Convergence>,
    values: Vec<f64>,
    seen: usize,
}

impl Monitor {
    /// A monitor for `rule` (`None`: never stops), started at the value `f0`.
    pub(crate) fn new(rule: Option<Convergence>, f0: f64) -> Result<Self, OptimError> {
        let len = match rule {
            Some(r) => {
                r.check()?;
                r.window
            }
            None => 0,
        };
        Ok(Self {
            rule,
            values: vec![f0; len],
            seen: 0,
        })
    }

    /// Records iteration k's best value and tests the rule with the gradient `grad` at the
    /// current point.
    pub(crate) fn after_iteration(&mut self, best: f64, grad: &[f64]) -> Option<StopReason> {
        let rule = self.rule?;
        self.seen += 1;
        let len = self.values.len();
        // values[k mod W] holds f*_k, so before it is overwritten it holds f*_{k−W} (f*_0 = f0
        // fills every slot at the start).
        let slot = self.seen % len;
        let old = self.values[slot];
        self.values[slot] = best;
        if rule.gradient_rms > 0.0 && !grad.is_empty() {
            let ss: f64 = grad.iter().map(|g| g * g).sum();
            if (ss / grad.len() as f64).sqrt() <= rule.gradient_rms {
                return Some(StopReason::SmallGradient);
            }
        }
        if rule.relative_change > 0.0
            && self.seen >= rule.window
            && old - best <= rule.relative_change * best.abs().max(1.0)
        {
            return Some(StopReason::RelativeChange);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_compares_with_the_value_w_iterations_back() {
        let rule = Convergence::relative(3, 0.1);
        let mut m = Monitor::new(Some(rule), 100.0).unwrap();
        // f*_1..f*_3 = 90, 80, 79: at k = 3, f*_0 − f*_3 = 21 > 0.1·79.
        assert_eq!(m.after_iteration(90.0, &[]), None);
        assert_eq!(m.after_iteration(80.0, &[]), None);
        assert_eq!(m.after_iteration(79.0, &[]), None);
        // k = 4: f*_1 − f*_4 = 90 − 78 = 12 > 7.8: go on; k = 5: 80 − 77 = 3 ≤ 7.7: stop.
        assert_eq!(m.after_iteration(78.0, &[]), None);
        assert_eq!(
            m.after_iteration(77.0, &[]),
            Some(StopReason::RelativeChange)
        );
    }

    #[test]
    fn the_gradient_test_uses_the_rms() {
        let rule = Convergence::relative(10, 0.0).with_gradient_rms(0.5);
        let mut m = Monitor::new(Some(rule), 1.0).unwrap();
        // RMS of (0.6, 0.6) = 0.6 > 0.5; of (0.6, 0.3) = 0.474 ≤ 0.5.
        assert_eq!(m.after_iteration(1.0, &[0.6, 0.6]), None);
        assert_eq!(
            m.after_iteration(1.0, &[0.6, 0.3]),
            Some(StopReason::SmallGradient)
        );
        let mut off = Monitor::new(None, 1.0).unwrap();
        assert_eq!(off.after_iteration(1.0, &[0.0]), None);
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(Convergence::relative(0, 1e-3).check().is_err());
        assert!(Convergence::relative(5, -1.0).check().is_err());
        assert!(Convergence::relative(5, f64::NAN).check().is_err());
        assert!(
            Convergence::relative(5, 0.0)
                .with_gradient_rms(f64::INFINITY)
                .check()
                .is_err()
        );
        assert!(Convergence::relative(5, 0.0).check().is_ok());
    }
}
