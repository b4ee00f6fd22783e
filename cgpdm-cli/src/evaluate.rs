//! `cgpdm evaluate`: cross-validation of the model `fit` would learn, next to the baselines,
//! through [`cgpdm::evaluate::cross_validate`].

use cgpdm::evaluate::{
    ColumnGroup, Composition, EvalSettings, FoldPlan, Progress, RootColumns, cross_validate,
    plan_folds, table,
};

use crate::input::{Format, Recording};
use crate::output::{Output, Table, output_format};
use crate::prepare;
use crate::{CliError, EvaluateArgs};

/// The root's height and heading-rate columns of BVH data (`Hips.py`, `Hips.vyaw`) and of
/// C3D markers with a pelvis root (`PELVIS.pz`, `PELVIS.vyaw`).
fn root_columns(rec: &Recording) -> Option<RootColumns> {
    let root = match &rec.format {
        Format::Bvh { skeleton, .. } => skeleton.joints.first()?.name.clone(),
        Format::C3dMarkers { layout, .. } => layout.root.name().to_string(),
        _ => return None,
    };
    let (height, heading_rate) = io_mocap::motion::root_columns(&rec.names, &root)?;
    Some(RootColumns {
        height,
        heading_rate,
    })
}

/// The parts of `--compose`: the primitives' names with their columns found by name in the
/// recordings (each primitive at the recordings' frame rate and of the first one's order).
fn composed_split(
    rec: &crate::input::Recording,
    primitives: &[crate::modelfile::LoadedPrimitive],
    paths: &[std::path::PathBuf],
) -> Result<prepare::Split, CliError> {
    let mut split = prepare::Split {
        names: Vec::new(),
        columns: Vec::new(),
    };
    for (p, path) in primitives.iter().zip(paths) {
        crate::primitives::check_frame_time(
            &format!("the recordings of --compose {}", path.display()),
            rec.frame_time,
            p,
            path,
        )?;
        let p = &p.primitive;
        if p.order() != primitives[0].primitive.order() {
            return Err(CliError::new(format!(
                "--compose {}: order {}, but the first primitive's is {}",
                path.display(),
                p.order(),
                primitives[0].primitive.order()
            )));
        }
        let columns = p
            .columns_in(&rec.names)
            .map_err(|e| CliError::new(format!("--compose {}: {e}", path.display())))?;
        split.names.push(p.name().to_string());
        split.columns.push(columns);
    }
    Ok(split)
}

