//! A CGPDM with one part is a GPDM: eqns. 6-9 with M = 1 give σ_1² = σ²_{1,1} and
//! K_1 = σ² I + K_{1,1}, the Gram matrix of the GPDM whose dynamics kernel is k_{1,1} plus a
//! white term of variance σ²_{1,1} ([`Cgpdm::to_gpdm`]; checked against the `gpdm` crate's
//! objective and gradient in `tests/gpdm_equivalence.rs`).

use gp_kernels::{AnyKernel, Kernel};
use gpdm::{Gpdm, GpdmParts};
use gplvm::Hyperprior;

use crate::{Cgpdm, CgpdmError};

impl Cgpdm {
    /// The `gpdm` crate's [`Gpdm`] that this one-part model is: the same centred data, mean,
    /// latents, observation kernel, scales W, sequences, order, dynamics weight and
    /// initial-state prior, and the dynamics kernel k_{1,1} + white(σ²_{1,1}). Its negative
    /// log posterior and gradient are this model's (Wang's hyperprior treats σ²_{1,1} as the
    /// white term's noise variance in both).
    ///
    /// # Errors
    /// [`CgpdmError::InvalidSetting`] for a model with more than one part, or with a prior the
    /// GPDM does not have (a noise prior, a noise floor or a latent-scale prior other than 0,
    /// see [`crate::Priors`]), or with a learned dynamics gain.
    pub fn to_gpdm(&self) -> Result<Gpdm, CgpdmError> {
        if self.n_parts() != 1 {
            return Err(CgpdmError::setting(
                "parts",
                format!("a GPDM has one part, this model has {}", self.n_parts()),
            ));
        }
        let p = &self.priors;
        if p.noise_prior != 0.0
            || p.noise_floor != 0.0
            || p.scale_prior != 0.0
            || p.coupling_prior != 0.0
        {
            return Err(CgpdmError::setting(
                "priors",
                format!(
                    "a GPDM has no noise prior, noise floor, latent-scale prior or coupling prior \
                     (here {}, {}, {}, {})",
                    p.noise_prior, p.noise_floor, p.scale_prior, p.coupling_prior
                ),
            ));
        }
        if self.couplings.gain_learned() {
            return Err(CgpdmError::setting(
                "dynamics_gain",
                "a GPDM has no dynamics gain apart from its kernel (build the CGPDM with \
                 `with_dynamics_gain(false)`)"
                    .to_string(),
            ));
        }
        let part = &self.parts[0];
        // σ²_{1,1} as stored (its logarithm), so that the white term is the same bit for bit.
        let ln_sigma2 = self.couplings.ln_variance(0, 0).ok_or_else(|| {
            CgpdmError::setting("couplings", "the only expert is cut".to_string())
        })?;
        let mut white = AnyKernel::white(1.0);
        white
            .set_params(&[ln_sigma2])
            .map_err(|source| CgpdmError::Kernel {
                place: "white term of the GPDM's dynamics kernel".to_string(),
                source,
            })?;
        Ok(Gpdm::from_parts(GpdmParts {
            y_centered: part.y.clone(),
            mean: part.mean.clone(),
            x: part.latents.clone(),
            observation_kernel: part.kernel.clone(),
            dynamics_kernel: self.dynamics[0].clone() + white,
            w: part.scales.clone(),
            sequences: self.sequences.clone(),
            order: self.order,
            hyperprior: if p.hyperprior {
                Hyperprior::Wang
            } else {
                Hyperprior::Flat
            },
            dynamics_weight: self.dynamics_weight,
            initial_prior_variance: p.initial_variance,
        })?)
    }
}
