//! The stationary kernels' pair loops work on blocks of columns and on column-major copies;
//! these tests use sizes that span several blocks (N = 37, not a multiple of the block) and
//! strided views, and compare with entry-by-entry formulas and finite differences.

use faer::{Mat, MatRef};
use gp_kernels::testing::{Tolerance, check_cross_gradients, check_gram_gradients};
use gp_kernels::{AnyKernel, Kernel};

const N: usize = 37;
const M: usize = 21;
const D: usize = 3;

fn inputs(n: usize, seed: f64) -> Mat<f64> {
    Mat::from_fn(n, D, |i, j| {
        ((i as f64 + 1.3) * (j as f64 + 0.7) * seed).sin() * 1.5
    })
}

/// A non-symmetric dL/dK.
fn weights(n: usize, m: usize) -> Mat<f64> {
    Mat::from_fn(n, m, |i, j| {
        ((i * 7 + j * 3) as f64 * 0.37).cos() + 0.1 * i as f64
    })
}

/// Reference RBF value σ² exp(−½ Σ_d (a_d − b_d)²/ℓ_d²) and its derivatives, computed per pair:
/// (k, ∂k/∂ln ℓ_d = k t_d²/ℓ_d², ∂k/∂a_d = −k t_d/ℓ_d²) with t = a − b.
fn rbf_pair(var: f64, ell: &[f64], a: &[f64], b: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let l = |d: usize| if ell.len() == 1 { ell[0] } else { ell[d] };
    let s2: f64 = (0..D).map(|d| ((a[d] - b[d]) / l(d)).powi(2)).sum();
    let k = var * (-0.5 * s2).exp();
    let dl = (0..D).map(|d| k * ((a[d] - b[d]) / l(d)).powi(2)).collect();
    let da = (0..D).map(|d| -k * (a[d] - b[d]) / (l(d) * l(d))).collect();
    (k, dl, da)
}

fn row(x: MatRef<'_, f64>, i: usize) -> Vec<f64> {
    (0..x.ncols()).map(|d| x[(i, d)]).collect()
}

/// dL/dθ and dL/dX of L = Σ_ij G_ij k(x_i, x_j), summed over every (i, j) independently.
fn rbf_gram_reference(
    var: f64,
    ell: &[f64],
    x: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
) -> (Vec<f64>, Mat<f64>) {
    let n = x.nrows();
    let mut dtheta = vec![0.0; 1 + ell.len()];
    let mut dx = Mat::zeros(n, D);
    for j in 0..n {
        for i in 0..n {
            let (k, dl, da) = rbf_pair(var, ell, &row(x, i), &row(x, j));
            let w = g[(i, j)];
            dtheta[0] += w * k;
            for d in 0..D {
                if ell.len() == 1 {
                    dtheta[1] += w * dl[d];
                } else {
                    dtheta[1 + d] += w * dl[d];
                }
                // k depends on x_i as first argument and on x_j as second (∂k/∂b = −∂k/∂a).
                dx[(i, d)] += w * da[d];
                dx[(j, d)] -= w * da[d];
            }
        }
    }
    (dtheta, dx)
}

fn assert_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!(
            (a - b).abs() <= tol * (1.0 + b.abs()),
            "{what}[{i}]: got {a}, want {b}"
        );
    }
}

/// The entries of `m`, column by column.
fn flat(m: MatRef<'_, f64>) -> Vec<f64> {
    (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)]))
        .collect()
}

fn rbf_cases() -> Vec<(AnyKernel, f64, Vec<f64>)> {
    vec![
        (AnyKernel::rbf(1.3, 0.9), 1.3, vec![0.9]),
        (
            AnyKernel::rbf_ard(0.8, &[0.7, 1.4, 0.5]).unwrap(),
            0.8,
            vec![0.7, 1.4, 0.5],
        ),
    ]
}

