//! Issue 19, items 1-3: the Jacobian of the mean dynamics map (against central differences and
//! against `predict_next`), the Lyapunov spectrum of maps with known spectra, and the
//! classification of attractors, of test maps and of a fitted model.

mod common;

use cgpdm::faer::Mat;
use cgpdm::stability::maps::{Henon, Hopf, LinearMap, ProductMap};
use cgpdm::stability::{
    Attractor, ClassifyOptions, DynamicsMap, LyapunovOptions, Map, StabilityError, classify,
    lyapunov_spectrum,
};
use cgpdm::{
    Cgpdm, CgpdmConfig, CouplingPreset, FitOptions, InitialState, ModelSparsity, PartSpec, Sparsity,
};

// ---- helpers -------------------------------------------------------------------------------

/// Central differences of F: column j is (F(s + h e_j) − F(s − h e_j)) / 2h.
fn fd_jacobian(map: &dyn Map, s: &[f64], h: f64) -> Mat<f64> {
    let n = map.dim();
    let mut j = Mat::zeros(n, n);
    let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
    for c in 0..n {
        let mut sp = s.to_vec();
        let mut sm = s.to_vec();
        sp[c] += h;
        sm[c] -= h;
        map.step(&sp, &mut plus).unwrap();
        map.step(&sm, &mut minus).unwrap();
        for r in 0..n {
            j[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    j
}

/// Largest |analytic − central difference| over the Jacobian's entries, relative to
/// 1 + max |entry|.
fn jacobian_error(map: &dyn Map, s: &[f64]) -> f64 {
    let n = map.dim();
    let mut analytic = Mat::zeros(n, n);
    map.jacobian(s, analytic.as_mut()).unwrap();
    let fd = fd_jacobian(map, s, 1e-5);
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for r in 0..n {
        for c in 0..n {
            worst = worst.max((analytic[(r, c)] - fd[(r, c)]).abs());
            scale = scale.max(analytic[(r, c)].abs());
        }
    }
    worst / (1.0 + scale)
}

fn sorted_desc(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

/// An orthogonal 4×4 matrix (Gram-Schmidt of a fixed full-rank matrix).
fn orthogonal4() -> Mat<f64> {
    let mut q = Mat::from_fn(4, 4, |i, j| {
        ((i * 7 + j * 3) % 5) as f64 + if i == j { 3.0 } else { 0.0 }
    });
    for j in 0..4 {
        for i in 0..j {
            let d: f64 = (0..4).map(|k| q[(k, i)] * q[(k, j)]).sum();
            for k in 0..4 {
                q[(k, j)] -= d * q[(k, i)];
            }
        }
        let n: f64 = (0..4).map(|k| q[(k, j)] * q[(k, j)]).sum::<f64>().sqrt();
        for k in 0..4 {
            q[(k, j)] /= n;
        }
    }
    q
}

fn hopf() -> Hopf {
    Hopf {
        mu: 1.0,
        omega: 1.0,
        h: 0.1,
    }
}

// ---- test maps: Jacobians ------------------------------------------------------------------

#[test]
fn the_test_maps_jacobians_match_central_differences() {
    let q = orthogonal4();
    let lin = LinearMap::new(Mat::from_fn(4, 4, |i, j| q[(i, j)] + 0.1 * i as f64)).unwrap();
    let henon = Henon::classical();
    let one_hopf = hopf();
    let product = ProductMap {
        a: hopf(),
        b: Hopf {
            mu: 0.5,
            omega: 2f64.sqrt(),
            h: 0.1,
        },
    };
    let cases: Vec<(&dyn Map, Vec<f64>)> = vec![
        (&lin, vec![0.3, -1.0, 2.0, 0.5]),
        (&henon, vec![0.4, -0.2]),
        (&one_hopf, vec![0.7, -0.4]),
        (&product, vec![0.7, -0.4, 0.1, 0.9]),
    ];
    for (map, s) in cases {
        let e = jacobian_error(map, &s);
        assert!(e < 1e-8, "Jacobian error {e:e}");
    }
}

// ---- Lyapunov spectra of known maps --------------------------------------------------------

#[test]
fn symmetric_linear_map_spectrum_is_the_log_moduli_of_its_eigenvalues() {
    let eig = [0.9, 0.5, -0.3, 0.2];
    let q = orthogonal4();
    let a = Mat::from_fn(4, 4, |i, j| {
        (0..4).map(|k| q[(i, k)] * eig[k] * q[(j, k)]).sum()
    });
    let map = LinearMap::new(a).unwrap();
    let spec = lyapunov_spectrum(
        &map,
        &[1.0, 0.5, -0.2, 0.3],
        &LyapunovOptions::new(100, 10_000),
    )
    .unwrap();
    let want = sorted_desc(eig.iter().map(|v: &f64| v.abs().ln()).collect());
    for (got, want) in spec.exponents.iter().zip(&want) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    eprintln!("symmetric: {:?} (want {want:?})", spec.exponents);
}

#[test]
fn non_normal_linear_map_with_complex_eigenvalues() {
    // Real Schur form: a non-normal 2×2 block with eigenvalues 0.7 ± 0.5i (modulus √0.74),
    // then 0.6 and 0.3, with large couplings above the diagonal; then an orthogonal change of
    // basis.
    let (a, b, k) = (0.7, 0.5, 3.0);
    let t = [
        [a, -b * k, 2.0, -1.0],
        [b / k, a, 1.5, 0.5],
        [0.0, 0.0, 0.6, 4.0],
        [0.0, 0.0, 0.0, 0.3],
    ];
    let q = orthogonal4();
    let m = Mat::from_fn(4, 4, |i, j| {
        let mut v = 0.0;
        for p in 0..4 {
            for r in 0..4 {
                v += q[(i, p)] * t[p][r] * q[(j, r)];
            }
        }
        v
    });
    let map = LinearMap::new(m).unwrap();
    let spec = lyapunov_spectrum(
        &map,
        &[1.0, 0.0, 0.0, 0.0],
        &LyapunovOptions::new(100, 10_000),
    )
    .unwrap();
    let modulus = (a * a + b * b).sqrt();
    let want = [modulus.ln(), modulus.ln(), 0.6f64.ln(), 0.3f64.ln()];
    for (got, want) in spec.exponents.iter().zip(&want) {
        assert!((got - want).abs() < 1e-3, "{got} vs {want}");
    }
    eprintln!("non-normal: {:?} (want {want:?})", spec.exponents);
}

#[test]
fn henon_map_spectrum() {
    let spec = lyapunov_spectrum(
        &Henon::classical(),
        &[0.1, 0.1],
        &LyapunovOptions::new(1000, 100_000),
    )
    .unwrap();
    let largest = spec.largest();
    assert!((largest - 0.419).abs() < 0.01, "largest {largest}");
    assert!(
        (spec.sum() - 0.3f64.ln()).abs() < 1e-6,
        "sum {}",
        spec.sum()
    );
    assert!(spec.errors[0] > 0.0 && spec.errors[0] < 0.01);
    eprintln!(
        "Hénon: {:?} ± {:?}, sum − ln 0.3 = {:e}",
        spec.exponents,
        spec.errors,
        spec.sum() - 0.3f64.ln()
    );
}

#[test]
fn hopf_map_spectrum() {
    let map = hopf();
    let spec = lyapunov_spectrum(&map, &[0.5, 0.0], &LyapunovOptions::new(1000, 10_000)).unwrap();
    let radial = map.radial_exponent();
    assert!(spec.exponents[0].abs() < 1e-3, "{:?}", spec.exponents);
    assert!(
        ((spec.exponents[1] - radial) / radial).abs() < 0.01,
        "{:?} vs {radial}",
        spec.exponents
    );
    // Per second at 30 frames per second: × 30.
    let per_s = spec.per_second(30.0).unwrap();
    assert!((per_s.exponents[1] - 30.0 * spec.exponents[1]).abs() < 1e-12);
    assert!(per_s.per_second(30.0).is_err());
    assert!(spec.per_second(0.0).is_err());
    eprintln!("Hopf: {:?} (radial closed form {radial})", spec.exponents);
}

// ---- classification -----------------------------------------------------------------------

fn attractor(map: &dyn Map, s0: &[f64]) -> Attractor {
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions::new(1000, 10_000),
        ..ClassifyOptions::default()
    };
    classify(map, s0, &options).unwrap().attractor
}

#[test]
fn attractors_of_the_test_maps() {
    assert_eq!(attractor(&hopf(), &[0.5, 0.0]), Attractor::LimitCycle);
    let contracting =
        LinearMap::new(Mat::from_fn(2, 2, |i, j| [[0.8, 0.3], [-0.2, 0.5]][i][j])).unwrap();
    assert_eq!(attractor(&contracting, &[1.0, 1.0]), Attractor::FixedPoint);
    let torus = ProductMap {
        a: hopf(),
        b: Hopf {
            mu: 0.5,
            omega: 2f64.sqrt(),
            h: 0.1,
        },
    };
    assert_eq!(attractor(&torus, &[0.5, 0.0, 0.0, 0.3]), Attractor::Torus);
    assert_eq!(
        attractor(&Henon::classical(), &[0.1, 0.1]),
        Attractor::Chaotic
    );
    let expanding =
        LinearMap::new(Mat::from_fn(2, 2, |i, j| [[1.1, 0.0], [0.0, 0.5]][i][j])).unwrap();
    let c = classify(&expanding, &[1.0, 1.0], &ClassifyOptions::default()).unwrap();
    assert_eq!(c.attractor, Attractor::Diverging);
    assert!(c.spectrum.is_none() && c.divergence.is_some());
    // The Hopf map started at its unstable fixed point 0 stays there: a fixed point (the
    // amplitude rule), although its exponents are positive.
    assert_eq!(attractor(&hopf(), &[0.0, 0.0]), Attractor::FixedPoint);
}

/// A circle map locked to a period-5 orbit: r' = r + h(μ r − r³), θ' = θ + 2π/5 − c sin 5θ
/// (c = 0.1). On r = √μ the five points θ = 2πk/5 form a stable orbit (dθ'/dθ = 1 − 5c = 0.5),
/// so every exponent is negative while the motion keeps cycling: a limit cycle (locked), not a
/// fixed point. Its Jacobian here is central differences (the test is of the classification).
struct LockedCircle;

impl LockedCircle {
    fn polar(s: &[f64]) -> [f64; 2] {
        let (r, th) = (s[0].hypot(s[1]), s[1].atan2(s[0]));
        let (h, mu, c) = (0.1, 1.0, 0.1);
        let r2 = r + h * (mu * r - r * r * r);
        let th2 = th + 2.0 * std::f64::consts::PI / 5.0 - c * (5.0 * th).sin();
        [r2 * th2.cos(), r2 * th2.sin()]
    }
}

impl Map for LockedCircle {
    fn dim(&self) -> usize {
        2
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        out.copy_from_slice(&Self::polar(s));
        Ok(())
    }
    fn jacobian(
        &self,
        s: &[f64],
        mut out: cgpdm::faer::MatMut<'_, f64>,
    ) -> Result<(), StabilityError> {
        let h = 1e-6;
        for c in 0..2 {
            let (mut sp, mut sm) = (s.to_vec(), s.to_vec());
            sp[c] += h;
            sm[c] -= h;
            let (p, m) = (Self::polar(&sp), Self::polar(&sm));
            for i in 0..2 {
                out[(i, c)] = (p[i] - m[i]) / (2.0 * h);
            }
        }
        Ok(())
    }
}

#[test]
fn a_locked_periodic_orbit_is_a_limit_cycle_and_a_slow_decay_a_fixed_point() {
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions::new(1000, 10_000),
        ..ClassifyOptions::default()
    };
    let c = classify(&LockedCircle, &[0.9, 0.1], &options).unwrap();
    let spec = c.spectrum.as_ref().unwrap();
    // both exponents negative: ln|1 + h(μ − 3μ)| = ln 0.8 (the radius), ln 0.5 (the phase)
    assert!(
        (spec.exponents[0] - 0.8f64.ln()).abs() < 1e-3,
        "{:?}",
        spec.exponents
    );
    assert!(
        (spec.exponents[1] - 0.5f64.ln()).abs() < 1e-3,
        "{:?}",
        spec.exponents
    );
    assert!(
        spec.exponents.iter().all(|&l| l < -0.1),
        "{:?}",
        spec.exponents
    );
    assert_eq!(c.attractor, Attractor::LimitCycle);
    // a rotation that decays by 1e-4 per frame: every exponent inside the tolerance of 0, but
    // the amplitude falls by e^-1 over the run, so the motion comes to rest
    let a = 0.9999;
    let (cs, sn) = (0.3f64.cos(), 0.3f64.sin());
    let slow = LinearMap::new(Mat::from_fn(2, 2, |i, j| a * [[cs, -sn], [sn, cs]][i][j])).unwrap();
    let c = classify(&slow, &[1.0, 0.0], &options).unwrap();
    let spec = c.spectrum.as_ref().unwrap();
    assert!(
        spec.exponents.iter().all(|l| l.abs() < 1e-3),
        "{:?}",
        spec.exponents
    );
    assert!(spec.amplitude < 0.5 * spec.first_amplitude);
    assert_eq!(c.attractor, Attractor::FixedPoint);
    // the same rotation without decay keeps its amplitude: not a fixed point
    let neutral = LinearMap::new(Mat::from_fn(2, 2, |i, j| [[cs, -sn], [sn, cs]][i][j])).unwrap();
    let c = classify(&neutral, &[1.0, 0.0], &options).unwrap();
    assert_ne!(c.attractor, Attractor::FixedPoint);
    let bad = ClassifyOptions {
        decay_ratio: 0.0,
        ..options.clone()
    };
    assert!(matches!(
        classify(&LockedCircle, &[0.9, 0.1], &bad),
        Err(StabilityError::InvalidSetting {
            name: "decay_ratio",
            ..
        })
    ));
}

/// A map whose value becomes non-finite: Diverging, never a NaN exponent; a non-finite start
/// state and bad settings are errors.
#[test]
fn non_finite_values_are_divergence_or_errors() {
    struct Blowup;
    impl Map for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
            out[0] = if s[0] > 10.0 { f64::NAN } else { 2.0 * s[0] };
            Ok(())
        }
        fn jacobian(
            &self,
            _s: &[f64],
            mut out: cgpdm::faer::MatMut<'_, f64>,
        ) -> Result<(), StabilityError> {
            out[(0, 0)] = 2.0;
            Ok(())
        }
    }
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions {
            max_norm: f64::INFINITY,
            ..LyapunovOptions::new(10, 100)
        },
        ..ClassifyOptions::default()
    };
    /// The same, but the map reports the non-finite value as an error.
    struct Reporting;
    impl Map for Reporting {
        fn dim(&self) -> usize {
            1
        }
        fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
            Blowup.step(s, out)?;
            if out[0].is_finite() {
                Ok(())
            } else {
                Err(StabilityError::NonFinite {
                    what: "value",
                    step: 0,
                })
            }
        }
        fn jacobian(
            &self,
            s: &[f64],
            out: cgpdm::faer::MatMut<'_, f64>,
        ) -> Result<(), StabilityError> {
            Blowup.jacobian(s, out)
        }
    }
    let c = classify(&Blowup, &[1.0], &options).unwrap();
    assert_eq!(c.attractor, Attractor::Diverging);
    let c = classify(&Reporting, &[1.0], &options).unwrap();
    assert_eq!(c.attractor, Attractor::Diverging);
    assert_eq!(c.divergence.map(|d| d.0), Some(5));
    assert!(matches!(
        lyapunov_spectrum(&Blowup, &[1.0], &options.lyapunov),
        Err(StabilityError::Diverged { step: 5, .. })
    ));
    assert!(matches!(
        lyapunov_spectrum(&Blowup, &[f64::NAN], &options.lyapunov),
        Err(StabilityError::NonFinite { .. })
    ));
    assert!(matches!(
        lyapunov_spectrum(&Blowup, &[1.0, 2.0], &options.lyapunov),
        Err(StabilityError::Dimension { .. })
    ));
    let bad = LyapunovOptions {
        blocks: 1,
        ..LyapunovOptions::default()
    };
    assert!(matches!(
        lyapunov_spectrum(&Henon::classical(), &[0.1, 0.1], &bad),
        Err(StabilityError::InvalidSetting { name: "blocks", .. })
    ));
    let singular = LinearMap::new(Mat::from_fn(2, 2, |i, _| i as f64)).unwrap();
    assert!(matches!(
        lyapunov_spectrum(&singular, &[1.0, 1.0], &LyapunovOptions::new(0, 10)),
        Err(StabilityError::DegenerateTangent { .. })
    ));
}

