//! `cgpdm stability`: the attractor of a model's mean dynamics under coupling settings, part by
//! part, through [`cgpdm::stability::model_stability`].

use cgpdm::stability::{
    Contraction, ModelStability, PhaseReference, StabilityOptions, model_stability,
};
use cgpdm::{Cgpdm, InitialState};
use serde_json::{Map, Value, json};

use crate::generate::{apply_couplings, parse_phase_shifts};
use crate::modelfile;
use crate::output::{Output, Table, output_format};
use crate::{CliError, StabilityArgs};

/// The most frames of the roll-out each setting is measured on.
pub const MAX_FRAMES: usize = 100_000;

/// `scale=X` at 12 log-spaced points from 0.01 to 100, X to three significant digits.
fn scale_settings() -> Vec<String> {
    (0..12)
        .map(|i| {
            let x = 10f64.powf(-2.0 + 4.0 * i as f64 / 11.0);
            let decimals = (2 - x.log10().floor() as i64).max(0) as usize;
            let mut v = format!("{x:.decimals$}");
            if v.contains('.') {
                v = v.trim_end_matches('0').trim_end_matches('.').to_string();
            }
            format!("scale={v}")
        })
        .collect()
}

/// The settings measured without `--setting`: learned, decoupled, every A-drives-B, the scales.
fn default_settings(model: &Cgpdm) -> Vec<String> {
    let names: Vec<&str> = model.parts().iter().map(|p| p.name()).collect();
    let mut out = vec!["learned".to_string(), "decoupled".to_string()];
    for a in &names {
        for b in &names {
            if a != b {
                out.push(format!("{a}-drives-{b}"));
            }
        }
    }
    out.extend(scale_settings());
    out
}

/// One measured setting.
struct Row {
    setting: String,
    result: ModelStability,
}

fn opt(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite())
        .map_or(Value::Null, |x| json!(x))
}

/// The numbers of the contraction tests: the largest log-norm in the identity metric and in
/// the fitted one, the transverse maximum and mean (per frame; `None` where a test was not
/// made).
fn contraction_numbers(c: Option<&Contraction>) -> [Option<f64>; 4] {
    let Some(c) = c else {
        return [None; 4];
    };
    [
        Some(c.region.identity_max),
        c.region.fitted.as_ref().map(|f| f.max_log_norm),
        c.transverse.map(|t| t.max),
        c.transverse.map(|t| t.mean),
    ]
}

/// The contraction tests in the JSON: `null` without them (a diverging run, a compact model).
fn contraction_json(c: Option<&Contraction>) -> Value {
    let Some(contraction) = c else {
        return Value::Null;
    };
    let [identity, fitted, t_max, t_mean] = contraction_numbers(c);
    json!({
        "verdict": contraction.verdict.label(),
        "reason": contraction.verdict.to_string(),
        "identity_max": opt(identity),
        "fitted_max": opt(fitted),
        "mean_jacobian_radius": opt(Some(contraction.region.mean_radius)),
        "transverse_max": opt(t_max),
        "transverse_mean": opt(t_mean),
    })
}

fn row_json(row: &Row, frame_time: f64) -> Value {
    let r = &row.result;
    let mut parts = Map::new();
    let mut amplitude = Map::new();
    let mut rest = Map::new();
    for p in &r.parts {
        parts.insert(p.name.clone(), json!(p.attractor.name()));
        amplitude.insert(p.name.clone(), opt(p.amplitude));
        rest.insert(p.name.clone(), opt(p.rest.map(|x| x.frames)));
    }
    let spectrum = r.classification.spectrum.as_ref();
    json!({
        "setting": row.setting,
        "attractor": r.classification.attractor.name(),
        "part_attractor": parts,
        "period_frames": opt(r.period),
        "period_seconds": opt(r.period.map(|p| p * frame_time)),
        "amplitude": amplitude,
        "rest_frames": rest,
        "lyapunov": spectrum.map_or(Value::Null, |s| json!(s.exponents)),
        "lyapunov_errors": spectrum.map_or(Value::Null, |s| json!(s.errors)),
        "divergence_step": r.classification.divergence.map_or(Value::Null, |d| json!(d.0)),
        "initial_phase_error": opt(r.lock.as_ref().map(|l| l.initial_error)),
        "lock_frames_measured": r.lock.as_ref().and_then(|l| l.measured).map_or(Value::Null, |m| json!(m)),
        "lock_frames_predicted": opt(r.lock.as_ref().and_then(|l| l.predicted)),
        "contraction": contraction_json(r.contraction.as_ref()),
    })
}

