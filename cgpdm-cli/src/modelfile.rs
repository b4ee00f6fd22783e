//! The model file `cgpdm fit` writes: the library's saved model ([`cgpdm::SavedCgpdm`], which
//! holds the training matrix's column names and means) inside a wrapper that adds what the
//! command line needs to write motion back in the recording's format (the BVH skeleton, the
//! root start, the marker layout) and a summary of the fit.
//!
//! Version 2 (written now) leaves the column set to the library's model; version 1 files (with
//! `columns` and `fixed_columns` in the wrapper) still load. Everything is checked at load,
//! naming the field: the library's model (shapes, finite numbers, couplings in range), the
//! skeleton (parents, channels, names), the root start (up axis), the marker layout, and that
//! the model's columns are those the skeleton or marker layout writes (a renamed or dropped
//! joint is found here, not when BVH is written).

use std::path::Path;

use cgpdm::{Cgpdm, SavedCgpdm, SavedColumns};
use io_mocap::recording::Format;
use serde::{Deserialize, Serialize};

use crate::CliError;
use crate::input::{SavedFormat, SavedKind, SavedMarkers, SavedRootStart, SavedSkeleton};

/// Format tag of the wrapper.
pub const FORMAT: &str = "cgpdm-cli-model";
/// Version of the wrapper written by this program (it reads versions 1 and 2).
pub const VERSION: u32 = 2;

/// Where the training data came from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Source {
    /// Kind of the recordings.
    pub kind: SavedKind,
    /// File names as given.
    pub files: Vec<String>,
    /// Down-sampling factor (every k-th frame kept).
    pub downsample: usize,
    /// Seconds per frame of the training data (after down-sampling).
    pub frame_time: f64,
    /// Name of each training sequence.
    pub sequence_names: Vec<String>,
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

impl Source {
    /// The origin of the recordings `rec`, read with down-sampling `downsample`.
    pub fn of(rec: &crate::input::Recording, downsample: usize) -> Self {
        Self {
            kind: SavedKind::of(rec.kind),
            files: rec.files.iter().map(|f| f.display().to_string()).collect(),
            downsample,
            frame_time: rec.frame_time,
            sequence_names: rec.sequence_names.clone(),
        }
    }
}

impl FitSummary {
    /// The summary of the fit `report` with `options` (at most `max_iterations` iterations,
    /// `seconds` of wall-clock time, `legacy` with `--legacy`).
    pub fn of(
        report: &cgpdm::FitReport,
        options: &cgpdm::FitOptions,
        max_iterations: usize,
        seconds: f64,
        legacy: bool,
    ) -> Self {
        Self {
            max_iterations,
            iterations: report.optim.iterations,
            evaluations: report.optim.evaluations,
            initial_objective: report.initial_value,
            final_objective: report.final_value,
            stop: report.stop_description(),
            converged: report.converged(),
            convergence: report.convergence.map(|r| {
                format!(
                    "relative change ≤ {:e} over {} iterations",
                    r.relative_change, r.window
                )
            }),
            legacy,
            anneal: report
                .anneal
                .iter()
                .map(|a| (a.weight, a.iterations))
                .collect(),
            back_constraint: options.back_constraint.map(|b| b.describe()),
            seconds,
            free_parameters: report.n_free,
        }
    }
}

/// The whole file (version 2).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The training data's origin.
    pub source: Source,
    /// BVH skeleton (BVH recordings only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skeleton: Option<SavedSkeleton>,
    /// Where generated motion starts (BVH and C3D marker recordings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_start: Option<SavedRootStart>,
    /// The marker layout (C3D marker recordings only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub markers: Option<SavedMarkers>,
    /// The fit.
    pub fit: Option<FitSummary>,
    /// The library's saved model (with the column set).
    pub model: SavedCgpdm,
}

/// A column of a version 1 file that no part models, with its training mean.
#[derive(Debug, Clone, Deserialize)]
struct FixedColumn {
    column: usize,
    value: f64,
}

/// A version 1 file: the column names and the unmodelled columns' means in the wrapper.
#[derive(Debug, Clone, Deserialize)]
struct ModelFileV1 {
    source: Source,
    columns: Vec<String>,
    fixed_columns: Vec<FixedColumn>,
    skeleton: Option<SavedSkeleton>,
    root_start: Option<SavedRootStart>,
    fit: Option<FitSummary>,
    model: SavedCgpdm,
}