// ---- the mean dynamics map of a model ------------------------------------------------------

/// F at training states equals `predict_next` (shift included) to 1e-12, and its Jacobian
/// matches central differences, at a few states of the model.
fn check_model_map(model: &Cgpdm, label: &str) {
    let map = DynamicsMap::new(model).unwrap();
    let p = model.order();
    assert_eq!(map.order(), p);
    let n = map.dim();
    let mut worst_f: f64 = 0.0;
    let mut worst_j: f64 = 0.0;
    for frame in [0, 2, 4] {
        let start: Vec<InitialState> = (0..model.n_parts())
            .map(|_| InitialState::FromTraining { sequence: 0, frame })
            .collect();
        let s = map.state_from(model, &start).unwrap();
        let parts = map.parts(&s).unwrap();
        let refs: Vec<_> = parts.iter().map(|m| m.as_ref()).collect();
        let next = model.predict_next(&refs).unwrap();
        let mut f = vec![0.0; n];
        map.step(&s, &mut f).unwrap();
        for (r, x) in next.iter().enumerate() {
            let b = map.block(r).unwrap();
            let q = x.len();
            for c in 0..q {
                worst_f = worst_f.max((f[b.start + c] - x[c]).abs());
                if p == 2 {
                    // The shift: the old newest point moves to the second slot.
                    assert_eq!(f[b.start + q + c], s[b.start + c]);
                }
            }
            assert_eq!(map.latest(&f, r).unwrap(), &f[b.start..b.start + q]);
        }
        // Off the training states as well: perturb.
        let off: Vec<f64> = s
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.05 * ((i * 5 % 7) as f64 - 3.0))
            .collect();
        worst_j = worst_j
            .max(jacobian_error(&map, &s))
            .max(jacobian_error(&map, &off));
    }
    // And against the roll-out: 6 frames of rollout_mean are 4 (order 2) or 5 steps of F.
    let start = model.training_start();
    let roll = model.rollout_mean(&start, 6).unwrap();
    let mut s = map.state_from(model, &start).unwrap();
    let mut next = vec![0.0; n];
    for t in p..6 {
        map.step(&s, &mut next).unwrap();
        std::mem::swap(&mut s, &mut next);
        for r in 0..model.n_parts() {
            for (c, v) in map.latest(&s, r).unwrap().iter().enumerate() {
                worst_f = worst_f.max((v - roll.latents[r][(t, c)]).abs());
            }
        }
    }
    eprintln!("{label}: |F − predict_next| ≤ {worst_f:e}, Jacobian FD error {worst_j:e}");
    assert!(worst_f <= 1e-12, "{label}: F differs by {worst_f:e}");
    assert!(worst_j < 1e-6, "{label}: Jacobian error {worst_j:e}");
}

