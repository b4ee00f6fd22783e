//! The checks every kernel of this crate passes, for kernels written outside it.
//!
//! The crate's own tests run these functions on every built-in kernel and on random kernel
//! trees (property tests); a new kernel (a [`crate::CustomKernel`], a [`crate::Profile`])
//! should pass them on inputs of its own, alone and inside trees of the built-in kernels.
//! Each returns `Ok(())` or a [`CheckError`] that says what failed, where and by how much.
//!
//! * Gradients: for a scalar L of the kernel's output, the analytic dL/dθ and dL/dX of the
//!   back-propagations against central differences ([`check_gram_gradients`],
//!   [`check_cross_gradients`], [`check_diag_gradients`],
//!   [`check_white_variance_gradient`], all four at once in [`check_gradients`]).
//! * Positive semi-definiteness and symmetry of the Gram matrix ([`check_psd`]).
//! * Agreement of the derived forms with the Gram matrix ([`check_consistency`]): the noise
//!   split Gram = cross(X, X) + σ² I, the diagonal, the lower-triangle Gram and
//!   back-propagation.
//!
//! ```
//! use faer::Mat;
//! use gp_kernels::AnyKernel;
//! use gp_kernels::testing::{Tolerance, check_gradients, check_psd};
//!
//! let k = AnyKernel::matern52(1.0, 0.7) * AnyKernel::linear(0.5) + AnyKernel::white(0.1);
//! let x = Mat::from_fn(6, 2, |i, j| ((i + 1) as f64 * (j as f64 + 0.7)).sin());
//! check_gradients(&k, x.as_ref(), &Tolerance::default())?;
//! check_psd(&k, x.as_ref())?;
//! # Ok::<(), gp_kernels::testing::CheckError>(())
//! ```

use std::fmt;

use faer::{Mat, MatRef, Side};
use thiserror::Error;

use crate::{Kernel, KernelError};

/// Tolerances of the finite-difference checks: an analytic derivative a passes against the
/// central difference f when |a − f| ≤ `relative` · max(|a|, |f|) + `absolute` · (1 + S),
/// where S = Σ |w_ij| |K_ij| is the size of the terms of L (the sum of |G_ij K_ij| for
/// L = ⟨G, K⟩), which sets the round-off of L's differences (about 1e-16 · S / `step`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Step h of the central differences, in the unconstrained parameters and the inputs.
    pub step: f64,
    /// Relative tolerance.
    pub relative: f64,
    /// Absolute tolerance per unit of 1 + S.
    pub absolute: f64,
}

impl Default for Tolerance {
    /// h = 1e-5, relative 1e-6, absolute 1e-8 (three orders of magnitude above the
    /// round-off of a difference quotient, and above its O(h²) truncation error for kernels
    /// whose third derivatives are of order one).
    fn default() -> Self {
        Self {
            step: 1e-5,
            relative: 1e-6,
            absolute: 1e-8,
        }
    }
}

/// The scalar L whose gradient a check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// L = ⟨G, K(X, X)⟩ ([`crate::Kernel::backprop_gram`]).
    Gram,
    /// L = ⟨G, K(A, B)⟩, B held fixed ([`crate::Kernel::backprop_cross`]).
    Cross,
    /// L = ⟨G, K(A, B)⟩, A held fixed: the dL/dB of [`crate::Kernel::backprop_cross_both`].
    CrossSecond,
    /// L = Σ_i g_i k(x_i, x_i) ([`crate::Kernel::backprop_diag`]).
    Diagonal,
    /// L = σ², the white variance ([`crate::Kernel::backprop_white_variance`]).
    WhiteVariance,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::Gram => "⟨G, K(X, X)⟩",
            Quantity::Cross => "⟨G, K(A, B)⟩",
            Quantity::CrossSecond => "⟨G, K(A, B)⟩ (dL/dB)",
            Quantity::Diagonal => "Σ g_i k(x_i, x_i)",
            Quantity::WhiteVariance => "σ²",
        })
    }
}

/// What a derivative is taken with respect to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Variable {
    /// Flat hyperparameter `index`, named as in [`crate::Kernel::param_names`].
    Param {
        /// Its index in the flat parameter vector.
        index: usize,
        /// Its name.
        name: String,
    },
    /// Entry (`row`, `col`) of the input (X, or A for a cross matrix).
    Input {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
}

impl fmt::Display for Variable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Variable::Param { index, name } => write!(f, "θ[{index}] ({name})"),
            Variable::Input { row, col } => write!(f, "input[{row}, {col}]"),
        }
    }
}

