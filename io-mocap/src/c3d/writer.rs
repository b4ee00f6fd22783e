//! A small C3D writer: any recording in any processor format and storage type.

use super::C3d;
use super::data::{PointSample, Storage};
use super::error::{C3dError, Result};
use super::header::{BLOCK, Header};
use super::params::{ParamData, Parameter};
use super::processor::Processor;

/// Largest integer magnitude used when choosing a scale for integer storage.
const INT_RANGE: f64 = 32000.0;

/// Writes `c3d` as a C3D file with the given processor format and storage type.
///
/// Parameters are copied, with these updated to describe the written data: POINT:SCALE,
/// POINT:USED, POINT:DATA_START, POINT:FRAMES, ANALOG:USED, and for the analog encoding
/// ANALOG:SCALE, ANALOG:OFFSET, ANALOG:GEN_SCALE, ANALOG:FORMAT.
///
/// - Float storage writes values as they are (POINT:SCALE = −|scale|; analog scale 1,
///   offset 0), so reading back gives the same `f32` values (DEC flushes |v| < 2^−129 to 0).
/// - Integer storage keeps the recording's own scales when it was integer-stored and every
///   value still fits; otherwise it picks POINT:SCALE = max |coordinate| / 32000 and, per
///   channel, ANALOG:SCALE = max |value| / 32000, so reading back is exact to half a
///   quantisation step.
/// - Residuals are stored as `round(residual / |scale|)` clamped to 255, camera masks in the
///   high byte (in integer storage only 7 bits fit: the top bit is the missing flag); missing
///   markers are written as `0, 0, 0, −1`.
/// - More than 65535 frames are described by TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD.
pub fn write_c3d(c3d: &C3d, processor: Processor, storage: Storage) -> Result<Vec<u8>> {
    let points = &c3d.points;
    let analog = &c3d.analog;
    if points.samples.len() != points.n_frames * points.n_points {
        return Err(C3dError::Write(format!(
            "{} point samples for {} frames × {} points",
            points.samples.len(),
            points.n_frames,
            points.n_points
        )));
    }
    let n_analog = analog.n_channels * analog.samples_per_frame;
    if analog.values.len() != points.n_frames * n_analog {
        return Err(C3dError::Write(format!(
            "{} analog values for {} frames × {n_analog} values",
            analog.values.len(),
            points.n_frames
        )));
    }
    let point_count = u16::try_from(points.n_points)
        .map_err(|_| C3dError::Write(format!("{} points (at most 65535)", points.n_points)))?;
    let analog_per_frame = u16::try_from(n_analog).map_err(|_| {
        C3dError::Write(format!(
            "{n_analog} analog values per frame (at most 65535)"
        ))
    })?;

    let valid: Vec<&PointSample> = points.samples.iter().flatten().collect();
    let max_coord = valid
        .iter()
        .flat_map(|s| s.xyz)
        .fold(0.0f64, |m, v| m.max((v as f64).abs()));
    let point_scale: f32 = match storage {
        Storage::Float => {
            -(if points.scale != 0.0 {
                points.scale.abs()
            } else {
                1.0
            })
        }
        Storage::Int16 => {
            if c3d.storage == Storage::Int16
                && points.scale > 0.0
                && max_coord / points.scale as f64 <= 32767.0
            {
                points.scale
            } else if max_coord > 0.0 {
                (max_coord / INT_RANGE) as f32
            } else {
                1.0
            }
        }
    };

    // Analog encoding: per-channel factor and offset such that value = (raw − offset) · factor.
    let mut params = c3d.parameters.clone();
    let nc = analog.n_channels;
    let (a_scale, a_offset, a_unsigned) = match storage {
        Storage::Float => (vec![1.0f64; nc], vec![0.0f64; nc], false),
        Storage::Int16 => {
            let fits = |c: usize| {
                let (s, o) = (analog.scale[c], analog.offset[c]);
                s != 0.0
                    && channel_values(analog, c).all(|v| {
                        let raw = (v as f64 / s + o).round();
                        if analog.unsigned {
                            (0.0..=65535.0).contains(&raw)
                        } else {
                            (-32768.0..=32767.0).contains(&raw)
                        }
                    })
            };
            if c3d.storage == Storage::Int16
                && analog.scale.len() == nc
                && analog.offset.len() == nc
                && (0..nc).all(fits)
            {
                (analog.scale.clone(), analog.offset.clone(), analog.unsigned)
            } else {
                let s: Vec<f64> = (0..nc)
                    .map(|c| {
                        let m =
                            channel_values(analog, c).fold(0.0f64, |m, v| m.max((v as f64).abs()));
                        // The reader sees the f32 value; encode with exactly that.
                        if m > 0.0 {
                            (m / INT_RANGE) as f32 as f64
                        } else {
                            1.0
                        }
                    })
                    .collect();
                (s, vec![0.0; nc], false)
            }
        }
    };
    let keep_analog_params =
        storage == Storage::Int16 && a_scale == analog.scale && a_offset == analog.offset;
    if nc > 0 && !keep_analog_params {
        let dims = vec![u8::try_from(nc).map_err(|_| {
            C3dError::Write(format!(
                "{nc} analog channels need a scale array longer than 255"
            ))
        })?];
        params.set(
            "ANALOG",
            Parameter::new(
                "SCALE",
                dims.clone(),
                ParamData::Float(a_scale.iter().map(|&s| s as f32).collect()),
            ),
        );
        params.set(
            "ANALOG",
            Parameter::new("OFFSET", dims, ParamData::Int16(vec![0; nc])),
        );
        params.set(
            "ANALOG",
            Parameter::new("GEN_SCALE", vec![], ParamData::Float(vec![1.0])),
        );
        params.set(
            "ANALOG",
            Parameter::strings("FORMAT", &["SIGNED".to_string()])?,
        );
    }
    if nc > 0 || params.group("ANALOG").is_some() {
        params.set(
            "ANALOG",
            Parameter::new("USED", vec![], ParamData::Int16(vec![nc as i16])),
        );
    }
    params.set(
        "POINT",
        Parameter::new("SCALE", vec![], ParamData::Float(vec![point_scale])),
    );
    params.set(
        "POINT",
        Parameter::new("USED", vec![], ParamData::Int16(vec![point_count as i16])),
    );
    params.set(
        "POINT",
        Parameter::new("RATE", vec![], ParamData::Float(vec![points.rate])),
    );

    let first = points.first_frame.max(1);
    let last = first as u64 + points.n_frames as u64 - 1;
    let (header_first, header_last) = if points.n_frames == 0 {
        (first.min(65535) as u16, first.min(65535) as u16 - 1)
    } else if last <= 65535 {
        (first as u16, last as u16)
    } else {
        let last = u32::try_from(last).map_err(|_| C3dError::Write("too many frames".into()))?;
        let words = |v: u32| ParamData::Int16(vec![v as u16 as i16, (v >> 16) as u16 as i16]);
        params.set(
            "TRIAL",
            Parameter::new("ACTUAL_START_FIELD", vec![2], words(first)),
        );
        params.set(
            "TRIAL",
            Parameter::new("ACTUAL_END_FIELD", vec![2], words(last)),
        );
        (first.min(65535) as u16, 65535)
    };
    params.set(
        "POINT",
        Parameter::new(
            "FRAMES",
            vec![],
            ParamData::Int16(vec![points.n_frames.min(65535) as u16 as i16]),
        ),
    );
    // DATA_START has a fixed size, so the section size does not depend on its value.
    params.set(
        "POINT",
        Parameter::new("DATA_START", vec![], ParamData::Int16(vec![0])),
    );
    let param_blocks = params.write(processor)?.len() / BLOCK;
    let data_start = 2 + param_blocks;
    let data_start = u16::try_from(data_start)
        .map_err(|_| C3dError::Write("data start block beyond 65535".into()))?;
    params.set(
        "POINT",
        Parameter::new(
            "DATA_START",
            vec![],
            ParamData::Int16(vec![data_start as i16]),
        ),
    );
    let param_bytes = params.write(processor)?;

    let header = Header {
        parameter_block: 2,
        point_count,
        analog_per_frame,
        first_frame: header_first,
        last_frame: header_last,
        max_gap: c3d.header.max_gap,
        scale: point_scale,
        data_start_block: data_start,
        analog_samples_per_frame: if nc == 0 {
            0
        } else {
            analog.samples_per_frame as u16
        },
        frame_rate: points.rate,
        events: c3d.header.events.clone(),
    };
    let mut out = header.write(processor)?;
    out.extend(param_bytes);

    let abs_scale = point_scale.abs();
    let residual_byte =
        |s: &PointSample| ((s.residual / abs_scale).round() as i64).clamp(0, 255) as i32;
    for f in 0..points.n_frames {
        for s in &points.samples[f * points.n_points..(f + 1) * points.n_points] {
            match storage {
                Storage::Float => match s {
                    Some(s) => {
                        for v in s.xyz {
                            out.extend(processor.f32_to(v)?);
                        }
                        let word = (s.cameras as i32) << 8 | residual_byte(s);
                        out.extend(processor.f32_to(word as f32)?);
                    }
                    None => {
                        for v in [0.0, 0.0, 0.0, -1.0] {
                            out.extend(processor.f32_to(v)?);
                        }
                    }
                },
                Storage::Int16 => match s {
                    Some(s) => {
                        for v in s.xyz {
                            let raw = (v as f64 / point_scale as f64).round();
                            if !(-32768.0..=32767.0).contains(&raw) {
                                return Err(C3dError::Write(format!(
                                    "coordinate {v} does not fit 16 bits at scale {point_scale}"
                                )));
                            }
                            out.extend(processor.i16_to(raw as i16));
                        }
                        let word = ((s.cameras & 0x7f) as i32) << 8 | residual_byte(s);
                        out.extend(processor.i16_to(word as i16));
                    }
                    None => {
                        for v in [0i16, 0, 0, -1] {
                            out.extend(processor.i16_to(v));
                        }
                    }
                },
            }
        }
        for (i, &v) in analog.values[f * n_analog..(f + 1) * n_analog]
            .iter()
            .enumerate()
        {
            let c = i % nc;
            match storage {
                Storage::Float => out.extend(processor.f32_to(v)?),
                Storage::Int16 => {
                    let raw = (v as f64 / a_scale[c] + a_offset[c]).round();
                    let bytes = if a_unsigned {
                        processor.u16_to(raw.clamp(0.0, 65535.0) as u16)
                    } else {
                        processor.i16_to(raw.clamp(-32768.0, 32767.0) as i16)
                    };
                    out.extend(bytes);
                }
            }
        }
    }
    let padded = out.len().div_ceil(BLOCK) * BLOCK;
    out.resize(padded, 0);
    Ok(out)
}

fn channel_values(analog: &super::Analog, c: usize) -> impl Iterator<Item = f32> + '_ {
    analog
        .values
        .iter()
        .skip(c)
        .step_by(analog.n_channels.max(1))
        .copied()
}
