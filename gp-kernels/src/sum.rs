//! Sum of kernels: k(x, x') = Σ_t k_t(x, x').
//!
//! Each term accumulates straight into the output (no temporaries), and
//! back-propagation hands every term the same dL/dK.

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part};
use crate::{AnyKernel, KernelError};

/// Sum of kernels. Flat parameters: the terms' parameters concatenated in order.
/// Parameter names are prefixed `sum[t].`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sum {
    pub(crate) terms: Vec<AnyKernel>,
}

const NAME: &str = "sum";

impl Sum {
    /// The terms, in order.
    pub fn terms(&self) -> &[AnyKernel] {
        &self.terms
    }
}

/// Calls `f(term, offset)` for each part with its offset into the flat parameters.
pub(crate) fn for_each_offset<'a>(parts: &'a [AnyKernel], mut f: impl FnMut(&'a AnyKernel, usize)) {
    let mut off = 0;
    for p in parts {
        f(p, off);
        off += p.n_params();
    }
}

/// Shared parameter plumbing of the list combinators (sum and product).
macro_rules! list_params_impl {
    () => {
        fn input_dim(&self) -> Option<usize> {
            self.terms.iter().filter_map(|t| t.input_dim()).max()
        }

        fn n_params(&self) -> usize {
            self.terms.iter().map(|t| t.n_params()).sum()
        }

        fn params_into(&self, out: &mut [f64]) {
            crate::sum::for_each_offset(&self.terms, |t, off| {
                t.params_into(&mut out[off..off + t.n_params()])
            });
        }

        fn load_params(&mut self, params: &[f64]) {
            let mut off = 0;
            for t in &mut self.terms {
                let n = t.n_params();
                t.load_params(&params[off..off + n]);
                off += n;
            }
        }

        fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
            for (i, t) in self.terms.iter().enumerate() {
                t.param_names_into(&format!("{prefix}{}[{i}].", NAME), out);
            }
        }

        fn fixed_mask_into(&self, out: &mut Vec<bool>) {
            for t in &self.terms {
                t.fixed_mask_into(out);
            }
        }

        fn mark_fixed(&mut self, index: usize, fixed: bool) {
            let mut off = 0;
            for t in &mut self.terms {
                let n = t.n_params();
                if index < off + n {
                    t.mark_fixed(index - off, fixed);
                    return;
                }
                off += n;
            }
        }

        fn mark_all(&mut self, fixed: bool) {
            for t in &mut self.terms {
                t.mark_all(fixed);
            }
        }

        fn check_structure(&self) -> Result<(), KernelError> {
            if self.terms.is_empty() {
                return Err(KernelError::Invalid {
                    kernel: NAME,
                    reason: "no terms".into(),
                });
            }
            self.terms.iter().try_for_each(|t| t.check_structure())
        }

        fn first_non_finite(&self) -> Option<(usize, &'static str)> {
            let mut off = 0;
            for t in &self.terms {
                if let Some((i, k)) = t.first_non_finite() {
                    return Some((off + i, k));
                }
                off += t.n_params();
            }
            None
        }
    };
}
pub(crate) use list_params_impl;

impl Eval for Sum {
    fn name(&self) -> &'static str {
        NAME
    }

    list_params_impl!();

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        self.terms
            .iter()
            .try_for_each(|t| t.add_gram(x, alpha, out.as_mut(), part))
    }

    fn set_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        match self.terms.split_first() {
            None => {
                out.fill(0.0);
                Ok(())
            }
            Some((first, rest)) => {
                first.set_gram(x, alpha, out.as_mut(), part)?;
                rest.iter()
                    .try_for_each(|t| t.add_gram(x, alpha, out.as_mut(), part))
            }
        }
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.terms
            .iter()
            .try_for_each(|t| t.add_cross(a, b, alpha, out.as_mut()))
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        self.terms
            .iter()
            .try_for_each(|t| t.add_diag(x, alpha, out))
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        let mut dot = 0.0;
        let mut off = 0;
        for t in &self.terms {
            let n = t.n_params();
            dot += t.backprop_gram(x, g, alpha, &mut dtheta[off..off + n], dx.as_mut(), part)?;
            off += n;
        }
        Ok(dot)
    }

    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        let mut dot = 0.0;
        let mut off = 0;
        for t in &self.terms {
            let n = t.n_params();
            dot += t.backprop_diag(x, g, alpha, &mut dtheta[off..off + n], dx.as_mut())?;
            off += n;
        }
        Ok(dot)
    }

    /// σ² = Σ_t σ²_t.
    fn white_variance(&self) -> Result<f64, KernelError> {
        self.terms.iter().map(|t| t.white_variance()).sum()
    }

    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        let mut dot = 0.0;
        let mut off = 0;
        for t in &self.terms {
            let n = t.n_params();
            dot += t.backprop_white_variance(alpha, &mut dtheta[off..off + n])?;
            off += n;
        }
        Ok(dot)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut da: MatMut<'_, f64>,
        mut db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        let mut dot = 0.0;
        let mut off = 0;
        for t in &self.terms {
            let n = t.n_params();
            dot += t.backprop_cross(
                a,
                b,
                g,
                alpha,
                &mut dtheta[off..off + n],
                da.as_mut(),
                db.as_mut().map(|d| d.as_mut()),
            )?;
            off += n;
        }
        Ok(dot)
    }
}
