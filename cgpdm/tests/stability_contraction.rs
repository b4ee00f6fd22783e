//! Issue 19, item 4: contraction of the mean dynamics map: the largest log-norm of the
//! Jacobian over a region in the identity metric and in a fitted one, transverse contraction
//! along a limit cycle, and the verdict; for linear maps with known norms, the Hopf map and a
//! fitted model.

mod common;

use cgpdm::faer::linalg::solvers::DenseSolveCore;
use cgpdm::faer::{Mat, MatRef, Side};
use cgpdm::stability::maps::{Hopf, LinearMap};
use cgpdm::stability::{
    ContractionVerdict, DynamicsMap, Map, Metric, StabilityError, StabilityOptions, contraction,
    discrete_lyapunov, model_stability, orbit, region_contraction, training_region,
    transverse_contraction,
};

/// ‖a‖₂ as the square root of the largest eigenvalue of the symmetric aᵀa (a second way of
/// computing the largest singular value).
fn norm2(a: MatRef<'_, f64>) -> f64 {
    let ata = a.transpose() * a;
    let eig = ata.self_adjoint_eigenvalues(Side::Lower).unwrap();
    eig.iter().copied().fold(0.0, f64::max).sqrt()
}

fn mat2(a: [[f64; 2]; 2]) -> Mat<f64> {
    Mat::from_fn(2, 2, |i, j| a[i][j])
}

/// A few states of the plane, rows.
fn plane_region() -> Mat<f64> {
    Mat::from_fn(7, 2, |i, j| ((i * 3 + j * 5) % 7) as f64 * 0.3 - 1.0)
}

#[test]
fn symmetric_contraction_is_its_largest_eigenvalue_in_the_identity_metric() {
    let a = mat2([[0.6, 0.2], [0.2, -0.3]]);
    let eig = a.self_adjoint_eigenvalues(Side::Lower).unwrap();
    let largest = eig.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(largest < 1.0);
    let map = LinearMap::new(a).unwrap();
    let c = contraction(&map, plane_region().as_ref(), None).unwrap();
    assert_eq!(c.region.points, 7);
    assert!(
        (c.region.identity_max - largest.ln()).abs() < 1e-10,
        "{} vs {}",
        c.region.identity_max,
        largest.ln()
    );
    assert!((c.region.mean_radius - largest).abs() < 1e-10);
    assert_eq!(
        c.verdict,
        ContractionVerdict::Contracting {
            metric: Metric::Identity,
            rate: c.region.identity_max
        }
    );
    assert!(c.transverse.is_none());
}

#[test]
fn non_normal_contraction_needs_the_fitted_metric() {
    let a = mat2([[0.5, 2.0], [0.0, 0.5]]);
    assert!(norm2(a.as_ref()) > 1.0);
    let map = LinearMap::new(a.clone()).unwrap();
    let c = contraction(&map, plane_region().as_ref(), None).unwrap();
    assert!(c.region.identity_max > 0.0);
    assert!((c.region.identity_max - norm2(a.as_ref()).ln()).abs() < 1e-10);
    assert!((c.region.mean_radius - 0.5).abs() < 1e-10);
    let fitted = c
        .region
        .fitted
        .as_ref()
        .expect("ρ = 0.5 < 1: a fitted metric");
    let m = &fitted.metric;
    // AᵀMA − M = −I
    let residual = a.transpose() * m * &a - m + Mat::<f64>::identity(2, 2);
    assert!(residual.norm_max() < 1e-9, "{residual:?}");
    // M = ΘᵀΘ, and ‖ΘAΘ⁻¹‖₂ < 1 computed independently.
    let theta = &fitted.factor;
    assert!((theta.transpose() * theta - m).norm_max() < 1e-9 * m.norm_max());
    let theta_inv = theta.partial_piv_lu().inverse();
    let b = theta * &a * &theta_inv;
    let nb = norm2(b.as_ref());
    assert!(nb < 1.0, "{nb}");
    assert!((fitted.max_log_norm - nb.ln()).abs() < 1e-9);
    assert_eq!(
        c.verdict,
        ContractionVerdict::Contracting {
            metric: Metric::Fitted,
            rate: fitted.max_log_norm
        }
    );
    assert_eq!(c.verdict.label(), "contracting (fitted)");
    // discrete_lyapunov alone gives the same M.
    let m2 = discrete_lyapunov(a.as_ref()).unwrap().unwrap();
    assert!((&m2 - m).norm_max() < 1e-12 * m.norm_max());
}

