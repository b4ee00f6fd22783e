//! Saving and loading a fitted [`Gpdm`] as JSON.
//!
//! The file holds a format tag and version ([`FORMAT`], [`FORMAT_VERSION`]), the
//! shapes (N, D, q), the centred data and its mean, the latents, both kernels
//! (with their fixed masks), W, the sequence lengths, every setting and the inducing inputs
//! of the sparse terms. Matrices are stored row by row.
//!
//! **Versions.** A model with dense terms is written as version 1, the format of the
//! earlier releases, which they still read. A model with a sparse term is written as version
//! 2, which adds `observation_inducing` (M_Y×q) and `dynamics_inducing` (M_X × p·q), row by
//! row; a reader that knows only version 1 then refuses the file instead of loading it
//! without its inducing inputs. This library reads both. Numbers are written with serde_json's `float_roundtrip`,
//! so a loaded model has bit-identical parameters and objective.
//!
//! Loading checks, before building anything, that the version is known and that
//! every array has the length its declared shape implies (with overflow-checked
//! products); mismatches are [`GpdmError::BadSavedModel`] or
//! [`GpdmError::UnknownFormatVersion`]; the assembled model then goes through the
//! same validation as a new one.

use faer::Mat;
use gp_kernels::AnyKernel;
use gplvm::Hyperprior;
use serde::{Deserialize, Serialize};

use crate::model::{DynamicsWeight, GpdmParts};
use crate::{Gpdm, GpdmError, Sequences};

/// Format tag of a saved GPDM.
pub const FORMAT: &str = "gpdm";
/// The newest format version, written for models with a sparse term (dense models are
/// written as version 1); this library reads versions 1 to this one.
pub const FORMAT_VERSION: u32 = 2;

/// The serialised form of a [`Gpdm`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedGpdm {
    /// Always [`FORMAT`].
    pub format: String,
    /// 1 for a dense model, [`FORMAT_VERSION`] for a model with a sparse term.
    pub format_version: u32,
    /// Frames N.
    pub n: usize,
    /// Data dimension D.
    pub d: usize,
    /// Latent dimension q.
    pub q: usize,
    /// Dynamics order.
    pub order: usize,
    /// Centred data, N×D row by row.
    pub y_centered: Vec<f64>,
    /// Data mean (D).
    pub mean: Vec<f64>,
    /// Latents, N×q row by row.
    pub x: Vec<f64>,
    /// Observation kernel.
    pub observation_kernel: AnyKernel,
    /// Dynamics kernel.
    pub dynamics_kernel: AnyKernel,
    /// W (D), if learned.
    pub w: Option<Vec<f64>>,
    /// Sequence lengths.
    pub sequence_lengths: Vec<usize>,
    /// Hyperprior.
    pub hyperprior: Hyperprior,
    /// Dynamics weight.
    pub dynamics_weight: DynamicsWeight,
    /// ε².
    pub initial_prior_variance: f64,
    /// Inducing inputs of a sparse observation term, M_Y×q row by row (version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observation_inducing: Option<Vec<f64>>,
    /// Inducing inputs of a sparse dynamics term, M_X × p·q row by row (version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics_inducing: Option<Vec<f64>>,
}

