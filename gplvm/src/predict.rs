//! Prediction from a fitted GP: [`GpPosterior`] (one GP, dense or sparse) and
//! [`ObservationPredictor`] (Y at new latent points).
//!
//! **Dense.** With training inputs X, outputs Y, K = k(X, X) = L Lᵀ and A = K⁻¹ Y, the
//! predictive distribution of column d at a new input x* is Gaussian with
//!
//! ```text
//! mean     μ_d(x*) = k(x*, X) A_{:,d}
//! variance s(x*)   = k(x*, x*) − k(x*, X) K⁻¹ k(X, x*) = k(x*, x*) − |L⁻¹ k(X, x*)|²
//! ```
//!
//! **Sparse** (the posterior of the bound of [`crate::sparse`], Titsias 2009), with inducing
//! inputs Z, K_uu = L Lᵀ, B = L_B L_Bᵀ and the weights a_u of the bound:
//!
//! ```text
//! mean     μ_d(x*) = k(x*, Z) a_u_{:,d}
//! variance s(x*)   = k(x*, x*) − |L⁻¹ k(Z, x*)|² + |L_B⁻¹ L⁻¹ k(Z, x*)|²
//! ```
//!
//! (k(x*, Z) holds no white part, k(x*, x*) does, so s is the variance of a new noisy
//! observation in both.) Both are "centres and weights": the mean is a cross matrix times
//! weights, and the variance is s = k(x*, x*) − k(x*, C) V k(C, x*) with V = K⁻¹ (dense) or
//! K_uu⁻¹ − (K_uu + σ⁻² K_uf K_fu)⁻¹ (sparse), which [`GpPosterior::variance_solve`] applies
//! (latent inference differentiates through it). A sparse posterior costs O(M²) per new
//! point instead of O(N²).

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use gp_kernels::{AnyKernel, Kernel};

use crate::GplvmError;
use crate::error::{check_finite, check_shape};
use crate::gaussian::GaussianTerm;

/// One fitted GP, factorised once: mean and variance at new inputs (dense or sparse); see the
/// [module documentation](self).
#[derive(Debug, Clone)]
pub struct GpPosterior {
    kernel: AnyKernel,
    /// X (dense) or Z (sparse).
    centres: Mat<f64>,
    /// A = K⁻¹ Y (dense) or a_u (sparse).
    weights: Mat<f64>,
    /// Lower factor of K (dense) or K_uu (sparse).
    chol: Mat<f64>,
    /// Lower factor of B (sparse only).
    chol_b: Option<Mat<f64>>,
    jitter: f64,
}

impl GpPosterior {
    /// The posterior of the GP with `kernel`, inputs `x` (N×q) and outputs `y` (N×D): exact
    /// for `z = None`, the sparse bound's with inducing inputs `z` (M×q) otherwise.
    ///
    /// # Errors
    /// Shape or non-finite errors, kernel errors, and a covariance that is not positive
    /// definite after the jitter schedule.
    pub fn new(
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: Option<MatRef<'_, f64>>,
        y: MatRef<'_, f64>,
    ) -> Result<Self, GplvmError> {
        let (n, d) = (y.nrows(), y.ncols());
        check_shape("X", (x.nrows(), x.ncols()), n, x.ncols())?;
        check_finite("X", x)?;
        check_finite("Y", y)?;
        match z {
            None => {
                let mut gauss = GaussianTerm::new(n, d);
                crate::simd::clear_upper_simd_state();
                let k = kernel.gram(x)?;
                crate::simd::clear_upper_simd_state();
                let jitter = gauss.factor(k.as_ref())?;
                let mut weights = y.to_owned();
                gauss.solve_in_place(weights.as_mut())?;
                Ok(Self {
                    kernel: kernel.clone(),
                    centres: x.to_owned(),
                    weights,
                    chol: gauss.chol().to_owned(),
                    chol_b: None,
                    jitter,
                })
            }
            Some(z) => {
                check_finite("inducing inputs", z)?;
                let stats = SparseStatistics::new(kernel, x, z, y)?;
                Self::from_statistics(kernel, z, &stats)
            }
        }
    }

