//! Attractor classification from the Lyapunov spectrum and the trajectory (see the
//! [module documentation](super)).

use super::{LyapunovOptions, LyapunovSpectrum, Map, StabilityError, lyapunov_spectrum};

/// What a trajectory settles on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Attractor {
    /// A stable fixed point: the motion's amplitude decays (to ~0, or to less than
    /// [`ClassifyOptions::decay_ratio`] of itself over the run).
    FixedPoint,
    /// A limit cycle: λ_1 ≈ 0 (the phase along the cycle), the rest < −ε; or every exponent
    /// < −ε while the amplitude holds (a stable periodic orbit of the map, a fixed point of an
    /// iterate Fᵏ: the phase has locked to the frame clock, and the motion still repeats).
    LimitCycle,
    /// A torus: two or more exponents ≈ 0 (quasi-periodic motion), none > ε.
    Torus,
    /// Chaos: λ_1 > ε on a bounded trajectory.
    Chaotic,
    /// The state became non-finite or its norm passed [`LyapunovOptions::max_norm`].
    Diverging,
}

impl Attractor {
    /// The name used in tables and files: `fixed point`, `limit cycle`, `torus`, `chaotic`,
    /// `diverging`.
    pub fn name(self) -> &'static str {
        match self {
            Attractor::FixedPoint => "fixed point",
            Attractor::LimitCycle => "limit cycle",
            Attractor::Torus => "torus",
            Attractor::Chaotic => "chaotic",
            Attractor::Diverging => "diverging",
        }
    }
}

impl std::fmt::Display for Attractor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Thresholds of [`classify`]: exponent i counts as ≈ 0 when |λ_i| ≤ ε_i with
/// ε_i = max(`zero_floor`, `error_factor` · err_i), as < −ε when λ_i < −ε_i and as > ε when
/// λ_i > ε_i (per frame).
#[derive(Debug, Clone, PartialEq)]
pub struct ClassifyOptions {
    /// The run ([`lyapunov_spectrum`]); its `max_norm` is the divergence bound.
    pub lyapunov: LyapunovOptions,
    /// The absolute floor ε_abs of the tolerance (per frame, > 0).
    pub zero_floor: f64,
    /// The multiple c of the error estimate in the tolerance (≥ 0).
    pub error_factor: f64,
    /// The motion decayed (a fixed point) when its amplitude over the last block is at most
    /// this times (1 + |mean state|) (≥ 0).
    pub amplitude_floor: f64,
    /// The motion decays (a fixed point) when its amplitude over the last block is below
    /// this fraction of its amplitude over the first counted block (in (0, 1]).
    pub decay_ratio: f64,
}

impl Default for ClassifyOptions {
    /// The default run, ε_abs = 10⁻³, c = 3, amplitude floor 10⁻⁶, decay ratio 0.5.
    fn default() -> Self {
        Self {
            lyapunov: LyapunovOptions::default(),
            zero_floor: 1e-3,
            error_factor: 3.0,
            amplitude_floor: 1e-6,
            decay_ratio: 0.5,
        }
    }
}

impl ClassifyOptions {
    pub(crate) fn check(&self) -> Result<(), StabilityError> {
        let bad = |name, v: f64| {
            Err(StabilityError::InvalidSetting {
                name,
                reason: format!("{v} is not a finite value ≥ 0 (> 0 for the floor)"),
            })
        };
        if !(self.zero_floor.is_finite() && self.zero_floor > 0.0) {
            return bad("zero_floor", self.zero_floor);
        }
        if !(self.error_factor.is_finite() && self.error_factor >= 0.0) {
            return bad("error_factor", self.error_factor);
        }
        if !(self.amplitude_floor.is_finite() && self.amplitude_floor >= 0.0) {
            return bad("amplitude_floor", self.amplitude_floor);
        }
        if !(self.decay_ratio > 0.0 && self.decay_ratio <= 1.0) {
            return Err(StabilityError::InvalidSetting {
                name: "decay_ratio",
                reason: format!("{} is not in (0, 1]", self.decay_ratio),
            });
        }
        Ok(())
    }

