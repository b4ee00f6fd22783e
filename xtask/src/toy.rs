//! The toy experiment of Fig. 3 (section 5 of the paper): three parts, each observing three
//! noisy sine waves of one frequency, learned by a coupled second-order GPDM.
//!
//! The data: 50 time steps; wave j = 0, 1, 2 of part m is
//! `A_j sin(2π f_m t / 50 + φ_m + 2π j/3) + ε`, amplitudes A = (1, 2, 3), ε ~ N(0, 0.1²) (seeded),
//! with frequency f_m (cycles per 50 steps) and phase φ_m per part ([`ToyRow`]).
//! The model: 2-D latents per part, order 2, RBF + linear dynamics kernels
//! ([`toy_config`]). This module (experiment code, not part of the `cgpdm` library) is shared by the toy
//! tests, the `toy` example and `cargo xtask paper`.

use faer::Mat;
use gp_kernels::AnyKernel;
use gp_optim::Observer;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use cgpdm::{
    Cgpdm, CgpdmConfig, CgpdmError, DynamicsKernels, FitOptions, FitReport, InitialState, PartSpec,
};

/// Number of time steps of the toy data.
pub const TOY_STEPS: usize = 50;
/// Amplitudes of the three waves of every part.
pub const TOY_AMPLITUDES: [f64; 3] = [1.0, 2.0, 3.0];
/// Standard deviation of the observation noise.
pub const TOY_NOISE_SD: f64 = 0.1;

/// One row of Fig. 3: the frequency and phase of each of the three parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToyRow {
    /// Short name (`"a"`, `"b"`).
    pub name: &'static str,
    /// Frequency of each part, in cycles per 50 steps.
    pub frequencies: [f64; 3],
    /// Phase of each part (radians), added to the per-wave phases 2π j/3.
    pub phases: [f64; 3],
}

impl ToyRow {
    /// Fig. 3 left (panels A-C): all three parts of different frequencies (2, 3 and 5 cycles:
    /// no part's phase is a function of another's over the training window).
    pub const ALL_DIFFERENT: ToyRow = ToyRow {
        name: "a",
        frequencies: [2.0, 3.0, 5.0],
        phases: [0.0, 0.0, 0.0],
    };
    /// Fig. 3 right (panels D-F): parts 2 and 3 (E, F) of the same frequency with phases shifted
    /// by 1 rad, part 1 (D) of a different frequency.
    pub const TWO_SAME: ToyRow = ToyRow {
        name: "b",
        frequencies: [2.0, 3.0, 3.0],
        phases: [0.0, 0.0, 1.0],
    };
}

/// The observations of one row (`steps` × 9: part m has columns 3m, 3m+1, 3m+2), with noise
/// drawn from a [`StdRng`] seeded with `seed`. `steps > 50` continues the same noise-free waves
/// (for comparing continuations).
pub fn toy_data(row: &ToyRow, steps: usize, seed: u64) -> Mat<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut y = Mat::zeros(steps, 9);
    for t in 0..steps {
        for m in 0..3 {
            for j in 0..3 {
                let phase =
                    2.0 * std::f64::consts::PI * (row.frequencies[m] * t as f64 / TOY_STEPS as f64)
                        + row.phases[m]
                        + 2.0 * std::f64::consts::PI * j as f64 / 3.0;
                let e: f64 = rng.sample(StandardNormal);
                y[(t, 3 * m + j)] = TOY_AMPLITUDES[j] * phase.sin() + TOY_NOISE_SD * e;
            }
        }
    }
    y
}

/// The noise-free waves of one row (`steps` × 9), for measuring reproduction errors.
pub fn toy_clean(row: &ToyRow, steps: usize) -> Mat<f64> {
    Mat::from_fn(steps, 9, |t, c| {
        let (m, j) = (c / 3, c % 3);
        let phase = 2.0 * std::f64::consts::PI * (row.frequencies[m] * t as f64 / TOY_STEPS as f64)
            + row.phases[m]
            + 2.0 * std::f64::consts::PI * j as f64 / 3.0;
        TOY_AMPLITUDES[j] * phase.sin()
    })
}

/// The dynamics kernel of the toy experiment: RBF + linear, as in the paper.
pub fn toy_dynamics_kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(1.0)
}

/// The model of the toy experiment: three parts (`"A"`, `"B"`, `"C"` of three columns each),
/// 2-D latents, order 2, [`toy_dynamics_kernel`] (hyperparameters learned) for every pair, the
/// default priors but no coupling prior (τ = 0), no dynamics gain (a_r = 1), fitted with free
/// latents ([`run_toy`]): the paper's model. With the library's back-constraint and coupling prior the 300-iteration toy
/// fit passes the data noise into the latents of these three-column parts (continuation RMSE
/// against the clean waves 0.16-0.32 for noise seeds 1-3, against 0.05-0.07 free; seed 2, row a,
/// drifts in phase either way), and τ = 1 loses row b's E-F pattern for seed 3.
pub fn toy_config() -> CgpdmConfig {
    let parts = (0..3)
        .map(|m| PartSpec::new(["P1", "P2", "P3"][m], vec![3 * m, 3 * m + 1, 3 * m + 2], 2))
        .collect();
    CgpdmConfig::new(parts)
        .with_dynamics_gain(false)
        .with_order(2)
        .with_dynamics_kernels(DynamicsKernels::Same(toy_dynamics_kernel()))
        .with_priors(cgpdm::Priors {
            coupling_prior: 0.0,
            ..cgpdm::Priors::default()
        })
}