fn sparse(c: CgpdmConfig) -> CgpdmConfig {
    c.with_sparsity(ModelSparsity::Terms {
        observation: Sparsity::Inducing(6),
        dynamics: Sparsity::Inducing(5),
    })
}

#[test]
fn dense_model_map_order_two_two_parts() {
    let model = common::random_model(&[3, 2], 2, &[12, 10], 2, 1);
    check_model_map(&model, "dense, order 2, 2 parts");
}

#[test]
fn dense_model_map_order_one_three_parts() {
    let model = common::random_model(&[2, 3, 2], 2, &[14], 1, 2);
    check_model_map(&model, "dense, order 1, 3 parts");
}

#[test]
fn sparse_model_map_orders_one_and_two() {
    for order in [1, 2] {
        let model = common::random_model_with(&[3, 2], 2, &[7, 6], order, 3, sparse);
        check_model_map(&model, &format!("sparse, order {order}, 2 parts"));
    }
}

#[test]
fn learned_kernel_model_map() {
    // RBF + linear + white with learnable (and perturbed) hyperparameters, order 2.
    let model = common::random_model_with(&[2, 2, 2], 1, &[12], 2, 4, |c| {
        c.with_dynamics_kernels(cgpdm::DynamicsKernels::Same(
            cgpdm::learned_dynamics_kernel(),
        ))
    });
    check_model_map(&model, "learned RBF + linear + white, order 2, 3 parts");
}

