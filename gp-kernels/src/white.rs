//! White noise: k(x, x') = σ² when the rows x and x' are exactly equal, else 0.
//!
//! A Kronecker delta on inputs: Gram = σ² I for distinct training inputs,
//! cross(X, X) = Gram, and 0 between a training point and a new point. The
//! kernel is piecewise constant in its inputs, so dL/dX = 0.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{Eval, check_fixed_len, same_width};

/// White-noise kernel σ² δ(x, x'). Flat parameters: `[ln σ²]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct White {
    log_variance: f64,
    fixed: Vec<bool>,
}

const NAME: &str = "white";

/// Whether row `i` of `a` equals row `j` of `b` exactly.
#[inline]
fn rows_equal(a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize) -> bool {
    (0..a.ncols()).all(|c| a[(i, c)] == b[(j, c)])
}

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
    ) -> Result<(), KernelError> {
        let v = alpha * self.variance();
        for j in 0..x.nrows() {
            out[(j, j)] += v;
            for i in j + 1..x.nrows() {
                if rows_equal(x, i, x, j) {
                    out[(i, j)] += v;
                    out[(j, i)] += v;
                }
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
                if rows_equal(a, i, b, j) {
                    out[(i, j)] += v;
                }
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

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        let v = alpha * self.variance();
        let mut s = 0.0;
        for j in 0..x.nrows() {
            s += g[(j, j)];
            for i in j + 1..x.nrows() {
                if rows_equal(x, i, x, j) {
                    s += g[(i, j)] + g[(j, i)];
                }
            }
        }
        dtheta[0] += v * s;
        Ok(v * s)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _da: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        same_width(NAME, a, b)?;
        let v = alpha * self.variance();
        let mut s = 0.0;
        for j in 0..b.nrows() {
            for i in 0..a.nrows() {
                if rows_equal(a, i, b, j) {
                    s += g[(i, j)];
                }
            }
        }
        dtheta[0] += v * s;
        Ok(v * s)
    }
}