/// Default number of SCG iterations of the toy fit.
pub const TOY_ITERATIONS: usize = 300;

/// A fitted toy row and its numbers.
#[derive(Debug, Clone)]
pub struct ToyResult {
    /// The row.
    pub row: ToyRow,
    /// The training data (50 × 9).
    pub data: Mat<f64>,
    /// The fitted model.
    pub model: Cgpdm,
    /// The fit's report.
    pub report: FitReport,
    /// Mean roll-out of `2 × 50` frames from the training start (the first 50 reproduce, the
    /// rest continue).
    pub rollout: Mat<f64>,
    /// RMSE of the roll-out's first 50 frames against the training data, per part.
    pub reproduction_rmse: [f64; 3],
    /// RMSE of the roll-out's first 50 frames against the training data, all parts together.
    pub reproduction_rmse_all: f64,
    /// Per part, RMS of the continuation (frames 50-99) over RMS of the reproduction
    /// (frames 0-49) of the roll-out: near 1 when the continuation neither decays nor diverges.
    pub continuation_rms_ratio: [f64; 3],
    /// RMSE of the continuation (frames 50-99) against the noise-free waves continued
    /// ([`toy_clean`]), all parts together: small when the continuation also keeps the phase.
    pub continuation_rmse_clean: f64,
}

impl ToyResult {
    /// The learned relative coupling matrix σ²_{r,r}/σ²_{m,r} (row m drives column r).
    pub fn relative_coupling(&self) -> Vec<Vec<f64>> {
        self.model.learned_couplings().relative_matrix()
    }
}

/// Runs one row of the experiment: data with noise seed `seed`, model of [`toy_config`], joint
/// SCG fit of `iterations` iterations with free latents (no back-constraint), then a mean roll-out of 100 frames from the training start.
///
/// # Errors
/// Any error of fitting or generating.
pub fn run_toy(
    row: &ToyRow,
    seed: u64,
    iterations: usize,
    observer: &mut impl Observer,
) -> Result<ToyResult, CgpdmError> {
    run_toy_with(row, seed, iterations, toy_config(), observer)
}

/// [`run_toy`] with the model settings `config` instead of [`toy_config`] (for example
/// `toy_config().with_inducing(16)`, a sparse CGPDM).
///
/// # Errors
/// Any error of building, fitting or generating.
pub fn run_toy_with(
    row: &ToyRow,
    seed: u64,
    iterations: usize,
    config: CgpdmConfig,
    observer: &mut impl Observer,
) -> Result<ToyResult, CgpdmError> {
    let data = toy_data(row, TOY_STEPS, seed);
    let mut model = Cgpdm::with_sequences(data.as_ref(), &[TOY_STEPS], config)?;
    let report = model.fit_observed(
        &FitOptions::scg(iterations).with_back_constraint(None),
        observer,
    )?;
    let initial = vec![InitialState::training_start(0); 3];
    let out = model.rollout_mean(&initial, 2 * TOY_STEPS)?;
    let mut rollout = Mat::zeros(2 * TOY_STEPS, 9);
    let clean = toy_clean(row, 2 * TOY_STEPS);
    let mut reproduction_rmse = [0.0; 3];
    let mut continuation_rms_ratio = [0.0; 3];
    let (mut ss_all, mut ss_cont) = (0.0, 0.0);
    for m in 0..3 {
        let y = &out.observations[m];
        let (mut ss, mut first, mut second) = (0.0, 0.0, 0.0);
        for t in 0..2 * TOY_STEPS {
            for j in 0..3 {
                let v = y[(t, j)];
                rollout[(t, 3 * m + j)] = v;
                let centred = v - model.parts()[m].mean()[j];
                if t < TOY_STEPS {
                    let d = v - data[(t, 3 * m + j)];
                    ss += d * d;
                    first += centred * centred;
                } else {
                    let d = v - clean[(t, 3 * m + j)];
                    ss_cont += d * d;
                    second += centred * centred;
                }
            }
        }
        ss_all += ss;
        reproduction_rmse[m] = (ss / (3 * TOY_STEPS) as f64).sqrt();
        continuation_rms_ratio[m] = (second / first).sqrt();
    }
    let reproduction_rmse_all = (ss_all / (9 * TOY_STEPS) as f64).sqrt();
    let continuation_rmse_clean = (ss_cont / (9 * TOY_STEPS) as f64).sqrt();
    Ok(ToyResult {
        row: *row,
        data,
        model,
        report,
        rollout,
        reproduction_rmse,
        reproduction_rmse_all,
        continuation_rms_ratio,
        continuation_rmse_clean,
    })
}
