//! `cgpdm generate`.

use cgpdm::{Cgpdm, CgpdmError, CouplingPreset, Couplings, InitialState};
use io_mocap::recording::{Format, OutputKind};
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::drive;
use crate::input::Kind;
use crate::modelfile;
use crate::output::Output;
use crate::{CliError, GenerateArgs, part_index};

/// The longest roll-out `generate` writes (about 2.8 hours at 100 fps; the output of a full-body
/// BVH model is then ~1 GB).
pub const MAX_FRAMES: usize = 1_000_000;

/// One step of `--coupling`.
#[derive(Debug, Clone, PartialEq)]
pub enum CouplingStep {
    /// A preset, computed from the learned couplings.
    Preset(CouplingPreset),
    /// Relative coupling σ²_rr/σ²_mr of expert m into part r.
    Relative {
        /// Driving part.
        m: usize,
        /// Driven part.
        r: usize,
        /// Weight (0 cuts).
        weight: f64,
    },
}

/// Parses one `--coupling` value (possibly several steps separated by `;`), parts named as in
/// `model`.
pub fn parse_coupling(s: &str, model: &Cgpdm) -> Result<Vec<CouplingStep>, CliError> {
    let names: Vec<&str> = model.parts().iter().map(|p| p.name()).collect();
    let mut steps = Vec::new();
    for item in s.split(';').map(str::trim).filter(|t| !t.is_empty()) {
        let bad = |why: String| CliError::new(format!("--coupling `{item}`: {why}"));
        let lower = item.to_ascii_lowercase();
        let step = if lower == "learned" || lower == "as-learned" {
            CouplingStep::Preset(CouplingPreset::AsLearned)
        } else if lower == "decoupled" {
            CouplingStep::Preset(CouplingPreset::Decoupled)
        } else if let Some(x) = lower.strip_prefix("scale=") {
            let s: f64 = x
                .trim()
                .parse()
                .map_err(|_| bad(format!("`{x}` is not a number")))?;
            if !(s.is_finite() && s >= 0.0) {
                return Err(bad("the scale must be a finite number ≥ 0".into()));
            }
            CouplingStep::Preset(CouplingPreset::ScaleOffDiagonal(s))
        } else if let Some((driver, driven)) = item.split_once("-drives-") {
            let driver = part_index(model, driver).map_err(|e| bad(e.0))?;
            let driven = part_index(model, driven).map_err(|e| bad(e.0))?;
            if driver == driven {
                return Err(bad(
                    "a part cannot drive itself in this preset (use `decoupled`)".into(),
                ));
            }
            CouplingStep::Preset(CouplingPreset::DrivenBy { driven, driver })
        } else if let Some((pair, w)) = item.split_once('=') {
            let (m, r) = pair.split_once(',').ok_or_else(|| {
                bad(
                    "expected a preset (learned, decoupled, A-drives-B, scale=X) or M,R=WEIGHT"
                        .into(),
                )
            })?;
            let m = part_index(model, m).map_err(|e| bad(e.0))?;
            let r = part_index(model, r).map_err(|e| bad(e.0))?;
            let weight: f64 = w
                .trim()
                .parse()
                .map_err(|_| bad(format!("weight `{}` is not a number", w.trim())))?;
            if !(weight.is_finite() && weight >= 0.0) {
                return Err(bad(
                    "the weight must be a finite number ≥ 0 (0 cuts the expert)".into(),
                ));
            }
            if m == r && weight != 0.0 {
                return Err(bad(format!(
                    "the relative coupling of part `{}` with itself is 1 by definition; only 0 (cut its own expert) can be set",
                    names[m]
                )));
            }
            CouplingStep::Relative { m, r, weight }
        } else {
            return Err(bad(format!(
                "unknown coupling; presets: learned, decoupled, A-drives-B (parts: {}), scale=X; or M,R=WEIGHT",
                names.join(", ")
            )));
        };
        steps.push(step);
    }
    if steps.is_empty() {
        return Err(CliError::new("--coupling: empty value"));
    }
    Ok(steps)
}

fn coupling_error(e: CgpdmError, item: &str, names: &[&str]) -> CliError {
    let name = |i: usize| names.get(i).copied().unwrap_or("?");
    match e {
        CgpdmError::AllExpertsCut { r } => CliError::new(format!(
            "--coupling `{item}` cuts every expert of part `{}`: at least one coupling into a part must stay non-zero",
            name(r)
        )),
        CgpdmError::InvalidRelativeCoupling { m, r, reason } => CliError::new(format!(
            "--coupling `{item}`: relative coupling {} -> {}: {reason}",
            name(m),
            name(r)
        )),
        other => CliError::new(format!("--coupling `{item}`: {other}")),
    }
}