#[test]
fn an_expanding_map_has_no_fitted_metric_and_is_inconclusive() {
    let a = mat2([[1.1, 0.3], [0.0, 0.4]]);
    let map = LinearMap::new(a.clone()).unwrap();
    let c = contraction(&map, plane_region().as_ref(), None).unwrap();
    assert!(c.region.fitted.is_none());
    assert!((c.region.mean_radius - 1.1).abs() < 1e-10);
    assert!(discrete_lyapunov(a.as_ref()).unwrap().is_none());
    match &c.verdict {
        ContractionVerdict::Inconclusive { reason } => {
            assert!(reason.contains("no fitted metric"), "{reason}");
            assert!(reason.contains("1.1000"), "{reason}");
        }
        v => panic!("{v:?}"),
    }
    assert!(c.verdict.to_string().starts_with("inconclusive: "));
}

#[test]
fn hopf_limit_cycle_contracts_transversally_only() {
    let map = Hopf {
        mu: 1.0,
        omega: 1.0,
        h: 0.1,
    };
    let traj = orbit(&map, &[0.5, 0.0], 600).unwrap();
    let on_cycle = traj.as_ref().subrows(300, 300);
    // The region: the orbit on the circle and the midpoints of its chords (inside the circle,
    // where the radial factor f(r) = 1 + h(μ − r²) > 1 stretches the tangent).
    let mut region = Mat::<f64>::zeros(599, 2);
    for i in 0..300 {
        for c in 0..2 {
            region[(i, c)] = on_cycle[(i, c)];
            if i + 1 < 300 {
                region[(300 + i, c)] = 0.5 * (on_cycle[(i, c)] + on_cycle[(i + 1, c)]);
            }
        }
    }
    let c = contraction(&map, region.as_ref(), Some(on_cycle)).unwrap();
    assert!(c.region.identity_max > 0.0, "{:?}", c.region);
    let fitted = c.region.fitted.as_ref().expect("ρ(J̄) ≈ 1 − hμ < 1");
    assert!(fitted.max_log_norm > 0.0, "{fitted:?}");
    let t = c.transverse.expect("a moving orbit");
    assert_eq!(t.points, 298);
    // On the circle the chord v_t is the tangent at the mid-angle, so the transverse direction
    // w_t = e_r(θ_t + hω/2) and w_{t+1}ᵀ J w_t = 1 − 2hμ cos²(hω/2), the same at every t.
    let closed = (1.0 - 2.0 * map.h * map.mu * (map.h * map.omega / 2.0).cos().powi(2))
        .abs()
        .ln();
    assert!((t.max - closed).abs() < 1e-10, "{} vs {closed}", t.max);
    assert!((t.mean - closed).abs() < 1e-10);
    assert!(t.max < 0.0);
    assert!(
        (t.mean - map.radial_exponent()).abs() < 1e-3,
        "{} vs {}",
        t.mean,
        map.radial_exponent()
    );
    assert_eq!(
        c.verdict,
        ContractionVerdict::TransverselyContracting { rate: t.max }
    );
}

