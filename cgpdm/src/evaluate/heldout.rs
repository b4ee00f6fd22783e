//! Held-out error of a forecaster on one held-out sequence y_0..y_{T−1} (T × C, the model's
//! columns), for dynamics of order p and a horizon of K frames:
//!
//! ```text
//! k-step error   e_k  = mean over t = p..T−K and the C columns of (ŷ_{t+k−1 | y_{<t}} − y_{t+k−1})²,
//!                       for k = 1 and k = K (the same starting frames t for both)
//! mse@K               = mean over t = p..p+K−1 and the columns of (ŷ_t − y_t)², ŷ the free
//!                       roll-out from the first p frames
//! DTW-MSE             = the DTW-aligned MSE ([`super::dtw`]) of the free roll-out's frames p..T
//!                       against y_p..y_{T−1}
//! err@h               = √(mean over the C columns of (ŷ_{p+k−1} − y_{p+k−1})²), ŷ the free
//!                       roll-out, k = max(1, round(h / frame time)): the RMSE (data units) of
//!                       the k-th predicted frame, k counted as in e_k (k = 1: ŷ_p, one frame
//!                       time after the last start frame y_{p−1}); none where p+k−1 ≥ T
//! angle@h             = mean over the rotation channels (exponential maps, three columns per
//!                       joint) of the geodesic angle in degrees between the predicted and the
//!                       recorded rotation of that same frame, 2 acos|⟨q̂, q⟩| for their unit
//!                       quaternions; only where rotation channels are given
//! relative            = error / v,  v = 1/C Σ_c var_t(y_tc)   (1.0: no better than the held-out
//!                       sequence's own mean)
//! ```
//!
//! ŷ_{t+k−1 | y_{<t}} is the forecaster's k-th frame ahead from the held-out frames before t
//! (for a model: from the latent points inferred for frames t−p..t−1, see
//! [`crate::Cgpdm::infer_latents`]). The roll-out's first p frames are the start, not a
//! prediction, and are left out of mse@K, DTW-MSE and err@h.
//!
//! The err@h horizons ([`HORIZONS_MS`]) are the ones motion-prediction papers report: 80, 160,
//! 320, 400 ms and 1 s. At 30 frames per second they are the predicted frames k = 2, 5, 10, 12
//! and 30 (80 ms is 2.4 frames, 160 ms 4.8, 320 ms 9.6).

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use super::EvalError;
use super::dtw::{Band, dtw};
use super::measures::check_finite;

/// Something that predicts a held-out sequence from its own past (a model or a baseline).
pub trait Forecaster {
    /// The frames t..t+k (k × C) predicted from the held-out frames before t (t ≥ order).
    ///
    /// # Errors
    /// A model failure (for example a non-finite generated point).
    fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError>;

    /// A free roll-out of `frames` frames (`frames × C`) from the held-out sequence's first
    /// `order` frames; its first `order` rows are the start.
    ///
    /// # Errors
    /// A model failure.
    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError>;
}

/// One error, in data units and as a fraction of the held-out data's variance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorValue {
    /// Mean squared error (data units squared).
    pub mse: f64,
    /// `mse` / the held-out data's mean column variance.
    pub relative: f64,
}

/// The held-out errors of one forecaster on one sequence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeldOutErrors {
    /// One-step-ahead error.
    pub step1: ErrorValue,
    /// K-step-ahead error.
    pub step_k: ErrorValue,
    /// MSE of the free roll-out over its first K predicted frames.
    pub rollout: ErrorValue,
    /// DTW-MSE of the free roll-out over the whole held-out sequence.
    pub dtw: ErrorValue,
}

/// The horizons of the err@h errors (milliseconds).
pub const HORIZONS_MS: [u32; 5] = [80, 160, 320, 400, 1000];

