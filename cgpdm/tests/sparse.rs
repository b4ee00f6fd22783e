//! Sparse CGPDMs: the bound against the exact model, coupling modulation without re-training,
//! save files with inducing inputs, compact models, settings.

mod common;

use cgpdm::{
    AUTO_DENSE_MAX_FRAMES, AUTO_INDUCING, Cgpdm, CgpdmError, CouplingPreset, InitialState,
    ModelSparsity, Priors, Sparsity,
};
use faer::Mat;

fn bits(m: &Mat<f64>) -> Vec<u64> {
    let mut v = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v.push(m[(i, j)].to_bits());
        }
    }
    v
}

/// A two-part model of 13 frames in two sequences with every term sparse (M_Y = 6, M_X = 5).
fn sparse_model(order: usize, seed: u64) -> Cgpdm {
    common::random_model_with(&[3, 2], 2, &[7, 6], order, seed, |c| {
        c.with_sparsity(ModelSparsity::Terms {
            observation: Sparsity::Inducing(6),
            dynamics: Sparsity::Inducing(5),
        })
    })
}

/// Makes every term of `model` sparse with its inducing inputs at its own training inputs
/// (the latents; the joint lagged latents), M = N.
fn at_training_inputs(model: &mut Cgpdm) {
    let z = model.lagged_inputs().to_owned();
    for m in 0..model.n_parts() {
        let x = model.parts()[m].latents().to_owned();
        model.set_inducing(m, Some(x), Some(z.clone())).unwrap();
    }
}

#[test]
fn with_the_training_inputs_as_inducing_inputs_the_objective_is_the_dense_one() {
    for order in [1, 2] {
        for priors in [
            Priors::default(),
            Priors {
                noise_floor: 0.05,
                ..Priors::legacy()
            },
        ] {
            let dense = common::random_model_with(&[3, 2], 2, &[7, 6], order, 31, |c| {
                c.with_sparsity(ModelSparsity::DENSE).with_priors(priors)
            });
            let mut sparse = dense.clone();
            at_training_inputs(&mut sparse);
            assert_eq!(
                sparse.parts()[1].observation_sparsity(),
                Sparsity::Inducing(13)
            );
            let (d, s) = (dense.objective().unwrap(), sparse.objective().unwrap());
            assert!(
                (d - s).abs() <= 1e-8 * d.abs().max(1.0),
                "order {order}: dense {d}, sparse {s}"
            );
            // Fewer inducing inputs (the same latents and hyperparameters): an upper bound on
            // the negative log posterior.
            let fewer = common::random_model_with(&[3, 2], 2, &[7, 6], order, 31, |c| {
                c.with_inducing(5).with_priors(priors)
            });
            assert_eq!(fewer.parts()[0].latents(), dense.parts()[0].latents());
            assert!(fewer.objective().unwrap() >= d - 1e-9 * d.abs());
        }
    }
}

