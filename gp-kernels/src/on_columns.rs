//! A kernel on chosen input columns: k(x, x') = k_inner(x[cols], x'[cols]).
//!
//! The selected columns are copied into an N×c buffer (c = number of chosen
//! columns) for the inner kernel; its dL/dX is scattered back into the chosen
//! columns of the caller's dL/dX. No N×N temporary.

use faer::{Mat, MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part};
use crate::{AnyKernel, KernelError};

/// k_inner on the columns `cols` of the input. Flat parameters: the inner kernel's;
/// names are prefixed `on_columns.`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OnColumns {
    columns: Vec<usize>,
    inner: Box<AnyKernel>,
}

const NAME: &str = "on_columns";

impl OnColumns {
    /// `inner` on columns `columns` (in that order; repeats allowed).
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty column list.
    pub fn new(columns: Vec<usize>, inner: AnyKernel) -> Result<Self, KernelError> {
        let k = Self {
            columns,
            inner: Box::new(inner),
        };
        k.check_columns()?;
        Ok(k)
    }

    /// The chosen columns.
    pub fn columns(&self) -> &[usize] {
        &self.columns
    }

    /// The kernel on the chosen columns.
    pub fn inner(&self) -> &AnyKernel {
        &self.inner
    }

    fn check_columns(&self) -> Result<(), KernelError> {
        if self.columns.is_empty() {
            Err(KernelError::Invalid {
                kernel: NAME,
                reason: "empty column list".into(),
            })
        } else {
            Ok(())
        }
    }

    fn needed(&self) -> usize {
        self.columns.iter().max().map_or(0, |m| m + 1)
    }

    /// The chosen columns of `x` as a new N×c matrix.
    fn select(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>, KernelError> {
        let needed = self.needed();
        if x.ncols() < needed {
            return Err(KernelError::InputDim {
                kernel: NAME,
                expected: needed,
                got: x.ncols(),
            });
        }
        Ok(Mat::from_fn(x.nrows(), self.columns.len(), |i, c| {
            x[(i, self.columns[c])]
        }))
    }

    fn scatter(&self, d: &Mat<f64>, mut dx: MatMut<'_, f64>) {
        for (c, &col) in self.columns.iter().enumerate() {
            for i in 0..d.nrows() {
                dx[(i, col)] += d[(i, c)];
            }
        }
    }
}

impl Eval for OnColumns {
    fn name(&self) -> &'static str {
        NAME
    }

    fn input_dim(&self) -> Option<usize> {
        Some(self.needed())
    }

    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    fn params_into(&self, out: &mut [f64]) {
        self.inner.params_into(out);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.inner.load_params(params);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        self.inner
            .param_names_into(&format!("{prefix}{NAME}."), out);
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        self.inner.fixed_mask_into(out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.inner.mark_fixed(index, fixed);
    }

    fn mark_all(&mut self, fixed: bool) {
        self.inner.mark_all(fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        self.check_columns()?;
        if let Some(d) = self.inner.input_dim() {
            if d > self.columns.len() {
                return Err(KernelError::Invalid {
                    kernel: NAME,
                    reason: format!(
                        "inner kernel reads {d} columns but only {} are chosen",
                        self.columns.len()
                    ),
                });
            }
        }
        self.inner.check_structure()
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        self.inner.first_non_finite()
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        let xs = self.select(x)?;
        self.inner.add_gram(xs.as_ref(), alpha, out, part)
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let (sa, sb) = (self.select(a)?, self.select(b)?);
        self.inner.add_cross(sa.as_ref(), sb.as_ref(), alpha, out)
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        let xs = self.select(x)?;
        self.inner.add_diag(xs.as_ref(), alpha, out)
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
        let xs = self.select(x)?;
        let mut d = Mat::zeros(xs.nrows(), xs.ncols());
        let dot = self
            .inner
            .backprop_gram(xs.as_ref(), g, alpha, dtheta, d.as_mut(), part)?;
        self.scatter(&d, dx);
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
        let xs = self.select(x)?;
        let mut d = Mat::zeros(xs.nrows(), xs.ncols());
        let dot = self
            .inner
            .backprop_diag(xs.as_ref(), g, alpha, dtheta, d.as_mut())?;
        self.scatter(&d, dx);
        Ok(dot)
    }

    fn white_variance(&self) -> Result<f64, KernelError> {
        self.inner.white_variance()
    }

    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        self.inner.backprop_white_variance(alpha, dtheta)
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
        let (sa, sb) = (self.select(a)?, self.select(b)?);
        let mut d = Mat::zeros(sa.nrows(), sa.ncols());
        let mut d_b = Mat::zeros(if db.is_some() { sb.nrows() } else { 0 }, sb.ncols());
        let dot = self.inner.backprop_cross(
            sa.as_ref(),
            sb.as_ref(),
            g,
            alpha,
            dtheta,
            d.as_mut(),
            db.is_some().then(|| d_b.as_mut()),
        )?;
        self.scatter(&d, da);
        if let Some(db) = db {
            self.scatter(&d_b, db);
        }
        Ok(dot)
    }
}
