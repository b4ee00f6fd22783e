//! The [`Gplvm`] model: MAP latents and hyperparameters (paper eqns. 1-2).
//!
//! The model centres Y (N×D) by its column means m (kept for prediction) and
//! minimises the negative log posterior over the latents X (N×q), the free
//! observation-kernel hyperparameters θ and, optionally, Wang's per-dimension
//! scales W = diag(w) (learned as ln w_d):
//!
//! ```text
//! L(X, θ, w) = D/2 ln|K| + 1/2 tr(K⁻¹ Y_c W² Y_cᵀ) − N Σ_d ln w_d + N D/2 ln 2π   (L_Y, eqn. 2)
//!            + 1/(2 σ_x²) Σ_i |x_i|²  + N q/2 ln(2π σ_x²)                          (isotropic prior on X)
//!            + Σ_i c_i θ_i                                                        (hyperprior, see [`crate::prior`])
//! K = k_Y(X, X)   (default k_Y = RBF + bias + white, the white term being the noise β²)
//! ```
//!
//! Fitting runs an [`gp_optim::Optimizer`] (SCG by default) on the flat vector of
//! [`Gplvm::free_params`]; a point where K cannot be factorised is reported to the
//! optimiser as +∞, so it backs off.

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gp_optim::{Objective, Observer, Optimizer, Report};

use crate::GplvmError;
use crate::error::{check_finite, check_shape};
use crate::gaussian::LN_2PI;
use crate::inducing::{KMEANS_ITERATIONS, check_count, check_inputs, kmeans};
use crate::params::{FreeParams, pack_matrix, unpack_checked};
use crate::pca::pca_init;
use crate::predict::{ObservationPredictor, YPrediction};
use crate::prior::Hyperprior;
use crate::term::{GpTerm, Sparsity, TermGrads};

/// The default observation kernel for data of mean column variance `v`:
/// RBF(variance v, length-scale 1) + bias(0.1 v) + white(0.01 v)
/// (unit length-scale matches the PCA initialisation's unit latent variance).
pub fn default_observation_kernel(v: f64) -> AnyKernel {
    let v = if v.is_finite() && v > 0.0 { v } else { 1.0 };
    AnyKernel::rbf(v, 1.0) + AnyKernel::bias(0.1 * v) + AnyKernel::white(0.01 * v)
}

/// The default observation kernel when W is learned (Wang's choice): the
/// signal variance is **fixed** at 1 (W carries the scale; with both free they
/// would trade against each other), RBF(1 fixed, 1) + bias(0.1) + white(0.01),
/// with every w_d initialised to 1/√v (so Y W has unit variance). Returns the
/// kernel and the initial w.
pub fn default_scaled_observation_kernel(v: f64) -> (AnyKernel, f64) {
    let v = if v.is_finite() && v > 0.0 { v } else { 1.0 };
    let mut k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::bias(0.1) + AnyKernel::white(0.01);
    // Flat parameter 0 (the RBF variance) always exists, so this cannot fail.
    let _ = k.set_fixed(0, true);
    (k, 1.0 / v.sqrt())
}

/// Mean of the column variances of a centred matrix.
pub fn mean_column_variance(y_centered: MatRef<'_, f64>) -> f64 {
    let (n, d) = (y_centered.nrows(), y_centered.ncols());
    let mut s = 0.0;
    for j in 0..d {
        for i in 0..n {
            s += y_centered[(i, j)] * y_centered[(i, j)];
        }
    }
    s / (n.max(1) * d.max(1)) as f64
}

/// Centres Y by its column means: returns (Y_c, m).
///
/// # Errors
/// [`GplvmError::NonFiniteData`] on a NaN/∞ entry.
pub fn center(y: MatRef<'_, f64>) -> Result<(Mat<f64>, Vec<f64>), GplvmError> {
    check_finite("Y", y)?;
    let (n, d) = (y.nrows(), y.ncols());
    let mut mean = vec![0.0; d];
    for (j, m) in mean.iter_mut().enumerate() {
        let mut s = 0.0;
        for i in 0..n {
            s += y[(i, j)];
        }
        *m = s / n.max(1) as f64;
    }
    Ok((Mat::from_fn(n, d, |i, j| y[(i, j)] - mean[j]), mean))
}

