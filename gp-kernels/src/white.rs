//! White noise: σ² δ_ij on the index of the evaluation, not on the input values.
//!
//! The Gram matrix of any input set is σ² I, even where two rows of X are equal
//! (a repeated frame in a recording is a second noisy observation, not the same
//! random variable: a delta on input values would make such a Gram matrix
//! singular). A cross matrix between two input sets is 0: the noise of one
//! evaluation is independent of every other, so the δ term vanishes off the
//! training set (DESIGN.md, prediction). The diagonal is σ². Consequently
//! `gram(X) − cross(X, X)` is the white part σ² I, which the property tests check.
//! The kernel does not depend on its inputs, so dL/dX = 0.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{Eval, Part, backprop_constant_diag, check_fixed_len, same_width};

/// White-noise kernel σ² δ_ij (on the evaluation index): Gram σ² I, cross 0.
/// Flat parameters: `[ln σ²]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct White {
    log_variance: f64,
    fixed: Vec<bool>,
}

const NAME: &str = "white";

impl White {
    /// White noise with variance σ² (natural units).
    pub fn new(variance: f64) -> Self {
        Self {
            log_variance: variance.ln(),
            fixed: vec![false],
        }
    }

    /// The variance σ².
    pub fn variance(&self) -> f64 {
        self.log_variance.exp()
    }
}

impl Eval for White {
    fn name(&self) -> &'static str {
        NAME
    }

    fn input_dim(&self) -> Option<usize> {
        None
    }

    fn n_params(&self) -> usize {
        1
    }

    fn params_into(&self, out: &mut [f64]) {
        out[0] = self.log_variance;
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_variance = params[0];
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(format!("{prefix}{NAME}.variance"));
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        out.push(self.fixed.first().copied().unwrap_or(false));
    }

    fn mark_fixed(&mut self, _index: usize, fixed: bool) {
        self.fixed = vec![fixed];
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed = vec![fixed];
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        check_fixed_len(NAME, &self.fixed, 1)
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        (!self.log_variance.is_finite()).then_some((0, NAME))
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
        _part: Part,
    ) -> Result<(), KernelError> {
        // Only the diagonal: the same for every part.
        let v = alpha * self.variance();
        for j in 0..x.nrows() {
            out[(j, j)] += v;
        }
        Ok(())
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        _alpha: f64,
        _out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        // Independent noise between distinct evaluations: nothing to add.
        same_width(NAME, a, b)
    }

    fn add_diag(
        &self,
        _x: MatRef<'_, f64>,
        alpha: f64,
        out: &mut [f64],
    ) -> Result<(), KernelError> {
        let v = alpha * self.variance();
        out.iter_mut().for_each(|o| *o += v);
        Ok(())
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
        _part: Part,
    ) -> Result<f64, KernelError> {
        // Reads only the diagonal: the same for every part.
        let v = alpha * self.variance();
        let s: f64 = (0..x.nrows()).map(|j| g[(j, j)]).sum();
        dtheta[0] += v * s;
        Ok(v * s)
    }

    fn backprop_diag(
        &self,
        _x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        Ok(backprop_constant_diag(self.variance(), g, alpha, dtheta))
    }

    /// The whole kernel is its δ part.
    fn white_variance(&self) -> Result<f64, KernelError> {
        Ok(self.variance())
    }

    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        let d = alpha * self.variance();
        dtheta[0] += d;
        Ok(d)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        _g: MatRef<'_, f64>,
        _alpha: f64,
        _dtheta: &mut [f64],
        _da: MatMut<'_, f64>,
        _db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        // The cross matrix is 0 whatever σ² is: no gradient.
        same_width(NAME, a, b)?;
        Ok(0.0)
    }
}
