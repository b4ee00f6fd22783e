//! [`SparseTerm`]: the collapsed variational bound of Titsias (2009) with M inducing inputs,
//! the sparse counterpart of the dense Gaussian term, linear in the number of rows N.
//!
//! For outputs Y (N×D, columns scaled by W as in [`crate::gaussian`]), inputs X (N×q),
//! inducing inputs Z (M×q) and a kernel split into signal and noise,
//! k = k_s + σ² δ ([`gp_kernels::Kernel::white_variance`]), with
//! K_uu = k_s(Z, Z), K_uf = k_s(Z, X) (cross matrices never hold the δ part) and
//! Q = K_fu K_uu⁻¹ K_uf, the bound ln p(Y) ≥ ln N(Y | 0, Q + σ²I) − D/(2σ²) tr(K_ff − Q) gives
//! the term (the negative bound, so that it is minimised like the dense term)
//!
//! ```text
//! F = D/2 ln|B| + ND/2 ln σ² + 1/(2σ²) |Y W|² − 1/2 |c|²
//!   + D/(2σ²) Σ_i k_s(x_i, x_i) − D/2 tr(A Aᵀ) − N Σ_d ln w_d + ND/2 ln 2π
//! K_uu = L Lᵀ,  A = L⁻¹ K_uf / σ (M×N),  B = I + A Aᵀ = L_B L_Bᵀ,  c = L_B⁻¹ A Y W / σ
//! ```
//!
//! (ln|Q + σ²I| = ln|B| + N ln σ² by the determinant lemma, the quadratic form by Woodbury,
//! tr Q = σ² tr(A Aᵀ)). Everything goes through M×M factorisations: no N×N matrix is formed;
//! time O(N M² + N M D), memory O(N M). With Z = X (M = N) the bound is the exact
//! log-likelihood; it is never above it.
//!
//! **Gradient.** With u = L_B⁻ᵀ c, the predictive weights a_u = L⁻ᵀ u (M×D; the predictive mean
//! at x* is k_s(x*, Z) a_u), E = B⁻¹ and the sandwiches S(X) = L⁻ᵀ X L⁻¹,
//!
//! ```text
//! dF/d(Y W) = (Q + σ²I)⁻¹ Y W = (Y W − σ Aᵀ u) / σ²
//! dF/dK_uu  = D/2 S(E − I + A Aᵀ) + 1/2 a_u a_uᵀ
//! dF/dK_uf  = D/σ L⁻ᵀ (E − I) A − a_u dF/d(Y W)ᵀ
//! dF/dk_s(x_i, x_i) = D/(2σ²)
//! dF/dσ²    = D/(2σ²)(N − M + tr E) − |dF/d(Y W)|²/2 − D/(2σ⁴)(Σ_i k_s(x_i, x_i) − σ² tr(A Aᵀ))
//! ```
//!
//! dF/dK_uf and dF/d(Y W) are formed from A, the same computed matrix the value uses, with
//! one triangular solve by L on the left; they are **not** formed as
//! G_P K_uf = (D/σ² S(E − I) + a_u a_uᵀ/σ²) K_uf, which is the same in exact arithmetic but
//! multiplies K_uf by an explicit L⁻ᵀ (·) L⁻¹ whose round-off grows with the condition number
//! of K_uu, divided by σ². On fitted models (long length-scales, σ² ~ 1e-5, no jitter needed)
//! that form was off by 4e-1 to 8 (relative) in the gradient of the kernel variance, while the value was
//! exact to 1e-10; the K_uf contribution cancels against the K_uu and diagonal ones there, so
//! its errors are not damped. dF/dσ² likewise uses |dF/d(Y W)|² instead of the difference
//! (|c|² + |u|²)/(2σ²) − |Y W|²/(2σ⁴) of two terms of order 1/σ⁴.
//!
//! These reach the kernel through its cross back-propagation (K_uu = k_s(Z, Z): dL/dZ from
//! both arguments, twice the first-argument gradient of a symmetric dL/dK_uu; K_uf: dL/dZ and
//! dL/dX in one pass, [`gp_kernels::Kernel::backprop_cross_both`]), its diagonal back-propagation (minus the white part, since k_s = k − σ²) and
//! [`gp_kernels::Kernel::backprop_white_variance`] for σ². So every kernel of `gp-kernels`
//! becomes sparse, the product-of-experts kernel of the CGPDM included (its white term σ_r²
//! is the σ² of the bound).
//!
//! **Jitter.** K_uu is factorised by a [`GaussianTerm`] with the dense term's schedule
//! (`1e-10 · mean(diag K_uu) · 10^k` on the diagonal, k = 0..8, after an attempt without),
//! with one more reason to retry: a pivot L_ii² below the first jitter
//! ([`GaussianTerm::factor_regularised`]). K_uu is rank-deficient in exact arithmetic whenever
//! inducing inputs coincide or the kernel has a finite-rank part (bias, linear) and M exceeds
//! its rank, and such a matrix can factorise "successfully" with round-off pivots that wreck
//! the bound (values of −1e19 were seen). Any jitter keeps the bound a bound: it is that of
//! inducing variables observed with noise of that variance, never above the exact
//! log-likelihood. The jitter used is reported in [`GaussianEval::jitter`]; a well-conditioned
//! K_uu gets none. B has eigenvalues ≥ 1 and is factorised with the plain schedule.
//! A kernel without a white part (σ² = 0) has no bound: a typed error.
//!
//! **Any M ≥ 1.** The bound holds for any inducing inputs, so M > N is allowed here (the
//! models refuse it as a setting, see [`crate::inducing`]); M = 0 is an error.
//!
//! All buffers (two M×N matrices, a few M×M, M×D and N×D ones) are allocated in
//! [`SparseTerm::new`]; the kernel evaluations allocate their own O(N·q) scratch, as in the
//! dense path.

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri, BlockStructure};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use gp_kernels::{AnyKernel, Kernel};

