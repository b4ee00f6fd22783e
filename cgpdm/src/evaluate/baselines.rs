//! The models every evaluation reports on the same folds, and their forecasters.
//!
//! - `cgpdm`: the model as learned;
//! - `cgpdm-decoupled`: the same fit with every off-diagonal expert cut
//!   ([`CouplingPreset::Decoupled`](crate::CouplingPreset::Decoupled), no refit);
//! - `gpdm`: one monolithic GPDM over all the parts' columns with latent dimension Σ_m q_m — a
//!   one-part CGPDM ([`gpdm_config`]; with one part eqn. 9 is a GPDM whose dynamics kernel has
//!   a white term), fitted the same way, so it runs through the same inference and roll-out;
//! - `mean-pose`: the training mean, held constant;
//! - `nearest-neighbour`: from the held-out start, the training window of p consecutive frames
//!   (within one sequence) nearest to the held-out frames in data space (sum of squared
//!   differences), then the training frames that follow it; at the end of a training sequence
//!   the last p frames replayed are matched again, to the nearest window that is followed by at
//!   least `min_run` frames of its sequence (the evaluation uses the horizon K: one second by
//!   default), so that the replay jumps back to a similar pose instead of sticking to the
//!   window just before the end; if no window has that many successors, any window with a
//!   successor. Ties go to the earliest window;
//! - `zero-velocity`: the last conditioning frame held for every future frame (Martinez, Black &
//!   Romero, CVPR 2017): ŷ_{t+k−1} = y_{t−1} for the k-th frame ahead from the held-out frames
//!   before t, and the roll-out holds y_{p−1};
//! - `constant-velocity`: the last conditioning frame moved on by its last velocity,
//!   ŷ_{t+k−1} = y_{t−1} + k (y_{t−1} − y_{t−2}) (the roll-out from y_{p−2}, y_{p−1});
//! - `dmp`: a rhythmic dynamic movement primitive per channel, fitted on the training frames
//!   (Ijspeert et al. 2013; [`super::dmp`]), integrated from the last conditioning frames.
//!
//! Every forecaster sees of the held-out sequence what the models see: the p frames before the
//! first predicted one (for the models, the latent points inferred for them). So with order
//! p = 1 there is no previous frame and `constant-velocity` has no velocity: it is then
//! `zero-velocity`.

use faer::{Mat, MatRef};
use gp_optim::Optimizer;
use serde::{Deserialize, Serialize};

use super::EvalError;
use super::heldout::Forecaster;
use crate::{Cgpdm, CgpdmConfig, DynamicsKernels, InitialState, PartSpec, Rollout};

/// One row of every evaluation table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Baseline {
    /// The model as learned.
    Cgpdm,
    /// The same fit, all off-diagonal experts cut.
    CgpdmDecoupled,
    /// The CGPDM of [`crate::TrainingMode::Separate`]: each part's own GPDM, cross experts
    /// cut.
    CgpdmSeparate,
    /// The CGPDM of [`crate::TrainingMode::CouplingsOnly`]: the separate fit, then only the
    /// couplings and gains learned (its fit time is the separate fit's and the couplings stage's).
    CgpdmCouplingsOnly,
    /// One monolithic GPDM over all columns.
    Gpdm,
    /// The training mean, held constant.
    MeanPose,
    /// Nearest-neighbour replay of the training frames.
    NearestNeighbour,
    /// The last conditioning frame, held.
    ZeroVelocity,
    /// The last conditioning frame moved on by its last velocity.
    ConstantVelocity,
    /// A rhythmic dynamic movement primitive per channel.
    Dmp,
    /// Primitives learned elsewhere, composed on the fold's training frames with their
    /// couplings learned ([`crate::compose`]); a row only where
    /// [`super::EvalSettings::composition`] gives the primitives.
    Composed,
}

impl Baseline {
    /// Every row, in table order.
    pub const ALL: [Baseline; 10] = [
        Baseline::Cgpdm,
        Baseline::CgpdmDecoupled,
        Baseline::CgpdmSeparate,
        Baseline::CgpdmCouplingsOnly,
        Baseline::Gpdm,
        Baseline::MeanPose,
        Baseline::NearestNeighbour,
        Baseline::ZeroVelocity,
        Baseline::ConstantVelocity,
        Baseline::Dmp,
    ];