#[test]
fn modulating_a_sparse_model_rebuilds_only_the_affected_dynamics_and_needs_no_data() {
    let mut model = common::random_model_with(&[3, 2, 3], 2, &[14], 2, 4, |c| c.with_inducing(6));
    let start = vec![InitialState::training_start(0); 3];
    let mut shifted = start.clone();
    shifted[1] = InitialState::FromTraining {
        sequence: 0,
        frame: 5,
    };
    let a = model.rollout_mean(&start, 30).unwrap();
    let b = model.rollout_mean(&shifted, 30).unwrap();
    assert_ne!(bits(&a.latents[0]), bits(&b.latents[0]));

    // Cutting expert 1 -> 0 changes part 0's dynamics only: one step from the training
    // states, parts 1 and 2 predict exactly as before (whole roll-outs would mix the parts
    // again through part 0's generated latents).
    let states: Vec<Mat<f64>> = (0..3)
        .map(|m| model.initial_latents(m, &start[m]).unwrap())
        .collect();
    let refs: Vec<_> = states.iter().map(Mat::as_ref).collect();
    let before = model.predict_next(&refs).unwrap();
    let variance = model.couplings().variance(1, 0).unwrap();
    model.set_coupling(1, 0, f64::INFINITY).unwrap();
    let cut = model.predict_next(&refs).unwrap();
    assert_ne!(cut[0], before[0]);
    assert_eq!(cut[1], before[1]);
    assert_eq!(cut[2], before[2]);
    // Switched back on (from the statistics, which keep the cut expert): as before.
    model.set_coupling(1, 0, variance).unwrap();
    let back = model.predict_next(&refs).unwrap();
    for (x, y) in back.iter().flatten().zip(before.iter().flatten()) {
        assert!((x - y).abs() <= 1e-10 * (1.0 + y.abs()), "{x} vs {y}");
    }

    // Decoupled, a part's roll-out does not depend on the other parts' starts.
    model.apply_preset(CouplingPreset::Decoupled).unwrap();
    let a = model.rollout_mean(&start, 30).unwrap();
    let b = model.rollout_mean(&shifted, 30).unwrap();
    for r in [0, 2] {
        assert_eq!(bits(&a.latents[r]), bits(&b.latents[r]), "part {r}");
    }
    assert_ne!(bits(&a.latents[1]), bits(&b.latents[1]));
}

#[test]
fn sparse_models_round_trip_and_dense_files_stay_version_two() {
    let mut model = sparse_model(2, 8);
    model.set_coupling(0, 1, 2.5).unwrap();
    let json = model.to_json().unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["format_version"], cgpdm::save::FORMAT_VERSION);
    assert_eq!(v["parts"][0]["observation_inducing"]["rows"], 6);
    assert_eq!(v["parts"][1]["dynamics_inducing"]["cols"], 8);
    let back = Cgpdm::from_json(&json).unwrap();
    assert_eq!(
        model.objective().unwrap().to_bits(),
        back.objective().unwrap().to_bits()
    );
    for (p, q) in model.parts().iter().zip(back.parts()) {
        assert_eq!(p, q);
    }
    let init = vec![InitialState::training_start(1); 2];
    assert_eq!(
        model.rollout_mean(&init, 12).unwrap(),
        back.rollout_mean(&init, 12).unwrap()
    );
    assert_eq!(json, back.to_json().unwrap());
    // Inducing inputs of the wrong width are a typed error.
    let mut bad: serde_json::Value = serde_json::from_str(&json).unwrap();
    bad["parts"][0]["dynamics_inducing"]["cols"] = 7.into();
    let e = Cgpdm::from_json(&bad.to_string()).unwrap_err();
    assert!(matches!(e, CgpdmError::BadSavedModel(_)), "{e}");

    // A dense model of the paper's kind (fixed gains) stays version 2; with learned gains
    // (the default) it is version 4, which older readers refuse instead of misreading.
    let dense =
        common::random_model_with(&[3, 2], 2, &[7, 6], 2, 8, |c| c.with_dynamics_gain(false));
    let v: serde_json::Value = serde_json::from_str(&dense.to_json().unwrap()).unwrap();
    assert_eq!(v["format_version"], cgpdm::save::DENSE_FORMAT_VERSION);
    assert!(v["parts"][0].get("observation_inducing").is_none());
    let dense = common::random_model(&[3, 2], 2, &[7, 6], 2, 8);
    let v: serde_json::Value = serde_json::from_str(&dense.to_json().unwrap()).unwrap();
    assert_eq!(v["format_version"], cgpdm::save::FORMAT_VERSION);
}

