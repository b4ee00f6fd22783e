//! The evaluation section: the walking and treadmill models cross-validated against the
//! baselines of `cgpdm::evaluate` (same data, parts and model settings as their sections), and
//! the held-out DTW-MSE and roll-out amplitude against the number of fit iterations.
//!
//! Everything is computed by `cgpdm::evaluate::cross_validate`; this module only chooses the
//! settings, draws and writes.

use std::path::Path;

use cgpdm::evaluate::{
    Baseline, EvalSettings, Evaluation, Progress, RootColumns, Summary, cross_validate,
    table::format_value,
};
use cgpdm::{FitOptions, ModelSparsity};
use plotters::style::RGBColor;

use super::mocap::{self, Dataset};
use super::{treadmill, walking};
use crate::csv::Table;
use crate::plot::{Figure, LinePlot, PALETTE, Panel, Series};
use crate::report::Report;
use crate::timer::Stages;

/// The fixed iteration counts of the iteration study.
pub const ITERATION_COUNTS: [usize; 3] = [200, 600, 2000];
/// The iteration cap of the "own stopping rule" fit: the library's default convergence rule
/// (`cgpdm::default_convergence`) decides, unless this many iterations come first.
pub const OWN_RULE_CAP: usize = 10_000;

/// One data set of the evaluation.
#[derive(Clone)]
pub(super) struct Case {
    /// `walking` or `treadmill`.
    pub key: &'static str,
    /// What the data are, for headings.
    pub title: String,
    /// The data, split into parts.
    pub data: Dataset,
    /// The iterations its own section fits with.
    pub iterations: usize,
    /// The root's columns (walking), for the quality measures.
    pub root: Option<RootColumns>,
    /// Dense or sparse terms of every CGPDM fitted to it.
    pub sparsity: ModelSparsity,
}

/// The frame rates of [`cases`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rate {
    /// As the walking and treadmill sections down-sample (and cap) them.
    Sections,
    /// Every frame at the recordings' own rate (the whole complete treadmill run).
    Full,
}

/// The walking and treadmill data sets at `rate`, with the library's default sparsity.
pub(super) fn cases(timer: &mut Stages, rate: Rate) -> Result<Vec<Case>, String> {
    let (walk, skeleton, _) = timer.step("read the walking trials", || match rate {
        Rate::Sections => walking::load(),
        Rate::Full => walking::load_trials_at(&walking::TRIALS, 1),
    })?;
    let root = skeleton
        .joints
        .first()
        .map(|j| j.name.clone())
        .unwrap_or_default();
    let walk_root = io_mocap::motion::root_columns(&walk.names, &root);
    let (tread, _, _) = timer.step("read the treadmill C3D", || match rate {
        Rate::Sections => treadmill::load(),
        Rate::Full => treadmill::load_at(1, usize::MAX),
    })?;
    Ok(vec![
        Case {
            key: "walking",
            title: format!(
                "CMU 35 walks ({} + {} frames, {:.0} fps)",
                walk.lengths[0],
                walk.lengths[1],
                1.0 / walk.frame_time
            ),
            data: walk,
            iterations: walking::ITERATIONS,
            root: walk_root.map(|(height, heading_rate)| RootColumns {
                height,
                heading_rate,
            }),
            sparsity: ModelSparsity::Auto,
        },
        Case {
            key: "treadmill",
            title: format!(
                "treadmill C3D ({} frames, {:.0} fps)",
                tread.frames(),
                1.0 / tread.frame_time
            ),
            data: tread,
            iterations: treadmill::ITERATIONS,
            root: None,
            sparsity: ModelSparsity::Auto,
        },
    ])
}

/// The fit options of a fixed iteration count (no convergence rule), or of the library's
/// default rule (`None`, capped at [`OWN_RULE_CAP`]).
fn fit_options(iterations: Option<usize>) -> FitOptions {
    match iterations {
        Some(n) => FitOptions::scg_fixed(n),
        None => FitOptions::scg(OWN_RULE_CAP),
    }
}

