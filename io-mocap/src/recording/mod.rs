//! Any recording as training data, and generated frames back in the recording's format: the
//! reading and writing half of the recording → model → recording pipeline (the `cgpdm` crate's
//! `columns` module is the model half).
//!
//! [`read_recording`] (or [`read_recordings`] for several files of one kind, one training
//! sequence each) reads
//! - **BVH** ([`RecordingKind::Bvh`]): leniently by default (a motion block with more or fewer
//!   frames than `Frames:` is read, with a note; [`ReadOptions::strict`] makes it an error),
//!   as [`MotionData`] (root height, heading-frame velocity and heading rate, exponential maps;
//!   `Joint.tx/ty/tz` for position channels below the root unless
//!   [`ReadOptions::translations`] is off). Glitch frames ([`crate::glitch`]) are reported with
//!   a suggested skip, or dropped with [`ReadOptions::drop_glitches`].
//! - **C3D**: the Plug-in Gait angle outputs as exponential maps
//!   ([`RecordingKind::C3dAngles`], the longest run where every output is present), or the
//!   marker trajectories relative to the pelvis ([`RecordingKind::C3dMarkers`],
//!   [`crate::c3d::markers`]: gaps filled, long gaps trimmed or markers left out, each noted).
//!   [`C3dContent::Auto`] takes the angles when the file has them, else the markers.
//! - **CSV** ([`RecordingKind::Csv`]): a header of column names (a UTF-8 byte-order mark is
//!   stripped), one row of numbers per frame, optionally a column naming the sequence of each
//!   row; a cell that is not a number, not finite or beyond ±[`csv::MAX_ABS_VALUE`] is an
//!   error naming the file, line, row, column and value.
//!
//! into a [`Recording`]: frames × named columns (row-major), sequence lengths, the default
//! split into upper and lower body ([`crate::parts::hierarchy_split`] for BVH,
//! [`crate::parts::marker_split`] for markers, Plug-in Gait names for angles), notes, and the
//! [`Format`] needed to write frames of these columns back: [`Format::encode`] /
//! [`write_frames`] write BVH (through the skeleton), C3D markers (back to lab coordinates) or
//! CSV, every file atomically ([`crate::file::write_atomic`]).
//!
//! ```
//! use io_mocap::recording::{Format, OutputKind, ReadOptions, read_recording};
//!
//! let dir = std::env::temp_dir().join(format!("io-mocap-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let csv = dir.join("walk.csv");
//! std::fs::write(&csv, "\u{feff}x,y\n1,2\n2,3\n3,5\n")?;
//! let rec = read_recording(&csv, &ReadOptions::default())?;
//! assert_eq!(rec.names, ["x", "y"]); // the byte-order mark is gone
//! assert_eq!((rec.frames(), rec.sequence_lengths.clone()), (3, vec![3]));
//! let text = rec.format.encode(OutputKind::Csv, &rec.names, rec.frame_time, &rec.values)?;
//! assert_eq!(String::from_utf8(text).unwrap(), "x,y\n1,2\n2,3\n3,5\n");
//! // A CSV recording has no skeleton to write BVH with.
//! assert!(rec.format.check_output(OutputKind::Bvh).is_err());
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod csv;
mod select;

pub use select::SelectError;

use std::path::{Path, PathBuf};

use crate::bvh::{Bvh, BvhError, BvhReadOptions, Skeleton, WriteOptions};
use crate::c3d::markers::{MarkerLayout, MarkerOptions, marker_data, markers_c3d};
use crate::c3d::{self, C3d, C3dError, Points, Processor, Storage};
use crate::glitch::{GlitchOptions, GlitchReport};
use crate::motion::{
    MotionData, MotionError, MotionOptions, RootStart, column_names, is_translation_column,
};
use crate::parts::{ItemPart, ItemSplit, LOWER, PartSplit, Placement, UPPER, hierarchy_split};
use crate::rotation::Axis;

/// What a recording holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordingKind {
    /// BVH joint rotations (exponential maps) and root motion.
    Bvh,
    /// C3D Plug-in Gait angle outputs as exponential maps.
    C3dAngles,
    /// C3D marker trajectories relative to the pelvis (or the markers' centroid).
    C3dMarkers,
    /// Any named columns from a CSV file.
    Csv,
}

