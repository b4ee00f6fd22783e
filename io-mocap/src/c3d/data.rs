//! The data section: 3-D points with residuals, and analog samples.
//!
//! Each 3-D frame holds, for every point, `X, Y, Z, residual word`, then
//! `channels × samples_per_frame` analog values (sample-major). With integer storage
//! (POINT:SCALE > 0) every value is a 16-bit integer and coordinates are multiplied by
//! POINT:SCALE; with float storage (POINT:SCALE < 0) every value is a 32-bit float in real units.
//!
//! The residual word (an integer, or a float holding an integer) is negative for a missing
//! marker; otherwise its high byte is the mask of cameras that saw the marker and its low byte
//! the residual in units of |POINT:SCALE|. Analog values in real units are
//! `(raw − ANALOG:OFFSET[c]) · ANALOG:SCALE[c] · ANALOG:GEN_SCALE`.

use super::error::{C3dError, Result};
use super::processor::{Bytes, Processor};

/// How point and analog samples are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Storage {
    /// 16-bit integers scaled by POINT:SCALE (> 0).
    Int16,
    /// 32-bit floats in real units (POINT:SCALE < 0).
    Float,
}

impl Storage {
    /// Bytes per stored value.
    pub fn value_size(self) -> usize {
        match self {
            Storage::Int16 => 2,
            Storage::Float => 4,
        }
    }
}

/// One valid (not missing) point sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSample {
    /// Position in POINT:UNITS (usually mm; degrees for Vicon angle outputs).
    pub xyz: [f32; 3],
    /// Residual in POINT:UNITS (low byte of the residual word times |POINT:SCALE|).
    pub residual: f32,
    /// Bit mask of the cameras that saw the point (high byte of the residual word).
    pub cameras: u8,
}

/// All 3-D points of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// Labels (POINT:LABELS, then LABELS2, LABELS3, …); empty strings where the file has
    /// fewer labels than points.
    pub labels: Vec<String>,
    /// Descriptions (POINT:DESCRIPTIONS…), possibly fewer than the points.
    pub descriptions: Vec<String>,
    /// Units (POINT:UNITS), e.g. `mm`.
    pub units: String,
    /// Frame rate in Hz (POINT:RATE, else the header).
    pub rate: f32,
    /// Scale (POINT:SCALE, else the header); negative for float storage.
    pub scale: f32,
    /// Number of the first frame (1-based, from the header or TRIAL:ACTUAL_START_FIELD).
    pub first_frame: u32,
    /// Number of frames.
    pub n_frames: usize,
    /// Number of points per frame.
    pub n_points: usize,
    /// Samples, frame-major (`frame * n_points + point`); `None` for a missing marker.
    pub samples: Vec<Option<PointSample>>,
}

impl Points {
    /// The sample of `point` in `frame` (`None` if missing or out of range).
    pub fn get(&self, frame: usize, point: usize) -> Option<PointSample> {
        if frame >= self.n_frames || point >= self.n_points {
            return None;
        }
        self.samples[frame * self.n_points + point]
    }

    /// Index of the point labelled `label` (exact match after trimming).
    pub fn index_of(&self, label: &str) -> Option<usize> {
        let label = label.trim();
        self.labels.iter().position(|l| l == label)
    }

    /// Per-frame positions of the point labelled `label`; `None` where the marker is missing.
    pub fn trajectory(&self, label: &str) -> Result<Vec<Option<[f32; 3]>>> {
        let p = self.index_of(label).ok_or_else(|| C3dError::MissingLabel {
            kind: "point",
            label: label.to_string(),
        })?;
        Ok((0..self.n_frames)
            .map(|f| self.samples[f * self.n_points + p].map(|s| s.xyz))
            .collect())
    }
}

/// All analog channels of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Analog {
    /// Labels (ANALOG:LABELS, LABELS2, …); empty where the file has fewer labels.
    pub labels: Vec<String>,
    /// Descriptions (ANALOG:DESCRIPTIONS…), possibly fewer than the channels.
    pub descriptions: Vec<String>,
    /// Units per channel (ANALOG:UNITS…), possibly fewer than the channels.
    pub units: Vec<String>,
    /// Sample rate in Hz (ANALOG:RATE, else frame rate × samples per frame).
    pub rate: f32,
    /// Samples per channel per 3-D frame.
    pub samples_per_frame: usize,
    /// Number of channels.
    pub n_channels: usize,
    /// Samples per channel (frames × samples per frame).
    pub n_samples: usize,
    /// Values in real units, sample-major (`sample * n_channels + channel`).
    pub values: Vec<f32>,
    /// Per-channel factor ANALOG:SCALE\[c\] · ANALOG:GEN_SCALE applied to the raw values.
    pub scale: Vec<f64>,
    /// Per-channel ANALOG:OFFSET\[c\] subtracted from the raw values.
    pub offset: Vec<f64>,
    /// ANALOG:FORMAT is `UNSIGNED`: integer raw values and offsets are unsigned 16-bit.
    pub unsigned: bool,
}

impl Analog {
    /// Index of the channel labelled `label`.
    pub fn index_of(&self, label: &str) -> Option<usize> {
        let label = label.trim();
        self.labels.iter().position(|l| l == label)
    }

    /// All samples of channel `channel` (empty if out of range).
    pub fn channel(&self, channel: usize) -> Vec<f32> {
        if channel >= self.n_channels {
            return Vec::new();
        }
        self.values
            .iter()
            .skip(channel)
            .step_by(self.n_channels)
            .copied()
            .collect()
    }

