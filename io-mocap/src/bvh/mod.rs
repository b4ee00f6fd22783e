//! BVH (Biovision hierarchy) files: reader, writer and forward kinematics.
//!
//! A [`Bvh`] holds a [`Skeleton`] (joints with offsets, channels, End Sites) and the motion:
//! `frames × channels` values in file order (positions in the file's unit, rotations in degrees).
//! A joint's rotation is the product of its rotation channels in the listed order
//! (`Zrotation Yrotation Xrotation` ⇒ `R = Rz Ry Rx`, intrinsic
//! [`EulerOrder::ZYX`](crate::rotation::EulerOrder::ZYX)); its translation is `OFFSET` plus its
//! position channels.

mod error;
mod fk;
mod lexer;
mod parse;
mod skeleton;
mod write;

pub use error::BvhError;
pub use fk::Pose;
pub use parse::read_bvh;
pub use skeleton::{Channel, Joint, Skeleton};
pub use write::WriteOptions;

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
    /// interrupted), or a joint has a repeated channel.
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
    /// contiguous, as the writer needs), recomputes each joint's `first_channel`, and checks
    /// that the values fill whole frames and are finite and `frame_time > 0`.
    pub fn new(
        mut skeleton: Skeleton,
        frame_time: f64,
        values: Vec<f64>,
    ) -> Result<Bvh, BvhBuildError> {
        let mut open: Vec<usize> = Vec::new();
        let mut first = 0;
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
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(BvhBuildError::NotFinite(format!(
                "frame time {frame_time} is not a positive number"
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

    /// Reads a BVH file from disk ([`read_bvh`]).
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Bvh, BvhError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| BvhError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        read_bvh(&bytes)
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
