//! The sparse (inducing-point) term against the exact dense term it approximates, its
//! gradient against central differences, and its bad inputs.

use faer::Mat;
use gp_kernels::{AnyKernel, Kernel};
use gplvm::{GaussianTerm, GplvmError, SparseTerm, TermGrads};
use proptest::prelude::*;

/// A deterministic, well-spread N×q input set.
fn inputs(n: usize, q: usize, seed: f64) -> Mat<f64> {
    Mat::from_fn(n, q, |i, j| {
        ((i as f64 + 1.3) * (j as f64 + 0.7) * seed).sin() * 1.6
    })
}

fn outputs(n: usize, d: usize) -> Mat<f64> {
    Mat::from_fn(n, d, |i, j| ((i * 5 + j * 3) as f64 * 0.41).cos())
}

/// The dense negative log-likelihood with K = k(X, X) (the white term its noise).
fn dense_value(k: &AnyKernel, x: &Mat<f64>, y: &Mat<f64>, w: Option<&[f64]>) -> f64 {
    let kk = k.gram(x.as_ref()).unwrap();
    let n = x.nrows();
    let mut term = GaussianTerm::new(n, y.ncols());
    let mut g = Mat::zeros(n, n);
    let e = term
        .evaluate(kk.as_ref(), y.as_ref(), w, g.as_mut(), None)
        .unwrap();
    assert_eq!(e.jitter, 0.0);
    e.value
}

/// The sparse negative bound (weight 1), gradients discarded.
fn sparse_value(
    k: &AnyKernel,
    x: &Mat<f64>,
    z: &Mat<f64>,
    y: &Mat<f64>,
    w: Option<&[f64]>,
) -> Result<f64, GplvmError> {
    let (n, q, m) = (x.nrows(), x.ncols(), z.nrows());
    let mut term = SparseTerm::new(n, m, y.ncols())?;
    let mut dx = Mat::zeros(n, q);
    let mut dz = Mat::zeros(m, q);
    let mut dtheta = vec![0.0; k.n_params()];
    let grads = TermGrads {
        dx: dx.as_mut(),
        dtheta: &mut dtheta,
        dy: None,
        dw: None,
        dz: Some(dz.as_mut()),
    };
    Ok(term
        .evaluate(k, x.as_ref(), z.as_ref(), y.as_ref(), w, 1.0, grads)?
        .value)
}

fn kernels() -> Vec<(&'static str, AnyKernel)> {
    vec![
        (
            "rbf+bias+white",
            AnyKernel::rbf(1.2, 0.7) + AnyKernel::bias(0.3) + AnyKernel::white(0.05),
        ),
        (
            "ard+linear+white",
            AnyKernel::rbf_ard(0.9, &[0.6, 1.1]).unwrap()
                + AnyKernel::linear_ard(&[0.4, 0.2]).unwrap()
                + AnyKernel::white(0.2),
        ),
        (
            // The product-of-experts shape of the CGPDM (eqn. 9).
            "poe",
            AnyKernel::white(0.1)
                + AnyKernel::scale_fixed(
                    0.7,
                    AnyKernel::on_columns(vec![0], AnyKernel::matern52(1.0, 0.8)).unwrap(),
                )
                + AnyKernel::scale(
                    1.3,
                    AnyKernel::on_columns(vec![1], AnyKernel::rbf(1.0, 0.5)).unwrap()
                        * AnyKernel::linear(0.5),
                ),
        ),
    ]
}

#[test]
fn inducing_inputs_at_the_training_inputs_give_the_exact_likelihood() {
    let (n, q, d) = (12, 2, 3);
    let x = inputs(n, q, 0.9);
    let y = outputs(n, d);
    let w = [0.8, 1.4, 1.1];
    for (name, k) in kernels() {
        for w in [None, Some(&w[..])] {
            let dense = dense_value(&k, &x, &y, w);
            let sparse = sparse_value(&k, &x, &x, &y, w).unwrap();
            assert!(
                (dense - sparse).abs() <= 1e-8 * dense.abs().max(1.0),
                "{name}: sparse {sparse} vs dense {dense}"
            );
        }
    }
}

#[test]
fn fewer_inducing_inputs_give_a_looser_bound() {
    // The bound tightens as inducing inputs are added (Z nested: the first M rows of X).
    let (n, q, d) = (14, 2, 2);
    let x = inputs(n, q, 0.9);
    let y = outputs(n, d);
    let (_, k) = &kernels()[0];
    let mut last = f64::INFINITY;
    for m in [2, 4, 7, 10, 14] {
        let z = Mat::from_fn(m, q, |i, j| x[(i, j)]);
        let f = sparse_value(k, &x, &z, &y, None).unwrap();
        assert!(f <= last + 1e-9 * f.abs(), "M = {m}: {f} above {last}");
        last = f;
    }
    let dense = dense_value(k, &x, &y, None);
    assert!((last - dense).abs() <= 1e-8 * dense.abs());
}

