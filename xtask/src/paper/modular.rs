//! `cargo xtask paper modular`: parts learned in different models, composed, with only their
//! couplings learned ([`cgpdm::primitive`], [`cgpdm::compose`]), against the training modes
//! and the baselines.
//!
//! - **Training modes on CMU 35** (leave one trial out, the evaluation stage's settings): the
//!   joint fit, the separate fit and the couplings-only fit (separate, then only the cross
//!   couplings), with the baselines; held-out DTW-MSE and fit times; `modular_modes.csv`.
//! - **A recombination across recordings**: the upper-body primitive of a model of CMU 07_01
//!   (another subject) with the lower-body primitive of a model of CMU 35_01, composed on the
//!   first frames of CMU 35_02 (a short joint clip; neither primitive saw 35_02), generated
//!   and evaluated on the rest of 35_02 against the models and baselines learned on the same
//!   clip, for clip lengths [`CLIP_FRAMES`]; both parts of the 35_01 model composed the same
//!   way as the same-subject reference; the clip's latents learned with the couplings
//!   (the default) or only inferred. `modular_recombination.csv`, figure `modular`, the
//!   600-frame roll-out of the composition on the longest clip as `modular_composed.bvh` and,
//!   next to the three recordings, on the page `modular.html`.

use std::path::Path;

use cgpdm::evaluate::{
    Baseline, ColumnGroup, Composition, EvalSettings, ModelScore, QualityReference,
    QualitySettings, evaluate_fold, table::format_value,
};
use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, Learn, PartSpec, Primitive};
use faer::Mat;
use io_mocap::bvh::{Bvh, Skeleton, WriteOptions};
use io_mocap::motion::{MotionData, RootStart};
use plotters::style::RGBColor;

use super::evaluation::{self, Rate};
use super::mocap::{self, Dataset};
use super::walking;
use crate::csv::Table;
use crate::page::{StickMotion, StickPage};
use crate::plot::{Figure, LinePlot, PALETTE, Panel, Series};
use crate::report::Report;
use crate::timer::Stages;

/// Frames of CMU 35_02 (at 30 fps) the couplings are learned on; the rest is held out.
pub const CLIP_FRAMES: [usize; 3] = [30, 45, 60];

/// Frames of the roll-out the amplitude and period are measured on (the last quarter: frames
/// 450-600, the window).
pub const ROLLOUT_FRAMES: usize = 600;

/// The source of the upper-body primitive (another subject, 30 fps as recorded).
pub const OTHER_SUBJECT: &str = "cmu_07_01_walk_30fps.bvh";

/// The rows of both studies: the training modes and the baselines (fitted on the clip beside
/// the compositions in the second).
const ROWS: [Baseline; 7] = [
    Baseline::Cgpdm,
    Baseline::CgpdmSeparate,
    Baseline::CgpdmCouplingsOnly,
    Baseline::Gpdm,
    Baseline::NearestNeighbour,
    Baseline::ZeroVelocity,
    Baseline::Dmp,
];

/// One composition of the recombination study.
struct Variant {
    /// Row label.
    label: &'static str,
    /// Its primitives (upper, lower).
    primitives: Vec<Primitive>,
    /// What the fit on the clip learns.
    learn: Learn,
}

/// One row of the recombination table.
struct Row {
    clip: usize,
    model: String,
    score: ModelScore,
    /// For a composition: (amplitude, period ratio) of the upper and the lower part over the
    /// last quarter of a [`ROLLOUT_FRAMES`]-frame roll-out from the clip's start, against the
    /// whole target recording.
    target: Option<[(f64, f64); 2]>,
}

/// The primitive of part `name` of a model fitted (walking settings) to `ds`.
fn primitive(model: &Cgpdm, name: &str) -> Result<Primitive, String> {
    let m = model.part_index(name).map_err(|e| e.to_string())?;
    model.primitive(m).map_err(|e| e.to_string())
}

