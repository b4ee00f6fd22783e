//! [`AnyKernel`]: one serialisable type for every kernel and combinator.

use std::ops::{Add, Mul};

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part};
use crate::{
    Bias, Kernel, KernelError, Linear, Matern32, Matern52, OnColumns, Product, Rbf, Scale, Sum,
    White,
};

/// Any kernel of this crate: a base kernel or a combinator over `AnyKernel`s.
///
/// Build one with the constructors (positive arguments in natural units; they
/// are stored as logarithms) and the operators `+` (sum) and `*` (product):
///
/// ```
/// use gp_kernels::{AnyKernel, Kernel};
/// let k = AnyKernel::rbf(1.0, 0.5) + AnyKernel::linear(0.1) + AnyKernel::white(1e-3);
/// assert_eq!(k.n_params(), 4); // [ln σ², ln ℓ, ln v, ln σ²_white]
/// ```
///
/// Scalar constructors do not fail: a non-positive or non-finite argument gives
/// a non-finite log parameter, which [`AnyKernel::validate`] (and every
/// evaluation) reports as [`KernelError::NonFiniteParam`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnyKernel {
    /// RBF, isotropic or ARD.
    Rbf(Rbf),
    /// Matérn 3/2.
    Matern32(Matern32),
    /// Matérn 5/2.
    Matern52(Matern52),
    /// Linear, isotropic or ARD.
    Linear(Linear),
    /// Constant.
    Bias(Bias),
    /// White noise (σ² I on a Gram matrix, 0 on a cross matrix).
    White(White),
    /// Sum of kernels.
    Sum(Sum),
    /// Product of kernels.
    Product(Product),
    /// A kernel times a factor.
    Scale(Scale),
    /// A kernel on chosen input columns.
    OnColumns(OnColumns),
}

macro_rules! dispatch {
    ($self:expr, $k:ident => $body:expr) => {
        match $self {
            AnyKernel::Rbf($k) => $body,
            AnyKernel::Matern32($k) => $body,
            AnyKernel::Matern52($k) => $body,
            AnyKernel::Linear($k) => $body,
            AnyKernel::Bias($k) => $body,
            AnyKernel::White($k) => $body,
            AnyKernel::Sum($k) => $body,
            AnyKernel::Product($k) => $body,
            AnyKernel::Scale($k) => $body,
            AnyKernel::OnColumns($k) => $body,
        }
    };
}

impl AnyKernel {
    /// Isotropic RBF σ² exp(−|x − x'|²/(2ℓ²)).
    pub fn rbf(variance: f64, lengthscale: f64) -> Self {
        Self::Rbf(Rbf::isotropic(variance, lengthscale))
    }

    /// ARD RBF σ² exp(−½ Σ_d (x_d − x'_d)²/ℓ_d²); reads exactly `lengthscales.len()` columns.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty slice.
    pub fn rbf_ard(variance: f64, lengthscales: &[f64]) -> Result<Self, KernelError> {
        Rbf::ard(variance, lengthscales).map(Self::Rbf)
    }

    /// Linear kernel v Σ_d x_d x'_d.
    pub fn linear(variance: f64) -> Self {
        Self::Linear(Linear::isotropic(variance))
    }

    /// ARD linear kernel Σ_d v_d x_d x'_d; reads exactly `variances.len()` columns.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty slice.
    pub fn linear_ard(variances: &[f64]) -> Result<Self, KernelError> {
        Linear::ard(variances).map(Self::Linear)
    }

    /// Constant kernel v.
    pub fn bias(variance: f64) -> Self {
        Self::Bias(Bias::new(variance))
    }

    /// White noise σ² δ_ij: σ² I on every Gram matrix (repeated rows included), 0 on a
    /// cross matrix between two input sets.
    pub fn white(variance: f64) -> Self {
        Self::White(White::new(variance))
    }

    /// Matérn 3/2 σ²(1 + √3 r/ℓ) exp(−√3 r/ℓ), r = |x − x'|.
    pub fn matern32(variance: f64, lengthscale: f64) -> Self {
        Self::Matern32(Matern32::isotropic(variance, lengthscale))
    }

    /// Matérn 5/2 σ²(1 + √5 r/ℓ + 5r²/(3ℓ²)) exp(−√5 r/ℓ), r = |x − x'|.
    pub fn matern52(variance: f64, lengthscale: f64) -> Self {
        Self::Matern52(Matern52::isotropic(variance, lengthscale))
    }

