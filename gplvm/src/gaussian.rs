//! The shared Gaussian term: negative log density of a matrix whose columns are
//! independent draws from N(0, K), optionally with per-column scales.
//!
//! For Y (N×D), K (N×N, symmetric positive definite) and scales w = (w_1..w_D)
//! (W = diag(w), all ones when absent) this module computes
//!
//! ```text
//! L     = D/2 ln|K| + 1/2 tr(K⁻¹ Y W² Yᵀ) − N Σ_d ln w_d + N D/2 ln 2π
//! dL/dK = 1/2 (D K⁻¹ − K⁻¹ Y W² Yᵀ K⁻¹)                    (full, symmetric)
//! dL/dw_d = w_d y_dᵀ K⁻¹ y_d − N / w_d
//! ```
//!
//! This is the observation term of the GPLVM (paper eqn. 2, with Wang's W) and,
//! with Y = X_out and K = K_X, the dynamics term of the GPDM (eqn. 4); the CGPDM
//! uses it for every part. One Cholesky factorisation K = L Lᵀ serves everything:
//! ln|K| = 2 Σ ln L_ii, and K⁻¹ is formed once from L (the gradient needs it
//! whole), then A = K⁻¹ Y W by one matrix product, tr(K⁻¹ Y W² Yᵀ) = Σ (Y W) ∘ A
//! and dL/dK = 1/2 (D K⁻¹ − A Aᵀ).
//!
//! **Jitter.** When the Cholesky factorisation fails, the factorisation is
//! retried with `1e-10 · mean(diag K) · 10^k` added to the diagonal, for
//! k = 0, 1, …, 8 (so at most 1e-2 · mean(diag K)); the jitter that was used is
//! reported in [`GaussianEval::jitter`] (0 when none was needed) and the value
//! and gradients are those of the jittered matrix. If all fail,
//! [`GaussianError::NotPositiveDefinite`] is returned: never a NaN.
//!
//! **Lower triangles.** [`GaussianTerm::evaluate_lower`] reads only the lower triangle of K
//! and writes only the lower triangle of dL/dK that matters (its strict upper triangle is
//! scratch); with [`gp_kernels::Kernel::gram_lower_into`] and
//! [`gp_kernels::Kernel::backprop_gram_lower`] a model then never forms the mirrored
//! halves. [`GaussianTerm::evaluate`] gives the full symmetric dL/dK. In both, K⁻¹ is formed
//! in the caller's dL/dK buffer, so no further N×N buffer is touched.
//!
//! All workspace (the factor, A and faer's scratch) is owned by the term and allocated
//! once in [`GaussianTerm::new`], so [`GaussianTerm::evaluate`] does not allocate (only
//! the first [`GaussianTerm::inverse`] allocates the buffer of K⁻¹).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri, BlockStructure};
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::GaussianError;

/// ln 2π.
pub const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Number of jitter steps after the first, un-jittered, attempt.
pub const JITTER_STEPS: i32 = 9;

/// Relative size of the first jitter (times the mean of diag K).
pub const JITTER_START: f64 = 1e-10;

/// Result of one evaluation of the Gaussian term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianEval {
    /// L, the negative log density.
    pub value: f64,
    /// Jitter that was added to the diagonal of K (0 if none).
    pub jitter: f64,
}

/// Negative log density of Y (N×D) with columns i.i.d. N(0, K), scaled by W.
///
/// See the [module documentation](self) for the equations and the jitter schedule.
pub struct GaussianTerm {
    n: usize,
    d: usize,
    /// Lower Cholesky factor L of K + jitter·I (upper triangle zero).
    chol: Mat<f64>,
    /// K⁻¹ (full, symmetric) after `inverse` (0×0 until the first call).
    kinv: Mat<f64>,
    /// Y W.
    yw: Mat<f64>,
    /// A = K⁻¹ Y W.
    alpha: Mat<f64>,
    stack: MemBuffer,
    /// Parallelism of the factorisation, the inverse and the products.
    par: Par,
    jitter: f64,
    log_det: f64,
    factored: bool,
}

impl std::fmt::Debug for GaussianTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GaussianTerm")
            .field("n", &self.n)
            .field("d", &self.d)
            .field("jitter", &self.jitter)
            .field("factored", &self.factored)
            .finish_non_exhaustive()
    }
}