/// The configuration of the rows fitted on the target: the primitives' parts (columns found by
/// name in the target), latent sizes and order, the walking settings otherwise.
fn target_config(target: &Dataset, primitives: &[Primitive]) -> Result<CgpdmConfig, String> {
    let mut parts = Vec::new();
    for p in primitives {
        let columns = p.columns_in(&target.names).map_err(|e| e.to_string())?;
        parts.push(PartSpec::new(p.name(), columns, p.latent_dim()));
    }
    Ok(CgpdmConfig::new(parts).with_order(primitives[0].order()))
}

fn settings(frame_time: f64) -> EvalSettings {
    let mut s = EvalSettings::new(frame_time);
    s.quality_seconds = ROLLOUT_FRAMES as f64 * frame_time;
    s
}

/// A group's amplitude or period ratio in a score (`NaN` where not measured).
fn group(score: &ModelScore, name: &str, period: bool) -> f64 {
    score
        .quality
        .groups
        .iter()
        .find(|g| g.name == name)
        .and_then(|g| {
            if period {
                g.period_ratio
            } else {
                Some(g.amplitude)
            }
        })
        .unwrap_or(f64::NAN)
}

/// Runs the stage.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let mut rep = Report::new();
    rep.heading(2, "Modular primitives: parts learned apart, composed");

    // Training modes on CMU 35, leave one trial out.
    let cases = evaluation::cases(timer, Rate::Sections)?;
    let walk = cases
        .into_iter()
        .find(|c| c.key == "walking")
        .ok_or("no walking case")?;
    let eval = timer.step("cross-validate the training modes on CMU 35", || {
        evaluation::evaluate(&walk, &FitOptions::scg(walking::ITERATIONS), &ROWS)
    })?;
    std::fs::write(out.join("modular_modes.csv"), eval.summary.to_csv())
        .map_err(|e| format!("writing modular_modes.csv: {e}"))?;
    let stat = |model: &str, column: &str| {
        eval.summary
            .get(model, column)
            .map_or((f64::NAN, f64::NAN), |v| (v.mean, v.sd))
    };
    let mut mode_rows = Vec::new();
    for b in ROWS {
        let (d, dsd) = stat(b.name(), "dtw_rel");
        let (e400, _) = stat(b.name(), "err@400ms");
        let (e1, _) = stat(b.name(), "err@1s");
        let (fit, _) = stat(b.name(), "fit_s");
        mode_rows.push(vec![
            format!("`{}`", b.name()),
            format!("{} ± {}", format_value(d), format_value(dsd)),
            format_value(e400),
            format_value(e1),
            format!("{fit:.2}"),
        ]);
    }
    // The couplings stage alone: the couplings-only row's fit time less the separate fit's.
    let stage: Vec<f64> = eval
        .folds
        .iter()
        .filter_map(|f| {
            let t = |m: &str| {
                f.models
                    .iter()
                    .find(|s| s.model == m)
                    .map(|s| s.fit_seconds)
            };
            Some(t("cgpdm-couplings-only")? - t("cgpdm-separate")?)
        })
        .collect();
    let stage = stage.iter().sum::<f64>() / stage.len().max(1) as f64;
    let (joint_dtw, _) = stat("cgpdm", "dtw_rel");
    let (co_dtw, _) = stat("cgpdm-couplings-only", "dtw_rel");
    let (joint_fit, _) = stat("cgpdm", "fit_s");
    let (co_fit, _) = stat("cgpdm-couplings-only", "fit_s");
    rep.heading(3, "Training modes (CMU 35, leave one trial out)");
    rep.table(
        &["row", "DTW-MSE / var.", "err@400ms", "err@1s", "fit s"],
        &mode_rows,
    );
    let within = (co_dtw - joint_dtw).abs() <= 0.1 * joint_dtw;
    rep.paragraph(&format!(
        "Couplings-only against joint: held-out DTW-MSE {} against {} ({}: within 10 % is the \
         target); fit time {:.2} s against {:.2} s ({:.2}×; target at most 1/3: {}), of which \
         the couplings stage {:.3} s ({:.3}× the joint fit): the separate fit learns every \
         latent and observation kernel, which is most of the joint fit's work.",
        format_value(co_dtw),
        format_value(joint_dtw),
        if within { "met" } else { "missed" },
        co_fit,
        joint_fit,
        co_fit / joint_fit,
        if co_fit <= joint_fit / 3.0 {
            "met"
        } else {
            "missed"
        },
        stage,
        stage / joint_fit
    ));

    // The recombination across recordings.
    let (source, source_skeleton, source_start) = timer.step("read CMU 35_01", || {
        walking::load_trials(&["cmu_35_01_walk.bvh"])
    })?;
    let (other, other_skeleton, other_start) = timer.step("read CMU 07_01", || {
        walking::load_trials_at(&[OTHER_SUBJECT], 1)
    })?;
    let (target, skeleton, start) = timer.step("read CMU 35_02", || {
        walking::load_trials(&["cmu_35_02_walk.bvh"])
    })?;
    let options = FitOptions::scg(walking::ITERATIONS);
    let fit = |ds: &Dataset| mocap::fit(ds, walking::LATENT_DIM, &options, None);
    let a = timer.step("fit the model of CMU 35_01", || fit(&source))?;
    let b = timer.step("fit the model of CMU 07_01", || fit(&other))?;
    let cross = vec![primitive(&b.model, "upper")?, primitive(&a.model, "lower")?];
    let same = vec![primitive(&a.model, "upper")?, primitive(&a.model, "lower")?];
    let variants = [
        Variant {
            label: "composed 07_01 upper + 35_01 lower",
            primitives: cross.clone(),
            learn: Learn::LatentsAndCouplings,
        },
        Variant {
            label: "composed 07_01 upper + 35_01 lower, latents inferred",
            primitives: cross.clone(),
            learn: Learn::CouplingsOnly,
        },
        Variant {
            label: "composed 35_01 upper + lower",
            primitives: same,
            learn: Learn::LatentsAndCouplings,
        },
    ];
    let config = target_config(&target, &cross)?;
    let frame_time = target.frame_time;
    let mut rows: Vec<Row> = Vec::new();
    for &clip in &CLIP_FRAMES {
        let n = target.frames();
        if clip + 40 > n {
            return Err(format!(
                "CMU 35_02 has {n} frames, too few for a {clip}-frame clip"
            ));
        }
        let train = target.y.subrows(0, clip);
        let held_out = target.y.subrows(clip, n - clip);
        let mut s = settings(frame_time);
        s.models = ROWS.to_vec();
        let scores = timer
            .step(
                &format!("clip of {clip} frames: models and baselines"),
                || {
                    evaluate_fold(
                        0,
                        train,
                        &[clip],
                        held_out,
                        &config,
                        &options,
                        &s,
                        &mut evaluation::log_progress,
                    )
                },
            )
            .map_err(|e| format!("clip of {clip} frames: {e}"))?;
        rows.extend(scores.into_iter().map(|score| Row {
            clip,
            model: score.model.clone(),
            score,
            target: None,
        }));
        for v in &variants {
            let mut s = settings(frame_time);
            s.models = vec![Baseline::ZeroVelocity];
            s.composition = Some(Composition {
                primitives: v.primitives.clone(),
                names: target.names.clone(),
                learn: v.learn,
            });
            let scores = timer
                .step(&format!("clip of {clip} frames: {}", v.label), || {
                    evaluate_fold(
                        0,
                        train,
                        &[clip],
                        held_out,
                        &config,
                        &options,
                        &s,
                        &mut evaluation::log_progress,
                    )
                })
                .map_err(|e| format!("clip of {clip} frames, {}: {e}", v.label))?;
            let score = scores
                .into_iter()
                .find(|s| s.model == "composed")
                .ok_or("no composed row")?;
            let model = compose_and_fit(&v.primitives, train, &target.names, &options, v.learn)?;
            rows.push(Row {
                clip,
                model: v.label.to_string(),
                score,
                target: Some(against_target(&model, &target, &config)?),
            });
        }
    }
    let mut csv = Table::new(&[
        "clip_frames",
        "model",
        "dtw_rel",
        "err@400ms",
        "err@1s",
        "amp_upper",
        "amp_lower",
        "period_upper",
        "period_lower",
        "target_amp_upper",
        "target_period_upper",
        "target_amp_lower",
        "target_period_lower",
        "fit_s",
    ]);
    let err_at = |s: &ModelScore, ms: u32| {
        s.horizons
            .iter()
            .find(|h| h.ms == ms)
            .and_then(|h| h.rmse)
            .unwrap_or(f64::NAN)
    };
    for r in &rows {
        csv.row(&[
            r.clip.to_string(),
            r.model.clone(),
            r.score.errors.dtw.relative.to_string(),
            err_at(&r.score, 400).to_string(),
            err_at(&r.score, 1000).to_string(),
            group(&r.score, "upper", false).to_string(),
            group(&r.score, "lower", false).to_string(),
            group(&r.score, "upper", true).to_string(),
            group(&r.score, "lower", true).to_string(),
            r.target.map_or(f64::NAN, |t| t[0].0).to_string(),
            r.target.map_or(f64::NAN, |t| t[0].1).to_string(),
            r.target.map_or(f64::NAN, |t| t[1].0).to_string(),
            r.target.map_or(f64::NAN, |t| t[1].1).to_string(),
            r.score.fit_seconds.to_string(),
        ]);
    }
    csv.write(&out.join("modular_recombination.csv"))?;

    // The generated motion of the cross-subject composition on the longest clip.
    let longest = *CLIP_FRAMES.last().ok_or("no clip")?;
    let names = &target.names;
    let clip_frames = Mat::from_fn(longest, target.y.ncols(), |i, j| target.y[(i, j)]);
    let composed = timer.step("compose on the longest clip and generate", || {
        compose_and_fit(
            &cross,
            clip_frames.as_ref(),
            names,
            &options,
            Learn::LatentsAndCouplings,
        )
    })?;
    let rollout = composed
        .rollout_mean(&composed.training_start(), ROLLOUT_FRAMES)
        .map_err(|e| format!("composed roll-out: {e}"))?;
    let md = walking::to_motion(&target, &composed, &rollout, start)?;
    let bvh = md
        .to_bvh(&skeleton, &start)
        .map_err(|e| format!("composed motion: {e}"))?;
    let path = out.join("modular_composed.bvh");
    bvh.write_file(&path, &WriteOptions { decimals: Some(4) })
        .map_err(|e| format!("writing {}: {e}", path.display()))?;

    // The page: the composition next to the three recordings it came from and went to.
    let recorded = |ds: &Dataset, skeleton: &Skeleton, start: RootStart| {
        let values: Vec<f64> = (0..ds.y.nrows())
            .flat_map(|i| (0..ds.y.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| ds.y[(i, j)])
            .collect();
        MotionData::new(ds.names.clone(), ds.frame_time, values, start)
            .and_then(|md| md.to_bvh(skeleton, &start))
            .map_err(|e| format!("recorded motion: {e}"))
    };
    let motion = |name: &str, title: String, skeleton: &Skeleton, bvh: &Bvh| StickMotion {
        name: name.into(),
        title,
        parents: skeleton.joints.iter().map(|j| j.parent).collect(),
        part: walking::joint_parts(skeleton),
        frames: walking::stick_frames(bvh),
    };
    let page = StickPage {
        title: "CGPDM modular primitives: CMU 07_01 arms on CMU 35_01 legs".into(),
        description: format!(
            "Generated by cargo xtask paper modular. composed: the upper-body primitive of a \
             model of CMU 07_01 and the lower-body primitive of a model of CMU 35_01, their \
             couplings learned on the first {longest} frames of CMU 35_02, {ROLLOUT_FRAMES} \
             frames generated (upper body red, lower body blue); next to it the recordings: \
             35_02 (the target), 07_01 (the arms' source), 35_01 (the legs' source)."
        ),
        fps: 1.0 / target.frame_time,
        part_names: vec!["upper".into(), "lower".into()],
        motions: vec![
            motion(
                "composed",
                "07_01 arms + 35_01 legs".into(),
                &skeleton,
                &bvh,
            ),
            motion(
                "35_02",
                "the target, recorded".into(),
                &skeleton,
                &recorded(&target, &skeleton, start)?,
            ),
            motion(
                "07_01",
                "the arms' source, recorded".into(),
                &other_skeleton,
                &recorded(&other, &other_skeleton, other_start)?,
            ),
            motion(
                "35_01",
                "the legs' source, recorded".into(),
                &source_skeleton,
                &recorded(&source, &source_skeleton, source_start)?,
            ),
        ],
    };
    let page_path = out.join("modular.html");
    timer.step("write modular.html", || page.write(&page_path))?;

    figure(out, &rows)?;
    write_recombination_report(&mut rep, &rows, &composed);
    Ok(rep)
}

