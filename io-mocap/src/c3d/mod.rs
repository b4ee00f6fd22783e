//! C3D reader and writer (the biomechanics motion-capture format, <https://www.c3d.org>).
//!
//! [`read_c3d`] parses the header, the parameter section (all groups and parameters with their
//! types, dimensions, descriptions and locked flags), 3-D points in integer or float storage
//! with residuals and camera masks (missing markers are `None`, never zeros), and analog
//! channels scaled by ANALOG:SCALE, ANALOG:OFFSET and ANALOG:GEN_SCALE, for the Intel, DEC and
//! MIPS processor formats. [`write_c3d`] writes a recording back in any processor format and
//! storage type. [`angles`] turns Vicon model outputs (Plug-in Gait angles) or marker triples
//! into joint rotations as exponential maps.
//!
//! Counts read from the file are checked against the bytes that remain before anything is
//! allocated from them; every error names the byte offset of the problem.
//!
//! ```no_run
//! let c3d = io_mocap::c3d::read_c3d_file("walk.c3d")?;
//! println!("{} frames at {} Hz", c3d.points.n_frames, c3d.points.rate);
//! if let Some(knee) = c3d.points.index_of("LKneeAngles") {
//!     let first = c3d.points.get(0, knee); // None if missing in frame 0
//!     println!("{first:?}");
//! }
//! # Ok::<(), io_mocap::c3d::C3dError>(())
//! ```

pub mod angles;
mod data;
mod error;
mod header;
pub mod markers;
mod params;
mod processor;
mod writer;

pub use data::{Analog, PointSample, Points, Storage};
pub use error::C3dError;
pub use header::{BLOCK, Header, HeaderEvent};
pub use params::{Group, ParamData, Parameter, Parameters};
pub use processor::{Processor, dec_to_f32, f32_to_dec};
pub use writer::write_c3d;

use data::Layout;
use error::Result;
use processor::Bytes;

/// A parsed C3D file.
#[derive(Debug, Clone, PartialEq)]
pub struct C3d {
    /// The header block as stored.
    pub header: Header,
    /// The processor type the file was written with.
    pub processor: Processor,
    /// Storage of the data section (from the sign of POINT:SCALE).
    pub storage: Storage,
    /// All parameter groups.
    pub parameters: Parameters,
    /// 3-D points.
    pub points: Points,
    /// Analog channels.
    pub analog: Analog,
}

/// An event from the EVENT parameter group.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// EVENT:CONTEXTS entry (e.g. `Left`), empty if absent.
    pub context: String,
    /// EVENT:LABELS entry (e.g. `Foot Strike`).
    pub label: String,
    /// Time in seconds (60 · minutes + seconds from EVENT:TIMES).
    pub time: f64,
}

impl C3d {
    /// Events of the EVENT group (EVENT:CONTEXTS, EVENT:LABELS, EVENT:TIMES), in file order.
    /// Files without an EVENT group give an empty list; the header events are in
    /// [`Header::events`].
    pub fn events(&self) -> Vec<Event> {
        let Some(times) = self.parameters.get("EVENT", "TIMES") else {
            return Vec::new();
        };
        let times = times.as_f64s();
        let labels = self
            .parameters
            .get("EVENT", "LABELS")
            .map(Parameter::as_strings)
            .unwrap_or_default();
        let contexts = self
            .parameters
            .get("EVENT", "CONTEXTS")
            .map(Parameter::as_strings)
            .unwrap_or_default();
        let mut n = times.len() / 2;
        if let Some(used) = self
            .parameters
            .get("EVENT", "USED")
            .and_then(|p| p.as_u16s().first().copied())
        {
            n = n.min(used as usize);
        }
        (0..n)
            .map(|i| Event {
                context: contexts.get(i).cloned().unwrap_or_default(),
                label: labels.get(i).cloned().unwrap_or_default(),
                time: 60.0 * times[2 * i] + times[2 * i + 1],
            })
            .collect()
    }
}

