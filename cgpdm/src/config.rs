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

/// Weight λ_r of part r's dynamics term in the negative log posterior.
///
/// ```text
/// L = Σ_r L_Y^r + Σ_r λ_r L_X^r + priors,
/// L_X^r = q_r/2 ln|K_r| + ½ tr(K_r⁻¹ X^r_out X^r_outᵀ) + N_out q_r/2 ln 2π     (eqns. 8-9)
/// ```
///
/// `Balanced` is Wang et al.'s *balanced GPDM* (Wang, Fleet & Hertzmann 2008, §4.1) applied per
/// part: λ_r = D_r/q_r, with D_r the number of data columns of part r and q_r its latent
/// dimension, so that the dynamics term of each part weighs as much as its observation term
/// although it models q_r instead of D_r dimensions. This is exactly
/// [`gpdm::DynamicsWeight`]'s definition (the weight multiplies the whole dynamics term,
/// including its normalising constant, and hence its gradients with respect to the latents,
/// the expert hyperparameters and the coupling variances); with one part a balanced CGPDM is a
/// balanced GPDM. The initial-state prior and the hyperprior are not weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum DynamicsWeight {
    /// λ_r = 1 for every part (the plain CGPDM of the paper).
    #[default]
    Unit,
    /// λ_r = D_r/q_r (balanced, per part).
    Balanced,
}

impl DynamicsWeight {
    /// λ for a part with `data_dim` = D_r data columns and `latent_dim` = q_r latent dimensions
    /// (q_r ≥ 1 in any valid model; 0 is read as 1).
    pub fn value(&self, data_dim: usize, latent_dim: usize) -> f64 {
        match self {
            DynamicsWeight::Unit => 1.0,
            DynamicsWeight::Balanced => data_dim as f64 / latent_dim.max(1) as f64,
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
    /// Weight of each part's dynamics term (default [`DynamicsWeight::Unit`]; a config
    /// serialised without this field reads as `Unit`).
    #[serde(default)]
    pub dynamics_weight: DynamicsWeight,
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
            dynamics_weight: DynamicsWeight::Unit,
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

    /// The same settings with dynamics weight `weight` (see [`DynamicsWeight`]).
    #[must_use]
    pub fn with_dynamics_weight(mut self, weight: DynamicsWeight) -> Self {
        self.dynamics_weight = weight;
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
/// on latents initialised with unit variance (see [`crate::Cgpdm::new`]). The model only
/// centres each part's data (subtracts the column means); it does not scale it, so the
/// kernel's amplitudes are in the data's own units (scale the data beforehand, or learn the
/// per-dimension scales W^m with [`PartSpec::with_scales`], if that matters).
pub fn default_observation_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::bias(0.1) + AnyKernel::white(0.01)
}

/// The default dynamics kernel of every pair, as in the paper: RBF(variance 1, length-scale 1)
/// + linear(1) + white(0.01), isotropic, so it reads lagged inputs of any width.
pub fn default_dynamics_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(1.0) + AnyKernel::white(0.01)
}