/// The free roll-out's error at one horizon (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HorizonError {
    /// The horizon h (milliseconds).
    pub ms: u32,
    /// The predicted frame nearest to it: k = max(1, round(h / frame time)).
    pub step: usize,
    /// The RMSE over the columns of the k-th predicted frame (data units); `None` where the
    /// held-out sequence ends before it.
    pub rmse: Option<f64>,
    /// The mean geodesic angle (degrees) between predicted and recorded joint rotations of the
    /// k-th predicted frame; `None` where it is past the end or no rotation channels are given
    /// (absent in older files).
    #[serde(default)]
    pub angle_deg: Option<f64>,
}

impl HorizonError {
    /// The table column: `err@80ms`, …, `err@1s` (whole seconds in seconds).
    pub fn column(&self) -> String {
        horizon_column(self.ms)
    }

    /// The table column of the angle error: `angle@80ms`, …, `angle@1s`.
    pub fn angle_column(&self) -> String {
        horizon_column(self.ms).replacen("err@", "angle@", 1)
    }
}

/// The unit quaternion (w, x, y, z) of the exponential map `v` (rotation by |v| about v/|v|).
fn quaternion(v: [f64; 3]) -> [f64; 4] {
    let theta = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    // sin(θ/2)/θ → 1/2 as θ → 0 (series to second order below 1e-6).
    let s = if theta < 1e-6 {
        0.5 - theta * theta / 48.0
    } else {
        (0.5 * theta).sin() / theta
    };
    [(0.5 * theta).cos(), s * v[0], s * v[1], s * v[2]]
}

/// The geodesic angle in degrees between the rotations of the exponential maps `a` and `b`,
/// in [0, 180]: 2 acos|⟨q_a, q_b⟩|, computed as 2 atan2(|v|, |w|) of the relative quaternion
/// q_a* q_b = (w, v) (acos loses half the digits near 0).
pub fn rotation_angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (qa, qb) = (quaternion(a), quaternion(b));
    let w = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3];
    let (va, vb) = ([qa[1], qa[2], qa[3]], [qb[1], qb[2], qb[3]]);
    let cross = [
        va[1] * vb[2] - va[2] * vb[1],
        va[2] * vb[0] - va[0] * vb[2],
        va[0] * vb[1] - va[1] * vb[0],
    ];
    let v: [f64; 3] = std::array::from_fn(|i| qa[0] * vb[i] - qb[0] * va[i] - cross[i]);
    let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    2.0 * norm.atan2(w.abs()).to_degrees()
}

/// The table column of horizon `ms`: `err@80ms`, `err@1s`.
pub fn horizon_column(ms: u32) -> String {
    if ms > 0 && ms % 1000 == 0 {
        format!("err@{}s", ms / 1000)
    } else {
        format!("err@{ms}ms")
    }
}

/// The predicted frame k nearest to `ms` milliseconds at `frame_time` seconds per frame:
/// max(1, round(h / frame time)), counted as in the k-step error (k = 1 is the first predicted
/// frame, one frame time after the last start frame).
pub fn horizon_step(ms: u32, frame_time: f64) -> usize {
    (f64::from(ms) / 1000.0 / frame_time).round().max(1.0) as usize
}

/// The err@h errors (see the module documentation) of the free roll-out `rollout` (at least T
/// frames, the first `order` of them the start) against `target` (T × C) at the horizons `ms`
/// (milliseconds), `frame_time` seconds per frame. A horizon past the held-out sequence's end
/// gets `None`.
///
/// # Errors
/// A frame time that is not positive, a roll-out shorter than T or with other columns, or
/// non-finite values in the frames compared.
pub fn horizon_errors(
    target: MatRef<'_, f64>,
    order: usize,
    rollout: MatRef<'_, f64>,
    frame_time: f64,
    ms: &[u32],
) -> Result<Vec<HorizonError>, EvalError> {
    horizon_errors_with_rotations(target, order, rollout, frame_time, ms, &[])
}

