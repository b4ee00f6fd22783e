//! BVH reader: `HIERARCHY` (ROOT, JOINT, End Site, OFFSET, CHANNELS) and `MOTION`.
//!
//! The hierarchy is parsed with an explicit stack (no recursion, so nesting depth cannot
//! overflow the call stack). Every allocation grows with bytes actually present: the frame buffer
//! is reserved for at most `min(Frames × channels, remaining bytes / 2)` values, since each value
//! takes at least two bytes (a digit and a separator).

use std::collections::HashMap;

use super::error::BvhError;
use super::lexer::{Lexer, Token, invalid, parse_f64, parse_usize, unexpected};
use super::skeleton::{Channel, Joint, Skeleton};
use super::{Bvh, FRAME_TIME_RANGE, MAX_DEPTH};

/// Most channels a joint may declare (3 positions + 3 rotations).
const MAX_CHANNELS: usize = 6;

fn expect<'a>(lx: &mut Lexer<'a>, keyword: &str) -> Result<Token<'a>, BvhError> {
    let what = format!("`{keyword}`");
    match lx.next() {
        Some(t) if t.is(keyword) => Ok(t),
        Some(t) => Err(unexpected(&t, &what)),
        None => Err(lx.eof_error(&what)),
    }
}

fn next_or_eof<'a>(lx: &mut Lexer<'a>, expected: &str) -> Result<Token<'a>, BvhError> {
    lx.next().ok_or_else(|| lx.eof_error(expected))
}

fn read_offset(lx: &mut Lexer<'_>) -> Result<[f64; 3], BvhError> {
    let mut o = [0.0; 3];
    for (v, axis) in o.iter_mut().zip(["x", "y", "z"]) {
        let t = next_or_eof(lx, "an OFFSET coordinate")?;
        *v = parse_f64(&t, &format!("OFFSET {axis}"))?;
    }
    Ok(o)
}

/// The rest of the line as a name, and its token (for positions in messages).
fn read_name<'a>(lx: &mut Lexer<'a>, what: &str) -> Result<(String, Token<'a>), BvhError> {
    let t = lx.rest_of_line();
    if t.text.is_empty() {
        return Err(lx.eof_error(&format!("a {what} name")).at_line_end());
    }
    match std::str::from_utf8(t.text) {
        Ok(s) => Ok((s.to_string(), t)),
        Err(_) => Err(invalid(&t, format!("{what} name is not valid UTF-8"))),
    }
}

impl BvhError {
    /// Turns an end-of-file error into "end of line" (for names missing on their line).
    fn at_line_end(self) -> BvhError {
        match self {
            BvhError::Unexpected {
                line,
                column,
                expected,
                ..
            } => BvhError::Unexpected {
                line,
                column,
                expected,
                found: "end of line".to_string(),
            },
            e => e,
        }
    }
}

fn read_channels(lx: &mut Lexer<'_>, joint: &mut Joint, first: usize) -> Result<(), BvhError> {
    let t = next_or_eof(lx, "the channel count")?;
    let n = parse_usize(&t, "channel count")?;
    if n > MAX_CHANNELS {
        return Err(invalid(
            &t,
            format!("{n} channels declared, at most {MAX_CHANNELS} are allowed"),
        ));
    }
    let mut channels = Vec::with_capacity(n);
    for _ in 0..n {
        let t = next_or_eof(lx, "a channel name")?;
        let c = Channel::from_name(t.text).ok_or_else(|| {
            unexpected(
                &t,
                "a channel name (Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation)",
            )
        })?;
        if channels.contains(&c) {
            return Err(invalid(&t, format!("channel {} listed twice", c.name())));
        }
        channels.push(c);
    }
    joint.channels = channels;
    joint.first_channel = first;
    Ok(())
}

/// Per-joint bookkeeping while its block is open.
struct Open {
    joint: usize,
    has_offset: bool,
    has_channels: bool,
}

