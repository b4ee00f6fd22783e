//! Bad starts and bad options are typed errors, never panics.

mod common;
use common::rosenbrock;
use gp_optim::{Length, MinimizeOptions, OptimError, Optimizer, ScgOptions};

fn both() -> [Optimizer; 2] {
    [
        Optimizer::Minimize(MinimizeOptions::default()),
        Optimizer::Scg(ScgOptions::default()),
    ]
}

#[test]
fn empty_start_is_an_error() {
    for opt in both() {
        let r = opt.run(&mut rosenbrock, &[], &mut ());
        assert_eq!(r.unwrap_err(), OptimError::EmptyStart);
    }
}

#[test]
fn non_finite_start_is_an_error_naming_the_coordinate() {
    for opt in both() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = opt
                .run(&mut rosenbrock, &[0.0, 1.0, bad, 0.0], &mut ())
                .unwrap_err();
            assert!(
                matches!(err, OptimError::NonFiniteStart { index: 2, .. }),
                "{err:?}"
            );
            assert!(err.to_string().contains("x0[2]"), "{err}");
        }
    }
}

#[test]
fn non_finite_value_or_gradient_at_start_is_an_error() {
    for opt in both() {
        let mut nan_value = |_: &[f64], g: &mut [f64]| {
            g.fill(0.0);
            f64::NAN
        };
        let err = opt.run(&mut nan_value, &[1.0, 2.0], &mut ()).unwrap_err();
        assert!(
            matches!(err, OptimError::NonFiniteValueAtStart { .. }),
            "{err:?}"
        );

        let mut inf_grad = |_: &[f64], g: &mut [f64]| {
            g.fill(1.0);
            g[1] = f64::INFINITY;
            3.0
        };
        let err = opt.run(&mut inf_grad, &[1.0, 2.0], &mut ()).unwrap_err();
        assert!(
            matches!(err, OptimError::NonFiniteGradientAtStart { index: 1, .. }),
            "{err:?}"
        );
    }
}

#[test]
fn invalid_options_are_errors() {
    let x0 = [0.0, 0.0];
    for red in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let opt = Optimizer::Minimize(MinimizeOptions::default().with_reduction(red));
        let err = opt.run(&mut rosenbrock, &x0, &mut ()).unwrap_err();
        assert!(matches!(err, OptimError::InvalidOption { .. }), "{err:?}");
    }
    let opt = Optimizer::Minimize(MinimizeOptions {
        length: Length::Evaluations(0),
        ..MinimizeOptions::default()
    });
    assert!(matches!(
        opt.run(&mut rosenbrock, &x0, &mut ()).unwrap_err(),
        OptimError::InvalidOption { .. }
    ));
    for tol in [-1e-3, f64::NAN] {
        for opts in [
            ScgOptions {
                tol_x: tol,
                ..ScgOptions::default()
            },
            ScgOptions {
                tol_f: tol,
                ..ScgOptions::default()
            },
        ] {
            let err = Optimizer::Scg(opts)
                .run(&mut rosenbrock, &x0, &mut ())
                .unwrap_err();
            assert!(matches!(err, OptimError::InvalidOption { .. }), "{err:?}");
        }
    }
}