    /// The posterior of the sparse bound from its sufficient statistics (see
    /// [`SparseStatistics`]: C P = K_uf Y and C Cᵀ = K_uf K_fu): with σ² the kernel's white
    /// variance and K_uu = k_s(Z, Z) = L Lᵀ (jitter as in [`crate::sparse`]),
    ///
    /// ```text
    /// A = L⁻¹ C / σ,   B = I + A Aᵀ = L_B L_Bᵀ,   a_u = σ⁻¹ L⁻ᵀ B⁻¹ A P
    /// ```
    ///
    /// (the B and a_u of the bound, whose A = L⁻¹ K_uf / σ has A Aᵀ the same). O(M³ + M² k):
    /// no training input is needed, which is what lets a model whose statistics are stored
    /// predict without its training data, and what lets a change of a kernel's scale factors
    /// cost only this once the statistics of each scaled part are known (the coupling
    /// modulation of the CGPDM).
    ///
    /// # Errors
    /// Shapes, non-finite statistics, a kernel without a white part σ² > 0, kernel errors, and
    /// K_uu or B not positive definite after the jitter schedule.
    pub fn from_statistics(
        kernel: &AnyKernel,
        z: MatRef<'_, f64>,
        stats: &SparseStatistics,
    ) -> Result<Self, GplvmError> {
        let m = z.nrows();
        let k = stats.cross.ncols();
        let d = stats.projected.ncols();
        check_shape("C", (stats.cross.nrows(), k), m, k)?;
        check_shape("P", (stats.projected.nrows(), d), k, d)?;
        check_finite("inducing inputs", z)?;
        check_finite("C", stats.cross.as_ref())?;
        check_finite("P", stats.projected.as_ref())?;
        let s2 = crate::sparse::noise_variance(kernel)?;
        let sd = s2.sqrt();
        crate::simd::clear_upper_simd_state();
        let kuu = kernel.cross(z, z)?;
        crate::simd::clear_upper_simd_state();
        let mut uu = GaussianTerm::new(m, 0);
        let jitter = uu.factor_regularised(kuu.as_ref())?;
        let l = uu.chol();
        let mut a = stats.cross.clone();
        for j in 0..k {
            a.col_as_slice_mut(j).iter_mut().for_each(|v| *v /= sd);
        }
        solve_lower_triangular_in_place(l, a.as_mut(), Par::Seq);
        let mut b = Mat::zeros(m, m);
        matmul(
            b.as_mut(),
            Accum::Replace,
            a.as_ref(),
            a.as_ref().transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..m {
            b[(i, i)] += 1.0;
        }
        let mut bt = GaussianTerm::new(m, 0);
        bt.factor(b.as_ref())?;
        let lb = bt.chol();
        let mut weights = Mat::zeros(m, d);
        matmul(
            weights.as_mut(),
            Accum::Replace,
            a.as_ref(),
            stats.projected.as_ref(),
            1.0 / sd,
            Par::Seq,
        );
        solve_lower_triangular_in_place(lb, weights.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(lb.transpose(), weights.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(l.transpose(), weights.as_mut(), Par::Seq);
        crate::simd::clear_upper_simd_state();
        Ok(Self {
            kernel: kernel.clone(),
            centres: z.to_owned(),
            weights,
            chol: l.to_owned(),
            chol_b: Some(lb.to_owned()),
            jitter,
        })
    }

    /// Whether this is the posterior of a sparse term.
    pub fn is_sparse(&self) -> bool {
        self.chol_b.is_some()
    }

    /// The kernel.
    pub fn kernel(&self) -> &AnyKernel {
        &self.kernel
    }

    /// The centres C of the cross matrices: the training inputs (dense) or the inducing
    /// inputs (sparse).
    pub fn centres(&self) -> MatRef<'_, f64> {
        self.centres.as_ref()
    }

    /// The weights W_c of the mean k(x*, C) W_c (rows: centres, columns: outputs).
    pub fn weights(&self) -> MatRef<'_, f64> {
        self.weights.as_ref()
    }

    /// Jitter of the factorisation of K (dense) or K_uu (sparse).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// The cross matrix k(x_new, C) (rows of `x_new`, columns: centres).
    ///
    /// # Errors
    /// Kernel errors and non-finite inputs.
    pub fn cross(&self, x_new: MatRef<'_, f64>) -> Result<Mat<f64>, GplvmError> {
        check_finite("new inputs", x_new)?;
        crate::simd::clear_upper_simd_state();
        let ks = self.kernel.cross(x_new, self.centres.as_ref())?;
        crate::simd::clear_upper_simd_state();
        Ok(ks)
    }

    /// Predictive means (rows of `x_new` × D), without any data mean.
    ///
    /// # Errors
    /// Kernel errors (input width) and non-finite inputs.
    pub fn mean(&self, x_new: MatRef<'_, f64>) -> Result<Mat<f64>, GplvmError> {
        let ks = self.cross(x_new)?;
        Ok(self.mean_from(ks.transpose()))
    }

    /// The predictive variance s(x*) at each row of `x_new` (the same for every output
    /// column).
    ///
    /// # Errors
    /// Kernel errors and non-finite inputs.
    pub fn variance(&self, x_new: MatRef<'_, f64>) -> Result<Vec<f64>, GplvmError> {
        let kt = self.cross(x_new)?.transpose().to_owned();
        self.variance_from(x_new, kt)
    }

    /// Predictive means (rows of `x_new` × D) and variances, from one cross matrix.
    ///
    /// # Errors
    /// Kernel errors and non-finite inputs.
    pub fn mean_and_variance(
        &self,
        x_new: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Vec<f64>), GplvmError> {
        let kt = self.cross(x_new)?.transpose().to_owned();
        let mean = self.mean_from(kt.as_ref());
        Ok((mean, self.variance_from(x_new, kt)?))
    }

    /// k(x*, C) W_c from kt = k(C, x*) (centres × m).
    fn mean_from(&self, kt: MatRef<'_, f64>) -> Mat<f64> {
        let mut mean = Mat::zeros(kt.ncols(), self.weights.ncols());
        matmul(
            mean.as_mut(),
            Accum::Replace,
            kt.transpose(),
            self.weights.as_ref(),
            1.0,
            Par::Seq,
        );
        crate::simd::clear_upper_simd_state();
        mean
    }

    /// s(x*) from kt = k(C, x*) (overwritten).
    fn variance_from(
        &self,
        x_new: MatRef<'_, f64>,
        mut v: Mat<f64>,
    ) -> Result<Vec<f64>, GplvmError> {
        solve_lower_triangular_in_place(self.chol.as_ref(), v.as_mut(), Par::Seq);
        crate::simd::clear_upper_simd_state();
        let mut s = self.kernel.diag(x_new)?;
        for (j, sj) in s.iter_mut().enumerate() {
            *sj -= sum_sq(v.as_ref(), j);
        }
        if let Some(lb) = &self.chol_b {
            solve_lower_triangular_in_place(lb.as_ref(), v.as_mut(), Par::Seq);
            for (j, sj) in s.iter_mut().enumerate() {
                *sj += sum_sq(v.as_ref(), j);
            }
        }
        crate::simd::clear_upper_simd_state();
        for sj in &mut s {
            *sj = sj.max(0.0);
        }
        Ok(s)
    }

    /// Overwrites `k` (centres × m, columns k(C, x*)) with V k, where
    /// s(x*) = k(x*, x*) − k(x*, C) V k(C, x*): V = K⁻¹ (dense) or
    /// K_uu⁻¹ − (K_uu + σ⁻² K_uf K_fu)⁻¹ = L⁻ᵀ (I − B⁻¹) L⁻¹ (sparse).
    ///
    /// # Errors
    /// [`GplvmError::Shape`] when `k` does not have one row per centre.
    pub fn variance_solve(&self, mut k: MatMut<'_, f64>) -> Result<(), GplvmError> {
        check_shape(
            "k(C, x*)",
            (k.nrows(), k.ncols()),
            self.centres.nrows(),
            k.ncols(),
        )?;
        let l = self.chol.as_ref();
        solve_lower_triangular_in_place(l, k.as_mut(), Par::Seq);
        if let Some(lb) = &self.chol_b {
            // t − B⁻¹ t, with t = L⁻¹ k.
            let mut bt = k.to_owned();
            solve_lower_triangular_in_place(lb.as_ref(), bt.as_mut(), Par::Seq);
            solve_upper_triangular_in_place(lb.transpose(), bt.as_mut(), Par::Seq);
            for j in 0..k.ncols() {
                for i in 0..k.nrows() {
                    k[(i, j)] -= bt[(i, j)];
                }
            }
        }
        solve_upper_triangular_in_place(l.transpose(), k.as_mut(), Par::Seq);
        crate::simd::clear_upper_simd_state();
        Ok(())
    }
}

/// The sufficient statistics of a sparse GP's posterior besides its kernel and inducing inputs
/// Z (M×q), in a numerically stable form: C (M×k) and P (k×D) with
///
/// ```text
/// C Cᵀ = K_uf K_fu,   C P = K_uf Y,    K_uf = k_s(Z, X) (no white part)
/// ```
///
/// taken from the triangular factor R of [K_fu | Y] = Q R (Q with orthonormal columns; see
/// [`crate::compress`]): C = R₁ᵀ, P = R₂ for the first k = min(N, M) rows of R = [R₁ | R₂].
/// They are as large as M whatever N is; [`GpPosterior::from_statistics`] turns them into the
/// posterior.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseStatistics {
    /// C (M×k).
    pub cross: Mat<f64>,
    /// P (k×D).
    pub projected: Mat<f64>,
}

