//! Cross-validation: every fold, every model of [`Baseline::ALL`], the held-out errors and the
//! motion-quality measures of each.
//!
//! For each fold ([`super::folds`]) the CGPDM and the `gpdm` baseline are built from the
//! training rows only and fitted with the same [`FitOptions`]; the decoupled model is the
//! fitted CGPDM with its off-diagonal experts cut; `cgpdm-separate` is fitted in
//! [`crate::TrainingMode::Separate`] and `cgpdm-couplings-only` is that fit with its cross
//! couplings then learned ([`Cgpdm::fit_couplings`], the model of
//! [`crate::TrainingMode::CouplingsOnly`]); `composed` composes given primitives on the
//! training rows ([`Composition`]); `mean-pose` and `nearest-neighbour` read the
//! training rows; `zero-velocity` and `constant-velocity` read only the held-out frames every
//! model starts from. Each model then gets the held-out errors of [`super::heldout`] (also the
//! err@h errors at [`EvalSettings::horizons_ms`]) and the measures of [`super::measures`] on
//! one free roll-out from the held-out start of
//! max(T, `quality_seconds`/frame time) frames (errors on its first T frames, the measures on
//! all of it), against the fold's training data. The measures' column groups are the model's
//! parts (for every model, also the one-part `gpdm` and the baselines) plus the extra groups.
//! Nothing here is random: the same data and settings give the same numbers (fit times aside).

use std::time::Instant;

use faer::{Mat, MatRef};
use gp_optim::{Optimizer, ScgOptions};
use serde::{Deserialize, Serialize};

use super::EvalError;
use super::baselines::{
    Baseline, Extrapolation, MeanPose, ModelForecaster, NearestNeighbour, gpdm_config,
    model_columns,
};
use super::dmp::Dmp;
use super::dtw::Band;
use super::folds::{self, Fold, FoldPlan};
use super::heldout::{
    Forecaster, HORIZONS_MS, HeldOutErrors, HorizonError, held_out_errors,
    horizon_errors_with_rotations,
};
use super::measures::{ColumnGroup, Quality, QualityReference, QualitySettings, RootColumns};
use super::table::Summary;
use crate::{Cgpdm, CgpdmConfig, CouplingPreset, FitOptions, FitReport};

/// What to evaluate and how.
#[derive(Debug, Clone)]
pub struct EvalSettings {
    /// How to split the data into folds.
    pub folds: FoldPlan,
    /// The horizon K (frames) of the K-step error and of mse@K; `None`: one second.
    pub horizon: Option<usize>,
    /// The horizons of the err@h columns (milliseconds; default [`HORIZONS_MS`]: 80, 160, 320,
    /// 400 ms and 1 s), each at the predicted frame nearest to it
    /// ([`super::heldout::horizon_step`]).
    pub horizons_ms: Vec<u32>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// The free roll-out measured by the quality measures lasts at least this long (seconds;
    /// default 20).
    pub quality_seconds: f64,
    /// The DTW band (default 10% of the held-out length).
    pub band: Band,
    /// Settings of the quality measures.
    pub quality: QualitySettings,
    /// Extra named column groups (data columns, all observed by the model).
    pub groups: Vec<ColumnGroup>,
    /// The root's columns in the data, if it has a root (ignored where the model does not
    /// observe them).
    pub root: Option<RootColumns>,
    /// The optimiser of the latent inference for held-out frames (default SCG, at most 100
    /// iterations per frame).
    pub inference: Optimizer,
    /// The rows of the table (default every [`Baseline`] of [`Baseline::ALL`], in table
    /// order).
    pub models: Vec<Baseline>,
    /// Primitives to compose on each fold's training frames (the `composed` row; default
    /// none).
    pub composition: Option<Composition>,
    /// The rotation channels of the data: each three data columns holding one joint's
    /// exponential map (`io_mocap::motion::rotation_columns` finds them by name), for the
    /// angle@h columns (default none; triples the model does not observe whole are skipped).
    pub rotations: Vec<[usize; 3]>,
}