/// Cross-validates the CGPDM of `case` (with its sparsity) and the `models` rows.
pub(super) fn evaluate(
    case: &Case,
    fit: &FitOptions,
    models: &[Baseline],
) -> Result<Evaluation, String> {
    let mut settings = EvalSettings::new(case.data.frame_time);
    settings.root = case.root;
    settings.rotations = io_mocap::motion::rotation_columns(&case.data.names);
    settings.models = models.to_vec();
    let config = mocap::config(&case.data, walking::LATENT_DIM).with_sparsity(case.sparsity);
    let mut progress = log_progress;
    cross_validate(
        case.data.y.as_ref(),
        &case.data.lengths,
        &config,
        fit,
        &settings,
        &mut progress,
    )
    .map_err(|e| format!("{}: {e}", case.key))
}

/// Prints a cross-validation's progress: each fold, and each model's scores as it is done.
pub(super) fn log_progress(p: Progress<'_>) {
    match p {
        Progress::Fold { fold, of } => eprintln!(
            "        fold {}/{of}: holding out frames {}..{} of sequence {}",
            fold.index + 1,
            fold.frames.start,
            fold.frames.end,
            fold.sequence + 1
        ),
        Progress::Scored { score, .. } => eprintln!(
            "          {:<18} dtw {} of the variance, amplitude {}{}",
            score.model,
            format_value(score.errors.dtw.relative),
            score
                .quality
                .groups
                .iter()
                .map(|g| format!("{} {}", g.name, format_value(g.amplitude)))
                .collect::<Vec<_>>()
                .join(", "),
            score.fit.as_ref().map_or(String::new(), |f| format!(
                ", fit {} iterations in {:.1} s",
                f.iterations, score.fit_seconds
            ))
        ),
        Progress::Model { .. } => {}
    }
}

/// One point of the iteration study.
struct IterationPoint {
    /// `200`, `600`, `2000` or `own rule`.
    label: String,
    /// Mean iterations the fits ran.
    iterations: f64,
    /// Why the fits stopped (distinct reasons).
    stops: Vec<String>,
    summary: Summary,
}

const MODEL_COLOURS: [RGBColor; 9] = [
    PALETTE[1],
    PALETTE[2],
    RGBColor(20, 170, 190),
    RGBColor(190, 80, 140),
    PALETTE[0],
    PALETTE[4],
    PALETTE[3],
    PALETTE[5],
    RGBColor(0, 0, 0),
];

/// A labelled tick at (x ± half, mean) and an unlabelled bar over mean ± sd at x.
fn error_bar(
    label: &str,
    (x, half): (f64, f64),
    mean: f64,
    sd: f64,
    colour: RGBColor,
    width: u32,
) -> Vec<Series> {
    let mut tick = Series::xy(label, vec![x - half, x + half], vec![mean, mean], colour);
    tick.width = width + 2;
    let mut bar = Series::xy("", vec![x, x], vec![mean - sd, mean + sd], colour);
    bar.width = width;
    vec![tick, bar]
}

fn stat(s: &Summary, model: &str, column: &str) -> (f64, f64) {
    s.get(model, column)
        .map_or((f64::NAN, f64::NAN), |v| (v.mean, v.sd))
}

/// Rows left out of the figure (in the tables only): the constant-velocity extrapolation runs
/// away (held-out DTW-MSE of hundreds of times the variance) and would flatten every other bar.
const NOT_PLOTTED: [&str; 1] = ["constant-velocity"];

