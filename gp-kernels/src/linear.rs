//! The linear kernel k(x, x') = Σ_d v_d x_d x'_d.
//!
//! Gram K = X V Xᵀ with V = diag(v), computed with faer's matmul. For dL/dK = G:
//! ∂L/∂ln v_d = v_d x_dᵀ G x_d and ∂L/∂X = (G + Gᵀ) X V (one pass over the columns of G
//! for the Gram matrix; a faer product for a cross matrix).

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as tri, BlockStructure};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, FixedMarks, Part, exact_width, first_non_finite_in, same_width};
use crate::{KernelError, clear_upper_simd_state};

/// Linear kernel Σ_d v_d x_d x'_d, with one variance for all columns or one per column (ARD).
///
/// Flat parameters: `[ln v]` or `[ln v_1, …, ln v_D]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Linear {
    log_variances: Vec<f64>,
    ard: bool,
    fixed: FixedMarks,
}

const NAME: &str = "linear";

impl Linear {
    /// One variance v for every column (natural units).
    pub fn isotropic(variance: f64) -> Self {
        Self {
            log_variances: vec![variance.ln()],
            ard: false,
            fixed: FixedMarks::learned(1),
        }
    }

    /// One variance per column.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty slice.
    pub fn ard(variances: &[f64]) -> Result<Self, KernelError> {
        if variances.is_empty() {
            return Err(KernelError::Invalid {
                kernel: NAME,
                reason: "ARD needs at least one variance".into(),
            });
        }
        Ok(Self {
            log_variances: variances.iter().map(|v| v.ln()).collect(),
            ard: true,
            fixed: FixedMarks::learned(variances.len()),
        })
    }

    /// The variances (one entry when isotropic).
    pub fn variances(&self) -> Vec<f64> {
        self.log_variances.iter().map(|v| v.exp()).collect()
    }

    fn check_input(&self, x: MatRef<'_, f64>) -> Result<(), KernelError> {
        if self.ard {
            exact_width(NAME, x, self.log_variances.len())
        } else {
            Ok(())
        }
    }

    /// X V as a new N×D matrix.
    fn scaled(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let v: Vec<f64> = self.variances();
        Mat::from_fn(x.nrows(), x.ncols(), |i, c| {
            x[(i, c)] * if self.ard { v[c] } else { v[0] }
        })
    }

    /// Adds the per-column gradient `sum_i x_ic m_ic * half` into dtheta; returns the total.
    fn add_variance_grads(
        &self,
        x: MatRef<'_, f64>,
        m: MatRef<'_, f64>,
        factor: f64,
        dtheta: &mut [f64],
    ) -> f64 {
        let mut total = 0.0;
        for c in 0..x.ncols() {
            let mut s = 0.0;
            for i in 0..x.nrows() {
                s += x[(i, c)] * m[(i, c)];
            }
            let s = s * factor;
            total += s;
            if self.ard {
                dtheta[c] += s;
            }
        }
        if !self.ard {
            dtheta[0] += total;
        }
        total
    }
}

