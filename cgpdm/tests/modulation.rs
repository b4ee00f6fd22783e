//! Coupling modulation after learning: cutting experts, presets, relative weights, and the
//! learning options that hold or learn only the couplings.

mod common;

use cgpdm::{CgpdmError, CouplingPreset, FitOptions, InitialState, Learn};
use faer::Mat;

fn bits(m: &Mat<f64>) -> Vec<u64> {
    let mut v = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v.push(m[(i, j)].to_bits());
        }
    }
    v
}

#[test]
fn decoupled_parts_do_not_depend_on_the_other_parts_start() {
    let mut model = common::random_model(&[3, 2, 3], 2, &[12], 2, 4);
    let start = vec![InitialState::training_start(0); 3];
    let mut shifted = start.clone();
    shifted[1] = InitialState::FromTraining {
        sequence: 0,
        frame: 5,
    };
    // Coupled: part 1's start changes the other parts' roll-outs (the test has power).
    let a = model.rollout_mean(&start, 30).unwrap();
    let b = model.rollout_mean(&shifted, 30).unwrap();
    assert_ne!(bits(&a.latents[0]), bits(&b.latents[0]));
    assert_ne!(bits(&a.latents[2]), bits(&b.latents[2]));

    let params = model.params();
    model.apply_preset(CouplingPreset::Decoupled).unwrap();
    // Nothing was re-optimised: every latent, kernel and learned coupling is as before.
    assert_eq!(model.params().len(), params.len());
    let lay = model.layout().clone();
    let after = model.params();
    for m in 0..3 {
        for i in lay.latents(m).chain(lay.observation(m)) {
            assert_eq!(after[i].to_bits(), params[i].to_bits());
        }
    }
    for m in 0..3 {
        for r in 0..3 {
            assert_eq!(model.couplings().is_active(m, r), m == r);
        }
    }
    let a = model.rollout_mean(&start, 30).unwrap();
    let b = model.rollout_mean(&shifted, 30).unwrap();
    for r in [0, 2] {
        assert_eq!(
            bits(&a.latents[r]),
            bits(&b.latents[r]),
            "part {r} depends on part 1's start"
        );
        assert_eq!(bits(&a.observations[r]), bits(&b.observations[r]));
    }
    assert_ne!(bits(&a.latents[1]), bits(&b.latents[1]));
    // Also with an arbitrary (not training) latent start of part 0.
    let mut other = start.clone();
    other[0] = InitialState::Latent(Mat::from_fn(2, 2, |i, j| 0.3 * i as f64 - 0.2 * j as f64));
    let c = model.rollout_mean(&other, 30).unwrap();
    for r in [1, 2] {
        assert_eq!(bits(&a.latents[r]), bits(&c.latents[r]));
    }
    // Back to the learned couplings restores the original roll-out.
    model.apply_preset(CouplingPreset::AsLearned).unwrap();
    assert_eq!(model.couplings(), model.learned_couplings());
}

#[test]
fn cutting_every_expert_of_a_part_is_an_error_and_changes_nothing() {
    let mut model = common::random_model(&[2, 2], 1, &[10], 2, 8);
    model.set_coupling(1, 0, f64::INFINITY).unwrap();
    let before = model.couplings().clone();
    let k0 = model.dynamics_gram(0).unwrap();
    let e = model.set_coupling(0, 0, f64::INFINITY).unwrap_err();
    assert!(matches!(e, CgpdmError::AllExpertsCut { r: 0 }), "{e}");
    assert_eq!(model.couplings(), &before);
    assert_eq!(bits(&model.dynamics_gram(0).unwrap()), bits(&k0));
    // Weight 0 is a cut too.
    let e = model.set_relative_coupling(1, 1, 0.0).unwrap_err();
    assert!(
        matches!(e, CgpdmError::InvalidRelativeCoupling { .. }),
        "diagonal: {e}"
    );
    model.set_relative_coupling(0, 1, 0.0).unwrap();
    assert!(!model.couplings().is_active(0, 1));
    let e = model.set_coupling(1, 1, f64::INFINITY).unwrap_err();
    assert!(matches!(e, CgpdmError::AllExpertsCut { r: 1 }), "{e}");
    // Presets start from the learned couplings (every expert active here), not from the cuts
    // above: part 0 driven entirely by part 1.
    model
        .apply_preset(CouplingPreset::DrivenBy {
            driven: 0,
            driver: 1,
        })
        .unwrap();
    assert!(!model.couplings().is_active(0, 0));
    assert!(model.couplings().is_active(1, 0));
    assert_eq!(model.couplings().relative(1, 0), f64::INFINITY);
    assert!(matches!(
        model.apply_preset(CouplingPreset::DrivenBy {
            driven: 2,
            driver: 0
        }),
        Err(CgpdmError::PartIndex { index: 2, .. })
    ));
    assert!(
        model
            .apply_preset(CouplingPreset::ScaleOffDiagonal(-1.0))
            .is_err()
    );
    assert!(
        model
            .apply_preset(CouplingPreset::ScaleOffDiagonal(f64::NAN))
            .is_err()
    );
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            model.set_coupling(0, 1, bad),
            Err(CgpdmError::InvalidCoupling { .. })
        ));
    }
    assert!(matches!(
        model.set_coupling(0, 5, 1.0),
        Err(CgpdmError::PartIndex { index: 5, .. })
    ));
}

