//! Back-constrained fits: the latents are a function of the data (see `cgpdm::BackConstraint`).

mod common;

use cgpdm::{BackConstraint, Cgpdm, CgpdmConfig, CgpdmError, FitOptions, Learn, PartSpec};
use faer::Mat;

/// Two parts of smooth data in which frame 25 repeats frame 5 exactly (a pose seen twice).
fn repeated_pose_model() -> Cgpdm {
    let mut y = common::random_data(30, &[4, 3], 3);
    for j in 0..y.ncols() {
        y[(25, j)] = y[(5, j)];
    }
    let parts = vec![
        PartSpec::new("a", vec![0, 1, 2, 3], 2),
        PartSpec::new("b", vec![4, 5, 6], 2),
    ];
    Cgpdm::with_sequences(y.as_ref(), &[30], CgpdmConfig::new(parts)).unwrap()
}

fn max_abs_diff(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            worst = worst.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    worst
}

#[test]
fn a_linear_map_starts_exactly_at_the_pca_latents() {
    // PCA scores are a linear function of the centred data, so the least-squares start of a
    // linear back-constraint reproduces them; an RBF map only approximates them.
    let model = repeated_pose_model();
    let plain = model.objective_fn(Learn::All).unwrap().initial();
    let mut f = model
        .back_constrained_objective(Learn::All, BackConstraint::Linear)
        .unwrap();
    let w = f.initial();
    let inner = f.inner_params(&w).unwrap();
    let worst = plain
        .iter()
        .zip(&inner)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");
    // Weights: (D_m + 1) × q_m per part, then the other free parameters.
    let others = plain.len() - 30 * 4;
    assert_eq!(f.n_free(), 5 * 2 + 4 * 2 + others);
}

#[test]
fn a_pose_seen_twice_gets_one_latent_point() {
    for bc in [BackConstraint::Linear, BackConstraint::Rbf { scale: 1.0 }] {
        let mut model = repeated_pose_model();
        let before = model.objective().unwrap();
        let options = FitOptions::scg(30).with_back_constraint(Some(bc));
        let report = model.fit(&options).unwrap();
        assert!(report.final_value < before, "{bc:?}");
        for part in model.parts() {
            let x = part.latents();
            let d = max_abs_diff(x.subrows(5, 1), x.subrows(25, 1));
            assert!(d < 1e-9, "{bc:?}, part {}: {d}", part.name());
        }
        // Without the constraint the two frames' latents separate (their dynamics differ).
        let mut free = repeated_pose_model();
        free.fit(&FitOptions::scg(30).with_back_constraint(None))
            .unwrap();
        let x = free.parts()[0].latents();
        assert!(max_abs_diff(x.subrows(5, 1), x.subrows(25, 1)) > 1e-4);
    }
}

#[test]
fn unusable_back_constraints_are_errors() {
    let model = repeated_pose_model();
    let e = model
        .back_constrained_objective(Learn::CouplingsOnly, BackConstraint::Linear)
        .unwrap_err();
    assert!(matches!(e, CgpdmError::InvalidBackConstraint(_)), "{e}");
    for scale in [0.0, -1.0, f64::NAN] {
        let e = model
            .back_constrained_objective(Learn::All, BackConstraint::Rbf { scale })
            .unwrap_err();
        assert!(e.to_string().contains("positive"), "{e}");
    }
    // An RBF map needs frames that differ.
    let flat = Mat::from_fn(5, 2, |_, j| j as f64);
    let e = BackConstraint::Rbf { scale: 1.0 }
        .features(flat.as_ref())
        .unwrap_err();
    assert!(e.to_string().contains("alike"), "{e}");
    // The wrong number of parameters is an error, not a panic.
    let mut f = model
        .back_constrained_objective(Learn::All, BackConstraint::Linear)
        .unwrap();
    let mut g = vec![0.0; 3];
    assert!(f.evaluate(&[0.0; 3], &mut g).is_err());
}
