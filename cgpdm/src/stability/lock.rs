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
//!
//! "Second nearest 0" names the relative phase only when the amplitude directions contract
//! faster than it. A strong coupling slaves one part to the other (the relative phase
//! contracts within a frame or two) while an amplitude direction keeps a slow exponent, and
//! then λ_(2) is that amplitude's. [`relative_phase_decay`] therefore measures the exponent of
//! the relative-phase direction itself: it shifts part b one frame along its own path on the
//! attractor, carries the shift with the Jacobian, and reads the relative phase of the
//! carried perturbation (each part's component along its own velocity, in frames):
//!
//! ```text
//! s_{t+1} = F(s_t),   u_0 = ½(s_1 − s_{−1}),   u_{t+1} ∝ J(s_t) u_t (length ½‖s_{t+2} − s_t‖),   u^m_t = u_t|_m,   δ_0 = u^b_0 (block b only),   δ_{t+1} = J(s_t) δ_t
//! d_t = ⟨δ_t|_b, u^b_t⟩/‖u^b_t‖² − ⟨δ_t|_a, u^a_t⟩/‖u^a_t‖²          (relative phase, frames)
//! λ_φ = ln(D_k / D_0) / (k T),   D_k = mean |d_t| over cycle k of period T (frames)
//! ```
//!
//! with k the last of the n cycles whose D_k is still above [`RATE_FLOOR`] · D_0 (rounding);
//! when the relative phase falls below that within the first cycle, λ_φ = ln(|d_t|/|d_0|)/t at
//! the first frame t where it does.
//!
//! `model_stability` predicts the lock time from this linearised relative phase
//! ([`RelativePhaseDecay::lock_time`]): the frame after which |d_t|/|d_0| stays below tol/|e_0|,
//! which is ln(tol/|e_0|)/λ_φ when one exponent rules, and the latest over the pairs (part 0,
//! part m); `None` when the phase never gets there and λ_φ ≥ −ε_abs (no contraction).

use std::f64::consts::PI;

use std::ops::Range;

use faer::{Mat, MatRef};

use super::{LyapunovSpectrum, Map, StabilityError, check_start};
use crate::evaluate::phase::{PhasePlane, circular_mean, frames_to_sync, phase_difference, wrap};

/// The decay of the relative phase below which [`relative_phase_decay`] stops counting: |d_t|
/// is a difference of two projections of the size of the perturbation, so rounding floors it
/// near 1e-16 of that size; 1e-8 stays well above.
pub const RATE_FLOOR: f64 = 1e-8;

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