/// Modulation is honoured: after decoupling or cutting an expert, F equals the modulated
/// model's `predict_next` and the rows of part r have no entries in the columns of a cut
/// expert m.
#[test]
fn modulated_model_maps() {
    for (sparse_model, order) in [(false, 2), (true, 1)] {
        let mut model = if sparse_model {
            common::random_model_with(&[3, 2], 2, &[7, 6], order, 5, sparse)
        } else {
            common::random_model(&[3, 2, 2], 2, &[12, 10], order, 5)
        };
        let before = {
            let map = DynamicsMap::new(&model).unwrap();
            let s = map.state_from(&model, &model.training_start()).unwrap();
            let mut j = Mat::zeros(map.dim(), map.dim());
            map.jacobian(&s, j.as_mut()).unwrap();
            j
        };
        model.apply_preset(CouplingPreset::Decoupled).unwrap();
        check_model_map(&model, &format!("decoupled, sparse {sparse_model}"));
        let map = DynamicsMap::new(&model).unwrap();
        let s = map.state_from(&model, &model.training_start()).unwrap();
        let mut j = Mat::zeros(map.dim(), map.dim());
        map.jacobian(&s, j.as_mut()).unwrap();
        let mut changed: f64 = 0.0;
        for r in 0..model.n_parts() {
            let br = map.block(r).unwrap();
            for m in (0..model.n_parts()).filter(|&m| m != r) {
                for i in br.clone() {
                    for c in map.block(m).unwrap() {
                        assert_eq!(j[(i, c)], 0.0, "decoupled: part {r} reads part {m}");
                        changed = changed.max(before[(i, c)].abs());
                    }
                }
            }
        }
        assert!(
            changed > 0.0,
            "the coupled model's Jacobian had cross terms"
        );
        // Back to the learned couplings, then part 0 driven by part 1 only.
        model.apply_preset(CouplingPreset::AsLearned).unwrap();
        model.set_coupling(0, 0, f64::INFINITY).unwrap();
        check_model_map(
            &model,
            &format!("0 driven by the rest, sparse {sparse_model}"),
        );
        let map = DynamicsMap::new(&model).unwrap();
        let s = map.state_from(&model, &model.training_start()).unwrap();
        let mut j = Mat::zeros(map.dim(), map.dim());
        map.jacobian(&s, j.as_mut()).unwrap();
        let b0 = map.block(0).unwrap();
        let q0 = model.part(0).unwrap().latent_dim();
        for i in b0.start..b0.start + q0 {
            for c in b0.clone() {
                assert_eq!(
                    j[(i, c)],
                    0.0,
                    "a cut self-expert leaves no self-dependence"
                );
            }
        }
    }
}

/// A plain GPDM: the `gpdm` crate's dynamics predictor of the GPDM a one-part CGPDM is gives
/// the same map as the CGPDM, and its own `next`; its Jacobian matches central differences.
#[test]
fn gpdm_map_equals_the_one_part_cgpdm() {
    for order in [1, 2] {
        let y = common::random_data(20, &[3], 6);
        let config =
            CgpdmConfig::legacy(vec![PartSpec::new("only", vec![0, 1, 2], 2)]).with_order(order);
        let model = Cgpdm::new(y.as_ref(), config).unwrap();
        let gpdm = model.to_gpdm().unwrap();
        let pred = gpdm.dynamics_predictor().unwrap();
        let gmap = DynamicsMap::from_gpdm(&pred).unwrap();
        let cmap = DynamicsMap::new(&model).unwrap();
        assert_eq!((gmap.dim(), gmap.order()), (cmap.dim(), order));
        let s = cmap.state_from(&model, &model.training_start()).unwrap();
        let (mut fg, mut fc) = (vec![0.0; s.len()], vec![0.0; s.len()]);
        gmap.step(&s, &mut fg).unwrap();
        cmap.step(&s, &mut fc).unwrap();
        let mut mean = vec![0.0; 2];
        pred.next(
            cgpdm::faer::MatRef::from_row_major_slice(&s, 1, s.len()),
            &mut mean,
        )
        .unwrap();
        for c in 0..2 {
            assert!((fg[c] - mean[c]).abs() <= 1e-12);
            assert!((fg[c] - fc[c]).abs() <= 1e-9, "{} vs {}", fg[c], fc[c]);
        }
        assert!(jacobian_error(&gmap, &s) < 1e-6);
        check_model_map(&model, &format!("one-part CGPDM, order {order}"));
    }
}

#[test]
fn model_map_errors() {
    let model = common::random_model(&[3, 2], 2, &[12, 10], 2, 1);
    let map = DynamicsMap::new(&model).unwrap();
    let n = map.dim();
    let mut out = vec![0.0; n];
    assert!(matches!(
        map.step(&vec![0.0; n + 1], &mut out),
        Err(StabilityError::Dimension { .. })
    ));
    let mut nan = vec![0.0; n];
    nan[1] = f64::NAN;
    assert!(matches!(
        map.step(&nan, &mut out),
        Err(StabilityError::NonFinite { .. })
    ));
    let mut j = Mat::zeros(n, n + 1);
    assert!(map.jacobian(&vec![0.0; n], j.as_mut()).is_err());
    assert!(map.block(2).is_err());
    assert!(
        map.state_from(&model, &[InitialState::training_start(0)])
            .is_err()
    );
}

// ---- a fitted model ------------------------------------------------------------------------

/// Classifies the mean dynamics of a model fitted to 100 frames of a clean sinusoid (period 25
/// frames) seen in four channels with phase offsets, split into `parts` parts, run from the
/// training start. The model's initialisation and fit are deterministic, so the "seed" sets the
/// data: the sinusoid's phase (0.3 · seed).
fn fitted_sinusoid_attractor(parts: usize, seed: u64) -> Attractor {
    fitted_sinusoid_attractor_with(parts, seed, None)
}

/// [`fitted_sinusoid_attractor`] with a coupling preset applied after the fit.
fn fitted_sinusoid_attractor_with(
    parts: usize,
    seed: u64,
    preset: Option<CouplingPreset>,
) -> Attractor {
    let y = common::sinusoid(0.3 * seed as f64);
    let specs = if parts == 1 {
        vec![PartSpec::new("only", vec![0, 1, 2, 3], 2)]
    } else {
        vec![
            PartSpec::new("a", vec![0, 1], 1),
            PartSpec::new("b", vec![2, 3], 1),
        ]
    };
    let mut model = Cgpdm::new(y.as_ref(), CgpdmConfig::new(specs)).unwrap();
    model.fit(&FitOptions::scg(40)).unwrap();
    if let Some(p) = preset {
        model.apply_preset(p).unwrap();
    }
    let map = DynamicsMap::new(&model).unwrap();
    let s0 = map.state_from(&model, &model.training_start()).unwrap();
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions::new(2000, 4000),
        ..ClassifyOptions::default()
    };
    let c = classify(&map, &s0, &options).unwrap();
    let spec = c.spectrum.as_ref();
    eprintln!(
        "{parts} part(s), {preset:?}, seed {seed}: {:?}, exponents {:?} ± {:?}, amplitude {:?}",
        c.attractor,
        spec.map(|s| s.exponents.clone()),
        spec.map(|s| s.errors.clone()),
        spec.map(|s| s.amplitude)
    );
    c.attractor
}