fn rows_of(m: faer::MatRef<'_, f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.nrows() * m.ncols());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

fn matrix(what: &str, v: &[f64], r: usize, c: usize) -> Result<Mat<f64>, GpdmError> {
    let len = r
        .checked_mul(c)
        .ok_or_else(|| GpdmError::BadSavedModel(format!("{what}: {r}x{c} overflows")))?;
    if v.len() != len {
        return Err(GpdmError::BadSavedModel(format!(
            "{what} has {} numbers, its shape {r}x{c} needs {len}",
            v.len()
        )));
    }
    Ok(Mat::from_fn(r, c, |i, j| v[i * c + j]))
}

/// Inducing inputs stored row by row with `width` columns: at least one row, a whole number
/// of rows.
fn inducing(what: &str, v: Option<&[f64]>, width: usize) -> Result<Option<Mat<f64>>, GpdmError> {
    let Some(v) = v else { return Ok(None) };
    if width == 0 || v.is_empty() || v.len() % width != 0 {
        return Err(GpdmError::BadSavedModel(format!(
            "{what} has {} numbers, not a whole number (≥ 1) of rows of width {width}",
            v.len()
        )));
    }
    matrix(what, v, v.len() / width, width).map(Some)
}

impl Gpdm {
    /// The serialisable form of this model.
    pub fn to_saved(&self) -> SavedGpdm {
        let sparse = self.observation_inducing().is_some() || self.dynamics_inducing().is_some();
        SavedGpdm {
            format: FORMAT.to_string(),
            format_version: if sparse { FORMAT_VERSION } else { 1 },
            n: self.n(),
            d: self.d(),
            q: self.q(),
            order: self.order(),
            y_centered: rows_of(self.y_centered()),
            mean: self.mean().to_vec(),
            x: rows_of(self.latents()),
            observation_kernel: self.observation_kernel().clone(),
            dynamics_kernel: self.dynamics_kernel().clone(),
            w: self.w().map(<[f64]>::to_vec),
            sequence_lengths: self.sequences().lengths().to_vec(),
            hyperprior: self.hyperprior(),
            dynamics_weight: self.dynamics_weight(),
            initial_prior_variance: self.initial_prior_variance(),
            observation_inducing: self.observation_inducing().map(rows_of),
            dynamics_inducing: self.dynamics_inducing().map(rows_of),
        }
    }

    /// A model from its saved form, with every shape checked.
    ///
    /// # Errors
    /// [`GpdmError::UnknownFormatVersion`], [`GpdmError::BadSavedModel`] on a wrong
    /// tag or a shape mismatch, and every error of [`Gpdm::from_parts`].
    pub fn from_saved(s: SavedGpdm) -> Result<Self, GpdmError> {
        if s.format != FORMAT {
            return Err(GpdmError::BadSavedModel(format!(
                "format tag is {:?}, expected {FORMAT:?}",
                s.format
            )));
        }
        if !(1..=FORMAT_VERSION).contains(&s.format_version) {
            return Err(GpdmError::UnknownFormatVersion {
                found: s.format_version,
                supported: FORMAT_VERSION,
            });
        }
        let y = matrix("y_centered", &s.y_centered, s.n, s.d)?;
        let x = matrix("x", &s.x, s.n, s.q)?;
        if s.mean.len() != s.d {
            return Err(GpdmError::BadSavedModel(format!(
                "mean has {} entries, D = {}",
                s.mean.len(),
                s.d
            )));
        }
        if let Some(w) = &s.w {
            if w.len() != s.d {
                return Err(GpdmError::BadSavedModel(format!(
                    "w has {} entries, D = {}",
                    w.len(),
                    s.d
                )));
            }
        }
        if s.format_version == 1
            && (s.observation_inducing.is_some() || s.dynamics_inducing.is_some())
        {
            return Err(GpdmError::BadSavedModel(
                "a version 1 file has no inducing inputs (they came with version 2)".into(),
            ));
        }
        let obs_z = inducing(
            "observation_inducing",
            s.observation_inducing.as_deref(),
            s.q,
        )?;
        let width = s.order.checked_mul(s.q).ok_or_else(|| {
            GpdmError::BadSavedModel(format!("order {} × q {} overflows", s.order, s.q))
        })?;
        let dyn_z = inducing("dynamics_inducing", s.dynamics_inducing.as_deref(), width)?;
        let sequences = Sequences::new(s.sequence_lengths, s.n, s.order)?;
        let mut model = Gpdm::from_parts(GpdmParts {
            y_centered: y,
            mean: s.mean,
            x,
            observation_kernel: s.observation_kernel,
            dynamics_kernel: s.dynamics_kernel,
            w: s.w,
            sequences,
            order: s.order,
            hyperprior: s.hyperprior,
            dynamics_weight: s.dynamics_weight,
            initial_prior_variance: s.initial_prior_variance,
        })?;
        model.set_inducing(obs_z, dyn_z)?;
        Ok(model)
    }

    /// The model as a JSON string.
    ///
    /// # Errors
    /// [`GpdmError::BadSavedModel`] if serialisation fails (non-finite numbers cannot occur in a checked model).
    pub fn to_json(&self) -> Result<String, GpdmError> {
        serde_json::to_string(&self.to_saved()).map_err(|e| GpdmError::BadSavedModel(e.to_string()))
    }

    /// A model from a JSON string.
    ///
    /// # Errors
    /// [`GpdmError::BadSavedModel`] on malformed JSON (with serde's line and
    /// column), and the errors of [`Gpdm::from_saved`].
    pub fn from_json(json: &str) -> Result<Self, GpdmError> {
        let s: SavedGpdm =
            serde_json::from_str(json).map_err(|e| GpdmError::BadSavedModel(e.to_string()))?;
        Self::from_saved(s)
    }

    /// Writes the model as JSON to `path`, atomically: to a temporary file in the same
    /// directory, renamed into place once complete (`atomic_write_file`), so an existing file
    /// is replaced whole or not at all, keeping its permissions.
    ///
    /// # Errors
    /// [`GpdmError::Io`] on a write failure.
    pub fn save(&self, path: &std::path::Path) -> Result<(), GpdmError> {
        use std::io::Write;
        let json = self.to_json()?;
        // A directory is refused before a temporary file exists (a failed rename would leave it).
        let open = |p: &std::path::Path| match p.is_dir() {
            true => Err(std::io::Error::from(std::io::ErrorKind::IsADirectory)),
            false => atomic_write_file::AtomicWriteFile::open(p),
        };
        open(path)
            .and_then(|mut f| f.write_all(json.as_bytes()).and_then(|()| f.commit()))
            .map_err(|e| GpdmError::Io(format!("{}: {e}", path.display())))
    }

    /// Reads a model from a JSON file.
    ///
    /// # Errors
    /// [`GpdmError::Io`] on a read failure, and the errors of [`Gpdm::from_json`].
    pub fn load(path: &std::path::Path) -> Result<Self, GpdmError> {
        let s = std::fs::read_to_string(path)
            .map_err(|e| GpdmError::Io(format!("{}: {e}", path.display())))?;
        Self::from_json(&s)
    }
}
