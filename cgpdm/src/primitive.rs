//! Motion primitives: one part of a learned model, whole, so that parts learned in different
//! models can be put together ([`crate::compose`]) and only their couplings learned (the
//! modular primitives of the vCGPDM, Velychko, Knopp & Endres, Entropy 2018).
//!
//! A [`Primitive`] holds part m of a model: its observation GP (centred data Y^m, latents X^m,
//! kernel k_Y^m, scales W^m, inducing inputs), its own dynamics expert k_{m,m} with σ²_{m,m}
//! and gain a_m, the names and means of its columns, the order, priors, dynamics weight and
//! training sequences of its model, and where it came from: a fingerprint of its model's
//! training frames, its index there and the latent sizes of that model's parts (the joint
//! lagged space its sparse dynamics inducing inputs live in, kept whole).
//!
//! Alone, a primitive is a one-part CGPDM ([`Primitive::model`]): its part with the own expert
//! only, which is the part as a `separate` fit learned it (with every cross expert cut, eqn. 8
//! of part r is σ²_{r,r} I + a_r K_{r,r}, the same matrix). Its latents for new frames are
//! inferred through that model's observation GP.
//!
//! Saved as versioned JSON ([`PRIMITIVE_FORMAT`], [`PRIMITIVE_FORMAT_VERSION`]) and validated
//! at load by building that one-part model (every check of [`Cgpdm::from_saved`]), plus the
//! primitive's own fields (source index and sizes, column names, the own coupling and gain).

use std::ops::Range;
use std::path::Path;

use gp_kernels::AnyKernel;
use serde::{Deserialize, Serialize};

use crate::model::Part;
use crate::save::{
    FORMAT, FORMAT_VERSION, MAX_LN_COUPLING, SavedCgpdm, SavedColumns, SavedMatrix, SavedPart,
};
use crate::{Cgpdm, CgpdmError, DynamicsWeight, Priors};

/// Format tag of a saved primitive.
pub const PRIMITIVE_FORMAT: &str = "cgpdm-primitive";
/// The format version this library writes and the newest it reads.
pub const PRIMITIVE_FORMAT_VERSION: u32 = 1;

/// Where a primitive was learned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveSource {
    /// A 64-bit FNV-1a hash (16 hexadecimal digits) of the source model's training frames
    /// (sequence lengths, every part's columns, means and centred data): primitives with the
    /// same fingerprint were learned on the same frames.
    pub fingerprint: String,
    /// The part's index in the source model.
    pub part: usize,
    /// The latent dimension of every part of the source model (the joint lagged space of the
    /// part's sparse dynamics inducing inputs).
    pub latent_dims: Vec<usize>,
}

/// The serialised form of a [`Primitive`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedPrimitive {
    /// Always [`PRIMITIVE_FORMAT`].
    pub format: String,
    /// [`PRIMITIVE_FORMAT_VERSION`] when written by this library.
    pub format_version: u32,
    /// The part, as a model file keeps it: its `columns` index `source_columns`, its
    /// `dynamics_inducing` (if sparse) spans the source model's joint lagged space.
    pub part: SavedPart,
    /// Every column of the source model's training matrix (names and means).
    pub source_columns: SavedColumns,
    /// Dynamics order p of the source model.
    pub order: usize,
    /// Training sequence lengths of the source model.
    pub sequence_lengths: Vec<usize>,
    /// Priors of the source model.
    pub priors: Priors,
    /// Dynamics weight of the source model.
    pub dynamics_weight: DynamicsWeight,
    /// The part's own dynamics expert k_{m,m}.
    pub own_expert: AnyKernel,
    /// ln σ²_{m,m} of the own expert, as learned.
    pub ln_own_coupling: f64,
    /// ln a_m, the learned dynamics gain (absent where the source model's gains are fixed at 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ln_gain: Option<f64>,
    /// Where it was learned.
    pub source: PrimitiveSource,
}

/// One part of a learned model, whole (see the [module documentation](self)).
#[derive(Debug, Clone)]
pub struct Primitive {
    saved: SavedPrimitive,
    /// The part alone: a one-part model with its own expert.
    model: Cgpdm,
}