fn parse_hierarchy(lx: &mut Lexer<'_>) -> Result<Skeleton, BvhError> {
    expect(lx, "HIERARCHY")?;
    let mut sk = Skeleton::default();
    let mut stack: Vec<Open> = Vec::new();
    let mut n_channels = 0usize;
    // Line of each joint name, to name both lines of a duplicate.
    let mut lines: HashMap<String, usize> = HashMap::new();
    loop {
        let expected = if stack.is_empty() {
            if sk.joints.is_empty() {
                "`ROOT`"
            } else {
                "`ROOT` or `MOTION`"
            }
        } else {
            "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`"
        };
        let t = next_or_eof(lx, expected)?;
        if stack.is_empty() {
            if t.is("MOTION") && !sk.joints.is_empty() {
                return Ok(sk);
            }
            if !t.is("ROOT") {
                return Err(unexpected(&t, expected));
            }
        }
        if t.is("ROOT") || t.is("JOINT") {
            if t.is("ROOT") && !stack.is_empty() {
                return Err(unexpected(&t, expected));
            }
            if stack.len() >= MAX_DEPTH {
                return Err(invalid(
                    &t,
                    format!("joints nested more than {MAX_DEPTH} levels deep"),
                ));
            }
            let (name, name_tok) = read_name(lx, "joint")?;
            if let Some(first) = lines.insert(name.clone(), name_tok.line) {
                return Err(invalid(
                    &name_tok,
                    format!(
                        "joint name `{name}` is used twice: on line {first} and on line {} \
                         (every joint needs its own name)",
                        name_tok.line
                    ),
                ));
            }
            expect(lx, "{")?;
            sk.joints.push(Joint {
                name,
                parent: stack.last().map(|o| o.joint),
                offset: [0.0; 3],
                channels: Vec::new(),
                first_channel: n_channels,
                end_site: None,
            });
            stack.push(Open {
                joint: sk.joints.len() - 1,
                has_offset: false,
                has_channels: false,
            });
        } else if t.is("OFFSET") {
            let open = stack.last_mut().expect("non-empty");
            if open.has_offset {
                return Err(invalid(&t, "second OFFSET in one joint".to_string()));
            }
            open.has_offset = true;
            sk.joints[open.joint].offset = read_offset(lx)?;
        } else if t.is("CHANNELS") {
            let open = stack.last_mut().expect("non-empty");
            if open.has_channels {
                return Err(invalid(&t, "second CHANNELS in one joint".to_string()));
            }
            open.has_channels = true;
            read_channels(lx, &mut sk.joints[open.joint], n_channels)?;
            n_channels += sk.joints[open.joint].channels.len();
        } else if t.is("End") {
            expect(lx, "Site")?;
            expect(lx, "{")?;
            let o = expect(lx, "OFFSET")?;
            let offset = read_offset(lx)?;
            expect(lx, "}")?;
            let j = stack.last().expect("non-empty").joint;
            if sk.joints[j].end_site.is_some() {
                return Err(invalid(&o, "second End Site in one joint".to_string()));
            }
            sk.joints[j].end_site = Some(offset);
        } else if t.is("}") {
            let open = stack.pop().expect("non-empty");
            if !open.has_offset {
                return Err(invalid(
                    &t,
                    format!("joint `{}` has no OFFSET", sk.joints[open.joint].name),
                ));
            }
        } else {
            return Err(unexpected(&t, expected));
        }
    }
}

/// The value of a `Frames:` or `Frame Time:` field: the next token on the same line.
fn field_value<'a>(
    lx: &mut Lexer<'a>,
    field: &Token<'_>,
    name: &str,
) -> Result<Token<'a>, BvhError> {
    lx.next_on_line().ok_or_else(|| {
        invalid(
            field,
            format!("`{name}` on line {} has no value", field.line),
        )
    })
}

fn parse_motion_header<'a>(lx: &mut Lexer<'a>) -> Result<(usize, f64, Token<'a>), BvhError> {
    let mut t = next_or_eof(lx, "`Frames:`")?;
    if !t.is("Frames:") {
        if t.is("Frames") {
            t = expect(lx, ":")?;
        } else {
            return Err(unexpected(&t, "`Frames:`"));
        }
    }
    let nt = field_value(lx, &t, "Frames:")?;
    let frames = parse_usize(&nt, "number of frames")?;
    expect(lx, "Frame")?;
    let mut t = next_or_eof(lx, "`Time:`")?;
    if !t.is("Time:") {
        if t.is("Time") {
            t = expect(lx, ":")?;
        } else {
            return Err(unexpected(&t, "`Time:`"));
        }
    }
    let tt = field_value(lx, &t, "Frame Time:")?;
    let dt = parse_f64(&tt, "frame time")?;
    if dt <= 0.0 {
        return Err(invalid(&tt, format!("frame time {dt} is not positive")));
    }
    if !FRAME_TIME_RANGE.contains(&dt) {
        return Err(invalid(
            &tt,
            format!(
                "frame time {dt} s is outside {} to {} s: no recording has it",
                FRAME_TIME_RANGE.start(),
                FRAME_TIME_RANGE.end()
            ),
        ));
    }
    Ok((frames, dt, nt))
}

/// How strictly [`read_bvh_with`] holds a file to its `Frames:` count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BvhReadOptions {
    /// `true`: a motion block with more or fewer frames than `Frames:` declares is an error
    /// (as [`read_bvh`] does). `false` (default): the frames present are read and a
    /// [`BvhWarning::FrameCount`] says how many were declared. Every other check (one line per
    /// frame with one value per channel, names, numbers) is the same in both modes.
    pub strict: bool,
}