/// Reads the C3D file at `path`; see [`read_c3d`].
pub fn read_c3d_file(path: impl AsRef<std::path::Path>) -> Result<C3d> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| C3dError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    read_c3d(&bytes)
}

/// Parses a whole C3D file from memory.
///
/// Frame count: header last − first + 1, or TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD when
/// present (two 16-bit words each, low word first, for files with more than 65535 frames).
/// Points per frame: the header (POINT:USED must agree). Analog channels: ANALOG:USED, else
/// header analog measurements / samples per frame; the two must agree with the header.
/// Scale: POINT:SCALE, else the header; its sign selects the storage. Missing ANALOG:SCALE,
/// ANALOG:OFFSET or ANALOG:GEN_SCALE entries default to 1, 0 and 1.
pub fn read_c3d(bytes: &[u8]) -> Result<C3d> {
    let probe = Bytes {
        data: bytes,
        processor: Processor::Intel,
    };
    let parameter_block = probe.u8(0, "parameter block number")? as usize;
    if parameter_block < 2 {
        return Err(C3dError::Invalid {
            what: "parameter block number".into(),
            offset: 0,
            reason: format!("{parameter_block} (the parameters start at block 2 or later)"),
        });
    }
    let param_start = (parameter_block - 1) * BLOCK;
    probe.slice(param_start, 4, "parameter section header")?;
    let processor = Processor::from_code(bytes[param_start + 3], param_start + 3)?;
    let b = Bytes {
        data: bytes,
        processor,
    };
    let header = Header::parse(b)?;
    let n_blocks = bytes[param_start + 2] as usize;
    let param_end = if n_blocks == 0 {
        bytes.len()
    } else {
        param_start + n_blocks * BLOCK
    };
    let parameters = Parameters::parse(b, param_start + 4, param_end)?;
    let (layout, points, analog) = build(&header, &parameters, b)?;
    let (samples, values) = data::decode(b, &layout)?;
    Ok(C3d {
        header,
        processor,
        storage: layout.storage,
        parameters,
        points: Points { samples, ..points },
        analog: Analog { values, ..analog },
    })
}

fn invalid(what: &str, offset: usize, reason: String) -> C3dError {
    C3dError::Invalid {
        what: what.to_string(),
        offset,
        reason,
    }
}

/// Strings of `group:base`, `group:base2`, `group:base3`, … concatenated (up to the first
/// missing number). One pass over the group's parameters, so a file with many numbered
/// parameters is read in linear time (a lookup per number would be quadratic).
fn numbered_strings(params: &Parameters, group: &str, base: &str) -> Vec<String> {
    let Some(g) = params.group(group) else {
        return Vec::new();
    };
    // numbered[k] = the first parameter called `base{k}` (k ≥ 2); index 1 is `base` itself.
    let mut numbered: Vec<Option<&Parameter>> = vec![None; 2];
    for p in &g.parameters {
        let Some(rest) = p
            .name
            .get(..base.len())
            .filter(|head| head.eq_ignore_ascii_case(base))
            .map(|_| &p.name[base.len()..])
        else {
            continue;
        };
        let k = if rest.is_empty() {
            1
        } else if rest.starts_with('0') || !rest.bytes().all(|b| b.is_ascii_digit()) {
            continue;
        } else {
            match rest.parse::<usize>() {
                // Numbers past the parameter count cannot be reached without a gap.
                Ok(k) if (2..=g.parameters.len() + 1).contains(&k) => k,
                _ => continue,
            }
        };
        if numbered.len() <= k {
            numbered.resize(k + 1, None);
        }
        if numbered[k].is_none() {
            numbered[k] = Some(p);
        }
    }
    let mut out = numbered[1].map(Parameter::as_strings).unwrap_or_default();
    for p in numbered.iter().skip(2) {
        match p {
            Some(p) => out.extend(p.as_strings()),
            None => break,
        }
    }
    out
}

