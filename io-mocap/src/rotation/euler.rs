//! Euler angles in the 12 axis orders (intrinsic convention) ⇄ rotation matrix.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;
use std::str::FromStr;

use super::matrix::{Mat3, axis_rotation, mat3_mul};
use super::quat::matrix_to_quat;

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The x axis (index 0).
    X,
    /// The y axis (index 1).
    Y,
    /// The z axis (index 2).
    Z,
}

impl Axis {
    /// Index 0, 1, 2 of the axis.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The axis named by `'X'`, `'Y'`, `'Z'` (either case).
    pub fn from_char(c: char) -> Option<Axis> {
        match c.to_ascii_uppercase() {
            'X' => Some(Axis::X),
            'Y' => Some(Axis::Y),
            'Z' => Some(Axis::Z),
            _ => None,
        }
    }

    /// The upper-case letter of the axis.
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Axis order of an Euler-angle triple: 6 Tait–Bryan orders (three distinct axes) and 6 proper
/// Euler orders (first axis repeated).
///
/// Angles are **intrinsic**: `ZYX` with angles `[a, b, c]` is `R = Rz(a)·Ry(b)·Rx(c)` (see
/// [`euler_to_matrix`]); this is the BVH convention, where the listed channel order is the
/// multiplication order.
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EulerOrder {
    XYZ,
    XZY,
    YXZ,
    YZX,
    ZXY,
    ZYX,
    XYX,
    XZX,
    YXY,
    YZY,
    ZXZ,
    ZYZ,
}

/// All 12 orders, Tait–Bryan first.
pub(crate) const ALL_ORDERS: [EulerOrder; 12] = [
    EulerOrder::XYZ,
    EulerOrder::XZY,
    EulerOrder::YXZ,
    EulerOrder::YZX,
    EulerOrder::ZXY,
    EulerOrder::ZYX,
    EulerOrder::XYX,
    EulerOrder::XZX,
    EulerOrder::YXY,
    EulerOrder::YZY,
    EulerOrder::ZXZ,
    EulerOrder::ZYZ,
];

impl EulerOrder {
    /// All 12 orders.
    pub fn all() -> [EulerOrder; 12] {
        ALL_ORDERS
    }

    /// The three axes in multiplication order.
    pub fn axes(self) -> [Axis; 3] {
        use Axis::{X, Y, Z};
        match self {
            EulerOrder::XYZ => [X, Y, Z],
            EulerOrder::XZY => [X, Z, Y],
            EulerOrder::YXZ => [Y, X, Z],
            EulerOrder::YZX => [Y, Z, X],
            EulerOrder::ZXY => [Z, X, Y],
            EulerOrder::ZYX => [Z, Y, X],
            EulerOrder::XYX => [X, Y, X],
            EulerOrder::XZX => [X, Z, X],
            EulerOrder::YXY => [Y, X, Y],
            EulerOrder::YZY => [Y, Z, Y],
            EulerOrder::ZXZ => [Z, X, Z],
            EulerOrder::ZYZ => [Z, Y, Z],
        }
    }

    /// The order with these axes, or `None` if two consecutive axes are equal (e.g. `XXY`) or
    /// the pattern is `ABB`.
    pub fn from_axes(axes: &[Axis; 3]) -> Option<EulerOrder> {
        ALL_ORDERS.into_iter().find(|o| o.axes() == *axes)
    }

    /// True for the proper Euler orders (first and last axis equal, e.g. `ZXZ`).
    pub fn is_proper(self) -> bool {
        let a = self.axes();
        a[0] == a[2]
    }
}

impl fmt::Display for EulerOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.axes();
        write!(f, "{}{}{}", a[0].letter(), a[1].letter(), a[2].letter())
    }
}

/// A string that names no Euler order.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not an Euler axis order (expected three letters X/Y/Z such as \"ZYX\" or \"ZXZ\")"
)]
pub struct ParseEulerOrderError(pub String);

