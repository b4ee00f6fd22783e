//! From the command line's data and model options to training data and a model to fit: read
//! the recordings, choose the parts, leave out constant columns, build the configuration.
//! Shared by `fit` and every command that fits models.

use cgpdm::{
    BackConstraint, CgpdmConfig, CgpdmError, DynamicsKernels, DynamicsWeight, FitOptions,
    ModelSparsity, PartSpec, Priors,
};
use faer::Mat;
use gp_kernels::AnyKernel;
use gp_optim::Convergence;
use io_mocap::parts::{ItemPart, ItemSplit, Placement};

use crate::input::{self, Kind, ReadOptions, Recording};
use crate::{CliError, DataArgs, ModelArgs, ReadArgs};

/// The columns of each part, by name (io-mocap's [`Parts`](io_mocap::parts::Parts): part names
/// and the column indices of each).
pub type Split = io_mocap::parts::Parts;

/// The parts from `--part NAME=ITEMS` (joint or marker names for BVH/C3D, column names for
/// CSV), or the recording's default upper/lower split (from the skeleton for BVH, marker-set
/// conventions for C3D markers, Plug-in Gait names for C3D angles).
pub fn choose_parts(rec: &Recording, specs: &[String]) -> Result<(Split, Vec<String>), CliError> {
    use io_mocap::recording::SelectError;
    rec.select_parts(specs).map_err(|e| {
        CliError::new(match e {
            SelectError::NoDefault => {
                "a CSV recording needs its parts: --part NAME=COLUMN,COLUMN,… (at least one)"
                    .to_string()
            }
            SelectError::Default { reason } => format!(
                "default split: {reason}; give the parts with --part NAME={}S",
                rec.kind.item().to_uppercase()
            ),
            e => format!("--part {e}"),
        })
    })
}

/// Removes from every part the columns whose standard deviation is below `min_std`
/// ([`cgpdm::drop_constant_columns`]), with a note naming them.
fn drop_constant(
    rec: &Recording,
    y: &Mat<f64>,
    split: &mut Split,
    notes: &mut Vec<String>,
    min_std: f64,
) -> Result<(), CliError> {
    let dropped =
        cgpdm::drop_constant_columns(y.as_ref(), &mut split.columns, min_std).map_err(|e| {
            CliError::new(match e {
                CgpdmError::ConstantPart { part, .. } => format!(
                    "part `{}`: every column is constant (standard deviation below --min-std {min_std})",
                    split.names[part]
                ),
                other => other.to_string(),
            })
        })?;
    if !dropped.is_empty() {
        let names: Vec<&str> = dropped
            .iter()
            .map(|d| rec.names[d.column].as_str())
            .collect();
        notes.push(format!(
            "{} constant column(s) left out (s.d. < {min_std:e}; held at their value): {}",
            dropped.len(),
            names.join(", ")
        ));
    }
    Ok(())
}

