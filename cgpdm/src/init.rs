//! Initial latents by PCA of each part's centred data.

use faer::{Mat, MatRef, Side};

/// The first `q` principal-component scores of the centred data `y` (N×D), each scaled to unit
/// variance (a zero-variance component is left at 0).
pub(crate) fn pca_latents(y: MatRef<'_, f64>, q: usize) -> Mat<f64> {
    let (n, d) = (y.nrows(), y.ncols());
    let cov = y.transpose() * y;
    let mut scores = Mat::zeros(n, q);
    let Ok(eig) = cov.self_adjoint_eigen(Side::Lower) else {
        return scores;
    };
    // Eigenvalues ascend: the last q columns are the leading directions.
    let u = eig.U();
    for k in 0..q {
        let col = d - 1 - k;
        let mut ss = 0.0;
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..d {
                s += y[(i, j)] * u[(j, col)];
            }
            scores[(i, k)] = s;
            ss += s * s;
        }
        let sd = (ss / n.max(1) as f64).sqrt();
        if sd > 1e-12 {
            for i in 0..n {
                scores[(i, k)] /= sd;
            }
        }
    }
    scores
}
