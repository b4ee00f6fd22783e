//! The GPLVM objective: direct formula, finite differences, fitting, prediction, inference, errors.

use faer::Mat;
use gp_kernels::{AnyKernel, Kernel};
use gp_optim::{Optimizer, ScgOptions};
use gplvm::gaussian::LN_2PI;
use gplvm::pca::pca_init;
use gplvm::{Gplvm, GplvmError, GplvmSettings, Hyperprior, Sparsity};

mod common;
use common::inverse_and_logdet;

fn data(n: usize, d: usize) -> Mat<f64> {
    Mat::from_fn(n, d, |i, j| {
        let t = i as f64 * 0.37;
        (t * (1.0 + 0.3 * j as f64)).sin() + 0.2 * (j as f64) + 0.05 * ((i * 13 + j * 7) % 5) as f64
    })
}

/// The model moved off the PCA start and W = 1, so that every term of the gradient counts.
fn perturbed(mut m: Gplvm) -> Gplvm {
    let mut p = m.free_params();
    for (i, v) in p.iter_mut().enumerate() {
        *v += 0.05 * ((i * 7 % 5) as f64 - 2.0);
    }
    m.set_free_params(&p).unwrap();
    m
}

fn fd_check(model: &Gplvm) {
    let mut obj = model.objective_fn().unwrap();
    let p = model.free_params();
    let mut g = vec![0.0; p.len()];
    obj.evaluate(&p, &mut g).unwrap();
    let mut scratch = vec![0.0; p.len()];
    let h = 1e-5;
    for k in 0..p.len() {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[k] += h;
        pm[k] -= h;
        let fd = (obj.evaluate(&pp, &mut scratch).unwrap()
            - obj.evaluate(&pm, &mut scratch).unwrap())
            / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-5 * g[k].abs().max(1.0),
            "param {k}: fd {fd} vs analytic {}",
            g[k]
        );
    }
}

#[test]
fn gradient_matches_finite_differences_with_and_without_w() {
    let y = data(12, 4);
    for learn_w in [false, true] {
        for hyperprior in [Hyperprior::Wang, Hyperprior::Flat] {
            let settings = GplvmSettings {
                learn_w,
                hyperprior,
                ..Default::default()
            };
            let m = Gplvm::new(y.as_ref(), 2, settings).unwrap();
            fd_check(&perturbed(m));
        }
    }
}