#[test]
fn fitted_one_part_sinusoid_model_is_a_limit_cycle() {
    let results: Vec<_> = (1..=3)
        .map(|seed| fitted_sinusoid_attractor(1, seed))
        .collect();
    assert!(
        results.iter().all(|a| *a == Attractor::LimitCycle),
        "{results:?}"
    );
}

#[test]
fn fitted_two_part_sinusoid_model_is_a_limit_cycle() {
    let results: Vec<_> = (1..=3)
        .map(|seed| fitted_sinusoid_attractor(2, seed))
        .collect();
    assert!(
        results.iter().all(|a| *a == Attractor::LimitCycle),
        "{results:?}"
    );
}

/// Decoupled after the fit, the two parts of the two-part model are two independent
/// oscillators: each keeps its own phase, a torus (two exponents ≈ 0).
#[test]
fn decoupled_two_part_sinusoid_model_is_a_torus() {
    let results: Vec<_> = (1..=3)
        .map(|seed| fitted_sinusoid_attractor_with(2, seed, Some(CouplingPreset::Decoupled)))
        .collect();
    assert!(
        results.iter().all(|a| *a == Attractor::Torus),
        "{results:?}"
    );
}

/// A compact sparse model (saved without its training data) gives the same map as the full
/// model, before and after a modulation.
#[test]
fn compact_model_map_equals_the_full_one() {
    let mut model = common::random_model_with(&[3, 2], 2, &[30, 26], 2, 12, |c| c.with_inducing(8));
    let json = serde_json::to_string(&model.to_saved_compact().unwrap()).unwrap();
    let mut compact = Cgpdm::from_json(&json).unwrap();
    assert!(compact.is_compact());
    for preset in [
        None,
        Some(CouplingPreset::DrivenBy {
            driven: 1,
            driver: 0,
        }),
    ] {
        if let Some(p) = preset {
            model.apply_preset(p).unwrap();
            compact.apply_preset(p).unwrap();
        }
        let (a, b) = (
            DynamicsMap::new(&model).unwrap(),
            DynamicsMap::new(&compact).unwrap(),
        );
        let s = a.state_from(&model, &model.training_start()).unwrap();
        assert_eq!(
            s,
            b.state_from(&compact, &compact.training_start()).unwrap()
        );
        let (mut fa, mut fb) = (vec![0.0; s.len()], vec![0.0; s.len()]);
        a.step(&s, &mut fa).unwrap();
        b.step(&s, &mut fb).unwrap();
        assert_eq!(fa, fb);
        let (mut ja, mut jb) = (Mat::zeros(s.len(), s.len()), Mat::zeros(s.len(), s.len()));
        a.jacobian(&s, ja.as_mut()).unwrap();
        b.jacobian(&s, jb.as_mut()).unwrap();
        assert_eq!(ja, jb);
        check_model_map(&model, &format!("sparse 30 + 26 frames, preset {preset:?}"));
    }
}

// ---- issue 19 items 2 (per part) and 3: per-part attractors, rest, phase lock -------------

/// Two coupled phase oscillators on unit circles, embedded in the plane with a radial
/// contraction so that the map is smooth with a Jacobian:
///
/// ```text
/// θ_1' = θ_1 + ω + K sin(θ_2 − θ_1),   θ_2' = θ_2 + ω + K sin(θ_1 − θ_2),   r_i' = 1 + c (r_i − 1)
/// s = (r_1 cos θ_1, r_1 sin θ_1, r_2 cos θ_2, r_2 sin θ_2)
/// ```
///
/// The phase difference e = θ_1 − θ_2 follows e' = e − 2K sin e ≈ (1 − 2K) e; the common phase
/// is neutral; so the exponents are 0, ln|1 − 2K|, ln c, ln c.
struct PhaseOscillators {
    omega: f64,
    k: f64,
    c: f64,
}

impl PhaseOscillators {
    fn polar(s: &[f64]) -> [(f64, f64); 2] {
        [
            (s[0].hypot(s[1]), s[1].atan2(s[0])),
            (s[2].hypot(s[3]), s[3].atan2(s[2])),
        ]
    }
    fn start(theta1: f64, theta2: f64) -> Vec<f64> {
        vec![theta1.cos(), theta1.sin(), theta2.cos(), theta2.sin()]
    }
}

impl Map for PhaseOscillators {
    fn dim(&self) -> usize {
        4
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        let [(r1, t1), (r2, t2)] = Self::polar(s);
        let n1 = t1 + self.omega + self.k * (t2 - t1).sin();
        let n2 = t2 + self.omega + self.k * (t1 - t2).sin();
        let (q1, q2) = (1.0 + self.c * (r1 - 1.0), 1.0 + self.c * (r2 - 1.0));
        out.copy_from_slice(&[q1 * n1.cos(), q1 * n1.sin(), q2 * n2.cos(), q2 * n2.sin()]);
        Ok(())
    }
    fn jacobian(
        &self,
        s: &[f64],
        mut out: cgpdm::faer::MatMut<'_, f64>,
    ) -> Result<(), StabilityError> {
        let [(r1, t1), (r2, t2)] = Self::polar(s);
        let n = [
            t1 + self.omega + self.k * (t2 - t1).sin(),
            t2 + self.omega + self.k * (t1 - t2).sin(),
        ];
        let q = [1.0 + self.c * (r1 - 1.0), 1.0 + self.c * (r2 - 1.0)];
        let cd = (t2 - t1).cos();
        // ∂θ_i'/∂θ_j
        let dth = [
            [1.0 - self.k * cd, self.k * cd],
            [self.k * cd, 1.0 - self.k * cd],
        ];
        // ∂θ_j/∂s and ∂r_j/∂s of part j (2 columns each)
        let polar_grad = |j: usize| {
            let (x, y) = (s[2 * j], s[2 * j + 1]);
            let r2 = x * x + y * y;
            let r = r2.sqrt();
            ([-y / r2, x / r2], [x / r, y / r])
        };
        out.fill(0.0);
        for i in 0..2 {
            let (cs, sn) = (n[i].cos(), n[i].sin());
            for j in 0..2 {
                let (dtheta, dr) = polar_grad(j);
                for k in 0..2 {
                    let d_n = dth[i][j] * dtheta[k];
                    let d_q = if i == j { self.c * dr[k] } else { 0.0 };
                    out[(2 * i, 2 * j + k)] = d_q * cs - q[i] * sn * d_n;
                    out[(2 * i + 1, 2 * j + k)] = d_q * sn + q[i] * cs * d_n;
                }
            }
        }
        Ok(())
    }
}

