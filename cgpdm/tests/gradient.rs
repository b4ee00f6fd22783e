//! The analytic gradient of the whole negative log posterior against central finite differences.

mod common;

use cgpdm::{BackConstraint, Cgpdm, DynamicsWeight, Learn, Priors};

/// Checks every free parameter's derivative; returns the worst relative error.
fn check_gradient(model: &Cgpdm, learn: Learn) -> f64 {
    let mut f = model.objective_fn(learn).expect("objective");
    let x = f.initial();
    let free = f.free_indices().to_vec();
    fd_check(
        &x,
        |x, g| f.evaluate(x, g).unwrap(),
        |i| format!("parameter {i} (full index {})", free[i]),
    )
}

/// Central differences (h = 1e-5) of `f` at `x` against its analytic gradient, entry by entry
/// (relative error < 1e-5 asserted; `label` names an entry); returns the worst relative error.
fn fd_check(
    x: &[f64],
    mut f: impl FnMut(&[f64], &mut [f64]) -> f64,
    label: impl Fn(usize) -> String,
) -> f64 {
    let mut g = vec![0.0; x.len()];
    f(x, &mut g);
    let mut scratch = vec![0.0; x.len()];
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        let h = 1e-5;
        let mut xp = x.to_vec();
        xp[i] += h;
        let fp = f(&xp, &mut scratch);
        xp[i] -= 2.0 * h;
        let fm = f(&xp, &mut scratch);
        let fd = (fp - fm) / (2.0 * h);
        let err = (fd - g[i]).abs() / (1.0 + g[i].abs());
        assert!(err < 1e-5, "{}: analytic {} vs FD {fd}", label(i), g[i]);
        worst = worst.max(err);
    }
    worst
}

#[test]
fn gradient_back_constrained_linear_and_rbf() {
    // Every weight of each part's map and every other free parameter, with fixed couplings too.
    for bc in [BackConstraint::Linear, BackConstraint::Rbf { scale: 0.7 }] {
        for learn in [Learn::All, Learn::FixedCouplings] {
            let model = common::random_model(&[3, 2], 2, &[7, 6], 2, 29);
            let mut f = model.back_constrained_objective(learn, bc).unwrap();
            let x = f.initial();
            let worst = fd_check(
                &x,
                |x, g| f.evaluate(x, g).unwrap(),
                |i| format!("{bc:?}, {learn:?}: parameter {i}"),
            );
            assert!(worst < 1e-5);
            // The start reproduces the objective at latents Φ A₀, and moves with A.
            let theta = f.full_params(&x).unwrap();
            let mut g = vec![0.0; x.len()];
            let v = f.evaluate(&x, &mut g).unwrap();
            let mut plain = model.objective_fn(Learn::All).unwrap();
            let mut gf = vec![0.0; theta.len()];
            let v_full = plain.evaluate_full(&theta, &mut gf).unwrap();
            assert!(
                (v - v_full).abs() < 1e-9 * (1.0 + v.abs()),
                "{v} vs {v_full}"
            );
        }
    }
}

/// Asserts that two models' objectives differ by more than `rel` of the second's magnitude.
fn assert_objectives_differ(a: &Cgpdm, b: &Cgpdm, rel: f64) {
    let (va, vb) = (a.objective().unwrap(), b.objective().unwrap());
    assert!((va - vb).abs() > rel * (1.0 + vb.abs()), "{va} vs {vb}");
}

#[test]
fn gradient_two_parts_order_two_two_sequences() {
    let model = common::random_model(&[3, 2], 2, &[7, 6], 2, 11);
    let worst = check_gradient(&model, Learn::All);
    assert!(worst < 1e-5);
}

#[test]
fn gradient_with_noise_floor_noise_prior_and_scale_prior() {
    // Each guard alone and both together, balanced, so that every chain rule (ν_r through the
    // experts, the couplings and the latents; b v_r / s through the latents) is exercised.
    for (prior, floor, scale, coupling) in [
        (0.3, 0.0, 0.0, 0.0),
        (0.0, 0.05, 0.0, 0.0),
        (0.0, 0.0, 1.5, 0.0),
        (0.0, 0.0, 0.0, 0.7),
        (0.2, 0.1, 1.0, 0.4),
    ] {
        let model = common::random_model_with(&[3, 2], 2, &[7, 6], 2, 19, |c| {
            c.with_dynamics_weight(DynamicsWeight::Balanced)
                .with_priors(Priors {
                    noise_prior: prior,
                    noise_floor: floor,
                    scale_prior: scale,
                    coupling_prior: coupling,
                    ..Priors::legacy()
                })
        });
        let worst = check_gradient(&model, Learn::All);
        assert!(
            worst < 1e-5,
            "prior {prior}, floor {floor}, scale {scale}, coupling {coupling}: {worst}"
        );
        // The guards change the objective (they are not silently off).
        let plain =
            common::random_model_weighted(&[3, 2], 2, &[7, 6], 2, 19, DynamicsWeight::Balanced);
        assert_objectives_differ(&model, &plain, 1e-6);
    }
}

