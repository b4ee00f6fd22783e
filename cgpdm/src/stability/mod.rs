//! Stability of learned and modulated dynamics: the Jacobian of the mean dynamics map, its
//! Lyapunov spectrum, and a classification of the attractor a roll-out settles on.
//!
//! **The map.** A fitted model generates by iterating its posterior mean. With order p and
//! the joint lagged state s_t = [s¹_t | … | s^M_t], s^m_t = [x^m_t, …, x^m_{t-p+1}] (newest
//! first, the layout of [`crate::Cgpdm::lagged_inputs`] and [`crate::Cgpdm::input_block`]),
//! the mean roll-out is s_{t+1} = F(s_t) with, for every part r (see [`crate::predict`]),
//!
//! ```text
//! F(s)^r = [m_r(s), x^r_t, …, x^r_{t-p+2}]                  (p = 2: [m_r(s), x^r_t], a shift)
//! m_r(s) = k_r(s, C_r) A_r = Σ_i k_r(s, c_i) a_i             (a_i = row i of A_r, length q_r)
//! k_r(s, c) = Σ_{m active} c_{m,r} k_{m,r}(s^m, c^m)         (eqn. 9 off the diagonal, no δ term)
//! ```
//!
//! where C_r, A_r are the centres and weights of part r's dynamics posterior: the training
//! inputs and K_r⁻¹ X^r_out (dense), or the inducing inputs and a_u (sparse);
//! c_{m,r} = a_r ρ²_{m,r} = a_r σ_r⁴/σ⁴_{m,r} is the factor of [`crate::poe`] with the
//! dynamics gain a_r (1 unless learned), and a cut expert (σ²_{m,r} = ∞) has no term (so its
//! columns in the rows of part r are 0). The Jacobian ∂F/∂s has the rows
//!
//! ```text
//! ∂m_{r,d}/∂s = Σ_i A_{i,d} ∂k_r(s, c_i)/∂s                  (slot 0 of block r, d = 0..q_r)
//! ∂(slot j of F^r)/∂s = e(slot j−1 of block r)ᵀ              (the shift, j ≥ 1: identity rows)
//! ```
//!
//! computed by back-propagating dL/dK = A_rᵀ through the cross matrix k_r(S, C_r), S = q_r
//! copies of s (row d of dL/dS is ∂m_{r,d}/∂s): [`gp_kernels::Kernel::backprop_cross`], for
//! any kernel. [`DynamicsMap`] builds F from a [`crate::Cgpdm`] as it currently is (after
//! [`crate::Cgpdm::set_coupling`] or a preset), or from a `gpdm` crate
//! [`gpdm::DynamicsPredictor`] (a plain GPDM; a one-part CGPDM is one as well, see
//! [`crate::Cgpdm::to_gpdm`]).
//!
//! **The Lyapunov spectrum** ([`lyapunov_spectrum`], Benettin's QR method) of any [`Map`]:
//! with Q_0 = I, for k = 0, 1, …
//!
//! ```text
//! J_k = ∂F/∂s(s_k),   J_k Q_k = Q_{k+1} R_k  (QR, diag R_k > 0),   s_{k+1} = F(s_k)
//! λ_i = (1/n) Σ_{k = b}^{b+n-1} ln (R_k)_{ii}                      (per frame)
//! ```
//!
//! after b burn-in steps (which evolve the state and the frame Q both, so that Q is aligned
//! with the Oseledets directions before counting starts). The n counted steps are split into
//! B blocks of equal length (the last one takes the remainder); the error of λ_i is the
//! spread of the blocks' estimates, s.d._B(λ_i^{(b)}) / √B. Exponents are returned sorted
//! descending; per second they are λ_i · frame rate ([`LyapunovSpectrum::per_second`]).
//! The QR factorisation is a modified Gram-Schmidt with one re-orthogonalisation pass, in
//! buffers allocated once before the loop.
//!
//! **Classification** ([`classify`], [`Attractor`]): with the tolerance of exponent i
//! ε_i = max(ε_abs, c · err_i) ([`ClassifyOptions`]: ε_abs = `zero_floor`, c = `error_factor`)
//! and the amplitude a = (Σ_c var(s_c))^½ of the state over the last block, in this order:
//!
//! * Diverging: the state became non-finite or its norm passed `max_norm`
//!   ([`LyapunovOptions::max_norm`]);
//! * FixedPoint: the motion decays, a ≤ `amplitude_floor` · (1 + |mean state|) or
//!   a < `decay_ratio` · a_first (a_first: the amplitude over the first counted block);
//! * LimitCycle: every λ_i < −ε_i while the amplitude holds (a stable periodic orbit of the
//!   map, a fixed point of an iterate Fᵏ: the phase has locked to the frame clock);
//! * Chaotic: λ_1 > ε_1;
//! * LimitCycle: exactly one |λ_i| ≤ ε_i, the rest < −ε_i;
//! * Torus: two or more |λ_i| ≤ ε_i.
//!
//! **Per part** ([`part_attractors`]): over the same run, each part's amplitude
//! a_m = (Σ_{c ∈ x^m_t} var(s_c))^½ over the first and the last block of its current slot
//! ([`block_amplitudes`], [`DynamicsMap::slot`]). Part m is at a fixed point when its amplitude
//! decays by the rule above (a_m ≤ `amplitude_floor` · (1 + |mean|) or
//! a_m < `decay_ratio` · a_m,first), or has died down below `died_below` = 0.1 of the same
//! amplitude of its training latents, while the whole keeps moving; otherwise it has the
//! whole's attractor. When it comes to rest ([`comes_to_rest`]): the first frame of a mean roll-out after
//! which the running amplitude ratio of its data columns (window one training period, against
//! the training s.d., as `evaluate` measures amplitude, [`running_amplitude`]) stays below
//! `died_below` = 0.1, or extrapolated from its decay rate.
//!
//! **Phase lock** ([`lock`]): the instantaneous phase of a part is the angle of its latent
//! trajectory in the plane of the first two principal components of its training latents,
//! unwrapped; the error e(t) = wrap(φ_a − φ_b − Δ*) against the learned relation Δ* (the circular
//! mean over the as-learned roll-out, [`PhaseReference`]); the measured lock time is the first
//! frame after which |e| ≤ tol (0.1π) to the end, held for at least two learned periods
//! ([`PhaseReference::hold_frames`]); the predicted one is when the linearised relative phase
//! on the attractor ([`relative_phase_decay`]: a one-frame shift of one part carried by the
//! Jacobian) has fallen by tol/|e_0|, t_pred = ln(tol/|e_0|)/λ_φ with λ_φ the exponent of the
//! relative-phase direction when one exponent rules ([`RelativePhaseDecay::lock_time`]; none
//! when it does not contract, as on a torus). The exponent second nearest 0 of the spectrum, λ_(2)
//! ([`relative_phase_exponent`], [`predicted_lock`]), is the same number only while the
//! amplitude directions contract faster than the relative phase.
//!
//! **Contraction** ([`mod@contraction`], equations there): the largest log-norm
//! ln ‖Θ J(s) Θ⁻¹‖₂ of the Jacobian over the region the training latents occupy
//! ([`training_region`]), in the identity metric and in the metric M = ΘᵀΘ solving
//! J̄ᵀ M J̄ − M = −I for the region-averaged Jacobian ([`region_contraction`]); the transverse
//! rate ln ‖P_{t+1} J(s_t) P_t‖₂ along the attractor's orbit ([`transverse_contraction`]);
//! and a [`ContractionVerdict`] that says plainly when the tests are inconclusive.
//!
//! [`model_stability`] puts these together for a model from a start state.