    /// The tolerance ε_i of each exponent of `spectrum` (per frame).
    pub fn tolerances(&self, spectrum: &LyapunovSpectrum) -> Vec<f64> {
        let scale = spectrum.frame_rate.unwrap_or(1.0);
        spectrum
            .errors
            .iter()
            .map(|e| (self.error_factor * e / scale).max(self.zero_floor))
            .collect()
    }
}

/// The outcome of [`classify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Classification {
    /// The attractor.
    pub attractor: Attractor,
    /// The spectrum (per frame); `None` when the trajectory diverged before it was complete.
    pub spectrum: Option<LyapunovSpectrum>,
    /// The tolerances ε_i used (empty when diverged).
    pub tolerances: Vec<f64>,
    /// For a diverging trajectory: the step and the state norm where it passed the bound.
    pub divergence: Option<(usize, f64)>,
}

/// The fixed-point rule on amplitudes: the motion has come to rest, a ≤ `amplitude_floor` ·
/// (1 + |mean|), or decays, a < `decay_ratio` · a_first (a, a_first: the amplitude over the last
/// and the first counted block).
pub(crate) fn decays(a: f64, a_first: f64, mean_norm: f64, options: &ClassifyOptions) -> bool {
    a <= options.amplitude_floor * (1.0 + mean_norm) || a < options.decay_ratio * a_first
}

/// The attractor of a complete spectrum by the rules of the [module documentation](super)
/// (not [`Attractor::Diverging`]: that needs the run, see [`classify`]).
///
/// # Errors
/// Invalid thresholds.
pub fn classify_spectrum(
    spectrum: &LyapunovSpectrum,
    options: &ClassifyOptions,
) -> Result<Attractor, StabilityError> {
    options.check()?;
    let scale = spectrum.frame_rate.unwrap_or(1.0);
    let eps = options.tolerances(spectrum);
    let lam: Vec<f64> = spectrum.exponents.iter().map(|v| v / scale).collect();
    if decays(
        spectrum.amplitude,
        spectrum.first_amplitude,
        spectrum.mean_norm,
        options,
    ) {
        return Ok(Attractor::FixedPoint);
    }
    if lam.iter().zip(&eps).all(|(l, e)| *l < -e) {
        // every direction contracts but the motion holds: a locked periodic orbit
        return Ok(Attractor::LimitCycle);
    }
    if lam.first().zip(eps.first()).is_some_and(|(l, e)| l > e) {
        return Ok(Attractor::Chaotic);
    }
    let zeros = lam.iter().zip(&eps).filter(|(l, e)| l.abs() <= **e).count();
    Ok(if zeros >= 2 {
        Attractor::Torus
    } else {
        Attractor::LimitCycle
    })
}

/// Runs [`lyapunov_spectrum`] from `s0` and classifies the attractor: a run that diverges
/// ([`StabilityError::Diverged`]) is [`Attractor::Diverging`], a complete one goes to
/// [`classify_spectrum`].
///
/// # Errors
/// Invalid settings or start state, a map failure, a singular Jacobian.
pub fn classify<M: Map + ?Sized>(
    map: &M,
    s0: &[f64],
    options: &ClassifyOptions,
) -> Result<Classification, StabilityError> {
    options.check()?;
    match lyapunov_spectrum(map, s0, &options.lyapunov) {
        Ok(spectrum) => {
            let attractor = classify_spectrum(&spectrum, options)?;
            Ok(Classification {
                attractor,
                tolerances: options.tolerances(&spectrum),
                spectrum: Some(spectrum),
                divergence: None,
            })
        }
        Err(StabilityError::Diverged { step, norm }) => Ok(Classification {
            attractor: Attractor::Diverging,
            spectrum: None,
            tolerances: Vec::new(),
            divergence: Some((step, norm)),
        }),
        Err(e) => Err(e),
    }
}
