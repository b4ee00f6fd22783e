//! Marker trajectories as training data: the common C3D file holds only markers (Vicon,
//! Qualisys, OpenSim sample data), no model outputs.
//!
//! [`marker_data`] turns the markers of a file into a [`MotionData`] with the same root
//! vocabulary as BVH data ([`crate::motion`]):
//! - **Root.** With pelvis markers (left and right anterior iliac spines — `LASI`/`RASI`,
//!   `L.ASIS`, `LIAS`… — and the posterior ones `LPSI`/`RPSI` or a sacrum marker `SACR`) the
//!   root is the pelvis frame: origin at the mid-point of the anterior spines, *left* along
//!   `LASI − RASI`, *forward* from the posterior mid-point to the origin made orthogonal to
//!   left, *up* = forward × left; laid out with forward and left on the two
//!   [`horizontal_axes`] of the lab's up axis and up on it. Its columns are `PELVIS.p{up}`
//!   (height), `PELVIS.v…` (velocity in the heading frame), `PELVIS.vyaw` (heading rate) and
//!   `PELVIS.ex/ey/ez` (orientation without heading), exactly as a BVH root. Without pelvis
//!   markers the root is the centroid of all markers, with lab axes: `CENTROID.p{up}` and
//!   its two lab velocities.
//! - **Markers.** `MARKER.x/.y/.z`: the marker's position in the root frame.
//! - **Gaps.** A gap of at most `max_gap_s` seconds between present samples is filled by
//!   cubic Hermite interpolation (tangents by finite differences from the samples on either
//!   side, linear where a side has one sample only) or linearly ([`GapFill`]). What stays
//!   missing (longer gaps, gaps at the ends) is handled by [`LongGaps`]: by default markers are
//!   left out, those missing most first, until the longest run of frames where every kept
//!   marker is present covers `min_kept` of the recording, and the data is trimmed to that run.
//!   Every fill, left-out marker and trim is reported ([`MarkerNote`]).
//!
//! Which points are markers: every labelled point except model outputs (labels listed in
//! POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS, REACTIONS, labels ending in `Angles`,
//! `Force`, `Moment`, `Power`, centre-of-mass points, and Plug-in Gait segment-frame points
//! such as `PELO`, `LFEA`), and points never present.
//!
//! [`MarkerData::to_lab`] is the inverse (generated data back to lab positions) and
//! [`markers_c3d`] a C3D recording of marker positions for [`write_c3d`](super::write_c3d).

use super::data::{Analog, PointSample};
use super::error::{C3dError, Result};
use super::header::Header;
use super::params::{ParamData, Parameter, Parameters};
use super::processor::Processor;
use super::{C3d, Points, Storage};
use crate::motion::root::{RootTrack, integrate, split_heading, to_velocities, wrap};
use crate::motion::{MotionData, RootStart, horizontal_axes};
use crate::parts::{ItemSplit, marker_split};
use crate::rotation::{
    Axis, Mat3, axis_rotation, expmap_to_matrix, mat3_apply, mat3_mul, mat3_transpose,
    matrix_to_expmap,
};

/// How gaps up to the stated length are filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GapFill {
    /// Cubic Hermite (default).
    #[default]
    Cubic,
    /// Straight line.
    Linear,
}

/// What happens to samples still missing after filling.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LongGaps {
    /// Leave out markers (missing most first) until the longest complete run covers
    /// `min_kept` of the frames, then trim to that run (default).
    #[default]
    Auto,
    /// Keep every marker; trim to the longest run where all are present.
    Trim,
    /// Leave out every marker still missing somewhere; no trimming.
    LeaveOut,
}

/// Options of [`marker_data`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerOptions {
    /// The lab's vertical axis (default Z, as Vicon and Qualisys write).
    pub up: Axis,
    /// Longest gap filled, in seconds (default 0.1 s).
    pub max_gap_s: f64,
    /// How gaps are filled.
    pub fill: GapFill,
    /// What happens to longer gaps.
    pub long_gaps: LongGaps,
    /// Fraction of the frames the kept run must cover under [`LongGaps::Auto`] (default 0.5).
    pub min_kept: f64,
}

