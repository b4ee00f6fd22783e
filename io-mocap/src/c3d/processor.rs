//! Byte order and floating-point format of the three C3D processor types.
//!
//! | processor | byte 4 of the parameter header | integers | floats |
//! |---|---|---|---|
//! | Intel | 84 | little-endian | IEEE 754, little-endian |
//! | DEC (VAX) | 85 | little-endian | VAX F_floating, 16-bit words little-endian |
//! | MIPS (SGI) | 86 | big-endian | IEEE 754, big-endian |
//!
//! A VAX F_floating number with sign `s`, 8-bit exponent `e` and 23-bit fraction `f` is
//! `(-1)^s · (0.5 + f/2^24) · 2^(e−128)` for `e ≠ 0`, and zero for `e = 0`. Its first 16-bit word
//! holds sign, exponent and the top 7 fraction bits; the second word the low 16 fraction bits.
//! Read as an IEEE bit pattern with the two words swapped, the same bits mean
//! `(1 + f/2^23) · 2^(e−127)`, which is 4 times the VAX value.

use super::error::{C3dError, Result};

/// The processor type that wrote a C3D file: decides byte order and float format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Processor {
    /// Intel: little-endian integers, IEEE little-endian floats (code 84).
    Intel,
    /// DEC VAX: little-endian integers, VAX F_floating floats (code 85).
    Dec,
    /// MIPS/SGI: big-endian integers and IEEE floats (code 86).
    Mips,
}

impl Processor {
    /// All three processor types.
    pub const ALL: [Processor; 3] = [Processor::Intel, Processor::Dec, Processor::Mips];

    /// The processor from byte 4 of the parameter header (84, 85, 86); `offset` is that
    /// byte's position, used in the error.
    pub fn from_code(value: u8, offset: usize) -> Result<Processor> {
        match value {
            84 => Ok(Processor::Intel),
            85 => Ok(Processor::Dec),
            86 => Ok(Processor::Mips),
            _ => Err(C3dError::UnknownProcessor { value, offset }),
        }
    }

    /// The code written in byte 4 of the parameter header (83 + type).
    pub fn code(self) -> u8 {
        match self {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }

    /// Decodes a 16-bit unsigned integer.
    #[inline]
    pub fn u16_from(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }

    /// Decodes a 16-bit signed integer.
    #[inline]
    pub fn i16_from(self, b: [u8; 2]) -> i16 {
        self.u16_from(b) as i16
    }

    /// Decodes a 32-bit float.
    #[inline]
    pub fn f32_from(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_to_f32(b),
        }
    }

    /// Encodes a 16-bit unsigned integer.
    #[inline]
    pub fn u16_to(self, v: u16) -> [u8; 2] {
        match self {
            Processor::Mips => v.to_be_bytes(),
            _ => v.to_le_bytes(),
        }
    }

    /// Encodes a 16-bit signed integer.
    #[inline]
    pub fn i16_to(self, v: i16) -> [u8; 2] {
        self.u16_to(v as u16)
    }

    /// Encodes a 32-bit float. For DEC, values too large for VAX F_floating (|v| ≥ 2^127) and
    /// non-finite values are errors; values too small (|v| < 2^−129) become zero.
    pub fn f32_to(self, v: f32) -> Result<[u8; 4]> {
        match self {
            Processor::Intel => Ok(v.to_le_bytes()),
            Processor::Mips => Ok(v.to_be_bytes()),
            Processor::Dec => f32_to_dec(v),
        }
    }
}

/// Converts the 4 bytes of a DEC (VAX F_floating) number, as stored in the file, to an IEEE
/// `f32`: `(-1)^s · (0.5 + f/2^24) · 2^(e−128)`, zero when the exponent field `e` is 0 (the VAX
/// "reserved operand" with sign set and `e = 0` also reads as zero).
pub fn dec_to_f32(b: [u8; 4]) -> f32 {
    let hi = u16::from_le_bytes([b[0], b[1]]) as u32;
    let lo = u16::from_le_bytes([b[2], b[3]]) as u32;
    let bits = (hi << 16) | lo;
    let exponent = (bits >> 23) & 0xff;
    if exponent == 0 {
        return 0.0;
    }
    if exponent > 2 && exponent < 255 {
        // The IEEE pattern is normal and the division by 4 stays normal: exact.
        f32::from_bits(bits) / 4.0
    } else {
        // The result is an IEEE subnormal, or the IEEE pattern would be inf/NaN (e = 255):
        // compute in f64 (rounds once to f32).
        let sign = if bits >> 31 == 1 { -1.0 } else { 1.0 };
        let fraction = (bits & 0x7f_ffff) as f64;
        let value = sign * (0.5 + fraction / 16_777_216.0) * 2f64.powi(exponent as i32 - 128);
        value as f32
    }
}

