//! Fits a second-order GPDM to a noisy closed curve seen in 30-D (two periods,
//! N = 100), prints the objective trace, then continues the sequence with a mean
//! roll-out and prints its error against the noise-free truth.
//!
//! ```text
//! cargo run --release -p gpdm --example closed_curve [q] [unit|balanced] [iterations]
//! ```

use faer::Mat;
use gp_optim::{Control, Optimizer, Progress, ScgOptions};
use gpdm::synthetic::{ClosedCurve, rms_amplitude, rmse};
use gpdm::{DynamicsWeight, Gpdm, GpdmSettings, Sequences};
use rand::SeedableRng;
use rand::rngs::StdRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let q: usize = args.get(1).map_or(Ok(3), |s| s.parse())?;
    let weight = match args.get(2).map(String::as_str) {
        None | Some("balanced") => DynamicsWeight::Balanced,
        Some("unit") => DynamicsWeight::Unit,
        Some(other) => return Err(format!("unknown weight {other:?} (unit|balanced)").into()),
    };
    let iterations: usize = args.get(3).map_or(Ok(300), |s| s.parse())?;

    let (n, d, period) = (100, 30, 50.0);
    let curve = ClosedCurve::new(d, period, 7);
    let y = curve.noisy(n, 0.05, 11);
    let amplitude = rms_amplitude(y.as_ref());
    println!("data: N = {n}, D = {d}, two periods of {period} frames, std {amplitude:.4}");

    let settings = GpdmSettings {
        order: 2,
        dynamics_weight: weight,
        ..Default::default()
    };
    let mut model = Gpdm::new(y.as_ref(), q, Sequences::single(n), settings)?;
    println!(
        "GPDM order 2, q = {q}, λ = {:.2}; initial objective {:.4}",
        weight.value(d, q),
        model.objective()?
    );
    let opt = Optimizer::Scg(ScgOptions {
        max_iterations: iterations,
        ..Default::default()
    });
    let mut observer = |p: &Progress<'_>| {
        if p.iteration % 25 == 0 {
            println!(
                "  iteration {:4}  evaluations {:4}  objective {:.4}",
                p.iteration, p.evaluations, p.value
            );
        }
        Control::Continue
    };
    let report = model.fit_observed(&opt, &mut observer)?;
    println!(
        "fit: {} iterations, {} evaluations, stop {:?}, objective {:.4}",
        report.iterations, report.evaluations, report.stop, report.value
    );

    // Continue from the last two training states.
    let x = model.latents();
    let init = Mat::from_fn(2, q, |i, c| x[(n - 2 + i, c)]);
    let steps = 500;
    let roll = model.rollout_mean(Some(init.as_ref()), model.order() + steps)?;
    let y_gen = model.predict_y(roll.generated())?;
    let truth = curve.clean(n, 50);
    let err = rmse(y_gen.mean.as_ref().subrows(0, 50), truth.as_ref()).unwrap_or(f64::NAN);
    println!(
        "next 50 frames: RMSE {err:.4} = {:.3} of the data's std (target < 0.2)",
        err / amplitude
    );
    let last = rms_amplitude(y_gen.mean.as_ref().subrows(steps - 100, 100));
    let all = rms_amplitude(y_gen.mean.as_ref());
    println!(
        "500-step roll-out amplitude: last 100 frames {:.3}, all {:.3} of the training amplitude (target 0.5..1.5)",
        last / amplitude,
        all / amplitude
    );
    let mut rng = StdRng::seed_from_u64(1);
    let sample = model.rollout_stochastic(Some(init.as_ref()), model.order() + 50, &mut rng)?;
    let y_s = model.predict_y(sample.generated())?;
    let err_s = rmse(y_s.mean.as_ref(), truth.as_ref()).unwrap_or(f64::NAN);
    println!(
        "one stochastic roll-out (seed 1): RMSE of the next 50 frames {err_s:.4} = {:.3} of the std",
        err_s / amplitude
    );
    Ok(())
}
