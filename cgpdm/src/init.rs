//! Initial latents by PCA of each part's centred data, and a default latent dimension from the
//! PCA spectrum.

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

/// v = (1/(N q)) Σ_{i,j} (x_ij − x̄_j)², the variance of latents `x` (N×q) about their column
/// means, which are written into `means` (length q). 0 for an empty matrix.
pub(crate) fn latent_variance(x: MatRef<'_, f64>, means: &mut [f64]) -> f64 {
    let (rows, q) = (x.nrows(), x.ncols());
    if rows == 0 || q == 0 {
        return 0.0;
    }
    let mut v = 0.0;
    for (j, mean) in means.iter_mut().enumerate().take(q) {
        *mean = (0..rows).map(|i| x[(i, j)]).sum::<f64>() / rows as f64;
        v += (0..rows).map(|i| (x[(i, j)] - *mean).powi(2)).sum::<f64>();
    }
    v / (rows * q) as f64
}

/// Fraction of a part's variance its default latent space must explain
/// ([`latent_dim_from_spectrum`]).
pub const LATENT_VARIANCE_FRACTION: f64 = 0.95;

/// A latent dimension for a part from the PCA spectrum of its data `y` (N×D, centred here): the
/// smallest q whose leading q principal components explain at least `fraction` of the total
/// variance, clamped to 1 ≤ q ≤ max(1, D − 1) (at most D − 1: a latent space as wide as the data
/// leaves nothing to reduce). Data without variance give 1.
///
/// ```
/// use faer::Mat;
/// // Three sine waves of one frequency in different phases span a plane: q = 2.
/// let y = Mat::from_fn(50, 3, |t, j| (1.0 + j as f64) * (0.3 * t as f64 + 2.1 * j as f64).sin());
/// assert_eq!(cgpdm::latent_dim_from_spectrum(y.as_ref(), cgpdm::LATENT_VARIANCE_FRACTION), 2);
/// ```
pub fn latent_dim_from_spectrum(y: MatRef<'_, f64>, fraction: f64) -> usize {
    let (n, d) = (y.nrows(), y.ncols());
    let max_q = d.saturating_sub(1).max(1);
    if n == 0 || d == 0 {
        return 1;
    }
    let mut c = Mat::<f64>::zeros(n, d);
    for j in 0..d {
        let mean = (0..n).map(|i| y[(i, j)]).sum::<f64>() / n as f64;
        for i in 0..n {
            c[(i, j)] = y[(i, j)] - mean;
        }
    }
    let cov = c.transpose() * c.as_ref();
    let Ok(eig) = cov.self_adjoint_eigen(Side::Lower) else {
        return max_q;
    };
    // Ascending eigenvalues; negative round-off counts as 0.
    let values: Vec<f64> = (0..d).rev().map(|k| eig.S()[k].max(0.0)).collect();
    let total: f64 = values.iter().sum();
    if total <= 0.0 {
        return 1;
    }
    let mut explained = 0.0;
    for (k, v) in values.iter().enumerate() {
        explained += v;
        if explained >= fraction * total {
            return (k + 1).clamp(1, max_q);
        }
    }
    max_q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Data of exact rank r in D columns: r independent waves mixed into D columns, plus
    /// optional noise of s.d. `noise`.
    fn rank_data(n: usize, d: usize, r: usize, noise: f64) -> Mat<f64> {
        Mat::from_fn(n, d, |t, j| {
            // Column j mixes wave j mod r strongly and the others weakly, so that each of the r
            // directions carries a comparable share of the variance.
            let mut v = 0.0;
            for k in 0..r {
                let w = if j % r == k {
                    2.0
                } else {
                    0.3 * ((j + k) % 3) as f64
                };
                v += w * (0.37 * (k + 1) as f64 * t as f64 + k as f64).sin();
            }
            // A deterministic pseudo-random term.
            let h = ((t * 131 + j * 71) % 97) as f64 / 97.0 - 0.5;
            v + noise * h
        })
    }

    #[test]
    fn the_latent_dimension_is_the_rank_of_clean_data() {
        for (d, r) in [(6, 1), (6, 2), (6, 3), (9, 4), (4, 3)] {
            let y = rank_data(80, d, r, 0.0);
            assert_eq!(
                latent_dim_from_spectrum(y.as_ref(), LATENT_VARIANCE_FRACTION),
                r,
                "D = {d}, rank {r}"
            );
        }
    }

    #[test]
    fn small_noise_does_not_add_dimensions_and_the_bounds_hold() {
        let y = rank_data(80, 6, 2, 0.05);
        assert_eq!(latent_dim_from_spectrum(y.as_ref(), 0.95), 2);
        // Full-rank data are capped at D − 1; one column gives 1; constant data give 1.
        let full = rank_data(80, 3, 3, 0.0);
        assert_eq!(latent_dim_from_spectrum(full.as_ref(), 0.999_999), 2);
        let one = rank_data(80, 1, 1, 0.0);
        assert_eq!(latent_dim_from_spectrum(one.as_ref(), 0.95), 1);
        let flat = Mat::from_fn(10, 4, |_, j| j as f64);
        assert_eq!(latent_dim_from_spectrum(flat.as_ref(), 0.95), 1);
    }
}