impl ModelFileV1 {
    /// The same model as a version 2 file: the column set moves into the library's model.
    fn upgrade(self) -> Result<ModelFile, String> {
        let n = self.columns.len();
        let mut means: Vec<Option<f64>> = vec![None; n];
        for (i, f) in self.fixed_columns.iter().enumerate() {
            if f.column >= n || !f.value.is_finite() {
                return Err(format!(
                    "fixed_columns[{i}]: column {} of {n}, value {}",
                    f.column, f.value
                ));
            }
            means[f.column] = Some(f.value);
        }
        for (m, p) in self.model.parts.iter().enumerate() {
            for (&c, &v) in p.columns.iter().zip(&p.mean) {
                let slot = means.get_mut(c).ok_or_else(|| {
                    format!("part {m} uses column {c}, the file names {n} columns")
                })?;
                *slot = Some(v);
            }
        }
        let means = means
            .iter()
            .enumerate()
            .map(|(c, m)| m.ok_or_else(|| format!("column {c} is in no part and not fixed")))
            .collect::<Result<Vec<f64>, String>>()?;
        let mut model = self.model;
        model.format_version = model.format_version.max(2);
        model.columns = Some(SavedColumns {
            names: self.columns,
            means,
        });
        Ok(ModelFile {
            format: FORMAT.into(),
            version: VERSION,
            source: self.source,
            skeleton: self.skeleton,
            root_start: self.root_start,
            markers: None,
            fit: self.fit,
            model,
        })
    }
}

/// A loaded model file: the wrapper, the model built from it and the recording's format.
pub struct Loaded {
    /// The wrapper.
    pub file: ModelFile,
    /// The model.
    pub model: Cgpdm,
    /// How generated frames are written back.
    pub format: Format,
}

impl ModelFile {
    /// The file as compact JSON (bit-exact numbers).
    pub fn to_bytes(&self) -> Result<Vec<u8>, CliError> {
        serde_json::to_vec(self)
            .map_err(|e| CliError::new(format!("cannot encode the model as JSON: {e}")))
    }
}

/// The error for a damaged file of kind `what` at `path`: `PATH: not a usable cgpdm WHAT: …`.
fn corrupt<'a>(path: &'a Path, what: &'static str) -> impl Fn(String) -> CliError + Copy + 'a {
    move |msg| {
        CliError::new(format!(
            "{}: not a usable cgpdm {what}: {msg}",
            path.display()
        ))
    }
}

