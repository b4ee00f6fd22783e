//! The [`Gpdm`] model: joint MAP of latents, both kernels and W (paper eqns. 1-5).
//!
//! For centred data Y_c (N×D, mean m kept), latents X (N×q) over the sequences of
//! [`Sequences`], dynamics of order p ∈ {1, 2}, the negative log posterior is
//!
//! ```text
//! L = L_Y(X, θ_Y, w)                                   observation term, eqn. 2 ([`gplvm::obs`])
//!   + λ L_X(X, θ_X)                                    dynamics term, eqns. 3-4 ([`crate::dynamics`])
//!   + Σ_{i ∈ first p frames of each sequence} ( |x_i|² / (2ε²) + q/2 ln 2πε² )   prior on initial states
//!   + Σ_i c_i θ_Y,i + Σ_i c_i θ_X,i                     hyperpriors ([`gplvm::prior`], Wang's by default)
//! ```
//!
//! **Balancing.** λ is [`DynamicsWeight`]: 1 for the plain GPDM, or D/q for the
//! *balanced GPDM* (Wang et al. 2008, §4.1), which makes the dynamics term as
//! strong as the observation term although it models only q instead of D dimensions.
//! The initial-state prior and the hyperpriors are not weighted.
//!
//! **Sparse terms.** Either term can be the sparse bound of [`gplvm::sparse`] instead
//! ([`GpdmSettings::observation_sparsity`], [`GpdmSettings::dynamics_sparsity`]): the
//! observation term with M_Y inducing inputs in the latent space, the dynamics term with M_X
//! inducing inputs in the lagged latent space. The bound replaces ln p by a lower bound, so
//! L by an upper bound, exact at Z = the term's inputs; one evaluation then costs
//! O(N M² + N M D) instead of O(N³).
//!
//! Everything free is learned jointly (SCG by default, minimize.m selectable):
//! all latents, the inducing inputs of the sparse terms, the free parameters of both kernels
//! (each kernel's fixed mask is respected) and ln w_d when W is learned. Parameter layout: X
//! column by column, Z_Y and Z_X column by column (sparse terms only), free θ_Y, free θ_X,
//! then ln w.

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gp_optim::{Objective, Observer, Optimizer, Report};
use gplvm::gaussian::LN_2PI;
use gplvm::inducing::{KMEANS_ITERATIONS, check_count, check_inputs, kmeans};
use gplvm::model::{
    center, check_latent_dim, default_observation_kernel, default_scaled_observation_kernel,
    mean_column_variance,
};
use gplvm::params::{FreeParams, pack_matrix, unpack_checked};
use gplvm::pca::pca_init;
use gplvm::threads::run_both;
use gplvm::{
    GpTerm, GplvmError, Hyperprior, ObservationPredictor, Sparsity, TermGrads, Threads, YPrediction,
};
use serde::{Deserialize, Serialize};

use crate::dynamics::DynamicsTerm;
use crate::lagged::LaggedIndex;
use crate::{GpdmError, Sequences};

/// Weight λ of the dynamics term.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum DynamicsWeight {
    /// λ = 1 (the plain GPDM).
    #[default]
    Unit,
    /// λ = D/q (the balanced GPDM).
    Balanced,
    /// A given λ > 0.
    Custom(f64),
}

impl DynamicsWeight {
    /// λ for data dimension D and latent dimension q.
    pub fn value(&self, d: usize, q: usize) -> f64 {
        match *self {
            DynamicsWeight::Unit => 1.0,
            DynamicsWeight::Balanced => d as f64 / q as f64,
            DynamicsWeight::Custom(l) => l,
        }
    }
}

/// The paper's dynamics kernel RBF(variance 1, length-scale 1) + linear(1) + white(0.01) on the
/// lagged latents, isotropic (it reads inputs of any width), with every hyperparameter learned:
/// the default of a [`Gpdm`] ([`GpdmSettings::dynamics_kernel`]) and of the first releases of
/// the `cgpdm` crate.
pub fn learned_dynamics_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(1.0) + AnyKernel::white(0.01)
}

