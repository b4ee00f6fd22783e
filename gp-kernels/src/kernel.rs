//! The [`Kernel`] trait: the contract between covariance functions and models.

use faer::{MatMut, MatRef};

use crate::KernelError;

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
pub trait Kernel {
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
    /// skips the mirrored half. The default writes the whole matrix.
    ///
    /// # Errors
    /// As [`Kernel::gram_into`].
    fn gram_lower_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) -> Result<(), KernelError> {
        self.gram_into(x, out)
    }

    /// Back-propagates a **symmetric** dL/dK through the Gram matrix, reading only the
    /// lower triangle of `dl_dk` (diagonal included; the strict upper triangle may hold
    /// anything). Gives what [`Kernel::backprop_gram`] gives for the full symmetric matrix.
    ///
    /// The default mirrors `dl_dk` into a new matrix and calls [`Kernel::backprop_gram`].
    ///
    /// # Errors
    /// As [`Kernel::backprop_gram`].
    fn backprop_gram_lower(
        &self,
        x: MatRef<'_, f64>,
        dl_dk: MatRef<'_, f64>,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let full = crate::eval::mirror_lower(dl_dk);
        self.backprop_gram(x, full.as_ref(), dtheta, dx)
    }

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
