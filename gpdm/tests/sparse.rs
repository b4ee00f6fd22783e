//! Sparse GPDMs (observation and dynamics terms with inducing inputs): the whole gradient
//! against central differences (order 1 and 2), the exact limit Z = inputs, learning and
//! generation, saving and loading, bad settings.

use faer::Mat;
use gp_optim::{Optimizer, ScgOptions};
use gpdm::save::FORMAT_VERSION;
use gpdm::synthetic::{ClosedCurve, rms_amplitude, rmse};
use gpdm::{DynamicsWeight, Gpdm, GpdmError, GpdmSettings, Sequences};
use gplvm::{GplvmError, Sparsity};
use rand::SeedableRng;
use rand::rngs::StdRng;

mod common;
use common::{data, fd_check, perturbed};

fn sparse_settings(order: usize, m_y: usize, m_x: usize) -> GpdmSettings {
    GpdmSettings {
        order,
        observation_sparsity: Sparsity::Inducing(m_y),
        dynamics_sparsity: Sparsity::Inducing(m_x),
        ..Default::default()
    }
}

#[test]
fn gradient_matches_finite_differences_for_orders_sequences_and_w() {
    let y = data(16, 4);
    for order in [1, 2] {
        for lengths in [vec![16], vec![7, 9]] {
            for (learn_w, weight) in [
                (false, DynamicsWeight::Unit),
                (true, DynamicsWeight::Balanced),
            ] {
                let seqs = Sequences::new(lengths.clone(), 16, order).unwrap();
                let settings = GpdmSettings {
                    learn_w,
                    dynamics_weight: weight,
                    ..sparse_settings(order, 6, 5)
                };
                let m = Gpdm::new(y.as_ref(), 2, seqs, settings).unwrap();
                assert_eq!(m.observation_inducing().unwrap().shape(), (6, 2));
                assert_eq!(m.dynamics_inducing().unwrap().shape(), (5, 2 * order));
                // Off the start (and off the k-means centres) so that every term counts.
                fd_check(&perturbed(m));
            }
        }
    }
}

#[test]
fn one_sparse_term_with_the_other_dense() {
    let y = data(14, 3);
    for (obs, dynamics) in [
        (Sparsity::Inducing(5), Sparsity::Dense),
        (Sparsity::Dense, Sparsity::Inducing(4)),
    ] {
        let settings = GpdmSettings {
            observation_sparsity: obs,
            dynamics_sparsity: dynamics,
            ..Default::default()
        };
        let m = Gpdm::new(y.as_ref(), 2, Sequences::single(14), settings).unwrap();
        assert_eq!(
            (m.observation_sparsity(), m.dynamics_sparsity()),
            (obs, dynamics)
        );
        fd_check(&m);
    }
}

/// With Z_Y = X and Z_X = the lagged inputs, the sparse objective is the dense one, and so
/// are its predictions and roll-outs.
#[test]
fn inducing_inputs_at_the_term_inputs_give_the_dense_model() {
    let y = data(15, 3);
    let seqs = Sequences::new(vec![8, 7], 15, 2).unwrap();
    let dense = Gpdm::new(y.as_ref(), 2, seqs, GpdmSettings::default()).unwrap();
    let index = dense.lagged_index().unwrap();
    let mut lagged = Mat::zeros(index.n_out(), 4);
    index.inputs_into(dense.latents(), lagged.as_mut());
    let mut sparse = dense.clone();
    sparse
        .set_inducing(Some(dense.latents().to_owned()), Some(lagged))
        .unwrap();
    let (a, b) = (dense.objective().unwrap(), sparse.objective().unwrap());
    assert!((a - b).abs() < 1e-8 * a.abs(), "dense {a} vs sparse {b}");
    let (rd, rs) = (
        dense.rollout_mean(None, dense.order() + 8).unwrap(),
        sparse.rollout_mean(None, sparse.order() + 8).unwrap(),
    );
    for t in 0..10 {
        for c in 0..2 {
            assert!((rd.x[(t, c)] - rs.x[(t, c)]).abs() < 1e-6, "step {t}");
        }
    }
    for (vd, vs) in rd.variance.iter().zip(&rs.variance) {
        assert!((vd - vs).abs() < 1e-6 * vd.abs().max(1e-3));
    }
    let (yd, ys) = (
        dense.predict_y(rd.x.as_ref()).unwrap(),
        sparse.predict_y(rd.x.as_ref()).unwrap(),
    );
    for i in 0..10 {
        for j in 0..3 {
            assert!((yd.mean[(i, j)] - ys.mean[(i, j)]).abs() < 1e-6);
        }
    }
}

