//! Splitting motion-data columns into body parts (the CGPDM's parts, e.g. upper body =
//! thorax, arms, head; lower body = pelvis, legs).
//!
//! - [`hierarchy_split`]: the default for BVH skeletons, from the hierarchy and rest pose
//!   (legs, pelvis, spine), whatever the joint names; never fails.
//! - [`marker_split`]: the default for C3D markers, from marker-set conventions with a
//!   fallback by height.
//! - [`PartSplit`]: rules by joint name (CMU, Mixamo, Vicon model outputs), for explicit
//!   splits and Plug-in Gait angle outputs.
//!
//! Both defaults give an [`ItemSplit`]: every joint or marker with its part and the reason
//! ([`Placement`]), printable joint by joint, and [`ItemSplit::assign`] turns it into column
//! lists.
//!
//! With [`PartSplit`], a column `Joint.component` belongs to the first [`PartRule`] with a pattern matching `Joint`
//! (after removing a namespace such as `mixamorig:` when [`PartSplit::strip_namespace`] is set).
//! A joint that matches no part is an error that names it, so nothing is silently dropped.

pub mod hierarchy;
pub mod markers;
mod split;

pub use hierarchy::{LOWER, UPPER, hierarchy_split};
pub use markers::{MarkerSegment, marker_segment, marker_split};
pub use split::{ItemPart, ItemSplit, Placement};

use crate::motion::{MotionData, MotionError};

/// How a rule matches a joint name (case-sensitive).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NamePattern {
    /// The whole name.
    Exact(String),
    /// Names starting with this text (`LeftHand` matches `LeftHandIndex1`).
    Prefix(String),
}

impl NamePattern {
    /// True if `name` matches.
    pub fn matches(&self, name: &str) -> bool {
        match self {
            NamePattern::Exact(s) => name == s,
            NamePattern::Prefix(s) => name.starts_with(s.as_str()),
        }
    }
}

/// One part: its name and the joint-name patterns it takes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartRule {
    /// Part name (e.g. `upper`).
    pub name: String,
    /// Patterns; a joint matching any of them belongs to this part.
    pub patterns: Vec<NamePattern>,
}

/// A set of part rules.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartSplit {
    /// Rules in priority order (first match wins).
    pub rules: Vec<PartRule>,
    /// Remove everything up to the last `:` of a joint name before matching
    /// (`mixamorig:LeftArm` → `LeftArm`).
    pub strip_namespace: bool,
}

/// Columns per part.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parts {
    /// Part names, in rule order (parts with no column are kept, with an empty list).
    pub names: Vec<String>,
    /// Column indices of each part, in column order.
    pub columns: Vec<Vec<usize>>,
}

/// A joint that matched no part.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("joints match no part: {}", joints.join(", "))]
pub struct UnmatchedJoints {
    /// The joint names (each once, in column order).
    pub joints: Vec<String>,
}

/// The joint part of a column name: text before the last `.` (the whole name if none).
pub fn joint_of_column(column: &str) -> &str {
    column.rsplit_once('.').map_or(column, |(j, _)| j)
}

fn prefixes(list: &[&str]) -> Vec<NamePattern> {
    list.iter()
        .map(|s| NamePattern::Prefix(s.to_string()))
        .collect()
}

fn exact(list: &[&str]) -> Vec<NamePattern> {
    list.iter()
        .map(|s| NamePattern::Exact(s.to_string()))
        .collect()
}

/// CMU (cgspeed BVH) and Mixamo joint names of the lower body.
const CMU_LOWER: [&str; 11] = [
    "Hips",
    "LHipJoint",
    "RHipJoint",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToe",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToe",
];

/// CMU and Mixamo joint names of the upper body (spine, neck, head, arms, hands).
const CMU_UPPER: [&str; 16] = [
    "LowerBack",
    "Spine",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftFinger",
    "LThumb",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "RightFinger",
    "RThumb",
];

/// Vicon Plug-in Gait names of the lower body: model outputs (`LHipAngles`, `LPelvisAngles`,
/// …) and segments (`LFemur`, …), matched as prefixes with and without the side letter.
const VICON_LOWER: [&str; 9] = [
    "Pelvis",
    "Hip",
    "Knee",
    "Ankle",
    "FootProgress",
    "Foot",
    "Toe",
    "Femur",
    "Tibia",
];
/// Plug-in Gait three-letter segment codes of the lower body.
const VICON_LOWER_CODES: [&str; 9] = [
    "PEL", "LFE", "RFE", "LTI", "RTI", "LFO", "RFO", "LTO", "RTO",
];

