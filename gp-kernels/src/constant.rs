//! Kernels that are one variance on a fixed pattern of pairs: [`Bias`] and [`White`].
//!
//! Both are k = v s_ij with the flat parameters `[ln v]`, read no input column and have
//! dL/dX = 0; they differ only in the pattern s, a type parameter ([`EveryPair`],
//! [`SameEvaluation`]), so the parameter plumbing, the diagonal and its back-propagation are
//! written once.
//!
//! * Bias: s_ij = 1 for every pair, in a Gram and in a cross matrix alike.
//! * White noise: s_ij = δ_ij on the index of the evaluation, not on the input values (see
//!   [`White`] for why): Gram σ² I, cross 0, diagonal σ². Consequently
//!   `gram(X) − cross(X, X)` is the white part σ² I, which the property tests check.

use std::marker::PhantomData;

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{Eval, FixedMarks, Part, same_width, sum_all, sum_symmetric_lower};

/// The kernel v s_ij on the pattern `S` ([`EveryPair`] or [`SameEvaluation`]); use it through
/// its names [`Bias`] and [`White`]. Flat parameters: `[ln v]`. Reads no column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Constant<S> {
    log_variance: f64,
    fixed: FixedMarks,
    #[serde(skip)]
    support: PhantomData<S>,
}

/// Constant kernel k(x, x') = v. Flat parameters: `[ln v]`. Reads no column.
pub type Bias = Constant<EveryPair>;

/// White-noise kernel σ² δ_ij (on the evaluation index): Gram σ² I, cross 0.
/// Flat parameters: `[ln σ²]`. Reads no column.
///
/// The δ is on the *index of the evaluation*, not on the input values: the Gram matrix of
/// any input set is σ² I, even where two rows of X are equal (a repeated frame in a
/// recording is a second noisy observation, not the same random variable: a delta on input
/// values would make such a Gram matrix singular). A cross matrix between two input sets is
/// 0: the noise of one evaluation is independent of every other, so the δ term vanishes off
/// the training set. The diagonal is σ². So `gram(X) − cross(X, X)` is the white part σ² I
/// ([`crate::Kernel::white_variance`]).
pub type White = Constant<SameEvaluation>;

/// The pattern of [`Bias`]: s_ij = 1 for every pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EveryPair;

/// The pattern of [`White`]: s_ij = δ_ij on the index of the evaluation (the diagonal of a
/// Gram matrix; nothing of a cross matrix).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SameEvaluation;