impl SparseStatistics {
    /// The statistics of the GP with `kernel`, training inputs `x` (N×q), inducing inputs `z`
    /// (M×q) and outputs `y` (N×D), over blocks of [`crate::compress::BLOCK_ROWS`] rows:
    /// O(N (M + D)²) time, O((M + D)² + block·M) memory.
    ///
    /// # Errors
    /// Shapes, non-finite inputs, kernel errors.
    pub fn new(
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
    ) -> Result<Self, GplvmError> {
        let (n, m, d) = (x.nrows(), z.nrows(), y.ncols());
        check_shape("Y", (y.nrows(), d), n, d)?;
        check_finite("X", x)?;
        check_finite("inducing inputs", z)?;
        check_finite("Y", y)?;
        let mut compressor = crate::compress::RowCompressor::new(m + d);
        let mut start = 0;
        while start < n {
            let len = crate::compress::BLOCK_ROWS.min(n - start);
            crate::simd::clear_upper_simd_state();
            let kuf = kernel.cross(z, x.subrows(start, len))?;
            crate::simd::clear_upper_simd_state();
            let rows = Mat::from_fn(len, m + d, |i, j| {
                if j < m {
                    kuf[(j, i)]
                } else {
                    y[(start + i, j - m)]
                }
            });
            compressor.push(rows.as_ref());
            start += len;
        }
        Ok(Self::from_factor(compressor.finish().as_ref(), m))
    }

