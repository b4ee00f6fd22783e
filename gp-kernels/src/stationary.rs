//! Stationary kernels on scaled squared distances: RBF and Matérn 3/2, 5/2.
//!
//! All three are k(x, x') = σ² f(s²) with s² = Σ_d (x_d − x'_d)²/ℓ_d²
//! (one ℓ for every column in the isotropic form, one per column in ARD form):
//!
//! * RBF: f = exp(−s²/2),
//! * Matérn 3/2: f = (1 + √3 s) exp(−√3 s),
//! * Matérn 5/2: f = (1 + √5 s + 5 s²/3) exp(−√5 s).
//!
//! Gradients use the chain rule through s²: with f' = df/ds²,
//! ∂k/∂ln σ² = k, ∂k/∂ln ℓ_d = −2 σ² f' (x_d − x'_d)²/ℓ_d², and
//! ∂k/∂x_d = 2 σ² f' (x_d − x'_d)/ℓ_d². For both Matérn profiles f' is finite at
//! s = 0 (f' = −3/2 exp(−√3 s) and −5/6 (1 + √5 s) exp(−√5 s)), so inputs that
//! coincide need no special case.

use std::marker::PhantomData;

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{
    Eval, add_rows_into, check_fixed_len, exact_width, first_non_finite_in, same_width, scaled_rows,
};

/// The radial profile f(s²) of a stationary kernel.
pub trait Profile {
    /// Kernel name, for example `"rbf"`.
    const NAME: &'static str;
    /// Returns (f(s²), df/ds²) with f(0) = 1.
    fn eval(s2: f64) -> (f64, f64);
}

/// RBF (squared exponential) profile f = exp(−s²/2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RbfProfile;

impl Profile for RbfProfile {
    const NAME: &'static str = "rbf";
    fn eval(s2: f64) -> (f64, f64) {
        let f = (-0.5 * s2).exp();
        (f, -0.5 * f)
    }
}

/// Matérn ν = 3/2 profile f = (1 + √3 s) exp(−√3 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Matern32Profile;

impl Profile for Matern32Profile {
    const NAME: &'static str = "matern32";
    fn eval(s2: f64) -> (f64, f64) {
        let r = (3.0 * s2).sqrt();
        let e = (-r).exp();
        ((1.0 + r) * e, -1.5 * e)
    }
}

/// Matérn ν = 5/2 profile f = (1 + √5 s + 5 s²/3) exp(−√5 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Matern52Profile;

impl Profile for Matern52Profile {
    const NAME: &'static str = "matern52";
    fn eval(s2: f64) -> (f64, f64) {
        let r = (5.0 * s2).sqrt();
        let e = (-r).exp();
        ((1.0 + r + 5.0 * s2 / 3.0) * e, -(5.0 / 6.0) * (1.0 + r) * e)
    }
}

/// A stationary kernel σ² f(s²) with profile `P`.
///
/// Flat parameters: `[ln σ², ln ℓ]` (isotropic) or `[ln σ², ln ℓ_1, …, ln ℓ_D]` (ARD).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Stationary<P> {
    log_variance: f64,
    log_lengthscales: Vec<f64>,
    ard: bool,
    fixed: Vec<bool>,
    #[serde(skip)]
    profile: PhantomData<P>,
}

/// RBF kernel σ² exp(−½ Σ_d (x_d − x'_d)²/ℓ_d²).
pub type Rbf = Stationary<RbfProfile>;
/// Matérn 3/2 kernel σ²(1 + √3 r/ℓ) exp(−√3 r/ℓ).
pub type Matern32 = Stationary<Matern32Profile>;
/// Matérn 5/2 kernel σ²(1 + √5 r/ℓ + 5r²/3ℓ²) exp(−√5 r/ℓ).
pub type Matern52 = Stationary<Matern52Profile>;

impl<P: Profile> Stationary<P> {
    /// Isotropic kernel with variance σ² and one length-scale ℓ (natural units).
    pub fn isotropic(variance: f64, lengthscale: f64) -> Self {
        Self {
            log_variance: variance.ln(),
            log_lengthscales: vec![lengthscale.ln()],
            ard: false,
            fixed: vec![false; 2],
            profile: PhantomData,
        }
    }

    /// ARD kernel with one length-scale per input column.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty slice.
    pub fn ard(variance: f64, lengthscales: &[f64]) -> Result<Self, KernelError> {
        if lengthscales.is_empty() {
            return Err(KernelError::Invalid {
                kernel: P::NAME,
                reason: "ARD needs at least one length-scale".into(),
            });
        }
        Ok(Self {
            log_variance: variance.ln(),
            log_lengthscales: lengthscales.iter().map(|l| l.ln()).collect(),
            ard: true,
            fixed: vec![false; 1 + lengthscales.len()],
            profile: PhantomData,
        })
    }

    /// The variance σ².
    pub fn variance(&self) -> f64 {
        self.log_variance.exp()
    }

    /// The length-scales ℓ (one entry when isotropic).
    pub fn lengthscales(&self) -> Vec<f64> {
        self.log_lengthscales.iter().map(|l| l.exp()).collect()
    }

    /// Whether the kernel has one length-scale per column.
    pub fn is_ard(&self) -> bool {
        self.ard
    }

    fn check_input(&self, x: MatRef<'_, f64>) -> Result<(), KernelError> {
        if self.ard {
            exact_width(P::NAME, x, self.log_lengthscales.len())
        } else {
            Ok(())
        }
    }

    fn inv_lengthscales(&self) -> Vec<f64> {
        self.log_lengthscales.iter().map(|l| (-l).exp()).collect()
    }
}

/// Squared distance of two rows of a row-major buffer.
#[inline]
fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum()
}