/// The `composed` row's primitives: each fold composes them on its training frames
/// ([`Cgpdm::compose_on`], the columns found by name) and learns their couplings
/// ([`Composition::learn`], with the fit's optimiser, cap and rule). Their parts must
/// observe the columns of the evaluated configuration's parts, in the same order.
#[derive(Debug, Clone)]
pub struct Composition {
    /// The primitives, one per part of the configuration.
    pub primitives: Vec<crate::Primitive>,
    /// The name of every column of the data.
    pub names: Vec<String>,
    /// What the fit on the training frames learns: [`crate::Learn::LatentsAndCouplings`] (the
    /// couplings, gains and latents, the latents through the fit's back-constraint) or
    /// [`crate::Learn::CouplingsOnly`] (the couplings and gains, the latents as inferred).
    pub learn: crate::Learn,
}

impl EvalSettings {
    /// The default settings for data with `frame_time` seconds per frame.
    pub fn new(frame_time: f64) -> Self {
        Self {
            folds: FoldPlan::default(),
            horizon: None,
            horizons_ms: HORIZONS_MS.to_vec(),
            frame_time,
            quality_seconds: 20.0,
            band: Band::default(),
            quality: QualitySettings::default(),
            groups: Vec::new(),
            root: None,
            inference: Optimizer::Scg(ScgOptions {
                max_iterations: 100,
                ..ScgOptions::default()
            }),
            models: Baseline::ALL.to_vec(),
            composition: None,
            rotations: Vec::new(),
        }
    }

    /// The horizon in frames: the one set, or one second (at least 1 frame).
    pub fn horizon_frames(&self) -> usize {
        self.horizon
            .unwrap_or_else(|| (1.0 / self.frame_time).round().max(1.0) as usize)
    }

    fn check(&self) -> Result<(), EvalError> {
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return Err(EvalError::setting(
                "frame_time",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.frame_time
                ),
            ));
        }
        if self.horizon == Some(0) {
            return Err(EvalError::setting("horizon", "must be at least 1 frame"));
        }
        if !(self.quality_seconds.is_finite() && self.quality_seconds >= 0.0) {
            return Err(EvalError::setting(
                "quality_seconds",
                format!("must be finite and ≥ 0, got {}", self.quality_seconds),
            ));
        }
        if self.models.is_empty() {
            return Err(EvalError::setting("models", "no model to evaluate"));
        }
        self.quality.check()
    }
}

/// How a model's fit went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Optimiser iterations.
    pub iterations: usize,
    /// Why the optimiser stopped.
    pub stop: String,
    /// Negative log posterior at the end.
    pub final_objective: f64,
}

impl FitSummary {
    fn of(r: &FitReport) -> Self {
        Self {
            iterations: r.optim.iterations,
            stop: format!("{:?}", r.optim.stop),
            final_objective: r.final_value,
        }
    }
}

/// The scores of one model on one fold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelScore {
    /// The row name ([`Baseline::name`]).
    pub model: String,
    /// The held-out errors.
    pub errors: HeldOutErrors,
    /// The free roll-out's error at each horizon of [`EvalSettings::horizons_ms`].
    #[serde(default)]
    pub horizons: Vec<HorizonError>,
    /// The quality measures of the free roll-out.
    pub quality: Quality,
    /// Seconds spent fitting (the decoupled model reports its CGPDM's fit; 0 for
    /// `mean-pose`, `nearest-neighbour`, `zero-velocity` and `constant-velocity`, which have
    /// nothing to fit).
    pub fit_seconds: f64,
    /// The fit, for the models that are fitted.
    pub fit: Option<FitSummary>,
    /// Seconds spent on latent inference, errors and measures.
    pub eval_seconds: f64,
}

