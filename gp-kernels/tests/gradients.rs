//! Finite-difference checks of every kernel's back-propagation on fixed inputs.

mod common;

use common::{
    check_cross_gradients, check_diag_gradients, check_gram_gradients, check_white_gradient,
};
use faer::Mat;
use gp_kernels::AnyKernel;

/// A deterministic, well-spread input set (N×D).
fn inputs(n: usize, d: usize, seed: f64) -> Mat<f64> {
    Mat::from_fn(n, d, |i, j| {
        ((i as f64 + 1.3) * (j as f64 + 0.7) * seed).sin() * 1.5
    })
}

/// A deterministic, non-symmetric dL/dK.
fn weights(n: usize, m: usize) -> Mat<f64> {
    Mat::from_fn(n, m, |i, j| ((i * 7 + j * 3) as f64 * 0.37).cos())
}

fn kernels() -> Vec<(&'static str, AnyKernel)> {
    let rbf_ard = AnyKernel::rbf_ard(1.3, &[0.8, 1.5, 0.6]).unwrap();
    let lin_ard = AnyKernel::linear_ard(&[0.5, 1.2, 0.3]).unwrap();
    vec![
        ("rbf", AnyKernel::rbf(1.2, 0.9)),
        ("rbf_ard", rbf_ard.clone()),
        ("linear", AnyKernel::linear(0.7)),
        ("linear_ard", lin_ard.clone()),
        ("bias", AnyKernel::bias(0.4)),
        ("white", AnyKernel::white(0.1)),
        ("matern32", AnyKernel::matern32(1.1, 0.8)),
        ("matern52", AnyKernel::matern52(0.9, 1.2)),
        (
            "sum",
            AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(0.3) + AnyKernel::white(0.05),
        ),
        ("scale", AnyKernel::scale(2.5, rbf_ard.clone())),
        ("scale_fixed", AnyKernel::scale_fixed(0.5, lin_ard)),
        (
            "on_columns",
            AnyKernel::on_columns(vec![2, 0], AnyKernel::matern52(1.0, 0.7)).unwrap(),
        ),
        (
            "product",
            AnyKernel::rbf(1.0, 1.1) * AnyKernel::linear(0.5) * AnyKernel::bias(2.0),
        ),
        (
            "nested",
            AnyKernel::scale(
                0.7,
                AnyKernel::on_columns(
                    vec![1, 2],
                    AnyKernel::rbf(1.0, 0.9) * AnyKernel::matern32(1.0, 1.3),
                )
                .unwrap()
                    + AnyKernel::linear(0.2),
            ),
        ),
    ]
}

#[test]
fn gram_gradients_match_central_differences() {
    let x = inputs(6, 3, 0.9);
    let g = weights(6, 6);
    for (name, k) in kernels() {
        check_gram_gradients(&k, x.as_ref(), g.as_ref(), 1e-5, 1e-6, 1e-8)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn cross_gradients_match_central_differences() {
    let a = inputs(5, 3, 0.9);
    let b = inputs(4, 3, 1.7);
    let g = weights(5, 4);
    for (name, k) in kernels() {
        check_cross_gradients(&k, a.as_ref(), b.as_ref(), g.as_ref(), 1e-5, 1e-6, 1e-8)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn diag_gradients_match_central_differences() {
    let x = inputs(6, 3, 0.9);
    let g: Vec<f64> = (0..6).map(|i| (i as f64 * 0.9).cos() + 0.2).collect();
    for (name, k) in kernels() {
        check_diag_gradients(&k, x.as_ref(), &g, 1e-5, 1e-6, 1e-8)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn white_variance_gradients_match_central_differences() {
    // The product-of-experts shape of the CGPDM (eqn. 9): white + Σ scale(on_columns(k)).
    let poe = AnyKernel::white(0.3)
        + AnyKernel::scale_fixed(
            0.6,
            AnyKernel::on_columns(vec![0, 1], AnyKernel::rbf(1.0, 0.8)).unwrap(),
        )
        + AnyKernel::scale(1.7, AnyKernel::white(0.05) + AnyKernel::linear(0.4));
    for (name, k) in kernels().into_iter().chain([("poe", poe)]) {
        check_white_gradient(&k, 1e-5, 1e-7, 1e-12).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