/// [`learned_dynamics_kernel`] with every hyperparameter **fixed** (Wang, Fleet & Hertzmann
/// 2008 fix the dynamics hyperparameters): on latents whose variance a scale prior keeps near
/// 1 these values give smooth dynamics whose noise cannot collapse. The default of every pair
/// of parts of a CGPDM (the `cgpdm` crate's `DynamicsKernels::Default`).
pub fn fixed_dynamics_kernel() -> AnyKernel {
    let mut k = learned_dynamics_kernel();
    k.fix_all(true);
    k
}

/// Settings of a [`Gpdm`].
#[derive(Debug, Clone, PartialEq)]
pub struct GpdmSettings {
    /// Dynamics order p (1 or 2).
    pub order: usize,
    /// Observation kernel; `None` = the GPLVM's default (RBF + bias + white).
    pub observation_kernel: Option<AnyKernel>,
    /// Dynamics kernel; `None` = [`learned_dynamics_kernel`].
    pub dynamics_kernel: Option<AnyKernel>,
    /// Learn Wang's per-dimension scales W.
    pub learn_w: bool,
    /// Hyperprior on both kernels' parameters.
    pub hyperprior: Hyperprior,
    /// Weight λ of the dynamics term.
    pub dynamics_weight: DynamicsWeight,
    /// ε², variance of the Gaussian prior on the first `order` points of each sequence.
    pub initial_prior_variance: f64,
    /// Threads for one objective evaluation: with two or more, the observation and the
    /// dynamics terms are evaluated side by side (same results; see [`gplvm::Threads`]).
    pub threads: Threads,
    /// Dense observation term, or the sparse bound with M inducing inputs in the latent space
    /// (initialised by k-means on the PCA latents and learned).
    pub observation_sparsity: Sparsity,
    /// Dense dynamics term, or the sparse bound with M inducing inputs in the lagged latent
    /// space (p·q columns; initialised by k-means on the lagged PCA latents and learned).
    pub dynamics_sparsity: Sparsity,
}

impl Default for GpdmSettings {
    /// Order 2, default kernels, no W, Wang's hyperprior, λ = 1, ε² = 1, all available
    /// threads, both terms dense.
    fn default() -> Self {
        Self {
            order: 2,
            observation_kernel: None,
            dynamics_kernel: None,
            learn_w: false,
            hyperprior: Hyperprior::Wang,
            dynamics_weight: DynamicsWeight::Unit,
            initial_prior_variance: 1.0,
            threads: Threads::Available,
            observation_sparsity: Sparsity::Dense,
            dynamics_sparsity: Sparsity::Dense,
        }
    }
}

/// A GPDM: data, latents, both kernels, W, sequences, settings and the inducing inputs of
/// its sparse terms.
#[derive(Debug, Clone, PartialEq)]
pub struct Gpdm {
    pub(crate) y: Mat<f64>,
    pub(crate) mean: Vec<f64>,
    pub(crate) x: Mat<f64>,
    pub(crate) obs_kernel: AnyKernel,
    pub(crate) dyn_kernel: AnyKernel,
    pub(crate) w: Option<Vec<f64>>,
    pub(crate) sequences: Sequences,
    pub(crate) order: usize,
    pub(crate) hyperprior: Hyperprior,
    pub(crate) dynamics_weight: DynamicsWeight,
    pub(crate) initial_prior_variance: f64,
    pub(crate) threads: Threads,
    pub(crate) obs_inducing: Option<Mat<f64>>,
    pub(crate) dyn_inducing: Option<Mat<f64>>,
}

