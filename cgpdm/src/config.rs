//! Settings of a CGPDM before it is built: the parts, the dynamics order, kernels and priors.
//!
//! A [`CgpdmConfig`] is plain data (nothing is checked when it is written);
//! [`CgpdmConfig::check`] validates it once against the data and reports the first problem as a
//! typed error ([`crate::ValidConfig`]; [`crate::Cgpdm::new`] checks and builds in one call).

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
    /// Every pair gets a copy of [`fixed_dynamics_kernel`] (RBF + linear + white, fixed).
    Default,
    /// Every pair gets a copy of this kernel (it must accept inputs of any width, or of the
    /// width p·q_m of every part).
    Same(AnyKernel),
    /// `kernels[m][r]` = k_{m,r} (M×M).
    PerPair(Vec<Vec<AnyKernel>>),
}

/// Priors of the negative log posterior besides the Gaussian process terms, and the guards
/// against the collapse of the dynamics noise.
///
/// ```text
/// L_prior = Σ_m Σ_{initial rows i} ( ½|x^m_i|²/ε² + q_m/2 ln 2πε² )  +  Σ_i c_i θ_i   (if `hyperprior`)
///         + Σ_r Σ_{s ∈ S_r} b·v_r/s                                                   (if `noise_prior` b > 0)
///         + Σ_r κ q_r N/2 (v_r − 1 − ln v_r)                                          (if `scale_prior` κ > 0)
///         + Σ_{active m,r} τ/2 (ln σ²_{m,r})²                                            (if `coupling_prior` τ > 0)
/// ```
///
/// The first term is the Gaussian prior N(0, ε² I) on the first `order` latent points of every
/// sequence of every part (eqn. 5). The second is Wang et al.'s improper hyperprior
/// p(α) ∝ 1/α, applied as the `gpdm` crate applies it ([`gplvm::Hyperprior::Wang`]): θ = ln φ
/// are the stored log parameters, c_i = +1 for a variance or factor, −2 for a length-scale
/// (α = ℓ⁻²), −1 for a white-noise variance (α = σ⁻²), and −1 for every coupling variance
/// σ²_{m,r} (the noise variance of a Gaussian expert, eqn. 7). It is the MAP in Wang's α,
/// without the Jacobian of the log parameterisation (see [`gplvm::prior`]).
///
/// The third is a **noise prior scaled to the latent variance**: S_r holds every coupling
/// variance σ²_{m,r} into part r and every free white-noise variance of its experts k_{m,r},
/// and v_r = (1/(N q_r)) Σ_{i,j} (x^r_{ij} − x̄^r_j)² is the variance of part r's latents (a
/// function of the latents, differentiated). With the hyperprior's ln s it is, per variance, an
/// inverse-gamma prior (shape 0, scale b·v_r) in the log parameterisation: it lets a noise
/// variance be large but charges b·v_r/s as it falls below b·v_r, so the dynamics noise cannot
/// collapse relative to the size of the latent trajectories.
///
/// The fourth is a **prior on the scale of the latents** (a Gamma-type prior on each part's
/// latent variance v_r with its mode at 1, the variance of the PCA initialisation): without it
/// the MAP objective is unbounded below along the scale of the latents. Shrinking X^r by c
/// while the dynamics kernel's amplitudes, noise and length-scales follow (and the observation
/// length-scale with them) leaves every term unchanged except the dynamics log-determinant,
/// which falls by q_r N_out ln(1/c), and Wang's hyperprior, which rises by only a few ln(1/c):
/// the latents shrink and the dynamics noise with them, without end (the collapse of long
/// fits). The term's −κ q_r N/2 ln v_r outweighs the q_r N_out/2 ln v_r gained for κ ≥ 1
/// (N ≥ N_out); it is the GPLVM's N(0, I) prior on the latents, ½ Σ|x|², less the part that
/// pulls them towards 0, and plays the role of the entropy of the latents in a variational
/// bound that integrates them out.
///
/// The fifth is a **log-normal prior on the coupling variances** σ²_{m,r} with median 1 (the
/// default initial coupling, [`crate::CgpdmConfig::initial_coupling`]) and precision τ in ln
/// units (a factor e away from 1 costs τ/2): it holds a coupling the data do not determine (an
/// expert the likelihood hardly sees) near its start instead of letting it wander to 10⁻⁴ or
/// 10² by chance, at a cost that the data outweigh wherever they pin the coupling.
///
/// `noise_floor` ρ is a **floor on each K_r's noise relative to its signal**: K_r gets ν_r I
/// added, ν_r = ρ v_r, in training and prediction alike (see [`crate::poe`]), where v_r is the
/// variance of the latents the dynamics of part r predicts. It keeps every part's dynamics
/// noise at least a fraction ρ of the variance of its signal whatever the learned σ²_{m,r} and
/// expert noise do. (A floor relative to the experts' prior variance instead, ρ · mean
/// diag(K_r − σ_r² I), was tried first: the experts' amplitudes then shrink with the noise and
/// the floor with them.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Priors {
    /// ε², the variance of the Gaussian prior on the initial latent points.
    pub initial_variance: f64,
    /// Add Wang's hyperprior Σ_i c_i θ_i over the free hyperparameters and coupling variances.
    pub hyperprior: bool,
    /// b ≥ 0 of the noise prior b·v_r/s (0: off; absent in files written before it existed).
    #[serde(default)]
    pub noise_prior: f64,
    /// ρ ≥ 0 of the dynamics noise floor (0: off; absent in older files).
    #[serde(default)]
    pub noise_floor: f64,
    /// κ ≥ 0 of the latent-scale prior (0: off; absent in older files).
    #[serde(default)]
    pub scale_prior: f64,
    /// τ ≥ 0 of the log-normal prior on the coupling variances (0: off; absent in older files).
    #[serde(default)]
    pub coupling_prior: f64,
}

