//! The parameter section: groups and typed, multi-dimensional parameters.
//!
//! The section starts at block `header.parameter_block` with a 4-byte header
//! (reserved, key 0x50, number of parameter blocks, processor type 83 + n). Records follow:
//!
//! - byte 0: name length `n` as a signed byte; negative means *locked*; 0 ends the section;
//! - byte 1: group id as a signed byte: negative for a group record, positive for a parameter
//!   of the group with that (absolute) id;
//! - `n` name characters, then a 16-bit offset from this word to the next record (0 = last);
//! - a group continues with a description (length byte + characters);
//! - a parameter continues with its type (−1 char, 1 byte, 2 int16, 4 float; |type| is the
//!   element size), the number of dimensions `d`, `d` dimension bytes, the data
//!   (∏ dimensions elements, first dimension varying fastest), then a description.

use super::error::{C3dError, Result, shown_bytes, shown_dims};
use super::processor::{Bytes, Processor};

/// The typed values of one parameter, first dimension varying fastest.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamData {
    /// Characters (type −1).
    Char(Vec<u8>),
    /// Bytes (type 1).
    Byte(Vec<u8>),
    /// 16-bit integers (type 2). Some writers store unsigned counts here; see
    /// [`Parameter::as_u16s`].
    Int16(Vec<i16>),
    /// 32-bit floats (type 4).
    Float(Vec<f32>),
}

impl ParamData {
    /// The type code written in the file (−1, 1, 2, 4).
    pub fn type_code(&self) -> i8 {
        match self {
            ParamData::Char(_) => -1,
            ParamData::Byte(_) => 1,
            ParamData::Int16(_) => 2,
            ParamData::Float(_) => 4,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            ParamData::Char(v) | ParamData::Byte(v) => v.len(),
            ParamData::Int16(v) => v.len(),
            ParamData::Float(v) => v.len(),
        }
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One parameter of a group.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name (trailing spaces removed).
    pub name: String,
    /// Description.
    pub description: String,
    /// Locked flag (negative name length in the file).
    pub locked: bool,
    /// Dimensions, first varying fastest; empty for a scalar.
    pub dims: Vec<u8>,
    /// Values.
    pub data: ParamData,
}

impl Parameter {
    /// Builds an unlocked parameter without description.
    pub fn new(name: &str, dims: Vec<u8>, data: ParamData) -> Parameter {
        Parameter {
            name: name.to_string(),
            description: String::new(),
            locked: false,
            dims,
            data,
        }
    }

    /// A character parameter holding `strings`, each padded to the longest (dims `[len, n]`).
    pub fn strings(name: &str, strings: &[String]) -> Result<Parameter> {
        let len = strings.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
        if len > 255 || strings.len() > 255 {
            return Err(C3dError::Write(format!(
                "parameter {name}: {} strings of up to {len} characters do not fit dimensions of 255",
                strings.len()
            )));
        }
        let mut data = Vec::with_capacity(len * strings.len());
        for s in strings {
            data.extend(s.bytes());
            data.extend(std::iter::repeat_n(b' ', len - s.len()));
        }
        Ok(Parameter::new(
            name,
            vec![len as u8, strings.len() as u8],
            ParamData::Char(data),
        ))
    }

    /// The values as `f64` (characters give nothing).
    pub fn as_f64s(&self) -> Vec<f64> {
        match &self.data {
            ParamData::Char(_) => Vec::new(),
            ParamData::Byte(v) => v.iter().map(|&x| x as f64).collect(),
            ParamData::Int16(v) => v.iter().map(|&x| x as f64).collect(),
            ParamData::Float(v) => v.iter().map(|&x| x as f64).collect(),
        }
    }

    /// The first value as `f64`.
    pub fn first_f64(&self) -> Option<f64> {
        match &self.data {
            ParamData::Char(_) => None,
            ParamData::Byte(v) => v.first().map(|&x| x as f64),
            ParamData::Int16(v) => v.first().map(|&x| x as f64),
            ParamData::Float(v) => v.first().map(|&x| x as f64),
        }
    }

