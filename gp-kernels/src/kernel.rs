//! The [`Kernel`] trait: the contract between covariance functions and models, and its one
//! implementation, for every evaluation node.
//!
//! Every node type (base kernels, combinators, [`crate::Custom`], [`crate::AnyKernel`])
//! implements the crate's node-level evaluation contract (`eval.rs`); the blanket impl at the
//! end of this file derives the checked public surface from it, so every node is a `Kernel`
//! and the checks are written once.

use std::fmt;

use faer::{MatMut, MatRef};

use crate::eval::{Eval, Part};
use crate::{BoxedKernel, KernelError, clear_upper_simd_state};

/// A covariance function k(x, x') on inputs given as the rows of a matrix.
///
/// Hyperparameters live in an unconstrained space (the logarithm for positive
/// quantities such as variances and length-scales) and are exposed as one flat
/// slice, so an optimiser sees a plain vector. Combinators concatenate the
/// parameter vectors of their parts in order.
///
/// Back-propagation follows the dL/dK contract: given the gradient of a scalar
/// L with respect to a Gram (or cross) matrix, a kernel *adds* dL/dθ to `dtheta`
/// and dL/dX to `dx`. Accumulating (rather than overwriting) lets combinators and
/// models sum contributions without temporary buffers. Gradients are returned for
/// every hyperparameter, including the fixed ones: holding a parameter still is
/// the model's (or optimiser's) business, via [`Kernel::fixed_mask`].
///
/// Every evaluation checks its inputs first: a valid kernel ([`Kernel::validate`]), finite
/// inputs of a width the kernel reads, buffers of the right shapes. Errors are typed
/// ([`KernelError`]) and name the kernel.
///
/// # Implementors
///
/// Every kernel type of this crate implements `Kernel`: [`crate::Rbf`], [`crate::Matern32`],
/// [`crate::Matern52`] (and [`crate::Stationary`] with any [`crate::Profile`]),
/// [`crate::Linear`], [`crate::Bias`], [`crate::White`], [`crate::Sum`], [`crate::Product`],
/// [`crate::Scale`], [`crate::OnColumns`], [`crate::Custom`] and [`crate::AnyKernel`]. The
/// trait is sealed (its checked methods are derived from the crate's node-level evaluation,
/// which cannot be implemented outside the crate). To add a covariance function, implement
/// [`crate::CustomKernel`] (values and back-propagation of a cross matrix) or
/// [`crate::Profile`] (a new radial profile); [`crate::Custom`] and [`crate::Stationary`] make
/// them kernels, and [`crate::AnyKernel::custom`] / [`crate::AnyKernel::boxed`] put them in a
/// tree next to the built-in ones. The [crate documentation](crate#adding-a-kernel) has an
/// example, and [`crate::testing`] the checks a new kernel should pass.
pub trait Kernel: sealed::Sealed {
    /// A short name for messages, for example `"rbf"` or `"sum"`.
    fn name(&self) -> &'static str;

    /// The number of input columns this kernel needs at least (for a kernel on
    /// chosen columns, the largest column index plus one), or `None` if it
    /// works on inputs of any width.
    fn input_dim(&self) -> Option<usize>;

    /// Number of hyperparameters (fixed ones included).
    fn n_params(&self) -> usize;

    /// Writes the unconstrained hyperparameters into `out` (length [`Kernel::n_params`]).
    fn params_into(&self, out: &mut [f64]);

    /// Sets the unconstrained hyperparameters from `params`.
    ///
    /// # Errors
    /// [`KernelError::ParamLength`] on a slice of the wrong length,
    /// [`KernelError::NonFiniteParam`] on a NaN or infinite value.
    fn set_params(&mut self, params: &[f64]) -> Result<(), KernelError>;