impl Priors {
    /// The priors of the paper's model as this library first implemented it (ε² = 1, Wang's
    /// hyperprior, no noise prior, no floor, no scale prior): the fits that let the latents
    /// and the dynamics noise collapse.
    pub fn legacy() -> Self {
        Self {
            initial_variance: 1.0,
            hyperprior: true,
            noise_prior: 0.0,
            noise_floor: 0.0,
            scale_prior: 0.0,
            coupling_prior: 0.0,
        }
    }
}

impl Default for Priors {
    /// The recommended priors: ε² = 1, no hyperprior (Wang's p(α) ∝ 1/α is improper: it drives
    /// any hyperparameter the likelihood does not hold towards 0 or ∞ without end), the
    /// latent-scale prior κ = 3, the log-normal coupling prior τ = 1, no noise floor, no noise
    /// prior. See the crate's README (learning that converges) for the measurements behind
    /// these values; with back-constrained latents ([`crate::FitOptions::back_constraint`],
    /// the default) τ = 1 holds the learned couplings within 1.2× of each other across
    /// initialisations on the CMU walk, against more than 100× without it.
    fn default() -> Self {
        Self {
            initial_variance: 1.0,
            hyperprior: false,
            noise_prior: 0.0,
            noise_floor: 0.0,
            scale_prior: 3.0,
            coupling_prior: 1.0,
        }
    }
}

/// Weight λ_r of part r's dynamics term in the negative log posterior (the `gpdm` crate's
/// [`gpdm::DynamicsWeight`], applied per part).
///
/// ```text
/// L = Σ_r L_Y^r + Σ_r λ_r L_X^r + priors,
/// L_X^r = q_r/2 ln|K_r| + ½ tr(K_r⁻¹ X^r_out X^r_outᵀ) + N_out q_r/2 ln 2π     (eqns. 8-9)
/// ```
///
/// `Unit`: λ_r = 1 (the paper's CGPDM). `Balanced` is Wang et al.'s *balanced GPDM* (Wang,
/// Fleet & Hertzmann 2008, §4.1) per part: λ_r = D_r/q_r, with D_r the number of data columns
/// of part r and q_r its latent dimension, so that the dynamics term of each part weighs as
/// much as its observation term although it models q_r instead of D_r dimensions. `Custom(λ)`:
/// the same λ > 0 for every part (for example a stage of an annealed fit, see
/// [`crate::FitOptions::anneal`]). The weight multiplies the whole dynamics term, including its
/// normalising constant, and hence its gradients with respect to the latents, the expert
/// hyperparameters and the coupling variances; with one part a balanced CGPDM is a balanced
/// GPDM. The initial-state prior and the hyperprior are not weighted.
pub use gpdm::DynamicsWeight;

/// How each part's observation term and dynamics term is computed; dense below a size, sparse
/// above (gplvm's [`Sparsity`], the same vocabulary as the GPLVM's and the GPDM's).
pub use gplvm::Sparsity;

/// Frames up to which [`ModelSparsity::Auto`] keeps every term dense (exact); from one more
/// frame on, every term is sparse with [`AUTO_INDUCING`] inducing inputs. Chosen from the
/// dense/sparse crossover of the objective + gradient with 128 inducing inputs per term, at
/// about 250–300 frames (`cargo bench -p gpdm --bench scaling` and `cargo bench -p cgpdm
/// --bench sparse`: two parts, D = 30 each, q = 3, order 2): below it the exact model is also
/// the faster one, above it the sparse one is faster (about 3× at 500 frames, 17× at 1,000),
/// and its cost grows linearly in the frames (see the crate's README, "Long recordings").
pub const AUTO_DENSE_MAX_FRAMES: usize = 300;

/// Inducing inputs per term of [`ModelSparsity::Auto`] above [`AUTO_DENSE_MAX_FRAMES`].
pub const AUTO_INDUCING: usize = 128;

