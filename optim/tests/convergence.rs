//! The windowed convergence rule ([`gp_optim::Convergence`]) in both optimisers: a quadratic
//! converges by it (and the point it stops at satisfies the rule's own test), a tiny cap still
//! ends at the iteration limit, and a rule that never fires changes nothing.

mod common;
use common::*;
use gp_optim::{
    Convergence, MinimizeOptions, Objective, Optimizer, Report, ScgOptions, StopReason, minimize,
};

fn with_rule(rule: Convergence, max_iterations: usize) -> [(&'static str, Optimizer); 2] {
    [
        (
            "minimize",
            Optimizer::Minimize(MinimizeOptions {
                convergence: Some(rule),
                ..MinimizeOptions::from_length(max_iterations as i64)
            }),
        ),
        (
            "scg",
            Optimizer::Scg(ScgOptions {
                max_iterations,
                // scg.m's own test off, so that only the rule can stop the run early.
                tol_x: 0.0,
                tol_f: 0.0,
                convergence: Some(rule),
            }),
        ),
    ]
}

fn rms_gradient(f: &mut impl Objective, x: &[f64]) -> f64 {
    let mut g = vec![0.0; x.len()];
    f.value_and_gradient(x, &mut g);
    (g.iter().map(|v| v * v).sum::<f64>() / g.len() as f64).sqrt()
}

#[test]
fn a_quadratic_converges_by_the_gradient_test() {
    let x_star: Vec<f64> = (0..8).map(|k| 0.5 - 0.2 * k as f64).collect();
    let rule = Convergence::relative(10, 0.0).with_gradient_rms(1e-7);
    for (name, opt) in with_rule(rule, 5000) {
        let mut q = IllQuadratic::new(8, 100.0, &x_star);
        let x0 = vec![2.0; 8];
        let r = opt.run(&mut q, &x0, &mut ()).unwrap();
        assert_eq!(r.stop, StopReason::SmallGradient, "{name}");
        assert!(r.stop.is_converged());
        assert!(r.iterations < 5000, "{name}: {} iterations", r.iterations);
        // The rule's test holds at the returned point, and that point is the minimiser.
        assert!(rms_gradient(&mut q, &r.x) <= 1e-7, "{name}");
        for (x, s) in r.x.iter().zip(&x_star) {
            assert!((x - s).abs() < 1e-6, "{name}: {x} vs {s}");
        }
    }
}

#[test]
fn a_quadratic_converges_by_the_relative_change_test() {
    let x_star = vec![1.0; 20];
    let (window, tol) = (5, 1e-9);
    for (name, opt) in with_rule(Convergence::relative(window, tol), 5000) {
        // Shift the quadratic by 10 so that the relative test is scaled by |f| ≈ 10.
        // Ill-conditioned (10⁴), so that neither optimiser reaches a zero gradient first.
        let mut q = IllQuadratic::new(20, 1e4, &x_star);
        let mut f = |x: &[f64], g: &mut [f64]| q.value_and_gradient(x, g) + 10.0;
        let r: Report = opt.run(&mut f, &[3.0; 20], &mut ()).unwrap();
        assert_eq!(r.stop, StopReason::RelativeChange, "{name}");
        let k = r.trace.len() - 1;
        assert!(k >= window, "{name}: stopped after {k} < W iterations");
        // The trace itself satisfies the rule at the end and did not before.
        let best = |i: usize| r.trace[..=i].iter().copied().fold(f64::INFINITY, f64::min);
        assert!(best(k - window) - best(k) <= tol * best(k).abs().max(1.0));
        for i in window..k {
            assert!(
                best(i - window) - best(i) > tol * best(i).abs().max(1.0),
                "{name}: the rule held at iteration {i} already"
            );
        }
        assert!(r.value - 10.0 < 1e-3, "{name}: value {}", r.value);
    }
}

#[test]
fn a_tiny_cap_reports_the_iteration_limit() {
    let rule = Convergence::relative(50, 1e-12).with_gradient_rms(1e-12);
    for (name, opt) in with_rule(rule, 3) {
        let x0 = rosenbrock_start(4);
        let r = opt.run(&mut rosenbrock, &x0, &mut ()).unwrap();
        assert_eq!(r.stop, StopReason::MaxIterations, "{name}");
        assert!(!r.stop.is_converged());
        assert_eq!(r.iterations, 3, "{name}");
    }
}

#[test]
fn a_rule_that_never_fires_leaves_the_run_unchanged() {
    let x0 = rosenbrock_start(2);
    let plain = minimize(
        &mut rosenbrock,
        &x0,
        &MinimizeOptions::from_length(30),
        &mut (),
    )
    .unwrap();
    let ruled = minimize(
        &mut rosenbrock,
        &x0,
        &MinimizeOptions {
            convergence: Some(Convergence::relative(1000, 0.0)),
            ..MinimizeOptions::from_length(30)
        },
        &mut (),
    )
    .unwrap();
    assert_eq!(plain.trace, ruled.trace);
    assert_eq!(plain.x, ruled.x);
    assert_eq!(plain.stop, ruled.stop);
}

#[test]
fn an_invalid_rule_is_refused_before_any_work() {
    let x0 = rosenbrock_start(2);
    for (_, opt) in with_rule(Convergence::relative(0, 1e-3), 10) {
        assert!(opt.run(&mut rosenbrock, &x0, &mut ()).is_err());
    }
}