impl Default for MarkerOptions {
    fn default() -> Self {
        MarkerOptions {
            up: Axis::Z,
            max_gap_s: 0.1,
            fill: GapFill::Cubic,
            long_gaps: LongGaps::Auto,
            min_kept: 0.5,
        }
    }
}

/// What [`marker_data`] did to the trajectories.
#[derive(Clone, Debug, PartialEq)]
pub enum MarkerNote {
    /// `gaps` gaps of `frames` frames in all were interpolated.
    Filled {
        /// Marker label.
        marker: String,
        /// Number of gaps filled.
        gaps: usize,
        /// Frames filled.
        frames: usize,
    },
    /// The marker was left out: `missing` frames stayed missing after filling.
    LeftOut {
        /// Marker label.
        marker: String,
        /// Frames missing.
        missing: usize,
    },
    /// Only frames `first..=last` (of the file's `of`) were kept: the longest run where every
    /// kept marker is present.
    Trimmed {
        /// First kept frame.
        first: usize,
        /// Last kept frame.
        last: usize,
        /// Frames in the file.
        of: usize,
    },
    /// No pelvis markers: the root is the centroid of the markers.
    CentroidRoot,
}

impl std::fmt::Display for MarkerNote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MarkerNote::Filled {
                marker,
                gaps,
                frames,
            } => {
                write!(
                    f,
                    "marker {marker}: {gaps} gap(s), {frames} frame(s) interpolated"
                )
            }
            MarkerNote::LeftOut { marker, missing } => {
                write!(
                    f,
                    "marker {marker} left out: missing in {missing} frame(s) after filling"
                )
            }
            MarkerNote::Trimmed { first, last, of } => write!(
                f,
                "kept frames {first}–{last} of {of}: the longest run where every kept marker is present"
            ),
            MarkerNote::CentroidRoot => write!(
                f,
                "no pelvis markers (LASI/RASI with LPSI/RPSI or SACR): root = centroid of the markers"
            ),
        }
    }
}

/// The root of marker data.
#[derive(Clone, Debug, PartialEq)]
pub enum MarkerRoot {
    /// The pelvis frame from these markers: left and right anterior, and the posterior ones.
    Pelvis {
        /// Left anterior iliac spine.
        left: String,
        /// Right anterior iliac spine.
        right: String,
        /// Posterior markers (two PSIS or one sacrum).
        back: Vec<String>,
    },
    /// The centroid of the markers, lab axes.
    Centroid,
}

impl MarkerRoot {
    /// Root name in column names (`PELVIS` or `CENTROID`).
    pub fn name(&self) -> &'static str {
        match self {
            MarkerRoot::Pelvis { .. } => "PELVIS",
            MarkerRoot::Centroid => "CENTROID",
        }
    }
}

/// Markers as training data.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerData {
    /// Root columns then `MARKER.x/y/z` per kept marker.
    pub data: MotionData,
    /// Kept markers, in file order.
    pub markers: Vec<String>,
    /// The root.
    pub root: MarkerRoot,
    /// What was filled, left out, trimmed.
    pub notes: Vec<MarkerNote>,
    /// First kept frame of the file (0-based).
    pub first_frame: usize,
}

fn key(label: &str) -> String {
    let name = label.rsplit_once(':').map_or(label, |(_, n)| n);
    name.chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_uppercase())
        .collect()
}

/// Plug-in Gait segment codes whose `O/A/L/P` points are model outputs.
const SEGMENT_CODES: [&str; 19] = [
    "PEL", "LFE", "RFE", "LTI", "RTI", "LFO", "RFO", "LTO", "RTO", "HED", "TRX", "LCL", "RCL",
    "LHU", "RHU", "LRA", "RRA", "LHN", "RHN",
];

