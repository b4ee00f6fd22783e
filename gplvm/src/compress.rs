//! [`RowCompressor`]: the triangular factor R of a tall matrix S (N×K) with S = Q R, Q with
//! orthonormal columns, accumulated block of rows by block of rows (TSQR).
//!
//! Every product the posterior of a sparse GP needs is of the form Sᵀ S: with S = [K_fu | Y],
//! K_uf K_fu = R₁ᵀ R₁ and K_uf Y = R₁ᵀ R₂ for R = [R₁ | R₂] (Qᵀ Q = I). Keeping R instead of
//! the products keeps their accuracy: K_uf K_fu formed explicitly squares the condition number
//! of K_uf, and L⁻¹ K_uf K_fu L⁻ᵀ (L the factor of K_uu) then loses every digit when K_uu is
//! ill-conditioned (inducing inputs at the training inputs, for instance), while L⁻¹ R₁ᵀ is as
//! accurate as L⁻¹ K_uf. R is K×K (or N×K for N < K) whatever N is.
//!
//! Rows are pushed in blocks; each push factorises [R; block] with Householder QR (backward
//! stable), so memory is O(K² + block·K) and time O(N K²).

use faer::linalg::solvers::Qr;
use faer::{Mat, MatRef};

/// Accumulates R of S = Q R over blocks of rows of S; see the [module documentation](self).
#[derive(Debug, Clone)]
pub struct RowCompressor {
    /// R so far (min(rows pushed, K) × K), then [R; block] while a block is factorised.
    r: Mat<f64>,
    cols: usize,
}

impl RowCompressor {
    /// A compressor for rows of `cols` entries.
    pub fn new(cols: usize) -> Self {
        Self {
            r: Mat::zeros(0, cols),
            cols,
        }
    }

    /// Adds the rows of `block` (any number × K).
    ///
    /// # Panics
    /// When `block` does not have K columns (a programming error).
    pub fn push(&mut self, block: MatRef<'_, f64>) {
        assert_eq!(block.ncols(), self.cols, "rows of the wrong width");
        if block.nrows() == 0 {
            return;
        }
        let (k, b) = (self.r.nrows(), block.nrows());
        let mut stack = Mat::zeros(k + b, self.cols);
        stack.as_mut().subrows_mut(0, k).copy_from(self.r.as_ref());
        stack.as_mut().subrows_mut(k, b).copy_from(block);
        let qr = Qr::new(stack.as_ref());
        self.r = qr.thin_R().to_owned();
        crate::simd::clear_upper_simd_state();
    }

    /// R (min(rows pushed, K) × K, upper trapezoidal): Sᵀ S = Rᵀ R.
    pub fn finish(self) -> Mat<f64> {
        self.r
    }
}

/// Rows per block when a caller compresses N rows of its own (a few MB per block).
pub const BLOCK_ROWS: usize = 4096;

#[cfg(test)]
mod tests {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Par};

    use super::*;

    #[test]
    fn blocks_give_the_gram_matrix_of_all_rows() {
        let s = Mat::from_fn(37, 5, |i, j| {
            ((i * 3 + j * 7) as f64 * 0.41).sin() + j as f64
        });
        let mut want = Mat::<f64>::zeros(5, 5);
        matmul(
            want.as_mut(),
            Accum::Replace,
            s.as_ref().transpose(),
            s.as_ref(),
            1.0,
            Par::Seq,
        );
        for block in [1, 3, 5, 37, 100] {
            let mut c = RowCompressor::new(5);
            for start in (0..37).step_by(block) {
                let len = block.min(37 - start);
                c.push(s.as_ref().subrows(start, len));
            }
            let r = c.finish();
            assert_eq!(r.nrows(), 5);
            let mut got = Mat::<f64>::zeros(5, 5);
            matmul(
                got.as_mut(),
                Accum::Replace,
                r.as_ref().transpose(),
                r.as_ref(),
                1.0,
                Par::Seq,
            );
            for j in 0..5 {
                for i in 0..5 {
                    assert!((got[(i, j)] - want[(i, j)]).abs() < 1e-10 * want[(j, j)].abs());
                }
            }
        }
        // Fewer rows than columns: R has as many rows as were pushed.
        let mut c = RowCompressor::new(5);
        c.push(s.as_ref().subrows(0, 3));
        assert_eq!(c.finish().nrows(), 3);
    }
}
