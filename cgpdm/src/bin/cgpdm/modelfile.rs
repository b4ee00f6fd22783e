//! The model file `cgpdm fit` writes: the library's saved model ([`cgpdm::SavedCgpdm`]) inside a
//! wrapper that adds what the command line needs to write motion back (column names, the
//! skeleton, the root start, values of columns no part models) and a summary of the fit.

use std::path::Path;

use cgpdm::{Cgpdm, SavedCgpdm};
use serde::{Deserialize, Serialize};

use crate::CliError;
use crate::input::{Kind, SavedRootStart, SavedSkeleton};

/// Format tag of the wrapper.
pub const FORMAT: &str = "cgpdm-cli-model";
/// Version of the wrapper written by this program.
pub const VERSION: u32 = 1;

/// Where the training data came from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Source {
    /// Kind of the recordings.
    pub kind: Kind,
    /// File names as given.
    pub files: Vec<String>,
    /// Down-sampling factor (every k-th frame kept).
    pub downsample: usize,
    /// Seconds per frame of the training data (after down-sampling).
    pub frame_time: f64,
    /// Name of each training sequence.
    pub sequence_names: Vec<String>,
}

/// A column of the recording that no part models: generated motion holds its training mean.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FixedColumn {
    /// Index into [`ModelFile::columns`].
    pub column: usize,
    /// Training mean.
    pub value: f64,
}

/// What the fit did.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitSummary {
    /// Iteration limit asked for.
    pub max_iterations: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Negative log posterior before the fit.
    pub initial_objective: f64,
    /// Negative log posterior after the fit.
    pub final_objective: f64,
    /// Why the optimiser stopped (`converged: …` or `iteration limit`, …).
    pub stop: String,
    /// Whether it stopped by a convergence test (absent in older files: false).
    #[serde(default)]
    pub converged: bool,
    /// The convergence rule it ran with (`None`: none; absent in older files).
    #[serde(default)]
    pub convergence: Option<String>,
    /// Fitted with `--legacy` (absent in older files: false). The model's own settings (priors,
    /// kernels and their fixed parameters, dynamics weight) are in [`ModelFile::model`].
    #[serde(default)]
    pub legacy: bool,
    /// The annealing stages before the final fit: (weight, iterations) (absent in older files).
    #[serde(default)]
    pub anneal: Vec<(f64, usize)>,
    /// The back-constraint the latents were learned with (`linear`, `rbf:SCALE`; `None`: free
    /// latents; absent in older files).
    #[serde(default)]
    pub back_constraint: Option<String>,
    /// Wall-clock seconds of the fit.
    pub seconds: f64,
    /// Number of free parameters.
    pub free_parameters: usize,
}

/// The whole file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The training data's origin.
    pub source: Source,
    /// Names of all columns of the training matrix (the library's part columns index these).
    pub columns: Vec<String>,
    /// Columns no part models.
    pub fixed_columns: Vec<FixedColumn>,
    /// BVH skeleton (BVH recordings only).
    pub skeleton: Option<SavedSkeleton>,
    /// Where generated BVH starts (BVH recordings only).
    pub root_start: Option<SavedRootStart>,
    /// The fit.
    pub fit: Option<FitSummary>,
    /// The library's saved model.
    pub model: SavedCgpdm,
}

/// A loaded model file: the wrapper and the model built from it.
pub struct Loaded {
    /// The wrapper.
    pub file: ModelFile,
    /// The model.
    pub model: Cgpdm,
}

impl ModelFile {
    /// Writes the file as compact JSON (bit-exact numbers).
    pub fn save(&self, path: &Path) -> Result<(), CliError> {
        let text = serde_json::to_string(self)
            .map_err(|e| CliError::new(format!("cannot encode the model as JSON: {e}")))?;
        std::fs::write(path, text)
            .map_err(|e| CliError::new(format!("{}: cannot write: {e}", path.display())))
    }
}

