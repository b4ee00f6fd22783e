//! [`GpTerm`]: the Gaussian term of one GP through its kernel, exact or sparse, chosen by a
//! [`Sparsity`] setting.
//!
//! For inputs X (N×q), outputs Y (N×D, columns scaled by W) and a kernel k, the term is
//! λ · (−ln p(Y | X)) of the GP with that kernel (its white part the noise), times a weight λ:
//!
//! * [`GpTerm::Dense`]: exactly, K = k(X, X) through [`crate::GaussianTerm`]
//!   (`L = D/2 ln|K| + 1/2 tr(K⁻¹ Y W² Yᵀ) − N ln|W| + ND/2 ln 2π`), O(N³) time, O(N²) memory;
//!   only lower triangles of K and dL/dK are formed.
//! * [`GpTerm::Sparse`]: the negative collapsed bound of [`crate::sparse`] with M inducing inputs
//!   Z, O(N M²) time, O(N M) memory. It is never below the exact term and equals it at Z = X.
//!
//! This is the one place where the GPLVM's observation term and the GPDM's observation and
//! dynamics terms are computed; a model holds one `GpTerm` per term, and switching a term
//! between dense and sparse is a setting, not a different model. Gradients are **added** into
//! [`TermGrads`]: dL/dX, dL/dθ, and when asked dL/dY (outputs that are parameters, as the
//! GPDM's dynamics outputs), dL/dw and dL/dZ.

use faer::{Mat, MatMut, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use serde::{Deserialize, Serialize};

use crate::GplvmError;
use crate::error::check_shape;
use crate::gaussian::{GaussianEval, GaussianTerm, scale_lower};
use crate::sparse::SparseTerm;

/// Where the gradients of one term evaluation go: every present buffer is **added** to.
#[derive(Debug)]
pub struct TermGrads<'a> {
    /// dL/dX of the inputs (N×q).
    pub dx: MatMut<'a, f64>,
    /// dL/dθ of every kernel parameter (fixed ones included).
    pub dtheta: &'a mut [f64],
    /// dL/dY of the outputs (N×D), when the outputs are parameters too (the GPDM's dynamics).
    pub dy: Option<MatMut<'a, f64>>,
    /// dL/dw of the column scales, when W is given.
    pub dw: Option<&'a mut [f64]>,
    /// dL/dZ of the inducing inputs (M×q); a sparse term only.
    pub dz: Option<MatMut<'a, f64>>,
}

/// How a model computes one of its Gaussian terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sparsity {
    /// Exactly, with the N×N covariance (the default).
    #[default]
    Dense,
    /// The sparse bound with this many inducing inputs (initialised from the term's inputs by
    /// [`crate::inducing::kmeans`] and learned with everything else).
    Inducing(usize),
}

/// The exact term: K = k(X, X) and the dense Gaussian term, with its workspace (K, dL/dK).
#[derive(Debug)]
pub struct DenseTerm {
    gauss: GaussianTerm,
    k: Mat<f64>,
    dl_dk: Mat<f64>,
    dw: Vec<f64>,
}

impl DenseTerm {
    /// A term for N rows and D output columns.
    pub fn new(n: usize, d: usize) -> Self {
        Self {
            gauss: GaussianTerm::new(n, d),
            k: Mat::zeros(n, n),
            dl_dk: Mat::zeros(n, n),
            dw: vec![0.0; d],
        }
    }

    /// The Gaussian term (its factorisation and K⁻¹ Y W after an evaluation).
    pub fn gaussian(&self) -> &GaussianTerm {
        &self.gauss
    }