/// [`horizon_errors`] with the angle@h errors of the rotation channels `rotations` (each three
/// columns of `target` holding one joint's exponential map, see the module documentation).
///
/// # Errors
/// As [`horizon_errors`], and a rotation column out of range.
pub fn horizon_errors_with_rotations(
    target: MatRef<'_, f64>,
    order: usize,
    rollout: MatRef<'_, f64>,
    frame_time: f64,
    ms: &[u32],
    rotations: &[[usize; 3]],
) -> Result<Vec<HorizonError>, EvalError> {
    let (t_len, c) = (target.nrows(), target.ncols());
    if let Some(r) = rotations.iter().find(|r| r.iter().any(|&j| j >= c)) {
        return Err(EvalError::input(
            "rotation columns",
            format!("{r:?} for {c} columns"),
        ));
    }
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(EvalError::setting(
            "frame_time",
            format!("must be a positive number of seconds, got {frame_time}"),
        ));
    }
    if rollout.nrows() < t_len || rollout.ncols() != c {
        return Err(EvalError::input(
            "roll-out",
            format!(
                "{}×{} for a held-out sequence of {t_len}×{c}",
                rollout.nrows(),
                rollout.ncols()
            ),
        ));
    }
    ms.iter()
        .map(|&h| {
            let step = horizon_step(h, frame_time);
            let row = order + step - 1;
            let inside = row < t_len && c > 0;
            let rmse = if inside {
                check_finite("held-out data", target.subrows(row, 1))?;
                check_finite("roll-out", rollout.subrows(row, 1))?;
                let sq: f64 = (0..c)
                    .map(|j| (rollout[(row, j)] - target[(row, j)]).powi(2))
                    .sum();
                Some((sq / c as f64).sqrt())
            } else {
                None
            };
            let angle_deg = (inside && !rotations.is_empty()).then(|| {
                let at = |m: MatRef<'_, f64>, r: &[usize; 3]| r.map(|j| m[(row, j)]);
                rotations
                    .iter()
                    .map(|r| rotation_angle_deg(at(rollout, r), at(target, r)))
                    .sum::<f64>()
                    / rotations.len() as f64
            });
            Ok(HorizonError {
                ms: h,
                step,
                rmse,
                angle_deg,
            })
        })
        .collect()
}

/// Mean column variance of `y`.
fn mean_variance(y: MatRef<'_, f64>) -> f64 {
    let n = y.nrows() as f64;
    let mut total = 0.0;
    for j in 0..y.ncols() {
        let c = y.col(j);
        let mean = (0..y.nrows()).map(|i| c[i]).sum::<f64>() / n;
        total += (0..y.nrows()).map(|i| (c[i] - mean).powi(2)).sum::<f64>() / n;
    }
    total / y.ncols() as f64
}