#[test]
fn the_coupling_prior_adds_its_log_normal_term() {
    // L(τ) − L(0) = τ/2 Σ_{m,r} (ln σ²_mr)², summed here from the model's current (random)
    // coupling variances.
    let tau = 0.8;
    let with = |t: f64| {
        common::random_model_with(&[3, 2], 2, &[7, 6], 2, 37, |c| {
            c.with_priors(Priors {
                coupling_prior: t,
                ..Priors::default()
            })
        })
    };
    let (a, b) = (with(tau), with(0.0));
    let mut want = 0.0;
    for row in a.couplings().variance_matrix() {
        for v in row {
            want += 0.5 * tau * v.ln() * v.ln();
        }
    }
    let got = a.objective().unwrap() - b.objective().unwrap();
    assert!(want > 0.1, "{want}");
    assert!((got - want).abs() < 1e-9 * (1.0 + want), "{got} vs {want}");
}

#[test]
fn the_noise_floor_is_the_stated_fraction_of_the_latent_variance() {
    let rho = 0.07;
    let model = common::random_model_with(&[3, 2], 2, &[7, 6], 2, 23, |c| {
        c.with_priors(Priors {
            noise_floor: rho,
            ..Priors::legacy()
        })
    });
    let plain = common::random_model(&[3, 2], 2, &[7, 6], 2, 23);
    for r in 0..2 {
        let (k, k0) = (
            model.dynamics_gram(r).unwrap(),
            plain.dynamics_gram(r).unwrap(),
        );
        // v_r from the latents by an independent two-pass formula.
        let x = model.parts()[r].latents();
        let (n, q) = (x.nrows(), x.ncols());
        let mut v = 0.0;
        for j in 0..q {
            let col: Vec<f64> = (0..n).map(|i| x[(i, j)]).collect();
            let mean = col.iter().sum::<f64>() / n as f64;
            v += col.iter().map(|c| (c - mean) * (c - mean)).sum::<f64>();
        }
        v /= (n * q) as f64;
        let nu = model.noise_floor(r).unwrap();
        assert!((nu - rho * v).abs() < 1e-12 * v, "{nu} vs {}", rho * v);
        for i in 0..k.nrows() {
            for j in 0..k.ncols() {
                let want = k0[(i, j)] + if i == j { nu } else { 0.0 };
                assert!((k[(i, j)] - want).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn gradient_balanced_two_parts_order_two() {
    // λ_1 = 4/2 = 2, λ_2 = 3/2: different weights per part, neither 1.
    let dims = [4, 3];
    let model = common::random_model_weighted(&dims, 2, &[8, 7], 2, 13, DynamicsWeight::Balanced);
    assert_eq!(model.dynamics_lambda(0), 2.0);
    assert_eq!(model.dynamics_lambda(1), 1.5);
    let worst = check_gradient(&model, Learn::All);
    assert!(worst < 1e-5);
    // The weight really changes the objective: the same parameters, unweighted, differ.
    let unit = common::random_model(&dims, 2, &[8, 7], 2, 13);
    assert_eq!(unit.params(), model.params());
    assert_objectives_differ(&model, &unit, 1e-3);
}

#[test]
fn gradient_three_parts_order_two() {
    let model = common::random_model(&[3, 2, 3], 2, &[10], 2, 5);
    check_gradient(&model, Learn::All);
}

#[test]
fn gradient_with_a_cut_expert_and_order_one() {
    let mut model = common::random_model(&[2, 3], 1, &[9], 1, 3);
    model.set_coupling(1, 0, f64::INFINITY).unwrap();
    let f = model.objective_fn(Learn::All).unwrap();
    // The cut coupling and the cut expert's kernel parameters are not free.
    let cut = model.layout().coupling_index(1, 0);
    assert!(!f.free_indices().contains(&cut));
    for i in model.layout().dynamics_pair(1, 0) {
        assert!(!f.free_indices().contains(&i));
    }
    drop(f);
    check_gradient(&model, Learn::All);
}

#[test]
fn couplings_only_and_fixed_couplings_select_complementary_parameters() {
    let model = common::random_model(&[2, 2], 1, &[8], 2, 9);
    let all = model.free_indices(Learn::All);
    let c = model.free_indices(Learn::CouplingsOnly);
    let rest = model.free_indices(Learn::FixedCouplings);
    // four coupling variances and the two parts' dynamics gains
    assert_eq!(c.len(), 4 + 2);
    assert_eq!(c.len() + rest.len(), all.len());
    assert!(c.iter().all(|i| !rest.contains(i)));
    check_gradient(&model, Learn::CouplingsOnly);
}

/// The fit of a composition on a clip: the latents with every coupling and gain, nothing of
/// the kernels; its gradient against central differences (dense, and sparse with inducing
/// inputs, with learned dynamics kernels whose hyperparameters stay held).
#[test]
fn latents_and_couplings_select_latents_couplings_and_gains_and_their_gradient_matches() {
    for sparse in [false, true] {
        let model = common::random_model_with(&[2, 2], 1, &[12], 2, 23, |c| {
            let c = c.with_dynamics_kernels(cgpdm::DynamicsKernels::Same(
                cgpdm::learned_dynamics_kernel(),
            ));
            if sparse { c.with_inducing(5) } else { c }
        });
        let lay = model.layout();
        let mut want: Vec<usize> = (0..2).flat_map(|m| lay.latents(m)).collect();
        want.extend(model.free_indices(Learn::CouplingsOnly));
        assert_eq!(model.free_indices(Learn::LatentsAndCouplings), want);
        for i in lay.dynamics_pair(0, 1).chain(lay.dynamics_pair(1, 1)) {
            assert!(!want.contains(&i), "expert parameter {i} is free");
        }
        check_gradient(&model, Learn::LatentsAndCouplings);
    }
}

/// With two threads the observation and the dynamics terms run side by side; value and
/// gradient are bit for bit those of one thread (N = 160 frames is above the threshold
/// below which both halves stay on one thread; balanced weights, so λ ≠ 1 is covered).
#[test]
fn threads_do_not_change_value_or_gradient() {
    let mut model =
        common::random_model_weighted(&[4, 3], 2, &[90, 70], 2, 17, DynamicsWeight::Balanced);
    assert!(model.n_frames() >= gpdm::model::PARALLEL_MIN_FRAMES);
    model.set_threads(gplvm::Threads::AtMost(
        std::num::NonZeroUsize::new(2).unwrap(),
    ));
    let mut f = model.objective_fn(Learn::All).unwrap();
    let x = f.initial();
    let mut g2 = vec![0.0; x.len()];
    let v2 = f.evaluate(&x, &mut g2).unwrap();
    drop(f);
    model.set_threads(gplvm::Threads::Sequential);
    let mut f = model.objective_fn(Learn::All).unwrap();
    let mut g1 = vec![0.0; x.len()];
    let v1 = f.evaluate(&x, &mut g1).unwrap();
    assert_eq!(v1.to_bits(), v2.to_bits());
    assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(g1.iter().any(|&v| v != 0.0));
}

/// Every term sparse (M_Y = 6, M_X = 5 for 13 frames), the dynamics hyperparameters learned:
/// the gradient with respect to the latents, both kinds of inducing inputs, every kernel
/// hyperparameter, the scales and the couplings.
fn sparse_config(c: cgpdm::CgpdmConfig) -> cgpdm::CgpdmConfig {
    c.with_dynamics_kernels(cgpdm::DynamicsKernels::Same(
        cgpdm::learned_dynamics_kernel(),
    ))
    .with_sparsity(cgpdm::ModelSparsity::Terms {
        observation: cgpdm::Sparsity::Inducing(6),
        dynamics: cgpdm::Sparsity::Inducing(5),
    })
}

#[test]
fn gradient_of_sparse_models_order_one_and_two() {
    for order in [1, 2] {
        let model = common::random_model_with(&[3, 2], 2, &[7, 6], order, 29, sparse_config);
        let f = model.objective_fn(Learn::All).unwrap();
        let layout = model.layout();
        for m in 0..2 {
            assert_eq!(layout.observation_inducing(m).len(), 6 * 2);
            assert_eq!(layout.dynamics_inducing(m).len(), 5 * 4 * order);
            for i in layout
                .observation_inducing(m)
                .chain(layout.dynamics_inducing(m))
                .chain(layout.dynamics_pair(m, 1 - m))
            {
                assert!(f.free_indices().contains(&i), "order {order}: {i} not free");
            }
        }
        drop(f);
        check_gradient(&model, Learn::All);
    }
}

#[test]
fn gradient_of_sparse_models_with_guards_weights_a_cut_expert_and_mixed_terms() {
    // Noise floor (in the bound's noise), noise and scale priors, balanced weights, three
    // parts with a cut expert, and dense observation terms beside sparse dynamics terms.
    let guarded = |c: cgpdm::CgpdmConfig| {
        sparse_config(c)
            .with_dynamics_weight(DynamicsWeight::Balanced)
            .with_priors(Priors {
                noise_prior: 0.2,
                noise_floor: 0.1,
                scale_prior: 1.0,
                ..Priors::legacy()
            })
    };
    let mut model = common::random_model_with(&[3, 2, 3], 2, &[14], 2, 37, guarded);
    model.set_coupling(2, 0, f64::INFINITY).unwrap();
    check_gradient(&model, Learn::All);
    check_gradient(&model, Learn::CouplingsOnly);
    let mixed = common::random_model_with(&[3, 2], 2, &[8, 7], 1, 41, |c| {
        guarded(c).with_sparsity(cgpdm::ModelSparsity::Terms {
            observation: cgpdm::Sparsity::Dense,
            dynamics: cgpdm::Sparsity::Inducing(4),
        })
    });
    check_gradient(&mixed, Learn::All);
}

#[test]
fn dynamics_gains_are_free_and_their_gradient_matches_finite_differences() {
    use cgpdm::ModelSparsity;
    for sparse in [false, true] {
        let model = common::random_model_with(&[3, 2], 2, &[9, 8], 2, 41, |c| {
            let c = c.with_dynamics_gain(true);
            if sparse {
                c.with_sparsity(ModelSparsity::inducing(6))
            } else {
                c
            }
        });
        let lay = model.layout();
        let f = model.objective_fn(Learn::All).unwrap();
        for r in 0..2 {
            assert!(f.free_indices().contains(&lay.gain_index(r)));
        }
        // the perturbed start moved the gains away from 1
        assert!(
            model
                .couplings()
                .gains()
                .iter()
                .all(|&a| (a - 1.0).abs() > 1e-4)
        );
        assert!(check_gradient(&model, Learn::All) < 1e-5);
        assert!(check_gradient(&model, Learn::CouplingsOnly) < 1e-5);
        // Fixed gains are not free, and FixedCouplings holds them with the couplings.
        let fixed =
            common::random_model_with(&[3, 2], 2, &[9, 8], 2, 41, |c| c.with_dynamics_gain(false));
        let g = fixed.objective_fn(Learn::All).unwrap();
        assert!(!g.free_indices().contains(&lay.gain_index(0)));
        let h = model.objective_fn(Learn::FixedCouplings).unwrap();
        assert!(!h.free_indices().contains(&lay.gain_index(1)));
    }
}

#[test]
fn a_dynamics_gain_is_the_same_model_as_experts_scaled_by_it() {
    // K_r = σ_r² I + a_r Σ_m ρ²_{m,r} K_{m,r}: a gain a_r on part r equals fixed gains with every
    // expert into r scaled by a_r (an independent construction through gp-kernels' scale).
    use cgpdm::{CgpdmConfig, DynamicsKernels, PartSpec};
    use gp_kernels::AnyKernel;
    let y = common::random_data(20, &[3, 3], 5);
    let parts = || {
        vec![
            PartSpec::new("a", vec![0, 1, 2], 2),
            PartSpec::new("b", vec![3, 4, 5], 2),
        ]
    };
    let gains = [0.3f64, 2.5];
    let mut with_gain = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts())).unwrap();
    let lay = with_gain.layout().clone();
    let mut theta = with_gain.params();
    for (r, a) in gains.iter().enumerate() {
        theta[lay.gain_index(r)] = a.ln();
    }
    with_gain.set_params(&theta).unwrap();
    let kernels: Vec<Vec<AnyKernel>> = (0..2)
        .map(|m| {
            (0..2)
                .map(|r| {
                    let k = with_gain.dynamics_kernel(m, r).unwrap().clone();
                    AnyKernel::scale_fixed(gains[r], k)
                })
                .collect()
        })
        .collect();
    let scaled = Cgpdm::new(
        y.as_ref(),
        CgpdmConfig::new(parts())
            .with_dynamics_gain(false)
            .with_dynamics_kernels(DynamicsKernels::PerPair(kernels)),
    )
    .unwrap();
    let (a, b) = (with_gain.objective().unwrap(), scaled.objective().unwrap());
    assert!((a - b).abs() < 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
    // and the gain matters: the model at a = 1 differs
    let plain = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts())).unwrap();
    assert_objectives_differ(&plain, &with_gain, 1e-6);
}
