//! Kernel values against formulas evaluated independently, by hand.

use faer::{Mat, mat};
use gp_kernels::{AnyKernel, Kernel};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn rbf_isotropic_value() {
    let a = mat![[0.0, 0.0]];
    let b = mat![[1.0, 2.0]];
    let k = AnyKernel::rbf(2.0, 1.5)
        .cross(a.as_ref(), b.as_ref())
        .unwrap();
    // r² = 1 + 4 = 5; 2 exp(−5/(2·2.25)).
    assert!(close(k[(0, 0)], 2.0 * (-5.0f64 / 4.5).exp()));
}

#[test]
fn rbf_ard_value() {
    let a = mat![[0.5, -1.0, 2.0]];
    let b = mat![[1.5, 1.0, 2.5]];
    let k = AnyKernel::rbf_ard(0.7, &[2.0, 0.5, 1.0]).unwrap();
    let got = k.cross(a.as_ref(), b.as_ref()).unwrap()[(0, 0)];
    // (1/2)² + (2/0.5)² + (0.5/1)² = 0.25 + 16 + 0.25.
    assert!(close(got, 0.7 * (-0.5f64 * 16.5).exp()));
}

#[test]
fn matern_values() {
    let a = mat![[0.0, 0.0]];
    let b = mat![[3.0, 4.0]]; // r = 5
    let (var, ell) = (1.3, 2.0);
    let u3 = 3f64.sqrt() * 5.0 / ell;
    let want32 = var * (1.0 + u3) * (-u3).exp();
    let u5 = 5f64.sqrt() * 5.0 / ell;
    let want52 = var * (1.0 + u5 + 5.0 * 25.0 / (3.0 * ell * ell)) * (-u5).exp();
    let k32 = AnyKernel::matern32(var, ell)
        .cross(a.as_ref(), b.as_ref())
        .unwrap();
    let k52 = AnyKernel::matern52(var, ell)
        .cross(a.as_ref(), b.as_ref())
        .unwrap();
    assert!(close(k32[(0, 0)], want32));
    assert!(close(k52[(0, 0)], want52));
    // k(x, x) = σ² for both.
    let d = AnyKernel::matern52(var, ell).diag(b.as_ref()).unwrap();
    assert!(close(d[0], var));
}

#[test]
fn linear_values() {
    let a = mat![[1.0, 2.0], [0.5, -1.0]];
    let b = mat![[3.0, -1.0]];
    let iso = AnyKernel::linear(0.5)
        .cross(a.as_ref(), b.as_ref())
        .unwrap();
    assert!(close(iso[(0, 0)], 0.5 * (3.0 - 2.0)));
    assert!(close(iso[(1, 0)], 0.5 * (1.5 + 1.0)));
    let ard = AnyKernel::linear_ard(&[2.0, 3.0]).unwrap();
    let k = ard.cross(a.as_ref(), b.as_ref()).unwrap();
    assert!(close(k[(0, 0)], 2.0 * 3.0 + 3.0 * -2.0));
    let d = ard.diag(a.as_ref()).unwrap();
    assert!(close(d[1], 2.0 * 0.25 + 3.0 * 1.0));
}

#[test]
fn bias_and_white() {
    let x = mat![[1.0, 2.0], [3.0, 4.0], [1.0, 2.0]];
    let new = mat![[1.0, 2.5]];
    let b = AnyKernel::bias(0.3).gram(x.as_ref()).unwrap();
    assert!((0..3).all(|i| (0..3).all(|j| close(b[(i, j)], 0.3))));
    let w = AnyKernel::white(0.2);
    let g = w.gram(x.as_ref()).unwrap();
    // σ² I even though rows 0 and 2 are equal: the noise is per evaluation.
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                close(g[(i, j)], if i == j { 0.2 } else { 0.0 }),
                "({i}, {j})"
            );
        }
    }
    // Cross matrices carry no noise, not even between equal rows.
    assert_eq!(w.cross(x.as_ref(), new.as_ref()).unwrap()[(0, 0)], 0.0);
    let c = w.cross(x.as_ref(), x.as_ref()).unwrap();
    assert!((0..3).all(|i| (0..3).all(|j| c[(i, j)] == 0.0)));
    assert_eq!(w.diag(x.as_ref()).unwrap(), vec![0.2; 3]);
    // With repeated rows, RBF + white stays positive definite (a delta on input
    // values would make rows 0 and 2 of this Gram matrix identical).
    let k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::white(0.2);
    let kk = k.gram(x.as_ref()).unwrap();
    assert!(kk.llt(faer::Side::Lower).is_ok());
}

#[test]
fn combinators_match_their_definitions() {
    let x = Mat::from_fn(4, 3, |i, j| (i as f64 - 1.5) * 0.7 + j as f64 * 0.3);
    let r = AnyKernel::rbf(1.0, 0.8);
    let l = AnyKernel::linear(0.4);
    let kr = r.gram(x.as_ref()).unwrap();
    let kl = l.gram(x.as_ref()).unwrap();
    let sum = (r.clone() + l.clone()).gram(x.as_ref()).unwrap();
    let prod = (r.clone() * l.clone()).gram(x.as_ref()).unwrap();
    let scaled = AnyKernel::scale(2.5, r.clone()).gram(x.as_ref()).unwrap();
    for i in 0..4 {
        for j in 0..4 {
            assert!(close(sum[(i, j)], kr[(i, j)] + kl[(i, j)]));
            assert!(close(prod[(i, j)], kr[(i, j)] * kl[(i, j)]));
            assert!(close(scaled[(i, j)], 2.5 * kr[(i, j)]));
        }
    }
    // On columns [2, 0]: the same as the kernel on the sliced matrix.
    let sliced = Mat::from_fn(4, 2, |i, c| x[(i, [2, 0][c])]);
    let on =
        AnyKernel::on_columns(vec![2, 0], AnyKernel::rbf_ard(1.0, &[0.5, 2.0]).unwrap()).unwrap();
    let want = AnyKernel::rbf_ard(1.0, &[0.5, 2.0])
        .unwrap()
        .gram(sliced.as_ref())
        .unwrap();
    assert_eq!(on.gram(x.as_ref()).unwrap(), want);
}

#[test]
fn operators_flatten_and_keep_the_layout() {
    let k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(1.0) + AnyKernel::white(1.0);
    match &k {
        AnyKernel::Sum(s) => assert_eq!(s.terms().len(), 3),
        other => panic!("expected a sum, got {other:?}"),
    }
    let p = AnyKernel::bias(1.0) * (AnyKernel::rbf(1.0, 1.0) * AnyKernel::linear(1.0));
    match &p {
        AnyKernel::Product(s) => assert_eq!(s.terms().len(), 3),
        other => panic!("expected a product, got {other:?}"),
    }
}