/// The JSON value of the file at `path` (read errors name the path, JSON errors go through
/// `corrupt`).
fn read_json(
    path: &Path,
    corrupt: &impl Fn(String) -> CliError,
) -> Result<serde_json::Value, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::new(format!("{}: cannot read: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| corrupt(format!("invalid JSON ({e})")))
}

/// Reads a model file: the wrapper written by `cgpdm fit` (version 1 or 2), or a bare model
/// saved by the library (`Cgpdm::save`), which is taken as a CSV model of its columns.
pub fn load(path: &Path) -> Result<Loaded, CliError> {
    let corrupt = corrupt(path, "model file");
    let value = read_json(path, &corrupt)?;
    let format = value
        .get("format")
        .and_then(|f| f.as_str())
        .unwrap_or("")
        .to_string();
    let file = if format == FORMAT {
        let version = value.get("version").and_then(serde_json::Value::as_u64);
        match version {
            Some(2) => {
                serde_json::from_value::<ModelFile>(value).map_err(|e| corrupt(e.to_string()))?
            }
            Some(1) => serde_json::from_value::<ModelFileV1>(value)
                .map_err(|e| corrupt(e.to_string()))?
                .upgrade()
                .map_err(corrupt)?,
            other => {
                return Err(corrupt(format!(
                    "file version {}, this program reads versions 1 and {VERSION}",
                    other.map_or("(none)".to_string(), |v| v.to_string())
                )));
            }
        }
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
    let kind = file.source.kind.kind();
    let format = SavedFormat {
        skeleton: file.skeleton.clone(),
        root_start: file.root_start,
        markers: file.markers.clone(),
    }
    .to_format(kind)
    .map_err(|e| corrupt(e.0))?;
    format
        .check_columns(model.columns().names())
        .map_err(|e| corrupt(e.to_string()))?;
    if file.source.sequence_names.len() != file.model.sequence_lengths.len() {
        return Err(corrupt(format!(
            "source.sequence_names: {} names for {} sequences",
            file.source.sequence_names.len(),
            file.model.sequence_lengths.len()
        )));
    }
    if !(file.source.frame_time.is_finite() && file.source.frame_time > 0.0) {
        return Err(corrupt(format!(
            "source.frame_time {} is not a positive number",
            file.source.frame_time
        )));
    }
    Ok(Loaded {
        file,
        model,
        format,
    })
}

/// A wrapper for a bare library model: a CSV model of its columns.
fn bare(path: &Path, model: SavedCgpdm) -> ModelFile {
    let n_seq = model.sequence_lengths.len();
    ModelFile {
        format: FORMAT.into(),
        version: VERSION,
        source: Source {
            kind: SavedKind::Csv,
            files: vec![path.display().to_string()],
            downsample: 1,
            frame_time: 1.0,
            sequence_names: (0..n_seq).map(|s| format!("sequence {s}")).collect(),
        },
        skeleton: None,
        root_start: None,
        markers: None,
        fit: None,
        model,
    }
}

/// Format tag of a primitive file (`cgpdm extract`).
pub const PRIMITIVE_FORMAT: &str = "cgpdm-cli-primitive";
/// Version of the primitive file written by this program (the only one it reads).
pub const PRIMITIVE_VERSION: u32 = 1;

/// A primitive file: one part of a model ([`cgpdm::Primitive`]) with the recording metadata of
/// the model file it came from (its source, skeleton, root start, marker layout), so that a
/// composition of primitives of one model writes motion as that model does.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PrimitiveFile {
    /// Always [`PRIMITIVE_FORMAT`].
    pub format: String,
    /// [`PRIMITIVE_VERSION`].
    pub version: u32,
    /// The source model's training data.
    pub source: Source,
    /// BVH skeleton of the source model (BVH recordings only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skeleton: Option<SavedSkeleton>,
    /// Where the source model's generated motion starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_start: Option<SavedRootStart>,
    /// The source model's marker layout (C3D marker recordings only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub markers: Option<SavedMarkers>,
    /// The library's primitive.
    pub primitive: cgpdm::SavedPrimitive,
}

/// A loaded primitive file: the wrapper and the checked primitive.
pub struct LoadedPrimitive {
    /// The wrapper.
    pub file: PrimitiveFile,
    /// The primitive.
    pub primitive: cgpdm::Primitive,
}

/// Reads a primitive file written by `cgpdm extract`, checking the wrapper and the primitive
/// (every error names the file and the field).
pub fn load_primitive(path: &Path) -> Result<LoadedPrimitive, CliError> {
    let corrupt = corrupt(path, "primitive file");
    let value = read_json(path, &corrupt)?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("");
    if format != PRIMITIVE_FORMAT {
        return Err(corrupt(format!(
            "format tag `{format}` (expected `{PRIMITIVE_FORMAT}` from `cgpdm extract`)"
        )));
    }
    match value.get("version").and_then(serde_json::Value::as_u64) {
        Some(v) if v == u64::from(PRIMITIVE_VERSION) => {}
        other => {
            return Err(corrupt(format!(
                "file version {}, this program reads version {PRIMITIVE_VERSION}",
                other.map_or("(none)".to_string(), |v| v.to_string())
            )));
        }
    }
    let file: PrimitiveFile = serde_json::from_value(value).map_err(|e| corrupt(e.to_string()))?;
    if !(file.source.frame_time.is_finite() && file.source.frame_time > 0.0) {
        return Err(corrupt(format!(
            "source.frame_time {} is not a positive number",
            file.source.frame_time
        )));
    }
    let primitive =
        cgpdm::Primitive::from_saved(file.primitive.clone()).map_err(|e| corrupt(e.to_string()))?;
    Ok(LoadedPrimitive { file, primitive })
}