impl<P: Profile> Eval for Stationary<P> {
    fn name(&self) -> &'static str {
        P::NAME
    }

    fn input_dim(&self) -> Option<usize> {
        self.ard.then_some(self.log_lengthscales.len())
    }

    fn n_params(&self) -> usize {
        1 + self.log_lengthscales.len()
    }

    fn params_into(&self, out: &mut [f64]) {
        out[0] = self.log_variance;
        out[1..].copy_from_slice(&self.log_lengthscales);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_variance = params[0];
        self.log_lengthscales.copy_from_slice(&params[1..]);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(format!("{prefix}{}.variance", P::NAME));
        if self.ard {
            for d in 0..self.log_lengthscales.len() {
                out.push(format!("{prefix}{}.lengthscale[{d}]", P::NAME));
            }
        } else {
            out.push(format!("{prefix}{}.lengthscale", P::NAME));
        }
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        out.extend((0..self.n_params()).map(|i| self.fixed.get(i).copied().unwrap_or(false)));
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.fixed.resize(self.n_params(), false);
        self.fixed[index] = fixed;
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed = vec![fixed; self.n_params()];
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        if self.log_lengthscales.is_empty() || (!self.ard && self.log_lengthscales.len() != 1) {
            return Err(KernelError::Invalid {
                kernel: P::NAME,
                reason: format!(
                    "{} length-scales for an {} kernel",
                    self.log_lengthscales.len(),
                    if self.ard { "ARD" } else { "isotropic" }
                ),
            });
        }
        check_fixed_len(P::NAME, &self.fixed, self.n_params())
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        if !self.log_variance.is_finite() {
            return Some((0, P::NAME));
        }
        first_non_finite_in(&self.log_lengthscales).map(|i| (1 + i, P::NAME))
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.check_input(x)?;
        let (n, d) = (x.nrows(), x.ncols());
        let z = scaled_rows(x, &self.inv_lengthscales());
        let s = alpha * self.variance();
        for j in 0..n {
            let zj = &z[j * d..(j + 1) * d];
            out[(j, j)] += s;
            for i in j + 1..n {
                let k = s * P::eval(sq_dist(&z[i * d..(i + 1) * d], zj)).0;
                out[(i, j)] += k;
                out[(j, i)] += k;
            }
        }
        Ok(())
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.check_input(a)?;
        same_width(P::NAME, a, b)?;
        let d = a.ncols();
        let inv = self.inv_lengthscales();
        let (za, zb) = (scaled_rows(a, &inv), scaled_rows(b, &inv));
        let s = alpha * self.variance();
        for j in 0..b.nrows() {
            let zj = &zb[j * d..(j + 1) * d];
            for i in 0..a.nrows() {
                out[(i, j)] += s * P::eval(sq_dist(&za[i * d..(i + 1) * d], zj)).0;
            }
        }
        Ok(())
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        self.check_input(x)?;
        let s = alpha * self.variance();
        out.iter_mut().for_each(|o| *o += s);
        Ok(())
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        self.check_input(x)?;
        let (n, d) = (x.nrows(), x.ncols());
        let inv = self.inv_lengthscales();
        let z = scaled_rows(x, &inv);
        let mut gz = vec![0.0; n * d];
        let var = self.variance();
        let mut dot = 0.0;
        for j in 0..n {
            dot += alpha * g[(j, j)] * var;
            let zj = &z[j * d..(j + 1) * d];
            for i in j + 1..n {
                let zi = &z[i * d..(i + 1) * d];
                let s2 = sq_dist(zi, zj);
                let (f, df) = P::eval(s2);
                let w = alpha * (g[(i, j)] + g[(j, i)]);
                dot += w * var * f;
                // c = dL/ds² for this pair.
                let c = w * var * df;
                if self.ard {
                    for c_ in 0..d {
                        let t = zi[c_] - zj[c_];
                        dtheta[1 + c_] -= 2.0 * c * t * t;
                        let gx = 2.0 * c * t * inv[c_];
                        gz[i * d + c_] += gx;
                        gz[j * d + c_] -= gx;
                    }
                } else {
                    dtheta[1] -= 2.0 * c * s2;
                    for c_ in 0..d {
                        let gx = 2.0 * c * (zi[c_] - zj[c_]) * inv[0];
                        gz[i * d + c_] += gx;
                        gz[j * d + c_] -= gx;
                    }
                }
            }
        }
        dtheta[0] += dot;
        add_rows_into(&gz, dx);
        Ok(dot)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        self.check_input(a)?;
        same_width(P::NAME, a, b)?;
        let d = a.ncols();
        let inv = self.inv_lengthscales();
        let (za, zb) = (scaled_rows(a, &inv), scaled_rows(b, &inv));
        let mut gz = vec![0.0; a.nrows() * d];
        let var = self.variance();
        let mut dot = 0.0;
        for j in 0..b.nrows() {
            let zj = &zb[j * d..(j + 1) * d];
            for i in 0..a.nrows() {
                let zi = &za[i * d..(i + 1) * d];
                let s2 = sq_dist(zi, zj);
                let (f, df) = P::eval(s2);
                let w = alpha * g[(i, j)];
                dot += w * var * f;
                let c = w * var * df;
                if self.ard {
                    for c_ in 0..d {
                        let t = zi[c_] - zj[c_];
                        dtheta[1 + c_] -= 2.0 * c * t * t;
                        gz[i * d + c_] += 2.0 * c * t * inv[c_];
                    }
                } else {
                    dtheta[1] -= 2.0 * c * s2;
                    for c_ in 0..d {
                        gz[i * d + c_] += 2.0 * c * (zi[c_] - zj[c_]) * inv[0];
                    }
                }
            }
        }
        dtheta[0] += dot;
        add_rows_into(&gz, da);
        Ok(dot)
    }
}