/// The linearised relative phase of parts `a` and `b` on the attractor through `start` and
/// its exponent λ_φ (per frame; module documentation): the decay of a one-frame shift of part b
/// carried by the Jacobian over `cycles` cycles of period `period` frames, read as the relative
/// phase of the two parts' velocities along the carried flow direction. `blocks` are the
/// parts' columns of the state (for a [`super::DynamicsMap`], [`super::DynamicsMap::block`]).
/// Its `rate` is `None` when the relative phase does not contract (λ_φ ≥ −`floor`, with
/// `floor` ≥ 0 the exponent that counts as 0, as [`super::ClassifyOptions::zero_floor`]); the
/// whole is `None` when a part stands still on the orbit (a velocity of 0: no phase).
///
/// # Errors
/// A bad start or block, fewer than 2 cycles or a period that is not finite and > 1, a failure
/// or non-finite value of the map, or a perturbation that left the floating-point range.
pub fn relative_phase_decay<M: Map + ?Sized>(
    map: &M,
    start: &[f64],
    blocks: &[Range<usize>],
    (a, b): (usize, usize),
    period: f64,
    cycles: usize,
    floor: f64,
) -> Result<Option<RelativePhaseDecay>, StabilityError> {
    let n = map.dim();
    check_start(start, n)?;
    let block = |m: usize| -> Result<Range<usize>, StabilityError> {
        blocks
            .get(m)
            .filter(|r| r.start < r.end && r.end <= n)
            .cloned()
            .ok_or_else(|| StabilityError::InvalidSetting {
                name: "part",
                reason: format!("part {m} has no block of columns within the state of {n}"),
            })
    };
    let (ra, rb) = (block(a)?, block(b)?);
    if !(floor.is_finite() && floor >= 0.0) {
        return Err(StabilityError::InvalidSetting {
            name: "floor",
            reason: format!("{floor} is not ≥ 0 and finite"),
        });
    }
    if !(period.is_finite() && period > 1.0) || cycles < 2 {
        return Err(StabilityError::InvalidSetting {
            name: "relative phase run",
            reason: format!(
                "period {period} frames and {cycles} cycles: the period must be finite and > 1, \
                 at least 2 cycles"
            ),
        });
    }
    let steps = (period * cycles as f64).ceil() as usize;
    // s_{t−1}, s_t, s_{t+1}: the velocity starts as the central difference
    // (s_{t+1} − s_{t−1})/2 and is then carried by the Jacobian itself (rescaled to one frame
    // of motion, the central difference's length): the neutral direction of the linearised
    // map, so that a shift of both parts together reads as a relative phase of exactly 0 and
    // an amplitude deviation, across the orbit, as little as possible.
    let mut prev = start.to_vec();
    let mut s = vec![0.0; n];
    map.step(&prev, &mut s)?;
    let mut next = vec![0.0; n];
    let mut delta = vec![0.0; n];
    let mut carried = vec![0.0; n];
    let mut u = vec![0.0; n];
    let mut tangent = vec![0.0; n];
    let mut jac = Mat::<f64>::zeros(n, n);
    let mut frames = Vec::with_capacity(steps);
    let dot =
        |x: &[f64], y: &[f64], r: &Range<usize>| -> f64 { r.clone().map(|i| x[i] * y[i]).sum() };
    for t in 0..steps {
        map.step(&s, &mut next)?;
        for ((ui, x), y) in u.iter_mut().zip(&next).zip(&prev) {
            *ui = 0.5 * (x - y);
        }
        if t == 0 {
            for i in rb.clone() {
                delta[i] = u[i];
            }
            tangent.copy_from_slice(&u);
        } else {
            let all = 0..n;
            let scale = (dot(&u, &u, &all) / dot(&tangent, &tangent, &all)).sqrt();
            if !scale.is_finite() {
                return Ok(None);
            }
            tangent.iter_mut().for_each(|v| *v *= scale);
        }
        let (ua, ub) = (dot(&tangent, &tangent, &ra), dot(&tangent, &tangent, &rb));
        if !(ua > 0.0 && ub > 0.0) {
            return Ok(None);
        }
        let d = dot(&delta, &tangent, &rb) / ub - dot(&delta, &tangent, &ra) / ua;
        if !d.is_finite() {
            return Err(StabilityError::NonFinite {
                what: "relative phase of the carried perturbation",
                step: t,
            });
        }
        frames.push(d.abs());
        map.jacobian(&s, jac.as_mut())?;
        for (i, c) in carried.iter_mut().enumerate() {
            *c = (0..n).map(|j| jac[(i, j)] * delta[j]).sum();
        }
        std::mem::swap(&mut delta, &mut carried);
        for (i, c) in carried.iter_mut().enumerate() {
            *c = (0..n).map(|j| jac[(i, j)] * tangent[j]).sum();
        }
        std::mem::swap(&mut tangent, &mut carried);
        std::mem::swap(&mut prev, &mut s);
        std::mem::swap(&mut s, &mut next);
    }
    // D_k: the mean |d_t| over the frames t of cycle k (t / T rounded down, the last cycle
    // taking the remainder).
    let mean = |k: usize| {
        let (sum, n) = frames
            .iter()
            .enumerate()
            .filter(|(t, _)| ((*t as f64 / period) as usize).min(cycles - 1) == k)
            .fold((0.0, 0usize), |(s, n), (_, d)| (s + d, n + 1));
        sum / n.max(1) as f64
    };
    let first = mean(0);
    if first.is_nan() || first <= 0.0 {
        return Ok(None);
    }
    // The last cycle still above the rounding floor of d (a difference of two projections of
    // the size of δ); a relative phase that falls below it within a cycle is timed per frame.
    let rate = match (1..cycles).rev().find(|&k| mean(k) >= RATE_FLOOR * first) {
        Some(k) => (mean(k) / first).ln() / (k as f64 * period),
        None => {
            let d0 = frames[0];
            match frames.iter().position(|&d| d <= RATE_FLOOR * d0) {
                Some(t) if t > 0 && d0 > 0.0 => {
                    (frames[t] / d0).max(f64::MIN_POSITIVE).ln() / t as f64
                }
                _ => (mean(cycles - 1) / first).ln() / ((cycles - 1) as f64 * period),
            }
        }
    };
    if rate.is_nan() {
        return Err(StabilityError::NonFinite {
            what: "relative phase rate",
            step: steps,
        });
    }
    let d0 = frames[0];
    Ok(Some(RelativePhaseDecay {
        decay: frames.iter().map(|d| d / d0).collect(),
        rate: (rate < -floor).then_some(rate),
    }))
}

/// The linearised relative phase of [`relative_phase_decay`]: the decay |d_t|/|d_0| per frame
/// and its exponent λ_φ.
#[derive(Debug, Clone, PartialEq)]
pub struct RelativePhaseDecay {
    /// |d_t| / |d_0|, t = 0, 1, … (the first is 1).
    pub decay: Vec<f64>,
    /// λ_φ per frame; `None` when the relative phase does not contract.
    pub rate: Option<f64>,
}

impl RelativePhaseDecay {
    /// The predicted lock time from an initial phase error `e0` with tolerance `tol`: the
    /// first frame after which the linearised relative phase stays below the fraction
    /// tol/|e_0| of its start, |d_t|/|d_0| ≤ tol/|e_0| to the end of the record; beyond the
    /// record, extrapolated with λ_φ, t_end + ln(tol/(|e_0| · |d_end|/|d_0|))/λ_φ; 0 when
    /// |e_0| ≤ tol; `None` when the record never gets there and the relative phase does not
    /// contract. With one exponent this is ln(tol/|e_0|)/λ_φ (to the frame); with several
    /// (a fast pull and a slow amplitude that leaks into the phase), the frame the linearised
    /// phase error actually gets there.
    pub fn lock_time(&self, e0: f64, tol: f64) -> Option<f64> {
        if !(e0.is_finite() && tol.is_finite() && tol > 0.0) {
            return None;
        }
        let ratio = tol / e0.abs();
        if ratio >= 1.0 {
            return Some(0.0);
        }
        let last = self.decay.len().checked_sub(1)?;
        if self.decay[last] <= ratio {
            let mut t = last;
            while t > 0 && self.decay[t - 1] <= ratio {
                t -= 1;
            }
            return Some(t as f64);
        }
        let rate = self.rate?;
        Some(last as f64 + (ratio / self.decay[last]).ln() / rate)
    }
}