/// Central differences of the weighted bound with respect to X, Z, every kernel parameter,
/// Y and w.
#[test]
fn gradient_matches_central_differences() {
    let (n, m, q, d) = (9, 4, 2, 3);
    let x = inputs(n, q, 0.9);
    let z = inputs(m, q, 2.3);
    let y = outputs(n, d);
    let w = vec![0.8, 1.4, 1.1];
    let weight = 1.7;
    for (name, k) in kernels() {
        let eval = |k: &AnyKernel, x: &Mat<f64>, z: &Mat<f64>, y: &Mat<f64>, w: &[f64]| {
            weight * sparse_value(k, x, z, y, Some(w)).unwrap()
        };
        let mut term = SparseTerm::new(n, m, d).unwrap();
        let (mut dx, mut dz, mut dy) = (Mat::zeros(n, q), Mat::zeros(m, q), Mat::zeros(n, d));
        let mut dtheta = vec![0.0; k.n_params()];
        let mut dw = vec![0.0; d];
        let grads = TermGrads {
            dx: dx.as_mut(),
            dtheta: &mut dtheta,
            dy: Some(dy.as_mut()),
            dw: Some(&mut dw),
            dz: Some(dz.as_mut()),
        };
        let v = term
            .evaluate(
                &k,
                x.as_ref(),
                z.as_ref(),
                y.as_ref(),
                Some(&w),
                weight,
                grads,
            )
            .unwrap()
            .value;
        assert!((v - eval(&k, &x, &z, &y, &w)).abs() < 1e-12 * v.abs());
        let h = 1e-6;
        let check = |what: &str, i: usize, analytic: f64, fp: f64, fm: f64| {
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (analytic - fd).abs()
                    <= 1e-6 * analytic.abs().max(fd.abs()) + 1e-7 * v.abs().max(1.0),
                "{name}: d{what}[{i}] analytic {analytic} vs fd {fd}"
            );
        };
        for (what, mat, grad) in [("X", &x, &dx), ("Z", &z, &dz), ("Y", &y, &dy)] {
            for j in 0..mat.ncols() {
                for i in 0..mat.nrows() {
                    let mut p = mat.clone();
                    p[(i, j)] += h;
                    let arg = |p: &Mat<f64>| match what {
                        "X" => eval(&k, p, &z, &y, &w),
                        "Z" => eval(&k, &x, p, &y, &w),
                        _ => eval(&k, &x, &z, p, &w),
                    };
                    let fp = arg(&p);
                    p[(i, j)] -= 2.0 * h;
                    let fm = arg(&p);
                    check(what, j * mat.nrows() + i, grad[(i, j)], fp, fm);
                }
            }
        }
        let theta = k.params();
        for i in 0..theta.len() {
            let mut kk = k.clone();
            let mut t = theta.clone();
            t[i] += h;
            kk.set_params(&t).unwrap();
            let fp = eval(&kk, &x, &z, &y, &w);
            t[i] -= 2.0 * h;
            kk.set_params(&t).unwrap();
            let fm = eval(&kk, &x, &z, &y, &w);
            check("θ", i, dtheta[i], fp, fm);
        }
        for i in 0..d {
            let mut t = w.clone();
            t[i] += h;
            let fp = eval(&k, &x, &z, &y, &t);
            t[i] -= 2.0 * h;
            let fm = eval(&k, &x, &z, &y, &t);
            check("w", i, dw[i], fp, fm);
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors_or_jitter() {
    let (n, q, d) = (8, 2, 2);
    let x = inputs(n, q, 0.9);
    let y = outputs(n, d);
    let (_, k) = &kernels()[0];
    // M = 0.
    assert!(matches!(
        SparseTerm::new(n, 0, d),
        Err(GplvmError::InvalidSetting {
            name: "inducing",
            ..
        })
    ));
    // M > N: a valid (if wasteful) bound, still below the exact likelihood.
    let z = inputs(n + 3, q, 1.7);
    let f = sparse_value(k, &x, &z, &y, None).unwrap();
    assert!(f.is_finite() && f >= dense_value(k, &x, &y, None));
    // Duplicated inducing inputs: K_uu is singular, the factorisation jitters and says so,
    // and the bound is that of the distinct inducing inputs (a copy adds no information).
    let dup = Mat::from_fn(4, q, |i, j| x[(i / 2, j)]);
    let distinct = Mat::from_fn(2, q, |i, j| x[(i, j)]);
    let f_dup = sparse_value(k, &x, &dup, &y, None).unwrap();
    let f_distinct = sparse_value(k, &x, &distinct, &y, None).unwrap();
    assert!(
        (f_dup - f_distinct).abs() <= 1e-7 * f_distinct.abs(),
        "{f_dup} vs {f_distinct}"
    );
    let mut term = SparseTerm::new(n, 4, d).unwrap();
    let (mut dx, mut dz) = (Mat::zeros(n, q), Mat::zeros(4, q));
    let mut dtheta = vec![0.0; k.n_params()];
    let e = term
        .evaluate(
            k,
            x.as_ref(),
            dup.as_ref(),
            y.as_ref(),
            None,
            1.0,
            TermGrads {
                dx: dx.as_mut(),
                dtheta: &mut dtheta,
                dy: None,
                dw: None,
                dz: Some(dz.as_mut()),
            },
        )
        .unwrap();
    assert!(e.jitter > 0.0 && e.value.is_finite());
    assert!(dtheta.iter().all(|v| v.is_finite()));
    // No white term: no noise for the bound.
    let z = inputs(3, q, 1.7);
    let no_noise = AnyKernel::rbf(1.0, 1.0);
    assert!(matches!(
        sparse_value(&no_noise, &x, &z, &y, None),
        Err(GplvmError::InvalidSetting { name: "kernel", .. })
    ));
    // White noise inside a product is not a constant noise variance.
    let product = AnyKernel::rbf(1.0, 1.0) * (AnyKernel::white(0.1) + AnyKernel::bias(1.0));
    assert!(matches!(
        sparse_value(&product, &x, &z, &y, None),
        Err(GplvmError::Kernel(_))
    ));
    // Inducing inputs of the wrong width, non-finite outputs.
    let narrow = Mat::<f64>::zeros(3, 1);
    assert!(matches!(
        sparse_value(k, &x, &narrow, &y, None),
        Err(GplvmError::Shape { what: "Z", .. })
    ));
    let mut bad = y.clone();
    bad[(2, 1)] = f64::NAN;
    assert!(sparse_value(k, &x, &z, &bad, None).is_err());
}

/// A random signal kernel on inputs of width `q` (sums, scalings, products and column
/// choices of base kernels), plus a white term with variance in [0.02, 1].
fn kernel(q: usize) -> impl Strategy<Value = AnyKernel> {
    let pos = || 0.3f64..2.0;
    let base = prop_oneof![
        (pos(), pos()).prop_map(|(v, l)| AnyKernel::rbf(v, l)),
        (pos(), prop::collection::vec(pos(), q))
            .prop_map(|(v, l)| AnyKernel::rbf_ard(v, &l).unwrap()),
        pos().prop_map(AnyKernel::linear),
        pos().prop_map(AnyKernel::bias),
        (pos(), pos()).prop_map(|(v, l)| AnyKernel::matern32(v, l)),
        (pos(), pos()).prop_map(|(v, l)| AnyKernel::matern52(v, l)),
    ];
    let signal = base.prop_recursive(2, 6, 2, move |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 2).prop_map(AnyKernel::sum),
            prop::collection::vec(inner.clone(), 2).prop_map(AnyKernel::product),
            (0.3f64..2.0, inner).prop_map(|(c, k)| AnyKernel::scale(c, k)),
        ]
    });
    (signal, 0.02f64..1.0).prop_map(|(s, n)| s + AnyKernel::white(n))
}

