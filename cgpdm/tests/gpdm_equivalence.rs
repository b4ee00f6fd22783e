//! With one part, the CGPDM is a GPDM whose dynamics kernel has a white term σ² = σ²_{1,1}
//! (eqns. 6-9 with M = 1: σ_1² = σ²_{1,1}, K_1 = σ² I + K_{1,1}), also for the balanced
//! models (CGPDM λ_1 = D_1/q_1, GPDM `DynamicsWeight::Balanced` λ = D/q). Checked twice:
//!
//! - against [`dense_reference`], written here from the equations alone: it centres the data,
//!   builds the kernel matrices entry by entry from the kernels' formulas and the lagged
//!   input/output pairs from the sequence lengths, and evaluates the Gaussian terms with its own
//!   Cholesky factorisation; nothing of gp-kernels, gplvm, gpdm or cgpdm is used but the
//!   parameter vector's documented layout. The CGPDM's value must agree with it to 1e-10, its
//!   gradient with the reference's central differences to 1e-6;
//! - against the `gpdm` crate's GPDM, value and gradient to 1e-10, parameter by parameter. The
//!   two crates share their Gaussian term (`gplvm::gaussian::GaussianTerm`) and lagged index
//!   (`gpdm::LaggedIndex`), so this half checks that the coupling, the parameter layout and
//!   the weighting reduce to the GPDM's, not the shared algebra.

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

// ---- the independent dense reference -------------------------------------------------------

/// K = L Lᵀ (Cholesky-Banachiewicz); K must be symmetric positive definite.
fn cholesky(k: &Mat<f64>) -> Mat<f64> {
    let n = k.nrows();
    let mut l = Mat::<f64>::zeros(n, n);
    for i in 0..n {
        for j in 0..=i {
            let mut s = k[(i, j)];
            for c in 0..j {
                s -= l[(i, c)] * l[(j, c)];
            }
            l[(i, j)] = if i == j {
                assert!(s > 0.0, "K is not positive definite at pivot {i}");
                s.sqrt()
            } else {
                s / l[(j, j)]
            };
        }
    }
    l
}

/// The negative log density of the columns of Y under N(0, K), column c scaled by w_c:
/// D/2 ln|K| + ½ Σ_c w_c² y_cᵀ K⁻¹ y_c − N Σ_c ln w_c + N D/2 ln 2π, with y_cᵀK⁻¹y_c = |L⁻¹y_c|².
fn gaussian_nll(k: &Mat<f64>, y: &Mat<f64>, w: &[f64]) -> f64 {
    let (n, d) = (y.nrows(), y.ncols());
    let l = cholesky(k);
    let logdet: f64 = (0..n).map(|i| 2.0 * l[(i, i)].ln()).sum();
    let mut quad = 0.0;
    for c in 0..d {
        let mut z = vec![0.0; n];
        for i in 0..n {
            let mut s = y[(i, c)];
            for j in 0..i {
                s -= l[(i, j)] * z[j];
            }
            z[i] = s / l[(i, i)];
        }
        quad += w[c] * w[c] * z.iter().map(|v| v * v).sum::<f64>();
    }
    let ln_2pi = (2.0 * std::f64::consts::PI).ln();
    0.5 * d as f64 * logdet + 0.5 * quad - n as f64 * w.iter().map(|v| v.ln()).sum::<f64>()
        + 0.5 * (n * d) as f64 * ln_2pi
}

/// The model's settings, as the reference needs them.
struct Setting<'a> {
    y: &'a Mat<f64>,
    lengths: &'a [usize],
    order: usize,
    q: usize,
    learn_w: bool,
    hyperprior: bool,
    balanced: bool,
    initial_variance: f64,
}

