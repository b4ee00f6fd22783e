//! The default split from the skeleton hierarchy, on every BVH in `data/` and on synthetic
//! skeletons whose names no rule knows.

use io_mocap::bvh::{Bvh, read_bvh};
use io_mocap::parts::{LOWER, Placement, UPPER, hierarchy_split, marker_split};
#[cfg(workspace_data)]
use io_mocap::{
    motion::{MotionData, MotionOptions},
    parts::PartSplit,
};

#[cfg(workspace_data)]
fn data(name: &str) -> Bvh {
    Bvh::from_file(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// (file, joints that must be upper, joints that must be lower)
#[cfg(workspace_data)]
const REAL: [(&str, &[&str], &[&str]); 7] = [
    (
        "cmu_35_01_walk.bvh",
        &["LowerBack", "Spine1", "Head", "LeftHandIndex1", "RThumb"],
        &["Hips", "LHipJoint", "LeftUpLeg", "RightToeBase"],
    ),
    (
        "cmu_35_02_walk.bvh",
        &["Neck1", "RightForeArm"],
        &["RHipJoint", "LeftFoot"],
    ),
    (
        "assimp_cmu_01_01.bvh",
        &["LFingers", "RFingers", "LThumb", "LeftFingerBase", "Head"],
        &["Hips", "LeftToeBase", "RightLeg"],
    ),
    (
        "bvhtools_rigify_6ch_first200.bvh",
        &[
            "spine",
            "spine.001",
            "neck",
            "face",
            "forearm.L",
            "shoulder.R",
        ],
        &[
            "pelvis", "thigh.L", "shin.R", "foot.L", "pelvis.L", "pelvis.R",
        ],
    ),
    (
        "bvhtoolbox_freebvh_mixamo.bvh",
        &[
            "mixamorig:Spine",
            "mixamorig:HeadTop_End",
            "mixamorig:LeftEye",
            "mixamorig:RightHandPinky3",
        ],
        &[
            "mixamorig:Hips",
            "mixamorig:LeftToeBase",
            "mixamorig:RightUpLeg",
        ],
    ),
    (
        "bvhtoolbox_mocapbank.bvh",
        &["Chest", "Chest2", "LeftCollar", "RightWrist", "Head"],
        &["Hips", "LeftHip", "RightKnee", "LeftAnkle"],
    ),
    ("assimp_cmu_01_01.bvh", &["Spine", "Neck"], &["LHipJoint"]),
];

#[cfg(workspace_data)]
#[test]
fn every_real_skeleton_splits_into_legs_and_spine() {
    for (file, upper, lower) in REAL {
        let bvh = data(file);
        let split = hierarchy_split(bvh.skeleton());
        assert_eq!(split.items.len(), bvh.skeleton().joints.len());
        for j in upper {
            assert_eq!(split.part_of(j), Some(UPPER), "{file}: {j}\n{split}");
        }
        for j in lower {
            assert_eq!(split.part_of(j), Some(LOWER), "{file}: {j}\n{split}");
        }
        // The columns of the motion data all find a part, root columns with the pelvis.
        let m = MotionData::from_bvh(&bvh, &MotionOptions::default()).unwrap();
        let parts = split.assign(m.names()).unwrap();
        assert_eq!(parts.columns[0].len() + parts.columns[1].len(), m.columns());
        assert!(parts.columns[LOWER].contains(&0), "{file}: root height");
        // The printed table names every joint once with its part.
        let table = split.to_string();
        assert_eq!(table.lines().count(), bvh.skeleton().joints.len());
        assert!(
            table.contains("leg chain") && table.contains("spine chain"),
            "{table}"
        );
    }
}

#[cfg(workspace_data)]
#[test]
fn the_name_rules_fail_where_the_hierarchy_does_not() {
    // Before: the default split by names failed on a second CMU subject and on old
    // Biovision names.
    for (file, unknown) in [
        ("assimp_cmu_01_01.bvh", "LFingers"),
        ("bvhtoolbox_mocapbank.bvh", "LeftHip"),
    ] {
        let m = MotionData::from_bvh(&data(file), &MotionOptions::default()).unwrap();
        let e = PartSplit::upper_lower().assign(m.names()).unwrap_err();
        assert!(e.joints.iter().any(|j| j == unknown), "{file}: {e}");
        assert!(
            hierarchy_split(data(file).skeleton())
                .assign(m.names())
                .is_ok()
        );
    }
}

/// A skeleton from (name, parent index, offset) triples, Z-up when `z_up`.
fn skeleton(joints: &[(&str, Option<usize>, [f64; 3])], z_up: bool) -> Bvh {
    let mut kids: Vec<Vec<usize>> = vec![Vec::new(); joints.len()];
    for (j, (_, p, _)) in joints.iter().enumerate() {
        if let Some(p) = p {
            kids[*p].push(j);
        }
    }
    fn write(
        j: usize,
        d: usize,
        joints: &[(&str, Option<usize>, [f64; 3])],
        kids: &[Vec<usize>],
        z: bool,
        s: &mut String,
    ) {
        let (name, p, o) = joints[j];
        let o = if z { [o[0], -o[2], o[1]] } else { o };
        let ind = " ".repeat(d);
        let kw = if p.is_none() { "ROOT" } else { "JOINT" };
        let ch = if p.is_none() {
            "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        } else {
            "3 Zrotation Xrotation Yrotation"
        };
        s.push_str(&format!(
            "{ind}{kw} {name}\n{ind}{{\n{ind}OFFSET {} {} {}\n{ind}CHANNELS {ch}\n",
            o[0], o[1], o[2]
        ));
        if kids[j].is_empty() {
            s.push_str(&format!(
                "{ind}End Site\n{ind}{{\n{ind}OFFSET 0 {} 0\n{ind}}}\n",
                if o[1] < 0.0 { -1 } else { 1 }
            ));
        }
        for &k in &kids[j] {
            write(k, d + 1, joints, kids, z, s);
        }
        s.push_str(&format!("{ind}}}\n"));
    }
    let mut s = String::from("HIERARCHY\n");
    write(0, 0, joints, &kids, z_up, &mut s);
    let c = 3 + 3 * joints.len();
    s.push_str(&format!(
        "MOTION\nFrames: 1\nFrame Time: 0.01\n{}\n",
        vec!["0"; c].join(" ")
    ));
    read_bvh(s.as_bytes()).unwrap()
}

#[test]
fn unusual_names_any_up_axis_and_a_root_above_the_pelvis() {
    // Names no rule knows (LFingers-like and worse), a reference root with one child above
    // the pelvis, a hip joint between pelvis and thighs, a tail, a prop at the pelvis.
    let j = [
        ("World", None, [0.0, 0.0, 0.0]),
        ("Body", Some(0), [0.0, 90.0, 0.0]),
        ("HipBone", Some(1), [0.0, -2.0, 0.0]),
        ("ThighA", Some(2), [8.0, -5.0, 0.0]),
        ("ShinA", Some(3), [0.0, -40.0, 0.0]),
        ("LFingersOfTheFoot", Some(4), [0.0, -40.0, 5.0]),
        ("ThighB", Some(2), [-8.0, -5.0, 0.0]),
        ("ShinB", Some(6), [0.0, -40.0, 0.0]),
        ("RFingers", Some(7), [0.0, -40.0, 5.0]),
        ("Trunk", Some(1), [0.0, 10.0, 0.0]),
        ("Trunk2", Some(9), [0.0, 20.0, 0.0]),
        ("Knob", Some(10), [0.0, 15.0, 0.0]),
        ("LFingers", Some(10), [20.0, 10.0, 0.0]),
        ("RFingers2", Some(10), [-20.0, 10.0, 0.0]),
        ("Tail", Some(1), [0.0, -5.0, -20.0]),
        ("Prop", Some(1), [0.0, 0.0, 0.0]),
    ];
    for z_up in [false, true] {
        let bvh = skeleton(&j, z_up);
        let split = hierarchy_split(bvh.skeleton());
        let upper = split.items_of(UPPER);
        assert_eq!(
            upper,
            ["Trunk", "Trunk2", "Knob", "LFingers", "RFingers2"],
            "{split}"
        );
        for name in [
            "World",
            "Body",
            "HipBone",
            "ThighA",
            "LFingersOfTheFoot",
            "RFingers",
            "Tail",
            "Prop",
        ] {
            assert_eq!(split.part_of(name), Some(LOWER), "{name}\n{split}");
        }
        let tail = split.items.iter().find(|i| i.item == "Tail").unwrap();
        assert_eq!(tail.placement, Placement::Ancestor("Body".into()));
        assert_eq!(split.items[0].placement, Placement::Pelvis);
    }
    // A skeleton with no legs and no spine (one chain) is all lower body, without failing.
    let chain = skeleton(
        &[("A", None, [0.0; 3]), ("B", Some(0), [0.0, 1.0, 0.0])],
        false,
    );
    assert!(hierarchy_split(chain.skeleton()).items_of(UPPER).is_empty());
}

#[test]
fn markers_split_by_convention_then_height() {
    let labels: Vec<String> = [
        "LASI",
        "RPSI",
        "SACR",
        "Subject:LKNE",
        "RHEE",
        "LFHD",
        "C7",
        "RBAK",
        "LWRA",
        "R.ASIS",
        "L_LE",
        "RMT5",
        "Wand1",
        "Wand2",
    ]
    .map(String::from)
    .to_vec();
    let mut heights = vec![None; labels.len()];
    heights[12] = Some(350.0);
    heights[13] = Some(-300.0);
    let split = marker_split(&labels, &heights);
    assert_eq!(
        split.items_of(UPPER),
        ["LFHD", "C7", "RBAK", "LWRA", "Wand1"],
        "{split}"
    );
    assert_eq!(
        split.items_of(LOWER),
        [
            "LASI",
            "RPSI",
            "SACR",
            "Subject:LKNE",
            "RHEE",
            "R.ASIS",
            "L_LE",
            "RMT5",
            "Wand2"
        ]
    );
    assert!(split.to_string().contains("by height"));
}
