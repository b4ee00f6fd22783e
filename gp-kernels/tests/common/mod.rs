//! Shared helpers of the integration tests: L = <G, K> and its finite differences.
#![allow(dead_code)]

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};

/// L = Σ_ij G_ij K_ij for K = k(X, X).
pub fn loss_gram(k: &AnyKernel, x: MatRef<'_, f64>, g: MatRef<'_, f64>) -> f64 {
    let kk = k.gram(x).unwrap();
    dot(g, kk.as_ref())
}

/// L = Σ_ij G_ij K_ij for K = k(A, B).
pub fn loss_cross(
    k: &AnyKernel,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
) -> f64 {
    let kk = k.cross(a, b).unwrap();
    dot(g, kk.as_ref())
}

/// Frobenius inner product.
pub fn dot(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * b[(i, j)];
        }
    }
    s
}

/// Central differences of `f` at `x0` with step `h`, one entry per coordinate.
pub fn central_diff(x0: &[f64], h: f64, mut f: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
    let mut x = x0.to_vec();
    (0..x0.len())
        .map(|i| {
            x[i] = x0[i] + h;
            let fp = f(&x);
            x[i] = x0[i] - h;
            let fm = f(&x);
            x[i] = x0[i];
            (fp - fm) / (2.0 * h)
        })
        .collect()
}

