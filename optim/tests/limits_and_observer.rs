//! Run limits, stop reasons and the observer protocol.

mod common;
use common::*;
use gp_optim::{
    Control, Length, MinimizeOptions, Optimizer, Progress, ScgOptions, StopReason, minimize, scg,
};
use std::cell::Cell;

#[test]
fn from_length_follows_minimize_m_sign_convention() {
    assert_eq!(
        MinimizeOptions::from_length(7).length,
        Length::LineSearches(7)
    );
    assert_eq!(
        MinimizeOptions::from_length(-40).length,
        Length::Evaluations(40)
    );
    assert_eq!(
        MinimizeOptions::from_length(0).length,
        Length::LineSearches(0)
    );
    assert_eq!(MinimizeOptions::from_length(-3).reduction, 1.0);
    assert_eq!(MinimizeOptions::default().length, Length::LineSearches(100));
    assert_eq!(
        MinimizeOptions::from_length(5)
            .with_reduction(0.5)
            .reduction,
        0.5
    );
}

#[test]
fn evaluation_limit_is_respected_exactly() {
    let x0 = rosenbrock_start(2);
    // Rosenbrock-2 needs more than 60 evaluations, so each run must use its whole budget.
    for limit in 1..=60usize {
        let calls = Cell::new(0usize);
        let mut f = |x: &[f64], g: &mut [f64]| {
            calls.set(calls.get() + 1);
            rosenbrock(x, g)
        };
        let opts = MinimizeOptions::from_length(-(limit as i64));
        let r = minimize(&mut f, &x0, &opts, &mut ()).unwrap();
        assert_eq!(calls.get(), limit, "limit {limit}");
        assert_eq!(r.evaluations, limit, "limit {limit}");
        assert_eq!(r.stop, StopReason::MaxEvaluations, "limit {limit}");
        check_report(&mut rosenbrock, &x0, &r);
    }
}

#[test]
fn line_search_limit_counts_line_searches() {
    let x0 = rosenbrock_start(4);
    for limit in [0usize, 1, 5, 12] {
        let opts = MinimizeOptions::from_length(limit as i64);
        let r = minimize(&mut rosenbrock, &x0, &opts, &mut ()).unwrap();
        assert_eq!(r.iterations, limit);
        assert_eq!(r.trace.len(), limit + 1);
        assert_eq!(r.stop, StopReason::MaxIterations);
        assert!(
            r.evaluations <= 1 + 20 * limit,
            "at most MAX = 20 per line search"
        );
        check_report(&mut rosenbrock, &x0, &r);
    }
}

#[test]
fn scg_iteration_limit_and_evaluation_count() {
    let x0 = rosenbrock_start(4);
    for limit in [0usize, 1, 2, 17] {
        let calls = Cell::new(0usize);
        let mut f = |x: &[f64], g: &mut [f64]| {
            calls.set(calls.get() + 1);
            rosenbrock(x, g)
        };
        let opts = ScgOptions {
            max_iterations: limit,
            ..ScgOptions::default()
        };
        let r = scg(&mut f, &x0, &opts, &mut ()).unwrap();
        assert_eq!(r.iterations, limit);
        assert_eq!(r.stop, StopReason::MaxIterations);
        assert_eq!(r.evaluations, calls.get());
        // One evaluation at x0, then one trial per iteration plus one curvature probe
        // after every accepted step (and before the first).
        assert!(r.evaluations <= 1 + 2 * limit);
        assert!(r.evaluations > limit);
        check_report(&mut rosenbrock, &x0, &r);
    }
}

/// Both optimisers, with settings that need several iterations on Rosenbrock-6.
fn optimisers() -> [(&'static str, Optimizer); 2] {
    [
        (
            "minimize",
            Optimizer::Minimize(MinimizeOptions::from_length(300)),
        ),
        ("scg", Optimizer::Scg(ScgOptions::default())),
    ]
}

#[test]
fn observer_is_called_once_per_iteration_with_consistent_progress() {
    let x0 = rosenbrock_start(6);
    for (name, opt) in optimisers() {
        let mut seen: Vec<(usize, usize, f64)> = Vec::new();
        let mut observer = |p: &Progress<'_>| {
            assert_eq!(p.x.len(), 6);
            assert!(p.x.iter().all(|v| v.is_finite()));
            seen.push((p.iteration, p.evaluations, p.value));
            Control::Continue
        };
        let r = opt.run(&mut rosenbrock, &x0, &mut observer).unwrap();
        assert!(r.iterations > 3, "{name}");
        assert_eq!(seen.len(), r.iterations, "{name}");
        for (k, &(it, ev, value)) in seen.iter().enumerate() {
            assert_eq!(it, k + 1, "{name}");
            assert!(ev <= r.evaluations, "{name}");
            assert!(value.is_finite() && value <= r.trace[0], "{name}");
            if k > 0 {
                assert!(ev >= seen[k - 1].1 && value <= seen[k - 1].2, "{name}");
            }
        }
        let last = seen.last().unwrap();
        assert_eq!(last.1, r.evaluations, "{name}");
        assert_eq!(last.2, r.value, "{name}");
    }
}

#[test]
fn observer_stop_is_respected() {
    let x0 = rosenbrock_start(6);
    for (name, opt) in optimisers() {
        let calls = Cell::new(0usize);
        let mut observer = |p: &Progress<'_>| {
            calls.set(calls.get() + 1);
            if p.iteration == 3 {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let r = opt.run(&mut rosenbrock, &x0, &mut observer).unwrap();
        assert_eq!(r.stop, StopReason::Observer, "{name}");
        assert_eq!(r.iterations, 3, "{name}");
        assert_eq!(calls.get(), 3, "{name}");
        assert!(r.value > 1e-6, "{name}: the run was really cut short");
        check_report(&mut rosenbrock, &x0, &r);
    }
}

#[test]
fn nan_boundary_from_many_starts_never_poisons_the_result() {
    let total_nan = Cell::new(0usize);
    for k in 0..24 {
        let t = k as f64;
        let x0 = [-30.0 + 2.5 * t.sin(), 10.0 * (0.7 * t).cos(), -5.0 + t];
        for (name, opt) in [
            (
                "minimize",
                Optimizer::Minimize(MinimizeOptions::from_length(400)),
            ),
            (
                "scg",
                Optimizer::Scg(ScgOptions {
                    max_iterations: 2000,
                    tol_x: 1e-12,
                    tol_f: 1e-16,
                    ..ScgOptions::default()
                }),
            ),
        ] {
            let mut f = |x: &[f64], g: &mut [f64]| {
                let v = huber_with_nan(x, g);
                if v.is_nan() {
                    total_nan.set(total_nan.get() + 1);
                }
                v
            };
            let r = opt.run(&mut f, &x0, &mut ()).unwrap();
            check_report(&mut huber_with_nan, &x0, &r);
            assert!(r.value - 1.0 < 1e-8, "{name} from {x0:?}: {}", r.value);
        }
    }
    assert!(
        total_nan.get() > 24,
        "the NaN region was rarely probed: {}",
        total_nan.get()
    );
}
