//! Evaluation: how well a learned model generalises, how its roll-outs move, and how it
//! compares with simple baselines on the same folds.
//!
//! - [`measures`]: motion-quality measures of a roll-out against the training data (amplitude
//!   ratio, dominant period and its ratio, the phase relation of two parts, a "motion died"
//!   flag, root drift), per part and per named column group;
//! - [`phase`]: the phase of a part over time and the cycle-mean phase error between two parts
//!   (also used by `cargo xtask paper`'s synchronisation figure);
//! - [`dtw`](mod@dtw): dynamic time warping with a Sakoe-Chiba band and the DTW-aligned MSE;
//! - [`folds`]: cross-validation splits (leave one sequence out, contiguous folds);
//! - [`heldout`]: k-step-ahead errors and free roll-out errors on a held-out sequence (also at
//!   the horizons motion-prediction papers report, `err@80ms` … `err@1s`);
//! - [`baselines`]: the rows of every table (`cgpdm`, `cgpdm-decoupled`, `cgpdm-separate`,
//!   `cgpdm-couplings-only`, `composed` where primitives are given, `gpdm`, `mean-pose`,
//!   `nearest-neighbour`, `zero-velocity`, `constant-velocity`, `dmp`) as forecasters;
//! - [`crossval`]: the driver ([`cross_validate`]);
//! - [`table`]: mean ± s.d. over folds, as text, CSV or JSON (serde).
//!
//! ```
//! use cgpdm::evaluate::{EvalSettings, FoldPlan, cross_validate};
//! use cgpdm::{CgpdmConfig, FitOptions, PartSpec};
//! use faer::Mat;
//!
//! // Two sequences of two coupled oscillating parts.
//! let y = Mat::from_fn(60, 4, |t, c| ((t % 30) as f64 * 0.4 + c as f64).sin());
//! let config = CgpdmConfig::new(vec![
//!     PartSpec::new("a", vec![0, 1], 1),
//!     PartSpec::new("b", vec![2, 3], 1),
//! ]);
//! let mut settings = EvalSettings::new(1.0 / 30.0);
//! settings.horizon = Some(5);
//! settings.quality_seconds = 2.0;
//! let eval = cross_validate(y.as_ref(), &[30, 30], &config, &FitOptions::scg(10), &settings, &mut |_| {})?;
//! assert_eq!(eval.folds.len(), 2); // leave one sequence out
//! let names: Vec<&str> = eval.summary.rows.iter().map(|r| r.model.as_str()).collect();
//! assert_eq!(
//!     names,
//!     [
//!         "cgpdm",
//!         "cgpdm-decoupled",
//!         "cgpdm-separate",
//!         "cgpdm-couplings-only",
//!         "gpdm",
//!         "mean-pose",
//!         "nearest-neighbour",
//!         "zero-velocity",
//!         "constant-velocity",
//!         "dmp",
//!     ]
//! );
//! // The roll-out's error 80 ms (frame 2 of 30 per second) … 1 s ahead (frame 30: past the end
//! // of these 30-frame held-out sequences, so no value).
//! assert!(eval.summary.get("cgpdm", "err@80ms").is_some());
//! assert!(eval.summary.get("cgpdm", "err@1s").is_none());
//! println!("{}", eval.summary.to_text(&[]));
//! # Ok::<(), cgpdm::evaluate::EvalError>(())
//! ```

mod error;

pub mod baselines;
pub mod crossval;
pub mod dmp;
pub mod dtw;
pub mod folds;
pub mod heldout;
pub mod measures;
pub mod phase;
pub mod table;

pub use baselines::{Baseline, gpdm_config};
pub use crossval::{
    Composition, EvalSettings, Evaluation, FitSummary, FoldScores, ModelScore, Progress,
    cross_validate, evaluate_fold, plan_folds,
};
pub use dtw::{Band, Dtw, dtw};
pub use error::EvalError;
pub use folds::{Fold, FoldPlan};
pub use heldout::{
    ErrorValue, Forecaster, HORIZONS_MS, HeldOutErrors, HorizonError, held_out_errors,
    horizon_errors, horizon_errors_with_rotations, rotation_angle_deg,
};
pub use measures::{
    ColumnGroup, GroupQuality, PhaseRelation, Quality, QualityReference, QualitySettings,
    RootColumns, RootDrift,
};
pub use table::{Stat, Summary};