impl RecordingKind {
    /// A name for messages (`BVH`, `C3D angles`, `C3D markers`, `CSV`).
    pub fn name(self) -> &'static str {
        match self {
            RecordingKind::Bvh => "BVH",
            RecordingKind::C3dAngles => "C3D angles",
            RecordingKind::C3dMarkers => "C3D markers",
            RecordingKind::Csv => "CSV",
        }
    }

    /// What the item of a column (`Item.component`) is: `joint`, `marker` or `column` (CSV
    /// columns are their own items).
    pub fn item(self) -> &'static str {
        match self {
            RecordingKind::Bvh | RecordingKind::C3dAngles => "joint",
            RecordingKind::C3dMarkers => "marker",
            RecordingKind::Csv => "column",
        }
    }
}

/// Which content of a C3D file is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum C3dContent {
    /// The angle outputs when the file has them, else the markers (default).
    #[default]
    Auto,
    /// The Plug-in Gait angle outputs (an error without them).
    Angles,
    /// The marker trajectories.
    Markers,
}

/// How recordings are read.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Keep every k-th frame (1 = all; 0 counts as 1).
    pub downsample: usize,
    /// Frames dropped at the start of every file (or CSV sequence), before down-sampling.
    pub skip: usize,
    /// BVH: a motion block with more or fewer frames than `Frames:` is an error, not a note.
    pub strict: bool,
    /// BVH: drop the glitch frames found (else they are only reported).
    pub drop_glitches: bool,
    /// BVH: keep the local translation columns of position channels below the root (default
    /// true; constant ones are dropped later as constant columns).
    pub translations: bool,
    /// BVH: the vertical axis (default Y).
    pub up: Axis,
    /// C3D: angles or markers.
    pub c3d: C3dContent,
    /// C3D markers: gap filling, long gaps, the lab's up axis.
    pub markers: MarkerOptions,
    /// BVH: the glitch detection's settings.
    pub glitch: GlitchOptions,
    /// CSV: the column that names the sequence of each row.
    pub sequence_column: Option<String>,
    /// CSV: seconds per row (before down-sampling), default 1/30.
    pub frame_time: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            downsample: 1,
            skip: 0,
            strict: false,
            drop_glitches: false,
            translations: true,
            up: Axis::Y,
            c3d: C3dContent::Auto,
            markers: MarkerOptions::default(),
            glitch: GlitchOptions::default(),
            sequence_column: None,
            frame_time: 1.0 / 30.0,
        }
    }
}

/// What is needed to write frames of a recording's columns back in its own format.
#[derive(Clone, Debug, PartialEq)]
pub enum Format {
    /// BVH: the skeleton and where the root trajectory starts.
    Bvh {
        /// The skeleton (of the first file).
        skeleton: Skeleton,
        /// The root's start (of the first file).
        start: RootStart,
    },
    /// C3D markers: the markers' layout, where the root starts, the position unit.
    C3dMarkers {
        /// Markers and root.
        layout: MarkerLayout,
        /// The root's start (of the first file).
        start: RootStart,
        /// POINT:UNITS (for example `mm`).
        units: String,
    },
    /// C3D angle outputs (written back as CSV only).
    C3dAngles,
    /// CSV.
    Csv,
}

/// The file types generated frames can be written as (from the file extension).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// `.bvh`: needs a BVH recording's skeleton.
    Bvh,
    /// `.c3d`: marker positions, needs a C3D marker recording's layout.
    C3d,
    /// `.csv`: the columns as they are, from any recording.
    Csv,
}

impl OutputKind {
    /// The kind of `path` by its extension.
    ///
    /// # Errors
    /// [`RecordingError::Output`] for an extension other than `.bvh`, `.c3d`, `.csv`.
    pub fn of(path: &Path) -> Result<OutputKind, RecordingError> {
        match extension(path).as_str() {
            "bvh" => Ok(OutputKind::Bvh),
            "c3d" => Ok(OutputKind::C3d),
            "csv" => Ok(OutputKind::Csv),
            _ => Err(RecordingError::Output(format!(
                "{}: the output must end in .bvh, .c3d or .csv",
                path.display()
            ))),
        }
    }
}

