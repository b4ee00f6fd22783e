//! `cargo xtask paper stability`: what the learned and modulated dynamics settle to, from
//! [`cgpdm::stability`].
//!
//! - **Known answers**: models fitted to the oscillators of [`crate::oscillators`] (Van der
//!   Pol: limit cycle; damped: fixed point; two independent: torus) over seeds 1-5 and
//!   observation noise 0.005, 0.02 and 0.1 at 300 frames; `stability_oscillators.csv`.
//! - **Lock time against coupling scale** for the walking and the treadmill model (the models
//!   of the `walking` and `treadmill` stages, fitted again here the same way): the off-diagonal
//!   couplings scaled by 10^(−2 + k/3), k = 0..12 (13 points from 0.01 to 100), the upper body
//!   started [`SHIFT`] frames out of phase, the measured lock time (phase error within 0.1π to
//!   the end of a 1000-frame mean roll-out, against the learned joint cycle) next to the
//!   predicted one ln(tol/|e₀|)/λ₍₂₎; `stability_lock.csv`, figure `stability_lock`.
//! - **Panels a)-f)** of the walking stage (and the same settings for the treadmill model):
//!   attractor, per-part attractor, period, amplitude, leading exponents, the contraction
//!   tests of [`mod@cgpdm::stability::contraction`]; `stability_panels.csv`.
//! - **The rest rule against `evaluate`'s**: for every setting above and every part, whether
//!   the part is named at a fixed point exactly when `evaluate`'s rule says it died
//!   (amplitude ratio below `died_below` = 0.1 over the measured window) or its latent
//!   amplitude is still falling (last block below half the first).

use std::path::Path;

use cgpdm::stability::{
    Attractor, ClassifyOptions, ModelStability, PhaseReference, StabilityOptions, model_stability,
};
use cgpdm::{Cgpdm, CouplingPreset, InitialState};

use super::coupling::{NOISES, SEEDS, SWEEP_FRAMES};
use super::walking::SHIFT;
use super::{mocap, treadmill, walking};
use crate::csv::Table;
use crate::oscillators::{Oscillator, OscillatorCase, OscillatorResult, run_oscillator};
use crate::plot::{Figure, LinePlot, PALETTE, Panel, Series, format_number};
use crate::report::Report;
use crate::timer::Stages;

/// Points of the coupling-scale axis: 10^(−2 + k/3), k = 0..[`SCALE_POINTS`).
pub const SCALE_POINTS: usize = 13;

/// The coupling scales 0.01 … 100 of the lock-time curve.
pub fn scales() -> Vec<f64> {
    (0..SCALE_POINTS)
        .map(|k| 10f64.powf(-2.0 + k as f64 / 3.0))
        .collect()
}

/// Whether a predicted lock time matches the measured one: within 1.5× or 3 frames,
/// whichever is larger (the target).
pub fn lock_agrees(measured: f64, predicted: f64) -> bool {
    (predicted - measured).abs() <= 3.0
        || (predicted >= measured / 1.5 && predicted <= 1.5 * measured)
}

/// Every oscillator case of the stage.
pub fn oscillator_cases() -> Vec<OscillatorCase> {
    let mut out = Vec::new();
    for system in Oscillator::ALL {
        for &noise in &NOISES {
            for &seed in &SEEDS {
                out.push(OscillatorCase {
                    system,
                    frames: SWEEP_FRAMES,
                    noise,
                    seed,
                });
            }
        }
    }
    out
}

/// Runs the cases two at a time (one per core).
fn run_oscillators(cases: &[OscillatorCase]) -> Result<Vec<OscillatorResult>, String> {
    crate::pool::map_parallel(cases, run_oscillator)
        .into_iter()
        .collect()
}

/// A fitted mocap model with its upper and lower part.
struct MocapModel {
    name: &'static str,
    model: Cgpdm,
    upper: usize,
    lower: usize,
    frame_time: f64,
}

