//! The evaluation table: one row per model, every score as mean ± s.d. over the folds.
//!
//! Columns (K = the horizon in frames; `_rel`: as a fraction of the held-out data's variance):
//!
//! | column | what |
//! |---|---|
//! | `step1`, `step1_rel` | one-step-ahead MSE |
//! | `stepK`, `stepK_rel` | K-step-ahead MSE |
//! | `mse@K`, `mse@K_rel` | MSE of the free roll-out over its first K predicted frames |
//! | `dtw`, `dtw_rel` | DTW-MSE of the free roll-out over the held-out sequence |
//! | `err@80ms`, `err@160ms`, `err@320ms`, `err@400ms`, `err@1s` | RMSE over the columns of the free roll-out's predicted frame nearest the horizon (data units; none for a fold that ends before it) |
//! | `angle@80ms`, …, `angle@1s` | mean geodesic angle (degrees) between the predicted and recorded joint rotations of that frame, over the rotation channels ([`super::EvalSettings::rotations`]; only where given) |
//! | `amp_G` | amplitude ratio of group G (the parts, then extra groups) |
//! | `period_G` | period ratio of group G |
//! | `phase_A_B_deg` | final cycle-mean phase error of parts A and B (degrees) |
//! | `height_drift`, `heading_drift_deg_s` | root drift (data units; degrees per second) |
//! | `died` | 1 where some group's motion died, else 0 (its mean: the share of folds) |
//! | `fit_s`, `eval_s` | seconds fitting; seconds on inference, errors and measures |
//!
//! The mean and the sample s.d. (0 for one fold) are taken over the folds where the score is
//! defined (a period or phase is undefined where the motion has none); `n` says how many.

use serde::{Deserialize, Serialize};

use super::crossval::{FoldScores, ModelScore};

/// Mean and sample standard deviation over the folds where a score is defined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator; 0 for a single value).
    pub sd: f64,
    /// Number of folds with a value.
    pub n: usize,
}

impl Stat {
    /// The statistics of the finite values in `values`, `None` if there is none.
    pub fn of(values: &[f64]) -> Option<Stat> {
        let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Stat { mean, sd, n })
    }
}

/// One model's row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The model (`cgpdm`, `cgpdm-decoupled`, `gpdm`, `mean-pose`, `nearest-neighbour`,
    /// `zero-velocity`, `constant-velocity`).
    pub model: String,
    /// Number of folds.
    pub folds: usize,
    /// One entry per column of [`Summary::columns`].
    pub values: Vec<Option<Stat>>,
}

/// The table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Column names (see the module documentation).
    pub columns: Vec<String>,
    /// One row per model, in table order.
    pub rows: Vec<SummaryRow>,
}

/// The columns and values of one model's scores on one fold.
fn scores(s: &ModelScore, horizon: usize) -> Vec<(String, f64)> {
    let e = &s.errors;
    let mut out = vec![
        ("step1".to_string(), e.step1.mse),
        ("step1_rel".to_string(), e.step1.relative),
        (format!("step{horizon}"), e.step_k.mse),
        (format!("step{horizon}_rel"), e.step_k.relative),
        (format!("mse@{horizon}"), e.rollout.mse),
        (format!("mse@{horizon}_rel"), e.rollout.relative),
        ("dtw".to_string(), e.dtw.mse),
        ("dtw_rel".to_string(), e.dtw.relative),
    ];
    for h in &s.horizons {
        out.push((h.column(), h.rmse.unwrap_or(f64::NAN)));
    }
    for h in s.horizons.iter().filter(|h| h.angle_deg.is_some()) {
        out.push((h.angle_column(), h.angle_deg.unwrap_or(f64::NAN)));
    }
    for g in &s.quality.groups {
        out.push((format!("amp_{}", g.name), g.amplitude));
    }
    for g in &s.quality.groups {
        out.push((
            format!("period_{}", g.name),
            g.period_ratio.unwrap_or(f64::NAN),
        ));
    }
    for p in &s.quality.phase {
        out.push((
            format!("phase_{}_{}_deg", p.a, p.b),
            p.final_error.map_or(f64::NAN, f64::to_degrees),
        ));
    }
    if let Some(r) = s.quality.root {
        out.push(("height_drift".into(), r.height));
        out.push(("heading_drift_deg_s".into(), r.heading_rate.to_degrees()));
    }
    out.push(("died".into(), f64::from(u8::from(s.quality.any_died()))));
    out.push(("fit_s".into(), s.fit_seconds));
    out.push(("eval_s".into(), s.eval_seconds));
    out
}

/// A number with about three significant digits.
pub fn format_value(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..4).contains(&e) {
        format!("{v:.*}", (2 - e).max(0) as usize)
    } else {
        format!("{v:.2e}")
    }
}

