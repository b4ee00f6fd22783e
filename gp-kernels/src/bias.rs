//! The bias (constant) kernel k(x, x') = v.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{
    Eval, Part, backprop_constant_diag, check_fixed_len, same_width, sum_symmetric_lower,
};

/// Constant kernel k(x, x') = v. Flat parameters: `[ln v]`. Reads no column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bias {
    log_variance: f64,
    fixed: Vec<bool>,
}

const NAME: &str = "bias";

impl Bias {
    /// Bias with variance v (natural units).
    pub fn new(variance: f64) -> Self {
        Self {
            log_variance: variance.ln(),
            fixed: vec![false],
        }
    }

    /// The variance v.
    pub fn variance(&self) -> f64 {
        self.log_variance.exp()
    }
}

/// Σ_ij g_ij.
fn sum_all(g: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..g.ncols() {
        for i in 0..g.nrows() {
            s += g[(i, j)];
        }
    }
    s
}

impl Eval for Bias {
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
        part: Part,
    ) -> Result<(), KernelError> {
        if part == Part::Full {
            return self.add_cross(x, x, alpha, out);
        }
        let v = alpha * self.variance();
        let n = x.nrows();
        for j in 0..n {
            for i in j..n {
                out[(i, j)] += v;
            }
        }
        Ok(())
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        same_width(NAME, a, b)?;
        let v = alpha * self.variance();
        for j in 0..b.nrows() {
            for i in 0..a.nrows() {
                out[(i, j)] += v;
            }
        }
        Ok(())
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

    fn backprop_gram(
        &self,
        _x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        let total = match part {
            Part::Full => sum_all(g),
            Part::Lower => sum_symmetric_lower(g),
        };
        let d = alpha * self.variance() * total;
        dtheta[0] += d;
        Ok(d)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        _db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        // No input dependence: no dL/dA or dL/dB.
        same_width(NAME, a, b)?;
        self.backprop_gram(a, g, alpha, dtheta, da, Part::Full)
    }
}