fn part_index(model: &Cgpdm, name: &str, which: &str) -> Result<usize, String> {
    model
        .parts()
        .iter()
        .position(|p| p.name() == name)
        .ok_or_else(|| format!("{which} model: no part `{name}`"))
}

/// One measured setting of a mocap model.
struct SettingRow {
    model: &'static str,
    setting: String,
    scale: Option<f64>,
    shift: usize,
    result: ModelStability,
}

fn measure(
    m: &MocapModel,
    preset: CouplingPreset,
    shift: usize,
    reference: Option<&PhaseReference>,
    options: &StabilityOptions,
) -> Result<ModelStability, String> {
    let mut model = m.model.clone();
    model
        .apply_preset(preset)
        .map_err(|e| format!("{}: {e}", m.name))?;
    let mut initial = vec![InitialState::training_start(0); model.n_parts()];
    initial[m.upper] = InitialState::FromTraining {
        sequence: 0,
        frame: shift,
    };
    model_stability(&model, &initial, reference, options).map_err(|e| format!("{}: {e}", m.name))
}

/// The rest rule against `evaluate`'s, over many parts: a part is named at a fixed point
/// exactly when it died by `evaluate`'s rule (amplitude ratio below `died_below`) or its latent
/// amplitude is still falling.
struct RestCheck {
    died_below: f64,
    classify: ClassifyOptions,
    checked: usize,
    agree: usize,
    resting: usize,
    disagreements: Vec<String>,
}

impl RestCheck {
    /// Checks one part (`label` names the model and setting); whether the rule holds for it.
    fn part(&mut self, label: &str, part: &cgpdm::stability::PartStability) -> bool {
        let named = part.attractor == Attractor::FixedPoint;
        let died = part.amplitude.is_some_and(|a| a < self.died_below);
        let falling = part.latent.is_some_and(|l| l.decays(&self.classify));
        let ok = named == (died || falling);
        self.checked += 1;
        self.agree += usize::from(ok);
        self.resting += usize::from(named);
        if !ok {
            self.disagreements.push(format!(
                "{label}: part {} named {}, amplitude ratio {}, latent {}",
                part.name,
                part.attractor.name(),
                part.amplitude.map_or("–".into(), |a| format!("{a:.3}")),
                if falling { "falling" } else { "holding" }
            ));
        }
        ok
    }
}

/// Exponent i of the spectrum (per frame; NaN without one).
fn lyap(result: &ModelStability, i: usize) -> f64 {
    spectrum_entry(result, i, |s| &s.exponents)
}

/// The error of exponent i (NaN without a spectrum).
fn lyap_err(result: &ModelStability, i: usize) -> f64 {
    spectrum_entry(result, i, |s| &s.errors)
}

fn spectrum_entry(
    result: &ModelStability,
    i: usize,
    column: fn(&cgpdm::stability::LyapunovSpectrum) -> &[f64],
) -> f64 {
    result
        .classification
        .spectrum
        .as_ref()
        .and_then(|s| column(s).get(i).copied())
        .unwrap_or(f64::NAN)
}

/// The measured and predicted lock time (frames) of a setting started out of phase.
fn lock_times(result: &ModelStability) -> (Option<f64>, Option<f64>) {
    result.lock.as_ref().map_or((None, None), |l| {
        (l.measured.map(|f| f as f64), l.predicted)
    })
}

fn opt_num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or("never".into(), |x| format!("{x:.1}"))
}

