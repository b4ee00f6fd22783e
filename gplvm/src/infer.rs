//! Inference of latent points for new observations, with the model fixed.
//!
//! For a new observation y* (length D) the latent point x* minimises the
//! negative log predictive density plus the latent prior (each new point on
//! its own, the training latents and all hyperparameters held fixed):
//!
//! ```text
//! L(x*) = 1/2 Σ_d w_d² (y*_d − μ_d(x*))² / s(x*) + D/2 ln s(x*) + |x*|² / (2 σ_x²)
//! μ_d(x*) = m_d + k(x*, X) A_{:,d},   s(x*) = k(x*, x*) − k(x*, X) K⁻¹ k(X, x*)
//! ```
//!
//! (constants dropped). The gradient goes through the kernel's cross and diagonal
//! back-propagation: dL/dk(x*, X) = −Σ_d w_d² r_d A_{:,d}ᵀ / s − 2 (dL/ds) (K⁻¹ k(X, x*))ᵀ
//! with r = y* − μ and dL/ds = D/(2s) − Σ_d w_d² r_d² / (2 s²), and dL/dk(x*, x*) = dL/ds.
//! For a sparse observation term the same holds with the inducing inputs Z in place of X,
//! the weights a_u in place of A and K_uu⁻¹ − (K_uu + σ⁻² K_uf K_fu)⁻¹ in place of K⁻¹
//! ([`crate::predict::GpPosterior::variance_solve`]).
//! The search starts at the training latent whose observation is nearest to y*
//! (moved by 1e-6 in each coordinate, off the white-noise kernel's exact-match point).

use faer::{Mat, MatRef};
use gp_kernels::Kernel;
use gp_optim::{Optimizer, Report};

use crate::GplvmError;
use crate::error::{check_finite, check_shape};
use crate::model::Gplvm;
use crate::predict::ObservationPredictor;

/// Latents inferred for new observations.
#[derive(Debug, Clone)]
pub struct Inferred {
    /// The latent points (M×q).
    pub x: Mat<f64>,
    /// The optimiser's report for each point.
    pub reports: Vec<Report>,
}

impl Gplvm {
    /// Latent points for the rows of `y_new` (M×D, raw, uncentred), the model
    /// fixed; see the [module documentation](crate::infer). The search for each point starts
    /// at the training latent of the nearest training observation.
    ///
    /// # Errors
    /// Shape and non-finite errors, predictor errors, an optimiser refusing the start.
    pub fn infer_latents(
        &self,
        y_new: MatRef<'_, f64>,
        optimizer: &Optimizer,
    ) -> Result<Inferred, GplvmError> {
        self.predictor()?.infer_latents(
            self.latents(),
            self.y_centered(),
            self.latent_prior_variance(),
            y_new,
            optimizer,
        )
    }
}

