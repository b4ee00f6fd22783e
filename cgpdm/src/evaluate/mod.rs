//! Evaluation: how well a learned model generalises and how its roll-outs move.
//!
//! - [`measures`]: motion-quality measures of a roll-out against the training data (amplitude
//!   ratio, dominant period and its ratio, the phase relation of two parts, a "motion died"
//!   flag, root drift), per part and per named column group;
//! - [`phase`]: the phase of a part over time and the cycle-mean phase error between two parts
//!   (also used by `cargo xtask paper`'s synchronisation figure);
//! - [`dtw`]: dynamic time warping with a Sakoe-Chiba band and the DTW-aligned MSE.

mod error;

pub mod dtw;
pub mod measures;
pub mod phase;

pub use dtw::{Band, Dtw, dtw};
pub use error::EvalError;
pub use measures::{
    ColumnGroup, GroupQuality, PhaseRelation, Quality, QualityReference, QualitySettings,
    RootColumns, RootDrift,
};