    /// The row's name in tables and CSV files.
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Cgpdm => "cgpdm",
            Baseline::CgpdmDecoupled => "cgpdm-decoupled",
            Baseline::CgpdmSeparate => "cgpdm-separate",
            Baseline::CgpdmCouplingsOnly => "cgpdm-couplings-only",
            Baseline::Gpdm => "gpdm",
            Baseline::MeanPose => "mean-pose",
            Baseline::NearestNeighbour => "nearest-neighbour",
            Baseline::ZeroVelocity => "zero-velocity",
            Baseline::ConstantVelocity => "constant-velocity",
            Baseline::Dmp => "dmp",
            Baseline::Composed => "composed",
        }
    }

    /// The row named `name`.
    pub fn from_name(name: &str) -> Option<Baseline> {
        Baseline::TABLE.into_iter().find(|b| b.name() == name)
    }

    /// Every row a table can have, in table order: [`Baseline::ALL`] with
    /// [`Baseline::Composed`] after the CGPDM's rows.
    pub const TABLE: [Baseline; 11] = [
        Baseline::Cgpdm,
        Baseline::CgpdmDecoupled,
        Baseline::CgpdmSeparate,
        Baseline::CgpdmCouplingsOnly,
        Baseline::Composed,
        Baseline::Gpdm,
        Baseline::MeanPose,
        Baseline::NearestNeighbour,
        Baseline::ZeroVelocity,
        Baseline::ConstantVelocity,
        Baseline::Dmp,
    ];
}

/// The data columns the model observes, in part order (the columns of every forecast).
pub fn model_columns(config: &CgpdmConfig) -> Vec<usize> {
    config
        .parts
        .iter()
        .flat_map(|p| p.columns.iter().copied())
        .collect()
}

/// The settings of the `gpdm` baseline: one part `all` observing every part's columns (in part
/// order) with latent dimension Σ_m q_m, the same order, priors, dynamics weight and initial
/// coupling (σ² of the white term); the observation kernel of the parts if they all give the
/// same one and it reads inputs of any width, else the default; the dynamics kernel of the
/// config if it is one for every pair (else the first pair's, `PerPair`); scales learned if any
/// part learns them; the same dense or sparse terms.
pub fn gpdm_config(config: &CgpdmConfig) -> CgpdmConfig {
    let latent: usize = config.parts.iter().map(|p| p.latent_dim).sum();
    let mut part = PartSpec::new("all", model_columns(config), latent);
    let first = config
        .parts
        .first()
        .and_then(|p| p.observation_kernel.clone());
    if let Some(k) = first {
        use gp_kernels::Kernel;
        let same = config
            .parts
            .iter()
            .all(|p| p.observation_kernel.as_ref() == Some(&k));
        if same && k.input_dim().is_none() {
            part.observation_kernel = Some(k);
        }
    }
    part.scales = config.parts.iter().any(|p| p.scales);
    let dynamics_kernels = match &config.dynamics_kernels {
        DynamicsKernels::PerPair(rows) => rows
            .first()
            .and_then(|r| r.first())
            .map_or(DynamicsKernels::Default, |k| {
                DynamicsKernels::Same(k.clone())
            }),
        other => other.clone(),
    };
    CgpdmConfig {
        parts: vec![part],
        order: config.order,
        dynamics_kernels,
        initial_coupling: config.initial_coupling,
        priors: config.priors,
        dynamics_weight: config.dynamics_weight,
        sparsity: config.sparsity,
        dynamics_gain: config.dynamics_gain,
    }
}

/// A fitted model (any number of parts) forecasting from latent points inferred for the
/// held-out frames; its forecasts have the parts' columns in part order.
#[derive(Debug)]
pub struct ModelForecaster<'a> {
    model: &'a Cgpdm,
    latents: Vec<Mat<f64>>,
}

impl<'a> ModelForecaster<'a> {
    /// Infers the latent points of every held-out frame (`held_out`: frames × the training
    /// data's columns) with `inference` ([`Cgpdm::infer_latents`]).
    ///
    /// # Errors
    /// An inference failure.
    pub fn new(
        model: &'a Cgpdm,
        held_out: MatRef<'_, f64>,
        inference: &Optimizer,
    ) -> Result<Self, crate::CgpdmError> {
        let latents = model.infer_latents(held_out, inference)?;
        Ok(Self { model, latents })
    }

