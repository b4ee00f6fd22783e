//! Helpers shared by the integration tests: independent reference formulas, test data and
//! the finite-difference check of a model's whole gradient.
#![allow(dead_code)] // each test file uses some of them

use faer::Mat;
use gpdm::Gpdm;

pub fn inverse_and_logdet(k: &Mat<f64>) -> (Mat<f64>, f64) {
    let n = k.nrows();
    let mut a = k.clone();
    let mut inv = Mat::<f64>::identity(n, n);
    let mut logdet = 0.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs()))
            .unwrap();
        for j in 0..n {
            let t = a[(c, j)];
            a[(c, j)] = a[(p, j)];
            a[(p, j)] = t;
            let t = inv[(c, j)];
            inv[(c, j)] = inv[(p, j)];
            inv[(p, j)] = t;
        }
        let piv = a[(c, c)];
        logdet += piv.abs().ln();
        for j in 0..n {
            a[(c, j)] /= piv;
            inv[(c, j)] /= piv;
        }
        for i in 0..n {
            if i != c {
                let f = a[(i, c)];
                for j in 0..n {
                    a[(i, j)] -= f * a[(c, j)];
                    inv[(i, j)] -= f * inv[(c, j)];
                }
            }
        }
    }
    (inv, logdet)
}

/// A smooth, slightly noisy N×D data set.
pub fn data(n: usize, d: usize) -> Mat<f64> {
    Mat::from_fn(n, d, |i, j| {
        let t = i as f64 * 0.45;
        (t * (1.0 + 0.25 * j as f64) + j as f64).sin() + 0.04 * ((i * 11 + j * 5) % 7) as f64
    })
}

/// The model moved off its start, so that every term of the gradient counts.
pub fn perturbed(mut m: Gpdm) -> Gpdm {
    let mut p = m.free_params();
    for (i, v) in p.iter_mut().enumerate() {
        *v += 0.04 * ((i * 7 % 5) as f64 - 2.0);
    }
    m.set_free_params(&p).unwrap();
    m
}

/// The whole analytic gradient of the objective against central differences (h = 1e-5).
pub fn fd_check(m: &Gpdm) {
    let mut obj = m.objective_fn().unwrap();
    let p = m.free_params();
    let mut g = vec![0.0; p.len()];
    obj.evaluate(&p, &mut g).unwrap();
    let mut s = vec![0.0; p.len()];
    let h = 1e-5;
    for k in 0..p.len() {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[k] += h;
        pm[k] -= h;
        let fd =
            (obj.evaluate(&pp, &mut s).unwrap() - obj.evaluate(&pm, &mut s).unwrap()) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 2e-5 * g[k].abs().max(1.0),
            "param {k} of {}: fd {fd} vs {}",
            p.len(),
            g[k]
        );
    }
}