/// Reads a model file: the wrapper written by `cgpdm fit`, or a bare model saved by the
/// library (`Cgpdm::save`), which gets generic column names and no skeleton.
pub fn load(path: &Path) -> Result<Loaded, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::new(format!("{}: cannot read: {e}", path.display())))?;
    let corrupt = |msg: String| {
        CliError::new(format!(
            "{}: not a usable cgpdm model file: {msg}",
            path.display()
        ))
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| corrupt(format!("invalid JSON ({e})")))?;
    let format = value
        .get("format")
        .and_then(|f| f.as_str())
        .unwrap_or("")
        .to_string();
    let file = if format == FORMAT {
        let version = value
            .get("version")
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(0);
        if version != u64::from(VERSION) {
            return Err(corrupt(format!(
                "file version {version}, this program reads version {VERSION}"
            )));
        }
        serde_json::from_value::<ModelFile>(value).map_err(|e| corrupt(e.to_string()))?
    } else if format == cgpdm::save::FORMAT {
        let model: SavedCgpdm =
            serde_json::from_value(value).map_err(|e| corrupt(e.to_string()))?;
        bare(path, model)
    } else {
        return Err(corrupt(format!(
            "format tag `{format}` (expected `{FORMAT}` from `cgpdm fit` or `{}` from the library)",
            cgpdm::save::FORMAT
        )));
    };
    let model = Cgpdm::from_saved(file.model.clone()).map_err(|e| corrupt(e.to_string()))?;
    let n_cols = file.columns.len();
    for (m, part) in model.parts().iter().enumerate() {
        if let Some(&c) = part.columns().iter().find(|&&c| c >= n_cols) {
            return Err(corrupt(format!(
                "part {m} uses column {c}, the file names {n_cols} columns"
            )));
        }
    }
    if let Some(f) = file
        .fixed_columns
        .iter()
        .find(|f| f.column >= n_cols || !f.value.is_finite())
    {
        return Err(corrupt(format!(
            "fixed column {} is out of range or not finite",
            f.column
        )));
    }
    if file.source.sequence_names.len() != file.model.sequence_lengths.len() {
        return Err(corrupt(format!(
            "{} sequence names for {} sequences",
            file.source.sequence_names.len(),
            file.model.sequence_lengths.len()
        )));
    }
    if !(file.source.frame_time.is_finite() && file.source.frame_time > 0.0) {
        return Err(corrupt(format!(
            "frame time {} is not a positive number",
            file.source.frame_time
        )));
    }
    if file.skeleton.is_some() != file.root_start.is_some() {
        return Err(corrupt(
            "a skeleton needs a root start and the other way round".into(),
        ));
    }
    Ok(Loaded { file, model })
}

/// A wrapper for a bare library model: columns named `part.1`, `part.2`, ….
fn bare(path: &Path, model: SavedCgpdm) -> ModelFile {
    let n_cols = model
        .parts
        .iter()
        .flat_map(|p| p.columns.iter())
        .map(|&c| c + 1)
        .max()
        .unwrap_or(0);
    let mut columns: Vec<String> = (0..n_cols).map(|c| format!("column{c}")).collect();
    let mut used = vec![false; n_cols];
    for p in &model.parts {
        for (j, &c) in p.columns.iter().enumerate() {
            columns[c] = format!("{}.{}", p.name, j + 1);
            used[c] = true;
        }
    }
    let fixed_columns = (0..n_cols)
        .filter(|&c| !used[c])
        .map(|column| FixedColumn { column, value: 0.0 })
        .collect();
    let n_seq = model.sequence_lengths.len();
    ModelFile {
        format: FORMAT.into(),
        version: VERSION,
        source: Source {
            kind: Kind::Csv,
            files: vec![path.display().to_string()],
            downsample: 1,
            frame_time: 1.0,
            sequence_names: (0..n_seq).map(|s| format!("sequence {s}")).collect(),
        },
        columns,
        fixed_columns,
        skeleton: None,
        root_start: None,
        fit: None,
        model,
    }
}