#[test]
fn a_coupling_change_rebuilds_only_the_part_concerned() {
    let mut model = common::random_model(&[3, 2, 3], 2, &[12], 2, 6);
    let grams: Vec<Mat<f64>> = (0..3).map(|r| model.dynamics_gram(r).unwrap()).collect();
    model.set_relative_coupling(0, 2, 3.5).unwrap();
    assert!((model.couplings().relative(0, 2) - 3.5).abs() < 1e-12);
    for r in [0, 1] {
        assert_eq!(bits(&model.dynamics_gram(r).unwrap()), bits(&grams[r]));
    }
    assert_ne!(bits(&model.dynamics_gram(2).unwrap()), bits(&grams[2]));
    // Scaling every off-diagonal relative coupling by s multiplies each one by s.
    model
        .apply_preset(CouplingPreset::ScaleOffDiagonal(2.5))
        .unwrap();
    let learned = model.learned_couplings().relative_matrix();
    let now = model.relative_coupling_matrix();
    for m in 0..3 {
        for r in 0..3 {
            let want = if m == r { 1.0 } else { 2.5 * learned[m][r] };
            assert!(
                (now[m][r] - want).abs() < 1e-12 * want.max(1.0),
                "({m},{r}): {} vs {want}",
                now[m][r]
            );
        }
    }
    model
        .apply_preset(CouplingPreset::ScaleOffDiagonal(0.0))
        .unwrap();
    let decoupled = CouplingPreset::Decoupled
        .couplings(model.learned_couplings())
        .unwrap();
    assert_eq!(model.couplings(), &decoupled);
}

#[test]
fn learning_with_fixed_couplings_and_only_couplings() {
    let model = common::random_model(&[3, 2], 2, &[14], 2, 12);
    let lay = model.layout().clone();
    let n_parts = 2;
    // the coupling variances and the dynamics gains (learned by default)
    let coupling_idx: Vec<usize> = (0..n_parts)
        .flat_map(|m| (0..n_parts).map(move |r| (m, r)))
        .map(|(m, r)| lay.coupling_index(m, r))
        .chain((0..n_parts).map(|r| lay.gain_index(r)))
        .collect();
    let before = model.params();
    let v0 = model.objective().unwrap();

    // Fixed couplings: every coupling stays bit for bit, something else moves, L goes down.
    let mut fixed = model.clone();
    let rep = fixed
        .fit(&FitOptions::scg(15).with_learn(Learn::FixedCouplings))
        .unwrap();
    let after = fixed.params();
    for &i in &coupling_idx {
        assert_eq!(after[i].to_bits(), before[i].to_bits());
    }
    assert!(lay.latents(0).any(|i| after[i] != before[i]));
    assert!(rep.final_value < v0);
    assert_eq!(fixed.learned_couplings(), model.learned_couplings());

    // Only couplings: everything else stays bit for bit, the couplings move, L goes down.
    let mut only = model.clone();
    let rep = only
        .fit(&FitOptions::scg(15).with_learn(Learn::CouplingsOnly))
        .unwrap();
    assert_eq!(rep.n_free, n_parts * n_parts + n_parts);
    let after = only.params();
    for i in 0..after.len() {
        if !coupling_idx.contains(&i) {
            assert_eq!(
                after[i].to_bits(),
                before[i].to_bits(),
                "parameter {i} moved"
            );
        }
    }
    assert!(coupling_idx.iter().any(|&i| after[i] != before[i]));
    assert!(rep.final_value < v0);
    // The learned couplings become the newly fitted ones (presets start from them).
    assert_eq!(only.learned_couplings(), only.couplings());
}