/// Why a check failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CheckError {
    /// The kernel returned an error.
    #[error("kernel error during the check: {0}")]
    Kernel(#[from] KernelError),
    /// An analytic derivative differs from its central difference (the worst entry).
    #[error(
        "dL/d{variable} of L = {quantity}: analytic {analytic}, central difference {finite_difference}"
    )]
    Gradient {
        /// The scalar differentiated.
        quantity: Quantity,
        /// The variable of the worst mismatch.
        variable: Variable,
        /// The back-propagated derivative.
        analytic: f64,
        /// The central difference.
        finite_difference: f64,
    },
    /// The Gram matrix is not symmetric (|K_ij − K_ji| > 1e-14 · (1 + max |K|)).
    #[error("Gram matrix not symmetric: K[{row}, {col}] = {value}, K[{col}, {row}] = {mirrored}")]
    NotSymmetric {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// K_ij.
        value: f64,
        /// K_ji.
        mirrored: f64,
    },
    /// The Gram matrix has an eigenvalue below −1e-9 times its largest one in magnitude.
    #[error(
        "Gram matrix not positive semi-definite: smallest eigenvalue {smallest}, largest {largest}"
    )]
    NotPositiveSemiDefinite {
        /// The smallest eigenvalue.
        smallest: f64,
        /// The largest eigenvalue.
        largest: f64,
    },
    /// faer's symmetric eigenvalue solver did not converge on the Gram matrix.
    #[error("the eigenvalues of the Gram matrix did not converge")]
    Eigenvalues,
    /// A form derived from the same kernel disagrees with the Gram matrix (relative 1e-13,
    /// 1e-12 for back-propagations).
    #[error("{form} at [{row}, {col}] is {got}, the Gram matrix gives {expected}")]
    Inconsistent {
        /// Which form: `"cross(X, X) + σ² I"`, `"diag"`, `"gram_lower_into"`,
        /// `"backprop_gram_lower dθ"` (row: the parameter index), `"backprop_gram_lower dX"`,
        /// `"backprop_cross_both dθ"`, `"backprop_cross_both dA"`.
        form: &'static str,
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The derived form's value.
        got: f64,
        /// What the Gram matrix (or the full back-propagation) gives.
        expected: f64,
    },
}

/// dL/dθ and dL/dX of L = ⟨G, k(X, X)⟩ (`g` N×N, any matrix) against central differences.
///
/// # Errors
/// [`CheckError::Gradient`] for the worst entry outside the tolerance,
/// [`CheckError::Kernel`] if the kernel fails.
pub fn check_gram_gradients<K: Kernel + Clone>(
    k: &K,
    x: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    tol: &Tolerance,
) -> Result<(), CheckError> {
    let mut dtheta = vec![0.0; k.n_params()];
    let mut dx = Mat::zeros(x.nrows(), x.ncols());
    k.backprop_gram(x, g, &mut dtheta, dx.as_mut())?;
    let loss = |k: &K, x: MatRef<'_, f64>| Ok(weighted(g, k.gram(x)?.as_ref()));
    compare(k, Quantity::Gram, x, tol, loss, &dtheta, dx.as_ref())
}

/// dL/dθ and dL/dA of L = ⟨G, k(A, B)⟩ (`g` Na×Nb) against central differences, B fixed;
/// and the dL/dB of [`Kernel::backprop_cross_both`] against central differences in B, A
/// fixed (its dL/dθ and dL/dA must be those of [`Kernel::backprop_cross`], relative 1e-12).
///
/// # Errors
/// As [`check_gram_gradients`], and [`CheckError::Inconsistent`] when
/// `backprop_cross_both` changes dL/dθ or dL/dA.
pub fn check_cross_gradients<K: Kernel + Clone>(
    k: &K,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    tol: &Tolerance,
) -> Result<(), CheckError> {
    let mut dtheta = vec![0.0; k.n_params()];
    let mut da = Mat::zeros(a.nrows(), a.ncols());
    k.backprop_cross(a, b, g, &mut dtheta, da.as_mut())?;
    let loss = |k: &K, a: MatRef<'_, f64>| Ok(weighted(g, k.cross(a, b)?.as_ref()));
    compare(k, Quantity::Cross, a, tol, loss, &dtheta, da.as_ref())?;

    let mut dtheta_both = vec![0.0; k.n_params()];
    let mut da_both = Mat::zeros(a.nrows(), a.ncols());
    let mut db = Mat::zeros(b.nrows(), b.ncols());
    k.backprop_cross_both(a, b, g, &mut dtheta_both, da_both.as_mut(), db.as_mut())?;
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + x.abs().max(y.abs()));
    for (i, (&x, &y)) in dtheta_both.iter().zip(&dtheta).enumerate() {
        if !close(x, y) {
            return Err(CheckError::Inconsistent {
                form: "backprop_cross_both dθ",
                row: i,
                col: 0,
                got: x,
                expected: y,
            });
        }
    }
    for c in 0..a.ncols() {
        for r in 0..a.nrows() {
            if !close(da_both[(r, c)], da[(r, c)]) {
                return Err(CheckError::Inconsistent {
                    form: "backprop_cross_both dA",
                    row: r,
                    col: c,
                    got: da_both[(r, c)],
                    expected: da[(r, c)],
                });
            }
        }
    }
    let loss_b = |k: &K, b: MatRef<'_, f64>| Ok(weighted(g, k.cross(a, b)?.as_ref()));
    compare(
        k,
        Quantity::CrossSecond,
        b,
        tol,
        loss_b,
        &dtheta,
        db.as_ref(),
    )
}

