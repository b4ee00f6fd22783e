//! `cgpdm generate --drive PART=RECORDING`: conditional generation. The driven part's latents
//! are inferred frame by frame from a recording through its observation GP
//! ([`cgpdm::Cgpdm::infer_part_latents`]), and the other parts are generated from them
//! ([`cgpdm::Cgpdm::rollout_mean_driven`]).

use std::path::PathBuf;

use cgpdm::Cgpdm;
use cgpdm::faer::Mat;
use gp_optim::{Optimizer, ScgOptions};
use io_mocap::recording::{ReadOptions, read_recordings};

use crate::{CliError, part_index};

/// SCG iterations of the latent point of each driven frame.
pub const INFER_ITERATIONS: usize = 100;

/// The optimiser of every frame's latent point: SCG, [`INFER_ITERATIONS`] iterations.
pub(crate) fn inference() -> Optimizer {
    Optimizer::Scg(ScgOptions {
        max_iterations: INFER_ITERATIONS,
        ..ScgOptions::default()
    })
}

/// One `--drive` value: the part and its recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Drive {
    /// The `--drive` value as given.
    pub spec: String,
    /// The part's name or index as given.
    pub part: String,
    /// The recording.
    pub path: PathBuf,
}

/// Splits the `--drive` values `PART=RECORDING` (the model is not needed yet, so the
/// recordings can be listed as inputs before anything is read).
pub fn parse_drives(values: &[String]) -> Result<Vec<Drive>, CliError> {
    values
        .iter()
        .map(|v| {
            let (part, path) = v
                .split_once('=')
                .filter(|(p, f)| !p.trim().is_empty() && !f.is_empty())
                .ok_or_else(|| {
                    CliError::new(format!(
                        "--drive {v}: expected PART=RECORDING (e.g. lower=walk.bvh)"
                    ))
                })?;
            Ok(Drive {
                spec: v.clone(),
                part: part.trim().to_string(),
                path: PathBuf::from(path),
            })
        })
        .collect()
}

/// A driven part: its latent path and the recording it came from.
#[derive(Debug, Clone)]
pub struct Driven {
    /// The part.
    pub part: usize,
    /// Its latents, one row per frame of the recording.
    pub path: Mat<f64>,
    /// The recording in the model's columns (frames × every model column; a column the
    /// recording does not have holds the training mean).
    pub y: Mat<f64>,
    /// Which model columns the recording has.
    pub present: Vec<bool>,
}

/// The latent path of each driven part: the recording read as the model's training data was
/// (its down-sampling, `skip` frames skipped), its columns of the part found by name, its frame
/// time the model's (within 1e-6), every frame's latent point inferred.
///
/// # Errors
/// An unknown part, a part driven twice, an unreadable recording, a missing column, another
/// frame rate, fewer frames than the model's order, or a failed inference, each naming the
/// `--drive` value.
pub fn driven_latents(
    model: &Cgpdm,
    drives: &[Drive],
    downsample: usize,
    skip: usize,
    frame_time: f64,
) -> Result<Vec<Driven>, CliError> {
    let optimizer = inference();
    let mut out: Vec<Driven> = Vec::with_capacity(drives.len());
    for d in drives {
        let bad = |why: String| CliError::new(format!("--drive {}: {why}", d.spec));
        let m = part_index(model, &d.part).map_err(|e| bad(e.to_string()))?;
        if out.iter().any(|d| d.part == m) {
            return Err(bad(format!(
                "part {} is driven twice",
                model.parts()[m].name()
            )));
        }
        let options = ReadOptions {
            downsample,
            skip,
            ..ReadOptions::default()
        };
        let rec = read_recordings(std::slice::from_ref(&d.path), &options)
            .map_err(|e| bad(e.to_string()))?;
        if (rec.frame_time - frame_time).abs() > 1e-6 * frame_time {
            return Err(bad(format!(
                "{} s per frame after down-sampling by {downsample}, the model has {frame_time} s",
                rec.frame_time
            )));
        }
        let frames = rec.frames();
        if frames < model.order() {
            return Err(bad(format!(
                "{frames} frames after --drive-skip {skip} and down-sampling; the model's order needs {}",
                model.order()
            )));
        }
        let columns = model.columns();
        let mut y = Mat::from_fn(frames, columns.len(), |_, j| columns.means()[j]);
        let width = rec.names.len();
        let mut present = vec![false; columns.len()];
        for (c, name) in columns.names().iter().enumerate() {
            if let Some(k) = rec.names.iter().position(|n| n == name) {
                present[c] = true;
                for t in 0..frames {
                    y[(t, c)] = rec.values[t * width + k];
                }
            }
        }
        if let Some(&c) = model.parts()[m].columns().iter().find(|&&c| !present[c]) {
            return Err(bad(format!(
                "the recording has no column {} of part {}",
                columns.names()[c],
                model.parts()[m].name()
            )));
        }
        let path = model
            .infer_part_latents(m, y.as_ref(), &optimizer)
            .map_err(|e| bad(e.to_string()))?;
        out.push(Driven {
            part: m,
            path,
            y,
            present,
        });
    }
    Ok(out)
}