/// The closed-curve acceptance test of the dense GPDM (tests/learning.rs), with a fifth of
/// the frames as inducing inputs in each term: the mean roll-out continues the curve.
#[test]
fn sparse_gpdm_learns_and_continues_a_closed_curve() {
    let (n, d, q) = (100, 30, 3);
    for seed in [7, 8] {
        let curve = ClosedCurve::new(d, 50.0, seed);
        let y = curve.noisy(n, 0.05, seed + 100);
        let std = rms_amplitude(y.as_ref());
        let settings = GpdmSettings {
            dynamics_weight: DynamicsWeight::Balanced,
            ..sparse_settings(2, 20, 20)
        };
        let mut model = Gpdm::new(y.as_ref(), q, Sequences::single(n), settings).unwrap();
        let start = model.objective().unwrap();
        let opt = Optimizer::Scg(ScgOptions {
            max_iterations: 150,
            ..Default::default()
        });
        let report = model.fit(&opt).unwrap();
        assert!(report.value < start);
        let x = model.latents();
        let init = Mat::from_fn(2, q, |i, c| x[(n - 2 + i, c)]);
        let roll = model
            .rollout_mean(Some(init.as_ref()), model.order() + 500)
            .unwrap();
        let y_gen = model.predict_y(roll.generated()).unwrap().mean;
        let err = rmse(y_gen.as_ref().subrows(0, 50), curve.clean(n, 50).as_ref()).unwrap() / std;
        let last = rms_amplitude(y_gen.as_ref().subrows(400, 100)) / std;
        eprintln!("seed {seed}: RMSE/std {err:.4}, amplitude ratio of the last 100 {last:.3}");
        assert!(
            err < 0.2,
            "seed {seed}: RMSE of the next 50 frames {err} of the std"
        );
        assert!((0.5..=1.5).contains(&last), "seed {seed}: amplitude {last}");
        // Stochastic roll-outs work on the sparse model and are reproducible.
        let a = model
            .rollout_stochastic(None, model.order() + 20, &mut StdRng::seed_from_u64(3))
            .unwrap();
        let b = model
            .rollout_stochastic(None, model.order() + 20, &mut StdRng::seed_from_u64(3))
            .unwrap();
        assert_eq!(a, b);
        assert!(a.variance.iter().all(|v| *v > 0.0));
    }
}

#[test]
fn save_and_load_keep_the_inducing_inputs() {
    let y = data(20, 3);
    let mut m = Gpdm::new(
        y.as_ref(),
        2,
        Sequences::single(20),
        sparse_settings(2, 6, 5),
    )
    .unwrap();
    m.fit(&Optimizer::Scg(ScgOptions {
        max_iterations: 10,
        ..Default::default()
    }))
    .unwrap();
    let saved = m.to_saved();
    assert_eq!(saved.format_version, FORMAT_VERSION);
    assert_eq!(saved.observation_inducing.as_ref().unwrap().len(), 6 * 2);
    assert_eq!(saved.dynamics_inducing.as_ref().unwrap().len(), 5 * 4);
    let back = Gpdm::from_json(&m.to_json().unwrap()).unwrap();
    assert_eq!(back, m);
    assert_eq!(
        back.objective().unwrap().to_bits(),
        m.objective().unwrap().to_bits()
    );
    assert_eq!(
        back.rollout_mean(None, back.order() + 5).unwrap(),
        m.rollout_mean(None, m.order() + 5).unwrap()
    );
    // A dense model is still written as version 1, without inducing fields.
    let dense = Gpdm::new(
        y.as_ref(),
        2,
        Sequences::single(20),
        GpdmSettings::default(),
    )
    .unwrap();
    let json = dense.to_json().unwrap();
    assert!(json.contains("\"format_version\":1") && !json.contains("inducing"));

    let load = |s: &gpdm::SavedGpdm| Gpdm::from_saved(s.clone());
    let mut s = saved.clone();
    s.dynamics_inducing.as_mut().unwrap().pop();
    assert!(
        matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("dynamics_inducing"))
    );
    let mut s = saved.clone();
    s.observation_inducing = Some(vec![]);
    assert!(
        matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("observation_inducing"))
    );
    let mut s = saved.clone();
    s.format_version = 1;
    assert!(matches!(load(&s), Err(GpdmError::BadSavedModel(e)) if e.contains("version 1")));
    let mut s = saved;
    s.observation_inducing.as_mut().unwrap()[3] = f64::NAN;
    assert!(load(&s).is_err());
}

#[test]
fn bad_inducing_settings_are_typed_errors() {
    let y = data(12, 3);
    let new = |settings: GpdmSettings| Gpdm::new(y.as_ref(), 2, Sequences::single(12), settings);
    // Order 2 leaves 10 dynamics pairs; 0 or more than the inputs are refused.
    for (m_y, m_x) in [(0, 3), (13, 3), (4, 0), (4, 11)] {
        let e = new(sparse_settings(2, m_y, m_x)).unwrap_err();
        assert!(
            matches!(
                e,
                GpdmError::Gplvm(GplvmError::InvalidSetting {
                    name: "inducing",
                    ..
                })
            ),
            "{m_y}, {m_x}: {e}"
        );
    }
    assert!(new(sparse_settings(2, 12, 10)).is_ok());
    // A dynamics kernel without white noise has no sparse bound.
    let no_noise = GpdmSettings {
        dynamics_kernel: Some(gp_kernels::AnyKernel::rbf(1.0, 1.0)),
        ..sparse_settings(2, 4, 4)
    };
    let e = new(no_noise).unwrap_err();
    assert!(e.to_string().contains("dynamics term"), "{e}");
    // Inducing inputs of the wrong width.
    let mut m = new(GpdmSettings::default()).unwrap();
    assert!(m.set_inducing(None, Some(Mat::zeros(3, 2))).is_err());
}
