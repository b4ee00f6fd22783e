//! `cgpdm fit`.

use std::io::IsTerminal;
use std::time::Instant;

use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, PartSpec};
use faer::Mat;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use io_mocap::parts::PartSplit;
use optim::{Control, Progress};

use crate::input::{self, Kind, ReadOptions, Recording, SavedRootStart, SavedSkeleton};
use crate::modelfile::{FitSummary, FixedColumn, ModelFile, Source};
use crate::{CliError, FitArgs};

/// The columns of each part, by name.
pub struct Split {
    /// Part names.
    pub names: Vec<String>,
    /// Column indices of each part.
    pub columns: Vec<Vec<usize>>,
}

/// The parts from `--part NAME=ITEMS` (joint names for BVH/C3D, column names for CSV), or the
/// default upper/lower split by joint name.
pub fn choose_parts(rec: &Recording, specs: &[String]) -> Result<(Split, Vec<String>), CliError> {
    let mut notes = Vec::new();
    if specs.is_empty() {
        if rec.kind == Kind::Csv {
            return Err(CliError::new(
                "a CSV recording needs its parts: --part NAME=COLUMN,COLUMN,… (at least one)",
            ));
        }
        let parts = PartSplit::upper_lower().assign(&rec.names).map_err(|e| {
            CliError::new(format!(
                "default upper/lower split: {e}; give the parts with --part NAME=JOINTS"
            ))
        })?;
        let mut split = Split {
            names: Vec::new(),
            columns: Vec::new(),
        };
        for (name, cols) in parts.names.into_iter().zip(parts.columns) {
            if cols.is_empty() {
                notes.push(format!(
                    "default split: no joint of the recording belongs to part `{name}`; left out"
                ));
            } else {
                split.names.push(name);
                split.columns.push(cols);
            }
        }
        return Ok((split, notes));
    }
    let by_joint = rec.kind != Kind::Csv;
    let what = if by_joint { "joint" } else { "column" };
    let key = |c: &str| {
        if by_joint {
            input::joint_of(c).to_string()
        } else {
            c.to_string()
        }
    };
    let mut available: Vec<String> = Vec::new();
    for c in &rec.names {
        let k = key(c);
        if !available.contains(&k) {
            available.push(k);
        }
    }
    let mut owner: Vec<Option<usize>> = vec![None; rec.names.len()];
    let mut split = Split {
        names: Vec::new(),
        columns: Vec::new(),
    };
    for spec in specs {
        let (name, items) = spec.split_once('=').ok_or_else(|| {
            CliError::new(format!(
                "--part `{spec}`: expected NAME={}S separated by commas",
                what.to_uppercase()
            ))
        })?;
        let name = name.trim();
        if name.is_empty() {
            return Err(CliError::new(format!(
                "--part `{spec}`: the part needs a name before `=`"
            )));
        }
        if split.names.iter().any(|n| n == name) {
            return Err(CliError::new(format!("--part `{name}` given twice")));
        }
        let p = split.names.len();
        let mut cols = Vec::new();
        for item in items.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (prefix, is_prefix) = match item.strip_suffix('*') {
                Some(p) => (p, true),
                None => (item, false),
            };
            let matched: Vec<usize> = (0..rec.names.len())
                .filter(|&c| {
                    let k = key(&rec.names[c]);
                    if is_prefix {
                        k.starts_with(prefix)
                    } else {
                        k == item
                    }
                })
                .collect();
            if matched.is_empty() {
                let shown: Vec<&str> = available.iter().take(40).map(String::as_str).collect();
                let more = if available.len() > 40 { ", …" } else { "" };
                return Err(CliError::new(format!(
                    "--part {name}: unknown {what} `{item}` in {} (its {what}s: {}{more})",
                    rec.files[0].display(),
                    shown.join(", ")
                )));
            }
            for c in matched {
                match owner[c] {
                    Some(q) if q == p => {}
                    Some(q) => {
                        return Err(CliError::new(format!(
                            "{what} `{}` is in part `{}` and in part `{name}`",
                            key(&rec.names[c]),
                            split.names[q]
                        )));
                    }
                    None => {
                        owner[c] = Some(p);
                        cols.push(c);
                    }
                }
            }
        }
        if cols.is_empty() {
            return Err(CliError::new(format!("--part {name}: no {what}s given")));
        }
        cols.sort_unstable();
        split.names.push(name.to_string());
        split.columns.push(cols);
    }
    let unused: Vec<String> = {
        let mut u: Vec<String> = Vec::new();
        for (c, o) in owner.iter().enumerate() {
            let k = key(&rec.names[c]);
            if o.is_none() && !u.contains(&k) {
                u.push(k);
            }
        }
        u
    };
    if !unused.is_empty() {
        notes.push(format!(
            "{} {what}s in no part (generated motion keeps their training mean): {}",
            unused.len(),
            unused.join(", ")
        ));
    }
    Ok((split, notes))
}