impl BvhReadOptions {
    /// The strict reading of [`read_bvh`].
    pub fn strict() -> Self {
        BvhReadOptions { strict: true }
    }
}

/// Something a lenient read accepted but that the file does not say as it should.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BvhWarning {
    /// The motion block holds `found` frames, `Frames:` on `line` declares `declared`.
    FrameCount {
        /// The count on the `Frames:` line.
        declared: usize,
        /// Complete frames read.
        found: usize,
        /// Line of the `Frames:` count.
        line: usize,
    },
}

impl std::fmt::Display for BvhWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BvhWarning::FrameCount {
                declared,
                found,
                line,
            } => write!(
                f,
                "`Frames:` on line {line} declares {declared} frames, the motion block holds {found}; read {found}"
            ),
        }
    }
}

/// A BVH read with the warnings of a lenient read.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhRead {
    /// The recording.
    pub bvh: Bvh,
    /// What the file does not say as it should (empty for a clean file).
    pub warnings: Vec<BvhWarning>,
}

/// Reads a BVH file from bytes, strictly: the file must hold exactly `Frames:` frames
/// (`read_bvh_with(bytes, &BvhReadOptions::strict())`).
///
/// Accepts any whitespace between tokens and LF, CRLF or lone CR line ends (mixed), keywords in
/// any ASCII case, joint names with spaces (the rest of the `JOINT` line), 0–6 channels per
/// joint in any order and axis order, and several `ROOT`s. Each frame must be one line with
/// exactly one value per declared channel; any disagreement is an error naming the line and
/// column. Rejected as well: two joints with one name (naming both lines), joints nested more
/// than [`MAX_DEPTH`] levels, a `Frames:` or `Frame Time:` line without its value, and a frame
/// time outside [`FRAME_TIME_RANGE`].
pub fn read_bvh(bytes: &[u8]) -> Result<Bvh, BvhError> {
    read_bvh_with(bytes, &BvhReadOptions::strict()).map(|r| r.bvh)
}

/// Reads a BVH file from bytes with the given options (see [`read_bvh`] for what is checked;
/// [`BvhReadOptions::strict`] decides whether a frame count that disagrees with `Frames:` is an
/// error or a warning).
pub fn read_bvh_with(bytes: &[u8], opts: &BvhReadOptions) -> Result<BvhRead, BvhError> {
    let mut lx = Lexer::new(bytes);
    let skeleton = parse_hierarchy(&mut lx)?;
    let (frames, frame_time, frames_tok) = parse_motion_header(&mut lx)?;
    let channels = skeleton.channel_count();
    let total = frames.checked_mul(channels).ok_or_else(|| {
        invalid(
            &frames_tok,
            format!("{frames} frames × {channels} channels overflows"),
        )
    })?;
    if channels == 0 && frames > 0 {
        return Err(invalid(
            &frames_tok,
            format!("{frames} frames declared but the hierarchy has no channels"),
        ));
    }
    let mut values = Vec::with_capacity(total.min(lx.remaining() / 2 + 1));
    let mut found = 0usize;
    loop {
        // Skip blank lines (and the rest of the `Frame Time` line).
        lx.skip_whitespace();
        if lx.remaining() == 0 {
            break;
        }
        if found == frames && (opts.strict || channels == 0) {
            let t = lx.next().expect("bytes remain after whitespace");
            return Err(invalid(
                &t,
                format!(
                    "more data after the {frames} frames that `Frames:` on line {} declares",
                    frames_tok.line
                ),
            ));
        }
        let mut count = 0usize;
        while let Some(t) = lx.next_on_line() {
            if count == channels {
                return Err(invalid(
                    &t,
                    format!(
                        "frame {} has more than {channels} values (the hierarchy declares {channels} channels)",
                        found + 1
                    ),
                ));
            }
            values.push(parse_f64(&t, "channel value")?);
            count += 1;
        }
        if count < channels {
            let (line, column) = lx.position();
            return Err(BvhError::Invalid {
                line,
                column,
                message: format!(
                    "frame {} has {count} values, the hierarchy declares {channels} channels",
                    found + 1
                ),
            });
        }
        found += 1;
    }
    let mut warnings = Vec::new();
    if found != frames {
        if opts.strict {
            let (line, column) = lx.position();
            return Err(BvhError::Invalid {
                line,
                column,
                message: format!(
                    "the file ends after {found} frames, `Frames:` on line {} says {frames}",
                    frames_tok.line
                ),
            });
        }
        warnings.push(BvhWarning::FrameCount {
            declared: frames,
            found,
            line: frames_tok.line,
        });
    }
    Ok(BvhRead {
        bvh: Bvh {
            skeleton,
            frame_time,
            frames: found,
            values,
        },
        warnings,
    })
}