use crate::GplvmError;
use crate::error::check_shape;
use crate::gaussian::{GaussianEval, GaussianTerm, LN_2PI, mirror_lower_to_upper};
use crate::term::TermGrads;

/// The negative collapsed bound of one GP with inducing inputs, with its workspace; see the
/// [module documentation](self).
pub struct SparseTerm {
    n: usize,
    m: usize,
    d: usize,
    /// Factor L of K_uu (+ jitter).
    kuu_term: GaussianTerm,
    /// Factor L_B of B.
    b_term: GaussianTerm,
    kuu: Mat<f64>,
    /// K_uf (M×N), then dF/dK_uf.
    kuf: Mat<f64>,
    /// A = L⁻¹ K_uf / σ (M×N).
    a: Mat<f64>,
    /// k_s(x_i, x_i).
    diag: Vec<f64>,
    /// dF/d k_s(x_i, x_i), all equal.
    diag_grad: Vec<f64>,
    /// Y W (N×D).
    yw: Mat<f64>,
    /// dF/d(Y W) (N×D).
    dyw: Mat<f64>,
    /// A Y W, then c, (M×D).
    c: Mat<f64>,
    /// The predictive weights a_u = L⁻ᵀ u (M×D).
    weights: Mat<f64>,
    /// u = L_B⁻ᵀ c (M×D).
    u: Mat<f64>,
    /// A Aᵀ (M×M, full).
    aat: Mat<f64>,
    /// B, then B⁻¹ (M×M).
    e: Mat<f64>,
    /// dF/dK_uu (M×M).
    guu: Mat<f64>,
    /// L⁻ᵀ (E − I) (M×M).
    gp: Mat<f64>,
    /// First-argument dL/dZ of K_uu (M×q, q set on the first evaluation).
    dz_uu: Mat<f64>,
    jitter: f64,
}

impl std::fmt::Debug for SparseTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseTerm")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("d", &self.d)
            .field("jitter", &self.jitter)
            .finish_non_exhaustive()
    }
}

impl SparseTerm {
    /// A term for N rows, M inducing inputs and D output columns, with its workspace.
    ///
    /// # Errors
    /// [`GplvmError::InvalidSetting`] for M = 0.
    pub fn new(n: usize, m: usize, d: usize) -> Result<Self, GplvmError> {
        if m == 0 {
            return Err(GplvmError::InvalidSetting {
                name: "inducing",
                reason: "a sparse term needs at least one inducing input".into(),
            });
        }
        Ok(Self {
            n,
            m,
            d,
            kuu_term: GaussianTerm::new(m, d),
            b_term: GaussianTerm::new(m, d),
            kuu: Mat::zeros(m, m),
            kuf: Mat::zeros(m, n),
            a: Mat::zeros(m, n),
            diag: vec![0.0; n],
            diag_grad: vec![0.0; n],
            yw: Mat::zeros(n, d),
            dyw: Mat::zeros(n, d),
            c: Mat::zeros(m, d),
            weights: Mat::zeros(m, d),
            u: Mat::zeros(m, d),
            aat: Mat::zeros(m, m),
            e: Mat::zeros(m, m),
            guu: Mat::zeros(m, m),
            gp: Mat::zeros(m, m),
            dz_uu: Mat::zeros(m, 0),
            jitter: 0.0,
        })
    }

