//! Property tests over random kernel trees (combinators up to depth 3 over random base
//! kernels, user kernels among them) and random inputs (N ≤ 8, D ≤ 3), through the checks of
//! [`gp_kernels::testing`].

mod common;

use common::{has_boxed, has_white, polynomial, rational_quadratic};
use faer::{Mat, MatRef};
use gp_kernels::testing::{
    Tolerance, check_consistency, check_cross_gradients, check_diag_gradients,
    check_gram_gradients, check_psd, check_white_variance_gradient,
};
use gp_kernels::{AnyKernel, Kernel};
use proptest::prelude::*;

/// Positive hyperparameters on a well-scaled range.
fn positive() -> impl Strategy<Value = f64> {
    0.4f64..2.0
}

/// A random base kernel reading inputs of width `d`: a built-in one, or one of the user
/// kernels of `common` (a custom kernel, a stationary kernel with a user profile).
fn base(d: usize) -> BoxedStrategy<AnyKernel> {
    prop_oneof![
        (positive(), positive()).prop_map(|(v, l)| AnyKernel::rbf(v, l)),
        (positive(), prop::collection::vec(positive(), d))
            .prop_map(|(v, l)| AnyKernel::rbf_ard(v, &l).unwrap()),
        positive().prop_map(AnyKernel::linear),
        prop::collection::vec(positive(), d).prop_map(|v| AnyKernel::linear_ard(&v).unwrap()),
        positive().prop_map(AnyKernel::bias),
        positive().prop_map(AnyKernel::white),
        (positive(), positive()).prop_map(|(v, l)| AnyKernel::matern32(v, l)),
        (positive(), positive()).prop_map(|(v, l)| AnyKernel::matern52(v, l)),
        (positive(), positive()).prop_map(|(v, c)| polynomial(0.3 * v, c)),
        (positive(), positive()).prop_map(|(v, l)| rational_quadratic(v, l)),
    ]
    .boxed()
}

/// A base kernel, or a base kernel on a random list of the `d` columns.
fn leaf(d: usize) -> BoxedStrategy<AnyKernel> {
    let on_columns = prop::collection::vec(0..d, 1..=d).prop_flat_map(|cols| {
        base(cols.len()).prop_map(move |k| AnyKernel::on_columns(cols.clone(), k).unwrap())
    });
    prop_oneof![3 => base(d), 1 => on_columns].boxed()
}

/// A random kernel tree on inputs of width `d`.
fn tree(d: usize) -> BoxedStrategy<AnyKernel> {
    leaf(d)
        .prop_recursive(3, 10, 3, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 2..=3).prop_map(AnyKernel::sum),
                prop::collection::vec(inner.clone(), 2..=3).prop_map(AnyKernel::product),
                (positive(), inner.clone()).prop_map(|(c, k)| AnyKernel::scale(c, k)),
                (positive(), inner).prop_map(|(c, k)| AnyKernel::scale_fixed(c, k)),
            ]
        })
        .boxed()
}

/// An n×m matrix with entries in `range`.
fn matrix(n: usize, m: usize, range: std::ops::Range<f64>) -> impl Strategy<Value = Mat<f64>> {
    prop::collection::vec(range, n * m).prop_map(move |v| Mat::from_fn(n, m, |i, j| v[j * n + i]))
}

/// (kernel, X, dL/dK) with N in 2..=8 and D in 1..=3.
fn case() -> impl Strategy<Value = (AnyKernel, Mat<f64>, Mat<f64>)> {
    (1usize..=3, 2usize..=8)
        .prop_flat_map(|(d, n)| (tree(d), matrix(n, d, -1.5..1.5), matrix(n, n, -1.0..1.0)))
}

