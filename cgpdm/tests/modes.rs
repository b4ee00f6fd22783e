//! Training modes: joint, separate (cross experts cut) and couplings-only (separate, then only
//! the coupling variances and gains learned, the parts held).

mod common;

use cgpdm::{COUPLINGS_ONLY_START, FitOptions, TrainingMode};

#[test]
fn separate_cuts_every_cross_expert_and_couplings_only_moves_only_couplings_and_gains() {
    let start = common::random_model(&[3, 2], 2, &[14, 12], 2, 7);
    let options = FitOptions::scg(150);

    let mut separate = start.clone();
    separate
        .fit(&options.clone().with_mode(TrainingMode::Separate))
        .unwrap();
    let c = separate.learned_couplings();
    assert!(!c.is_active(0, 1) && !c.is_active(1, 0));
    assert!(c.is_active(0, 0) && c.is_active(1, 1));

    let mut both = start.clone();
    let report = both
        .fit(&options.clone().with_mode(TrainingMode::CouplingsOnly))
        .unwrap();
    assert!(report.optim.iterations > 0);
    let c = both.learned_couplings();
    assert!(c.is_active(0, 1) && c.is_active(1, 0));
    // every parameter other than the couplings and gains is the separate fit's, bit for bit
    let lay = both.layout();
    let (a, b) = (separate.params(), both.params());
    let coupling: Vec<usize> = (0..2)
        .flat_map(|m| (0..2).map(move |r| (m, r)))
        .map(|(m, r)| lay.coupling_index(m, r))
        .chain((0..2).map(|r| lay.gain_index(r)))
        .collect();
    for i in 0..a.len() {
        if !coupling.contains(&i) {
            assert_eq!(
                a[i], b[i],
                "parameter {i} moved in the couplings-only stage"
            );
        }
    }
    // the couplings moved away from their start
    let rel = c.relative(0, 1);
    assert!((rel - COUPLINGS_ONLY_START).abs() > 1e-6, "{rel}");
    // and the couplings-only stage ends no worse than it starts: the separate fit with every
    // cross expert restored at COUPLINGS_ONLY_START
    let mut restored = separate.clone();
    let mut cs = restored.couplings().clone();
    for (m, r) in [(0, 1), (1, 0)] {
        let own = cs.variance(r, r).unwrap();
        cs.set_variance(m, r, own / COUPLINGS_ONLY_START).unwrap();
    }
    restored.set_couplings(cs).unwrap();
    assert!(both.objective().unwrap() <= restored.objective().unwrap() + 1e-9);
}

/// The couplings-only mode is the separate fit followed by its second stage, bit for bit (what
/// `cgpdm evaluate` relies on to score both rows from one separate fit).
#[test]
fn couplings_only_is_the_separate_fit_then_the_cross_couplings_stage() {
    for seed in [3, 8] {
        let start = common::random_model(&[3, 2], 2, &[14, 12], 2, seed);
        let options = FitOptions::scg(60);
        let mut once = start.clone();
        once.fit(&options.clone().with_mode(TrainingMode::CouplingsOnly))
            .unwrap();
        let mut staged = start.clone();
        staged
            .fit(&options.clone().with_mode(TrainingMode::Separate))
            .unwrap();
        staged.fit_couplings(&options).unwrap();
        assert_eq!(once.params(), staged.params(), "seed {seed}");
        assert_eq!(
            once.learned_couplings(),
            staged.learned_couplings(),
            "seed {seed}"
        );
    }
}
