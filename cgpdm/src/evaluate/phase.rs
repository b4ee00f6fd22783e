//! Synchronisation, measured: the phase difference between two parts over time, from their
//! latent trajectories or from their data.
//!
//! Method:
//! 1. For each part, the *phase plane* is spanned by the first two principal components of the
//!    part's training latents (or training data), centred at their mean. The second axis is oriented so
//!    that the phase increases along the training data (both parts then turn the same way).
//! 2. The phase of a latent point x is φ = atan2(⟨x − μ, e₂⟩, ⟨x − μ, e₁⟩); along a trajectory
//!    it is unwrapped (consecutive values differ by less than π).
//! 3. The *learned phase relation* Δ* is the circular mean of φ_upper − φ_lower over the
//!    training frames.
//! 4. For a generated roll-out the phase error is e(t) = wrap(φ_upper(t) − φ_lower(t) − Δ*)
//!    in (−π, π]. The angle of a point in its plane does not advance uniformly within a gait
//!    cycle, so e(t) ripples within each cycle even when the parts keep their learned relation;
//!    the *cycle-mean error* ē(t) is the circular mean of e over a centred window of one period
//!    (`window` frames; 1 = no averaging, [`circular_smooth`]).
//! 5. A roll-out is *synchronised* from the first frame after which |ē(t)| stays within the
//!    tolerance (10% of the largest possible error π, i.e. 18°) until the end of the roll-out;
//!    if the last frame is outside the tolerance it never synchronises.
//!
//! Frames where a trajectory is closer to its plane's centre than 10% of the training radius
//! have no defined phase; they count as "not synchronised".

use std::f64::consts::PI;

use faer::{Mat, MatRef, Side};

use super::EvalError;

/// Tolerance of the synchronisation criterion, as a fraction of π.
pub const TOLERANCE_FRACTION: f64 = 0.1;

/// Fraction of the training radius below which a point has no defined phase.
pub const MIN_RADIUS_FRACTION: f64 = 0.1;

/// Wraps an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Unwraps a sequence of angles: adds multiples of 2π so that consecutive values differ by at
/// most π. Non-finite entries are passed through and do not reset the reference.
pub fn unwrap(angles: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(angles.len());
    let mut prev: Option<f64> = None;
    for &a in angles {
        if !a.is_finite() {
            out.push(a);
            continue;
        }
        let v = match prev {
            None => a,
            Some(p) => p + wrap(a - p),
        };
        out.push(v);
        prev = Some(v);
    }
    out
}

/// Circular mean of the finite angles (atan2 of the mean sine and cosine); NaN if none.
pub fn circular_mean(angles: &[f64]) -> f64 {
    let (mut s, mut c, mut n) = (0.0, 0.0, 0usize);
    for a in angles.iter().filter(|a| a.is_finite()) {
        s += a.sin();
        c += a.cos();
        n += 1;
    }
    if n == 0 { f64::NAN } else { s.atan2(c) }
}

/// The phase plane of one part (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct PhasePlane {
    /// Mean of the training latents.
    pub mean: Vec<f64>,
    /// First principal axis.
    pub e1: Vec<f64>,
    /// Second principal axis, oriented so that the training phase increases.
    pub e2: Vec<f64>,
    /// Root-mean-square distance of the projected training latents from the centre.
    pub radius: f64,
    /// Share of the training latents' variance in the plane.
    pub explained: f64,
}

