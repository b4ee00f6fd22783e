//! The node-level evaluation contract shared by every kernel node.
//!
//! [`Eval`] is implemented by every node type of the crate (the base kernels, the
//! combinators, [`crate::Custom`] for kernels written by users, [`crate::AnyKernel`]); the
//! checked public [`crate::Kernel`] surface is derived from it once, for every node, by the
//! blanket impl in `kernel.rs`. The trait is public but sits in a private module: outside
//! the crate it cannot be named, so it cannot be implemented there, which seals `Kernel`.
//!
//! The public [`crate::Kernel`] methods overwrite their outputs and check
//! everything; the internal methods *accumulate* a scaled contribution
//! (`out += alpha * K`), which lets [`crate::Sum`] and [`crate::Scale`] combine
//! their parts without N×N temporaries. Back-propagation takes the same scale
//! `alpha` (the effective dL/dK is `alpha * dl_dk`) and returns the inner
//! product `<alpha * dl_dk, K>`, which is exactly the gradient with respect to
//! the log of any multiplicative factor in front of the node (used by
//! [`crate::Scale`]).

use faer::{Mat, MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;

/// Which part of a Gram matrix an evaluation writes and a back-propagation reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The whole matrix; a back-propagation reads a general (not necessarily symmetric) dL/dK.
    Full,
    /// The lower triangle, diagonal included: a Gram evaluation need not write the strict
    /// upper triangle, and a back-propagation reads a symmetric dL/dK from its lower triangle.
    Lower,
}

/// Node-level evaluation, implemented by every kernel node (see the module documentation).
///
/// Its methods check nothing that [`crate::Kernel`] checks before calling them: a valid tree
/// (structure and finite parameters), finite inputs of the width the node reads, buffers of
/// the right shapes and a `dtheta` of length [`Eval::n_params`].
pub trait Eval {
    /// Short name for messages.
    fn name(&self) -> &'static str;
    /// Columns needed (see [`crate::Kernel::input_dim`]).
    fn input_dim(&self) -> Option<usize>;
    /// Number of flat hyperparameters.
    fn n_params(&self) -> usize;
    /// Writes the flat hyperparameters (length checked by the caller).
    fn params_into(&self, out: &mut [f64]);
    /// Reads the flat hyperparameters (length and finiteness checked by the caller).
    fn load_params(&mut self, params: &[f64]);
    /// Appends prefixed parameter names.
    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>);
    /// Appends the fixed flags.
    fn fixed_mask_into(&self, out: &mut Vec<bool>);
    /// Marks flat parameter `index` (checked by the caller to be `< n_params`).
    fn mark_fixed(&mut self, index: usize, fixed: bool);
    /// Marks every parameter.
    fn mark_all(&mut self, fixed: bool);
    /// Structural checks (lengths, non-empty lists) without looking at values.
    fn check_structure(&self) -> Result<(), KernelError>;
    /// The first non-finite flat parameter, as (flat index, owning kernel name).
    fn first_non_finite(&self) -> Option<(usize, &'static str)>;

    /// `out += alpha * k(x, x)`: the whole N×N matrix, or with [`Part::Lower`] at least its
    /// lower triangle (diagonal included; the strict upper triangle is unspecified afterwards:
    /// a kernel may leave it alone or add to it).
    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError>;
    /// `out = alpha * k(x, x)`, overwriting `out` (the part as in [`Eval::add_gram`]):
    /// kernels that write every entry override it to save the zeroing pass; the default
    /// zeroes and adds.
    fn set_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        out.fill(0.0);
        self.add_gram(x, alpha, out, part)
    }
    /// `out += alpha * k(a, b)` (Na×Nb).
    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;
    /// `out[i] += alpha * k(x_i, x_i)`.
    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError>;
    /// Adds dL/dθ and dL/dX for L depending on K = k(X, X) through
    /// dL/dK = `alpha * g`; returns `<alpha * g, K>`. With [`Part::Full`] `g` is any N×N
    /// matrix; with [`Part::Lower`] it is symmetric and only its lower triangle (diagonal
    /// included) is read.
    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError>;
    /// Adds dL/dθ and dL/dX for L depending on the diagonal d_i = k(x_i, x_i) through
    /// dL/dd = `alpha * g` (length N); returns `<alpha * g, d>`.
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError>;
    /// σ² of the white-noise part σ² δ_ij of the kernel; an error when the δ part is not a
    /// constant variance (white noise inside a product). The default, for the kernels
    /// without a δ part, is 0.
    fn white_variance(&self) -> Result<f64, KernelError> {
        Ok(0.0)
    }
    /// Adds `alpha · ∂σ²/∂θ` (σ² of [`Eval::white_variance`]) to `dtheta`; returns
    /// `alpha · σ²`. The default, for the kernels without a δ part, adds nothing.
    fn backprop_white_variance(
        &self,
        _alpha: f64,
        _dtheta: &mut [f64],
    ) -> Result<f64, KernelError> {
        Ok(0.0)
    }
    /// As [`Eval::backprop_gram`] for K = k(A, B), adding dL/dA and, when `db` is given,
    /// dL/dB.
    #[allow(clippy::too_many_arguments)]
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError>;
}

