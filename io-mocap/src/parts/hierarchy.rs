//! The default upper/lower split of a BVH skeleton from its hierarchy and rest pose, not from
//! joint names (names never make it fail).
//!
//! For each root:
//! 1. **Pelvis.** Follow the root down while a joint has exactly one child; that chain (often
//!    just the root) ends at the pelvis, the first joint with several children. All of it is
//!    lower body ([`Placement::Pelvis`]).
//! 2. **Legs.** Among the children of the pelvis, and of each of them (a hip joint such as a
//!    Rigify `pelvis` or a separate `Pelvis` joint above the thighs), the legs are the pair of
//!    mirror-image subtrees: the same shape (number of children of every joint, in depth-first
//!    order), the largest such pair. Their joints are lower body ([`Placement::Leg`]), and the
//!    joint they hang from too.
//! 3. **Up.** The up direction is from the legs' rest-pose centroid to the joint they hang from
//!    (so any up axis and any facing works); without a mirror pair it is +Y, the BVH convention.
//! 4. **Spine.** The child subtree of the pelvis, other than the legs, whose rest-pose centroid
//!    rises highest above the pelvis along up (if any rises at all) is the spine chain; it and
//!    everything attached to it (arms, hands, fingers, neck, head) are upper body
//!    ([`Placement::Spine`]).
//! 5. Every other joint takes the part of its nearest ancestor ([`Placement::Ancestor`]).
//!
//! The rest pose is the skeleton with every rotation at identity: joint `j` at
//! `x_j = x_parent + OFFSET_j`, End Sites at `x_j + OFFSET`.

use super::split::{ItemPart, ItemSplit, Placement};
use crate::bvh::Skeleton;

/// Index of the upper body in [`hierarchy_split`]'s parts.
pub const UPPER: usize = 0;
/// Index of the lower body in [`hierarchy_split`]'s parts.
pub const LOWER: usize = 1;

struct Tree<'a> {
    sk: &'a Skeleton,
    children: Vec<Vec<usize>>,
    rest: Vec<[f64; 3]>,
}