/// Settings of a [`Gplvm`].
#[derive(Debug, Clone, PartialEq)]
pub struct GplvmSettings {
    /// Observation kernel; `None` = [`default_observation_kernel`] of the data's
    /// variance, or [`default_scaled_observation_kernel`] when W is learned.
    pub kernel: Option<AnyKernel>,
    /// Learn Wang's per-dimension scales W (else W = I).
    pub learn_w: bool,
    /// Hyperprior on the kernel parameters.
    pub hyperprior: Hyperprior,
    /// Variance σ_x² of the isotropic Gaussian prior on each latent point.
    pub latent_prior_variance: f64,
    /// Dense observation term, or the sparse bound with M inducing inputs (initialised by
    /// k-means on the PCA latents, [`crate::inducing::kmeans`], and learned).
    pub sparsity: Sparsity,
}

impl Default for GplvmSettings {
    /// Default kernel, no W, Wang's hyperprior, σ_x² = 1, dense.
    fn default() -> Self {
        Self {
            kernel: None,
            learn_w: false,
            hyperprior: Hyperprior::Wang,
            latent_prior_variance: 1.0,
            sparsity: Sparsity::Dense,
        }
    }
}

/// Checks the latent dimension: 1 ≤ q ≤ D.
///
/// # Errors
/// [`GplvmError::LatentDim`].
pub fn check_latent_dim(q: usize, d: usize) -> Result<(), GplvmError> {
    if q == 0 || q > d {
        return Err(GplvmError::LatentDim { q, d });
    }
    Ok(())
}

/// A GPLVM: centred data, latents, observation kernel, optional W and, for a sparse
/// observation term, its inducing inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Gplvm {
    y: Mat<f64>,
    mean: Vec<f64>,
    x: Mat<f64>,
    kernel: AnyKernel,
    w: Option<Vec<f64>>,
    hyperprior: Hyperprior,
    latent_prior_variance: f64,
    inducing: Option<Mat<f64>>,
}

impl Gplvm {
    /// A model of `y` (N×D) with q latent dimensions, latents initialised by PCA.
    ///
    /// # Errors
    /// Non-finite Y, q = 0 or q > D, N < 2, an invalid kernel or prior variance.
    pub fn new(y: MatRef<'_, f64>, q: usize, settings: GplvmSettings) -> Result<Self, GplvmError> {
        let (yc, mean) = center(y)?;
        check_latent_dim(q, y.ncols())?;
        if y.nrows() < 2 {
            return Err(GplvmError::TooFewPoints {
                n: y.nrows(),
                min: 2,
            });
        }
        let x = pca_init(yc.as_ref(), q);
        let v = mean_column_variance(yc.as_ref());
        let (kernel, w) = match (settings.kernel, settings.learn_w) {
            (Some(k), true) => (k, Some(vec![1.0; y.ncols()])),
            (Some(k), false) => (k, None),
            (None, false) => (default_observation_kernel(v), None),
            (None, true) => {
                let (k, w0) = default_scaled_observation_kernel(v);
                (k, Some(vec![w0; y.ncols()]))
            }
        };
        let mut model = Self::from_parts(
            yc,
            mean,
            x,
            kernel,
            w,
            settings.hyperprior,
            settings.latent_prior_variance,
        )?;
        if let Sparsity::Inducing(m) = settings.sparsity {
            check_count(m, model.n(), "observation")?;
            let z = kmeans(model.x.as_ref(), m, KMEANS_ITERATIONS)?;
            model.set_inducing(Some(z))?;
        }
        Ok(model)
    }