/// Removes from every part the columns whose standard deviation is below `min_std`.
fn drop_constant(
    rec: &Recording,
    split: &mut Split,
    notes: &mut Vec<String>,
    min_std: f64,
) -> Result<(), CliError> {
    if !(min_std.is_finite() && min_std >= 0.0) {
        return Err(CliError::new("--min-std must be a number ≥ 0"));
    }
    let n = rec.frames();
    let c = rec.names.len();
    let std = |j: usize| {
        let mean = (0..n).map(|i| rec.values[i * c + j]).sum::<f64>() / n.max(1) as f64;
        let var = (0..n)
            .map(|i| (rec.values[i * c + j] - mean).powi(2))
            .sum::<f64>()
            / n.max(1) as f64;
        var.sqrt()
    };
    let mut dropped = Vec::new();
    for (name, cols) in split.names.iter().zip(split.columns.iter_mut()) {
        cols.retain(|&j| {
            let keep = std(j) >= min_std;
            if !keep {
                dropped.push(rec.names[j].clone());
            }
            keep
        });
        if cols.is_empty() {
            return Err(CliError::new(format!(
                "part `{name}`: every column is constant (standard deviation below --min-std {min_std})"
            )));
        }
    }
    if !dropped.is_empty() {
        notes.push(format!(
            "{} constant column(s) left out (s.d. < {min_std:e}; held at their value): {}",
            dropped.len(),
            dropped.join(", ")
        ));
    }
    Ok(())
}

fn stop_name(s: optim::StopReason) -> &'static str {
    use optim::StopReason::*;
    match s {
        MaxIterations => "iteration limit reached",
        MaxEvaluations => "evaluation limit reached",
        Converged => "converged",
        ZeroGradient => "zero gradient",
        LineSearchFailed => "no further progress possible",
        Observer => "stopped by the observer",
    }
}