mod classify;
pub mod contraction;
mod dynamics;
pub mod lock;
mod lyapunov;
pub mod maps;
mod parts;
mod report;

pub use classify::{Attractor, Classification, ClassifyOptions, classify, classify_spectrum};
pub use contraction::{
    Contraction, ContractionVerdict, FittedMetric, Metric, RegionContraction,
    TransverseContraction, contraction, discrete_lyapunov, orbit, region_contraction,
    spectral_radius, training_region, transverse_contraction,
};
pub use dynamics::DynamicsMap;
pub use lock::{
    CyclePhase, LOCK_TOLERANCE, RATE_FLOOR, RelativePhaseDecay, instantaneous_phase, measured_lock,
    phase_error, phase_relation, predicted_lock, relative_phase_decay, relative_phase_exponent,
};
pub use lyapunov::{LyapunovOptions, LyapunovSpectrum, lyapunov_spectrum};
pub use parts::{
    Amplitudes, BlockAmplitude, ComesToRest, MIN_DECAY_RATE, block_amplitudes, comes_to_rest,
    part_attractors, running_amplitude,
};
pub use report::{
    ModelStability, PHASE_RATE_CYCLES, PartStability, PhaseLock, PhaseReference, REFERENCE_CYCLES,
    StabilityOptions, model_stability, resting_parts,
};