/// The labels of a file's markers (see the [module docs](self)), with their point indices.
pub fn marker_labels(c3d: &C3d) -> Vec<(usize, String)> {
    let mut outputs: Vec<String> = Vec::new();
    for group in [
        "ANGLES",
        "FORCES",
        "MOMENTS",
        "POWERS",
        "SCALARS",
        "REACTIONS",
    ] {
        if let Some(p) = c3d.parameters.get("POINT", group) {
            outputs.extend(p.as_strings());
        }
    }
    let p = &c3d.points;
    p.labels
        .iter()
        .enumerate()
        .filter(|(i, l)| {
            let k = key(l);
            let model = outputs.iter().any(|o| o == *l)
                || ["Angles", "Force", "Moment", "Power", "Angle"]
                    .iter()
                    .any(|s| l.ends_with(s))
                || k.starts_with("CENTREOFMASS")
                || k.starts_with("CENTEROFMASS")
                || (k.len() == 4
                    && SEGMENT_CODES.contains(&&k[..3])
                    && matches!(k.as_bytes()[3], b'O' | b'A' | b'L' | b'P'));
            !l.is_empty() && !model && (0..p.n_frames).any(|f| p.get(f, *i).is_some())
        })
        .map(|(i, l)| (i, l.clone()))
        .collect()
}

type Track = Vec<Option<[f64; 3]>>;

/// Fills gaps of at most `max_gap` frames between present samples; returns (gaps, frames).
fn fill_gaps(track: &mut Track, max_gap: usize, fill: GapFill) -> (usize, usize) {
    let n = track.len();
    let (mut gaps, mut frames) = (0, 0);
    let mut t = 0;
    while t < n {
        if track[t].is_some() {
            t += 1;
            continue;
        }
        let a = t; // first missing
        while t < n && track[t].is_none() {
            t += 1;
        }
        let b = t; // first present after the gap (or n)
        let len = b - a;
        if a == 0 || b == n || len > max_gap {
            continue;
        }
        let (p0, p1) = (
            track[a - 1].unwrap_or_default(),
            track[b].unwrap_or_default(),
        );
        let h = (len + 1) as f64;
        // Tangents per frame from the neighbours outside the gap (one-sided where missing).
        let m0: [f64; 3] = match a.checked_sub(2).and_then(|k| track[k]) {
            Some(q) => std::array::from_fn(|k| p0[k] - q[k]),
            None => std::array::from_fn(|k| (p1[k] - p0[k]) / h),
        };
        let m1: [f64; 3] = match track.get(b + 1).copied().flatten() {
            Some(q) => std::array::from_fn(|k| q[k] - p1[k]),
            None => std::array::from_fn(|k| (p1[k] - p0[k]) / h),
        };
        for (i, slot) in track[a..b].iter_mut().enumerate() {
            let s = (i + 1) as f64 / h;
            let v: [f64; 3] = std::array::from_fn(|k| match fill {
                GapFill::Linear => p0[k] + s * (p1[k] - p0[k]),
                GapFill::Cubic => {
                    let (s2, s3) = (s * s, s * s * s);
                    (2.0 * s3 - 3.0 * s2 + 1.0) * p0[k]
                        + (s3 - 2.0 * s2 + s) * h * m0[k]
                        + (-2.0 * s3 + 3.0 * s2) * p1[k]
                        + (s3 - s2) * h * m1[k]
                }
            });
            *slot = Some(v);
        }
        gaps += 1;
        frames += len;
    }
    (gaps, frames)
}

/// The longest run of frames where every track is present: (first, end exclusive).
fn longest_complete(tracks: &[&Track], n: usize) -> (usize, usize) {
    let (mut best, mut start) = ((0, 0), 0);
    for t in 0..=n {
        let ok = t < n && tracks.iter().all(|tr| tr[t].is_some());
        if !ok {
            if t - start > best.1 - best.0 {
                best = (start, t);
            }
            start = t + 1;
        }
    }
    best
}

fn find(labels: &[String], keys: &[&str]) -> Option<usize> {
    labels.iter().position(|l| keys.contains(&key(l).as_str()))
}

