//! The model side of the recording → model → recording pipeline: the named columns of the
//! training matrix, which parts use them, and putting a roll-out back into all of them.
//!
//! A [`Cgpdm`] remembers every column of the matrix it was built from ([`Columns`]: names and
//! training means), not only the columns its parts observe. A column that no part uses (left
//! out on purpose, or dropped as constant by [`drop_constant_columns`]) is held at its training
//! mean when a roll-out is put back into the full column set ([`Rollout::to_matrix`],
//! [`Rollout::to_rows`]), so generated motion can be written in the recording's own format.
//!
//! ```
//! use cgpdm::{faer::Mat, Cgpdm, CgpdmConfig, FitOptions, PartSpec, drop_constant_columns};
//!
//! // Five columns: two per part and a constant one (a joint that never moves).
//! let y = Mat::from_fn(30, 5, |t, c| if c == 4 { 2.5 } else { ((t as f64) * 0.3 + c as f64).sin() });
//! let mut parts = vec![vec![0, 1], vec![2, 3, 4]];
//! let dropped = drop_constant_columns(y.as_ref(), &mut parts, 1e-6)?;
//! assert_eq!(dropped[0].column, 4);
//! let config = CgpdmConfig::new(vec![
//!     PartSpec::new("upper", parts[0].clone(), 1),
//!     PartSpec::new("lower", parts[1].clone(), 1),
//! ]);
//! let names = ["a", "b", "c", "d", "k"].map(String::from).to_vec();
//! let mut model = Cgpdm::new(y.as_ref(), config)?.with_column_names(names)?;
//! model.fit(&FitOptions::scg(5))?;
//! assert_eq!(model.part_index("lower")?, 1);
//! assert_eq!(model.unused_columns(), [4]);
//!
//! let all = model.rollout_mean(&model.training_start(), 40)?.to_matrix(&model)?;
//! assert_eq!((all.nrows(), all.ncols()), (40, 5));
//! assert!((0..40).all(|t| all[(t, 4)] == 2.5)); // held at its training mean
//! # Ok::<(), cgpdm::CgpdmError>(())
//! ```

use faer::{Mat, MatRef};

use crate::{Cgpdm, CgpdmError, Rollout};

/// All columns of a model's training matrix: names and training means (over all frames).
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    pub(crate) names: Vec<String>,
    pub(crate) means: Vec<f64>,
}

impl Columns {
    /// Generic names `column0`, `column1`, … and the column means of `y`.
    pub(crate) fn of_matrix(y: MatRef<'_, f64>) -> Self {
        let n = y.nrows().max(1) as f64;
        Columns {
            names: (0..y.ncols()).map(|c| format!("column{c}")).collect(),
            means: (0..y.ncols())
                .map(|c| (0..y.nrows()).map(|i| y[(i, c)]).sum::<f64>() / n)
                .collect(),
        }
    }

    /// What a model knows of its columns without the training matrix (saved files of format
    /// version 1): columns `0..=` the largest a part uses, named `column{c}`, a part's columns
    /// at the part's means and the others at 0.
    pub(crate) fn of_parts(parts: &[(&[usize], &[f64])]) -> Self {
        let n = parts
            .iter()
            .flat_map(|(c, _)| c.iter())
            .map(|&c| c + 1)
            .max()
            .unwrap_or(0);
        let mut means = vec![0.0; n];
        for (cols, m) in parts {
            for (&c, &v) in cols.iter().zip(m.iter()) {
                means[c] = v;
            }
        }
        Columns {
            names: (0..n).map(|c| format!("column{c}")).collect(),
            means,
        }
    }

    /// Checks names (as many as means, none empty, none twice) and means (finite).
    pub(crate) fn new(names: Vec<String>, means: Vec<f64>) -> Result<Self, CgpdmError> {
        let bad = |msg: String| CgpdmError::BadColumns(msg);
        if names.len() != means.len() {
            return Err(bad(format!(
                "{} column names for {} columns",
                names.len(),
                means.len()
            )));
        }
        let mut seen = std::collections::HashMap::new();
        for (c, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(bad(format!("column {c} has an empty name")));
            }
            if let Some(first) = seen.insert(n.as_str(), c) {
                return Err(bad(format!("columns {first} and {c} are both named `{n}`")));
            }
        }
        if let Some(c) = means.iter().position(|m| !m.is_finite()) {
            return Err(bad(format!(
                "the mean of column {c} (`{}`) is {}",
                names[c], means[c]
            )));
        }
        Ok(Columns { names, means })
    }

    /// Number of columns.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when there are no columns.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Training mean of every column (what a column no part uses is held at).
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Index of the column called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// A column [`drop_constant_columns`] removed from a part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantColumn {
    /// The part it was removed from.
    pub part: usize,
    /// The column (of the data matrix).
    pub column: usize,
    /// Its standard deviation over the frames (below the threshold).
    pub std: f64,
}