impl Gpdm {
    /// A model of `y` (N×D, rows = frames of the sequences stacked in order) with
    /// q latent dimensions, latents initialised by PCA ([`gplvm::pca::pca_init`]).
    ///
    /// # Errors
    /// Non-finite Y, q = 0 or q > D, bad order, sequences that do not add up to N
    /// or are shorter than order + 1, invalid kernels or settings.
    pub fn new(
        y: MatRef<'_, f64>,
        q: usize,
        sequences: Sequences,
        settings: GpdmSettings,
    ) -> Result<Self, GpdmError> {
        let (yc, mean) = center(y)?;
        check_latent_dim(q, y.ncols())?;
        let x = pca_init(yc.as_ref(), q);
        let v = mean_column_variance(yc.as_ref());
        let (obs_kernel, w) = match (settings.observation_kernel, settings.learn_w) {
            (Some(k), true) => (k, Some(vec![1.0; y.ncols()])),
            (Some(k), false) => (k, None),
            (None, false) => (default_observation_kernel(v), None),
            (None, true) => {
                let (k, w0) = default_scaled_observation_kernel(v);
                (k, Some(vec![w0; y.ncols()]))
            }
        };
        let dyn_kernel = settings
            .dynamics_kernel
            .unwrap_or_else(learned_dynamics_kernel);
        let threads = settings.threads;
        let mut model = Self::from_parts(GpdmParts {
            y_centered: yc,
            mean,
            x,
            observation_kernel: obs_kernel,
            dynamics_kernel: dyn_kernel,
            w,
            sequences,
            order: settings.order,
            hyperprior: settings.hyperprior,
            dynamics_weight: settings.dynamics_weight,
            initial_prior_variance: settings.initial_prior_variance,
        })?;
        model.threads = threads;
        let obs_z = match settings.observation_sparsity {
            Sparsity::Dense => None,
            Sparsity::Inducing(m) => {
                check_count(m, model.n(), "observation")?;
                Some(kmeans(model.x.as_ref(), m, KMEANS_ITERATIONS)?)
            }
        };
        let dyn_z = match settings.dynamics_sparsity {
            Sparsity::Dense => None,
            Sparsity::Inducing(m) => {
                let index = model.lagged_index()?;
                check_count(m, index.n_out(), "dynamics")?;
                let mut lagged = Mat::zeros(index.n_out(), index.order() * q);
                index.inputs_into(model.x.as_ref(), lagged.as_mut());
                Some(kmeans(lagged.as_ref(), m, KMEANS_ITERATIONS)?)
            }
        };
        model.set_inducing(obs_z, dyn_z)?;
        Ok(model)
    }

    /// A model from all its parts, checked; both terms dense ([`Gpdm::set_inducing`] makes
    /// them sparse).
    ///
    /// # Errors
    /// As [`Gpdm::new`], and shape mismatches between the parts.
    pub fn from_parts(p: GpdmParts) -> Result<Self, GpdmError> {
        let (n, d) = (p.y_centered.nrows(), p.y_centered.ncols());
        let q = p.x.ncols();
        if !(1..=2).contains(&p.order) {
            return Err(GpdmError::BadOrder { order: p.order });
        }
        p.sequences.check(n, p.order)?;
        if p.x.nrows() != n {
            return Err(GpdmError::Shape {
                what: "X",
                rows: n,
                cols: q,
                got_rows: p.x.nrows(),
                got_cols: q,
            });
        }
        if !(p.initial_prior_variance.is_finite() && p.initial_prior_variance > 0.0) {
            return Err(GpdmError::InvalidSetting {
                name: "initial_prior_variance",
                reason: format!("{} is not a positive number", p.initial_prior_variance),
            });
        }
        let lambda = p.dynamics_weight.value(d, q.max(1));
        if !(lambda.is_finite() && lambda > 0.0) {
            return Err(GpdmError::InvalidSetting {
                name: "dynamics_weight",
                reason: format!("λ = {lambda} is not a positive number"),
            });
        }
        // The GPLVM checks the observation part (finite data, q, W, kernel).
        gplvm::Gplvm::from_parts(
            p.y_centered.clone(),
            p.mean.clone(),
            p.x.clone(),
            p.observation_kernel.clone(),
            p.w.clone(),
            p.hyperprior,
            1.0,
        )?;
        p.dynamics_kernel.validate()?;
        if let Some(need) = p.dynamics_kernel.input_dim() {
            if need > p.order * q {
                return Err(GpdmError::InvalidSetting {
                    name: "dynamics_kernel",
                    reason: format!(
                        "reads {need} input columns, the lagged inputs have {}",
                        p.order * q
                    ),
                });
            }
        }
        Ok(Self {
            y: p.y_centered,
            mean: p.mean,
            x: p.x,
            obs_kernel: p.observation_kernel,
            dyn_kernel: p.dynamics_kernel,
            w: p.w,
            sequences: p.sequences,
            order: p.order,
            hyperprior: p.hyperprior,
            dynamics_weight: p.dynamics_weight,
            initial_prior_variance: p.initial_prior_variance,
            threads: Threads::Available,
            obs_inducing: None,
            dyn_inducing: None,
        })
    }

