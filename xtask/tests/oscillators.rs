//! Models fitted to oscillators with a known attractor are named that attractor by
//! `cgpdm::stability` (issue 19's known-answer tests; the full grid of 5 seeds × noise
//! 0.005-0.1 is `cargo xtask paper stability`). The outcome depends on the seed through the
//! phase, the observation map and the noise: every test covers several seeds and requires all
//! of them.

use cgpdm::stability::Attractor;
use xtask::oscillators::{Oscillator, OscillatorCase, run_oscillator, van_der_pol_frame};

fn check(system: Oscillator, seeds: &[u64], noise: f64) {
    for &seed in seeds {
        let case = OscillatorCase {
            system,
            frames: 200,
            noise,
            seed,
        };
        let r = run_oscillator(&case).unwrap();
        let spec = r.stability.classification.spectrum.as_ref();
        assert_eq!(
            r.attractor(),
            system.expected(),
            "{case}: spectrum {:?}, parts {:?}",
            spec.map(|s| &s.exponents),
            r.stability
                .parts
                .iter()
                .map(|p| (p.attractor, p.amplitude))
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_model_of_the_van_der_pol_oscillator_has_a_limit_cycle() {
    check(Oscillator::VanDerPol, &[1, 2, 3], 0.02);
}

#[test]
fn a_model_of_a_damped_oscillator_comes_to_a_fixed_point() {
    check(Oscillator::Damped, &[1, 2, 3], 0.02);
}

#[test]
fn a_model_of_two_independent_oscillators_is_on_a_torus() {
    check(Oscillator::TwoOscillators, &[1, 2, 3], 0.02);
}

#[test]
fn the_van_der_pol_frames_stay_on_its_cycle() {
    // The relaxation cycle of μ = 1 reaches |x| ≈ 2.01 and returns after ≈ 25 frames.
    let mut s = [2.0, 0.0];
    for _ in 0..500 {
        s = van_der_pol_frame(s);
    }
    let mut xs = Vec::new();
    for _ in 0..200 {
        s = van_der_pol_frame(s);
        xs.push(s[0]);
    }
    let max = xs.iter().cloned().fold(f64::MIN, f64::max);
    assert!((max - 2.009).abs() < 0.01, "max x {max}");
    // upward zero crossings 25 frames apart (period 6.663 time units)
    let ups: Vec<usize> = (1..xs.len())
        .filter(|&t| xs[t - 1] < 0.0 && xs[t] >= 0.0)
        .collect();
    let mean_gap = (ups[ups.len() - 1] - ups[0]) as f64 / (ups.len() - 1) as f64;
    assert!((mean_gap - 25.0).abs() < 0.5, "period {mean_gap} frames");
}

#[test]
fn bad_cases_are_errors_naming_the_case() {
    let bad = OscillatorCase {
        system: Oscillator::Damped,
        frames: 5,
        noise: 0.02,
        seed: 1,
    };
    let e = run_oscillator(&bad).unwrap_err();
    assert!(e.contains("damped N=5") && e.contains("5 frames"), "{e}");
    let bad = OscillatorCase {
        frames: 100,
        noise: f64::NAN,
        ..bad
    };
    assert!(run_oscillator(&bad).unwrap_err().contains("noise NaN"));
    assert_eq!(Attractor::Torus, Oscillator::TwoOscillators.expected());
}