/// The one-part CGPDM's negative log posterior at `theta` (the CGPDM's parameter vector, read
/// through its documented layout: latents column-major, then logarithms of the kernels'
/// variances and length-scales, of the coupling variance and of the scales), by the equations:
///
/// - observation term, the Gaussian of the centred data Ŷ under K_Y = k_Y(X, X), scaled by w;
/// - dynamics term, λ times the Gaussian of the outputs x_t under
///   K_X = k_X(Z, Z) + σ² I, z_t = (x_{t−1}, …, x_{t−order}), for every t at least `order`
///   frames into its sequence (λ = 1, or D/q when balanced);
/// - the first `order` frames of each sequence under N(0, ε² I);
/// - Wang's hyperprior Σ ln α on α = (variances, 1/length-scales², biases, 1/noise variances).
///
/// k_Y = σ_y² exp(−r²/2ℓ_y²) + b_y + σ_n² δ and k_X = σ_x² exp(−r²/2ℓ_x²) + a_x zᵀz', the
/// kernels of [`check_weighted`].
fn dense_reference(s: &Setting<'_>, theta: &[f64], lay: &cgpdm::Layout) -> f64 {
    let (n, d, q) = (s.y.nrows(), s.y.ncols(), s.q);
    let x = Mat::from_fn(n, q, |i, j| theta[lay.latents(0).start + j * n + i]);
    let o = lay.observation(0).start;
    let (vy, ly, by, ny) = (
        theta[o].exp(),
        theta[o + 1].exp(),
        theta[o + 2].exp(),
        theta[o + 3].exp(),
    );
    let e = lay.dynamics_pair(0, 0).start;
    let (vx, lx, ax) = (theta[e].exp(), theta[e + 1].exp(), theta[e + 2].exp());
    let sigma2 = theta[lay.coupling_index(0, 0)].exp();
    let w: Vec<f64> = if s.learn_w {
        theta[lay.scales(0)].iter().map(|t| t.exp()).collect()
    } else {
        vec![1.0; d]
    };

    let centred = Mat::from_fn(n, d, |i, c| {
        s.y[(i, c)] - (0..n).map(|r| s.y[(r, c)]).sum::<f64>() / n as f64
    });
    let sq_dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
    let row = |t: usize| (0..q).map(|c| x[(t, c)]).collect::<Vec<f64>>();
    let ky = Mat::from_fn(n, n, |i, j| {
        let r2: f64 = sq_dist(&row(i), &row(j));
        vy * (-0.5 * r2 / (ly * ly)).exp() + by + if i == j { ny } else { 0.0 }
    });

    // Lagged pairs and initial frames, sequence by sequence.
    let (mut outputs, mut initial) = (Vec::new(), Vec::new());
    let mut start = 0;
    for &len in s.lengths {
        initial.extend(start..start + s.order);
        outputs.extend(start + s.order..start + len);
        start += len;
    }
    let z = |t: usize| {
        (1..=s.order)
            .flat_map(|lag| row(t - lag))
            .collect::<Vec<f64>>()
    };
    let kx = Mat::from_fn(outputs.len(), outputs.len(), |a, b| {
        let (za, zb) = (z(outputs[a]), z(outputs[b]));
        let dot: f64 = za.iter().zip(&zb).map(|(u, v)| u * v).sum();
        vx * (-0.5 * sq_dist(&za, &zb) / (lx * lx)).exp()
            + ax * dot
            + if a == b { sigma2 } else { 0.0 }
    });
    let x_out = Mat::from_fn(outputs.len(), q, |a, c| x[(outputs[a], c)]);
    let lambda = if s.balanced { d as f64 / q as f64 } else { 1.0 };

    let eps2 = s.initial_variance;
    let initial_prior = initial
        .iter()
        .map(|&t| row(t).iter().map(|v| v * v).sum::<f64>())
        .sum::<f64>()
        / (2.0 * eps2)
        + 0.5 * (initial.len() * q) as f64 * ((2.0 * std::f64::consts::PI).ln() + eps2.ln());
    let hyper = if s.hyperprior {
        (vy.ln() - 2.0 * ly.ln() + by.ln() - ny.ln()) + (vx.ln() - 2.0 * lx.ln() + ax.ln())
            - sigma2.ln()
    } else {
        0.0
    };
    gaussian_nll(&ky, &centred, &w)
        + lambda * gaussian_nll(&kx, &x_out, &vec![1.0; q])
        + initial_prior
        + hyper
}

