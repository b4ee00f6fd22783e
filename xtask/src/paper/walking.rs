//! The walking experiment: a two-part CGPDM (upper body: spine, thorax, arms, head; lower
//! body: pelvis and legs) learned from CMU subject-35 walking, the six generated motions of the
//! paper's supplemental movie as BVH, their synchronisation, and the page that plays them.

use std::f64::consts::PI;
use std::path::Path;

use cgpdm::evaluate::phase::{self as sync, PhasePlane, SyncResult, TOLERANCE_FRACTION};
use cgpdm::{Cgpdm, CouplingPreset, InitialState, Rollout};
use faer::Mat;
use io_mocap::bvh::{Bvh, Pose, Skeleton, WriteOptions};
use io_mocap::motion::{MotionData, MotionOptions, RootStart};
use io_mocap::parts::{PartSplit, joint_of_column};
use io_mocap::rotation::Axis;

use super::data_file;
use super::mocap::{self, Dataset, Learned};
use crate::csv::{Table, matrix_table};
use crate::page::{StickMotion, StickPage};
use crate::plot::{Figure, LinePlot, PALETTE, Panel, Series, format_number};
use crate::report::{Report, labelled_matrix_rows};
use crate::timer::Stages;

/// The walking trials (CMU subject 35, 120 fps), one training sequence each.
pub const TRIALS: [&str; 2] = ["cmu_35_01_walk.bvh", "cmu_35_02_walk.bvh"];
/// Keep every 4th frame: 120 fps → 30 fps.
pub const DOWNSAMPLE: usize = 4;
/// Latent dimension of each part (the paper's 3).
pub const LATENT_DIM: usize = 3;
/// Iteration cap of the joint fit (it stops earlier by the library's default convergence rule).
pub const ITERATIONS: usize = cgpdm::DEFAULT_MAX_ITERATIONS;
/// Frames of every generated motion (10 s at 30 fps).
pub const GENERATED_FRAMES: usize = 300;
/// Phase shift of b), c), f): the upper body starts this many (down-sampled) frames later in
/// the training sequence than the lower body.
pub const SHIFT: usize = 20;
/// b) strong coupling: every off-diagonal relative coupling multiplied by this.
pub const STRONG: f64 = 10.0;
/// c) weak coupling: every off-diagonal relative coupling multiplied by this.
pub const WEAK: f64 = 0.1;
/// Finger and thumb joints are left out of the model (noisy in these recordings) and held at
/// their mean in the generated motions.
pub const LEFT_OUT_JOINTS: [&str; 6] = [
    "LeftFingerBase",
    "LeftHandIndex1",
    "LThumb",
    "RightFingerBase",
    "RightHandIndex1",
    "RThumb",
];

/// One of the six generated motions.
#[derive(Debug)]
pub struct Generated {
    /// Panel letter of the supplemental movie (`a`..`f`).
    pub key: &'static str,
    /// What it shows.
    pub title: String,
    /// The coupling setting.
    pub preset: CouplingPreset,
    /// Upper-body start frame (lower body starts at frame 0).
    pub shift: usize,
    /// The roll-out (latents and observations of both parts).
    pub rollout: Rollout,
    /// The motion as BVH.
    pub bvh: Bvh,
    /// File name of the BVH in the output folder.
    pub file: String,
    /// The relative coupling matrix used.
    pub relative: Vec<Vec<f64>>,
}

/// Everything the walking stage made (used by `sync` and `page`).
#[derive(Debug)]
pub struct Walking {
    /// The report section.
    pub report: Report,
    /// The training data.
    pub data: Dataset,
    /// The fitted model.
    pub learned: Learned,
    /// Index of the upper and lower part.
    pub upper: usize,
    /// Index of the lower part.
    pub lower: usize,
    /// The skeleton of the first trial (for writing BVH).
    pub skeleton: Skeleton,
    /// a)–f).
    pub motions: Vec<Generated>,
}

/// Reads the trials, converts them to exponential maps and splits the columns into parts.
pub fn load() -> Result<(Dataset, Skeleton, RootStart), String> {
    load_trials(&TRIALS)
}

/// [`load`] for any CMU BVH trials in `data/` (each one training sequence; they must share
/// their channels).
pub fn load_trials(trials: &[&str]) -> Result<(Dataset, Skeleton, RootStart), String> {
    load_trials_at(trials, DOWNSAMPLE)
}