/// Vicon Plug-in Gait names of the upper body.
const VICON_UPPER: [&str; 11] = [
    "Thorax", "Spine", "Neck", "Head", "Shoulder", "Elbow", "Wrist", "Clavicle", "Humerus",
    "Radius", "Hand",
];
/// Plug-in Gait three-letter segment codes of the upper body.
const VICON_UPPER_CODES: [&str; 10] = [
    "TRX", "HED", "LCL", "RCL", "LHU", "RHU", "LRA", "RRA", "LHN", "RHN",
];

fn sided(list: &[&str]) -> Vec<NamePattern> {
    let mut v = Vec::new();
    for side in ["L", "R", ""] {
        for s in list {
            v.push(NamePattern::Prefix(format!("{side}{s}")));
        }
    }
    v
}

impl PartSplit {
    /// Upper/lower split for CMU (cgspeed BVH) names: lower = `Hips`, hip joints, legs, feet,
    /// toes; upper = `LowerBack`, spine, neck, head, shoulders, arms, hands, fingers, thumbs.
    pub fn cmu() -> PartSplit {
        PartSplit {
            rules: vec![
                PartRule {
                    name: "upper".into(),
                    patterns: prefixes(&CMU_UPPER),
                },
                PartRule {
                    name: "lower".into(),
                    patterns: prefixes(&CMU_LOWER),
                },
            ],
            strip_namespace: false,
        }
    }

    /// Upper/lower split for Mixamo rigs (`mixamorig:Hips`, `mixamorig:LeftUpLeg`, …,
    /// `Spine1`, `Spine2`, `HeadTop_End`, `LeftHandThumb1`): the CMU rules after removing the
    /// namespace.
    pub fn mixamo() -> PartSplit {
        PartSplit {
            strip_namespace: true,
            ..PartSplit::cmu()
        }
    }

    /// Upper/lower split for Vicon Plug-in Gait names: lower = pelvis, hips, knees, ankles, foot
    /// progression, feet, toes (and `PEL`, `LFE`, `LTI`, `LFO`, `LTO`…); upper = thorax, spine,
    /// neck, head, shoulders, elbows, wrists (and `TRX`, `HED`, `LCL`, `LHU`, `LRA`, `LHN`…).
    pub fn vicon() -> PartSplit {
        let mut lower = sided(&VICON_LOWER);
        lower.extend(exact(&VICON_LOWER_CODES));
        let mut upper = sided(&VICON_UPPER);
        upper.extend(exact(&VICON_UPPER_CODES));
        PartSplit {
            rules: vec![
                PartRule {
                    name: "upper".into(),
                    patterns: upper,
                },
                PartRule {
                    name: "lower".into(),
                    patterns: lower,
                },
            ],
            strip_namespace: true,
        }
    }

    /// The default upper/lower split: the CMU/Mixamo rules, then the Vicon rules, with namespace
    /// stripping, so any of the three naming schemes works.
    pub fn upper_lower() -> PartSplit {
        let cmu = PartSplit::cmu();
        let vicon = PartSplit::vicon();
        let rules = cmu
            .rules
            .into_iter()
            .zip(vicon.rules)
            .map(|(mut a, b)| {
                a.patterns.extend(b.patterns);
                a
            })
            .collect();
        PartSplit {
            rules,
            strip_namespace: true,
        }
    }

    /// The part index of a joint name, if any rule matches.
    pub fn part_of(&self, joint: &str) -> Option<usize> {
        let name = if self.strip_namespace {
            joint.rsplit_once(':').map_or(joint, |(_, n)| n)
        } else {
            joint
        };
        self.rules
            .iter()
            .position(|r| r.patterns.iter().any(|p| p.matches(name)))
    }

    /// Assigns every column (named `Joint.component`) to a part; an error lists the joints that
    /// match no rule.
    pub fn assign<S: AsRef<str>>(&self, columns: &[S]) -> Result<Parts, UnmatchedJoints> {
        let mut out = vec![Vec::new(); self.rules.len()];
        let mut unmatched: Vec<String> = Vec::new();
        for (j, c) in columns.iter().enumerate() {
            let joint = joint_of_column(c.as_ref());
            match self.part_of(joint) {
                Some(p) => out[p].push(j),
                None => {
                    if !unmatched.iter().any(|u| u == joint) {
                        unmatched.push(joint.to_string());
                    }
                }
            }
        }
        if unmatched.is_empty() {
            Ok(Parts {
                names: self.rules.iter().map(|r| r.name.clone()).collect(),
                columns: out,
            })
        } else {
            Err(UnmatchedJoints { joints: unmatched })
        }
    }
}

impl Parts {
    /// The motion data of each part ([`MotionData::select`]), in part order.
    pub fn split(&self, data: &MotionData) -> Result<Vec<MotionData>, MotionError> {
        self.columns.iter().map(|c| data.select(c)).collect()
    }
}