/// The generated (not driven) parts whose every column the first drive recording has, with
/// that recording; none without a drive.
fn recorded_parts<'d>(model: &Cgpdm, drives: &'d [Driven]) -> Option<(&'d Driven, Vec<usize>)> {
    let first = drives.first()?;
    let parts = (0..model.n_parts())
        .filter(|&m| {
            !drives.iter().any(|d| d.part == m)
                && model.parts()[m].columns().iter().all(|&c| first.present[c])
        })
        .collect();
    Some((first, parts))
}

/// The initial state of each generated part from the first drive recording, where it has all
/// of the part's columns: the latent points of its first `order` frames, inferred through the
/// part's observation GP (`None` for a driven part or one the recording lacks).
///
/// # Errors
/// A failed inference.
pub fn recorded_starts(
    model: &Cgpdm,
    drives: &[Driven],
) -> Result<Vec<Option<cgpdm::InitialState>>, CliError> {
    let mut out = vec![None; model.n_parts()];
    let Some((first, parts)) = recorded_parts(model, drives) else {
        return Ok(out);
    };
    let optimizer = inference();
    for m in parts {
        let x = model
            .infer_part_latents(m, first.y.subrows(0, model.order()), &optimizer)
            .map_err(|e| {
                CliError::new(format!(
                    "--drive-start: part {}: {e}",
                    model.parts()[m].name()
                ))
            })?;
        out[m] = Some(cgpdm::InitialState::Latent(x));
    }
    Ok(out)
}

/// How near each generated part comes to the first drive recording, where that recording has
/// all of the part's columns: (part, DTW-MSE of the driven roll-out, DTW-MSE of the
/// unconditioned mean roll-out from `initial`), both over the frames of `driven`, divided by the
/// recording's variance of the part's columns (the measure of `cgpdm evaluate`). The
/// unconditioned roll-out is generated only when some part can be compared.
///
/// # Errors
/// The unconditioned roll-out's failure, or a roll-out or recording DTW cannot take
/// (non-finite values).
pub fn against_recording(
    model: &Cgpdm,
    drives: &[Driven],
    driven: &cgpdm::Rollout,
    initial: &[cgpdm::InitialState],
) -> Result<Vec<(usize, f64, f64)>, CliError> {
    use cgpdm::evaluate::dtw::{Band, dtw};
    let Some((first, parts)) = recorded_parts(model, drives) else {
        return Ok(Vec::new());
    };
    if parts.is_empty() {
        return Ok(Vec::new());
    }
    let free = model
        .rollout_mean(initial, driven.n_frames())
        .map_err(|e| CliError::new(format!("generating: {e}")))?;
    let frames = driven.n_frames().min(first.y.nrows());
    let mut out = Vec::new();
    for m in parts {
        let part = &model.parts()[m];
        let cols = part.columns();
        let target = Mat::from_fn(frames, cols.len(), |t, k| first.y[(t, cols[k])]);
        let var = (0..cols.len())
            .map(|k| {
                let mean = (0..frames).map(|t| target[(t, k)]).sum::<f64>() / frames as f64;
                (0..frames)
                    .map(|t| (target[(t, k)] - mean).powi(2))
                    .sum::<f64>()
                    / frames as f64
            })
            .sum::<f64>()
            / cols.len() as f64;
        if var.is_nan() || var <= 0.0 {
            continue;
        }
        let score = |r: &cgpdm::Rollout| -> Result<f64, CliError> {
            let generated = r.observations[m].subrows(0, frames);
            dtw(generated, target.as_ref(), Band::default())
                .map(|d| d.mse / var)
                .map_err(|e| CliError::new(format!("--drive: comparing part {}: {e}", part.name())))
        };
        out.push((m, score(driven)?, score(&free)?));
    }
    Ok(out)
}
