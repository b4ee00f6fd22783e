//! Property tests over random kernel trees (combinators up to depth 3 over
//! random base kernels) and random inputs (N ≤ 8, D ≤ 3).

mod common;

use common::{
    check_cross_gradients, check_diag_gradients, check_gram_gradients, check_white_gradient,
    loss_diag,
};
use faer::{Mat, MatRef, Side};
use gp_kernels::{AnyKernel, Kernel};
use proptest::prelude::*;

/// Positive hyperparameters on a well-scaled range.
fn positive() -> impl Strategy<Value = f64> {
    0.4f64..2.0
}

/// A random base kernel reading inputs of width `d`.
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

/// Σ |G_ij| |K_ij|: the size of L's terms, which sets the round-off of its differences.
fn loss_scale(k: &AnyKernel, x: MatRef<'_, f64>, g: MatRef<'_, f64>) -> f64 {
    let kk = k.gram(x).unwrap();
    let mut s = 0.0;
    for j in 0..x.nrows() {
        for i in 0..x.nrows() {
            s += (g[(i, j)] * kk[(i, j)]).abs();
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn gram_is_symmetric_and_psd((k, x, _g) in case()) {
        let kk = k.gram(x.as_ref()).unwrap();
        assert_close(kk.as_ref(), kk.transpose(), 1e-14)?;
        let eig = kk.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let (lo, hi) = (eig[0], eig[eig.len() - 1]);
        prop_assert!(lo >= -1e-9 * hi.abs(), "eigenvalues in [{lo}, {hi}] for {k:?}");
    }

    #[test]
    fn gram_equals_cross_and_diag((k, x, _g) in case()) {
        // The white kernel is noise per evaluation: it adds σ² I to a Gram matrix and
        // nothing to a cross matrix. So Gram − cross(X, X) is diagonal for every kernel
        // (the white part) and zero for a kernel with no white leaf.
        let kk = k.gram(x.as_ref()).unwrap();
        let kc = k.cross(x.as_ref(), x.as_ref()).unwrap();
        let has_white = serde_json::to_string(&k).unwrap().contains("\"white\"");
        for j in 0..kk.ncols() {
            for i in 0..kk.nrows() {
                let diff = kk[(i, j)] - kc[(i, j)];
                let tol = 1e-13 * (1.0 + kk[(i, j)].abs());
                if i != j || !has_white {
                    prop_assert!(diff.abs() <= tol, "Gram − cross at ({i}, {j}) = {diff} for {k:?}");
                } else {
                    prop_assert!(diff >= -tol, "negative white part {diff} for {k:?}");
                }
            }
        }
        let d = k.diag(x.as_ref()).unwrap();
        for (i, di) in d.iter().enumerate() {
            prop_assert!((di - kk[(i, i)]).abs() <= 1e-13 * (1.0 + di.abs()), "diag {i}: {di} vs {}", kk[(i, i)]);
        }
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

    /// dL/dθ and dL/dX of L = <G, K> against central differences (h = 1e-5).
    /// Tolerance: relative 1e-6, plus an absolute 1e-8·Σ|G||K| for entries that
    /// cancel to near zero (the round-off of a difference quotient of L is about
    /// 1e-16·Σ|G||K|/h = 1e-11·Σ|G||K|).
    #[test]
    fn gram_gradients_match_finite_differences((k, x, g) in case()) {
        let atol = 1e-8 * loss_scale(&k, x.as_ref(), g.as_ref());
        let r = check_gram_gradients(&k, x.as_ref(), g.as_ref(), 1e-5, 1e-6, atol);
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    #[test]
    fn cross_gradients_match_finite_differences((k, a, g) in case(), shift in -0.7f64..0.7) {
        // B: the rows of A shifted and reversed, so no row of B equals a row of A.
        let n = a.nrows();
        let b = Mat::from_fn(n, a.ncols(), |i, j| a[(n - 1 - i, j)] * 0.8 + shift + 0.05 * j as f64);
        let kk = k.cross(a.as_ref(), b.as_ref()).unwrap();
        let scale: f64 = (0..n).flat_map(|j| (0..n).map(move |i| (i, j)))
            .map(|(i, j)| (g[(i, j)] * kk[(i, j)]).abs()).sum();
        let r = check_cross_gradients(&k, a.as_ref(), b.as_ref(), g.as_ref(), 1e-5, 1e-6, 1e-8 * scale);
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    /// The lower-triangle Gram equals the full one on the lower triangle, whatever the
    /// output held before (NaN-filled here, so an unwritten lower entry shows).
    #[test]
    fn gram_lower_matches_gram((k, x, _g) in case()) {
        let n = x.nrows();
        let full = k.gram(x.as_ref()).unwrap();
        let mut low = Mat::from_fn(n, n, |_, _| f64::NAN);
        k.gram_lower_into(x.as_ref(), low.as_mut()).unwrap();
        for j in 0..n {
            for i in j..n {
                let (a, b) = (low[(i, j)], full[(i, j)]);
                prop_assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()), "({i}, {j}): {a} vs {b}: {k:?}");
            }
        }
    }

    /// Back-propagating a symmetric dL/dK from its lower triangle (the strict upper one
    /// NaN, so reading it would show) gives what the full matrix gives.
    #[test]
    fn backprop_lower_matches_full_symmetric((k, x, g) in case()) {
        let n = x.nrows();
        let sym = Mat::from_fn(n, n, |i, j| g[(i.max(j), i.min(j))]);
        let low = Mat::from_fn(n, n, |i, j| if i >= j { sym[(i, j)] } else { f64::NAN });
        let (mut t_full, mut t_low) = (vec![0.0; k.n_params()], vec![0.0; k.n_params()]);
        let (mut x_full, mut x_low) = (Mat::zeros(n, x.ncols()), Mat::zeros(n, x.ncols()));
        k.backprop_gram(x.as_ref(), sym.as_ref(), &mut t_full, x_full.as_mut()).unwrap();
        k.backprop_gram_lower(x.as_ref(), low.as_ref(), &mut t_low, x_low.as_mut()).unwrap();
        let scale = 1.0 + loss_scale(&k, x.as_ref(), sym.as_ref());
        for (a, b) in t_low.iter().zip(&t_full) {
            prop_assert!((a - b).abs() <= 1e-12 * scale, "dθ {a} vs {b}: {k:?}");
        }
        assert_close(x_full.as_ref(), x_low.as_ref(), 1e-12 * scale)?;
    }

    /// dL/dθ and dL/dX of L = Σ_i g_i k(x_i, x_i) against central differences, with the
    /// tolerances of the Gram check (the absolute one scaled by Σ |g_i| |d_i|).
    #[test]
    fn diag_gradients_match_finite_differences((k, x, g) in case()) {
        let w: Vec<f64> = (0..x.nrows()).map(|i| g[(i, 0)]).collect();
        let abs_w: Vec<f64> = w.iter().map(|v| v.abs()).collect();
        let scale = loss_diag(&k, x.as_ref(), &abs_w).abs();
        let r = check_diag_gradients(&k, x.as_ref(), &w, 1e-5, 1e-6, 1e-8 * (1.0 + scale));
        prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
    }

    /// The noise split: when the white variance σ² exists, Gram = cross(X, X) + σ² I and
    /// diag = diag(cross(X, X)) + σ², σ² = 0 exactly for a tree without a white leaf, and
    /// dσ²/dθ matches central differences; it is an error exactly when a white leaf sits
    /// inside a product.
    #[test]
    fn white_split_is_exact((k, x, _g) in case()) {
        let n = x.nrows();
        match k.white_variance() {
            Err(e) => prop_assert!(white_in_product(&k, false), "{e} for {k:?}"),
            Ok(s2) => {
                prop_assert!(!white_in_product(&k, false), "no error for {k:?}");
                let has_white = serde_json::to_string(&k).unwrap().contains("\"white\"");
                prop_assert_eq!(s2 == 0.0, !has_white);
                let kk = k.gram(x.as_ref()).unwrap();
                let kc = k.cross(x.as_ref(), x.as_ref()).unwrap();
                let split = Mat::from_fn(n, n, |i, j| kc[(i, j)] + if i == j { s2 } else { 0.0 });
                assert_close(kk.as_ref(), split.as_ref(), 1e-13)?;
                let d = k.diag(x.as_ref()).unwrap();
                for (i, di) in d.iter().enumerate() {
                    let want = kc[(i, i)] + s2;
                    prop_assert!((di - want).abs() <= 1e-13 * (1.0 + di.abs()), "diag {i}: {di} vs {want}");
                }
                let r = check_white_gradient(&k, 1e-5, 1e-7, 1e-12 * (1.0 + s2));
                prop_assert!(r.is_ok(), "{}: {k:?}", r.unwrap_err());
            }
        }
    }

    #[test]
    fn serde_round_trip_is_exact((k, x, _g) in case()) {
        let json = serde_json::to_string(&k).unwrap();
        let back: AnyKernel = serde_json::from_str(&json).unwrap();
        prop_assert_eq!(&back, &k);
        prop_assert_eq!(back.gram(x.as_ref()).unwrap(), k.gram(x.as_ref()).unwrap());
    }
}

/// Whether a white leaf sits anywhere below a product in `k`.
fn white_in_product(k: &AnyKernel, inside: bool) -> bool {
    match k {
        AnyKernel::White(_) => inside,
        AnyKernel::Sum(s) => s.terms().iter().any(|t| white_in_product(t, inside)),
        AnyKernel::Product(p) => p.terms().iter().any(|t| white_in_product(t, true)),
        AnyKernel::Scale(s) => white_in_product(s.inner(), inside),
        AnyKernel::OnColumns(c) => white_in_product(c.inner(), inside),
        _ => false,
    }
}