/// Converts an IEEE `f32` to the 4 bytes of a DEC (VAX F_floating) number (inverse of
/// [`dec_to_f32`], exact for every normal `f32` with |v| < 2^127).
pub fn f32_to_dec(v: f32) -> Result<[u8; 4]> {
    if !v.is_finite() {
        return Err(C3dError::Write(format!(
            "{v} has no DEC (VAX F_floating) representation"
        )));
    }
    if v == 0.0 {
        return Ok([0; 4]);
    }
    // v = m · 2^k with m in [0.5, 1): e = k + 128, f = (m − 0.5)·2^24.
    let x = v.abs() as f64;
    let mut k = x.log2().floor() as i32 + 1;
    let mut m = x / 2f64.powi(k);
    if m >= 1.0 {
        m /= 2.0;
        k += 1;
    } else if m < 0.5 {
        m *= 2.0;
        k -= 1;
    }
    let e = k + 128;
    if e > 255 {
        return Err(C3dError::Write(format!(
            "{v} is too large for DEC (VAX F_floating)"
        )));
    }
    if e < 1 {
        return Ok([0; 4]);
    }
    let mut fraction = ((m - 0.5) * 16_777_216.0).round() as u32;
    let mut e = e as u32;
    if fraction >= 1 << 23 {
        fraction = 0;
        e += 1;
        if e > 255 {
            return Err(C3dError::Write(format!(
                "{v} is too large for DEC (VAX F_floating)"
            )));
        }
    }
    let sign = if v < 0.0 { 1u32 << 31 } else { 0 };
    let bits = sign | (e << 23) | fraction;
    let hi = ((bits >> 16) as u16).to_le_bytes();
    let lo = (bits as u16).to_le_bytes();
    Ok([hi[0], hi[1], lo[0], lo[1]])
}

/// A bounds-checked view of the file bytes that decodes with one processor's conventions.
#[derive(Clone, Copy)]
pub(crate) struct Bytes<'a> {
    pub data: &'a [u8],
    pub processor: Processor,
}

impl<'a> Bytes<'a> {
    /// `len` bytes at `offset`, or a `Truncated` error naming `what`.
    #[inline]
    pub fn slice(&self, offset: usize, len: usize, what: &str) -> Result<&'a [u8]> {
        match offset.checked_add(len) {
            Some(end) if end <= self.data.len() => Ok(&self.data[offset..end]),
            _ => Err(C3dError::Truncated {
                what: what.to_string(),
                offset,
                needed: len,
                available: self.data.len().saturating_sub(offset),
            }),
        }
    }

    /// One byte.
    pub fn u8(&self, offset: usize, what: &str) -> Result<u8> {
        Ok(self.slice(offset, 1, what)?[0])
    }

    /// A 16-bit unsigned integer.
    pub fn u16(&self, offset: usize, what: &str) -> Result<u16> {
        let s = self.slice(offset, 2, what)?;
        Ok(self.processor.u16_from([s[0], s[1]]))
    }

    /// A 32-bit float.
    pub fn f32(&self, offset: usize, what: &str) -> Result<f32> {
        let s = self.slice(offset, 4, what)?;
        Ok(self.processor.f32_from([s[0], s[1], s[2], s[3]]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_one_is_0x4080_0x0000() {
        // VAX F_floating 1.0 = 0.5 · 2^1: exponent 129, fraction 0 → first word 0x4080.
        assert_eq!(dec_to_f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        assert_eq!(f32_to_dec(1.0).unwrap(), [0x80, 0x40, 0x00, 0x00]);
        // −2.5 = −0.625 · 2^2: exponent 130 = 0x82, fraction 0.125·2^24 = 0x200000.
        // bits = 1 | 1000_0010 | 010_0000_0000... = 0xC120_0000 → words 0xC120, 0x0000.
        assert_eq!(dec_to_f32([0x20, 0xC1, 0x00, 0x00]), -2.5);
        assert_eq!(f32_to_dec(-2.5).unwrap(), [0x20, 0xC1, 0x00, 0x00]);
        assert_eq!(dec_to_f32([0, 0, 0, 0]), 0.0);
    }

    #[test]
    fn dec_round_trips_normal_floats() {
        let mut x = 1.234_567e-37f32;
        while x < 1.0e37 {
            for v in [x, -x, x * 1.000_001] {
                assert_eq!(dec_to_f32(f32_to_dec(v).unwrap()), v, "{v}");
            }
            x *= 3.7;
        }
        // Exponent field 255 is a valid VAX exponent (an IEEE inf/NaN pattern).
        for v in [1.5e38f32, -1.0e38] {
            assert_eq!(dec_to_f32(f32_to_dec(v).unwrap()), v, "{v}");
        }
        assert!(f32_to_dec(f32::NAN).is_err());
        assert!(f32_to_dec(3.0e38).is_err());
    }

    #[test]
    fn integer_byte_orders() {
        assert_eq!(Processor::Intel.i16_from([0xfe, 0xff]), -2);
        assert_eq!(Processor::Dec.i16_from([0xfe, 0xff]), -2);
        assert_eq!(Processor::Mips.i16_from([0xff, 0xfe]), -2);
        assert_eq!(Processor::Mips.f32_from(1.5f32.to_be_bytes()), 1.5);
        for p in Processor::ALL {
            assert_eq!(Processor::from_code(p.code(), 0).unwrap(), p);
            assert_eq!(p.u16_from(p.u16_to(0xabcd)), 0xabcd);
        }
        assert!(Processor::from_code(83, 7).is_err());
    }
}