impl FromStr for EulerOrder {
    type Err = ParseEulerOrderError;

    /// Parses `"ZYX"`, `"zyx"`, … (three axis letters, either case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ParseEulerOrderError(s.to_string());
        let mut chars = s.chars();
        let mut axes = [Axis::X; 3];
        for a in axes.iter_mut() {
            *a = chars.next().and_then(Axis::from_char).ok_or_else(err)?;
        }
        if chars.next().is_some() {
            return Err(err());
        }
        EulerOrder::from_axes(&axes).ok_or_else(err)
    }
}

/// Rotation matrix of intrinsic Euler angles:
/// `R = R_{a0}(angles[0]) · R_{a1}(angles[1]) · R_{a2}(angles[2])` where `[a0, a1, a2] = order.axes()`
/// and `R_x`, `R_y`, `R_z` are the elementary right-handed rotations ([`axis_rotation`]).
///
/// For `ZYX` and `[a, b, c]`: `R = Rz(a) Ry(b) Rx(c)`.
pub fn euler_to_matrix(angles: [f64; 3], order: EulerOrder) -> Mat3 {
    let ax = order.axes();
    let m = mat3_mul(
        &axis_rotation(ax[0], angles[0]),
        &axis_rotation(ax[1], angles[1]),
    );
    mat3_mul(&m, &axis_rotation(ax[2], angles[2]))
}

/// Intrinsic Euler angles of a rotation matrix, inverse of [`euler_to_matrix`].
///
/// Ranges: first and third angle in (−π, π]; middle angle in [−π/2, π/2] (Tait–Bryan) or
/// [0, π] (proper Euler). Uses the quaternion method of Bernardes & Viollet (2022,
/// "Quaternion to Euler angles conversion: a direct, general and computationally efficient
/// method"): the middle angle is `2 atan2(√(c²+d²), √(a²+b²))` of permuted quaternion components,
/// the outer angles are the half-sum ± half-difference `atan2(b, a) ± atan2(d, c)`. This is well
/// conditioned everywhere: near gimbal lock the outer angles are individually ill-defined but
/// the matrix they give is accurate. At exact gimbal lock the coupled angle is put into the
/// first angle and the third is 0.
pub fn matrix_to_euler(m: &Mat3, order: EulerOrder) -> [f64; 3] {
    let q = matrix_to_quat(m);
    let ax = order.axes();
    // Intrinsic (s0, s1, s2) = extrinsic (s2, s1, s0) with reversed angles.
    let i = ax[2].index();
    let j = ax[1].index();
    let mut k = ax[0].index();
    let symmetric = i == k;
    if symmetric {
        k = 3 - i - j;
    }
    let (ii, jj, kk) = (i as i32, j as i32, k as i32);
    let sign = f64::from((ii - jj) * (jj - kk) * (kk - ii) / 2);
    let w = q[0];
    let (qi, qj, qk) = (q[1 + i], q[1 + j], q[1 + k]);
    let (a, b, c, d) = if symmetric {
        (w, qi, qj, qk * sign)
    } else {
        (w - qj, qi + qk * sign, qj + w, qk * sign - qi)
    };
    let hcd = c.hypot(d);
    let hab = a.hypot(b);
    let mut beta = 2.0 * hcd.atan2(hab);
    let half_sum = b.atan2(a);
    let half_diff = d.atan2(c);
    let (e0, mut e2) = if hcd == 0.0 {
        (2.0 * half_sum, 0.0)
    } else if hab == 0.0 {
        (-2.0 * half_diff, 0.0)
    } else {
        (half_sum - half_diff, half_sum + half_diff)
    };
    if !symmetric {
        e2 *= sign;
        beta -= FRAC_PI_2;
    }
    [wrap_pi(e2), beta, wrap_pi(e0)]
}

/// Wraps an angle into (−π, π].
fn wrap_pi(a: f64) -> f64 {
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}