    /// N, the number of rows.
    pub fn n(&self) -> usize {
        self.n
    }

    /// M, the number of inducing inputs.
    pub fn m(&self) -> usize {
        self.m
    }

    /// D, the number of output columns.
    pub fn d(&self) -> usize {
        self.d
    }

    /// The predictive weights a_u = L⁻ᵀ L_B⁻ᵀ c (M×D) of the last evaluation: the mean at x*
    /// is k_s(x*, Z) a_u (for Y W).
    pub fn weights(&self) -> MatRef<'_, f64> {
        self.weights.as_ref()
    }

    /// The factor L of K_uu (+ jitter) of the last evaluation.
    pub fn chol_uu(&self) -> MatRef<'_, f64> {
        self.kuu_term.chol()
    }

    /// The factor L_B of B = I + A Aᵀ of the last evaluation.
    pub fn chol_b(&self) -> MatRef<'_, f64> {
        self.b_term.chol()
    }

    /// Jitter added to K_uu in the last evaluation.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Factorises K_uu and B and solves for the predictive weights: everything an
    /// evaluation needs before its gradient. Returns F (unweighted) without the W and 2π
    /// constants, and σ², |c|², tr(A Aᵀ), Σ k_s(x_i, x_i).
    fn forward(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: MatRef<'_, f64>,
    ) -> Result<Forward, GplvmError> {
        let (n, m, d) = (self.n, self.m, self.d);
        let s2 = noise_variance(kernel)?;
        let sd = s2.sqrt();
        crate::simd::clear_upper_simd_state();
        kernel.cross_into(z, z, self.kuu.as_mut())?;
        kernel.cross_into(z, x, self.kuf.as_mut())?;
        kernel.diag_into(x, &mut self.diag)?;
        crate::simd::clear_upper_simd_state();
        let mut sum_diag = 0.0;
        for v in &mut self.diag {
            *v -= s2;
            sum_diag += *v;
        }
        self.jitter = self.kuu_term.factor_regularised(self.kuu.as_ref())?;
        // A = L⁻¹ K_uf / σ.
        check_finite_matrix("K_uf", &self.kuf)?;
        let inv_sd = 1.0 / sd;
        for j in 0..n {
            let (src, dst) = (self.kuf.col_as_slice(j), self.a.col_as_slice_mut(j));
            dst.iter_mut().zip(src).for_each(|(a, k)| *a = k * inv_sd);
        }
        solve_lower_triangular_in_place(self.kuu_term.chol(), self.a.as_mut(), Par::Seq);
        // A Aᵀ (lower triangle, then mirrored), B = I + A Aᵀ.
        tri::matmul(
            self.aat.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            self.a.as_ref(),
            BlockStructure::Rectangular,
            self.a.as_ref().transpose(),
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        mirror_lower_to_upper(self.aat.as_mut());
        let mut tr_aat = 0.0;
        for i in 0..m {
            tr_aat += self.aat[(i, i)];
        }
        self.e.copy_from(self.aat.as_ref());
        for i in 0..m {
            self.e[(i, i)] += 1.0;
        }
        self.b_term.factor(self.e.as_ref())?;
        // c = L_B⁻¹ A Y W / σ, u = L_B⁻ᵀ c, a_u = L⁻ᵀ u.
        matmul(
            self.c.as_mut(),
            Accum::Replace,
            self.a.as_ref(),
            self.yw.as_ref(),
            inv_sd,
            Par::Seq,
        );
        solve_lower_triangular_in_place(self.b_term.chol(), self.c.as_mut(), Par::Seq);
        self.u.copy_from(self.c.as_ref());
        solve_upper_triangular_in_place(self.b_term.chol().transpose(), self.u.as_mut(), Par::Seq);
        self.weights.copy_from(self.u.as_ref());
        let mut cc = 0.0;
        for j in 0..d {
            for i in 0..m {
                cc += self.c[(i, j)] * self.c[(i, j)];
            }
        }
        solve_upper_triangular_in_place(
            self.kuu_term.chol().transpose(),
            self.weights.as_mut(),
            Par::Seq,
        );
        crate::simd::clear_upper_simd_state();
        let mut yy = 0.0;
        for j in 0..d {
            for i in 0..n {
                yy += self.yw[(i, j)] * self.yw[(i, j)];
            }
        }
        let (nf, df) = (n as f64, d as f64);
        let value = 0.5 * df * self.b_term.log_det() + 0.5 * nf * df * s2.ln() + 0.5 * yy / s2
            - 0.5 * cc
            + 0.5 * df * sum_diag / s2
            - 0.5 * df * tr_aat;
        Ok(Forward {
            value,
            s2,
            tr_aat,
            sum_diag,
        })
    }

    /// Evaluates `weight · F` (see the [module documentation](self)) for inputs `x` (N×q),
    /// inducing inputs `z` (M×q), outputs `y` (N×D) and optional scales `w` (D), and **adds**
    /// `weight` times the gradients into `grads` (dL/dZ needs `grads.dz`).
    ///
    /// # Errors
    /// Shapes ([`GplvmError::Shape`]), non-finite Y or w, w_d ≤ 0, kernel errors (among them
    /// white noise inside a product), a kernel without white noise
    /// ([`GplvmError::InvalidSetting`]), and K_uu not positive definite after the jitter
    /// schedule.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        weight: f64,
        grads: TermGrads<'_>,
    ) -> Result<GaussianEval, GplvmError> {
        let (n, m, d) = (self.n, self.m, self.d);
        let q = x.ncols();
        check_shape("X", (x.nrows(), q), n, q)?;
        check_shape("Z", (z.nrows(), z.ncols()), m, q)?;
        check_shape("dX", (grads.dx.nrows(), grads.dx.ncols()), n, q)?;
        let TermGrads {
            dx: mut grad_x,
            dtheta,
            dy,
            dw,
            dz,
        } = grads;
        let Some(mut dz) = dz else {
            return Err(GplvmError::InvalidSetting {
                name: "dz",
                reason: "a sparse term needs a buffer for dL/dZ".into(),
            });
        };
        check_shape("dZ", (dz.nrows(), dz.ncols()), m, q)?;
        if let Some(dy) = &dy {
            check_shape("dY", (dy.nrows(), dy.ncols()), n, d)?;
        }
        let log_w = scale_outputs(y, w, dw.as_deref(), self.yw.as_mut(), n, d)?;
        let f = self.forward(kernel, x, z)?;
        let (nf, df, mf) = (n as f64, d as f64, m as f64);
        let s2 = f.s2;
        let value = f.value - nf * log_w + 0.5 * nf * df * LN_2PI;

        let sd = s2.sqrt();

        // dF/d(Y W) = (Q + σ²I)⁻¹ Y W = (Y W − σ Aᵀ u) / σ²: from A, as the value, never
        // through L⁻ᵀ (whose round-off grows with the condition number of K_uu).
        self.dyw.copy_from(self.yw.as_ref());
        matmul(
            self.dyw.as_mut(),
            Accum::Add,
            self.a.as_ref().transpose(),
            self.u.as_ref(),
            -sd,
            Par::Seq,
        );
        let mut dyw_sq = 0.0;
        for j in 0..d {
            for v in self.dyw.col_as_slice_mut(j) {
                *v /= s2;
                dyw_sq += *v * *v;
            }
        }

        // E = B⁻¹; S(E − I + A Aᵀ) into guu and L⁻ᵀ (E − I) into gp.
        self.b_term.inverse_into(self.e.as_mut());
        let mut tr_e = 0.0;
        for i in 0..m {
            tr_e += self.e[(i, i)];
            self.e[(i, i)] -= 1.0;
        }
        self.gp.copy_from(self.e.as_ref());
        self.guu.copy_from(self.e.as_ref());
        for j in 0..m {
            for i in 0..m {
                self.guu[(i, j)] += self.aat[(i, j)];
            }
        }
        let l = self.kuu_term.chol();
        sandwich(l, self.guu.as_mut());
        solve_upper_triangular_in_place(l.transpose(), self.gp.as_mut(), Par::Seq);
        // dF/dK_uu = D/2 S(E − I + AAᵀ) + ½ a_u a_uᵀ, symmetrised (the K_uu
        // back-propagation relies on a symmetric dL/dK_uu).
        for j in 0..m {
            for i in 0..m {
                let mut aa = 0.0;
                for k in 0..d {
                    aa += self.weights[(i, k)] * self.weights[(j, k)];
                }
                self.guu[(i, j)] = weight * (0.5 * df * self.guu[(i, j)] + 0.5 * aa);
            }
        }
        symmetrise(self.guu.as_mut());
        // A jitter j = ρ mean(diag K_uu) (ρ fixed by the schedule's step) moves with K_uu:
        // dF/dK_uu gains dF/dj · dj/dK_uu = tr(dF/dK_uu) · j / Σ_i K_uu,ii on its diagonal.
        if self.jitter > 0.0 {
            let (mut tr, mut sum_kuu) = (0.0, 0.0);
            for i in 0..m {
                tr += self.guu[(i, i)];
                sum_kuu += self.kuu[(i, i)];
            }
            let g = tr * self.jitter / sum_kuu;
            for i in 0..m {
                self.guu[(i, i)] += g;
            }
        }
        // dF/dK_uf = D/σ L⁻ᵀ (E − I) A − a_u dF/d(Y W)ᵀ (weighted), over K_uf's buffer
        // (K_uf itself is not needed any more).
        matmul(
            self.kuf.as_mut(),
            Accum::Replace,
            self.gp.as_ref(),
            self.a.as_ref(),
            weight * df / sd,
            Par::Seq,
        );
        matmul(
            self.kuf.as_mut(),
            Accum::Add,
            self.weights.as_ref(),
            self.dyw.as_ref().transpose(),
            -weight,
            Par::Seq,
        );
        crate::simd::clear_upper_simd_state();
        let ds2 = 0.5 * df / s2 * (nf - mf + tr_e)
            - 0.5 * dyw_sq
            - 0.5 * df / (s2 * s2) * (f.sum_diag - s2 * f.tr_aat);

        // Back-propagation into the kernel, Z and X.
        if self.dz_uu.ncols() != q {
            self.dz_uu = Mat::zeros(m, q);
        }
        self.dz_uu.fill(0.0);
        kernel.backprop_cross(z, z, self.guu.as_ref(), dtheta, self.dz_uu.as_mut())?;
        for j in 0..q {
            for i in 0..m {
                dz[(i, j)] += 2.0 * self.dz_uu[(i, j)];
            }
        }
        kernel.backprop_cross_both(
            z,
            x,
            self.kuf.as_ref(),
            dtheta,
            dz.rb_mut(),
            grad_x.rb_mut(),
        )?;
        let g_diag = weight * 0.5 * df / s2;
        self.diag_grad.fill(g_diag);
        kernel.backprop_diag(x, &self.diag_grad, dtheta, grad_x.rb_mut())?;
        // k_s = k − σ²: the diagonal's white part comes off σ²'s gradient.
        kernel.backprop_white_variance(weight * ds2 - g_diag * nf, dtheta)?;
        crate::simd::clear_upper_simd_state();

        if let Some(mut dy) = dy {
            for j in 0..d {
                let s = weight * w.map_or(1.0, |w| w[j]);
                for i in 0..n {
                    dy[(i, j)] += s * self.dyw[(i, j)];
                }
            }
        }
        if let (Some(w), Some(dw)) = (w, dw) {
            for j in 0..d {
                let mut s = 0.0;
                for i in 0..n {
                    s += self.dyw[(i, j)] * y[(i, j)];
                }
                dw[j] += weight * (s - nf / w[j]);
            }
        }
        Ok(GaussianEval {
            value: weight * value,
            jitter: self.jitter,
        })
    }

    /// Factorises K_uu and B for `x`, `z`, `y` and `w` and returns the predictive weights
    /// a_u (M×D; the mean at x* is k_s(x*, Z) a_u, for Y W) without any gradient.
    ///
    /// # Errors
    /// As [`Self::evaluate`].
    pub fn fit_weights(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        z: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
    ) -> Result<MatRef<'_, f64>, GplvmError> {
        let (n, m, d) = (self.n, self.m, self.d);
        let q = x.ncols();
        check_shape("X", (x.nrows(), q), n, q)?;
        check_shape("Z", (z.nrows(), z.ncols()), m, q)?;
        scale_outputs(y, w, None, self.yw.as_mut(), n, d)?;
        self.forward(kernel, x, z)?;
        Ok(self.weights.as_ref())
    }
}