impl Eval for Linear {
    fn name(&self) -> &'static str {
        NAME
    }

    fn input_dim(&self) -> Option<usize> {
        self.ard.then_some(self.log_variances.len())
    }

    fn n_params(&self) -> usize {
        self.log_variances.len()
    }

    fn params_into(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.log_variances);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_variances.copy_from_slice(params);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        if self.ard {
            for d in 0..self.log_variances.len() {
                out.push(format!("{prefix}{NAME}.variance[{d}]"));
            }
        } else {
            out.push(format!("{prefix}{NAME}.variance"));
        }
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        self.fixed.mask_into(self.n_params(), out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.fixed.mark(self.n_params(), index, fixed);
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed.mark_all(self.n_params(), fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        if self.log_variances.is_empty() || (!self.ard && self.log_variances.len() != 1) {
            return Err(KernelError::Invalid {
                kernel: NAME,
                reason: format!(
                    "{} variances for an {} kernel",
                    self.log_variances.len(),
                    if self.ard { "ARD" } else { "isotropic" }
                ),
            });
        }
        self.fixed.check(NAME, self.n_params())
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        first_non_finite_in(&self.log_variances).map(|i| (i, NAME))
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        if part == Part::Full {
            return self.add_cross(x, x, alpha, out);
        }
        // The lower triangle of X V Xᵀ only: a triangular faer product, half the work.
        self.check_input(x)?;
        let xv = self.scaled(x);
        tri::matmul(
            out,
            BlockStructure::TriangularLower,
            Accum::Add,
            xv.as_ref(),
            BlockStructure::Rectangular,
            x.transpose(),
            BlockStructure::Rectangular,
            alpha,
            Par::Seq,
        );
        clear_upper_simd_state();
        Ok(())
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.check_input(a)?;
        same_width(NAME, a, b)?;
        let av = self.scaled(a);
        matmul(out, Accum::Add, av.as_ref(), b.transpose(), alpha, Par::Seq);
        clear_upper_simd_state();
        Ok(())
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        self.check_input(x)?;
        let v = self.variances();
        for c in 0..x.ncols() {
            let vc = alpha * if self.ard { v[c] } else { v[0] };
            for (i, o) in out.iter_mut().enumerate() {
                *o += vc * x[(i, c)] * x[(i, c)];
            }
        }
        Ok(())
    }

    /// d_i = Σ_c v_c x_ic²: ∂/∂ln v_c = Σ_i g_i v_c x_ic², ∂/∂x_ic = 2 g_i v_c x_ic.
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        self.check_input(x)?;
        let v = self.variances();
        let mut total = 0.0;
        for c in 0..x.ncols() {
            let vc = alpha * if self.ard { v[c] } else { v[0] };
            let mut s = 0.0;
            for (i, &gi) in g.iter().enumerate() {
                let xi = x[(i, c)];
                s += gi * xi * xi;
                dx[(i, c)] += 2.0 * vc * gi * xi;
            }
            let s = vc * s;
            total += s;
            if self.ard {
                dtheta[c] += s;
            }
        }
        if !self.ard {
            dtheta[0] += total;
        }
        Ok(total)
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        self.check_input(x)?;
        let xv = self.scaled(x);
        // mᵀ = α (X V)ᵀ (G + Gᵀ), i.e. m = dL/dX; the small factor on the left keeps faer
        // from packing the N×N matrix. For a symmetric G given by its lower triangle L (strict
        // part Lₛ), G + Gᵀ = 2 (L + Lₛᵀ): two triangular products.
        let mut mt = Mat::<f64>::zeros(x.ncols(), x.nrows());
        let (scale, structures) = match part {
            Part::Full => (alpha, [BlockStructure::Rectangular; 2]),
            Part::Lower => (
                2.0 * alpha,
                [
                    BlockStructure::TriangularLower,
                    BlockStructure::StrictTriangularUpper,
                ],
            ),
        };
        for (rhs, structure) in [g, g.transpose()].into_iter().zip(structures) {
            tri::matmul(
                mt.as_mut(),
                BlockStructure::Rectangular,
                Accum::Add,
                xv.transpose(),
                BlockStructure::Rectangular,
                rhs,
                structure,
                scale,
                Par::Seq,
            );
        }
        clear_upper_simd_state();
        let m = mt.transpose();
        for c in 0..x.ncols() {
            for i in 0..x.nrows() {
                dx[(i, c)] += m[(i, c)];
            }
        }
        // Σ_i x_ic m_ic = 2 α v_c x_cᵀ G x_c.
        Ok(self.add_variance_grads(x, m, 0.5, dtheta))
    }

    /// dL/dB = α Gᵀ A V, one more product.
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        self.check_input(a)?;
        same_width(NAME, a, b)?;
        let bv = self.scaled(b);
        let mut m = Mat::<f64>::zeros(a.nrows(), a.ncols());
        matmul(m.as_mut(), Accum::Add, g, bv.as_ref(), alpha, Par::Seq);
        if let Some(db) = db {
            let av = self.scaled(a);
            matmul(db, Accum::Add, g.transpose(), av.as_ref(), alpha, Par::Seq);
        }
        clear_upper_simd_state();
        for c in 0..a.ncols() {
            for i in 0..a.nrows() {
                da[(i, c)] += m[(i, c)];
            }
        }
        Ok(self.add_variance_grads(a, m.as_ref(), 1.0, dtheta))
    }
}
