//! The treadmill experiment: the walking pipeline on a C3D file's Plug-in Gait angle outputs
//! (pelvis and legs against spine and thorax).

use std::path::Path;

use faer::Mat;
use io_mocap::c3d::angles::plug_in_gait_expmaps;
use io_mocap::c3d::read_c3d_file;
use io_mocap::parts::PartSplit;

use super::data_file;
use super::mocap::{self, Dataset};
use crate::csv::matrix_table;
use crate::plot::Figure;
use crate::report::{Report, labelled_matrix_rows};
use crate::timer::Stages;

/// The recording (Vicon Nexus, 100 Hz).
pub const FILE: &str = "gaitalytics_treadmill_walk_events.c3d";
/// Plug-in Gait outputs used. The pelvis, spine and thorax angles of the right side mirror the
/// left ones, so only the left ones are used; hips, knees and ankles of both sides.
pub const LABELS: [&str; 9] = [
    "LPelvisAngles",
    "LHipAngles",
    "RHipAngles",
    "LKneeAngles",
    "RKneeAngles",
    "LAnkleAngles",
    "RAnkleAngles",
    "LSpineAngles",
    "LThoraxAngles",
];
/// Keep every 4th frame: 100 Hz → 25 Hz.
pub const DOWNSAMPLE: usize = 4;
/// At most this many (down-sampled) frames are learned.
pub const MAX_FRAMES: usize = 200;
/// Iteration cap (the fit stops earlier by the library's default convergence rule).
pub const ITERATIONS: usize = cgpdm::DEFAULT_MAX_ITERATIONS;
/// Latent dimension per part.
pub const LATENT_DIM: usize = 3;

