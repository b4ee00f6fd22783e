//! Finite-difference checks of every kernel's back-propagation on fixed inputs, through
//! [`gp_kernels::testing`]: built-in kernels, user kernels (a [`gp_kernels::CustomKernel`] and
//! a user [`gp_kernels::Profile`]) alone and in trees, and every node type as a
//! [`Kernel`] of its own.

mod common;

use common::{polynomial, rational_quadratic};
use faer::{Mat, MatRef};
use gp_kernels::testing::{
    Tolerance, check_cross_gradients, check_diag_gradients, check_gradients, check_gram_gradients,
    check_white_variance_gradient,
};
use gp_kernels::{AnyKernel, Kernel, Rbf};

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
        ("custom", polynomial(0.6, 0.8)),
        ("user_profile", rational_quadratic(1.3, 0.9)),
        (
            "custom_in_tree",
            AnyKernel::scale(
                1.4,
                AnyKernel::on_columns(vec![0, 2], polynomial(0.5, 1.2)).unwrap()
                    * rational_quadratic(1.0, 1.1),
            ) + AnyKernel::white(0.05),
        ),
    ]
}

/// The fixed-input tolerances: relative 1e-6, absolute 1e-8 per unit of 1 + Σ|G||K|.
const TOL: Tolerance = Tolerance {
    step: 1e-5,
    relative: 1e-6,
    absolute: 1e-8,
};

#[test]
fn gram_gradients_match_central_differences() {
    let x = inputs(6, 3, 0.9);
    let g = weights(6, 6);
    for (name, k) in kernels() {
        check_gram_gradients(&k, x.as_ref(), g.as_ref(), &TOL)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn cross_gradients_match_central_differences() {
    let a = inputs(5, 3, 0.9);
    let b = inputs(4, 3, 1.7);
    let g = weights(5, 4);
    for (name, k) in kernels() {
        check_cross_gradients(&k, a.as_ref(), b.as_ref(), g.as_ref(), &TOL)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn diag_gradients_match_central_differences() {
    let x = inputs(6, 3, 0.9);
    let g: Vec<f64> = (0..6).map(|i| (i as f64 * 0.9).cos() + 0.2).collect();
    for (name, k) in kernels() {
        check_diag_gradients(&k, x.as_ref(), &g, &TOL).unwrap_or_else(|e| panic!("{name}: {e}"));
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
    let tight = Tolerance {
        relative: 1e-7,
        absolute: 1e-12,
        ..TOL
    };
    for (name, k) in kernels().into_iter().chain([("poe", poe)]) {
        check_white_variance_gradient(&k, &tight).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// Every node type is a [`Kernel`] of its own, with the values and gradients it has inside
/// an [`AnyKernel`].
#[test]
fn every_node_type_is_a_kernel() {
    let x = inputs(6, 3, 0.9);
    // The example of the issue that asked for this.
    let rbf = Rbf::isotropic(1.0, 1.0).gram(x.as_ref()).unwrap();
    assert_eq!(rbf, AnyKernel::rbf(1.0, 1.0).gram(x.as_ref()).unwrap());
    let mut seen = Vec::new();
    for (name, k) in kernels() {
        let node = match &k {
            AnyKernel::Rbf(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Matern32(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Matern52(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Linear(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Bias(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::White(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Sum(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Product(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Scale(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::OnColumns(n) => same_as_node(&k, n, x.as_ref()),
            AnyKernel::Boxed(b) => {
                let custom = b.downcast_ref::<gp_kernels::Custom<common::Polynomial>>();
                let profile = b.downcast_ref::<gp_kernels::Stationary<common::RationalQuadratic>>();
                match (custom, profile) {
                    (Some(n), _) => same_as_node(&k, n, x.as_ref()),
                    (_, Some(n)) => same_as_node(&k, n, x.as_ref()),
                    _ => panic!("{name}: unexpected boxed node {b:?}"),
                }
            }
        };
        seen.push(node);
    }
    seen.sort();
    seen.dedup();
    assert_eq!(
        seen,
        [
            "bias",
            "linear",
            "matern32",
            "matern52",
            "on_columns",
            "polynomial",
            "product",
            "rational_quadratic",
            "rbf",
            "scale",
            "sum",
            "white"
        ]
    );
}

/// Checks `node` (the payload of `any`) as a kernel of its own: the same parameters, names,
/// Gram, cross and diagonal as `any`, and gradients that pass the checks. Returns its name.
fn same_as_node<N: Kernel + Clone>(any: &AnyKernel, node: &N, x: MatRef<'_, f64>) -> &'static str {
    let name = node.name();
    assert_eq!(node.params(), any.params(), "{name}");
    assert_eq!(node.param_names(), any.param_names(), "{name}");
    assert_eq!(node.gram(x).unwrap(), any.gram(x).unwrap(), "{name}");
    assert_eq!(
        node.cross(x, x).unwrap(),
        any.cross(x, x).unwrap(),
        "{name}"
    );
    assert_eq!(node.diag(x).unwrap(), any.diag(x).unwrap(), "{name}");
    check_gradients(node, x, &TOL).unwrap_or_else(|e| panic!("{name}: {e}"));
    name
}
