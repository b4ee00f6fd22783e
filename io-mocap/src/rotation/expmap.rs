//! Exponential map (rotation vector) ⇄ quaternion and matrix (Grassia 1998).

use super::matrix::Mat3;
use super::quat::{Quat, matrix_to_quat, quat_to_matrix};

/// Exponential map of a unit quaternion: `v = θ u` with `q = ±[cos(θ/2), sin(θ/2) u]`, θ ∈ [0, π].
///
/// The sign of `q` is chosen so that `w ≥ 0` (the shorter rotation). With `s = |q_xyz|`,
/// `θ = 2 atan2(s, w)` and `v = q_xyz · θ/s`; for `s → 0` the factor tends to `2/w`, which is
/// used when `s = 0`, so the map is accurate at and near the identity. Near θ = π, `w → 0` and
/// the axis `q_xyz / s` is well conditioned.
pub fn quat_to_expmap(q: Quat) -> [f64; 3] {
    let q = super::quat::quat_normalize(q);
    let (w, x, y, z) = if q[0] < 0.0 {
        (-q[0], -q[1], -q[2], -q[3])
    } else {
        (q[0], q[1], q[2], q[3])
    };
    let s = (x * x + y * y + z * z).sqrt();
    let f = if s > 0.0 {
        2.0 * s.atan2(w) / s
    } else {
        2.0 / w
    };
    [x * f, y * f, z * f]
}

/// Quaternion of an exponential map: `q = [cos(θ/2), sin(θ/2)/θ · v]` with `θ = |v|`.
///
/// `sin(θ/2)/θ` uses its Taylor series `½ − θ²/48 + θ⁴/3840` for θ < 1e-4 (error < 1e-20), so the
/// result is accurate at and near the identity. Any θ (also beyond π) is accepted.
pub fn expmap_to_quat(v: [f64; 3]) -> Quat {
    let t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let t = t2.sqrt();
    let f = if t < 1e-4 {
        0.5 - t2 / 48.0 + t2 * t2 / 3840.0
    } else {
        (0.5 * t).sin() / t
    };
    [(0.5 * t).cos(), v[0] * f, v[1] * f, v[2] * f]
}

/// Rotation matrix of an exponential map, `R = exp([v]×)` (Rodrigues' formula
/// `R = I + sin θ/θ [v]× + (1 − cos θ)/θ² [v]×²`), computed through [`expmap_to_quat`].
pub fn expmap_to_matrix(v: [f64; 3]) -> Mat3 {
    quat_to_matrix(expmap_to_quat(v))
}

/// Exponential map (log map) of a rotation matrix, `v = θ u` with θ ∈ [0, π]: the rotation
/// vector with `expmap_to_matrix(v) = R`. Computed through [`matrix_to_quat`] and
/// [`quat_to_expmap`], accurate near 0 and near π (no loss of axis).
pub fn matrix_to_expmap(m: &Mat3) -> [f64; 3] {
    quat_to_expmap(matrix_to_quat(m))
}
