//! The factorised state a model generates from: per part, the observation GP's posterior and
//! the product-of-experts dynamics GP's posterior, dense or sparse.
//!
//! Dynamics prediction for part r at a new joint lagged input z (eqn. 9 off the training set,
//! where the δ term vanishes), dense:
//!
//! ```text
//! mean_r(z) = k_r(z, Z) K_r⁻¹ X^r_out,   k_r(z, Z) = σ_r⁴ Σ_m k_{m,r}(z^m, Z^m)/σ⁴_{m,r}
//! var_r(z)  = k_r(z, z) − k_r(z, Z) K_r⁻¹ k_r(Z, z)          (k_r(z, z) includes σ_r²)
//! ```
//!
//! and sparse, with the inducing inputs Z_r of K_r and the posterior of the bound
//! ([`gplvm::GpPosterior`]): mean_r(z) = k_r(z, Z_r) a_u, var_r(z) = k_r(z, z) − k_r(z, Z_r)
//! (K_uu⁻¹ − (K_uu + σ⁻² K_uf K_fu)⁻¹) k_r(Z_r, z). Observation prediction for part m at latent
//! x: its observation GP's mean + ȳ^m (the scales W cancel in the mean).
//!
//! Changing the couplings of part r rebuilds only part r's dynamics posterior (see
//! [`crate::Cgpdm::set_coupling`]): a dense K_r is formed and factorised again; a sparse one
//! is rebuilt from statistics per pair of experts kept since the last fit
//! ([`crate::inducing`]), in O(M_X³), without a pass over the training frames.

use faer::Mat;
use gp_kernels::{AnyKernel, Kernel};
use gplvm::{GpPosterior, ObservationPredictor};

use crate::inducing::{ExpertStatistics, joint_lagged};
use crate::poe::PoeKernel;
use crate::{Cgpdm, CgpdmError};

/// The fitted dynamics GP of one part.
#[derive(Debug, Clone)]
pub(crate) struct DynamicsCache {
    pub(crate) poe: PoeKernel,
    /// Dense: centres = the joint lagged training inputs, weights K_r⁻¹ X^r_out. Sparse: the
    /// bound's posterior on the inducing inputs Z_r.
    pub(crate) posterior: GpPosterior,
    /// The per-expert statistics a sparse K_r is rebuilt from after a change of couplings.
    pub(crate) stats: Option<ExpertStatistics>,
}

/// Everything a model needs to generate without refactorising.
#[derive(Debug, Clone)]
pub(crate) struct Predictor {
    /// Joint lagged training inputs Z (N_out × Σ p q_m); no rows for a compact model.
    pub(crate) z: Mat<f64>,
    pub(crate) dynamics: Vec<DynamicsCache>,
    pub(crate) observation: Vec<ObservationPredictor>,
}

impl Default for Predictor {
    fn default() -> Self {
        Self {
            z: Mat::zeros(0, 0),
            dynamics: Vec::new(),
            observation: Vec::new(),
        }
    }
}

/// The flat vector of every expert's parameters (layout of `Layout::dyn_offsets`).
pub(crate) fn dynamics_params(model: &Cgpdm) -> Vec<f64> {
    let mut t = vec![0.0; model.layout.dynamics.len()];
    for (i, k) in model.dynamics.iter().enumerate() {
        k.params_into(&mut t[model.layout.dyn_offsets[i]..model.layout.dyn_offsets[i + 1]]);
    }
    t
}

/// The experts k_{m,r}, m = 0..M, of part r.
pub(crate) fn experts(model: &Cgpdm, r: usize) -> Vec<&AnyKernel> {
    let n_parts = model.n_parts();
    (0..n_parts)
        .map(|m| &model.dynamics[m * n_parts + r])
        .collect()
}

impl Predictor {
    /// Builds the whole predictor of `model` (every part's observation and dynamics GP) from
    /// its training data.
    pub(crate) fn build(model: &Cgpdm) -> Result<Self, CgpdmError> {
        let z = joint_lagged(&model.parts, &model.lagged);
        let mut observation = Vec::with_capacity(model.n_parts());
        for (m, part) in model.parts.iter().enumerate() {
            observation.push(
                ObservationPredictor::new(
                    &part.kernel,
                    part.latents.as_ref(),
                    part.observation_inducing(),
                    part.y.as_ref(),
                    &part.mean,
                    part.scales.as_deref(),
                )
                .map_err(CgpdmError::term(format!("observation GP of part {m}")))?,
            );
        }
        let mut p = Self {
            z,
            dynamics: Vec::new(),
            observation,
        };
        for r in 0..model.n_parts() {
            let latents = model.parts[r].latents.as_ref();
            let mut means = vec![0.0; latents.ncols()];
            let floor =
                model.priors.noise_floor * crate::init::latent_variance(latents, &mut means);
            let d = p.build_dynamics(model, r, floor, None)?;
            p.dynamics.push(d);
        }
        Ok(p)
    }

