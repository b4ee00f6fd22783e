//! Root handling for learning (as GPDM users do): height kept, horizontal motion as a velocity
//! in the body's heading frame, heading change as a velocity, so a walk becomes stationary.

use crate::rotation::{Axis, Mat3, axis_rotation, mat3_mul, matrix_to_quat};
use std::f64::consts::{PI, TAU};

/// The two horizontal axes for an up axis, in right-handed cyclic order after `up`
/// (Y up ⇒ (Z, X); Z up ⇒ (X, Y); X up ⇒ (Y, Z)).
pub fn horizontal_axes(up: Axis) -> [Axis; 2] {
    match up {
        Axis::X => [Axis::Y, Axis::Z],
        Axis::Y => [Axis::Z, Axis::X],
        Axis::Z => [Axis::X, Axis::Y],
    }
}

/// Heading ψ of a world orientation about the up axis: the twist of the swing–twist split
/// `R = R_up(ψ) · S`, where `S`'s quaternion has no component along `up`:
/// `ψ = 2 atan2(q_up, q_w)`. Returns `(ψ, S)`.
pub fn split_heading(r: &Mat3, up: Axis) -> (f64, Mat3) {
    let q = matrix_to_quat(r);
    let psi = 2.0 * q[1 + up.index()].atan2(q[0]);
    let s = mat3_mul(&axis_rotation(up, -psi), r);
    (wrap(psi), s)
}

/// Wraps into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(TAU);
    if a > PI { a - TAU } else { a }
}

/// Root state per frame in world coordinates.
pub struct RootTrack {
    /// World position of the root per frame.
    pub positions: Vec<[f64; 3]>,
    /// Heading ψ_t per frame (continuous, unwrapped).
    pub headings: Vec<f64>,
}

/// Per-frame velocities in the heading frame: for t < T−1,
/// `d_t = R_up(ψ_t)ᵀ (x_{t+1} − x_t)` (horizontal components) and `ω_t = ψ_{t+1} − ψ_t`;
/// the last frame repeats the previous velocity (zero for a single frame).
pub fn to_velocities(track: &RootTrack, up: Axis) -> Vec<([f64; 2], f64)> {
    let h = horizontal_axes(up);
    let n = track.positions.len();
    let mut out = Vec::with_capacity(n);
    for t in 0..n.saturating_sub(1) {
        let (a, b) = (track.positions[t], track.positions[t + 1]);
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let rt = axis_rotation(up, -track.headings[t]);
        let local = crate::rotation::mat3_apply(&rt, d);
        out.push((
            [local[h[0].index()], local[h[1].index()]],
            track.headings[t + 1] - track.headings[t],
        ));
    }
    if n > 0 {
        out.push(out.last().copied().unwrap_or(([0.0, 0.0], 0.0)));
    }
    out
}

/// Inverse of [`to_velocities`]: `x_{t+1} = x_t + R_up(ψ_t) d_t`, `ψ_{t+1} = ψ_t + ω_t`,
/// starting from horizontal position `start` (components on the horizontal axes) and heading
/// `psi0`; `heights[t]` is the up coordinate. Returns world positions and headings.
pub fn integrate(
    velocities: &[([f64; 2], f64)],
    heights: &[f64],
    start: [f64; 2],
    psi0: f64,
    up: Axis,
) -> RootTrack {
    let h = horizontal_axes(up);
    let n = velocities.len().min(heights.len());
    let mut positions = Vec::with_capacity(n);
    let mut headings = Vec::with_capacity(n);
    let mut pos = [0.0; 3];
    pos[h[0].index()] = start[0];
    pos[h[1].index()] = start[1];
    let mut psi = psi0;
    for t in 0..n {
        pos[up.index()] = heights[t];
        positions.push(pos);
        headings.push(psi);
        let (d, w) = velocities[t];
        let mut local = [0.0; 3];
        local[h[0].index()] = d[0];
        local[h[1].index()] = d[1];
        let step = crate::rotation::mat3_apply(&axis_rotation(up, psi), local);
        pos[h[0].index()] += step[h[0].index()];
        pos[h[1].index()] += step[h[1].index()];
        psi += w;
    }
    RootTrack {
        positions,
        headings,
    }
}