fn bad(name: &str, msg: impl std::fmt::Display) -> CgpdmError {
    CgpdmError::BadSavedModel(format!("primitive `{name}`: {msg}"))
}

/// FNV-1a, 64 bits, over the given words.
fn fnv1a(words: impl Iterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The column blocks `blocks` of `z`, side by side in that order, row by row.
pub(crate) fn column_blocks(z: &SavedMatrix, blocks: &[Range<usize>]) -> SavedMatrix {
    let cols = blocks.iter().map(Range::len).sum();
    let mut values = Vec::with_capacity(z.rows * cols);
    for i in 0..z.rows {
        for b in blocks {
            values.extend_from_slice(&z.values[i * z.cols + b.start..i * z.cols + b.end]);
        }
    }
    SavedMatrix {
        rows: z.rows,
        cols,
        values,
    }
}

impl PrimitiveSource {
    /// The columns of source part `s`'s lagged latents in the source's joint lagged space
    /// (`order` lags of each part's latents, parts in order).
    pub fn block(&self, s: usize, order: usize) -> Range<usize> {
        let start: usize = self.latent_dims[..s].iter().map(|q| q * order).sum();
        start..start + self.latent_dims[s] * order
    }
}

impl Cgpdm {
    /// A fingerprint of the training frames (see [`PrimitiveSource::fingerprint`]).
    fn frames_fingerprint(&self) -> String {
        let lengths = self.sequences.lengths().iter().map(|&l| l as u64);
        let parts = self.parts.iter().flat_map(|p| {
            let y = p.y.as_ref();
            p.columns
                .iter()
                .map(|&c| c as u64)
                .chain(p.mean.iter().map(|v| v.to_bits()))
                .chain(
                    (0..y.ncols())
                        .flat_map(move |j| (0..y.nrows()).map(move |i| y[(i, j)].to_bits())),
                )
        });
        format!("{:016x}", fnv1a(lengths.chain(parts)))
    }

    /// Part `m` as a [`Primitive`]: its observation GP, own expert, coupling σ²_{m,m} and gain,
    /// columns and training settings (see the [module documentation](crate::primitive)).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for m ≥ M; [`CgpdmError::Compact`] for a compact model, which
    /// keeps no training frames for a primitive's observation GP.
    pub fn primitive(&self, m: usize) -> Result<Primitive, CgpdmError> {
        self.part(m)?;
        if self.compact.is_some() {
            return Err(CgpdmError::Compact(
                "a compact model keeps no training frames: extract primitives from the full model"
                    .into(),
            ));
        }
        let saved = self.to_saved();
        let n_parts = self.n_parts();
        let own = self
            .couplings
            .ln_variance(m, m)
            .ok_or_else(|| CgpdmError::InvalidPart {
                part: m,
                name: self.parts[m].name.clone(),
                reason: "its own expert is cut: the part has no dynamics of its own to extract"
                    .into(),
            })?;
        let columns = saved
            .columns
            .clone()
            .ok_or_else(|| CgpdmError::BadColumns("the model has no column set".into()))?;
        let saved = SavedPrimitive {
            format: PRIMITIVE_FORMAT.into(),
            format_version: PRIMITIVE_FORMAT_VERSION,
            part: saved.parts[m].clone(),
            source_columns: columns,
            order: self.order,
            sequence_lengths: self.sequences.lengths().to_vec(),
            priors: self.priors,
            dynamics_weight: self.dynamics_weight,
            own_expert: self.dynamics[m * n_parts + m].clone(),
            ln_own_coupling: own,
            ln_gain: self
                .couplings
                .gain_learned()
                .then(|| self.couplings.ln_gain(m)),
            source: PrimitiveSource {
                fingerprint: self.frames_fingerprint(),
                part: m,
                latent_dims: self.parts.iter().map(Part::latent_dim).collect(),
            },
        };
        Primitive::from_saved(saved)
    }
}

impl Primitive {
    /// A primitive from its saved form, checked (see the [module documentation](self)).
    ///
    /// # Errors
    /// [`CgpdmError::UnknownFormatVersion`] for a newer format; [`CgpdmError::BadSavedModel`]
    /// naming the primitive and the field for a wrong tag, source index or size, column or
    /// coupling; and every error of [`Cgpdm::from_saved`] for the part itself.
    pub fn from_saved(saved: SavedPrimitive) -> Result<Self, CgpdmError> {
        let name = saved.part.name.clone();
        if saved.format != PRIMITIVE_FORMAT {
            return Err(bad(
                &name,
                format!(
                    "format tag is {:?}, expected {PRIMITIVE_FORMAT:?}",
                    saved.format
                ),
            ));
        }
        if !(1..=PRIMITIVE_FORMAT_VERSION).contains(&saved.format_version) {
            return Err(CgpdmError::UnknownFormatVersion {
                found: saved.format_version,
                supported: PRIMITIVE_FORMAT_VERSION,
            });
        }
        let src = &saved.source;
        let q = saved.part.latent_dim;
        if src.latent_dims.get(src.part) != Some(&q) {
            return Err(bad(
                &name,
                format!(
                    "source.part {} with source.latent_dims {:?}: the part's latent dimension is {q}",
                    src.part, src.latent_dims
                ),
            ));
        }
        if src.fingerprint.len() != 16 || !src.fingerprint.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(bad(
                &name,
                format!(
                    "source.fingerprint {:?} is not 16 hexadecimal digits",
                    src.fingerprint
                ),
            ));
        }
        let cols = &saved.source_columns;
        if cols.names.len() != cols.means.len() {
            return Err(bad(
                &name,
                format!(
                    "source_columns: {} names and {} means",
                    cols.names.len(),
                    cols.means.len()
                ),
            ));
        }
        if let Some(&c) = saved.part.columns.iter().find(|&&c| c >= cols.names.len()) {
            return Err(bad(
                &name,
                format!(
                    "part.columns holds column {c}, source_columns names {}",
                    cols.names.len()
                ),
            ));
        }
        for (field, v) in [
            ("ln_own_coupling", Some(saved.ln_own_coupling)),
            ("ln_gain", saved.ln_gain),
        ] {
            if let Some(v) = v.filter(|v| !v.is_finite() || v.abs() > MAX_LN_COUPLING) {
                return Err(bad(
                    &name,
                    format!("{field} = {v}: must be finite and within ±{MAX_LN_COUPLING}"),
                ));
            }
        }
        let width = src
            .latent_dims
            .iter()
            .try_fold(0usize, |a, &q| a.checked_add(q.checked_mul(saved.order)?))
            .ok_or_else(|| bad(&name, "source.latent_dims overflow"))?;
        let own_block = src.block(src.part, saved.order);
        if let Some(z) = &saved.part.dynamics_inducing {
            if z.cols != width {
                return Err(bad(
                    &name,
                    format!(
                        "part.dynamics_inducing has {} columns, the source's joint lagged space {width}",
                        z.cols
                    ),
                ));
            }
            z.to_mat(&format!("primitive `{name}` part.dynamics_inducing"))?;
        }
        let model = Cgpdm::from_saved(saved.alone(own_block)?).map_err(|e| match e {
            CgpdmError::BadSavedModel(msg) => bad(&name, msg),
            e => e,
        })?;
        Ok(Self { saved, model })
    }

    /// The serialisable form.
    pub fn to_saved(&self) -> &SavedPrimitive {
        &self.saved
    }

    /// The part alone: a one-part CGPDM with its own expert (its columns renumbered `0..D_m`,
    /// named as in the source).
    pub fn model(&self) -> &Cgpdm {
        &self.model
    }

    /// The part's name.
    pub fn name(&self) -> &str {
        &self.saved.part.name
    }

    /// The names of the part's columns, in its order.
    pub fn column_names(&self) -> Vec<&str> {
        self.saved
            .part
            .columns
            .iter()
            .map(|&c| self.saved.source_columns.names[c].as_str())
            .collect()
    }

    /// The indices of the part's columns among `names` (a recording's columns), found by name.
    ///
    /// # Errors
    /// [`CgpdmError::InvalidComposition`] (field `columns`) naming the first column `names`
    /// lacks.
    pub fn columns_in(&self, names: &[String]) -> Result<Vec<usize>, CgpdmError> {
        self.column_names()
            .into_iter()
            .map(|name| {
                names
                    .iter()
                    .position(|n| n == name)
                    .ok_or_else(|| CgpdmError::InvalidComposition {
                        primitive: self.name().to_string(),
                        field: "columns",
                        reason: format!("its column `{name}` is not in the recording"),
                    })
            })
            .collect()
    }

    /// Latent dimension q_m.
    pub fn latent_dim(&self) -> usize {
        self.saved.part.latent_dim
    }

    /// Dynamics order p.
    pub fn order(&self) -> usize {
        self.saved.order
    }

    /// Where it was learned.
    pub fn source(&self) -> &PrimitiveSource {
        &self.saved.source
    }

    /// The primitive as JSON (bit-exact numbers).
    ///
    /// # Errors
    /// [`CgpdmError::Json`] if serialisation fails.
    pub fn to_json(&self) -> Result<String, CgpdmError> {
        Ok(serde_json::to_string(&self.saved)?)
    }

    /// A primitive from JSON.
    ///
    /// # Errors
    /// [`CgpdmError::Json`] on malformed JSON and the errors of [`Primitive::from_saved`].
    pub fn from_json(json: &str) -> Result<Self, CgpdmError> {
        Self::from_saved(serde_json::from_str(json)?)
    }

    /// Writes the primitive as JSON to `path`, atomically (as [`Cgpdm::save`]).
    ///
    /// # Errors
    /// [`CgpdmError::File`] on a write failure.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), CgpdmError> {
        crate::save::write_atomic(path.as_ref(), self.to_json()?.as_bytes())
    }

    /// Reads a primitive written by [`Primitive::save`].
    ///
    /// # Errors
    /// [`CgpdmError::File`] on a read failure (with the path), and the errors of
    /// [`Primitive::from_json`], prefixed by the path.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CgpdmError> {
        let path = path.as_ref();
        let s = std::fs::read_to_string(path).map_err(|source| CgpdmError::File {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json(&s).map_err(|e| match e {
            CgpdmError::BadSavedModel(msg) => {
                CgpdmError::BadSavedModel(format!("{}: {msg}", path.display()))
            }
            e => e,
        })
    }
}