fn matrix(n: usize, m: usize) -> impl Strategy<Value = Mat<f64>> {
    prop::collection::vec(-1.5f64..1.5, n * m)
        .prop_map(move |v| Mat::from_fn(n, m, |i, j| v[j * n + i]))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// The bound is never above the exact log-likelihood: F_sparse ≥ F_dense, whatever the
    /// kernel, inputs, inducing inputs (M from 1 to N + 2) and outputs.
    #[test]
    fn bound_is_never_above_the_exact_likelihood(
        (k, x, z, y) in (1usize..=3, 3usize..=9, 1usize..=11, 1usize..=3)
            .prop_flat_map(|(q, n, m, d)| (kernel(q), matrix(n, q), matrix(m, q), matrix(n, d)))
    ) {
        let dense = dense_value(&k, &x, &y, None);
        let sparse = sparse_value(&k, &x, &z, &y, None).unwrap();
        prop_assert!(sparse >= dense - 1e-9 * dense.abs().max(1.0), "sparse {sparse} < dense {dense} for {k:?}");
    }
}

/// The sparse posterior at Z = X is the exact one, also when K_uu is badly conditioned (13
/// close points in one dimension: forming K_uf K_fu would square its condition number, the
/// factored statistics keep it).
#[test]
fn posterior_at_the_training_inputs_is_exact_also_when_k_uu_is_ill_conditioned() {
    let k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::bias(0.1) + AnyKernel::white(0.01);
    let x = Mat::from_fn(13, 1, |i, _| (i as f64 * 0.37).sin() * 1.2);
    let y = outputs(13, 2);
    let dense = gplvm::GpPosterior::new(&k, x.as_ref(), None, y.as_ref()).unwrap();
    let sparse = gplvm::GpPosterior::new(&k, x.as_ref(), Some(x.as_ref()), y.as_ref()).unwrap();
    let at = Mat::from_fn(9, 1, |i, _| i as f64 * 0.3 - 1.3);
    let (md, vd) = dense.mean_and_variance(at.as_ref()).unwrap();
    let (ms, vs) = sparse.mean_and_variance(at.as_ref()).unwrap();
    for i in 0..9 {
        for j in 0..2 {
            assert!(
                (md[(i, j)] - ms[(i, j)]).abs() < 1e-6,
                "{} vs {}",
                md[(i, j)],
                ms[(i, j)]
            );
        }
        assert!(
            (vd[i] - vs[i]).abs() < 1e-6 * vd[i],
            "{} vs {}",
            vd[i],
            vs[i]
        );
    }
}

