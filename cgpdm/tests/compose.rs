//! Primitives and compositions: a part of a model taken whole, parts put together on their own
//! frames (the same objective as the model they came from) or on a joint recording (only the
//! couplings learned, the primitives' kernels held).

mod common;

use cgpdm::{Cgpdm, CgpdmError, Clip, CouplingPreset, FitOptions, Learn, ModelSparsity, Primitive};
use gp_optim::{Optimizer, ScgOptions};

fn primitives(model: &Cgpdm) -> Vec<Primitive> {
    (0..model.n_parts())
        .map(|m| model.primitive(m).unwrap())
        .collect()
}

fn sparse(c: cgpdm::CgpdmConfig) -> cgpdm::CgpdmConfig {
    c.with_sparsity(ModelSparsity::inducing(6))
}

/// A random joint model of three parts, dense or sparse (every term with 6 inducing inputs).
fn joint(sparse_terms: bool, seed: u64) -> Cgpdm {
    match sparse_terms {
        false => common::random_model(&[3, 2, 2], 2, &[14, 12], 2, seed),
        true => common::random_model_with(&[3, 2, 2], 2, &[14, 12], 2, seed, sparse),
    }
}

#[test]
fn composing_a_separate_models_primitives_gives_its_objective_exactly() {
    for sparse_terms in [false, true] {
        for seed in [3, 4] {
            let mut separate = joint(sparse_terms, seed);
            separate.apply_preset(CouplingPreset::Decoupled).unwrap();
            let prims = primitives(&separate);
            let composed = Cgpdm::compose(&prims).unwrap();
            let want = separate.objective().unwrap();
            assert_eq!(
                composed.objective().unwrap().to_bits(),
                want.to_bits(),
                "sparse {sparse_terms}, seed {seed}"
            );
            // Every part's own expert, coupling and gain came along; the cross experts are cut.
            for m in 0..3 {
                for r in 0..3 {
                    assert_eq!(composed.couplings().is_active(m, r), m == r);
                }
            }
            // Each primitive alone is its part's share of the separate objective.
            let sum: f64 = prims.iter().map(|p| p.model().objective().unwrap()).sum();
            assert!(
                (sum - want).abs() <= 1e-10 * want.abs().max(1.0),
                "sparse {sparse_terms}, seed {seed}: Σ primitives {sum} against {want}"
            );
            // Another order of the same parts: the same model up to rounding.
            let reversed: Vec<Primitive> = prims.iter().rev().cloned().collect();
            let back = Cgpdm::compose(&reversed).unwrap();
            let v = back.objective().unwrap();
            assert!(
                (v - want).abs() <= 1e-10 * want.abs().max(1.0),
                "{v} against {want}"
            );
            assert_eq!(back.parts()[0].name(), "part2");
        }
    }
}

#[test]
fn a_joint_models_primitives_with_its_cross_experts_reattached_give_its_objective_exactly() {
    for sparse_terms in [false, true] {
        let model = joint(sparse_terms, 11);
        let mut composed = Cgpdm::compose(&primitives(&model)).unwrap();
        for m in 0..3 {
            for r in (0..3).filter(|&r| r != m) {
                let kernel = model.dynamics_kernel(m, r).unwrap().clone();
                let variance = model.couplings().variance(m, r).unwrap();
                composed = composed.with_expert(m, r, kernel, variance).unwrap();
            }
        }
        assert_eq!(
            composed.objective().unwrap().to_bits(),
            model.objective().unwrap().to_bits(),
            "sparse {sparse_terms}"
        );
        assert_eq!(composed.params(), model.params(), "sparse {sparse_terms}");
    }
}

