//! With one part, the CGPDM is a GPDM whose dynamics kernel has a white term σ² = σ²_{1,1}
//! (eqns. 6-9 with M = 1: σ_1² = σ²_{1,1}, K_1 = σ² I + K_{1,1}). Objective and gradient must
//! agree with the `gpdm` crate's, computed by independent code, to 1e-10 — also for the
//! balanced models (CGPDM λ_1 = D_1/q_1, GPDM `DynamicsWeight::Balanced` λ = D/q).

mod common;

use cgpdm::{Cgpdm, CgpdmConfig, DynamicsKernels, Learn, PartSpec};
use faer::Mat;
use gp_kernels::{AnyKernel, Kernel};
use gpdm::{DynamicsWeight, Gpdm, GpdmParts, Sequences};
use gplvm::Hyperprior;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-10 * (1.0 + a.abs().max(b.abs()))
}

fn check(order: usize, lengths: &[usize], learn_w: bool, hyperprior: bool, seed: u64) {
    check_weighted(order, lengths, learn_w, hyperprior, seed, false);
}

fn check_weighted(
    order: usize,
    lengths: &[usize],
    learn_w: bool,
    hyperprior: bool,
    seed: u64,
    balanced: bool,
) {
    let n: usize = lengths.iter().sum();
    let (d, q) = (4, 2);
    let y = common::random_data(n, &[d], seed);
    let obs = AnyKernel::rbf(1.3, 0.9) + AnyKernel::bias(0.2) + AnyKernel::white(0.05);
    let expert = AnyKernel::rbf(0.8, 1.2) + AnyKernel::linear(0.4);
    let sigma2 = 0.07;
    let mut spec = PartSpec::new("only", (0..d).collect(), q).with_observation_kernel(obs.clone());
    if learn_w {
        spec = spec.with_scales();
    }
    let config = CgpdmConfig::new(vec![spec])
        .with_order(order)
        .with_dynamics_kernels(DynamicsKernels::Same(expert.clone()))
        .with_initial_coupling(sigma2)
        .with_dynamics_weight(if balanced {
            cgpdm::DynamicsWeight::Balanced
        } else {
            cgpdm::DynamicsWeight::Unit
        })
        .with_priors(cgpdm::Priors {
            initial_variance: 0.8,
            hyperprior,
            ..cgpdm::Priors::legacy()
        });
    let mut c = Cgpdm::new(y.as_ref(), lengths, config).unwrap();

    // Random latents and scales, written into both models.
    let mut rng = StdRng::seed_from_u64(seed + 100);
    let x = Mat::from_fn(n, q, |_, _| rng.random::<f64>() * 2.0 - 1.0);
    let w: Vec<f64> = (0..d).map(|_| 0.5 + rng.random::<f64>()).collect();
    let mut theta = c.params();
    let lay = c.layout().clone();
    for j in 0..q {
        for i in 0..n {
            theta[lay.latents(0).start + j * n + i] = x[(i, j)];
        }
    }
    if learn_w {
        for (t, w) in theta[lay.scales(0)].iter_mut().zip(&w) {
            *t = w.ln();
        }
    }
    c.set_params(&theta).unwrap();

    let part = &c.parts()[0];
    let g = Gpdm::from_parts(GpdmParts {
        y_centered: part.data().to_owned(),
        mean: part.mean().to_vec(),
        x: x.clone(),
        observation_kernel: obs.clone(),
        dynamics_kernel: expert.clone() + AnyKernel::white(sigma2),
        w: learn_w.then(|| w.clone()),
        sequences: Sequences::new(lengths.to_vec(), n, order).unwrap(),
        order,
        hyperprior: if hyperprior {
            Hyperprior::Wang
        } else {
            Hyperprior::Flat
        },
        dynamics_weight: if balanced {
            DynamicsWeight::Balanced
        } else {
            DynamicsWeight::Unit
        },
        initial_prior_variance: 0.8,
    })
    .unwrap();

    // Values.
    let mut fc = c.objective(Learn::All).unwrap();
    let tc = c.params();
    let mut gc = vec![0.0; tc.len()];
    let vc = fc.evaluate_full(&tc, &mut gc).unwrap();
    let mut fg = g.objective_fn().unwrap();
    let tg = g.params();
    let mut gg = vec![0.0; tg.len()];
    let vg = fg.evaluate(&tg, &mut gg).unwrap();
    assert!(close(vc, vg), "objective: CGPDM {vc} vs GPDM {vg}");

    // Gradients, matched by meaning. GPDM layout: X (column-major), θ_Y, θ_X (expert's then the
    // white variance), ln w. CGPDM layout: X^1, θ_Y, ln w, θ_{1,1}, ln σ²_{1,1}.
    let nq = n * q;
    let (ny, nx) = (obs.n_params(), expert.n_params());
    let mut pairs: Vec<(usize, usize, String)> = Vec::new();
    for i in 0..nq {
        pairs.push((lay.latents(0).start + i, i, format!("latent {i}")));
    }
    for i in 0..ny {
        pairs.push((
            lay.observation(0).start + i,
            nq + i,
            format!("observation θ {i}"),
        ));
    }
    for i in 0..nx {
        pairs.push((
            lay.dynamics_pair(0, 0).start + i,
            nq + ny + i,
            format!("dynamics θ {i}"),
        ));
    }
    pairs.push((
        lay.coupling_index(0, 0),
        nq + ny + nx,
        "ln σ² vs white variance".into(),
    ));
    if learn_w {
        for i in 0..d {
            pairs.push((
                lay.scales(0).start + i,
                nq + ny + nx + 1 + i,
                format!("ln w {i}"),
            ));
        }
    }
    assert_eq!(pairs.len(), tg.len(), "every GPDM parameter is matched");
    assert_eq!(pairs.len(), tc.len(), "every CGPDM parameter is matched");
    for (ic, ig, what) in pairs {
        assert_eq!(
            tc[ic].to_bits(),
            tg[ig].to_bits(),
            "{what}: parameters differ"
        );
        assert!(
            close(gc[ic], gg[ig]),
            "{what}: CGPDM {} vs GPDM {}",
            gc[ic],
            gg[ig]
        );
    }
}