impl PhasePlane {
    /// The plane of the training latents `x` (frames × q, q ≥ 2, at least 3 frames).
    ///
    /// # Errors
    /// Fewer than 2 columns or 3 frames, or points that do not spread in a plane.
    pub fn from_training(x: MatRef<'_, f64>) -> Result<Self, EvalError> {
        let (n, q) = (x.nrows(), x.ncols());
        let bad = |reason: String| EvalError::input("phase plane", reason);
        if q < 2 || n < 3 {
            return Err(bad(format!(
                "needs ≥ 2 dimensions and ≥ 3 frames, got {n}×{q}"
            )));
        }
        let mean: Vec<f64> = (0..q)
            .map(|j| (0..n).map(|i| x[(i, j)]).sum::<f64>() / n as f64)
            .collect();
        let cov = Mat::<f64>::from_fn(q, q, |a, b| {
            (0..n)
                .map(|i| (x[(i, a)] - mean[a]) * (x[(i, b)] - mean[b]))
                .sum::<f64>()
                / n as f64
        });
        let eig = cov
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| bad(format!("eigendecomposition of the covariance: {e:?}")))?;
        // Eigenvalues ascending: the last two columns are the principal axes.
        let u = eig.U();
        let s = eig.S();
        let total: f64 = (0..q).map(|k| s[k]).sum();
        let e1: Vec<f64> = (0..q).map(|i| u[(i, q - 1)]).collect();
        let mut e2: Vec<f64> = (0..q).map(|i| u[(i, q - 2)]).collect();
        let explained = if total > 0.0 {
            (s[q - 1] + s[q - 2]) / total
        } else {
            0.0
        };
        let mut plane = PhasePlane {
            mean,
            e1,
            e2: e2.clone(),
            radius: 1.0,
            explained,
        };
        let mut r2 = 0.0;
        for i in 0..n {
            let (a, b) = plane.project(row(x, i).as_slice());
            r2 += a * a + b * b;
        }
        plane.radius = (r2 / n as f64).sqrt();
        if !(plane.radius.is_finite() && plane.radius > 0.0) {
            return Err(bad("the training points do not spread in a plane".into()));
        }
        let phase = unwrap(&plane.raw_phases(x));
        if phase[n - 1] < phase[0] {
            e2.iter_mut().for_each(|v| *v = -*v);
            plane.e2 = e2;
        }
        Ok(plane)
    }

    /// Coordinates of `x` in the plane.
    pub fn project(&self, x: &[f64]) -> (f64, f64) {
        let mut a = 0.0;
        let mut b = 0.0;
        for (k, (xk, mk)) in x.iter().zip(&self.mean).enumerate() {
            let d = xk - mk;
            a += d * self.e1[k];
            b += d * self.e2[k];
        }
        (a, b)
    }

    fn raw_phases(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        (0..x.nrows())
            .map(|i| {
                let (a, b) = self.project(row(x, i).as_slice());
                if (a * a + b * b).sqrt() < MIN_RADIUS_FRACTION * self.radius {
                    f64::NAN
                } else {
                    b.atan2(a)
                }
            })
            .collect()
    }

    /// Unwrapped phase of every frame of `x` (NaN where the point is too near the centre).
    pub fn phases(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        unwrap(&self.raw_phases(x))
    }
}

fn row(x: MatRef<'_, f64>, i: usize) -> Vec<f64> {
    (0..x.ncols()).map(|j| x[(i, j)]).collect()
}