/// Fits the walking and treadmill models and the oscillators, and writes the tables, the
/// figure and the report section.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let options = StabilityOptions::default();
    let died_below = options.quality.died_below;

    // Known answers.
    let cases = oscillator_cases();
    let osc = timer.step(
        &format!(
            "oscillators: {} fits (3 systems × 5 seeds × 3 noise levels)",
            cases.len()
        ),
        || run_oscillators(&cases),
    )?;
    let mut t = Table::new(&[
        "system",
        "expected",
        "frames",
        "noise",
        "seed",
        "attractor",
        "passes",
        "lambda_1",
        "lambda_2",
        "lambda_3",
        "iterations",
        "converged",
    ]);
    for r in &osc {
        t.row(&[
            r.case.system.name().to_string(),
            r.case.system.expected().name().to_string(),
            r.case.frames.to_string(),
            r.case.noise.to_string(),
            r.case.seed.to_string(),
            r.attractor().name().to_string(),
            r.passes().to_string(),
            format!("{:.5}", lyap(&r.stability, 0)),
            format!("{:.5}", lyap(&r.stability, 1)),
            format!("{:.5}", lyap(&r.stability, 2)),
            r.iterations.to_string(),
            r.converged.to_string(),
        ]);
    }
    t.write(&out.join("stability_oscillators.csv"))?;

    // The two mocap models.
    let (wds, _, _) = timer.step("read walking", walking::load)?;
    let (tds, _, _) = timer.step("read treadmill", treadmill::load)?;
    let mut models = Vec::new();
    for (name, ds, latent, iterations) in [
        ("walking", &wds, walking::LATENT_DIM, walking::ITERATIONS),
        (
            "treadmill",
            &tds,
            treadmill::LATENT_DIM,
            treadmill::ITERATIONS,
        ),
    ] {
        let learned = timer.step(&format!("fit the {name} model"), || {
            mocap::fit(ds, latent, &cgpdm::FitOptions::scg(iterations), None)
        })?;
        let model = learned.model;
        models.push(MocapModel {
            name,
            upper: part_index(&model, "upper", name)?,
            lower: part_index(&model, "lower", name)?,
            frame_time: ds.frame_time,
            model,
        });
    }

    let mut rows: Vec<SettingRow> = Vec::new();
    for m in &models {
        let reference = PhaseReference::new(&m.model, options.frames)
            .map_err(|e| format!("{}: phase reference: {e}", m.name))?;
        timer.step(
            &format!("{}: lock time at {SCALE_POINTS} coupling scales", m.name),
            || -> Result<(), String> {
                for s in scales() {
                    let result = measure(
                        m,
                        CouplingPreset::ScaleOffDiagonal(s),
                        SHIFT,
                        Some(&reference),
                        &options,
                    )?;
                    rows.push(SettingRow {
                        model: m.name,
                        setting: format!("scale={}", format_number(s)),
                        scale: Some(s),
                        shift: SHIFT,
                        result,
                    });
                }
                Ok(())
            },
        )?;
        timer.step(
            &format!("{}: panels a)-f)", m.name),
            || -> Result<(), String> {
                for (key, title, preset, shift) in walking::settings(m.upper, m.lower) {
                    let phase = (shift > 0).then_some(&reference);
                    let result = measure(m, preset, shift, phase, &options)?;
                    rows.push(SettingRow {
                        model: m.name,
                        setting: format!("{key}) {title}"),
                        scale: None,
                        shift,
                        result,
                    });
                }
                Ok(())
            },
        )?;
    }

    // Tables.
    let part_names: Vec<String> = models[0]
        .model
        .parts()
        .iter()
        .map(|p| p.name().to_string())
        .collect();
    let mut header: Vec<String> = [
        "model",
        "setting",
        "scale",
        "shift",
        "attractor",
        "period_frames",
        "lambda_1",
        "lambda_1_err",
        "lambda_2",
        "lambda_2_err",
        "lambda_3",
        "lock_measured",
        "lock_predicted",
        "lock_agrees",
        "relative_phase_rate",
        "contraction",
        "log_norm_identity_max",
        "log_norm_fitted_max",
        "transverse_max",
        "transverse_mean",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for p in &part_names {
        header.push(format!("{p}_attractor"));
        header.push(format!("{p}_amplitude"));
        header.push(format!("{p}_rest_frame"));
        header.push(format!("{p}_rest_rule_agrees"));
    }
    let mut lock_table = Table::new(&header);
    let mut panel_table = Table::new(&header);
    let mut rest = RestCheck {
        died_below,
        classify: options.classify.clone(),
        checked: 0,
        agree: 0,
        resting: 0,
        disagreements: Vec::new(),
    };
    let mut lock_pairs = 0usize;
    let mut lock_hits = 0usize;
    for row in &rows {
        let r = &row.result;
        let (meas, pred) = lock_times(r);
        let agrees = match (meas, pred.filter(|p| p.is_finite())) {
            (Some(a), Some(b)) => {
                lock_pairs += 1;
                let ok = lock_agrees(a, b);
                lock_hits += usize::from(ok);
                ok.to_string()
            }
            _ => String::new(),
        };
        let mut cells = vec![
            row.model.to_string(),
            row.setting.clone(),
            row.scale.map_or(String::new(), |s| format!("{s:.4}")),
            row.shift.to_string(),
            r.classification.attractor.name().to_string(),
            r.period.map_or(String::new(), |p| format!("{p:.2}")),
            format!("{:.5}", lyap(r, 0)),
            format!("{:.5}", lyap_err(r, 0)),
            format!("{:.5}", lyap(r, 1)),
            format!("{:.5}", lyap_err(r, 1)),
            format!("{:.5}", lyap(r, 2)),
            meas.map_or(String::new(), |v| format!("{v:.0}")),
            pred.map_or(String::new(), |v| format!("{v:.1}")),
            agrees,
        ];
        let c = r.contraction.as_ref();
        let num = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
        cells.push(num(r.lock.as_ref().and_then(|l| l.rate)));
        cells.push(c.map_or(String::new(), |c| c.verdict.label().to_string()));
        cells.push(num(c.map(|c| c.region.identity_max)));
        cells.push(num(
            c.and_then(|c| c.region.fitted.as_ref().map(|f| f.max_log_norm))
        ));
        cells.push(num(c.and_then(|c| c.transverse.map(|t| t.max))));
        cells.push(num(c.and_then(|c| c.transverse.map(|t| t.mean))));
        for p in &r.parts {
            let ok = rest.part(&format!("{} {}", row.model, row.setting), p);
            cells.push(p.attractor.name().to_string());
            cells.push(p.amplitude.map_or(String::new(), |a| format!("{a:.3}")));
            cells.push(p.rest.map_or(String::new(), |c| format!("{:.0}", c.frames)));
            cells.push(ok.to_string());
        }
        if row.scale.is_some() {
            lock_table.row(&cells);
        } else {
            panel_table.row(&cells);
        }
    }
    // The oscillator models too: the damped one must rest, the others must not.
    let mocap_resting = rest.resting;
    for r in &osc {
        for p in &r.stability.parts {
            rest.part(&r.case.to_string(), p);
        }
    }
    let osc_resting = rest.resting - mocap_resting;
    lock_table.write(&out.join("stability_lock.csv"))?;
    panel_table.write(&out.join("stability_panels.csv"))?;

    // Figure: lock time and the leading exponents against log10(scale).
    let mut panels = Vec::new();
    for m in &models {
        let of_model: Vec<&SettingRow> = rows
            .iter()
            .filter(|r| r.model == m.name && r.scale.is_some())
            .collect();
        let pick = |f: &dyn Fn(&SettingRow) -> Option<f64>| -> (Vec<f64>, Vec<f64>) {
            of_model
                .iter()
                .filter_map(|r| {
                    f(r).filter(|v| v.is_finite())
                        .map(|v| (r.scale.unwrap_or(1.0).log10(), v))
                })
                .unzip()
        };
        let (xm, ym) = pick(&|r| lock_times(&r.result).0);
        let (xp, yp) = pick(&|r| lock_times(&r.result).1);
        panels.push(Panel::Lines(LinePlot {
            title: format!(
                "{}: frames to lock (upper {SHIFT} frames out of phase)",
                m.name
            ),
            x_label: "log10 coupling scale".into(),
            y_label: "frames".into(),
            series: vec![
                Series::xy("measured", xm, ym, PALETTE[0]),
                Series::xy("predicted (linearised relative phase)", xp, yp, PALETTE[1]),
            ],
            vlines: vec![0.0],
            hlines: Vec::new(),
        }));
        let (x1, y1) = pick(&|r| Some(lyap(&r.result, 0)));
        let (x2, y2) = pick(&|r| Some(lyap(&r.result, 1)));
        let (xf, yf) = pick(&|r| r.result.lock.as_ref().and_then(|l| l.rate));
        panels.push(Panel::Lines(LinePlot {
            title: format!("{}: leading exponents and the relative phase's", m.name),
            x_label: "log10 coupling scale".into(),
            y_label: "per frame".into(),
            series: vec![
                Series::xy("λ1", x1, y1, PALETTE[0]),
                Series::xy("λ2", x2, y2, PALETTE[2]),
                Series::xy("λφ (relative phase)", xf, yf, PALETTE[1]),
            ],
            vlines: vec![0.0],
            hlines: vec![0.0],
        }));
    }
    let fig = Figure {
        title: "Synchronisation against coupling scale: measured and predicted lock time".into(),
        columns: 2,
        panel_size: (460, 320),
        panels,
    };
    timer.step("draw stability_lock", || {
        fig.save(&out.join("stability_lock"))
    })?;

    // Report.
    let mut rep = Report::new();
    rep.heading(2, "Stability and synchronisation (`cgpdm::stability`)");
    rep.paragraph(
        "Known answers: models (library defaults) fitted to noisy observations of oscillators \
         whose attractor is known, named by the Lyapunov spectrum of their mean dynamics from \
         the training start (`stability_oscillators.csv`):",
    );
    let mut osc_rows = Vec::new();
    for system in Oscillator::ALL {
        let mut cells = vec![
            system.name().to_string(),
            system.expected().name().to_string(),
        ];
        for &noise in &NOISES {
            let of: Vec<&OscillatorResult> = osc
                .iter()
                .filter(|r| r.case.system == system && r.case.noise == noise)
                .collect();
            let pass = of.iter().filter(|r| r.passes()).count();
            let misses: Vec<String> = of
                .iter()
                .filter(|r| !r.passes())
                .map(|r| format!("seed {}: {}", r.case.seed, r.attractor().name()))
                .collect();
            cells.push(if misses.is_empty() {
                format!("{pass}/{}", of.len())
            } else {
                format!("{pass}/{} ({})", of.len(), misses.join(", "))
            });
        }
        osc_rows.push(cells);
    }
    let mut osc_header = vec!["system".to_string(), "expected".to_string()];
    osc_header.extend(NOISES.iter().map(|n| format!("noise {n}")));
    rep.table(&osc_header, &osc_rows);
    let total_pass = osc.iter().filter(|r| r.passes()).count();
    rep.paragraph(&format!(
        "{total_pass}/{} oscillator models named their system's attractor.",
        osc.len()
    ));

    for m in &models {
        rep.paragraph(&format!(
            "**{}** ({:.0} frames/s): the off-diagonal couplings scaled, the upper body started \
             {SHIFT} frames out of phase; lock = phase error within 0.1π of the learned \
             relation to the end of a {}-frame mean roll-out:",
            m.name,
            1.0 / m.frame_time,
            options.frames
        ));
        let table: Vec<Vec<String>> = rows
            .iter()
            .filter(|r| r.model == m.name)
            .map(|r| {
                let res = &r.result;
                let parts: Vec<String> = res
                    .parts
                    .iter()
                    .map(|p| {
                        format!(
                            "{} {} ({})",
                            p.name,
                            p.attractor.name(),
                            p.amplitude.map_or("–".into(), |a| format!("{a:.2}"))
                        )
                    })
                    .collect();
                let (meas, pred) = match (res.lock.as_ref(), lock_times(res)) {
                    (None, _) => ("–".into(), "–".into()),
                    (Some(_), (m, p)) => (opt_num(m), opt_num(p)),
                };
                let contraction = res.contraction.as_ref().map_or("–".to_string(), |c| {
                    format!(
                        "{} ({:+.2} / {}, {})",
                        c.verdict.label(),
                        c.region.identity_max,
                        c.region
                            .fitted
                            .as_ref()
                            .map_or("–".into(), |f| format!("{:+.2}", f.max_log_norm)),
                        c.transverse
                            .map_or("–".into(), |t| format!("{:+.2}", t.max))
                    )
                });
                vec![
                    r.setting.clone(),
                    res.classification.attractor.name().to_string(),
                    format!("{:+.4} / {:+.4}", lyap(res, 0), lyap(res, 1)),
                    parts.join(", "),
                    meas,
                    pred,
                    contraction,
                ]
            })
            .collect();
        let curve: Vec<&SettingRow> = rows
            .iter()
            .filter(|r| r.model == m.name && r.scale.is_some())
            .collect();
        let locks = |r: &SettingRow| r.result.lock.as_ref().and_then(|l| l.measured);
        let never: Vec<String> = curve
            .iter()
            .filter(|r| locks(r).is_none())
            .map(|r| r.setting.trim_start_matches("scale=").to_string())
            .collect();
        let at = |x: f64| {
            curve
                .iter()
                .find(|r| r.scale.is_some_and(|s| (s / x - 1.0).abs() < 1e-6))
                .map_or("–".to_string(), |r| {
                    locks(r).map_or("never".into(), |f| f.to_string())
                })
        };
        rep.paragraph(&format!(
            "{}: no lock within the roll-out at scale {}; measured lock at ×0.1 / ×1 / ×10 / \
             ×100: {} / {} / {} / {} frames.",
            m.name,
            if never.is_empty() {
                "none".to_string()
            } else {
                never.join(", ")
            },
            at(0.1),
            at(1.0),
            at(10.0),
            at(100.0)
        ));
        rep.table(
            &[
                "setting",
                "attractor",
                "λ1 / λ2 (per frame)",
                "parts (amplitude ratio)",
                "lock measured",
                "lock predicted",
                "contraction (log-norm identity / fitted, transverse max)",
            ],
            &table,
        );
    }
    rep.image("lock time against coupling scale", "stability_lock.png");
    rep.paragraph(&format!(
        "Predicted against measured lock time within 1.5× or 3 frames: {lock_hits}/{lock_pairs} \
         settings where both are finite. Rest rule against `evaluate`'s (a part named at a \
         fixed point exactly when its amplitude ratio is below {died_below} or its latent \
         amplitude still falls): {}/{} parts agree, over every setting above ({mocap_resting} \
         parts at rest) and the oscillator models ({osc_resting} of whose parts rest){}.",
        rest.agree,
        rest.checked,
        if rest.disagreements.is_empty() {
            String::new()
        } else {
            format!("; the others: {}", rest.disagreements.join("; "))
        }
    ));
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_axis_runs_from_a_hundredth_to_a_hundred_through_one() {
        let s = scales();
        assert_eq!(s.len(), SCALE_POINTS);
        assert!((s[0] - 0.01).abs() < 1e-12 && (s[12] - 100.0).abs() < 1e-9);
        assert!((s[6] - 1.0).abs() < 1e-12);
        assert!(
            s.windows(2)
                .all(|w| (w[1] / w[0] - 10f64.powf(1.0 / 3.0)).abs() < 1e-9)
        );
    }

    #[test]
    fn lock_agreement_is_within_one_and_a_half_times_or_three_frames() {
        assert!(lock_agrees(2.0, 5.0)); // 3 frames
        assert!(!lock_agrees(2.0, 5.5));
        assert!(lock_agrees(100.0, 149.0));
        assert!(lock_agrees(100.0, 67.0));
        assert!(!lock_agrees(100.0, 151.0));
        assert!(!lock_agrees(100.0, 66.0));
    }
}