    /// Sets the inducing inputs of the observation term (M_Y×q) and of the dynamics term
    /// (M_X × p·q); `None` makes a term dense.
    ///
    /// # Errors
    /// As [`gplvm::inducing::check_inputs`] (naming the term).
    pub fn set_inducing(
        &mut self,
        observation: Option<Mat<f64>>,
        dynamics: Option<Mat<f64>>,
    ) -> Result<(), GpdmError> {
        let q = self.q();
        if let Some(z) = &observation {
            check_inputs(z.as_ref(), q, &self.obs_kernel, "observation")?;
        }
        if let Some(z) = &dynamics {
            check_inputs(z.as_ref(), self.order * q, &self.dyn_kernel, "dynamics")?;
        }
        self.obs_inducing = observation;
        self.dyn_inducing = dynamics;
        Ok(())
    }

    /// The inducing inputs of a sparse observation term (M_Y×q).
    pub fn observation_inducing(&self) -> Option<MatRef<'_, f64>> {
        self.obs_inducing.as_ref().map(Mat::as_ref)
    }

    /// The inducing inputs of a sparse dynamics term (M_X × p·q).
    pub fn dynamics_inducing(&self) -> Option<MatRef<'_, f64>> {
        self.dyn_inducing.as_ref().map(Mat::as_ref)
    }

    /// Dense, or sparse with M_Y inducing inputs.
    pub fn observation_sparsity(&self) -> Sparsity {
        sparsity_of(self.obs_inducing.as_ref())
    }

    /// Dense, or sparse with M_X inducing inputs.
    pub fn dynamics_sparsity(&self) -> Sparsity {
        sparsity_of(self.dyn_inducing.as_ref())
    }

    /// The threads an objective evaluation may use (not saved with the model).
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// Sets the threads for later objective evaluations and fits.
    pub fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
    }

    /// Frames N.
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
    /// Dynamics order p.
    pub fn order(&self) -> usize {
        self.order
    }
    /// The latents X (N×q).
    pub fn latents(&self) -> MatRef<'_, f64> {
        self.x.as_ref()
    }
    /// The centred data (N×D).
    pub fn y_centered(&self) -> MatRef<'_, f64> {
        self.y.as_ref()
    }
    /// The data mean (D).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// The observation kernel k_Y.
    pub fn observation_kernel(&self) -> &AnyKernel {
        &self.obs_kernel
    }
    /// The dynamics kernel k_X.
    pub fn dynamics_kernel(&self) -> &AnyKernel {
        &self.dyn_kernel
    }
    /// W, if learned.
    pub fn w(&self) -> Option<&[f64]> {
        self.w.as_deref()
    }
    /// The sequences.
    pub fn sequences(&self) -> &Sequences {
        &self.sequences
    }
    /// The hyperprior.
    pub fn hyperprior(&self) -> Hyperprior {
        self.hyperprior
    }
    /// The dynamics weight setting.
    pub fn dynamics_weight(&self) -> DynamicsWeight {
        self.dynamics_weight
    }
    /// ε².
    pub fn initial_prior_variance(&self) -> f64 {
        self.initial_prior_variance
    }
    /// The lagged index of this model's sequences and order.
    ///
    /// # Errors
    /// Never for a checked model (kept for type uniformity).
    pub fn lagged_index(&self) -> Result<LaggedIndex, GpdmError> {
        LaggedIndex::new(&self.sequences, self.order)
    }

    /// An objective over the flat parameters, with its workspace.
    ///
    /// # Errors
    /// As [`Gpdm::lagged_index`].
    pub fn objective_fn(&self) -> Result<GpdmObjective, GpdmError> {
        GpdmObjective::new(self)
    }

    /// The free parameters, the domain of [`Gpdm::objective_fn`] (layout in the
    /// [module documentation](self); fixed kernel hyperparameters are left out, as "free"
    /// means everywhere in the workspace, while `params` alone means every parameter, as in
    /// `gp_kernels::Kernel::params` and `cgpdm::Cgpdm::params`).
    pub fn free_params(&self) -> Vec<f64> {
        let nq = self.n() * self.q();
        let (zy, zx) = (
            size(self.obs_inducing.as_ref()),
            size(self.dyn_inducing.as_ref()),
        );
        let f_y = FreeParams::new(&self.obs_kernel);
        let f_x = FreeParams::new(&self.dyn_kernel);
        let (ny, nx) = (f_y.len(), f_x.len());
        let nw = self.w.as_ref().map_or(0, Vec::len);
        let mut p = vec![0.0; nq + zy + zx + ny + nx + nw];
        pack_matrix(self.x.as_ref(), &mut p[..nq]);
        if let Some(z) = &self.obs_inducing {
            pack_matrix(z.as_ref(), &mut p[nq..nq + zy]);
        }
        if let Some(z) = &self.dyn_inducing {
            pack_matrix(z.as_ref(), &mut p[nq + zy..nq + zy + zx]);
        }
        let o = nq + zy + zx;
        let mut f_y = f_y;
        let mut f_x = f_x;
        f_y.get(&self.obs_kernel, &mut p[o..o + ny]);
        f_x.get(&self.dyn_kernel, &mut p[o + ny..o + ny + nx]);
        if let Some(w) = &self.w {
            for (o, v) in p[o + ny + nx..].iter_mut().zip(w) {
                *o = v.ln();
            }
        }
        p
    }

    /// Sets the free parameters from a vector laid out as [`Gpdm::free_params`].
    ///
    /// # Errors
    /// Wrong length, non-finite values.
    pub fn set_free_params(&mut self, p: &[f64]) -> Result<(), GpdmError> {
        let mut obj = self.objective_fn()?;
        obj.load(p)?;
        self.x = obj.x.clone();
        self.obs_inducing.clone_from(&obj.z_y);
        self.dyn_inducing.clone_from(&obj.z_x);
        self.obs_kernel = obj.obs_kernel.clone();
        self.dyn_kernel = obj.dyn_kernel.clone();
        if self.w.is_some() {
            self.w = Some(obj.w.clone());
        }
        Ok(())
    }

    /// The negative log posterior L at the current parameters.
    ///
    /// # Errors
    /// As [`GpdmObjective::evaluate`].
    pub fn objective(&self) -> Result<f64, GpdmError> {
        let mut obj = self.objective_fn()?;
        let p = self.free_params();
        let mut g = vec![0.0; p.len()];
        obj.evaluate(&p, &mut g)
    }

    /// Joint MAP fit with `optimizer` (its options carry the iteration limit).
    ///
    /// # Errors
    /// A start point where the objective fails, or an optimiser refusal.
    pub fn fit(&mut self, optimizer: &Optimizer) -> Result<Report, GpdmError> {
        self.fit_observed(optimizer, &mut ())
    }

    /// [`Gpdm::fit`], reporting every iteration to `observer`.
    ///
    /// # Errors
    /// As [`Gpdm::fit`].
    pub fn fit_observed<O: Observer>(
        &mut self,
        optimizer: &Optimizer,
        observer: &mut O,
    ) -> Result<Report, GpdmError> {
        let mut obj = self.objective_fn()?;
        let p0 = self.free_params();
        let mut g = vec![0.0; p0.len()];
        obj.evaluate(&p0, &mut g)?;
        let report = optimizer
            .run(&mut obj, &p0, observer)
            .map_err(|e| GpdmError::Gplvm(GplvmError::Optim(e)))?;
        self.set_free_params(&report.x)?;
        Ok(report)
    }

    /// The observation GP as a predictor of Y from latents.
    ///
    /// # Errors
    /// As [`ObservationPredictor::new`].
    pub fn observation_predictor(&self) -> Result<ObservationPredictor, GpdmError> {
        Ok(ObservationPredictor::new(
            &self.obs_kernel,
            self.x.as_ref(),
            self.observation_inducing(),
            self.y.as_ref(),
            &self.mean,
            self.w.as_deref(),
        )?)
    }

    /// Y (mean and variance) at latent points (M×q), for example generated ones.
    ///
    /// # Errors
    /// As [`ObservationPredictor::predict`].
    pub fn predict_y(&self, x: MatRef<'_, f64>) -> Result<YPrediction, GpdmError> {
        if x.ncols() != self.q() {
            return Err(GpdmError::Shape {
                what: "latents",
                rows: x.nrows(),
                cols: self.q(),
                got_rows: x.nrows(),
                got_cols: x.ncols(),
            });
        }
        Ok(self.observation_predictor()?.predict(x)?)
    }
}

