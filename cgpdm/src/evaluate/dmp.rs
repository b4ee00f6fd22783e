//! The `dmp` baseline: a rhythmic dynamic movement primitive per channel (Ijspeert, Nakanishi,
//! Hoffmann, Pastor & Schaal, Neural Computation 2013, section 2.1.2), fitted on the training
//! frames, as the vCGPDM papers compare against.
//!
//! Every channel c is a damped spring pulled towards its mean g_c and pushed by a learned
//! periodic forcing term of one shared phase φ (time t in frames, τ = 1/Ω frames per radian):
//!
//! ```text
//! τ ż_c = α (β (g_c − y_c) − z_c) + f_c(φ),   τ ẏ_c = z_c,   τ φ̇ = 1
//! f_c(φ) = Σ_i ψ_i(φ) w_{ic} / Σ_i ψ_i(φ),   ψ_i(φ) = exp(h (cos(φ − c_i) − 1))
//! ```
//!
//! with α = 25, β = α/4 (critically damped), N = [`BASIS`] von Mises bases at c_i = 2πi/N,
//! h = N. **Fitting** (from one demonstration, as DMPs are learned: the longest training
//! sequence): Ω = 2π / the dominant period of all training frames
//! ([`dominant_period`], autocorrelation; for sequences too short for it, the mean angle step
//! of the training frames in their principal plane, [`PhasePlane`]), frame t of the demonstration at the canonical phase
//! Ω t; with central differences ẏ and ÿ per frame, the
//! target forcing is f_c = τ² ÿ_c − α (β (g_c − y_c) − τ ẏ_c) and every w_{ic} its locally
//! weighted regression Σ_t ψ_i(φ_t) f_c(t) / Σ_t ψ_i(φ_t) (the amplitude r = 1: the primitive
//! reproduces the training size). **Forecasting** from the held-out frames before t: y = y_{t−1},
//! ẏ = y_{t−1} − y_{t−2} (0 for order 1), φ the canonical phase of the nearest frame pair
//! (y_{t−1}, y_{t−2}) of the demonstration; the
//! system is integrated by semi-implicit Euler with S ≥ 10 sub-steps a frame (S α Ω ≤ ½ per
//! sub-step, so that the spring is resolved).

use std::f64::consts::PI;

use faer::{Mat, MatRef};

use super::EvalError;
use super::baselines::{check_forecast_start, rollout_from_start};
use super::heldout::Forecaster;
use super::measures::dominant_period;
use super::phase::PhasePlane;

/// Basis functions of the forcing term.
pub const BASIS: usize = 25;
/// The spring gain α.
pub const ALPHA: f64 = 25.0;
/// The damping ratio β = α/4 (critically damped).
pub const BETA: f64 = ALPHA / 4.0;

/// A rhythmic DMP per channel, fitted (module documentation), and the held-out sequence it
/// forecasts.
#[derive(Debug, Clone)]
pub struct Dmp<'a> {
    target: MatRef<'a, f64>,
    order: usize,
    /// The demonstration's frames (y_t, y_{t−1}) as rows of 2C, and their canonical phase
    /// mod 2π.
    reference: Mat<f64>,
    reference_phase: Vec<f64>,
    /// Ω, radians per frame.
    omega: f64,
    /// g_c.
    goal: Vec<f64>,
    /// w_{ic}, BASIS × C.
    weights: Mat<f64>,
    substeps: usize,
}

/// Where the autocorrelation finds no period (sequences shorter than two cycles): the mean
/// step |Δ angle| of the training frames in the plane of their first two principal components
/// ([`PhasePlane`]), unwrapped within each sequence (radians per frame).
fn plane_speed(training: MatRef<'_, f64>, lengths: &[usize]) -> Result<f64, EvalError> {
    let plane = PhasePlane::from_training(training)?;
    let (mut steps, mut advance) = (0usize, 0.0);
    let mut at = 0;
    for &len in lengths {
        let ph = plane.phases(training.subrows(at, len));
        for w in ph.windows(2) {
            let d = w[1] - w[0];
            if d.is_finite() {
                steps += 1;
                advance += d;
            }
        }
        at += len;
    }
    Ok((advance / steps.max(1) as f64).abs())
}

/// The von Mises bases ψ_i(φ), normalised to sum 1.
fn bases(phi: f64, out: &mut [f64; BASIS]) {
    let h = BASIS as f64;
    let mut sum = 0.0;
    for (i, o) in out.iter_mut().enumerate() {
        let c = 2.0 * PI * i as f64 / BASIS as f64;
        *o = (h * ((phi - c).cos() - 1.0)).exp();
        sum += *o;
    }
    out.iter_mut().for_each(|o| *o /= sum);
}