    /// A model from all its parts (checked): centred Y (N×D), mean (D), latents
    /// (N×q), kernel, optional W (D). The model is dense; [`Gplvm::set_inducing`] makes it
    /// sparse.
    ///
    /// # Errors
    /// Shape, non-finite, latent dimension, kernel and setting errors.
    pub fn from_parts(
        y_centered: Mat<f64>,
        mean: Vec<f64>,
        x: Mat<f64>,
        kernel: AnyKernel,
        w: Option<Vec<f64>>,
        hyperprior: Hyperprior,
        latent_prior_variance: f64,
    ) -> Result<Self, GplvmError> {
        let (n, d) = (y_centered.nrows(), y_centered.ncols());
        check_finite("Y", y_centered.as_ref())?;
        check_finite("X", x.as_ref())?;
        check_latent_dim(x.ncols(), d)?;
        check_shape("X", (x.nrows(), x.ncols()), n, x.ncols())?;
        check_shape("mean", (mean.len(), 1), d, 1)?;
        if let Some(w) = &w {
            check_shape("w", (w.len(), 1), d, 1)?;
            if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(GplvmError::InvalidSetting {
                    name: "w",
                    reason: format!("w[{i}] = {} is not a positive number", w[i]),
                });
            }
        }
        if !(latent_prior_variance.is_finite() && latent_prior_variance > 0.0) {
            return Err(GplvmError::InvalidSetting {
                name: "latent_prior_variance",
                reason: format!("{latent_prior_variance} is not a positive number"),
            });
        }
        kernel.validate()?;
        if let Some(need) = kernel.input_dim() {
            if need > x.ncols() {
                return Err(GplvmError::InvalidSetting {
                    name: "kernel",
                    reason: format!("reads {need} input columns, the latents have {}", x.ncols()),
                });
            }
        }
        Ok(Self {
            y: y_centered,
            mean,
            x,
            kernel,
            w,
            hyperprior,
            latent_prior_variance,
            inducing: None,
        })
    }

    /// Makes the observation term sparse with inducing inputs `z` (M×q, any M ≥ 1), or
    /// dense with `None`.
    ///
    /// # Errors
    /// As [`crate::inducing::check_inputs`].
    pub fn set_inducing(&mut self, z: Option<Mat<f64>>) -> Result<(), GplvmError> {
        if let Some(z) = &z {
            check_inputs(z.as_ref(), self.q(), &self.kernel, "observation")?;
        }
        self.inducing = z;
        Ok(())
    }

    /// The inducing inputs of a sparse observation term (M×q).
    pub fn inducing(&self) -> Option<MatRef<'_, f64>> {
        self.inducing.as_ref().map(Mat::as_ref)
    }

    /// Dense, or sparse with M inducing inputs.
    pub fn sparsity(&self) -> Sparsity {
        self.inducing
            .as_ref()
            .map_or(Sparsity::Dense, |z| Sparsity::Inducing(z.nrows()))
    }

    /// Number of observations N.
    pub fn n(&self) -> usize {
        self.y.nrows()
    }
    /// Data dimension D.
    pub fn d(&self) -> usize {
        self.y.ncols()
    }
    /// Latent dimension q.
    pub fn q(&self) -> usize {
        self.x.ncols()
    }
    /// The latents X (N×q).
    pub fn latents(&self) -> MatRef<'_, f64> {
        self.x.as_ref()
    }
    /// The centred data Y_c (N×D).
    pub fn y_centered(&self) -> MatRef<'_, f64> {
        self.y.as_ref()
    }
    /// The data mean m (D).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// The observation kernel.
    pub fn kernel(&self) -> &AnyKernel {
        &self.kernel
    }
    /// The scales W, if learned.
    pub fn w(&self) -> Option<&[f64]> {
        self.w.as_deref()
    }
    /// The hyperprior.
    pub fn hyperprior(&self) -> Hyperprior {
        self.hyperprior
    }
    /// σ_x², the variance of the prior on each latent point.
    pub fn latent_prior_variance(&self) -> f64 {
        self.latent_prior_variance
    }

    /// An objective over this model's flat parameters (for [`gp_optim`] or FD checks).
    ///
    /// # Errors
    /// Never for a checked model (a sparse term with M ≥ 1 inducing inputs).
    pub fn objective_fn(&self) -> Result<GplvmObjective, GplvmError> {
        GplvmObjective::new(self)
    }

    /// The free parameters, the domain of [`Gplvm::objective_fn`] (X column by column, then Z
    /// for a sparse term, then the kernel parameters that are not fixed, in the kernel's order,
    /// then ln w). "Free" as everywhere in the workspace: fixed kernel hyperparameters are left
    /// out (`params` alone means every parameter, as in `gp_kernels::Kernel::params` and
    /// `cgpdm::Cgpdm::params`).
    pub fn free_params(&self) -> Vec<f64> {
        let nq = self.n() * self.q();
        let nz = self.inducing.as_ref().map_or(0, |z| z.nrows() * z.ncols());
        let mut free = FreeParams::new(&self.kernel);
        let nf = free.len();
        let mut p = vec![0.0; nq + nz + nf + self.w.as_ref().map_or(0, Vec::len)];
        pack_matrix(self.x.as_ref(), &mut p[..nq]);
        if let Some(z) = &self.inducing {
            pack_matrix(z.as_ref(), &mut p[nq..nq + nz]);
        }
        free.get(&self.kernel, &mut p[nq + nz..nq + nz + nf]);
        if let Some(w) = &self.w {
            for (o, v) in p[nq + nz + nf..].iter_mut().zip(w) {
                *o = v.ln();
            }
        }
        p
    }

    /// Sets the latents, free kernel parameters and W from a vector laid out as
    /// [`Gplvm::free_params`].
    ///
    /// # Errors
    /// [`GplvmError::Shape`] on a wrong length, kernel errors on non-finite values.
    pub fn set_free_params(&mut self, p: &[f64]) -> Result<(), GplvmError> {
        let mut obj = self.objective_fn()?;
        obj.load(p)?;
        self.x = obj.x.clone();
        self.inducing.clone_from(&obj.z);
        self.kernel = obj.kernel.clone();
        if self.w.is_some() {
            self.w = Some(obj.w.clone());
        }
        Ok(())
    }

    /// The negative log posterior L at the current parameters.
    ///
    /// # Errors
    /// As [`GplvmObjective::evaluate`].
    pub fn objective(&self) -> Result<f64, GplvmError> {
        let mut obj = self.objective_fn()?;
        let p = self.free_params();
        let mut g = vec![0.0; p.len()];
        obj.evaluate(&p, &mut g)
    }

    /// Fits X, the free kernel parameters and W jointly by MAP with `optimizer`
    /// (its options carry the iteration limit).
    ///
    /// # Errors
    /// [`GplvmError::Optim`] when the optimiser refuses the start (non-finite
    /// objective there), and errors of the final parameter update.
    pub fn fit(&mut self, optimizer: &Optimizer) -> Result<Report, GplvmError> {
        self.fit_observed(optimizer, &mut ())
    }

    /// [`Gplvm::fit`], reporting every iteration to `observer`.
    ///
    /// # Errors
    /// As [`Gplvm::fit`].
    pub fn fit_observed<O: Observer>(
        &mut self,
        optimizer: &Optimizer,
        observer: &mut O,
    ) -> Result<Report, GplvmError> {
        let mut obj = self.objective_fn()?;
        let p0 = self.free_params();
        // Surface a start-point failure as its own typed error.
        let mut g = vec![0.0; p0.len()];
        obj.evaluate(&p0, &mut g)?;
        let report = optimizer
            .run(&mut obj, &p0, observer)
            .map_err(GplvmError::Optim)?;
        self.set_free_params(&report.x)?;
        Ok(report)
    }

    /// A predictor of Y from the fitted model.
    ///
    /// # Errors
    /// As [`ObservationPredictor::new`].
    pub fn predictor(&self) -> Result<ObservationPredictor, GplvmError> {
        ObservationPredictor::new(
            &self.kernel,
            self.x.as_ref(),
            self.inducing(),
            self.y.as_ref(),
            &self.mean,
            self.w.as_deref(),
        )
    }

    /// Predictive mean and variance of Y at new latent points (M×q).
    ///
    /// # Errors
    /// As [`ObservationPredictor::predict`].
    pub fn predict(&self, x_new: MatRef<'_, f64>) -> Result<YPrediction, GplvmError> {
        check_shape(
            "new latents",
            (x_new.nrows(), x_new.ncols()),
            x_new.nrows(),
            self.q(),
        )?;
        self.predictor()?.predict(x_new)
    }
}

