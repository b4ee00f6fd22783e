//! Cross-validation splits of a frames × columns matrix stacked from sequences, made before any
//! model exists.
//!
//! - **Leave one sequence out** ([`FoldPlan::LeaveOneSequenceOut`]): fold s holds out sequence s
//!   and trains on all the others.
//! - **Contiguous folds** ([`FoldPlan::Contiguous`]): every sequence of L frames is cut into K
//!   contiguous folds, fold f holding frames ⌊fL/K⌋..⌊(f+1)L/K⌋; each fold is held out in turn
//!   (K folds per sequence) and the model trains on the other sequences plus the frames of its
//!   own sequence before and after it, as up to two separate training sequences (the frames on
//!   either side of the gap are not neighbours in time).
//! - [`FoldPlan::Auto`]: leave one sequence out when there are two sequences or more, else K
//!   contiguous folds of the single sequence.
//!
//! A held-out fold is never seen in training: not its frames and so not their latents. Every
//! fold needs at least order + 2 frames (order frames to start from, two to predict); a shorter
//! fold is an error that names it. So every training piece, being made of whole folds (or whole
//! sequences), has at least order + 2 frames too: no piece is ever too short to train on.

use std::ops::Range;

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use super::EvalError;

/// How to split the sequences into folds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FoldPlan {
    /// Leave one sequence out with two sequences or more, else `folds` contiguous folds.
    Auto {
        /// Number of contiguous folds of a single sequence (≥ 2).
        folds: usize,
    },
    /// Each sequence held out in turn (needs two sequences or more).
    LeaveOneSequenceOut,
    /// `folds` contiguous folds of every sequence, each held out in turn.
    Contiguous {
        /// Folds per sequence (≥ 2).
        folds: usize,
    },
}

impl Default for FoldPlan {
    /// Leave one sequence out, or 4 contiguous folds of a single sequence.
    fn default() -> Self {
        FoldPlan::Auto { folds: 4 }
    }
}

/// One fold: the held-out frames and the training sequences (rows of the stacked matrix).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fold {
    /// Index of the fold.
    pub index: usize,
    /// The sequence the held-out frames come from.
    pub sequence: usize,
    /// Held-out frames, counted within that sequence.
    pub frames: Range<usize>,
    /// Held-out rows of the stacked matrix.
    pub held_out: Range<usize>,
    /// Rows of each training sequence, in order.
    pub training: Vec<Range<usize>>,
}

impl Fold {
    /// Frames of each training sequence.
    pub fn training_lengths(&self) -> Vec<usize> {
        self.training.iter().map(ExactSizeIterator::len).collect()
    }

    /// The training rows of `y` (every column), stacked in order.
    pub fn training_data(&self, y: MatRef<'_, f64>) -> Mat<f64> {
        let n: usize = self.training.iter().map(ExactSizeIterator::len).sum();
        let rows: Vec<usize> = self.training.iter().flat_map(Clone::clone).collect();
        debug_assert_eq!(rows.len(), n);
        Mat::from_fn(n, y.ncols(), |i, j| y[(rows[i], j)])
    }

    /// The held-out rows of `y` (every column).
    pub fn held_out_data(&self, y: MatRef<'_, f64>) -> Mat<f64> {
        y.subrows(self.held_out.start, self.held_out.len())
            .to_owned()
    }
}

