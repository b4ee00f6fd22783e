//! `cgpdm fit`.

use std::io::IsTerminal;
use std::time::Instant;

use cgpdm::{Cgpdm, FitOptions, FitReport};
use gp_optim::{Control, Progress};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::input::SavedFormat;
use crate::modelfile::{FitSummary, ModelFile, Source};
use crate::output::Output;
use crate::prepare::{self, Training};
use crate::{CliError, FitArgs};

/// Fits `model` with `options` (SCG with an iteration cap and usually a convergence rule),
/// showing progress on stderr unless `quiet` (a bar on a terminal, else a plain line every
/// 100 iterations). Returns the fit report and the seconds it took.
pub fn fit_with_progress(
    model: &mut Cgpdm,
    options: &FitOptions,
    quiet: bool,
) -> Result<(FitReport, f64), CliError> {
    let iterations = match &options.optimizer {
        gp_optim::Optimizer::Scg(o) => o.max_iterations,
        gp_optim::Optimizer::Minimize(_) => 0,
    };
    let started = Instant::now();
    let fancy = !quiet && std::io::stderr().is_terminal();
    let bar = if fancy {
        let b =
            ProgressBar::with_draw_target(Some(iterations as u64), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} {elapsed_precise} {bar:20.cyan/blue} iteration {pos}/{len}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    // Without a terminal (logs, CI): a plain line every 100 iterations (or every tenth of a
    // smaller cap).
    let every = (iterations / 10).clamp(1, 100);
    let mut last_line = 0usize;
    let mut observer = |p: &Progress<'_>| {
        let it = p.iteration;
        if fancy {
            bar.set_position(it as u64);
            let secs = started.elapsed().as_secs_f64();
            let rate = if secs > 0.0 { it as f64 / secs } else { 0.0 };
            bar.set_message(format!("objective {:.4}  {rate:.1} it/s", p.value));
        } else if !quiet && (it >= last_line + every || it == iterations) {
            last_line = it;
            let secs = started.elapsed().as_secs_f64();
            eprintln!(
                "cgpdm: iteration {it}/{iterations}  objective {:.4}  {:.1} it/s",
                p.value,
                if secs > 0.0 { it as f64 / secs } else { 0.0 }
            );
        }
        Control::Continue
    };
    let report = model
        .fit_observed(options, &mut observer)
        .map_err(|e| CliError::new(e.to_string()))?;
    bar.finish_and_clear();
    Ok((report, started.elapsed().as_secs_f64()))
}

/// Runs `cgpdm fit`.
pub fn run(args: &FitArgs) -> Result<(), CliError> {
    prepare::check_model_args(&args.model)?;
    let output = args
        .output
        .as_deref()
        .map(|path| {
            if !path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("json"))
            {
                return Err(CliError::new(format!(
                    "-o {}: the model file must end in .json",
                    path.display()
                )));
            }
            Output::prepare("-o", path, &args.data.recordings)
        })
        .transpose()?;
    let mut training = prepare::read_training(&args.data, args.model.order)?;
    if args.show_parts {
        print!("{}", prepare::show_parts(&training, &args.data.parts));
        if !args.quiet {
            for n in training.rec.notes.iter().chain(&training.notes) {
                eprintln!("cgpdm: {n}");
            }
        }
        return Ok(());
    }
    let output = output.ok_or_else(|| CliError::new("-o MODEL.json is needed to fit"))?;
    let quiet = args.quiet;
    let say = |s: &str| {
        if !quiet {
            eprintln!("cgpdm: {s}");
        }
    };
    let mut notes = std::mem::take(&mut training.notes);
    let config = prepare::config(&args.model, &training, &mut notes)?;
    training.notes = notes;
    let options = prepare::fit_options(&args.model)?;
    let Training {
        rec,
        split,
        notes,
        y,
    } = &training;
    let mut model = Cgpdm::with_sequences(y.as_ref(), &rec.sequence_lengths, config)
        .and_then(|m| m.with_column_names(rec.names.clone()))
        .map_err(|e| CliError::new(e.to_string()))?;
    // Notes only once the input is known to be usable, so that an error stays alone on stderr.
    for n in rec.notes.iter().chain(notes) {
        say(n);
    }
    let (n, c) = (y.nrows(), y.ncols());
    let rule = match options.convergence() {
        Some(r) => format!(
            "until the objective changes by less than {:e} of itself over {} iterations, at most {}",
            r.relative_change,
            r.window,
            prepare::iteration_cap(&args.model)
        ),
        None => format!(
            "{} iterations (no convergence rule)",
            prepare::iteration_cap(&args.model)
        ),
    };
    say(&format!(
        "fitting {} parts ({}) to {n} frames in {} sequence(s) of {} ({} columns), order {}, {rule}",
        split.names.len(),
        split
            .names
            .iter()
            .zip(&split.columns)
            .map(|(n, c)| format!("{n}: {}", c.len()))
            .collect::<Vec<_>>()
            .join(", "),
        rec.sequence_lengths.len(),
        rec.kind.name(),
        c,
        args.model.order
    ));
    if args.compact {
        for (m, part) in model.parts().iter().enumerate() {
            if part.observation_inducing().is_none() || part.dynamics_inducing().is_none() {
                return Err(CliError::new(format!(
                    "--compact needs every term sparse, but part {m} (`{}`) has a dense term: \
                     give --inducing M",
                    part.name()
                )));
            }
        }
    }
    let (report, seconds) = fit_with_progress(&mut model, &options, quiet)?;
    let saved = SavedFormat::of(&rec.format);
    let file = ModelFile {
        format: crate::modelfile::FORMAT.into(),
        version: crate::modelfile::VERSION,
        source: Source::of(rec, args.data.read.downsample),
        skeleton: saved.skeleton,
        root_start: saved.root_start,
        markers: saved.markers,
        fit: Some(FitSummary::of(
            &report,
            &options,
            prepare::iteration_cap(&args.model),
            seconds,
            args.model.legacy,
        )),
        model: if args.compact {
            model
                .to_saved_compact()
                .map_err(|e| CliError::new(e.to_string()))?
        } else {
            model.to_saved()
        },
    };
    let path = output.path().display().to_string();
    Output::commit_all(vec![(output, file.to_bytes()?)])?;
    if !report.anneal.is_empty() && !quiet {
        let stages: Vec<String> = report
            .anneal
            .iter()
            .map(|a| format!("weight {}: {} iterations", a.weight, a.iterations))
            .collect();
        eprintln!("cgpdm: annealing stages: {}", stages.join(", "));
    }
    println!(
        "fitted in {seconds:.1} s: {} iterations ({:.1} it/s, {}), objective {:.4} -> {:.4}; wrote {}",
        report.optim.iterations,
        if seconds > 0.0 {
            report.optim.iterations as f64 / seconds
        } else {
            0.0
        },
        report.stop_description(),
        report.initial_value,
        report.final_value,
        path
    );
    Ok(())
}