    /// Sum Σ_t k_t (an empty list is reported by [`AnyKernel::validate`]).
    pub fn sum(terms: Vec<AnyKernel>) -> Self {
        Self::Sum(Sum { terms })
    }

    /// Product Π_t k_t (an empty list is reported by [`AnyKernel::validate`]).
    pub fn product(terms: Vec<AnyKernel>) -> Self {
        Self::Product(Product { terms })
    }

    /// c · k with a learnable factor c.
    pub fn scale(factor: f64, inner: AnyKernel) -> Self {
        Self::Scale(Scale::new(factor, inner, false))
    }

    /// c · k with the factor c marked fixed (its gradient is still computed).
    pub fn scale_fixed(factor: f64, inner: AnyKernel) -> Self {
        Self::Scale(Scale::new(factor, inner, true))
    }

    /// `inner` on the input columns `columns`.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty column list.
    pub fn on_columns(columns: Vec<usize>, inner: AnyKernel) -> Result<Self, KernelError> {
        OnColumns::new(columns, inner).map(Self::OnColumns)
    }

    /// Checks the whole tree: structure (non-empty lists, fixed masks of the right
    /// length, an inner kernel of an [`OnColumns`] reading no more columns than chosen)
    /// and every hyperparameter finite. Models call this once; every evaluation
    /// also calls it (it allocates nothing unless it fails).
    ///
    /// # Errors
    /// [`KernelError::Invalid`] or [`KernelError::NonFiniteParam`] (naming the
    /// parameter by its path, see [`Kernel::param_names`]).
    pub fn validate(&self) -> Result<(), KernelError> {
        self.check_structure()?;
        if let Some((i, kernel)) = self.first_non_finite() {
            let names = self.param_names();
            let values = self.params();
            return Err(KernelError::NonFiniteParam {
                kernel,
                name: names[i].clone(),
                value: values[i],
            });
        }
        Ok(())
    }

    /// Marks flat parameter `index` as fixed (`true`) or learned (`false`).
    ///
    /// # Errors
    /// [`KernelError::ParamIndex`] when `index >= n_params()`.
    pub fn set_fixed(&mut self, index: usize, fixed: bool) -> Result<(), KernelError> {
        let n = Eval::n_params(self);
        if index >= n {
            return Err(KernelError::ParamIndex {
                kernel: Eval::name(self),
                index,
                n_params: n,
            });
        }
        self.mark_fixed(index, fixed);
        Ok(())
    }

    /// Marks every parameter as fixed (`true`) or learned (`false`).
    pub fn fix_all(&mut self, fixed: bool) {
        self.mark_all(fixed);
    }
}

impl Eval for AnyKernel {
    fn name(&self) -> &'static str {
        dispatch!(self, k => k.name())
    }
    fn input_dim(&self) -> Option<usize> {
        dispatch!(self, k => k.input_dim())
    }
    fn n_params(&self) -> usize {
        dispatch!(self, k => k.n_params())
    }
    fn params_into(&self, out: &mut [f64]) {
        dispatch!(self, k => k.params_into(out))
    }
    fn load_params(&mut self, params: &[f64]) {
        dispatch!(self, k => k.load_params(params))
    }
    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        dispatch!(self, k => k.param_names_into(prefix, out))
    }
    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        dispatch!(self, k => k.fixed_mask_into(out))
    }
    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        dispatch!(self, k => k.mark_fixed(index, fixed))
    }
    fn mark_all(&mut self, fixed: bool) {
        dispatch!(self, k => k.mark_all(fixed))
    }
    fn check_structure(&self) -> Result<(), KernelError> {
        dispatch!(self, k => k.check_structure())
    }
    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        dispatch!(self, k => k.first_non_finite())
    }
    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        dispatch!(self, k => k.add_gram(x, alpha, out, part))
    }
    fn set_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        dispatch!(self, k => k.set_gram(x, alpha, out, part))
    }
    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        dispatch!(self, k => k.add_cross(a, b, alpha, out))
    }
    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        dispatch!(self, k => k.add_diag(x, alpha, out))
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
        dispatch!(self, k => k.backprop_gram(x, g, alpha, dtheta, dx, part))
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
        dispatch!(self, k => k.backprop_cross(a, b, g, alpha, dtheta, da, db))
    }
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        dispatch!(self, k => k.backprop_diag(x, g, alpha, dtheta, dx))
    }
    fn white_variance(&self) -> Result<f64, KernelError> {
        dispatch!(self, k => k.white_variance())
    }
    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        dispatch!(self, k => k.backprop_white_variance(alpha, dtheta))
    }
}

