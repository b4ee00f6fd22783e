//! The error type of the evaluation.

use thiserror::Error;

use crate::CgpdmError;

/// Everything that can go wrong when measuring, splitting or cross-validating.
///
/// Every variant says what was wrong and where (which fold, which sequence, which setting).
#[derive(Debug, Error)]
pub enum EvalError {
    /// Cross-validation needs at least two folds.
    #[error("cross-validation needs at least 2 folds, got {0}")]
    TooFewFolds(usize),
    /// A held-out fold too short to start a roll-out and predict from it.
    #[error(
        "fold {fold} (frames {start}..{end} of sequence {sequence}) has {frames} frames; \
         dynamics of order {order} need at least {min} (use fewer folds)"
    )]
    FoldTooShort {
        /// Index of the fold.
        fold: usize,
        /// The sequence it is cut from.
        sequence: usize,
        /// First frame within the sequence.
        start: usize,
        /// One past the last frame within the sequence.
        end: usize,
        /// Its number of frames.
        frames: usize,
        /// The dynamics order.
        order: usize,
        /// The least number of frames a fold needs (order + 2).
        min: usize,
    },
    /// A setting that is out of range (a horizon of 0, a window fraction outside (0, 1], …).
    #[error("setting `{name}`: {reason}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Input data that does not fit (shapes, non-finite values, empty sequences).
    #[error("{what}: {reason}")]
    InvalidInput {
        /// Which input.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A model could not be built, fitted or rolled out.
    #[error("{model} model: {source}")]
    Model {
        /// The model (`cgpdm`, `gpdm`, …).
        model: String,
        /// The model's error (boxed: it is much larger than the other variants).
        #[source]
        source: Box<CgpdmError>,
    },
}

impl EvalError {
    /// An [`EvalError::InvalidInput`].
    pub(crate) fn input(what: impl Into<String>, reason: impl Into<String>) -> Self {
        EvalError::InvalidInput {
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// An [`EvalError::InvalidSetting`].
    pub(crate) fn setting(name: &'static str, reason: impl Into<String>) -> Self {
        EvalError::InvalidSetting {
            name,
            reason: reason.into(),
        }
    }

    /// A model error of the model named `model`.
    pub(crate) fn model(model: &'static str) -> impl Fn(CgpdmError) -> Self {
        move |source| EvalError::Model {
            model: model.to_string(),
            source: Box::new(source),
        }
    }
}