/// The parts item by item (joint, marker or column) with the reason for each placement, for
/// `fit --show-parts`: the recording's default split as it explains itself, or the `--part`
/// options; items in no part and constant columns left out are listed after.
pub fn show_parts(training: &Training, specs: &[String]) -> String {
    let rec = &training.rec;
    let item_of = |c: usize| {
        if rec.kind == Kind::Csv {
            rec.names[c].as_str()
        } else {
            input::joint_of(&rec.names[c])
        }
    };
    let split = match (&rec.default_split, specs.is_empty()) {
        (Some(default), true) => default.clone(),
        _ => {
            let mut items: Vec<ItemPart> = Vec::new();
            for (p, (name, cols)) in training
                .split
                .names
                .iter()
                .zip(&training.split.columns)
                .enumerate()
            {
                for &c in cols {
                    if !items.iter().any(|i| i.item == item_of(c)) {
                        items.push(ItemPart {
                            item: item_of(c).to_string(),
                            part: p,
                            placement: Placement::Name(format!("--part {name}")),
                        });
                    }
                }
            }
            ItemSplit {
                part_names: training.split.names.clone(),
                items,
            }
        }
    };
    let mut out = format!(
        "parts of {} ({} data): {}\n",
        rec.files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        rec.kind.name(),
        split
            .part_names
            .iter()
            .map(|n| {
                let cols = training
                    .split
                    .names
                    .iter()
                    .position(|m| m == n)
                    .map_or(0, |p| training.split.columns[p].len());
                format!(
                    "{n} ({} of {} {}s, {cols} columns)",
                    split
                        .items_of(split.part_names.iter().position(|m| m == n).unwrap_or(0))
                        .len(),
                    split.items.len(),
                    rec.kind.item()
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    out.push_str(&split.to_string());
    let mut used = vec![false; rec.names.len()];
    for &c in training.split.columns.iter().flatten() {
        used[c] = true;
    }
    let unused: Vec<&str> = (0..rec.names.len())
        .filter(|&c| !used[c])
        .map(|c| rec.names[c].as_str())
        .collect();
    if !unused.is_empty() {
        out.push_str(&format!(
            "columns in no part (held at their mean): {}\n",
            unused.join(", ")
        ));
    }
    out
}

/// Training data ready for a model: the recordings, the parts' columns, the notes to show
/// and the frames × columns matrix.
pub struct Training {
    /// The recordings as read.
    pub rec: Recording,
    /// The columns of each part (constant columns left out).
    pub split: Split,
    /// Notes for the user (parts, left-out columns, adjusted latent dimensions).
    pub notes: Vec<String>,
    /// All columns of the recordings, frames × columns.
    pub y: Mat<f64>,
}

/// Checks the model options (before any file is read).
pub fn check_model_args(model: &ModelArgs) -> Result<(), CliError> {
    if model.latent == Some(0) {
        return Err(CliError::new("--latent must be at least 1"));
    }
    if model.iterations == Some(0) {
        return Err(CliError::new("--iterations must be at least 1"));
    }
    if !(1..=2).contains(&model.order) {
        return Err(CliError::new(format!(
            "--order {}: the dynamics order must be 1 or 2",
            model.order
        )));
    }
    if !(model.tolerance.is_finite() && model.tolerance >= 0.0) {
        return Err(CliError::new(format!(
            "--tolerance {}: must be a number ≥ 0 (0 runs to the iteration cap)",
            model.tolerance
        )));
    }
    if model.window == 0 {
        return Err(CliError::new("--window must be at least 1 iteration"));
    }
    for (name, v) in [
        ("--noise-floor", model.noise_floor),
        ("--scale-prior", model.scale_prior),
        ("--noise-prior", model.noise_prior),
        ("--coupling-prior", model.coupling_prior),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CliError::new(format!("{name} {v}: must be a number ≥ 0")));
            }
        }
    }
    if let Some(w) = model.anneal.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return Err(CliError::new(format!(
            "--anneal {w}: every annealing weight must be a positive number"
        )));
    }
    dynamics_kernel(&model.dynamics_kernel, fixed_dynamics(model))?;
    dynamics_weight(&model.dynamics_weight)?;
    priors(model)?;
    if let Some(spec) = &model.back_constraint {
        back_constraint(spec)?;
    }
    sparsity(&model.inducing)?;
    Ok(())
}

/// The dense or sparse terms of `--inducing`: `auto`, `dense` or a count M ≥ 1.
pub fn sparsity(spec: &str) -> Result<ModelSparsity, CliError> {
    match spec.trim() {
        "auto" => Ok(ModelSparsity::Auto),
        "dense" => Ok(ModelSparsity::DENSE),
        other => match other.parse::<usize>() {
            Ok(m) if m >= 1 => Ok(ModelSparsity::inducing(m)),
            _ => Err(CliError::new(format!(
                "--inducing `{spec}`: expected auto, dense or a number of inducing inputs ≥ 1"
            ))),
        },
    }
}

/// The library profile of the options: [`cgpdm::Profile::Legacy`] with `--legacy`, else the
/// current defaults; every other option is applied on top of it.
pub fn profile(model: &ModelArgs) -> cgpdm::Profile {
    if model.legacy {
        cgpdm::Profile::Legacy
    } else {
        cgpdm::Profile::Current
    }
}

/// Whether the dynamics hyperparameters stay fixed: by default, not with `--learn-dynamics` or
/// in a profile that learns them (`--legacy`).
pub fn fixed_dynamics(model: &ModelArgs) -> bool {
    !(model.learn_dynamics || profile(model).learns_dynamics_kernels())
}

/// The dynamics kernel of `--dynamics-kernel`: a kernel expression of gp-kernels
/// ([`gp_kernels::spec`]: terms joined by `+`, each at its default initial values), all fixed
/// when `fixed`.
pub fn dynamics_kernel(spec: &str, fixed: bool) -> Result<AnyKernel, CliError> {
    let mut kernel: AnyKernel = spec
        .parse()
        .map_err(|e| CliError::new(format!("--dynamics-kernel: {e}")))?;
    if fixed {
        kernel.fix_all(true);
    }
    Ok(kernel)
}

/// The dynamics weight of `--dynamics-weight`.
pub fn dynamics_weight(spec: &str) -> Result<DynamicsWeight, CliError> {
    match spec.trim() {
        "unit" => Ok(DynamicsWeight::Unit),
        "balanced" => Ok(DynamicsWeight::Balanced),
        other => match other.parse::<f64>() {
            Ok(l) if l.is_finite() && l > 0.0 => Ok(DynamicsWeight::Custom(l)),
            _ => Err(CliError::new(format!(
                "--dynamics-weight `{spec}`: expected unit, balanced or a positive number"
            ))),
        },
    }
}

