//! Reading recordings (BVH, C3D, CSV) into one frames × columns matrix with column names,
//! sequence boundaries and what `generate` needs to write the same format back.

use std::path::{Path, PathBuf};

use io_mocap::bvh::{Bvh, Channel, Joint, Skeleton};
use io_mocap::c3d::{self, C3d};
use io_mocap::motion::{MotionData, MotionOptions, RootStart};
use io_mocap::rotation::Axis;
use serde::{Deserialize, Serialize};

use crate::CliError;

/// What kind of file a recording is (from its extension).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Biovision hierarchy: joint rotations as exponential maps plus root velocities.
    Bvh,
    /// C3D with Plug-in Gait angle outputs, as exponential maps.
    C3d,
    /// Any time series: header row of column names, one row per frame.
    Csv,
}

impl Kind {
    /// The kind of `path`, from its extension.
    pub fn of(path: &Path) -> Result<Kind, CliError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        match ext.as_str() {
            "bvh" => Ok(Kind::Bvh),
            "c3d" => Ok(Kind::C3d),
            "csv" => Ok(Kind::Csv),
            _ => Err(CliError::new(format!(
                "{}: not a recording this program reads (expected a .bvh, .c3d or .csv file)",
                path.display()
            ))),
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Bvh => "BVH",
            Kind::C3d => "C3D",
            Kind::Csv => "CSV",
        }
    }
}

/// A BVH skeleton in a form that serialises (io-mocap's [`Skeleton`] has no serde support).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedSkeleton {
    /// Joints in file (depth-first) order.
    pub joints: Vec<SavedJoint>,
}

/// One joint of a [`SavedSkeleton`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedJoint {
    /// Joint name.
    pub name: String,
    /// Parent index (`None` for the root).
    pub parent: Option<usize>,
    /// `OFFSET`.
    pub offset: [f64; 3],
    /// Channel names (`Xposition`, `Zrotation`, …) in file order.
    pub channels: Vec<String>,
    /// `End Site` offset.
    pub end_site: Option<[f64; 3]>,
}

impl SavedSkeleton {
    /// The serialisable copy of `sk`.
    pub fn from_skeleton(sk: &Skeleton) -> Self {
        SavedSkeleton {
            joints: sk
                .joints
                .iter()
                .map(|j| SavedJoint {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: j.offset,
                    channels: j.channels.iter().map(|c| c.name().to_string()).collect(),
                    end_site: j.end_site,
                })
                .collect(),
        }
    }

    /// Back to an io-mocap skeleton, with each joint's `first_channel` (the channels of the
    /// joints before it; `MotionData::to_bvh` reads it).
    pub fn to_skeleton(&self) -> Result<Skeleton, CliError> {
        let mut joints = Vec::with_capacity(self.joints.len());
        let mut first_channel = 0;
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(CliError::new(format!(
                        "model file: skeleton joint `{}` has parent {p}, which does not come before it",
                        j.name
                    )));
                }
            }
            let channels = j
                .channels
                .iter()
                .map(|c| {
                    Channel::from_name(c.as_bytes()).ok_or_else(|| {
                        CliError::new(format!(
                            "model file: skeleton joint `{}` has an unknown channel `{c}`",
                            j.name
                        ))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            let n_channels = channels.len();
            joints.push(Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset,
                first_channel,
                channels,
                end_site: j.end_site,
            });
            first_channel += n_channels;
        }
        Ok(Skeleton { joints })
    }
}

/// Where the root trajectory of generated BVH starts (io-mocap's [`RootStart`], serialisable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SavedRootStart {
    /// Horizontal position.
    pub position: [f64; 2],
    /// Heading (radians).
    pub heading: f64,
    /// Up axis letter (`X`, `Y`, `Z`).
    pub up: char,
}

impl SavedRootStart {
    /// The serialisable copy.
    pub fn from_start(s: &RootStart) -> Self {
        SavedRootStart {
            position: s.position,
            heading: s.heading,
            up: s.up.letter(),
        }
    }

    /// Back to io-mocap's type.
    pub fn to_start(self) -> Result<RootStart, CliError> {
        let up = Axis::from_char(self.up).ok_or_else(|| {
            CliError::new(format!(
                "model file: root start up axis `{}` is not X, Y or Z",
                self.up
            ))
        })?;
        Ok(RootStart {
            position: self.position,
            heading: self.heading,
            up,
        })
    }
}