    /// The same model with the latent points of another (for example the decoupled copy of
    /// the model whose latents were inferred: the observation GPs are the same).
    pub fn with_model<'b>(&self, model: &'b Cgpdm) -> ModelForecaster<'b> {
        ModelForecaster {
            model,
            latents: self.latents.clone(),
        }
    }

    /// The inferred latent points of every part (T × q_m).
    pub fn latents(&self) -> &[Mat<f64>] {
        &self.latents
    }

    fn start(&self, t: usize) -> Vec<InitialState> {
        let p = self.model.order();
        self.latents
            .iter()
            .map(|x| InitialState::Latent(x.subrows(t - p, p).to_owned()))
            .collect()
    }

    /// The observations of rows `from..` of a roll-out, parts side by side.
    fn observations(r: &Rollout, from: usize) -> Mat<f64> {
        let rows = r.n_frames() - from;
        let width: usize = r.observations.iter().map(Mat::ncols).sum();
        let mut out = Mat::zeros(rows, width);
        let mut at = 0;
        for o in &r.observations {
            out.as_mut()
                .submatrix_mut(0, at, rows, o.ncols())
                .copy_from(o.as_ref().subrows(from, rows));
            at += o.ncols();
        }
        out
    }
}

impl Forecaster for ModelForecaster<'_> {
    fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
        let p = self.model.order();
        let r = self
            .model
            .rollout_mean(&self.start(t), p + k)
            .map_err(|source| EvalError::Model {
                model: "forecast".into(),
                source: Box::new(source),
            })?;
        Ok(Self::observations(&r, p))
    }

    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
        let r = self
            .model
            .rollout_mean(&self.start(self.model.order()), frames)
            .map_err(|source| EvalError::Model {
                model: "roll-out".into(),
                source: Box::new(source),
            })?;
        Ok(Self::observations(&r, 0))
    }
}

/// The training mean, held constant.
#[derive(Debug, Clone)]
pub struct MeanPose {
    mean: Vec<f64>,
}

impl MeanPose {
    /// The column means of `training` (frames × C).
    pub fn new(training: MatRef<'_, f64>) -> Self {
        let n = training.nrows().max(1) as f64;
        let mean = (0..training.ncols())
            .map(|j| (0..training.nrows()).map(|i| training[(i, j)]).sum::<f64>() / n)
            .collect();
        Self { mean }
    }

    fn frames(&self, k: usize) -> Mat<f64> {
        Mat::from_fn(k, self.mean.len(), |_, j| self.mean[j])
    }
}

impl Forecaster for MeanPose {
    fn ahead(&self, _t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
        Ok(self.frames(k))
    }

    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
        Ok(self.frames(frames))
    }
}

/// Nearest-neighbour replay of the training frames (see the module documentation).
#[derive(Debug, Clone)]
pub struct NearestNeighbour<'a> {
    training: MatRef<'a, f64>,
    target: MatRef<'a, f64>,
    order: usize,
    /// Last rows j of the windows that may be matched (window j−p+1..=j inside one sequence,
    /// j + 1 in it too), in order.
    candidates: Vec<usize>,
    /// The candidates followed by at least `min_run` frames (for matches at a sequence end).
    long_runs: Vec<usize>,
    /// One past the last row of the sequence of each training row.
    sequence_end: Vec<usize>,
}

