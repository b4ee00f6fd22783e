//! Real BVH exports of the kinds that broke the conversion before: six channels on every
//! joint (a Blender Rigify export), a Mixamo rig, the old Biovision naming; and the
//! conversion of position channels below the root.

use io_mocap::bvh::{Pose, read_bvh};
use io_mocap::motion::{MotionData, MotionOptions};
#[cfg(workspace_data)]
use io_mocap::{bvh::Bvh, motion::is_translation_column};

#[cfg(workspace_data)]
fn data(name: &str) -> Bvh {
    Bvh::from_file(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

#[cfg(workspace_data)]
#[test]
fn six_channels_on_every_joint_convert_and_round_trip() {
    let bvh = data("bvhtools_rigify_6ch_first200.bvh");
    assert_eq!((bvh.frames(), bvh.skeleton().joints.len()), (200, 19));
    // Before: "joint `spine`: position channels below the root".
    let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    let sk = bvh.skeleton();
    let neck = sk.joint_index("neck").unwrap();
    let tx = m.column_index("neck.tx").unwrap();
    // The exporter repeats the OFFSET in the position channels: constant columns equal to it.
    for (k, c) in ["neck.tx", "neck.ty", "neck.tz"].iter().enumerate() {
        let col = m.column(m.column_index(c).unwrap());
        assert!(
            col.iter()
                .all(|&v| (v - sk.joints[neck].offset[k]).abs() < 1e-6),
            "{c}"
        );
    }
    assert_eq!(m.names()[tx - 3], "neck.ex");
    // Replacing (not adding) keeps every bone at its OFFSET length in every frame.
    let mut pose = Pose::default();
    for f in [0, 77, 199] {
        bvh.pose(f, &mut pose);
        for (j, joint) in sk.joints.iter().enumerate().skip(1) {
            let p = joint.parent.unwrap();
            let len = dist(pose.positions[j], pose.positions[p]);
            let rest = dist(joint.offset, [0.0; 3]);
            assert!(
                (len - rest).abs() < 1e-4 * rest.max(1.0),
                "{} frame {f}",
                joint.name
            );
        }
    }
    // MotionData → BVH gives the recording's poses back.
    let back = m.to_bvh(sk, &m.start()).unwrap();
    let mut q = Pose::default();
    for f in [0, 100, 199] {
        bvh.pose(f, &mut pose);
        back.pose(f, &mut q);
        for j in 0..sk.joints.len() {
            assert!(
                dist(pose.positions[j], q.positions[j]) < 1e-6,
                "joint {j} frame {f}"
            );
        }
    }
    // Without the translation columns the OFFSET is written: the same poses for this file.
    let rot_only = m.without_translations();
    assert!(rot_only.names().iter().all(|n| !is_translation_column(n)));
    assert!(rot_only.columns() < m.columns());
    let back = rot_only.to_bvh(sk, &m.start()).unwrap();
    back.pose(100, &mut q);
    bvh.pose(100, &mut pose);
    assert!(dist(pose.positions[neck], q.positions[neck]) < 1e-6);
}

#[test]
fn varying_translations_below_the_root_are_columns() {
    let text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 1 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT Stretch\n{\nOFFSET 0 2 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 3\nFrame Time: 0.01\n0 0 0 0 0 0 0 2 0 0 0 0\n1 0 0 0 10 0 0 2.5 0 0 0 0\n2 0 0 0 20 0 0 3 0.5 0 0 0\n";
    let bvh = read_bvh(text.as_bytes()).unwrap();
    let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
    assert_eq!(
        m.column(m.column_index("Stretch.ty").unwrap()),
        [2.0, 2.5, 3.0]
    );
    assert_eq!(
        m.column(m.column_index("Stretch.tz").unwrap()),
        [0.0, 0.0, 0.5]
    );
    // The root: OFFSET + channels (height 1 + 0).
    assert_eq!(
        m.column(m.column_index("Hips.py").unwrap()),
        [1.0, 1.0, 1.0]
    );
    let back = m.to_bvh(bvh.skeleton(), &m.start()).unwrap();
    for f in 0..3 {
        for (a, b) in back.frame(f).iter().zip(bvh.frame(f)) {
            assert!(
                (a - b).abs() < 1e-9,
                "frame {f}: {:?} vs {:?}",
                back.frame(f),
                bvh.frame(f)
            );
        }
    }
    let mut pose = Pose::default();
    bvh.pose(2, &mut pose);
    assert!((dist(pose.positions[1], pose.positions[0]) - (9.0f64 + 0.25).sqrt()).abs() < 1e-12);
}

#[cfg(workspace_data)]
#[test]
fn other_real_exports_convert() {
    for name in ["bvhtoolbox_mocapbank.bvh", "bvhtoolbox_freebvh_mixamo.bvh"] {
        let bvh = data(name);
        let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
        assert_eq!(m.frames(), bvh.frames(), "{name}");
        let back = m.to_bvh(bvh.skeleton(), &m.start()).unwrap();
        let (mut p, mut q) = (Pose::default(), Pose::default());
        bvh.pose(bvh.frames() / 2, &mut p);
        back.pose(bvh.frames() / 2, &mut q);
        for j in 0..p.positions.len() {
            assert!(
                dist(p.positions[j], q.positions[j]) < 1e-6,
                "{name} joint {j}"
            );
        }
    }
}