/// The pelvis frame (columns forward, left, up in lab coordinates) and origin.
fn pelvis_frame(l: [f64; 3], r: [f64; 3], back: [f64; 3]) -> Option<(Mat3, [f64; 3])> {
    let o: [f64; 3] = std::array::from_fn(|k| (l[k] + r[k]) / 2.0);
    let frame = super::angles::frame_from_triple(o, l, {
        // a point ahead of the origin, away from the back markers
        std::array::from_fn(|k| 2.0 * o[k] - back[k])
    })?;
    // frame columns: e1 = left, e2 = forward (orthogonalised), e3 = left × forward = −up
    let col = |c: usize| [frame[0][c], frame[1][c], frame[2][c]];
    let (left, fwd) = (col(0), col(1));
    let up = [
        fwd[1] * left[2] - fwd[2] * left[1],
        fwd[2] * left[0] - fwd[0] * left[2],
        fwd[0] * left[1] - fwd[1] * left[0],
    ];
    Some(([fwd, left, up].map(|c| c), o))
}

/// Lays the pelvis axes (forward, left, up) out as a rotation whose identity means "facing
/// the first horizontal axis, upright" for the lab up axis.
fn pelvis_rotation(axes: [[f64; 3]; 3], up: Axis) -> Mat3 {
    let h = horizontal_axes(up);
    let mut cols = [[0.0; 3]; 3];
    cols[h[0].index()] = axes[0];
    cols[h[1].index()] = axes[1];
    cols[up.index()] = axes[2];
    std::array::from_fn(|r| std::array::from_fn(|c| cols[c][r]))
}