/// Dense or sparse Gaussian terms for the whole model: the 2M terms of M parts (each part's
/// observation term, its latents → its data, and each part's dynamics term K_r).
///
/// A sparse term is the collapsed bound of Titsias (2009) ([`gplvm::sparse`]) with M inducing
/// inputs, learned with everything else. Part m's observation term has its inducing inputs in
/// its own latent space (M × q_m). Part r's dynamics term has them in the **joint lagged
/// space of all parts** (M × Σ_m p·q_m), the space the product-of-experts kernel K_r of eqn. 9
/// reads: each expert k_{m,r} reads its part's block of the same inducing inputs, so K_uu,r =
/// σ_r⁴ Σ_m k_{m,r}(Z^m_r, Z^m_r)/σ⁴_{m,r} is again a PoE kernel and the white part σ_r² is the
/// noise of the bound. Modulating the couplings of part r changes only the scale factors of
/// K_r's experts: the inducing inputs stay, and only K_uu,r and B_r are refactorised
/// ([`crate::Cgpdm::set_couplings`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelSparsity {
    /// Dense up to [`AUTO_DENSE_MAX_FRAMES`] frames, every term sparse with
    /// [`AUTO_INDUCING`] inducing inputs above (the default).
    #[default]
    Auto,
    /// The observation terms and the dynamics terms as given (an inducing count must be at
    /// most the term's number of inputs: N for the observation terms, the number of dynamics
    /// outputs for the dynamics terms).
    Terms {
        /// Every part's observation term.
        observation: Sparsity,
        /// Every part's dynamics term.
        dynamics: Sparsity,
    },
}

impl ModelSparsity {
    /// Every term exact (the paper's model).
    pub const DENSE: ModelSparsity = ModelSparsity::Terms {
        observation: Sparsity::Dense,
        dynamics: Sparsity::Dense,
    };

    /// Every term sparse with `m` inducing inputs.
    pub fn inducing(m: usize) -> Self {
        ModelSparsity::Terms {
            observation: Sparsity::Inducing(m),
            dynamics: Sparsity::Inducing(m),
        }
    }

    /// The (observation, dynamics) settings for a model of `frames` frames.
    pub fn resolve(self, frames: usize) -> (Sparsity, Sparsity) {
        match self {
            ModelSparsity::Auto if frames <= AUTO_DENSE_MAX_FRAMES => {
                (Sparsity::Dense, Sparsity::Dense)
            }
            ModelSparsity::Auto => (
                Sparsity::Inducing(AUTO_INDUCING),
                Sparsity::Inducing(AUTO_INDUCING),
            ),
            ModelSparsity::Terms {
                observation,
                dynamics,
            } => (observation, dynamics),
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
    /// Dense or sparse terms (default [`ModelSparsity::Auto`]; absent in older configs).
    #[serde(default)]
    pub sparsity: ModelSparsity,
    /// Learn a dynamics gain a_r for each part, which scales every expert into it (K_r =
    /// σ_r² I + a_r Σ_m ρ²_{m,r} K_{m,r}; see [`crate::Couplings`]), so that the couplings
    /// ρ_{m,r} need not double as the experts' amplitude. Default `true`; `false` (and in
    /// configs serialised before it existed) is the paper's model, a_r = 1.
    #[serde(default)]
    pub dynamics_gain: bool,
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
            sparsity: ModelSparsity::Auto,
            dynamics_gain: true,
        }
    }

    /// The settings of the first releases: second order, [`learned_dynamics_kernel`] for every
    /// pair, [`Priors::legacy`] (Wang's hyperprior, no scale prior, no noise floor). Fitted
    /// long, these let the latents and the dynamics noise collapse; kept so that old results
    /// can be reproduced.
    pub fn legacy(parts: Vec<PartSpec>) -> Self {
        Self::new(parts)
            .with_dynamics_kernels(DynamicsKernels::Same(learned_dynamics_kernel()))
            .with_priors(Priors::legacy())
            .with_dynamics_gain(false)
    }

    /// The same settings with learned (`true`) or fixed dynamics gains
    /// ([`CgpdmConfig::dynamics_gain`]).
    #[must_use]
    pub fn with_dynamics_gain(mut self, learned: bool) -> Self {
        self.dynamics_gain = learned;
        self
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

    /// The same settings with dense or sparse terms as `sparsity` says.
    #[must_use]
    pub fn with_sparsity(mut self, sparsity: ModelSparsity) -> Self {
        self.sparsity = sparsity;
        self
    }

    /// The same settings with every term sparse with `m` inducing inputs
    /// ([`ModelSparsity::inducing`]).
    #[must_use]
    pub fn with_inducing(self, m: usize) -> Self {
        self.with_sparsity(ModelSparsity::inducing(m))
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

/// The dynamics kernels of the `gpdm` crate, defined there once: [`fixed_dynamics_kernel`]
/// (the paper's RBF + linear + white with its hyperparameters fixed) is every pair's kernel
/// under [`DynamicsKernels::Default`]; [`learned_dynamics_kernel`] is the same kernel with its
/// hyperparameters learned (the default of the first releases, see [`CgpdmConfig::legacy`]).
pub use gpdm::{fixed_dynamics_kernel, learned_dynamics_kernel};