/// The composition of `primitives` on `clip`, fitted as the `composed` row fits it (`learn`,
/// the latents through the fit's back-constraint where learned).
fn compose_and_fit(
    primitives: &[Primitive],
    clip: faer::MatRef<'_, f64>,
    names: &[String],
    options: &FitOptions,
    learn: Learn,
) -> Result<Cgpdm, String> {
    let settings = EvalSettings::new(1.0);
    let c = cgpdm::Clip {
        frames: clip,
        sequence_lengths: &[clip.nrows()],
        names,
    };
    let mut model =
        Cgpdm::compose_on(primitives, c, &settings.inference).map_err(|e| e.to_string())?;
    let fit = FitOptions {
        learn,
        back_constraint: options.back_constraint.filter(|_| learn.learns_latents()),
        ..options.clone()
    };
    model.fit(&fit).map_err(|e| e.to_string())?;
    Ok(model)
}

/// (amplitude, period ratio) of each part of `config` in a [`ROLLOUT_FRAMES`]-frame mean
/// roll-out of `model` from its training start, over the last quarter, against the whole
/// `target` recording.
fn against_target(
    model: &Cgpdm,
    target: &Dataset,
    config: &CgpdmConfig,
) -> Result<[(f64, f64); 2], String> {
    let parts: Vec<ColumnGroup> = config
        .parts
        .iter()
        .map(|p| ColumnGroup::new(p.name.clone(), p.columns.clone()))
        .collect();
    let reference = QualityReference::new(
        target.y.as_ref(),
        &target.lengths,
        &parts,
        &[],
        None,
        target.frame_time,
        QualitySettings::default(),
    )
    .map_err(|e| e.to_string())?;
    let rollout = model
        .rollout_mean(&model.training_start(), ROLLOUT_FRAMES)
        .and_then(|r| r.to_matrix(model))
        .map_err(|e| e.to_string())?;
    let q = reference
        .measure(rollout.as_ref())
        .map_err(|e| e.to_string())?;
    let of = |name: &str| {
        q.groups
            .iter()
            .find(|g| g.name == name)
            .map_or((f64::NAN, f64::NAN), |g| {
                (g.amplitude, g.period_ratio.unwrap_or(f64::NAN))
            })
    };
    Ok([of("upper"), of("lower")])
}

