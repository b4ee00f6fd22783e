//! Laplace intervals of the learned couplings (`Cgpdm::coupling_intervals`).

use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, Learn, PartSpec};
use faer::Mat;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// Part B copies part A four frames later; A's phase has noise 0.05 per frame. Two channels
/// per part (cos, sin), observation noise 0.01.
fn lagged_copy(n: usize, seed: u64) -> Mat<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut th = rng.random::<f64>() * 6.0;
    let mut phase = Vec::with_capacity(n + 4);
    for _ in 0..n + 4 {
        phase.push(th);
        let e: f64 = rng.sample(StandardNormal);
        th += 2.0 * std::f64::consts::PI / 20.0 + 0.05 * e;
    }
    Mat::from_fn(n, 4, |t, c| {
        let p = if c < 2 { phase[t + 4] } else { phase[t] };
        let e: f64 = rng.sample(StandardNormal);
        (if c % 2 == 0 { p.cos() } else { p.sin() }) + 0.01 * e
    })
}

fn fitted(n: usize, seed: u64) -> Cgpdm {
    let y = lagged_copy(n, seed);
    let parts = vec![
        PartSpec::new("A", vec![0, 1], 2),
        PartSpec::new("B", vec![2, 3], 2),
    ];
    let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(parts)).unwrap();
    model.fit(&FitOptions::default()).unwrap();
    model
}

#[test]
fn intervals_contain_the_estimate_obey_the_curvature_bound_and_narrow_with_data() {
    for seed in [1, 2] {
        let short = fitted(60, seed);
        let long = fitted(240, seed);
        let (si, li) = (
            short.coupling_intervals().unwrap(),
            long.coupling_intervals().unwrap(),
        );
        assert_eq!(si.len(), 2);
        for i in si.iter().chain(&li) {
            assert!(i.identified, "{i:?}");
            assert!(i.lower < i.relative && i.relative < i.upper, "{i:?}");
        }
        for i in &li {
            assert_eq!(i.learned, long.learned_couplings().relative(i.from, i.to));
        }
        // A -> B (the leader's coupling) is pinned better by four times the frames.
        let ab = |v: &[cgpdm::CouplingInterval]| {
            v.iter().find(|i| i.from == 0 && i.to == 1).unwrap().ln_sd
        };
        assert!(ab(&li) < ab(&si), "seed {seed}: {} vs {}", ab(&li), ab(&si));

        // Cauchy-Schwarz: (cᵀc)² ≤ (cᵀHc)(cᵀH⁻¹c), so the variance of ln(σ²_rr/σ²_mr) is at
        // least 4 / (second difference of the objective along c = e_rr − e_mr).
        // (at a model whose couplings are at their conditional optimum, so that the intervals
        // and the second difference are taken at the same point)
        let mut long = long.clone();
        long.fit(&FitOptions::scg(2000).with_learn(Learn::CouplingsOnly))
            .unwrap();
        let li = long.coupling_intervals().unwrap();
        let mut f = long.objective_fn(Learn::CouplingsOnly).unwrap();
        let x0 = f.initial();
        let lay = long.layout();
        let pos = |i| f.free_indices().iter().position(|&j| j == i).unwrap();
        let (irr, imr) = (pos(lay.coupling_index(1, 1)), pos(lay.coupling_index(0, 1)));
        let mut g = vec![0.0; x0.len()];
        let eps = 1e-3;
        let mut at = |s: f64| {
            let mut x = x0.clone();
            x[irr] += s;
            x[imr] -= s;
            f.evaluate(&x, &mut g).unwrap()
        };
        let d2 = (at(eps) - 2.0 * at(0.0) + at(-eps)) / (eps * eps);
        let var = ab(&li).powi(2);
        assert!(d2 > 0.0);
        assert!(
            var >= 4.0 / d2 * (1.0 - 1e-3),
            "var {var} vs bound {}",
            4.0 / d2
        );
    }
}