    /// 16-bit integer values reinterpreted as unsigned (counts above 32767 are commonly stored
    /// this way); bytes are widened; other types give nothing.
    pub fn as_u16s(&self) -> Vec<u16> {
        match &self.data {
            ParamData::Int16(v) => v.iter().map(|&x| x as u16).collect(),
            ParamData::Byte(v) => v.iter().map(|&x| x as u16).collect(),
            _ => Vec::new(),
        }
    }

    /// Character data split into strings along the first dimension, trailing spaces and NULs
    /// removed. A scalar or 1-D character parameter is one string.
    pub fn as_strings(&self) -> Vec<String> {
        let ParamData::Char(bytes) = &self.data else {
            return Vec::new();
        };
        let width = match self.dims.len() {
            0 | 1 => bytes.len().max(1),
            _ => (self.dims[0] as usize).max(1),
        };
        bytes
            .chunks(width)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_end_matches([' ', '\0'])
                    .to_string()
            })
            .collect()
    }
}

/// A parameter group.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Group id (positive; stored negated in the group record).
    pub id: u8,
    /// Name (e.g. `POINT`).
    pub name: String,
    /// Description.
    pub description: String,
    /// Locked flag.
    pub locked: bool,
    /// Parameters in file order.
    pub parameters: Vec<Parameter>,
}

/// All groups of a file. Lookups ignore ASCII case.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Parameters {
    /// Groups in file order. Parameters whose group record is missing are kept in a group with
    /// an empty name.
    pub groups: Vec<Group>,
}