#[test]
fn gram_and_cross_match_the_pairwise_formula_across_blocks() {
    let x = inputs(N, 0.9);
    let b = inputs(M, 1.7);
    for (k, var, ell) in rbf_cases() {
        let kk = k.gram(x.as_ref()).unwrap();
        let kc = k.cross(x.as_ref(), b.as_ref()).unwrap();
        for j in 0..N {
            for i in 0..N {
                let want = rbf_pair(var, &ell, &row(x.as_ref(), i), &row(x.as_ref(), j)).0;
                assert!((kk[(i, j)] - want).abs() < 1e-14, "gram ({i}, {j})");
            }
        }
        for j in 0..M {
            for i in 0..N {
                let want = rbf_pair(var, &ell, &row(x.as_ref(), i), &row(b.as_ref(), j)).0;
                assert!((kc[(i, j)] - want).abs() < 1e-14, "cross ({i}, {j})");
            }
        }
        // Output through a transposed (row-stride ≠ 1) view: the same matrix.
        let mut t = Mat::<f64>::zeros(N, N);
        k.gram_into(x.as_ref(), t.as_mut().transpose_mut()).unwrap();
        assert_eq!(flat(t.transpose()), flat(kk.as_ref()));
        let mut tc = Mat::<f64>::zeros(M, N);
        k.cross_into(x.as_ref(), b.as_ref(), tc.as_mut().transpose_mut())
            .unwrap();
        assert_eq!(flat(tc.transpose()), flat(kc.as_ref()));
    }
}

#[test]
fn gram_backprop_matches_the_pairwise_formula_across_blocks() {
    let x = inputs(N, 0.9);
    let g = weights(N, N);
    // The same G as a strided view (transpose of its transpose held column-major).
    let gt = g.transpose().to_owned();
    for (k, var, ell) in rbf_cases() {
        let (want_t, want_x) = rbf_gram_reference(var, &ell, x.as_ref(), g.as_ref());
        // dL/dθ is with respect to ln σ² and ln ℓ: the reference gives ∂/∂ln directly.
        let mut dtheta = vec![0.0; k.n_params()];
        let mut dx = Mat::zeros(N, D);
        k.backprop_gram(x.as_ref(), g.as_ref(), &mut dtheta, dx.as_mut())
            .unwrap();
        assert_close("dtheta", &dtheta, &want_t, 1e-12);
        assert_close("dx", &flat(dx.as_ref()), &flat(want_x.as_ref()), 1e-12);

        let mut dtheta2 = vec![0.0; k.n_params()];
        let mut dx2 = Mat::zeros(D, N);
        k.backprop_gram(
            x.as_ref(),
            gt.transpose(),
            &mut dtheta2,
            dx2.as_mut().transpose_mut(),
        )
        .unwrap();
        assert_close("dtheta (strided G)", &dtheta2, &dtheta, 1e-14);
        assert_close(
            "dx (strided dX)",
            &flat(dx2.transpose()),
            &flat(dx.as_ref()),
            1e-14,
        );
    }
}

#[test]
fn cross_backprop_matches_the_pairwise_formula_across_blocks() {
    let a = inputs(N, 0.9);
    let b = inputs(M, 1.7);
    let g = weights(N, M);
    for (k, var, ell) in rbf_cases() {
        let mut want_t = vec![0.0; k.n_params()];
        let mut want_a = Mat::<f64>::zeros(N, D);
        for j in 0..M {
            for i in 0..N {
                let (kv, dl, da) = rbf_pair(var, &ell, &row(a.as_ref(), i), &row(b.as_ref(), j));
                let w = g[(i, j)];
                want_t[0] += w * kv;
                for d in 0..D {
                    want_t[if ell.len() == 1 { 1 } else { 1 + d }] += w * dl[d];
                    want_a[(i, d)] += w * da[d];
                }
            }
        }
        let mut dtheta = vec![0.0; k.n_params()];
        let mut da = Mat::zeros(N, D);
        k.backprop_cross(a.as_ref(), b.as_ref(), g.as_ref(), &mut dtheta, da.as_mut())
            .unwrap();
        assert_close("dtheta", &dtheta, &want_t, 1e-12);
        assert_close("da", &flat(da.as_ref()), &flat(want_a.as_ref()), 1e-12);
    }
}

