//! Oscillators with a known attractor, learned by a CGPDM, and the attractor that
//! [`cgpdm::stability::model_stability`] names for the learned mean dynamics held against it.
//!
//! Each system's 2-D states are observed as the coupling-validity suite observes them
//! ([`crate::coupling::observe`]: unit RMS, a fixed random linear map into 6 channels, i.i.d.
//! observation noise of s.d. `noise`); the model is the library's default
//! ([`cgpdm::CgpdmConfig::new`], 2-D latents, order 2) fitted with the default rule, and the
//! stability is measured from the start of the training sequence with the default
//! [`StabilityOptions`].
//!
//! | system | states | parts | expected |
//! |---|---|---|---|
//! | `van-der-pol` | x'' − μ(1 − x²)x' + x = 0, μ = 1, s = (x, x'), [`VDP_STEP`] time units a frame (period ≈ 25 frames), started on the cycle at a random phase | 1 | limit cycle |
//! | `damped` | s_{t+1} = r R(2π/25) s_t, r = [`DAMPED_FINAL`]^{1/N}: the amplitude falls to a tenth over the N frames | 1 | fixed point |
//! | `two-oscillators` | two independent circles, periods 20 and 32.4 frames (the suite's `independent`) | 2 | torus |

use std::f64::consts::PI;
use std::fmt;

use rand::RngExt;
use rand::rngs::StdRng;

use cgpdm::stability::{Attractor, ModelStability, StabilityOptions, model_stability};
use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, InitialState};

use crate::coupling::{case_rng, observe};

/// Time units of the Van der Pol oscillator per frame (its period at μ = 1 is 6.663: about 25
/// frames).
pub const VDP_STEP: f64 = 6.663 / 25.0;
/// The amplitude of the damped oscillator at its last frame, relative to its first.
pub const DAMPED_FINAL: f64 = 0.1;

/// A system with a known attractor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Oscillator {
    /// The Van der Pol oscillator (μ = 1): a limit cycle.
    VanDerPol,
    /// A damped linear oscillator: a fixed point.
    Damped,
    /// Two independent oscillators of incommensurate periods, one per part: a torus.
    TwoOscillators,
}

impl Oscillator {
    /// Every system, in table order.
    pub const ALL: [Oscillator; 3] = [
        Oscillator::VanDerPol,
        Oscillator::Damped,
        Oscillator::TwoOscillators,
    ];

    /// The name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            Oscillator::VanDerPol => "van-der-pol",
            Oscillator::Damped => "damped",
            Oscillator::TwoOscillators => "two-oscillators",
        }
    }

    /// The attractor of the system's own dynamics.
    pub fn expected(self) -> Attractor {
        match self {
            Oscillator::VanDerPol => Attractor::LimitCycle,
            Oscillator::Damped => Attractor::FixedPoint,
            Oscillator::TwoOscillators => Attractor::Torus,
        }
    }

    /// The 2-D states of every part, `frames` each.
    fn states(self, frames: usize, rng: &mut StdRng) -> Vec<Vec<[f64; 2]>> {
        let phase = rng.random::<f64>() * 2.0 * PI;
        match self {
            Oscillator::VanDerPol => {
                // onto the cycle from (2, 0), then on by a random fraction of a period
                let mut s = [2.0, 0.0];
                let settle = 200 + (phase / (2.0 * PI) * 25.0) as usize;
                for _ in 0..settle {
                    s = van_der_pol_frame(s);
                }
                let mut out = Vec::with_capacity(frames);
                for _ in 0..frames {
                    out.push(s);
                    s = van_der_pol_frame(s);
                }
                vec![out]
            }
            Oscillator::Damped => {
                let r = DAMPED_FINAL.powf(1.0 / frames.max(2) as f64);
                let w = 2.0 * PI / 25.0;
                let out = (0..frames)
                    .map(|t| {
                        let a = r.powi(t as i32);
                        let th = w * t as f64 + phase;
                        [a * th.cos(), a * th.sin()]
                    })
                    .collect();
                vec![out]
            }
            Oscillator::TwoOscillators => {
                let other = rng.random::<f64>() * 2.0 * PI;
                let circle = |period: f64, p: f64| -> Vec<[f64; 2]> {
                    (0..frames)
                        .map(|t| {
                            let th = 2.0 * PI * t as f64 / period + p;
                            [th.cos(), th.sin()]
                        })
                        .collect()
                };
                vec![circle(20.0, phase), circle(32.4, other)]
            }
        }
    }
}