/// The GPLVM negative log posterior as a function of the flat parameter vector,
/// with its workspace (allocated once).
#[derive(Debug)]
pub struct GplvmObjective {
    y: Mat<f64>,
    x: Mat<f64>,
    dx: Mat<f64>,
    /// Inducing inputs of a sparse term, and their gradient (0×q when dense).
    z: Option<Mat<f64>>,
    dz: Mat<f64>,
    kernel: AnyKernel,
    free: FreeParams,
    hyper: Vec<f64>,
    dtheta: Vec<f64>,
    learn_w: bool,
    w: Vec<f64>,
    dw: Vec<f64>,
    term: GpTerm,
    latent_prior_variance: f64,
    /// Jitter of the last evaluation.
    pub last_jitter: f64,
}

impl GplvmObjective {
    fn new(m: &Gplvm) -> Result<Self, GplvmError> {
        let (n, d, q) = (m.n(), m.d(), m.q());
        let free = FreeParams::new(&m.kernel);
        let all = m.hyperprior.coefficients(&m.kernel);
        let hyper = free.indices().iter().map(|&i| all[i]).collect();
        let nz = m.inducing.as_ref().map_or(0, Mat::nrows);
        Ok(Self {
            y: m.y.clone(),
            x: m.x.clone(),
            dx: Mat::zeros(n, q),
            z: m.inducing.clone(),
            dz: Mat::zeros(nz, q),
            kernel: m.kernel.clone(),
            dtheta: vec![0.0; m.kernel.n_params()],
            free,
            hyper,
            learn_w: m.w.is_some(),
            w: m.w.clone().unwrap_or_else(|| vec![1.0; d]),
            dw: vec![0.0; d],
            term: GpTerm::new(n, d, m.sparsity())?,
            latent_prior_variance: m.latent_prior_variance,
            last_jitter: 0.0,
        })
    }