impl GaussianTerm {
    /// A term for K of size n×n and Y of size n×d, with its workspace allocated.
    pub fn new(n: usize, d: usize) -> Self {
        Self {
            n,
            d,
            chol: Mat::zeros(n, n),
            kinv: Mat::zeros(0, 0),
            yw: Mat::zeros(n, d),
            alpha: Mat::zeros(n, d),
            stack: MemBuffer::new(scratch(n, d, Par::Seq)),
            par: Par::Seq,
            jitter: 0.0,
            log_det: 0.0,
            factored: false,
        }
    }

    /// Sets the parallelism of faer's factorisation, inverse and products (`Par::Seq` by
    /// default); re-sizes the scratch memory for it. Results may differ in the last bits
    /// between settings (another blocking), not more.
    pub fn set_parallelism(&mut self, par: Par) {
        if par != self.par {
            self.stack = MemBuffer::new(scratch(self.n, self.d, par));
            self.par = par;
        }
    }

    /// The parallelism of the factorisations and products.
    pub fn parallelism(&self) -> Par {
        self.par
    }

    /// N, the size of K.
    pub fn n(&self) -> usize {
        self.n
    }

    /// D, the number of columns of Y.
    pub fn d(&self) -> usize {
        self.d
    }

    /// Factorises K = L Lᵀ (lower triangle of `k` read), with the jitter
    /// schedule of the [module documentation](self). Returns the jitter used.
    ///
    /// # Errors
    /// [`GaussianError::Shape`] if `k` is not n×n, [`GaussianError::NonFinite`]
    /// on a NaN/∞ entry, [`GaussianError::NotPositiveDefinite`] when every
    /// jitter fails.
    pub fn factor(&mut self, k: MatRef<'_, f64>) -> Result<f64, GaussianError> {
        self.factor_from(k, 0)
    }

    /// As [`Self::factor`], but an un-jittered factor with a pivot L_ii² below the first
    /// jitter, `1e-10 · mean(diag K)`, counts as a failure too (the schedule goes on from
    /// there). For a K that may be rank-deficient in exact arithmetic (the inducing-point
    /// covariance of a bias or linear kernel, or of coinciding inducing inputs): its
    /// factorisation can "succeed" with round-off pivots whose inverses ruin everything
    /// downstream. A well-conditioned K gets no jitter, as with [`Self::factor`].
    ///
    /// # Errors
    /// As [`Self::factor`].
    pub fn factor_regularised(&mut self, k: MatRef<'_, f64>) -> Result<f64, GaussianError> {
        let jitter = self.factor(k)?;
        if jitter > 0.0 {
            return Ok(jitter);
        }
        let n = self.n;
        let mean_diag = (0..n).map(|j| k[(j, j)]).sum::<f64>() / n.max(1) as f64;
        let floor = JITTER_START * mean_diag;
        if (0..n).any(|i| self.chol[(i, i)] * self.chol[(i, i)] < floor) {
            return self.factor_from(k, 1);
        }
        Ok(0.0)
    }

