//! Kernels written outside this crate: the [`CustomKernel`] trait a user implements and the
//! [`Custom`] node that makes one a [`crate::Kernel`].
//!
//! A user writes the values of a cross matrix and their back-propagation (the diagonal has
//! defaults); [`Custom`] derives everything else.

use faer::{Mat, MatMut, MatRef};

use crate::eval::{Eval, FixedMarks, Part, first_non_finite_in, frobenius, mirror_lower};
use crate::{KernelError, clear_upper_simd_state};

/// A covariance function k(x, x') written by a user: implement this, then use it through
/// [`Custom::new`] as a [`crate::Kernel`] of its own, or through
/// [`crate::AnyKernel::custom`] inside a tree of the built-in kernels (sums, products,
/// scalings, column restrictions). The [crate documentation](crate#adding-a-kernel) has a
/// worked example, and [`crate::testing`] the checks it should pass.
///
/// The contract:
///
/// * k is symmetric, k(x, x') = k(x', x), and positive semi-definite; a Gram matrix is
///   k(X, X), so a custom kernel has no white-noise part (add [`crate::White`] for one).
/// * Hyperparameters form one flat vector in an unconstrained space (logarithms of positive
///   quantities). The caller has already checked what the methods receive: a parameter slice
///   of length [`CustomKernel::n_params`] with finite values, finite inputs at least
///   [`CustomKernel::input_dim`] columns wide (the same width for both sides of a cross
///   matrix), output and gradient buffers of the right shapes.
/// * Evaluations *add* α times their values to the output, and back-propagations *add* α
///   times their gradients: for L depending on the cross matrix K = k(A, B) through
///   dL/dK = α G, add dL/dθ_p = α Σ_ij G_ij ∂K_ij/∂θ_p to `dtheta[p]` and
///   dL/da_ic = α Σ_j G_ij ∂k(a_i, b_j)/∂a_ic to `da[(i, c)]` (B is held fixed).
/// * A method may return a [`KernelError`] for inputs it cannot take (for example
///   [`KernelError::InputDim`] for a width it does not read), naming the kernel.
pub trait CustomKernel {
    /// A short name for messages and the parameter names, for example `"periodic"`.
    fn name(&self) -> &'static str;

    /// The number of input columns the kernel needs at least, or `None` (the default) if it
    /// works on inputs of any width.
    fn input_dim(&self) -> Option<usize> {
        None
    }

    /// Number of hyperparameters.
    fn n_params(&self) -> usize;

    /// The name of hyperparameter `index` (< [`CustomKernel::n_params`]), for example
    /// `"period"`; the full name is prefixed with the kernel's name and its place in a tree,
    /// as in `sum[0].periodic.period`.
    fn param_name(&self, index: usize) -> String;

    /// Writes the unconstrained hyperparameters into `out` (length
    /// [`CustomKernel::n_params`]).
    fn params_into(&self, out: &mut [f64]);

    /// Sets the unconstrained hyperparameters (length and finiteness checked by the caller).
    fn set_params(&mut self, params: &[f64]);

    /// `out[(i, j)] += α k(a_i, b_j)` for the Na×Nb matrix `out`.
    ///
    /// # Errors
    /// Whatever the kernel cannot evaluate, as a [`KernelError`].
    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// Adds dL/dθ to `dtheta` and dL/dA to `da` for dL/dK = α G, K = k(A, B) (see the trait
    /// documentation).
    ///
    /// # Errors
    /// As [`CustomKernel::add_cross`].
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<(), KernelError>;

    /// `out[i] += α k(x_i, x_i)`. The default evaluates a 1×1 cross matrix per row; a kernel
    /// with a cheap diagonal (a stationary one: its variance) overrides it.
    ///
    /// # Errors
    /// As [`CustomKernel::add_cross`].
    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        for (i, o) in out.iter_mut().enumerate() {
            let xi = x.subrows(i, 1);
            let cell = MatMut::from_column_major_slice_mut(std::slice::from_mut(o), 1, 1);
            self.add_cross(xi, xi, alpha, cell)?;
        }
        Ok(())
    }

    /// For L depending on the diagonal d_i = k(x_i, x_i) through dL/dd = α g, adds dL/dθ to
    /// `dtheta` and dL/dX to `dx` (x_i is both arguments of k). The default back-propagates a
    /// 1×1 cross matrix per row and doubles its dL/da, by the symmetry of k.
    ///
    /// # Errors
    /// As [`CustomKernel::add_cross`].
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let mut da = Mat::<f64>::zeros(1, x.ncols());
        for (i, gi) in g.iter().enumerate() {
            let xi = x.subrows(i, 1);
            da.fill(0.0);
            let cell = MatRef::from_column_major_slice(std::slice::from_ref(gi), 1, 1);
            self.backprop_cross(xi, xi, cell, alpha, dtheta, da.as_mut())?;
            for c in 0..x.ncols() {
                dx[(i, c)] += 2.0 * da[(0, c)];
            }
        }
        Ok(())
    }
}

