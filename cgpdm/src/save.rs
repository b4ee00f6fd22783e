//! Saving and loading a fitted [`Cgpdm`] as JSON.
//!
//! The file ([`SavedCgpdm`]) holds a format tag and version ([`FORMAT`], [`FORMAT_VERSION`]),
//! the shapes, every part's columns, data mean, centred data, latents, observation kernel and
//! scales, the M×M dynamics kernels k_{m,r}, both the learned couplings and the couplings in
//! use (as ln σ²_{m,r}, `null` for a cut expert), the sequence lengths, the order and the
//! priors, and (since format version 2) the names and training means of all columns of the
//! training matrix ([`crate::Columns`]), so that columns no part uses are held at their mean
//! when a roll-out is put back into the full column set. Matrices are stored row by row. Numbers are written with serde_json's
//! `float_roundtrip`, so a loaded model has bit-identical parameters and objective.
//!
//! **Versions.** Version 1 is the dense model of the first releases (no column set: its
//! columns load as `0..=` the largest column a part uses, named `column{c}`, those no part uses
//! held at 0). Version 2 adds the names and training means of all columns ([`SavedColumns`]).
//! Version 3 adds, per part, the inducing inputs of sparse terms (`observation_inducing`,
//! `dynamics_inducing`, as [`SavedMatrix`]) and the compact form ([`SavedCompactPart`]: a model
//! without its training data, see [`crate::compact`]). A dense model with its data is written
//! as version 2 ([`DENSE_FORMAT_VERSION`]), so that readers of that version keep reading it;
//! sparse and compact models as version 3 ([`SPARSE_FORMAT_VERSION`]). Version 4
//! ([`FORMAT_VERSION`]) adds the learned dynamics gains (`dynamics_gain`, ln a_r per part, see
//! [`crate::Couplings`]); a model whose gains are learned is written as version 4, so that a
//! reader of an older version, which would ignore the gains and evaluate another model, refuses
//! it instead. Every version from 1 is read (no `dynamics_gain`: the gains are fixed at 1); a
//! version above [`FORMAT_VERSION`] is [`CgpdmError::UnknownFormatVersion`].
//!
//! Loading checks, before building anything, the tag, the version and that every array has the
//! length its declared shape implies (overflow-checked), and that every coupling's ln σ² is
//! finite and within ±[`MAX_LN_COUPLING`]; mismatches are [`CgpdmError::BadSavedModel`] naming
//! the field. The assembled model
//! then goes through the same validation as a new one (kernels accept their inputs, couplings
//! positive with at least one expert per part, sequences fit the frames, inducing inputs of the
//! right width) and its predictor is factorised (from the statistics, for a compact model).

use std::path::Path;

use faer::{Mat, MatRef};
use gp_kernels::AnyKernel;
use gpdm::Sequences;
use gpdm::lagged::LaggedIndex;
use serde::{Deserialize, Serialize};

use crate::model::{Part, Pieces, check_priors};
use crate::{Cgpdm, CgpdmError, Columns, Couplings, DynamicsWeight, Priors};

/// Format tag of a saved CGPDM.
pub const FORMAT: &str = "cgpdm";
/// The newest format version this library writes and reads (it reads every version from 1):
/// models with learned dynamics gains.
pub const FORMAT_VERSION: u32 = 4;

/// The format version of a sparse or compact model with fixed dynamics gains.
pub const SPARSE_FORMAT_VERSION: u32 = 3;

/// The format version of a dense model with its training data.
pub const DENSE_FORMAT_VERSION: u32 = 2;

/// The largest |ln σ²_{m,r}| a saved coupling may have: σ² between e^-300 and e^300 (about
/// 1e-130 to 1e130), so that every relative coupling σ²_rr/σ²_mr stays a finite number. A fit
/// never comes near it; a value beyond it is a damaged file.
pub const MAX_LN_COUPLING: f64 = 300.0;

/// The serialised form of the column set ([`crate::Columns`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedColumns {
    /// Names of all columns of the training matrix.
    pub names: Vec<String>,
    /// Training mean of each column.
    pub means: Vec<f64>,
}

/// A matrix in a saved model: its shape and its entries row by row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedMatrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// The rows·cols entries, row by row.
    pub values: Vec<f64>,
}