/// The priors: the profile's ([`profile`]), with the options given.
pub fn priors(model: &ModelArgs) -> Result<Priors, CliError> {
    let mut p = profile(model).priors();
    if let Some(v) = model.noise_floor {
        p.noise_floor = v;
    }
    if let Some(v) = model.scale_prior {
        p.scale_prior = v;
    }
    if let Some(v) = model.noise_prior {
        p.noise_prior = v;
    }
    if let Some(v) = model.coupling_prior {
        p.coupling_prior = v;
    }
    if let Some(h) = &model.hyperprior {
        p.hyperprior = match h.trim() {
            "on" => true,
            "off" => false,
            other => {
                return Err(CliError::new(format!(
                    "--hyperprior `{other}`: expected on or off"
                )));
            }
        };
    }
    Ok(p)
}

/// The iteration cap: `--iterations`, else the profile's ([`cgpdm::DEFAULT_MAX_ITERATIONS`], or
/// [`cgpdm::LEGACY_ITERATIONS`] with `--legacy`).
pub fn iteration_cap(model: &ModelArgs) -> usize {
    model
        .iterations
        .unwrap_or_else(|| profile(model).max_iterations())
}

/// How to fit: SCG with the iteration cap and the convergence rule of --tolerance and --window
/// (none with `--tolerance 0`, or in a profile without one, `--legacy`), the profile's
/// back-constraint unless --back-constraint is given.
pub fn fit_options(model: &ModelArgs) -> Result<FitOptions, CliError> {
    let base = profile(model).fit_options();
    let rule = (model.tolerance > 0.0 && base.convergence().is_some())
        .then(|| Convergence::relative(model.window, model.tolerance));
    let default = base.back_constraint;
    let bc = match &model.back_constraint {
        None => default,
        Some(spec) => back_constraint(spec)?,
    };
    Ok(FitOptions::with_rule(iteration_cap(model), rule)
        .with_anneal(model.anneal.clone())
        .with_back_constraint(bc)
        .with_mode(training_mode(model.mode.as_deref())?))
}

/// `--mode`: `joint` (default), `separate` or `couplings-only`.
pub fn training_mode(spec: Option<&str>) -> Result<cgpdm::TrainingMode, CliError> {
    match spec.map(str::trim) {
        None | Some("joint") => Ok(cgpdm::TrainingMode::Joint),
        Some("separate") => Ok(cgpdm::TrainingMode::Separate),
        Some("couplings-only") => Ok(cgpdm::TrainingMode::CouplingsOnly),
        Some(other) => Err(CliError::new(format!(
            "--mode `{other}`: expected joint, separate or couplings-only"
        ))),
    }
}

/// The back-constraint of `--back-constraint`: `none`, `linear`, `rbf` or `rbf:SCALE`.
pub fn back_constraint(spec: &str) -> Result<Option<BackConstraint>, CliError> {
    let bad = || {
        CliError::new(format!(
            "--back-constraint `{spec}`: expected none, linear, rbf or rbf:SCALE with SCALE > 0"
        ))
    };
    match spec.trim() {
        "none" => Ok(None),
        "linear" => Ok(Some(BackConstraint::Linear)),
        "rbf" => Ok(Some(BackConstraint::Rbf { scale: 1.0 })),
        other => {
            let scale: f64 = other
                .strip_prefix("rbf:")
                .ok_or_else(bad)?
                .parse()
                .map_err(|_| bad())?;
            if scale.is_finite() && scale > 0.0 {
                Ok(Some(BackConstraint::Rbf { scale }))
            } else {
                Err(bad())
            }
        }
    }
}