    /// All samples of the channel labelled `label`.
    pub fn channel_by_label(&self, label: &str) -> Result<Vec<f32>> {
        let c = self.index_of(label).ok_or_else(|| C3dError::MissingLabel {
            kind: "analog channel",
            label: label.to_string(),
        })?;
        Ok(self.channel(c))
    }
}

/// Where the data is and how to decode it (validated counts).
pub(crate) struct Layout {
    pub start: usize,
    pub storage: Storage,
    pub n_frames: usize,
    pub n_points: usize,
    pub point_scale: f32,
    pub n_channels: usize,
    pub samples_per_frame: usize,
    pub analog_scale: Vec<f64>,
    pub analog_offset: Vec<f64>,
    pub analog_unsigned: bool,
}

impl Layout {
    /// Values per frame, bytes per frame (checked).
    pub fn frame_bytes(&self) -> Option<usize> {
        let analog = self.n_channels.checked_mul(self.samples_per_frame)?;
        let values = self.n_points.checked_mul(4)?.checked_add(analog)?;
        values.checked_mul(self.storage.value_size())
    }
}

/// Decodes the data section. Checks that the whole section is present before allocating.
pub(crate) fn decode(bytes: Bytes<'_>, l: &Layout) -> Result<(Vec<Option<PointSample>>, Vec<f32>)> {
    let frame_bytes = l.frame_bytes().ok_or_else(|| C3dError::Invalid {
        what: "frame size".into(),
        offset: 0,
        reason: "point and analog counts overflow".into(),
    })?;
    let total = frame_bytes
        .checked_mul(l.n_frames)
        .ok_or_else(|| C3dError::Invalid {
            what: "data section size".into(),
            offset: l.start,
            reason: format!("{} frames of {frame_bytes} bytes overflow", l.n_frames),
        })?;
    let data = bytes.slice(
        l.start,
        total,
        &format!(
            "data section ({} frames of {frame_bytes} bytes)",
            l.n_frames
        ),
    )?;
    let mut points = Vec::with_capacity(l.n_frames * l.n_points);
    let n_analog = l.n_channels * l.samples_per_frame;
    let mut analog = Vec::with_capacity(l.n_frames * n_analog);
    if frame_bytes == 0 {
        return Ok((points, analog));
    }
    let p = bytes.processor;
    let abs_scale = l.point_scale.abs();
    for (f, frame) in data.chunks_exact(frame_bytes).enumerate() {
        let frame_at = l.start + f * frame_bytes;
        match l.storage {
            Storage::Int16 => {
                let (pt, an) = frame.split_at(l.n_points * 8);
                for c in pt.chunks_exact(8) {
                    let word = p.i16_from([c[6], c[7]]);
                    points.push(if word < 0 {
                        None
                    } else {
                        let v = |i: usize| p.i16_from([c[i], c[i + 1]]) as f32 * l.point_scale;
                        Some(PointSample {
                            xyz: [v(0), v(2), v(4)],
                            residual: (word & 0xff) as f32 * abs_scale,
                            cameras: (word >> 8) as u8,
                        })
                    });
                }
                for (i, c) in an.chunks_exact(2).enumerate() {
                    let ch = i % l.n_channels;
                    let raw = if l.analog_unsigned {
                        p.u16_from([c[0], c[1]]) as f64
                    } else {
                        p.i16_from([c[0], c[1]]) as f64
                    };
                    analog.push(((raw - l.analog_offset[ch]) * l.analog_scale[ch]) as f32);
                }
            }
            Storage::Float => {
                let (pt, an) = frame.split_at(l.n_points * 16);
                for (i, c) in pt.chunks_exact(16).enumerate() {
                    let at = frame_at + 16 * i;
                    let word = read_f32(p, &c[12..16]);
                    if !word.is_finite() {
                        return Err(C3dError::NonFinite {
                            what: "point residual",
                            offset: at + 12,
                        });
                    }
                    points.push(if word < 0.0 {
                        None
                    } else {
                        let xyz = [
                            read_f32(p, &c[0..4]),
                            read_f32(p, &c[4..8]),
                            read_f32(p, &c[8..12]),
                        ];
                        if let Some(k) = xyz.iter().position(|v| !v.is_finite()) {
                            return Err(C3dError::NonFinite {
                                what: "point coordinate",
                                offset: at + 4 * k,
                            });
                        }
                        let word = word.min(65535.0) as u32;
                        Some(PointSample {
                            xyz,
                            residual: (word & 0xff) as f32 * abs_scale,
                            cameras: ((word >> 8) & 0xff) as u8,
                        })
                    });
                }
                let an_at = frame_at + l.n_points * 16;
                for (i, c) in an.chunks_exact(4).enumerate() {
                    let ch = i % l.n_channels;
                    let raw = read_f32(p, c);
                    if !raw.is_finite() {
                        return Err(C3dError::NonFinite {
                            what: "analog sample",
                            offset: an_at + 4 * i,
                        });
                    }
                    let v = ((raw as f64 - l.analog_offset[ch]) * l.analog_scale[ch]) as f32;
                    if !v.is_finite() {
                        return Err(C3dError::NonFinite {
                            what: "scaled analog sample",
                            offset: an_at + 4 * i,
                        });
                    }
                    analog.push(v);
                }
            }
        }
    }
    Ok((points, analog))
}

#[inline]
fn read_f32(p: Processor, c: &[u8]) -> f32 {
    p.f32_from([c[0], c[1], c[2], c[3]])
}