/// All parts of a [`Gpdm`], for [`Gpdm::from_parts`].
#[derive(Debug, Clone, PartialEq)]
pub struct GpdmParts {
    /// Centred data (N×D).
    pub y_centered: Mat<f64>,
    /// Data mean (D).
    pub mean: Vec<f64>,
    /// Latents (N×q).
    pub x: Mat<f64>,
    /// k_Y.
    pub observation_kernel: AnyKernel,
    /// k_X.
    pub dynamics_kernel: AnyKernel,
    /// W (D), if learned.
    pub w: Option<Vec<f64>>,
    /// The sequences.
    pub sequences: Sequences,
    /// Dynamics order.
    pub order: usize,
    /// Hyperprior.
    pub hyperprior: Hyperprior,
    /// Dynamics weight.
    pub dynamics_weight: DynamicsWeight,
    /// ε².
    pub initial_prior_variance: f64,
}

/// Fewest frames for which the objective evaluates its two terms side by side (defined in
/// `gplvm`).
pub use gplvm::PARALLEL_MIN_FRAMES;

/// The GPDM negative log posterior over the flat parameters, with its workspace.
#[derive(Debug)]
pub struct GpdmObjective {
    y: Mat<f64>,
    x: Mat<f64>,
    dx: Mat<f64>,
    /// dL/dX of the dynamics term, added to `dx` after both terms.
    dx_dyn: Mat<f64>,
    /// Inducing inputs of the sparse terms and their gradients (0 rows when dense).
    z_y: Option<Mat<f64>>,
    z_x: Option<Mat<f64>>,
    dz_y: Mat<f64>,
    dz_x: Mat<f64>,
    obs_kernel: AnyKernel,
    dyn_kernel: AnyKernel,
    free_y: FreeParams,
    free_x: FreeParams,
    hyper_y: Vec<f64>,
    hyper_x: Vec<f64>,
    dtheta_y: Vec<f64>,
    dtheta_x: Vec<f64>,
    learn_w: bool,
    w: Vec<f64>,
    dw: Vec<f64>,
    obs: GpTerm,
    dynamics: DynamicsTerm,
    lambda: f64,
    eps2: f64,
    threads: Threads,
    /// Jitter of the observation and the dynamics factorisations at the last evaluation.
    pub last_jitter: (f64, f64),
}