/// Removes from each part's column list the columns of `y` whose standard deviation over all
/// frames, `sqrt(Σ_i (y_ic − ȳ_c)² / N)`, is below `min_std`. Constant channels (joints that never
/// move, offsets an exporter repeats as channels) carry nothing a GP can learn and make the
/// observation likelihood degenerate. Returns what was removed, in part and column order; a
/// model built afterwards holds those columns at their training mean.
///
/// # Errors
/// [`CgpdmError::InvalidSetting`] for a `min_std` that is negative or not finite or a column out of
/// range; [`CgpdmError::ConstantPart`] when every column of a part is below the threshold (the
/// lists are then left unchanged).
pub fn drop_constant_columns(
    y: MatRef<'_, f64>,
    parts: &mut [Vec<usize>],
    min_std: f64,
) -> Result<Vec<ConstantColumn>, CgpdmError> {
    if !(min_std.is_finite() && min_std >= 0.0) {
        return Err(CgpdmError::setting(
            "min_std",
            format!("the constant-column threshold must be a finite number ≥ 0, got {min_std}"),
        ));
    }
    let n = y.nrows().max(1) as f64;
    let std = |c: usize| {
        let mean = (0..y.nrows()).map(|i| y[(i, c)]).sum::<f64>() / n;
        ((0..y.nrows())
            .map(|i| (y[(i, c)] - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let mut dropped = Vec::new();
    for (part, cols) in parts.iter().enumerate() {
        if let Some(&c) = cols.iter().find(|&&c| c >= y.ncols()) {
            return Err(CgpdmError::setting(
                "parts",
                format!(
                    "part {part}: column {c} out of range: the data has {} columns",
                    y.ncols()
                ),
            ));
        }
        let before = dropped.len();
        for &column in cols {
            let s = std(column);
            // A NaN s.d. (a NaN column) counts as constant too.
            if s < min_std || s.is_nan() {
                dropped.push(ConstantColumn {
                    part,
                    column,
                    std: s,
                });
            }
        }
        if !cols.is_empty() && dropped.len() - before == cols.len() {
            return Err(CgpdmError::ConstantPart { part, min_std });
        }
    }
    for d in &dropped {
        parts[d.part].retain(|&c| c != d.column);
    }
    Ok(dropped)
}

impl Cgpdm {
    /// All columns of the training matrix (names and training means), used by a part or not.
    pub fn columns(&self) -> &Columns {
        &self.columns
    }

    /// The same model with its columns named (`names[c]` for column c of the training matrix;
    /// a model from [`Cgpdm::new`] has the names `column0`, `column1`, …).
    ///
    /// # Errors
    /// [`CgpdmError::BadColumns`] for a count other than the training matrix's columns, an
    /// empty name or a name used twice.
    pub fn with_column_names(mut self, names: Vec<String>) -> Result<Self, CgpdmError> {
        self.columns = Columns::new(names, std::mem::take(&mut self.columns.means))?;
        Ok(self)
    }

    /// The columns no part observes, in column order (a roll-out holds them at their mean).
    pub fn unused_columns(&self) -> Vec<usize> {
        let mut used = vec![false; self.columns.len()];
        for part in &self.parts {
            for &c in &part.columns {
                if let Some(u) = used.get_mut(c) {
                    *u = true;
                }
            }
        }
        (0..used.len()).filter(|&c| !used[c]).collect()
    }

    /// The index of the part called `name`.
    ///
    /// # Errors
    /// [`CgpdmError::UnknownPart`], listing the model's parts.
    pub fn part_index(&self, name: &str) -> Result<usize, CgpdmError> {
        self.parts
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| CgpdmError::UnknownPart {
                name: name.to_string(),
                parts: self.parts.iter().map(|p| p.name.clone()).collect(),
            })
    }
}

impl Rollout {
    /// Checks that this roll-out has the parts and shapes of `model`.
    fn check_fits(&self, model: &Cgpdm) -> Result<usize, CgpdmError> {
        let bad = |reason: String| CgpdmError::RolloutMismatch(reason);
        if self.observations.len() != model.n_parts() {
            return Err(bad(format!(
                "{} parts in the roll-out, {} in the model",
                self.observations.len(),
                model.n_parts()
            )));
        }
        let t = self.n_frames();
        for (m, (y, part)) in self.observations.iter().zip(model.parts()).enumerate() {
            if y.nrows() != t || y.ncols() != part.data_dim() {
                return Err(bad(format!(
                    "part {m} (`{}`) has {}x{} observations, expected {t}x{}",
                    part.name(),
                    y.nrows(),
                    y.ncols(),
                    part.data_dim()
                )));
            }
        }
        Ok(t)
    }

    /// The roll-out in all columns of `model`'s training matrix (T × C): each part's
    /// observations in its columns, every column no part uses at its training mean.
    ///
    /// # Errors
    /// [`CgpdmError::RolloutMismatch`] when the roll-out's parts or shapes are not `model`'s.
    pub fn to_matrix(&self, model: &Cgpdm) -> Result<Mat<f64>, CgpdmError> {
        let rows = self.to_rows(model)?;
        let c = model.columns().len();
        Ok(Mat::from_fn(self.n_frames(), c, |i, j| rows[i * c + j]))
    }

    /// [`Rollout::to_matrix`] as row-major values (frame by frame), the layout recording
    /// writers take.
    ///
    /// # Errors
    /// [`CgpdmError::RolloutMismatch`] when the roll-out's parts or shapes are not `model`'s.
    pub fn to_rows(&self, model: &Cgpdm) -> Result<Vec<f64>, CgpdmError> {
        let t = self.check_fits(model)?;
        let means = model.columns().means();
        let c = means.len();
        let mut out = Vec::with_capacity(t * c);
        for _ in 0..t {
            out.extend_from_slice(means);
        }
        for (y, part) in self.observations.iter().zip(model.parts()) {
            for (j, &col) in part.columns().iter().enumerate() {
                for i in 0..t {
                    out[i * c + col] = y[(i, j)];
                }
            }
        }
        Ok(out)
    }
}