impl<'a> NearestNeighbour<'a> {
    /// Replays `training` (frames × C, sequences of `lengths`) for the held-out `target`
    /// (frames × C) with windows of `order` frames, jumping at a sequence end to a window
    /// followed by at least `min_run` frames (see the module documentation).
    ///
    /// # Errors
    /// Lengths that do not add up, an order of 0, columns that differ, or no training window
    /// with a successor.
    pub fn new(
        training: MatRef<'a, f64>,
        lengths: &[usize],
        target: MatRef<'a, f64>,
        order: usize,
        min_run: usize,
    ) -> Result<Self, EvalError> {
        if lengths.iter().sum::<usize>() != training.nrows() {
            return Err(EvalError::input(
                "nearest-neighbour",
                format!(
                    "sequence lengths {lengths:?} do not split {} training frames",
                    training.nrows()
                ),
            ));
        }
        if order == 0 || training.ncols() != target.ncols() {
            return Err(EvalError::input(
                "nearest-neighbour",
                format!(
                    "order {order}, {} training and {} held-out columns",
                    training.ncols(),
                    target.ncols()
                ),
            ));
        }
        let mut candidates = Vec::new();
        let mut sequence_end = Vec::with_capacity(training.nrows());
        let mut start = 0;
        for &len in lengths {
            sequence_end.extend(std::iter::repeat_n(start + len, len));
            if len > order {
                candidates.extend(start + order - 1..start + len - 1);
            }
            start += len;
        }
        if candidates.is_empty() {
            return Err(EvalError::input(
                "nearest-neighbour",
                format!("no training sequence has more than {order} frames"),
            ));
        }
        let mut long_runs: Vec<usize> = candidates
            .iter()
            .copied()
            .filter(|&j| j + min_run < sequence_end[j])
            .collect();
        if long_runs.is_empty() {
            long_runs.clone_from(&candidates);
        }
        Ok(Self {
            training,
            target,
            order,
            candidates,
            long_runs,
            sequence_end,
        })
    }

    /// The window among `candidates` nearest to `window` (order × C).
    fn nearest(&self, window: MatRef<'_, f64>, candidates: &[usize]) -> usize {
        let (p, c) = (self.order, self.training.ncols());
        let mut best = (f64::INFINITY, candidates[0]);
        for &j in candidates {
            let mut d = 0.0;
            for i in 0..p {
                let row = j + 1 - p + i;
                for col in 0..c {
                    d += (window[(i, col)] - self.training[(row, col)]).powi(2);
                }
            }
            if d < best.0 {
                best = (d, j);
            }
        }
        best.1
    }

    /// `k` frames replayed after the held-out frames `past` (order × C).
    fn replay(&self, past: MatRef<'_, f64>, k: usize) -> Mat<f64> {
        let (p, c) = (self.order, self.training.ncols());
        let mut out = Mat::zeros(k, c);
        let mut j = self.nearest(past, &self.candidates);
        for filled in 0..k {
            j += 1;
            for col in 0..c {
                out[(filled, col)] = self.training[(j, col)];
            }
            if j + 1 == self.sequence_end[j] && filled + 1 < k {
                // The last p frames so far (from the past where fewer were replayed).
                let window = Mat::from_fn(p, c, |i, col| {
                    let back = p - i; // 1 = the frame just replayed
                    if back <= filled + 1 {
                        out[(filled + 1 - back, col)]
                    } else {
                        past[(p - (back - filled - 1), col)]
                    }
                });
                j = self.nearest(window.as_ref(), &self.long_runs);
            }
        }
        out
    }
}

impl Forecaster for NearestNeighbour<'_> {
    fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
        let p = self.order;
        Ok(self.replay(self.target.subrows(t - p, p), k))
    }

    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
        Ok(rollout_from_start(
            self.target,
            self.order,
            frames,
            |t, k| self.replay(self.target.subrows(t - self.order, self.order), k),
        ))
    }
}

/// The last conditioning frame extrapolated: held (`zero-velocity`) or moved on by its last
/// velocity (`constant-velocity`); see the module documentation.
#[derive(Debug, Clone)]
pub struct Extrapolation<'a> {
    target: MatRef<'a, f64>,
    order: usize,
    velocity: bool,
}

impl<'a> Extrapolation<'a> {
    /// `zero-velocity` for the held-out `target` (frames × C) and dynamics of order `order`.
    ///
    /// # Errors
    /// An order of 0 or a held-out sequence shorter than it.
    pub fn zero_velocity(target: MatRef<'a, f64>, order: usize) -> Result<Self, EvalError> {
        Self::new(target, order, false)
    }

    /// `constant-velocity` for the held-out `target` (frames × C) and dynamics of order `order`
    /// (with order 1, `zero-velocity`).
    ///
    /// # Errors
    /// An order of 0 or a held-out sequence shorter than it.
    pub fn constant_velocity(target: MatRef<'a, f64>, order: usize) -> Result<Self, EvalError> {
        Self::new(target, order, true)
    }

