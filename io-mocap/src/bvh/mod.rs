//! BVH (Biovision hierarchy) files: reader, writer and forward kinematics.
//!
//! A [`Bvh`] holds a [`Skeleton`] (joints with offsets, channels, End Sites) and the motion:
//! `frames × channels` values in file order (positions in the file's unit, rotations in degrees).
//! A joint's rotation is the product of its rotation channels in the listed order
//! (`Zrotation Yrotation Xrotation` ⇒ `R = Rz Ry Rx`, intrinsic
//! [`EulerOrder::ZYX`](crate::rotation::EulerOrder::ZYX)); its translation is `OFFSET` plus the
//! position channels for a root, and `OFFSET` with each position channel replacing its
//! coordinate below the root ([`Joint::local_transform`]).

mod error;
mod fk;
mod lexer;
mod parse;
mod skeleton;
mod write;

pub use error::BvhError;
pub use fk::Pose;
pub use parse::{BvhRead, BvhReadOptions, BvhWarning, read_bvh, read_bvh_with};
pub use skeleton::{Channel, Joint, Skeleton};
pub use write::WriteOptions;

/// Deepest nesting of joints the reader and [`Bvh::new`] accept (real skeletons are 5–30
/// levels deep, a Mixamo hand about 10): bounds the reader's stack and the writer's
/// indentation.
pub const MAX_DEPTH: usize = 256;

/// Frame times (seconds) the reader and [`Bvh::new`] accept: 1 µs (1 MHz) to one hour per
/// frame. Anything outside (1e-320, 1e308, …) is a corrupted field, not a recording.
pub const FRAME_TIME_RANGE: std::ops::RangeInclusive<f64> = 1e-6..=3600.0;

/// A BVH file: skeleton plus motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    skeleton: Skeleton,
    frame_time: f64,
    frames: usize,
    values: Vec<f64>,
}

/// Why [`Bvh::new`] rejected its parts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhBuildError {
    /// `values.len()` is not `frames × channel_count`.
    #[error("{values} values is not a whole number of frames of {channels} channels")]
    Shape {
        /// Number of values given.
        values: usize,
        /// Channels per frame.
        channels: usize,
    },
    /// A value or the frame time is NaN or infinite, or the frame time is not positive.
    #[error("{0}")]
    NotFinite(String),
    /// The joint list is not in depth-first order (a parent after its child, or a subtree
    /// interrupted), a joint has a repeated channel, a name is empty, on several lines or
    /// used twice, or the joints nest deeper than [`MAX_DEPTH`].
    #[error("joint {joint} (`{name}`): {message}")]
    Hierarchy {
        /// Index of the offending joint.
        joint: usize,
        /// Its name.
        name: String,
        /// What is wrong.
        message: String,
    },
}