impl SavedMatrix {
    /// The saved form of `m`.
    pub fn of(m: MatRef<'_, f64>) -> Self {
        Self {
            rows: m.nrows(),
            cols: m.ncols(),
            values: rows_of(m),
        }
    }

    /// The matrix, with its shape checked against its entries (`what` names it in errors).
    ///
    /// # Errors
    /// [`CgpdmError::BadSavedModel`] on a shape that overflows or does not fit the entries,
    /// or a non-finite entry.
    pub fn to_mat(&self, what: &str) -> Result<Mat<f64>, CgpdmError> {
        matrix(what, &self.values, self.rows, self.cols)
    }
}

/// What a compact model keeps of a part instead of its data and latents (see
/// [`crate::compact`]): the sufficient statistics of its two sparse terms, its noise floor and
/// the first latent frames of each training sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedCompactPart {
    /// C of the observation term (M_Y × k, C Cᵀ = K_uf K_fu; see [`gplvm::SparseStatistics`]).
    pub observation_cross: SavedMatrix,
    /// P of the observation term (k × D_m, C P = K_uf Y^m for the centred data).
    pub observation_projected: SavedMatrix,
    /// The triangular factor R of the dynamics term's stacked expert cross covariances and
    /// outputs (k × (M·M_X + q); see [`crate::inducing`]).
    pub dynamics_factor: SavedMatrix,
    /// The noise floor ν_r of the dynamics term at the end of the fit.
    pub noise_floor: f64,
    /// The first latent frames of each training sequence (at most
    /// [`crate::compact::COMPACT_START_FRAMES`] rows × q_m each).
    pub starts: Vec<SavedMatrix>,
}

/// The serialised form of one part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedPart {
    /// The part's name.
    pub name: String,
    /// The data columns it observes (D_m of them).
    pub columns: Vec<usize>,
    /// Latent dimension q_m.
    pub latent_dim: usize,
    /// Column means (D_m).
    pub mean: Vec<f64>,
    /// Centred data Y^m, N×D_m row by row (none in a compact model).
    #[serde(default)]
    pub data: Vec<f64>,
    /// Latents X^m, N×q_m row by row (none in a compact model).
    #[serde(default)]
    pub latents: Vec<f64>,
    /// Observation kernel (with its fixed mask).
    pub observation_kernel: AnyKernel,
    /// Scales w_d of W^m (natural units), if learned.
    pub scales: Option<Vec<f64>>,
    /// Inducing inputs of a sparse observation term (M_Y × q_m; version 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observation_inducing: Option<SavedMatrix>,
    /// Inducing inputs of a sparse dynamics term (M_X × Σ p·q_m; version 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics_inducing: Option<SavedMatrix>,
    /// The compact form of the part (version 3): present exactly when the model was saved
    /// without its training data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compact: Option<SavedCompactPart>,
}

/// The serialised form of a [`Cgpdm`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedCgpdm {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`] when written by this library.
    pub format_version: u32,
    /// Frames N.
    pub n_frames: usize,
    /// Dynamics order p.
    pub order: usize,
    /// Sequence lengths (adding up to N).
    pub sequence_lengths: Vec<usize>,
    /// Priors.
    pub priors: Priors,
    /// Weight of the dynamics terms (absent in files written before it existed: `Unit`).
    #[serde(default)]
    pub dynamics_weight: DynamicsWeight,
    /// The M parts.
    pub parts: Vec<SavedPart>,
    /// `dynamics_kernels[m][r]` = k_{m,r} (M×M).
    pub dynamics_kernels: Vec<Vec<AnyKernel>>,
    /// The learned couplings: `[m][r]` = ln σ²_{m,r}, `None` (JSON `null`) where cut.
    pub learned_couplings: Vec<Vec<Option<f64>>>,
    /// The couplings in use (after any modulation), same form.
    pub couplings: Vec<Vec<Option<f64>>>,
    /// All columns of the training matrix (format version 2; absent in version 1 files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<SavedColumns>,
    /// The learned dynamics gains ln a_r, one per part (format version 4; absent where the
    /// gains are fixed at 1, as in every earlier version).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics_gain: Option<Vec<f64>>,
}