use faer::MatMut;
use thiserror::Error;

use crate::CgpdmError;
use crate::evaluate::EvalError;

/// What can go wrong when evaluating a map or its spectrum.
#[derive(Debug, Error)]
pub enum StabilityError {
    /// A vector or matrix of the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The size the map needs.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// A non-finite value where a finite one is needed (a start state, a map value or a
    /// Jacobian); `step` is the iteration (0 for a start state).
    #[error("{what} is not finite at step {step}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// The iteration.
        step: usize,
    },
    /// The trajectory left every bound: its state became non-finite or its norm passed the
    /// bound ([`LyapunovOptions::max_norm`]). [`classify`] reports this as
    /// [`Attractor::Diverging`].
    #[error("the trajectory diverged at step {step} (state norm {norm:e})")]
    Diverged {
        /// The iteration.
        step: usize,
        /// The state norm reached (∞ or NaN for a non-finite state).
        norm: f64,
    },
    /// The Jacobian collapsed a tangent direction (R_ii = 0: a singular Jacobian, exponent −∞).
    #[error("tangent direction {direction} collapsed at step {step} (singular Jacobian)")]
    DegenerateTangent {
        /// The iteration.
        step: usize,
        /// The column of the frame that collapsed.
        direction: usize,
    },
    /// A setting outside its allowed range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Which setting.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The model failed (a kernel evaluation, an invalid initial state).
    #[error(transparent)]
    Model(#[from] CgpdmError),
    /// A data-space measure of `evaluate` failed (a roll-out or training data it cannot
    /// measure).
    #[error(transparent)]
    Measure(#[from] EvalError),
}

/// A smooth map s ↦ F(s) on ℝⁿ with its Jacobian: the discrete-time dynamical system whose
/// Lyapunov spectrum [`lyapunov_spectrum`] estimates.
pub trait Map {
    /// The state dimension n.
    fn dim(&self) -> usize;

    /// Writes F(s) into `out` (both of length n).
    ///
    /// # Errors
    /// Wrong lengths, or a failure of the map (a model's kernel).
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError>;

    /// Writes the Jacobian (∂F_i/∂s_j) into `out` (n×n; every entry is overwritten).
    ///
    /// # Errors
    /// As [`Map::step`].
    fn jacobian(&self, s: &[f64], out: MatMut<'_, f64>) -> Result<(), StabilityError>;
}

impl<M: Map + ?Sized> Map for &M {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        (**self).step(s, out)
    }
    fn jacobian(&self, s: &[f64], out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        (**self).jacobian(s, out)
    }
}

/// Checks that `v` has length `expected`.
/// A start state of `n` finite values.
pub(crate) fn check_start(s0: &[f64], n: usize) -> Result<(), StabilityError> {
    check_len("start state", s0.len(), n)?;
    if s0.iter().any(|v| !v.is_finite()) {
        return Err(StabilityError::NonFinite {
            what: "start state",
            step: 0,
        });
    }
    Ok(())
}

pub(crate) fn check_len(
    what: &'static str,
    v: usize,
    expected: usize,
) -> Result<(), StabilityError> {
    if v == expected {
        Ok(())
    } else {
        Err(StabilityError::Dimension {
            what,
            expected,
            got: v,
        })
    }
}

/// Checks the shape of a Jacobian buffer (n×n).
pub(crate) fn check_square(out: &MatMut<'_, f64>, n: usize) -> Result<(), StabilityError> {
    check_len("Jacobian rows", out.nrows(), n)?;
    check_len("Jacobian columns", out.ncols(), n)
}