    /// The jitter schedule from step `first` (0: no jitter first).
    fn factor_from(&mut self, k: MatRef<'_, f64>, first: i32) -> Result<f64, GaussianError> {
        let n = self.n;
        self.factored = false;
        shape("K", k.nrows(), k.ncols(), n, n)?;
        let mut mean_diag = 0.0;
        for j in 0..n {
            mean_diag += k[(j, j)];
        }
        mean_diag /= n.max(1) as f64;
        let mut jitter = 0.0;
        for step in first..=JITTER_STEPS {
            if step > 0 {
                // Also stops on a NaN mean (no jitter can be sized from it).
                if mean_diag.is_nan() || mean_diag <= 0.0 {
                    break;
                }
                jitter = JITTER_START * mean_diag * 10f64.powi(step - 1);
            }
            for j in 0..n {
                let dst = &mut self.chol.col_as_slice_mut(j)[j..];
                let src = k.col(j).subrows(j, n - j);
                match src.try_as_col_major() {
                    Some(c) => dst.copy_from_slice(c.as_slice()),
                    None => dst.iter_mut().enumerate().for_each(|(i, v)| *v = src[i]),
                }
                if step == first && !all_finite(dst) {
                    let i = dst.iter().position(|v| !v.is_finite()).unwrap_or(0);
                    return Err(GaussianError::NonFinite {
                        what: "K",
                        row: j + i,
                        col: j,
                    });
                }
                dst[0] += jitter;
            }
            let ok = llt::factor::cholesky_in_place(
                self.chol.as_mut(),
                Default::default(),
                self.par,
                MemStack::new(&mut self.stack),
                Default::default(),
            )
            .is_ok();
            if ok {
                // faer's factorisation uses the strict upper triangle as scratch.
                for j in 1..n {
                    self.chol.col_as_slice_mut(j)[..j].fill(0.0);
                }
                let mut ld = 0.0;
                for i in 0..n {
                    ld += self.chol[(i, i)].ln();
                }
                self.log_det = 2.0 * ld;
                crate::simd::clear_upper_simd_state();
                self.jitter = jitter;
                self.factored = true;
                return Ok(jitter);
            }
        }
        Err(GaussianError::NotPositiveDefinite {
            n,
            max_jitter: JITTER_START * mean_diag.max(0.0) * 10f64.powi(JITTER_STEPS - 1),
        })
    }