fn labels_for(params: &Parameters, group: &str, n: usize) -> Vec<String> {
    let mut labels = numbered_strings(params, group, "LABELS");
    labels.resize(n, String::new());
    labels
}

/// Largest magnitude of an ANALOG:OFFSET entry: raw values are 16-bit, signed or unsigned.
const MAX_ANALOG_OFFSET: f64 = 65535.0;

fn positive_rate(v: f64, what: &str) -> Result<f32> {
    if v.is_finite() && v >= 0.0 && v < f32::MAX as f64 {
        Ok(v as f32)
    } else {
        Err(invalid(what, 20, format!("{v} is not a finite rate ≥ 0")))
    }
}

fn build(header: &Header, params: &Parameters, b: Bytes<'_>) -> Result<(Layout, Points, Analog)> {
    let data_start_block = header.data_start_block as usize;
    if data_start_block < 2 {
        return Err(invalid(
            "data start block",
            16,
            format!("{data_start_block} (the data start at block 2 or later)"),
        ));
    }
    let start = (data_start_block - 1) * BLOCK;

    let trial_field = |name: &str| {
        params.get("TRIAL", name).and_then(|p| {
            let w = p.as_u16s();
            (w.len() >= 2).then(|| w[0] as u32 | (w[1] as u32) << 16)
        })
    };
    let (first_frame, n_frames) = match (
        trial_field("ACTUAL_START_FIELD"),
        trial_field("ACTUAL_END_FIELD"),
    ) {
        (Some(s), Some(e)) if e >= s && s >= 1 => (s, (e - s) as usize + 1),
        _ => {
            let (s, e) = (header.first_frame as u32, header.last_frame as u32);
            if e < s {
                return Err(invalid(
                    "last frame",
                    8,
                    format!("last frame {e} is before first frame {s}"),
                ));
            }
            (s, (e - s) as usize + 1)
        }
    };

    let n_points = header.point_count as usize;
    if let Some(used) = params
        .get("POINT", "USED")
        .and_then(|p| p.as_u16s().first().copied())
        .filter(|&used| used as usize != n_points)
    {
        return Err(invalid(
            "POINT:USED",
            2,
            format!("{used} points, but the header says {n_points}"),
        ));
    }
    let point_scale = params
        .get("POINT", "SCALE")
        .and_then(Parameter::first_f64)
        .map(|s| s as f32)
        .unwrap_or(header.scale);
    if !point_scale.is_finite() || !(point_scale.abs() * 65536.0).is_finite() {
        return Err(invalid("POINT:SCALE", 12, format!("{point_scale}")));
    }
    if point_scale == 0.0 && n_points > 0 {
        return Err(invalid(
            "POINT:SCALE",
            12,
            "0 (neither integer nor float storage)".into(),
        ));
    }
    let storage = if point_scale < 0.0 {
        Storage::Float
    } else {
        Storage::Int16
    };
    let rate = positive_rate(
        params
            .get("POINT", "RATE")
            .and_then(Parameter::first_f64)
            .unwrap_or(header.frame_rate as f64),
        "POINT:RATE",
    )?;

    let total_analog = header.analog_per_frame as usize;
    let samples_per_frame = header.analog_samples_per_frame as usize;
    let n_channels = if total_analog == 0 {
        0
    } else {
        if samples_per_frame == 0 || total_analog % samples_per_frame != 0 {
            return Err(invalid(
                "analog samples per frame",
                18,
                format!(
                    "{samples_per_frame} does not divide {total_analog} analog measurements per frame"
                ),
            ));
        }
        let from_header = total_analog / samples_per_frame;
        if let Some(used) = params
            .get("ANALOG", "USED")
            .and_then(|p| p.as_u16s().first().copied())
            .filter(|&used| used as usize != from_header)
        {
            return Err(invalid(
                "ANALOG:USED",
                4,
                format!("{used} channels, but the header says {from_header}"),
            ));
        }
        from_header
    };
    let samples_per_frame = if n_channels == 0 {
        0
    } else {
        samples_per_frame
    };
    let gen_scale = params
        .get("ANALOG", "GEN_SCALE")
        .and_then(Parameter::first_f64)
        .unwrap_or(1.0);
    let scales = params
        .get("ANALOG", "SCALE")
        .map(Parameter::as_f64s)
        .unwrap_or_default();
    let unsigned = params
        .get("ANALOG", "FORMAT")
        .and_then(|p| p.as_strings().first().cloned())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    let offsets: Vec<f64> = match params.get("ANALOG", "OFFSET") {
        Some(p) if unsigned && matches!(p.data, ParamData::Int16(_)) => {
            p.as_u16s().iter().map(|&x| x as f64).collect()
        }
        Some(p) => p.as_f64s(),
        None => Vec::new(),
    };
    // Bounded by the header's u16 count, so this allocation is safe.
    let mut analog_scale = Vec::with_capacity(n_channels);
    let mut analog_offset = Vec::with_capacity(n_channels);
    for c in 0..n_channels {
        let s = scales.get(c).copied().unwrap_or(1.0) * gen_scale;
        if !s.is_finite() || !((s * 131_072.0) as f32).is_finite() {
            return Err(invalid(
                "ANALOG:SCALE × ANALOG:GEN_SCALE",
                4,
                format!("{s} for channel {c}"),
            ));
        }
        // Offsets are in raw units: a finite value within the 16-bit range (an integer
        // parameter always is; a float one, as some writers store it, may not be).
        let o = offsets.get(c).copied().unwrap_or(0.0);
        if !(o.is_finite() && o.abs() <= MAX_ANALOG_OFFSET) {
            return Err(invalid(
                "ANALOG:OFFSET",
                4,
                format!(
                    "{o} for channel {c} (an offset in raw 16-bit units, at most {MAX_ANALOG_OFFSET} in magnitude)"
                ),
            ));
        }
        analog_scale.push(s);
        analog_offset.push(o);
    }
    let analog_rate = positive_rate(
        params
            .get("ANALOG", "RATE")
            .and_then(Parameter::first_f64)
            .unwrap_or(rate as f64 * samples_per_frame as f64),
        "ANALOG:RATE",
    )?;

    let layout = Layout {
        start,
        storage,
        n_frames,
        n_points,
        point_scale,
        n_channels,
        samples_per_frame,
        analog_scale,
        analog_offset,
        analog_unsigned: unsigned,
    };
    // Fail on a short file before the label vectors or the samples are allocated.
    let frame_bytes = layout
        .frame_bytes()
        .ok_or_else(|| invalid("frame size", 2, "overflow".into()))?;
    let total = frame_bytes
        .checked_mul(n_frames)
        .ok_or_else(|| invalid("data size", 6, "overflow".into()))?;
    b.slice(
        start,
        total,
        &format!("data section ({n_frames} frames of {frame_bytes} bytes)"),
    )?;

    let points = Points {
        labels: labels_for(params, "POINT", n_points),
        descriptions: numbered_strings(params, "POINT", "DESCRIPTIONS"),
        units: params
            .get("POINT", "UNITS")
            .and_then(|p| p.as_strings().first().cloned())
            .unwrap_or_default(),
        rate,
        scale: point_scale,
        first_frame,
        n_frames,
        n_points,
        samples: Vec::new(),
    };
    let analog = Analog {
        labels: labels_for(params, "ANALOG", n_channels),
        descriptions: numbered_strings(params, "ANALOG", "DESCRIPTIONS"),
        units: numbered_strings(params, "ANALOG", "UNITS"),
        rate: analog_rate,
        samples_per_frame,
        n_channels,
        n_samples: n_frames * samples_per_frame,
        values: Vec::new(),
        scale: layout.analog_scale.clone(),
        offset: layout.analog_offset.clone(),
        unsigned,
    };
    Ok((layout, points, analog))
}