impl Tree<'_> {
    /// The joints of the subtree of `j`, depth-first (j first).
    fn subtree(&self, j: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = vec![j];
        while let Some(k) = stack.pop() {
            out.push(k);
            stack.extend(self.children[k].iter().rev());
        }
        out
    }

    /// Shape of a subtree: the number of children of each joint, depth-first.
    fn shape(&self, j: usize) -> Vec<usize> {
        self.subtree(j)
            .iter()
            .map(|&k| self.children[k].len())
            .collect()
    }

    /// Rest-pose centroid of a subtree's joints and End Sites.
    fn centroid(&self, j: usize) -> [f64; 3] {
        let mut sum = [0.0; 3];
        let mut n = 0.0;
        for k in self.subtree(j) {
            let mut add = |p: [f64; 3]| {
                for a in 0..3 {
                    sum[a] += p[a];
                }
                n += 1.0;
            };
            add(self.rest[k]);
            if let Some(o) = self.sk.joints[k].end_site {
                let x = self.rest[k];
                add([x[0] + o[0], x[1] + o[1], x[2] + o[2]]);
            }
        }
        sum.map(|s| s / n)
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The mirror-image pair of subtrees among `candidates` with the most joints: (a, b).
fn twin_pair(t: &Tree<'_>, candidates: &[usize]) -> Option<(usize, usize)> {
    let shapes: Vec<Vec<usize>> = candidates.iter().map(|&c| t.shape(c)).collect();
    let mut best: Option<(usize, usize, usize)> = None;
    for i in 0..candidates.len() {
        for k in i + 1..candidates.len() {
            if shapes[i] == shapes[k] && best.is_none_or(|b| shapes[i].len() > b.2) {
                best = Some((candidates[i], candidates[k], shapes[i].len()));
            }
        }
    }
    best.map(|(a, b, _)| (a, b))
}

/// The upper/lower split of a skeleton's joints (see the [module docs](self)): parts
/// `["upper", "lower"]` ([`UPPER`], [`LOWER`]), every joint once in skeleton order with its
/// [`Placement`]. Never fails; a skeleton without legs or spine puts everything in the lower
/// body, and [`ItemSplit::items_of`] then shows an empty upper part.
pub fn hierarchy_split(sk: &Skeleton) -> ItemSplit {
    let n = sk.joints.len();
    let mut children = vec![Vec::new(); n];
    let mut rest = vec![[0.0; 3]; n];
    for (j, joint) in sk.joints.iter().enumerate() {
        let base = match joint.parent {
            Some(p) if p < j => {
                children[p].push(j);
                rest[p]
            }
            _ => [0.0; 3],
        };
        rest[j] = [
            base[0] + joint.offset[0],
            base[1] + joint.offset[1],
            base[2] + joint.offset[2],
        ];
    }
    let t = Tree { sk, children, rest };
    let mut placed: Vec<Option<(usize, Placement)>> = vec![None; n];
    let mark = |placed: &mut Vec<Option<(usize, Placement)>>, j: usize, part, how: Placement| {
        for k in t.subtree(j) {
            if placed[k].is_none() {
                placed[k] = Some((part, how.clone()));
            }
        }
    };
    for root in (0..n).filter(|&j| !matches!(sk.joints[j].parent, Some(p) if p < j)) {
        // 1. The chain from the root to the pelvis.
        let mut pelvis = root;
        placed[pelvis] = Some((LOWER, Placement::Pelvis));
        while t.children[pelvis].len() == 1 {
            pelvis = t.children[pelvis][0];
            placed[pelvis] = Some((LOWER, Placement::Pelvis));
        }
        let kids = t.children[pelvis].clone();
        // 2. Legs: a mirror pair among the pelvis's children or grandchildren.
        let mut legs: Option<(usize, usize, usize)> =
            twin_pair(&t, &kids).map(|(a, b)| (a, b, pelvis));
        for &c in &kids {
            if let Some((a, b)) = twin_pair(&t, &t.children[c]) {
                let size = t.subtree(a).len();
                if legs.is_none_or(|(l, _, _)| size > t.subtree(l).len()) {
                    legs = Some((a, b, c));
                }
            }
        }
        // 3. Up.
        let up = match legs {
            Some((a, b, hip)) => {
                let (ca, cb) = (t.centroid(a), t.centroid(b));
                let mid = [
                    (ca[0] + cb[0]) / 2.0,
                    (ca[1] + cb[1]) / 2.0,
                    (ca[2] + cb[2]) / 2.0,
                ];
                let d = sub(t.rest[hip], mid);
                let len = dot(d, d).sqrt();
                if len > 0.0 {
                    d.map(|v| v / len)
                } else {
                    [0.0, 1.0, 0.0]
                }
            }
            None => [0.0, 1.0, 0.0],
        };
        if let Some((a, b, hip)) = legs {
            mark(&mut placed, a, LOWER, Placement::Leg);
            mark(&mut placed, b, LOWER, Placement::Leg);
            if placed[hip].is_none() {
                placed[hip] = Some((LOWER, Placement::Leg));
            }
        }
        // 4. The spine: the highest-rising other child subtree of the pelvis.
        let scale = sk
            .joints
            .iter()
            .map(|j| dot(j.offset, j.offset).sqrt())
            .fold(0.0, f64::max);
        let spine = kids
            .iter()
            .filter(|&&c| legs.is_none_or(|(a, b, hip)| c != a && c != b && c != hip))
            .map(|&c| (c, dot(sub(t.centroid(c), t.rest[pelvis]), up)))
            .filter(|&(_, h)| h > 1e-9 * scale)
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((s, _)) = spine {
            mark(&mut placed, s, UPPER, Placement::Spine);
        }
    }
    // 5. The rest: the nearest placed ancestor's part (parents come first).
    for j in 0..n {
        if placed[j].is_none() {
            let mut a = sk.joints[j].parent;
            while let Some(p) = a {
                if let Some((part, _)) = placed[p] {
                    placed[j] = Some((part, Placement::Ancestor(sk.joints[p].name.clone())));
                    break;
                }
                a = sk.joints[p].parent;
            }
            if placed[j].is_none() {
                placed[j] = Some((LOWER, Placement::Pelvis));
            }
        }
    }
    ItemSplit {
        part_names: vec!["upper".into(), "lower".into()],
        items: sk
            .joints
            .iter()
            .zip(placed)
            .map(|(joint, p)| {
                let (part, placement) = p.unwrap_or((LOWER, Placement::Pelvis));
                ItemPart {
                    item: joint.name.clone(),
                    part,
                    placement,
                }
            })
            .collect(),
    }
}