impl ObservationPredictor {
    /// Latent points for the rows of `y_new` (M×D, raw, uncentred) under this observation GP,
    /// with the Gaussian prior N(0, `prior_variance` I) on each point; see the
    /// [module documentation](crate::infer). The search for each point starts at the row of
    /// `start_latents` (S×q) whose centred observation, the same row of `start_outputs`
    /// (S×D), is nearest to it: the training latents and data for a model that has them, or
    /// any other pairs of latents and centred predictions (for example the inducing inputs
    /// and the predictive means there, for a model stored without its training data).
    ///
    /// # Errors
    /// Shape and non-finite errors, no start candidate, an optimiser refusing the start.
    pub fn infer_latents(
        &self,
        start_latents: MatRef<'_, f64>,
        start_outputs: MatRef<'_, f64>,
        prior_variance: f64,
        y_new: MatRef<'_, f64>,
        optimizer: &Optimizer,
    ) -> Result<Inferred, GplvmError> {
        let (n, d, q) = (start_latents.nrows(), self.d(), start_latents.ncols());
        check_shape(
            "new observations",
            (y_new.nrows(), y_new.ncols()),
            y_new.nrows(),
            d,
        )?;
        check_shape(
            "start outputs",
            (start_outputs.nrows(), start_outputs.ncols()),
            n,
            d,
        )?;
        if n == 0 {
            return Err(GplvmError::InvalidSetting {
                name: "start_latents",
                reason: "no candidate start for the latent search".into(),
            });
        }
        check_finite("new observations", y_new)?;
        let post = self.posterior();
        let centres = post.centres();
        let nc = centres.nrows();
        let w = &self.w;
        let mean = &self.mean;
        let x_train = start_latents;
        let kernel = post.kernel();
        let yc = start_outputs;
        let s2 = prior_variance;
        let mut out = Mat::zeros(y_new.nrows(), q);
        let mut reports = Vec::with_capacity(y_new.nrows());
        let mut dtheta = vec![0.0; kernel.n_params()];
        for r in 0..y_new.nrows() {
            // Start: the training latent of the nearest training observation.
            let mut best = (f64::INFINITY, 0);
            for i in 0..n {
                let mut s = 0.0;
                for j in 0..d {
                    let e = y_new[(r, j)] - mean[j] - yc[(i, j)];
                    s += e * e;
                }
                if s < best.0 {
                    best = (s, i);
                }
            }
            let x0: Vec<f64> = (0..q).map(|c| x_train[(best.1, c)] + 1e-6).collect();
            let mut f = |xs: &[f64], g: &mut [f64]| -> f64 {
                let xm = Mat::from_fn(1, q, |_, c| xs[c]);
                let Ok(ks) = post.cross(xm.as_ref()) else {
                    return f64::INFINITY;
                };
                let Ok(kss) = kernel.diag(xm.as_ref()) else {
                    return f64::INFINITY;
                };
                // v = V k(C, x*) (K⁻¹ k dense), so s = k(x*, x*) − k(x*, C) v.
                let mut v = ks.transpose().to_owned();
                if post.variance_solve(v.as_mut()).is_err() {
                    return f64::INFINITY;
                }
                let mut kv = 0.0;
                for i in 0..nc {
                    kv += ks[(0, i)] * v[(i, 0)];
                }
                let s = kss[0] - kv;
                if s.is_nan() || s <= 0.0 {
                    return f64::INFINITY;
                }
                let a = post.weights();
                let mut value = 0.5 * d as f64 * s.ln();
                let mut sum_r2 = 0.0;
                let mut dk = Mat::<f64>::zeros(1, nc);
                for j in 0..d {
                    let mut mu = mean[j];
                    for i in 0..nc {
                        mu += ks[(0, i)] * a[(i, j)];
                    }
                    let rj = y_new[(r, j)] - mu;
                    let wr = w[j] * w[j] * rj;
                    sum_r2 += wr * rj;
                    for i in 0..nc {
                        dk[(0, i)] -= wr * a[(i, j)] / s;
                    }
                }
                value += 0.5 * sum_r2 / s;
                let dl_ds = 0.5 * d as f64 / s - 0.5 * sum_r2 / (s * s);
                for i in 0..nc {
                    dk[(0, i)] -= 2.0 * dl_ds * v[(i, 0)];
                }
                let mut dx = Mat::<f64>::zeros(1, q);
                dtheta.fill(0.0);
                if kernel
                    .backprop_cross(xm.as_ref(), centres, dk.as_ref(), &mut dtheta, dx.as_mut())
                    .is_err()
                {
                    return f64::INFINITY;
                }
                if kernel
                    .backprop_diag(xm.as_ref(), &[dl_ds], &mut dtheta, dx.as_mut())
                    .is_err()
                {
                    return f64::INFINITY;
                }
                for c in 0..q {
                    value += 0.5 * xs[c] * xs[c] / s2;
                    g[c] = dx[(0, c)] + xs[c] / s2;
                }
                value
            };
            let report = optimizer
                .run(&mut f, &x0, &mut ())
                .map_err(GplvmError::Optim)?;
            for c in 0..q {
                out[(r, c)] = report.x[c];
            }
            reports.push(report);
        }
        Ok(Inferred { x: out, reports })
    }
}