/// The folds of sequences of `lengths` frames for dynamics of order `order` (see the module
/// documentation).
///
/// # Errors
/// No sequence or an empty one, fewer than 2 folds, leave-one-sequence-out with one sequence,
/// or a fold shorter than order + 2 frames ([`EvalError::FoldTooShort`], naming it).
pub fn split(lengths: &[usize], plan: FoldPlan, order: usize) -> Result<Vec<Fold>, EvalError> {
    if lengths.is_empty() {
        return Err(EvalError::input("sequences", "no sequence given"));
    }
    if let Some(s) = lengths.iter().position(|&l| l == 0) {
        return Err(EvalError::input(
            "sequences",
            format!("sequence {s} has no frames"),
        ));
    }
    let min = order + 2;
    let starts: Vec<usize> = lengths
        .iter()
        .scan(0, |acc, &l| {
            let s = *acc;
            *acc += l;
            Some(s)
        })
        .collect();
    let plan = match plan {
        FoldPlan::Auto { folds } if folds < 2 => return Err(EvalError::TooFewFolds(folds)),
        FoldPlan::Auto { .. } if lengths.len() >= 2 => FoldPlan::LeaveOneSequenceOut,
        FoldPlan::Auto { folds } => FoldPlan::Contiguous { folds },
        other => other,
    };
    // (sequence, frames within it) of every held-out fold, in order.
    let held: Vec<(usize, Range<usize>)> = match plan {
        FoldPlan::LeaveOneSequenceOut => {
            if lengths.len() < 2 {
                return Err(EvalError::input(
                    "leave one sequence out",
                    "needs at least 2 sequences (use contiguous folds of the one sequence)",
                ));
            }
            lengths
                .iter()
                .enumerate()
                .map(|(s, &l)| (s, 0..l))
                .collect()
        }
        FoldPlan::Contiguous { folds } => {
            if folds < 2 {
                return Err(EvalError::TooFewFolds(folds));
            }
            lengths
                .iter()
                .enumerate()
                .flat_map(|(s, &l)| {
                    (0..folds).map(move |f| (s, f * l / folds..(f + 1) * l / folds))
                })
                .collect()
        }
        FoldPlan::Auto { .. } => unreachable!("resolved above"),
    };
    // Every fold first, so that every training piece (made of other folds) is long enough.
    if let Some((index, (sequence, frames))) =
        held.iter().enumerate().find(|(_, (_, f))| f.len() < min)
    {
        return Err(EvalError::FoldTooShort {
            fold: index,
            sequence: *sequence,
            start: frames.start,
            end: frames.end,
            frames: frames.len(),
            order,
            min,
        });
    }
    let mut out = Vec::with_capacity(held.len());
    for (index, (sequence, frames)) in held.into_iter().enumerate() {
        let mut pieces = Vec::new();
        for (s, (&l, &start)) in lengths.iter().zip(&starts).enumerate() {
            if s == sequence {
                pieces.push(start..start + frames.start);
                pieces.push(start + frames.end..start + l);
            } else {
                pieces.push(start..start + l);
            }
        }
        let training: Vec<Range<usize>> = pieces.into_iter().filter(|r| !r.is_empty()).collect();
        debug_assert!(!training.is_empty() && training.iter().all(|r| r.len() >= min));
        let start = starts[sequence];
        out.push(Fold {
            index,
            sequence,
            held_out: start + frames.start..start + frames.end,
            frames,
            training,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leave_one_sequence_out_and_contiguous_folds_cover_every_frame_once() {
        let folds = split(&[10, 12, 7], FoldPlan::default(), 2).unwrap();
        assert_eq!(folds.len(), 3);
        assert_eq!(folds[1].held_out, 10..22);
        assert_eq!(folds[1].training, vec![0..10, 22..29]);
        for plan in [
            FoldPlan::Contiguous { folds: 3 },
            FoldPlan::Auto { folds: 3 },
        ] {
            let lengths: &[usize] = if plan == (FoldPlan::Auto { folds: 3 }) {
                &[30]
            } else {
                &[30, 14]
            };
            let folds = split(lengths, plan, 1).unwrap();
            let n: usize = lengths.iter().sum();
            let mut seen = vec![0; n];
            for f in &folds {
                for i in f.held_out.clone() {
                    seen[i] += 1;
                }
                // Training and held-out rows never overlap, and together they are every row.
                let mut all: Vec<usize> = f.training.iter().flat_map(Clone::clone).collect();
                assert!(all.iter().all(|i| !f.held_out.contains(i)));
                all.extend(f.held_out.clone());
                all.sort_unstable();
                assert_eq!(all, (0..n).collect::<Vec<_>>());
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
        // The middle fold of one sequence splits it into two training sequences.
        let f = &split(&[30], FoldPlan::Auto { folds: 3 }, 2).unwrap()[1];
        assert_eq!(
            (f.held_out.clone(), f.training.clone()),
            (10..20, vec![0..10, 20..30])
        );
        assert_eq!(f.training_lengths(), vec![10, 10]);
    }

    #[test]
    fn short_folds_are_named() {
        // Order 1 needs 3 frames per fold: the second sequence's folds have 1 and 2.
        let e = split(&[14, 3], FoldPlan::Contiguous { folds: 2 }, 1).unwrap_err();
        assert!(
            matches!(
                e,
                EvalError::FoldTooShort {
                    fold: 2,
                    sequence: 1,
                    start: 0,
                    end: 1,
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("fold 2 (frames 0..1 of sequence 1)"),
            "{e}"
        );
        // Left out in turn, the 3-frame sequence is long enough to hold out and to train on.
        let folds = split(&[14, 3], FoldPlan::LeaveOneSequenceOut, 1).unwrap();
        assert_eq!(folds[0].training, vec![14..17]);
        let e = split(&[14, 2], FoldPlan::LeaveOneSequenceOut, 1).unwrap_err();
        assert!(
            matches!(
                e,
                EvalError::FoldTooShort {
                    fold: 1,
                    frames: 2,
                    min: 3,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn bad_plans_are_errors() {
        assert!(matches!(
            split(&[40], FoldPlan::Auto { folds: 1 }, 2),
            Err(EvalError::TooFewFolds(1))
        ));
        assert!(matches!(
            split(&[40, 40], FoldPlan::Auto { folds: 0 }, 2),
            Err(EvalError::TooFewFolds(0))
        ));
        assert!(matches!(
            split(&[40], FoldPlan::Contiguous { folds: 1 }, 2),
            Err(EvalError::TooFewFolds(1))
        ));
        assert!(split(&[40], FoldPlan::LeaveOneSequenceOut, 2).is_err());
        assert!(split(&[], FoldPlan::default(), 2).is_err());
        assert!(split(&[10, 0], FoldPlan::default(), 2).is_err());
        // More folds than the frames allow: the first too-short fold is named.
        let e = split(&[20], FoldPlan::Auto { folds: 6 }, 2).unwrap_err();
        assert!(
            matches!(
                e,
                EvalError::FoldTooShort {
                    fold: 0,
                    frames: 3,
                    min: 4,
                    ..
                }
            ),
            "{e}"
        );
        // A single short sequence.
        let e = split(&[5], FoldPlan::default(), 2).unwrap_err();
        assert!(matches!(e, EvalError::FoldTooShort { .. }), "{e}");
    }
}