    /// Evaluates λ·L (see the [module documentation](self)) and adds λ times its gradients.
    ///
    /// # Errors
    /// Kernel errors, shapes, and the errors of [`GaussianTerm::evaluate`].
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        weight: f64,
        grads: TermGrads<'_>,
    ) -> Result<GaussianEval, GplvmError> {
        let (n, d) = (self.gauss.n(), self.gauss.d());
        let TermGrads {
            dx, dtheta, dy, dw, ..
        } = grads;
        if let Some(dy) = &dy {
            check_shape("dY", (dy.nrows(), dy.ncols()), n, d)?;
        }
        if let (Some(_), Some(dw)) = (w, dw.as_deref()) {
            check_shape("dw", (dw.len(), 1), d, 1)?;
        }
        // A kernel with a linear part leaves the SIMD state dirty (faer matmul); see
        // [`crate::simd`]. Clean it before and after each kernel call.
        crate::simd::clear_upper_simd_state();
        kernel.gram_lower_into(x, self.k.as_mut())?;
        crate::simd::clear_upper_simd_state();
        let want_dw = w.is_some() && dw.is_some();
        let eval = self.gauss.evaluate_lower(
            self.k.as_ref(),
            y,
            w,
            self.dl_dk.as_mut(),
            if want_dw { Some(&mut self.dw) } else { None },
        )?;
        if weight != 1.0 {
            scale_lower(self.dl_dk.as_mut(), weight);
        }
        kernel.backprop_gram_lower(x, self.dl_dk.as_ref(), dtheta, dx)?;
        crate::simd::clear_upper_simd_state();
        if let Some(mut dy) = dy {
            // dL/dY = K⁻¹ Y W² = A W.
            let a = self.gauss.alpha();
            for j in 0..d {
                let s = weight * w.map_or(1.0, |w| w[j]);
                for i in 0..n {
                    dy[(i, j)] += s * a[(i, j)];
                }
            }
        }
        if let (true, Some(dw)) = (want_dw, dw) {
            for (a, b) in dw.iter_mut().zip(&self.dw) {
                *a += weight * *b;
            }
        }
        Ok(GaussianEval {
            value: weight * eval.value,
            jitter: eval.jitter,
        })
    }
}

/// The Gaussian term of one GP, exact or sparse; see the [module documentation](self).
#[derive(Debug)]
// One per term of a model, built once: the variants' sizes (a few hundred bytes of headers
// around heap buffers) do not matter.
#[allow(clippy::large_enum_variant)]
pub enum GpTerm {
    /// K = k(X, X), exactly.
    Dense(DenseTerm),
    /// The collapsed bound with inducing inputs.
    Sparse(SparseTerm),
}

impl GpTerm {
    /// A term for N rows and D output columns, dense or with M inducing inputs.
    ///
    /// # Errors
    /// [`GplvmError::InvalidSetting`] for `Sparsity::Inducing(0)`.
    pub fn new(n: usize, d: usize, sparsity: Sparsity) -> Result<Self, GplvmError> {
        Ok(match sparsity {
            Sparsity::Dense => Self::Dense(DenseTerm::new(n, d)),
            Sparsity::Inducing(m) => Self::Sparse(SparseTerm::new(n, m, d)?),
        })
    }

    /// The setting this term was built for.
    pub fn sparsity(&self) -> Sparsity {
        match self {
            Self::Dense(_) => Sparsity::Dense,
            Self::Sparse(s) => Sparsity::Inducing(s.m()),
        }
    }

    /// Evaluates the weighted term for inputs `x`, inducing inputs `z` (`Some` exactly for a
    /// sparse term), outputs `y` and scales `w`, and adds the weighted gradients into `grads`.
    ///
    /// # Errors
    /// Inducing inputs given to a dense term or missing for a sparse one
    /// ([`GplvmError::InvalidSetting`]), and the errors of [`DenseTerm::evaluate`] and
    /// [`SparseTerm::evaluate`].
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: Option<MatRef<'_, f64>>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        weight: f64,
        grads: TermGrads<'_>,
    ) -> Result<GaussianEval, GplvmError> {
        match (self, z) {
            (Self::Dense(t), None) => t.evaluate(kernel, x, y, w, weight, grads),
            (Self::Sparse(t), Some(z)) => t.evaluate(kernel, x, z, y, w, weight, grads),
            (Self::Dense(_), Some(_)) => Err(GplvmError::InvalidSetting {
                name: "inducing",
                reason: "inducing inputs given to a dense term".into(),
            }),
            (Self::Sparse(_), None) => Err(GplvmError::InvalidSetting {
                name: "inducing",
                reason: "a sparse term needs its inducing inputs".into(),
            }),
        }
    }
}