#[test]
fn stationary_gradients_match_central_differences_across_blocks() {
    let x = inputs(N, 0.9);
    let b = inputs(M, 1.7);
    let g = weights(N, N);
    let gc = weights(N, M);
    let kernels = [
        AnyKernel::rbf(1.2, 0.9),
        AnyKernel::matern32(1.1, 0.8),
        AnyKernel::matern52(0.9, 1.2),
        AnyKernel::rbf_ard(0.9, &[1.2, 0.6, 2.0]).unwrap(),
        AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(0.3) + AnyKernel::white(0.05),
    ];
    for k in &kernels {
        let tol = Tolerance::default();
        check_gram_gradients(k, x.as_ref(), g.as_ref(), &tol)
            .unwrap_or_else(|e| panic!("{k:?}: {e}"));
        check_cross_gradients(k, x.as_ref(), b.as_ref(), gc.as_ref(), &tol)
            .unwrap_or_else(|e| panic!("{k:?}: {e}"));
    }
}

#[test]
fn gram_into_overwrites_whatever_the_output_held() {
    let x = inputs(N, 0.9);
    // (kernel, white-noise variance: in the Gram matrix, not in a cross matrix)
    let kernels = [
        (AnyKernel::rbf(1.2, 0.9), 0.0),
        (AnyKernel::matern32(1.1, 0.8), 0.0),
        (
            AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(0.3) + AnyKernel::white(0.05),
            0.05,
        ),
        (
            AnyKernel::scale(2.0, AnyKernel::rbf(1.0, 0.7) + AnyKernel::bias(0.5)),
            0.0,
        ),
        (AnyKernel::linear(0.4) + AnyKernel::matern52(1.0, 1.3), 0.0),
        (AnyKernel::rbf(1.0, 1.1) * AnyKernel::linear(0.5), 0.0),
    ];
    for (k, white) in &kernels {
        // The reference: every entry from the cross matrix k(X, X) (plus the white noise).
        let mut want = k.cross(x.as_ref(), x.as_ref()).unwrap();
        for i in 0..N {
            want[(i, i)] += white;
        }
        for fill in [f64::NAN, 7.0] {
            let mut out = Mat::from_fn(N, N, |_, _| fill);
            k.gram_into(x.as_ref(), out.as_mut()).unwrap();
            assert_close(
                &format!("{k:?} over {fill}"),
                &flat(out.as_ref()),
                &flat(want.as_ref()),
                1e-14,
            );
            let mut t = Mat::from_fn(N, N, |_, _| fill);
            k.gram_into(x.as_ref(), t.as_mut().transpose_mut()).unwrap();
            assert_eq!(flat(t.transpose()), flat(out.as_ref()));
        }
    }
}

#[test]
fn tiny_and_empty_inputs_work() {
    let k = AnyKernel::rbf(1.5, 0.8) + AnyKernel::linear(0.3) + AnyKernel::white(0.1);
    for (n, d) in [(0, 2), (1, 2), (2, 0), (17, 1)] {
        let x = Mat::from_fn(n, d, |i, j| (i + 2 * j) as f64 * 0.3);
        let kk = k.gram(x.as_ref()).unwrap();
        assert_eq!((kk.nrows(), kk.ncols()), (n, n));
        for i in 0..n {
            // k(x, x) = σ² + v|x|² + σ²_n on the diagonal.
            let sq: f64 = (0..d).map(|c| x[(i, c)] * x[(i, c)]).sum();
            assert!((kk[(i, i)] - (1.5 + 0.3 * sq + 0.1)).abs() < 1e-13);
        }
        let g = Mat::from_fn(n, n, |i, j| 1.0 + (i * j) as f64 * 0.01);
        let mut dtheta = vec![0.0; k.n_params()];
        let mut dx = Mat::zeros(n, d);
        k.backprop_gram(x.as_ref(), g.as_ref(), &mut dtheta, dx.as_mut())
            .unwrap();
        // dL/d ln σ² = <G, K_rbf> = Σ_ij g_ij σ² f_ij; dL/d ln σ²_n = σ²_n tr G.
        let rbf = AnyKernel::rbf(1.5, 0.8).gram(x.as_ref()).unwrap();
        let want0: f64 = flat(g.as_ref())
            .iter()
            .zip(flat(rbf.as_ref()))
            .map(|(g, k)| g * k)
            .sum();
        let tr: f64 = (0..n).map(|i| g[(i, i)]).sum();
        assert!(
            (dtheta[0] - want0).abs() < 1e-12 * (1.0 + want0.abs()),
            "n={n} d={d}"
        );
        assert!(
            (dtheta[3] - 0.1 * tr).abs() < 1e-12 * (1.0 + tr),
            "n={n} d={d}"
        );
        if n > 0 && d > 0 {
            check_gram_gradients(&k, x.as_ref(), g.as_ref(), &Tolerance::default())
                .unwrap_or_else(|e| panic!("n={n} d={d}: {e}"));
        }
    }
}