/// What [`SparseTerm::forward`] leaves for the gradient.
struct Forward {
    value: f64,
    s2: f64,
    tr_aat: f64,
    sum_diag: f64,
}

/// Checks Y and w and writes Y W into `yw`; returns Σ ln w_d (0 without W).
fn scale_outputs(
    y: MatRef<'_, f64>,
    w: Option<&[f64]>,
    dw: Option<&[f64]>,
    mut yw: MatMut<'_, f64>,
    n: usize,
    d: usize,
) -> Result<f64, GplvmError> {
    check_shape("Y", (y.nrows(), y.ncols()), n, d)?;
    let mut log_w = 0.0;
    if let Some(w) = w {
        check_shape("w", (w.len(), 1), d, 1)?;
        if let Some(dw) = dw {
            check_shape("dw", (dw.len(), 1), d, 1)?;
        }
        for (i, &wi) in w.iter().enumerate() {
            if !wi.is_finite() {
                return Err(crate::GaussianError::NonFinite {
                    what: "w",
                    row: i,
                    col: 0,
                }
                .into());
            }
            if wi <= 0.0 {
                return Err(crate::GaussianError::NonPositiveScale {
                    index: i,
                    value: wi,
                }
                .into());
            }
            log_w += wi.ln();
        }
    }
    for j in 0..d {
        let s = w.map_or(1.0, |w| w[j]);
        for i in 0..n {
            let v = y[(i, j)];
            if !v.is_finite() {
                return Err(crate::GaussianError::NonFinite {
                    what: "Y",
                    row: i,
                    col: j,
                }
                .into());
            }
            yw[(i, j)] = v * s;
        }
    }
    Ok(log_w)
}