fn figure(out: &Path, rows: &[Row]) -> Result<(), String> {
    let models: Vec<String> = {
        let mut m: Vec<String> = rows.iter().map(|r| r.model.clone()).collect();
        m.dedup();
        let mut seen = Vec::new();
        // Zero-velocity stands still (DTW-MSE 1.5-2.7, amplitude 0): in the tables only.
        m.retain(|x| {
            let new = !seen.contains(x) && x != "zero-velocity";
            seen.push(x.clone());
            new
        });
        m
    };
    let colours = [
        PALETTE[1],
        PALETTE[2],
        PALETTE[0],
        PALETTE[4],
        PALETTE[3],
        PALETTE[5],
        RGBColor(0, 0, 0),
        RGBColor(20, 170, 190),
        RGBColor(190, 80, 140),
        RGBColor(120, 200, 60),
    ];
    let series = |value: &dyn Fn(&ModelScore) -> f64| -> Vec<Series> {
        models
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| &r.model == m)
                    .map(|r| (r.clip as f64, value(&r.score)))
                    .collect();
                Series::xy(
                    m.clone(),
                    pts.iter().map(|p| p.0).collect(),
                    pts.iter().map(|p| p.1).collect(),
                    colours[i % colours.len()],
                )
            })
            .collect()
    };
    Figure {
        title: "CMU 35_02 after a short clip: held-out error and roll-out amplitude of each model"
            .into(),
        columns: 2,
        panel_size: (620, 380),
        panels: vec![
            Panel::Lines(LinePlot {
                title: "held-out DTW-MSE / variance (capped at 1.5; zero-velocity: tables only)"
                    .into(),
                x_label: "clip frames the models and couplings are learned on".into(),
                y_label: "DTW-MSE / held-out variance".into(),
                series: series(&|s| s.errors.dtw.relative.min(1.5)),
                hlines: vec![1.0],
                vlines: Vec::new(),
            }),
            Panel::Lines(LinePlot {
                title: "upper-body amplitude ratio, frames 450-600 of 600".into(),
                x_label: "clip frames the models and couplings are learned on".into(),
                y_label: "last-quarter s.d. / clip s.d.".into(),
                series: series(&|s| group(s, "upper", false)),
                hlines: vec![1.0, 0.7, 1.3],
                vlines: Vec::new(),
            }),
        ],
    }
    .save(&out.join("modular"))?;
    Ok(())
}

