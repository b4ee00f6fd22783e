//! Rotations: Euler angles (12 axis orders) ⇄ rotation matrix ⇄ unit quaternion ⇄
//! exponential map (rotation vector, Grassia 1998), and unwrapping of exponential-map sequences.
//!
//! Conventions (pinned; the BVH and C3D readers rely on them):
//! - [`Mat3`] is row-major, `m[i][j]` = R_ij, and rotates column vectors: `p' = R p`.
//! - Euler angles are **intrinsic**: order `ZYX` with angles `[a, b, c]` means
//!   `R = Rz(a)·Ry(b)·Rx(c)`, the multiplication order equals the listed order (BVH's convention).
//! - A quaternion is [`Quat`] = `[w, x, y, z]` (scalar first), unit norm, and
//!   [`matrix_to_quat`] returns the representative with `w ≥ 0`.
//! - An exponential map is the rotation vector `v = θ u` (angle θ in radians about unit axis u,
//!   right-hand rule); [`matrix_to_expmap`] returns θ ∈ [0, π].
//!
//! Accuracy: all conversions are accurate to a few ulps for every rotation, including angles
//! near 0 (series expansions) and near π (the axis is taken from the largest quaternion
//! component, i.e. from the matrix's symmetric part, so it is not lost), and Euler angles at
//! gimbal lock (the matrix is reproduced; the split of the coupled angle is arbitrary).

mod euler;
mod expmap;
mod matrix;
mod quat;
mod unwrap;

pub use euler::{Axis, EulerOrder, ParseEulerOrderError, euler_to_matrix, matrix_to_euler};
pub use expmap::{expmap_to_matrix, expmap_to_quat, matrix_to_expmap, quat_to_expmap};
pub use matrix::{
    Mat3, axis_rotation, mat3_angle_between, mat3_apply, mat3_identity, mat3_mul, mat3_transpose,
};
pub use quat::{Quat, matrix_to_quat, quat_mul, quat_normalize, quat_to_matrix};
pub use unwrap::{unwrap_expmap, unwrap_expmaps};
