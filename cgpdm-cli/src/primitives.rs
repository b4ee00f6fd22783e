//! `cgpdm extract` (one part of a model as a primitive file) and `cgpdm compose` (a model from
//! primitives: of one model on its own frames, or of several on a joint clip whose frames the
//! couplings are learned on, the primitives' kernels held).

use std::path::Path;

use cgpdm::{Cgpdm, Clip, FitOptions, Learn};
use gp_optim::Convergence;

use crate::fit::fit_with_progress;
use crate::input::SavedFormat;
use crate::modelfile::{self, FitSummary, ModelFile, PrimitiveFile, Source};
use crate::output::Output;
use crate::{CliError, ComposeArgs, ExtractArgs, part_index};

/// The largest relative difference between two frame times that counts as the same rate (BVH
/// files write the frame time with six or seven digits: CMU's 30 fps is 0.0333332 or 0.0333333).
pub const FRAME_TIME_TOLERANCE: f64 = 1e-3;

/// Checks that `frame_time` (of `what`) is the primitives' frame rate.
pub fn check_frame_time(
    what: &str,
    frame_time: f64,
    primitive: &crate::modelfile::LoadedPrimitive,
    primitive_path: &Path,
) -> Result<(), CliError> {
    let a = primitive.file.source.frame_time;
    if (frame_time - a).abs() > FRAME_TIME_TOLERANCE * a.max(frame_time) {
        return Err(CliError::new(format!(
            "{what}: frame time {frame_time} s, but {} has source.frame_time {a} s: choose \
             --downsample so that they agree",
            primitive_path.display()
        )));
    }
    Ok(())
}

fn json_output(
    option: &'static str,
    path: &Path,
    inputs: &[std::path::PathBuf],
) -> Result<Output, CliError> {
    if !path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        return Err(CliError::new(format!(
            "{option} {}: the file must end in .json",
            path.display()
        )));
    }
    Output::prepare(option, path, inputs)
}

/// Runs `cgpdm extract`.
pub fn run_extract(args: &ExtractArgs) -> Result<(), CliError> {
    let output = json_output("-o", &args.output, std::slice::from_ref(&args.model))?;
    let loaded = modelfile::load(&args.model)?;
    let m = part_index(&loaded.model, &args.part)?;
    let primitive = loaded
        .model
        .primitive(m)
        .map_err(|e| CliError::new(format!("{}: {e}", args.model.display())))?;
    let file = PrimitiveFile {
        format: modelfile::PRIMITIVE_FORMAT.into(),
        version: modelfile::PRIMITIVE_VERSION,
        source: loaded.file.source.clone(),
        skeleton: loaded.file.skeleton.clone(),
        root_start: loaded.file.root_start,
        markers: loaded.file.markers.clone(),
        primitive: primitive.to_saved().clone(),
    };
    let bytes = serde_json::to_vec(&file)
        .map_err(|e| CliError::new(format!("cannot encode the primitive as JSON: {e}")))?;
    let path = output.path().display().to_string();
    Output::commit_all(vec![(output, bytes)])?;
    println!(
        "extracted part `{}` ({} columns, latent dimension {}, order {}, {} frames) of {}; wrote {path}",
        primitive.name(),
        primitive.column_names().len(),
        primitive.latent_dim(),
        primitive.order(),
        primitive.model().n_frames(),
        args.model.display()
    );
    Ok(())
}

/// `--clip-latents`: what a fit of a composition on a clip learns.
pub fn clip_learn(spec: &str) -> Result<Learn, CliError> {
    match spec.trim() {
        "learned" => Ok(Learn::LatentsAndCouplings),
        "inferred" => Ok(Learn::CouplingsOnly),
        other => Err(CliError::new(format!(
            "--clip-latents `{other}`: expected learned or inferred"
        ))),
    }
}

/// The fit of a composition on a clip: SCG with the cap and rule, learning `learn`, the
/// latents (where learned) through the default back-constraint.
pub fn clip_fit_options(iterations: usize, rule: Option<Convergence>, learn: Learn) -> FitOptions {
    let bc = FitOptions::default()
        .back_constraint
        .filter(|_| learn.learns_latents());
    FitOptions::with_rule(iterations, rule)
        .with_learn(learn)
        .with_back_constraint(bc)
}

