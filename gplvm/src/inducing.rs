//! Initial inducing inputs for a sparse term, taken from the term's own inputs.
//!
//! The models start the inducing inputs Z of each sparse term from that term's inputs at the
//! PCA initialisation (the latents for an observation term, the lagged latents for a dynamics
//! term) and then learn them with everything else. Two ways are offered:
//!
//! * [`subsample`]: M rows evenly spaced over the input order (for a time series, evenly
//!   spaced frames);
//! * [`kmeans`]: Lloyd's k-means started from that subsample, so the inducing inputs follow
//!   where the inputs are dense rather than when they were recorded (a periodic motion
//!   revisits the same states: evenly spaced frames would crowd there). Deterministic: no
//!   random start. A cluster that loses all its points keeps its centre. The models use
//!   this, with [`KMEANS_ITERATIONS`] rounds.
//!
//! Both refuse M = 0 and M > N ([`check_count`]): a sparse term needs an inducing input, and
//! more inducing inputs than inputs cannot be taken from the inputs (and buy nothing over
//! the dense term, whose cost is then lower). Cost O(N M q) per k-means round.

use faer::{Mat, MatRef};

use crate::GplvmError;

/// Rounds of Lloyd's algorithm the models run for their initial inducing inputs.
pub const KMEANS_ITERATIONS: usize = 10;

/// Checks an inducing-input count for a term with `n` inputs: 1 ≤ M ≤ N.
///
/// # Errors
/// [`GplvmError::InvalidSetting`] naming the term, M and N.
pub fn check_count(m: usize, n: usize, term: &str) -> Result<(), GplvmError> {
    if m == 0 || m > n {
        return Err(GplvmError::InvalidSetting {
            name: "inducing",
            reason: format!(
                "{m} inducing inputs for the {term} term, which has {n} inputs: use 1 to {n} \
                 (or the dense term)"
            ),
        });
    }
    Ok(())
}

/// M rows of `inputs` (N×q) evenly spaced over their order: rows ⌊i N / M⌋, i = 0..M.
///
/// # Errors
/// As [`check_count`].
pub fn subsample(inputs: MatRef<'_, f64>, m: usize) -> Result<Mat<f64>, GplvmError> {
    let n = inputs.nrows();
    check_count(m, n, "given")?;
    Ok(Mat::from_fn(m, inputs.ncols(), |i, c| {
        inputs[(i * n / m, c)]
    }))
}

/// M centres of Lloyd's k-means on the rows of `inputs` (N×q), started from [`subsample`],
/// after `iterations` rounds (or fewer, when the assignment stops changing).
///
/// # Errors
/// As [`check_count`].
pub fn kmeans(
    inputs: MatRef<'_, f64>,
    m: usize,
    iterations: usize,
) -> Result<Mat<f64>, GplvmError> {
    let (n, q) = (inputs.nrows(), inputs.ncols());
    let mut centres = subsample(inputs, m)?;
    let mut assign = vec![usize::MAX; n];
    let mut sums = Mat::<f64>::zeros(m, q);
    let mut counts = vec![0usize; m];
    let mut row = vec![0.0; q];
    for _ in 0..iterations {
        let mut changed = false;
        for (i, a) in assign.iter_mut().enumerate() {
            for (c, r) in row.iter_mut().enumerate() {
                *r = inputs[(i, c)];
            }
            let mut best = (f64::INFINITY, 0);
            for k in 0..m {
                let mut d2 = 0.0;
                for (c, r) in row.iter().enumerate() {
                    let t = r - centres[(k, c)];
                    d2 += t * t;
                }
                if d2 < best.0 {
                    best = (d2, k);
                }
            }
            if *a != best.1 {
                *a = best.1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        sums.fill(0.0);
        counts.fill(0);
        for (i, &a) in assign.iter().enumerate() {
            counts[a] += 1;
            for c in 0..q {
                sums[(a, c)] += inputs[(i, c)];
            }
        }
        for (k, &count) in counts.iter().enumerate() {
            if count > 0 {
                for c in 0..q {
                    centres[(k, c)] = sums[(k, c)] / count as f64;
                }
            }
        }
    }
    Ok(centres)
}

/// Checks inducing inputs `z` for a term whose inputs have `width` columns and whose kernel
/// is `kernel`: at least one row, that width, finite entries, and a kernel with a white
/// part σ² > 0 (the noise of the sparse bound).
///
/// # Errors
/// [`GplvmError::InvalidSetting`] (naming `term`) or [`GplvmError::NonFiniteData`], and
/// kernel errors of [`gp_kernels::Kernel::white_variance`].
pub fn check_inputs(
    z: MatRef<'_, f64>,
    width: usize,
    kernel: &gp_kernels::AnyKernel,
    term: &str,
) -> Result<(), GplvmError> {
    use gp_kernels::Kernel;
    if z.nrows() == 0 || z.ncols() != width {
        return Err(GplvmError::InvalidSetting {
            name: "inducing",
            reason: format!(
                "the inducing inputs of the {term} term are {}x{}, need at least one row of \
                 width {width}",
                z.nrows(),
                z.ncols()
            ),
        });
    }
    crate::error::check_finite("inducing inputs", z)?;
    let s2 = kernel.white_variance()?;
    if !(s2.is_finite() && s2 > 0.0) {
        return Err(GplvmError::InvalidSetting {
            name: "inducing",
            reason: format!(
                "the kernel of the {term} term has white-noise variance {s2}; a sparse term \
                 needs a white part σ² > 0 (the noise of its bound)"
            ),
        });
    }
    Ok(())
}
