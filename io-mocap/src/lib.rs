//! Motion-capture I/O: BVH and C3D readers, a BVH writer, rotations and exponential maps.
#![warn(missing_docs)]

pub mod bvh;
pub mod c3d;
pub mod motion;
pub mod parts;
pub mod rotation;
