//! Compact models: the learned dynamics and observation mappings stored without the training
//! data (what the variational CGPDM of Velychko, Knopp & Endres, Entropy 2018, calls storing
//! the learned dynamics compactly).
//!
//! A sparse GP's posterior needs, besides its kernel and its M inducing inputs, only sums over
//! the training rows of size M×M and M×D ([`gplvm::SparseStatistics`]). So a model whose 2M
//! terms are all sparse can drop its data and latents and keep, per part,
//!
//! * the observation term's statistics (M_Y × M_Y and M_Y × D_m, [`gplvm::SparseStatistics`]);
//! * the dynamics term's triangular factor of the stacked expert cross covariances and outputs
//!   (about M·M_X × (M·M_X + q_r), see [`crate::inducing`]), so that the couplings can still be
//!   modulated;
//! * the noise floor ν_r at the end of the fit (it depends on the latents);
//! * the first [`COMPACT_START_FRAMES`] latent frames of every training sequence (the starts
//!   of roll-outs, phase shifts within them included).
//!
//! Its size does not grow with N: O(M_X² · parts²) numbers per part instead of N·Σ D_m
//! ([`Cgpdm::to_saved_compact`], [`Cgpdm::save_compact`]).
//!
//! **What a compact model can do:** generate (mean and stochastic roll-outs from the training
//! starts or from given latent states), predict observations from latents, modulate the
//! couplings and apply presets (only the affected K_r is refactorised, from its statistics),
//! infer latents for new frames (the observation posterior is kept; the search starts at the
//! inducing input whose prediction is nearest to the frame), be saved and loaded again.
//! **What it cannot do:** refit or continue a fit, evaluate the objective or its gradient, set
//! parameters, form the Gram matrix of the training inputs ([`Cgpdm::dynamics_gram`]), start
//! a roll-out later than the stored first frames of a sequence, give back the training data or
//! latents ([`crate::Part::data`] and [`crate::Part::latents`] are empty), or recompute the
//! noise floor; these are [`CgpdmError::Compact`] errors. A model with a dense term cannot be
//! made compact (its posterior is as large as its data).

use std::path::Path;

use faer::{Mat, MatRef};
use gplvm::{GpPosterior, ObservationPredictor, SparseStatistics};

use crate::inducing::ExpertStatistics;
use crate::predict::Predictor;
use crate::save::{SavedCgpdm, SavedCompactPart, SavedMatrix};
use crate::{Cgpdm, CgpdmError};

/// The latent frames a compact model keeps from the start of every training sequence (all of
/// a shorter sequence).
pub const COMPACT_START_FRAMES: usize = 100;

/// What a compact model keeps besides its predictor.
#[derive(Debug, Clone)]
pub(crate) struct Compact {
    /// The observation term's statistics, per part.
    pub(crate) observation: Vec<SparseStatistics>,
    /// `starts[m][s]`: the first latent frames of sequence s for part m.
    pub(crate) starts: Vec<Vec<Mat<f64>>>,
}

impl Cgpdm {
    /// Whether this model was loaded from a compact file and keeps no training data (see
    /// [`crate::compact`]).
    pub fn is_compact(&self) -> bool {
        self.compact.is_some()
    }

    /// [`CgpdmError::Compact`] for a compact model: `what` needs the training data.
    pub(crate) fn require_data(&self, what: &str) -> Result<(), CgpdmError> {
        match self.compact {
            Some(_) => Err(CgpdmError::Compact(what.to_string())),
            None => Ok(()),
        }
    }