/// A CSV field: quoted when it holds a comma, quote, semicolon or line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', ';', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| format!("{x}"))
}

fn to_csv(rows: &[Row], names: &[String], frame_time: f64) -> String {
    let n_exp = rows
        .iter()
        .filter_map(|r| r.result.classification.spectrum.as_ref())
        .map(|s| s.exponents.len())
        .max()
        .unwrap_or(0);
    let mut header = vec!["setting".to_string(), "attractor".to_string()];
    header.extend(names.iter().map(|n| format!("part_attractor.{n}")));
    header.extend(["period_frames".to_string(), "period_seconds".to_string()]);
    header.extend(names.iter().map(|n| format!("amplitude.{n}")));
    header.extend(names.iter().map(|n| format!("rest_frames.{n}")));
    header.extend((1..=n_exp).map(|i| format!("lyapunov.{i}")));
    header.extend(
        [
            "lock_frames_measured",
            "lock_frames_predicted",
            "contraction",
            "contraction_identity_max",
            "contraction_fitted_max",
            "contraction_transverse_max",
            "contraction_transverse_mean",
        ]
        .map(String::from),
    );
    let mut out = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for row in rows {
        let r = &row.result;
        let mut cells = vec![
            csv_field(&row.setting),
            r.classification.attractor.name().to_string(),
        ];
        cells.extend(r.parts.iter().map(|p| p.attractor.name().to_string()));
        cells.push(num(r.period));
        cells.push(num(r.period.map(|p| p * frame_time)));
        cells.extend(r.parts.iter().map(|p| num(p.amplitude)));
        cells.extend(r.parts.iter().map(|p| num(p.rest.map(|x| x.frames))));
        let exps = r
            .classification
            .spectrum
            .as_ref()
            .map_or(&[][..], |s| &s.exponents[..]);
        cells.extend((0..n_exp).map(|i| num(exps.get(i).copied())));
        cells.push(
            r.lock
                .as_ref()
                .and_then(|l| l.measured)
                .map_or(String::new(), |m| m.to_string()),
        );
        cells.push(num(r.lock.as_ref().and_then(|l| l.predicted)));
        let c = r.contraction.as_ref();
        cells.push(c.map_or(String::new(), |c| c.verdict.label().to_string()));
        cells.extend(contraction_numbers(c).map(num));
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn short(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite())
        .map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

/// A rate with its sign to 3 decimals, `-` when absent.
fn signed(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or("-".to_string(), |x| format!("{x:+.3}"))
}

fn print_table(rows: &[Row], frame_time: f64) {
    println!(
        "setting | attractor | parts | period frames (s) | amplitude per part | largest exponents (per frame) | lock frames measured / predicted | contraction | log-norm identity / fitted, transverse max / mean (per frame)"
    );
    for row in rows {
        let r = &row.result;
        let parts: Vec<String> = r
            .parts
            .iter()
            .map(|p| {
                let rest = p
                    .rest
                    .map_or(String::new(), |x| format!(", rests ~{:.0}", x.frames));
                format!("{} {}{rest}", p.name, p.attractor.name())
            })
            .collect();
        let amps: Vec<String> = r
            .parts
            .iter()
            .map(|p| format!("{} {}", p.name, short(p.amplitude, 3)))
            .collect();
        let exps = r
            .classification
            .spectrum
            .as_ref()
            .map_or("-".to_string(), |s| {
                s.exponents
                    .iter()
                    .take(3)
                    .map(|l| format!("{l:+.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            });
        let lock = match &r.lock {
            Some(l) => format!(
                "{} / {}",
                l.measured.map_or("never".to_string(), |m| m.to_string()),
                l.predicted
                    .map_or("never".to_string(), |p| format!("{p:.1}"))
            ),
            None => "-".to_string(),
        };
        let c = r.contraction.as_ref();
        let [identity, fitted, t_max, t_mean] = contraction_numbers(c).map(signed);
        println!(
            "{} | {} | {} | {} ({}) | {} | {} | {} | {} | {identity} / {fitted}, {t_max} / {t_mean}",
            row.setting,
            r.classification.attractor.name(),
            parts.join(", "),
            short(r.period, 1),
            short(r.period.map(|p| p * frame_time), 3),
            amps.join(", "),
            exps,
            lock,
            c.map_or("-", |c| c.verdict.label()),
        );
    }
}

/// Runs `cgpdm stability`.
pub fn run(args: &StabilityArgs) -> Result<(), CliError> {
    let output = args
        .output
        .as_deref()
        .map(|o| {
            let table = output_format(o)?;
            Ok::<_, CliError>((
                table,
                Output::prepare("-o", o, std::slice::from_ref(&args.model))?,
            ))
        })
        .transpose()?;
    if args.frames < 8 || args.frames > MAX_FRAMES {
        return Err(CliError::new(format!(
            "--frames {}: between 8 and {MAX_FRAMES} frames",
            args.frames
        )));
    }
    let modelfile::Loaded { file, model, .. } = modelfile::load(&args.model)?;
    let frame_time = file.source.frame_time;
    let names: Vec<String> = model.parts().iter().map(|p| p.name().to_string()).collect();
    let seq_len = file.model.sequence_lengths.first().copied().unwrap_or(0);
    let shifts = parse_phase_shifts(&args.phase_shift, &model, 0, seq_len)?;
    let initial: Vec<InitialState> = shifts
        .iter()
        .map(|&frame| InitialState::FromTraining { sequence: 0, frame })
        .collect();
    let given = !args.settings.is_empty();
    let settings = if given {
        args.settings.clone()
    } else {
        default_settings(&model)
    };
    // Every given setting parsed and applied before any is measured.
    let mut models = Vec::with_capacity(settings.len());
    for spec in &settings {
        let mut m = model.clone();
        match apply_couplings(&mut m, std::slice::from_ref(spec)) {
            Ok(()) => models.push((spec.clone(), m)),
            Err(e) if given => return Err(CliError::new(format!("--setting: {e}"))),
            Err(e) => eprintln!("cgpdm: note: setting `{spec}` skipped: {e}"),
        }
    }
    let reference = if args.phase_shift.is_empty() {
        None
    } else {
        if model.n_parts() < 2 {
            return Err(CliError::new(
                "--phase-shift: the phase lock needs a model of at least 2 parts",
            ));
        }
        Some(
            PhaseReference::new(&model, args.frames)
                .map_err(|e| CliError::new(format!("--phase-shift: {e}")))?,
        )
    };
    let options = StabilityOptions {
        frames: args.frames,
        ..StabilityOptions::default()
    };
    let mut rows = Vec::with_capacity(models.len());
    for (setting, m) in &models {
        match model_stability(m, &initial, reference.as_ref(), &options) {
            Ok(result) => rows.push(Row {
                setting: setting.clone(),
                result,
            }),
            Err(e) if given => return Err(CliError::new(format!("setting `{setting}`: {e}"))),
            // One of the default settings the model cannot be measured under (a singular
            // Jacobian, say) does not cost the others.
            Err(e) => eprintln!("cgpdm: note: setting `{setting}` skipped: {e}"),
        }
    }
    print_table(&rows, frame_time);
    if let Some((table, out)) = output {
        let text = match table {
            Table::Csv => to_csv(&rows, &names, frame_time),
            Table::Json => {
                let list: Vec<Value> = rows.iter().map(|r| row_json(r, frame_time)).collect();
                serde_json::to_string_pretty(&list)
                    .map_err(|e| CliError::new(format!("cannot encode the table: {e}")))?
            }
        };
        let path = out.path().display().to_string();
        Output::commit_all(vec![(out, text.into_bytes())])?;
        println!("wrote {path}");
    }
    Ok(())
}