/// The first non-finite entry of a kernel matrix (column-major, owned), as a typed error.
fn check_finite_matrix(what: &'static str, m: &Mat<f64>) -> Result<(), GplvmError> {
    for j in 0..m.ncols() {
        let col = m.col_as_slice(j);
        // Σ 0·v is NaN exactly when some v is NaN or ±∞.
        if col.iter().map(|v| v * 0.0).sum::<f64>() != 0.0 {
            let i = col.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(crate::GaussianError::NonFinite {
                what,
                row: i,
                col: j,
            }
            .into());
        }
    }
    Ok(())
}

/// σ², the white-noise variance of `kernel`: the noise of the sparse bound.
///
/// # Errors
/// Kernel errors, and [`GplvmError::InvalidSetting`] when it is not positive and finite.
pub(crate) fn noise_variance(kernel: &AnyKernel) -> Result<f64, GplvmError> {
    let s2 = kernel.white_variance()?;
    if !(s2.is_finite() && s2 > 0.0) {
        return Err(GplvmError::InvalidSetting {
            name: "kernel",
            reason: format!(
                "its white-noise variance is {s2}; the sparse bound needs a white term with \
                 σ² > 0 (the noise of the bound)"
            ),
        });
    }
    Ok(s2)
}

/// X ← L⁻ᵀ X L⁻¹ for a symmetric X (M×M) and a lower factor L: two triangular solves with a
/// transpose between them.
fn sandwich(l: MatRef<'_, f64>, mut x: MatMut<'_, f64>) {
    solve_upper_triangular_in_place(l.transpose(), x.rb_mut(), Par::Seq);
    transpose_in_place(x.rb_mut());
    solve_upper_triangular_in_place(l.transpose(), x.rb_mut(), Par::Seq);
}

/// Transposes a square matrix in place.
fn transpose_in_place(mut x: MatMut<'_, f64>) {
    let m = x.nrows();
    for j in 0..m {
        for i in j + 1..m {
            let t = x[(i, j)];
            x[(i, j)] = x[(j, i)];
            x[(j, i)] = t;
        }
    }
}

/// X ← (X + Xᵀ)/2 for a square matrix.
fn symmetrise(mut x: MatMut<'_, f64>) {
    let m = x.nrows();
    for j in 0..m {
        for i in j + 1..m {
            let v = 0.5 * (x[(i, j)] + x[(j, i)]);
            x[(i, j)] = v;
            x[(j, i)] = v;
        }
    }
}