#[test]
fn a_compact_model_generates_modulates_and_infers_without_its_data() {
    let mut model = common::random_model_with(&[3, 2], 2, &[30, 26], 2, 12, |c| c.with_inducing(8));
    let compact_json = serde_json::to_string(&model.to_saved_compact().unwrap()).unwrap();
    let compact = Cgpdm::from_json(&compact_json).unwrap();
    assert!(compact.is_compact() && !model.is_compact());
    assert_eq!(compact.parts()[0].data().nrows(), 0);
    assert_eq!(compact.parts()[0].latents().nrows(), 0);

    // The same roll-outs, bit for bit, also from a later start and with modulation.
    for start in [
        vec![InitialState::training_start(0); 2],
        vec![
            InitialState::training_start(1),
            InitialState::FromTraining {
                sequence: 1,
                frame: 7,
            },
        ],
    ] {
        assert_eq!(
            model.rollout_mean(&start, 40).unwrap(),
            compact.rollout_mean(&start, 40).unwrap()
        );
    }
    let mut compact = compact;
    let start = vec![InitialState::training_start(0); 2];
    for preset in [
        CouplingPreset::Decoupled,
        CouplingPreset::DrivenBy {
            driven: 1,
            driver: 0,
        },
        CouplingPreset::ScaleOffDiagonal(4.0),
    ] {
        model.apply_preset(preset).unwrap();
        compact.apply_preset(preset).unwrap();
        assert_eq!(
            model.rollout_mean(&start, 40).unwrap(),
            compact.rollout_mean(&start, 40).unwrap(),
            "{preset:?}"
        );
    }
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
    let mut rng2 = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
    assert_eq!(
        model.rollout_stochastic(&start, 20, &mut rng).unwrap(),
        compact.rollout_stochastic(&start, 20, &mut rng2).unwrap()
    );

    // Latent inference for new frames: the compact model's latents reconstruct the frames as
    // well as the full model's (its search starts elsewhere: at the inducing inputs).
    let y = common::random_data(56, &[3, 2], 12);
    let frames = y.subrows(40, 6);
    let opt = gp_optim::Optimizer::Scg(gp_optim::ScgOptions {
        max_iterations: 100,
        ..gp_optim::ScgOptions::default()
    });
    let full_x = model.infer_latents(frames, &opt).unwrap();
    let compact_x = compact.infer_latents(frames, &opt).unwrap();
    for m in 0..2 {
        let cols = model.parts()[m].columns().to_vec();
        let err = |x: &Mat<f64>, model: &Cgpdm| {
            let back = model.observe(m, x.as_ref()).unwrap();
            let mut s = 0.0;
            for i in 0..6 {
                for (k, &c) in cols.iter().enumerate() {
                    s += (back[(i, k)] - frames[(i, c)]).powi(2);
                }
            }
            s
        };
        let (e_full, e_compact) = (err(&full_x[m], &model), err(&compact_x[m], &compact));
        assert!(
            e_compact <= 1.5 * e_full + 1e-3,
            "part {m}: compact {e_compact}, full {e_full}"
        );
    }

    // What it cannot do, as typed errors.
    assert!(matches!(compact.objective(), Err(CgpdmError::Compact(_))));
    let mut c2 = compact.clone();
    assert!(matches!(
        c2.fit(&cgpdm::FitOptions::scg(5)),
        Err(CgpdmError::Compact(_))
    ));
    assert!(matches!(c2.set_params(&[]), Err(CgpdmError::Compact(_))));
    assert!(matches!(c2.dynamics_gram(0), Err(CgpdmError::Compact(_))));
    // Saving a compact model keeps it compact.
    let reloaded = Cgpdm::from_json(&compact_json).unwrap();
    assert_eq!(reloaded.to_json().unwrap(), compact_json);

    // A longer recording: the compact file holds the first COMPACT_START_FRAMES latent frames
    // of each sequence and statistics whose size does not depend on N.
    let longer = common::random_model_with(&[3, 2], 2, &[400, 300], 2, 12, |c| c.with_inducing(8));
    let longer_compact = longer.to_saved_compact().unwrap();
    let longer_json = serde_json::to_string(&longer_compact).unwrap();
    assert!(longer.to_json().unwrap().len() > 3 * longer_json.len());
    let starts = &longer_compact.parts[0].compact.as_ref().unwrap().starts;
    assert_eq!(starts[0].rows, cgpdm::COMPACT_START_FRAMES);
    let longer_compact = Cgpdm::from_saved(longer_compact).unwrap();
    let late = vec![
        InitialState::FromTraining {
            sequence: 0,
            frame: cgpdm::COMPACT_START_FRAMES,
        };
        2
    ];
    assert!(longer.rollout_mean(&late, 5).is_ok());
    assert!(matches!(
        longer_compact.rollout_mean(&late, 5),
        Err(CgpdmError::InvalidInitialState { .. })
    ));

    // A dense model cannot be made compact.
    let dense = common::random_model(&[3, 2], 2, &[7, 6], 2, 8);
    assert!(matches!(
        dense.to_saved_compact(),
        Err(CgpdmError::InvalidSetting { .. })
    ));
}