/// Markers of a C3D file as training data (see the [module docs](self)).
#[allow(clippy::needless_range_loop)] // frames index several tracks at once
pub fn marker_data(c3d: &C3d, opts: &MarkerOptions) -> Result<MarkerData> {
    let p = &c3d.points;
    let n = p.n_frames;
    let rate = p.rate as f64;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(C3dError::Invalid {
            what: "POINT:RATE".into(),
            offset: 0,
            reason: format!("{rate} Hz: marker data needs a positive frame rate"),
        });
    }
    let found = marker_labels(c3d);
    if found.is_empty() {
        return Err(C3dError::MissingLabel {
            kind: "marker (a labelled point that is not a model output)",
            label: "any".into(),
        });
    }
    let labels: Vec<String> = found.iter().map(|(_, l)| l.clone()).collect();
    let mut tracks: Vec<Track> = found
        .iter()
        .map(|&(i, _)| {
            (0..n)
                .map(|f| p.get(f, i).map(|s| s.xyz.map(f64::from)))
                .collect()
        })
        .collect();
    let mut notes = Vec::new();
    let max_gap = (opts.max_gap_s * rate).round().max(0.0) as usize;
    for (track, label) in tracks.iter_mut().zip(&labels) {
        let (gaps, frames) = fill_gaps(track, max_gap, opts.fill);
        if gaps > 0 {
            notes.push(MarkerNote::Filled {
                marker: label.clone(),
                gaps,
                frames,
            });
        }
    }
    // The pelvis markers (never left out: the root needs them).
    let l = find(&labels, &["LASI", "LASIS", "LIAS", "LEFTASI", "LEFTASIS"]);
    let r = find(&labels, &["RASI", "RASIS", "RIAS", "RIGHTASI", "RIGHTASIS"]);
    let back: Vec<usize> = match (
        find(&labels, &["LPSI", "LPSIS", "LIPS"]),
        find(&labels, &["RPSI", "RPSIS", "RIPS"]),
        find(&labels, &["SACR", "SACRUM", "SACRAL", "VSACRAL", "SACRUM"]),
    ) {
        (Some(a), Some(b), _) => vec![a, b],
        (_, _, Some(s)) => vec![s],
        _ => Vec::new(),
    };
    let pelvis: Option<(usize, usize, Vec<usize>)> = match (l, r) {
        (Some(l), Some(r)) if !back.is_empty() => Some((l, r, back)),
        _ => None,
    };
    let protected: Vec<usize> = pelvis.as_ref().map_or(Vec::new(), |(l, r, b)| {
        let mut v = vec![*l, *r];
        v.extend(b);
        v
    });
    // Long gaps: leave out and/or trim.
    let mut keep: Vec<bool> = vec![true; labels.len()];
    let missing = |t: &Track| t.iter().filter(|s| s.is_none()).count();
    match opts.long_gaps {
        LongGaps::LeaveOut => {
            for (k, t) in tracks.iter().enumerate() {
                if missing(t) > 0 && !protected.contains(&k) {
                    keep[k] = false;
                }
            }
        }
        LongGaps::Trim => {}
        LongGaps::Auto => loop {
            let kept: Vec<&Track> = tracks
                .iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(t, _)| t)
                .collect();
            let (a, b) = longest_complete(&kept, n);
            if (b - a) as f64 >= opts.min_kept * n as f64 {
                break;
            }
            let worst = (0..labels.len())
                .filter(|&k| keep[k] && !protected.contains(&k) && missing(&tracks[k]) > 0)
                .max_by_key(|&k| missing(&tracks[k]));
            match worst {
                Some(k) => keep[k] = false,
                None => break,
            }
        },
    }
    for k in 0..labels.len() {
        if !keep[k] {
            notes.push(MarkerNote::LeftOut {
                marker: labels[k].clone(),
                missing: missing(&tracks[k]),
            });
        }
    }
    let idx: Vec<usize> = (0..labels.len()).filter(|&k| keep[k]).collect();
    let kept: Vec<&Track> = idx.iter().map(|&k| &tracks[k]).collect();
    let (a, b) = longest_complete(&kept, n);
    if b <= a || idx.is_empty() {
        return Err(C3dError::Invalid {
            what: "marker trajectories".into(),
            offset: 0,
            reason: "no frame has every kept marker present".into(),
        });
    }
    if a > 0 || b < n {
        notes.push(MarkerNote::Trimmed {
            first: a,
            last: b - 1,
            of: n,
        });
    }
    let up = opts.up;
    // Root per frame: rotation (lab ← root) and origin.
    let (root, frames): (MarkerRoot, Vec<(Mat3, [f64; 3])>) = match &pelvis {
        Some((l, r, bk)) => {
            let mut fr = Vec::with_capacity(b - a);
            for t in a..b {
                let at = |k: usize| tracks[k][t].unwrap_or_default();
                let back: [f64; 3] = std::array::from_fn(|c| {
                    bk.iter().map(|&k| at(k)[c]).sum::<f64>() / bk.len() as f64
                });
                let (axes, o) =
                    pelvis_frame(at(*l), at(*r), back).ok_or_else(|| C3dError::Invalid {
                        what: "pelvis markers".into(),
                        offset: 0,
                        reason: format!("frame {t}: the pelvis markers are collinear"),
                    })?;
                fr.push((pelvis_rotation(axes, up), o));
            }
            (
                MarkerRoot::Pelvis {
                    left: labels[*l].clone(),
                    right: labels[*r].clone(),
                    back: bk.iter().map(|&k| labels[k].clone()).collect(),
                },
                fr,
            )
        }
        None => {
            notes.push(MarkerNote::CentroidRoot);
            let fr = (a..b)
                .map(|t| {
                    let o: [f64; 3] = std::array::from_fn(|c| {
                        idx.iter()
                            .map(|&k| tracks[k][t].unwrap_or_default()[c])
                            .sum::<f64>()
                            / idx.len() as f64
                    });
                    (crate::rotation::mat3_identity(), o)
                })
                .collect();
            (MarkerRoot::Centroid, fr)
        }
    };
    let rn = root.name();
    let h = horizontal_axes(up);
    let lower = |a: Axis| a.letter().to_ascii_lowercase();
    let pelvis_root = matches!(root, MarkerRoot::Pelvis { .. });
    let mut names = vec![
        format!("{rn}.p{}", lower(up)),
        format!("{rn}.v{}", lower(h[0])),
        format!("{rn}.v{}", lower(h[1])),
    ];
    if pelvis_root {
        names.extend([
            format!("{rn}.vyaw"),
            format!("{rn}.ex"),
            format!("{rn}.ey"),
            format!("{rn}.ez"),
        ]);
    }
    for &k in &idx {
        for c in ["x", "y", "z"] {
            names.push(format!("{}.{c}", labels[k]));
        }
    }
    let mut headings: Vec<f64> = Vec::with_capacity(frames.len());
    let mut swings = Vec::with_capacity(frames.len());
    for (rot, _) in &frames {
        let (psi, s) = if pelvis_root {
            split_heading(rot, up)
        } else {
            (0.0, *rot)
        };
        let psi = headings.last().map_or(psi, |&q| q + wrap(psi - q));
        headings.push(psi);
        swings.push(matrix_to_expmap(&s));
    }
    crate::rotation::unwrap_expmaps(&mut swings);
    let track = RootTrack {
        positions: frames.iter().map(|f| f.1).collect(),
        headings,
    };
    let vel = to_velocities(&track, up);
    let mut values = Vec::with_capacity(frames.len() * names.len());
    for (i, t) in (a..b).enumerate() {
        let (rot, o) = frames[i];
        values.push(o[up.index()]);
        values.extend_from_slice(&vel[i].0);
        if pelvis_root {
            values.push(vel[i].1);
            values.extend_from_slice(&swings[i]);
        }
        let rt = mat3_transpose(&rot);
        for &k in &idx {
            let x = tracks[k][t].unwrap_or_default();
            values.extend(mat3_apply(&rt, [x[0] - o[0], x[1] - o[1], x[2] - o[2]]));
        }
    }
    let start = RootStart {
        position: [
            track.positions[0][h[0].index()],
            track.positions[0][h[1].index()],
        ],
        heading: track.headings[0],
        up,
    };
    let data =
        MotionData::new(names, 1.0 / rate, values, start).map_err(|e| C3dError::Invalid {
            what: "marker data".into(),
            offset: 0,
            reason: e.to_string(),
        })?;
    Ok(MarkerData {
        data,
        markers: idx.iter().map(|&k| labels[k].clone()).collect(),
        root,
        notes,
        first_frame: a,
    })
}