/// The scores of every model on one fold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoldScores {
    /// The fold.
    pub fold: Fold,
    /// One entry per model, in table order.
    pub models: Vec<ModelScore>,
}

/// A whole cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The horizon K (frames).
    pub horizon: usize,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Every fold's scores.
    pub folds: Vec<FoldScores>,
    /// Mean ± s.d. over the folds.
    pub summary: Summary,
}

/// What a cross-validation reports while it runs.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// A fold starts.
    Fold {
        /// The fold.
        fold: &'a Fold,
        /// Number of folds.
        of: usize,
    },
    /// A model starts (fitting, or scoring for the models without a fit).
    Model {
        /// The fold's index.
        fold: usize,
        /// The model.
        model: Baseline,
    },
    /// A model is scored.
    Scored {
        /// The fold's index.
        fold: usize,
        /// Its scores.
        score: &'a ModelScore,
    },
}

/// The folds of sequences of `lengths` frames for dynamics of order `order`, checked against
/// the settings (every held-out fold must hold order + horizon frames), before anything is
/// fitted.
///
/// # Errors
/// Invalid settings, [`folds::split`]'s errors, or a fold shorter than order + horizon
/// (naming it).
pub fn plan_folds(
    lengths: &[usize],
    order: usize,
    settings: &EvalSettings,
) -> Result<Vec<Fold>, EvalError> {
    settings.check()?;
    let folds = folds::split(lengths, settings.folds, order)?;
    let horizon = settings.horizon_frames();
    if let Some(f) = folds.iter().find(|f| f.frames.len() < order + horizon) {
        return Err(EvalError::setting(
            "horizon",
            format!(
                "{horizon} frames ahead needs held-out folds of at least order + horizon = {} frames; fold {} (frames {}..{} of sequence {}) has {}",
                order + horizon,
                f.index,
                f.frames.start,
                f.frames.end,
                f.sequence,
                f.frames.len()
            ),
        ));
    }
    Ok(folds)
}

