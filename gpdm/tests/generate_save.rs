//! Generation (mean and stochastic roll-outs, Y from latents) against independent dense
//! formulas and sampling statistics; saving and loading; bad saved models.

#![allow(clippy::needless_range_loop)] // index arithmetic mirrors the formulas

use faer::Mat;
use gp_kernels::Kernel;
use gp_optim::{Optimizer, ScgOptions};
use gpdm::save::{FORMAT_VERSION, SavedGpdm};
use gpdm::synthetic::ClosedCurve;
use gpdm::{Gpdm, GpdmError, GpdmSettings, Sequences};
use rand::SeedableRng;
use rand::rngs::StdRng;

mod common;
use common::inverse_and_logdet;

/// A small fitted order-2 GPDM with learned W on two sequences of the closed curve.
fn fitted(learn_w: bool) -> Gpdm {
    let curve = ClosedCurve::new(8, 20.0, 3);
    let y = curve.noisy(36, 0.05, 4);
    let settings = GpdmSettings {
        learn_w,
        ..Default::default()
    };
    let seqs = Sequences::new(vec![20, 16], 36, 2).unwrap();
    let mut m = Gpdm::new(y.as_ref(), 2, seqs, settings).unwrap();
    let opt = Optimizer::Scg(ScgOptions {
        max_iterations: 40,
        ..Default::default()
    });
    m.fit(&opt).unwrap();
    m
}

/// The dynamics pairs of the model built by hand: inputs [x_{t-1}, x_{t-2}], outputs x_t,
/// never across the sequence boundary.
fn pairs(m: &Gpdm) -> (Mat<f64>, Mat<f64>) {
    let (x, q) = (m.latents(), m.q());
    let mut rows = Vec::new();
    for r in 0..m.sequences().count() {
        let range = m.sequences().range(r).unwrap();
        rows.extend(range.start + 2..range.end);
    }
    let z = Mat::from_fn(rows.len(), 2 * q, |a, c| {
        let t = rows[a];
        if c < q {
            x[(t - 1, c)]
        } else {
            x[(t - 2, c - q)]
        }
    });
    let out = Mat::from_fn(rows.len(), q, |a, c| x[(rows[a], c)]);
    (z, out)
}

/// μ(z) = k(z, Z) K⁻¹ X_out and s(z) = k(z, z) − k(z, Z) K⁻¹ k(Z, z), densely.
fn dense_next(m: &Gpdm, zs: &Mat<f64>) -> (Vec<f64>, f64) {
    let (z, out) = pairs(m);
    let k = m.dynamics_kernel();
    let kinv = inverse_and_logdet(&k.gram(z.as_ref()).unwrap()).0;
    let ks = k.cross(zs.as_ref(), z.as_ref()).unwrap();
    let kss = k.diag(zs.as_ref()).unwrap()[0];
    let w = &ks * &kinv;
    let mean = (0..m.q())
        .map(|c| (0..z.nrows()).map(|i| w[(0, i)] * out[(i, c)]).sum())
        .collect();
    let s = kss - (0..z.nrows()).map(|i| w[(0, i)] * ks[(0, i)]).sum::<f64>();
    (mean, s)
}

#[test]
fn mean_rollout_follows_the_dense_predictive_mean() {
    let m = fitted(false);
    let roll = m.rollout_mean(None, m.order() + 6).unwrap();
    let init = m.initial_states(0).unwrap();
    for i in 0..2 {
        for c in 0..2 {
            assert_eq!(roll.x[(i, c)], init[(i, c)]);
        }
    }
    for t in 2..8 {
        let zs = Mat::from_fn(1, 4, |_, c| {
            if c < 2 {
                roll.x[(t - 1, c)]
            } else {
                roll.x[(t - 2, c - 2)]
            }
        });
        let (mean, s) = dense_next(&m, &zs);
        for c in 0..2 {
            assert!(
                (roll.x[(t, c)] - mean[c]).abs() < 1e-8 * (1.0 + mean[c].abs()),
                "step {t}: {} vs dense {}",
                roll.x[(t, c)],
                mean[c]
            );
        }
        assert!(
            (roll.variance[t - 2] - s).abs() < 1e-8 * (1.0 + s),
            "variance at step {t}"
        );
    }
    assert_eq!(roll.generated().nrows(), 6);
}