impl MarkerData {
    /// Mean height of each kept marker relative to the highest pelvis marker (root frame up
    /// coordinate; relative to the centroid without pelvis markers).
    pub fn heights(&self) -> Vec<Option<f64>> {
        let up = self.data.start().up.index();
        let mean = |m: &str| {
            let c = self
                .data
                .column_index(&format!("{m}.{}", ["x", "y", "z"][up]))?;
            let col = self.data.column(c);
            Some(col.iter().sum::<f64>() / col.len().max(1) as f64)
        };
        let top = match &self.root {
            MarkerRoot::Pelvis { left, right, back } => {
                let mut v: Vec<f64> = [left, right]
                    .into_iter()
                    .chain(back)
                    .filter_map(|m| mean(m))
                    .collect();
                v.push(0.0);
                v.into_iter().fold(f64::NEG_INFINITY, f64::max)
            }
            MarkerRoot::Centroid => 0.0,
        };
        self.markers
            .iter()
            .map(|m| mean(m).map(|h| h - top))
            .collect()
    }

    /// The default upper/lower split of the markers ([`marker_split`]); the root columns go
    /// with the pelvis (lower body).
    pub fn split(&self) -> ItemSplit {
        let mut s = marker_split(&self.markers, &self.heights());
        s.items.insert(
            0,
            crate::parts::ItemPart {
                item: self.root.name().to_string(),
                part: crate::parts::LOWER,
                placement: crate::parts::Placement::Pelvis,
            },
        );
        s
    }

