//! Test problems with known minima, shared by the integration tests.
#![allow(dead_code)]

use gp_optim::{Objective, Report};

/// Extended Rosenbrock (Moré, Garbow, Hillstrom 1981): for each pair (x₂ₖ, x₂ₖ₊₁),
/// 100 (x₂ₖ₊₁ − x₂ₖ²)² + (1 − x₂ₖ)². Minimum 0 at all ones. `x.len()` must be even.
pub fn rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
    let mut f = 0.0;
    for k in 0..x.len() / 2 {
        let (i, j) = (2 * k, 2 * k + 1);
        let (a, b) = (1.0 - x[i], x[j] - x[i] * x[i]);
        g[i] = -2.0 * a - 400.0 * x[i] * b;
        g[j] = 200.0 * b;
        f += a * a + 100.0 * b * b;
    }
    f
}

/// The chained Rosenbrock function Σ_i 100 (x_{i+1} − x_i²)² + (1 − x_i)² couples every
/// coordinate to its neighbours (the extended one above is ten independent pairs that move
/// alike from the standard start); its minimum is 0 at (1, ..., 1).
pub fn chained_rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
    g.iter_mut().for_each(|v| *v = 0.0);
    let mut f = 0.0;
    for i in 0..x.len() - 1 {
        let (a, b) = (1.0 - x[i], x[i + 1] - x[i] * x[i]);
        g[i] += -2.0 * a - 400.0 * x[i] * b;
        g[i + 1] += 200.0 * b;
        f += a * a + 100.0 * b * b;
    }
    f
}

/// The standard start (−1.2, 1, −1.2, 1, ...).
pub fn rosenbrock_start(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
        .collect()
}

/// Applies the Householder reflection I − 2vvᵀ/(vᵀv) to `y` in place.
fn reflect(v: &[f64], y: &mut [f64]) {
    let vv: f64 = v.iter().map(|a| a * a).sum();
    let vy: f64 = v.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
    let c = 2.0 * vy / vv;
    for (yi, vi) in y.iter_mut().zip(v) {
        *yi -= c * vi;
    }
}

/// The quadratic ½ xᵀAx − bᵀx + c, shifted so that its minimum value is 0, with
/// A = Q Λ Qᵀ, Λ log-spaced from 1 to `condition`, Q a product of two Householder
/// reflections. Evaluated as ½ Σ λₖ (zₖ − Λ⁻¹Qᵀb)ₖ², z = Qᵀx, which equals the shifted
/// quadratic but has no cancellation near the minimum. Its minimiser solves A x = b.
pub struct IllQuadratic {
    pub lambda: Vec<f64>,
    v1: Vec<f64>,
    v2: Vec<f64>,
    /// Λ⁻¹ Qᵀ b.
    c: Vec<f64>,
    pub b: Vec<f64>,
    z: Vec<f64>,
}

impl IllQuadratic {
    /// A quadratic in `n` dimensions whose linear system has the solution `x_star`.
    pub fn new(n: usize, condition: f64, x_star: &[f64]) -> Self {
        let lambda = (0..n)
            .map(|k| condition.powf(k as f64 / (n - 1) as f64))
            .collect();
        let v1 = (0..n).map(|k| 1.0 + (k as f64).sin()).collect();
        let v2 = (0..n).map(|k| (0.7 * k as f64).cos() - 0.3).collect();
        let mut q = IllQuadratic {
            lambda,
            v1,
            v2,
            c: vec![0.0; n],
            b: vec![0.0; n],
            z: vec![0.0; n],
        };
        let mut b = vec![0.0; n];
        q.apply_a(x_star, &mut b);
        let mut c = b.clone();
        q.apply_qt(&mut c);
        for (ck, lk) in c.iter_mut().zip(&q.lambda) {
            *ck /= lk;
        }
        q.b = b;
        q.c = c;
        q
    }

    /// y ← Qᵀ y = H₂ H₁ y.
    fn apply_qt(&self, y: &mut [f64]) {
        reflect(&self.v1, y);
        reflect(&self.v2, y);
    }

    /// y ← Q y = H₁ H₂ y.
    fn apply_q(&self, y: &mut [f64]) {
        reflect(&self.v2, y);
        reflect(&self.v1, y);
    }

    /// out = A x = Q Λ Qᵀ x.
    pub fn apply_a(&self, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        self.apply_qt(out);
        for (o, l) in out.iter_mut().zip(&self.lambda) {
            *o *= l;
        }
        self.apply_q(out);
    }
}

impl Objective for IllQuadratic {
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        let mut z = std::mem::take(&mut self.z);
        z.copy_from_slice(x);
        self.apply_qt(&mut z);
        let mut f = 0.0;
        for ((zk, ck), lk) in z.iter_mut().zip(&self.c).zip(&self.lambda) {
            let e = *zk - ck;
            f += 0.5 * lk * e * e;
            *zk = lk * e;
        }
        grad.copy_from_slice(&z);
        self.apply_q(grad);
        self.z = z;
        f
    }
}

/// sqrt(1 + Σ wᵢ (xᵢ − 1)²), wᵢ = i + 1: minimum 1 at all ones, nearly linear far away (so
/// line searches extrapolate boldly), and NaN (value and gradient) where x₀ > 2.
pub fn huber_with_nan(x: &[f64], g: &mut [f64]) -> f64 {
    if x[0] > 2.0 {
        g.fill(f64::NAN);
        return f64::NAN;
    }
    let r2: f64 = x
        .iter()
        .enumerate()
        .map(|(i, xi)| (i + 1) as f64 * (xi - 1.0) * (xi - 1.0))
        .sum();
    let f = (1.0 + r2).sqrt();
    for (i, (gi, xi)) in g.iter_mut().zip(x).enumerate() {
        *gi = (i + 1) as f64 * (xi - 1.0) / f;
    }
    f
}

/// Central finite-difference check of `f`'s gradient at `x`: max relative error.
pub fn gradient_error(f: &mut impl Objective, x: &[f64]) -> f64 {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut scratch = vec![0.0; n];
    f.value_and_gradient(x, &mut g);
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let h = 1e-6 * (1.0 + x[i].abs());
        let mut xp = x.to_vec();
        xp[i] += h;
        let fp = f.value_and_gradient(&xp, &mut scratch);
        xp[i] -= 2.0 * h;
        let fm = f.value_and_gradient(&xp, &mut scratch);
        let fd = (fp - fm) / (2.0 * h);
        worst = worst.max((fd - g[i]).abs() / (1.0 + g[i].abs()));
    }
    worst
}

/// Checks what every report must satisfy: finite value no worse than f(x0), equal to f at
/// the returned point (re-evaluated), a non-increasing trace starting at f(x0) with one
/// entry per iteration, and no NaN anywhere.
pub fn check_report(f: &mut impl Objective, x0: &[f64], report: &Report) {
    let mut g = vec![0.0; x0.len()];
    let f0 = f.value_and_gradient(x0, &mut g);
    assert!(report.value.is_finite(), "value {}", report.value);
    assert!(report.x.iter().all(|v| v.is_finite()), "x {:?}", report.x);
    assert!(report.value <= f0, "value {} > f(x0) {f0}", report.value);
    let again = f.value_and_gradient(&report.x, &mut g);
    assert_eq!(again, report.value, "f(report.x) differs from report.value");
    assert_eq!(report.trace[0], f0);
    assert_eq!(report.trace.len(), report.iterations + 1);
    for w in report.trace.windows(2) {
        assert!(w[1] <= w[0], "trace rises: {} -> {}", w[0], w[1]);
    }
    assert!(report.value <= *report.trace.last().unwrap());
}