/// One or several recordings of the same kind as a single frames × columns matrix.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The kind of all the files.
    pub kind: Kind,
    /// The files read.
    pub files: Vec<PathBuf>,
    /// Column names.
    pub names: Vec<String>,
    /// Row-major values, frames × names.len().
    pub values: Vec<f64>,
    /// Frames of each sequence (adding up to the number of rows).
    pub sequence_lengths: Vec<usize>,
    /// A name for each sequence (file name, plus the sequence-column value for CSV).
    pub sequence_names: Vec<String>,
    /// Seconds per frame after down-sampling.
    pub frame_time: f64,
    /// The skeleton (BVH only).
    pub skeleton: Option<Skeleton>,
    /// The first recording's root start (BVH only).
    pub root_start: Option<RootStart>,
    /// Notes for the user (frames dropped and why).
    pub notes: Vec<String>,
}

impl Recording {
    /// Number of frames (rows).
    pub fn frames(&self) -> usize {
        self.values.len().checked_div(self.names.len()).unwrap_or(0)
    }
}

/// Options for reading.
#[derive(Debug, Clone)]
pub struct ReadOptions {
    /// Keep every k-th frame.
    pub downsample: usize,
    /// Frames dropped at the start of every recording (before down-sampling).
    pub skip: usize,
    /// CSV: the column naming the sequence of each row.
    pub sequence_column: Option<String>,
    /// CSV: seconds per frame of the input (before down-sampling).
    pub frame_time: f64,
}