/// [`load_trials`] keeping every `downsample`-th frame (1: the recordings' own rate).
pub fn load_trials_at(
    trials: &[&str],
    downsample: usize,
) -> Result<(Dataset, Skeleton, RootStart), String> {
    let mut names: Option<Vec<String>> = None;
    let mut values = Vec::new();
    let mut lengths = Vec::new();
    let mut skeleton = None;
    let mut start = RootStart::default();
    let mut frame_time = 0.0;
    for &trial in trials {
        let path = data_file(trial);
        let raw = Bvh::from_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        // Frame 0 of the cgspeed conversions is the rest pose (zero joint angles), not walking.
        let c = raw.channels();
        let bvh = Bvh::new(
            raw.skeleton().clone(),
            raw.frame_time(),
            raw.values()[c.min(raw.values().len())..].to_vec(),
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        let md = MotionData::from_bvh(
            &bvh,
            &MotionOptions {
                up: Axis::Y,
                downsample,
            },
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        match &names {
            None => {
                names = Some(md.names().to_vec());
                skeleton = Some(bvh.skeleton().clone());
                start = md.start();
                frame_time = md.frame_time();
            }
            Some(n) if n.as_slice() != md.names() => {
                return Err(format!(
                    "{trial}: its channels differ from those of {}",
                    trials[0]
                ));
            }
            Some(_) => {}
        }
        values.extend_from_slice(md.values());
        lengths.push(md.frames());
    }
    let names = names.ok_or("no trials")?;
    let skeleton = skeleton.ok_or("no trials")?;
    let c = names.len();
    let n: usize = lengths.iter().sum();
    let y = Mat::from_fn(n, c, |i, j| values[i * c + j]);
    let parts = PartSplit::cmu()
        .assign(&names)
        .map_err(|e| format!("splitting the body: {e}"))?;
    let mut excluded = Vec::new();
    let part_columns: Vec<Vec<usize>> = parts
        .columns
        .iter()
        .map(|cols| {
            cols.iter()
                .copied()
                .filter(|&j| {
                    let joint = joint_of_column(&names[j]);
                    let keep = !LEFT_OUT_JOINTS.contains(&joint);
                    if !keep {
                        excluded.push((names[j].clone(), "finger/thumb (noisy)".to_string()));
                    }
                    keep
                })
                .collect()
        })
        .collect();
    let mut ds = Dataset {
        names,
        y,
        lengths,
        frame_time,
        part_names: parts.names,
        part_columns,
        excluded,
    };
    ds.drop_constant_columns(1e-6)?;
    Ok((ds, skeleton, start))
}

/// Puts a roll-out of `model` (fitted on `ds`) back into the full column set as motion data
/// ([`Rollout::to_rows`]: left-out columns at their training mean).
pub fn to_motion(
    ds: &Dataset,
    model: &Cgpdm,
    rollout: &Rollout,
    start: RootStart,
) -> Result<MotionData, String> {
    let values = rollout
        .to_rows(model)
        .map_err(|e| format!("generated motion: {e}"))?;
    MotionData::new(ds.names.clone(), ds.frame_time, values, start)
        .map_err(|e| format!("generated motion: {e}"))
}

/// Panels a)-f): key, title, coupling preset and the upper body's start frame.
pub fn settings(upper: usize, lower: usize) -> Vec<(&'static str, String, CouplingPreset, usize)> {
    vec![
        ("a", "as learned".to_string(), CouplingPreset::AsLearned, 0),
        (
            "b",
            format!("{SHIFT} frames out of phase, strong coupling (off-diagonal ×{STRONG})"),
            CouplingPreset::ScaleOffDiagonal(STRONG),
            SHIFT,
        ),
        (
            "c",
            format!("{SHIFT} frames out of phase, weak coupling (off-diagonal ×{WEAK})"),
            CouplingPreset::ScaleOffDiagonal(WEAK),
            SHIFT,
        ),
        (
            "d",
            "lower body drives the upper".to_string(),
            CouplingPreset::DrivenBy {
                driven: upper,
                driver: lower,
            },
            0,
        ),
        (
            "e",
            "upper body drives the lower".to_string(),
            CouplingPreset::DrivenBy {
                driven: lower,
                driver: upper,
            },
            0,
        ),
        (
            "f",
            format!("{SHIFT} frames out of phase, fully decoupled"),
            CouplingPreset::Decoupled,
            SHIFT,
        ),
    ]
}

/// The BVH file name of each motion after `walk_<key>_`.
fn file_stem(key: &str) -> &'static str {
    match key {
        "a" => "learned",
        "b" => "shift20_strong",
        "c" => "shift20_weak",
        "d" => "lower_drives_upper",
        "e" => "upper_drives_lower",
        _ => "shift20_decoupled",
    }
}

/// Fits the walking model and writes the coupling matrix, the latent plot and a)–f) as BVH.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Walking, String> {
    let (ds, skeleton, start) = timer.step("read and convert BVH trials", load)?;
    let upper = ds
        .part_names
        .iter()
        .position(|n| n == "upper")
        .ok_or("no upper part")?;
    let lower = ds
        .part_names
        .iter()
        .position(|n| n == "lower")
        .ok_or("no lower part")?;
    let mut learned = timer.step(
        &format!(
            "fit two-part CGPDM ({} frames, SCG to convergence, at most {ITERATIONS} iterations)",
            ds.frames()
        ),
        || mocap::fit(&ds, LATENT_DIM, &cgpdm::FitOptions::scg(ITERATIONS), None),
    )?;
    let (seed_rows, spread) = timer.step(
        "seed spread: seeds 1-5 and twice the iterations (7 fits)",
        || mocap::seed_spread(&ds, LATENT_DIM, &learned),
    )?;
    let relative = learned.model.learned_couplings().relative_matrix();
    let variances = learned.model.learned_couplings().variance_matrix();
    matrix_table("from\\to", &ds.part_names, &relative.concat())
        .write(&out.join("walking_coupling.csv"))?;
    matrix_table("from\\to", &ds.part_names, &variances.concat())
        .write(&out.join("walking_coupling_variances.csv"))?;

    let mut motions = Vec::new();
    timer.step("generate a)-f) and write BVH", || -> Result<(), String> {
        for (key, title, preset, shift) in settings(upper, lower) {
            learned
                .model
                .apply_preset(preset)
                .map_err(|e| format!("motion {key}: {e}"))?;
            let mut initial = vec![InitialState::training_start(0); 2];
            initial[upper] = InitialState::FromTraining {
                sequence: 0,
                frame: shift,
            };
            let rollout = learned
                .model
                .rollout_mean(&initial, GENERATED_FRAMES)
                .map_err(|e| format!("motion {key}: {e}"))?;
            let md = to_motion(&ds, &learned.model, &rollout, start)?;
            let bvh = md
                .to_bvh(&skeleton, &start)
                .map_err(|e| format!("motion {key}: {e}"))?;
            let file = format!("walk_{key}_{}.bvh", file_stem(key));
            let path = out.join(&file);
            bvh.write_file(&path, &WriteOptions { decimals: Some(4) })
                .map_err(|e| format!("writing {}: {e}", path.display()))?;
            // Read it back: what we wrote must parse and hold every frame.
            let back = Bvh::from_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            if back.frames() != GENERATED_FRAMES {
                return Err(format!(
                    "{}: {} frames read back, {GENERATED_FRAMES} written",
                    path.display(),
                    back.frames()
                ));
            }
            motions.push(Generated {
                key,
                title,
                preset,
                shift,
                rollout,
                bvh,
                file,
                relative: learned.model.relative_coupling_matrix(),
            });
        }
        learned
            .model
            .apply_preset(CouplingPreset::AsLearned)
            .map_err(|e| e.to_string())
    })?;

    // Latent trajectories of both parts, training and a).
    let a = &motions[0].rollout;
    let mut panels = Vec::new();
    for (m, name) in ds.part_names.iter().enumerate() {
        panels.extend(mocap::latent_panels(
            name,
            learned.model.parts()[m].latents(),
            &ds.lengths,
            &[("generated a)", a.latents[m].as_ref())],
        ));
    }
    let fig = Figure {
        title: format!(
            "Walking (CMU 35_01, 35_02 at {} fps): learned latents of both parts and roll-out a)",
            (1.0 / ds.frame_time).round()
        ),
        columns: 3,
        panel_size: (380, 300),
        panels,
    };
    timer.step("draw walking_latents", || {
        fig.save(&out.join("walking_latents"))
    })?;
    let fig = Figure {
        title: "Walking: learned relative coupling".into(),
        columns: 1,
        panel_size: (380, 300),
        panels: vec![mocap::coupling_panel(
            "σ²_rr / σ²_mr",
            &ds.part_names,
            &relative,
        )],
    };
    fig.save(&out.join("walking_coupling"))?;

    let mut rep = Report::new();
    rep.heading(2, "Walking: two-part CGPDM of CMU subject 35");
    let dims: Vec<String> = ds
        .part_names
        .iter()
        .zip(&ds.part_columns)
        .map(|(n, c)| format!("{n}: {} columns", c.len()))
        .collect();
    rep.paragraph(&format!(
        "Data: CMU motion capture, subject 35, walking trials 01 and 02 (`data/{}`, `data/{}`), \
         cgspeed BVH at 120 fps without their first frame (the rest pose), **down-sampled by \
         {DOWNSAMPLE} to {} fps** ({} and {} frames, two training sequences). Each frame becomes exponential maps of every joint's local \
         rotation plus the root's height, heading-frame velocity and heading rate (io-mocap \
         `MotionData`). Parts by joint name (io-mocap `PartSplit::cmu`): upper = lower back, \
         spine, neck, head, shoulders, arms, hands; lower = hips (root) and legs. {}. Left out \
         of the model and held at their mean when generating: {} columns (finger and thumb \
         joints, noisy in these recordings, and constant channels).",
        TRIALS[0],
        TRIALS[1],
        (1.0 / ds.frame_time).round(),
        ds.lengths[0],
        ds.lengths[1],
        dims.join(", "),
        ds.excluded.len()
    ));
    rep.paragraph(&format!(
        "Model: 3-D latents per part (PCA initialisation), order 2, RBF + linear + white \
         dynamics kernel for each of the four pairs with its hyperparameters fixed (variances \
         1, length-scale 1, white 0.01: the library's default, in the manner of \
         Wang, Fleet & Hertzmann 2008), RBF + bias + white observation kernels, the \
         latent-scale prior (κ = 3), the log-normal coupling prior (τ = 1) and no hyperprior; \
         joint MAP fit of all latents (back-constrained: each part's latents a linear map of \
         its data), \
         observation kernel parameters and coupling variances with SCG until the default \
         convergence rule holds (relative change of the objective ≤ 1e-4 over 100 \
         iterations, at most {ITERATIONS}): objective {:.1} → {:.1}, **{} iterations, {}** \
         ({:.0} s).",
        learned.report.initial_value,
        learned.report.final_value,
        learned.report.optim.iterations,
        learned.report.stop_description(),
        learned.seconds
    ));
    mocap::seed_spread_section(&mut rep, &seed_rows, &spread);
    let mut header = vec!["from \\ to".to_string()];
    header.extend(ds.part_names.iter().cloned());
    rep.paragraph(
        "Learned relative coupling σ²_rr/σ²_mr (row m drives column r; `walking_coupling.csv`); \
         **the paper reports ≈ 1 for both upper→lower and lower→upper**:",
    );
    rep.table(&header, &labelled_matrix_rows(&relative, &ds.part_names));
    rep.paragraph("Coupling variances σ²_mr (`walking_coupling_variances.csv`):");
    rep.table(&header, &labelled_matrix_rows(&variances, &ds.part_names));
    rep.paragraph(
        "(The study below was made with the first releases' settings, `CgpdmConfig::legacy`: \
         learned dynamics hyperparameters, Wang's hyperprior, no scale prior, fits stopped at \
         a fixed iteration count.) \
         Is the one-sided coupling an artefact? In eqn. 9 the factor σ_r⁴/σ⁴_mr multiplies \
         k_mr, whose own amplitudes are learned too, so the likelihood alone cannot tell the \
         expert weight from the amplitude (one flat direction per part r; only the hyperprior \
         sees it). We refitted with settings changed one at a time (same data, 600 iterations \
         unless stated; relative coupling upper→lower, lower→upper; measured on 2026-12-15, \
         before the kernels' vectorised exp and reordered sums changed the last bits of every \
         objective, which moved the as-used fit from 6.2e-5, 0.34 to the values above, so \
         these numbers hold to a few per cent, not to the digit): RBF variance of every \
         k_mr fixed at 1: 5.5e-5, 0.30 (at 400/800/1000 iterations 9.4e-5/3.3e-5/2.1e-5 and \
         0.28/0.33/0.37); RBF and linear variances fixed: 5.7e-5, 0.18; all three amplitudes \
         (RBF, linear, white 0.01) fixed: 4.8e-4, 0.71 (2000 iterations: 3.4e-4, 0.97); no \
         hyperprior: 9.1e-5, 0.40; every part scaled to unit mean variance: 1.7e-5, 0.39; the \
         setting used here at 400/800/1000/5000 iterations: 1.2e-4/4.2e-5/3.1e-5/2.9e-6 and \
         0.39/0.32/0.31/0.22; initial coupling variances 0.1 or 10 instead of 1: 2.7e-4, 0.30 \
         and 4.3e-5, 0.18; RBF + linear experts without their own white term (the toy's \
         kernel; then σ_r² is the only dynamics noise): 1.4e-5, 0.24. The asymmetry is therefore a property of the data and likelihood, \
         not of the parameterisation: the lower body (legs and root) predicts its own next \
         state almost without noise (σ²_ll ≈ 1e-5), the upper body does not and borrows from \
         the lower. None of the variants was adopted: with the RBF variance fixed the \
         roll-outs stop moving at 800 and 1000 iterations (the setting used here still walks \
         there), with the white variance fixed at 0.01 the roll-outs damp to a quarter to a \
         third of the training amplitude, with unit-variance parts they die out at once, and without the experts' white \
         term they damp to about half (σ_r² then has to be both the noise level and, through \
         eqn. 6, the expert weights). The fit does not converge in 600 iterations: the \
         objective falls from -32811 (600) to -33341 (5000) while the lower body's dynamics \
         noise σ²_ll falls from 7.6e-6 to 3.5e-7 and every roll-out stops moving (the GPDM \
         over-fit: the mean roll-outs leave the training region and grow without bound, so \
         the poses freeze at the observation GP's mean). Wang et al.'s balanced GPDM \
         (`cgpdm::DynamicsWeight::Balanced`, λ_r = D_r/q_r = 10 and 8.7 here) makes this worse \
         and is not used: after 600/1500/3000 iterations σ²_ll is 5.4e-7/5.7e-8/2.2e-8, the \
         couplings upper→lower 4.8e-6/5.1e-7/2.0e-7 and lower→upper 3.7/6.4/8.2, and the lower \
         body of every roll-out a)-f) stops moving already at 600 iterations. \
         The treadmill couplings (next section) behave the same way: \
         9.5e-6, 7.7 as used; 9.5e-6, 8.2 with the RBF variance fixed; 1.3e-5, 9.1 without \
         the hyperprior. That the weight/amplitude direction is exactly flat in the likelihood \
         is checked in `xtask/tests/coupling_identifiability.rs`. The toy couplings (Fig. 3) move by at most a factor 3 under the same amplitude \
         fixing or without the hyperprior (row a off-diagonal stays below 1.5e-4, row b keeps \
         the strong E↔F pair, F→E 330-690, E→F 3.5-6.5).",
    );
    rep.image("walking coupling", "walking_coupling.png");
    rep.image("walking latents", "walking_latents.png");
    rep.paragraph(&format!(
        "Generated motions ({GENERATED_FRAMES} frames = {:.0} s each, mean-prediction \
         roll-outs; coupling changed after learning without re-training; \"out of phase\": the \
         upper body starts from frame {SHIFT} of training sequence 1, the lower body from frame \
         0). BVH files with the skeleton of trial 01 (open in Blender: File → Import → Motion \
         Capture (.bvh)):",
        GENERATED_FRAMES as f64 * ds.frame_time
    ));
    let rows: Vec<Vec<String>> = motions
        .iter()
        .map(|g| {
            vec![
                format!("{})", g.key),
                g.title.clone(),
                format!("`{}`", g.file),
                format!(
                    "upper→lower {}, lower→upper {}",
                    format_number(g.relative[upper][lower]),
                    format_number(g.relative[lower][upper])
                ),
            ]
        })
        .collect();
    rep.table(
        &["panel", "setting", "file", "relative couplings used"],
        &rows,
    );
    Ok(Walking {
        report: rep,
        data: ds,
        learned,
        upper,
        lower,
        skeleton,
        motions,
    })
}

