//! The Gaussian term against an independent direct formula and finite differences.

use faer::Mat;
use gplvm::{GaussianError, GaussianTerm, gaussian::LN_2PI};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

mod common;
use common::inverse_and_logdet;

fn random(rng: &mut StdRng, r: usize, c: usize) -> Mat<f64> {
    Mat::from_fn(r, c, |_, _| rng.random::<f64>() * 2.0 - 1.0)
}

fn spd(rng: &mut StdRng, n: usize) -> Mat<f64> {
    let a = random(rng, n, n);
    let mut k = &a * a.transpose();
    for i in 0..n {
        k[(i, i)] += 0.5;
    }
    k
}

fn direct_value(k: &Mat<f64>, y: &Mat<f64>, w: &[f64]) -> f64 {
    let (n, d) = (y.nrows(), y.ncols());
    let (kinv, logdet) = inverse_and_logdet(k);
    let mut quad = 0.0;
    for c in 0..d {
        for i in 0..n {
            for j in 0..n {
                quad += w[c] * w[c] * y[(i, c)] * kinv[(i, j)] * y[(j, c)];
            }
        }
    }
    let lw: f64 = w.iter().map(|v| v.ln()).sum();
    0.5 * d as f64 * logdet + 0.5 * quad - n as f64 * lw + 0.5 * (n * d) as f64 * LN_2PI
}

#[test]
fn value_matches_dense_inverse_and_determinant() {
    let mut rng = StdRng::seed_from_u64(1);
    let (n, d) = (7, 4);
    let k = spd(&mut rng, n);
    let y = random(&mut rng, n, d);
    let w = [0.5, 1.3, 2.0, 0.9];
    let mut term = GaussianTerm::new(n, d);
    let mut g = Mat::zeros(n, n);
    let mut gw = vec![0.0; d];
    let e = term
        .evaluate(k.as_ref(), y.as_ref(), Some(&w), g.as_mut(), Some(&mut gw))
        .unwrap();
    assert_eq!(e.jitter, 0.0);
    let direct = direct_value(&k, &y, &w);
    assert!(
        (e.value - direct).abs() < 1e-10 * direct.abs().max(1.0),
        "{} vs {direct}",
        e.value
    );
    // Without W: the same as W = 1.
    let e1 = term
        .evaluate(k.as_ref(), y.as_ref(), None, g.as_mut(), None)
        .unwrap();
    let direct1 = direct_value(&k, &y, &[1.0; 4]);
    assert!((e1.value - direct1).abs() < 1e-10 * direct1.abs().max(1.0));
    // The analytic dL/dK equals 1/2 (D K⁻¹ − K⁻¹ Y Yᵀ K⁻¹) from the dense inverse.
    let (kinv, _) = inverse_and_logdet(&k);
    let a = &kinv * &y;
    let expect = (&kinv * (d as f64) - &a * a.transpose()) * 0.5;
    for i in 0..n {
        for j in 0..n {
            assert!((g[(i, j)] - expect[(i, j)]).abs() < 1e-9, "dL/dK[{i},{j}]");
        }
    }
}

#[test]
fn gradients_match_central_differences() {
    let mut rng = StdRng::seed_from_u64(2);
    let (n, d) = (6, 3);
    let k = spd(&mut rng, n);
    let y = random(&mut rng, n, d);
    let w = vec![0.7, 1.1, 1.6];
    let mut term = GaussianTerm::new(n, d);
    let mut g = Mat::zeros(n, n);
    let mut gw = vec![0.0; d];
    term.evaluate(k.as_ref(), y.as_ref(), Some(&w), g.as_mut(), Some(&mut gw))
        .unwrap();
    let mut scratch = Mat::zeros(n, n);
    let mut f = |k: &Mat<f64>, w: &[f64]| {
        term.evaluate(k.as_ref(), y.as_ref(), Some(w), scratch.as_mut(), None)
            .unwrap()
            .value
    };
    let h = 1e-6;
    for i in 0..n {
        for j in 0..=i {
            let (mut kp, mut km) = (k.clone(), k.clone());
            kp[(i, j)] += h;
            km[(i, j)] -= h;
            if i != j {
                kp[(j, i)] += h;
                km[(j, i)] -= h;
            }
            let fd = (f(&kp, &w) - f(&km, &w)) / (2.0 * h);
            let an = if i == j {
                g[(i, i)]
            } else {
                g[(i, j)] + g[(j, i)]
            };
            assert!(
                (fd - an).abs() < 1e-6 * an.abs().max(1.0),
                "K[{i},{j}]: fd {fd} vs {an}"
            );
        }
    }
    for c in 0..d {
        let (mut wp, mut wm) = (w.clone(), w.clone());
        wp[c] += h;
        wm[c] -= h;
        let fd = (f(&k, &wp) - f(&k, &wm)) / (2.0 * h);
        assert!(
            (fd - gw[c]).abs() < 1e-6 * gw[c].abs().max(1.0),
            "w[{c}]: fd {fd} vs {}",
            gw[c]
        );
    }
}

