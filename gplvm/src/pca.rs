//! PCA initialisation of the latents.
//!
//! With the thin SVD of the centred data Y_c = U S Vᵀ (N×D), the principal
//! component scores are P = U_q S_q = Y_c V_q (N×q, columns ordered by
//! decreasing variance s_j²/N). [`pca_init`] returns
//!
//! ```text
//! X = P / c,    c = sqrt( (1/q) Σ_{j<q} s_j² / N )
//! ```
//!
//! so the latent columns have **mean variance 1** while keeping their relative
//! spread (the first column has the most variance), which suits unit initial
//! length-scales. Each column's sign is chosen so that its entry of largest
//! magnitude is positive (deterministic output). Columns beyond the rank of Y_c
//! are zero; if the data are all zero the unscaled (zero) scores are returned.

use faer::{Mat, MatRef};

/// PCA scores of the centred data `y_centered` (N×D) in `q` dimensions,
/// scaled to mean column variance 1 (see the [module documentation](self)).
///
/// If faer's SVD fails to converge (it practically never does on finite data),
/// the first q centred data columns, scaled the same way, are returned instead.
pub fn pca_init(y_centered: MatRef<'_, f64>, q: usize) -> Mat<f64> {
    let (n, d) = (y_centered.nrows(), y_centered.ncols());
    let mut x = Mat::zeros(n, q);
    let r = n.min(d).min(q);
    match y_centered.thin_svd() {
        Ok(svd) => {
            let (u, s) = (svd.U(), svd.S().column_vector());
            for j in 0..r {
                for i in 0..n {
                    x[(i, j)] = u[(i, j)] * s[j];
                }
            }
        }
        Err(_) => {
            for j in 0..r {
                for i in 0..n {
                    x[(i, j)] = y_centered[(i, j)];
                }
            }
        }
    }
    crate::simd::clear_upper_simd_state();
    let mut var = 0.0;
    for j in 0..q {
        let mut big = 0.0f64;
        for i in 0..n {
            var += x[(i, j)] * x[(i, j)];
            if x[(i, j)].abs() > big.abs() {
                big = x[(i, j)];
            }
        }
        if big < 0.0 {
            for i in 0..n {
                x[(i, j)] = -x[(i, j)];
            }
        }
    }
    var /= (n.max(1) * q.max(1)) as f64;
    if var > 0.0 && var.is_finite() {
        let c = var.sqrt();
        for j in 0..q {
            for i in 0..n {
                x[(i, j)] /= c;
            }
        }
    }
    x
}