#[test]
fn stochastic_rollouts_are_reproducible_and_sample_the_predictive_gaussian() {
    let m = fitted(false);
    let init = m.initial_states(1).unwrap();
    let a = m
        .rollout_stochastic(
            Some(init.as_ref()),
            m.order() + 25,
            &mut StdRng::seed_from_u64(5),
        )
        .unwrap();
    let b = m
        .rollout_stochastic(
            Some(init.as_ref()),
            m.order() + 25,
            &mut StdRng::seed_from_u64(5),
        )
        .unwrap();
    let c = m
        .rollout_stochastic(
            Some(init.as_ref()),
            m.order() + 25,
            &mut StdRng::seed_from_u64(6),
        )
        .unwrap();
    assert_eq!(a, b, "same seed, same roll-out");
    assert_ne!(a.x, c.x, "another seed, another roll-out");
    // Each reported variance is the predictive variance at the sampled path's own input.
    let pred = m.dynamics_predictor().unwrap();
    let mut mean = vec![0.0; 2];
    for t in 2..27 {
        let zs = Mat::from_fn(1, 4, |_, c| {
            if c < 2 {
                a.x[(t - 1, c)]
            } else {
                a.x[(t - 2, c - 2)]
            }
        });
        let s = pred.next(zs.as_ref(), &mut mean).unwrap();
        assert_eq!(s, a.variance[t - 2]);
    }

    // One step from a fixed input off the training inputs (where s is clearly above the
    // noise floor), many draws: sample mean and variance against the dense predictive
    // mean μ and variance s (pooled over the q = 2 coordinates).
    let init = Mat::from_fn(2, 2, |i, c| init[(i, c)] + 0.3 * (1.0 + c as f64));
    let zs = Mat::from_fn(1, 4, |_, c| {
        if c < 2 {
            init[(1, c)]
        } else {
            init[(0, c - 2)]
        }
    });
    let (mu, s) = dense_next(&m, &zs);
    eprintln!("one-step predictive variance s = {s}, mean {mu:?}");
    assert!(s > 1e-6, "s = {s}");
    let draws = 4000;
    let mut rng = StdRng::seed_from_u64(17);
    let mut sum = [0.0; 2];
    let mut sq = [0.0; 2];
    for _ in 0..draws {
        let r = m
            .rollout_stochastic(Some(init.as_ref()), m.order() + 1, &mut rng)
            .unwrap();
        for c in 0..2 {
            let e = r.x[(2, c)] - mu[c];
            sum[c] += e;
            sq[c] += e * e;
        }
    }
    let nd = draws as f64;
    for c in 0..2 {
        // The sample mean's standard error is √(s/M): allow 4.5 of them.
        let bias = sum[c] / nd;
        assert!(
            bias.abs() < 4.5 * (s / nd).sqrt(),
            "coordinate {c}: mean off by {bias}, s = {s}"
        );
    }
    // Pooled variance about the true mean: 2M draws, relative standard error √(2/(2M)).
    let var = (sq[0] + sq[1]) / (2.0 * nd);
    let rel = (var / s - 1.0).abs();
    assert!(
        rel < 5.0 * (1.0 / nd).sqrt(),
        "sample variance {var} vs predictive {s}"
    );
}

#[test]
fn generated_latents_map_to_y_with_the_dense_mean_and_variance() {
    let m = fitted(true);
    let w = m.w().unwrap().to_vec();
    assert!(w.iter().any(|v| (v - w[0]).abs() > 1e-3), "W was learned");
    let roll = m.rollout_mean(None, m.order() + 5).unwrap();
    let xs = roll.generated().to_owned();
    let pred = m.predict_y(xs.as_ref()).unwrap();
    let k = m.observation_kernel();
    let x = m.latents();
    let kinv = inverse_and_logdet(&k.gram(x).unwrap()).0;
    let ks = k.cross(xs.as_ref(), x).unwrap();
    let kss = k.diag(xs.as_ref()).unwrap();
    let wk = &ks * &kinv;
    let yc = m.y_centered();
    for r in 0..xs.nrows() {
        let s = kss[r] - (0..m.n()).map(|i| wk[(r, i)] * ks[(r, i)]).sum::<f64>();
        for d in 0..m.d() {
            let mean = m.mean()[d] + (0..m.n()).map(|i| wk[(r, i)] * yc[(i, d)]).sum::<f64>();
            assert!((pred.mean[(r, d)] - mean).abs() < 1e-7, "mean ({r}, {d})");
            let var = s / (w[d] * w[d]);
            assert!(
                (pred.variance[(r, d)] - var).abs() < 1e-7 * (1.0 + var),
                "variance ({r}, {d})"
            );
        }
    }
}