/// The held-out errors (see the module documentation) of `forecaster` on `target` (T × C) for
/// order `order` and horizon `horizon`, where `rollout` is the forecaster's free roll-out of
/// at least T frames (only its first T are compared).
///
/// # Errors
/// A horizon of 0 or longer than the T − order predicted frames, a roll-out shorter than T or
/// with other columns, non-finite values, a held-out sequence that is constant, or a
/// forecaster failure.
pub fn held_out_errors(
    forecaster: &dyn Forecaster,
    target: MatRef<'_, f64>,
    order: usize,
    horizon: usize,
    band: Band,
    rollout: MatRef<'_, f64>,
) -> Result<HeldOutErrors, EvalError> {
    let (t_len, c) = (target.nrows(), target.ncols());
    if horizon == 0 {
        return Err(EvalError::setting("horizon", "must be at least 1 frame"));
    }
    if t_len < order + horizon {
        return Err(EvalError::setting(
            "horizon",
            format!(
                "{horizon} frames ahead needs a held-out sequence of at least order + horizon = {} frames, this one has {t_len}",
                order + horizon
            ),
        ));
    }
    if rollout.nrows() < t_len || rollout.ncols() != c {
        return Err(EvalError::input(
            "roll-out",
            format!(
                "{}×{} for a held-out sequence of {t_len}×{c}",
                rollout.nrows(),
                rollout.ncols()
            ),
        ));
    }
    check_finite("held-out data", target)?;
    check_finite("roll-out", rollout.subrows(0, t_len))?;
    let v = mean_variance(target);
    if v.is_nan() || v <= 0.0 {
        return Err(EvalError::input(
            "held-out data",
            "is constant (no variance to compare errors with)",
        ));
    }
    let value = |mse: f64| ErrorValue {
        mse,
        relative: mse / v,
    };
    let sq = |a: MatRef<'_, f64>, i: usize, t: usize| -> f64 {
        (0..c).map(|j| (a[(i, j)] - target[(t, j)]).powi(2)).sum()
    };
    let (mut e1, mut ek, mut count) = (0.0, 0.0, 0usize);
    for t in order..=t_len - horizon {
        let ahead = forecaster.ahead(t, horizon)?;
        check_finite("prediction", ahead.as_ref())?;
        e1 += sq(ahead.as_ref(), 0, t);
        ek += sq(ahead.as_ref(), horizon - 1, t + horizon - 1);
        count += 1;
    }
    let denom = (count * c) as f64;
    let free: f64 = (order..order + horizon)
        .map(|t| sq(rollout, t, t))
        .sum::<f64>()
        / (horizon * c) as f64;
    let aligned = dtw(
        rollout.subrows(order, t_len - order),
        target.subrows(order, t_len - order),
        band,
    )?;
    Ok(HeldOutErrors {
        step1: value(e1 / denom),
        step_k: value(ek / denom),
        rollout: value(free),
        dtw: value(aligned.mse),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rodrigues' rotation matrix of the exponential map `v`.
    fn matrix(v: [f64; 3]) -> [[f64; 3]; 3] {
        let t = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let k = if t > 0.0 {
            v.map(|x| x / t)
        } else {
            [1.0, 0.0, 0.0]
        };
        let (s, c) = t.sin_cos();
        let kk = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let k2: f64 = (0..3).map(|l| kk[i][l] * kk[l][j]).sum();
                r[i][j] = f64::from(u8::from(i == j)) + s * kk[i][j] + (1.0 - c) * k2;
            }
        }
        r
    }

    #[test]
    fn the_rotation_angle_is_the_trace_formula_and_a_metric() {
        // Against acos((tr(RaᵀRb) − 1)/2) of Rodrigues' matrices, for maps of all sizes.
        let maps = [
            [0.0, 0.0, 0.0],
            [0.3, -0.2, 0.1],
            [1.5, 0.4, -0.7],
            [-2.0, 1.0, 0.5],
            [0.0, 3.0, 0.1],
            [1e-8, 0.0, 2e-8],
        ];
        for &a in &maps {
            for &b in &maps {
                let (ra, rb) = (matrix(a), matrix(b));
                let tr: f64 = (0..3)
                    .map(|i| (0..3).map(|l| ra[l][i] * rb[l][i]).sum::<f64>())
                    .sum();
                let want = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
                let got = rotation_angle_deg(a, b);
                assert!(
                    (got - want).abs() < 1e-6,
                    "{a:?} {b:?}: {got} against {want}"
                );
                assert!((got - rotation_angle_deg(b, a)).abs() < 1e-12);
            }
        }
        // The angle from the identity is |v| (up to 180°), and v and v + 2π v/|v| are one
        // rotation.
        assert!((rotation_angle_deg([0.0; 3], [0.0, 0.0, 1.0]) - 1f64.to_degrees()).abs() < 1e-9);
        let v = [0.6, -0.8, 0.0];
        let w = v.map(|x| x * (1.0 + 2.0 * std::f64::consts::PI));
        assert!(rotation_angle_deg(v, w) < 1e-6);
    }

    #[test]
    fn angle_errors_average_the_joints_of_the_predicted_frame() {
        // Two joints (columns 1..4 and 4..7) and a non-rotation column 0; the roll-out turns
        // the second joint by 30° about z from frame 3 on.
        let mut target = Mat::from_fn(12, 7, |t, c| 0.01 * (t * 7 + c) as f64);
        for t in 0..12 {
            target[(t, 4)] = 0.0;
            target[(t, 5)] = 0.0;
        }
        let mut roll = target.clone();
        for t in 3..12 {
            roll[(t, 6)] += 30f64.to_radians();
        }
        let rotations = [[1, 2, 3], [4, 5, 6]];
        let e = horizon_errors_with_rotations(
            target.as_ref(),
            2,
            roll.as_ref(),
            0.1,
            &[100, 200, 2000],
            &rotations,
        )
        .unwrap();
        // 100 ms: predicted frame 1 = row 2, before the turn; 200 ms: row 3.
        assert!(e[0].angle_deg.unwrap() < 1e-9, "{:?}", e[0]);
        assert!((e[1].angle_deg.unwrap() - 15.0).abs() < 1e-9, "{:?}", e[1]);
        assert_eq!(e[2].angle_deg, None, "past the end");
        assert_eq!(e[1].angle_column(), "angle@200ms");
        // Without rotation channels: no angle; a rotation column out of range is refused.
        let plain = horizon_errors(target.as_ref(), 2, roll.as_ref(), 0.1, &[200]).unwrap();
        assert_eq!(plain[0].angle_deg, None);
        assert!(
            horizon_errors_with_rotations(
                target.as_ref(),
                2,
                roll.as_ref(),
                0.1,
                &[200],
                &[[5, 6, 7]]
            )
            .is_err()
        );
    }

    /// Predicts the truth shifted by a constant.
    struct Offset<'a> {
        truth: MatRef<'a, f64>,
        offset: f64,
    }

    impl Forecaster for Offset<'_> {
        fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
            Ok(Mat::from_fn(k, self.truth.ncols(), |i, j| {
                self.truth[(t + i, j)] + self.offset
            }))
        }
        fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
            Ok(Mat::from_fn(frames, self.truth.ncols(), |i, j| {
                self.truth[(i.min(self.truth.nrows() - 1), j)] + self.offset
            }))
        }
    }

    #[test]
    fn errors_of_a_known_offset_and_of_the_mean() {
        let y = Mat::from_fn(40, 2, |t, j| ((t as f64) * 0.4 + j as f64).sin());
        let f = Offset {
            truth: y.as_ref(),
            offset: 0.5,
        };
        let roll = f.rollout(60).unwrap();
        let e = held_out_errors(&f, y.as_ref(), 2, 5, Band::default(), roll.as_ref()).unwrap();
        for v in [e.step1, e.step_k, e.rollout] {
            assert!((v.mse - 0.25).abs() < 1e-12, "{v:?}");
            assert!((v.relative - 0.25 / mean_variance(y.as_ref())).abs() < 1e-12);
        }
        // DTW can only lower a constant offset's cost.
        assert!(e.dtw.mse <= 0.25 + 1e-12);
        // Predicting the held-out mean: relative error 1 for the roll-out over the whole.
        let mean: Vec<f64> = (0..2)
            .map(|j| (0..40).map(|t| y[(t, j)]).sum::<f64>() / 40.0)
            .collect();
        let flat = Mat::from_fn(40, 2, |_, j| mean[j]);
        let f = Offset {
            truth: flat.as_ref(),
            offset: 0.0,
        };
        let e = held_out_errors(&f, y.as_ref(), 0, 40, Band::Frames(0), flat.as_ref()).unwrap();
        assert!((e.rollout.relative - 1.0).abs() < 1e-12, "{e:?}");
        assert!((e.dtw.relative - 1.0).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn horizon_errors_pick_the_nearest_predicted_frame() {
        // Frame time 1/30 s: 80 ms -> k = 2, 160 ms -> 5, 320 ms -> 10, 400 ms -> 12, 1 s -> 30.
        let dt = 1.0 / 30.0;
        let steps: Vec<usize> = HORIZONS_MS.iter().map(|&h| horizon_step(h, dt)).collect();
        assert_eq!(steps, [2, 5, 10, 12, 30]);
        let names: Vec<String> = HORIZONS_MS.iter().map(|&h| horizon_column(h)).collect();
        assert_eq!(
            names,
            ["err@80ms", "err@160ms", "err@320ms", "err@400ms", "err@1s"]
        );
        // A tiny example: order 2, 2 columns, T = 14; the roll-out is off by (r, −2r) at row r,
        // so the RMSE over the columns of row r is √((r² + 4r²)/2) = r √2.5. The k-th predicted
        // frame is row p + k − 1 = k + 1.
        let y = Mat::from_fn(14, 2, |t, j| (t * (j + 1)) as f64 * 0.1);
        let roll = Mat::from_fn(20, 2, |t, j| {
            y[(t.min(13), j)] + if j == 0 { t as f64 } else { -2.0 * t as f64 }
        });
        let e = horizon_errors(y.as_ref(), 2, roll.as_ref(), dt, &HORIZONS_MS).unwrap();
        let rmse = |row: usize| row as f64 * 2.5f64.sqrt();
        assert_eq!(e.len(), 5);
        assert_eq!((e[0].ms, e[0].step), (80, 2));
        assert!((e[0].rmse.unwrap() - rmse(3)).abs() < 1e-12, "{e:?}");
        assert!((e[1].rmse.unwrap() - rmse(6)).abs() < 1e-12, "{e:?}");
        assert!((e[2].rmse.unwrap() - rmse(11)).abs() < 1e-12, "{e:?}");
        // 400 ms is row 13, the last held-out frame; 1 s (row 31) is past the end: no value.
        assert!((e[3].rmse.unwrap() - rmse(13)).abs() < 1e-12, "{e:?}");
        assert_eq!((e[4].step, e[4].rmse), (30, None));
        assert_eq!(e[4].column(), "err@1s");
        // One frame less and 400 ms is past the end too, not a panic.
        let e = horizon_errors(y.subrows(0, 13), 2, roll.as_ref(), dt, &HORIZONS_MS).unwrap();
        assert_eq!(e[3].rmse, None);
        assert!(e[2].rmse.is_some());
        // Frames coarser than a horizon still compare the first predicted frame.
        assert_eq!(horizon_step(80, 0.5), 1);
        assert!(horizon_errors(y.as_ref(), 2, roll.as_ref(), 0.0, &HORIZONS_MS).is_err());
        assert!(horizon_errors(y.as_ref(), 2, roll.subrows(0, 10), dt, &HORIZONS_MS).is_err());
    }

    #[test]
    fn bad_horizons_and_inputs_are_errors() {
        let y = Mat::from_fn(10, 2, |t, j| (t + j) as f64);
        let f = Offset {
            truth: y.as_ref(),
            offset: 0.0,
        };
        let roll = f.rollout(10).unwrap();
        let run = |order, horizon, roll: MatRef<'_, f64>| {
            held_out_errors(&f, y.as_ref(), order, horizon, Band::default(), roll)
        };
        assert!(run(2, 0, roll.as_ref()).is_err());
        let e = run(2, 9, roll.as_ref()).unwrap_err();
        assert!(
            e.to_string().contains("at least order + horizon = 11"),
            "{e}"
        );
        assert!(run(2, 8, roll.as_ref()).is_ok());
        assert!(run(2, 3, roll.subrows(0, 9)).is_err());
        let constant = Mat::from_fn(10, 2, |_, _| 1.0);
        let g = Offset {
            truth: constant.as_ref(),
            offset: 0.0,
        };
        assert!(
            held_out_errors(
                &g,
                constant.as_ref(),
                1,
                2,
                Band::default(),
                constant.as_ref()
            )
            .is_err()
        );
    }
}
