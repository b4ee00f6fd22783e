//! The factorised state a model generates from: per part, the observation GP's weights and the
//! product-of-experts dynamics GP's factorisation and weights.
//!
//! Dynamics prediction for part r at a new joint lagged input z (eqn. 9 off the training set,
//! where the δ term vanishes):
//!
//! ```text
//! mean_r(z) = k_r(z, Z) K_r⁻¹ X^r_out,   k_r(z, Z) = σ_r⁴ Σ_m k_{m,r}(z^m, Z^m)/σ⁴_{m,r}
//! var_r(z)  = k_r(z, z) − k_r(z, Z) K_r⁻¹ k_r(Z, z)          (k_r(z, z) includes σ_r²)
//! ```
//!
//! Observation prediction for part m at latent x: mean k_Y(x, X^m) K_Y⁻¹ Y^m + ȳ^m (the scales
//! W cancel in the mean). Changing the couplings of part r rebuilds only part r's dynamics
//! entry (see [`crate::Cgpdm::set_coupling`]).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use gp_kernels::{AnyKernel, Kernel};
use gplvm::GaussianTerm;

use crate::poe::PoeKernel;
use crate::{Cgpdm, CgpdmError};

/// Factorised dynamics GP of one part.
#[derive(Debug, Clone)]
pub(crate) struct DynamicsCache {
    pub(crate) poe: PoeKernel,
    /// Lower Cholesky factor L of K_r (+ jitter), kept for predictive variances
    /// (k K_r⁻¹ kᵀ = |L⁻¹ kᵀ|²).
    pub(crate) chol: Mat<f64>,
    /// K_r⁻¹ X^r_out (N_out × q_r).
    pub(crate) alpha: Mat<f64>,
    /// Jitter the factorisation needed.
    pub(crate) jitter: f64,
    /// The noise floor ν_r added to K_r's diagonal (0 without a floor).
    pub(crate) floor: f64,
}

/// Factorised observation GP of one part.
#[derive(Debug, Clone)]
pub(crate) struct ObservationCache {
    /// K_Y⁻¹ Y^m (N × D_m).
    pub(crate) alpha: Mat<f64>,
    pub(crate) jitter: f64,
}

/// Everything a model needs to generate without refactorising.
#[derive(Debug, Clone)]
pub(crate) struct Predictor {
    /// Joint lagged training inputs Z (N_out × Σ p q_m).
    pub(crate) z: Mat<f64>,
    pub(crate) dynamics: Vec<DynamicsCache>,
    pub(crate) observation: Vec<ObservationCache>,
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

impl Predictor {
    /// Builds the whole predictor of `model` (every part's observation and dynamics GP).
    pub(crate) fn build(model: &Cgpdm) -> Result<Self, CgpdmError> {
        let n = model.n_frames();
        let n_out = model.lagged.n_out();
        let width = model.blocks.last().map_or(0, |b| b.end);
        let mut z = Mat::zeros(n_out, width);
        for (m, part) in model.parts.iter().enumerate() {
            let b = &model.blocks[m];
            model.lagged.inputs_into(
                part.latents.as_ref(),
                z.as_mut().subcols_mut(b.start, b.len()),
            );
        }
        let mut observation = Vec::with_capacity(model.n_parts());
        let mut k = Mat::zeros(n, n);
        for (m, part) in model.parts.iter().enumerate() {
            part.kernel
                .gram_into(part.latents.as_ref(), k.as_mut())
                .map_err(|source| CgpdmError::Kernel {
                    place: format!("observation kernel of part {m}"),
                    source,
                })?;
            let mut term = GaussianTerm::new(n, part.data_dim());
            let jitter = term
                .factor(k.as_ref())
                .map_err(|source| CgpdmError::Gaussian {
                    place: format!("observation GP of part {m}"),
                    source,
                })?;
            let mut alpha = part.y.clone();
            term.solve_in_place(alpha.as_mut())
                .map_err(|source| CgpdmError::Gaussian {
                    place: format!("observation GP of part {m}"),
                    source,
                })?;
            observation.push(ObservationCache { alpha, jitter });
        }
        let mut p = Self {
            z,
            dynamics: Vec::new(),
            observation,
        };
        for r in 0..model.n_parts() {
            let d = p.build_dynamics(model, r)?;
            p.dynamics.push(d);
        }
        Ok(p)
    }