/// The longest run of frames where every one of `present` is true: (start, length).
pub fn longest_complete_run(present: &[bool]) -> (usize, usize) {
    let (mut best, mut start) = ((0, 0), None);
    for (t, &p) in present.iter().chain(std::iter::once(&false)).enumerate() {
        match (p, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                if t - s > best.1 {
                    best = (s, t - s);
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

/// Reads the angles, keeps the longest complete run, down-samples and splits into parts.
pub fn load() -> Result<(Dataset, usize, usize), String> {
    load_at(DOWNSAMPLE, MAX_FRAMES)
}

/// [`load`] keeping every `downsample`-th frame of the longest complete run, at most
/// `max_frames` of them (`load_at(1, usize::MAX)`: the whole run at the recording's own rate).
pub fn load_at(downsample: usize, max_frames: usize) -> Result<(Dataset, usize, usize), String> {
    let path = data_file(FILE);
    let c3d = read_c3d_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let rate = c3d.header.frame_rate as f64;
    let all = plug_in_gait_expmaps(&c3d).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut joints = Vec::new();
    for label in LABELS {
        let stem = label.strip_suffix("Angles").unwrap_or(label);
        let j = all
            .iter()
            .find(|j| j.joint == stem)
            .ok_or_else(|| format!("{FILE}: no Plug-in Gait output {label}"))?;
        joints.push(j);
    }
    let n_all = joints[0].expmaps.len();
    let present: Vec<bool> = (0..n_all)
        .map(|t| joints.iter().all(|j| j.expmaps[t].is_some()))
        .collect();
    let (start, len) = longest_complete_run(&present);
    let frames: Vec<usize> = (start..start + len)
        .step_by(downsample.max(1))
        .take(max_frames)
        .collect();
    if frames.len() < 10 {
        return Err(format!("{FILE}: only {} complete frames", frames.len()));
    }
    let mut names = Vec::new();
    for j in &joints {
        for c in ["ex", "ey", "ez"] {
            names.push(format!("{}.{c}", j.joint));
        }
    }
    let y = Mat::from_fn(frames.len(), names.len(), |i, c| {
        joints[c / 3].expmaps[frames[i]].map_or(0.0, |e| e[c % 3])
    });
    let parts = PartSplit::vicon()
        .assign(&names)
        .map_err(|e| format!("splitting the body: {e}"))?;
    let mut ds = Dataset {
        names,
        y,
        lengths: vec![frames.len()],
        frame_time: downsample.max(1) as f64 / rate,
        part_names: parts.names,
        part_columns: parts.columns,
        excluded: Vec::new(),
    };
    ds.drop_constant_columns(1e-6)?;
    Ok((ds, start, n_all))
}

/// Fits the treadmill model and writes its coupling matrix and latent plot.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let (ds, start, n_all) = timer.step("read C3D and Plug-in Gait angles", load)?;
    let learned = timer.step(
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
    matrix_table("from\\to", &ds.part_names, &relative.concat())
        .write(&out.join("treadmill_coupling.csv"))?;
    let mut panels = vec![mocap::coupling_panel(
        "σ²_rr / σ²_mr",
        &ds.part_names,
        &relative,
    )];
    panels.push(crate::plot::Panel::Empty);
    panels.push(crate::plot::Panel::Empty);
    for (m, name) in ds.part_names.iter().enumerate() {
        panels.extend(mocap::latent_panels(
            name,
            learned.model.parts()[m].latents(),
            &ds.lengths,
            &[],
        ));
    }
    let fig = Figure {
        title: "Treadmill C3D (Plug-in Gait angles): coupling and learned latents".into(),
        columns: 3,
        panel_size: (380, 300),
        panels,
    };
    timer.step("draw treadmill", || fig.save(&out.join("treadmill")))?;

    let mut rep = Report::new();
    rep.heading(2, "Treadmill: the same pipeline on a C3D recording");
    let dims: Vec<String> = ds
        .part_names
        .iter()
        .zip(&ds.part_columns)
        .map(|(n, c)| {
            let joints: Vec<&str> = c
                .iter()
                .step_by(3)
                .map(|&j| ds.names[j].split('.').next().unwrap_or(""))
                .collect();
            format!("{n}: {} ({} columns)", joints.join(", "), c.len())
        })
        .collect();
    rep.paragraph(&format!(
        "Data: `data/{FILE}` (Vicon Nexus treadmill walking, {n_all} frames at {:.0} Hz). \
         Plug-in Gait angle outputs as exponential maps (io-mocap, stored Cardan angles, YXZ; \
         ankles YZX); the longest run of frames with every output present starts at frame \
         {start}; **down-sampled by {DOWNSAMPLE}** to {:.0} Hz, first {} frames used (one \
         sequence). Parts: {}. Right pelvis, spine and thorax outputs mirror the left ones and \
         are not used. Model and fit as for walking (3-D latents, order 2, fixed RBF + linear + \
         white dynamics, latent-scale and coupling priors, linear back-constraint, SCG to the default convergence rule, at most \
         {ITERATIONS} iterations): objective {:.1} → {:.1} ({} iterations, {}, {:.0} s).",
        1.0 / (ds.frame_time / DOWNSAMPLE as f64),
        1.0 / ds.frame_time,
        ds.frames(),
        dims.join("; "),
        learned.report.initial_value,
        learned.report.final_value,
        learned.report.optim.iterations,
        learned.report.stop_description(),
        learned.seconds
    ));
    let mut header = vec!["from \\ to".to_string()];
    header.extend(ds.part_names.iter().cloned());
    rep.paragraph("Learned relative coupling σ²_rr/σ²_mr (`treadmill_coupling.csv`):");
    rep.table(&header, &labelled_matrix_rows(&relative, &ds.part_names));
    mocap::seed_spread_section(&mut rep, &seed_rows, &spread);
    rep.image("treadmill", "treadmill.png");
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_complete_run_is_found_also_at_the_end() {
        let p = [true, false, true, true, true, false, true, true];
        assert_eq!(longest_complete_run(&p), (2, 3));
        let p = [false, true, true, false, true, true, true];
        assert_eq!(longest_complete_run(&p), (4, 3));
        assert_eq!(longest_complete_run(&[false, false]), (0, 0));
    }
}
