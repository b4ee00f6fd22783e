//! The stability of a model under its current couplings, part by part, with the data-space
//! measures of `evaluate` and the phase lock (see the [module documentation](super)).

use faer::{Mat, MatRef};

use super::lock::{
    CyclePhase, LOCK_TOLERANCE, instantaneous_phase, measured_lock, phase_relation,
    relative_phase_decay,
};
use super::parts::{
    Amplitudes, BlockAmplitude, ComesToRest, block_amplitudes, comes_to_rest, part_attractors,
    running_amplitude, training_amplitude,
};
use super::{
    Attractor, Classification, ClassifyOptions, Contraction, DynamicsMap, LyapunovOptions,
    StabilityError, classify, contraction, orbit, training_region,
};
use crate::evaluate::measures::{ColumnGroup, QualityReference, QualitySettings, dominant_period};
use crate::evaluate::phase::PhasePlane;
use crate::{Cgpdm, CgpdmError, CouplingPreset, InitialState, Rollout};

/// Settings of [`model_stability`] and [`resting_parts`].
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityOptions {
    /// The spectrum's run and the classification thresholds.
    pub classify: ClassifyOptions,
    /// Frames of the mean roll-out the data-space measures (amplitude ratio, period, rest,
    /// phase lock) are taken on (≥ 8).
    pub frames: usize,
    /// The phase-lock tolerance (radians, > 0).
    pub lock_tolerance: f64,
    /// `evaluate`'s measure settings: the measured window and `died_below` (the rest
    /// threshold of the running amplitude ratio).
    pub quality: QualitySettings,
}

impl Default for StabilityOptions {
    /// A spectrum of 3000 steps after a burn-in of 500 (10 blocks), the default thresholds of
    /// [`ClassifyOptions`], a roll-out of 1000 frames, tolerance 0.1π, `evaluate`'s settings.
    fn default() -> Self {
        Self {
            classify: ClassifyOptions {
                lyapunov: LyapunovOptions::new(500, 3000),
                ..ClassifyOptions::default()
            },
            frames: 1000,
            lock_tolerance: LOCK_TOLERANCE,
            quality: QualitySettings::default(),
        }
    }
}

impl StabilityOptions {
    fn check(&self) -> Result<(), StabilityError> {
        self.classify.check()?;
        self.classify.lyapunov.check()?;
        self.quality.check()?;
        if self.frames < 8 {
            return Err(StabilityError::InvalidSetting {
                name: "frames",
                reason: format!("{} frames: at least 8 are needed", self.frames),
            });
        }
        if !(self.lock_tolerance.is_finite() && self.lock_tolerance > 0.0) {
            return Err(StabilityError::InvalidSetting {
                name: "lock_tolerance",
                reason: format!("{} is not positive and finite", self.lock_tolerance),
            });
        }
        Ok(())
    }
}

/// The stability of one part.
#[derive(Debug, Clone, PartialEq)]
pub struct PartStability {
    /// The part's name.
    pub name: String,
    /// Its attractor ([`part_attractors`]).
    pub attractor: Attractor,
    /// Its latent amplitudes over the spectrum's run (`None` when the run diverged).
    pub latent: Option<BlockAmplitude>,
    /// The amplitude ratio of its columns in the roll-out, as `evaluate` measures it
    /// (s.d. over the measured window / training s.d.); `None` for a compact model (no
    /// training data) or a roll-out that did not stay finite.
    pub amplitude: Option<f64>,
    /// For a part at a fixed point: when it comes to rest ([`comes_to_rest`] on the running
    /// amplitude ratio of the roll-out, window one training period of the part).
    pub rest: Option<ComesToRest>,
}