#[test]
fn gradient_respects_fixed_parameters() {
    let y = data(10, 3);
    let mut k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::bias(0.1) + AnyKernel::white(0.05);
    k.set_fixed(1, true).unwrap(); // length-scale fixed
    let m = Gplvm::new(
        y.as_ref(),
        2,
        GplvmSettings {
            kernel: Some(k.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.free_params().len(), 10 * 2 + 3);
    fd_check(&m);
    let mut m2 = m.clone();
    let mut p = m.free_params();
    for v in p.iter_mut().skip(20) {
        *v += 0.3;
    }
    m2.set_free_params(&p).unwrap();
    assert_eq!(
        m2.kernel().params()[1],
        k.params()[1],
        "fixed length-scale unchanged"
    );
}

#[test]
fn objective_matches_direct_formula() {
    let y = data(9, 3);
    let (var, ell, bias, noise) = (1.3, 0.8, 0.2, 0.07);
    let kernel = AnyKernel::rbf(var, ell) + AnyKernel::bias(bias) + AnyKernel::white(noise);
    let settings = GplvmSettings {
        kernel: Some(kernel),
        learn_w: true,
        hyperprior: Hyperprior::Wang,
        latent_prior_variance: 1.0,
        sparsity: Sparsity::Dense,
    };
    let mut m = Gplvm::new(y.as_ref(), 2, settings).unwrap();
    let mut p = m.free_params();
    let nq = 18;
    let w = [0.6, 1.4, 0.9];
    for (k, wk) in w.iter().enumerate() {
        p[nq + 4 + k] = f64::ln(*wk);
    }
    m.set_free_params(&p).unwrap();
    let x = m.latents();
    let (n, d) = (9usize, 3usize);
    // Data centred by hand.
    let yc = Mat::from_fn(n, d, |i, j| {
        y[(i, j)] - (0..n).map(|r| y[(r, j)]).sum::<f64>() / n as f64
    });
    let k = Mat::from_fn(n, n, |i, j| {
        let r2: f64 = (0..2).map(|c| (x[(i, c)] - x[(j, c)]).powi(2)).sum();
        var * (-0.5 * r2 / (ell * ell)).exp() + bias + if i == j { noise } else { 0.0 }
    });
    let (kinv, logdet) = inverse_and_logdet(&k);
    let mut quad = 0.0;
    for c in 0..d {
        for i in 0..n {
            for j in 0..n {
                quad += w[c] * w[c] * yc[(i, c)] * kinv[(i, j)] * yc[(j, c)];
            }
        }
    }
    let xsq: f64 = (0..n)
        .flat_map(|i| (0..2).map(move |c| (i, c)))
        .map(|(i, c)| x[(i, c)].powi(2))
        .sum();
    let lw: f64 = w.iter().map(|v| v.ln()).sum();
    // Wang's hyperprior: ln σ² − 2 ln ℓ + ln b − ln σ²_noise.
    let hyper = var.ln() - 2.0 * ell.ln() + bias.ln() - noise.ln();
    let direct = 0.5 * d as f64 * logdet + 0.5 * quad - n as f64 * lw
        + 0.5 * (n * d) as f64 * LN_2PI
        + 0.5 * xsq
        + 0.5 * (n * 2) as f64 * LN_2PI
        + hyper;
    let v = m.objective().unwrap();
    assert!(
        (v - direct).abs() < 1e-9 * direct.abs().max(1.0),
        "{v} vs {direct}"
    );
}

#[test]
fn pca_scores_have_unit_mean_variance_and_span_the_data() {
    let y = data(20, 5);
    let m = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    let x = pca_init(m.y_centered(), 2);
    let var: f64 = (0..20)
        .flat_map(|i| (0..2).map(move |c| (i, c)))
        .map(|(i, c)| x[(i, c)].powi(2))
        .sum::<f64>()
        / 40.0;
    assert!((var - 1.0).abs() < 1e-12);
    // Column 0 carries at least as much variance as column 1, and they are orthogonal.
    let c0: f64 = (0..20).map(|i| x[(i, 0)].powi(2)).sum();
    let c1: f64 = (0..20).map(|i| x[(i, 1)].powi(2)).sum();
    let dot: f64 = (0..20).map(|i| x[(i, 0)] * x[(i, 1)]).sum();
    assert!(c0 >= c1 && dot.abs() < 1e-9);
}

#[test]
fn fitting_lowers_the_objective_and_predicts_training_data() {
    let y = data(25, 4);
    let mut m = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    let before = m.objective().unwrap();
    let mut calls = 0;
    let mut observer = |_: &gp_optim::Progress<'_>| {
        calls += 1;
        gp_optim::Control::Continue
    };
    let report = m
        .fit_observed(
            &Optimizer::Scg(ScgOptions {
                max_iterations: 40,
                ..Default::default()
            }),
            &mut observer,
        )
        .unwrap();
    assert!(calls > 0 && report.iterations <= 40);
    let after = m.objective().unwrap();
    assert!(after < before - 1.0, "{before} -> {after}");
    assert_eq!(after, report.value);
    let pred = m.predict(m.latents()).unwrap();
    let mut err = 0.0;
    for i in 0..25 {
        for j in 0..4 {
            err += (pred.mean[(i, j)] - y[(i, j)]).powi(2);
        }
    }
    assert!(
        (err / 100.0).sqrt() < 0.1,
        "training RMSE {}",
        (err / 100.0).sqrt()
    );
    // Variances are positive and grow far from the data.
    let far = Mat::from_fn(1, 2, |_, _| 50.0);
    let pf = m.predict(far.as_ref()).unwrap();
    assert!(pf.variance[(0, 0)] > pred.variance[(0, 0)] && pred.variance[(0, 0)] > 0.0);
    // Far away the mean reverts to the data mean (plus the bias part, which is small).
    let col0_mean = (0..25).map(|i| y[(i, 0)]).sum::<f64>() / 25.0;
    assert!((pf.mean[(0, 0)] - col0_mean).abs() < 0.5);
}

#[test]
fn inferred_latents_reproduce_their_observations() {
    let y = data(25, 4);
    let mut m = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    m.fit(&Optimizer::Scg(ScgOptions {
        max_iterations: 40,
        ..Default::default()
    }))
    .unwrap();
    assert_infers_a_new_observation(&m, &y);
}

/// A new observation halfway between training observations 3 and 4: its inferred latent
/// reproduces it at least twice as well as the nearest training observation does.
fn assert_infers_a_new_observation(m: &Gplvm, y: &Mat<f64>) {
    let d = y.ncols();
    let ynew = Mat::from_fn(1, d, |_, j| 0.5 * (y[(3, j)] + y[(4, j)]));
    let inf = m
        .infer_latents(ynew.as_ref(), &Optimizer::default())
        .unwrap();
    let pred = m.predict(inf.x.as_ref()).unwrap();
    let err: f64 = (0..d)
        .map(|j| (pred.mean[(0, j)] - ynew[(0, j)]).powi(2))
        .sum::<f64>()
        .sqrt();
    let err_start: f64 = (0..d)
        .map(|j| (y[(3, j)] - ynew[(0, j)]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        err < 0.5 * err_start,
        "reconstruction {err} vs nearest training point {err_start}"
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut y = data(6, 3);
    assert_eq!(
        Gplvm::new(y.as_ref(), 0, GplvmSettings::default()).unwrap_err(),
        GplvmError::LatentDim { q: 0, d: 3 }
    );
    assert_eq!(
        Gplvm::new(y.as_ref(), 4, GplvmSettings::default()).unwrap_err(),
        GplvmError::LatentDim { q: 4, d: 3 }
    );
    y[(2, 1)] = f64::NAN;
    assert_eq!(
        Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap_err(),
        GplvmError::NonFiniteData {
            what: "Y",
            row: 2,
            col: 1
        }
    );
    let y = data(6, 3);
    let m = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    assert!(matches!(
        m.clone().set_free_params(&[0.0; 3]),
        Err(GplvmError::Shape { .. })
    ));
    let bad = Mat::from_fn(1, 2, |_, _| f64::INFINITY);
    assert!(matches!(
        m.predict(bad.as_ref()),
        Err(GplvmError::NonFiniteData { .. })
    ));
}

/// The sparse GPLVM (observation term with inducing inputs Z, learned): the whole gradient,
/// Z included, against central differences, with and without W.
#[test]
fn sparse_gradient_matches_finite_differences() {
    let y = data(14, 4);
    for learn_w in [false, true] {
        let settings = GplvmSettings {
            learn_w,
            sparsity: Sparsity::Inducing(5),
            ..Default::default()
        };
        let m = Gplvm::new(y.as_ref(), 2, settings).unwrap();
        assert_eq!(m.sparsity(), Sparsity::Inducing(5));
        // X, Z, the free kernel parameters (the RBF variance is fixed when W is learned), ln w.
        assert_eq!(
            m.free_params().len(),
            14 * 2 + 5 * 2 + if learn_w { 3 + 4 } else { 4 }
        );
        fd_check(&perturbed(m));
    }
}

/// With Z = X the sparse GPLVM's objective is the dense one.
#[test]
fn sparse_objective_at_the_latents_equals_the_dense_one() {
    let y = data(15, 3);
    let dense = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    let mut sparse = dense.clone();
    sparse
        .set_inducing(Some(dense.latents().to_owned()))
        .unwrap();
    let (a, b) = (dense.objective().unwrap(), sparse.objective().unwrap());
    assert!((a - b).abs() < 1e-8 * a.abs(), "dense {a} vs sparse {b}");
    // Prediction at the training latents agrees too.
    let (pd, ps) = (
        dense.predict(dense.latents()).unwrap(),
        sparse.predict(dense.latents()).unwrap(),
    );
    for i in 0..15 {
        for j in 0..3 {
            assert!((pd.mean[(i, j)] - ps.mean[(i, j)]).abs() < 1e-6);
            assert!((pd.variance[(i, j)] - ps.variance[(i, j)]).abs() < 1e-6);
        }
    }
}

/// A sparse GPLVM with a third of the points as inducing inputs fits, predicts its training
/// data and infers latents for new observations.
#[test]
fn sparse_model_fits_predicts_and_infers() {
    let y = data(40, 4);
    let settings = GplvmSettings {
        sparsity: Sparsity::Inducing(12),
        ..Default::default()
    };
    let mut m = Gplvm::new(y.as_ref(), 2, settings).unwrap();
    let z0 = m.inducing().unwrap().to_owned();
    let before = m.objective().unwrap();
    let opt = Optimizer::Scg(ScgOptions {
        max_iterations: 60,
        ..Default::default()
    });
    m.fit(&opt).unwrap();
    assert!(m.objective().unwrap() < before - 1.0);
    assert!(m.inducing().unwrap() != z0.as_ref(), "Z is learned");
    let pred = m.predict(m.latents()).unwrap();
    let rmse = ((0..40)
        .flat_map(|i| (0..4).map(move |j| (i, j)))
        .map(|(i, j)| (pred.mean[(i, j)] - y[(i, j)]).powi(2))
        .sum::<f64>()
        / 160.0)
        .sqrt();
    assert!(rmse < 0.1, "training RMSE {rmse}");
    assert_infers_a_new_observation(&m, &y);
}

#[test]
fn bad_inducing_settings_are_typed_errors() {
    let y = data(8, 3);
    for m in [0, 9] {
        let settings = GplvmSettings {
            sparsity: Sparsity::Inducing(m),
            ..Default::default()
        };
        assert!(matches!(
            Gplvm::new(y.as_ref(), 2, settings),
            Err(GplvmError::InvalidSetting {
                name: "inducing",
                ..
            })
        ));
    }
    let mut model = Gplvm::new(y.as_ref(), 2, GplvmSettings::default()).unwrap();
    // Wrong width, non-finite, and a kernel with no white part.
    assert!(model.set_inducing(Some(Mat::zeros(3, 1))).is_err());
    let nan = Mat::from_fn(2, 2, |i, _| if i == 1 { f64::NAN } else { 0.0 });
    assert!(matches!(
        model.set_inducing(Some(nan)),
        Err(GplvmError::NonFiniteData { row: 1, .. })
    ));
    let no_noise = GplvmSettings {
        kernel: Some(AnyKernel::rbf(1.0, 1.0)),
        sparsity: Sparsity::Inducing(3),
        ..Default::default()
    };
    assert!(matches!(
        Gplvm::new(y.as_ref(), 2, no_noise),
        Err(GplvmError::InvalidSetting {
            name: "inducing",
            ..
        })
    ));
    assert_eq!(model.sparsity(), Sparsity::Dense);
}