#[test]
fn errors_and_degenerate_orbits() {
    let map = LinearMap::new(mat2([[0.5, 0.0], [0.0, 0.5]])).unwrap();
    let empty = Mat::<f64>::zeros(0, 2);
    assert!(matches!(
        region_contraction(&map, empty.as_ref()),
        Err(StabilityError::InvalidSetting { name: "region", .. })
    ));
    let wide = Mat::<f64>::zeros(3, 3);
    assert!(matches!(
        region_contraction(&map, wide.as_ref()),
        Err(StabilityError::Dimension { .. })
    ));
    let mut bad = plane_region();
    bad[(2, 1)] = f64::NAN;
    assert!(matches!(
        region_contraction(&map, bad.as_ref()),
        Err(StabilityError::NonFinite { step: 2, .. })
    ));
    let short = plane_region();
    assert!(matches!(
        transverse_contraction(&map, short.as_ref().subrows(0, 2)),
        Err(StabilityError::InvalidSetting { name: "orbit", .. })
    ));
    // An orbit that stands still (a fixed point) has no tangent.
    let still = Mat::<f64>::zeros(5, 2);
    assert_eq!(transverse_contraction(&map, still.as_ref()).unwrap(), None);
    // A map whose Jacobian is not finite at a state of the region.
    struct Broken;
    impl Map for Broken {
        fn dim(&self) -> usize {
            1
        }
        fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
            out[0] = s[0].sqrt();
            Ok(())
        }
        fn jacobian(
            &self,
            s: &[f64],
            mut out: cgpdm::faer::MatMut<'_, f64>,
        ) -> Result<(), StabilityError> {
            out[(0, 0)] = 0.5 / s[0].sqrt();
            Ok(())
        }
    }
    let region = Mat::from_fn(3, 1, |i, _| 1.0 - i as f64);
    assert!(matches!(
        region_contraction(&Broken, region.as_ref()),
        Err(StabilityError::NonFinite {
            what: "Jacobian",
            step: 1
        })
    ));
}

/// The fitted two-part sinusoid model (a limit cycle as learned): `model_stability` reports a
/// finite contraction, and its identity maximum equals max ln ‖J(s)‖₂ recomputed from
/// `DynamicsMap::jacobian` at the training states (built here from the parts' latents through
/// `DynamicsMap::state`) and their midpoints, with ‖·‖₂ from the eigenvalues of JᵀJ.
#[test]
fn model_contraction_matches_an_independent_recomputation() {
    let model = common::fitted_two_part_sinusoid(0.3);
    let options = StabilityOptions {
        frames: 200,
        ..StabilityOptions::default()
    };
    let r = model_stability(&model, &model.training_start(), None, &options).unwrap();
    let c = r
        .contraction
        .as_ref()
        .expect("a full model that does not diverge");
    eprintln!(
        "{:?}: {} | identity {} fitted {:?} radius {} transverse {:?}",
        r.classification.attractor,
        c.verdict,
        c.region.identity_max,
        c.region.fitted.as_ref().map(|f| f.max_log_norm),
        c.region.mean_radius,
        c.transverse
    );
    assert!(c.region.identity_max.is_finite());
    assert!(c.region.mean_radius.is_finite());
    if let Some(f) = &c.region.fitted {
        assert!(f.max_log_norm.is_finite());
    }
    if let Some(t) = &c.transverse {
        assert!(t.max.is_finite() && t.mean.is_finite() && t.mean <= t.max);
    }

    let map = DynamicsMap::new(&model).unwrap();
    let p = model.order();
    let n = map.dim();
    let frames = model.parts()[0].latents().nrows();
    let states: Vec<Vec<f64>> = (p - 1..frames)
        .map(|t| {
            let parts: Vec<Mat<f64>> = model
                .parts()
                .iter()
                .map(|part| part.latents().subrows(t + 1 - p, p).to_owned())
                .collect();
            let refs: Vec<MatRef<'_, f64>> = parts.iter().map(|m| m.as_ref()).collect();
            map.state(&refs).unwrap()
        })
        .collect();
    let mids: Vec<Vec<f64>> = states
        .windows(2)
        .map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| 0.5 * (a + b)).collect())
        .collect();
    let region = training_region(&model).unwrap();
    assert_eq!(region.nrows(), states.len() + mids.len());
    assert_eq!(c.region.points, region.nrows());
    let mut jac = Mat::<f64>::zeros(n, n);
    let mut worst = f64::NEG_INFINITY;
    for s in states.iter().chain(&mids) {
        map.jacobian(s, jac.as_mut()).unwrap();
        worst = worst.max(norm2(jac.as_ref()).ln());
    }
    assert!(
        (worst - c.region.identity_max).abs() < 1e-10 * (1.0 + worst.abs()),
        "{worst} vs {}",
        c.region.identity_max
    );
    // Order 2: the shift rows of the identity make ‖J‖₂ ≥ 1.
    assert!(c.region.identity_max >= -1e-12);
}