impl GpdmObjective {
    fn new(m: &Gpdm) -> Result<Self, GpdmError> {
        let (n, d, q) = (m.n(), m.d(), m.q());
        let index = m.lagged_index()?;
        let free_y = FreeParams::new(&m.obs_kernel);
        let free_x = FreeParams::new(&m.dyn_kernel);
        let cy = m.hyperprior.coefficients(&m.obs_kernel);
        let cx = m.hyperprior.coefficients(&m.dyn_kernel);
        let rows = |z: Option<&Mat<f64>>| z.map_or(0, Mat::nrows);
        Ok(Self {
            y: m.y.clone(),
            x: m.x.clone(),
            dx: Mat::zeros(n, q),
            dx_dyn: Mat::zeros(n, q),
            z_y: m.obs_inducing.clone(),
            z_x: m.dyn_inducing.clone(),
            dz_y: Mat::zeros(rows(m.obs_inducing.as_ref()), q),
            dz_x: Mat::zeros(rows(m.dyn_inducing.as_ref()), m.order * q),
            hyper_y: free_y.indices().iter().map(|&i| cy[i]).collect(),
            hyper_x: free_x.indices().iter().map(|&i| cx[i]).collect(),
            dtheta_y: vec![0.0; m.obs_kernel.n_params()],
            dtheta_x: vec![0.0; m.dyn_kernel.n_params()],
            obs_kernel: m.obs_kernel.clone(),
            dyn_kernel: m.dyn_kernel.clone(),
            free_y,
            free_x,
            learn_w: m.w.is_some(),
            w: m.w.clone().unwrap_or_else(|| vec![1.0; d]),
            dw: vec![0.0; d],
            obs: GpTerm::new(n, d, m.observation_sparsity())?,
            dynamics: DynamicsTerm::new(index, q, m.dynamics_sparsity())?,
            lambda: m.dynamics_weight.value(d, q),
            eps2: m.initial_prior_variance,
            threads: m.threads,
            last_jitter: (0.0, 0.0),
        })
    }