#[test]
fn a_primitive_survives_json_bit_for_bit_and_bad_files_are_refused() {
    let model = joint(true, 5);
    let p = model.primitive(1).unwrap();
    let back = Primitive::from_json(&p.to_json().unwrap()).unwrap();
    assert_eq!(back.to_saved(), p.to_saved());
    assert_eq!(
        back.model().objective().unwrap().to_bits(),
        p.model().objective().unwrap().to_bits()
    );
    assert_eq!(p.column_names(), vec!["column3", "column4"]);
    assert_eq!((p.latent_dim(), p.order(), p.source().part), (2, 2, 1));

    let mut newer = p.to_saved().clone();
    newer.format_version = 2;
    assert!(matches!(
        Primitive::from_saved(newer),
        Err(CgpdmError::UnknownFormatVersion { found: 2, .. })
    ));
    let mut dims = p.to_saved().clone();
    dims.source.latent_dims[1] = 3;
    let e = Primitive::from_saved(dims).unwrap_err().to_string();
    assert!(
        e.contains("primitive `part1`") && e.contains("latent_dims"),
        "{e}"
    );
    let mut column = p.to_saved().clone();
    column.part.columns[0] = 99;
    let e = Primitive::from_saved(column).unwrap_err().to_string();
    assert!(e.contains("part.columns") && e.contains("99"), "{e}");
    let mut coupling = p.to_saved().clone();
    coupling.ln_own_coupling = f64::NAN;
    let e = Primitive::from_saved(coupling).unwrap_err().to_string();
    assert!(e.contains("ln_own_coupling"), "{e}");
    let mut data = p.to_saved().clone();
    data.part.data.pop();
    let e = Primitive::from_saved(data).unwrap_err().to_string();
    assert!(e.contains("primitive `part1`") && e.contains("data"), "{e}");
    let mut inducing = p.to_saved().clone();
    if let Some(z) = inducing.part.dynamics_inducing.as_mut() {
        z.cols -= 1;
    }
    let e = Primitive::from_saved(inducing).unwrap_err().to_string();
    assert!(e.contains("dynamics_inducing"), "{e}");

    // A compact model keeps no frames for a primitive; an index out of range.
    let compact = Cgpdm::from_saved(model.to_saved_compact().unwrap()).unwrap();
    assert!(matches!(compact.primitive(0), Err(CgpdmError::Compact(_))));
    assert!(matches!(
        model.primitive(3),
        Err(CgpdmError::PartIndex { .. })
    ));
}

#[test]
fn primitives_of_different_models_are_composed_only_on_a_clip() {
    let a = common::random_model(&[3, 2], 2, &[14, 12], 2, 21);
    let b = common::random_model(&[3, 2], 2, &[14, 12], 2, 22);
    let (upper, lower) = (a.primitive(0).unwrap(), b.primitive(1).unwrap());
    let e = Cgpdm::compose(&[upper.clone(), lower.clone()]).unwrap_err();
    assert!(
        matches!(&e, CgpdmError::InvalidComposition { primitive, field: "source", .. } if primitive == "part1"),
        "{e}"
    );
    let e = Cgpdm::compose(&[upper.clone(), upper.clone()]).unwrap_err();
    assert!(
        matches!(
            e,
            CgpdmError::InvalidComposition {
                field: "source.part",
                ..
            }
        ),
        "{e}"
    );
    let first_order = common::random_model(&[3, 2], 2, &[14, 12], 1, 22);
    let e = Cgpdm::compose(&[upper.clone(), first_order.primitive(1).unwrap()]).unwrap_err();
    assert!(
        matches!(e, CgpdmError::InvalidComposition { field: "order", .. }),
        "{e}"
    );
    let y = common::random_data(20, &[3, 2], 23);
    let names: Vec<String> = (0..4).map(|c| format!("column{c}")).collect();
    let clip = Clip {
        frames: y.subcols(0, 4),
        sequence_lengths: &[20],
        names: &names,
    };
    let e = Cgpdm::compose_on(&[upper, lower], clip, &inference()).unwrap_err();
    assert!(
        matches!(
            &e,
            CgpdmError::InvalidComposition {
                field: "columns",
                ..
            }
        ) && e.to_string().contains("column4"),
        "{e}"
    );
}

fn inference() -> Optimizer {
    Optimizer::Scg(ScgOptions {
        max_iterations: 60,
        ..ScgOptions::default()
    })
}

