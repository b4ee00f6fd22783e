//! Unit quaternions `[w, x, y, z]` and their conversion to and from rotation matrices.

use super::matrix::Mat3;

/// A quaternion `[w, x, y, z]` (scalar first). Rotations use unit quaternions:
/// `q = [cos(θ/2), sin(θ/2) u]` for angle θ about unit axis u; `q` and `−q` are the same rotation.
pub type Quat = [f64; 4];

/// Scales `q` to unit norm. The zero quaternion (no direction) maps to the identity `[1,0,0,0]`.
pub fn quat_normalize(q: Quat) -> Quat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n > 0.0 && n.is_finite() {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// Hamilton product `a ⊗ b` (the rotation `b` followed by `a`, like `R_a R_b`).
pub fn quat_mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Rotation matrix of a quaternion (normalised first):
/// `R = [[1−2(y²+z²), 2(xy−wz), 2(xz+wy)], [2(xy+wz), 1−2(x²+z²), 2(yz−wx)], [2(xz−wy), 2(yz+wx), 1−2(x²+y²)]]`.
pub fn quat_to_matrix(q: Quat) -> Mat3 {
    let [w, x, y, z] = quat_normalize(q);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Unit quaternion of a rotation matrix, with `w ≥ 0` (Shepperd's method).
///
/// The largest of `4w² = 1 + tr R`, `4x² = 1 + 2R_00 − tr R`, … is computed from the diagonal and
/// the others from the off-diagonal sums/differences divided by it, so no component is found by
/// a square root of a small number: accurate near angle 0 and near π (where the axis comes from
/// the symmetric part `R + Rᵀ`). The result is normalised, so a slightly non-orthogonal input
/// gives a nearby unit quaternion.
pub fn matrix_to_quat(m: &Mat3) -> Quat {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let q = if tr >= m[0][0] && tr >= m[1][1] && tr >= m[2][2] {
        let r = (1.0 + tr).max(0.0).sqrt(); // 2|w|
        let s = 0.5 / r;
        [
            0.5 * r,
            (m[2][1] - m[1][2]) * s,
            (m[0][2] - m[2][0]) * s,
            (m[1][0] - m[0][1]) * s,
        ]
    } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
        let r = (1.0 + m[0][0] - m[1][1] - m[2][2]).max(0.0).sqrt(); // 2|x|
        let s = 0.5 / r;
        [
            (m[2][1] - m[1][2]) * s,
            0.5 * r,
            (m[0][1] + m[1][0]) * s,
            (m[0][2] + m[2][0]) * s,
        ]
    } else if m[1][1] >= m[2][2] {
        let r = (1.0 - m[0][0] + m[1][1] - m[2][2]).max(0.0).sqrt(); // 2|y|
        let s = 0.5 / r;
        [
            (m[0][2] - m[2][0]) * s,
            (m[0][1] + m[1][0]) * s,
            0.5 * r,
            (m[1][2] + m[2][1]) * s,
        ]
    } else {
        let r = (1.0 - m[0][0] - m[1][1] + m[2][2]).max(0.0).sqrt(); // 2|z|
        let s = 0.5 / r;
        [
            (m[1][0] - m[0][1]) * s,
            (m[0][2] + m[2][0]) * s,
            (m[1][2] + m[2][1]) * s,
            0.5 * r,
        ]
    };
    let q = quat_normalize(q);
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}