/// Checks every entry of an input matrix for NaN/infinity.
fn check_finite(
    kernel: &'static str,
    what: &'static str,
    x: MatRef<'_, f64>,
) -> Result<(), KernelError> {
    for col in 0..x.ncols() {
        for row in 0..x.nrows() {
            if !x[(row, col)].is_finite() {
                return Err(KernelError::NonFiniteInput {
                    kernel,
                    what,
                    row,
                    col,
                });
            }
        }
    }
    Ok(())
}

/// Checks a buffer's shape.
fn check_shape(
    kernel: &'static str,
    what: &'static str,
    got: (usize, usize),
    want: (usize, usize),
) -> Result<(), KernelError> {
    if got == want {
        Ok(())
    } else {
        Err(KernelError::Shape {
            kernel,
            what,
            rows: want.0,
            cols: want.1,
            got_rows: got.0,
            got_cols: got.1,
        })
    }
}

impl AnyKernel {
    /// Checks done by every public evaluation: a valid tree and finite inputs.
    fn check_inputs(
        &self,
        a: MatRef<'_, f64>,
        b: Option<MatRef<'_, f64>>,
    ) -> Result<(), KernelError> {
        self.validate()?;
        let name = Eval::name(self);
        check_finite(name, if b.is_some() { "a" } else { "x" }, a)?;
        if let Some(b) = b {
            check_finite(name, "b", b)?;
            if a.ncols() != b.ncols() {
                return Err(KernelError::InputDim {
                    kernel: name,
                    expected: a.ncols(),
                    got: b.ncols(),
                });
            }
        }
        if let Some(d) = Eval::input_dim(self) {
            if a.ncols() < d {
                return Err(KernelError::InputDim {
                    kernel: name,
                    expected: d,
                    got: a.ncols(),
                });
            }
        }
        Ok(())
    }

    fn check_dtheta(&self, dtheta: &[f64]) -> Result<(), KernelError> {
        let n = Eval::n_params(self);
        if dtheta.len() == n {
            Ok(())
        } else {
            Err(KernelError::ParamLength {
                kernel: Eval::name(self),
                expected: n,
                got: dtheta.len(),
            })
        }
    }

    /// [`Kernel::gram_into`] and [`Kernel::gram_lower_into`]: inputs and shape checked, then
    /// the Gram matrix (or its lower triangle) written.
    fn checked_gram(
        &self,
        x: MatRef<'_, f64>,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(x, None)?;
        let n = x.nrows();
        check_shape(
            Eval::name(self),
            "gram output",
            (out.nrows(), out.ncols()),
            (n, n),
        )?;
        self.set_gram(x, 1.0, out, part)
    }

    /// [`Kernel::backprop_cross`] and [`Kernel::backprop_cross_both`]: inputs and shapes
    /// checked, then the back-propagation into A (and B).
    fn checked_backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(a, Some(b))?;
        let name = Eval::name(self);
        check_shape(
            name,
            "dl_dk",
            (dl_dk.nrows(), dl_dk.ncols()),
            (a.nrows(), b.nrows()),
        )?;
        check_shape(name, "da", (da.nrows(), da.ncols()), (a.nrows(), a.ncols()))?;
        if let Some(db) = &db {
            check_shape(name, "db", (db.nrows(), db.ncols()), (b.nrows(), b.ncols()))?;
        }
        self.check_dtheta(dtheta)?;
        Eval::backprop_cross(self, a, b, dl_dk, 1.0, dtheta, da, db).map(|_| ())
    }

    /// [`Kernel::backprop_gram`] and [`Kernel::backprop_gram_lower`]: inputs and shapes
    /// checked, then the back-propagation of the full or the symmetric-lower dL/dK.
    fn checked_backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(x, None)?;
        let name = Eval::name(self);
        let n = x.nrows();
        check_shape(name, "dl_dk", (dl_dk.nrows(), dl_dk.ncols()), (n, n))?;
        check_shape(name, "dx", (dx.nrows(), dx.ncols()), (n, x.ncols()))?;
        self.check_dtheta(dtheta)?;
        Eval::backprop_gram(self, x, dl_dk, 1.0, dtheta, dx, part).map(|_| ())
    }
}