/// Phase difference φ_a − φ_b per frame (wrapped), NaN where either phase is undefined.
pub fn phase_difference(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            if x.is_finite() && y.is_finite() {
                wrap(x - y)
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The first frame from which every |error| (finite) stays ≤ `tol` to the end; `None` when
/// the last frame is outside (or undefined).
pub fn frames_to_sync(errors: &[f64], tol: f64) -> Option<usize> {
    let mut first = None;
    for (t, e) in errors.iter().enumerate().rev() {
        if e.is_finite() && e.abs() <= tol {
            first = Some(t);
        } else {
            break;
        }
    }
    first
}

/// Circular mean of the finite angles in a centred window of `window` frames around every
/// frame; near the ends the window is shifted inwards (kept at full length, so it still spans
/// a whole cycle); NaN where the window holds no finite angle. `window ≤ 1` returns the angles
/// unchanged.
pub fn circular_smooth(angles: &[f64], window: usize) -> Vec<f64> {
    if window <= 1 {
        return angles.to_vec();
    }
    let n = angles.len();
    let half = (window - 1) / 2;
    (0..n)
        .map(|t| {
            let lo = t.saturating_sub(half).min(n.saturating_sub(window));
            let hi = (lo + window).min(n);
            circular_mean(&angles[lo..hi])
        })
        .collect()
}

/// The synchronisation analysis of one roll-out.
#[derive(Clone, Debug)]
pub struct SyncResult {
    /// Phase error e(t) = wrap(φ_a − φ_b − Δ*) per frame (radians).
    pub raw_error: Vec<f64>,
    /// Cycle-mean phase error ē(t) (radians): [`circular_smooth`] of `raw_error`.
    pub error: Vec<f64>,
    /// Frames until |ē| stays within the tolerance (`None`: never within the roll-out).
    pub frames_to_sync: Option<usize>,
    /// Mean |e| over the last quarter of the roll-out (radians).
    pub final_error: f64,
}

/// Analyses a roll-out of two parts against the learned relation `reference` (Δ*), averaging
/// the phase error over `window` frames (one period; 1 = none).
pub fn analyse(
    plane_a: &PhasePlane,
    plane_b: &PhasePlane,
    xa: MatRef<'_, f64>,
    xb: MatRef<'_, f64>,
    reference: f64,
    window: usize,
) -> SyncResult {
    analyse_phases(&plane_a.phases(xa), &plane_b.phases(xb), reference, window)
}

/// [`analyse`] for given phases φ_a(t), φ_b(t) (radians, NaN where undefined).
pub fn analyse_phases(
    phase_a: &[f64],
    phase_b: &[f64],
    reference: f64,
    window: usize,
) -> SyncResult {
    let diff = phase_difference(phase_a, phase_b);
    let raw_error: Vec<f64> = diff
        .iter()
        .map(|d| {
            if d.is_finite() {
                wrap(d - reference)
            } else {
                *d
            }
        })
        .collect();
    let error = circular_smooth(&raw_error, window);
    let tail = &error[error.len() - error.len().div_ceil(4)..];
    let finite: Vec<f64> = tail
        .iter()
        .filter(|e| e.is_finite())
        .map(|e| e.abs())
        .collect();
    let final_error = if finite.len() == tail.len() && !finite.is_empty() {
        finite.iter().sum::<f64>() / finite.len() as f64
    } else {
        f64::NAN
    };
    SyncResult {
        frames_to_sync: frames_to_sync(&error, TOLERANCE_FRACTION * PI),
        raw_error,
        error,
        final_error,
    }
}

/// The phase of a single quasi-periodic signal (e.g. a joint angle) from its phase plane
/// (x − μ, −ẋ/ω): φ = atan2(−ẋ/ω, x − μ), so that x = μ + A cos θ has phase θ. ẋ by central
/// differences (one-sided at the ends), ω = 2π/period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalPhase {
    /// Mean of the training signal.
    pub mean: f64,
    /// Amplitude √2·s.d. of the training signal (a sinusoid's amplitude).
    pub amplitude: f64,
    /// Angular frequency ω (radians per frame).
    pub omega: f64,
}

impl SignalPhase {
    /// From a training signal and its period in frames.
    ///
    /// # Errors
    /// Fewer than 3 frames, a period that is not positive, or a constant signal.
    pub fn from_training(x: &[f64], period: f64) -> Result<Self, EvalError> {
        let n = x.len();
        let bad = |reason: String| EvalError::input("signal phase", reason);
        if n < 3 || !(period.is_finite() && period > 0.0) {
            return Err(bad(format!(
                "needs ≥ 3 frames and a positive period, got {n} and {period}"
            )));
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let amplitude = (2.0 * var).sqrt();
        if !(amplitude.is_finite() && amplitude > 0.0) {
            return Err(bad("the training signal is constant".into()));
        }
        Ok(SignalPhase {
            mean,
            amplitude,
            omega: 2.0 * PI / period,
        })
    }

    /// Unwrapped phase of every frame of `x` (NaN where the point is nearer the centre than
    /// [`MIN_RADIUS_FRACTION`] of the amplitude).
    pub fn phases(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let raw: Vec<f64> = (0..n)
            .map(|t| {
                let v = match (t.checked_sub(1), (t + 1 < n).then_some(t + 1)) {
                    (Some(a), Some(b)) => (x[b] - x[a]) / 2.0,
                    (None, Some(b)) => x[b] - x[t],
                    (Some(a), None) => x[t] - x[a],
                    (None, None) => 0.0,
                };
                let (c, s) = (
                    (x[t] - self.mean) / self.amplitude,
                    -v / self.omega / self.amplitude,
                );
                if (c * c + s * s).sqrt() < MIN_RADIUS_FRACTION {
                    f64::NAN
                } else {
                    s.atan2(c)
                }
            })
            .collect();
        unwrap(&raw)
    }
}

/// The learned phase relation Δ*: circular mean of φ_a − φ_b over the training latents.
pub fn learned_relation(
    plane_a: &PhasePlane,
    plane_b: &PhasePlane,
    xa: MatRef<'_, f64>,
    xb: MatRef<'_, f64>,
) -> f64 {
    circular_mean(&phase_difference(&plane_a.phases(xa), &plane_b.phases(xb)))
}

/// Mean period (frames per cycle) of an unwrapped phase: 2π over the mean phase step.
pub fn period(phase: &[f64]) -> f64 {
    let steps: Vec<f64> = phase
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.is_finite())
        .collect();
    if steps.is_empty() {
        return f64::NAN;
    }
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    2.0 * PI / mean
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3-D latent circle of period `period` frames with phase offset `phi` and a tilt.
    fn circle(n: usize, period: f64, phi: impl Fn(usize) -> f64, reverse: bool) -> Mat<f64> {
        Mat::from_fn(n, 3, |t, j| {
            let mut a = 2.0 * PI * t as f64 / period + phi(t);
            if reverse {
                a = -a;
            }
            match j {
                0 => 1.0 + 2.0 * a.cos(),
                1 => -0.5 + 2.0 * a.sin() + 0.3 * a.cos(),
                _ => 0.05 * a.sin(),
            }
        })
    }

    #[test]
    fn wrap_and_unwrap_are_consistent() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        let truth: Vec<f64> = (0..100).map(|t| 0.3 * t as f64).collect();
        let wrapped: Vec<f64> = truth.iter().map(|a| wrap(*a)).collect();
        let back = unwrap(&wrapped);
        for (a, b) in truth.iter().zip(&back) {
            assert!((a - b).abs() < 1e-9);
        }
        assert!((circular_mean(&[PI - 0.1, -PI + 0.1]).abs() - PI).abs() < 1e-9);
    }

    #[test]
    fn plane_recovers_the_period_and_orientation() {
        let x = circle(120, 30.0, |_| 0.0, true);
        let plane = PhasePlane::from_training(x.as_ref()).unwrap();
        assert!(plane.explained > 0.99);
        // Oriented so that the phase increases although the circle turns the other way.
        let p = plane.phases(x.as_ref());
        // The tilt makes the projected circle an ellipse whose angle does not advance
        // uniformly, so 119 steps (not whole cycles) give the period to about 0.1%.
        assert!((period(&p) - 30.0).abs() < 0.05, "period {}", period(&p));
    }

    #[test]
    fn a_constant_offset_is_the_learned_relation_and_is_synchronised_from_the_start() {
        let a = circle(90, 30.0, |_| 0.0, false);
        let b = circle(90, 30.0, |_| -0.7, false);
        let (pa, pb) = (
            PhasePlane::from_training(a.as_ref()).unwrap(),
            PhasePlane::from_training(b.as_ref()).unwrap(),
        );
        let rel = learned_relation(&pa, &pb, a.as_ref(), b.as_ref());
        // Non-uniform angular speed on the tilted circle: the difference ripples slightly.
        assert!((rel - 0.7).abs() < 1e-3, "relation {rel}");
        let r = analyse(&pa, &pb, a.as_ref(), b.as_ref(), rel, 1);
        assert_eq!(r.frames_to_sync, Some(0));
    }

    #[test]
    fn a_decaying_offset_synchronises_when_it_enters_the_tolerance() {
        let a = circle(200, 30.0, |_| 0.0, false);
        // Offset 2 rad decaying with rate 0.05/frame: |e| ≤ 0.1π after ln(2/(0.1π))/0.05 frames.
        let b = circle(200, 30.0, |t| 2.0 * (-0.05 * t as f64).exp(), false);
        let (pa, pb) = (
            PhasePlane::from_training(a.as_ref()).unwrap(),
            PhasePlane::from_training(a.as_ref()).unwrap(),
        );
        let r = analyse(&pa, &pb, a.as_ref(), b.as_ref(), 0.0, 1);
        let expected = ((2.0 / (0.1 * PI)).ln() / 0.05).ceil() as usize;
        let got = r.frames_to_sync.unwrap();
        // Within a few frames: the plane's angle runs non-uniformly on the tilted circle.
        assert!(
            got.abs_diff(expected) <= 4,
            "got {got}, expected {expected}"
        );
    }

    #[test]
    fn a_persistent_offset_never_synchronises() {
        let a = circle(100, 30.0, |_| 0.0, false);
        let b = circle(100, 27.0, |_| 1.0, false);
        let plane = PhasePlane::from_training(a.as_ref()).unwrap();
        let r = analyse(&plane, &plane, a.as_ref(), b.as_ref(), 0.0, 1);
        assert_eq!(r.frames_to_sync, None);
        // A trajectory collapsed to the centre has no phase: never synchronised either.
        let still = Mat::from_fn(100, 3, |_, j| plane.mean[j]);
        assert_eq!(
            analyse(&plane, &plane, a.as_ref(), still.as_ref(), 0.0, 30).frames_to_sync,
            None
        );
    }

    #[test]
    fn a_within_cycle_ripple_is_averaged_out_but_a_decaying_offset_is_not() {
        // b runs ahead of a by a ripple of amplitude 0.6 rad (34°) with the cycle's period,
        // plus an offset 2 exp(−0.05 t): the raw error never stays within 18°, the cycle mean
        // does once the offset has decayed.
        let period = 30.0;
        let ripple = |t: usize| 0.6 * (2.0 * PI * t as f64 / period).sin();
        let a = circle(300, period, |_| 0.0, false);
        let b = circle(
            300,
            period,
            |t| ripple(t) + 2.0 * (-0.05 * t as f64).exp(),
            false,
        );
        let pa = PhasePlane::from_training(a.as_ref()).unwrap();
        let raw = analyse(&pa, &pa, a.as_ref(), b.as_ref(), 0.0, 1);
        // The raw error crosses zero twice a cycle, so at most the last few frames are inside.
        assert!(
            raw.frames_to_sync.is_none_or(|f| f > 280),
            "raw {:?}",
            raw.frames_to_sync
        );
        let r = analyse(&pa, &pa, a.as_ref(), b.as_ref(), 0.0, 30);
        let expected = ((2.0 / (0.1 * PI)).ln() / 0.05).ceil() as usize;
        let got = r.frames_to_sync.unwrap();
        // The centred window sees the decaying offset half a window early or late.
        assert!(
            got.abs_diff(expected) <= 8,
            "got {got}, expected about {expected}"
        );
        assert!(r.final_error < 0.02, "final error {}", r.final_error);
    }

    #[test]
    fn circular_smoothing_handles_the_wrap_and_short_windows() {
        let x = [PI - 0.05, -PI + 0.05, PI - 0.05, -PI + 0.05];
        for v in circular_smooth(&x, 3) {
            assert!((v.abs() - PI).abs() < 0.06, "{v}");
        }
        assert_eq!(circular_smooth(&[0.1, 0.2], 1), vec![0.1, 0.2]);
        assert!(circular_smooth(&[f64::NAN, f64::NAN], 2)[0].is_nan());
    }

    #[test]
    fn the_signal_phase_of_a_cosine_is_its_argument() {
        let period = 30.0;
        let w = 2.0 * PI / period;
        let a: Vec<f64> = (0..120).map(|t| 3.0 + 2.0 * (w * t as f64).cos()).collect();
        let b: Vec<f64> = (0..120)
            .map(|t| 3.0 + 2.0 * (w * t as f64 - 0.7).cos())
            .collect();
        let sp = SignalPhase::from_training(&a, period).unwrap();
        let pa = sp.phases(&a);
        // Interior frames: central differences shrink the velocity by sinc(ω) only.
        for (t, p) in pa.iter().enumerate().take(119).skip(1) {
            assert!((p - w * t as f64).abs() < 0.02, "frame {t}: {p}");
        }
        let pb = sp.phases(&b);
        let rel = circular_mean(&phase_difference(&pa, &pb));
        assert!((rel - 0.7).abs() < 0.02, "relation {rel}");
        let r = analyse_phases(&pa, &pb, rel, 30);
        assert_eq!(r.frames_to_sync, Some(0));
        assert!(SignalPhase::from_training(&[1.0; 10], 30.0).is_err());
    }
}