    /// The threads an evaluation may use.
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// Sets the threads for later evaluations (the results do not depend on it).
    pub fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
    }

    /// Lengths of the blocks of the flat parameter vector: X, Z_Y, Z_X, θ_Y, θ_X, ln w.
    fn blocks(&self) -> [usize; 6] {
        [
            self.x.nrows() * self.x.ncols(),
            self.dz_y.nrows() * self.dz_y.ncols(),
            self.dz_x.nrows() * self.dz_x.ncols(),
            self.free_y.len(),
            self.free_x.len(),
            if self.learn_w { self.w.len() } else { 0 },
        ]
    }

    /// Length of the flat parameter vector.
    pub fn n_params(&self) -> usize {
        self.blocks().iter().sum()
    }

    fn load(&mut self, p: &[f64]) -> Result<(), GpdmError> {
        let np = self.n_params();
        if p.len() != np {
            return Err(GpdmError::Shape {
                what: "parameter vector",
                rows: np,
                cols: 1,
                got_rows: p.len(),
                got_cols: 1,
            });
        }
        let [nq, zy, zx, ny, nx, _] = self.blocks();
        unpack_checked("X", &p[..nq], self.x.as_mut())?;
        if let Some(z) = &mut self.z_y {
            unpack_checked("observation inducing inputs", &p[nq..nq + zy], z.as_mut())?;
        }
        if let Some(z) = &mut self.z_x {
            let o = nq + zy;
            unpack_checked("dynamics inducing inputs", &p[o..o + zx], z.as_mut())?;
        }
        let o = nq + zy + zx;
        self.free_y.set(&mut self.obs_kernel, &p[o..o + ny])?;
        self.free_x
            .set(&mut self.dyn_kernel, &p[o + ny..o + ny + nx])?;
        if self.learn_w {
            for (w, lw) in self.w.iter_mut().zip(&p[o + ny + nx..]) {
                *w = lw.exp();
            }
        }
        Ok(())
    }

    /// L(p) and its gradient into `grad` (equations in the [module documentation](self)).
    ///
    /// # Errors
    /// Wrong length, non-finite parameters, kernel errors, a covariance that is not
    /// positive definite after the jitter schedule.
    pub fn evaluate(&mut self, p: &[f64], grad: &mut [f64]) -> Result<f64, GpdmError> {
        self.load(p)?;
        if grad.len() != p.len() {
            return Err(GpdmError::Shape {
                what: "gradient",
                rows: p.len(),
                cols: 1,
                got_rows: grad.len(),
                got_cols: 1,
            });
        }
        let (n, q) = (self.x.nrows(), self.x.ncols());
        let [nq, zy, zx, ny, nx, _] = self.blocks();
        self.dx.fill(0.0);
        self.dx_dyn.fill(0.0);
        self.dz_y.fill(0.0);
        self.dz_x.fill(0.0);
        self.dtheta_y.fill(0.0);
        self.dtheta_x.fill(0.0);
        self.dw.fill(0.0);
        // The two terms share only X: side by side when threads allow, each into its own
        // gradient buffers, summed below in a fixed order.
        let x = self.x.as_ref();
        let (obs, obs_kernel, y, z_y) = (
            &mut self.obs,
            &self.obs_kernel,
            self.y.as_ref(),
            self.z_y.as_ref().map(Mat::as_ref),
        );
        let obs_grads = TermGrads {
            dx: self.dx.as_mut(),
            dtheta: &mut self.dtheta_y,
            dy: None,
            dw: self.learn_w.then_some(self.dw.as_mut_slice()),
            dz: z_y.is_some().then_some(self.dz_y.as_mut()),
        };
        let w = self.learn_w.then_some(self.w.as_slice());
        let (dynamics, dyn_kernel, lambda, dx_dyn, dtheta_x) = (
            &mut self.dynamics,
            &self.dyn_kernel,
            self.lambda,
            self.dx_dyn.as_mut(),
            &mut self.dtheta_x,
        );
        let z_x = self.z_x.as_ref().map(Mat::as_ref);
        let dz_x = z_x.is_some().then_some(self.dz_x.as_mut());
        let (ey, ex) = run_both(
            self.threads.for_frames(n),
            || obs.evaluate(obs_kernel, x, z_y, y, w, 1.0, obs_grads),
            || dynamics.evaluate(dyn_kernel, x, z_x, lambda, dx_dyn, dtheta_x, dz_x),
        );
        let (ey, ex) = (ey?, ex?);
        for j in 0..q {
            for i in 0..n {
                self.dx[(i, j)] += self.dx_dyn[(i, j)];
            }
        }
        self.last_jitter = (ey.jitter, ex.jitter);
        let mut value = ey.value + ex.value;
        let init = self.dynamics.index().initial_rows();
        for &i in init {
            for c in 0..q {
                let v = self.x[(i, c)];
                value += 0.5 * v * v / self.eps2;
                self.dx[(i, c)] += v / self.eps2;
            }
        }
        value += 0.5 * (init.len() * q) as f64 * (LN_2PI + self.eps2.ln());
        pack_matrix(self.dx.as_ref(), &mut grad[..nq]);
        pack_matrix(self.dz_y.as_ref(), &mut grad[nq..nq + zy]);
        pack_matrix(self.dz_x.as_ref(), &mut grad[nq + zy..nq + zy + zx]);
        let o = nq + zy + zx;
        self.free_y.gather(&self.dtheta_y, &mut grad[o..o + ny]);
        self.free_x
            .gather(&self.dtheta_x, &mut grad[o + ny..o + ny + nx]);
        for (k, &c) in self.hyper_y.iter().enumerate() {
            value += c * p[o + k];
            grad[o + k] += c;
        }
        for (k, &c) in self.hyper_x.iter().enumerate() {
            value += c * p[o + ny + k];
            grad[o + ny + k] += c;
        }
        if self.learn_w {
            for (k, (w, dw)) in self.w.iter().zip(&self.dw).enumerate() {
                grad[o + ny + nx + k] = w * dw;
            }
        }
        Ok(value)
    }
}

/// Dense for no inducing inputs, sparse with their count otherwise.
fn sparsity_of(z: Option<&Mat<f64>>) -> Sparsity {
    z.map_or(Sparsity::Dense, |z| Sparsity::Inducing(z.nrows()))
}

/// Number of entries of optional inducing inputs.
fn size(z: Option<&Mat<f64>>) -> usize {
    z.map_or(0, |z| z.nrows() * z.ncols())
}

impl Objective for GpdmObjective {
    /// [`GpdmObjective::evaluate`], any failure reported as +∞ (the optimiser backs off).
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        match self.evaluate(x, grad) {
            Ok(v) if v.is_finite() => v,
            _ => f64::INFINITY,
        }
    }
}