    /// Lab positions per frame of every kept marker for data with this layout (e.g.
    /// generated), starting the root trajectory at `start`: the inverse of [`marker_data`].
    pub fn to_lab(&self, data: &MotionData, start: &RootStart) -> Result<Vec<Vec<[f64; 3]>>> {
        let col = |name: String| {
            data.column_index(&name).ok_or(C3dError::MissingLabel {
                kind: "column",
                label: name,
            })
        };
        let rn = self.root.name();
        let up = start.up;
        let h = horizontal_axes(up);
        let lower = |a: Axis| a.letter().to_ascii_lowercase();
        let pelvis_root = matches!(self.root, MarkerRoot::Pelvis { .. });
        let c_h = col(format!("{rn}.p{}", lower(up)))?;
        let c_v = [
            col(format!("{rn}.v{}", lower(h[0])))?,
            col(format!("{rn}.v{}", lower(h[1])))?,
        ];
        let c_rot = if pelvis_root {
            Some([
                col(format!("{rn}.vyaw"))?,
                col(format!("{rn}.ex"))?,
                col(format!("{rn}.ey"))?,
                col(format!("{rn}.ez"))?,
            ])
        } else {
            None
        };
        let cm: Vec<[usize; 3]> = self
            .markers
            .iter()
            .map(|m| {
                Ok([
                    col(format!("{m}.x"))?,
                    col(format!("{m}.y"))?,
                    col(format!("{m}.z"))?,
                ])
            })
            .collect::<Result<_>>()?;
        let n = data.frames();
        let vel: Vec<([f64; 2], f64)> = (0..n)
            .map(|t| {
                let r = data.row(t);
                ([r[c_v[0]], r[c_v[1]]], c_rot.map_or(0.0, |c| r[c[0]]))
            })
            .collect();
        let heights: Vec<f64> = (0..n).map(|t| data.row(t)[c_h]).collect();
        let track = integrate(&vel, &heights, start.position, start.heading, up);
        Ok((0..n)
            .map(|t| {
                let r = data.row(t);
                let rot = match c_rot {
                    Some(c) => mat3_mul(
                        &axis_rotation(up, track.headings[t]),
                        &expmap_to_matrix([r[c[1]], r[c[2]], r[c[3]]]),
                    ),
                    None => crate::rotation::mat3_identity(),
                };
                let o = track.positions[t];
                cm.iter()
                    .map(|c| {
                        let d = mat3_apply(&rot, [r[c[0]], r[c[1]], r[c[2]]]);
                        [o[0] + d[0], o[1] + d[1], o[2] + d[2]]
                    })
                    .collect()
            })
            .collect())
    }
}

/// A C3D recording of marker positions (`frames[t][m]` for `labels[m]`, `None` = missing) at
/// `rate` Hz in `units` (e.g. `mm`), no analog channels: write it with
/// [`write_c3d`](super::write_c3d).
pub fn markers_c3d(
    labels: &[String],
    frames: &[Vec<Option<[f64; 3]>>],
    rate: f32,
    units: &str,
) -> Result<C3d> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(C3dError::Write(format!(
            "frame rate {rate} Hz is not positive"
        )));
    }
    let n_points = labels.len();
    let mut samples = Vec::with_capacity(frames.len() * n_points);
    for (t, f) in frames.iter().enumerate() {
        if f.len() != n_points {
            return Err(C3dError::Write(format!(
                "frame {t} has {} markers, {n_points} labels",
                f.len()
            )));
        }
        for s in f {
            samples.push(match s {
                Some(x) if x.iter().all(|v| v.is_finite() && v.abs() < f32::MAX as f64) => {
                    Some(PointSample {
                        xyz: x.map(|v| v as f32),
                        residual: 0.0,
                        cameras: 0,
                    })
                }
                Some(x) => {
                    return Err(C3dError::Write(format!(
                        "frame {t}: position {x:?} is not finite"
                    )));
                }
                None => None,
            });
        }
    }
    let mut parameters = Parameters::default();
    parameters.set("POINT", Parameter::strings("LABELS", labels)?);
    parameters.set("POINT", Parameter::strings("UNITS", &[units.to_string()])?);
    parameters.set(
        "POINT",
        Parameter::new("RATE", vec![], ParamData::Float(vec![rate])),
    );
    let header = Header {
        parameter_block: 2,
        point_count: 0,
        analog_per_frame: 0,
        first_frame: 1,
        last_frame: 1,
        max_gap: 0,
        scale: -1.0,
        data_start_block: 0,
        analog_samples_per_frame: 0,
        frame_rate: rate,
        events: Vec::new(),
    };
    Ok(C3d {
        header,
        processor: Processor::Intel,
        storage: Storage::Float,
        parameters,
        points: Points {
            labels: labels.to_vec(),
            descriptions: Vec::new(),
            units: units.to_string(),
            rate,
            scale: -1.0,
            first_frame: 1,
            n_frames: frames.len(),
            n_points,
            samples,
        },
        analog: Analog {
            labels: Vec::new(),
            descriptions: Vec::new(),
            units: Vec::new(),
            rate: 0.0,
            samples_per_frame: 0,
            n_channels: 0,
            n_samples: 0,
            values: Vec::new(),
            scale: Vec::new(),
            offset: Vec::new(),
            unsigned: false,
        },
    })
}