/// Column-major copy of a matrix into a vector.
pub fn to_vec(m: MatRef<'_, f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.nrows() * m.ncols());
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// Matrix from a column-major vector.
pub fn from_vec(v: &[f64], rows: usize, cols: usize) -> Mat<f64> {
    Mat::from_fn(rows, cols, |i, j| v[j * rows + i])
}

/// The worst violation of |a − f| ≤ rtol·max(|a|, |f|) + atol, as
/// (index, analytic, finite difference), or None when all entries pass.
pub fn worst_mismatch(
    analytic: &[f64],
    fd: &[f64],
    rtol: f64,
    atol: f64,
) -> Option<(usize, f64, f64)> {
    assert_eq!(analytic.len(), fd.len());
    analytic
        .iter()
        .zip(fd)
        .enumerate()
        .filter(|(_, (a, f))| (*a - *f).abs() > rtol * a.abs().max(f.abs()) + atol)
        .max_by(|(_, (a1, f1)), (_, (a2, f2))| {
            (*a1 - *f1).abs().partial_cmp(&(*a2 - *f2).abs()).unwrap()
        })
        .map(|(i, (a, f))| (i, *a, *f))
}

/// Analytic dθ and dX of a loss L(k, X) against central differences in every
/// hyperparameter and every entry of X; `what` names the loss and the input in messages.
#[allow(clippy::too_many_arguments)]
fn check_theta_and_input(
    k: &AnyKernel,
    x: MatRef<'_, f64>,
    dtheta: &[f64],
    dx: MatRef<'_, f64>,
    loss: impl Fn(&AnyKernel, MatRef<'_, f64>) -> f64,
    what: (&str, &str),
    h: f64,
    rtol: f64,
    atol: f64,
) -> Result<(), String> {
    let (n, d) = (x.nrows(), x.ncols());
    let mut kk = k.clone();
    let fd_theta = central_diff(&k.params(), h, |t| {
        kk.set_params(t).unwrap();
        loss(&kk, x)
    });
    if let Some((i, a, f)) = worst_mismatch(dtheta, &fd_theta, rtol, atol) {
        return Err(format!(
            "{}dθ[{i}] ({}) analytic {a} vs fd {f}",
            what.0,
            k.param_names()[i]
        ));
    }
    let fd_x = central_diff(&to_vec(x), h, |v| loss(k, from_vec(v, n, d).as_ref()));
    if let Some((i, a, f)) = worst_mismatch(&to_vec(dx), &fd_x, rtol, atol) {
        return Err(format!(
            "{}d{}[{}, {}] analytic {a} vs fd {f}",
            what.0,
            what.1,
            i % n,
            i / n
        ));
    }
    Ok(())
}

/// Analytic (dθ, dX) of L = <G, k(X, X)> versus central differences; returns the
/// worst mismatch message, if any.
pub fn check_gram_gradients(
    k: &AnyKernel,
    x: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    h: f64,
    rtol: f64,
    atol: f64,
) -> Result<(), String> {
    let mut dtheta = vec![0.0; k.n_params()];
    let mut dx = Mat::zeros(x.nrows(), x.ncols());
    k.backprop_gram(x, g, &mut dtheta, dx.as_mut())
        .map_err(|e| e.to_string())?;
    let loss = |k: &AnyKernel, x: MatRef<'_, f64>| loss_gram(k, x, g);
    check_theta_and_input(k, x, &dtheta, dx.as_ref(), loss, ("", "X"), h, rtol, atol)
}

/// As [`check_gram_gradients`] for the cross matrix k(A, B): dL/dθ and dL/dA of
/// `backprop_cross`, and dL/dB of `backprop_cross_both` (whose dL/dθ and dL/dA must be those
/// of `backprop_cross`).
pub fn check_cross_gradients(
    k: &AnyKernel,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    h: f64,
    rtol: f64,
    atol: f64,
) -> Result<(), String> {
    let (n, d, nb) = (a.nrows(), a.ncols(), b.nrows());
    let mut dtheta = vec![0.0; k.n_params()];
    let mut da = Mat::zeros(n, d);
    k.backprop_cross(a, b, g, &mut dtheta, da.as_mut())
        .map_err(|e| e.to_string())?;
    let loss_a = |k: &AnyKernel, a: MatRef<'_, f64>| loss_cross(k, a, b, g);
    check_theta_and_input(
        k,
        a,
        &dtheta,
        da.as_ref(),
        loss_a,
        ("cross ", "A"),
        h,
        rtol,
        atol,
    )?;
    let mut dtheta2 = vec![0.0; k.n_params()];
    let (mut da2, mut db) = (Mat::zeros(n, d), Mat::zeros(nb, d));
    k.backprop_cross_both(a, b, g, &mut dtheta2, da2.as_mut(), db.as_mut())
        .map_err(|e| e.to_string())?;
    if dtheta2 != dtheta || da2 != da {
        return Err("backprop_cross_both changes dθ or dA".into());
    }
    let loss_b = |k: &AnyKernel, b: MatRef<'_, f64>| loss_cross(k, a, b, g);
    check_theta_and_input(
        k,
        b,
        &dtheta,
        db.as_ref(),
        loss_b,
        ("cross ", "B"),
        h,
        rtol,
        atol,
    )
}

/// L = Σ_i g_i d_i for the diagonal d_i = k(x_i, x_i).
pub fn loss_diag(k: &AnyKernel, x: MatRef<'_, f64>, g: &[f64]) -> f64 {
    k.diag(x).unwrap().iter().zip(g).map(|(d, g)| d * g).sum()
}

/// Analytic (dθ, dX) of L = Σ_i g_i k(x_i, x_i) versus central differences.
pub fn check_diag_gradients(
    k: &AnyKernel,
    x: MatRef<'_, f64>,
    g: &[f64],
    h: f64,
    rtol: f64,
    atol: f64,
) -> Result<(), String> {
    let mut dtheta = vec![0.0; k.n_params()];
    let mut dx = Mat::zeros(x.nrows(), x.ncols());
    k.backprop_diag(x, g, &mut dtheta, dx.as_mut())
        .map_err(|e| e.to_string())?;
    let loss = |k: &AnyKernel, x: MatRef<'_, f64>| loss_diag(k, x, g);
    check_theta_and_input(
        k,
        x,
        &dtheta,
        dx.as_ref(),
        loss,
        ("diag ", "X"),
        h,
        rtol,
        atol,
    )
}

/// Analytic dσ²/dθ of the white variance versus central differences.
pub fn check_white_gradient(k: &AnyKernel, h: f64, rtol: f64, atol: f64) -> Result<(), String> {
    let mut dtheta = vec![0.0; k.n_params()];
    k.backprop_white_variance(1.0, &mut dtheta)
        .map_err(|e| e.to_string())?;
    let mut kk = k.clone();
    let fd = central_diff(&k.params(), h, |t| {
        kk.set_params(t).unwrap();
        kk.white_variance().unwrap()
    });
    if let Some((i, a, f)) = worst_mismatch(&dtheta, &fd, rtol, atol) {
        return Err(format!(
            "dσ²/dθ[{i}] ({}) analytic {a} vs fd {f}",
            k.param_names()[i]
        ));
    }
    Ok(())
}