/// Reads `recordings` as `data` says and checks that every sequence is long enough for
/// dynamics of order `order`: the recordings and their frames × columns matrix (no parts
/// chosen).
pub fn read_frames(
    recordings: &[std::path::PathBuf],
    data: &ReadArgs,
    order: usize,
) -> Result<(Recording, Mat<f64>), CliError> {
    if data.downsample == 0 {
        return Err(CliError::new("--downsample must be at least 1"));
    }
    if !(data.frame_time.is_finite() && data.frame_time > 0.0) {
        return Err(CliError::new(
            "--frame-time must be a positive number of seconds",
        ));
    }
    if data.sequence_column.is_some() {
        if let Some(f) = recordings
            .iter()
            .find(|f| !f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")))
        {
            return Err(CliError::new(format!(
                "--sequence-column is for CSV recordings, not {}",
                f.display()
            )));
        }
    }
    let opts: ReadOptions = input::read_options(data);
    let rec = io_mocap::recording::read_recordings(recordings, &opts)
        .map_err(|e| CliError::new(e.to_string()))?;
    for (s, (&len, name)) in rec
        .sequence_lengths
        .iter()
        .zip(&rec.sequence_names)
        .enumerate()
    {
        if len <= order {
            return Err(CliError::new(format!(
                "sequence {s} ({name}) has {len} frames after down-sampling by {}; order {order} needs at least {}",
                data.downsample,
                order + 1
            )));
        }
    }
    let n = rec.frames();
    let c = rec.names.len();
    let y = Mat::from_fn(n, c, |i, j| rec.values[i * c + j]);
    Ok((rec, y))
}

/// Reads the recordings of `data` ([`read_frames`]), chooses the parts and leaves out constant
/// columns.
pub fn read_training(data: &DataArgs, order: usize) -> Result<Training, CliError> {
    if !(data.min_std.is_finite() && data.min_std >= 0.0) {
        return Err(CliError::new("--min-std must be a number ≥ 0"));
    }
    let (rec, y) = read_frames(&data.recordings, &data.read, order)?;
    let (mut split, mut notes) = choose_parts(&rec, &data.parts)?;
    for g in rec.glitches.iter().filter(|g| !g.dropped) {
        let skip = g.report.suggested_skip;
        notes.push(format!(
            "{}: {}; {}",
            g.file.display(),
            g.report,
            if skip > 0 {
                format!("use --skip {skip} (or --drop-glitches to drop every glitch frame)")
            } else {
                "--drop-glitches drops them".to_string()
            }
        ));
    }
    drop_constant(&rec, &y, &mut split, &mut notes, data.min_std)?;
    Ok(Training {
        rec,
        split,
        notes,
        y,
    })
}

/// The model configuration for the parts of `split` with the options `model`: the latent
/// dimension of `--latent` (capped at a part's columns, with a note), else 3 for BVH and C3D
/// and, for CSV, each part's from its PCA spectrum ([`cgpdm::latent_dim_from_spectrum`], noted);
/// the dynamics kernel, weight and priors of the options.
pub fn config(
    model: &ModelArgs,
    training: &Training,
    notes: &mut Vec<String>,
) -> Result<CgpdmConfig, CliError> {
    let split = &training.split;
    let mut specs = Vec::new();
    for (name, cols) in split.names.iter().zip(&split.columns) {
        let q = match model.latent {
            Some(q) => {
                let capped = q.min(cols.len()).max(1);
                if capped < q {
                    notes.push(format!(
                        "part `{name}` has only {} columns: its latent dimension is {capped} instead of {q}",
                        cols.len()
                    ));
                }
                capped
            }
            None if training.rec.kind == Kind::Csv => {
                let n = training.y.nrows();
                let y = Mat::from_fn(n, cols.len(), |i, j| training.y[(i, cols[j])]);
                let q =
                    cgpdm::latent_dim_from_spectrum(y.as_ref(), cgpdm::LATENT_VARIANCE_FRACTION);
                notes.push(format!(
                    "part `{name}`: latent dimension {q} from the PCA spectrum of its {} columns \
                     (95 % of the variance; --latent sets it)",
                    cols.len()
                ));
                q
            }
            None => DEFAULT_MOCAP_LATENT.min(cols.len()).max(1),
        };
        specs.push(PartSpec::new(name.clone(), cols.clone(), q));
    }
    let kernel = dynamics_kernel(&model.dynamics_kernel, fixed_dynamics(model))?;
    Ok(CgpdmConfig::new(specs)
        .with_order(model.order)
        .with_dynamics_kernels(DynamicsKernels::Same(kernel))
        .with_dynamics_weight(dynamics_weight(&model.dynamics_weight)?)
        .with_priors(priors(model)?)
        .with_sparsity(sparsity(&model.inducing)?)
        .with_dynamics_gain(dynamics_gain(model)?))
}

/// `--dynamics-gain`: `learned` or `fixed`, else the profile's (fixed with `--legacy`).
fn dynamics_gain(model: &ModelArgs) -> Result<bool, CliError> {
    match model.dynamics_gain.as_deref() {
        None => Ok(profile(model).dynamics_gain()),
        Some("learned") => Ok(true),
        Some("fixed") => Ok(false),
        Some(other) => Err(CliError::new(format!(
            "--dynamics-gain {other}: expected `learned` or `fixed`"
        ))),
    }
}

/// Latent dimension of every part of a BVH or C3D recording when --latent is not given (the
/// paper's 3).
pub const DEFAULT_MOCAP_LATENT: usize = 3;
