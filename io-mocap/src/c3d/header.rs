//! The 512-byte C3D header (block 1).
//!
//! Byte offsets of the fields (16-bit words unless noted):
//! 0 first parameter block (byte), 1 key 0x50 (byte), 2 number of 3-D points, 4 analog
//! measurements per 3-D frame (all channels), 6 first frame, 8 last frame, 10 maximum
//! interpolation gap, 12 scale (float; negative = float storage), 16 first data block,
//! 18 analog samples per 3-D frame (per channel), 20 frame rate (float), 294 label/range key
//! 12345, 296 label/range block, 298 key 12345 for 4-character event labels, 300 number of
//! events (≤ 18), 304 event times (18 floats, s), 376 event display flags (18 bytes),
//! 396 event labels (18 × 4 characters).

use super::error::{C3dError, Result};
use super::processor::{Bytes, Processor};

/// Size of a C3D block in bytes.
pub const BLOCK: usize = 512;
/// The most events the header can hold.
pub const MAX_HEADER_EVENTS: usize = 18;

/// One event stored in the header.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderEvent {
    /// Up to 4 characters, trailing spaces and NULs removed.
    pub label: String,
    /// Time in seconds from the start of the trial.
    pub time: f32,
    /// Display flag (0 = off).
    pub display: bool,
}

/// The C3D header fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Block number (1-based) where the parameter section starts.
    pub parameter_block: u8,
    /// Number of 3-D points per frame.
    pub point_count: u16,
    /// Analog measurements per 3-D frame, summed over channels.
    pub analog_per_frame: u16,
    /// First frame number (1-based).
    pub first_frame: u16,
    /// Last frame number.
    pub last_frame: u16,
    /// Maximum interpolation gap in frames.
    pub max_gap: u16,
    /// Point scale factor; negative means float storage.
    pub scale: f32,
    /// Block number (1-based) where the data section starts.
    pub data_start_block: u16,
    /// Analog samples per channel per 3-D frame.
    pub analog_samples_per_frame: u16,
    /// 3-D frame rate in Hz.
    pub frame_rate: f32,
    /// Events stored in the header (at most 18).
    pub events: Vec<HeaderEvent>,
}

fn trimmed(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .trim_end_matches([' ', '\0'])
        .to_string()
}

impl Header {
    /// Parses the header from the whole file with the processor's conventions.
    pub(crate) fn parse(bytes: Bytes<'_>) -> Result<Header> {
        bytes.slice(0, BLOCK, "header block")?;
        let parameter_block = bytes.u8(0, "parameter block number")?;
        let n_events_raw = bytes.u16(300, "number of events")?;
        let n_events = (n_events_raw as usize).min(MAX_HEADER_EVENTS);
        let mut events = Vec::with_capacity(n_events);
        for i in 0..n_events {
            let time = bytes.f32(304 + 4 * i, "event time")?;
            if !time.is_finite() {
                return Err(C3dError::NonFinite {
                    what: "header event time",
                    offset: 304 + 4 * i,
                });
            }
            events.push(HeaderEvent {
                label: trimmed(bytes.slice(396 + 4 * i, 4, "event label")?),
                time,
                display: bytes.u8(376 + i, "event display flag")? != 0,
            });
        }
        let scale = bytes.f32(12, "header scale")?;
        let frame_rate = bytes.f32(20, "header frame rate")?;
        for (v, offset, what) in [
            (scale, 12, "header scale"),
            (frame_rate, 20, "header frame rate"),
        ] {
            if !v.is_finite() {
                return Err(C3dError::NonFinite { what, offset });
            }
        }
        Ok(Header {
            parameter_block,
            point_count: bytes.u16(2, "point count")?,
            analog_per_frame: bytes.u16(4, "analog measurements per frame")?,
            first_frame: bytes.u16(6, "first frame")?,
            last_frame: bytes.u16(8, "last frame")?,
            max_gap: bytes.u16(10, "maximum interpolation gap")?,
            scale,
            data_start_block: bytes.u16(16, "data start block")?,
            analog_samples_per_frame: bytes.u16(18, "analog samples per frame")?,
            frame_rate,
            events,
        })
    }

    /// Encodes the header as one 512-byte block.
    pub(crate) fn write(&self, processor: Processor) -> Result<Vec<u8>> {
        let mut b = vec![0u8; BLOCK];
        b[0] = self.parameter_block;
        b[1] = 0x50;
        let put16 = |b: &mut [u8], at: usize, v: u16| {
            b[at..at + 2].copy_from_slice(&processor.u16_to(v));
        };
        put16(&mut b, 2, self.point_count);
        put16(&mut b, 4, self.analog_per_frame);
        put16(&mut b, 6, self.first_frame);
        put16(&mut b, 8, self.last_frame);
        put16(&mut b, 10, self.max_gap);
        b[12..16].copy_from_slice(&processor.f32_to(self.scale)?);
        put16(&mut b, 16, self.data_start_block);
        put16(&mut b, 18, self.analog_samples_per_frame);
        b[20..24].copy_from_slice(&processor.f32_to(self.frame_rate)?);
        if self.events.len() > MAX_HEADER_EVENTS {
            return Err(C3dError::Write(format!(
                "{} header events (at most {MAX_HEADER_EVENTS})",
                self.events.len()
            )));
        }
        put16(&mut b, 298, 12345);
        put16(&mut b, 300, self.events.len() as u16);
        for (i, e) in self.events.iter().enumerate() {
            b[304 + 4 * i..308 + 4 * i].copy_from_slice(&processor.f32_to(e.time)?);
            b[376 + i] = e.display as u8;
            let mut label = [b' '; 4];
            for (dst, src) in label.iter_mut().zip(e.label.bytes()) {
                *dst = src;
            }
            b[396 + 4 * i..400 + 4 * i].copy_from_slice(&label);
        }
        Ok(b)
    }
}