impl Parameters {
    /// The group called `name`.
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.name.eq_ignore_ascii_case(name))
    }

    /// The parameter `group:name`.
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.group(group)?
            .parameters
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(name))
    }

    /// Replaces (keeping its description and lock) or adds the parameter `group:param.name`,
    /// creating the group if needed.
    pub fn set(&mut self, group: &str, param: Parameter) {
        let gi = match self
            .groups
            .iter()
            .position(|g| g.name.eq_ignore_ascii_case(group))
        {
            Some(i) => i,
            None => {
                let id = (1..=127u8)
                    .find(|id| self.groups.iter().all(|g| g.id != *id))
                    .unwrap_or(127);
                self.groups.push(Group {
                    id,
                    name: group.to_string(),
                    description: String::new(),
                    locked: false,
                    parameters: Vec::new(),
                });
                self.groups.len() - 1
            }
        };
        let params = &mut self.groups[gi].parameters;
        match params
            .iter_mut()
            .find(|p| p.name.eq_ignore_ascii_case(&param.name))
        {
            Some(p) => {
                p.dims = param.dims;
                p.data = param.data;
            }
            None => params.push(param),
        }
    }

    /// Removes the parameter `group:name` if present.
    pub fn remove(&mut self, group: &str, name: &str) {
        if let Some(g) = self
            .groups
            .iter_mut()
            .find(|g| g.name.eq_ignore_ascii_case(group))
        {
            g.parameters.retain(|p| !p.name.eq_ignore_ascii_case(name));
        }
    }

    /// Parses the parameter records in `bytes.data[start..end]` (`start` is just after the
    /// 4-byte parameter header).
    pub(crate) fn parse(bytes: Bytes<'_>, start: usize, end: usize) -> Result<Parameters> {
        let end = end.min(bytes.data.len());
        let section = Bytes {
            data: &bytes.data[..end],
            processor: bytes.processor,
        };
        let mut groups: Vec<Group> = Vec::new();
        let mut pending: Vec<(u8, Parameter)> = Vec::new();
        let mut pos = start;
        while pos + 2 <= end {
            let name_len = section.u8(pos, "parameter name length")? as i8;
            let id = section.u8(pos + 1, "parameter group id")? as i8;
            if name_len == 0 || id == 0 {
                break;
            }
            let locked = name_len < 0;
            let n = name_len.unsigned_abs() as usize;
            let raw_name = section.slice(pos + 2, n, "parameter name")?;
            let name = lossy(raw_name);
            let offset_pos = pos + 2 + n;
            let next = section.u16(offset_pos, "offset to next parameter record")? as usize;
            let body = offset_pos + 2;
            if id < 0 {
                let (description, _) = description(section, body)?;
                groups.push(Group {
                    id: id.unsigned_abs(),
                    name,
                    description,
                    locked,
                    parameters: Vec::new(),
                });
            } else {
                let param = parse_parameter(section, pos, body, raw_name, name, locked)?;
                pending.push((id as u8, param));
            }
            if next == 0 {
                break;
            }
            pos = offset_pos + next;
        }
        // The first group record with each id takes that id's parameters (ids are 1..=127): an
        // index by id keeps this linear however many group records and parameters there are.
        let mut by_id: [Option<usize>; 128] = [None; 128];
        for (i, g) in groups.iter().enumerate() {
            let slot = &mut by_id[g.id as usize & 127];
            if slot.is_none() {
                *slot = Some(i);
            }
        }
        for (id, param) in pending {
            let slot = &mut by_id[id as usize & 127];
            match *slot {
                Some(i) => groups[i].parameters.push(param),
                None => {
                    *slot = Some(groups.len());
                    groups.push(Group {
                        id,
                        name: String::new(),
                        description: String::new(),
                        locked: false,
                        parameters: vec![param],
                    });
                }
            }
        }
        Ok(Parameters { groups })
    }

    /// Encodes the parameter section (header + records, padded to whole blocks).
    pub(crate) fn write(&self, processor: Processor) -> Result<Vec<u8>> {
        let mut out = vec![1u8, 0x50, 0, processor.code()];
        let mut records: Vec<Vec<u8>> = Vec::new();
        for g in &self.groups {
            if g.id == 0 || g.id > 127 {
                return Err(C3dError::Write(format!(
                    "group {:?} has id {} (must be 1..=127)",
                    g.name, g.id
                )));
            }
            let mut r = name_bytes(&g.name, g.locked, -(g.id as i8))?;
            let desc = desc_bytes(&g.description)?;
            r.extend([0, 0]);
            r.extend(desc);
            records.push(r);
            for p in &g.parameters {
                let mut r = name_bytes(&p.name, p.locked, g.id as i8)?;
                r.extend([0, 0]);
                r.push(p.data.type_code() as u8);
                r.push(p.dims.len() as u8);
                r.extend(&p.dims);
                let count: usize = p.dims.iter().map(|&d| d as usize).product();
                if count != p.data.len() {
                    return Err(C3dError::Write(format!(
                        "parameter {}:{} has dimensions {:?} but {} values",
                        g.name,
                        p.name,
                        p.dims,
                        p.data.len()
                    )));
                }
                match &p.data {
                    ParamData::Char(v) | ParamData::Byte(v) => r.extend(v),
                    ParamData::Int16(v) => v.iter().for_each(|&x| r.extend(processor.i16_to(x))),
                    ParamData::Float(v) => {
                        for &x in v {
                            r.extend(processor.f32_to(x)?);
                        }
                    }
                }
                r.extend(desc_bytes(&p.description)?);
                records.push(r);
            }
        }
        let n_records = records.len();
        for (i, mut r) in records.into_iter().enumerate() {
            let name_len = (r[0] as i8).unsigned_abs() as usize;
            let offset_pos = 2 + name_len;
            let next = if i + 1 == n_records {
                0
            } else {
                r.len() - offset_pos
            };
            let next = u16::try_from(next)
                .map_err(|_| C3dError::Write(format!("parameter record of {} bytes", r.len())))?;
            r[offset_pos..offset_pos + 2].copy_from_slice(&processor.u16_to(next));
            out.extend(r);
        }
        out.push(0); // a zero name length ends the section even for lenient readers
        let blocks = out.len().div_ceil(super::header::BLOCK);
        if blocks > 255 {
            return Err(C3dError::Write(format!(
                "parameter section of {blocks} blocks (at most 255)"
            )));
        }
        out[2] = blocks as u8;
        out.resize(blocks * super::header::BLOCK, 0);
        Ok(out)
    }
}