/// Glitch frames found in one file (frame numbers of the file, before any skip).
#[derive(Clone, Debug, PartialEq)]
pub struct FileGlitches {
    /// The file.
    pub file: PathBuf,
    /// What was found.
    pub report: GlitchReport,
    /// Whether the frames were dropped ([`ReadOptions::drop_glitches`]).
    pub dropped: bool,
}

/// One or more recordings of one kind as a single frames × columns matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// What the files hold.
    pub kind: RecordingKind,
    /// The files read.
    pub files: Vec<PathBuf>,
    /// Column names (`Item.component` for BVH and C3D).
    pub names: Vec<String>,
    /// Row-major values, frames × `names.len()`.
    pub values: Vec<f64>,
    /// Frames of each sequence (adding up to the number of rows).
    pub sequence_lengths: Vec<usize>,
    /// A name for each sequence (file name, plus the sequence-column value for CSV).
    pub sequence_names: Vec<String>,
    /// Seconds per frame (after down-sampling).
    pub frame_time: f64,
    /// How to write frames of these columns back.
    pub format: Format,
    /// The default upper/lower split (none for CSV).
    pub default_split: Option<ItemSplit>,
    /// Glitch frames found (BVH), per file with any.
    pub glitches: Vec<FileGlitches>,
    /// What reading did and the user should know (frames trimmed, markers filled or left out,
    /// a frame count that disagrees with the header, glitch frames dropped).
    pub notes: Vec<String>,
}

impl Recording {
    /// Number of frames (rows).
    pub fn frames(&self) -> usize {
        self.values.len().checked_div(self.names.len()).unwrap_or(0)
    }
}

/// Why reading or writing a recording failed; every message starts with the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A BVH file that does not parse.
    #[error("{}: not a readable BVH file: {source}", path.display())]
    Bvh {
        /// The file.
        path: PathBuf,
        /// The reader's error (line and column).
        #[source]
        source: BvhError,
    },
    /// A C3D file that does not parse, or whose content cannot be used.
    #[error("{}: not a readable C3D file: {source}", path.display())]
    C3d {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        #[source]
        source: C3dError,
    },
    /// The motion cannot be converted to or from training columns.
    #[error("{}: {source}", path.display())]
    Motion {
        /// The file.
        path: PathBuf,
        /// The conversion's error.
        #[source]
        source: MotionError,
    },
    /// A file whose content is unusable (a CSV cell, no motion, a skip that drops everything,
    /// files that do not go together).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
    /// Frames that cannot be written in the format asked for.
    #[error("{0}")]
    Output(String),
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