    /// The lower Cholesky factor L of the last factorised K (+ jitter).
    pub fn chol(&self) -> MatRef<'_, f64> {
        self.chol.as_ref()
    }

    /// ln|K + jitter·I| of the last factorisation.
    pub fn log_det(&self) -> f64 {
        self.log_det
    }

    /// Jitter of the last factorisation.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Whether a factorisation is held.
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Solves (K + jitter·I) Z = B in place (B has n rows, any number of columns).
    ///
    /// # Errors
    /// [`GaussianError::NotFactored`] before a factorisation,
    /// [`GaussianError::Shape`] when B does not have n rows.
    pub fn solve_in_place(&mut self, b: MatMut<'_, f64>) -> Result<(), GaussianError> {
        if !self.factored {
            return Err(GaussianError::NotFactored);
        }
        shape("B", b.nrows(), b.ncols(), self.n, b.ncols())?;
        llt::solve::solve_in_place(
            self.chol.as_ref(),
            b,
            self.par,
            MemStack::new(&mut self.stack),
        );
        crate::simd::clear_upper_simd_state();
        Ok(())
    }

    /// Forms K⁻¹ (full, symmetric) from the held factorisation; see [`Self::kinv`].
    ///
    /// # Errors
    /// [`GaussianError::NotFactored`] before a factorisation.
    pub fn inverse(&mut self) -> Result<(), GaussianError> {
        if !self.factored {
            return Err(GaussianError::NotFactored);
        }
        let n = self.n;
        let mut kinv = std::mem::replace(&mut self.kinv, Mat::zeros(0, 0));
        if kinv.nrows() != n {
            kinv = Mat::zeros(n, n);
        }
        self.inverse_into(kinv.as_mut());
        self.kinv = kinv;
        crate::simd::clear_upper_simd_state();
        Ok(())
    }

    /// Writes the full symmetric (K + jitter·I)⁻¹ of the held factor into `out` (n×n), with
    /// the term's own scratch (no allocation). Call it only after a successful
    /// [`Self::factor`] (otherwise `out` gets the inverse of whatever the factor buffer holds).
    pub(crate) fn inverse_into(&mut self, mut out: MatMut<'_, f64>) {
        llt::inverse::inverse(
            out.rb_mut(),
            self.chol.as_ref(),
            self.par,
            MemStack::new(&mut self.stack),
        );
        mirror_lower_to_upper(out);
    }

    /// K⁻¹ as formed by the last [`Self::inverse`] (0×0 before the first call).
    pub fn kinv(&self) -> MatRef<'_, f64> {
        self.kinv.as_ref()
    }

    /// A = K⁻¹ Y W of the last [`Self::evaluate`] (N×D); for prediction this
    /// is the weight matrix of the predictive mean k(x*, X)ᵀ A.
    pub fn alpha(&self) -> MatRef<'_, f64> {
        self.alpha.as_ref()
    }

    /// Evaluates L and overwrites `dl_dk` with dL/dK (full symmetric N×N) and,
    /// when given, `dl_dw` with dL/dw_d (equations in the [module documentation](self)).
    ///
    /// `w = None` means W = I (then `dl_dw` is ignored). The jitter used is
    /// reported in the result.
    ///
    /// # Errors
    /// [`GaussianError::Shape`] on any argument of the wrong size,
    /// [`GaussianError::NonFinite`] on a NaN/∞ in K, Y or w,
    /// [`GaussianError::NonPositiveScale`] on w_d ≤ 0,
    /// [`GaussianError::NotPositiveDefinite`] when the jitter schedule fails.
    pub fn evaluate(
        &mut self,
        k: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        mut dl_dk: MatMut<'_, f64>,
        dl_dw: Option<&mut [f64]>,
    ) -> Result<GaussianEval, GaussianError> {
        let eval = self.evaluate_lower(k, y, w, dl_dk.rb_mut(), dl_dw)?;
        mirror_lower_to_upper(dl_dk);
        Ok(eval)
    }

    /// As [`Self::evaluate`], but only the lower triangle (diagonal included) of `dl_dk`
    /// is dL/dK on return; its strict upper triangle holds scratch (part of K⁻¹). Only the
    /// lower triangle of `k` is read, as always. Pair it with
    /// [`gp_kernels::Kernel::backprop_gram_lower`].
    ///
    /// # Errors
    /// As [`Self::evaluate`].
    pub fn evaluate_lower(
        &mut self,
        k: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        dl_dk: MatMut<'_, f64>,
        dl_dw: Option<&mut [f64]>,
    ) -> Result<GaussianEval, GaussianError> {
        let (n, d) = (self.n, self.d);
        shape("Y", y.nrows(), y.ncols(), n, d)?;
        shape("dL/dK", dl_dk.nrows(), dl_dk.ncols(), n, n)?;
        if let Some(w) = w {
            shape("w", w.len(), 1, d, 1)?;
            for (i, &wi) in w.iter().enumerate() {
                if !wi.is_finite() {
                    return Err(GaussianError::NonFinite {
                        what: "w",
                        row: i,
                        col: 0,
                    });
                }
                if wi <= 0.0 {
                    return Err(GaussianError::NonPositiveScale {
                        index: i,
                        value: wi,
                    });
                }
            }
            if let Some(g) = dl_dw.as_deref() {
                shape("dL/dw", g.len(), 1, d, 1)?;
            }
        }
        for j in 0..d {
            let s = w.map_or(1.0, |w| w[j]);
            for i in 0..n {
                let v = y[(i, j)];
                if !v.is_finite() {
                    return Err(GaussianError::NonFinite {
                        what: "Y",
                        row: i,
                        col: j,
                    });
                }
                self.yw[(i, j)] = v * s;
            }
        }
        let jitter = self.factor(k)?;
        // K⁻¹ in the caller's buffer, whole for the product A = K⁻¹ Y W.
        let mut kinv = dl_dk;
        self.inverse_into(kinv.rb_mut());
        matmul(
            self.alpha.as_mut(),
            Accum::Replace,
            kinv.as_ref(),
            self.yw.as_ref(),
            1.0,
            self.par,
        );
        let mut quad = 0.0;
        for j in 0..d {
            let (a, b) = (self.yw.col(j), self.alpha.col(j));
            let mut s = 0.0;
            for i in 0..n {
                s += a[i] * b[i];
            }
            quad += s;
        }
        let mut log_w = 0.0;
        if let Some(w) = w {
            for &wi in w {
                log_w += wi.ln();
            }
        }
        let (nf, df) = (n as f64, d as f64);
        let value = 0.5 * df * self.log_det + 0.5 * quad - nf * log_w + 0.5 * nf * df * LN_2PI;

        // dL/dK = D/2 K⁻¹ − 1/2 A Aᵀ on the lower triangle: K⁻¹ scaled in place, then a
        // triangular product.
        let mut dl_dk = kinv;
        scale_lower(dl_dk.rb_mut(), 0.5 * df);
        tri::matmul(
            dl_dk.rb_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            self.alpha.as_ref(),
            BlockStructure::Rectangular,
            self.alpha.as_ref().transpose(),
            BlockStructure::Rectangular,
            -0.5,
            self.par,
        );
        if let (Some(w), Some(g)) = (w, dl_dw) {
            for j in 0..d {
                let (a, b) = (y.col(j), self.alpha.col(j));
                let mut s = 0.0;
                for i in 0..n {
                    s += a[i] * b[i];
                }
                g[j] = s - nf / w[j];
            }
        }
        crate::simd::clear_upper_simd_state();
        Ok(GaussianEval { value, jitter })
    }
}

