//! Forward kinematics: world positions and orientations of every joint.

use super::skeleton::Skeleton;
use crate::rotation::{Mat3, mat3_apply, mat3_identity, mat3_mul};

/// World pose of a skeleton in one frame.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Pose {
    /// World position of each joint (same order as [`Skeleton::joints`]).
    pub positions: Vec<[f64; 3]>,
    /// World orientation of each joint's frame.
    pub rotations: Vec<Mat3>,
    /// World position of each joint's End Site, if it has one.
    pub end_sites: Vec<Option<[f64; 3]>>,
}

impl Skeleton {
    /// Forward kinematics from local transforms: for joint j with parent p,
    /// `R_j^w = R_p^w R_j` and `x_j = x_p + R_p^w t_j` (roots: `R_j^w = R_j`, `x_j = t_j`), where
    /// `(R_j, t_j)` = (`local_rotations[j]`, `local_translations[j]`); an End Site of j is at
    /// `x_j + R_j^w o`. Slices shorter than the joint list leave the missing joints at identity
    /// and their offset.
    pub fn pose_from_local(
        &self,
        local_rotations: &[Mat3],
        local_translations: &[[f64; 3]],
        pose: &mut Pose,
    ) {
        let n = self.joints.len();
        pose.positions.resize(n, [0.0; 3]);
        pose.rotations.resize(n, mat3_identity());
        pose.end_sites.resize(n, None);
        for (j, joint) in self.joints.iter().enumerate() {
            let r = local_rotations
                .get(j)
                .copied()
                .unwrap_or_else(mat3_identity);
            let t = local_translations.get(j).copied().unwrap_or(joint.offset);
            let (rw, x) = match joint.parent {
                Some(p) if p < j => {
                    let rp = pose.rotations[p];
                    let d = mat3_apply(&rp, t);
                    let xp = pose.positions[p];
                    (
                        mat3_mul(&rp, &r),
                        [xp[0] + d[0], xp[1] + d[1], xp[2] + d[2]],
                    )
                }
                _ => (r, t),
            };
            pose.rotations[j] = rw;
            pose.positions[j] = x;
            pose.end_sites[j] = joint.end_site.map(|o| {
                let d = mat3_apply(&rw, o);
                [x[0] + d[0], x[1] + d[1], x[2] + d[2]]
            });
        }
    }

    /// Forward kinematics of one frame of channel values (`frame.len()` should equal
    /// [`Skeleton::channel_count`]; missing values count as 0): each joint's local transform is
    /// [`Joint::local_transform`](super::Joint::local_transform), then [`Skeleton::pose_from_local`].
    pub fn pose(&self, frame: &[f64], pose: &mut Pose) {
        let mut rots = Vec::with_capacity(self.joints.len());
        let mut trans = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let start = joint.first_channel.min(frame.len());
            let end = (joint.first_channel + joint.channels.len()).min(frame.len());
            let (r, t) = joint.local_transform(&frame[start..end]);
            rots.push(r);
            trans.push(t);
        }
        self.pose_from_local(&rots, &trans, pose);
    }
}
