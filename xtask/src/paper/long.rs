//! The long-recording section: the walking and treadmill data at their own frame rates, without
//! down-sampling (every walking frame at 120 fps, the whole complete treadmill run at 100 Hz),
//! fitted once with dense terms and once with every term sparse, side by side: fit
//! time, objective, and the cross-validated evaluation table of `cgpdm::evaluate`.
//!
//! Every fit (the whole-data fits and each fold's) runs a fixed number of SCG iterations,
//! [`ITERATIONS`], without a convergence rule, so that the dense and the sparse fit do the same
//! work and the section stays within minutes: a dense fit of 1,206 frames to convergence would
//! take far longer than the whole `cargo xtask paper`. The monolithic-GPDM baseline is left out
//! of the table for the same reason (one more dense fit per fold).

use std::path::Path;

use cgpdm::evaluate::{Baseline, Evaluation, table::format_value};
use cgpdm::{AUTO_INDUCING, FitOptions, ModelSparsity};

use super::evaluation::{self, Case, Rate};
use super::{mocap, walking};
use crate::csv::Table;
use crate::report::Report;
use crate::timer::Stages;

/// SCG iterations of every fit of this section (no convergence rule).
pub const ITERATIONS: usize = 100;
/// Inducing inputs per term of the sparse models (the default of `ModelSparsity::Auto`).
pub const INDUCING: usize = AUTO_INDUCING;
/// The rows of the evaluation tables (every baseline but the monolithic GPDM).
pub const MODELS: [Baseline; 4] = [
    Baseline::Cgpdm,
    Baseline::CgpdmDecoupled,
    Baseline::MeanPose,
    Baseline::NearestNeighbour,
];

/// One fit and cross-validation of one data set with one kind of terms.
struct Row {
    key: &'static str,
    terms: String,
    frames: usize,
    fit_seconds: f64,
    evaluations: usize,
    initial: f64,
    objective: f64,
    cv_seconds: f64,
    eval: Evaluation,
}

/// Runs the long-recording section: fits, cross-validation, `long.csv` and the report.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let cases = evaluation::cases(timer, Rate::Full)?;
    let options = FitOptions::scg_fixed(ITERATIONS);
    let mut rows = Vec::new();
    for case in cases {
        for (terms, sparsity) in [
            ("dense".to_string(), ModelSparsity::DENSE),
            (
                format!("sparse M={INDUCING}"),
                ModelSparsity::inducing(INDUCING),
            ),
        ] {
            let case = Case {
                sparsity,
                ..case.clone()
            };
            let config =
                mocap::config(&case.data, walking::LATENT_DIM).with_sparsity(case.sparsity);
            let learned = timer.step(
                &format!(
                    "fit {} ({} frames, {terms}, {ITERATIONS} SCG iterations)",
                    case.key,
                    case.data.frames()
                ),
                || mocap::fit_config(&case.data, config, &options, None),
            )?;
            let t0 = std::time::Instant::now();
            let eval = timer.step(
                &format!(
                    "cross-validate {} ({terms}, {ITERATIONS} SCG iterations per fold)",
                    case.key
                ),
                || evaluation::evaluate(&case, &options, &MODELS),
            )?;
            rows.push(Row {
                key: case.key,
                terms,
                frames: case.data.frames(),
                fit_seconds: learned.seconds,
                evaluations: learned.report.optim.evaluations,
                initial: learned.report.initial_value,
                objective: learned.report.final_value,
                cv_seconds: t0.elapsed().as_secs_f64(),
                eval,
            });
        }
    }
    let mut csv = Table::new(&[
        "data",
        "terms",
        "frames",
        "fit_s",
        "evaluations",
        "s_per_evaluation",
        "objective_before",
        "objective_after",
        "cv_s",
        "cgpdm_dtw_rel_mean",
        "cgpdm_dtw_rel_sd",
        "nn_dtw_rel_mean",
    ]);
    for r in &rows {
        let (d, dsd) = dtw(&r.eval, "cgpdm");
        csv.row(&[
            r.key.to_string(),
            r.terms.clone(),
            r.frames.to_string(),
            r.fit_seconds.to_string(),
            r.evaluations.to_string(),
            (r.fit_seconds / r.evaluations.max(1) as f64).to_string(),
            r.initial.to_string(),
            r.objective.to_string(),
            r.cv_seconds.to_string(),
            d.to_string(),
            dsd.to_string(),
            dtw(&r.eval, "nearest-neighbour").0.to_string(),
        ]);
    }
    csv.write(&out.join("long.csv"))?;
    for r in &rows {
        let path = out.join(format!(
            "long_{}_{}.csv",
            r.key,
            r.terms.replace([' ', '='], "")
        ));
        std::fs::write(&path, r.eval.summary.to_csv())
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
    }
    Ok(report(&rows))
}

/// Mean and s.d. over folds of `model`'s held-out DTW-MSE / variance.
fn dtw(eval: &Evaluation, model: &str) -> (f64, f64) {
    eval.summary
        .get(model, "dtw_rel")
        .map_or((f64::NAN, f64::NAN), |s| (s.mean, s.sd))
}

fn report(rows: &[Row]) -> Report {
    let mut rep = Report::new();
    rep.heading(
        2,
        "Long recordings: dense and sparse terms at full frame rate",
    );
    rep.paragraph(&format!(
        "The walking trials (every frame, 120 fps) and the whole complete treadmill run \
         (100 Hz), not down-sampled, each fitted with every term dense (the paper's model) and \
         with every term sparse ({INDUCING} inducing inputs per term, the collapsed bound of \
         Titsias 2009). Every fit, of all the data and of each fold, runs \
         {ITERATIONS} SCG iterations without a convergence rule (capped so that the dense fits \
         stay within minutes; not converged). The objective is the negative log posterior \
         (for sparse models: its bound, which is never below the dense value at the same \
         parameters). Timings are wall-clock on the machine that ran the command (`long.csv`)."
    ));
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let (d, dsd) = dtw(&r.eval, "cgpdm");
            vec![
                r.key.to_string(),
                r.terms.clone(),
                r.frames.to_string(),
                format!("{:.1}", r.fit_seconds),
                format!("{:.1}", 1e3 * r.fit_seconds / r.evaluations.max(1) as f64),
                format!("{:.1} → {:.1}", r.initial, r.objective),
                format!("{:.0}", r.cv_seconds),
                format!("{} ± {}", format_value(d), format_value(dsd)),
                format_value(dtw(&r.eval, "nearest-neighbour").0),
            ]
        })
        .collect();
    rep.table(
        &[
            "data",
            "terms",
            "frames",
            "fit s",
            "ms / evaluation",
            "objective",
            "cross-validation s",
            "cgpdm held-out DTW-MSE / var",
            "nearest-neighbour",
        ],
        &table,
    );
    for r in rows {
        rep.heading(3, &format!("{} ({} frames), {}", r.key, r.frames, r.terms));
        let shown = r.eval.summary.headline_columns(r.eval.horizon);
        let shown: Vec<&str> = shown.iter().map(String::as_str).collect();
        let (header, cells) = r.eval.summary.cells(&shown);
        rep.paragraph(&format!(
            "{} folds, {ITERATIONS} SCG iterations per fit, K = {} frames; mean ± s.d. over \
             folds (`long_{}_{}.csv`):",
            r.eval.folds.len(),
            r.eval.horizon,
            r.key,
            r.terms.replace([' ', '='], "")
        ));
        rep.table(&header, &cells);
    }
    rep
}