#[test]
fn singular_matrix_gets_jitter_and_indefinite_one_an_error() {
    let n = 5;
    // Rank one: v vᵀ with v = (1..=5), positive semi-definite but singular.
    let k = Mat::from_fn(n, n, |i, j| ((i + 1) * (j + 1)) as f64);
    let y = Mat::from_fn(n, 2, |i, j| (i + j) as f64 * 0.1);
    let mut term = GaussianTerm::new(n, 2);
    let mut g = Mat::zeros(n, n);
    let e = term
        .evaluate(k.as_ref(), y.as_ref(), None, g.as_mut(), None)
        .unwrap();
    let mean_diag = (1..=5).map(|i| (i * i) as f64).sum::<f64>() / 5.0;
    assert!(
        e.jitter >= 1e-10 * mean_diag && e.jitter <= 1e-2 * mean_diag,
        "jitter {}",
        e.jitter
    );
    assert!(e.value.is_finite());
    assert_eq!(term.jitter(), e.jitter);

    let neg = Mat::from_fn(n, n, |i, j| if i == j { -1.0 } else { 0.0 });
    let err = term
        .evaluate(neg.as_ref(), y.as_ref(), None, g.as_mut(), None)
        .unwrap_err();
    assert!(
        matches!(err, GaussianError::NotPositiveDefinite { n: 5, .. }),
        "{err:?}"
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let n = 3;
    let k = Mat::<f64>::identity(n, n);
    let mut y = Mat::<f64>::zeros(n, 2);
    let mut term = GaussianTerm::new(n, 2);
    let mut g = Mat::zeros(n, n);
    y[(1, 1)] = f64::NAN;
    let e = term
        .evaluate(k.as_ref(), y.as_ref(), None, g.as_mut(), None)
        .unwrap_err();
    assert_eq!(
        e,
        GaussianError::NonFinite {
            what: "Y",
            row: 1,
            col: 1
        }
    );
    y[(1, 1)] = 0.0;
    let e = term
        .evaluate(k.as_ref(), y.as_ref(), Some(&[1.0, -2.0]), g.as_mut(), None)
        .unwrap_err();
    assert_eq!(
        e,
        GaussianError::NonPositiveScale {
            index: 1,
            value: -2.0
        }
    );
    let y3 = Mat::<f64>::zeros(n, 3);
    let e = term
        .evaluate(k.as_ref(), y3.as_ref(), None, g.as_mut(), None)
        .unwrap_err();
    assert!(matches!(e, GaussianError::Shape { what: "Y", .. }));
    let mut kn = k.clone();
    kn[(2, 0)] = f64::INFINITY;
    let e = term
        .evaluate(kn.as_ref(), y.as_ref(), None, g.as_mut(), None)
        .unwrap_err();
    assert_eq!(
        e,
        GaussianError::NonFinite {
            what: "K",
            row: 2,
            col: 0
        }
    );
    // A larger K: the bad entry is found where it is (past the first chunks of a column);
    // the upper triangle is not read, so a NaN there is no error.
    let m = 11;
    let mut big = Mat::<f64>::identity(m, m);
    big[(0, 9)] = f64::NAN;
    let mut t = GaussianTerm::new(m, 1);
    let (ym, mut gm) = (Mat::<f64>::zeros(m, 1), Mat::<f64>::zeros(m, m));
    assert!(
        t.evaluate(big.as_ref(), ym.as_ref(), None, gm.as_mut(), None)
            .is_ok()
    );
    big[(9, 2)] = f64::NEG_INFINITY;
    let e = t
        .evaluate(big.as_ref(), ym.as_ref(), None, gm.as_mut(), None)
        .unwrap_err();
    assert_eq!(
        e,
        GaussianError::NonFinite {
            what: "K",
            row: 9,
            col: 2
        }
    );
}

#[test]
fn solve_and_inverse_agree_with_k() {
    let mut rng = StdRng::seed_from_u64(3);
    let n = 6;
    let k = spd(&mut rng, n);
    let mut term = GaussianTerm::new(n, 1);
    assert_eq!(
        term.solve_in_place(Mat::zeros(n, 1).as_mut()),
        Err(GaussianError::NotFactored)
    );
    term.factor(k.as_ref()).unwrap();
    let b = random(&mut rng, n, 2);
    let mut z = b.clone();
    term.solve_in_place(z.as_mut()).unwrap();
    let r = &k * &z - &b;
    assert!(r.norm_max() < 1e-10);
    term.inverse().unwrap();
    let id = &k * term.kinv();
    assert!((id - Mat::<f64>::identity(n, n)).norm_max() < 1e-10);
    let (_, logdet) = inverse_and_logdet(&k);
    assert!((term.log_det() - logdet).abs() < 1e-10);
}

/// `evaluate_lower` reads only the lower triangle of K (the strict upper one is NaN here) and
/// gives the lower triangle of the full dL/dK of `evaluate`, the same value and dL/dw; the
/// full form is symmetric. N = 75 spans several of the mirroring tiles; the factor keeps a
/// zero upper triangle, as `chol` documents.
#[test]
fn lower_form_matches_the_full_form() {
    let mut rng = StdRng::seed_from_u64(5);
    let (n, d) = (75, 3);
    let k = spd(&mut rng, n);
    let k_low = Mat::from_fn(n, n, |i, j| if i >= j { k[(i, j)] } else { f64::NAN });
    let y = random(&mut rng, n, d);
    let w = [0.7, 1.1, 1.6];
    let mut term = GaussianTerm::new(n, d);
    let (mut g_full, mut g_low) = (Mat::zeros(n, n), Mat::zeros(n, n));
    let (mut w_full, mut w_low) = (vec![0.0; d], vec![0.0; d]);
    let e_full = term
        .evaluate(
            k.as_ref(),
            y.as_ref(),
            Some(&w),
            g_full.as_mut(),
            Some(&mut w_full),
        )
        .unwrap();
    let e_low = term
        .evaluate_lower(
            k_low.as_ref(),
            y.as_ref(),
            Some(&w),
            g_low.as_mut(),
            Some(&mut w_low),
        )
        .unwrap();
    assert_eq!(e_full.value.to_bits(), e_low.value.to_bits());
    assert_eq!(w_full, w_low);
    for j in 0..n {
        for i in 0..n {
            assert_eq!(
                g_full[(i, j)].to_bits(),
                g_full[(j, i)].to_bits(),
                "symmetric ({i}, {j})"
            );
            if i >= j {
                assert_eq!(
                    g_full[(i, j)].to_bits(),
                    g_low[(i, j)].to_bits(),
                    "lower ({i}, {j})"
                );
            } else {
                assert_eq!(term.chol()[(i, j)], 0.0, "factor upper ({i}, {j})");
            }
        }
    }
    // And the full form against the dense formula at this size.
    let (kinv, _) = inverse_and_logdet(&k);
    let yw = Mat::from_fn(n, d, |i, c| y[(i, c)] * w[c]);
    let a = &kinv * &yw;
    let expect = (&kinv * (d as f64) - &a * a.transpose()) * 0.5;
    assert!((&g_full - &expect).norm_max() < 1e-8 * expect.norm_max().max(1.0));
}

/// Two threads inside faer give the same value and dL/dK up to round-off.
#[cfg(feature = "parallel")]
#[test]
fn parallel_factorisation_agrees_with_the_sequential_one() {
    let mut rng = StdRng::seed_from_u64(9);
    let (n, d) = (300, 5);
    let k = spd(&mut rng, n);
    let y = random(&mut rng, n, d);
    let mut out = Vec::new();
    for par in [faer::Par::Seq, faer::Par::rayon(2)] {
        let mut term = GaussianTerm::new(n, d);
        term.set_parallelism(par);
        assert_eq!(term.parallelism(), par);
        let mut g = Mat::zeros(n, n);
        let e = term
            .evaluate(k.as_ref(), y.as_ref(), None, g.as_mut(), None)
            .unwrap();
        out.push((e.value, g));
    }
    let (a, b) = (&out[0], &out[1]);
    assert!((a.0 - b.0).abs() < 1e-9 * a.0.abs());
    let diff = (&a.1 - &b.1).norm_max();
    assert!(diff < 1e-9 * a.1.norm_max(), "dL/dK differs by {diff}");
}
