//! MotionData on the real BVH files: exp-map round trip to the same joint positions, heading
//! invariance (a walk is stationary), and the inverse back to BVH.
#![allow(clippy::needless_range_loop)] // index loops over 3-vectors read best here

use io_mocap::bvh::Bvh;
use io_mocap::motion::{MotionData, MotionOptions, RootStart};
use io_mocap::rotation::{Axis, axis_rotation, mat3_mul, matrix_to_euler};
#[cfg(workspace_data)]
use io_mocap::{
    bvh::{Channel, Pose},
    rotation::{Mat3, euler_to_matrix, expmap_to_matrix},
};

#[cfg(workspace_data)]
fn load(name: &str) -> Bvh {
    Bvh::from_file(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[cfg(workspace_data)]
fn max_dist(a: &Pose, b: &Pose) -> f64 {
    a.positions
        .iter()
        .zip(&b.positions)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

#[cfg(workspace_data)]
#[test]
fn column_names_and_shape() {
    let bvh = load("cmu_35_01_walk.bvh");
    let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    assert_eq!(m.frames(), bvh.frames());
    // 4 root columns + 3 per joint with rotation channels (all 31 joints).
    assert_eq!(m.columns(), 4 + 3 * 31);
    for name in [
        "Hips.py",
        "Hips.vz",
        "Hips.vx",
        "Hips.vyaw",
        "Hips.ex",
        "LeftUpLeg.ex",
        "LeftUpLeg.ez",
        "Head.ey",
    ] {
        assert!(m.column_index(name).is_some(), "{name}");
    }
    // Height kept: equals the Yposition channel.
    let h = m.column(m.column_index("Hips.py").unwrap());
    for (t, v) in h.iter().enumerate() {
        assert_eq!(*v, bvh.frame(t)[1]);
    }
}

/// BVH angles → exp map → matrix → FK gives the same joint positions as FK of the BVH angles.
#[cfg(workspace_data)]
#[test]
fn expmap_round_trip_gives_same_positions() {
    for name in [
        "cmu_35_01_walk.bvh",
        "cmu_35_02_walk.bvh",
        "assimp_cmu_01_01.bvh",
    ] {
        let bvh = load(name).downsample(if name.starts_with("assimp") { 8 } else { 1 });
        let sk = bvh.skeleton();
        let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
        // Direct: rebuild local rotations from the exp-map columns (root: heading ψ from the
        // recording's own yaw, recovered by integrating vyaw from the start).
        let vyaw = m.column(m.column_index("Hips.vyaw").unwrap());
        let mut psi = m.start().heading;
        let mut a = Pose::default();
        let mut b = Pose::default();
        for (t, dpsi) in vyaw.iter().enumerate() {
            let row = m.row(t);
            let mut rots: Vec<Mat3> = Vec::new();
            let mut trans = Vec::new();
            for (j, joint) in sk.joints.iter().enumerate() {
                let c = m.column_index(&format!("{}.ex", joint.name)).unwrap();
                let mut r = expmap_to_matrix([row[c], row[c + 1], row[c + 2]]);
                if j == 0 {
                    r = mat3_mul(&axis_rotation(Axis::Y, psi), &r);
                }
                rots.push(r);
                let (_, tr) = joint.local_transform(
                    &bvh.frame(t)[joint.first_channel..joint.first_channel + joint.channels.len()],
                );
                trans.push(tr);
            }
            psi += dpsi;
            sk.pose_from_local(&rots, &trans, &mut a);
            bvh.pose(t, &mut b);
            assert!(
                max_dist(&a, &b) < 1e-9,
                "{name} frame {t}: {}",
                max_dist(&a, &b)
            );
        }
        // Through the inverse: MotionData → BVH (Euler angles re-derived, trajectory integrated).
        let back = m.to_bvh(sk, &m.start()).unwrap();
        assert_eq!(back.frames(), bvh.frames());
        for t in 0..bvh.frames() {
            back.pose(t, &mut a);
            bvh.pose(t, &mut b);
            assert!(
                max_dist(&a, &b) < 1e-8,
                "{name} frame {t}: {}",
                max_dist(&a, &b)
            );
        }
        // And the written file reads back as the same motion data.
        let m2 = MotionData::from_bvh(&back, &MotionOptions::default()).unwrap();
        for (x, y) in m2.values().iter().zip(m.values()) {
            assert!((x - y).abs() < 1e-8);
        }
    }
}

/// Turning the whole recording by a yaw and moving it horizontally changes nothing but the start:
/// the representation does not depend on where or in which direction the subject walks.
#[cfg(workspace_data)]
#[test]
fn heading_and_place_invariance() {
    let bvh = load("cmu_35_01_walk.bvh");
    let sk = bvh.skeleton();
    let root = &sk.joints[0];
    let order = root.rotation_order().unwrap();
    let yaw = 2.3f64;
    let ry = axis_rotation(Axis::Y, yaw);
    let mut values = bvh.values().to_vec();
    let nc = bvh.channels();
    for frame in values.chunks_mut(nc) {
        let pos_idx: Vec<usize> = root
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| matches!(c, Channel::Position(_)))
            .map(|(i, _)| i)
            .collect();
        let p = [frame[0], frame[1], frame[2]];
        let q = io_mocap::rotation::mat3_apply(&ry, p);
        frame[pos_idx[0]] = q[0] + 100.0;
        frame[pos_idx[1]] = q[1];
        frame[pos_idx[2]] = q[2] - 50.0;
        let ang = [frame[3], frame[4], frame[5]].map(f64::to_radians);
        let r = mat3_mul(&ry, &euler_to_matrix(ang, order));
        let e = matrix_to_euler(&r, order).map(f64::to_degrees);
        frame[3..6].copy_from_slice(&e);
    }
    let moved = Bvh::new(sk.clone(), bvh.frame_time(), values).unwrap();
    let opts = MotionOptions::default();
    let m1 = MotionData::from_bvh(&bvh, &opts).unwrap();
    let m2 = MotionData::from_bvh(&moved, &opts).unwrap();
    for (x, y) in m1.values().iter().zip(m2.values()) {
        assert!((x - y).abs() < 1e-9, "{x} vs {y}");
    }
    assert!((m2.start().heading - m1.start().heading - yaw).abs() < 1e-9);
    // The raw recording moves a long way; the heading-frame velocities integrate to it: their
    // summed lengths (path) bound the straight-line distance from below (triangle inequality)
    // and, for a straight walk, are close to it.
    let last = bvh.frame(bvh.frames() - 1);
    let (dx, dz) = (last[0] - bvh.frame(0)[0], last[2] - bvh.frame(0)[2]);
    let travelled = (dx * dx + dz * dz).sqrt();
    assert!(travelled > 20.0, "travelled {travelled}");
    let path: f64 = (0..m1.frames() - 1)
        .map(|t| {
            let r = m1.row(t);
            (r[1] * r[1] + r[2] * r[2]).sqrt()
        })
        .sum();
    assert!(
        path >= travelled * (1.0 - 1e-9) && path < 1.2 * travelled,
        "{path} vs {travelled}"
    );
}

#[test]
fn synthetic_circle_walk_has_constant_velocity() {
    // Root moves forward by s per frame along its heading, turning by w per frame.
    let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n JOINT Leg\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n";
    let bvh0 = io_mocap::bvh::read_bvh(text.as_bytes()).unwrap();
    let (s, w) = (0.3f64, 0.05f64);
    let mut values = Vec::new();
    let (mut x, mut z, mut psi) = (1.0f64, 2.0f64, 0.4f64);
    for t in 0..50 {
        let r = mat3_mul(&axis_rotation(Axis::Y, psi), &axis_rotation(Axis::X, 0.1));
        let e = matrix_to_euler(&r, io_mocap::rotation::EulerOrder::ZYX).map(f64::to_degrees);
        values.extend_from_slice(&[x, 0.9, z, e[0], e[1], e[2], 10.0, 20.0 + t as f64, 5.0]);
        // Forward is +z in the heading frame: R_y(ψ) (0, 0, s) = (s sin ψ, 0, s cos ψ).
        x += s * psi.sin();
        z += s * psi.cos();
        psi += w;
    }
    let bvh = Bvh::new(bvh0.skeleton().clone(), 0.1, values).unwrap();
    let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    for t in 0..m.frames() {
        let r = m.row(t);
        assert!((r[0] - 0.9).abs() < 1e-12);
        assert!((r[1] - s).abs() < 1e-12, "vz {}", r[1]); // forward
        assert!(r[2].abs() < 1e-12, "vx {}", r[2]); // sideways
        assert!((r[3] - w).abs() < 1e-12, "vyaw {}", r[3]);
        // Root orientation without heading: the 0.1 rad tilt about x.
        assert!((r[4] - 0.1).abs() < 1e-12 && r[5].abs() < 1e-12 && r[6].abs() < 1e-12);
    }
    // Start: position on the horizontal axes (Z, X), heading ψ₀.
    let st: RootStart = m.start();
    assert_eq!((st.position, st.up), ([2.0, 1.0], Axis::Y));
    assert!((st.heading - 0.4).abs() < 1e-14);
}

#[cfg(workspace_data)]
#[test]
fn downsampling_in_options() {
    let bvh = load("cmu_35_01_walk.bvh");
    let m = MotionData::from_bvh(
        &bvh,
        &MotionOptions {
            up: Axis::Y,
            downsample: 3,
        },
    )
    .unwrap();
    assert_eq!(m.frames(), 120);
    assert!((m.frame_time() - 3.0 * bvh.frame_time()).abs() < 1e-15);
    // Velocities between kept frames: vz·3-frame displacement.
    let full = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    let c = full.column_index("LeftLeg.ex").unwrap();
    assert_eq!(m.row(5)[c], full.row(15)[c]);
}

#[cfg(workspace_data)]
#[test]
fn to_bvh_rejects_unknown_and_missing_columns() {
    let bvh = load("cmu_35_01_walk.bvh");
    let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    let sk = bvh.skeleton();
    // Dropping one component of a joint: error naming it.
    let keep: Vec<usize> = (0..m.columns())
        .filter(|&j| m.names()[j] != "LeftLeg.ey")
        .collect();
    let e = m.select(&keep).unwrap().to_bvh(sk, &m.start()).unwrap_err();
    assert!(e.to_string().contains("LeftLeg.ey"), "{e}");
    // Dropping a whole joint: it stays at rest.
    let keep: Vec<usize> = (0..m.columns())
        .filter(|&j| !m.names()[j].starts_with("LeftLeg."))
        .collect();
    let b = m.select(&keep).unwrap().to_bvh(sk, &m.start()).unwrap();
    let j = sk.joint_index("LeftLeg").unwrap();
    let f0 = sk.joints[j].first_channel;
    assert!(b.frame(7)[f0..f0 + 3].iter().all(|v| v.abs() < 1e-9));
    // A foreign column.
    let mut names = m.names().to_vec();
    names[10] = "Tail.ex".to_string();
    let foreign = MotionData::new(names, m.frame_time(), m.values().to_vec(), m.start()).unwrap();
    assert!(foreign.to_bvh(sk, &m.start()).is_err());
}