/// The lower-triangle forms across blocks: the Gram's lower triangle against the pairwise
/// formula (the NaN-filled strict upper triangle stays untouched), and the back-propagation
/// of a symmetric G given by its lower triangle (strict upper NaN) against the pairwise
/// reference of the full symmetric G. Also for the GPDM's dynamics kernel
/// RBF + linear + white against its own full forms.
#[test]
fn lower_triangle_forms_match_the_full_ones_across_blocks() {
    let x = inputs(N, 0.9);
    let g = weights(N, N);
    let sym = Mat::from_fn(N, N, |i, j| g[(i.max(j), i.min(j))]);
    let low = Mat::from_fn(N, N, |i, j| if i >= j { sym[(i, j)] } else { f64::NAN });
    for (k, var, ell) in rbf_cases() {
        let mut kl = Mat::from_fn(N, N, |_, _| f64::NAN);
        k.gram_lower_into(x.as_ref(), kl.as_mut()).unwrap();
        for j in 0..N {
            for i in 0..N {
                if i >= j {
                    let want = rbf_pair(var, &ell, &row(x.as_ref(), i), &row(x.as_ref(), j)).0;
                    assert!((kl[(i, j)] - want).abs() < 1e-14, "gram lower ({i}, {j})");
                } else {
                    assert!(kl[(i, j)].is_nan(), "upper ({i}, {j}) was written");
                }
            }
        }
        let (want_t, want_x) = rbf_gram_reference(var, &ell, x.as_ref(), sym.as_ref());
        let mut dtheta = vec![0.0; k.n_params()];
        let mut dx = Mat::zeros(N, D);
        k.backprop_gram_lower(x.as_ref(), low.as_ref(), &mut dtheta, dx.as_mut())
            .unwrap();
        assert_close("dtheta (lower)", &dtheta, &want_t, 1e-12);
        assert_close(
            "dx (lower)",
            &flat(dx.as_ref()),
            &flat(want_x.as_ref()),
            1e-12,
        );
    }
    let k = AnyKernel::rbf(1.1, 0.8) + AnyKernel::linear(0.6) + AnyKernel::white(0.01);
    let full = k.gram(x.as_ref()).unwrap();
    let mut kl = Mat::from_fn(N, N, |_, _| f64::NAN);
    k.gram_lower_into(x.as_ref(), kl.as_mut()).unwrap();
    for j in 0..N {
        for i in j..N {
            assert!(
                (kl[(i, j)] - full[(i, j)]).abs() < 1e-14,
                "sum gram lower ({i}, {j})"
            );
        }
    }
    let (mut t_full, mut t_low) = (vec![0.0; k.n_params()], vec![0.0; k.n_params()]);
    let (mut x_full, mut x_low) = (Mat::zeros(N, D), Mat::zeros(N, D));
    k.backprop_gram(x.as_ref(), sym.as_ref(), &mut t_full, x_full.as_mut())
        .unwrap();
    k.backprop_gram_lower(x.as_ref(), low.as_ref(), &mut t_low, x_low.as_mut())
        .unwrap();
    assert_close("sum dtheta (lower)", &t_low, &t_full, 1e-12);
    assert_close(
        "sum dx (lower)",
        &flat(x_low.as_ref()),
        &flat(x_full.as_ref()),
        1e-12,
    );
}