impl Bvh {
    /// Builds a BVH from a skeleton and row-major `frames × channels` values.
    ///
    /// Checks the joint order (depth-first, each parent before its children and every subtree
    /// contiguous, as the writer needs), unique one-line names, nesting up to [`MAX_DEPTH`],
    /// recomputes each joint's `first_channel`, and checks that the values fill whole frames
    /// and are finite and that `frame_time` is in [`FRAME_TIME_RANGE`].
    pub fn new(
        mut skeleton: Skeleton,
        frame_time: f64,
        values: Vec<f64>,
    ) -> Result<Bvh, BvhBuildError> {
        let mut open: Vec<usize> = Vec::new();
        let mut first = 0;
        let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        for (j, joint) in skeleton.joints.iter_mut().enumerate() {
            while let Some(&top) = open.last() {
                if Some(top) == joint.parent {
                    break;
                }
                open.pop();
            }
            if joint.parent.is_some() && open.is_empty() {
                return Err(BvhBuildError::Hierarchy {
                    joint: j,
                    name: joint.name.clone(),
                    message: "its parent is not an open ancestor (joints must be depth-first)"
                        .to_string(),
                });
            }
            for (k, c) in joint.channels.iter().enumerate() {
                if joint.channels[..k].contains(c) {
                    return Err(BvhBuildError::Hierarchy {
                        joint: j,
                        name: joint.name.clone(),
                        message: format!("channel {} repeated", c.name()),
                    });
                }
            }
            if joint.name.is_empty() || joint.name.contains(['\n', '\r']) {
                return Err(BvhBuildError::Hierarchy {
                    joint: j,
                    name: joint.name.clone(),
                    message: "a name must be non-empty and on one line".to_string(),
                });
            }
            if let Some(other) = seen.insert(joint.name.clone(), j) {
                return Err(BvhBuildError::Hierarchy {
                    joint: j,
                    name: joint.name.clone(),
                    message: format!("the name of joint {other} too"),
                });
            }
            if open.len() >= MAX_DEPTH {
                return Err(BvhBuildError::Hierarchy {
                    joint: j,
                    name: joint.name.clone(),
                    message: format!("nested more than {MAX_DEPTH} levels deep"),
                });
            }
            joint.first_channel = first;
            first += joint.channels.len();
            open.push(j);
        }
        let channels = first;
        let frames = if channels == 0 {
            if !values.is_empty() {
                return Err(BvhBuildError::Shape {
                    values: values.len(),
                    channels,
                });
            }
            0
        } else {
            if values.len() % channels != 0 {
                return Err(BvhBuildError::Shape {
                    values: values.len(),
                    channels,
                });
            }
            values.len() / channels
        };
        if !FRAME_TIME_RANGE.contains(&frame_time) {
            return Err(BvhBuildError::NotFinite(format!(
                "frame time {frame_time} s is not in {} to {} s",
                FRAME_TIME_RANGE.start(),
                FRAME_TIME_RANGE.end()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(BvhBuildError::NotFinite(format!(
                "value {} of frame {} is {}",
                i % channels,
                i / channels,
                values[i]
            )));
        }
        Ok(Bvh {
            skeleton,
            frame_time,
            frames,
            values,
        })
    }

    /// Reads a BVH file from disk, strictly ([`read_bvh`]).
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Bvh, BvhError> {
        Bvh::from_file_with(path, &BvhReadOptions::strict()).map(|r| r.bvh)
    }

    /// Reads a BVH file from disk with options ([`read_bvh_with`]).
    pub fn from_file_with(
        path: impl AsRef<std::path::Path>,
        opts: &BvhReadOptions,
    ) -> Result<BvhRead, BvhError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| BvhError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        read_bvh_with(&bytes, opts)
    }

    /// The recording without the given frames (numbers out of range are ignored); frame time
    /// and skeleton unchanged. Used to drop glitch frames ([`crate::glitch`]).
    pub fn without_frames(&self, drop: &[usize]) -> Bvh {
        let c = self.channels();
        let mut gone = vec![false; self.frames];
        for &f in drop {
            if let Some(g) = gone.get_mut(f) {
                *g = true;
            }
        }
        let mut values = Vec::with_capacity(self.values.len());
        for (f, _) in gone.iter().enumerate().filter(|(_, g)| !**g) {
            values.extend_from_slice(self.frame(f));
        }
        Bvh {
            skeleton: self.skeleton.clone(),
            frame_time: self.frame_time,
            frames: values.len().checked_div(c).unwrap_or(0),
            values,
        }
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Seconds per frame (`Frame Time:`).
    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Channels per frame.
    pub fn channels(&self) -> usize {
        self.skeleton.channel_count()
    }

    /// All values, row-major `frames × channels`.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The values of frame `f` (empty if out of range).
    pub fn frame(&self, f: usize) -> &[f64] {
        let c = self.channels();
        self.values.get(f * c..(f + 1) * c).unwrap_or(&[])
    }

    /// Keeps every `step`-th frame starting at frame 0 (`step = 0` counts as 1); the frame time
    /// is multiplied by `step`.
    pub fn downsample(&self, step: usize) -> Bvh {
        let step = step.max(1);
        let c = self.channels();
        let mut values = Vec::with_capacity(self.values.len() / step + c);
        for f in (0..self.frames).step_by(step) {
            values.extend_from_slice(self.frame(f));
        }
        Bvh {
            skeleton: self.skeleton.clone(),
            frame_time: self.frame_time * step as f64,
            frames: self.frames.div_ceil(step),
            values,
        }
    }

    /// World pose of frame `f` ([`Skeleton::pose`]).
    pub fn pose(&self, f: usize, pose: &mut Pose) {
        self.skeleton.pose(self.frame(f), pose);
    }
}
