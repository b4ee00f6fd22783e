//! The question behind the walking study (report.md, "Is the one-sided coupling an artefact?"):
//! in eqn. 9 the factor c_{m,r} = σ_r⁴/σ⁴_{m,r} = ρ²_{m,r} multiplies k_{m,r}, whose amplitudes
//! are learned as well. Moving the expert weights ρ_{·,r} (Σ_m ρ_{m,r} = 1) while keeping σ_r²
//! and rescaling every amplitude of k_{m,r} by (ρ_{m,r}/ρ'_{m,r})² leaves every K_r, and so the
//! likelihood, unchanged: the weights are identifiable only through the hyperprior, which then
//! changes by exactly Σ_i c_i Δθ_i. With the amplitudes held fixed the same move changes the
//! likelihood. Checked on the toy model of Fig. 3 (RBF + linear experts).

use cgpdm::{Cgpdm, FitOptions, Priors};
use xtask::toy::{TOY_STEPS, ToyRow, toy_config, toy_data};

/// A toy model fitted briefly (so that the parameters are not all at their start values).
fn model(hyperprior: bool) -> Cgpdm {
    let data = toy_data(&ToyRow::TWO_SAME, TOY_STEPS, 1);
    // No coupling prior: it charges the coupling variances themselves, which is what would
    // break the invariance measured here (the likelihood's own identifiability is the question).
    let cfg = toy_config().with_priors(Priors {
        hyperprior,
        coupling_prior: 0.0,
        ..Priors::default()
    });
    let mut m = Cgpdm::with_sequences(data.as_ref(), &[TOY_STEPS], cfg).expect("toy model");
    m.fit(&FitOptions::scg(20)).expect("toy fit");
    m
}

/// Moves the expert weights of part `r` to `new_rho` (keeping σ_r²) in `theta`; if
/// `compensate`, rescales the RBF and linear variances of every k_{m,r} so that ρ² · amplitude
/// stays the same. Returns Σ_m (Δ ln a + Δ ln b − Δ ln σ²_{m,r}), the change of Wang's
/// hyperprior Σ_i c_i θ_i (c = +1 for variances, −1 for coupling variances).
fn move_weights(
    model: &Cgpdm,
    theta: &mut [f64],
    r: usize,
    new_rho: &[f64],
    compensate: bool,
) -> f64 {
    let c = model.couplings();
    let ln_poe = c.ln_poe_variance(r);
    let layout = model.layout();
    let mut d_prior = 0.0;
    for (m, &rho_new) in new_rho.iter().enumerate() {
        let rho = c.weight(m, r);
        let k = layout.coupling_index(m, r);
        let new_ln_var = ln_poe - rho_new.ln();
        d_prior -= new_ln_var - theta[k];
        theta[k] = new_ln_var;
        if compensate {
            let pair = layout.dynamics_pair(m, r);
            // Toy kernel rbf(variance, lengthscale) + linear(variance): flat indices 0 and 2.
            for i in [pair.start, pair.start + 2] {
                let d = 2.0 * (rho / rho_new).ln();
                theta[i] += d;
                d_prior += d;
            }
        }
    }
    d_prior
}

#[test]
fn expert_weights_trade_against_amplitudes_without_changing_the_likelihood() {
    let mut m = model(false);
    let before = m.objective().expect("objective");
    let r = 1;
    let rho: Vec<f64> = (0..3).map(|k| m.couplings().weight(k, r)).collect();
    assert!((rho.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // A clearly different split: the weights of experts 0 and 2 swapped and mixed.
    let new_rho = [0.5 * rho[2] + 0.1, 0.8 * rho[1], 0.0];
    let rest = 1.0 - new_rho[0] - new_rho[1];
    let new_rho = [new_rho[0], new_rho[1], rest];
    assert!(new_rho.iter().all(|&v| v > 0.0), "{new_rho:?}");
    let mut theta = m.params();
    move_weights(&m, &mut theta, r, &new_rho, true);
    m.set_params(&theta).expect("set");
    for (k, &want) in new_rho.iter().enumerate() {
        assert!((m.couplings().weight(k, r) - want).abs() < 1e-12);
    }
    let after = m.objective().expect("objective");
    assert!(
        (after - before).abs() < 1e-8 * before.abs().max(1.0),
        "likelihood changed along the weight/amplitude direction: {before} -> {after}"
    );
}

#[test]
fn the_hyperprior_alone_sees_the_weight_amplitude_direction() {
    let mut m = model(true);
    let before = m.objective().expect("objective");
    let r = 2;
    let new_rho = [0.05, 0.15, 0.8];
    let mut theta = m.params();
    let d_prior = move_weights(&m, &mut theta, r, &new_rho, true);
    m.set_params(&theta).expect("set");
    let after = m.objective().expect("objective");
    assert!(
        d_prior.abs() > 0.01,
        "the move should change the prior ({d_prior})"
    );
    assert!(
        (after - before - d_prior).abs() < 1e-8 * before.abs().max(1.0),
        "objective change {} is not the hyperprior change {d_prior}",
        after - before
    );
}

#[test]
fn with_fixed_amplitudes_the_weights_change_the_likelihood() {
    let mut m = model(false);
    let before = m.objective().expect("objective");
    let mut theta = m.params();
    move_weights(&m, &mut theta, 0, &[0.2, 0.3, 0.5], false);
    m.set_params(&theta).expect("set");
    let after = m.objective().expect("objective");
    assert!(
        (after - before).abs() > 1e-3,
        "weights should matter when the amplitudes cannot compensate: {before} -> {after}"
    );
}
