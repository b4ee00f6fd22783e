//! The BVH skeleton: joints, offsets and channels.

use crate::rotation::{Axis, EulerOrder, Mat3, axis_rotation, mat3_identity, mat3_mul};

/// One BVH channel: a translation or a rotation (in degrees in the file) about a coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along an axis (`Xposition`, …), in the file's length unit.
    Position(Axis),
    /// Rotation about an axis (`Xrotation`, …), in degrees.
    Rotation(Axis),
}

impl Channel {
    /// The BVH name, e.g. `Zrotation`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Position(Axis::X) => "Xposition",
            Channel::Position(Axis::Y) => "Yposition",
            Channel::Position(Axis::Z) => "Zposition",
            Channel::Rotation(Axis::X) => "Xrotation",
            Channel::Rotation(Axis::Y) => "Yrotation",
            Channel::Rotation(Axis::Z) => "Zrotation",
        }
    }

    /// Parses a BVH channel name (ASCII case-insensitive).
    pub fn from_name(s: &[u8]) -> Option<Channel> {
        let all = [
            Channel::Position(Axis::X),
            Channel::Position(Axis::Y),
            Channel::Position(Axis::Z),
            Channel::Rotation(Axis::X),
            Channel::Rotation(Axis::Y),
            Channel::Rotation(Axis::Z),
        ];
        all.into_iter()
            .find(|c| c.name().as_bytes().eq_ignore_ascii_case(s))
    }
}

/// A joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name (the rest of the `ROOT`/`JOINT` line).
    pub name: String,
    /// Index of the parent joint; `None` for a root. Parents come before children.
    pub parent: Option<usize>,
    /// `OFFSET`: position of the joint in its parent's frame at rest.
    pub offset: [f64; 3],
    /// `CHANNELS`, in file order (at most one per kind and axis).
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame's values.
    pub first_channel: usize,
    /// `OFFSET` of the joint's `End Site`, if it has one.
    pub end_site: Option<[f64; 3]>,
}

impl Joint {
    /// The Euler order of the joint's rotation channels (file order = multiplication order),
    /// if it has exactly three rotation channels about distinct axes.
    pub fn rotation_order(&self) -> Option<EulerOrder> {
        let axes: Vec<Axis> = self
            .channels
            .iter()
            .filter_map(|c| match c {
                Channel::Rotation(a) => Some(*a),
                Channel::Position(_) => None,
            })
            .collect();
        <[Axis; 3]>::try_from(axes)
            .ok()
            .and_then(|a| EulerOrder::from_axes(&a))
    }

    /// True if the joint has position channels for all three axes.
    pub fn has_translation(&self) -> bool {
        [Axis::X, Axis::Y, Axis::Z]
            .iter()
            .all(|a| self.channels.contains(&Channel::Position(*a)))
    }

    /// Local transform of the joint for its channel values `values` (this joint's slice of a
    /// frame, `values.len() == channels.len()`): rotation `R = Π_k R_{axis_k}(deg_k)` in channel
    /// order, and a translation from `OFFSET` and the position channels:
    /// - a root: `OFFSET + position channels` (the channels move the root from its rest place;
    ///   CMU files have `OFFSET 0 0 0`, Blender exports the rest height as OFFSET and the
    ///   motion in the channels);
    /// - a joint below the root: each position channel *replaces* its OFFSET coordinate. Files
    ///   with six channels on every joint (LAFAN1, Blender, Mixamo exports) repeat the OFFSET
    ///   in those channels, and the LAFAN1 tools and three.js read them this way; adding would
    ///   double every bone.
    ///
    /// Missing values count as 0.
    pub fn local_transform(&self, values: &[f64]) -> (Mat3, [f64; 3]) {
        let mut r = mat3_identity();
        let mut t = self.offset;
        let root = self.parent.is_none();
        for (c, &v) in self.channels.iter().zip(values) {
            match c {
                Channel::Position(a) if root => t[a.index()] += v,
                Channel::Position(a) => t[a.index()] = v,
                Channel::Rotation(a) => r = mat3_mul(&r, &axis_rotation(*a, v.to_radians())),
            }
        }
        (r, t)
    }
}

/// A BVH hierarchy: joints in file (depth-first) order, so `parent < child`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Skeleton {
    /// The joints.
    pub joints: Vec<Joint>,
}

impl Skeleton {
    /// Total number of channels (values per frame).
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Children of joint `j`, in file order.
    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.parent == Some(j))
            .map(|(i, _)| i)
    }
}