impl Kernel for AnyKernel {
    fn name(&self) -> &'static str {
        Eval::name(self)
    }

    fn input_dim(&self) -> Option<usize> {
        Eval::input_dim(self)
    }

    fn n_params(&self) -> usize {
        Eval::n_params(self)
    }

    fn params_into(&self, out: &mut [f64]) {
        Eval::params_into(self, out)
    }

    fn set_params(&mut self, params: &[f64]) -> Result<(), KernelError> {
        self.check_dtheta(params)?;
        if let Some(i) = params.iter().position(|v| !v.is_finite()) {
            return Err(KernelError::NonFiniteParam {
                kernel: Eval::name(self),
                name: self.param_names()[i].clone(),
                value: params[i],
            });
        }
        self.load_params(params);
        Ok(())
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        Eval::param_names_into(self, prefix, out)
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        Eval::fixed_mask_into(self, out)
    }

    fn gram_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError> {
        self.checked_gram(x, out, Part::Full)
    }

    fn gram_lower_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError> {
        self.checked_gram(x, out, Part::Lower)
    }

    fn backprop_gram_lower(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.checked_backprop_gram(x, dl_dk, dtheta, dx, Part::Lower)
    }

    fn cross_into(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(a, Some(b))?;
        let want = (a.nrows(), b.nrows());
        check_shape(
            Eval::name(self),
            "cross output",
            (out.nrows(), out.ncols()),
            want,
        )?;
        out.fill(0.0);
        self.add_cross(a, b, 1.0, out)
    }

    fn diag_into(&self, x: MatRef<'_, f64>, out: &mut [f64]) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(x, None)?;
        check_shape(
            Eval::name(self),
            "diag output",
            (out.len(), 1),
            (x.nrows(), 1),
        )?;
        out.iter_mut().for_each(|o| *o = 0.0);
        self.add_diag(x, 1.0, out)
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.checked_backprop_gram(x, dl_dk, dtheta, dx, Part::Full)
    }

    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        dl_ddiag: &[f64],
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        crate::clear_upper_simd_state();
        self.check_inputs(x, None)?;
        let name = Eval::name(self);
        let n = x.nrows();
        check_shape(name, "dl_ddiag", (dl_ddiag.len(), 1), (n, 1))?;
        check_shape(name, "dx", (dx.nrows(), dx.ncols()), (n, x.ncols()))?;
        self.check_dtheta(dtheta)?;
        Eval::backprop_diag(self, x, dl_ddiag, 1.0, dtheta, dx).map(|_| ())
    }

    fn white_variance(&self) -> Result<f64, KernelError> {
        self.validate()?;
        Eval::white_variance(self)
    }

    fn backprop_white_variance(
        &self,
        dl_dvariance: f64,
        dtheta: &mut [f64],
    ) -> Result<(), KernelError> {
        self.validate()?;
        self.check_dtheta(dtheta)?;
        Eval::backprop_white_variance(self, dl_dvariance, dtheta).map(|_| ())
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.checked_backprop_cross(a, b, dl_dk, dtheta, da, None)
    }

    fn backprop_cross_both(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.checked_backprop_cross(a, b, dl_dk, dtheta, da, Some(db))
    }
}

/// `k1 + k2` is the sum; sums on either side are flattened, so `a + b + c`
/// is one [`Sum`] of three terms (same flat parameter layout either way).
impl Add for AnyKernel {
    type Output = AnyKernel;
    fn add(self, rhs: AnyKernel) -> AnyKernel {
        let mut terms = match self {
            AnyKernel::Sum(s) => s.terms,
            k => vec![k],
        };
        match rhs {
            AnyKernel::Sum(s) => terms.extend(s.terms),
            k => terms.push(k),
        }
        AnyKernel::sum(terms)
    }
}

/// `k1 * k2` is the product; products on either side are flattened.
impl Mul for AnyKernel {
    type Output = AnyKernel;
    fn mul(self, rhs: AnyKernel) -> AnyKernel {
        let mut terms = match self {
            AnyKernel::Product(p) => p.terms,
            k => vec![k],
        };
        match rhs {
            AnyKernel::Product(p) => terms.extend(p.terms),
            k => terms.push(k),
        }
        AnyKernel::product(terms)
    }
}
