//! The test problems' analytic gradients against central finite differences.

mod common;
use common::*;

#[test]
fn rosenbrock_gradient_matches_finite_differences() {
    let x: Vec<f64> = (0..20).map(|i| 0.3 * (i as f64).sin() - 0.2).collect();
    assert!(gradient_error(&mut rosenbrock, &x) < 1e-6);
}

#[test]
fn rosenbrock_minimum_is_zero_at_ones() {
    let mut g = vec![1.0; 20];
    assert_eq!(rosenbrock(&[1.0; 20], &mut g), 0.0);
    assert!(g.iter().all(|&gi| gi == 0.0));
}

#[test]
fn quadratic_gradient_matches_finite_differences_and_solves_system() {
    let x_star: Vec<f64> = (0..8).map(|i| (i as f64 * 0.9).cos()).collect();
    let mut q = IllQuadratic::new(8, 1e3, &x_star);
    let x: Vec<f64> = (0..8).map(|i| 0.1 * i as f64 - 0.4).collect();
    assert!(gradient_error(&mut q, &x) < 1e-6);
    // The gradient is A x − b (an independent formula), and vanishes at x*.
    let mut g = vec![0.0; 8];
    let mut ax = vec![0.0; 8];
    use gp_optim::Objective;
    q.value_and_gradient(&x, &mut g);
    q.apply_a(&x, &mut ax);
    for i in 0..8 {
        assert!((g[i] - (ax[i] - q.b[i])).abs() < 1e-9 * (1.0 + ax[i].abs()));
    }
    let f_star = q.value_and_gradient(&x_star, &mut g);
    assert!(f_star.abs() < 1e-20);
    assert!(g.iter().all(|gi| gi.abs() < 1e-9));
}

#[test]
fn huber_gradient_matches_finite_differences_and_is_nan_past_two() {
    let x = [0.5, -1.0, 3.0, 0.2];
    assert!(gradient_error(&mut huber_with_nan, &x) < 1e-6);
    let mut g = [0.0; 4];
    assert!(huber_with_nan(&[2.5, 0.0, 0.0, 0.0], &mut g).is_nan());
    assert_eq!(huber_with_nan(&[1.0; 4], &mut g), 1.0);
}
