//! [`ObservationPredictor`]: Y at new latent points from a fitted observation GP.
//!
//! With training latents X, centred outputs Y_c (columns scaled by W in the
//! model), K = k_Y(X, X) = L Lᵀ and A = K⁻¹ Y_c, the predictive distribution of
//! y_d at a new latent point x* is Gaussian with
//!
//! ```text
//! mean     μ_d(x*) = m_d + k(x*, X) A_{:,d}                  (m = data mean)
//! variance σ²_d(x*) = ( k(x*, x*) − k(x*, X) K⁻¹ k(X, x*) ) / w_d²
//! ```
//!
//! (the w_d cancel from the mean; k(x*, x*) includes the kernel's white-noise
//! variance, so σ² is the variance of a new noisy observation). The variance term
//! uses v = L⁻¹ k(X, x*), σ² = k(x*, x*) − |v|².

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use gp_kernels::{AnyKernel, Kernel};

use crate::GplvmError;
use crate::error::{check_finite, check_shape};
use crate::gaussian::GaussianTerm;

/// Predictive mean and variance of Y at new latent points.
#[derive(Debug, Clone, PartialEq)]
pub struct YPrediction {
    /// Predictive means (M×D), data mean added back.
    pub mean: Mat<f64>,
    /// Predictive variances (M×D).
    pub variance: Mat<f64>,
}

/// A fitted observation GP, factorised once, predicting Y at new latents.
#[derive(Debug)]
pub struct ObservationPredictor {
    kernel: AnyKernel,
    x: Mat<f64>,
    mean: Vec<f64>,
    w: Vec<f64>,
    gauss: GaussianTerm,
    /// A = K⁻¹ Y_c.
    alpha: Mat<f64>,
}

impl ObservationPredictor {
    /// Factorises K = k(X, X) and solves A = K⁻¹ Y_c.
    ///
    /// `y_centered` is N×D, `mean` the data mean (length D), `w` the scales
    /// (length D; `None` means all ones).
    ///
    /// # Errors
    /// Shape or non-finite errors, kernel errors, and a K that is not
    /// positive definite after the jitter schedule.
    pub fn new(
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        y_centered: MatRef<'_, f64>,
        mean: &[f64],
        w: Option<&[f64]>,
    ) -> Result<Self, GplvmError> {
        let (n, d) = (y_centered.nrows(), y_centered.ncols());
        check_shape("X", (x.nrows(), x.ncols()), n, x.ncols())?;
        check_shape("mean", (mean.len(), 1), d, 1)?;
        check_finite("X", x)?;
        check_finite("Y", y_centered)?;
        let w = match w {
            Some(w) => {
                check_shape("w", (w.len(), 1), d, 1)?;
                w.to_vec()
            }
            None => vec![1.0; d],
        };
        let mut gauss = GaussianTerm::new(n, d);
        let k = kernel.gram(x)?;
        gauss.factor(k.as_ref())?;
        let mut alpha = y_centered.to_owned();
        gauss.solve_in_place(alpha.as_mut())?;
        Ok(Self {
            kernel: kernel.clone(),
            x: x.to_owned(),
            mean: mean.to_vec(),
            w,
            gauss,
            alpha,
        })
    }

    /// Output dimension D.
    pub fn d(&self) -> usize {
        self.mean.len()
    }

    /// Jitter used in the factorisation of K.
    pub fn jitter(&self) -> f64 {
        self.gauss.jitter()
    }

    /// The lower Cholesky factor L of K (+ jitter).
    pub fn chol(&self) -> MatRef<'_, f64> {
        self.gauss.chol()
    }

    /// A = K⁻¹ Y_c (N×D).
    pub fn alpha(&self) -> MatRef<'_, f64> {
        self.alpha.as_ref()
    }

    /// Predictive means only (M×D) at the rows of `x_new` (M×q).
    ///
    /// # Errors
    /// Kernel errors (input width) and non-finite inputs.
    pub fn predict_mean(&self, x_new: MatRef<'_, f64>) -> Result<Mat<f64>, GplvmError> {
        check_finite("new latents", x_new)?;
        crate::simd::clear_upper_simd_state();
        let ks = self.kernel.cross(x_new, self.x.as_ref())?;
        crate::simd::clear_upper_simd_state();
        let mut mean = Mat::zeros(x_new.nrows(), self.d());
        matmul(
            mean.as_mut(),
            Accum::Replace,
            ks.as_ref(),
            self.alpha.as_ref(),
            1.0,
            Par::Seq,
        );
        crate::simd::clear_upper_simd_state();
        for j in 0..self.d() {
            for i in 0..x_new.nrows() {
                mean[(i, j)] += self.mean[j];
            }
        }
        Ok(mean)
    }

    /// Latent variance s(x*) = k(x*, x*) − k(x*, X) K⁻¹ k(X, x*) at each row (before
    /// the division by w_d²).
    ///
    /// # Errors
    /// Kernel errors and non-finite inputs.
    pub fn predict_base_variance(&self, x_new: MatRef<'_, f64>) -> Result<Vec<f64>, GplvmError> {
        check_finite("new latents", x_new)?;
        crate::simd::clear_upper_simd_state();
        let mut v = self.kernel.cross(self.x.as_ref(), x_new)?;
        crate::simd::clear_upper_simd_state();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            self.gauss.chol(),
            v.as_mut(),
            Par::Seq,
        );
        crate::simd::clear_upper_simd_state();
        let mut s = self.kernel.diag(x_new)?;
        for (j, sj) in s.iter_mut().enumerate() {
            let c = v.col(j);
            let mut q = 0.0;
            for i in 0..c.nrows() {
                q += c[i] * c[i];
            }
            *sj = (*sj - q).max(0.0);
        }
        Ok(s)
    }

    /// Predictive mean and variance of Y at the rows of `x_new` (M×q); see the
    /// [module documentation](self).
    ///
    /// # Errors
    /// As [`Self::predict_mean`].
    pub fn predict(&self, x_new: MatRef<'_, f64>) -> Result<YPrediction, GplvmError> {
        let mean = self.predict_mean(x_new)?;
        let s = self.predict_base_variance(x_new)?;
        let variance = Mat::from_fn(x_new.nrows(), self.d(), |i, j| {
            s[i] / (self.w[j] * self.w[j])
        });
        Ok(YPrediction { mean, variance })
    }
}
