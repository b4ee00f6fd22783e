//! [`AnyKernel`]: one serialisable type for every kernel and combinator.

use std::ops::{Add, Mul};

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part};
use crate::{
    Bias, BoxedKernel, Custom, CustomKernel, KernelError, Linear, Matern32, Matern52, OnColumns,
    Product, Rbf, Scale, Sum, White,
};

/// Any kernel: a base kernel, a combinator over `AnyKernel`s, or a boxed node of another type
/// (a user's kernel, see [`AnyKernel::custom`]).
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
///
/// `AnyKernel` is the serde type of the kernels in saved models; every variant but
/// [`AnyKernel::Boxed`] has a saved form.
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
    /// A node of a type without a variant of its own: a [`Custom`] kernel
    /// ([`AnyKernel::custom`]) or any other kernel node ([`AnyKernel::boxed`]), for example a
    /// [`crate::Stationary`] kernel with a user's [`crate::Profile`].
    ///
    /// It has no saved form: serialising it, or a tree or model that holds it, returns the
    /// serialiser's error with a message naming the kernel (a model's `save` then writes no
    /// file), and no serialised kernel deserialises to this variant.
    #[serde(
        serialize_with = "crate::boxed::refuse_to_serialize",
        skip_deserializing
    )]
    Boxed(BoxedKernel),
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
            AnyKernel::Boxed(BoxedKernel($k)) => $body,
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

    /// A user's kernel in a tree: `kernel` in a [`Custom`] node (every parameter learned),
    /// boxed. It combines with the built-in kernels like any other (`+`, `*`,
    /// [`AnyKernel::scale`], [`AnyKernel::on_columns`]) and reaches every model that takes an
    /// `AnyKernel`; such a model cannot be saved (see [`AnyKernel::Boxed`]). The [crate
    /// documentation](crate#adding-a-kernel) has an example.
    pub fn custom<K>(kernel: K) -> Self
    where
        K: CustomKernel + Clone + PartialEq + std::fmt::Debug + Send + Sync + 'static,
    {
        Self::boxed(Custom::new(kernel))
    }

    /// Any kernel node, boxed: a [`Custom`] node (with its fixed marks as they are) or a
    /// [`crate::Stationary`] kernel with a user's [`crate::Profile`]. A built-in kernel boxed
    /// this way evaluates as its own variant does, but has no saved form.
    pub fn boxed<N>(node: N) -> Self
    where
        N: crate::Kernel + Clone + PartialEq + std::fmt::Debug + Send + Sync + 'static,
    {
        Self::Boxed(crate::kernel::sealed::Sealed::into_boxed(node))
    }

    /// [`Kernel::validate`](crate::Kernel::validate), callable without the trait in scope.
    ///
    /// # Errors
    /// As [`Kernel::validate`](crate::Kernel::validate).
    pub fn validate(&self) -> Result<(), KernelError> {
        crate::Kernel::validate(self)
    }

    /// [`Kernel::set_fixed`](crate::Kernel::set_fixed), callable without the trait in scope.
    ///
    /// # Errors
    /// As [`Kernel::set_fixed`](crate::Kernel::set_fixed).
    pub fn set_fixed(&mut self, index: usize, fixed: bool) -> Result<(), KernelError> {
        crate::Kernel::set_fixed(self, index, fixed)
    }

    /// [`Kernel::fix_all`](crate::Kernel::fix_all), callable without the trait in scope.
    pub fn fix_all(&mut self, fixed: bool) {
        crate::Kernel::fix_all(self, fixed)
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