fn write_recombination_report(rep: &mut Report, rows: &[Row], composed: &Cgpdm) {
    rep.heading(
        3,
        "A recombination across recordings (CMU 07_01 arms on CMU 35_01 legs)",
    );
    rep.paragraph(&format!(
        "The upper-body primitive of a model of CMU 07_01 (another subject) and the lower-body \
         primitive of a model of CMU 35_01, composed on the first frames of CMU 35_02 (which \
         neither saw) with their couplings, gains and the clip's latents learned, the \
         primitives' kernels held; every other row learned on the same clip; all scored on \
         the rest of 35_02; amplitude ratio over frames 450-600 of a {ROLLOUT_FRAMES}-frame \
         roll-out from the held-out start against the clip, and for the compositions \
         (target) amplitude and period ratio of one from the clip's start against the whole \
         of 35_02 (`modular_recombination.csv`, figure `modular`, roll-out \
         `modular_composed.bvh`)."
    ));
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let t = |i: usize, period: bool| {
                r.target.map_or("—".to_string(), |t| {
                    format_value(if period { t[i].1 } else { t[i].0 })
                })
            };
            vec![
                r.clip.to_string(),
                r.model.clone(),
                format_value(r.score.errors.dtw.relative),
                format_value(group(&r.score, "upper", false)),
                format_value(group(&r.score, "lower", false)),
                t(0, false),
                t(0, true),
                t(1, true),
                format!("{:.2}", r.score.fit_seconds),
            ]
        })
        .collect();
    rep.table(
        &[
            "clip",
            "row",
            "DTW-MSE / var.",
            "amp upper",
            "amp lower",
            "amp upper (target)",
            "period upper (target)",
            "period lower (target)",
            "fit s",
        ],
        &table,
    );
    let mut verdicts = Vec::new();
    for &clip in &CLIP_FRAMES {
        let get = |m: &str| rows.iter().find(|r| r.clip == clip && r.model == m);
        if let (Some(c), Some(sep), Some(nn)) = (
            get("composed 07_01 upper + 35_01 lower"),
            get("cgpdm-separate"),
            get("nearest-neighbour"),
        ) {
            let [(amp, per), _] = c.target.unwrap_or([(f64::NAN, f64::NAN); 2]);
            let d = c.score.errors.dtw.relative;
            let ok = (0.7..=1.3).contains(&amp)
                && (per - 1.0).abs() <= 0.1
                && d < sep.score.errors.dtw.relative
                && d < nn.score.errors.dtw.relative;
            verdicts.push(format!(
                "clip of {clip} frames: amplitude {}, period ratio {}, DTW-MSE {} against \
                 separate {} and nearest-neighbour {}: {}",
                format_value(amp),
                format_value(per),
                format_value(d),
                format_value(sep.score.errors.dtw.relative),
                format_value(nn.score.errors.dtw.relative),
                if ok { "target met" } else { "target missed" }
            ));
        }
    }
    rep.bullets(&verdicts);
    rep.paragraph(&format!(
        "Relative couplings of the composition on the longest clip (row m drives column r): {:?}.",
        composed
            .relative_coupling_matrix()
            .iter()
            .map(|r| r.iter().map(|v| format_value(*v)).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    ));
}