/// Three kernels on the same inputs, for the algebraic laws.
fn triple() -> impl Strategy<Value = (AnyKernel, AnyKernel, AnyKernel, Mat<f64>)> {
    (1usize..=3, 2usize..=8)
        .prop_flat_map(|(d, n)| (tree(d), tree(d), tree(d), matrix(n, d, -1.5..1.5)))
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

/// max |a − b| ≤ tol · (1 + max |a|).
fn assert_close(a: MatRef<'_, f64>, b: MatRef<'_, f64>, tol: f64) -> Result<(), TestCaseError> {
    let diff = a - b;
    let err = max_abs(diff.as_ref());
    let scale = 1.0 + max_abs(a);
    prop_assert!(err <= tol * scale, "max difference {err} (scale {scale})");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn gram_is_symmetric_and_psd((k, x, _g) in case()) {
        let r = check_psd(&k, x.as_ref());
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    /// The noise split (Gram = cross(X, X) + σ² I), the diagonal and the lower-triangle
    /// Gram and back-propagation against the Gram matrix.
    #[test]
    fn derived_forms_agree_with_the_gram_matrix((k, x, _g) in case()) {
        let r = check_consistency(&k, x.as_ref());
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    #[test]
    fn sum_and_product_are_commutative((a, b, _c, x) in triple()) {
        let x = x.as_ref();
        let ab = (a.clone() + b.clone()).gram(x).unwrap();
        let ba = (b.clone() + a.clone()).gram(x).unwrap();
        assert_close(ab.as_ref(), ba.as_ref(), 1e-13)?;
        let ab = (a.clone() * b.clone()).gram(x).unwrap();
        let ba = (b * a).gram(x).unwrap();
        assert_close(ab.as_ref(), ba.as_ref(), 1e-13)?;
    }

    #[test]
    fn sum_and_product_are_associative((a, b, c, x) in triple()) {
        let x = x.as_ref();
        for combine in [AnyKernel::sum as fn(Vec<AnyKernel>) -> AnyKernel, AnyKernel::product] {
            let left = combine(vec![combine(vec![a.clone(), b.clone()]), c.clone()]);
            let right = combine(vec![a.clone(), combine(vec![b.clone(), c.clone()])]);
            prop_assert_eq!(left.params(), right.params());
            assert_close(left.gram(x).unwrap().as_ref(), right.gram(x).unwrap().as_ref(), 1e-13)?;
        }
    }

    #[test]
    fn scale_and_product_distribute_over_sum((a, b, c, x) in triple(), s in positive()) {
        let x = x.as_ref();
        let left = AnyKernel::scale(s, a.clone() + b.clone()).gram(x).unwrap();
        let right = (AnyKernel::scale(s, a.clone()) + AnyKernel::scale(s, b.clone())).gram(x).unwrap();
        assert_close(left.as_ref(), right.as_ref(), 1e-13)?;
        let left = (a.clone() * (b.clone() + c.clone())).gram(x).unwrap();
        let right = (a.clone() * b + a * c).gram(x).unwrap();
        assert_close(left.as_ref(), right.as_ref(), 1e-12)?;
    }

    /// dL/dθ and dL/dX of L = <G, K> against central differences (h = 1e-5), relative
    /// 1e-6 plus an absolute 1e-8·(1 + Σ|G||K|) for entries that cancel to near zero (the
    /// round-off of a difference quotient of L is about 1e-16·Σ|G||K|/h = 1e-11·Σ|G||K|).
    #[test]
    fn gram_gradients_match_finite_differences((k, x, g) in case()) {
        let r = check_gram_gradients(&k, x.as_ref(), g.as_ref(), &Tolerance::default());
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    #[test]
    fn cross_gradients_match_finite_differences((k, a, g) in case(), shift in -0.7f64..0.7) {
        // B: the rows of A shifted and reversed, so no row of B equals a row of A.
        let n = a.nrows();
        let b = Mat::from_fn(n, a.ncols(), |i, j| a[(n - 1 - i, j)] * 0.8 + shift + 0.05 * j as f64);
        let r = check_cross_gradients(&k, a.as_ref(), b.as_ref(), g.as_ref(), &Tolerance::default());
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    /// dL/dθ and dL/dX of L = Σ_i g_i k(x_i, x_i) against central differences, with the
    /// tolerances of the Gram check.
    #[test]
    fn diag_gradients_match_finite_differences((k, x, g) in case()) {
        let w: Vec<f64> = (0..x.nrows()).map(|i| g[(i, 0)]).collect();
        let r = check_diag_gradients(&k, x.as_ref(), &w, &Tolerance::default());
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    /// The white variance σ² is an error exactly when a white leaf sits inside a product,
    /// is 0 exactly for a tree without a white leaf, and dσ²/dθ matches central differences
    /// (the split law it enters is checked by `derived_forms_agree_with_the_gram_matrix`).
    #[test]
    fn white_variance_is_the_white_part((k, _x, _g) in case()) {
        match k.white_variance() {
            Err(e) => prop_assert!(has_white(&k, true), "{e} for {k:?}"),
            Ok(s2) => {
                prop_assert!(!has_white(&k, true), "no error for {k:?}");
                prop_assert_eq!(s2 == 0.0, !has_white(&k, false));
                let tol = Tolerance { relative: 1e-7, absolute: 1e-12, ..Tolerance::default() };
                let r = check_white_variance_gradient(&k, &tol);
                prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
            }
        }
    }

    /// A tree of built-in kernels round-trips exactly; one holding a boxed user kernel is
    /// refused with an error naming the kernel.
    #[test]
    fn serde_round_trip_is_exact_or_refused((k, x, _g) in case()) {
        match serde_json::to_string(&k) {
            Ok(json) => {
                prop_assert!(!has_boxed(&k), "a boxed kernel was serialised: {json}");
                let back: AnyKernel = serde_json::from_str(&json).unwrap();
                prop_assert_eq!(&back, &k);
                prop_assert_eq!(back.gram(x.as_ref()).unwrap(), k.gram(x.as_ref()).unwrap());
            }
            Err(e) => {
                prop_assert!(has_boxed(&k), "{e} for {k:?}");
                let msg = e.to_string();
                prop_assert!(
                    msg.contains("`polynomial`") || msg.contains("`rational_quadratic`"),
                    "{msg}"
                );
            }
        }
    }
}
