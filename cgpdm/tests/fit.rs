//! Fit options: annealing stages of the dynamics weight and the convergence report.

mod common;

use cgpdm::{DynamicsWeight, FitOptions};

#[test]
fn annealing_runs_its_stages_and_keeps_the_models_weight() {
    let mut model = common::random_model(&[3, 2], 2, &[12, 10], 2, 31);
    let start = model.objective().unwrap();
    let options = FitOptions::scg(15).with_anneal(vec![0.2, 0.5]);
    let report = model.fit(&options).unwrap();
    let weights: Vec<f64> = report.anneal.iter().map(|a| a.weight).collect();
    assert_eq!(weights, [0.2, 0.5]);
    assert!(report.anneal.iter().all(|a| a.iterations == 15));
    assert_eq!(model.dynamics_weight(), DynamicsWeight::Unit);
    // The report's values are the objective at the model's own weight, before and after.
    assert_eq!(report.initial_value.to_bits(), start.to_bits());
    assert_eq!(
        report.final_value.to_bits(),
        model.objective().unwrap().to_bits()
    );
    assert!(report.final_value < start);
    assert_eq!(report.stop_description(), "iteration limit");
    assert!(!report.converged());
    // A weight that is not positive is refused and leaves the weight as it was.
    let bad = FitOptions::scg(5).with_anneal(vec![-1.0]);
    assert!(model.fit(&bad).is_err());
    assert_eq!(model.dynamics_weight(), DynamicsWeight::Unit);
}