/// The phase lock of a roll-out: every part against part 0.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseLock {
    /// The initial phase error e_0 (radians; the largest |e_0| over the pairs, signed).
    pub initial_error: f64,
    /// The measured lock time (frames; the latest over the pairs; `None` if a pair does not
    /// lock at least [`PhaseReference::hold_frames`] before the end of the roll-out).
    pub measured: Option<usize>,
    /// The predicted lock time (frames; [`super::RelativePhaseDecay::lock_time`], the latest
    /// over the pairs; 0 when |e_0| ≤ tol): ln(tol/|e_0|)/λ_φ when one exponent rules; `None`
    /// when the relative phase does not contract or the spectrum diverged.
    pub predicted: Option<f64>,
    /// λ_φ: the exponent of the relative phase on the attractor ([`relative_phase_decay`],
    /// per frame, the slowest over the pairs (part 0, part m), [`PHASE_RATE_CYCLES`] cycles of
    /// the roll-out's period); `None` when it does not contract.
    pub rate: Option<f64>,
}

/// The outcome of [`model_stability`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModelStability {
    /// The whole model's attractor and spectrum.
    pub classification: Classification,
    /// Every part, in order.
    pub parts: Vec<PartStability>,
    /// The dominant period (frames) of the roll-out's columns over the measured window
    /// (`evaluate`'s measure, [`dominant_period`]; for a compact model too) when the motion is periodic or quasi-periodic (a limit cycle or a
    /// torus); `None` otherwise.
    pub period: Option<f64>,
    /// The phase lock, when a [`PhaseReference`] was given (and the model has ≥ 2 parts).
    pub lock: Option<PhaseLock>,
    /// The contraction tests ([`contraction()`]) under the current couplings: the log-norms over
    /// the training latents ([`training_region`]) and, for a limit cycle, the transverse rates
    /// along the orbit that continues the spectrum's run for the length of one of its blocks;
    /// `None` when the run diverged or the model is compact (no training latents).
    pub contraction: Option<Contraction>,
}

/// The phase reference of a model: the learned joint cycle ([`CyclePhase`], from the as-learned
/// mean roll-out from the training start, its last [`REFERENCE_CYCLES`] periods), against which
/// each part's phase is measured; and, for information, the phase planes of the parts and the
/// constant relations Δ*_m of part 0 to part m in them.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseReference {
    planes: Vec<PhasePlane>,
    relations: Vec<f64>,
    cycle: Option<CyclePhase>,
}

/// Cycles the relative-phase exponent λ_φ is measured over ([`relative_phase_decay`]).
pub const PHASE_RATE_CYCLES: usize = 6;

/// Periods of the learned roll-out that make up the reference cycle.
pub const REFERENCE_CYCLES: usize = 3;