/// Where a [`Constant`] kernel puts its variance (implemented by [`EveryPair`] and
/// [`SameEvaluation`] only: the trait cannot be named outside the crate).
pub trait Support {
    /// Kernel name.
    const NAME: &'static str;
    /// Whether s is the δ of the evaluation, which makes v the white variance.
    const DELTA: bool;
    /// `out += v s` on `part` of the N×N Gram matrix.
    fn add_gram(v: f64, out: MatMut<'_, f64>, part: Part);
    /// `out += v s` on a cross matrix.
    fn add_cross(v: f64, out: MatMut<'_, f64>);
    /// Σ_ij g_ij s_ij on a Gram matrix (for [`Part::Lower`], of the symmetric g given by its
    /// lower triangle).
    fn gram_weight(g: MatRef<'_, f64>, part: Part) -> f64;
    /// Σ_ij g_ij s_ij on a cross matrix.
    fn cross_weight(g: MatRef<'_, f64>) -> f64;
}

impl Support for EveryPair {
    const NAME: &'static str = "bias";
    const DELTA: bool = false;

    fn add_gram(v: f64, mut out: MatMut<'_, f64>, part: Part) {
        match part {
            Part::Full => Self::add_cross(v, out),
            Part::Lower => {
                let n = out.nrows();
                for j in 0..n {
                    for i in j..n {
                        out[(i, j)] += v;
                    }
                }
            }
        }
    }

    fn add_cross(v: f64, mut out: MatMut<'_, f64>) {
        for j in 0..out.ncols() {
            for i in 0..out.nrows() {
                out[(i, j)] += v;
            }
        }
    }

    fn gram_weight(g: MatRef<'_, f64>, part: Part) -> f64 {
        match part {
            Part::Full => sum_all(g),
            Part::Lower => sum_symmetric_lower(g),
        }
    }

    fn cross_weight(g: MatRef<'_, f64>) -> f64 {
        sum_all(g)
    }
}

impl Support for SameEvaluation {
    const NAME: &'static str = "white";
    const DELTA: bool = true;

    /// Only the diagonal: the same for every part.
    fn add_gram(v: f64, mut out: MatMut<'_, f64>, _part: Part) {
        for j in 0..out.nrows() {
            out[(j, j)] += v;
        }
    }

    /// Independent noise between distinct evaluations: nothing to add.
    fn add_cross(_v: f64, _out: MatMut<'_, f64>) {}

    /// Reads only the diagonal: the same for every part.
    fn gram_weight(g: MatRef<'_, f64>, _part: Part) -> f64 {
        (0..g.nrows()).map(|j| g[(j, j)]).sum()
    }

    /// The cross matrix is 0 whatever σ² is.
    fn cross_weight(_g: MatRef<'_, f64>) -> f64 {
        0.0
    }
}

impl<S: Support> Constant<S> {
    /// The kernel with variance v (natural units).
    pub fn new(variance: f64) -> Self {
        Self {
            log_variance: variance.ln(),
            fixed: FixedMarks::learned(1),
            support: PhantomData,
        }
    }

    /// The variance v.
    pub fn variance(&self) -> f64 {
        self.log_variance.exp()
    }

    /// Adds `weight · ∂(α v)/∂ln v = α v weight` to the one gradient entry and returns it.
    fn add_variance_gradient(&self, alpha: f64, weight: f64, dtheta: &mut [f64]) -> f64 {
        let d = alpha * self.variance() * weight;
        dtheta[0] += d;
        d
    }
}

impl<S: Support> Eval for Constant<S> {
    fn name(&self) -> &'static str {
        S::NAME
    }

    fn input_dim(&self) -> Option<usize> {
        None
    }

    fn n_params(&self) -> usize {
        1
    }

    fn params_into(&self, out: &mut [f64]) {
        out[0] = self.log_variance;
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_variance = params[0];
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(format!("{prefix}{}.variance", S::NAME));
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        self.fixed.mask_into(1, out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.fixed.mark(1, index, fixed);
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed.mark_all(1, fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        self.fixed.check(S::NAME, 1)
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        (!self.log_variance.is_finite()).then_some((0, S::NAME))
    }

    fn add_gram(
        &self,
        _x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        S::add_gram(alpha * self.variance(), out, part);
        Ok(())
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        same_width(S::NAME, a, b)?;
        S::add_cross(alpha * self.variance(), out);
        Ok(())
    }

    /// The diagonal is v for both patterns.
    fn add_diag(
        &self,
        _x: MatRef<'_, f64>,
        alpha: f64,
        out: &mut [f64],
    ) -> Result<(), KernelError> {
        let v = alpha * self.variance();
        out.iter_mut().for_each(|o| *o += v);
        Ok(())
    }

    fn backprop_gram(
        &self,
        _x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        Ok(self.add_variance_gradient(alpha, S::gram_weight(g, part), dtheta))
    }

    fn backprop_diag(
        &self,
        _x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        Ok(self.add_variance_gradient(alpha, g.iter().sum(), dtheta))
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        _da: MatMut<'_, f64>,
        _db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        // No input dependence: no dL/dA or dL/dB.
        same_width(S::NAME, a, b)?;
        Ok(self.add_variance_gradient(alpha, S::cross_weight(g), dtheta))
    }

    /// σ² = v for white noise (the whole kernel is its δ part), 0 for the bias.
    fn white_variance(&self) -> Result<f64, KernelError> {
        Ok(if S::DELTA { self.variance() } else { 0.0 })
    }

    fn backprop_white_variance(&self, alpha: f64, dtheta: &mut [f64]) -> Result<f64, KernelError> {
        Ok(if S::DELTA {
            self.add_variance_gradient(alpha, 1.0, dtheta)
        } else {
            0.0
        })
    }
}