/// s_0, F(s_0), …: `n` states from `s0`.
fn trajectory(map: &dyn Map, s0: &[f64], n: usize) -> Vec<Vec<f64>> {
    let mut out = vec![s0.to_vec()];
    let mut next = vec![0.0; s0.len()];
    for _ in 1..n {
        map.step(out.last().unwrap(), &mut next).unwrap();
        out.push(next.clone());
    }
    out
}

/// Columns `cols` of a trajectory as a frames × |cols| matrix.
fn columns(traj: &[Vec<f64>], cols: std::ops::Range<usize>) -> Mat<f64> {
    Mat::from_fn(traj.len(), cols.len(), |t, j| traj[t][cols.start + j])
}

/// The lock of the two oscillators started with phase error `e0`: (measured, predicted,
/// attractor, relative-phase exponent, spectrum).
fn oscillator_lock(
    k: f64,
    e0: f64,
) -> (Option<usize>, Option<f64>, Attractor, Option<f64>, Vec<f64>) {
    use cgpdm::evaluate::phase::PhasePlane;
    use cgpdm::stability::{
        LOCK_TOLERANCE, instantaneous_phase, measured_lock, phase_error, phase_relation,
        predicted_lock, relative_phase_decay, relative_phase_exponent,
    };
    // ω = 2π/20, so that the 200 training frames are whole cycles (the planes' centres at 0).
    let map = PhaseOscillators {
        omega: 2.0 * std::f64::consts::PI / 20.0,
        k,
        c: 0.5,
    };
    // "Training": the locked motion from θ_1 = θ_2 = 0; its planes and learned relation.
    let train = trajectory(&map, &PhaseOscillators::start(0.0, 0.0), 200);
    let planes =
        [0..2, 2..4].map(|r| PhasePlane::from_training(columns(&train, r).as_ref()).unwrap());
    let phases = |traj: &[Vec<f64>]| -> Vec<Vec<f64>> {
        [0..2, 2..4]
            .into_iter()
            .zip(&planes)
            .map(|(r, p)| instantaneous_phase(p, columns(traj, r).as_ref()))
            .collect()
    };
    let learned = phases(&train);
    let relation = phase_relation(&learned[0], &learned[1]);
    // The shifted start: θ_1 = e0, θ_2 = 0.
    let s0 = PhaseOscillators::start(e0, 0.0);
    let run = trajectory(&map, &s0, 300);
    let ph = phases(&run);
    let error = phase_error(&ph[0], &ph[1], relation);
    assert!((error[0] - e0).abs() < 1e-9, "e0 {} vs {e0}", error[0]);
    let measured = measured_lock(&error, LOCK_TOLERANCE);
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions::new(500, 5000),
        ..ClassifyOptions::default()
    };
    let c = classify(&map, &s0, &options).unwrap();
    let spec = c.spectrum.as_ref().unwrap();
    let lam2 = relative_phase_exponent(spec, &c.tolerances);
    let predicted = predicted_lock(spec, &c.tolerances, error[0], LOCK_TOLERANCE).unwrap();
    // The relative-phase direction measured directly on the locked orbit: the same exponent
    // (here the amplitudes contract at ln c = −0.69, faster than the relative phase).
    let rate = relative_phase_decay(
        &map,
        &PhaseOscillators::start(0.3, 0.3),
        &[0..2, 2..4],
        (0, 1),
        20.0,
        4,
        1e-3,
    )
    .unwrap()
    .unwrap();
    let want = ((LOCK_TOLERANCE / error[0].abs()).ln() / (1.0 - 2.0 * k).abs().ln()).max(0.0);
    match rate.lock_time(error[0], LOCK_TOLERANCE) {
        Some(t) => assert!(
            (t - want.ceil()).abs() < 1e-9 || (t - want).abs() < 1e-6,
            "lock {t} vs {want}"
        ),
        None => assert_eq!(k, 0.0),
    }
    let rate = rate.rate;
    match (rate, lam2) {
        (Some(r), Some(l)) => assert!((r - l).abs() < 1e-3, "λ_φ {r} vs λ_(2) {l}"),
        (None, None) => {}
        other => panic!("λ_φ and λ_(2) disagree: {other:?}"),
    }
    (
        measured,
        predicted,
        c.attractor,
        lam2,
        spec.exponents.clone(),
    )
}

/// λ_φ of the phase oscillators with coupling `k` on their locked orbit.
fn relative_phase_rate_of(k: f64) -> Option<f64> {
    let map = PhaseOscillators {
        omega: 2.0 * std::f64::consts::PI / 20.0,
        k,
        c: 0.5,
    };
    cgpdm::stability::relative_phase_decay(
        &map,
        &PhaseOscillators::start(1.0, 1.0),
        &[0..2, 2..4],
        (0, 1),
        20.0,
        4,
        1e-3,
    )
    .unwrap()
    .unwrap()
    .rate
}

#[test]
fn the_relative_phase_rate_is_the_closed_form_and_checks_its_input() {
    use cgpdm::stability::relative_phase_decay;
    // Strong coupling, K = 0.4: the relative phase contracts at ln 0.2 = −1.61 per frame, faster
    // than the amplitudes (ln 0.5): λ_(2) is then an amplitude's exponent, λ_φ is not.
    let r = relative_phase_rate_of(0.4).unwrap();
    assert!((r - 0.2f64.ln()).abs() < 1e-6, "{r}");
    assert_eq!(relative_phase_rate_of(0.0), None);
    let map = PhaseOscillators {
        omega: 0.3,
        k: 0.1,
        c: 0.5,
    };
    let s = PhaseOscillators::start(0.0, 0.0);
    let bad = |blocks: &[std::ops::Range<usize>], period: f64, cycles: usize, floor: f64| {
        relative_phase_decay(&map, &s, blocks, (0, 1), period, cycles, floor).is_err()
    };
    assert!(bad(&[0..2, 2..5], 20.0, 4, 0.0));
    let one_block: Vec<std::ops::Range<usize>> = std::iter::once(0..2).collect();
    assert!(bad(&one_block, 20.0, 4, 0.0)); // part 1 has no block
    assert!(bad(&[0..2, 2..4], f64::NAN, 4, 0.0));
    assert!(bad(&[0..2, 2..4], 20.0, 1, 0.0));
    assert!(bad(&[0..2, 2..4], 20.0, 4, -1.0));
    assert!(
        relative_phase_decay(
            &map,
            &[0.0, f64::NAN, 1.0, 0.0],
            &[0..2, 2..4],
            (0, 1),
            20.0,
            4,
            0.0
        )
        .is_err()
    );
}

