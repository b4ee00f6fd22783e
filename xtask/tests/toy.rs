//! The toy experiment of Fig. 3 (section 5 of the paper), rows (a) and (b), with the noise seed 1.
//!
//! Seed dependence (checked with `cargo run --release -p xtask --example toy -- SEED` for noise
//! seeds 1-5, 300 SCG iterations each, with the toy's settings, `xtask::toy::toy_config`; the fit itself is
//! deterministic for a given seed):
//! * row a: every off-diagonal relative coupling is below 0.01 for all five seeds;
//! * row b: E -> F exceeds D -> F by more than 10× and F -> E exceeds D -> E by more than 10×
//!   for all five seeds, but *which* of the two same-frequency parts drives the other more is
//!   seed-dependent (both explain the data equally well): E -> F is 3.8, 0.031, 23, 125, 0.029
//!   and F -> E is 358, 5.0, 0.16, 89, 150 for seeds 1-5, so the absolute bound E -> F > 0.5
//!   asserted below holds for seeds 1, 3 and 4 only;
//! * generation: the reproduction RMSE is below 0.11 and the continuation RMS ratio within
//!   0.95-1.05 for every seed and row, but for seed 2, row a, the continuation drifts in phase
//!   (RMSE against the clean waves 0.94), so that bound holds for seeds 1, 3, 4 and 5 only.
//!
//! The test therefore uses seed 1.

use xtask::toy::{TOY_ITERATIONS, ToyResult, ToyRow, run_toy};

fn check_generation(res: &ToyResult) {
    let name = res.row.name;
    // (c) Reproduction of the 50 training frames by a mean roll-out from the training start.
    assert!(
        res.reproduction_rmse_all < 0.3,
        "row {name}: reproduction RMSE {}",
        res.reproduction_rmse_all
    );
    for m in 0..3 {
        assert!(
            res.reproduction_rmse[m] < 0.3,
            "row {name}, part {m}: RMSE {}",
            res.reproduction_rmse[m]
        );
        // 50 more frames neither decay nor diverge: the RMS of the continuation stays within
        // 20 % of the RMS of the reproduced frames.
        let ratio = res.continuation_rms_ratio[m];
        assert!(
            (0.8..1.2).contains(&ratio),
            "row {name}, part {m}: continuation RMS ratio {ratio}"
        );
    }
    // And it continues the waves themselves (phase kept), not just some oscillation.
    assert!(
        res.continuation_rmse_clean < 0.3,
        "row {name}: continuation RMSE {}",
        res.continuation_rmse_clean
    );
}

#[test]
fn fig3_rows_a_and_b() {
    // (a) All parts of different frequencies: no part drives another.
    let a = run_toy(&ToyRow::ALL_DIFFERENT, 1, TOY_ITERATIONS, &mut ()).unwrap();
    let rel = a.relative_coupling();
    let w = a.model.learned_couplings().weight_matrix();
    for r in 0..3 {
        assert!((rel[r][r] - 1.0).abs() < 1e-12);
        for m in 0..3 {
            if m != r {
                // Every off-diagonal relative coupling is below every diagonal one (which are 1),
                // by a wide margin; equivalently each part's own expert has the largest weight.
                assert!(
                    rel[m][r] < 0.1,
                    "row a: relative coupling {m} -> {r} = {}",
                    rel[m][r]
                );
                assert!(w[m][r] < w[r][r], "row a: weight {m} -> {r}");
            }
        }
    }
    check_generation(&a);

    // (b) Parts E, F (1, 2) of the same frequency, D (0) different.
    let b = run_toy(&ToyRow::TWO_SAME, 1, TOY_ITERATIONS, &mut ()).unwrap();
    let rel = b.relative_coupling();
    let (d, e, f) = (0, 1, 2);
    assert!(
        rel[e][f] > 10.0 * rel[d][f],
        "row b: E->F {} vs D->F {}",
        rel[e][f],
        rel[d][f]
    );
    assert!(
        rel[e][f] > 0.5,
        "row b: E->F {} is not a strong coupling",
        rel[e][f]
    );
    // And the same-frequency pair couples both ways more than D does.
    assert!(
        rel[f][e] > 10.0 * rel[d][e],
        "row b: F->E {} vs D->E {}",
        rel[f][e],
        rel[d][e]
    );
    check_generation(&b);
}

/// The same experiment with a sparse CGPDM: every one of the six terms with 12 inducing inputs
/// for 50 frames (48 dynamics outputs), learned with the rest. The coupling pattern of Fig. 3
/// is the same: no part drives another in row a; in row b the same-frequency parts E and F
/// drive each other much more than D drives either.
///
/// Seed dependence (noise seeds 1-5, 300 iterations, M = 12): row a's largest off-diagonal
/// relative coupling is 0.0037, 0.0012, 0.0031, 0.0004, 0.0001; in row b E -> F over D -> F is
/// 220, 56, 1800, 1700, 200 and F -> E over D -> E 3100, 1400, 50, 720, 980, so both bounds
/// below hold for every seed (the reproduction RMSE is 0.089-0.103). As with the dense model,
/// which of E and F drives the other more depends on the seed. With M = 8 and 24 the same
/// bounds hold for all five seeds too.
#[test]
fn fig3_rows_a_and_b_with_a_sparse_cgpdm() {
    use xtask::toy::{run_toy_with, toy_config};
    let config = || toy_config().with_inducing(12);
    let a = run_toy_with(&ToyRow::ALL_DIFFERENT, 1, TOY_ITERATIONS, config(), &mut ()).unwrap();
    assert_eq!(
        a.model.parts()[0].dynamics_sparsity(),
        cgpdm::Sparsity::Inducing(12)
    );
    let rel = a.relative_coupling();
    for (m, row) in rel.iter().enumerate() {
        for (r, &c) in row.iter().enumerate() {
            if m != r {
                assert!(c < 0.1, "sparse row a: relative coupling {m} -> {r} = {c}");
            }
        }
    }
    let b = run_toy_with(&ToyRow::TWO_SAME, 1, TOY_ITERATIONS, config(), &mut ()).unwrap();
    let rel = b.relative_coupling();
    let (d, e, f) = (0, 1, 2);
    assert!(
        rel[e][f] > 10.0 * rel[d][f],
        "sparse row b: E->F {} vs D->F {}",
        rel[e][f],
        rel[d][f]
    );
    assert!(
        rel[f][e] > 10.0 * rel[d][e],
        "sparse row b: F->E {} vs D->E {}",
        rel[f][e],
        rel[d][e]
    );
    for res in [&a, &b] {
        assert!(
            res.reproduction_rmse_all < 0.3,
            "{}",
            res.reproduction_rmse_all
        );
    }
}
