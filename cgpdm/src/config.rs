//! Settings of a CGPDM before it is built: the parts, the dynamics order, kernels and priors.
//!
//! A [`CgpdmConfig`] is plain data (nothing is checked when it is written); [`crate::Cgpdm::new`]
//! validates it once against the data and reports the first problem as a typed error.

use gp_kernels::AnyKernel;
use serde::{Deserialize, Serialize};

/// One part of the model: which data columns it observes and how large its latent space is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartSpec {
    /// A name for messages and saved models (for example `"upper"`).
    pub name: String,
    /// The columns of the data matrix Y that this part observes (its Y^m), in this order.
    pub columns: Vec<usize>,
    /// Latent dimension q_m (1 ≤ q_m ≤ number of columns).
    pub latent_dim: usize,
    /// Observation kernel k_Y^m; `None` takes [`default_observation_kernel`].
    pub observation_kernel: Option<AnyKernel>,
    /// Learn Wang's per-dimension scales W^m = diag(w_1..w_D) (in log space).
    pub scales: bool,
}

impl PartSpec {
    /// A part observing `columns` with a latent space of dimension `latent_dim`, the default
    /// observation kernel and no scales.
    pub fn new(name: impl Into<String>, columns: Vec<usize>, latent_dim: usize) -> Self {
        Self {
            name: name.into(),
            columns,
            latent_dim,
            observation_kernel: None,
            scales: false,
        }
    }

    /// The same part with the observation kernel `kernel`.
    #[must_use]
    pub fn with_observation_kernel(mut self, kernel: AnyKernel) -> Self {
        self.observation_kernel = Some(kernel);
        self
    }

    /// The same part with learned per-dimension scales W^m.
    #[must_use]
    pub fn with_scales(mut self) -> Self {
        self.scales = true;
        self
    }
}

/// Which dynamics kernel k_{m,r} each ordered pair of parts gets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DynamicsKernels {
    /// Every pair gets a copy of [`default_dynamics_kernel`] (RBF + linear + white).
    Default,
    /// Every pair gets a copy of this kernel (it must accept inputs of any width, or of the
    /// width p·q_m of every part).
    Same(AnyKernel),
    /// `kernels[m][r]` = k_{m,r} (M×M).
    PerPair(Vec<Vec<AnyKernel>>),
}

/// Priors of the negative log posterior besides the Gaussian process terms.
///
/// ```text
/// L_prior = Σ_m Σ_{initial rows i} ( ½|x^m_i|²/ε² + q_m/2 ln 2πε² )  +  Σ_i c_i θ_i   (if `hyperprior`)
/// ```
///
/// The first term is the Gaussian prior N(0, ε² I) on the first `order` latent points of every
/// sequence of every part (eqn. 5). The second is Wang et al.'s improper hyperprior
/// p(α) ∝ 1/α, applied as the `gpdm` crate applies it ([`gplvm::Hyperprior::Wang`]): θ = ln φ
/// are the stored log parameters, c_i = +1 for a variance or factor, −2 for a length-scale
/// (α = ℓ⁻²), −1 for a white-noise variance (α = σ⁻²), and −1 for every coupling variance
/// σ²_{m,r} (the noise variance of a Gaussian expert, eqn. 7). It is the MAP in Wang's α,
/// without the Jacobian of the log parameterisation (see [`gplvm::prior`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Priors {
    /// ε², the variance of the Gaussian prior on the initial latent points.
    pub initial_variance: f64,
    /// Add Wang's hyperprior Σ_i c_i θ_i over the free hyperparameters and coupling variances.
    pub hyperprior: bool,
}

impl Default for Priors {
    fn default() -> Self {
        Self {
            initial_variance: 1.0,
            hyperprior: true,
        }
    }
}

/// All settings of a CGPDM.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CgpdmConfig {
    /// The parts (M ≥ 1). Their columns must not overlap; columns of Y used by no part are ignored.
    pub parts: Vec<PartSpec>,
    /// Dynamics order p (1 or 2).
    pub order: usize,
    /// The dynamics kernels k_{m,r}.
    pub dynamics_kernels: DynamicsKernels,
    /// Initial coupling variance σ²_{m,r} of every pair (default 1, which makes σ_r² = 1/M).
    pub initial_coupling: f64,
    /// Priors.
    pub priors: Priors,
}

impl CgpdmConfig {
    /// A second-order model with the default kernels, couplings and priors.
    pub fn new(parts: Vec<PartSpec>) -> Self {
        Self {
            parts,
            order: 2,
            dynamics_kernels: DynamicsKernels::Default,
            initial_coupling: 1.0,
            priors: Priors::default(),
        }
    }

    /// The same settings with dynamics order `order`.
    #[must_use]
    pub fn with_order(mut self, order: usize) -> Self {
        self.order = order;
        self
    }

    /// The same settings with the dynamics kernels `kernels`.
    #[must_use]
    pub fn with_dynamics_kernels(mut self, kernels: DynamicsKernels) -> Self {
        self.dynamics_kernels = kernels;
        self
    }

    /// The same settings with initial coupling variance `variance`.
    #[must_use]
    pub fn with_initial_coupling(mut self, variance: f64) -> Self {
        self.initial_coupling = variance;
        self
    }

    /// The same settings with priors `priors`.
    #[must_use]
    pub fn with_priors(mut self, priors: Priors) -> Self {
        self.priors = priors;
        self
    }
}

/// The default observation kernel: RBF(variance 1, length-scale 1) + bias(0.1) + white(0.01),
/// on latents initialised with unit variance (see [`crate::Cgpdm::new`]) and data that the
/// model scales to unit mean variance per part.
pub fn default_observation_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::bias(0.1) + AnyKernel::white(0.01)
}

/// The default dynamics kernel of every pair, as in the paper: RBF(variance 1, length-scale 1)
/// + linear(1) + white(0.01), isotropic, so it reads lagged inputs of any width.
pub fn default_dynamics_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(1.0) + AnyKernel::white(0.01)
}
