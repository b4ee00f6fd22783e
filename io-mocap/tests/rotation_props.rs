//! Property tests of the rotation conversions: every pair round-trips to 1e-12, including
//! angles within 1e-8 of 0 and π and Euler angles at (and within 1e-8 of) gimbal lock.
#![allow(clippy::needless_range_loop)] // index loops over 3-vectors read best here

use std::f64::consts::{FRAC_PI_2, PI};

use io_mocap::rotation::*;
use proptest::prelude::*;

const TOL: f64 = 1e-12;

fn mat_dist(a: &Mat3, b: &Mat3) -> f64 {
    let mut d: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            d = d.max((a[i][j] - b[i][j]).abs());
        }
    }
    d
}

fn quat_dist(a: Quat, b: Quat) -> f64 {
    let plus = (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
    let minus = (0..4).map(|i| (a[i] + b[i]).abs()).fold(0.0, f64::max);
    plus.min(minus)
}

fn vec_dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

/// A unit axis (rejecting near-zero draws).
fn axis() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-1.0f64..1.0)
        .prop_filter("non-degenerate axis", |v| {
            v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > 1e-4
        })
        .prop_map(unit)
}

/// Rotation angle: uniform, or within 1e-8 of 0, or within 1e-8 of π (also exactly 0 and π).
fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        0.0f64..PI,
        0.0f64..1e-8,
        (0.0f64..1e-8).prop_map(|d| PI - d),
        Just(0.0),
        Just(PI),
    ]
}

/// Rotation vectors covering the whole ball of radius π with the special shells.
fn expmap() -> impl Strategy<Value = [f64; 3]> {
    (axis(), angle()).prop_map(|(u, t)| [u[0] * t, u[1] * t, u[2] * t])
}

fn order() -> impl Strategy<Value = EulerOrder> {
    prop::sample::select(EulerOrder::all().to_vec())
}

/// Euler angles, with the middle angle uniform or at / within 1e-8 of its gimbal-lock value.
fn euler(o: EulerOrder) -> impl Strategy<Value = [f64; 3]> {
    let locks: Vec<f64> = if o.is_proper() {
        vec![0.0, PI]
    } else {
        vec![FRAC_PI_2, -FRAC_PI_2]
    };
    let mid = prop_oneof![
        -PI..PI,
        (prop::sample::select(locks.clone()), -1e-8f64..1e-8).prop_map(|(l, d)| l + d),
        prop::sample::select(locks),
    ];
    (-PI..PI, mid, -PI..PI).prop_map(|(a, b, c)| [a, b, c])
}