/// Amplitude (last-quarter s.d. over training s.d.) below which the sync report says a
/// roll-out's part has died out.
const FADED: f64 = 0.5;

/// Population standard deviation of `x` (0 for an empty slice).
fn sd(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// Phase planes of both parts and the learned phase relation Δ*.
fn planes(w: &Walking) -> Result<(PhasePlane, PhasePlane, f64), String> {
    let xu = w.learned.model.parts()[w.upper].latents();
    let xl = w.learned.model.parts()[w.lower].latents();
    let pu = PhasePlane::from_training(xu).map_err(|e| format!("upper: {e}"))?;
    let pl = PhasePlane::from_training(xl).map_err(|e| format!("lower: {e}"))?;
    let rel = sync::learned_relation(&pu, &pl, xu, xl);
    Ok((pu, pl, rel))
}

/// The model column (index into the part's columns) of joint `joint` with the largest
/// training variance, and its name.
fn angle_column(w: &Walking, part: usize, joint: &str) -> Result<(usize, String), String> {
    let stds = w.data.stds();
    w.data.part_columns[part]
        .iter()
        .enumerate()
        .filter(|(_, j)| joint_of_column(&w.data.names[**j]) == joint)
        .max_by(|a, b| stds[*a.1].total_cmp(&stds[*b.1]))
        .map(|(k, &j)| (k, w.data.names[j].clone()))
        .ok_or_else(|| format!("no modelled column of joint {joint}"))
}

/// Phases of one joint-angle column over the training sequences (each sequence on its own).
fn training_signal_phases(w: &Walking, column: &str, sp: &sync::SignalPhase) -> Vec<f64> {
    let j = w.data.names.iter().position(|n| n == column).unwrap_or(0);
    let mut out = Vec::new();
    let mut start = 0;
    for &len in &w.data.lengths {
        let x: Vec<f64> = (start..start + len).map(|i| w.data.y[(i, j)]).collect();
        out.extend(sp.phases(&x));
        start += len;
    }
    out
}

/// Measures the synchronisation of every motion (figure for b, c, f), from a joint angle of
/// each part and, for comparison, from the latent trajectories.
pub fn sync(w: &Walking, out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let (pu, pl, rel) = planes(w)?;
    // One gait cycle: the period of the lower body's latent phase over training sequence 1.
    let xl = w.learned.model.parts()[w.lower].latents();
    let cycle = sync::period(&pl.phases(xl.subrows(0, w.data.lengths[0])));
    if !(cycle.is_finite() && cycle > 2.0) {
        return Err(format!(
            "no gait period in the lower-body latents ({cycle})"
        ));
    }
    let window = cycle.round() as usize;
    let (ku, col_u) = angle_column(w, w.upper, "LeftArm")?;
    let (kl, col_l) = angle_column(w, w.lower, "LeftUpLeg")?;
    let train = |c: &str| -> Result<Vec<f64>, String> {
        let j = w.data.names.iter().position(|n| n == c).ok_or("column")?;
        Ok((0..w.data.frames()).map(|i| w.data.y[(i, j)]).collect())
    };
    let spu =
        sync::SignalPhase::from_training(&train(&col_u)?, cycle).map_err(|e| e.to_string())?;
    let spl =
        sync::SignalPhase::from_training(&train(&col_l)?, cycle).map_err(|e| e.to_string())?;
    let rel_angle = sync::circular_mean(&sync::phase_difference(
        &training_signal_phases(w, &col_u, &spu),
        &training_signal_phases(w, &col_l, &spl),
    ));
    struct Row<'a> {
        g: &'a Generated,
        angle: SyncResult,
        latent: SyncResult,
        /// S.d. of the upper and lower joint angle over the last quarter of the roll-out over
        /// their training s.d. (near 1: still walking; near 0: the motion has died out).
        amplitude: [f64; 2],
    }
    let sd_u = sd(&train(&col_u)?);
    let sd_l = sd(&train(&col_l)?);
    let results: Vec<Row<'_>> = timer.step("phase analysis", || {
        w.motions
            .iter()
            .map(|g| {
                let obs = |p: usize, k: usize| -> Vec<f64> {
                    let o = &g.rollout.observations[p];
                    (0..o.nrows()).map(|t| o[(t, k)]).collect()
                };
                let angle = sync::analyse_phases(
                    &spu.phases(&obs(w.upper, ku)),
                    &spl.phases(&obs(w.lower, kl)),
                    rel_angle,
                    window,
                );
                let latent = sync::analyse(
                    &pu,
                    &pl,
                    g.rollout.latents[w.upper].as_ref(),
                    g.rollout.latents[w.lower].as_ref(),
                    rel,
                    window,
                );
                let last = |p: usize, k: usize| {
                    let o = obs(p, k);
                    sd(&o[3 * o.len() / 4..])
                };
                Row {
                    g,
                    angle,
                    latent,
                    amplitude: [last(w.upper, ku) / sd_u, last(w.lower, kl) / sd_l],
                }
            })
            .collect()
    });
    let deg = |v: f64| v * 180.0 / PI;
    let tol = deg(TOLERANCE_FRACTION * PI);
    let curve = |keys: &[&str], latent: bool| -> Vec<Series> {
        results
            .iter()
            .filter(|r| keys.contains(&r.g.key))
            .enumerate()
            .map(|(k, r)| {
                let e = if latent {
                    &r.latent.error
                } else {
                    &r.angle.error
                };
                Series::indexed(
                    format!("{}) {}", r.g.key, r.g.title),
                    e.iter().map(|e| deg(*e)).collect(),
                    PALETTE[k % PALETTE.len()],
                )
            })
            .collect()
    };
    let panel = |title: String, series: Vec<Series>| {
        Panel::Lines(LinePlot {
            title,
            x_label: "frame (30 fps)".into(),
            y_label: "cycle-mean phase error (degrees)".into(),
            series,
            hlines: vec![-tol, tol],
            vlines: Vec::new(),
        })
    };
    let fig = Figure {
        title: format!(
            "Upper vs lower body: cycle-mean phase error ({window}-frame window, ±{tol:.0}°)"
        ),
        columns: 1,
        panel_size: (900, 340),
        panels: vec![
            panel(
                format!("b), c), f): started {SHIFT} frames out of phase; from {col_u} vs {col_l}"),
                curve(&["b", "c", "f"], false),
            ),
            panel(
                format!("a), d), e): started in phase; from {col_u} vs {col_l}"),
                curve(&["a", "d", "e"], false),
            ),
            panel(
                "b), c), f) from the latent phase planes".to_string(),
                curve(&["b", "c", "f"], true),
            ),
        ],
    };
    timer.step("draw sync_phase", || fig.save(&out.join("sync_phase")))?;
    let mut names = vec!["frame".to_string()];
    let mut cols: Vec<Vec<f64>> = vec![(0..GENERATED_FRAMES).map(|t| t as f64).collect()];
    for r in &results {
        for (what, res) in [("angle", &r.angle), ("latent", &r.latent)] {
            names.push(format!("{}_{what}_phase_error_rad", r.g.key));
            cols.push(res.raw_error.clone());
            names.push(format!("{}_{what}_cycle_mean_phase_error_rad", r.g.key));
            cols.push(res.error.clone());
        }
    }
    let nr: Vec<&str> = names.iter().map(String::as_str).collect();
    let cr: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    Table::from_columns(&nr, &cr).write(&out.join("sync_phase_error.csv"))?;
    let mut t = Table::new(&[
        "motion",
        "setting",
        "initial_error_deg",
        "frames_to_sync",
        "seconds_to_sync",
        "final_mean_abs_error_deg",
        "latent_frames_to_sync",
        "latent_final_mean_abs_error_deg",
        "amplitude_upper",
        "amplitude_lower",
    ]);
    let mut rows = Vec::new();
    let frames = |r: &SyncResult| {
        r.frames_to_sync
            .map_or("never".to_string(), |f| f.to_string())
    };
    for r in &results {
        let e0 = r
            .angle
            .raw_error
            .iter()
            .copied()
            .find(|e| e.is_finite())
            .unwrap_or(f64::NAN);
        let secs = r.angle.frames_to_sync.map_or("never".to_string(), |f| {
            format!("{:.2}", f as f64 * w.data.frame_time)
        });
        t.row(&[
            r.g.key.to_string(),
            r.g.title.clone(),
            format!("{:.2}", deg(e0)),
            frames(&r.angle),
            secs.clone(),
            format!("{:.2}", deg(r.angle.final_error)),
            frames(&r.latent),
            format!("{:.2}", deg(r.latent.final_error)),
            format!("{:.3}", r.amplitude[0]),
            format!("{:.3}", r.amplitude[1]),
        ]);
        rows.push(vec![
            format!("{})", r.g.key),
            r.g.title.clone(),
            format!("{:.0}°", deg(e0)),
            format!("**{}**", frames(&r.angle)),
            secs,
            format!("{:.1}°", deg(r.angle.final_error)),
            format!("{} ({:.0}°)", frames(&r.latent), deg(r.latent.final_error)),
            format!("{:.2} / {:.2}", r.amplitude[0], r.amplitude[1]),
        ]);
    }
    t.write(&out.join("sync_frames.csv"))?;

    let mut rep = Report::new();
    rep.heading(2, "Synchronisation, measured");
    rep.paragraph(&format!(
        "**Primary measure: one joint angle per part** — upper body `{col_u}`, lower body \
         `{col_l}` (the exponential-map component of the left shoulder and the left hip with \
         the largest training variance: arm swing and hip flexion). The phase of a signal x(t) \
         is the angle of (x − μ, −ẋ/ω) (μ, amplitude from the training data, ω = 2π/period, ẋ \
         by central differences), unwrapped. The learned phase relation Δ* is the circular \
         mean of φ_upper − φ_lower over the training frames ({:.1}°). The phase error of a \
         roll-out is e(t) = wrap(φ_upper(t) − φ_lower(t) − Δ*). Because a joint angle is not a \
         pure sinusoid, e(t) ripples within each step even at the learned relation, so the \
         criterion uses the **cycle-mean error** ē(t), the circular mean of e over a centred \
         window of one gait cycle ({window} frames: the lower body's latent period in training \
         sequence 1, {cycle:.1} frames = {:.2} s). A motion counts as synchronised from the \
         first frame after which |ē| stays within 10% of the largest possible error (π, i.e. \
         ±{tol:.0}°) to the end of the {GENERATED_FRAMES}-frame roll-out; \"never\" if the \
         last frame is outside. Frame 0 is the first frame of the roll-out (30 fps); the \
         centred window resolves the moment of synchronisation to about ±{} frames. e(0) is the \
         raw error of the first frame. \"Amplitude\": s.d. of each angle over the last quarter \
         of the roll-out divided by its training s.d. (near 1: still walking; near 0: the \
         motion has died out, and its phase is then meaningless).",
        deg(rel_angle),
        cycle * w.data.frame_time,
        window / 2
    ));
    rep.paragraph(&format!(
        "Secondary measure, from the **latent trajectories**: each part's phase plane is \
         spanned by the first two principal components of its training latents ({:.0}% (upper) \
         and {:.0}% (lower) of the latent variance), phase = angle in that plane, Δ* = {:.1}°, \
         same cycle mean and criterion (last column).",
        100.0 * pu.explained,
        100.0 * pl.explained,
        deg(rel)
    ));
    rep.image("synchronisation", "sync_phase.png");
    rep.table(
        &[
            "panel",
            "setting",
            "e(0)",
            "frames to sync (joint angles)",
            "seconds",
            "mean |ē|, last quarter",
            "latents: frames (mean |ē|, last quarter)",
            "amplitude upper / lower",
        ],
        &rows,
    );
    let faded: Vec<String> = results
        .iter()
        .filter_map(|r| {
            let parts: Vec<&str> = [("upper", r.amplitude[0]), ("lower", r.amplitude[1])]
                .iter()
                .filter(|(_, a)| a.is_nan() || *a < FADED)
                .map(|(n, _)| *n)
                .collect();
            (!parts.is_empty()).then(|| {
                format!(
                    "{}) ({} body {})",
                    r.g.key,
                    parts.join(" and "),
                    if parts.len() > 1 {
                        "amplitudes"
                    } else {
                        "amplitude"
                    }
                )
            })
        })
        .collect();
    if !faded.is_empty() {
        rep.paragraph(&format!(
            "Roll-outs whose motion has largely died out by the last quarter (amplitude below \
             {FADED}): {}. There a \"never\" means the part no longer walks, not that it walks \
             out of phase.",
            faded.join(", ")
        ));
    }
    rep.paragraph(
        "Paper: \"In panels b) & c), the upper and lower body were started with a phase-shift \
         of 20 frames, and coupled strongly (b) or weakly (c) … The difference in \
         synchronization speed is clearly visible. … panel f) demonstrates that the body parts \
         will not synchronize when completely decoupled.\" The table turns this into numbers \
         (`sync_frames.csv`; raw and cycle-mean curves of both measures in \
         `sync_phase_error.csv`).",
    );
    Ok(rep)
}