impl Summary {
    /// The table of the folds' scores (`horizon`: K in frames, for the column names).
    pub fn new(folds: &[FoldScores], horizon: usize) -> Self {
        let mut columns: Vec<String> = Vec::new();
        let mut models: Vec<String> = Vec::new();
        for f in folds {
            for m in &f.models {
                if !models.contains(&m.model) {
                    models.push(m.model.clone());
                }
                for (c, _) in scores(m, horizon) {
                    if !columns.contains(&c) {
                        columns.push(c);
                    }
                }
            }
        }
        let rows = models
            .iter()
            .map(|name| {
                let per_fold: Vec<Vec<(String, f64)>> = folds
                    .iter()
                    .filter_map(|f| f.models.iter().find(|m| &m.model == name))
                    .map(|m| scores(m, horizon))
                    .collect();
                let values = columns
                    .iter()
                    .map(|c| {
                        let v: Vec<f64> = per_fold
                            .iter()
                            .filter_map(|s| s.iter().find(|(k, _)| k == c).map(|(_, v)| *v))
                            .collect();
                        Stat::of(&v)
                    })
                    .collect();
                SummaryRow {
                    model: name.clone(),
                    folds: per_fold.len(),
                    values,
                }
            })
            .collect();
        Summary { columns, rows }
    }

    /// The value of column `column` in the row of `model`.
    pub fn get(&self, model: &str, column: &str) -> Option<Stat> {
        let c = self.columns.iter().position(|k| k == column)?;
        self.rows.iter().find(|r| r.model == model)?.values[c]
    }

    /// The table as CSV: `model,folds`, then `<column>_mean,<column>_sd` for every column
    /// (empty cells where no fold has a value).
    pub fn to_csv(&self) -> String {
        let mut out = String::from("model,folds");
        for c in &self.columns {
            out.push_str(&format!(",{c}_mean,{c}_sd"));
        }
        out.push('\n');
        for r in &self.rows {
            out.push_str(&format!("{},{}", r.model, r.folds));
            for v in &r.values {
                match v {
                    Some(s) => out.push_str(&format!(",{},{}", s.mean, s.sd)),
                    None => out.push_str(",,"),
                }
            }
            out.push('\n');
        }
        out
    }

    /// The header and the rows of columns `shown` (all when empty), each cell `mean ± s.d.`
    /// (with `(n/folds)` where fewer folds than all have a value, `—` where none has).
    pub fn cells(&self, shown: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
        let cols: Vec<usize> = if shown.is_empty() {
            (0..self.columns.len()).collect()
        } else {
            shown
                .iter()
                .filter_map(|s| self.columns.iter().position(|c| c == s))
                .collect()
        };
        let header = std::iter::once("model".to_string())
            .chain(cols.iter().map(|&c| self.columns[c].clone()))
            .collect();
        let rows = self
            .rows
            .iter()
            .map(|r| {
                std::iter::once(r.model.clone())
                    .chain(cols.iter().map(|&c| {
                        r.values[c].map_or("—".into(), |s| {
                            let text = format!("{} ± {}", format_value(s.mean), format_value(s.sd));
                            if s.n < r.folds {
                                format!("{text} ({}/{})", s.n, r.folds)
                            } else {
                                text
                            }
                        })
                    }))
                    .collect()
            })
            .collect();
        (header, rows)
    }

    /// The table as aligned text, columns `shown` (all when empty; see [`Summary::cells`]).
    pub fn to_text(&self, shown: &[&str]) -> String {
        let (header, rows) = self.cells(shown);
        let cells: Vec<Vec<String>> = std::iter::once(header).chain(rows).collect();
        let widths: Vec<usize> = (0..cells[0].len())
            .map(|j| {
                cells
                    .iter()
                    .map(|r| r[j].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = String::new();
        for r in &cells {
            let line: Vec<String> = r
                .iter()
                .zip(&widths)
                .enumerate()
                .map(|(j, (c, w))| {
                    let pad = w - c.chars().count();
                    if j == 0 {
                        format!("{c}{}", " ".repeat(pad))
                    } else {
                        format!("{}{c}", " ".repeat(pad))
                    }
                })
                .collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
        }
        out
    }

    /// The columns a short printed table shows: relative k-step errors, mse@K and DTW in data
    /// units and relative, the err@h errors, amplitude and period ratios, phase errors, died,
    /// fit time.
    pub fn headline_columns(&self, horizon: usize) -> Vec<String> {
        let fixed = [
            "step1_rel".to_string(),
            format!("step{horizon}_rel"),
            format!("mse@{horizon}"),
            format!("mse@{horizon}_rel"),
            "dtw".to_string(),
            "dtw_rel".to_string(),
        ];
        let mut out: Vec<String> = fixed.to_vec();
        out.extend(
            self.columns
                .iter()
                .filter(|c| c.starts_with("err@") || c.starts_with("angle@"))
                .cloned(),
        );
        out.extend(
            self.columns
                .iter()
                .filter(|c| {
                    c.starts_with("amp_") || c.starts_with("period_") || c.starts_with("phase_")
                })
                .cloned(),
        );
        out.push("died".into());
        out.push("fit_s".into());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_skip_undefined_values() {
        let s = Stat::of(&[1.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((s.mean, s.n), (2.0, 2));
        assert!((s.sd - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(Stat::of(&[5.0]).unwrap().sd, 0.0);
        assert_eq!(Stat::of(&[f64::NAN]), None);
        assert_eq!(format_value(0.012345), "0.0123");
        assert_eq!(format_value(123.456), "123");
        assert_eq!(format_value(1.5e-5), "1.50e-5");
        assert_eq!(format_value(f64::NAN), "—");
    }
}