impl<'a> Dmp<'a> {
    /// Fits the primitives on `training` (frames × C, sequences of `lengths` one after another)
    /// for the held-out `target` (frames × C) and dynamics of order `order`.
    ///
    /// # Errors
    /// Fewer than 2 columns, a sequence of fewer than 3 frames, lengths that do not add up,
    /// training frames without a rhythm (no dominant period and no phase that advances), an
    /// order of 0 or a held-out sequence shorter than it.
    pub fn fit(
        training: MatRef<'_, f64>,
        lengths: &[usize],
        target: MatRef<'a, f64>,
        order: usize,
    ) -> Result<Self, EvalError> {
        let bad = |reason: String| EvalError::input("dmp", reason);
        let c = training.ncols();
        if c < 2 || target.ncols() != c {
            return Err(bad(format!(
                "needs ≥ 2 columns in training and held-out frames alike, got {c} and {}",
                target.ncols()
            )));
        }
        if lengths.iter().sum::<usize>() != training.nrows() || lengths.iter().any(|&l| l < 3) {
            return Err(bad(format!(
                "sequence lengths {lengths:?} for {} training frames (each ≥ 3)",
                training.nrows()
            )));
        }
        if order == 0 || target.nrows() < order {
            return Err(bad(format!(
                "order {order} for a held-out sequence of {} frames",
                target.nrows()
            )));
        }
        let goal: Vec<f64> = (0..c)
            .map(|j| {
                (0..training.nrows()).map(|i| training[(i, j)]).sum::<f64>()
                    / training.nrows() as f64
            })
            .collect();
        // Ω from the dominant period of all training frames; the demonstration is the longest
        // training sequence, its frame t at the canonical phase Ω t.
        let all: Vec<usize> = (0..c).collect();
        let omega = match dominant_period(training, &all, lengths) {
            Some(period) => 2.0 * PI / period,
            None => plane_speed(training, lengths)?,
        };
        if !(omega.is_finite() && omega > 1e-6) {
            return Err(bad(format!(
                "the training frames have no rhythm: no dominant period, and their phase \
                 advances by {omega} rad/frame"
            )));
        }
        let (mut start, mut len) = (0, 0);
        let mut at = 0;
        for &l in lengths {
            if l > len {
                (start, len) = (at, l);
            }
            at += l;
        }
        let phases = [(
            start,
            len,
            (0..len).map(|t| omega * t as f64).collect::<Vec<f64>>(),
        )];
        let reference = Mat::from_fn(len - 1, 2 * c, |r, k| {
            let row = start + r + 1;
            if k < c {
                training[(row, k)]
            } else {
                training[(row - 1, k - c)]
            }
        });
        let reference_phase = (1..len)
            .map(|t| (omega * t as f64).rem_euclid(2.0 * PI))
            .collect();
        let tau = 1.0 / omega;
        let mut num = Mat::<f64>::zeros(BASIS, c);
        let mut den = [0.0; BASIS];
        let mut psi = [0.0; BASIS];
        for (start, len, ph) in &phases {
            for (t, &phase) in ph.iter().enumerate().take(len - 1).skip(1) {
                if !phase.is_finite() {
                    continue;
                }
                bases(phase, &mut psi);
                let row = start + t;
                for j in 0..c {
                    let (prev, y, next) = (
                        training[(row - 1, j)],
                        training[(row, j)],
                        training[(row + 1, j)],
                    );
                    let v = 0.5 * (next - prev);
                    let a = next - 2.0 * y + prev;
                    let f = tau * tau * a - ALPHA * (BETA * (goal[j] - y) - tau * v);
                    for i in 0..BASIS {
                        num[(i, j)] += psi[i] * f;
                    }
                }
                for i in 0..BASIS {
                    den[i] += psi[i];
                }
            }
        }
        let weights = Mat::from_fn(BASIS, c, |i, j| {
            if den[i] > 0.0 {
                num[(i, j)] / den[i]
            } else {
                0.0
            }
        });
        let substeps = ((2.0 * ALPHA * omega).ceil() as usize).max(10);
        Ok(Self {
            target,
            order,
            reference,
            reference_phase,
            omega,
            goal,
            weights,
            substeps,
        })
    }

    /// Ω, the primitives' phase speed (radians per frame): the period is 2π/Ω frames.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The canonical phase of held-out frame t−1: that of the nearest training frame pair
    /// (y_{t−1}, y_{t−2}) (only y_{t−1} for order 1 or t = 1), so that a pose on the way up and
    /// the same pose on the way down are told apart by the frame before.
    fn phase_of(&self, t: usize) -> f64 {
        let c = self.target.ncols();
        let both = self.order >= 2 && t >= 2;
        let mut best = (f64::INFINITY, 0.0);
        for (r, &phase) in self.reference_phase.iter().enumerate() {
            let mut d = 0.0;
            for j in 0..c {
                d += (self.reference[(r, j)] - self.target[(t - 1, j)]).powi(2);
                if both {
                    d += (self.reference[(r, c + j)] - self.target[(t - 2, j)]).powi(2);
                }
            }
            if d < best.0 {
                best = (d, phase);
            }
        }
        best.1
    }

