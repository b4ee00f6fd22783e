//! Bad input gives typed errors that say what and where, never a panic.

mod common;

use cgpdm::{
    Cgpdm, CgpdmConfig, CgpdmError, DynamicsKernels, InitialState, Learn, PartSpec, Priors,
};
use faer::Mat;
use gp_kernels::AnyKernel;

fn data(n: usize, d: usize) -> Mat<f64> {
    common::random_data(n, &[d], 3)
}

fn two_parts() -> Vec<PartSpec> {
    vec![
        PartSpec::new("a", vec![0, 1], 1),
        PartSpec::new("b", vec![2, 3], 1),
    ]
}

#[test]
fn building_rejects_bad_settings() {
    let y = data(10, 4);
    let new = |config: CgpdmConfig| Cgpdm::with_sequences(y.as_ref(), &[10], config).unwrap_err();
    assert!(matches!(new(CgpdmConfig::new(vec![])), CgpdmError::NoParts));
    let e = new(CgpdmConfig::new(vec![PartSpec::new("a", vec![], 1)]));
    assert!(matches!(e, CgpdmError::InvalidPart { part: 0, .. }), "{e}");
    let e = new(CgpdmConfig::new(vec![PartSpec::new("a", vec![0, 7], 1)]));
    assert!(
        matches!(e, CgpdmError::InvalidPart { part: 0, ref reason, .. } if reason.contains('7')),
        "{e}"
    );
    let e = new(CgpdmConfig::new(vec![
        PartSpec::new("a", vec![0, 1], 1),
        PartSpec::new("b", vec![1, 2], 1),
    ]));
    assert!(
        matches!(
            e,
            CgpdmError::OverlappingParts {
                column: 1,
                first: 0,
                second: 1
            }
        ),
        "{e}"
    );
    for q in [0, 3] {
        let e = new(CgpdmConfig::new(vec![PartSpec::new("a", vec![0, 1], q)]));
        assert!(matches!(e, CgpdmError::InvalidPart { .. }), "q = {q}: {e}");
    }
    for order in [0, 3] {
        assert!(
            matches!(new(CgpdmConfig::new(two_parts()).with_order(order)), CgpdmError::InvalidOrder(o) if o == order)
        );
    }
    assert!(matches!(
        new(CgpdmConfig::new(two_parts()).with_initial_coupling(-1.0)),
        CgpdmError::InvalidCoupling { .. }
    ));
    assert!(matches!(
        new(CgpdmConfig::new(two_parts()).with_initial_coupling(f64::NAN)),
        CgpdmError::InvalidCoupling { .. }
    ));
    let e = new(CgpdmConfig::new(two_parts()).with_priors(Priors {
        initial_variance: 0.0,
        ..Priors::legacy()
    }));
    assert!(matches!(e, CgpdmError::InvalidSetting { .. }), "{e}");
    // An ARD kernel that reads more columns than the lagged input of part 0 has (2·1).
    let wide = AnyKernel::rbf_ard(1.0, &[1.0, 1.0, 1.0]).unwrap();
    let e = new(CgpdmConfig::new(two_parts()).with_dynamics_kernels(DynamicsKernels::Same(wide)));
    assert!(
        matches!(e, CgpdmError::Kernel { ref place, .. } if place.contains("0 -> 0")),
        "{e}"
    );
    let e = new(
        CgpdmConfig::new(two_parts()).with_dynamics_kernels(DynamicsKernels::PerPair(vec![vec![
        AnyKernel::rbf(1.0, 1.0);
        2
    ]])),
    );
    assert!(matches!(e, CgpdmError::InvalidSetting { .. }), "{e}");
    // Sequences that do not add up, or one too short for order 2.
    let config = CgpdmConfig::new(two_parts());
    assert!(matches!(
        Cgpdm::with_sequences(y.as_ref(), &[4, 5], config.clone()),
        Err(CgpdmError::Sequences(_))
    ));
    assert!(matches!(
        Cgpdm::with_sequences(y.as_ref(), &[8, 2], config.clone()),
        Err(CgpdmError::Sequences(_))
    ));
    // Non-finite data, with its place.
    let mut bad = y.clone();
    bad[(4, 2)] = f64::NAN;
    let e = Cgpdm::with_sequences(bad.as_ref(), &[10], config).unwrap_err();
    assert!(
        matches!(
            e,
            CgpdmError::NonFiniteData {
                row: 4,
                column: 2,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn generation_and_access_reject_bad_arguments() {
    let model = common::random_model(&[2, 3], 2, &[7, 6], 2, 5);
    let start = vec![InitialState::training_start(0); 2];
    let e = model.rollout_mean(&start[..1], 10).unwrap_err();
    assert!(matches!(e, CgpdmError::InvalidInitialState { .. }), "{e}");
    assert!(matches!(
        model.rollout_mean(&start, 1),
        Err(CgpdmError::InvalidInitialState { .. })
    ));
    let mut s = start.clone();
    s[1] = InitialState::training_start(2);
    assert!(matches!(
        model.rollout_mean(&s, 10),
        Err(CgpdmError::InvalidInitialState { part: 1, .. })
    ));
    s[1] = InitialState::FromTraining {
        sequence: 1,
        frame: 5,
    };
    assert!(matches!(
        model.rollout_mean(&s, 10),
        Err(CgpdmError::InvalidInitialState { part: 1, .. })
    ));
    s[1] = InitialState::Latent(Mat::zeros(2, 3));
    assert!(matches!(
        model.rollout_mean(&s, 10),
        Err(CgpdmError::InvalidInitialState { part: 1, .. })
    ));
    s[1] = InitialState::Latent(Mat::from_fn(
        2,
        2,
        |i, _| if i == 1 { f64::INFINITY } else { 0.0 },
    ));
    assert!(matches!(
        model.rollout_mean(&s, 10),
        Err(CgpdmError::InvalidInitialState { part: 1, .. })
    ));
    assert!(matches!(
        model.part(2),
        Err(CgpdmError::PartIndex {
            index: 2,
            n_parts: 2
        })
    ));
    assert!(matches!(
        model.dynamics_kernel(0, 3),
        Err(CgpdmError::PartIndex { index: 3, .. })
    ));
    assert!(matches!(
        model.dynamics_gram(2),
        Err(CgpdmError::PartIndex { .. })
    ));
    assert!(matches!(
        model.observe(0, Mat::zeros(3, 1).as_ref()),
        Err(CgpdmError::InvalidInitialState { .. })
    ));
    assert!(matches!(
        model.observe(9, Mat::zeros(3, 2).as_ref()),
        Err(CgpdmError::PartIndex { .. })
    ));

    // Parameter vectors of the wrong length or with non-finite values.
    let mut m2 = model.clone();
    let p = model.params();
    assert!(matches!(
        m2.set_params(&p[1..]),
        Err(CgpdmError::ParamLength { .. })
    ));
    let mut pn = p.clone();
    pn[3] = f64::INFINITY;
    assert!(matches!(
        m2.set_params(&pn),
        Err(CgpdmError::NonFiniteParam { index: 3, value }) if value == f64::INFINITY
    ));
    let mut f = model.objective_fn(Learn::All).unwrap();
    let x = f.initial();
    let mut g = vec![0.0; x.len()];
    assert!(matches!(
        f.evaluate(&x[1..], &mut g),
        Err(CgpdmError::ParamLength { .. })
    ));
    let mut xn = x.clone();
    let last = xn.len() - 1; // a log coupling variance
    xn[last] = f64::NAN;
    assert!(f.evaluate(&xn, &mut g).is_err());
    // Through the optimiser's interface a failure is NaN with the reason kept.
    let v = gp_optim::Objective::value_and_gradient(&mut f, &xn, &mut g);
    assert!(v.is_nan());
    assert!(f.last_error().is_some());
}