/// dL/dθ and dL/dX of L = Σ_i g_i k(x_i, x_i) (`g` of length N) against central
/// differences.
///
/// # Errors
/// As [`check_gram_gradients`].
pub fn check_diag_gradients<K: Kernel + Clone>(
    k: &K,
    x: MatRef<'_, f64>,
    g: &[f64],
    tol: &Tolerance,
) -> Result<(), CheckError> {
    let mut dtheta = vec![0.0; k.n_params()];
    let mut dx = Mat::zeros(x.nrows(), x.ncols());
    k.backprop_diag(x, g, &mut dtheta, dx.as_mut())?;
    let loss = |k: &K, x: MatRef<'_, f64>| {
        let d = k.diag(x)?;
        let value = g.iter().zip(&d).map(|(g, d)| g * d).sum();
        let size = g.iter().zip(&d).map(|(g, d)| (g * d).abs()).sum();
        Ok((value, size))
    };
    compare(k, Quantity::Diagonal, x, tol, loss, &dtheta, dx.as_ref())
}

/// dσ²/dθ of the white variance ([`crate::Kernel::white_variance`]) against central
/// differences.
///
/// # Errors
/// As [`check_gram_gradients`]; [`CheckError::Kernel`] also for a kernel without a white
/// variance (white noise inside a product).
pub fn check_white_variance_gradient<K: Kernel + Clone>(
    k: &K,
    tol: &Tolerance,
) -> Result<(), CheckError> {
    let mut dtheta = vec![0.0; k.n_params()];
    k.backprop_white_variance(1.0, &mut dtheta)?;
    let loss = |k: &K, _: MatRef<'_, f64>| {
        let s2 = k.white_variance()?;
        Ok((s2, s2.abs()))
    };
    let none = Mat::<f64>::zeros(0, 0);
    compare(
        k,
        Quantity::WhiteVariance,
        none.as_ref(),
        tol,
        loss,
        &dtheta,
        none.as_ref(),
    )
}

/// All gradient checks on the inputs `x` (N×D), with weights made up here: the Gram check
/// with a non-symmetric G_ij = cos(0.37 (7i + 3j)), the cross check against B, the rows of X
/// reversed, scaled by 0.8 and shifted (B_ic = 0.8 X_(N−1−i)c + 0.3 + 0.05 c), the diagonal
/// check with g_i = cos(0.9 i) + 0.2, and the white-variance check for a kernel that has a
/// white variance (not for white noise inside a product, whose Gram, cross and diagonal
/// gradients are checked all the same).
///
/// # Errors
/// The first failing check's error.
pub fn check_gradients<K: Kernel + Clone>(
    k: &K,
    x: MatRef<'_, f64>,
    tol: &Tolerance,
) -> Result<(), CheckError> {
    let n = x.nrows();
    let g = Mat::from_fn(n, n, |i, j| ((7 * i + 3 * j) as f64 * 0.37).cos());
    check_gram_gradients(k, x, g.as_ref(), tol)?;
    let b = Mat::from_fn(n, x.ncols(), |i, c| {
        0.8 * x[(n - 1 - i, c)] + 0.3 + 0.05 * c as f64
    });
    check_cross_gradients(k, x, b.as_ref(), g.as_ref(), tol)?;
    let w: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).cos() + 0.2).collect();
    check_diag_gradients(k, x, &w, tol)?;
    if k.white_variance().is_ok() {
        check_white_variance_gradient(k, tol)?;
    }
    Ok(())
}

