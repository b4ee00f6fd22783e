//! [`Sequences`]: the lengths of the training sequences stacked in the rows of Y and X.
//!
//! Several sequences (for example several walking trials) are stacked one after the
//! other; the dynamics link x_{t-1} → x_t exists only inside a sequence, never across
//! a boundary.

use serde::{Deserialize, Serialize};

use crate::GpdmError;

/// Validated lengths of the sequences stacked in the rows of the data.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sequences {
    lengths: Vec<usize>,
    starts: Vec<usize>,
}

impl Sequences {
    /// Sequences of the given lengths, checked to add up to `n_total` and each to
    /// have at least `order + 1` frames.
    ///
    /// # Errors
    /// [`GpdmError::NoSequences`] on an empty list, [`GpdmError::SequenceTooShort`],
    /// [`GpdmError::LengthsMismatch`].
    pub fn new(lengths: Vec<usize>, n_total: usize, order: usize) -> Result<Self, GpdmError> {
        if lengths.is_empty() {
            return Err(GpdmError::NoSequences);
        }
        let seqs = Self::from_lengths(lengths);
        seqs.check(n_total, order)?;
        Ok(seqs)
    }

    /// One sequence of `n` frames (checked for the order later, by
    /// [`crate::lagged::LaggedIndex::new`]).
    pub fn single(n: usize) -> Self {
        Self::from_lengths(vec![n])
    }

    fn from_lengths(lengths: Vec<usize>) -> Self {
        let mut starts = Vec::with_capacity(lengths.len());
        let mut s = 0usize;
        for &l in &lengths {
            starts.push(s);
            s = s.saturating_add(l);
        }
        Self { lengths, starts }
    }

    /// Checks the lengths against a number of frames and a dynamics order.
    ///
    /// # Errors
    /// As [`Sequences::new`].
    pub fn check(&self, n_total: usize, order: usize) -> Result<(), GpdmError> {
        if self.lengths.is_empty() {
            return Err(GpdmError::NoSequences);
        }
        for (index, &length) in self.lengths.iter().enumerate() {
            if length < order + 1 {
                return Err(GpdmError::SequenceTooShort {
                    index,
                    length,
                    order,
                });
            }
        }
        let sum = self
            .lengths
            .iter()
            .fold(0usize, |a, &b| a.saturating_add(b));
        if sum != n_total {
            return Err(GpdmError::LengthsMismatch { sum, n: n_total });
        }
        Ok(())
    }

    /// The lengths.
    pub fn lengths(&self) -> &[usize] {
        &self.lengths
    }

    /// The first row of each sequence.
    pub fn starts(&self) -> &[usize] {
        &self.starts
    }

    /// Number of sequences.
    pub fn count(&self) -> usize {
        self.lengths.len()
    }

    /// Total number of frames N.
    pub fn n_total(&self) -> usize {
        self.lengths.iter().sum()
    }

    /// Rows of sequence `i` (`start..start + length`), or `None` if out of range.
    pub fn range(&self, i: usize) -> Option<std::ops::Range<usize>> {
        Some(self.starts.get(i).copied()?..self.starts[i] + self.lengths[i])
    }
}
