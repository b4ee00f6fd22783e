//! Intervals for the learned couplings: a Laplace approximation of the posterior of the log
//! coupling variances.
//!
//! With θ = (ln σ²_{m,r} for every active pair, ln a_r for learned gains) and the negative log
//! posterior L of the fit, the Laplace approximation at θ̂, the minimum of L over θ with every
//! other parameter at its fitted value (the learned couplings finished by a couplings-only
//! fit to an RMS gradient of [`POLISH_GRADIENT_RMS`]; [`CouplingInterval::relative`] is the
//! coupling there, [`CouplingInterval::learned`] the model's), is
//! θ ~ N(θ̂, H⁻¹), H = ∂²L/∂θ² (from central differences of the analytic gradient, step
//! [`HESSIAN_STEP`], symmetrised). The log relative coupling
//! ln(σ²_{r,r}/σ²_{m,r}) = cᵀθ (c = e_{r,r} − e_{m,r}) then has the standard deviation
//! s = √(cᵀ H⁻¹ c), and the interval is σ²_{r,r}/σ²_{m,r} · exp(± z s) with z = 1.96 (95 %).
//!
//! The curvature is taken with every other parameter (latents, kernels, inducing inputs) held
//! at its fitted value: the interval is conditional on them and so narrower than one that
//! integrated their uncertainty out. A direction in which L is flat or curved down (H not
//! positive definite) gives an infinite interval ([`CouplingInterval::identified`] `false`):
//! the data do not determine that coupling.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

use gp_optim::Convergence;

use crate::{Cgpdm, CgpdmError, CouplingPreset, FitOptions, Learn};

/// Iteration cap of the couplings-only fit that finishes the couplings before the Hessian.
pub const POLISH_ITERATIONS: usize = 2000;
/// Window of that fit's rule.
pub const POLISH_WINDOW: usize = 50;
/// RMS gradient (over the coupling log variances and gains) at which that fit stops.
pub const POLISH_GRADIENT_RMS: f64 = 1e-6;

/// Step of the finite differences of the gradient (in ln σ²).
pub const HESSIAN_STEP: f64 = 1e-4;

/// z of a two-sided 95 % normal interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The interval of one relative coupling σ²_{r,r}/σ²_{m,r} (m ≠ r).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingInterval {
    /// The driving part m (row).
    pub from: usize,
    /// The driven part r (column).
    pub to: usize,
    /// The relative coupling at the conditional optimum θ̂ (the centre of the interval).
    pub relative: f64,
    /// The model's learned relative coupling (θ̂ differs from it where the fit stopped before
    /// the couplings reached their optimum).
    pub learned: f64,
    /// Standard deviation of its logarithm (∞ where not identified).
    pub ln_sd: f64,
    /// Lower end of the 95 % interval.
    pub lower: f64,
    /// Upper end of the 95 % interval.
    pub upper: f64,
    /// Whether the objective is curved upwards in every coupling direction of the column.
    pub identified: bool,
}

impl Cgpdm {
    /// The 95 % Laplace intervals of every learned off-diagonal relative coupling of an active
    /// pair (see the [module documentation](self)), computed at the learned couplings
    /// whatever the couplings in use.
    ///
    /// # Errors
    /// An objective evaluation that fails.
    pub fn coupling_intervals(&self) -> Result<Vec<CouplingInterval>, CgpdmError> {
        let mut model = self.clone();
        model.apply_preset(CouplingPreset::AsLearned)?;
        // The joint fit stops by its rule on the whole objective, which can leave the
        // couplings short of their conditional optimum: finish them first (Laplace needs a
        // stationary point).
        let polish = FitOptions::with_rule(
            POLISH_ITERATIONS,
            Some(Convergence::relative(POLISH_WINDOW, 0.0).with_gradient_rms(POLISH_GRADIENT_RMS)),
        )
        .with_learn(Learn::CouplingsOnly);
        model.fit(&polish)?;
        let mut f = model.objective_fn(Learn::CouplingsOnly)?;
        let x0 = f.initial();
        let free = f.free_indices().to_vec();
        let k = x0.len();
        let mut h = Mat::<f64>::zeros(k, k);
        let (mut gp, mut gm) = (vec![0.0; k], vec![0.0; k]);
        for j in 0..k {
            let mut x = x0.clone();
            x[j] += HESSIAN_STEP;
            f.evaluate(&x, &mut gp)?;
            x[j] -= 2.0 * HESSIAN_STEP;
            f.evaluate(&x, &mut gm)?;
            for i in 0..k {
                h[(i, j)] = (gp[i] - gm[i]) / (2.0 * HESSIAN_STEP);
            }
        }
        let h = Mat::from_fn(k, k, |i, j| 0.5 * (h[(i, j)] + h[(j, i)]));
        let llt = h.llt(Side::Lower).ok();
        let lay = model.layout();
        let polished = model.learned_couplings();
        let learned = self.learned_couplings();
        let n = model.n_parts();
        let mut out = Vec::new();
        for r in 0..n {
            for m in (0..n).filter(|&m| m != r) {
                if !(polished.is_active(m, r) && polished.is_active(r, r)) {
                    continue;
                }
                let relative = polished.relative(m, r);
                let at = |full: usize| free.iter().position(|&i| i == full);
                let (Some(i_rr), Some(i_mr)) =
                    (at(lay.coupling_index(r, r)), at(lay.coupling_index(m, r)))
                else {
                    continue;
                };
                let mut c = Mat::<f64>::zeros(k, 1);
                c[(i_rr, 0)] = 1.0;
                c[(i_mr, 0)] = -1.0;
                let var = llt.as_ref().map(|l| {
                    let v = l.solve(&c);
                    (0..k).map(|i| c[(i, 0)] * v[(i, 0)]).sum::<f64>()
                });
                let (identified, ln_sd) = match var {
                    Some(v) if v.is_finite() && v > 0.0 => (true, v.sqrt()),
                    _ => (false, f64::INFINITY),
                };
                let (lower, upper) = if identified {
                    (
                        relative * (-Z95 * ln_sd).exp(),
                        relative * (Z95 * ln_sd).exp(),
                    )
                } else {
                    (0.0, f64::INFINITY)
                };
                out.push(CouplingInterval {
                    from: m,
                    to: r,
                    relative,
                    learned: learned.relative(m, r),
                    ln_sd,
                    lower,
                    upper,
                    identified,
                });
            }
        }
        Ok(out)
    }
}