    /// The statistics from the factor R of [K_fu | Y] (its first `m` columns belong to K_fu),
    /// as [`crate::compress::RowCompressor`] gives it.
    pub fn from_factor(r: MatRef<'_, f64>, m: usize) -> Self {
        let k = r.nrows().min(m);
        Self {
            cross: r.subrows(0, k).subcols(0, m).transpose().to_owned(),
            projected: r.subrows(0, k).subcols(m, r.ncols() - m).to_owned(),
        }
    }
}

/// Σ_i v_ij² of column j.
fn sum_sq(v: MatRef<'_, f64>, j: usize) -> f64 {
    (0..v.nrows()).map(|i| v[(i, j)] * v[(i, j)]).sum()
}

/// Predictive mean and variance of Y at new latent points.
#[derive(Debug, Clone, PartialEq)]
pub struct YPrediction {
    /// Predictive means (M×D), data mean added back.
    pub mean: Mat<f64>,
    /// Predictive variances (M×D).
    pub variance: Mat<f64>,
}

/// A fitted observation GP, factorised once, predicting Y at new latents.
///
/// For centred outputs Y_c with column scales W (the model's W; all ones when absent), the
/// mean of y_d is m_d + μ_d(x*) of the [`GpPosterior`] of Y_c (the w_d cancel from the
/// mean), and its variance s(x*) / w_d².
#[derive(Debug, Clone)]
pub struct ObservationPredictor {
    posterior: GpPosterior,
    pub(crate) mean: Vec<f64>,
    pub(crate) w: Vec<f64>,
}