/// The Gram matrix of `x` is symmetric (|K_ij − K_ji| ≤ 1e-14 · (1 + max |K|)) and
/// positive semi-definite (smallest eigenvalue ≥ −1e-9 times the largest in magnitude,
/// which leaves room for round-off only).
///
/// # Errors
/// [`CheckError::NotSymmetric`], [`CheckError::NotPositiveSemiDefinite`],
/// [`CheckError::Eigenvalues`], or [`CheckError::Kernel`].
pub fn check_psd<K: Kernel>(k: &K, x: MatRef<'_, f64>) -> Result<(), CheckError> {
    let kk = k.gram(x)?;
    let n = kk.nrows();
    let tol = 1e-14 * (1.0 + max_abs(kk.as_ref()));
    for j in 0..n {
        for i in j + 1..n {
            if (kk[(i, j)] - kk[(j, i)]).abs() > tol {
                return Err(CheckError::NotSymmetric {
                    row: i,
                    col: j,
                    value: kk[(i, j)],
                    mirrored: kk[(j, i)],
                });
            }
        }
    }
    if n == 0 {
        return Ok(());
    }
    let eig = kk
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|_| CheckError::Eigenvalues)?;
    let (smallest, largest) = (eig[0], eig[n - 1]);
    if smallest >= -1e-9 * largest.abs() {
        Ok(())
    } else {
        Err(CheckError::NotPositiveSemiDefinite { smallest, largest })
    }
}

/// The forms derived from one kernel agree with its Gram matrix K on `x`:
///
/// * the noise split: off the diagonal K = cross(X, X); on it K_ii = cross_ii + σ² for the
///   white variance σ² (for white noise inside a product, which has none, K_ii ≥ cross_ii);
/// * [`crate::Kernel::diag`] is K's diagonal;
/// * [`crate::Kernel::gram_lower_into`] writes K's lower triangle (into a NaN-filled buffer,
///   so an entry it leaves unwritten shows);
/// * [`crate::Kernel::backprop_gram_lower`] of a symmetric dL/dK given by its lower triangle
///   (NaN above, so reading it shows) gives what [`crate::Kernel::backprop_gram`] gives for
///   the whole matrix.
///
/// Values agree to 1e-13 relative (to 1 + |value|), back-propagations to 1e-12 relative to
/// 1 + Σ |G_ij K_ij|.
///
/// # Errors
/// [`CheckError::Inconsistent`] for the first disagreement, or [`CheckError::Kernel`].
pub fn check_consistency<K: Kernel>(k: &K, x: MatRef<'_, f64>) -> Result<(), CheckError> {
    let n = x.nrows();
    let kk = k.gram(x)?;
    let kc = k.cross(x, x)?;
    let white = k.white_variance().ok();
    let close = |got: f64, want: f64, tol: f64| (got - want).abs() <= tol * (1.0 + want.abs());
    let inconsistent = |form, row, col, got, expected| {
        Err(CheckError::Inconsistent {
            form,
            row,
            col,
            got,
            expected,
        })
    };
    for j in 0..n {
        for i in 0..n {
            let (want, got) = (kk[(i, j)], kc[(i, j)]);
            let ok = match (i == j, white) {
                (false, _) => close(got, want, 1e-13),
                (true, Some(s2)) => close(got + s2, want, 1e-13),
                (true, None) => got <= want + 1e-13 * (1.0 + want.abs()),
            };
            if !ok {
                let s2 = if i == j { white.unwrap_or(0.0) } else { 0.0 };
                return inconsistent("cross(X, X) + σ² I", i, j, got + s2, want);
            }
        }
    }
    for (i, &d) in k.diag(x)?.iter().enumerate() {
        if !close(d, kk[(i, i)], 1e-13) {
            return inconsistent("diag", i, i, d, kk[(i, i)]);
        }
    }
    let mut low = Mat::from_fn(n, n, |_, _| f64::NAN);
    k.gram_lower_into(x, low.as_mut())?;
    for j in 0..n {
        for i in j..n {
            if !close(low[(i, j)], kk[(i, j)], 1e-13) {
                return inconsistent("gram_lower_into", i, j, low[(i, j)], kk[(i, j)]);
            }
        }
    }
    let sym = Mat::from_fn(n, n, |i, j| (((i * j + i + j) % 7) as f64 * 0.3).cos());
    let lower = Mat::from_fn(n, n, |i, j| if i >= j { sym[(i, j)] } else { f64::NAN });
    let d = x.ncols();
    let (mut t_full, mut t_low) = (vec![0.0; k.n_params()], vec![0.0; k.n_params()]);
    let (mut x_full, mut x_low) = (Mat::zeros(n, d), Mat::zeros(n, d));
    k.backprop_gram(x, sym.as_ref(), &mut t_full, x_full.as_mut())?;
    k.backprop_gram_lower(x, lower.as_ref(), &mut t_low, x_low.as_mut())?;
    let tol = 1e-12 * (1.0 + weighted(sym.as_ref(), kk.as_ref()).1);
    for (p, (&got, &want)) in t_low.iter().zip(&t_full).enumerate() {
        if (got - want).abs() > tol {
            return inconsistent("backprop_gram_lower dθ", p, 0, got, want);
        }
    }
    for c in 0..d {
        for i in 0..n {
            let (got, want) = (x_low[(i, c)], x_full[(i, c)]);
            if (got - want).abs() > tol {
                return inconsistent("backprop_gram_lower dX", i, c, got, want);
            }
        }
    }
    Ok(())
}