fn rows_of(m: MatRef<'_, f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.nrows() * m.ncols());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

fn bad(msg: String) -> CgpdmError {
    CgpdmError::BadSavedModel(msg)
}

fn matrix(what: &str, v: &[f64], r: usize, c: usize) -> Result<Mat<f64>, CgpdmError> {
    let len = r
        .checked_mul(c)
        .ok_or_else(|| bad(format!("{what}: {r}x{c} overflows")))?;
    if v.len() != len {
        return Err(bad(format!(
            "{what} has {} numbers, its shape {r}x{c} needs {len}",
            v.len()
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(bad(format!(
            "{what}: entry ({}, {}) is not finite",
            i / c.max(1),
            i % c.max(1)
        )));
    }
    Ok(Mat::from_fn(r, c, |i, j| v[i * c + j]))
}

fn coupling_rows(c: &Couplings) -> Vec<Vec<Option<f64>>> {
    let n = c.n_parts();
    (0..n)
        .map(|m| (0..n).map(|r| c.ln_variance(m, r)).collect())
        .collect()
}

fn couplings_from(
    what: &str,
    rows: Vec<Vec<Option<f64>>>,
    n_parts: usize,
) -> Result<Couplings, CgpdmError> {
    if rows.len() != n_parts || rows.iter().any(|r| r.len() != n_parts) {
        return Err(bad(format!("{what} must be a {n_parts}x{n_parts} matrix")));
    }
    for (m, row) in rows.iter().enumerate() {
        for (r, v) in row.iter().enumerate() {
            if let Some(v) = v.filter(|v| !v.is_finite() || v.abs() > MAX_LN_COUPLING) {
                return Err(bad(format!(
                    "{what}[{m}][{r}] = {v}: ln σ² must be finite and within ±{MAX_LN_COUPLING}"
                )));
            }
        }
    }
    Couplings::from_ln(n_parts, rows.into_iter().flatten().collect())
}

impl Cgpdm {
    /// The serialisable form of this model (version 2 for a dense model, 3 for a sparse one;
    /// a compact model stays compact, see [`Cgpdm::to_saved_compact`]).
    pub fn to_saved(&self) -> SavedCgpdm {
        self.saved_form(self.compact.as_ref().map(|c| self.compact_parts(c)))
    }

    /// The saved form, compact with the given parts (no data, no latents) or full.
    pub(crate) fn saved_form(&self, compact: Option<Vec<SavedCompactPart>>) -> SavedCgpdm {
        let n_parts = self.n_parts();
        let dense = self
            .parts
            .iter()
            .all(|p| p.inducing.is_none() && p.dynamics_inducing.is_none());
        let full = compact.is_none();
        let mut parts: Vec<SavedPart> = self
            .parts
            .iter()
            .map(|p| SavedPart {
                name: p.name.clone(),
                columns: p.columns.clone(),
                latent_dim: p.latent_dim(),
                mean: p.mean.clone(),
                data: if full {
                    rows_of(p.y.as_ref())
                } else {
                    Vec::new()
                },
                latents: if full {
                    rows_of(p.latents.as_ref())
                } else {
                    Vec::new()
                },
                observation_kernel: p.kernel.clone(),
                scales: p.scales.clone(),
                observation_inducing: p.observation_inducing().map(SavedMatrix::of),
                dynamics_inducing: p.dynamics_inducing().map(SavedMatrix::of),
                compact: None,
            })
            .collect();
        if let Some(c) = compact {
            for (p, c) in parts.iter_mut().zip(c) {
                p.compact = Some(c);
            }
        }
        SavedCgpdm {
            format: FORMAT.to_string(),
            format_version: if self.couplings.gain_learned() {
                FORMAT_VERSION
            } else if dense && full {
                DENSE_FORMAT_VERSION
            } else {
                SPARSE_FORMAT_VERSION
            },
            n_frames: self.n_frames(),
            order: self.order,
            sequence_lengths: self.sequences.lengths().to_vec(),
            priors: self.priors,
            dynamics_weight: self.dynamics_weight,
            parts,
            dynamics_kernels: (0..n_parts)
                .map(|m| {
                    (0..n_parts)
                        .map(|r| self.dynamics[m * n_parts + r].clone())
                        .collect()
                })
                .collect(),
            learned_couplings: coupling_rows(&self.learned),
            couplings: coupling_rows(&self.couplings),
            columns: Some(SavedColumns {
                names: self.columns.names.clone(),
                means: self.columns.means.clone(),
            }),
            dynamics_gain: self
                .couplings
                .gain_learned()
                .then(|| (0..n_parts).map(|r| self.couplings.ln_gain(r)).collect()),
        }
    }

    /// A model from its saved form, with every shape checked.
    ///
    /// # Errors
    /// [`CgpdmError::UnknownFormatVersion`]; [`CgpdmError::BadSavedModel`] on a wrong tag, a
    /// shape mismatch, a non-finite number or a coupling out of range; [`CgpdmError::BadColumns`]
    /// for a column set that does not fit the parts; and every error of building a model
    /// (invalid kernels, couplings, sequences, a factorisation failure).
    pub fn from_saved(s: SavedCgpdm) -> Result<Self, CgpdmError> {
        if s.format != FORMAT {
            return Err(bad(format!(
                "format tag is {:?}, expected {FORMAT:?}",
                s.format
            )));
        }
        if !(1..=FORMAT_VERSION).contains(&s.format_version) {
            return Err(CgpdmError::UnknownFormatVersion {
                found: s.format_version,
                supported: FORMAT_VERSION,
            });
        }
        let columns = match (s.format_version, s.columns) {
            (1, _) => None,
            (_, None) => {
                return Err(bad(format!(
                    "format version {} needs `columns`",
                    s.format_version
                )));
            }
            (_, Some(c)) => Some(Columns::new(c.names, c.means)?),
        };
        let n_parts = s.parts.len();
        if n_parts == 0 {
            return Err(CgpdmError::NoParts);
        }
        if !(1..=2).contains(&s.order) {
            return Err(CgpdmError::InvalidOrder(s.order));
        }
        check_priors(&s.priors)?;
        let n = s.n_frames;
        let sequences = Sequences::new(s.sequence_lengths, n, s.order)?;
        let lagged = LaggedIndex::new(&sequences, s.order)?;
        let compact = s.parts.iter().any(|p| p.compact.is_some());
        if compact && s.parts.iter().any(|p| p.compact.is_none()) {
            return Err(bad(
                "some parts are compact and some are not: a model is compact as a whole".into(),
            ));
        }
        let mut seen = std::collections::HashMap::new();
        let mut parts = Vec::with_capacity(n_parts);
        let mut compact_parts = Vec::new();
        for (m, p) in s.parts.into_iter().enumerate() {
            let d = p.columns.len();
            let what = |f: &str| format!("part {m} ({}) {f}", p.name);
            if d == 0 {
                return Err(bad(what("has no data columns")));
            }
            for &c in &p.columns {
                if let Some(first) = seen.insert(c, m) {
                    return Err(CgpdmError::OverlappingParts {
                        column: c,
                        first,
                        second: m,
                    });
                }
            }
            if p.latent_dim == 0 || p.latent_dim > d {
                return Err(bad(what(&format!(
                    "latent dimension {} with {d} columns",
                    p.latent_dim
                ))));
            }
            if p.mean.len() != d {
                return Err(bad(what(&format!(
                    "mean has {} entries, D = {d}",
                    p.mean.len()
                ))));
            }
            if p.mean.iter().any(|v| !v.is_finite()) {
                return Err(bad(what("mean is not finite")));
            }
            if let Some(w) = &p.scales {
                if w.len() != d {
                    return Err(bad(what(&format!(
                        "scales have {} entries, D = {d}",
                        w.len()
                    ))));
                }
                if w.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(bad(what("scales must be positive and finite")));
                }
            }
            // A compact part has neither data nor latents.
            let rows = if compact { 0 } else { n };
            let y = matrix(&what("data"), &p.data, rows, d)?;
            let latents = matrix(&what("latents"), &p.latents, rows, p.latent_dim)?;
            let inducing = |z: &Option<SavedMatrix>, f: &str| {
                z.as_ref().map(|z| z.to_mat(&what(f))).transpose()
            };
            let obs_inducing = inducing(&p.observation_inducing, "observation_inducing")?;
            let dyn_inducing = inducing(&p.dynamics_inducing, "dynamics_inducing")?;
            p.observation_kernel
                .validate()
                .map_err(|source| CgpdmError::Kernel {
                    place: format!("observation kernel of part {m}"),
                    source,
                })?;
            parts.push(Part {
                name: p.name,
                columns: p.columns,
                mean: p.mean,
                y,
                latents,
                kernel: p.observation_kernel,
                scales: p.scales,
                inducing: obs_inducing,
                dynamics_inducing: dyn_inducing,
            });
            compact_parts.extend(p.compact);
        }
        if s.dynamics_kernels.len() != n_parts
            || s.dynamics_kernels.iter().any(|r| r.len() != n_parts)
        {
            return Err(bad(format!(
                "dynamics_kernels must be a {n_parts}x{n_parts} matrix"
            )));
        }
        let dynamics: Vec<AnyKernel> = s.dynamics_kernels.into_iter().flatten().collect();
        let mut learned = couplings_from("learned_couplings", s.learned_couplings, n_parts)?;
        let mut couplings = couplings_from("couplings", s.couplings, n_parts)?;
        if let Some(gains) = s.dynamics_gain {
            if gains.len() != n_parts {
                return Err(bad(format!(
                    "dynamics_gain has {} values for {n_parts} parts",
                    gains.len()
                )));
            }
            for (r, &g) in gains.iter().enumerate() {
                if !g.is_finite() || g.abs() > MAX_LN_COUPLING {
                    return Err(bad(format!(
                        "dynamics_gain[{r}] = {g}: ln a must be finite and within ±{MAX_LN_COUPLING}"
                    )));
                }
                for c in [&mut learned, &mut couplings] {
                    c.set_ln_gain(r, g);
                }
            }
            learned = learned.with_gain_learned(true);
            couplings = couplings.with_gain_learned(true);
        }
        if let Some(cols) = &columns {
            if let Some((m, &c)) = parts
                .iter()
                .enumerate()
                .find_map(|(m, p)| p.columns.iter().find(|&&c| c >= cols.len()).map(|c| (m, c)))
            {
                return Err(CgpdmError::BadColumns(format!(
                    "part {m} uses column {c}, the file names {} columns",
                    cols.len()
                )));
            }
        }
        let pieces = Pieces {
            parts,
            dynamics,
            couplings,
            learned,
            sequences,
            lagged,
            order: s.order,
            priors: s.priors,
            dynamics_weight: s.dynamics_weight,
        };
        let mut model = if compact {
            Self::from_compact_parts(Self::assemble_checked(pieces)?, compact_parts)?
        } else {
            Self::assemble(pieces)?
        };
        if let Some(cols) = columns {
            model.columns = cols;
        }
        Ok(model)
    }

    /// The model as a JSON string.
    ///
    /// # Errors
    /// [`CgpdmError::Json`] if serialisation fails (cannot happen for a checked model, whose
    /// numbers are finite).
    pub fn to_json(&self) -> Result<String, CgpdmError> {
        Ok(serde_json::to_string(&self.to_saved())?)
    }

    /// A model from a JSON string.
    ///
    /// # Errors
    /// [`CgpdmError::Json`] on malformed JSON (serde's message has line and column), and the
    /// errors of [`Cgpdm::from_saved`].
    pub fn from_json(json: &str) -> Result<Self, CgpdmError> {
        let s: SavedCgpdm = serde_json::from_str(json)?;
        Self::from_saved(s)
    }

    /// Writes the model as JSON to `path`: to a temporary file in the same directory, renamed
    /// into place once complete (`atomic_write_file`), so an existing file is replaced whole or
    /// not at all, keeping its permissions.
    ///
    /// # Errors
    /// [`CgpdmError::File`] on a write failure (with the path).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), CgpdmError> {
        write_atomic(path.as_ref(), self.to_json()?.as_bytes())
    }

    /// Reads a model from a JSON file written by [`Cgpdm::save`].
    ///
    /// # Errors
    /// [`CgpdmError::File`] on a read failure, and the errors of [`Cgpdm::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CgpdmError> {
        let path = path.as_ref();
        let s = std::fs::read_to_string(path).map_err(|source| CgpdmError::File {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json(&s)
    }
}

/// Writes `bytes` to `path`: to a temporary file in the same directory, renamed into place once
/// complete (`atomic_write_file`), so an existing file is replaced whole or not at all, keeping
/// its permissions.
///
/// # Errors
/// [`CgpdmError::File`] on a write failure (with the path).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CgpdmError> {
    use std::io::Write;
    // A directory is refused before a temporary file exists (a failed rename would leave it).
    let open = |p: &Path| match p.is_dir() {
        true => Err(std::io::Error::from(std::io::ErrorKind::IsADirectory)),
        false => atomic_write_file::AtomicWriteFile::open(p),
    };
    open(path)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.commit()))
        .map_err(|source| CgpdmError::File {
            path: path.display().to_string(),
            source,
        })
}