impl ObservationPredictor {
    /// Fits the posterior of Y_c on the latents `x` (with inducing inputs `z` for a sparse
    /// observation term).
    ///
    /// `y_centered` is N×D, `mean` the data mean (length D), `w` the scales
    /// (length D; `None` means all ones).
    ///
    /// # Errors
    /// As [`GpPosterior::new`], and shape errors of `mean` and `w`.
    pub fn new(
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: Option<MatRef<'_, f64>>,
        y_centered: MatRef<'_, f64>,
        mean: &[f64],
        w: Option<&[f64]>,
    ) -> Result<Self, GplvmError> {
        check_shape("mean", (mean.len(), 1), y_centered.ncols(), 1)?;
        Self::from_posterior(GpPosterior::new(kernel, x, z, y_centered)?, mean, w)
    }

    /// A predictor from a fitted posterior of the centred outputs (for example one built by
    /// [`GpPosterior::from_statistics`]), the data mean (length D) and the scales (length D;
    /// `None` means all ones).
    ///
    /// # Errors
    /// Shape errors of `mean` and `w`.
    pub fn from_posterior(
        posterior: GpPosterior,
        mean: &[f64],
        w: Option<&[f64]>,
    ) -> Result<Self, GplvmError> {
        let d = posterior.weights().ncols();
        check_shape("mean", (mean.len(), 1), d, 1)?;
        let w = match w {
            Some(w) => {
                check_shape("w", (w.len(), 1), d, 1)?;
                w.to_vec()
            }
            None => vec![1.0; d],
        };
        Ok(Self {
            posterior,
            mean: mean.to_vec(),
            w,
        })
    }

    /// Output dimension D.
    pub fn d(&self) -> usize {
        self.mean.len()
    }

    /// The posterior of the centred outputs.
    pub fn posterior(&self) -> &GpPosterior {
        &self.posterior
    }

    /// Jitter used in the factorisation.
    pub fn jitter(&self) -> f64 {
        self.posterior.jitter()
    }

    /// The weights of the mean (K⁻¹ Y_c dense, a_u sparse).
    pub fn alpha(&self) -> MatRef<'_, f64> {
        self.posterior.weights()
    }

    /// Predictive means only (M×D) at the rows of `x_new` (M×q).
    ///
    /// # Errors
    /// Kernel errors (input width) and non-finite inputs.
    pub fn predict_mean(&self, x_new: MatRef<'_, f64>) -> Result<Mat<f64>, GplvmError> {
        let mut mean = self.posterior.mean(x_new)?;
        self.add_data_mean(mean.as_mut());
        Ok(mean)
    }

    fn add_data_mean(&self, mut mean: MatMut<'_, f64>) {
        for j in 0..self.d() {
            for i in 0..mean.nrows() {
                mean[(i, j)] += self.mean[j];
            }
        }
    }

    /// Latent variance s(x*) at each row (before the division by w_d²).
    ///
    /// # Errors
    /// Kernel errors and non-finite inputs.
    pub fn predict_base_variance(&self, x_new: MatRef<'_, f64>) -> Result<Vec<f64>, GplvmError> {
        self.posterior.variance(x_new)
    }

    /// Predictive mean and variance of Y at the rows of `x_new` (M×q); see the
    /// [module documentation](self).
    ///
    /// # Errors
    /// As [`Self::predict_mean`].
    pub fn predict(&self, x_new: MatRef<'_, f64>) -> Result<YPrediction, GplvmError> {
        let (mut mean, s) = self.posterior.mean_and_variance(x_new)?;
        self.add_data_mean(mean.as_mut());
        let variance = Mat::from_fn(x_new.nrows(), self.d(), |i, j| {
            s[i] / (self.w[j] * self.w[j])
        });
        Ok(YPrediction { mean, variance })
    }
}