/// Runs `cgpdm fit`.
pub fn run(args: &FitArgs) -> Result<(), CliError> {
    if args.downsample == 0 {
        return Err(CliError::new("--downsample must be at least 1"));
    }
    if !(args.frame_time.is_finite() && args.frame_time > 0.0) {
        return Err(CliError::new(
            "--frame-time must be a positive number of seconds",
        ));
    }
    if args.latent == 0 {
        return Err(CliError::new("--latent must be at least 1"));
    }
    if args.iterations == 0 {
        return Err(CliError::new("--iterations must be at least 1"));
    }
    match args.output.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("json") => {}
        _ => {
            return Err(CliError::new(format!(
                "-o {}: the model file must end in .json",
                args.output.display()
            )));
        }
    }
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(CliError::new(format!(
                "-o {}: directory {} does not exist",
                args.output.display(),
                dir.display()
            )));
        }
    }
    if args.sequence_column.is_some() {
        if let Some(f) = args
            .recordings
            .iter()
            .find(|f| input::Kind::of(f).ok() != Some(Kind::Csv))
        {
            return Err(CliError::new(format!(
                "--sequence-column is for CSV recordings, not {}",
                f.display()
            )));
        }
    }
    let opts = ReadOptions {
        downsample: args.downsample,
        skip: args.skip,
        sequence_column: args.sequence_column.clone(),
        frame_time: args.frame_time,
    };
    let rec = input::read_recordings(&args.recordings, &opts)?;
    for (s, (&len, name)) in rec
        .sequence_lengths
        .iter()
        .zip(&rec.sequence_names)
        .enumerate()
    {
        if len <= args.order {
            return Err(CliError::new(format!(
                "sequence {s} ({name}) has {len} frames after down-sampling by {}; order {} needs at least {}",
                args.downsample,
                args.order,
                args.order + 1
            )));
        }
    }
    if !(1..=2).contains(&args.order) {
        return Err(CliError::new(format!(
            "--order {}: the dynamics order must be 1 or 2",
            args.order
        )));
    }
    let (mut split, mut notes) = choose_parts(&rec, &args.parts)?;
    drop_constant(&rec, &mut split, &mut notes, args.min_std)?;
    let quiet = args.quiet;
    let say = |s: &str| {
        if !quiet {
            eprintln!("cgpdm: {s}");
        }
    };
    let n = rec.frames();
    let c = rec.names.len();
    let y = Mat::from_fn(n, c, |i, j| rec.values[i * c + j]);
    let specs: Vec<PartSpec> = split
        .names
        .iter()
        .zip(&split.columns)
        .map(|(name, cols)| {
            PartSpec::new(
                name.clone(),
                cols.clone(),
                args.latent.min(cols.len()).max(1),
            )
        })
        .collect();
    for (spec, name) in specs.iter().zip(&split.names) {
        if spec.latent_dim < args.latent {
            notes.push(format!(
                "part `{name}` has only {} columns: its latent dimension is {} instead of {}",
                spec.columns.len(),
                spec.latent_dim,
                args.latent
            ));
        }
    }
    let config = CgpdmConfig::new(specs).with_order(args.order);
    let mut model = Cgpdm::new(y.as_ref(), &rec.sequence_lengths, config)
        .map_err(|e| CliError::new(e.to_string()))?;
    // Notes only once the input is known to be usable, so that an error stays alone on stderr.
    for n in rec.notes.iter().chain(&notes) {
        say(n);
    }
    say(&format!(
        "fitting {} parts ({}) to {n} frames in {} sequence(s) of {} ({} columns), order {}, up to {} iterations",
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
        args.order,
        args.iterations
    ));

    let started = Instant::now();
    let fancy = !quiet && std::io::stderr().is_terminal();
    let bar = if fancy {
        let b = ProgressBar::with_draw_target(
            Some(args.iterations as u64),
            ProgressDrawTarget::stderr(),
        );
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
    // Without a terminal (logs, CI): a plain line every tenth of the iterations.
    let every = (args.iterations / 10).max(1);
    let mut last_line = 0usize;
    let max_it = args.iterations;
    let mut observer = |p: &Progress<'_>| {
        let it = p.iteration;
        if fancy {
            bar.set_position(it as u64);
            let secs = started.elapsed().as_secs_f64();
            let rate = if secs > 0.0 { it as f64 / secs } else { 0.0 };
            bar.set_message(format!("objective {:.4}  {rate:.1} it/s", p.value));
        } else if !quiet && (it >= last_line + every || it == max_it) {
            last_line = it;
            let secs = started.elapsed().as_secs_f64();
            eprintln!(
                "cgpdm: iteration {it}/{max_it}  objective {:.4}  {:.1} it/s",
                p.value,
                if secs > 0.0 { it as f64 / secs } else { 0.0 }
            );
        }
        Control::Continue
    };
    let report = model
        .fit(&FitOptions::scg(args.iterations), &mut observer)
        .map_err(|e| CliError::new(e.to_string()))?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();

    let mut fixed_columns = Vec::new();
    let mut used = vec![false; c];
    for cols in &split.columns {
        for &j in cols {
            used[j] = true;
        }
    }
    for j in (0..c).filter(|&j| !used[j]) {
        let mean = (0..n).map(|i| rec.values[i * c + j]).sum::<f64>() / n as f64;
        fixed_columns.push(FixedColumn {
            column: j,
            value: mean,
        });
    }
    let file = ModelFile {
        format: crate::modelfile::FORMAT.into(),
        version: crate::modelfile::VERSION,
        source: Source {
            kind: rec.kind,
            files: rec.files.iter().map(|f| f.display().to_string()).collect(),
            downsample: args.downsample,
            frame_time: rec.frame_time,
            sequence_names: rec.sequence_names.clone(),
        },
        columns: rec.names.clone(),
        fixed_columns,
        skeleton: rec.skeleton.as_ref().map(SavedSkeleton::from_skeleton),
        root_start: rec.root_start.as_ref().map(SavedRootStart::from_start),
        fit: Some(FitSummary {
            max_iterations: args.iterations,
            iterations: report.optim.iterations,
            evaluations: report.optim.evaluations,
            initial_objective: report.initial_value,
            final_objective: report.final_value,
            stop: stop_name(report.optim.stop).to_string(),
            seconds,
            free_parameters: report.n_free,
        }),
        model: model.to_saved(),
    };
    file.save(&args.output)?;
    println!(
        "fitted in {seconds:.1} s: {} iterations ({:.1} it/s, {}), objective {:.4} -> {:.4}; wrote {}",
        report.optim.iterations,
        if seconds > 0.0 {
            report.optim.iterations as f64 / seconds
        } else {
            0.0
        },
        stop_name(report.optim.stop),
        report.initial_value,
        report.final_value,
        args.output.display()
    );
    Ok(())
}