impl fmt::Display for Oscillator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One frame of the Van der Pol oscillator (μ = 1): 8 classical Runge-Kutta steps over
/// [`VDP_STEP`] time units.
pub fn van_der_pol_frame(s: [f64; 2]) -> [f64; 2] {
    let f = |s: [f64; 2]| [s[1], (1.0 - s[0] * s[0]) * s[1] - s[0]];
    let h = VDP_STEP / 8.0;
    let mut s = s;
    for _ in 0..8 {
        let k1 = f(s);
        let k2 = f([s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1]]);
        let k3 = f([s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1]]);
        let k4 = f([s[0] + h * k3[0], s[1] + h * k3[1]]);
        for i in 0..2 {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    s
}

/// One case: a system, its length, its observation noise and seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OscillatorCase {
    /// The system.
    pub system: Oscillator,
    /// Frames of the training sequence (≥ 20).
    pub frames: usize,
    /// Observation noise s.d. (≥ 0).
    pub noise: f64,
    /// Seed of the phase, the observation map and the noise.
    pub seed: u64,
}

impl fmt::Display for OscillatorCase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} N={} noise={} seed {}",
            self.system, self.frames, self.noise, self.seed
        )
    }
}

/// The outcome of one case.
#[derive(Debug, Clone)]
pub struct OscillatorResult {
    /// The case.
    pub case: OscillatorCase,
    /// The stability of the learned model from its training start.
    pub stability: ModelStability,
    /// SCG iterations of the fit.
    pub iterations: usize,
    /// Whether the fit stopped by its convergence rule.
    pub converged: bool,
}

impl OscillatorResult {
    /// The attractor named for the whole model.
    pub fn attractor(&self) -> Attractor {
        self.stability.classification.attractor
    }

    /// Whether it is the system's own attractor.
    pub fn passes(&self) -> bool {
        self.attractor() == self.case.system.expected()
    }
}

/// Generates a case's observations, fits the default model and measures its stability.
///
/// # Errors
/// A case with fewer than 20 frames or a negative or non-finite noise; a model or stability
/// failure (as text, naming the case).
pub fn run_oscillator(case: &OscillatorCase) -> Result<OscillatorResult, String> {
    if case.frames < 20 || case.frames > 100_000 {
        return Err(format!(
            "oscillator case {case}: {} frames (at least 20, at most 100000)",
            case.frames
        ));
    }
    if !(case.noise >= 0.0 && case.noise.is_finite()) {
        return Err(format!(
            "oscillator case {case}: noise {} (must be ≥ 0 and finite)",
            case.noise
        ));
    }
    let mut rng = case_rng(case.seed);
    let states = case.system.states(case.frames, &mut rng);
    let (y, parts) = observe(&states, case.noise, &mut rng);
    let n_parts = parts.len();
    let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts))
        .map_err(|e| format!("oscillator case {case}: {e}"))?;
    let report = model
        .fit(&FitOptions::default())
        .map_err(|e| format!("oscillator case {case}: fit: {e}"))?;
    let stability = model_stability(
        &model,
        &vec![InitialState::training_start(0); n_parts],
        None,
        &StabilityOptions::default(),
    )
    .map_err(|e| format!("oscillator case {case}: stability: {e}"))?;
    Ok(OscillatorResult {
        case: *case,
        stability,
        iterations: report.optim.iterations,
        converged: report.converged(),
    })
}