impl PhaseReference {
    /// The reference of `model` (whatever its current couplings: the learned ones are used):
    /// a mean roll-out of `frames` frames with the learned couplings from
    /// [`Cgpdm::training_start`], its period (`evaluate`'s [`dominant_period`] of all latent
    /// columns over the second half), the cycle of its last [`REFERENCE_CYCLES`] periods; the
    /// phase planes from the training latents ([`PhasePlane::from_training`]). A learned motion
    /// without a period (a torus, a fixed point) has no cycle: [`PhaseReference::errors`] is
    /// then undefined (NaN) and no lock is measured.
    ///
    /// # Errors
    /// A model with fewer than 2 parts, a part with a latent dimension below 2 or no training
    /// latents (compact), a roll-out failure.
    pub fn new(model: &Cgpdm, frames: usize) -> Result<Self, StabilityError> {
        if model.n_parts() < 2 {
            return Err(StabilityError::InvalidSetting {
                name: "phase reference",
                reason: "a phase relation needs at least 2 parts".into(),
            });
        }
        if model.is_compact() {
            return Err(StabilityError::InvalidSetting {
                name: "phase reference",
                reason: "the phase planes need the training latents, which a compact model \
                         does not keep"
                    .into(),
            });
        }
        let planes = model
            .parts()
            .iter()
            .map(|p| {
                PhasePlane::from_training(p.latents()).map_err(|e| StabilityError::InvalidSetting {
                    name: "phase reference",
                    reason: format!("part `{}`: {e}", p.name()),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut learned = model.clone();
        learned.apply_preset(CouplingPreset::AsLearned)?;
        let roll = learned.rollout_mean(&learned.training_start(), frames)?;
        let phases: Vec<Vec<f64>> = planes
            .iter()
            .zip(&roll.latents)
            .map(|(p, x)| instantaneous_phase(p, x.as_ref()))
            .collect();
        let relations = (1..phases.len())
            .map(|m| phase_relation(&phases[0], &phases[m]))
            .collect();
        let all = stack(roll.latents.clone());
        let half = all.nrows() / 2;
        let tail = all.as_ref().subrows(half, all.nrows() - half);
        let cols: Vec<usize> = (0..all.ncols()).collect();
        let cycle = dominant_period(tail, &cols, &[tail.nrows()]).and_then(|period| {
            let latents: Vec<MatRef<'_, f64>> = roll.latents.iter().map(Mat::as_ref).collect();
            CyclePhase::new(&latents, period, REFERENCE_CYCLES)
        });
        Ok(Self {
            planes,
            relations,
            cycle,
        })
    }

    /// The constant relations Δ*_m of part 0 to part m = 1, …, M−1 in the parts' phase planes
    /// (radians; NaN where undefined).
    pub fn relations(&self) -> &[f64] {
        &self.relations
    }

    /// Frames a phase error must stay within the tolerance before the end of a roll-out to
    /// count as locked: two periods of the learned cycle (0 without one), so that an error
    /// that passes through the tolerance in the last frames is not a lock.
    pub fn hold_frames(&self) -> usize {
        self.cycle
            .as_ref()
            .map_or(0, |c| (2.0 * c.period).ceil() as usize)
    }

    /// The learned joint cycle, `None` when the learned motion has no period.
    pub fn cycle(&self) -> Option<&CyclePhase> {
        self.cycle.as_ref()
    }

    /// The phase errors e_m(t) = wrap(φ_0(t) − φ_m(t)) of a roll-out against the learned cycle
    /// ([`CyclePhase`]), m = 1, …, M−1; all NaN without a cycle.
    pub fn errors(&self, rollout: &Rollout) -> Vec<Vec<f64>> {
        match &self.cycle {
            Some(cycle) => {
                let latents: Vec<MatRef<'_, f64>> =
                    rollout.latents.iter().map(Mat::as_ref).collect();
                cycle.errors(&latents)
            }
            None => {
                let n = rollout.latents.first().map_or(0, Mat::nrows);
                vec![vec![f64::NAN; n]; rollout.latents.len().saturating_sub(1)]
            }
        }
    }
}

/// The training statistics of the parts' columns for `evaluate`'s measures: every part's data
/// columns side by side, one group per part, then all columns.
struct DataReference {
    reference: QualityReference,
    groups: Vec<ColumnGroup>,
}

impl DataReference {
    fn new(model: &Cgpdm, settings: QualitySettings) -> Result<Option<Self>, StabilityError> {
        if model.is_compact() || model.parts().iter().any(|p| p.data().nrows() == 0) {
            return Ok(None);
        }
        let data = stack(model.parts().iter().map(|p| p.data().to_owned()).collect());
        let mut groups = Vec::new();
        let mut start = 0;
        for p in model.parts() {
            let d = p.data_dim();
            groups.push(ColumnGroup::new(p.name(), (start..start + d).collect()));
            start += d;
        }
        let all = ColumnGroup::new("all", (0..start).collect());
        let reference = QualityReference::new(
            data.as_ref(),
            model.sequences().lengths(),
            &groups,
            &[all],
            None,
            1.0,
            settings,
        )?;
        Ok(Some(Self { reference, groups }))
    }
}

/// The latent amplitude of every part's training latents ([`training_amplitude`]).
fn training_amplitudes(model: &Cgpdm) -> Vec<Option<f64>> {
    model
        .parts()
        .iter()
        .map(|p| training_amplitude(p.latents()))
        .collect()
}

/// The matrices side by side (equal rows).
fn stack(parts: Vec<Mat<f64>>) -> Mat<f64> {
    let n = parts.first().map_or(0, Mat::nrows);
    let width: usize = parts.iter().map(Mat::ncols).sum();
    let mut out = Mat::zeros(n, width);
    let mut c = 0;
    for p in &parts {
        out.as_mut().subcols_mut(c, p.ncols()).copy_from(p.as_ref());
        c += p.ncols();
    }
    out
}

/// The mean roll-out, or `None` when it leaves the finite numbers.
fn try_rollout(
    model: &Cgpdm,
    initial: &[InitialState],
    frames: usize,
) -> Result<Option<Rollout>, StabilityError> {
    match model.rollout_mean(initial, frames) {
        Ok(r) if r.observations.iter().all(all_finite) => Ok(Some(r)),
        Ok(_) | Err(CgpdmError::NonFiniteRollout { .. }) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

fn all_finite(m: &Mat<f64>) -> bool {
    (0..m.ncols()).all(|j| m.col(j).iter().all(|v| v.is_finite()))
}

/// Data-space measures of a roll-out: amplitude ratio per part and the period of all columns,
/// and the rest estimate of the parts in `resting`.
struct DataMeasures {
    amplitude: Vec<Option<f64>>,
    period: Option<f64>,
    rest: Vec<Option<ComesToRest>>,
}

fn data_measures(
    data: Option<&DataReference>,
    rollout: Option<&Rollout>,
    resting: &[bool],
    settings: &QualitySettings,
) -> Result<DataMeasures, StabilityError> {
    let n = resting.len();
    let (Some(data), Some(rollout)) = (data, rollout) else {
        // Without training data (a compact model) only the period, from the roll-out alone.
        let period = rollout.and_then(|r| {
            let rows = stack(r.observations.clone());
            let t = rows.nrows();
            let w = ((settings.window * t as f64).round() as usize).clamp(2, t);
            let all: Vec<usize> = (0..rows.ncols()).collect();
            dominant_period(rows.as_ref().subrows(t - w, w), &all, &[w])
        });
        return Ok(DataMeasures {
            amplitude: vec![None; n],
            period,
            rest: vec![None; n],
        });
    };
    let rows = stack(rollout.observations.clone());
    let quality = data.reference.measure(rows.as_ref())?;
    let amplitude = quality.groups[..n]
        .iter()
        .map(|g| g.amplitude.is_finite().then_some(g.amplitude))
        .collect();
    let period = quality.groups.get(n).and_then(|g| g.period);
    let sd = data.reference.training_sd();
    let training_period = data.reference.training_period();
    let t = rows.nrows();
    let rest = (0..n)
        .map(|m| {
            if !(resting[m] && sd[m].is_finite() && sd[m] > 0.0) {
                return Ok(None);
            }
            let w = training_period[m]
                .map_or(10, |p| p.round() as usize)
                .clamp(2, (t / 4).max(2));
            let ratio = running_amplitude(rows.as_ref(), &data.groups[m].columns, sd[m], w)?;
            Ok(comes_to_rest(&ratio, w, settings.died_below))
        })
        .collect::<Result<Vec<_>, StabilityError>>()?;
    Ok(DataMeasures {
        amplitude,
        period,
        rest,
    })
}

/// The stability of `model` under its current couplings, from the start `initial` (one per
/// part): the whole's attractor and spectrum ([`classify`] of its [`DynamicsMap`]), each part's
/// attractor ([`part_attractors`] on the latent amplitudes of each part's current slot over the
/// same run), and on a mean roll-out of `options.frames` frames from the same start: each part's
/// amplitude ratio and the period of all columns as `evaluate` measures them, when a part at a
/// fixed point comes to rest ([`comes_to_rest`], threshold `died_below`), and, given `phase`,
/// the measured and predicted phase lock ([`measured_lock`], held [`PhaseReference::hold_frames`]; the linearised relative phase of [`relative_phase_decay`]; e_0 is the
/// first defined phase error).
///
/// # Errors
/// Invalid options or start, a map or model failure.
pub fn model_stability(
    model: &Cgpdm,
    initial: &[InitialState],
    phase: Option<&PhaseReference>,
    options: &StabilityOptions,
) -> Result<ModelStability, StabilityError> {
    options.check()?;
    let map = DynamicsMap::new(model)?;
    let s0 = map.state_from(model, initial)?;
    let classification = classify(&map, &s0, &options.classify)?;
    let amplitudes: Option<Amplitudes> = match classification.attractor {
        Attractor::Diverging => None,
        _ => Some(block_amplitudes(
            &map,
            &s0,
            &map.slots(),
            &options.classify.lyapunov,
        )?),
    };
    let mut attractors = part_attractors(
        classification.attractor,
        amplitudes.as_ref(),
        &training_amplitudes(model),
        options.quality.died_below,
        &options.classify,
    )?;
    if attractors.is_empty() {
        attractors = vec![classification.attractor; model.n_parts()];
    }
    let rollout = try_rollout(model, initial, options.frames)?;
    let data = DataReference::new(model, options.quality)?;
    let resting: Vec<bool> = attractors
        .iter()
        .map(|a| *a == Attractor::FixedPoint)
        .collect();
    let measures = data_measures(data.as_ref(), rollout.as_ref(), &resting, &options.quality)?;
    let period = match classification.attractor {
        Attractor::LimitCycle | Attractor::Torus => measures.period,
        _ => None,
    };
    let lock = match (phase, rollout.as_ref()) {
        (Some(reference), Some(roll)) if model.n_parts() >= 2 && reference.cycle().is_some() => {
            let errors = reference.errors(roll);
            let first = |e: &[f64]| e.iter().copied().find(|v| v.is_finite());
            let e0 = errors
                .iter()
                .filter_map(|e| first(e))
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .ok_or(StabilityError::NonFinite {
                    what: "phase of the roll-out (no frame has one)",
                    step: 0,
                })?;
            let hold = reference.hold_frames();
            let measured = errors
                .iter()
                .map(|e| measured_lock(e, options.lock_tolerance).filter(|&f| f + hold <= e.len()))
                .collect::<Option<Vec<_>>>()
                .and_then(|v| v.into_iter().max());
            let cycle_period = period
                .or(reference.cycle().map(|c| c.period))
                .filter(|p| p.is_finite() && *p > 1.0);
            // A relative phase exists on a cycle or a torus only (a fixed point has no phase).
            let cycling = matches!(
                classification.attractor,
                Attractor::LimitCycle | Attractor::Torus
            );
            let decays = match (classification.spectrum.as_ref(), cycle_period) {
                (Some(spec), Some(t)) if cycling => {
                    let blocks: Vec<_> = (0..model.n_parts())
                        .map(|m| map.block(m))
                        .collect::<Result<_, _>>()?;
                    (1..model.n_parts())
                        .map(|m| {
                            relative_phase_decay(
                                &map,
                                &spec.final_state,
                                &blocks,
                                (0, m),
                                t,
                                PHASE_RATE_CYCLES,
                                options.classify.zero_floor,
                            )
                        })
                        .collect::<Result<Option<Vec<_>>, _>>()?
                }
                _ => None,
            };
            let predicted = decays.as_ref().and_then(|d| {
                d.iter()
                    .map(|d| d.lock_time(e0, options.lock_tolerance))
                    .collect::<Option<Vec<_>>>()
                    .map(|v| v.into_iter().fold(0.0, f64::max))
            });
            let rate = decays
                .as_ref()
                .and_then(|d| d.iter().map(|d| d.rate).collect::<Option<Vec<_>>>())
                .map(|v| v.into_iter().fold(f64::NEG_INFINITY, f64::max));
            Some(PhaseLock {
                initial_error: e0,
                measured,
                predicted,
                rate,
            })
        }
        _ => None,
    };
    let parts = model
        .parts()
        .iter()
        .enumerate()
        .map(|(m, p)| PartStability {
            name: p.name().to_string(),
            attractor: attractors[m],
            latent: amplitudes.as_ref().map(|a| a.parts[m]),
            amplitude: measures.amplitude[m],
            rest: measures.rest[m],
        })
        .collect();
    let contraction = model_contraction(model, &map, &classification, &options.classify)?;
    Ok(ModelStability {
        classification,
        parts,
        period,
        lock,
        contraction,
    })
}

/// The contraction tests of [`ModelStability::contraction`].
fn model_contraction(
    model: &Cgpdm,
    map: &DynamicsMap<'_>,
    classification: &Classification,
    options: &ClassifyOptions,
) -> Result<Option<Contraction>, StabilityError> {
    let Some(spectrum) = classification.spectrum.as_ref() else {
        return Ok(None);
    };
    if model.is_compact() || classification.attractor == Attractor::Diverging {
        return Ok(None);
    }
    let region = training_region(model)?;
    let cycle = match classification.attractor {
        Attractor::LimitCycle => {
            let lyapunov = &options.lyapunov;
            let steps = (lyapunov.steps / lyapunov.blocks).max(3);
            match orbit(map, &spectrum.final_state, steps) {
                Ok(o) => Some(o),
                Err(StabilityError::Diverged { .. }) => None,
                Err(e) => return Err(e),
            }
        }
        _ => None,
    };
    contraction(map, region.as_ref(), cycle.as_ref().map(Mat::as_ref)).map(Some)
}

/// The parts that come to rest under the model's current couplings, from `initial`, without
/// the spectrum (cheap: the map's trajectory only): part m rests when its latent amplitude
/// decays by the fixed-point rule or has died down ([`part_attractors`]; every part when the
/// whole's amplitude decays), over the run of `options.classify.lyapunov`; each with [`comes_to_rest`] on a mean
/// roll-out of `options.frames` frames. A run that diverges rests nowhere (empty).
///
/// # Errors
/// Invalid options or start, a map or model failure.
pub fn resting_parts(
    model: &Cgpdm,
    initial: &[InitialState],
    options: &StabilityOptions,
) -> Result<Vec<(usize, Option<ComesToRest>)>, StabilityError> {
    options.check()?;
    let map = DynamicsMap::new(model)?;
    let s0 = map.state_from(model, initial)?;
    let amplitudes = match block_amplitudes(&map, &s0, &map.slots(), &options.classify.lyapunov) {
        Ok(a) => a,
        Err(StabilityError::Diverged { .. }) => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let whole = if amplitudes.whole.decays(&options.classify) {
        Attractor::FixedPoint
    } else {
        Attractor::LimitCycle
    };
    let resting: Vec<bool> = part_attractors(
        whole,
        Some(&amplitudes),
        &training_amplitudes(model),
        options.quality.died_below,
        &options.classify,
    )?
    .iter()
    .map(|a| *a == Attractor::FixedPoint)
    .collect();
    if !resting.contains(&true) {
        return Ok(Vec::new());
    }
    let rollout = try_rollout(model, initial, options.frames)?;
    let data = DataReference::new(model, options.quality)?;
    let measures = data_measures(data.as_ref(), rollout.as_ref(), &resting, &options.quality)?;
    Ok(resting
        .iter()
        .enumerate()
        .filter(|(_, r)| **r)
        .map(|(m, _)| (m, measures.rest[m]))
        .collect())
}