#[test]
fn inducing_settings_and_their_errors() {
    assert_eq!(
        ModelSparsity::Auto.resolve(AUTO_DENSE_MAX_FRAMES),
        (Sparsity::Dense, Sparsity::Dense)
    );
    assert_eq!(
        ModelSparsity::Auto.resolve(AUTO_DENSE_MAX_FRAMES + 1),
        (
            Sparsity::Inducing(AUTO_INDUCING),
            Sparsity::Inducing(AUTO_INDUCING)
        )
    );
    let build = |s: ModelSparsity| {
        let y = common::random_data(13, &[3, 2], 1);
        let parts = vec![
            cgpdm::PartSpec::new("a", vec![0, 1, 2], 2),
            cgpdm::PartSpec::new("b", vec![3, 4], 1),
        ];
        Cgpdm::with_sequences(
            y.as_ref(),
            &[13],
            cgpdm::CgpdmConfig::new(parts).with_sparsity(s),
        )
    };
    // M = 0, and more inducing inputs than the term has inputs (13 frames; 11 dynamics
    // outputs at order 2): clear errors naming the term.
    for (s, term) in [
        (ModelSparsity::inducing(0), "observation"),
        (ModelSparsity::inducing(14), "observation"),
        (
            ModelSparsity::Terms {
                observation: Sparsity::Dense,
                dynamics: Sparsity::Inducing(12),
            },
            "dynamics",
        ),
    ] {
        let e = build(s).unwrap_err();
        assert!(
            matches!(e, CgpdmError::Term { .. }) && e.to_string().contains(term),
            "{e}"
        );
    }
    let ok = build(ModelSparsity::Terms {
        observation: Sparsity::Inducing(13),
        dynamics: Sparsity::Inducing(11),
    })
    .unwrap();
    assert!(ok.objective().unwrap().is_finite());

    // Duplicated inducing inputs: K_uu is singular, the jitter keeps the bound finite and the
    // objective nearly that of the distinct ones.
    let mut model = sparse_model(2, 5);
    let base = model.objective().unwrap();
    let mut z = model.parts()[0].observation_inducing().unwrap().to_owned();
    let extra = Mat::from_fn(z.nrows() + 1, z.ncols(), |i, j| {
        z[(i.min(z.nrows() - 1), j)]
    });
    z = extra;
    let dz = model.parts()[0].dynamics_inducing().map(|z| z.to_owned());
    model.set_inducing(0, Some(z), dz).unwrap();
    let dup = model.objective().unwrap();
    assert!((dup - base).abs() <= 1e-6 * base.abs(), "{dup} vs {base}");
    // Wrong width: refused, the model unchanged.
    let bad = Mat::zeros(3, 5);
    assert!(model.set_inducing(1, Some(bad), None).is_err());
    assert_eq!(model.objective().unwrap().to_bits(), dup.to_bits());
}