/// Applies the `--coupling` steps to the model, in order.
pub fn apply_couplings(model: &mut Cgpdm, values: &[String]) -> Result<(), CliError> {
    let names: Vec<String> = model.parts().iter().map(|p| p.name().to_string()).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    for v in values {
        for step in parse_coupling(v, &*model)? {
            let r = match step {
                CouplingStep::Preset(p) => model.apply_preset(p),
                // Weight 0 cuts the expert, whatever the other couplings into r are.
                CouplingStep::Relative { m, r, weight } if m == r || weight == 0.0 => {
                    model.set_coupling(m, r, f64::INFINITY)
                }
                CouplingStep::Relative { m, r, weight } => {
                    model.set_relative_coupling(m, r, weight)
                }
            };
            r.map_err(|e| coupling_error(e, v, &names))?;
        }
    }
    Ok(())
}

/// Parses the `--switch FRAME:SPEC` values into a coupling schedule for a roll-out of `frames`
/// frames: from frame FRAME on, the couplings SPEC gives (in `--coupling`'s grammar, applied with
/// [`apply_couplings`] on top of the setting before it: `model`'s current couplings for the
/// first switch). Frames must be strictly increasing and below `frames`.
pub fn parse_switches(
    values: &[String],
    model: &Cgpdm,
    frames: usize,
) -> Result<Vec<(usize, Couplings)>, CliError> {
    let mut work = model.clone();
    let mut schedule: Vec<(usize, Couplings)> = Vec::with_capacity(values.len());
    for v in values {
        let bad = |why: String| CliError::new(format!("--switch `{v}`: {why}"));
        let (f, spec) = v
            .split_once(':')
            .ok_or_else(|| bad("expected FRAME:SPEC (e.g. `200:decoupled`)".into()))?;
        let frame: usize = f.trim().parse().map_err(|_| {
            bad(format!(
                "`{}` is not a whole number of frames ≥ 0",
                f.trim()
            ))
        })?;
        if frame >= frames {
            return Err(bad(format!(
                "frame {frame} is not within the roll-out (--frames {frames}: frames 0..{})",
                frames.saturating_sub(1)
            )));
        }
        if let Some(&(prev, _)) = schedule.last().filter(|(prev, _)| frame <= *prev) {
            return Err(bad(format!(
                "switch frames must increase, but the switch before is at frame {prev}"
            )));
        }
        apply_couplings(&mut work, &[spec.to_string()])
            .map_err(|e| bad(e.0.replacen("--coupling ", "coupling ", 1)))?;
        schedule.push((frame, work.couplings().clone()));
    }
    Ok(schedule)
}

/// Parses the `--phase-shift PART=FRAMES` values: the start frame of every part within training
/// sequence `sequence` (of `seq_len` frames); parts not named start at frame 0.
pub fn parse_phase_shifts(
    values: &[String],
    model: &Cgpdm,
    sequence: usize,
    seq_len: usize,
) -> Result<Vec<usize>, CliError> {
    let order = model.order();
    let mut shifts = vec![0usize; model.n_parts()];
    for s in values {
        let (p, f) = s
            .split_once('=')
            .ok_or_else(|| CliError::new(format!("--phase-shift `{s}`: expected PART=FRAMES")))?;
        let m = part_index(model, p)
            .map_err(|e| CliError::new(format!("--phase-shift `{s}`: {}", e.0)))?;
        let frames: usize = f.trim().parse().map_err(|_| {
            CliError::new(format!(
                "--phase-shift `{s}`: `{}` is not a whole number of frames ≥ 0",
                f.trim()
            ))
        })?;
        if frames.saturating_add(order) > seq_len {
            return Err(CliError::new(format!(
                "--phase-shift `{s}`: training sequence {sequence} has {seq_len} frames, a shift of at most {} fits",
                seq_len.saturating_sub(order)
            )));
        }
        shifts[m] = frames;
    }
    Ok(shifts)
}