    /// The first `order` (or more) latent frames a roll-out from frame `frame` of sequence
    /// `sequence` starts from, in a compact model: rows `frame..frame + order` of the stored
    /// start, or `None` past it.
    pub(crate) fn compact_start(
        &self,
        part: usize,
        sequence: usize,
        frame: usize,
    ) -> Option<MatRef<'_, f64>> {
        let start = self.compact.as_ref()?.starts.get(part)?.get(sequence)?;
        (frame.saturating_add(self.order) <= start.nrows())
            .then(|| start.as_ref().subrows(frame, self.order))
    }

    /// The number of latent frames a compact model keeps of sequence `sequence`.
    pub(crate) fn compact_start_frames(&self, sequence: usize) -> usize {
        self.compact
            .as_ref()
            .and_then(|c| c.starts.first())
            .and_then(|s| s.get(sequence))
            .map_or(0, Mat::nrows)
    }

    /// The compact form of this model: no data and no latents, the sufficient statistics of
    /// every term instead (see [`crate::compact`] for what it can and cannot do). Written as
    /// format version 3.
    ///
    /// # Errors
    /// [`CgpdmError::InvalidSetting`] (`sparsity`) when a term is dense (its posterior needs all the training
    /// inputs), and kernel failures while the statistics are formed.
    pub fn to_saved_compact(&self) -> Result<SavedCgpdm, CgpdmError> {
        if let Some(c) = &self.compact {
            return Ok(self.saved_form(Some(self.compact_parts(c))));
        }
        for (m, part) in self.parts.iter().enumerate() {
            for (term, dense) in [
                ("observation", part.inducing.is_none()),
                ("dynamics", part.dynamics_inducing.is_none()),
            ] {
                if dense {
                    return Err(CgpdmError::setting(
                        "sparsity",
                        format!(
                            "a compact model needs every term sparse, but the {term} term of part {m} \
                         (`{}`) is dense",
                            part.name
                        ),
                    ));
                }
            }
        }
        let mut observation = Vec::with_capacity(self.n_parts());
        let mut starts = Vec::with_capacity(self.n_parts());
        for (m, part) in self.parts.iter().enumerate() {
            let z = part.observation_inducing().ok_or_else(|| {
                CgpdmError::setting(
                    "sparsity",
                    format!("part {m} has no observation inducing inputs"),
                )
            })?;
            observation.push(
                SparseStatistics::new(&part.kernel, part.latents.as_ref(), z, part.y.as_ref())
                    .map_err(CgpdmError::term(format!("observation term of part {m}")))?,
            );
            starts.push(
                (0..self.sequences.count())
                    .filter_map(|s| self.sequences.range(s))
                    .map(|range| {
                        let len = range.len().min(COMPACT_START_FRAMES);
                        part.latents.as_ref().subrows(range.start, len).to_owned()
                    })
                    .collect(),
            );
        }
        let compact = Compact {
            observation,
            starts,
        };
        Ok(self.saved_form(Some(self.compact_parts(&compact))))
    }

    /// Writes the compact form of the model ([`Cgpdm::to_saved_compact`]) as JSON to `path`.
    ///
    /// # Errors
    /// As [`Cgpdm::to_saved_compact`], and [`CgpdmError::File`] on a write failure.
    pub fn save_compact(&self, path: impl AsRef<Path>) -> Result<(), CgpdmError> {
        let path = path.as_ref();
        let json = serde_json::to_string(&self.to_saved_compact()?)?;
        std::fs::write(path, json).map_err(|source| CgpdmError::File {
            path: path.display().to_string(),
            source,
        })
    }

    /// The saved compact parts of `compact` and this model's predictor.
    pub(crate) fn compact_parts(&self, compact: &Compact) -> Vec<SavedCompactPart> {
        let of = |m: &Mat<f64>| SavedMatrix::of(m.as_ref());
        (0..self.n_parts())
            .map(|r| {
                let d = &self.predictor.dynamics[r];
                let empty = Mat::zeros(0, 0);
                let factor = d.stats.as_ref().map_or(&empty, |s| &s.factor);
                SavedCompactPart {
                    observation_cross: of(&compact.observation[r].cross),
                    observation_projected: of(&compact.observation[r].projected),
                    dynamics_factor: of(factor),
                    noise_floor: d.poe.floor(),
                    starts: compact.starts[r].iter().map(of).collect(),
                }
            })
            .collect()
    }

    /// A checked model without predictor, made compact from its saved compact parts: the
    /// predictor is built from the statistics.
    pub(crate) fn from_compact_parts(
        mut model: Cgpdm,
        saved: Vec<SavedCompactPart>,
    ) -> Result<Cgpdm, CgpdmError> {
        let bad =
            |m: usize, what: &str| CgpdmError::BadSavedModel(format!("compact part {m}: {what}"));
        let n_parts = model.n_parts();
        let mut observation = Vec::with_capacity(n_parts);
        let mut starts = Vec::with_capacity(n_parts);
        let mut predictor = Predictor::default();
        let mut expert_stats = Vec::with_capacity(n_parts);
        let mut floors = Vec::with_capacity(n_parts);
        for (m, c) in saved.into_iter().enumerate() {
            let part = &model.parts[m];
            let (Some(z_y), Some(z_x)) = (part.observation_inducing(), part.dynamics_inducing())
            else {
                return Err(bad(
                    m,
                    "a compact part needs the inducing inputs of both terms",
                ));
            };
            let (my, mx, d, q) = (z_y.nrows(), z_x.nrows(), part.data_dim(), part.latent_dim());
            let shaped = |s: &SavedMatrix, what: &str, rows: usize, cols: usize| {
                if (s.rows, s.cols) != (rows, cols) {
                    return Err(bad(
                        m,
                        &format!("{what} is {}x{}, expected {rows}x{cols}", s.rows, s.cols),
                    ));
                }
                s.to_mat(&format!("compact part {m} {what}"))
            };
            let k = c.observation_cross.cols;
            if k > my {
                return Err(bad(
                    m,
                    &format!("observation_cross has {k} columns, at most {my}"),
                ));
            }
            let stats = SparseStatistics {
                cross: shaped(&c.observation_cross, "observation_cross", my, k)?,
                projected: shaped(&c.observation_projected, "observation_projected", k, d)?,
            };
            let cols = n_parts * mx + q;
            let rows = c.dynamics_factor.rows;
            if rows > cols {
                return Err(bad(
                    m,
                    &format!("dynamics_factor has {rows} rows, at most {cols}"),
                ));
            }
            let factor = shaped(&c.dynamics_factor, "dynamics_factor", rows, cols)?;
            if !(c.noise_floor.is_finite() && c.noise_floor >= 0.0) {
                return Err(bad(m, &format!("noise floor {}", c.noise_floor)));
            }
            if c.starts.len() != model.sequences.count() {
                return Err(bad(
                    m,
                    &format!(
                        "{} start windows for {} sequences",
                        c.starts.len(),
                        model.sequences.count()
                    ),
                ));
            }
            let mut part_starts = Vec::with_capacity(c.starts.len());
            for (s, start) in c.starts.iter().enumerate() {
                let len = model.sequences.range(s).map_or(0, |r| r.len());
                if start.rows < model.order || start.rows > len {
                    return Err(bad(
                        m,
                        &format!(
                            "the start of sequence {s} has {} frames; it needs {} to {len}",
                            start.rows, model.order
                        ),
                    ));
                }
                part_starts.push(shaped(start, "start", start.rows, q)?);
            }
            let posterior = GpPosterior::from_statistics(&part.kernel, z_y, &stats)
                .map_err(CgpdmError::term(format!("observation GP of part {m}")))?;
            predictor.observation.push(
                ObservationPredictor::from_posterior(posterior, &part.mean, part.scales.as_deref())
                    .map_err(CgpdmError::term(format!("observation GP of part {m}")))?,
            );
            observation.push(stats);
            starts.push(part_starts);
            expert_stats.push(ExpertStatistics {
                factor,
                inducing: mx,
            });
            floors.push(c.noise_floor);
        }
        predictor.z = Mat::zeros(0, model.blocks.last().map_or(0, |b| b.end));
        for (r, (stats, floor)) in expert_stats.into_iter().zip(floors).enumerate() {
            let d = predictor.build_dynamics(&model, r, floor, Some(stats))?;
            predictor.dynamics.push(d);
        }
        model.predictor = predictor;
        model.compact = Some(Compact {
            observation,
            starts,
        });
        Ok(model)
    }
}
