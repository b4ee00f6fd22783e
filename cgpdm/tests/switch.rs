//! Roll-outs whose couplings change over time (issue 19, item 7):
//! [`cgpdm::Cgpdm::rollout_mean_switched`].

mod common;

use cgpdm::{Cgpdm, CgpdmError, CouplingPreset, Couplings, InitialState};
use faer::Mat;
use rand::SeedableRng;
use rand::rngs::StdRng;

fn bits(m: &Mat<f64>) -> Vec<u64> {
    let mut v = Vec::new();
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)].to_bits());
        }
    }
    v
}

fn rows(m: &Mat<f64>, from: usize, to: usize) -> Mat<f64> {
    m.as_ref().subrows(from, to - from).to_owned()
}

fn model() -> Cgpdm {
    common::random_model(&[3, 2, 3], 2, &[14], 2, 7)
}

fn preset(model: &Cgpdm, p: CouplingPreset) -> Couplings {
    p.couplings(model.learned_couplings()).unwrap()
}

fn couplings_bits(c: &Couplings) -> Vec<Option<u64>> {
    let n = c.n_parts();
    (0..n)
        .flat_map(|m| (0..n).map(move |r| (m, r)))
        .map(|(m, r)| c.ln_variance(m, r).map(f64::to_bits))
        .collect()
}

#[test]
fn no_switches_is_the_plain_rollout_bit_for_bit() {
    let model = model();
    let start = model.training_start();
    let a = model.rollout_mean(&start, 40).unwrap();
    let b = model.rollout_mean_switched(&start, 40, &[]).unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(bits(&a.latents[m]), bits(&b.latents[m]));
        assert_eq!(bits(&a.observations[m]), bits(&b.observations[m]));
    }
    // The stochastic variant draws in the same order.
    let a = model
        .rollout_stochastic(&start, 30, &mut StdRng::seed_from_u64(3))
        .unwrap();
    let b = model
        .rollout_stochastic_switched(&start, 30, &[], &mut StdRng::seed_from_u64(3))
        .unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(bits(&a.latents[m]), bits(&b.latents[m]));
    }
}

#[test]
fn one_switch_continues_under_the_new_setting_from_the_state_reached() {
    let model = model();
    let p = model.order();
    let (n, f) = (40, 15);
    let start = model.training_start();
    let s = preset(&model, CouplingPreset::ScaleOffDiagonal(8.0));
    let plain = model.rollout_mean(&start, n).unwrap();
    let switched = model
        .rollout_mean_switched(&start, n, &[(f, s.clone())])
        .unwrap();
    assert_eq!(switched.n_frames(), n);
    let mut differs = false;
    for m in 0..model.n_parts() {
        // Before the switch: the plain roll-out under the original couplings.
        assert_eq!(
            bits(&rows(&switched.latents[m], 0, f)),
            bits(&rows(&plain.latents[m], 0, f)),
            "part {m} before the switch"
        );
        assert_eq!(
            bits(&rows(&switched.observations[m], 0, f)),
            bits(&rows(&plain.observations[m], 0, f)),
            "part {m} observations before the switch"
        );
        differs |= bits(&rows(&switched.latents[m], f, n)) != bits(&rows(&plain.latents[m], f, n));
    }
    assert!(
        differs,
        "the switch changed nothing (the test has no power)"
    );
    // From the switch on: the model under S, started from the latent state at frame f.
    let mut under_s = model.clone();
    under_s.set_couplings(s).unwrap();
    let from_f: Vec<InitialState> = switched
        .latents
        .iter()
        .map(|x| InitialState::Latent(rows(x, f - p, f)))
        .collect();
    let cont = under_s.rollout_mean(&from_f, n - f + p).unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(
            bits(&rows(&switched.latents[m], f - p, n)),
            bits(&cont.latents[m]),
            "part {m} after the switch"
        );
        let (a, b) = (
            rows(&switched.observations[m], f - p, n),
            &cont.observations[m],
        );
        for i in 0..a.nrows() {
            for j in 0..a.ncols() {
                assert!(
                    (a[(i, j)] - b[(i, j)]).abs() <= 1e-12 * (1.0 + b[(i, j)].abs()),
                    "part {m} observation ({i}, {j}): {} vs {}",
                    a[(i, j)],
                    b[(i, j)]
                );
            }
        }
    }
}