    /// The dynamics posterior of part r with the model's couplings and the noise floor
    /// `floor`; a sparse one from `stats` when given, else from the training data.
    pub(crate) fn build_dynamics(
        &self,
        model: &Cgpdm,
        r: usize,
        floor: f64,
        stats: Option<ExpertStatistics>,
    ) -> Result<DynamicsCache, CgpdmError> {
        let theta = dynamics_params(model);
        let experts = experts(model, r);
        let poe = PoeKernel::build(
            r,
            &experts,
            &model.blocks,
            &model.couplings,
            &theta,
            &model.layout.dyn_offsets,
            floor,
        )?;
        let place = || format!("dynamics GP of part {r}");
        let part = &model.parts[r];
        let x_out = || {
            let mut x_out = Mat::zeros(model.lagged.n_out(), part.latent_dim());
            model
                .lagged
                .outputs_into(part.latents.as_ref(), x_out.as_mut());
            x_out
        };
        let (posterior, stats) = match part.dynamics_inducing() {
            None => {
                let posterior =
                    GpPosterior::new(poe.full(), self.z.as_ref(), None, x_out().as_ref())
                        .map_err(CgpdmError::term(place()))?;
                (posterior, None)
            }
            Some(z_r) => {
                let stats = match stats {
                    Some(s) => s,
                    None => ExpertStatistics::new(
                        &experts,
                        &model.blocks,
                        z_r,
                        self.z.as_ref(),
                        x_out().as_ref(),
                    )?,
                };
                let posterior = GpPosterior::from_statistics(
                    poe.full(),
                    z_r,
                    &stats.combine(&model.couplings, r),
                )
                .map_err(CgpdmError::term(place()))?;
                (posterior, Some(stats))
            }
        };
        Ok(DynamicsCache {
            poe,
            posterior,
            stats,
        })
    }

    /// Rebuilds part r's PoE kernel and its dynamics posterior for the model's couplings
    /// (after a change of the couplings of column r), with the same noise floor. Nothing else
    /// is touched; a sparse K_r needs no training data.
    pub(crate) fn rebuild_dynamics(&mut self, model: &Cgpdm, r: usize) -> Result<(), CgpdmError> {
        let old = &self.dynamics[r];
        let d = self.build_dynamics(model, r, old.poe.floor(), old.stats.clone())?;
        self.dynamics[r] = d;
        Ok(())
    }

    /// Largest jitter any held factorisation needed.
    pub(crate) fn max_jitter(&self) -> f64 {
        self.dynamics
            .iter()
            .map(|d| d.posterior.jitter())
            .chain(self.observation.iter().map(ObservationPredictor::jitter))
            .fold(0.0, f64::max)
    }

    /// Observation mean of part m at the latent points `x` (T×q_m), data mean added back.
    pub(crate) fn observe(
        &self,
        m: usize,
        x: faer::MatRef<'_, f64>,
    ) -> Result<Mat<f64>, CgpdmError> {
        self.observation[m]
            .predict_mean(x)
            .map_err(CgpdmError::term(format!("observation GP of part {m}")))
    }
}

impl Cgpdm {
    /// The joint lagged training input Z = [Z¹ | … | Z^M] (N_out × Σ_m p·q_m) at the current
    /// latents: row i is the dynamics input of output frame i, and block m
    /// ([`Cgpdm::input_block`]) holds [x^m_{t-1}, …, x^m_{t-p}] (each q_m wide). A compact model
    /// has none (no rows).
    pub fn lagged_inputs(&self) -> faer::MatRef<'_, f64> {
        self.predictor.z.as_ref()
    }

    /// The columns of part m's block in [`Cgpdm::lagged_inputs`].
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for m ≥ M.
    pub fn input_block(&self, m: usize) -> Result<std::ops::Range<usize>, CgpdmError> {
        self.part(m)?;
        Ok(self.blocks[m].clone())
    }

    /// The Gram matrix K_r of part r's product-of-experts dynamics kernel on the training
    /// inputs, with the couplings in use (eqn. 8):
    /// K_r = σ_r² I + σ_r⁴ Σ_m K_{m,r}/σ⁴_{m,r}, (K_{m,r})_{ij} = k_{m,r}(z^m_i, z^m_j),
    /// plus the noise floor ν_r I when the model has one ([`crate::Priors::noise_floor`]).
    /// It is formed whether the model's K_r is dense or sparse (N_out × N_out: for small
    /// models).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for r ≥ M, [`CgpdmError::Compact`] for a compact model, or a
    /// kernel failure.
    pub fn dynamics_gram(&self, r: usize) -> Result<Mat<f64>, CgpdmError> {
        self.part(r)?;
        if self.compact.is_some() {
            return Err(CgpdmError::Compact(
                "the Gram matrix of the training inputs".into(),
            ));
        }
        self.predictor.dynamics[r]
            .poe
            .full()
            .gram(self.predictor.z.as_ref())
            .map_err(|source| CgpdmError::Kernel {
                place: format!("product-of-experts dynamics kernel of part {r}"),
                source,
            })
    }

    /// The noise floor ν_r = ρ v_r on K_r's diagonal (0 without a floor; see [`crate::poe`]).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for r ≥ M.
    pub fn noise_floor(&self, r: usize) -> Result<f64, CgpdmError> {
        self.part(r)?;
        Ok(self.predictor.dynamics[r].poe.floor())
    }

    /// The largest diagonal jitter that any factorisation of the model's predictor needed
    /// (0 when none; see the jitter schedule of [`gplvm::gaussian`]).
    pub fn predictor_jitter(&self) -> f64 {
        self.predictor.max_jitter()
    }

    /// Observation means Y^m (T×D_m, with the data mean) of part m at latent points `x`
    /// (T×q_m): k_Y(x, X^m) K_Y⁻¹ Y^m + ȳ^m.
    ///
    /// # Errors
    /// A part index out of range or `x` of the wrong width.
    pub fn observe(&self, m: usize, x: faer::MatRef<'_, f64>) -> Result<Mat<f64>, CgpdmError> {
        let part = self.part(m)?;
        if x.ncols() != part.latent_dim() {
            return Err(CgpdmError::InvalidInitialState {
                part: m,
                reason: format!(
                    "latent points have {} columns, the part has {}",
                    x.ncols(),
                    part.latent_dim()
                ),
            });
        }
        self.predictor.observe(m, x)
    }
}
