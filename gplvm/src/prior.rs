//! Hyperpriors on kernel hyperparameters (Wang, Fleet, Hertzmann 2008).
//!
//! Wang et al. put the scale-invariant prior p(α) ∝ Π_i 1/α_i on the positive
//! hyperparameters α of both kernels, in their parameterisation: signal
//! variances, the linear variance, **inverse squared** length-scales
//! (α = ℓ⁻²) and **inverse** noise variances (α = σ⁻²), and take the MAP
//! estimate in α, which adds
//!
//! ```text
//! −ln p(α) = Σ_i ln α_i = Σ_i s_i θ_i,     θ_i = ln φ_i (our log parameter),
//! s_i = +1 for a variance or factor, −2 for a length-scale, −1 for a white-noise variance
//! ```
//!
//! to the negative log posterior ([`Hyperprior::Wang`], the default).
//!
//! **The Jacobian.** Our optimiser works on θ = ln φ. The density of θ under
//! p(φ) ∝ 1/φ is p(θ) = p(φ) |dφ/dθ| = (1/φ)·φ = const: with the Jacobian the
//! prior is flat in θ and contributes nothing ([`Hyperprior::Flat`], also what a
//! plain maximum-likelihood fit of the hyperparameters does). [`Hyperprior::Wang`]
//! deliberately omits the Jacobian, i.e. it finds the mode in Wang's α, not in θ;
//! its effect is a mild pull towards small signal variances, long length-scales
//! and large noise. Only free (not fixed) parameters get the term.

use gp_kernels::{AnyKernel, Kernel};
use serde::{Deserialize, Serialize};

/// Which hyperprior the models add for the kernel hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Hyperprior {
    /// No term: flat in θ = ln φ (equal to p(φ) ∝ 1/φ with its Jacobian).
    Flat,
    /// Wang et al.'s Σ ln α_i, the MAP in α (see the [module documentation](self)).
    #[default]
    Wang,
}

/// The exponent s_i with ln α_i = s_i θ_i for each flat parameter of `kernel`
/// (+1 variance or factor, −2 length-scale, −1 white-noise variance), judged
/// from the parameter names.
pub fn wang_exponents(kernel: &AnyKernel) -> Vec<f64> {
    kernel
        .param_names()
        .iter()
        .map(|name| {
            let last = name.rsplit('.').next().unwrap_or("");
            if last.starts_with("lengthscale") {
                -2.0
            } else if name.ends_with("white.variance") {
                -1.0
            } else {
                1.0
            }
        })
        .collect()
}

impl Hyperprior {
    /// Per-parameter coefficients c_i of the term Σ c_i θ_i (zero for fixed
    /// parameters and for [`Hyperprior::Flat`]).
    pub fn coefficients(&self, kernel: &AnyKernel) -> Vec<f64> {
        match self {
            Hyperprior::Flat => vec![0.0; kernel.n_params()],
            Hyperprior::Wang => {
                let fixed = kernel.fixed_mask();
                wang_exponents(kernel)
                    .into_iter()
                    .zip(fixed)
                    .map(|(s, f)| if f { 0.0 } else { s })
                    .collect()
            }
        }
    }
}
