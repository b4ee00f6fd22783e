//! A synthetic benchmark sequence: a noisy closed curve in 3-D seen through a fixed
//! random nonlinear map in D dimensions (used by the learning test, the example and
//! the benchmarks).
//!
//! The curve, with phase φ_t = 2π t / P (period P frames), is
//!
//! ```text
//! c(t) = ( cos φ_t,  sin φ_t,  0.5 sin 2φ_t )                     (a closed, saddle-shaped loop)
//! c̃(t) = c(t) + ε_t,   ε_t ~ N(0, σ² I_3)                          (noise in the 3-D space)
//! y_d(t) = tanh( a_dᵀ c̃(t) + b_d ),   a_d ~ N(0, I_3),  b_d ~ N(0, 0.5²)   (d = 1..D)
//! ```
//!
//! The map (A, b) and the noise are drawn from a [`StdRng`] seeded by the caller,
//! so the data are reproducible. [`ClosedCurve::clean`] gives the noise-free frames
//! y(t) = tanh(A c(t) + b) for any t, so a generated continuation past the training
//! frames can be compared with the truth.

use faer::Mat;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// The fixed random nonlinear map of a closed curve into D dimensions, and its period.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedCurve {
    /// A (D×3): row d is a_d.
    a: Mat<f64>,
    /// b (D).
    b: Vec<f64>,
    /// Period P in frames.
    period: f64,
}

impl ClosedCurve {
    /// A map into `d` dimensions for a curve of `period` frames, drawn with `seed`.
    pub fn new(d: usize, period: f64, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let a = Mat::from_fn(d, 3, |_, _| rng.sample::<f64, _>(StandardNormal));
        let b = (0..d)
            .map(|_| 0.5 * rng.sample::<f64, _>(StandardNormal))
            .collect();
        Self { a, b, period }
    }

    /// Output dimension D.
    pub fn d(&self) -> usize {
        self.b.len()
    }

    /// Period P in frames.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The point c(t) of the 3-D curve.
    pub fn curve(&self, t: f64) -> [f64; 3] {
        let phi = 2.0 * std::f64::consts::PI * t / self.period;
        [phi.cos(), phi.sin(), 0.5 * (2.0 * phi).sin()]
    }

    fn map_into(&self, c: [f64; 3], out: &mut [f64]) {
        for (dd, o) in out.iter_mut().enumerate() {
            let mut s = self.b[dd];
            for (k, ck) in c.iter().enumerate() {
                s += self.a[(dd, k)] * ck;
            }
            *o = s.tanh();
        }
    }

    /// Noise-free frames y(t) for t = t0, t0 + 1, …, t0 + count − 1 (count × D).
    pub fn clean(&self, t0: usize, count: usize) -> Mat<f64> {
        let mut y = Mat::zeros(count, self.d());
        let mut row = vec![0.0; self.d()];
        for i in 0..count {
            self.map_into(self.curve((t0 + i) as f64), &mut row);
            for (j, v) in row.iter().enumerate() {
                y[(i, j)] = *v;
            }
        }
        y
    }

    /// Frames 0..n with N(0, σ²) noise (σ = `noise_sd`) added to the 3-D curve
    /// before the map, drawn with `seed` (n × D).
    pub fn noisy(&self, n: usize, noise_sd: f64, seed: u64) -> Mat<f64> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut y = Mat::zeros(n, self.d());
        let mut row = vec![0.0; self.d()];
        for i in 0..n {
            let mut c = self.curve(i as f64);
            for ck in c.iter_mut() {
                *ck += noise_sd * rng.sample::<f64, _>(StandardNormal);
            }
            self.map_into(c, &mut row);
            for (j, v) in row.iter().enumerate() {
                y[(i, j)] = *v;
            }
        }
        y
    }
}

/// Root-mean-square deviation of the rows of `y` from their column means:
/// √( 1/(M D) Σ_{t,d} (y_td − ȳ_d)² ), the "amplitude" used to compare a roll-out with
/// the training data (and the data standard deviation of the learning test).
pub fn rms_amplitude(y: faer::MatRef<'_, f64>) -> f64 {
    let (m, d) = (y.nrows(), y.ncols());
    if m == 0 || d == 0 {
        return 0.0;
    }
    let mut s = 0.0;
    for j in 0..d {
        let mean = (0..m).map(|i| y[(i, j)]).sum::<f64>() / m as f64;
        for i in 0..m {
            s += (y[(i, j)] - mean).powi(2);
        }
    }
    (s / (m * d) as f64).sqrt()
}

/// Root-mean-square difference √( 1/(M D) Σ (a − b)² ) of two matrices of the same shape
/// (`None` if the shapes differ).
pub fn rmse(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Option<f64> {
    if a.nrows() != b.nrows() || a.ncols() != b.ncols() {
        return None;
    }
    let (m, d) = (a.nrows(), a.ncols());
    if m == 0 || d == 0 {
        return Some(0.0);
    }
    let mut s = 0.0;
    for j in 0..d {
        for i in 0..m {
            s += (a[(i, j)] - b[(i, j)]).powi(2);
        }
    }
    Some((s / (m * d) as f64).sqrt())
}