/// Part index (0 upper, 1 lower, as in `PartSplit::cmu`) of every joint, for the bone colour.
pub(super) fn joint_parts(skeleton: &Skeleton) -> Vec<usize> {
    let split = PartSplit::cmu();
    skeleton
        .joints
        .iter()
        .map(|j| split.part_of(&j.name).unwrap_or(1))
        .collect()
}

/// World positions of every joint in every frame of a BVH.
pub fn stick_frames(bvh: &Bvh) -> Vec<Vec<[f64; 3]>> {
    let mut pose = Pose::default();
    (0..bvh.frames())
        .map(|f| {
            bvh.pose(f, &mut pose);
            pose.positions.clone()
        })
        .collect()
}

/// Writes `motions.html`, playing a)–f) side by side, and checks it in headless Chromium when
/// one is installed.
pub fn page(w: &Walking, out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let parents: Vec<Option<usize>> = w.skeleton.joints.iter().map(|j| j.parent).collect();
    let part = joint_parts(&w.skeleton);
    let page = StickPage {
        title: "CGPDM walking: the six motions of the supplemental movie".into(),
        description: format!(
            "Generated by cargo xtask paper from a two-part CGPDM learned on CMU subject 35 \
             walking (upper body red, lower body blue). a) as learned; b) upper and lower body \
             started {SHIFT} frames out of phase, strong coupling; c) the same, weak coupling; \
             d) lower body drives the upper; e) upper body drives the lower; f) fully \
             decoupled, started out of phase."
        ),
        fps: 1.0 / w.data.frame_time,
        part_names: vec!["upper".into(), "lower".into()],
        motions: w
            .motions
            .iter()
            .map(|g| StickMotion {
                name: g.key.to_string(),
                title: g.title.clone(),
                parents: parents.clone(),
                part: part.clone(),
                frames: stick_frames(&g.bvh),
            })
            .collect(),
    };
    let path = out.join("motions.html");
    timer.step("write motions.html", || page.write(&path))?;
    let check = timer.step("headless Chromium check", || {
        crate::page::check_in_chromium(&path)
    });
    let mut rep = Report::new();
    rep.heading(2, "The six motions, side by side");
    rep.paragraph(&format!(
        "`motions.html`: one self-contained page (no network, no external script; {} kB) that \
         plays a)–f) as stick figures with play/pause and a frame slider — the supplemental \
         movie, reproduced. Check in headless Chromium: {}.",
        std::fs::metadata(&path)
            .map(|m| m.len() / 1024)
            .unwrap_or(0),
        match &check {
            Ok(s) => s.clone(),
            Err(e) => format!("not run ({e})"),
        }
    ));
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trials_load_without_their_rest_pose_and_split_into_two_parts() {
        let (ds, skeleton, _) = load().unwrap();
        // 359 and 407 frames at 120 fps, frame 0 dropped, every 4th kept.
        assert_eq!(
            ds.lengths,
            vec![358_usize.div_ceil(4), 406_usize.div_ceil(4)]
        );
        assert_eq!(ds.y.nrows(), ds.lengths.iter().sum::<usize>());
        assert_eq!(ds.part_names, vec!["upper", "lower"]);
        assert!((ds.frame_time - 4.0 / 120.0).abs() < 1e-6);
        let joint = |j: usize| joint_of_column(&ds.names[j]).to_string();
        assert!(ds.part_columns[0].iter().all(|&j| joint(j) != "Hips"));
        assert!(ds.part_columns[1].iter().any(|&j| joint(j) == "LeftUpLeg"));
        assert!(ds.part_columns[0].iter().any(|&j| joint(j) == "LeftArm"));
        // Nothing from the left-out joints is modelled, and no column is in both parts.
        for cols in &ds.part_columns {
            assert!(
                cols.iter()
                    .all(|&j| !LEFT_OUT_JOINTS.contains(&joint(j).as_str()))
            );
        }
        assert!(
            ds.part_columns[0]
                .iter()
                .all(|j| !ds.part_columns[1].contains(j))
        );
        // No two training frames are identical in either part (the rest pose was the only
        // repeated frame, and a repeated frame makes the white-noise kernel singular).
        for cols in &ds.part_columns {
            for a in 0..ds.y.nrows() {
                for b in a + 1..ds.y.nrows() {
                    assert!(
                        cols.iter().any(|&j| ds.y[(a, j)] != ds.y[(b, j)]),
                        "frames {a} and {b}"
                    );
                }
            }
        }
        assert_eq!(skeleton.joints[0].name, "Hips");
    }

    #[test]
    fn a_roll_out_of_the_training_data_converts_back_to_the_recording() {
        let (ds, skeleton, start) = load().unwrap();
        let n = ds.lengths[0];
        // A "roll-out" that is the first training sequence itself.
        let rollout = Rollout {
            latents: vec![Mat::zeros(n, 3), Mat::zeros(n, 3)],
            observations: ds
                .part_columns
                .iter()
                .map(|cols| Mat::from_fn(n, cols.len(), |t, k| ds.y[(t, cols[k])]))
                .collect(),
        };
        let model =
            Cgpdm::with_sequences(ds.y.as_ref(), &ds.lengths, mocap::config(&ds, 3)).unwrap();
        let md = to_motion(&ds, &model, &rollout, start).unwrap();
        let means = ds.means();
        let modelled: Vec<usize> = ds.part_columns.concat();
        for t in 0..n {
            for (j, (name, mean)) in ds.names.iter().zip(&means).enumerate() {
                let want = if modelled.contains(&j) {
                    ds.y[(t, j)]
                } else {
                    *mean
                };
                assert_eq!(md.row(t)[j], want, "frame {t} column {name}");
            }
        }
        let bvh = md.to_bvh(&skeleton, &start).unwrap();
        assert_eq!(bvh.frames(), n);
        // The written text reads back to the same number of frames and channels.
        let text = bvh.to_bvh_string(&WriteOptions { decimals: Some(4) });
        let back = io_mocap::bvh::read_bvh(text.as_bytes()).unwrap();
        assert_eq!((back.frames(), back.channels()), (n, bvh.channels()));
    }
}