/// Reads all `files` (they must be of one kind, and BVH/C3D files must have the same columns).
pub fn read_recordings(files: &[PathBuf], opts: &ReadOptions) -> Result<Recording, CliError> {
    let first = files
        .first()
        .ok_or_else(|| CliError::new("no recording given"))?;
    let kind = Kind::of(first)?;
    for f in files {
        let k = Kind::of(f)?;
        if k != kind {
            return Err(CliError::new(format!(
                "{}: a {} file among {} files (all recordings must be of one kind)",
                f.display(),
                k.name(),
                kind.name()
            )));
        }
    }
    let mut rec: Option<Recording> = None;
    for f in files {
        let one = match kind {
            Kind::Bvh => read_bvh(f, opts.downsample, opts.skip)?,
            Kind::C3d => read_c3d(f, opts.downsample, opts.skip)?,
            Kind::Csv => read_csv(f, opts)?,
        };
        rec = Some(match rec {
            None => one,
            Some(mut acc) => {
                if acc.names != one.names {
                    let diff = one
                        .names
                        .iter()
                        .find(|n| !acc.names.contains(n))
                        .or_else(|| acc.names.iter().find(|n| !one.names.contains(n)));
                    return Err(CliError::new(format!(
                        "{}: its columns differ from those of {}{}",
                        f.display(),
                        acc.files[0].display(),
                        diff.map_or(" (same names, other order)".to_string(), |d| format!(
                            " (`{d}`)"
                        ))
                    )));
                }
                if let (Some(a), Some(b)) = (&acc.skeleton, &one.skeleton) {
                    if a.joints.len() != b.joints.len()
                        || a.joints
                            .iter()
                            .zip(&b.joints)
                            .any(|(x, y)| x.name != y.name || x.parent != y.parent)
                    {
                        return Err(CliError::new(format!(
                            "{}: its skeleton differs from that of {}",
                            f.display(),
                            acc.files[0].display()
                        )));
                    }
                }
                if (acc.frame_time - one.frame_time).abs()
                    > 1e-9 * acc.frame_time.max(one.frame_time)
                {
                    acc.notes.push(format!(
                        "{} has frame time {} s, the model uses {} s from {}",
                        f.display(),
                        one.frame_time,
                        acc.frame_time,
                        acc.files[0].display()
                    ));
                }
                acc.files.extend(one.files);
                acc.values.extend(one.values);
                acc.sequence_lengths.extend(one.sequence_lengths);
                acc.sequence_names.extend(one.sequence_names);
                acc.notes.extend(one.notes);
                acc
            }
        });
    }
    rec.ok_or_else(|| CliError::new("no recording given"))
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

fn read_bvh(path: &Path, downsample: usize, skip: usize) -> Result<Recording, CliError> {
    let mut bvh = Bvh::from_file(path)
        .map_err(|e| CliError::new(format!("{}: not a readable BVH file: {e}", path.display())))?;
    if skip > 0 {
        if skip >= bvh.frames() {
            return Err(CliError::new(format!(
                "{}: --skip {skip} drops all of its {} frames",
                path.display(),
                bvh.frames()
            )));
        }
        let c = bvh.channels();
        bvh = Bvh::new(
            bvh.skeleton().clone(),
            bvh.frame_time(),
            bvh.values()[skip * c..].to_vec(),
        )
        .map_err(|e| CliError::new(format!("{}: {e}", path.display())))?;
    }
    let data = MotionData::from_bvh(
        &bvh,
        &MotionOptions {
            downsample,
            ..MotionOptions::default()
        },
    )
    .map_err(|e| CliError::new(format!("{}: {e}", path.display())))?;
    Ok(Recording {
        kind: Kind::Bvh,
        files: vec![path.to_path_buf()],
        names: data.names().to_vec(),
        values: data.values().to_vec(),
        sequence_lengths: vec![data.frames()],
        sequence_names: vec![file_name(path)],
        frame_time: data.frame_time(),
        skeleton: Some(bvh.skeleton().clone()),
        root_start: Some(data.start()),
        notes: Vec::new(),
    })
}

fn read_c3d(path: &Path, downsample: usize, skip: usize) -> Result<Recording, CliError> {
    let c3d: C3d = c3d::read_c3d_file(path)
        .map_err(|e| CliError::new(format!("{}: not a readable C3D file: {e}", path.display())))?;
    let rotations = c3d::angles::plug_in_gait_expmaps(&c3d)
        .map_err(|e| CliError::new(format!("{}: {e}", path.display())))?;
    if rotations.is_empty() {
        return Err(CliError::new(format!(
            "{}: the C3D file has no Plug-in Gait angle outputs (points named …Angles)",
            path.display()
        )));
    }
    let n = rotations.iter().map(|r| r.expmaps.len()).min().unwrap_or(0);
    if skip >= n {
        return Err(CliError::new(format!(
            "{}: --skip {skip} drops all of its {n} frames",
            path.display()
        )));
    }
    // The longest run of frames (after the skipped ones) in which every angle output is present.
    let (mut best, mut start) = ((0usize, 0usize), None::<usize>);
    for t in skip..=n {
        let ok = t < n && rotations.iter().all(|r| r.expmaps[t].is_some());
        match (ok, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                if t - s > best.1 - best.0 {
                    best = (s, t);
                }
                start = None;
            }
            _ => {}
        }
    }
    let (a, b) = best;
    if b <= a {
        return Err(CliError::new(format!(
            "{}: no frame has all angle outputs present",
            path.display()
        )));
    }
    let mut notes = Vec::new();
    if a > skip || b < n {
        notes.push(format!(
            "{}: kept frames {a}..{b} of {n}, the longest run in which every angle output is present",
            path.display()
        ));
    }
    let step = downsample.max(1);
    let mut names = Vec::with_capacity(3 * rotations.len());
    for r in &rotations {
        for c in ["ex", "ey", "ez"] {
            names.push(format!("{}.{c}", r.joint));
        }
    }
    let mut values = Vec::new();
    let mut frames = 0;
    for t in (a..b).step_by(step) {
        for r in &rotations {
            // Present by the choice of the run.
            let e = r.expmaps[t].unwrap_or([f64::NAN; 3]);
            values.extend_from_slice(&e);
        }
        frames += 1;
    }
    let rate = f64::from(c3d.points.rate);
    let frame_time = if rate.is_finite() && rate > 0.0 {
        step as f64 / rate
    } else {
        step as f64 / 100.0
    };
    Ok(Recording {
        kind: Kind::C3d,
        files: vec![path.to_path_buf()],
        names,
        values,
        sequence_lengths: vec![frames],
        sequence_names: vec![file_name(path)],
        frame_time,
        skeleton: None,
        root_start: None,
        notes,
    })
}

