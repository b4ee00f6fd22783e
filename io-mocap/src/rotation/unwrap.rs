//! Unwrapping of exponential-map sequences (Grassia 1998, §4): among the rotation vectors that
//! give the same rotation, pick the one closest to the previous frame.

use std::f64::consts::TAU;

/// Among the rotation vectors equivalent to `v` — all `u (θ + 2πk)`, k ∈ ℤ, with `θ = |v|`,
/// `u = v/θ` (for `v = 0`: all `u 2πk` for any unit `u`) — returns the one closest (Euclidean) to
/// `prev`.
///
/// The distance `|prev − u t|²` is minimised over `t = θ + 2πk` at the `k` nearest to
/// `(u·prev − θ)/2π`. All equivalents lie on one line, 2π apart, so if the true path moves by less
/// than π per frame the unwrapped sequence follows it exactly.
pub fn unwrap_expmap(prev: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let theta = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let (u, theta) = if theta > 0.0 {
        ([v[0] / theta, v[1] / theta, v[2] / theta], theta)
    } else {
        let p = (prev[0] * prev[0] + prev[1] * prev[1] + prev[2] * prev[2]).sqrt();
        if p.is_nan() || p <= 0.0 || !p.is_finite() {
            return v;
        }
        ([prev[0] / p, prev[1] / p, prev[2] / p], 0.0)
    };
    if !theta.is_finite() {
        return v;
    }
    let proj = u[0] * prev[0] + u[1] * prev[1] + u[2] * prev[2];
    if !proj.is_finite() {
        return v;
    }
    let k = ((proj - theta) / TAU).round();
    let t = theta + TAU * k;
    [u[0] * t, u[1] * t, u[2] * t]
}

/// Unwraps a sequence in place: `seq[i] ← unwrap_expmap(seq[i−1], seq[i])` for i = 1, 2, …
/// (`seq[0]` is kept), so consecutive frames stay close and the channels are continuous.
pub fn unwrap_expmaps(seq: &mut [[f64; 3]]) {
    for i in 1..seq.len() {
        seq[i] = unwrap_expmap(seq[i - 1], seq[i]);
    }
}