fn order_and_euler() -> impl Strategy<Value = (EulerOrder, [f64; 3])> {
    order().prop_flat_map(|o| (Just(o), euler(o)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn euler_matrix_euler((o, e) in order_and_euler()) {
        let m = euler_to_matrix(e, o);
        let e2 = matrix_to_euler(&m, o);
        let m2 = euler_to_matrix(e2, o);
        prop_assert!(mat_dist(&m, &m2) < TOL, "{o} {e:?} -> {e2:?}: {}", mat_dist(&m, &m2));
        // ranges
        prop_assert!(e2[0] > -PI - 1e-15 && e2[0] <= PI && e2[2] > -PI - 1e-15 && e2[2] <= PI);
        if o.is_proper() {
            prop_assert!((0.0..=PI).contains(&e2[1]));
        } else {
            prop_assert!((-FRAC_PI_2..=FRAC_PI_2).contains(&e2[1]));
        }
    }

    #[test]
    fn euler_angles_equal_away_from_lock(o in order(), a in -3.0f64..3.0, b in 0.1f64..1.4, c in -3.0f64..3.0) {
        // Inside the principal range (and away from gimbal lock) the angles themselves come back.
        let b = if o.is_proper() { b + 0.1 } else { b - 0.75 };
        let e = [a, b, c];
        let e2 = matrix_to_euler(&euler_to_matrix(e, o), o);
        prop_assert!(vec_dist(e, e2) < 1e-11, "{o} {e:?} -> {e2:?}");
    }

    #[test]
    fn matrix_euler_matrix(v in expmap(), o in order()) {
        let m = expmap_to_matrix(v);
        let m2 = euler_to_matrix(matrix_to_euler(&m, o), o);
        prop_assert!(mat_dist(&m, &m2) < TOL);
    }

    #[test]
    fn matrix_quat_matrix(v in expmap()) {
        let m = expmap_to_matrix(v);
        let q = matrix_to_quat(&m);
        prop_assert!(q[0] >= 0.0);
        prop_assert!(mat_dist(&m, &quat_to_matrix(q)) < TOL);
    }

    #[test]
    fn quat_matrix_quat(v in expmap()) {
        let q = expmap_to_quat(v);
        let q2 = matrix_to_quat(&quat_to_matrix(q));
        prop_assert!(quat_dist(q, q2) < TOL, "{q:?} {q2:?}");
    }

    #[test]
    fn expmap_matrix_expmap(v in expmap()) {
        let v2 = matrix_to_expmap(&expmap_to_matrix(v));
        let t = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        // At exactly θ = π, v and −v are the same rotation.
        let d = if (t - PI).abs() < 1e-7 {
            vec_dist(v, v2).min(vec_dist(v, [-v2[0], -v2[1], -v2[2]]))
        } else {
            vec_dist(v, v2)
        };
        prop_assert!(d < TOL, "{v:?} -> {v2:?}");
        // Near 0 the log map is accurate relative to |v| (series, no cancellation).
        if t > 0.0 && t < 1e-6 {
            prop_assert!(vec_dist(v, v2) <= 1e-12 * t, "relative error near 0: {v:?} {v2:?}");
        }
    }

    #[test]
    fn matrix_expmap_matrix(v in expmap(), o in order(), e in prop::array::uniform3(-PI..PI)) {
        for m in [expmap_to_matrix(v), euler_to_matrix(e, o)] {
            let v2 = matrix_to_expmap(&m);
            prop_assert!(mat_dist(&m, &expmap_to_matrix(v2)) < TOL);
        }
    }

    #[test]
    fn quat_expmap_quat(v in expmap()) {
        let q = expmap_to_quat(v);
        let q2 = expmap_to_quat(quat_to_expmap(q));
        prop_assert!(quat_dist(q, q2) < TOL);
        let v2 = quat_to_expmap(q);
        prop_assert!(mat_dist(&expmap_to_matrix(v), &expmap_to_matrix(v2)) < TOL);
    }

    #[test]
    fn euler_matches_elementary_product(o in order(), e in prop::array::uniform3(-PI..PI)) {
        // Independent construction: the quaternion product of the elementary rotations.
        let ax = o.axes();
        let mut q = [1.0, 0.0, 0.0, 0.0];
        for (a, &t) in ax.iter().zip(e.iter()) {
            let mut qa = [(0.5 * t).cos(), 0.0, 0.0, 0.0];
            qa[1 + a.index()] = (0.5 * t).sin();
            q = quat_mul(q, qa);
        }
        prop_assert!(mat_dist(&euler_to_matrix(e, o), &quat_to_matrix(q)) < TOL);
    }

    #[test]
    fn expmap_is_rodrigues(v in expmap()) {
        // Independent formula: R = I + sin θ [u]× + (1 − cos θ) [u]×².
        let t = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        prop_assume!(t > 1e-3);
        let u = unit(v);
        let k = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]];
        let k2 = mat3_mul(&k, &k);
        let mut r = mat3_identity();
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] += t.sin() * k[i][j] + (1.0 - t.cos()) * k2[i][j];
            }
        }
        prop_assert!(mat_dist(&r, &expmap_to_matrix(v)) < 1e-12);
    }

    /// A continuous path of rotation vectors (norm growing past π and 2π, steps < π) is wrapped
    /// into [0, π] by the log map; unwrapping recovers it, and no unwrapped jump exceeds the true
    /// step.
    #[test]
    fn unwrap_follows_true_path(
        start in expmap().prop_map(|v| [v[0] * 0.9, v[1] * 0.9, v[2] * 0.9]),
        steps in prop::collection::vec(prop::array::uniform3(-0.8f64..0.8), 1..60),
    ) {
        let mut truth = vec![start];
        for s in &steps {
            let p = *truth.last().unwrap();
            truth.push([p[0] + s[0], p[1] + s[1], p[2] + s[2]]);
        }
        let mut seq: Vec<[f64; 3]> =
            truth.iter().map(|&v| matrix_to_expmap(&expmap_to_matrix(v))).collect();
        unwrap_expmaps(&mut seq);
        for t in 1..seq.len() {
            let true_step = vec_dist(truth[t], truth[t - 1]);
            let jump = vec_dist(seq[t], seq[t - 1]);
            prop_assert!(jump <= true_step + 1e-9, "frame {t}: jump {jump} > step {true_step}");
            prop_assert!(vec_dist(seq[t], truth[t]) < 1e-9);
            prop_assert!(mat_dist(&expmap_to_matrix(seq[t]), &expmap_to_matrix(truth[t])) < 1e-12);
        }
    }
}