/// The warnings for the parts that the model's current couplings drive to a fixed point
/// ([`cgpdm::stability::resting_parts`], from `initial`): "part NAME comes to rest after about N
/// frames".
pub fn rest_warnings(model: &Cgpdm, initial: &[InitialState]) -> Result<Vec<String>, CliError> {
    let options = cgpdm::stability::StabilityOptions::default();
    let resting = cgpdm::stability::resting_parts(model, initial, &options)
        .map_err(|e| CliError::new(format!("checking the setting's stability: {e}")))?;
    Ok(resting
        .into_iter()
        .map(|(m, rest)| {
            let name = model.parts()[m].name();
            match rest {
                Some(r) => format!(
                    "part {name} comes to rest after about {:.0} frames{}",
                    r.frames,
                    if r.extrapolated {
                        " (extrapolated from its decay)"
                    } else {
                        ""
                    }
                ),
                None => format!(
                    "part {name} comes to rest (its motion decays under this coupling setting)"
                ),
            }
        })
        .collect())
}

/// Runs `cgpdm generate`.
pub fn run(args: &GenerateArgs) -> Result<(), CliError> {
    // Every output checked (and made pending) before anything else.
    let kind = OutputKind::of(&args.output).map_err(|e| CliError::new(format!("-o {e}")))?;
    let drives = drive::parse_drives(&args.drive)?;
    if !drives.is_empty() && (args.stochastic || !args.switch.is_empty()) {
        return Err(CliError::new(
            "--drive: a driven roll-out is a mean roll-out under one setting (not with \
             --stochastic or --switch)",
        ));
    }
    let mut inputs = vec![args.model.clone()];
    inputs.extend(drives.iter().map(|d| d.path.clone()));
    let out = Output::prepare("-o", &args.output, &inputs)?;
    let latents_out = match &args.latents {
        Some(path) => {
            if OutputKind::of(path).ok() != Some(OutputKind::Csv) {
                return Err(CliError::new(format!(
                    "--latents {}: the latents file must end in .csv",
                    path.display()
                )));
            }
            Some(Output::prepare("--latents", path, &inputs)?)
        }
        None => None,
    };
    Output::distinct(
        &[Some(&out), latents_out.as_ref()]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>(),
    )?;
    let modelfile::Loaded {
        file,
        mut model,
        format,
    } = modelfile::load(&args.model)?;
    format
        .check_output(kind)
        .map_err(|e| CliError::new(format!("-o {}: {e}", args.output.display())))?;
    let order = model.order();
    if args.frames > MAX_FRAMES {
        return Err(CliError::new(format!(
            "--frames {}: at most {MAX_FRAMES} frames per run",
            args.frames
        )));
    }
    if args.frames < order {
        return Err(CliError::new(format!(
            "--frames {}: at least the {order} initial frames are needed",
            args.frames
        )));
    }
    let names: Vec<String> = model.parts().iter().map(|p| p.name().to_string()).collect();
    let n_seq = file.model.sequence_lengths.len();
    let sequence = match file
        .source
        .sequence_names
        .iter()
        .position(|n| *n == args.sequence)
    {
        Some(s) => s,
        None => match args.sequence.parse::<usize>() {
            Ok(s) if s < n_seq => s,
            _ => {
                return Err(CliError::new(format!(
                    "--sequence {}: the model has {n_seq} training sequence(s) (0..{}; names: {})",
                    args.sequence,
                    n_seq.saturating_sub(1),
                    file.source.sequence_names.join(", ")
                )));
            }
        },
    };
    let seq_len = file.model.sequence_lengths[sequence];
    let shifts = parse_phase_shifts(&args.phase_shift, &model, sequence, seq_len)?;
    apply_couplings(&mut model, &args.coupling)?;
    let switches = parse_switches(&args.switch, &model, args.frames)?;
    let mut initial: Vec<InitialState> = shifts
        .iter()
        .map(|&frame| InitialState::FromTraining { sequence, frame })
        .collect();
    let from_recording = match args.drive_start.as_str() {
        "recording" => true,
        "training" => false,
        other => {
            return Err(CliError::new(format!(
                "--drive-start {other}: `recording` or `training`"
            )));
        }
    };
    let driven = drive::driven_latents(
        &model,
        &drives,
        file.source.downsample,
        args.drive_skip,
        file.source.frame_time,
    )?;
    if from_recording {
        for (m, start) in drive::recorded_starts(&model, &driven)?
            .into_iter()
            .enumerate()
        {
            if let Some(start) = start {
                eprintln!(
                    "cgpdm: note: --drive: part {} starts from the drive recording's first frames",
                    names[m]
                );
                initial[m] = start;
            }
        }
    }
    let mut frames = args.frames;
    if let Some(shortest) = driven.iter().map(|d| d.path.nrows()).min() {
        if shortest < frames {
            eprintln!(
                "cgpdm: note: --drive: {shortest} frames of drive, so {shortest} frames are \
                 generated (--frames {frames})"
            );
            frames = shortest;
        }
    }
    let mut comparison = Vec::new();
    let rollout = if !driven.is_empty() {
        let paths: Vec<(usize, cgpdm::faer::MatRef<'_, f64>)> =
            driven.iter().map(|d| (d.part, d.path.as_ref())).collect();
        let r = model
            .rollout_mean_driven(&initial, &paths, frames)
            .map_err(|e| CliError::new(format!("generating: {e}")))?;
        comparison = drive::against_recording(&model, &driven, &r, &initial)?;
        Ok(r)
    } else if args.stochastic {
        let mut rng = StdRng::seed_from_u64(args.seed);
        model.rollout_stochastic_switched(&initial, args.frames, &switches, &mut rng)
    } else {
        model.rollout_mean_switched(&initial, args.frames, &switches)
    }
    .map_err(|e| CliError::new(format!("generating: {e}")))?;
    let values = rollout
        .to_rows(&model)
        .map_err(|e| CliError::new(format!("generating: {e}")))?;
    // Before anything is written: the parts this setting drives to rest. Advisory: a check that
    // fails is a note, not an error (the roll-out itself succeeded).
    // With switches, the setting in force at the end is the one whose rest matters.
    let mut last = None;
    if let Some((_, c)) = switches.last() {
        let mut m = model.clone();
        m.set_couplings(c.clone())
            .map_err(|e| CliError::new(format!("generating: {e}")))?;
        last = Some(m);
    }
    // A driven part follows its recording, so the model's own rest does not apply.
    if driven.is_empty() {
        match rest_warnings(last.as_ref().unwrap_or(&model), &initial) {
            Ok(warnings) => warnings
                .iter()
                .for_each(|w| eprintln!("cgpdm: warning: {w}")),
            Err(e) => eprintln!("cgpdm: note: {e}"),
        }
    }
    let encode_err = |e: io_mocap::recording::RecordingError| {
        CliError::new(format!("-o {}: {e}", args.output.display()))
    };
    let motion = format
        .encode(
            kind,
            model.columns().names(),
            file.source.frame_time,
            &values,
        )
        .map_err(encode_err)?;
    let mut files = vec![(out, motion)];
    if let Some(lat_out) = latents_out {
        let mut cols = Vec::new();
        for (m, part) in model.parts().iter().enumerate() {
            for k in 0..rollout.latents[m].ncols() {
                cols.push(format!("{}.x{}", part.name(), k + 1));
            }
        }
        let t = rollout.n_frames();
        let mut lat = Vec::with_capacity(t * cols.len());
        for i in 0..t {
            for x in &rollout.latents {
                for k in 0..x.ncols() {
                    lat.push(x[(i, k)]);
                }
            }
        }
        let bytes = Format::Csv
            .encode(OutputKind::Csv, &cols, file.source.frame_time, &lat)
            .map_err(encode_err)?;
        files.push((lat_out, bytes));
    }
    Output::commit_all(files)?;
    let what = if file.source.kind.kind() == Kind::Csv {
        "frames"
    } else {
        "frames of motion"
    };
    let rel = model.couplings().relative_matrix();
    let coupling: Vec<String> = (0..names.len())
        .flat_map(|m| {
            (0..names.len())
                .filter(move |&r| r != m)
                .map(move |r| (m, r))
        })
        .map(|(m, r)| {
            let v = rel[m][r];
            let v = if !v.is_finite() {
                "inf (own expert cut)".to_string()
            } else if v == 0.0 || v >= 1e-3 {
                format!("{v:.3}")
            } else {
                format!("{v:.2e}")
            };
            format!("{}->{} {v}", names[m], names[r])
        })
        .collect();
    println!(
        "wrote {} {what} to {} ({}, sequence {sequence}{}; relative coupling {})",
        rollout.n_frames(),
        args.output.display(),
        if args.stochastic {
            format!("stochastic, seed {}", args.seed)
        } else {
            "mean prediction".into()
        },
        if shifts.iter().any(|&s| s > 0) {
            format!(
                ", phase shift {}",
                names
                    .iter()
                    .zip(&shifts)
                    .map(|(n, s)| format!("{n}={s}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            )
        } else {
            String::new()
        },
        coupling.join(", ")
    );
    if !switches.is_empty() {
        println!(
            "couplings switched at frame{} {}",
            if switches.len() > 1 { "s" } else { "" },
            args.switch.join(", ")
        );
    }
    for (m, with_drive, free) in comparison {
        println!(
            "part {} against the drive recording: DTW-MSE / variance {with_drive:.3} \
             (unconditioned roll-out from the same start: {free:.3})",
            names[m]
        );
    }
    Ok(())
}