/// The term with an ill-conditioned K_uu (long length-scale, large signal variance, σ² ~ 1e-5:
/// the regime of fitted models) and smooth outputs; returns F and dF/dθ, dF/dZ, dF/dX.
fn ill_conditioned_eval(
    k: &AnyKernel,
    x: &Mat<f64>,
    z: &Mat<f64>,
    y: &Mat<f64>,
) -> (f64, f64, Vec<f64>, Mat<f64>, Mat<f64>) {
    let (n, q, m) = (x.nrows(), x.ncols(), z.nrows());
    let mut term = SparseTerm::new(n, m, y.ncols()).unwrap();
    let (mut dx, mut dz) = (Mat::zeros(n, q), Mat::zeros(m, q));
    let mut dtheta = vec![0.0; k.n_params()];
    let grads = TermGrads {
        dx: dx.as_mut(),
        dtheta: &mut dtheta,
        dy: None,
        dw: None,
        dz: Some(dz.as_mut()),
    };
    let e = term
        .evaluate(k, x.as_ref(), z.as_ref(), y.as_ref(), None, 1.0, grads)
        .unwrap();
    (e.value, e.jitter, dtheta, dz, dx)
}

fn ill_conditioned_setup(m: usize) -> (AnyKernel, Mat<f64>, Mat<f64>, Mat<f64>) {
    let (n, q, d) = (56, 3, 3);
    let x = inputs(n, q, 0.9);
    // Inducing inputs near training inputs, outputs smooth in X: the Nyström approximation
    // is nearly exact and the bound tight, as after a fit.
    let z = Mat::from_fn(m, q, |i, j| x[((i * 7 + 2) % n, j)] + 0.05 * (i + j) as f64);
    let y = Mat::from_fn(n, d, |i, j| {
        0.4 * x[(i, 0)] - 0.3 * x[(i, 1)] * (j as f64 - 1.0) + 0.1 * x[(i, 2)] * x[(i, 0)]
    });
    // ln v, ln ℓ, ln b, ln σ² of a fitted observation kernel (measured on a CGPDM).
    let k = AnyKernel::rbf(4.64f64.exp(), 2.98f64.exp())
        + AnyKernel::bias((-2.33f64).exp())
        + AnyKernel::white((-11.15f64).exp());
    (k, x, z, y)
}

/// A jitter sized from the mean of diag K_uu moves with the kernel's variance; the gradient
/// accounts for it (coinciding inducing inputs force the jitter).
#[test]
fn gradient_includes_the_jitter_s_dependence_on_k_uu() {
    let (k, x, z, y) = ill_conditioned_setup(8);
    let mut zd = Mat::from_fn(9, z.ncols(), |i, j| z[(i.min(7), j)]);
    zd[(8, 0)] = z[(7, 0)];
    let (_, jitter, g, _, _) = ill_conditioned_eval(&k, &x, &zd, &y);
    assert!(jitter > 0.0);
    let theta = k.params();
    let h = 1e-3;
    for i in 0..theta.len() {
        let at = |s: f64| {
            let mut t = theta.clone();
            t[i] += s;
            let mut kk = k.clone();
            kk.set_params(&t).unwrap();
            let (v, j, ..) = ill_conditioned_eval(&kk, &x, &zd, &y);
            // The same step of the schedule at every point.
            assert!((j / jitter - 1.0).abs() < 0.1 || i != 0, "{j} vs {jitter}");
            v
        };
        let fd = (-at(2.0 * h) + 8.0 * at(h) - 8.0 * at(-h) + at(-2.0 * h)) / (12.0 * h);
        let err = (fd - g[i]).abs() / (1.0 + g[i].abs());
        assert!(
            err < 2e-5,
            "dθ[{i}]: analytic {} vs FD {fd} ({err:.1e})",
            g[i]
        );
    }
}
