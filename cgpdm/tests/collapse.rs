//! The collapse of long fits, reproduced on a small synthetic coupled oscillator.
//!
//! Two parts of 20 channels each observe one oscillator (period 20 frames, 100 frames, noise of
//! s.d. ≈ 0.09): part b runs one radian after part a, each channel a different mixture of the
//! oscillator and a weak second harmonic. Fitted with the default settings to convergence (by
//! the default rule), a 400-frame mean roll-out must keep every part's amplitude (s.d. over its
//! last quarter within [0.7, 1.3] of the training s.d.) and its period (within 10 %), as learned
//! and decoupled, for three noise seeds.
//!
//! With the settings of the first releases ([`CgpdmConfig::legacy`]: learned dynamics
//! hyperparameters, Wang's hyperprior, no scale prior), whose objective never converges, the
//! same data fitted for 6000 iterations loses its motion entirely (amplitude ratios below 1e-12
//! for seeds 1-3 when this test was written; at 2000 iterations they were still 0.95-1.03:
//! that is why the old results depended on stopping early). The second test checks that this
//! still happens, so that the first keeps testing the remedy and not an easy data set (it is
//! slow and ignored by default; smaller data sets, 60 frames of 12 channels, did not collapse
//! within 4000 legacy iterations).

use cgpdm::{Cgpdm, CgpdmConfig, CouplingPreset, FitOptions, InitialState, PartSpec, Rollout};
use faer::Mat;

const FRAMES: usize = 100;
const PERIOD: f64 = 20.0;

/// Channels per part.
const CHANNELS: usize = 20;

/// Part a (columns 0..10): mixtures of sin φ, cos φ and a weak second harmonic, φ = 2πt/20;
/// part b (10..20): the same oscillator one radian later, with its own mixtures. Plus uniform
/// noise of s.d. 0.03.
fn data(seed: u64) -> Mat<f64> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut noise = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.3
    };
    Mat::from_fn(FRAMES, 2 * CHANNELS, |t, c| {
        let part = c / CHANNELS;
        let k = (c % CHANNELS) as f64;
        let ph = 2.0 * std::f64::consts::PI * t as f64 / PERIOD + part as f64;
        let (a, b) = ((1.3 * k + 0.4 * part as f64).sin(), (0.7 * k + 1.1).cos());
        a * ph.sin() + b * ph.cos() + 0.2 * (0.5 * k).sin() * (2.0 * ph).sin() + noise()
    })
}

fn parts() -> Vec<PartSpec> {
    vec![
        PartSpec::new("a", (0..CHANNELS).collect(), 3),
        PartSpec::new("b", (CHANNELS..2 * CHANNELS).collect(), 3),
    ]
}

/// The model with the default settings.
fn model(seed: u64) -> Cgpdm {
    let y = data(seed);
    Cgpdm::with_sequences(y.as_ref(), &[FRAMES], CgpdmConfig::new(parts())).unwrap()
}

/// The model with the settings of the first releases ([`CgpdmConfig::legacy`]).
fn model_legacy(seed: u64) -> Cgpdm {
    let y = data(seed);
    Cgpdm::with_sequences(y.as_ref(), &[FRAMES], CgpdmConfig::legacy(parts())).unwrap()
}

/// How long the legacy fit runs: its objective never converges (it falls without end along
/// the latent scale and the dynamics noise), so it runs to this cap.
const LEGACY_ITERATIONS: usize = 6000;

fn sd(y: faer::MatRef<'_, f64>, rows: std::ops::Range<usize>) -> f64 {
    let n = rows.len() as f64;
    let mut total = 0.0;
    for j in 0..y.ncols() {
        let m = rows.clone().map(|i| y[(i, j)]).sum::<f64>() / n;
        total += rows.clone().map(|i| (y[(i, j)] - m).powi(2)).sum::<f64>() / n;
    }
    total.sqrt()
}

/// The lag of the first autocorrelation peak after the first negative value (pooled over
/// columns), or NaN.
fn period(y: faer::MatRef<'_, f64>, rows: std::ops::Range<usize>) -> f64 {
    let n = rows.len();
    let means: Vec<f64> = (0..y.ncols())
        .map(|j| rows.clone().map(|i| y[(i, j)]).sum::<f64>() / n as f64)
        .collect();
    let r: Vec<f64> = (0..n / 2)
        .map(|lag| {
            let mut acc = 0.0;
            for t in rows.start..rows.end - lag {
                for (j, m) in means.iter().enumerate() {
                    acc += (y[(t, j)] - m) * (y[(t + lag, j)] - m);
                }
            }
            acc / (n - lag) as f64
        })
        .collect();
    let mut dipped = false;
    for lag in 1..r.len() - 1 {
        dipped |= r[lag] < 0.0;
        if dipped && r[lag] > 0.0 && r[lag] >= r[lag - 1] && r[lag] >= r[lag + 1] {
            return lag as f64;
        }
    }
    f64::NAN
}

/// (amplitude ratio, period ratio) of every part of a 400-frame mean roll-out.
fn measure(m: &mut Cgpdm, preset: CouplingPreset) -> (Rollout, Vec<(f64, f64)>) {
    m.apply_preset(preset).unwrap();
    let start = vec![InitialState::training_start(0); 2];
    let ro = m.rollout_mean(&start, 400).unwrap();
    let out = (0..2)
        .map(|p| {
            let y = m.parts()[p].data();
            let amp = sd(ro.observations[p].as_ref(), 300..400) / sd(y, 0..FRAMES);
            (amp, period(ro.observations[p].as_ref(), 200..400) / PERIOD)
        })
        .collect();
    (ro, out)
}

#[test]
fn a_converged_fit_keeps_the_oscillation() {
    // The result depends on the noise; three noise seeds must all pass.
    for seed in 1..=3 {
        let mut m = model(seed);
        let report = m.fit(&FitOptions::scg(2000)).unwrap();
        assert!(
            report.converged(),
            "seed {seed}: {} after {} iterations",
            report.stop_description(),
            report.optim.iterations
        );
        for preset in [CouplingPreset::AsLearned, CouplingPreset::Decoupled] {
            let (_, parts) = measure(&mut m, preset);
            for (p, (amp, per)) in parts.iter().enumerate() {
                assert!(
                    (0.7..=1.3).contains(amp) && (0.9..=1.1).contains(per),
                    "seed {seed}, {preset:?}, part {p}: amplitude ratio {amp}, period ratio {per}"
                );
            }
        }
    }
}

/// Slow (about a minute: 6000 iterations of an objective that grows ill-conditioned), so
/// ignored by default: `cargo test -p cgpdm --test collapse -- --ignored`.
#[test]
#[ignore = "slow: 6000 iterations of the legacy fit; run with --ignored"]
fn the_legacy_settings_collapse_when_run_long() {
    let mut m = model_legacy(1);
    m.fit(&FitOptions::scg_fixed(LEGACY_ITERATIONS).with_back_constraint(None))
        .unwrap();
    let (_, parts) = measure(&mut m, CouplingPreset::AsLearned);
    for (p, (amp, _)) in parts.iter().enumerate() {
        assert!(
            *amp < 0.1,
            "part {p}: the legacy fit kept amplitude {amp}: the test above no longer tests a remedy"
        );
    }
}
