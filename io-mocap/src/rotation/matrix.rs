//! 3×3 rotation matrices (row-major) and elementary rotations.

use super::euler::Axis;

/// A 3×3 matrix, row-major: `m[i][j]` is the entry in row `i`, column `j`.
///
/// As a rotation it acts on column vectors, `p' = R p` ([`mat3_apply`]).
pub type Mat3 = [[f64; 3]; 3];

/// The identity matrix.
pub fn mat3_identity() -> Mat3 {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Matrix product `C = A B`, `C_ij = Σ_k A_ik B_kj`.
pub fn mat3_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cij) in row.iter_mut().enumerate() {
            *cij = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

/// Transpose `Aᵀ` (the inverse of a rotation matrix).
pub fn mat3_transpose(a: &Mat3) -> Mat3 {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

/// Matrix–vector product `A p`.
pub fn mat3_apply(a: &Mat3, p: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * p[0] + a[0][1] * p[1] + a[0][2] * p[2],
        a[1][0] * p[0] + a[1][1] * p[1] + a[1][2] * p[2],
        a[2][0] * p[0] + a[2][1] * p[1] + a[2][2] * p[2],
    ]
}

/// Elementary rotation by `angle` radians about a coordinate axis (right-hand rule), e.g.
/// `Rz(θ) = [[cos θ, −sin θ, 0], [sin θ, cos θ, 0], [0, 0, 1]]`.
pub fn axis_rotation(axis: Axis, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    match axis {
        Axis::X => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        Axis::Y => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        Axis::Z => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// Geodesic angle (radians, in [0, π]) between two rotations: the angle of `Aᵀ B`.
///
/// Computed as `2 atan2(|q_xyz|, |q_w|)` of the quaternion of `Aᵀ B`, accurate for small angles.
pub fn mat3_angle_between(a: &Mat3, b: &Mat3) -> f64 {
    let q = super::quat::matrix_to_quat(&mat3_mul(&mat3_transpose(a), b));
    let s = (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    2.0 * s.atan2(q[0].abs())
}