/// Panels of one case's table: DTW-MSE, mse@K (both relative) and the amplitude ratios.
fn table_panels(case: &Case, eval: &Evaluation) -> Vec<Panel> {
    let mut plotted = eval.summary.clone();
    plotted
        .rows
        .retain(|r| !NOT_PLOTTED.contains(&r.model.as_str()));
    let s = &plotted;
    let k = eval.horizon;
    let per_model = |column: &str, labelled: bool| -> Vec<Series> {
        s.rows
            .iter()
            .enumerate()
            .flat_map(|(i, r)| {
                let (m, sd) = stat(s, &r.model, column);
                let label = if labelled { r.model.as_str() } else { "" };
                error_bar(
                    label,
                    (i as f64, 0.2),
                    m,
                    sd,
                    MODEL_COLOURS[i % MODEL_COLOURS.len()],
                    1,
                )
            })
            .collect()
    };
    let x_label = "model, in the legend's order (constant-velocity: tables only)";
    let mut amplitude = Vec::new();
    for (i, r) in s.rows.iter().enumerate() {
        for (part, (dx, width)) in case.data.part_names.iter().zip([(-0.15, 3), (0.15, 1)]) {
            let (m, sd) = stat(s, &r.model, &format!("amp_{part}"));
            amplitude.extend(error_bar(
                "",
                (i as f64 + dx, 0.1),
                m,
                sd,
                MODEL_COLOURS[i % MODEL_COLOURS.len()],
                width,
            ));
        }
    }
    vec![
        Panel::Lines(LinePlot {
            title: format!("{}: held-out DTW-MSE / variance", case.key),
            x_label: x_label.into(),
            y_label: "DTW-MSE / held-out variance".into(),
            series: per_model("dtw_rel", true),
            hlines: vec![1.0],
            vlines: Vec::new(),
        }),
        Panel::Lines(LinePlot {
            title: format!(
                "{}: MSE of the first {k} roll-out frames / variance",
                case.key
            ),
            x_label: x_label.into(),
            y_label: format!("mse@{k} / held-out variance"),
            series: per_model(&format!("mse@{k}_rel"), false),
            hlines: vec![1.0],
            vlines: Vec::new(),
        }),
        Panel::Lines(LinePlot {
            title: format!(
                "{}: roll-out amplitude ratio (thick {}, thin {})",
                case.key, case.data.part_names[0], case.data.part_names[1]
            ),
            x_label: x_label.into(),
            y_label: "last-quarter s.d. / training s.d.".into(),
            series: amplitude,
            hlines: vec![1.0, 0.1],
            vlines: Vec::new(),
        }),
    ]
}

