//! The coupling-validity suite on a few small cases with the library's defaults: independent
//! oscillators read weak, a lagged copy with phase noise reads directed from the leader, and the
//! paper's toys keep their patterns. Every property is checked for several seeds (the
//! categories must hold for each, not on average); `cargo xtask paper coupling` runs the whole
//! suite (5 seeds, noise 0.005-0.1, 50-1000 frames).

use cgpdm::{CgpdmConfig, FitOptions};
use xtask::coupling::{Case, Category, Expected, SuiteError, System, generate, run_case};

fn case(system: System, frames: usize, noise: f64, seed: u64) -> Case {
    Case {
        system,
        frames,
        noise,
        seed,
    }
}

fn check(system: System, frames: usize, noise: f64, seeds: &[u64]) {
    for &seed in seeds {
        let c = case(system, frames, noise, seed);
        let r = run_case(&c, CgpdmConfig::new, &FitOptions::default()).expect("fit");
        assert!(r.converged, "{c}: did not converge");
        for (e, ok, observed) in &r.checks {
            assert!(
                ok,
                "{c}: pair {}-{} expected {}, observed {observed} (relative {:?})",
                e.m,
                e.r,
                e.category.name(),
                r.relative
            );
        }
    }
}

#[test]
fn independent_oscillators_are_weakly_coupled() {
    check(System::Independent, 150, 0.02, &[1, 2]);
}

#[test]
fn a_lagged_copy_with_phase_noise_is_driven_by_its_leader() {
    check(System::LaggedCopy, 200, 0.02, &[1, 2]);
}

#[test]
fn the_paper_toys_keep_their_patterns() {
    check(System::ToyA, 0, 0.0, &[1, 2]);
    check(System::ToyB, 0, 0.0, &[1, 2]);
}

#[test]
fn categories_follow_their_definitions() {
    let rel = |mr: f64, rm: f64| vec![vec![1.0, mr], vec![rm, 1.0]];
    let e = |category| Expected {
        m: 0,
        r: 1,
        category,
    };
    assert!(e(Category::Weak).holds(&rel(0.05, 0.01)));
    assert!(!e(Category::Weak).holds(&rel(0.051, 0.01)));
    assert!(e(Category::Strong).holds(&rel(0.01, 0.3)));
    assert!(!e(Category::Strong).holds(&rel(0.29, 0.29)));
    assert!(e(Category::Directed).holds(&rel(0.375, 0.125))); // exactly 3×, exact in binary
    assert!(!e(Category::Directed).holds(&rel(0.375, 0.126)));
    assert!(!e(Category::Directed).holds(&rel(0.09, 0.001)));
    // the reverse direction is not the expected one
    assert!(!e(Category::Directed).holds(&rel(0.001, 0.5)));
    assert_eq!(e(Category::Directed).observed(&rel(0.001, 0.5)), "1→0");
}

#[test]
fn generated_series_have_their_shape_and_are_reproducible() {
    for system in System::ALL {
        let c = case(system, 120, 0.01, 3);
        let (y, parts) = generate(&c).unwrap();
        let (y2, _) = generate(&c).unwrap();
        assert_eq!(y, y2, "{system}: same seed, same data");
        let (y3, _) = generate(&Case { seed: 4, ..c }).unwrap();
        assert_ne!(y, y3, "{system}: another seed, other data");
        assert_eq!(parts.len(), system.n_parts());
        let frames = if system.fixed_size() { 50 } else { 120 };
        assert_eq!(y.nrows(), frames);
        assert!((0..y.nrows()).all(|i| (0..y.ncols()).all(|j| y[(i, j)].is_finite())));
    }
    // the lagged copy is the leader five frames later, up to observation noise
    let (y, _) = generate(&case(System::LaggedCopyClean, 100, 0.0, 1)).unwrap();
    let (a, b) = (y.subcols(0, 6), y.subcols(6, 6));
    // B's channels are a linear map of A's state, so B(t) lies in the span of A(t - 5)'s
    // channels: the residual of the least-squares fit of B(t) on A(t - 5) is ~0.
    let n = 100 - xtask::coupling::LAG;
    let x = a.subrows(0, n).to_owned();
    let t = b.subrows(xtask::coupling::LAG, n).to_owned();
    let xtx = x.transpose() * &x;
    let mut reg = xtx.clone();
    for i in 0..6 {
        reg[(i, i)] += 1e-9;
    }
    let w = faer::linalg::solvers::Solve::solve(
        &reg.llt(faer::Side::Lower).unwrap(),
        x.transpose() * &t,
    );
    let res = &t - &x * &w;
    let rms = (res.squared_norm_l2() / (n * 6) as f64).sqrt();
    assert!(rms < 1e-4, "lagged copy residual {rms}");
}

#[test]
fn bad_cases_are_typed_errors() {
    assert!(matches!(
        generate(&case(System::Independent, 5, 0.02, 1)),
        Err(SuiteError::BadLength { frames: 5, .. })
    ));
    assert!(matches!(
        generate(&case(System::Independent, 100, -1.0, 1)),
        Err(SuiteError::BadNoise { .. })
    ));
    assert!(matches!(
        generate(&case(System::Independent, 100, f64::NAN, 1)),
        Err(SuiteError::BadNoise { .. })
    ));
    let e = System::parse("nope").unwrap_err();
    assert!(e.to_string().contains("independent"), "{e}");
}