    /// Length of the flat parameter vector: N·q (+ M·q for a sparse term) + free kernel
    /// parameters (+ D with W).
    pub fn n_params(&self) -> usize {
        self.x.nrows() * self.x.ncols()
            + self.dz.nrows() * self.dz.ncols()
            + self.free.len()
            + if self.learn_w { self.w.len() } else { 0 }
    }

    fn load(&mut self, p: &[f64]) -> Result<(), GplvmError> {
        if p.len() != self.n_params() {
            return Err(GplvmError::Shape {
                what: "parameter vector",
                rows: self.n_params(),
                cols: 1,
                got_rows: p.len(),
                got_cols: 1,
            });
        }
        let nq = self.x.nrows() * self.x.ncols();
        let nz = self.dz.nrows() * self.dz.ncols();
        let nf = self.free.len();
        unpack_checked("X", &p[..nq], self.x.as_mut())?;
        if let Some(z) = &mut self.z {
            unpack_checked("inducing inputs", &p[nq..nq + nz], z.as_mut())?;
        }
        self.free.set(&mut self.kernel, &p[nq + nz..nq + nz + nf])?;
        if self.learn_w {
            for (w, lw) in self.w.iter_mut().zip(&p[nq + nz + nf..]) {
                *w = lw.exp();
            }
        }
        Ok(())
    }

    /// L(p) and its gradient (written into `grad`); see the [module documentation](self).
    ///
    /// # Errors
    /// A wrong length, non-finite parameters, kernel errors, or K (K_uu for a sparse term)
    /// not positive definite.
    pub fn evaluate(&mut self, p: &[f64], grad: &mut [f64]) -> Result<f64, GplvmError> {
        self.load(p)?;
        check_shape("gradient", (grad.len(), 1), p.len(), 1)?;
        let (n, q) = (self.x.nrows(), self.x.ncols());
        let nq = n * q;
        let nz = self.dz.nrows() * q;
        let nf = self.free.len();
        self.dx.fill(0.0);
        self.dz.fill(0.0);
        self.dtheta.fill(0.0);
        self.dw.fill(0.0);
        let sparse = self.z.is_some();
        let eval = self.term.evaluate(
            &self.kernel,
            self.x.as_ref(),
            self.z.as_ref().map(Mat::as_ref),
            self.y.as_ref(),
            self.learn_w.then_some(self.w.as_slice()),
            1.0,
            TermGrads {
                dx: self.dx.as_mut(),
                dtheta: &mut self.dtheta,
                dy: None,
                dw: self.learn_w.then_some(self.dw.as_mut_slice()),
                dz: sparse.then_some(self.dz.as_mut()),
            },
        )?;
        self.last_jitter = eval.jitter;
        let mut value = eval.value;
        // Isotropic prior on X.
        let s2 = self.latent_prior_variance;
        let mut sq = 0.0;
        for c in 0..q {
            for i in 0..n {
                let v = self.x[(i, c)];
                sq += v * v;
                self.dx[(i, c)] += v / s2;
            }
        }
        value += 0.5 * sq / s2 + 0.5 * nq as f64 * (LN_2PI + s2.ln());
        pack_matrix(self.dx.as_ref(), &mut grad[..nq]);
        pack_matrix(self.dz.as_ref(), &mut grad[nq..nq + nz]);
        let off = nq + nz;
        self.free.gather(&self.dtheta, &mut grad[off..off + nf]);
        for (k, &c) in self.hyper.iter().enumerate() {
            value += c * p[off + k];
            grad[off + k] += c;
        }
        if self.learn_w {
            // d/d ln w = w dL/dw.
            for (k, (w, dw)) in self.w.iter().zip(&self.dw).enumerate() {
                grad[off + nf + k] = w * dw;
            }
        }
        Ok(value)
    }
}

impl Objective for GplvmObjective {
    /// [`GplvmObjective::evaluate`], with any failure reported as +∞ (back off).
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        match self.evaluate(x, grad) {
            Ok(v) if v.is_finite() => v,
            _ => f64::INFINITY,
        }
    }
}