/// Panels of one case's iteration study: DTW-MSE and amplitude against log10(iterations).
fn iteration_panels(case: &Case, main: &Evaluation, points: &[IterationPoint]) -> Vec<Panel> {
    let xs: Vec<f64> = points.iter().map(|p| p.iterations.log10()).collect();
    let line = |label: String, model: &str, column: &str, colour: RGBColor| -> Vec<Series> {
        let mut out = vec![Series::xy(
            label,
            xs.clone(),
            points
                .iter()
                .map(|p| stat(&p.summary, model, column).0)
                .collect(),
            colour,
        )];
        for (p, &x) in points.iter().zip(&xs) {
            let (m, sd) = stat(&p.summary, model, column);
            let mut bar = Series::xy("", vec![x, x], vec![m - sd, m + sd], colour);
            bar.width = 1;
            out.push(bar);
        }
        out
    };
    let flat = |label: &str, model: &str, colour: RGBColor| {
        let (m, _) = stat(&main.summary, model, "dtw_rel");
        let mut s = Series::xy(label, vec![xs[0], xs[xs.len() - 1]], vec![m, m], colour);
        s.width = 1;
        s
    };
    let mut dtw = line("cgpdm".into(), "cgpdm", "dtw_rel", MODEL_COLOURS[0]);
    dtw.extend(line(
        "cgpdm-decoupled".into(),
        "cgpdm-decoupled",
        "dtw_rel",
        MODEL_COLOURS[1],
    ));
    dtw.push(flat(
        "nearest-neighbour",
        "nearest-neighbour",
        MODEL_COLOURS[4],
    ));
    dtw.push(flat("mean-pose", "mean-pose", MODEL_COLOURS[3]));
    let mut amp = Vec::new();
    for (k, part) in case.data.part_names.iter().enumerate() {
        amp.extend(line(
            format!("cgpdm {part}"),
            "cgpdm",
            &format!("amp_{part}"),
            PALETTE[(2 * k + 1) % PALETTE.len()],
        ));
        amp.extend(line(
            format!("decoupled {part}"),
            "cgpdm-decoupled",
            &format!("amp_{part}"),
            PALETTE[(2 * k + 2) % PALETTE.len()],
        ));
    }
    let x_label = format!(
        "log10 SCG iterations ({}; last: own rule, capped at {OWN_RULE_CAP})",
        points
            .iter()
            .map(|p| p.label.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    vec![
        Panel::Lines(LinePlot {
            title: format!("{}: held-out DTW-MSE / variance", case.key),
            x_label: x_label.clone(),
            y_label: "DTW-MSE / held-out variance".into(),
            series: dtw,
            hlines: vec![1.0],
            vlines: Vec::new(),
        }),
        Panel::Lines(LinePlot {
            title: format!("{}: amplitude ratio of the 20 s roll-out", case.key),
            x_label,
            y_label: "last-quarter s.d. / training s.d.".into(),
            series: amp,
            hlines: vec![1.0, 0.1],
            vlines: Vec::new(),
        }),
    ]
}

/// Runs the evaluation stage: tables, figures, CSV and the report section.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let cases = cases(timer, Rate::Sections)?;
    let mut rep = Report::new();
    rep.heading(
        2,
        "Evaluation: held-out error, motion quality and baselines",
    );
    let mut table_fig = Vec::new();
    let mut iter_fig = Vec::new();
    let mut iter_csv = Table::new(&[
        "data",
        "iterations",
        "mean_iterations_run",
        "stop",
        "model",
        "dtw_rel_mean",
        "dtw_rel_sd",
        "mse@K_rel_mean",
        "mse@K_rel_sd",
        "amp_upper_mean",
        "amp_upper_sd",
        "amp_lower_mean",
        "amp_lower_sd",
        "died_mean",
    ]);
    let mut sections = Vec::new();
    for case in &cases {
        let main = timer.step(
            &format!(
                "cross-validate {} (SCG to the default rule, at most {} iterations, every model)",
                case.key, case.iterations
            ),
            || evaluate(case, &FitOptions::scg(case.iterations), &Baseline::ALL),
        )?;
        let csv = out.join(format!("evaluation_{}.csv", case.key));
        std::fs::write(&csv, main.summary.to_csv())
            .map_err(|e| format!("writing {}: {e}", csv.display()))?;
        let json = out.join(format!("evaluation_{}.json", case.key));
        let text = serde_json::to_string_pretty(&main).map_err(|e| e.to_string())?;
        std::fs::write(&json, text).map_err(|e| format!("writing {}: {e}", json.display()))?;
        let mut points = Vec::new();
        let models = [Baseline::Cgpdm, Baseline::CgpdmDecoupled];
        for count in ITERATION_COUNTS.map(Some).into_iter().chain([None]) {
            let label = count.map_or("own rule".to_string(), |c| c.to_string());
            // The default rule is what the main evaluation ran (its cap is never reached).
            let eval = if count.is_none() {
                main.clone()
            } else {
                timer.step(
                    &format!("cross-validate {} ({label} SCG iterations)", case.key),
                    || evaluate(case, &fit_options(count), &models),
                )?
            };
            let fits: Vec<_> = eval
                .folds
                .iter()
                .filter_map(|f| f.models.iter().find(|m| m.model == "cgpdm"))
                .filter_map(|m| m.fit.clone())
                .collect();
            let mut stops: Vec<String> = fits.iter().map(|f| f.stop.clone()).collect();
            stops.sort();
            stops.dedup();
            points.push(IterationPoint {
                label,
                iterations: fits.iter().map(|f| f.iterations as f64).sum::<f64>()
                    / fits.len().max(1) as f64,
                stops,
                summary: eval.summary,
            });
        }
        let k = main.horizon;
        for p in &points {
            for model in ["cgpdm", "cgpdm-decoupled"] {
                let (d, dsd) = stat(&p.summary, model, "dtw_rel");
                let (r, rsd) = stat(&p.summary, model, &format!("mse@{k}_rel"));
                let parts = &case.data.part_names;
                let (au, ausd) = stat(&p.summary, model, &format!("amp_{}", parts[0]));
                let (al, alsd) = stat(&p.summary, model, &format!("amp_{}", parts[1]));
                let died = stat(&p.summary, model, "died").0;
                iter_csv.row(&[
                    case.key.to_string(),
                    p.label.clone(),
                    p.iterations.to_string(),
                    p.stops.join(" "),
                    model.to_string(),
                    d.to_string(),
                    dsd.to_string(),
                    r.to_string(),
                    rsd.to_string(),
                    au.to_string(),
                    ausd.to_string(),
                    al.to_string(),
                    alsd.to_string(),
                    died.to_string(),
                ]);
            }
        }
        table_fig.extend(table_panels(case, &main));
        iter_fig.extend(iteration_panels(case, &main, &points));
        sections.push((case, main, points));
    }
    iter_csv.write(&out.join("evaluation_iterations.csv"))?;
    timer.step("draw evaluation figures", || -> Result<(), String> {
        Figure {
            title: "Cross-validated held-out error and roll-out amplitude (mean ± s.d. over folds)"
                .into(),
            columns: 3,
            panel_size: (520, 340),
            panels: table_fig,
        }
        .save(&out.join("evaluation"))?;
        Figure {
            title: "Held-out DTW-MSE and roll-out amplitude against SCG iterations".into(),
            columns: 2,
            panel_size: (620, 360),
            panels: iter_fig,
        }
        .save(&out.join("evaluation_iterations"))?;
        Ok(())
    })?;
    write_report(&mut rep, &sections);
    Ok(rep)
}

fn write_report(rep: &mut Report, sections: &[(&Case, Evaluation, Vec<IterationPoint>)]) {
    rep.paragraph(
        "`cgpdm::evaluate` (the library module behind `cgpdm evaluate`) cross-validates each \
         model: leave one sequence out for the two walking trials, 4 contiguous folds of the \
         single treadmill sequence (a held-out fold is never seen in training; the frames on \
         either side of it train as two sequences). Every fold fits the CGPDM of the section \
         above (same parts, latents, kernels, SCG iterations) and a monolithic GPDM (one part \
         over all columns, latent dimension 6) on the training frames only, infers the latents \
         of every held-out frame from the frame alone (GPLVM inference per part), and scores: \
         1- and K-step-ahead errors from each held-out frame's inferred past (K = 1 s), the \
         free roll-out from the held-out start over its first K frames (`mse@K`) and its \
         DTW-aligned MSE over the whole held-out sequence (Sakoe-Chiba band of 10%), all as \
         a fraction of the held-out data's variance (`_rel`; 1 = no better than the held-out \
         mean), and on a 20 s roll-out from the same start the amplitude ratio (s.d. of the \
         last quarter over the training s.d.) and the period ratio of each part, the final \
         cycle-mean phase error between the parts (degrees, data-space phase planes), and \
         whether a part died (amplitude < 0.1). `cgpdm-decoupled` is the same fit with the \
         off-diagonal experts cut; `mean-pose` holds the training mean; `nearest-neighbour` \
         replays the training frames after the window nearest to the held-out start. A model \
         whose DTW-MSE is not below nearest-neighbour's has learned nothing beyond replay.",
    );
    for (case, main, points) in sections {
        rep.heading(3, &format!("{}: {}", case.key, case.title));
        let shown = main.summary.headline_columns(main.horizon);
        let shown: Vec<&str> = shown.iter().map(String::as_str).collect();
        let (header, rows) = main.summary.cells(&shown);
        rep.paragraph(&format!(
            "{} folds, SCG to the default convergence rule (at most {} iterations) per fit, K = {} \
             frames; mean ± s.d. over folds \
             (`evaluation_{}.csv`, every fold in `evaluation_{}.json`):",
            main.folds.len(),
            case.iterations,
            main.horizon,
            case.key,
            case.key
        ));
        rep.table(&header, &rows);
        let (nn, _) = stat(&main.summary, "nearest-neighbour", "dtw_rel");
        let (cg, _) = stat(&main.summary, "cgpdm", "dtw_rel");
        rep.paragraph(&format!(
            "Held-out DTW-MSE / variance: cgpdm {} against nearest-neighbour {} ({}).",
            format_value(cg),
            format_value(nn),
            if cg < nn {
                "the model beats replay"
            } else {
                "the model does not beat replay"
            }
        ));
        let rows: Vec<Vec<String>> = points
            .iter()
            .map(|p| {
                let cell = |model: &str, column: &str| {
                    let (m, sd) = stat(&p.summary, model, column);
                    format!("{} ± {}", format_value(m), format_value(sd))
                };
                let parts = &case.data.part_names;
                vec![
                    p.label.clone(),
                    format!("{:.0}", p.iterations),
                    p.stops.join(", "),
                    cell("cgpdm", "dtw_rel"),
                    cell("cgpdm-decoupled", "dtw_rel"),
                    cell("cgpdm", &format!("amp_{}", parts[0])),
                    cell("cgpdm", &format!("amp_{}", parts[1])),
                    cell("cgpdm", "died"),
                ]
            })
            .collect();
        rep.paragraph(&format!(
            "Against the number of SCG iterations (`evaluation_iterations.csv`; fixed counts run \
             without a convergence rule; \"own rule\": the library's default rule, relative \
             change of the objective ≤ 1e-4 over 100 iterations, capped at {OWN_RULE_CAP} \
             iterations):"
        ));
        rep.table(
            &[
                "iterations",
                "run",
                "stop",
                "cgpdm dtw_rel",
                "decoupled dtw_rel",
                &format!("cgpdm amp_{}", case.data.part_names[0]),
                &format!("cgpdm amp_{}", case.data.part_names[1]),
                "cgpdm died",
            ],
            &rows,
        );
        let dtw = |p: &IterationPoint| stat(&p.summary, "cgpdm", "dtw_rel").0;
        if let (Some(best), Some(first), Some(last)) = (
            points.iter().min_by(|a, b| dtw(a).total_cmp(&dtw(b))),
            points.first(),
            points.last(),
        ) {
            let amp = |p: &IterationPoint, part: &str| {
                format_value(stat(&p.summary, "cgpdm", &format!("amp_{part}")).0)
            };
            let died = |p: &IterationPoint| 100.0 * stat(&p.summary, "cgpdm", "died").0;
            let parts = &case.data.part_names;
            rep.paragraph(&format!(
                "The lowest held-out DTW-MSE of `cgpdm` comes at {} iterations ({}); from {} \
                 iterations to the own rule it goes {} → {}, the mean amplitude ratio of the \
                 {} part {} → {} and of the {} part {} → {}, and some part's motion died in \
                 {:.0}% → {:.0}% of the folds. The own rule stopped by {} after {:.0} \
                 iterations on average.",
                best.label,
                format_value(dtw(best)),
                first.label,
                format_value(dtw(first)),
                format_value(dtw(last)),
                parts[0],
                amp(first, &parts[0]),
                amp(last, &parts[0]),
                parts[1],
                amp(first, &parts[1]),
                amp(last, &parts[1]),
                died(first),
                died(last),
                last.stops.join(" and "),
                last.iterations
            ));
        }
    }
    rep.image("evaluation tables", "evaluation.png");
    rep.image("evaluation against iterations", "evaluation_iterations.png");
}