/// faer's scratch for the factorisation, inverse and solves of an n×n K with d right-hand
/// sides, at parallelism `par`.
fn scratch(n: usize, d: usize, par: Par) -> StackReq {
    StackReq::any_of(&[
        llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
        llt::inverse::inverse_scratch::<f64>(n, par),
        llt::solve::solve_in_place_scratch::<f64>(n, d.max(1), par),
    ])
}

/// Whether every value is finite: Σ 0·v is NaN exactly when some v is NaN or ±∞; four
/// partial sums, no early exit, so the loop vectorises.
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            acc[l] += c[l] * 0.0;
        }
    }
    let tail: f64 = rest.iter().map(|x| x * 0.0).sum();
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
}

/// Side of the square tiles in which [`mirror_lower_to_upper`] copies.
const TILE: usize = 32;

/// Copies the strict lower triangle of the square matrix `m` onto its strict upper
/// triangle (m_ij = m_ji for i < j), tile by tile through a small buffer: the reads are
/// contiguous pieces of the lower columns, the writes contiguous pieces of the upper ones.
pub(crate) fn mirror_lower_to_upper(mut m: MatMut<'_, f64>) {
    let n = m.nrows().min(m.ncols());
    if m.rb_mut().try_as_col_major_mut().is_none() {
        for j in 0..n {
            for i in 0..j {
                m[(i, j)] = m[(j, i)];
            }
        }
        return;
    }
    let mut tile = [[0.0f64; TILE]; TILE];
    for jb in (0..n).step_by(TILE) {
        let je = (jb + TILE).min(n);
        for ib in (0..je).step_by(TILE) {
            let ie = (ib + TILE).min(n);
            // tile[i − ib][j − jb] = m[(j, i)], from column i, rows jb..je.
            for (i, t) in (ib..ie).zip(tile.iter_mut()) {
                let col = col_slice(m.rb_mut(), i);
                t[..je - jb].copy_from_slice(&col[jb..je]);
            }
            // Column j, rows ib..min(ie, j).
            for j in jb..je {
                let top = ie.min(j);
                if top <= ib {
                    continue;
                }
                let col = col_slice(m.rb_mut(), j);
                for (v, t) in col[ib..top].iter_mut().zip(&tile) {
                    *v = t[j - jb];
                }
            }
        }
    }
}

/// Column `j` of a matrix with unit row stride, as a slice.
fn col_slice(m: MatMut<'_, f64>, j: usize) -> &mut [f64] {
    m.col_mut(j)
        .try_as_col_major_mut()
        .map(|c| c.as_slice_mut())
        .unwrap_or_default()
}

/// Multiplies the lower triangle (diagonal included) of `m` by `s` (for example a weight on
/// the lower-triangle dL/dK of [`GaussianTerm::evaluate_lower`]).
pub fn scale_lower(mut m: MatMut<'_, f64>, s: f64) {
    let n = m.nrows();
    for j in 0..m.ncols().min(n) {
        let mut col = m.rb_mut().col_mut(j).subrows_mut(j, n - j);
        match col.rb_mut().try_as_col_major_mut() {
            Some(c) => c.as_slice_mut().iter_mut().for_each(|v| *v *= s),
            None => (0..n - j).for_each(|i| col[i] *= s),
        }
    }
}

fn shape(
    what: &'static str,
    got_rows: usize,
    got_cols: usize,
    rows: usize,
    cols: usize,
) -> Result<(), GaussianError> {
    if (got_rows, got_cols) != (rows, cols) {
        return Err(GaussianError::Shape {
            what,
            rows,
            cols,
            got_rows,
            got_cols,
        });
    }
    Ok(())
}
