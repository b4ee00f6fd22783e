//! Profiles: the model settings and fit options that go together, as one value.
//!
//! [`Profile::Current`] is this library's defaults ([`CgpdmConfig::new`],
//! [`FitOptions::default`]); [`Profile::Legacy`] is the first releases' settings, kept so that
//! their results can be reproduced: learned dynamics hyperparameters, Wang's hyperprior and no
//! scale, coupling or noise prior nor noise floor ([`Priors::legacy`]), fixed dynamics gains, free
//! latents (no back-constraint) and [`LEGACY_ITERATIONS`] SCG iterations without a convergence
//! rule. Fitted long, those settings let the latents and the dynamics noise collapse.
//!
//! ```
//! use cgpdm::{CgpdmConfig, PartSpec, Profile};
//!
//! let parts = vec![PartSpec::new("upper", vec![0, 1], 1), PartSpec::new("lower", vec![2, 3], 1)];
//! let config = Profile::Legacy.config(parts.clone());
//! assert_eq!(config, CgpdmConfig::legacy(parts));
//! let options = Profile::Legacy.fit_options();
//! assert!(options.convergence().is_none() && options.back_constraint.is_none());
//! ```

use serde::{Deserialize, Serialize};

use crate::{CgpdmConfig, DEFAULT_MAX_ITERATIONS, FitOptions, PartSpec, Priors};

/// The SCG iterations of a [`Profile::Legacy`] fit (the first releases' fixed count).
pub const LEGACY_ITERATIONS: usize = 200;

/// A named set of model settings and fit options (see the [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Profile {
    /// This library's defaults.
    #[default]
    Current,
    /// The first releases' settings.
    Legacy,
}

impl Profile {
    /// The model settings of this profile for `parts`.
    pub fn config(self, parts: Vec<PartSpec>) -> CgpdmConfig {
        match self {
            Profile::Current => CgpdmConfig::new(parts),
            Profile::Legacy => CgpdmConfig::legacy(parts),
        }
    }

    /// The fit options of this profile.
    pub fn fit_options(self) -> FitOptions {
        match self {
            Profile::Current => FitOptions::default(),
            Profile::Legacy => FitOptions::scg_fixed(LEGACY_ITERATIONS).with_back_constraint(None),
        }
    }

    /// The priors of this profile's model settings.
    pub fn priors(self) -> Priors {
        self.config(Vec::new()).priors
    }

    /// Whether this profile's dynamics kernels learn their hyperparameters.
    pub fn learns_dynamics_kernels(self) -> bool {
        matches!(self, Profile::Legacy)
    }

    /// Whether this profile learns the dynamics gains.
    pub fn dynamics_gain(self) -> bool {
        self.config(Vec::new()).dynamics_gain
    }

    /// The iteration cap of this profile's fits.
    pub fn max_iterations(self) -> usize {
        match self {
            Profile::Current => DEFAULT_MAX_ITERATIONS,
            Profile::Legacy => LEGACY_ITERATIONS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DynamicsKernels;
    use gp_kernels::Kernel;

    #[test]
    fn each_profile_is_its_settings() {
        let parts = || vec![PartSpec::new("a", vec![0], 1)];
        assert_eq!(Profile::Current.config(parts()), CgpdmConfig::new(parts()));
        assert_eq!(Profile::Legacy.priors(), Priors::legacy());
        assert_eq!(Profile::Current.priors(), Priors::default());
        assert!(!Profile::Legacy.dynamics_gain() && Profile::Current.dynamics_gain());
        let current = Profile::Current.fit_options();
        assert!(current.convergence().is_some() && current.back_constraint.is_some());
        assert_eq!(Profile::Current.max_iterations(), DEFAULT_MAX_ITERATIONS);
        assert_eq!(Profile::Legacy.max_iterations(), LEGACY_ITERATIONS);
        // The legacy dynamics kernels learn their hyperparameters, the current ones do not.
        for (profile, learned) in [(Profile::Legacy, true), (Profile::Current, false)] {
            assert_eq!(profile.learns_dynamics_kernels(), learned);
            let kernels = profile.config(parts()).dynamics_kernels;
            let k = match kernels {
                DynamicsKernels::Same(k) => k,
                DynamicsKernels::Default => crate::fixed_dynamics_kernel(),
                DynamicsKernels::PerPair(_) => unreachable!("no profile sets kernels per pair"),
            };
            assert_eq!(k.fixed_mask().iter().any(|f| !f), learned, "{profile:?}");
        }
    }
}