    fn new(target: MatRef<'a, f64>, order: usize, velocity: bool) -> Result<Self, EvalError> {
        let name = if velocity {
            "constant-velocity"
        } else {
            "zero-velocity"
        };
        if order == 0 || target.nrows() < order {
            return Err(EvalError::input(
                name,
                format!(
                    "order {order} for a held-out sequence of {} frames",
                    target.nrows()
                ),
            ));
        }
        Ok(Self {
            target,
            order,
            velocity,
        })
    }

    /// `k` frames after the held-out frames before `t` (order ≤ t ≤ T).
    fn extrapolate(&self, t: usize, k: usize) -> Mat<f64> {
        let last = self.target.row(t - 1);
        let moving = self.velocity && self.order >= 2;
        Mat::from_fn(k, self.target.ncols(), |i, j| {
            if moving {
                let v = last[j] - self.target[(t - 2, j)];
                last[j] + (i + 1) as f64 * v
            } else {
                last[j]
            }
        })
    }
}

impl Forecaster for Extrapolation<'_> {
    fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
        check_forecast_start(t, self.order, self.target.nrows())?;
        Ok(self.extrapolate(t, k))
    }

    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
        Ok(rollout_from_start(
            self.target,
            self.order,
            frames,
            |t, k| self.extrapolate(t, k),
        ))
    }
}

/// The start `t` of a forecast from the held-out frames before it: order ≤ t ≤ T (`rows`).
pub(super) fn check_forecast_start(t: usize, order: usize, rows: usize) -> Result<(), EvalError> {
    if t < order || t > rows {
        return Err(EvalError::input(
            "forecast",
            format!("start {t} outside {order}..={rows} of the held-out sequence"),
        ));
    }
    Ok(())
}

