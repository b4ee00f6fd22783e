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
//! The model-level lock ([`super::PhaseReference`]) measures the phase of each part against the
//! learned joint cycle instead ([`CyclePhase`]): there the learned relation is 0 by
//! construction and the phase has no within-cycle wobble.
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

/// The learned joint cycle as the phase reference of every part ("phase by projection onto the
/// cycle"): the last `cycles` periods of the as-learned mean roll-out, each frame t of it at the
/// cycle phase θ(t) = 2π (t mod T) / T. A part's phase at a frame of another motion is the
/// cycle phase of the reference frame whose state of that part (its latent point and the one
/// before, so that a path that crosses itself is told apart by its direction) is nearest:
///
/// ```text
/// φ_m(t) = θ(argmin_τ ‖(x^m_t, x^m_{t−1}) − (x̄^m_τ, x̄^m_{τ−1})‖),   e_m(t) = wrap(φ_0(t) − φ_m(t))
/// ```
///
/// On the learned cycle every part is at the same cycle phase, so the learned relation is 0 by
/// construction, whatever the shapes of the parts' paths; an angle in a phase plane instead
/// wobbles within the cycle wherever a path is not a circle about its centre (by ±40° on the
/// CMU walk's upper body), which no fixed tolerance can tell from a phase error.
#[derive(Debug, Clone, PartialEq)]
pub struct CyclePhase {
    /// The period T of the learned motion (frames).
    pub period: f64,
    /// Per part: the reference states (x̄_τ, x̄_{τ−1}) as rows, and their cycle phases.
    states: Vec<Vec<Vec<f64>>>,
    phases: Vec<f64>,
}

impl CyclePhase {
    /// The reference from the as-learned latents `latents` (one frames × q matrix per part, all
    /// of one roll-out) of period `period`: its last `cycles` periods. `None` when the period
    /// is not finite and > 1 or the roll-out is shorter than `cycles` periods + 1 frame.
    pub fn new(latents: &[MatRef<'_, f64>], period: f64, cycles: usize) -> Option<Self> {
        let n = latents.first()?.nrows();
        if !(period.is_finite() && period > 1.0) || latents.iter().any(|x| x.nrows() != n) {
            return None;
        }
        let span = (period * cycles.max(1) as f64).ceil() as usize;
        if span + 1 > n {
            return None;
        }
        let start = n - span;
        let phases = (start..n)
            .map(|t| 2.0 * PI * ((t - start) as f64).rem_euclid(period) / period)
            .collect();
        let states = latents
            .iter()
            .map(|x| (start..n).map(|t| lagged_state(*x, t)).collect())
            .collect();
        Some(Self {
            period,
            states,
            phases,
        })
    }

    /// φ_m(t) for every frame of the latent path `x` of part `m` (NaN at frame 0, which has no
    /// previous point, and for a part the reference does not have).
    pub fn phases(&self, m: usize, x: MatRef<'_, f64>) -> Vec<f64> {
        let Some(reference) = self.states.get(m) else {
            return vec![f64::NAN; x.nrows()];
        };
        (0..x.nrows())
            .map(|t| {
                if t == 0 {
                    return f64::NAN;
                }
                let s = lagged_state(x, t);
                let mut best = (f64::INFINITY, f64::NAN);
                for (r, &theta) in reference.iter().zip(&self.phases) {
                    let d: f64 = r.iter().zip(&s).map(|(a, b)| (a - b) * (a - b)).sum();
                    if d < best.0 {
                        best = (d, theta);
                    }
                }
                best.1
            })
            .collect()
    }

    /// e_m(t) = wrap(φ_0(t) − φ_m(t)) of a roll-out's latents, m = 1, …, M−1.
    pub fn errors(&self, latents: &[MatRef<'_, f64>]) -> Vec<Vec<f64>> {
        let phases: Vec<Vec<f64>> = latents
            .iter()
            .enumerate()
            .map(|(m, x)| self.phases(m, *x))
            .collect();
        (1..phases.len())
            .map(|m| phase_difference(&phases[0], &phases[m]))
            .collect()
    }
}

/// (x_t, x_{t−1}) of a latent path as one vector.
fn lagged_state(x: MatRef<'_, f64>, t: usize) -> Vec<f64> {
    let q = x.ncols();
    (0..2 * q)
        .map(|k| if k < q { x[(t, k)] } else { x[(t - 1, k - q)] })
        .collect()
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