#[test]
fn coupled_phase_oscillators_lock_as_their_spectrum_predicts() {
    let map = PhaseOscillators {
        omega: 0.37,
        k: 0.1,
        c: 0.5,
    };
    for s in [vec![0.9, 0.2, -0.3, 1.1], vec![0.1, -1.2, 0.7, 0.7]] {
        let e = jacobian_error(&map, &s);
        assert!(e < 1e-8, "Jacobian error {e:e}");
    }
    let tol = cgpdm::stability::LOCK_TOLERANCE;
    for (k, e0) in [(0.1, 1.0), (0.15, 2.0), (0.05, 0.8)] {
        let (measured, predicted, attractor, lam2, exps) = oscillator_lock(k, e0);
        let closed = (1.0f64 - 2.0 * k).abs().ln();
        let want = (tol / e0).ln() / closed;
        eprintln!(
            "K = {k}, e0 = {e0}: exponents {exps:?}, λ_2 {lam2:?} (ln|1−2K| = {closed}), \
             predicted {predicted:?} (closed form {want}), measured {measured:?}"
        );
        assert_eq!(attractor, Attractor::LimitCycle);
        let lam2 = lam2.expect("the relative phase contracts");
        assert!((lam2 - closed).abs() < 1e-3, "{lam2} vs {closed}");
        assert_eq!(
            relative_phase_rate_of(k).map(|r| (r - closed).abs() < 1e-6),
            Some(true),
            "λ_φ {:?} vs ln|1−2K| {closed}",
            relative_phase_rate_of(k)
        );
        let predicted = predicted.unwrap();
        assert!(
            (predicted - want).abs() < 1e-2 * want,
            "{predicted} vs {want}"
        );
        let measured = measured.expect("locks") as f64;
        assert!(
            measured <= 1.5 * predicted || (measured - predicted).abs() <= 3.0,
            "measured {measured} vs predicted {predicted}"
        );
        assert!(
            measured >= predicted / 1.5 || (measured - predicted).abs() <= 3.0,
            "measured {measured} vs predicted {predicted}"
        );
    }
    // Uncoupled: two neutral phases, a torus; the phase error stays at e0 and never locks.
    let (measured, predicted, attractor, lam2, exps) = oscillator_lock(0.0, 1.0);
    eprintln!("K = 0: exponents {exps:?}");
    assert_eq!(attractor, Attractor::Torus);
    assert_eq!((measured, predicted, lam2), (None, None, None));
    // Within the tolerance from the start: locked at once (predicted 0, measured 0).
    let (measured, predicted, ..) = oscillator_lock(0.1, 0.2);
    assert_eq!((measured, predicted), (Some(0), Some(0.0)));
}

/// The phase of a latent sinusoid: in the plane of a circle of period 2π/ω, the unwrapped
/// phase advances by ω per frame, and a copy shifted by φ_0 has the phase difference φ_0 at
/// every frame.
#[test]
fn phase_extraction_of_a_sinusoid_of_known_phase() {
    use cgpdm::evaluate::phase::PhasePlane;
    use cgpdm::stability::{instantaneous_phase, phase_error, phase_relation};
    let (omega, phi0) = (2.0 * std::f64::consts::PI / 25.0, 0.7);
    let circle = |shift: f64| {
        Mat::from_fn(200, 3, |t, j| {
            let a = omega * t as f64 + shift;
            [1.0 + a.cos(), -2.0 + a.sin(), 0.5][j]
        })
    };
    let (a, b) = (circle(0.0), circle(phi0));
    let plane = PhasePlane::from_training(a.as_ref()).unwrap();
    let (pa, pb) = (
        instantaneous_phase(&plane, a.as_ref()),
        instantaneous_phase(&plane, b.as_ref()),
    );
    for t in 0..200 {
        assert!((pa[t] - pa[0] - omega * t as f64).abs() < 1e-9, "frame {t}");
        assert!((pb[t] - pa[t] - phi0).abs() < 1e-9, "frame {t}");
    }
    assert!((phase_relation(&pb, &pa) - phi0).abs() < 1e-9);
    let e = phase_error(&pb, &pa, phi0);
    assert!(e.iter().all(|v| v.abs() < 1e-9));
}

/// A limit cycle next to a decaying rotation: the whole keeps moving (a limit cycle), the
/// rotating part comes to rest (a fixed point); the running amplitude and its rest frame.
#[test]
fn a_decaying_part_next_to_a_limit_cycle_is_at_a_fixed_point() {
    use cgpdm::stability::{block_amplitudes, comes_to_rest, part_attractors, running_amplitude};
    let (cs, sn) = (0.3f64.cos(), 0.3f64.sin());
    let map = ProductMap {
        a: hopf(),
        b: LinearMap::new(Mat::from_fn(2, 2, |i, j| {
            0.999 * [[cs, -sn], [sn, cs]][i][j]
        }))
        .unwrap(),
    };
    let options = ClassifyOptions {
        lyapunov: LyapunovOptions::new(100, 3000),
        ..ClassifyOptions::default()
    };
    let s0 = [0.5, 0.0, 1.0, 0.0];
    let c = classify(&map, &s0, &options).unwrap();
    assert_eq!(c.attractor, Attractor::LimitCycle);
    let amps = block_amplitudes(&map, &s0, &[0..2, 2..4], &options.lyapunov).unwrap();
    let spec = c.spectrum.as_ref().unwrap();
    // The whole's amplitudes are the spectrum's (the same trajectory).
    assert!((amps.whole.amplitude - spec.amplitude).abs() < 1e-12);
    assert!((amps.whole.first_amplitude - spec.first_amplitude).abs() < 1e-12);
    // The rotation's amplitude falls by 0.999^2700 ≈ 0.067 from the first block to the last.
    let ratio = amps.parts[1].amplitude / amps.parts[1].first_amplitude;
    eprintln!(
        "part amplitudes {:?}, decaying part's ratio {ratio}",
        amps.parts
    );
    assert!((ratio - 0.999f64.powi(2700)).abs() < 0.01, "{ratio}");
    let parts = part_attractors(c.attractor, Some(&amps), &[], 0.1, &options).unwrap();
    assert_eq!(parts, [Attractor::LimitCycle, Attractor::FixedPoint]);
    // The whole at a fixed point or diverging: every part with it.
    assert_eq!(
        part_attractors(Attractor::FixedPoint, Some(&amps), &[], 0.1, &options).unwrap(),
        [Attractor::FixedPoint; 2]
    );
    // A part that holds a small amplitude is at rest against a training amplitude more than
    // ten times larger (it died down), not against one less than ten times larger.
    let held = cgpdm::stability::Amplitudes {
        whole: amps.whole,
        parts: vec![amps.parts[0], amps.parts[0]],
    };
    let a = amps.parts[0].amplitude;
    assert_eq!(
        part_attractors(
            c.attractor,
            Some(&held),
            &[None, Some(11.0 * a)],
            0.1,
            &options
        )
        .unwrap(),
        [Attractor::LimitCycle, Attractor::FixedPoint]
    );
    assert_eq!(
        part_attractors(
            c.attractor,
            Some(&held),
            &[Some(9.0 * a), None],
            0.1,
            &options
        )
        .unwrap(),
        [Attractor::LimitCycle; 2]
    );
    assert!(part_attractors(c.attractor, Some(&held), &[None], 0.1, &options).is_err());
    // Running amplitude of x_t = e^{-μ t} cos(ω t) against the training s.d. 1/√2 (a full
    // cycle window): ≈ e^{-μ t} (to the window's decay); below 0.1 after t* ≈ ln 10 / μ.
    let (mu, omega) = (0.01, 2.0 * std::f64::consts::PI / 20.0);
    let x = Mat::from_fn(400, 1, |t, _| {
        (-mu * t as f64).exp() * (omega * t as f64).cos()
    });
    let rho = running_amplitude(x.as_ref(), &[0], 0.5f64.sqrt(), 20).unwrap();
    let rest = comes_to_rest(&rho, 20, 0.1).unwrap();
    // The window ending at frame t has amplitude ≈ e^{-μ (t − 9.5)}.
    let want = 10f64.ln() / mu + 9.5;
    eprintln!("rest after {rest:?} (want ≈ {want})");
    assert!(!rest.extrapolated);
    assert!((rest.frames - want).abs() < 3.0, "{rest:?} vs {want}");
    // Seen for 150 frames only: extrapolated from the decay rate, about the same frame.
    let early = comes_to_rest(&rho[..150], 20, 0.1).unwrap();
    eprintln!("extrapolated {early:?}");
    assert!(early.extrapolated);
    assert!((early.frames - want).abs() < 5.0, "{early:?} vs {want}");
    // A steady signal never comes to rest.
    let steady = Mat::from_fn(200, 1, |t, _| (omega * t as f64).cos());
    let rho = running_amplitude(steady.as_ref(), &[0], 0.5f64.sqrt(), 20).unwrap();
    assert!(rho.iter().all(|r| (r - 1.0).abs() < 1e-6));
    assert_eq!(comes_to_rest(&rho, 20, 0.1), None);
    // Bad input.
    assert!(running_amplitude(steady.as_ref(), &[0], f64::NAN, 20).is_err());
    assert!(running_amplitude(steady.as_ref(), &[1], 1.0, 20).is_err());
    assert!(running_amplitude(steady.as_ref(), &[0], 1.0, 1).is_err());
    assert!(block_amplitudes(&map, &s0, &[0..2, 3..5], &options.lyapunov).is_err());
}

