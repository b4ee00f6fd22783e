//! Body-part splits for the CMU, Vicon and Mixamo naming schemes.

use io_mocap::parts::{NamePattern, PartRule, PartSplit};
#[cfg(workspace_data)]
use io_mocap::{
    bvh::Bvh,
    motion::{MotionData, MotionOptions},
    parts::joint_of_column,
};

#[cfg(workspace_data)]
fn cmu_data() -> MotionData {
    let bvh = Bvh::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/cmu_35_01_walk.bvh"
    ))
    .unwrap();
    MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap()
}

#[cfg(workspace_data)]
#[test]
fn cmu_file_splits_into_upper_and_lower() {
    let m = cmu_data();
    for split in [PartSplit::cmu(), PartSplit::upper_lower()] {
        let parts = split.assign(m.names()).unwrap();
        assert_eq!(parts.names, ["upper", "lower"]);
        // Every column exactly once.
        let mut all: Vec<usize> = parts.columns.concat();
        all.sort();
        assert_eq!(all, (0..m.columns()).collect::<Vec<_>>());
        let names = |p: usize| -> Vec<&str> {
            parts.columns[p]
                .iter()
                .map(|&j| joint_of_column(&m.names()[j]))
                .collect()
        };
        let (upper, lower) = (names(0), names(1));
        for j in [
            "Hips",
            "LeftUpLeg",
            "RightFoot",
            "LHipJoint",
            "RightToeBase",
        ] {
            assert!(lower.contains(&j) && !upper.contains(&j), "{j}");
        }
        for j in [
            "LowerBack",
            "Spine1",
            "Head",
            "LeftForeArm",
            "RThumb",
            "LeftHandIndex1",
            "Neck1",
        ] {
            assert!(upper.contains(&j) && !lower.contains(&j), "{j}");
        }
        // Root columns (height, velocities) go with the pelvis.
        assert!(parts.columns[1].contains(&m.column_index("Hips.vyaw").unwrap()));
        let split_data = parts.split(&m).unwrap();
        assert_eq!(
            split_data[0].columns() + split_data[1].columns(),
            m.columns()
        );
        assert_eq!(split_data[1].row(3)[0], m.row(3)[parts.columns[1][0]]);
    }
}

#[test]
fn mixamo_and_vicon_names() {
    let mixamo = [
        "mixamorig:Hips.ex",
        "mixamorig:Spine2.ex",
        "mixamorig:LeftHandThumb1.ey",
        "mixamorig:RightToe_End.ez",
        "mixamorig:HeadTop_End.ex",
        "mixamorig:LeftUpLeg.ex",
    ];
    let p = PartSplit::mixamo().assign(&mixamo).unwrap();
    assert_eq!(p.columns, vec![vec![1, 2, 4], vec![0, 3, 5]]);
    assert!(PartSplit::cmu().assign(&mixamo).is_err()); // CMU rules keep the namespace

    let vicon = [
        "LHipAngles.ex",
        "RKneeAngles.ey",
        "LPelvisAngles.ez",
        "LThoraxAngles.ex",
        "RShoulderAngles.ex",
        "LElbowAngles.ey",
        "RFootProgressAngles.ex",
        "LSpineAngles.ez",
        "LFE.ex",
        "TRX.ey",
        "RHN.ez",
    ];
    for split in [PartSplit::vicon(), PartSplit::upper_lower()] {
        let p = split.assign(&vicon).unwrap();
        assert_eq!(
            p.columns,
            vec![vec![3, 4, 5, 7, 9, 10], vec![0, 1, 2, 6, 8]]
        );
    }
}

#[test]
fn unmatched_joints_are_named() {
    let cols = ["Hips.ex", "Tail.ex", "Tail.ey", "LeftArm.ex", "Wing.ez"];
    let e = PartSplit::cmu().assign(&cols).unwrap_err();
    assert_eq!(e.joints, ["Tail", "Wing"]);
    assert_eq!(e.to_string(), "joints match no part: Tail, Wing");
}

#[test]
fn custom_rules_first_match_wins() {
    let split = PartSplit {
        rules: vec![
            PartRule {
                name: "left arm".into(),
                patterns: vec![NamePattern::Prefix("LeftArm".into())],
            },
            PartRule {
                name: "rest".into(),
                patterns: vec![NamePattern::Prefix(String::new())],
            },
        ],
        strip_namespace: false,
    };
    let p = split
        .assign(&["LeftArm.ex", "Hips.py", "LeftArmRoll.ez"])
        .unwrap();
    assert_eq!(p.columns, vec![vec![0, 2], vec![1]]);
    assert!(NamePattern::Exact("Hips".into()).matches("Hips"));
    assert!(!NamePattern::Exact("Hips".into()).matches("Hips1"));
}
