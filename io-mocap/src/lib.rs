//! Motion-capture I/O for learning: BVH and C3D readers, a BVH writer, rotations and
//! exponential maps, and the split of a body into parts.
//!
//! - [`bvh`]: reader (any channel and axis order, line/column errors), writer, forward
//!   kinematics `R_j^w = R_p^w R_j`, `x_j = x_p + R_p^w t_j`.
//! - [`c3d`]: reader for the header, all parameters, integer and float points with missing
//!   markers as `None`, analog channels, in the Intel, DEC and MIPS formats; a writer; Vicon
//!   model outputs and marker triples as joint rotations.
//! - [`rotation`]: Euler angles (12 orders) ⇄ matrix ⇄ quaternion ⇄ exponential map
//!   `v = θu` (Grassia 1998), accurate near θ = 0 and θ = π, and unwrapping across frames.
//! - [`motion`]: [`MotionData`](motion::MotionData), a frames × channels matrix of exponential
//!   maps with the root as height, heading-frame velocity and heading rate, and its inverse.
//! - [`parts`]: columns split into body parts: from the skeleton's structure, from marker-set
//!   conventions, or by joint name.
//! - [`recording`]: any recording (BVH, C3D angles or markers, CSV) as frames × named columns
//!   with sequences, notes, glitch reports and a default split, and generated frames written
//!   back as BVH, C3D markers or CSV ([`file::write_atomic`]: files are never left half
//!   written).
//!
//! Readers never panic on their input and never allocate from an unchecked count: every
//! malformed file is a typed error saying what and where.
//!
//! ```
//! use io_mocap::bvh::{Pose, WriteOptions, read_bvh};
//! use io_mocap::motion::{MotionData, MotionOptions};
//! use io_mocap::rotation::{EulerOrder, euler_to_matrix, mat3_angle_between, matrix_to_expmap, expmap_to_matrix};
//!
//! let text = "HIERARCHY
//! ROOT Hips
//! {
//!   OFFSET 0 0 0
//!   CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
//!   JOINT LeftUpLeg
//!   {
//!     OFFSET 3 -2 0
//!     CHANNELS 3 Zrotation Xrotation Yrotation
//!     End Site
//!     {
//!       OFFSET 0 -40 0
//!     }
//!   }
//! }
//! MOTION
//! Frames: 3
//! Frame Time: 0.0083333
//! 0 90 0   0 0 0   10 20 0
//! 1 90 0   0 5 0   15 25 5
//! 2 91 0   0 10 0  20 30 10
//! ";
//! let bvh = read_bvh(text.as_bytes())?;
//! assert_eq!((bvh.frames(), bvh.channels()), (3, 9));
//!
//! // Forward kinematics keeps the bone length |OFFSET| = √13 in every frame.
//! let mut pose = Pose::default();
//! for f in 0..bvh.frames() {
//!     bvh.pose(f, &mut pose);
//!     let d: f64 = (0..3).map(|k| (pose.positions[1][k] - pose.positions[0][k]).powi(2)).sum();
//!     assert!((d.sqrt() - 13f64.sqrt()).abs() < 1e-12);
//! }
//!
//! // Write → read gives the same recording.
//! let back = read_bvh(bvh.to_bvh_string(&WriteOptions::default()).as_bytes())?;
//! assert_eq!(back, bvh);
//!
//! // Exponential maps: Euler angles → matrix → rotation vector → the same matrix.
//! let r = euler_to_matrix([0.3, -1.2, 2.0], EulerOrder::ZXY);
//! assert!(mat3_angle_between(&expmap_to_matrix(matrix_to_expmap(&r)), &r) < 1e-12);
//!
//! // Training data: root height, heading-frame velocities, heading rate, exp maps.
//! let data = MotionData::from_bvh(&bvh, &MotionOptions::default())?;
//! assert_eq!(data.frames(), 3);
//! assert!(data.column_index("LeftUpLeg.ex").is_some());
//! assert_eq!(data.column(data.column_index("Hips.py").unwrap()), [90.0, 90.0, 91.0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod bvh;
pub mod c3d;
pub mod file;
pub mod glitch;
pub mod motion;
pub mod parts;
pub mod recording;
pub mod rotation;

// Runs the README's code blocks as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