/// A [`CustomKernel`] as a kernel node, which implements [`crate::Kernel`]. Flat parameters:
/// the custom kernel's; names `<name>.<param_name>`.
///
/// The node adds the fixed marks and derives what the custom kernel does not write: the
/// Gram matrix K = k(X, X) (whole, also where only the lower triangle is asked for), its
/// back-propagation from the cross one (dL/dX gets both arguments' share, by the symmetry of
/// k), the prefixed parameter names, the checks of the public surface, and the inner
/// product ⟨α G, K⟩ a [`crate::Scale`] above it needs. These derived forms cost an extra
/// evaluation of K per back-propagation and N×N temporaries: a kernel that needs the speed
/// of the built-in ones belongs in this crate.
#[derive(Debug, Clone, PartialEq)]
pub struct Custom<K> {
    kernel: K,
    fixed: FixedMarks,
}

impl<K: CustomKernel> Custom<K> {
    /// The node of `kernel`, with every parameter learned.
    pub fn new(kernel: K) -> Self {
        let fixed = FixedMarks::learned(kernel.n_params());
        Self { kernel, fixed }
    }

    /// The custom kernel (with the parameters last set).
    pub fn kernel(&self) -> &K {
        &self.kernel
    }

    /// K = k(a, b) as a new matrix.
    fn matrix(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Mat<f64>, KernelError> {
        let mut k = Mat::zeros(a.nrows(), b.nrows());
        self.kernel.add_cross(a, b, 1.0, k.as_mut())?;
        Ok(k)
    }
}

/// Runs user code, then clears the upper halves of the vector registers (user code may call
/// faer, whose products can leave them dirty, see `simd.rs`), whatever it returned.
fn user<R>(f: impl FnOnce() -> R) -> R {
    let r = f();
    clear_upper_simd_state();
    r
}

impl<K: CustomKernel> Eval for Custom<K> {
    fn name(&self) -> &'static str {
        self.kernel.name()
    }

    fn input_dim(&self) -> Option<usize> {
        self.kernel.input_dim()
    }

    fn n_params(&self) -> usize {
        self.kernel.n_params()
    }

    fn params_into(&self, out: &mut [f64]) {
        self.kernel.params_into(out);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.kernel.set_params(params);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        let name = self.kernel.name();
        for i in 0..self.kernel.n_params() {
            out.push(format!("{prefix}{name}.{}", self.kernel.param_name(i)));
        }
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        self.fixed.mask_into(self.n_params(), out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.fixed.mark(self.n_params(), index, fixed);
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed.mark_all(self.n_params(), fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        self.fixed.check(self.kernel.name(), self.n_params())
    }

    /// Reads the parameters through a stack buffer (a heap one beyond 32 parameters).
    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        let n = self.n_params();
        let mut stack = [0.0; 32];
        let mut heap = Vec::new();
        let values = if n <= stack.len() {
            &mut stack[..n]
        } else {
            heap.resize(n, 0.0);
            &mut heap[..]
        };
        self.kernel.params_into(values);
        first_non_finite_in(values).map(|i| (i, self.kernel.name()))
    }

    /// The whole matrix k(X, X), which serves every part.
    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        _part: Part,
    ) -> Result<(), KernelError> {
        user(|| self.kernel.add_cross(x, x, alpha, out))
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        user(|| self.kernel.add_cross(a, b, alpha, out))
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        user(|| self.kernel.add_diag(x, alpha, out))
    }

    /// Through the cross back-propagation with the symmetric S = (G + Gᵀ)/2: dL/dθ is the
    /// same for S as for G (K is symmetric), and dL/dx_i = α Σ_j (G_ij + G_ji) ∂₁k(x_i, x_j)
    /// (k symmetric, so ∂₂k(x_j, x_i) = ∂₁k(x_i, x_j)) is twice the cross result for S.
    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        let s = match part {
            Part::Full => Mat::from_fn(g.nrows(), g.ncols(), |i, j| 0.5 * (g[(i, j)] + g[(j, i)])),
            Part::Lower => mirror_lower(g),
        };
        user(|| {
            let dot = alpha * frobenius(s.as_ref(), self.matrix(x, x)?.as_ref());
            let mut dxs = Mat::zeros(x.nrows(), x.ncols());
            self.kernel
                .backprop_cross(x, x, s.as_ref(), alpha, dtheta, dxs.as_mut())?;
            for c in 0..x.ncols() {
                for i in 0..x.nrows() {
                    dx[(i, c)] += 2.0 * dxs[(i, c)];
                }
            }
            Ok(dot)
        })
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
        user(|| {
            let dot = alpha * frobenius(g, self.matrix(a, b)?.as_ref());
            self.kernel.backprop_cross(a, b, g, alpha, dtheta, da)?;
            if let Some(db) = db {
                // k is symmetric: dL/dB for k(A, B) and G is dL/dA' for k(B, A) and Gᵀ (its
                // dθ share is already counted above, so it goes to a scratch vector).
                let mut scratch = vec![0.0; dtheta.len()];
                self.kernel
                    .backprop_cross(b, a, g.transpose(), alpha, &mut scratch, db)?;
            }
            Ok(dot)
        })
    }

    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        user(|| {
            let mut d = vec![0.0; x.nrows()];
            self.kernel.add_diag(x, 1.0, &mut d)?;
            let dot = alpha * g.iter().zip(&d).map(|(g, d)| g * d).sum::<f64>();
            self.kernel.backprop_diag(x, g, alpha, dtheta, dx)?;
            Ok(dot)
        })
    }
}