impl SavedPrimitive {
    /// The one-part saved model of the part alone (own expert only, the own block of its
    /// sparse dynamics inducing inputs).
    fn alone(&self, own_block: Range<usize>) -> Result<SavedCgpdm, CgpdmError> {
        let name = &self.part.name;
        let n_frames = self
            .sequence_lengths
            .iter()
            .try_fold(0usize, |a, &l| a.checked_add(l))
            .ok_or_else(|| bad(name, "sequence_lengths overflow"))?;
        let mut part = self.part.clone();
        let names: Vec<String> = part
            .columns
            .iter()
            .map(|&c| self.source_columns.names[c].clone())
            .collect();
        part.columns = (0..names.len()).collect();
        part.dynamics_inducing = part
            .dynamics_inducing
            .as_ref()
            .map(|z| column_blocks(z, &[own_block]));
        Ok(SavedCgpdm {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            n_frames,
            order: self.order,
            sequence_lengths: self.sequence_lengths.clone(),
            priors: self.priors,
            dynamics_weight: self.dynamics_weight,
            columns: Some(SavedColumns {
                names,
                means: part.mean.clone(),
            }),
            parts: vec![part],
            dynamics_kernels: vec![vec![self.own_expert.clone()]],
            learned_couplings: vec![vec![Some(self.ln_own_coupling)]],
            couplings: vec![vec![Some(self.ln_own_coupling)]],
            dynamics_gain: self.ln_gain.map(|g| vec![g]),
        })
    }
}
