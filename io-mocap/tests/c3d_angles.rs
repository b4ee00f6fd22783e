//! Joint rotations from C3D files: Plug-in Gait angle outputs and marker-triple segments.

use io_mocap::c3d::angles::frame_from_triple;
#[cfg(workspace_data)]
use io_mocap::c3d::angles::{
    JointRotations, SegmentDef, model_angle_labels, plug_in_gait_convention, plug_in_gait_expmaps,
    plug_in_gait_geometric_expmaps, segment_expmaps,
};
#[cfg(workspace_data)]
use io_mocap::c3d::{C3d, C3dError, read_c3d_file};
#[cfg(workspace_data)]
use io_mocap::rotation::expmap_to_matrix;
use io_mocap::rotation::{Mat3, euler_to_matrix, mat3_angle_between, mat3_mul, mat3_transpose};
use proptest::prelude::*;

#[cfg(workspace_data)]
fn treadmill() -> C3d {
    read_c3d_file(format!(
        "{}/../data/gaitalytics_treadmill_walk_events.c3d",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

#[cfg(workspace_data)]
fn joint<'a>(all: &'a [JointRotations], name: &str) -> &'a JointRotations {
    all.iter()
        .find(|j| j.joint == name)
        .unwrap_or_else(|| panic!("no joint {name}"))
}

#[cfg(workspace_data)]
#[test]
fn plug_in_gait_outputs_become_expmaps_that_reproduce_the_angles() {
    let c = treadmill();
    let joints = plug_in_gait_expmaps(&c).unwrap();
    let names: Vec<&str> = joints.iter().map(|j| j.joint.as_str()).collect();
    // POINT:ANGLES lists 16 outputs; the two single angles (…AbsAnkleAngle) are not rotations.
    assert_eq!(model_angle_labels(&c).len(), 14);
    for want in [
        "LHip",
        "LKnee",
        "LAnkle",
        "RHip",
        "RKnee",
        "RAnkle",
        "LPelvis",
        "RPelvis",
        "LFootProgress",
        "RFootProgress",
        "LSpine",
        "RSpine",
        "LThorax",
        "RThorax",
    ] {
        assert!(names.contains(&want), "{want} not in {names:?}");
    }
    for j in &joints {
        let label = format!("{}Angles", j.joint);
        let conv = plug_in_gait_convention(&label).unwrap();
        let traj = c.points.trajectory(&label).unwrap();
        assert_eq!(j.expmaps.len(), c.points.n_frames);
        let mut prev: Option<[f64; 3]> = None;
        for (v, a) in j.expmaps.iter().zip(&traj) {
            // Missing exactly where the model output is missing.
            assert_eq!(v.is_some(), a.is_some(), "{label}");
            let (Some(v), Some(a)) = (v, a) else { continue };
            // Round trip: the exponential map gives back the rotation of the stored angles.
            let angles = conv.components.map(|k| (a[k] as f64).to_radians());
            let r = euler_to_matrix(angles, conv.order);
            assert!(
                mat3_angle_between(&expmap_to_matrix(*v), &r) < 1e-9,
                "{label}"
            );
            // Unwrapped: no jumps between consecutive frames at 100 Hz.
            if let Some(p) = prev {
                let step =
                    ((v[0] - p[0]).powi(2) + (v[1] - p[1]).powi(2) + (v[2] - p[2]).powi(2)).sqrt();
                assert!(step < 0.5, "{label}: jump {step}");
            }
            prev = Some(*v);
        }
    }
    // The knee flexes by tens of degrees during gait: the exp-map angle varies accordingly.
    let knee = joint(&joints, "LKnee");
    let norms: Vec<f64> = knee
        .expmaps
        .iter()
        .flatten()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .collect();
    let (lo, hi) = norms
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(hi - lo > 30f64.to_radians(), "{lo} {hi}");
}

/// Vicon's own segment frames: the exported `…O`, `…A`, `…L` (origin, anterior, lateral)
/// virtual markers.
#[cfg(workspace_data)]
fn pig_segments() -> Vec<SegmentDef> {
    vec![
        SegmentDef::new("Pelvis", None, "PELO", "PELA", "PELL"),
        SegmentDef::new("LHip", Some("Pelvis"), "LFEO", "LFEA", "LFEL"),
        SegmentDef::new("LKnee", Some("LHip"), "LTIO", "LTIA", "LTIL"),
        SegmentDef::new("RHip", Some("Pelvis"), "RFEO", "RFEA", "RFEL"),
        SegmentDef::new("RKnee", Some("RHip"), "RTIO", "RTIA", "RTIL"),
    ]
}

#[cfg(workspace_data)]
#[test]
fn marker_segments_agree_with_vicon_hip_and_knee_angles() {
    // Two independent routes to the same joint rotation: Gram–Schmidt frames from Vicon's
    // segment markers, and the stored Plug-in Gait Cardan angles with the documented signs.
    let c = treadmill();
    let from_markers = segment_expmaps(&c.points, &pig_segments()).unwrap();
    let from_angles = plug_in_gait_geometric_expmaps(&c).unwrap();
    for name in ["LHip", "LKnee", "RHip", "RKnee"] {
        let m = joint(&from_markers, name);
        let a = joint(&from_angles, name);
        let mut compared = 0;
        for (x, y) in m.expmaps.iter().zip(&a.expmaps) {
            if let (Some(x), Some(y)) = (x, y) {
                let err = mat3_angle_between(&expmap_to_matrix(*x), &expmap_to_matrix(*y));
                assert!(err < 1e-5, "{name}: {err} rad");
                compared += 1;
            }
        }
        assert!(compared > 1000, "{name}: {compared} frames");
    }
    // The pelvis frame's third axis e₁ × e₂ points to the exported proximal marker PELP.
    let frames = io_mocap::c3d::angles::segment_frames(&c.points, &pig_segments()[0]).unwrap();
    let o = c.points.trajectory("PELO").unwrap();
    let p = c.points.trajectory("PELP").unwrap();
    for f in (0..c.points.n_frames).step_by(50) {
        let (Some(r), Some(o), Some(p)) = (frames[f], o[f], p[f]) else {
            continue;
        };
        let z: Vec<f64> = (0..3).map(|k| (p[k] - o[k]) as f64).collect();
        let n = z.iter().map(|x| x * x).sum::<f64>().sqrt();
        let cos = (0..3).map(|k| r[k][2] * z[k]).sum::<f64>() / n;
        assert!(cos > 0.9999, "{cos}");
    }
}

#[cfg(workspace_data)]
#[test]
fn missing_markers_give_missing_rotations() {
    let mut c = treadmill();
    let i = c.points.index_of("LTIA").unwrap();
    let n = c.points.n_points;
    c.points.samples[10 * n + i] = None;
    let k = c.points.index_of("LKneeAngles").unwrap();
    c.points.samples[20 * n + k] = None;
    let seg = segment_expmaps(&c.points, &pig_segments()).unwrap();
    assert!(joint(&seg, "LKnee").expmaps[10].is_none());
    assert!(joint(&seg, "LHip").expmaps[10].is_some());
    let ang = plug_in_gait_expmaps(&c).unwrap();
    assert!(joint(&ang, "LKnee").expmaps[20].is_none());
    assert!(joint(&ang, "LKnee").expmaps[21].is_some());
}

#[cfg(workspace_data)]
#[test]
fn unknown_markers_and_parents_are_errors() {
    let c = treadmill();
    let e = segment_expmaps(
        &c.points,
        &[SegmentDef::new("X", None, "PELO", "NOPE", "PELL")],
    )
    .unwrap_err();
    assert_eq!(
        e,
        C3dError::MissingLabel {
            kind: "point",
            label: "NOPE".into()
        }
    );
    let e = segment_expmaps(
        &c.points,
        &[SegmentDef::new("X", Some("Y"), "PELO", "PELA", "PELL")],
    )
    .unwrap_err();
    assert!(matches!(
        e,
        C3dError::MissingLabel {
            kind: "parent segment",
            ..
        }
    ));
}

#[test]
fn degenerate_triples_have_no_frame() {
    assert!(frame_from_triple([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]).is_none());
    assert!(frame_from_triple([0.0; 3], [0.0; 3], [0.0, 1.0, 0.0]).is_none());
    assert!(frame_from_triple([0.0; 3], [1.0, 0.0, 0.0], [f64::NAN, 1.0, 0.0]).is_none());
}

fn rotation() -> impl Strategy<Value = Mat3> {
    (-3.1f64..3.1, -1.5f64..1.5, -3.1f64..3.1)
        .prop_map(|(a, b, c)| euler_to_matrix([a, b, c], io_mocap::rotation::EulerOrder::ZYX))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Markers placed on a known frame R (axis marker on e₁, plane marker anywhere in the
    /// e₁–e₂ half-plane, all shifted by a random origin) give back R.
    #[test]
    fn gram_schmidt_recovers_the_frame(
        r in rotation(),
        o in proptest::array::uniform3(-1000.0f64..1000.0),
        l in 10.0f64..300.0,
        (u, w) in (-200.0f64..200.0, 10.0f64..200.0),
    ) {
        let col = |k: usize| [r[0][k], r[1][k], r[2][k]];
        let at = |x: f64, y: f64| {
            let (e1, e2) = (col(0), col(1));
            [o[0] + x * e1[0] + y * e2[0], o[1] + x * e1[1] + y * e2[1], o[2] + x * e1[2] + y * e2[2]]
        };
        let f = frame_from_triple(o, at(l, 0.0), at(u, w)).unwrap();
        prop_assert!(mat3_angle_between(&f, &r) < 1e-9);
        // Orthonormal and right-handed.
        let ftf = mat3_mul(&mat3_transpose(&f), &f);
        for (i, row) in ftf.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let id = if i == j { 1.0 } else { 0.0 };
                prop_assert!((v - id).abs() < 1e-12);
            }
        }
    }
}