#[test]
fn a_couplings_fit_of_a_composition_moves_only_couplings_gains_and_latents() {
    for sparse_terms in [false, true] {
        // Upper part from one model, lower part from another (different data), composed on a
        // third recording holding both.
        let settings = |c: cgpdm::CgpdmConfig| if sparse_terms { sparse(c) } else { c };
        let mut a = common::random_model_with(&[3, 2], 2, &[26], 2, 31, settings);
        let mut b = common::random_model_with(&[3, 2], 2, &[26], 2, 32, settings);
        a.fit(&FitOptions::scg(15)).unwrap();
        b.fit(&FitOptions::scg(15)).unwrap();
        let prims = [a.primitive(0).unwrap(), b.primitive(1).unwrap()];
        let y = common::random_data(30, &[3, 2], 33);
        let names: Vec<String> = (0..5).map(|c| format!("column{c}")).collect();
        let clip = Clip {
            frames: y.as_ref(),
            sequence_lengths: &[30],
            names: &names,
        };
        let mut composed = Cgpdm::compose_on(&prims, clip, &inference()).unwrap();
        assert_eq!(composed.n_frames(), 30);
        assert!(composed.couplings().is_active(0, 1) && composed.couplings().is_active(1, 0));
        // The parts keep what the primitives learned: kernels, own coupling.
        assert_eq!(
            composed.parts()[0].observation_kernel(),
            a.parts()[0].observation_kernel()
        );
        assert_eq!(
            composed.couplings().variance(1, 1).unwrap().to_bits(),
            b.couplings().variance(1, 1).unwrap().to_bits()
        );
        let free = composed.free_indices(Learn::CouplingsOnly);
        let lay = composed.layout().clone();
        let couplings: Vec<usize> = (0..2)
            .flat_map(|m| (0..2).map(move |r| (m, r)))
            .map(|(m, r)| lay.coupling_index(m, r))
            .chain((0..2).map(|r| lay.gain_index(r)))
            .collect();
        assert_eq!(free, couplings);
        let before = composed.params();
        let start = composed.objective().unwrap();
        let report = composed
            .fit(&FitOptions::scg(40).with_learn(Learn::CouplingsOnly))
            .unwrap();
        assert!(
            report.final_value <= start,
            "{} > {start}",
            report.final_value
        );
        let after = composed.params();
        for (i, (x, y)) in before.iter().zip(&after).enumerate() {
            if !free.contains(&i) {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "sparse {sparse_terms}: parameter {i} moved"
                );
            }
        }
        assert!(
            free.iter().any(|&i| before[i] != after[i]),
            "no coupling moved"
        );
        // With the latents: those move as well, nothing else of the primitives.
        let mut relearned = composed.clone();
        let free2 = relearned.free_indices(Learn::LatentsAndCouplings);
        let latents: Vec<usize> = (0..2).flat_map(|m| lay.latents(m)).collect();
        assert_eq!(free2, [latents.clone(), free.clone()].concat());
        let before2 = relearned.params();
        relearned
            .fit(
                &FitOptions::scg(20)
                    .with_learn(Learn::LatentsAndCouplings)
                    .with_back_constraint(Some(cgpdm::BackConstraint::Linear)),
            )
            .unwrap();
        let after2 = relearned.params();
        for (i, (x, y)) in before2.iter().zip(&after2).enumerate() {
            if !free2.contains(&i) {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "sparse {sparse_terms}: parameter {i} moved"
                );
            }
        }
        assert!(
            latents.iter().any(|&i| before2[i] != after2[i]),
            "no latent moved"
        );
        // The learned couplings are the fitted ones, and the model generates.
        assert_eq!(composed.learned_couplings(), composed.couplings());
        let motion = composed
            .rollout_mean(&composed.training_start(), 50)
            .unwrap();
        assert_eq!(motion.observations[1].nrows(), 50);
    }
}

#[test]
fn evaluate_composes_the_primitives_on_every_folds_training_frames() {
    use cgpdm::evaluate::{Composition, EvalSettings, FoldPlan, cross_validate};
    let mut a = common::random_model(&[3, 2], 2, &[40], 2, 41);
    let mut b = common::random_model(&[3, 2], 2, &[40], 2, 42);
    a.fit(&FitOptions::scg(10)).unwrap();
    b.fit(&FitOptions::scg(10)).unwrap();
    let prims = vec![a.primitive(0).unwrap(), b.primitive(1).unwrap()];
    let y = common::random_data(60, &[3, 2], 43);
    let names: Vec<String> = (0..5).map(|c| format!("column{c}")).collect();
    let config = cgpdm::CgpdmConfig::new(vec![
        cgpdm::PartSpec::new("part0", vec![0, 1, 2], 2),
        cgpdm::PartSpec::new("part1", vec![3, 4], 2),
    ]);
    let mut settings = EvalSettings::new(1.0 / 30.0);
    settings.folds = FoldPlan::Auto { folds: 2 };
    settings.horizon = Some(5);
    settings.quality_seconds = 1.0;
    settings.models = vec![
        cgpdm::evaluate::Baseline::Cgpdm,
        cgpdm::evaluate::Baseline::MeanPose,
    ];
    settings.composition = Some(Composition {
        primitives: prims.clone(),
        names: names.clone(),
        learn: Learn::CouplingsOnly,
    });
    let fit = FitOptions::scg(10);
    let eval = cross_validate(y.as_ref(), &[60], &config, &fit, &settings, &mut |_| {}).unwrap();
    for f in &eval.folds {
        let rows: Vec<&str> = f.models.iter().map(|m| m.model.as_str()).collect();
        assert_eq!(rows, ["cgpdm", "composed", "mean-pose"]);
        let composed = &f.models[1];
        assert!(composed.errors.dtw.mse.is_finite());
        assert!(composed.fit.as_ref().unwrap().iterations > 0);
    }
    // Parts that do not observe the configuration's columns are refused.
    settings.composition = Some(Composition {
        primitives: vec![prims[1].clone(), prims[0].clone()],
        names,
        learn: Learn::CouplingsOnly,
    });
    let e = cross_validate(y.as_ref(), &[60], &config, &fit, &settings, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("composition"), "{e}");
}