/// Checks that `a` and `b` have the same width (a cross matrix compares rows).
pub(crate) fn same_width(
    kernel: &'static str,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) -> Result<(), KernelError> {
    if a.ncols() == b.ncols() {
        Ok(())
    } else {
        Err(KernelError::InputDim {
            kernel,
            expected: a.ncols(),
            got: b.ncols(),
        })
    }
}

/// Checks an exact column count (ARD kernels read exactly their number of columns).
pub(crate) fn exact_width(
    kernel: &'static str,
    x: MatRef<'_, f64>,
    expected: usize,
) -> Result<(), KernelError> {
    if x.ncols() == expected {
        Ok(())
    } else {
        Err(KernelError::InputDim {
            kernel,
            expected,
            got: x.ncols(),
        })
    }
}

/// Checks a flat slice of values for the first non-finite entry.
pub(crate) fn first_non_finite_in(values: &[f64]) -> Option<usize> {
    values.iter().position(|v| !v.is_finite())
}

/// The fixed marks of a base kernel, one per flat parameter: the plumbing every leaf (and
/// [`crate::Custom`]) shares. Serialised as the plain list of flags.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub(crate) struct FixedMarks(Vec<bool>);

impl FixedMarks {
    /// Every one of `n_params` parameters learned.
    pub(crate) fn learned(n_params: usize) -> Self {
        Self(vec![false; n_params])
    }

    /// Appends the marks of the `n_params` parameters (a list too short, from an edited
    /// file, reads as learned for the missing ones; [`FixedMarks::check`] reports it).
    pub(crate) fn mask_into(&self, n_params: usize, out: &mut Vec<bool>) {
        out.extend((0..n_params).map(|i| self.0.get(i).copied().unwrap_or(false)));
    }

    /// Marks parameter `index` (< `n_params`, checked by the caller).
    pub(crate) fn mark(&mut self, n_params: usize, index: usize, fixed: bool) {
        self.0.resize(n_params, false);
        self.0[index] = fixed;
    }

    /// Marks all `n_params` parameters.
    pub(crate) fn mark_all(&mut self, n_params: usize, fixed: bool) {
        self.0 = vec![fixed; n_params];
    }

    /// Checks that there is one mark per parameter.
    pub(crate) fn check(&self, kernel: &'static str, n_params: usize) -> Result<(), KernelError> {
        if self.0.len() == n_params {
            Ok(())
        } else {
            Err(KernelError::Invalid {
                kernel,
                reason: format!(
                    "fixed mask has {} entries but the kernel has {} hyperparameters",
                    self.0.len(),
                    n_params
                ),
            })
        }
    }
}

/// The symmetric matrix whose lower triangle (diagonal included) is that of `g`.
pub(crate) fn mirror_lower(g: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(g.nrows(), g.ncols(), |i, j| {
        if i >= j { g[(i, j)] } else { g[(j, i)] }
    })
}

/// Σ_ij g_ij of the symmetric matrix whose lower triangle is that of `g`:
/// Σ_i g_ii + 2 Σ_{i>j} g_ij.
pub(crate) fn sum_symmetric_lower(g: MatRef<'_, f64>) -> f64 {
    let n = g.nrows().min(g.ncols());
    let (mut diag, mut off) = (0.0, 0.0);
    for j in 0..n {
        diag += g[(j, j)];
        for i in j + 1..g.nrows() {
            off += g[(i, j)];
        }
    }
    diag + 2.0 * off
}

/// Back-propagation of a diagonal that is the same variance v for every input (bias, white,
/// stationary kernels), whose first flat parameter is ln v: adds α v Σ_i g_i to dθ[0] and
/// returns it.
pub(crate) fn backprop_constant_diag(
    variance: f64,
    g: &[f64],
    alpha: f64,
    dtheta: &mut [f64],
) -> f64 {
    let d = alpha * variance * g.iter().sum::<f64>();
    dtheta[0] += d;
    d
}

/// Σ_ij g_ij.
pub(crate) fn sum_all(g: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..g.ncols() {
        for i in 0..g.nrows() {
            s += g[(i, j)];
        }
    }
    s
}

/// The Frobenius inner product Σ_ij a_ij b_ij of two matrices of the same shape.
pub(crate) fn frobenius(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * b[(i, j)];
        }
    }
    s
}