    /// Appends the name of each hyperparameter, prefixed by `prefix`.
    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>);

    /// Appends, for each hyperparameter, whether it is fixed (not learned).
    fn fixed_mask_into(&self, out: &mut Vec<bool>);

    /// Marks flat parameter `index` as fixed (`true`) or learned (`false`).
    ///
    /// # Errors
    /// [`KernelError::ParamIndex`] when `index >= n_params()`.
    fn set_fixed(&mut self, index: usize, fixed: bool) -> Result<(), KernelError>;

    /// Marks every parameter as fixed (`true`) or learned (`false`).
    fn fix_all(&mut self, fixed: bool);

    /// Checks the whole kernel: structure (non-empty lists, fixed masks of the right
    /// length, an inner kernel of an [`crate::OnColumns`] reading no more columns than
    /// chosen) and every hyperparameter finite. Models call this once; every evaluation
    /// also calls it (it allocates nothing unless it fails).
    ///
    /// # Errors
    /// [`KernelError::Invalid`] or [`KernelError::NonFiniteParam`] (naming the
    /// parameter by its path, see [`Kernel::param_names`]).
    fn validate(&self) -> Result<(), KernelError>;

    /// Gram matrix K_ij = k(x_i, x_j), written into `out` (N×N).
    ///
    /// # Errors
    /// [`KernelError::InputDim`] when `x` has too few columns,
    /// [`KernelError::Shape`] when `out` is not N×N.
    fn gram_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError>;

    /// Cross matrix K_ij = k(a_i, b_j), written into `out` (Na×Nb).
    ///
    /// # Errors
    /// As [`Kernel::gram_into`].
    fn cross_into(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// Diagonal k(x_i, x_i), written into `out` (length N).
    ///
    /// # Errors
    /// As [`Kernel::gram_into`].
    fn diag_into(&self, x: MatRef<'_, f64>, out: &mut [f64]) -> Result<(), KernelError>;

    /// Back-propagates dL/dK through the Gram matrix K = k(X, X).
    ///
    /// `dl_dk` is N×N (it need not be symmetric: the full matrix is used, so a
    /// caller holding a symmetric gradient passes it whole). Adds dL/dθ to
    /// `dtheta` (length [`Kernel::n_params`]) and dL/dX to `dx` (N×width of X).
    ///
    /// # Errors
    /// As [`Kernel::gram_into`], and [`KernelError::Shape`] on buffers of the wrong size.
    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// Back-propagates dL/dK through the cross matrix K = k(A, B), adding dL/dθ
    /// to `dtheta` and dL/dA to `da` (B is held fixed).
    ///
    /// # Errors
    /// As [`Kernel::backprop_gram`].
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// As [`Kernel::backprop_cross`], and adds dL/dB to `db` as well, in the same pass (for
    /// a stationary kernel the gradient at b_j is a by-product of the one at A; a
    /// sparse GP needs both, for its inputs and its inducing inputs).
    ///
    /// # Errors
    /// As [`Kernel::backprop_cross`].
    fn backprop_cross_both(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// Back-propagates dL/dd through the diagonal d_i = k(x_i, x_i) (`dl_ddiag`, length N),
    /// adding dL/dθ to `dtheta` and dL/dX to `dx` (N×width of X).
    ///
    /// # Errors
    /// As [`Kernel::backprop_gram`].
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        dl_ddiag: &[f64],
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// The variance σ² of the kernel's white-noise part: the kernel splits as
    /// k(x, x') = k_signal(x, x') + σ² δ, where δ is 1 on the diagonal of a Gram matrix and 0
    /// elsewhere (see [`crate::White`]). So for any X,
    ///
    /// ```text
    /// gram(X) = cross(X, X) + σ² I,     diag(X) = diag(cross(X, X)) + σ²,
    /// ```
    ///
    /// and a cross matrix never holds the δ part. σ² sums the white terms of sums, times
    /// the factors of scalings; it is 0 for a kernel without white noise. A sparse Gaussian
    /// process bound takes σ² as its noise and the cross matrices as its signal, which makes
    /// every kernel of this crate sparse through the same back-propagation.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] for white noise inside a product (its δ part δ_ij k(x_i, x_i)
    /// is not a constant variance); parameter errors as [`Kernel::gram_into`].
    fn white_variance(&self) -> Result<f64, KernelError>;

    /// Back-propagates dL/dσ² of the white variance ([`Kernel::white_variance`]), adding
    /// dL/dθ = dL/dσ² · ∂σ²/∂θ to `dtheta`.
    ///
    /// # Errors
    /// As [`Kernel::white_variance`], and [`KernelError::ParamLength`] on a `dtheta` of the
    /// wrong length.
    fn backprop_white_variance(
        &self,
        dl_dvariance: f64,
        dtheta: &mut [f64],
    ) -> Result<(), KernelError>;

    // ---- provided conveniences -------------------------------------------------

    /// The lower triangle (diagonal included) of the Gram matrix, written into `out`
    /// (N×N); the strict upper triangle of `out` is unspecified afterwards.
    ///
    /// For a consumer that reads only the lower triangle (a Cholesky factorisation), this
    /// skips the mirrored half where the kernel can (a product, or a [`crate::Custom`]
    /// kernel, writes the whole matrix).
    ///
    /// # Errors
    /// As [`Kernel::gram_into`].
    fn gram_lower_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError>;

    /// Back-propagates a **symmetric** dL/dK through the Gram matrix, reading only the
    /// lower triangle of `dl_dk` (diagonal included; the strict upper triangle may hold
    /// anything). Gives what [`Kernel::backprop_gram`] gives for the full symmetric matrix.
    ///
    /// # Errors
    /// As [`Kernel::backprop_gram`].
    fn backprop_gram_lower(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// The unconstrained hyperparameters as a vector.
    fn params(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.n_params()];
        self.params_into(&mut p);
        p
    }

    /// The names of the hyperparameters.
    fn param_names(&self) -> Vec<String> {
        let mut v = Vec::with_capacity(self.n_params());
        self.param_names_into("", &mut v);
        v
    }

    /// For each hyperparameter, whether it is fixed.
    fn fixed_mask(&self) -> Vec<bool> {
        let mut v = Vec::with_capacity(self.n_params());
        self.fixed_mask_into(&mut v);
        v
    }

    /// The Gram matrix as a new matrix.
    ///
    /// # Errors
    /// As [`Kernel::gram_into`].
    fn gram(&self, x: MatRef<'_, f64>) -> Result<faer::Mat<f64>, KernelError> {
        let mut k = faer::Mat::zeros(x.nrows(), x.nrows());
        self.gram_into(x, k.as_mut())?;
        Ok(k)
    }

    /// The cross matrix as a new matrix.
    ///
    /// # Errors
    /// As [`Kernel::cross_into`].
    fn cross(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<faer::Mat<f64>, KernelError> {
        let mut k = faer::Mat::zeros(a.nrows(), b.nrows());
        self.cross_into(a, b, k.as_mut())?;
        Ok(k)
    }

    /// The diagonal as a new vector.
    ///
    /// # Errors
    /// As [`Kernel::diag_into`].
    fn diag(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>, KernelError> {
        let mut d = vec![0.0; x.nrows()];
        self.diag_into(x, &mut d)?;
        Ok(d)
    }
}

pub(crate) mod sealed {
    use std::fmt;

    use crate::BoxedKernel;

    /// The seal of [`crate::Kernel`]: implemented for the node types of this crate only (by
    /// the blanket impl over the node-level evaluation), and the way a generic node reaches
    /// [`crate::AnyKernel::boxed`].
    pub trait Sealed {
        /// The node behind a box, for [`crate::AnyKernel::Boxed`].
        fn into_boxed(self) -> BoxedKernel
        where
            Self: Sized + Clone + PartialEq + fmt::Debug + Send + Sync + 'static;
    }
}

impl<T: Eval> sealed::Sealed for T {
    fn into_boxed(self) -> BoxedKernel
    where
        Self: Sized + Clone + PartialEq + fmt::Debug + Send + Sync + 'static,
    {
        BoxedKernel::new(self)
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

/// Checks done by every public evaluation: a valid kernel and finite inputs of a width it
/// reads (`b`, for a cross matrix, as wide as `a`).
fn check_inputs<T: Eval>(
    k: &T,
    a: MatRef<'_, f64>,
    b: Option<MatRef<'_, f64>>,
) -> Result<(), KernelError> {
    Kernel::validate(k)?;
    let name = Eval::name(k);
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
    if let Some(d) = Eval::input_dim(k) {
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

/// Checks that a parameter or gradient slice has one entry per parameter.
fn check_param_len<T: Eval>(k: &T, values: &[f64]) -> Result<(), KernelError> {
    let n = Eval::n_params(k);
    if values.len() == n {
        Ok(())
    } else {
        Err(KernelError::ParamLength {
            kernel: Eval::name(k),
            expected: n,
            got: values.len(),
        })
    }
}

/// [`Kernel::gram_into`] and [`Kernel::gram_lower_into`]: inputs and shape checked, then
/// the Gram matrix (or its lower triangle) written.
fn checked_gram<T: Eval>(
    k: &T,
    x: MatRef<'_, f64>,
    out: MatMut<'_, f64>,
    part: Part,
) -> Result<(), KernelError> {
    clear_upper_simd_state();
    check_inputs(k, x, None)?;
    let n = x.nrows();
    check_shape(
        Eval::name(k),
        "gram output",
        (out.nrows(), out.ncols()),
        (n, n),
    )?;
    k.set_gram(x, 1.0, out, part)
}

/// [`Kernel::backprop_gram`] and [`Kernel::backprop_gram_lower`]: inputs and shapes
/// checked, then the back-propagation of the full or the symmetric-lower dL/dK.
fn checked_backprop_gram<T: Eval>(
    k: &T,
    x: MatRef<'_, f64>,
    dl_dk: MatRef<'_, f64>,
    dtheta: &mut [f64],
    dx: MatMut<'_, f64>,
    part: Part,
) -> Result<(), KernelError> {
    clear_upper_simd_state();
    check_inputs(k, x, None)?;
    let name = Eval::name(k);
    let n = x.nrows();
    check_shape(name, "dl_dk", (dl_dk.nrows(), dl_dk.ncols()), (n, n))?;
    check_shape(name, "dx", (dx.nrows(), dx.ncols()), (n, x.ncols()))?;
    check_param_len(k, dtheta)?;
    Eval::backprop_gram(k, x, dl_dk, 1.0, dtheta, dx, part).map(|_| ())
}

/// The checked surface of every node.
/// [`Kernel::backprop_cross`] and [`Kernel::backprop_cross_both`]: inputs and shapes checked,
/// then the back-propagation into A (and B).
fn checked_backprop_cross<T: Eval>(
    k: &T,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    dl_dk: MatRef<'_, f64>,
    dtheta: &mut [f64],
    da: MatMut<'_, f64>,
    db: Option<MatMut<'_, f64>>,
) -> Result<(), KernelError> {
    clear_upper_simd_state();
    check_inputs(k, a, Some(b))?;
    let name = Eval::name(k);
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
    check_param_len(k, dtheta)?;
    Eval::backprop_cross(k, a, b, dl_dk, 1.0, dtheta, da, db).map(|_| ())
}

impl<T: Eval> Kernel for T {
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
        check_param_len(self, params)?;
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

    fn set_fixed(&mut self, index: usize, fixed: bool) -> Result<(), KernelError> {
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

    fn fix_all(&mut self, fixed: bool) {
        self.mark_all(fixed);
    }

    fn validate(&self) -> Result<(), KernelError> {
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

    fn gram_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError> {
        checked_gram(self, x, out, Part::Full)
    }

    fn gram_lower_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError> {
        checked_gram(self, x, out, Part::Lower)
    }

    fn cross_into(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        clear_upper_simd_state();
        check_inputs(self, a, Some(b))?;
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
        clear_upper_simd_state();
        check_inputs(self, x, None)?;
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
        checked_backprop_gram(self, x, dl_dk, dtheta, dx, Part::Full)
    }

    fn backprop_gram_lower(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        checked_backprop_gram(self, x, dl_dk, dtheta, dx, Part::Lower)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        checked_backprop_cross(self, a, b, dl_dk, dtheta, da, None)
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
        checked_backprop_cross(self, a, b, dl_dk, dtheta, da, Some(db))
    }

    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        dl_ddiag: &[f64],
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        clear_upper_simd_state();
        check_inputs(self, x, None)?;
        let name = Eval::name(self);
        let n = x.nrows();
        check_shape(name, "dl_ddiag", (dl_ddiag.len(), 1), (n, 1))?;
        check_shape(name, "dx", (dx.nrows(), dx.ncols()), (n, x.ncols()))?;
        check_param_len(self, dtheta)?;
        Eval::backprop_diag(self, x, dl_ddiag, 1.0, dtheta, dx).map(|_| ())
    }

    fn white_variance(&self) -> Result<f64, KernelError> {
        Kernel::validate(self)?;
        Eval::white_variance(self)
    }

    fn backprop_white_variance(
        &self,
        dl_dvariance: f64,
        dtheta: &mut [f64],
    ) -> Result<(), KernelError> {
        Kernel::validate(self)?;
        check_param_len(self, dtheta)?;
        Eval::backprop_white_variance(self, dl_dvariance, dtheta).map(|_| ())
    }
}