#[test]
fn save_load_gives_the_same_objective_bit_for_bit() {
    for learn_w in [false, true] {
        let m = fitted(learn_w);
        let json = m.to_json().unwrap();
        let back = Gpdm::from_json(&json).unwrap();
        assert_eq!(back, m);
        let (a, b) = (m.objective().unwrap(), back.objective().unwrap());
        assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
        // Through a file, and generation agrees too.
        let path = std::env::temp_dir().join(format!(
            "gpdm-save-test-{}-{learn_w}.json",
            std::process::id()
        ));
        m.save(&path).unwrap();
        let from_file = Gpdm::load(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(from_file.objective().unwrap().to_bits(), a.to_bits());
        assert_eq!(
            from_file
                .rollout_mean(None, from_file.order() + 10)
                .unwrap(),
            m.rollout_mean(None, m.order() + 10).unwrap()
        );
    }
}

#[test]
fn bad_saved_models_are_typed_errors() {
    let m = fitted(true);
    let good = m.to_saved();
    let load = |s: &SavedGpdm| Gpdm::from_saved(s.clone());

    let mut s = good.clone();
    s.format_version = FORMAT_VERSION + 1;
    assert_eq!(
        load(&s).unwrap_err(),
        GpdmError::UnknownFormatVersion {
            found: FORMAT_VERSION + 1,
            supported: FORMAT_VERSION
        }
    );
    // The same through JSON text.
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    v["format_version"] = serde_json::json!(7);
    assert!(matches!(
        Gpdm::from_json(&v.to_string()),
        Err(GpdmError::UnknownFormatVersion { found: 7, .. })
    ));

    let mut s = good.clone();
    s.format = "cgpdm".into();
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(_))));

    let mut s = good.clone();
    s.x.pop();
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("x has")));

    let mut s = good.clone();
    s.q = 3;
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(_))));

    let mut s = good.clone();
    s.n = usize::MAX;
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(_))));

    let mut s = good.clone();
    s.mean.push(0.0);
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("mean")));

    let mut s = good.clone();
    s.w.as_mut().unwrap().pop();
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("w has")));

    let mut s = good.clone();
    s.sequence_lengths = vec![20, 15];
    assert_eq!(
        load(&s).unwrap_err(),
        GpdmError::LengthsMismatch { sum: 35, n: 36 }
    );

    let mut s = good.clone();
    s.y_centered[3] = f64::NAN;
    assert!(load(&s).is_err());

    assert!(matches!(
        Gpdm::from_json("{\"format\": \"gpdm\""),
        Err(GpdmError::BadSavedModel(_))
    ));
    let missing = std::env::temp_dir().join("gpdm-no-such-file-for-sure.json");
    assert!(matches!(Gpdm::load(&missing), Err(GpdmError::Io(_))));
}

#[test]
fn bad_rollout_requests_are_typed_errors() {
    let m = fitted(false);
    let bad = Mat::<f64>::zeros(3, 2);
    assert!(matches!(
        m.rollout_mean(Some(bad.as_ref()), m.order() + 5),
        Err(GpdmError::Shape {
            what: "initial states",
            ..
        })
    ));
    let mut nan = m.initial_states(0).unwrap();
    nan[(1, 0)] = f64::NAN;
    assert!(m.rollout_mean(Some(nan.as_ref()), m.order() + 5).is_err());
    assert!(matches!(
        m.initial_states(2),
        Err(GpdmError::InvalidSetting { .. })
    ));
    assert!(matches!(
        m.predict_y(Mat::<f64>::zeros(2, 3).as_ref()),
        Err(GpdmError::Shape {
            what: "latents",
            ..
        })
    ));
}
