//! `cgpdm generate`.

use std::fmt::Write as _;
use std::path::Path;

use cgpdm::{Cgpdm, CgpdmError, CouplingPreset, InitialState, Rollout};
use io_mocap::bvh::WriteOptions;
use io_mocap::motion::MotionData;
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::input::Kind;
use crate::modelfile::{self, ModelFile};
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

/// Parses one `--coupling` value (possibly several steps separated by `;`).
pub fn parse_coupling(s: &str, names: &[&str]) -> Result<Vec<CouplingStep>, CliError> {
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
            let driver = part_index(names, driver).map_err(|e| bad(e.0))?;
            let driven = part_index(names, driven).map_err(|e| bad(e.0))?;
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
            let m = part_index(names, m).map_err(|e| bad(e.0))?;
            let r = part_index(names, r).map_err(|e| bad(e.0))?;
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
        for step in parse_coupling(v, &names)? {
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

/// The full frames × columns matrix of a roll-out (unmodelled columns at their mean).
pub fn assemble(file: &ModelFile, model: &Cgpdm, out: &Rollout) -> Vec<f64> {
    let c = file.columns.len();
    let t = out.n_frames();
    let mut values = vec![0.0; t * c];
    for f in &file.fixed_columns {
        for i in 0..t {
            values[i * c + f.column] = f.value;
        }
    }
    for (m, part) in model.parts().iter().enumerate() {
        let y = &out.observations[m];
        for (j, &col) in part.columns().iter().enumerate() {
            for i in 0..t {
                values[i * c + col] = y[(i, j)];
            }
        }
    }
    values
}

fn write_csv(path: &Path, names: &[String], values: &[f64]) -> Result<(), CliError> {
    let c = names.len();
    let mut s = names.join(",");
    s.push('\n');
    for row in values.chunks(c.max(1)) {
        for (j, v) in row.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{v}");
        }
        s.push('\n');
    }
    std::fs::write(path, s)
        .map_err(|e| CliError::new(format!("{}: cannot write: {e}", path.display())))
}

/// Runs `cgpdm generate`.
pub fn run(args: &GenerateArgs) -> Result<(), CliError> {
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if ext != "bvh" && ext != "csv" {
        return Err(CliError::new(format!(
            "-o {}: the output must end in .bvh or .csv",
            args.output.display()
        )));
    }
    let modelfile::Loaded { file, mut model } = modelfile::load(&args.model)?;
    if ext == "bvh" && file.skeleton.is_none() {
        return Err(CliError::new(format!(
            "-o {}: this model was fitted on {} data and has no skeleton to write BVH with; write .csv instead",
            args.output.display(),
            file.source.kind.name()
        )));
    }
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
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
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
    let mut shifts = vec![0usize; names.len()];
    for s in &args.phase_shift {
        let (p, f) = s
            .split_once('=')
            .ok_or_else(|| CliError::new(format!("--phase-shift `{s}`: expected PART=FRAMES")))?;
        let m = part_index(&name_refs, p)
            .map_err(|e| CliError::new(format!("--phase-shift `{s}`: {}", e.0)))?;
        let frames: usize = f.trim().parse().map_err(|_| {
            CliError::new(format!(
                "--phase-shift `{s}`: `{}` is not a whole number of frames ≥ 0",
                f.trim()
            ))
        })?;
        if frames + order > seq_len {
            return Err(CliError::new(format!(
                "--phase-shift `{s}`: training sequence {sequence} has {seq_len} frames, a shift of at most {} fits",
                seq_len - order
            )));
        }
        shifts[m] = frames;
    }
    apply_couplings(&mut model, &args.coupling)?;
    let initial: Vec<InitialState> = shifts
        .iter()
        .map(|&frame| InitialState::FromTraining { sequence, frame })
        .collect();
    let out = if args.stochastic {
        let mut rng = StdRng::seed_from_u64(args.seed);
        model.rollout_stochastic(&initial, args.frames, &mut rng)
    } else {
        model.rollout_mean(&initial, args.frames)
    }
    .map_err(|e| CliError::new(format!("generating: {e}")))?;
    let values = assemble(&file, &model, &out);
    if ext == "csv" {
        write_csv(&args.output, &file.columns, &values)?;
    } else {
        let (Some(sk), Some(start)) = (&file.skeleton, file.root_start) else {
            return Err(CliError::new("the model has no skeleton"));
        };
        let skeleton = sk.to_skeleton()?;
        let start = start.to_start()?;
        let data = MotionData::new(file.columns.clone(), file.source.frame_time, values, start)
            .map_err(|e| CliError::new(format!("generated motion: {e}")))?;
        let bvh = data
            .to_bvh(&skeleton, &start)
            .map_err(|e| CliError::new(format!("writing BVH: {e}")))?;
        bvh.write_file(&args.output, &WriteOptions { decimals: Some(6) })
            .map_err(|e| CliError::new(format!("{}: cannot write: {e}", args.output.display())))?;
    }
    if let Some(path) = &args.latents {
        let mut cols = Vec::new();
        for (m, part) in model.parts().iter().enumerate() {
            for k in 0..out.latents[m].ncols() {
                cols.push(format!("{}.x{}", part.name(), k + 1));
            }
        }
        let t = out.n_frames();
        let mut lat = Vec::with_capacity(t * cols.len());
        for i in 0..t {
            for x in &out.latents {
                for k in 0..x.ncols() {
                    lat.push(x[(i, k)]);
                }
            }
        }
        write_csv(path, &cols, &lat)?;
    }
    let kind = if file.source.kind == Kind::Csv {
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
        "wrote {} {kind} to {} ({}, sequence {sequence}{}; relative coupling {})",
        out.n_frames(),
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
    Ok(())
}