    fn build_dynamics(&self, model: &Cgpdm, r: usize) -> Result<DynamicsCache, CgpdmError> {
        let n_parts = model.n_parts();
        let n_out = model.lagged.n_out();
        let theta: Vec<f64> = {
            let mut t = vec![0.0; model.layout.dynamics.len()];
            for (i, k) in model.dynamics.iter().enumerate() {
                k.params_into(&mut t[model.layout.dyn_offsets[i]..model.layout.dyn_offsets[i + 1]]);
            }
            t
        };
        let experts: Vec<&AnyKernel> = (0..n_parts)
            .map(|m| &model.dynamics[m * n_parts + r])
            .collect();
        let poe = PoeKernel::build(
            r,
            &experts,
            &model.blocks,
            &model.couplings,
            &theta,
            &model.layout.dyn_offsets,
        )?;
        let mut k = Mat::zeros(n_out, n_out);
        poe.full()
            .gram_into(self.z.as_ref(), k.as_mut())
            .map_err(|source| CgpdmError::Kernel {
                place: format!("product-of-experts dynamics kernel of part {r}"),
                source,
            })?;
        let latents = model.parts[r].latents.as_ref();
        let mut means = vec![0.0; latents.ncols()];
        let floor = model.priors.noise_floor * crate::init::latent_variance(latents, &mut means);
        crate::poe::add_to_diagonal(k.as_mut(), floor);
        let q = model.parts[r].latent_dim();
        let mut term = GaussianTerm::new(n_out, q);
        let place = || format!("dynamics GP of part {r}");
        let jitter = term
            .factor(k.as_ref())
            .map_err(|source| CgpdmError::Gaussian {
                place: place(),
                source,
            })?;
        let mut alpha = Mat::zeros(n_out, q);
        model
            .lagged
            .outputs_into(model.parts[r].latents.as_ref(), alpha.as_mut());
        term.solve_in_place(alpha.as_mut())
            .map_err(|source| CgpdmError::Gaussian {
                place: place(),
                source,
            })?;
        Ok(DynamicsCache {
            poe,
            chol: term.chol().to_owned(),
            alpha,
            jitter,
            floor,
        })
    }

    /// Rebuilds part r's PoE kernel, refactorises K_r and recomputes its weights (after a change
    /// of the couplings of column r). Nothing else is touched.
    pub(crate) fn rebuild_dynamics(&mut self, model: &Cgpdm, r: usize) -> Result<(), CgpdmError> {
        let d = self.build_dynamics(model, r)?;
        self.dynamics[r] = d;
        Ok(())
    }

    /// Largest jitter any held factorisation needed.
    pub(crate) fn max_jitter(&self) -> f64 {
        self.dynamics
            .iter()
            .map(|d| d.jitter)
            .chain(self.observation.iter().map(|o| o.jitter))
            .fold(0.0, f64::max)
    }

    /// Observation mean of part m at the latent points `x` (T×q_m), data mean added back.
    pub(crate) fn observe(
        &self,
        model: &Cgpdm,
        m: usize,
        x: faer::MatRef<'_, f64>,
    ) -> Result<Mat<f64>, CgpdmError> {
        let part = &model.parts[m];
        let kx = part
            .kernel
            .cross(x, part.latents.as_ref())
            .map_err(|source| CgpdmError::Kernel {
                place: format!("observation kernel of part {m}"),
                source,
            })?;
        let mut y = Mat::zeros(x.nrows(), part.data_dim());
        matmul(
            y.as_mut(),
            Accum::Replace,
            kx.as_ref(),
            self.observation[m].alpha.as_ref(),
            1.0,
            Par::Seq,
        );
        for j in 0..part.data_dim() {
            for i in 0..x.nrows() {
                y[(i, j)] += part.mean[j];
            }
        }
        Ok(y)
    }
}

impl Cgpdm {
    /// The joint lagged training input Z = [Z¹ | … | Z^M] (N_out × Σ_m p·q_m) at the current
    /// latents: row i is the dynamics input of output frame i, and block m
    /// ([`Cgpdm::input_block`]) holds [x^m_{t-1}, …, x^m_{t-p}] (each q_m wide).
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
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for r ≥ M, or a kernel failure.
    pub fn dynamics_gram(&self, r: usize) -> Result<Mat<f64>, CgpdmError> {
        self.part(r)?;
        let d = &self.predictor.dynamics[r];
        let mut k = d
            .poe
            .full()
            .gram(self.predictor.z.as_ref())
            .map_err(|source| CgpdmError::Kernel {
                place: format!("product-of-experts dynamics kernel of part {r}"),
                source,
            })?;
        for i in 0..k.nrows() {
            k[(i, i)] += d.floor;
        }
        Ok(k)
    }

    /// The noise floor ν_r = ρ v_r on K_r's diagonal (0 without a floor; see [`crate::poe`]).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for r ≥ M.
    pub fn noise_floor(&self, r: usize) -> Result<f64, CgpdmError> {
        self.part(r)?;
        Ok(self.predictor.dynamics[r].floor)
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
        self.predictor.observe(self, m, x)
    }
}