/// (⟨G, K⟩, Σ |G_ij K_ij|).
fn weighted(g: MatRef<'_, f64>, k: MatRef<'_, f64>) -> (f64, f64) {
    let (mut value, mut size) = (0.0, 0.0);
    for j in 0..k.ncols() {
        for i in 0..k.nrows() {
            let t = g[(i, j)] * k[(i, j)];
            value += t;
            size += t.abs();
        }
    }
    (value, size)
}

fn max_abs(m: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s = s.max(m[(i, j)].abs());
        }
    }
    s
}

/// The one comparison behind every gradient check: the analytic `dtheta` and `dinput` of
/// L = `loss(k, input)` (which returns L and the size S of its terms) against central
/// differences in each hyperparameter (on a copy of `k`) and in each entry of `input`.
fn compare<K: Kernel + Clone>(
    k: &K,
    quantity: Quantity,
    input: MatRef<'_, f64>,
    tol: &Tolerance,
    loss: impl Fn(&K, MatRef<'_, f64>) -> Result<(f64, f64), KernelError>,
    dtheta: &[f64],
    dinput: MatRef<'_, f64>,
) -> Result<(), CheckError> {
    let (_, size) = loss(k, input)?;
    let absolute = tol.absolute * (1.0 + size);
    let mismatch = |variable, analytic, finite_difference| CheckError::Gradient {
        quantity,
        variable,
        analytic,
        finite_difference,
    };

    let mut moved = k.clone();
    let fd_theta = central_diff(&k.params(), tol.step, |t| {
        moved.set_params(t)?;
        Ok(loss(&moved, input)?.0)
    })?;
    if let Some((index, a, f)) = worst_mismatch(dtheta, &fd_theta, tol.relative, absolute) {
        let name = k.param_names()[index].clone();
        return Err(mismatch(Variable::Param { index, name }, a, f));
    }

    let (n, d) = (input.nrows(), input.ncols());
    let fd_input = central_diff(&column_major(input), tol.step, |v| {
        Ok(loss(k, MatRef::from_column_major_slice(v, n, d))?.0)
    })?;
    if let Some((i, a, f)) =
        worst_mismatch(&column_major(dinput), &fd_input, tol.relative, absolute)
    {
        let variable = Variable::Input {
            row: i % n,
            col: i / n,
        };
        return Err(mismatch(variable, a, f));
    }
    Ok(())
}

/// Central differences of `f` at `x0` with step `h`, one entry per coordinate.
fn central_diff(
    x0: &[f64],
    h: f64,
    mut f: impl FnMut(&[f64]) -> Result<f64, KernelError>,
) -> Result<Vec<f64>, KernelError> {
    let mut x = x0.to_vec();
    (0..x0.len())
        .map(|i| {
            x[i] = x0[i] + h;
            let fp = f(&x)?;
            x[i] = x0[i] - h;
            let fm = f(&x)?;
            x[i] = x0[i];
            Ok((fp - fm) / (2.0 * h))
        })
        .collect()
}

/// A matrix's entries, column by column.
fn column_major(m: MatRef<'_, f64>) -> Vec<f64> {
    (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)]))
        .collect()
}

/// The worst violation of |a − f| ≤ `relative` · max(|a|, |f|) + `absolute`, as
/// (index, analytic, finite difference), or `None` when every entry passes.
fn worst_mismatch(
    analytic: &[f64],
    fd: &[f64],
    relative: f64,
    absolute: f64,
) -> Option<(usize, f64, f64)> {
    analytic
        .iter()
        .zip(fd)
        .enumerate()
        .filter(|(_, (a, f))| {
            let error = (*a - *f).abs();
            // A NaN on either side fails too.
            error.is_nan() || error > relative * a.abs().max(f.abs()) + absolute
        })
        .max_by(|(_, (a1, f1)), (_, (a2, f2))| (*a1 - *f1).abs().total_cmp(&(*a2 - *f2).abs()))
        .map(|(i, (a, f))| (i, *a, *f))
}
