//! Small random models shared by the integration tests.
#![allow(dead_code)]

use cgpdm::{Cgpdm, CgpdmConfig, Couplings, DynamicsWeight, FitOptions, PartSpec};
use faer::Mat;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Smooth random data: part m, column d is a sum of two sines with random phases plus noise.
pub fn random_data(n: usize, dims: &[usize], seed: u64) -> Mat<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let total: usize = dims.iter().sum();
    let phases: Vec<(f64, f64)> = (0..total)
        .map(|_| (rng.random::<f64>() * 6.0, rng.random::<f64>() * 6.0))
        .collect();
    Mat::from_fn(n, total, |i, j| {
        let t = i as f64 * 0.4;
        let (a, b) = phases[j];
        (t + a).sin() + 0.5 * (2.0 * t + b).sin() + 0.05 * ((i * 31 + j * 17) % 7) as f64
    })
}

/// A model with `dims[m]` data columns and latent dimension `q` per part, built from random
/// data, then latents perturbed and couplings set to distinct values so no symmetry hides a
/// wrong gradient.
pub fn random_model(dims: &[usize], q: usize, lengths: &[usize], order: usize, seed: u64) -> Cgpdm {
    random_model_weighted(dims, q, lengths, order, seed, DynamicsWeight::Unit)
}

/// [`random_model`] with dynamics weight `weight`.
pub fn random_model_weighted(
    dims: &[usize],
    q: usize,
    lengths: &[usize],
    order: usize,
    seed: u64,
    weight: DynamicsWeight,
) -> Cgpdm {
    random_model_with(dims, q, lengths, order, seed, |c| {
        c.with_dynamics_weight(weight)
    })
}

/// [`random_model`] with its configuration changed by `settings` before the model is built.
pub fn random_model_with(
    dims: &[usize],
    q: usize,
    lengths: &[usize],
    order: usize,
    seed: u64,
    settings: impl FnOnce(CgpdmConfig) -> CgpdmConfig,
) -> Cgpdm {
    let n: usize = lengths.iter().sum();
    let y = random_data(n, dims, seed);
    let mut at = 0;
    let parts = dims
        .iter()
        .enumerate()
        .map(|(m, &d)| {
            let cols = (at..at + d).collect();
            at += d;
            let spec = PartSpec::new(format!("part{m}"), cols, q);
            if m == 0 { spec.with_scales() } else { spec }
        })
        .collect();
    let config = settings(CgpdmConfig::new(parts).with_order(order));
    let mut model = Cgpdm::with_sequences(y.as_ref(), lengths, config).expect("model");
    let mut rng = StdRng::seed_from_u64(seed + 1);
    let mut theta = model.params();
    for v in theta.iter_mut() {
        *v += 0.1 * (rng.random::<f64>() - 0.5);
    }
    model.set_params(&theta).expect("perturbed parameters");
    let m = dims.len();
    let variances: Vec<Vec<f64>> = (0..m)
        .map(|a| {
            (0..m)
                .map(|b| 0.5 + 0.3 * a as f64 + 0.7 * b as f64 + 0.2 * ((a * b) % 3) as f64)
                .collect()
        })
        .collect();
    model
        .set_couplings(Couplings::from_variances(&variances).expect("couplings"))
        .expect("set couplings");
    model
}

/// 100 frames of one sinusoid of period 25 frames in four channels: channel c at phase
/// `phase` + 0.8 c with amplitude 1 + 0.2 c.
pub fn sinusoid(phase: f64) -> Mat<f64> {
    Mat::from_fn(100, 4, |t, c| {
        let w = 2.0 * std::f64::consts::PI / 25.0;
        (w * t as f64 + phase + 0.8 * c as f64).sin() * (1.0 + 0.2 * c as f64)
    })
}

/// The [`sinusoid`] of `phase` as two parts, `a` (channels 0, 1) and `b` (2, 3), of latent
/// dimension 2, fitted by 40 SCG iterations (deterministic).
pub fn fitted_two_part_sinusoid(phase: f64) -> Cgpdm {
    let y = sinusoid(phase);
    let specs = vec![
        PartSpec::new("a", vec![0, 1], 2),
        PartSpec::new("b", vec![2, 3], 2),
    ];
    let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(specs)).unwrap();
    model.fit(&FitOptions::scg(40)).unwrap();
    model
}
