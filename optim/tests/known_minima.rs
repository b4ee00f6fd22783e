//! Both optimisers on problems with known minima: they reach the minimum to 1e-8 in value
//! within the stated limits, and every report obeys the common laws (`check_report`).

mod common;
use common::*;
use gp_optim::{MinimizeOptions, Objective, Optimizer, Report, ScgOptions, StopReason};
use std::cell::Cell;

/// The optimisers under test, with the limits the tests allow them. The limits are set by
/// the ill-conditioned quadratic: minimize.m's loose line search (σ = 0.1) and SCG's restart
/// every n steps both lose conjugacy there, so it takes thousands of iterations (about
/// 10 000 line searches / 6 000 SCG steps); the other problems stop far earlier.
fn optimisers() -> [(&'static str, Optimizer); 2] {
    [
        (
            "minimize",
            Optimizer::Minimize(MinimizeOptions::from_length(20_000)),
        ),
        (
            "scg",
            Optimizer::Scg(ScgOptions {
                max_iterations: 20_000,
                tol_x: 1e-12,
                tol_f: 1e-16,
                ..ScgOptions::default()
            }),
        ),
    ]
}

fn run(opt: &Optimizer, f: &mut impl Objective, x0: &[f64]) -> Report {
    let report = opt.run(f, x0, &mut ()).expect("valid start");
    check_report(f, x0, &report);
    report
}

#[test]
fn rosenbrock_2d_reaches_zero_at_ones() {
    let x0 = rosenbrock_start(2);
    for (name, opt) in optimisers() {
        let r = run(&opt, &mut rosenbrock, &x0);
        assert!(r.value < 1e-8, "{name}: {r:?}");
        for xi in &r.x {
            assert!((xi - 1.0).abs() < 1e-3, "{name}: {:?}", r.x);
        }
    }
}

#[test]
fn rosenbrock_20d_reaches_zero_at_ones() {
    let x0 = rosenbrock_start(20);
    for (name, opt) in optimisers() {
        let r = run(&opt, &mut rosenbrock, &x0);
        assert!(r.value < 1e-8, "{name}: {r:?}");
        for xi in &r.x {
            assert!((xi - 1.0).abs() < 1e-3, "{name}: {:?}", r.x);
        }
    }
}

#[test]
fn chained_rosenbrock_20d_reaches_zero_at_ones() {
    let x0 = rosenbrock_start(20);
    // The gradient is right (central differences).
    let (h, mut g, mut gp, mut gm) = (1e-6, vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
    chained_rosenbrock(&x0, &mut g);
    for i in 0..20 {
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[i] += h;
        xm[i] -= h;
        let fd = (chained_rosenbrock(&xp, &mut gp) - chained_rosenbrock(&xm, &mut gm)) / (2.0 * h);
        assert!(
            (fd - g[i]).abs() < 1e-6 * (1.0 + g[i].abs()),
            "{i}: {fd} vs {}",
            g[i]
        );
    }
    for (name, opt) in optimisers() {
        let mut f = chained_rosenbrock;
        let r = run(&opt, &mut f, &x0);
        assert!(r.value < 1e-8, "{name}: {r:?}");
        for xi in &r.x {
            assert!((xi - 1.0).abs() < 1e-3, "{name}: {:?}", r.x);
        }
    }
}

#[test]
fn ill_conditioned_quadratic_reaches_the_linear_systems_solution() {
    let n = 20;
    let x_star: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin() + 0.5).collect();
    let x0 = vec![0.0; n];
    for (name, opt) in optimisers() {
        let mut q = IllQuadratic::new(n, 1e6, &x_star);
        let cond = q.lambda[n - 1] / q.lambda[0];
        assert!((cond - 1e6).abs() < 1e-3);
        let r = run(&opt, &mut q, &x0);
        assert!(r.value < 1e-8, "{name}: {} after {}", r.value, r.iterations);
        // The returned point solves A x = b: small residual and close to x*.
        let mut ax = vec![0.0; n];
        q.apply_a(&r.x, &mut ax);
        let res: f64 = ax
            .iter()
            .zip(&q.b)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let bn: f64 = q.b.iter().map(|b| b * b).sum::<f64>().sqrt();
        assert!(res / bn < 1e-8, "{name}: relative residual {}", res / bn);
        for (xi, si) in r.x.iter().zip(&x_star) {
            assert!((xi - si).abs() < 1e-6, "{name}: {xi} vs {si}");
        }
    }
}

#[test]
fn zero_gradient_at_start_stops_at_once() {
    let x0 = [3.0, -2.0, 0.5];
    for (name, opt) in optimisers() {
        let mut f = |x: &[f64], g: &mut [f64]| {
            let mut v = 0.0;
            for (i, (gi, xi)) in g.iter_mut().zip(x).enumerate() {
                let e = xi - x0[i];
                *gi = 2.0 * e;
                v += e * e;
            }
            v
        };
        let r = run(&opt, &mut f, &x0);
        assert_eq!(r.stop, StopReason::ZeroGradient, "{name}");
        assert_eq!(r.x, x0, "{name}");
        assert_eq!(r.evaluations, 1, "{name}");
        assert_eq!(r.iterations, 0, "{name}");
        assert_eq!(r.value, 0.0, "{name}");
    }
}

#[test]
fn nan_region_is_avoided_and_the_minimum_still_reached() {
    let x0 = vec![-20.0; 5];
    for (name, opt) in optimisers() {
        let nan_hits = Cell::new(0usize);
        let mut f = |x: &[f64], g: &mut [f64]| {
            let v = huber_with_nan(x, g);
            if v.is_nan() {
                nan_hits.set(nan_hits.get() + 1);
            }
            v
        };
        let r = run(&opt, &mut f, &x0);
        assert!(
            nan_hits.get() > 0,
            "{name}: the NaN region was never probed"
        );
        assert!(r.value - 1.0 < 1e-8, "{name}: {r:?}");
        assert!(r.x[0] <= 2.0);
    }
}

#[test]
fn returned_value_is_the_best_value_evaluated() {
    let x0 = rosenbrock_start(6);
    for (name, opt) in optimisers() {
        let best = Cell::new(f64::INFINITY);
        let mut f = |x: &[f64], g: &mut [f64]| {
            let v = rosenbrock(x, g);
            best.set(best.get().min(v));
            v
        };
        // Stop early, mid-descent, so the property is not just "both reached 0".
        let opt = match opt {
            Optimizer::Minimize(_) => Optimizer::Minimize(MinimizeOptions::from_length(7)),
            Optimizer::Scg(o) => Optimizer::Scg(gp_optim::ScgOptions {
                max_iterations: 9,
                ..o
            }),
        };
        let r = run(&opt, &mut f, &x0);
        assert!(r.value > 1e-3, "{name}: stopped too late to be a test");
        assert_eq!(r.value, best.get(), "{name}");
    }
}
