//! Counting evaluations, rejecting non-finite points and tracking the best point seen.

use crate::{Objective, OptimError};

/// Wraps an objective: counts evaluations, reports non-finite results as `None`, and
/// remembers the best finite point seen (the point an optimiser returns).
pub(crate) struct Evaluator<'a, F: Objective + ?Sized> {
    f: &'a mut F,
    evaluations: usize,
    best_x: Vec<f64>,
    best_value: f64,
}

impl<'a, F: Objective + ?Sized> Evaluator<'a, F> {
    /// Checks `x0`, evaluates the objective there (one evaluation) and writes the gradient
    /// into `grad`. Errors if `x0` is empty or non-finite, or if f or ∇f is non-finite at `x0`.
    pub(crate) fn start(
        f: &'a mut F,
        x0: &[f64],
        grad: &mut [f64],
    ) -> Result<(Self, f64), OptimError> {
        if x0.is_empty() {
            return Err(OptimError::EmptyStart);
        }
        if let Some((index, &value)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OptimError::NonFiniteStart { index, value });
        }
        let value = f.value_and_gradient(x0, grad);
        if !value.is_finite() {
            return Err(OptimError::NonFiniteValueAtStart { value });
        }
        if let Some((index, &value)) = grad.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OptimError::NonFiniteGradientAtStart { index, value });
        }
        let ev = Evaluator {
            f,
            evaluations: 1,
            best_x: x0.to_vec(),
            best_value: value,
        };
        Ok((ev, value))
    }

    /// Evaluates f at `x`, writing ∇f into `grad`. Returns `None` (the point is not
    /// allowed) if the value or any gradient component is non-finite.
    pub(crate) fn eval(&mut self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        self.evaluations += 1;
        let value = self.f.value_and_gradient(x, grad);
        if !value.is_finite() || grad.iter().any(|g| !g.is_finite()) {
            return None;
        }
        if value < self.best_value {
            self.best_value = value;
            self.best_x.copy_from_slice(x);
        }
        Some(value)
    }

    /// Evaluations so far.
    pub(crate) fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// The best value seen so far.
    pub(crate) fn best_value(&self) -> f64 {
        self.best_value
    }

    /// The best point and its value, consuming the evaluator.
    pub(crate) fn into_best(self) -> (Vec<f64>, f64) {
        (self.best_x, self.best_value)
    }
}