#[test]
fn two_switches_and_a_switch_back() {
    let model = model();
    let start = model.training_start();
    let original = model.couplings().clone();
    let d = preset(&model, CouplingPreset::Decoupled);
    let a = model
        .rollout_mean_switched(&start, 45, &[(10, d.clone()), (25, original.clone())])
        .unwrap();
    let b = model.rollout_mean_switched(&start, 25, &[(10, d)]).unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(
            bits(&rows(&a.latents[m], 0, 25)),
            bits(&b.latents[m]),
            "part {m}"
        );
    }
    // Switching at a frame inside the initial state applies to every generated frame.
    let s = preset(&model, CouplingPreset::ScaleOffDiagonal(3.0));
    let early = model
        .rollout_mean_switched(&start, 30, &[(0, s.clone())])
        .unwrap();
    let mut under_s = model.clone();
    under_s.set_couplings(s).unwrap();
    let direct = under_s.rollout_mean(&start, 30).unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(bits(&early.latents[m]), bits(&direct.latents[m]));
    }
}

#[test]
fn switching_to_the_same_couplings_changes_nothing() {
    let model = model();
    let start = model.training_start();
    let same = model.couplings().clone();
    let a = model.rollout_mean(&start, 35).unwrap();
    let b = model
        .rollout_mean_switched(&start, 35, &[(5, same.clone()), (20, same)])
        .unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(bits(&a.latents[m]), bits(&b.latents[m]));
        assert_eq!(bits(&a.observations[m]), bits(&b.observations[m]));
    }
}

#[test]
fn bad_schedules_are_typed_errors() {
    let model = model();
    let start = model.training_start();
    let c = model.couplings().clone();
    let d = preset(&model, CouplingPreset::Decoupled);
    let err = |s: &[(usize, Couplings)]| model.rollout_mean_switched(&start, 30, s).unwrap_err();
    // Beyond the roll-out (frame 30 of a 30-frame roll-out is past its end).
    for f in [30, 31, usize::MAX] {
        let e = err(&[(f, d.clone())]);
        assert!(
            matches!(e, CgpdmError::InvalidSwitch { index: 0, frame, .. } if frame == f),
            "{e}"
        );
        assert!(e.to_string().contains("30 frames"), "{e}");
    }
    // Not strictly increasing.
    for s in [
        vec![(10, d.clone()), (10, c.clone())],
        vec![(12, d.clone()), (4, c.clone())],
    ] {
        let e = err(&s);
        assert!(
            matches!(e, CgpdmError::InvalidSwitch { index: 1, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("increasing"), "{e}");
    }
    // Couplings of another model's size.
    let two = Couplings::from_variances(&[vec![1.0, 2.0], vec![2.0, 1.0]]).unwrap();
    let e = err(&[(5, d.clone()), (8, two)]);
    assert!(
        matches!(
            e,
            CgpdmError::InvalidSwitch {
                index: 1,
                frame: 8,
                ..
            }
        ),
        "{e}"
    );
    // The usual roll-out errors still come first for the roll-out itself.
    let e = model
        .rollout_mean_switched(&start[..2], 30, &[(5, d)])
        .unwrap_err();
    assert!(matches!(e, CgpdmError::InvalidInitialState { .. }), "{e}");
}

#[test]
fn the_models_couplings_are_unchanged_afterwards() {
    let model = model();
    let before = couplings_bits(model.couplings());
    let start = model.training_start();
    let plain = model.rollout_mean(&start, 30).unwrap();
    let d = preset(&model, CouplingPreset::Decoupled);
    let s = preset(&model, CouplingPreset::ScaleOffDiagonal(10.0));
    model
        .rollout_mean_switched(&start, 30, &[(5, d.clone()), (12, s)])
        .unwrap();
    // Also after a failed schedule.
    model
        .rollout_mean_switched(&start, 30, &[(5, d.clone()), (40, d)])
        .unwrap_err();
    assert_eq!(couplings_bits(model.couplings()), before);
    // And the model still generates as before, bit for bit.
    let again = model.rollout_mean(&start, 30).unwrap();
    for m in 0..model.n_parts() {
        assert_eq!(bits(&plain.latents[m]), bits(&again.latents[m]));
    }
}