/// Runs `cgpdm evaluate`.
pub fn run(args: &EvaluateArgs) -> Result<(), CliError> {
    prepare::check_model_args(&args.model)?;
    if args.folds < 2 {
        return Err(CliError::new(format!(
            "--folds {}: cross-validation needs at least 2 folds",
            args.folds
        )));
    }
    let horizon = match args.horizon {
        None => None,
        Some(h) if h >= 1 => Some(h as usize),
        Some(h) => {
            return Err(CliError::new(format!(
                "--horizon {h}: the horizon must be at least 1 frame"
            )));
        }
    };
    let output = args
        .output
        .as_deref()
        .map(|o| {
            let table = output_format(o)?;
            Ok::<_, CliError>((table, Output::prepare("-o", o, &args.data.recordings)?))
        })
        .transpose()?;
    if !args.compose.is_empty() && !args.data.parts.is_empty() {
        return Err(CliError::new(
            "--compose takes the parts from the primitives: give no --part",
        ));
    }
    let primitives = args
        .compose
        .iter()
        .map(|p| crate::modelfile::load_primitive(p))
        .collect::<Result<Vec<_>, _>>()?;
    let order = primitives
        .first()
        .map_or(args.model.order, |p| p.primitive.order());
    let mut training = if primitives.is_empty() {
        prepare::read_training(&args.data, order)?
    } else {
        let (rec, y) = prepare::read_frames(&args.data.recordings, &args.data.read, order)?;
        let split = composed_split(&rec, &primitives, &args.compose)?;
        prepare::Training {
            rec,
            split,
            notes: Vec::new(),
            y,
        }
    };
    let mut notes = std::mem::take(&mut training.notes);
    // With --compose the latent sizes are the primitives' (no notes on choosing them).
    let mut scratch = Vec::new();
    let config_notes = if primitives.is_empty() {
        &mut notes
    } else {
        &mut scratch
    };
    let mut config = prepare::config(&args.model, &training, config_notes)?;
    if !primitives.is_empty() {
        // The primitives' latent sizes and order.
        for (spec, p) in config.parts.iter_mut().zip(&primitives) {
            spec.latent_dim = p.primitive.latent_dim();
        }
        config.order = primitives[0].primitive.order();
    }
    training.notes = notes;
    let fit_options = prepare::fit_options(&args.model)?;
    let (rec, y) = (&training.rec, &training.y);
    let quiet = args.quiet;
    let say = |s: &str| {
        if !quiet {
            eprintln!("cgpdm: {s}");
        }
    };
    let mut settings = EvalSettings::new(rec.frame_time);
    settings.folds = FoldPlan::Auto { folds: args.folds };
    settings.horizon = horizon;
    settings.root = root_columns(rec);
    settings.rotations = io_mocap::motion::rotation_columns(&rec.names);
    if !primitives.is_empty() {
        settings.composition = Some(Composition {
            primitives: primitives.iter().map(|p| p.primitive.clone()).collect(),
            names: rec.names.clone(),
            learn: crate::primitives::clip_learn(&args.clip_latents)?,
        });
    }
    if !args.groups.is_empty() {
        let (groups, _) = prepare::choose_parts(rec, &args.groups)?;
        settings.groups = groups
            .names
            .into_iter()
            .zip(groups.columns)
            .map(|(n, c)| ColumnGroup::new(n, c))
            .collect();
    }
    // Every fold checked before anything is printed or fitted.
    plan_folds(&rec.sequence_lengths, config.order, &settings)
        .map_err(|e| CliError::new(e.to_string()))?;
    for n in rec.notes.iter().chain(&training.notes) {
        say(n);
    }
    say(&format!(
        "evaluating {} parts ({}) on {} frames in {} sequence(s), order {}, up to {} iterations per fit, horizon {} frames",
        training.split.names.len(),
        training.split.names.join(", "),
        y.nrows(),
        rec.sequence_lengths.len(),
        config.order,
        prepare::iteration_cap(&args.model),
        settings.horizon_frames()
    ));
    let names = &rec.sequence_names;
    let mut progress = |p: Progress<'_>| {
        if quiet {
            return;
        }
        match p {
            Progress::Fold { fold, of } => eprintln!(
                "cgpdm: fold {}/{of}: holding out frames {}..{} of {} ({} frames), training on {} sequence(s) of {} frames",
                fold.index + 1,
                fold.frames.start,
                fold.frames.end,
                names.get(fold.sequence).map_or("?", String::as_str),
                fold.frames.len(),
                fold.training.len(),
                fold.training_lengths().iter().sum::<usize>()
            ),
            Progress::Model { .. } => {}
            Progress::Scored { fold, score } => {
                let fit = score.fit.as_ref().map_or(String::new(), |f| {
                    format!(
                        "fitted in {:.1} s ({} iterations), ",
                        score.fit_seconds, f.iterations
                    )
                });
                eprintln!(
                    "cgpdm: fold {} {}: {fit}dtw {} ({} of the variance), mse@K {}, scored in {:.1} s",
                    fold + 1,
                    score.model,
                    table::format_value(score.errors.dtw.mse),
                    table::format_value(score.errors.dtw.relative),
                    table::format_value(score.errors.rollout.mse),
                    score.eval_seconds
                );
            }
        }
    };
    let eval = cross_validate(
        y.as_ref(),
        &rec.sequence_lengths,
        &config,
        &fit_options,
        &settings,
        &mut progress,
    )
    .map_err(|e| CliError::new(e.to_string()))?;
    let shown = eval.summary.headline_columns(eval.horizon);
    let shown: Vec<&str> = shown.iter().map(String::as_str).collect();
    println!(
        "{} fold(s), horizon K = {} frames ({:.2} s); mean ± s.d. over folds; _rel: fraction of the held-out variance",
        eval.folds.len(),
        eval.horizon,
        eval.horizon as f64 * rec.frame_time
    );
    print!("{}", eval.summary.to_text(&shown));
    if let Some((table, out)) = output {
        let text = match table {
            Table::Csv => eval.summary.to_csv(),
            Table::Json => serde_json::to_string_pretty(&eval)
                .map_err(|e| CliError::new(format!("cannot encode the evaluation: {e}")))?,
        };
        let path = out.path().display().to_string();
        Output::commit_all(vec![(out, text.into_bytes())])?;
        println!("wrote {path}");
    }
    Ok(())
}