#[test]
fn euler_order_parsing() {
    for o in EulerOrder::all() {
        assert_eq!(o.to_string().parse::<EulerOrder>().unwrap(), o);
        assert_eq!(EulerOrder::from_axes(&o.axes()), Some(o));
    }
    assert_eq!("zyx".parse::<EulerOrder>().unwrap(), EulerOrder::ZYX);
    assert!("ZZX".parse::<EulerOrder>().is_err());
    assert!("XYZX".parse::<EulerOrder>().is_err());
    assert!("XY".parse::<EulerOrder>().is_err());
    assert!("XYW".parse::<EulerOrder>().is_err());
}

#[test]
fn zyx_is_rz_ry_rx() {
    let (a, b, c) = (0.3, -0.7, 1.1);
    let m = euler_to_matrix([a, b, c], EulerOrder::ZYX);
    let r = mat3_mul(
        &mat3_mul(&axis_rotation(Axis::Z, a), &axis_rotation(Axis::Y, b)),
        &axis_rotation(Axis::X, c),
    );
    assert!(mat_dist(&m, &r) < 1e-15);
    // Rz(a) rotates x towards y.
    let p = mat3_apply(&axis_rotation(Axis::Z, FRAC_PI_2), [1.0, 0.0, 0.0]);
    assert!(vec_dist(p, [0.0, 1.0, 0.0]) < 1e-15);
}

#[test]
fn exact_gimbal_lock_puts_coupled_angle_first() {
    for o in EulerOrder::all() {
        let mid = if o.is_proper() { 0.0 } else { FRAC_PI_2 };
        let m = euler_to_matrix([0.4, mid, 0.3], o);
        let e = matrix_to_euler(&m, o);
        assert!(mat_dist(&m, &euler_to_matrix(e, o)) < TOL, "{o}");
    }
}

#[test]
fn unwrap_of_zero_vector_follows_previous_direction() {
    let prev = [0.0, 0.0, 2.0 * PI - 0.01];
    let v = unwrap_expmap(prev, [0.0, 0.0, 0.0]);
    assert!(vec_dist(v, [0.0, 0.0, 2.0 * PI]) < 1e-15);
    // Equivalent: same rotation.
    assert!(mat_dist(&expmap_to_matrix(v), &mat3_identity()) < 1e-15);
}

#[test]
fn angle_between_is_geodesic() {
    let a = expmap_to_matrix([0.1, 0.2, 0.3]);
    let step = expmap_to_matrix([0.0, 1e-9, 0.0]);
    let b = mat3_mul(&a, &step);
    assert!((mat3_angle_between(&a, &b) - 1e-9).abs() < 1e-15);
    let c = mat3_mul(&a, &expmap_to_matrix([2.0, 0.0, 0.0]));
    assert!((mat3_angle_between(&a, &c) - 2.0).abs() < 1e-14);
}