#[test]
fn one_part_equals_gpdm_order_two_with_hyperprior() {
    check(2, &[12], false, true, 1);
}

#[test]
fn one_part_equals_gpdm_order_one_two_sequences_with_scales() {
    check(1, &[8, 7], true, true, 2);
}

#[test]
fn one_part_equals_gpdm_order_two_two_sequences_flat_prior() {
    check(2, &[9, 6], true, false, 3);
}

#[test]
fn balanced_one_part_equals_balanced_gpdm_order_two_with_hyperprior() {
    check_weighted(2, &[12], false, true, 4, true);
}

#[test]
fn balanced_one_part_equals_balanced_gpdm_order_one_two_sequences_with_scales() {
    check_weighted(1, &[8, 7], true, true, 5, true);
}

/// Only the dynamics term is weighted, so the objective is affine in λ: with the balanced
/// CGPDM L(2) (λ = D/q = 4/2), the plain CGPDM L(1) and the GPDM with a custom λ = 1.5 at the
/// same parameters, L(1.5) − L(1) = ½ [L(2) − L(1)], and L(2) ≠ L(1).
#[test]
fn balanced_objective_is_linear_in_the_weight() {
    let (d, q, n) = (4, 2, 12);
    let y = common::random_data(n, &[d], 6);
    let build = |balanced: bool| {
        // The first releases' settings: Wang's hyperprior, as in the GPDM below.
        let config = CgpdmConfig::legacy(vec![PartSpec::new("only", (0..d).collect(), q)])
            .with_order(2)
            .with_dynamics_weight(if balanced {
                cgpdm::DynamicsWeight::Balanced
            } else {
                cgpdm::DynamicsWeight::Unit
            });
        Cgpdm::new(y.as_ref(), &[n], config).unwrap()
    };
    let (cb, cu) = (build(true), build(false));
    let (vb, vu) = (cb.objective_value().unwrap(), cu.objective_value().unwrap());
    assert!(
        (vb - vu).abs() > 1e-3,
        "balancing changed nothing: {vb} vs {vu}"
    );
    // The same model as a GPDM with λ = 1.5: L(1.5) − L(1) = ½ [L(2) − L(1)].
    let part = &cu.parts()[0];
    let g = Gpdm::from_parts(GpdmParts {
        y_centered: part.data().to_owned(),
        mean: part.mean().to_vec(),
        x: part.latents().to_owned(),
        observation_kernel: part.observation_kernel().clone(),
        dynamics_kernel: cu.dynamics_kernel(0, 0).unwrap().clone()
            + AnyKernel::white(cu.couplings().variance(0, 0).unwrap()),
        w: None,
        sequences: Sequences::new(vec![n], n, 2).unwrap(),
        order: 2,
        hyperprior: Hyperprior::Wang,
        dynamics_weight: DynamicsWeight::Custom(1.5),
        initial_prior_variance: 1.0,
    })
    .unwrap();
    let mut fg = g.objective_fn().unwrap();
    let tg = g.params();
    let mut gg = vec![0.0; tg.len()];
    let v15 = fg.evaluate(&tg, &mut gg).unwrap();
    assert!(
        close(v15 - vu, 0.5 * (vb - vu)),
        "L(1.5) - L(1) = {} vs (L(2) - L(1))/2 = {}",
        v15 - vu,
        0.5 * (vb - vu)
    );
}