    /// `k` frames integrated from the held-out frames before `t` (order ≤ t ≤ T).
    fn integrate(&self, t: usize, k: usize) -> Mat<f64> {
        let c = self.target.ncols();
        let tau = 1.0 / self.omega;
        let last: Vec<f64> = (0..c).map(|j| self.target[(t - 1, j)]).collect();
        let mut y = last.clone();
        let mut z: Vec<f64> = (0..c)
            .map(|j| {
                if self.order >= 2 && t >= 2 {
                    tau * (last[j] - self.target[(t - 2, j)])
                } else {
                    0.0
                }
            })
            .collect();
        let mut phi = self.phase_of(t);
        let dt = 1.0 / self.substeps as f64;
        let mut psi = [0.0; BASIS];
        let mut out = Mat::zeros(k, c);
        for frame in 0..k {
            for _ in 0..self.substeps {
                bases(phi, &mut psi);
                for j in 0..c {
                    let f: f64 = (0..BASIS).map(|i| psi[i] * self.weights[(i, j)]).sum();
                    z[j] += dt / tau * (ALPHA * (BETA * (self.goal[j] - y[j]) - z[j]) + f);
                    y[j] += dt / tau * z[j];
                }
                phi += dt / tau;
            }
            for j in 0..c {
                out[(frame, j)] = y[j];
            }
        }
        out
    }
}

impl Forecaster for Dmp<'_> {
    fn ahead(&self, t: usize, k: usize) -> Result<Mat<f64>, EvalError> {
        check_forecast_start(t, self.order, self.target.nrows())?;
        Ok(self.integrate(t, k))
    }

    fn rollout(&self, frames: usize) -> Result<Mat<f64>, EvalError> {
        Ok(rollout_from_start(
            self.target,
            self.order,
            frames,
            |t, k| self.integrate(t, k),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three channels of a 25-frame cycle with a second harmonic, `n` frames from phase `p0`.
    fn cycle(n: usize, p0: f64) -> Mat<f64> {
        Mat::from_fn(n, 3, |t, j| {
            let th = 2.0 * PI * t as f64 / 25.0 + p0;
            (th + j as f64).sin() + 0.3 * (2.0 * th + 0.5 * j as f64).cos() + j as f64
        })
    }

    #[test]
    fn a_fitted_primitive_reproduces_its_cycle_and_keeps_the_period() {
        let train = cycle(200, 0.0);
        // Held out: the same motion from another phase.
        let target = cycle(150, 1.3);
        let dmp = Dmp::fit(train.as_ref(), &[200], target.as_ref(), 2).unwrap();
        assert!(
            (2.0 * PI / dmp.omega() - 25.0).abs() < 0.5,
            "period {}",
            2.0 * PI / dmp.omega()
        );
        let roll = dmp.rollout(150).unwrap();
        let rms = |from: usize| {
            let mut s = 0.0;
            for t in from..150 {
                for j in 0..3 {
                    s += (roll[(t, j)] - target[(t, j)]).powi(2);
                }
            }
            (s / (3 * (150 - from)) as f64).sqrt()
        };
        // Past the first cycle, within a small fraction of the unit amplitude.
        assert!(rms(25) < 0.15, "roll-out RMS error {}", rms(25));
        let ahead = dmp.ahead(60, 10).unwrap();
        let mut e = 0.0;
        for i in 0..10 {
            for j in 0..3 {
                e += (ahead[(i, j)] - target[(60 + i, j)]).powi(2);
            }
        }
        assert!(
            (e / 30.0).sqrt() < 0.1,
            "10 frames ahead RMS {}",
            (e / 30.0).sqrt()
        );
    }

    #[test]
    fn bad_training_data_is_an_error() {
        let train = cycle(80, 0.0);
        let t = cycle(20, 0.0);
        assert!(Dmp::fit(train.subcols(0, 1), &[80], t.subcols(0, 1), 2).is_err());
        assert!(Dmp::fit(train.as_ref(), &[70], t.as_ref(), 2).is_err());
        assert!(Dmp::fit(train.as_ref(), &[80], t.as_ref(), 0).is_err());
        let still = Mat::from_fn(50, 3, |_, j| j as f64);
        assert!(Dmp::fit(still.as_ref(), &[50], t.as_ref(), 2).is_err());
        let dmp = Dmp::fit(train.as_ref(), &[80], t.as_ref(), 2).unwrap();
        assert!(dmp.ahead(1, 3).is_err() && dmp.ahead(21, 3).is_err());
    }
}