/// Cross-validates the CGPDM of `config` and every baseline on `y` (frames × columns, stacked
/// from sequences of `lengths`), fitting with `fit` (see the module documentation).
///
/// # Errors
/// Invalid settings or folds ([`folds::split`]), a model that cannot be built or fitted on a
/// fold's training data, or a failure while scoring.
pub fn cross_validate(
    y: MatRef<'_, f64>,
    lengths: &[usize],
    config: &CgpdmConfig,
    fit: &FitOptions,
    settings: &EvalSettings,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Evaluation, EvalError> {
    settings.check()?;
    if lengths.iter().sum::<usize>() != y.nrows() {
        return Err(EvalError::input(
            "sequences",
            format!(
                "lengths {lengths:?} do not add up to the data's {} frames",
                y.nrows()
            ),
        ));
    }
    let folds = plan_folds(lengths, config.order, settings)?;
    let mut out = Vec::with_capacity(folds.len());
    for fold in folds.iter() {
        progress(Progress::Fold {
            fold,
            of: folds.len(),
        });
        let train = fold.training_data(y);
        let held_out = fold.held_out_data(y);
        let models = evaluate_fold(
            fold.index,
            train.as_ref(),
            &fold.training_lengths(),
            held_out.as_ref(),
            config,
            fit,
            settings,
            progress,
        )?;
        out.push(FoldScores {
            fold: fold.clone(),
            models,
        });
    }
    let summary = Summary::new(&out, settings.horizon_frames());
    Ok(Evaluation {
        horizon: settings.horizon_frames(),
        frame_time: settings.frame_time,
        folds: out,
        summary,
    })
}

/// Scores every model of `settings.models` on one fold: trained on `train` (frames × the data's
/// columns, sequences of `train_lengths`), scored on `held_out` (frames × the same columns).
/// The held-out rows are never passed to a fit.
///
/// # Errors
/// As [`cross_validate`].
#[allow(clippy::too_many_arguments)]
pub fn evaluate_fold(
    fold: usize,
    train: MatRef<'_, f64>,
    train_lengths: &[usize],
    held_out: MatRef<'_, f64>,
    config: &CgpdmConfig,
    fit: &FitOptions,
    settings: &EvalSettings,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Vec<ModelScore>, EvalError> {
    settings.check()?;
    let columns = model_columns(config);
    if let Some(&c) = columns.iter().find(|&&c| c >= train.ncols()) {
        return Err(EvalError::input(
            "model columns",
            format!("column {c} out of range ({} columns)", train.ncols()),
        ));
    }
    if held_out.ncols() != train.ncols() {
        return Err(EvalError::input(
            "held-out data",
            format!(
                "{} columns, the training data has {}",
                held_out.ncols(),
                train.ncols()
            ),
        ));
    }
    let pick =
        |x: MatRef<'_, f64>| Mat::from_fn(x.nrows(), columns.len(), |i, k| x[(i, columns[k])]);
    let train_c = pick(train);
    let target = pick(held_out);
    let position = |c: usize| columns.iter().position(|&j| j == c);
    let mut parts = Vec::with_capacity(config.parts.len());
    let mut at = 0;
    for p in &config.parts {
        parts.push(ColumnGroup::new(
            p.name.clone(),
            (at..at + p.columns.len()).collect(),
        ));
        at += p.columns.len();
    }
    let groups = settings
        .groups
        .iter()
        .map(|g| {
            let cols = g
                .columns
                .iter()
                .map(|&c| {
                    position(c).ok_or_else(|| {
                        EvalError::input(
                            format!("column group `{}`", g.name),
                            format!("data column {c} is observed by no part"),
                        )
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(ColumnGroup::new(g.name.clone(), cols))
        })
        .collect::<Result<Vec<_>, EvalError>>()?;
    let rotations: Vec<[usize; 3]> = settings
        .rotations
        .iter()
        .filter_map(|r| Some([position(r[0])?, position(r[1])?, position(r[2])?]))
        .collect();
    let root = settings.root.and_then(|r| {
        Some(RootColumns {
            height: position(r.height)?,
            heading_rate: position(r.heading_rate)?,
        })
    });
    let reference = QualityReference::new(
        train_c.as_ref(),
        train_lengths,
        &parts,
        &groups,
        root,
        settings.frame_time,
        settings.quality,
    )?;
    let order = config.order;
    let horizon = settings.horizon_frames();
    let t_len = held_out.nrows();
    let frames = t_len.max((settings.quality_seconds / settings.frame_time).round() as usize);
    let score = |name: Baseline,
                 f: &dyn Forecaster,
                 started: Instant,
                 fit_seconds: f64,
                 fit: Option<FitSummary>|
     -> Result<ModelScore, EvalError> {
        let rollout = f.rollout(frames)?;
        let errors = held_out_errors(
            f,
            target.as_ref(),
            order,
            horizon,
            settings.band,
            rollout.as_ref(),
        )?;
        let horizons = horizon_errors_with_rotations(
            target.as_ref(),
            order,
            rollout.as_ref(),
            settings.frame_time,
            &settings.horizons_ms,
            &rotations,
        )?;
        let quality = reference.measure(rollout.as_ref())?;
        Ok(ModelScore {
            model: name.name().to_string(),
            errors,
            horizons,
            quality,
            fit_seconds,
            fit,
            eval_seconds: started.elapsed().as_secs_f64(),
        })
    };
    let fit_model =
        |name: Baseline, config: CgpdmConfig| -> Result<(Cgpdm, FitReport, f64), EvalError> {
            let err = EvalError::model(name.name());
            let started = Instant::now();
            let mut model = Cgpdm::with_sequences(train, train_lengths, config).map_err(&err)?;
            let report = model.fit(fit).map_err(&err)?;
            Ok((model, report, started.elapsed().as_secs_f64()))
        };
    // A fitted model's row: its forecaster (latents inferred for the held-out frames) scored.
    let score_model = |name: Baseline,
                       model: &Cgpdm,
                       fit_seconds: f64,
                       fit: FitSummary|
     -> Result<ModelScore, EvalError> {
        let started = Instant::now();
        let f = ModelForecaster::new(model, held_out, &settings.inference)
            .map_err(EvalError::model(name.name()))?;
        score(name, &f, started, fit_seconds, Some(fit))
    };
    let want = |b: Baseline| settings.models.contains(&b);
    let mut scores = Vec::new();
    let push =
        |s: ModelScore, scores: &mut Vec<ModelScore>, progress: &mut dyn FnMut(Progress<'_>)| {
            progress(Progress::Scored { fold, score: &s });
            scores.push(s);
        };
    if want(Baseline::Cgpdm) || want(Baseline::CgpdmDecoupled) {
        progress(Progress::Model {
            fold,
            model: Baseline::Cgpdm,
        });
        let (model, report, seconds) = fit_model(Baseline::Cgpdm, config.clone())?;
        let started = Instant::now();
        let forecaster = ModelForecaster::new(&model, held_out, &settings.inference)
            .map_err(EvalError::model("cgpdm"))?;
        let inference_seconds = started.elapsed().as_secs_f64();
        let summary = FitSummary::of(&report);
        if want(Baseline::Cgpdm) {
            let s = score(
                Baseline::Cgpdm,
                &forecaster,
                started,
                seconds,
                Some(summary.clone()),
            )?;
            push(s, &mut scores, progress);
        }
        if want(Baseline::CgpdmDecoupled) {
            progress(Progress::Model {
                fold,
                model: Baseline::CgpdmDecoupled,
            });
            let started = Instant::now();
            let mut decoupled = model.clone();
            decoupled
                .apply_preset(CouplingPreset::Decoupled)
                .map_err(EvalError::model("cgpdm-decoupled"))?;
            // Same observation GPs, so the same inferred latents.
            let f = forecaster.with_model(&decoupled);
            let mut s = score(
                Baseline::CgpdmDecoupled,
                &f,
                started,
                seconds,
                Some(summary),
            )?;
            s.eval_seconds += inference_seconds;
            push(s, &mut scores, progress);
        }
    }
    if want(Baseline::CgpdmSeparate) || want(Baseline::CgpdmCouplingsOnly) {
        progress(Progress::Model {
            fold,
            model: Baseline::CgpdmSeparate,
        });
        let separate_fit = fit.clone().with_mode(crate::TrainingMode::Separate);
        let err = EvalError::model(Baseline::CgpdmSeparate.name());
        let started = Instant::now();
        let mut model =
            Cgpdm::with_sequences(train, train_lengths, config.clone()).map_err(&err)?;
        let report = model.fit(&separate_fit).map_err(&err)?;
        let seconds = started.elapsed().as_secs_f64();
        if want(Baseline::CgpdmSeparate) {
            let s = score_model(
                Baseline::CgpdmSeparate,
                &model,
                seconds,
                FitSummary::of(&report),
            )?;
            push(s, &mut scores, progress);
        }
        if want(Baseline::CgpdmCouplingsOnly) {
            progress(Progress::Model {
                fold,
                model: Baseline::CgpdmCouplingsOnly,
            });
            // The couplings-only mode's second stage on the separate fit: the same model as
            // a fit with TrainingMode::CouplingsOnly, without fitting the parts twice.
            let err = EvalError::model(Baseline::CgpdmCouplingsOnly.name());
            let stage_started = Instant::now();
            let separate_report = report;
            let report = model.fit_couplings(fit).map_err(&err)?;
            let seconds = seconds + stage_started.elapsed().as_secs_f64();
            let mut summary = FitSummary::of(&report);
            summary.iterations += separate_report.optim.iterations;
            let s = score_model(Baseline::CgpdmCouplingsOnly, &model, seconds, summary)?;
            push(s, &mut scores, progress);
        }
    }
    if want(Baseline::Gpdm) {
        progress(Progress::Model {
            fold,
            model: Baseline::Gpdm,
        });
        let (model, report, seconds) = fit_model(Baseline::Gpdm, gpdm_config(config))?;
        let s = score_model(Baseline::Gpdm, &model, seconds, FitSummary::of(&report))?;
        push(s, &mut scores, progress);
    }
    if want(Baseline::MeanPose) {
        progress(Progress::Model {
            fold,
            model: Baseline::MeanPose,
        });
        let started = Instant::now();
        let f = MeanPose::new(train_c.as_ref());
        let s = score(Baseline::MeanPose, &f, started, 0.0, None)?;
        push(s, &mut scores, progress);
    }
    if want(Baseline::NearestNeighbour) {
        progress(Progress::Model {
            fold,
            model: Baseline::NearestNeighbour,
        });
        let started = Instant::now();
        let f = NearestNeighbour::new(
            train_c.as_ref(),
            train_lengths,
            target.as_ref(),
            order,
            horizon,
        )?;
        let s = score(Baseline::NearestNeighbour, &f, started, 0.0, None)?;
        push(s, &mut scores, progress);
    }
    for (name, velocity) in [
        (Baseline::ZeroVelocity, false),
        (Baseline::ConstantVelocity, true),
    ] {
        if !want(name) {
            continue;
        }
        progress(Progress::Model { fold, model: name });
        let started = Instant::now();
        let f = if velocity {
            Extrapolation::constant_velocity(target.as_ref(), order)?
        } else {
            Extrapolation::zero_velocity(target.as_ref(), order)?
        };
        let s = score(name, &f, started, 0.0, None)?;
        push(s, &mut scores, progress);
    }
    if want(Baseline::Dmp) {
        progress(Progress::Model {
            fold,
            model: Baseline::Dmp,
        });
        let fit_started = Instant::now();
        let f = Dmp::fit(train_c.as_ref(), train_lengths, target.as_ref(), order)?;
        let fit_seconds = fit_started.elapsed().as_secs_f64();
        let s = score(Baseline::Dmp, &f, Instant::now(), fit_seconds, None)?;
        push(s, &mut scores, progress);
    }
    if let Some(c) = &settings.composition {
        progress(Progress::Model {
            fold,
            model: Baseline::Composed,
        });
        let err = EvalError::model(Baseline::Composed.name());
        let started = Instant::now();
        let clip = crate::Clip {
            frames: train,
            sequence_lengths: train_lengths,
            names: &c.names,
        };
        let mut model =
            Cgpdm::compose_on(&c.primitives, clip, &settings.inference).map_err(&err)?;
        let same = model.n_parts() == config.parts.len()
            && model
                .parts()
                .iter()
                .zip(&config.parts)
                .all(|(p, spec)| p.columns() == spec.columns.as_slice());
        if !same {
            return Err(EvalError::input(
                "composition",
                "the primitives' parts do not observe the columns of the configuration's parts, \
                 in the same order"
                    .to_string(),
            ));
        }
        let options = FitOptions {
            learn: c.learn,
            back_constraint: fit.back_constraint.filter(|_| c.learn.learns_latents()),
            anneal: Vec::new(),
            mode: crate::TrainingMode::Joint,
            ..fit.clone()
        };
        let report = model.fit(&options).map_err(&err)?;
        let seconds = started.elapsed().as_secs_f64();
        let s = score_model(Baseline::Composed, &model, seconds, FitSummary::of(&report))?;
        push(s, &mut scores, progress);
    }
    // Table order, whatever order the settings list them in.
    scores.sort_by_key(|s| Baseline::TABLE.iter().position(|b| b.name() == s.model));
    Ok(scores)
}