// ---- the checks ------------------------------------------------------------------------------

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
        .with_dynamics_gain(false)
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
    let mut c = Cgpdm::with_sequences(y.as_ref(), lengths, config).unwrap();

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

    // The library's own conversion gives this GPDM, parameter for parameter.
    let converted = c.to_gpdm().unwrap();
    let (pa, pb) = (converted.free_params(), g.free_params());
    assert_eq!(pa.len(), pb.len());
    for (k, (a, b)) in pa.iter().zip(&pb).enumerate() {
        assert!(close(*a, *b), "Cgpdm::to_gpdm parameter {k}: {a} vs {b}");
    }
    assert_eq!(converted.sequences(), g.sequences());
    assert_eq!(converted.dynamics_weight(), g.dynamics_weight());
    assert_eq!(converted.hyperprior(), g.hyperprior());
    assert!(close(
        converted.objective().unwrap(),
        g.objective().unwrap()
    ));

    // Values.
    let mut fc = c.objective_fn(Learn::All).unwrap();
    let tc = c.params();
    let mut gc = vec![0.0; tc.len()];
    let vc = fc.evaluate_full(&tc, &mut gc).unwrap();

    // The independent dense reference: the value, and the gradient by central differences.
    let setting = Setting {
        y: &y,
        lengths,
        order,
        q,
        learn_w,
        hyperprior,
        balanced,
        initial_variance: 0.8,
    };
    let vr = dense_reference(&setting, &tc, &lay);
    assert!(
        close(vc, vr),
        "objective: CGPDM {vc} vs dense reference {vr}"
    );
    let h = 1e-5;
    for k in 0..tc.len() {
        let (mut tp, mut tm) = (tc.clone(), tc.clone());
        tp[k] += h;
        tm[k] -= h;
        let fd = (dense_reference(&setting, &tp, &lay) - dense_reference(&setting, &tm, &lay))
            / (2.0 * h);
        assert!(
            (fd - gc[k]).abs() <= 1e-6 * (1.0 + gc[k].abs()),
            "parameter {k}: CGPDM gradient {} vs the reference's central difference {fd}",
            gc[k]
        );
    }

    // The GPDM crate's model.
    let mut fg = g.objective_fn().unwrap();
    let tg = g.free_params();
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
    // The CGPDM vector also holds the place of the dynamics gain, fixed at 1 here (the paper's
    // model): nothing in the objective reads it, so its gradient is 0.
    assert_eq!(
        pairs.len() + 1,
        tc.len(),
        "every CGPDM parameter but the fixed gain is matched"
    );
    assert_eq!(gc[lay.gain_index(0)], 0.0, "the fixed gain's gradient");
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
fn only_a_one_part_model_without_the_extra_priors_converts_to_a_gpdm() {
    let y = common::random_data(12, &[4], 5);
    let one = || vec![PartSpec::new("only", (0..4).collect(), 2)];
    // The default priors include the latent-scale prior, which a GPDM does not have.
    let c = Cgpdm::new(y.as_ref(), CgpdmConfig::new(one())).unwrap();
    assert!(matches!(
        c.to_gpdm(),
        Err(cgpdm::CgpdmError::InvalidSetting { name: "priors", .. })
    ));
    // So does a log-normal prior on the coupling variance σ²_11, alone.
    let coupling_prior = CgpdmConfig::legacy(one()).with_priors(cgpdm::Priors {
        coupling_prior: 1.0,
        ..cgpdm::Priors::legacy()
    });
    let c = Cgpdm::new(y.as_ref(), coupling_prior).unwrap();
    assert!(matches!(
        c.to_gpdm(),
        Err(cgpdm::CgpdmError::InvalidSetting { name: "priors", .. })
    ));
    // A learned dynamics gain has no GPDM counterpart either.
    let gain = Cgpdm::new(
        y.as_ref(),
        CgpdmConfig::legacy(one()).with_dynamics_gain(true),
    )
    .unwrap();
    assert!(matches!(
        gain.to_gpdm(),
        Err(cgpdm::CgpdmError::InvalidSetting {
            name: "dynamics_gain",
            ..
        })
    ));
    let c = Cgpdm::new(y.as_ref(), CgpdmConfig::legacy(one())).unwrap();
    let g = c.to_gpdm().unwrap();
    assert!(close(g.objective().unwrap(), c.objective().unwrap()));
    let two = vec![
        PartSpec::new("a", vec![0, 1], 1),
        PartSpec::new("b", vec![2, 3], 1),
    ];
    let c = Cgpdm::new(y.as_ref(), CgpdmConfig::legacy(two)).unwrap();
    assert!(matches!(
        c.to_gpdm(),
        Err(cgpdm::CgpdmError::InvalidSetting { name: "parts", .. })
    ));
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
        Cgpdm::with_sequences(y.as_ref(), &[n], config).unwrap()
    };
    let (cb, cu) = (build(true), build(false));
    let (vb, vu) = (cb.objective().unwrap(), cu.objective().unwrap());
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
    let tg = g.free_params();
    let mut gg = vec![0.0; tg.len()];
    let v15 = fg.evaluate(&tg, &mut gg).unwrap();
    assert!(
        close(v15 - vu, 0.5 * (vb - vu)),
        "L(1.5) - L(1) = {} vs (L(2) - L(1))/2 = {}",
        v15 - vu,
        0.5 * (vb - vu)
    );
}