/// Runs `cgpdm compose`.
pub fn run_compose(args: &ComposeArgs) -> Result<(), CliError> {
    let mut inputs = args.primitives.clone();
    inputs.extend(args.fit_couplings.iter().cloned());
    let output = json_output("-o", &args.output, &inputs)?;
    let learn = clip_learn(&args.clip_latents)?;
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) || args.window == 0 {
        return Err(CliError::new(
            "--tolerance must be a number ≥ 0 and --window at least 1",
        ));
    }
    let loaded = args
        .primitives
        .iter()
        .map(|p| modelfile::load_primitive(p))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &loaded[0];
    for (path, p) in args.primitives.iter().zip(&loaded).skip(1) {
        check_frame_time(
            &path.display().to_string(),
            p.file.source.frame_time,
            first,
            &args.primitives[0],
        )?;
    }
    let primitives: Vec<_> = loaded.iter().map(|l| l.primitive.clone()).collect();
    let say = |s: &str| {
        if !args.quiet {
            eprintln!("cgpdm: {s}");
        }
    };
    let (model, source, format, fit) = if args.fit_couplings.is_empty() {
        let model = Cgpdm::compose(&primitives).map_err(|e| CliError::new(e.to_string()))?;
        let f = &first.file;
        let format = SavedFormat {
            skeleton: f.skeleton.clone(),
            root_start: f.root_start,
            markers: f.markers.clone(),
        };
        (model, f.source.clone(), format, None)
    } else {
        let (rec, y) =
            crate::prepare::read_frames(&args.fit_couplings, &args.read, primitives[0].order())?;
        let rec = &rec;
        check_frame_time(
            &format!(
                "--fit-couplings {} (down-sampled by {})",
                args.fit_couplings[0].display(),
                args.read.downsample
            ),
            rec.frame_time,
            first,
            &args.primitives[0],
        )?;
        let clip = Clip {
            frames: y.as_ref(),
            sequence_lengths: &rec.sequence_lengths,
            names: &rec.names,
        };
        let mut model =
            Cgpdm::compose_on(&primitives, clip, &crate::drive::inference()).map_err(|e| {
                CliError::new(format!(
                    "--fit-couplings {}: {e}",
                    args.fit_couplings[0].display()
                ))
            })?;
        say(&format!(
            "learning the couplings of {} primitives on {} frames of {} ({} free parameters{}, the primitives' kernels held)",
            primitives.len(),
            model.n_frames(),
            args.fit_couplings
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            model.free_indices(learn).len(),
            if learn.learns_latents() {
                " with the clip's latents"
            } else {
                ""
            }
        ));
        let rule =
            (args.tolerance > 0.0).then(|| Convergence::relative(args.window, args.tolerance));
        let options = clip_fit_options(args.iterations, rule, learn);
        let (report, seconds) = fit_with_progress(&mut model, &options, args.quiet)?;
        let source = Source::of(rec, args.read.downsample);
        let summary = FitSummary::of(&report, &options, args.iterations, seconds, false);
        (model, source, SavedFormat::of(&rec.format), Some(summary))
    };
    let file = ModelFile {
        format: modelfile::FORMAT.into(),
        version: modelfile::VERSION,
        source,
        skeleton: format.skeleton,
        root_start: format.root_start,
        markers: format.markers,
        fit: fit.clone(),
        model: model.to_saved(),
    };
    let path = output.path().display().to_string();
    Output::commit_all(vec![(output, file.to_bytes()?)])?;
    let names: Vec<&str> = model.parts().iter().map(|p| p.name()).collect();
    let rel = model.relative_coupling_matrix();
    let matrix: Vec<String> = rel
        .iter()
        .enumerate()
        .map(|(m, row)| {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:.3}")).collect();
            format!("{}: {}", names[m], cells.join(" "))
        })
        .collect();
    match fit {
        Some(f) => println!(
            "composed {} on {} frames; couplings fitted in {:.1} s ({} iterations, {}), objective {:.4} -> {:.4}; relative couplings σ²_rr/σ²_mr (row m drives column r) {}; wrote {path}",
            names.join(" + "),
            model.n_frames(),
            f.seconds,
            f.iterations,
            f.stop,
            f.initial_objective,
            f.final_objective,
            matrix.join("; ")
        ),
        None => println!(
            "composed {} on their model's {} frames, cross experts cut (objective {:.4}); wrote {path}",
            names.join(" + "),
            model.n_frames(),
            model
                .objective()
                .map_err(|e| CliError::new(e.to_string()))?
        ),
    }
    Ok(())
}