/// The model-level report of the fitted two-part sinusoid model: as learned a limit cycle with
/// every part moving (amplitude ratio near 1, the training period 25 frames), decoupled a
/// torus; phase-shifted, the learned model locks and the decoupled one keeps its error.
#[test]
fn model_stability_of_the_fitted_two_part_sinusoid() {
    use cgpdm::stability::{PhaseReference, StabilityOptions, model_stability};
    for seed in [1, 2] {
        let mut model = common::fitted_two_part_sinusoid(0.3 * seed as f64);
        let options = StabilityOptions {
            frames: 400,
            ..StabilityOptions::default()
        };
        let reference = PhaseReference::new(&model, 400).unwrap();
        let shifted = vec![
            InitialState::training_start(0),
            InitialState::FromTraining {
                sequence: 0,
                frame: 6,
            },
        ];
        let learned = model_stability(&model, &shifted, Some(&reference), &options).unwrap();
        model.apply_preset(CouplingPreset::Decoupled).unwrap();
        let decoupled = model_stability(&model, &shifted, Some(&reference), &options).unwrap();
        for (name, r) in [("learned", &learned), ("decoupled", &decoupled)] {
            eprintln!(
                "seed {seed} {name}: {:?}, exponents {:?}, parts {:?}, period {:?}, lock {:?}",
                r.classification.attractor,
                r.classification.spectrum.as_ref().map(|s| &s.exponents),
                r.parts
                    .iter()
                    .map(|p| (p.attractor, p.amplitude, p.rest))
                    .collect::<Vec<_>>(),
                r.period,
                r.lock
            );
        }
        assert_eq!(learned.classification.attractor, Attractor::LimitCycle);
        assert_eq!(decoupled.classification.attractor, Attractor::Torus);
        for r in [&learned, &decoupled] {
            assert_eq!(r.parts.len(), 2);
            for p in &r.parts {
                assert_eq!(p.attractor, r.classification.attractor);
                let a = p.amplitude.unwrap();
                assert!((0.5..1.5).contains(&a), "amplitude ratio {a}");
                assert!(p.rest.is_none());
            }
            let period = r.period.unwrap();
            assert!((period - 25.0).abs() < 2.0, "period {period}");
        }
        // As learned the parts lock back: measured and predicted (the linearised relative
        // phase, which from a large e_0 runs ahead of the nonlinear one: not after it).
        let lock = learned.lock.as_ref().unwrap();
        let (measured, predicted) = (lock.measured.unwrap() as f64, lock.predicted.unwrap());
        assert!(
            predicted > 0.0 && measured <= 1.5 * predicted + 3.0,
            "{lock:?}"
        );
        let lock = decoupled.lock.as_ref().unwrap();
        assert!(lock.initial_error.abs() > 0.5, "{lock:?}");
        assert_eq!(lock.predicted, None, "a torus never locks: {lock:?}");
    }
}

/// The phase against the learned cycle (`CyclePhase`): two parts on paths that are not circles
/// about their centres (an off-centre ellipse traversed at a varying speed, and a figure-eight),
/// in phase on the reference, read an error of 0 at every frame; the second part delayed by k
/// frames reads 2πk/T; a period the roll-out cannot hold is refused.
#[test]
fn phase_against_the_learned_cycle() {
    use cgpdm::stability::lock::CyclePhase;
    use std::f64::consts::PI;
    let period = 25.0;
    let path = |t: f64, shape: usize| {
        let u = 2.0 * PI * t / period;
        let v = u + 0.6 * u.sin(); // non-uniform speed along the path
        if shape == 0 {
            [1.5 + 2.0 * v.cos(), 0.5 * v.sin()]
        } else {
            [v.sin(), (2.0 * v).sin()] // a figure-eight: crosses itself at the origin
        }
    };
    let traj = |n: usize, shape: usize, delay: f64| {
        Mat::from_fn(n, 2, |t, c| path(t as f64 - delay, shape)[c])
    };
    let reference = [traj(200, 0, 0.0), traj(200, 1, 0.0)];
    let refs: Vec<_> = reference.iter().map(|x| x.as_ref()).collect();
    let cycle = CyclePhase::new(&refs, period, 3).unwrap();
    let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
    for k in [0usize, 3, 7] {
        let other = [traj(120, 0, 0.0), traj(120, 1, k as f64)];
        let o: Vec<_> = other.iter().map(|x| x.as_ref()).collect();
        let e = &cycle.errors(&o)[0];
        assert!(e[0].is_nan(), "frame 0 has no previous point");
        let want = wrap(2.0 * PI * k as f64 / period);
        for (t, v) in e.iter().enumerate().skip(1) {
            assert!(
                (wrap(v - want)).abs() < 1e-9,
                "delay {k}, frame {t}: error {v} vs {want}"
            );
        }
    }
    assert!(
        CyclePhase::new(&refs, 100.0, 3).is_none(),
        "3 periods of 100 > 200 frames"
    );
    assert!(CyclePhase::new(&refs, f64::NAN, 3).is_none());
}