/// A free roll-out of `frames` frames of a forecaster that continues the held-out sequence:
/// its first `order` frames copied from `target`, the rest `ahead(order, frames − order)`.
pub(super) fn rollout_from_start(
    target: MatRef<'_, f64>,
    order: usize,
    frames: usize,
    ahead: impl FnOnce(usize, usize) -> Mat<f64>,
) -> Mat<f64> {
    let p = order.min(frames);
    let mut out = Mat::zeros(frames, target.ncols());
    out.as_mut()
        .subrows_mut(0, p)
        .copy_from(target.subrows(0, p));
    if frames > p {
        let rest = ahead(order, frames - p);
        out.as_mut()
            .subrows_mut(p, frames - p)
            .copy_from(rest.as_ref());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::dtw::Band;
    use crate::evaluate::heldout::{held_out_errors, horizon_errors};

    fn walk(n: usize, phase: f64) -> Mat<f64> {
        Mat::from_fn(n, 3, |t, j| ((t as f64) * 0.35 + phase + j as f64).sin())
    }

    #[test]
    fn nearest_neighbour_on_a_training_sequence_has_no_error() {
        for order in [1, 2] {
            let a = walk(30, 0.0);
            let b = walk(25, 1.3);
            let train = Mat::from_fn(
                55,
                3,
                |i, j| if i < 30 { a[(i, j)] } else { b[(i - 30, j)] },
            );
            let nn =
                NearestNeighbour::new(train.as_ref(), &[30, 25], b.as_ref(), order, 5).unwrap();
            let roll = nn.rollout(25).unwrap();
            let e =
                held_out_errors(&nn, b.as_ref(), order, 5, Band::default(), roll.as_ref()).unwrap();
            for v in [e.step1, e.step_k, e.rollout, e.dtw] {
                assert!(v.mse < 1e-20, "order {order}: {e:?}");
            }
        }
    }

    #[test]
    fn nearest_neighbour_wraps_at_a_sequence_end() {
        // One training sequence: a ramp 0..10 in one column. Replaying from frame 7 reaches the
        // end after 2 frames, then matches the last frames (8, 9) again to the nearest window
        // followed by at least 3 frames, (5, 6), and replays 7, 8, 9 again, and so on.
        let train = Mat::from_fn(10, 1, |i, _| i as f64);
        let target = Mat::from_fn(4, 1, |i, _| 6.0 + i as f64);
        let nn = NearestNeighbour::new(train.as_ref(), &[10], target.as_ref(), 2, 3).unwrap();
        let roll = nn.rollout(8).unwrap();
        let got: Vec<f64> = (0..8).map(|i| roll[(i, 0)]).collect();
        assert_eq!(got, vec![6.0, 7.0, 8.0, 9.0, 7.0, 8.0, 9.0, 7.0]);
        let ahead = nn.ahead(3, 3).unwrap();
        assert_eq!(
            (ahead[(0, 0)], ahead[(1, 0)], ahead[(2, 0)]),
            (9.0, 7.0, 8.0)
        );
        // Without a window followed by 20 frames, any window with a successor: (7, 8).
        let nn = NearestNeighbour::new(train.as_ref(), &[10], target.as_ref(), 2, 20).unwrap();
        let roll = nn.rollout(6).unwrap();
        assert_eq!(roll[(5, 0)], 9.0);
        assert!(NearestNeighbour::new(train.as_ref(), &[10], target.as_ref(), 0, 1).is_err());
        assert!(NearestNeighbour::new(train.as_ref(), &[9], target.as_ref(), 1, 1).is_err());
        assert!(NearestNeighbour::new(train.as_ref(), &[5, 5], target.as_ref(), 5, 1).is_err());
    }

    #[test]
    fn zero_velocity_on_a_constant_sequence_has_no_error() {
        // A constant held-out sequence: the held frame is every frame, no error at any horizon.
        let y = Mat::from_fn(20, 3, |_, j| match j {
            0 => 1.5,
            1 => -2.0,
            _ => 0.0,
        });
        for order in [1, 2, 3] {
            let zv = Extrapolation::zero_velocity(y.as_ref(), order).unwrap();
            let roll = zv.rollout(40).unwrap();
            for i in 0..40 {
                for j in 0..3 {
                    assert_eq!(roll[(i, j)], y[(0, j)]);
                }
            }
            for t in order..=20 {
                let ahead = zv.ahead(t, 5).unwrap();
                assert_eq!(ahead.nrows(), 5);
                for i in 0..5 {
                    for j in 0..3 {
                        assert_eq!(ahead[(i, j)], y[(t - 1, j)]);
                    }
                }
            }
            let e =
                horizon_errors(y.as_ref(), order, roll.as_ref(), 0.1, &[100, 500, 1000]).unwrap();
            assert!(e.iter().all(|h| h.rmse == Some(0.0)), "{e:?}");
        }
        // With some variance (a step after the start), every held-out error of the held frames
        // is that of the step alone.
        let mut y = y;
        for t in 10..20 {
            y[(t, 2)] = 1.0;
        }
        let zv = Extrapolation::zero_velocity(y.as_ref(), 2).unwrap();
        let roll = zv.rollout(20).unwrap();
        let e = held_out_errors(&zv, y.as_ref(), 2, 3, Band::Frames(0), roll.as_ref()).unwrap();
        // 16 starts t = 2..=17; 1-step: only t = 10 misses (by 1, one of 3 columns); 3-step:
        // t = 8, 9, 10; the roll-out holds 0 and misses every frame from 10 on.
        assert!((e.step1.mse - 1.0 / (16.0 * 3.0)).abs() < 1e-15, "{e:?}");
        assert!((e.step_k.mse - 3.0 / (16.0 * 3.0)).abs() < 1e-15, "{e:?}");
        assert!(Extrapolation::zero_velocity(y.as_ref(), 0).is_err());
        assert!(Extrapolation::constant_velocity(y.subrows(0, 1), 2).is_err());
        assert!(zv.ahead(1, 2).is_err());
    }

    #[test]
    fn constant_velocity_follows_a_ramp_and_zero_velocity_falls_behind() {
        // y_t = a + b t per column: constant velocity predicts it exactly; zero velocity is
        // off by k b at the k-th frame ahead, its RMSE over the columns k √(mean b²).
        let (a, b) = ([0.5, -1.0, 2.0], [0.3, -0.7, 1.1]);
        let y = Mat::from_fn(40, 3, |t, j| a[j] + b[j] * t as f64);
        let rms_b = (b.iter().map(|v| v * v).sum::<f64>() / 3.0).sqrt();
        let order = 2;
        let cv = Extrapolation::constant_velocity(y.as_ref(), order).unwrap();
        let zv = Extrapolation::zero_velocity(y.as_ref(), order).unwrap();
        for t in order..=35 {
            let (c, z) = (cv.ahead(t, 5).unwrap(), zv.ahead(t, 5).unwrap());
            for i in 0..5 {
                for j in 0..3 {
                    assert!((c[(i, j)] - y[(t + i, j)]).abs() < 1e-12);
                    let k = (i + 1) as f64;
                    assert!((y[(t + i, j)] - z[(i, j)] - k * b[j]).abs() < 1e-12);
                }
            }
        }
        let roll_c = cv.rollout(60).unwrap();
        let roll_z = zv.rollout(60).unwrap();
        for i in 0..60 {
            for j in 0..3 {
                let truth = a[j] + b[j] * i as f64;
                assert!((roll_c[(i, j)] - truth).abs() < 1e-12, "row {i}");
            }
        }
        let ms: Vec<u32> = (1..=10).map(|k| 100 * k).collect();
        let ec = horizon_errors(y.as_ref(), order, roll_c.as_ref(), 0.1, &ms).unwrap();
        let ez = horizon_errors(y.as_ref(), order, roll_z.as_ref(), 0.1, &ms).unwrap();
        for (k, (c, z)) in (1..=10).zip(ec.iter().zip(&ez)) {
            assert_eq!((c.step, z.step), (k, k));
            assert!(c.rmse.unwrap() < 1e-12, "{c:?}");
            let want = k as f64 * rms_b;
            assert!((z.rmse.unwrap() - want).abs() < 1e-12, "{z:?} vs {want}");
        }
        let e =
            held_out_errors(&cv, y.as_ref(), order, 5, Band::default(), roll_c.as_ref()).unwrap();
        for v in [e.step1, e.step_k, e.rollout, e.dtw] {
            assert!(v.mse < 1e-20, "{e:?}");
        }
        let e =
            held_out_errors(&zv, y.as_ref(), order, 5, Band::Frames(0), roll_z.as_ref()).unwrap();
        let ms_b = rms_b * rms_b;
        assert!((e.step1.mse - ms_b).abs() < 1e-12, "{e:?}");
        assert!((e.step_k.mse - 25.0 * ms_b).abs() < 1e-12, "{e:?}");
        // mse@5 over the frames 1..=5 ahead: mean of k² = 11.
        assert!((e.rollout.mse - 11.0 * ms_b).abs() < 1e-12, "{e:?}");
        // Order 1 sees one frame, so no velocity: constant velocity is zero velocity.
        let cv1 = Extrapolation::constant_velocity(y.as_ref(), 1).unwrap();
        let zv1 = Extrapolation::zero_velocity(y.as_ref(), 1).unwrap();
        assert_eq!(cv1.rollout(30).unwrap(), zv1.rollout(30).unwrap());
        assert_eq!(cv1.ahead(7, 4).unwrap(), zv1.ahead(7, 4).unwrap());
    }

    #[test]
    fn mean_pose_and_the_gpdm_settings() {
        let y = walk(20, 0.0);
        let m = MeanPose::new(y.as_ref());
        let f = m.ahead(3, 2).unwrap();
        let mean0 = (0..20).map(|i| y[(i, 0)]).sum::<f64>() / 20.0;
        assert!((f[(1, 0)] - mean0).abs() < 1e-15);
        let config = CgpdmConfig::new(vec![
            PartSpec::new("a", vec![2, 0], 2),
            PartSpec::new("b", vec![5], 1).with_scales(),
        ])
        .with_order(1);
        let g = gpdm_config(&config);
        assert_eq!(g.parts.len(), 1);
        assert_eq!(g.parts[0].columns, vec![2, 0, 5]);
        assert_eq!(g.parts[0].latent_dim, 3);
        assert!(g.parts[0].scales);
        assert_eq!(g.order, 1);
        assert_eq!(model_columns(&config), vec![2, 0, 5]);
        for b in Baseline::TABLE {
            assert_eq!(Baseline::from_name(b.name()), Some(b));
        }
    }
}
