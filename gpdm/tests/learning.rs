//! Learning: a second-order GPDM learns a noisy closed curve seen through a fixed random
//! nonlinear map in 30-D (N = 100, two periods of 50 frames), and its mean roll-out continues
//! the sequence (issue 3's acceptance test).

use faer::Mat;
use gp_optim::{Optimizer, ScgOptions};
use gpdm::synthetic::{ClosedCurve, rms_amplitude, rmse};
use gpdm::{DynamicsWeight, Gpdm, GpdmSettings, Sequences};

/// Fits the balanced GPDM (q = 3, order 2) to the curve drawn with `seed`, then rolls out 500
/// steps from the last two training states. Returns (RMSE of the next 50 frames against the
/// noise-free truth / data std, amplitude of the last 100 generated frames / training
/// amplitude, the same over all 500).
fn learn_and_continue(seed: u64) -> (f64, f64, f64) {
    let (n, d, q) = (100, 30, 3);
    let curve = ClosedCurve::new(d, 50.0, seed);
    let y = curve.noisy(n, 0.05, seed + 100);
    let std = rms_amplitude(y.as_ref());
    let settings = GpdmSettings {
        order: 2,
        dynamics_weight: DynamicsWeight::Balanced,
        ..Default::default()
    };
    let mut model = Gpdm::new(y.as_ref(), q, Sequences::single(n), settings).unwrap();
    let start = model.objective().unwrap();
    let opt = Optimizer::Scg(ScgOptions {
        max_iterations: 150,
        ..Default::default()
    });
    let report = model.fit(&opt).unwrap();
    assert!(report.value < start, "fit did not lower the objective");
    assert_eq!(model.objective().unwrap(), report.value);

    let x = model.latents();
    let init = Mat::from_fn(2, q, |i, c| x[(n - 2 + i, c)]);
    let steps = 500;
    let roll = model
        .rollout_mean(Some(init.as_ref()), model.order() + steps)
        .unwrap();
    let y_gen = model.predict_y(roll.generated()).unwrap().mean;
    let truth = curve.clean(n, 50);
    let err = rmse(y_gen.as_ref().subrows(0, 50), truth.as_ref()).unwrap();
    let last = rms_amplitude(y_gen.as_ref().subrows(steps - 100, 100));
    let all = rms_amplitude(y_gen.as_ref());
    (err / std, last / std, all / std)
}

#[test]
fn mean_rollout_continues_a_noisy_closed_curve() {
    for seed in [7, 8] {
        let (err, last, all) = learn_and_continue(seed);
        eprintln!(
            "seed {seed}: RMSE/std {err:.4}, amplitude ratio last 100 {last:.3}, all 500 {all:.3}"
        );
        assert!(
            err < 0.2,
            "seed {seed}: RMSE of the next 50 frames is {err} of the std"
        );
        for (what, a) in [("last 100 frames", last), ("all 500 frames", all)] {
            assert!(
                (0.5..=1.5).contains(&a),
                "seed {seed}: amplitude of the {what} is {a} of the training amplitude"
            );
        }
    }
}
