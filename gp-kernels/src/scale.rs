//! Scaling by a factor: k(x, x') = c · k_inner(x, x').
//!
//! The factor is passed down as the accumulation scale, so no temporary is
//! needed; ∂L/∂ln c = <G, c K_inner>, which the inner node returns from its
//! back-propagation.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part};
use crate::{AnyKernel, KernelError};

/// c · k_inner. Flat parameters: `[ln c, inner…]`; names `scale.factor`, `scale.<inner>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    log_factor: f64,
    factor_fixed: bool,
    inner: Box<AnyKernel>,
}

const NAME: &str = "scale";

impl Scale {
    /// c · inner, with the factor learnable (`fixed = false`) or held still.
    pub fn new(factor: f64, inner: AnyKernel, fixed: bool) -> Self {
        Self {
            log_factor: factor.ln(),
            factor_fixed: fixed,
            inner: Box::new(inner),
        }
    }

    /// The factor c.
    pub fn factor(&self) -> f64 {
        self.log_factor.exp()
    }

    /// The scaled kernel.
    pub fn inner(&self) -> &AnyKernel {
        &self.inner
    }
}

impl Eval for Scale {
    fn name(&self) -> &'static str {
        NAME
    }

    fn input_dim(&self) -> Option<usize> {
        self.inner.input_dim()
    }

    fn n_params(&self) -> usize {
        1 + self.inner.n_params()
    }

    fn params_into(&self, out: &mut [f64]) {
        out[0] = self.log_factor;
        self.inner.params_into(&mut out[1..]);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_factor = params[0];
        self.inner.load_params(&params[1..]);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(format!("{prefix}{NAME}.factor"));
        self.inner
            .param_names_into(&format!("{prefix}{NAME}."), out);
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        out.push(self.factor_fixed);
        self.inner.fixed_mask_into(out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        if index == 0 {
            self.factor_fixed = fixed;
        } else {
            self.inner.mark_fixed(index - 1, fixed);
        }
    }

    fn mark_all(&mut self, fixed: bool) {
        self.factor_fixed = fixed;
        self.inner.mark_all(fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        self.inner.check_structure()
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        if !self.log_factor.is_finite() {
            return Some((0, NAME));
        }
        self.inner.first_non_finite().map(|(i, k)| (i + 1, k))
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        self.inner.add_gram(x, alpha * self.factor(), out, part)
    }

    fn set_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        self.inner.set_gram(x, alpha * self.factor(), out, part)
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.inner.add_cross(a, b, alpha * self.factor(), out)
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        self.inner.add_diag(x, alpha * self.factor(), out)
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        let dot =
            self.inner
                .backprop_gram(x, g, alpha * self.factor(), &mut dtheta[1..], dx, part)?;
        dtheta[0] += dot;
        Ok(dot)
    }

    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        let dot = self
            .inner
            .backprop_diag(x, g, alpha * self.factor(), &mut dtheta[1..], dx)?;
        dtheta[0] += dot;
        Ok(dot)
    }

    /// σ² = c σ²_inner.
    fn white_variance(&self) -> Result<f64, KernelError> {
        Ok(self.factor() * self.inner.white_variance()?)
    }

    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        let dot = self
            .inner
            .backprop_white_variance(alpha * self.factor(), &mut dtheta[1..])?;
        dtheta[0] += dot;
        Ok(dot)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        let dot =
            self.inner
                .backprop_cross(a, b, g, alpha * self.factor(), &mut dtheta[1..], da, db)?;
        dtheta[0] += dot;
        Ok(dot)
    }
}
