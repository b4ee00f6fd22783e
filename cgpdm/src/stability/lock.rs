//! Phase locking at frame resolution: the phase error of two parts against their learned
//! relation, the measured lock time, and the lock time the Lyapunov spectrum predicts (see the
//! [module documentation](super)).
//!
//! The instantaneous phase of a part is the angle of its latent trajectory in its phase plane
//! (the first two principal components of its training latents, [`PhasePlane`]), unwrapped:
//!
//! ```text
//! φ_m(t) = atan2(⟨x^m_t − μ_m, e₂⟩, ⟨x^m_t − μ_m, e₁⟩)            (then unwrapped)
//! Δ*     = circ. mean_t (φ_a(t) − φ_b(t))                        (the as-learned roll-out)
//! e(t)   = wrap(φ_a(t) − φ_b(t) − Δ*)  ∈ (−π, π]
//! t_lock = the first t after which |e(t')| ≤ tol for every t' ≥ t   (None if the last frame is out)
//! ```
//!
//! **Predicted lock time.** On a locked (limit-cycle) coupled system the common phase is the
//! neutral direction (λ ≈ 0) and the relative phase is the slowest contracting one: with the
//! exponents ordered by |λ_i|, λ_(1) ≈ 0 is the phase and λ_(2) < 0 the relative phase, so a
//! small phase error decays as |e(t)| ≈ |e_0| e^{λ_(2) t} and reaches tol at
//!
//! ```text
//! t_pred = ln(tol / |e_0|) / λ_(2)     (frames; 0 when |e_0| ≤ tol; None when λ_(2) ≥ −ε_(2))
//! ```
//!
//! (λ_(2) ≥ −ε: a neutral relative phase, as on a torus, which never locks). This is the
//! linearisation about the locked state; from a large e_0 the true decay is slower at first.

use std::f64::consts::PI;

use faer::MatRef;

use super::{LyapunovSpectrum, StabilityError};
use crate::evaluate::phase::{PhasePlane, circular_mean, frames_to_sync, phase_difference, wrap};

/// The default lock tolerance: 10 % of the largest phase error π (18°).
pub const LOCK_TOLERANCE: f64 = 0.1 * PI;

/// The unwrapped instantaneous phase φ(t) of every frame of a latent trajectory `x` (frames ×
/// q) in the phase plane `plane` (NaN where the point is nearer the plane's centre than
/// [`crate::evaluate::phase::MIN_RADIUS_FRACTION`] of the training radius).
pub fn instantaneous_phase(plane: &PhasePlane, x: MatRef<'_, f64>) -> Vec<f64> {
    plane.phases(x)
}

/// The relation Δ* = circular mean of φ_a(t) − φ_b(t) over the frames where both are defined
/// (NaN if none).
pub fn phase_relation(phase_a: &[f64], phase_b: &[f64]) -> f64 {
    circular_mean(&phase_difference(phase_a, phase_b))
}

/// The phase error e(t) = wrap(φ_a(t) − φ_b(t) − Δ*) per frame (NaN where a phase is undefined).
pub fn phase_error(phase_a: &[f64], phase_b: &[f64], relation: f64) -> Vec<f64> {
    phase_difference(phase_a, phase_b)
        .into_iter()
        .map(|d| if d.is_finite() { wrap(d - relation) } else { d })
        .collect()
}

/// The measured lock time: the first frame after which |e(t)| ≤ `tol` to the end; `None` when
/// the last frame is outside (or undefined).
pub fn measured_lock(error: &[f64], tol: f64) -> Option<usize> {
    frames_to_sync(error, tol)
}

/// The exponent of the relative phase, λ_(2): the exponent second nearest 0 (the nearest is the
/// phase along the cycle), if it contracts (λ_(2) < −ε_(2), with `tolerances` the ε_i of
/// [`super::ClassifyOptions::tolerances`], in the spectrum's order); per frame.
pub fn relative_phase_exponent(spectrum: &LyapunovSpectrum, tolerances: &[f64]) -> Option<f64> {
    let scale = spectrum.frame_rate.unwrap_or(1.0);
    let mut order: Vec<usize> = (0..spectrum.exponents.len()).collect();
    order.sort_by(|&a, &b| {
        spectrum.exponents[a]
            .abs()
            .total_cmp(&spectrum.exponents[b].abs())
    });
    let i = *order.get(1)?;
    let lam = spectrum.exponents[i] / scale;
    let eps = tolerances.get(i).copied().unwrap_or(0.0);
    (lam < -eps).then_some(lam)
}

/// The predicted lock time t_pred = ln(tol / |e_0|) / λ_(2) in frames (module documentation):
/// 0 when |e_0| ≤ tol, `None` when the relative phase does not contract
/// ([`relative_phase_exponent`]).
///
/// # Errors
/// A non-finite e_0, or a tolerance that is not positive and finite.
pub fn predicted_lock(
    spectrum: &LyapunovSpectrum,
    tolerances: &[f64],
    e0: f64,
    tol: f64,
) -> Result<Option<f64>, StabilityError> {
    if !e0.is_finite() {
        return Err(StabilityError::NonFinite {
            what: "initial phase error",
            step: 0,
        });
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(StabilityError::InvalidSetting {
            name: "lock tolerance",
            reason: format!("{tol} is not positive and finite"),
        });
    }
    if e0.abs() <= tol {
        return Ok(Some(0.0));
    }
    Ok(relative_phase_exponent(spectrum, tolerances).map(|lam| (tol / e0.abs()).ln() / lam))
}