pub(crate) fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Reads one recording (the kind from the extension: `.bvh`, `.c3d`, `.csv`; see the
/// [module docs](self)).
///
/// # Errors
/// [`RecordingError`] naming the file and what is wrong.
pub fn read_recording(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    match extension(path).as_str() {
        "bvh" => read_bvh(path, opts),
        "c3d" => read_c3d(path, opts),
        "csv" => csv::read(path, opts),
        _ => Err(RecordingError::Invalid {
            path: path.to_path_buf(),
            message: "not a recording this program reads (expected a .bvh, .c3d or .csv file)"
                .into(),
        }),
    }
}

/// Reads several recordings of one kind with the same columns (and for BVH the same skeleton)
/// into one matrix, each file one sequence (CSV files: each sequence-column value); the
/// format, frame time and default split are the first file's (another frame time is noted).
///
/// # Errors
/// No files, files of different kinds or columns, and every error of [`read_recording`].
pub fn read_recordings(paths: &[PathBuf], opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let mut acc: Option<Recording> = None;
    for path in paths {
        let one = read_recording(path, opts)?;
        let Some(mut a) = acc.take() else {
            acc = Some(one);
            continue;
        };
        let mismatch = |message: String| RecordingError::Invalid {
            path: path.clone(),
            message,
        };
        if one.kind != a.kind {
            return Err(mismatch(format!(
                "{} data among {} data (all recordings must be of one kind)",
                one.kind.name(),
                a.kind.name()
            )));
        }
        if a.names != one.names {
            let diff = one
                .names
                .iter()
                .find(|n| !a.names.contains(n))
                .or_else(|| a.names.iter().find(|n| !one.names.contains(n)));
            return Err(mismatch(format!(
                "its columns differ from those of {}{}",
                a.files[0].display(),
                diff.map_or(" (same names, other order)".to_string(), |d| format!(
                    " (`{d}`)"
                ))
            )));
        }
        if let (Format::Bvh { skeleton: x, .. }, Format::Bvh { skeleton: y, .. }) =
            (&a.format, &one.format)
        {
            if x.joints.len() != y.joints.len()
                || x.joints
                    .iter()
                    .zip(&y.joints)
                    .any(|(p, q)| p.name != q.name || p.parent != q.parent)
            {
                return Err(mismatch(format!(
                    "its skeleton differs from that of {}",
                    a.files[0].display()
                )));
            }
        }
        if (a.frame_time - one.frame_time).abs() > 1e-9 * a.frame_time.max(one.frame_time) {
            a.notes.push(format!(
                "{} has frame time {} s, the model uses {} s from {}",
                path.display(),
                one.frame_time,
                a.frame_time,
                a.files[0].display()
            ));
        }
        a.files.extend(one.files);
        a.values.extend(one.values);
        a.sequence_lengths.extend(one.sequence_lengths);
        a.sequence_names.extend(one.sequence_names);
        a.glitches.extend(one.glitches);
        a.notes.extend(one.notes);
        acc = Some(a);
    }
    acc.ok_or_else(|| RecordingError::Output("no recording given".into()))
}

fn skip_error(path: &Path, skip: usize, frames: usize) -> RecordingError {
    RecordingError::Invalid {
        path: path.to_path_buf(),
        message: format!("skipping {skip} frames drops all of its {frames} frames"),
    }
}

fn read_bvh(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let bvh_err = |source| RecordingError::Bvh {
        path: path.to_path_buf(),
        source,
    };
    let read = Bvh::from_file_with(
        path,
        &BvhReadOptions {
            strict: opts.strict,
        },
    )
    .map_err(bvh_err)?;
    let mut notes: Vec<String> = read
        .warnings
        .iter()
        .map(|w| format!("{}: {w}", path.display()))
        .collect();
    let mut bvh = read.bvh;
    if opts.skip > 0 {
        if opts.skip >= bvh.frames() {
            return Err(skip_error(path, opts.skip, bvh.frames()));
        }
        bvh = bvh.without_frames(&(0..opts.skip).collect::<Vec<_>>());
    }
    // Glitches in the file's own frame numbers.
    let mut report = bvh.glitches(&opts.glitch);
    let mut glitches = Vec::new();
    if !report.is_empty() {
        let frames = report.frames();
        if opts.drop_glitches {
            if frames.len() >= bvh.frames() {
                return Err(RecordingError::Invalid {
                    path: path.to_path_buf(),
                    message: "every frame is a glitch frame".into(),
                });
            }
            bvh = bvh.without_frames(&frames);
        }
        for r in &mut report.runs {
            r.first += opts.skip;
            r.last += opts.skip;
        }
        if report.suggested_skip > 0 {
            report.suggested_skip += opts.skip;
        }
        if opts.drop_glitches {
            notes.push(format!(
                "{}: dropped {} glitch frame(s): {report}",
                path.display(),
                frames.len()
            ));
        }
        glitches.push(FileGlitches {
            file: path.to_path_buf(),
            report,
            dropped: opts.drop_glitches,
        });
    }
    let motion_err = |source| RecordingError::Motion {
        path: path.to_path_buf(),
        source,
    };
    let mut data = MotionData::from_bvh(
        &bvh,
        &MotionOptions {
            up: opts.up,
            downsample: opts.downsample,
        },
    )
    .map_err(motion_err)?;
    if !opts.translations {
        data = data.without_translations();
    }
    Ok(Recording {
        kind: RecordingKind::Bvh,
        files: vec![path.to_path_buf()],
        names: data.names().to_vec(),
        values: data.values().to_vec(),
        sequence_lengths: vec![data.frames()],
        sequence_names: vec![file_name(path)],
        frame_time: data.frame_time(),
        format: Format::Bvh {
            skeleton: bvh.skeleton().clone(),
            start: data.start(),
        },
        default_split: Some(hierarchy_split(bvh.skeleton())),
        glitches,
        notes,
    })
}

fn read_c3d(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let c3d_err = |source| RecordingError::C3d {
        path: path.to_path_buf(),
        source,
    };
    let file = c3d::read_c3d_file(path).map_err(c3d_err)?;
    let angles = c3d::angles::plug_in_gait_expmaps(&file).map_err(c3d_err)?;
    match opts.c3d {
        C3dContent::Angles if angles.is_empty() => Err(RecordingError::Invalid {
            path: path.to_path_buf(),
            message: "the C3D file has no Plug-in Gait angle outputs (points named …Angles); \
                      read its markers instead"
                .into(),
        }),
        C3dContent::Angles | C3dContent::Auto if !angles.is_empty() => {
            read_c3d_angles(path, &file, &angles, opts)
        }
        _ if c3d::markers::marker_labels(&file).is_empty() => Err(RecordingError::Invalid {
            path: path.to_path_buf(),
            message: format!(
                "the C3D file holds no motion to learn: no Plug-in Gait angle outputs and no \
                 marker trajectories ({} labelled points, {} analog channels)",
                file.points.labels.iter().filter(|l| !l.is_empty()).count(),
                file.analog.n_channels
            ),
        }),
        _ => read_c3d_markers(path, &file, opts),
    }
}

fn read_c3d_angles(
    path: &Path,
    file: &C3d,
    rotations: &[c3d::angles::JointRotations],
    opts: &ReadOptions,
) -> Result<Recording, RecordingError> {
    let skip = opts.skip;
    let n = rotations.iter().map(|r| r.expmaps.len()).min().unwrap_or(0);
    if skip >= n {
        return Err(skip_error(path, skip, n));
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
        return Err(RecordingError::Invalid {
            path: path.to_path_buf(),
            message: "no frame has all angle outputs present".into(),
        });
    }
    let mut notes = Vec::new();
    if a > skip || b < n {
        notes.push(format!(
            "{}: kept frames {a}..{b} of {n}, the longest run in which every angle output is present",
            path.display()
        ));
    }
    let step = opts.downsample.max(1);
    let mut names = Vec::with_capacity(3 * rotations.len());
    for r in rotations {
        for c in ["ex", "ey", "ez"] {
            names.push(format!("{}.{c}", r.joint));
        }
    }
    let mut values = Vec::new();
    let mut frames = 0;
    for t in (a..b).step_by(step) {
        for r in rotations {
            // Present by the choice of the run.
            values.extend_from_slice(&r.expmaps[t].unwrap_or([f64::NAN; 3]));
        }
        frames += 1;
    }
    let joints: Vec<String> = rotations.iter().map(|r| r.joint.clone()).collect();
    Ok(Recording {
        kind: RecordingKind::C3dAngles,
        files: vec![path.to_path_buf()],
        names,
        values,
        sequence_lengths: vec![frames],
        sequence_names: vec![file_name(path)],
        frame_time: step as f64 / point_rate(file),
        format: Format::C3dAngles,
        default_split: Some(angle_split(&joints)),
        glitches: Vec::new(),
        notes,
    })
}

/// POINT:RATE, or the header's rate, or 100 Hz when neither is a positive number.
fn point_rate(file: &C3d) -> f64 {
    [file.points.rate, file.header.frame_rate]
        .into_iter()
        .map(f64::from)
        .find(|r| r.is_finite() && *r > 0.0)
        .unwrap_or(100.0)
}

/// The points of `file` from frame `skip` on, every `step`-th frame, at the rate that gives.
fn thin_points(points: &Points, skip: usize, step: usize, rate: f64) -> Points {
    let np = points.n_points;
    let kept: Vec<usize> = (skip..points.n_frames).step_by(step).collect();
    let mut samples = Vec::with_capacity(kept.len() * np);
    for &f in &kept {
        // A frame the samples do not hold (only in a hand-made `Points`) is missing throughout.
        match points.samples.get(f * np..(f + 1) * np) {
            Some(frame) => samples.extend_from_slice(frame),
            None => samples.extend(std::iter::repeat_n(None, np)),
        }
    }
    Points {
        n_frames: kept.len(),
        first_frame: points.first_frame.saturating_add(skip as u32),
        rate: (rate / step as f64) as f32,
        samples,
        ..points.clone()
    }
}

fn read_c3d_markers(
    path: &Path,
    file: &C3d,
    opts: &ReadOptions,
) -> Result<Recording, RecordingError> {
    let n = file.points.n_frames;
    if opts.skip >= n {
        return Err(skip_error(path, opts.skip, n));
    }
    let step = opts.downsample.max(1);
    let thinned = C3d {
        points: thin_points(&file.points, opts.skip, step, point_rate(file)),
        ..file.clone()
    };
    let md = marker_data(&thinned, &opts.markers).map_err(|source| RecordingError::C3d {
        path: path.to_path_buf(),
        source,
    })?;
    let notes = md
        .notes
        .iter()
        .map(|note| {
            format!(
                "{}: {note}{}",
                path.display(),
                if step > 1 || opts.skip > 0 {
                    format!(
                        " (frames counted after skipping {} and down-sampling by {step})",
                        opts.skip
                    )
                } else {
                    String::new()
                }
            )
        })
        .collect();
    Ok(Recording {
        kind: RecordingKind::C3dMarkers,
        files: vec![path.to_path_buf()],
        names: md.data.names().to_vec(),
        values: md.data.values().to_vec(),
        sequence_lengths: vec![md.data.frames()],
        sequence_names: vec![file_name(path)],
        frame_time: md.data.frame_time(),
        default_split: Some(md.split()),
        format: Format::C3dMarkers {
            layout: md.layout(),
            start: md.data.start(),
            units: file.points.units.clone(),
        },
        glitches: Vec::new(),
        notes,
    })
}

/// The upper/lower split of Plug-in Gait angle outputs by their names ([`PartSplit::vicon`]:
/// pelvis, hips, knees, ankles, feet → lower; spine, thorax, neck, head, arms → upper); an
/// output the names do not place goes to the lower body, said so in its placement.
pub fn angle_split(joints: &[String]) -> ItemSplit {
    let rules = PartSplit::vicon();
    ItemSplit {
        part_names: vec!["upper".into(), "lower".into()],
        items: joints
            .iter()
            .map(|j| {
                let (part, why) = match rules.part_of(j) {
                    Some(p) => (p, "Plug-in Gait output name"),
                    None => (LOWER, "not a Plug-in Gait name: lower body"),
                };
                debug_assert!(part == UPPER || part == LOWER);
                ItemPart {
                    item: j.clone(),
                    part,
                    placement: Placement::Name(why.into()),
                }
            })
            .collect(),
    }
}

impl Format {
    /// The kind of recording the format came from.
    pub fn kind(&self) -> RecordingKind {
        match self {
            Format::Bvh { .. } => RecordingKind::Bvh,
            Format::C3dMarkers { .. } => RecordingKind::C3dMarkers,
            Format::C3dAngles => RecordingKind::C3dAngles,
            Format::Csv => RecordingKind::Csv,
        }
    }

    /// Whether frames of this format can be written as `out`.
    ///
    /// # Errors
    /// [`RecordingError::Output`] saying why not (BVH needs a skeleton, C3D needs markers) and
    /// what can be written instead.
    pub fn check_output(&self, out: OutputKind) -> Result<(), RecordingError> {
        let can = match (self, out) {
            (_, OutputKind::Csv)
            | (Format::Bvh { .. }, OutputKind::Bvh)
            | (Format::C3dMarkers { .. }, OutputKind::C3d) => return Ok(()),
            (Format::Bvh { .. }, _) => ".bvh or .csv",
            (Format::C3dMarkers { .. }, _) => ".c3d or .csv",
            _ => ".csv",
        };
        let what = match out {
            OutputKind::Bvh => "has no skeleton to write BVH with",
            _ => "has no markers to write C3D with",
        };
        Err(RecordingError::Output(format!(
            "{} data {what}; write {can} instead",
            self.kind().name()
        )))
    }

    /// Checks that `names` are columns this format can write back (every joint's or marker's
    /// columns, in the reader's order; BVH translation columns may be absent), so that a
    /// renamed, dropped or added column is found before anything is generated.
    ///
    /// # Errors
    /// [`RecordingError::Output`] naming the first column that does not fit.
    pub fn check_columns(&self, names: &[String]) -> Result<(), RecordingError> {
        let expected: Vec<String> = match self {
            Format::Csv | Format::C3dAngles => return Ok(()),
            Format::Bvh { skeleton, start } => {
                let all = column_names(skeleton, start.up)
                    .map_err(|e| RecordingError::Output(format!("the skeleton: {e}")))?;
                all.into_iter()
                    .filter(|n| !is_translation_column(n) || names.contains(n))
                    .collect()
            }
            Format::C3dMarkers { layout, start, .. } => layout.column_names(start.up),
        };
        if expected.as_slice() == names {
            return Ok(());
        }
        let first = expected
            .iter()
            .zip(names)
            .position(|(a, b)| a != b)
            .unwrap_or(expected.len().min(names.len()));
        let what = match (expected.get(first), names.get(first)) {
            (Some(e), Some(n)) => {
                format!("column {first} is `{n}`, the {} gives `{e}`", self.source())
            }
            (Some(e), None) => format!("column `{e}` of the {} is missing", self.source()),
            (None, Some(n)) => format!("column `{n}` is not in the {}", self.source()),
            (None, None) => String::new(),
        };
        Err(RecordingError::Output(format!(
            "the columns do not fit the {}: {what}",
            self.source()
        )))
    }

    fn source(&self) -> &'static str {
        match self {
            Format::Bvh { .. } => "skeleton",
            Format::C3dMarkers { .. } => "marker layout",
            _ => "recording",
        }
    }

    /// Frames (row-major, columns `names`, `frame_time` seconds apart) as the bytes of a file
    /// of kind `out`: CSV as they are; BVH through the skeleton ([`MotionData::to_bvh`], 6
    /// decimals); C3D as marker positions in lab coordinates ([`MarkerLayout::to_lab`], float
    /// storage, Intel).
    ///
    /// # Errors
    /// [`Format::check_output`], and values that do not fit the names or the format.
    pub fn encode(
        &self,
        out: OutputKind,
        names: &[String],
        frame_time: f64,
        values: &[f64],
    ) -> Result<Vec<u8>, RecordingError> {
        self.check_output(out)?;
        let fail = |what: &str, e: &dyn std::fmt::Display| {
            RecordingError::Output(format!("writing {what}: {e}"))
        };
        let motion = |start: &RootStart, what: &str| {
            MotionData::new(names.to_vec(), frame_time, values.to_vec(), *start)
                .map_err(|e| fail(what, &e))
        };
        match (self, out) {
            (Format::Bvh { skeleton, start }, OutputKind::Bvh) => {
                let bvh = motion(start, "BVH")?
                    .to_bvh(skeleton, start)
                    .map_err(|e| fail("BVH", &e))?;
                Ok(bvh
                    .to_bvh_string(&WriteOptions { decimals: Some(6) })
                    .into_bytes())
            }
            (
                Format::C3dMarkers {
                    layout,
                    start,
                    units,
                },
                OutputKind::C3d,
            ) => {
                let lab = layout
                    .to_lab(&motion(start, "C3D")?, start)
                    .map_err(|e| fail("C3D", &e))?;
                let frames: Vec<Vec<Option<[f64; 3]>>> = lab
                    .into_iter()
                    .map(|f| f.into_iter().map(Some).collect())
                    .collect();
                let file = markers_c3d(&layout.markers, &frames, (1.0 / frame_time) as f32, units)
                    .map_err(|e| fail("C3D", &e))?;
                c3d::write_c3d(&file, Processor::Intel, Storage::Float).map_err(|e| fail("C3D", &e))
            }
            // CSV (check_output allowed nothing else).
            _ => {
                motion(&RootStart::default(), "CSV")?;
                Ok(csv::encode(names, values))
            }
        }
    }
}

/// [`Format::encode`] for the kind of `path`'s extension, written atomically
/// ([`crate::file::write_atomic`]: an existing file is replaced whole or not at all).
///
/// # Errors
/// [`OutputKind::of`], [`Format::encode`], and [`RecordingError::Write`].
pub fn write_frames(
    path: &Path,
    format: &Format,
    names: &[String],
    frame_time: f64,
    values: &[f64],
) -> Result<(), RecordingError> {
    let bytes = format.encode(OutputKind::of(path)?, names, frame_time, values)?;
    crate::file::write_atomic(path, &bytes).map_err(|source| RecordingError::Write {
        path: path.to_path_buf(),
        source,
    })
}