fn read_csv(path: &Path, opts: &ReadOptions) -> Result<Recording, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::new(format!("{}: cannot read: {e}", path.display())))?;
    let at =
        |line: usize, msg: String| CliError::new(format!("{} line {line}: {msg}", path.display()));
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or_else(|| {
        CliError::new(format!(
            "{}: empty CSV file (no header row)",
            path.display()
        ))
    })?;
    let all_names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_string())
        .collect();
    for (i, n) in all_names.iter().enumerate() {
        if n.is_empty() {
            return Err(at(
                header_line,
                format!("header column {} has no name", i + 1),
            ));
        }
        if all_names[..i].contains(n) {
            return Err(at(header_line, format!("header names column `{n}` twice")));
        }
    }
    let seq_col = match &opts.sequence_column {
        Some(s) => Some(all_names.iter().position(|n| n == s).ok_or_else(|| {
            at(
                header_line,
                format!(
                    "no sequence column `{s}` (columns: {})",
                    all_names.join(", ")
                ),
            )
        })?),
        None => None,
    };
    let names: Vec<String> = all_names
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != seq_col)
        .map(|(_, n)| n.clone())
        .collect();
    if names.is_empty() {
        return Err(at(header_line, "no data columns".into()));
    }
    let base = file_name(path);
    // Rows of each contiguous sequence.
    let mut seqs: Vec<(String, Vec<Vec<f64>>, usize)> = Vec::new();
    let mut skipped: Vec<(String, usize)> = Vec::new();
    for (line, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != all_names.len() {
            return Err(at(
                line,
                format!(
                    "{} fields, the header has {}",
                    fields.len(),
                    all_names.len()
                ),
            ));
        }
        let key = seq_col.map_or(String::new(), |c| fields[c].trim_matches('"').to_string());
        let mut row = Vec::with_capacity(names.len());
        for (i, f) in fields.iter().enumerate() {
            if Some(i) == seq_col {
                continue;
            }
            let v: f64 = f.parse().map_err(|_| {
                at(
                    line,
                    format!("column `{}`: `{f}` is not a number", all_names[i]),
                )
            })?;
            if !v.is_finite() {
                return Err(at(
                    line,
                    format!("column `{}`: `{f}` is not finite", all_names[i]),
                ));
            }
            row.push(v);
        }
        // --skip drops the first rows of every sequence.
        match skipped.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) if *n < opts.skip => {
                *n += 1;
                continue;
            }
            Some(_) => {}
            None if opts.skip > 0 => {
                skipped.push((key, 1));
                continue;
            }
            None => {}
        }
        match seqs.last_mut() {
            Some((k, rows, _)) if *k == key => rows.push(row),
            _ => {
                if let Some((_, _, first)) = seqs.iter().find(|(k, _, _)| *k == key) {
                    return Err(at(
                        line,
                        format!(
                            "sequence `{key}` continues here after other sequences (it started at line {first}); \
                             the rows of a sequence must be contiguous"
                        ),
                    ));
                }
                seqs.push((key, vec![row], line));
            }
        }
    }
    if seqs.is_empty() {
        return Err(CliError::new(format!(
            "{}: no data rows after the header",
            path.display()
        )));
    }
    let step = opts.downsample.max(1);
    let mut values = Vec::new();
    let mut lengths = Vec::new();
    let mut seq_names = Vec::new();
    for (key, rows, _) in seqs {
        let mut n = 0;
        for row in rows.iter().step_by(step) {
            values.extend_from_slice(row);
            n += 1;
        }
        lengths.push(n);
        seq_names.push(if seq_col.is_some() {
            format!("{base}:{key}")
        } else {
            base.clone()
        });
    }
    Ok(Recording {
        kind: Kind::Csv,
        files: vec![path.to_path_buf()],
        names,
        values,
        sequence_lengths: lengths,
        sequence_names: seq_names,
        frame_time: opts.frame_time * step as f64,
        skeleton: None,
        root_start: None,
        notes: Vec::new(),
    })
}

/// The joint of a column name: the text before the last `.` (BVH and C3D columns are
/// `Joint.component`).
pub fn joint_of(column: &str) -> &str {
    io_mocap::parts::joint_of_column(column)
}