fn lossy(b: &[u8]) -> String {
    String::from_utf8_lossy(b)
        .trim_end_matches([' ', '\0'])
        .to_string()
}

fn name_bytes(name: &str, locked: bool, id: i8) -> Result<Vec<u8>> {
    if name.is_empty() || name.len() > 127 {
        return Err(C3dError::Write(format!(
            "name {name:?} must have 1 to 127 bytes"
        )));
    }
    let n = name.len() as i8;
    let mut r = vec![if locked { -n } else { n } as u8, id as u8];
    r.extend(name.bytes());
    Ok(r)
}

fn desc_bytes(desc: &str) -> Result<Vec<u8>> {
    if desc.len() > 255 {
        return Err(C3dError::Write(format!(
            "description of {} bytes (at most 255)",
            desc.len()
        )));
    }
    let mut r = vec![desc.len() as u8];
    r.extend(desc.bytes());
    Ok(r)
}

/// A length-prefixed description at `at`; returns it and the offset after it.
fn description(section: Bytes<'_>, at: usize) -> Result<(String, usize)> {
    // Some writers leave the description out of the last record: treat a missing length byte
    // at the very end of the section as an empty description.
    if at >= section.data.len() {
        return Ok((String::new(), at));
    }
    let len = section.u8(at, "description length")? as usize;
    let text = lossy(section.slice(at + 1, len, "description")?);
    Ok((text, at + 1 + len))
}

fn parse_parameter(
    section: Bytes<'_>,
    record: usize,
    body: usize,
    raw_name: &[u8],
    name: String,
    locked: bool,
) -> Result<Parameter> {
    // Messages show the name as the file has it, escaped and shortened.
    let shown = shown_bytes(raw_name);
    let type_code = section.u8(body, "parameter type")? as i8;
    let size = match type_code {
        -1 | 1 => 1,
        2 => 2,
        4 => 4,
        _ => {
            return Err(C3dError::Invalid {
                what: format!("type of parameter {shown}"),
                offset: body,
                reason: format!("{type_code} is not -1, 1, 2 or 4"),
            });
        }
    };
    let n_dims = section.u8(body + 1, "parameter dimension count")? as usize;
    let dims = section
        .slice(body + 2, n_dims, "parameter dimensions")?
        .to_vec();
    let data_at = body + 2 + n_dims;
    let count = dims
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d as usize));
    let Some(bytes_needed) = count.and_then(|c| c.checked_mul(size)) else {
        return Err(C3dError::Invalid {
            what: format!("dimensions of parameter {shown}"),
            offset: record,
            reason: format!("{} overflow", shown_dims(&dims)),
        });
    };
    let count = bytes_needed / size;
    // Bounds check before any allocation sized by the dimensions.
    let raw = section.slice(data_at, bytes_needed, &format!("data of parameter {shown}"))?;
    let p = section.processor;
    let data = match type_code {
        -1 => ParamData::Char(raw.to_vec()),
        1 => ParamData::Byte(raw.to_vec()),
        2 => ParamData::Int16(
            raw.chunks_exact(2)
                .map(|c| p.i16_from([c[0], c[1]]))
                .collect(),
        ),
        _ => ParamData::Float(
            raw.chunks_exact(4)
                .map(|c| p.f32_from([c[0], c[1], c[2], c[3]]))
                .collect(),
        ),
    };
    debug_assert_eq!(data.len(), count);
    let (description, _) = description(section, data_at + bytes_needed)?;
    Ok(Parameter {
        name,
        description,
        locked,
        dims,
        data,
    })
}
