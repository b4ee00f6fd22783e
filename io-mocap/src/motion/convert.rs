//! BVH ⇄ MotionData.

use super::root::{RootTrack, horizontal_axes, integrate, split_heading, to_velocities, wrap};
use super::{MotionData, MotionError};
use crate::bvh::{Bvh, Channel, Skeleton};
use crate::rotation::{
    Axis, axis_rotation, expmap_to_matrix, mat3_mul, matrix_to_euler, matrix_to_expmap,
    unwrap_expmaps,
};

/// Options of [`MotionData::from_bvh`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionOptions {
    /// The vertical axis (BVH files are normally Y-up). Default `Axis::Y`.
    pub up: Axis,
    /// Keep every `downsample`-th frame (1 = all; 0 counts as 1). Velocities are computed
    /// between the kept frames. Default 1.
    pub downsample: usize,
}

impl Default for MotionOptions {
    fn default() -> Self {
        MotionOptions {
            up: Axis::Y,
            downsample: 1,
        }
    }
}

/// Where the integrated root trajectory starts: horizontal position (components on the two
/// [`horizontal_axes`], world units) and heading ψ₀ (radians), and the up axis used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootStart {
    /// Horizontal position of the root in the first frame.
    pub position: [f64; 2],
    /// Heading in the first frame.
    pub heading: f64,
    /// The up axis of the data.
    pub up: Axis,
}

impl Default for RootStart {
    fn default() -> Self {
        RootStart {
            position: [0.0, 0.0],
            heading: 0.0,
            up: Axis::Y,
        }
    }
}

const COMPONENTS: [&str; 3] = ["ex", "ey", "ez"];

fn axis_lower(a: Axis) -> char {
    a.letter().to_ascii_lowercase()
}

/// Checks the skeleton is representable and returns the joints with rotation columns.
fn rotating_joints(sk: &Skeleton) -> Result<Vec<usize>, MotionError> {
    let root = sk
        .joints
        .first()
        .ok_or_else(|| MotionError::RootWithoutTranslation("(none)".to_string()))?;
    if !root.has_translation() {
        return Err(MotionError::RootWithoutTranslation(root.name.clone()));
    }
    let mut out = Vec::new();
    for (j, joint) in sk.joints.iter().enumerate() {
        if j > 0 && joint.parent.is_none() {
            return Err(MotionError::UnsupportedChannels {
                joint: joint.name.clone(),
                message: "a second root is not supported".to_string(),
            });
        }
        let n_pos = joint
            .channels
            .iter()
            .filter(|c| matches!(c, Channel::Position(_)))
            .count();
        let n_rot = joint.channels.len() - n_pos;
        match n_rot {
            0 if j > 0 => {}
            3 if joint.rotation_order().is_some() => out.push(j),
            _ => {
                return Err(MotionError::UnsupportedChannels {
                    joint: joint.name.clone(),
                    message: format!("{n_rot} rotation channels (need 3 about distinct axes)"),
                });
            }
        }
    }
    Ok(out)
}

fn root_names(root: &str, up: Axis) -> [String; 4] {
    let h = horizontal_axes(up);
    [
        format!("{root}.p{}", axis_lower(up)),
        format!("{root}.v{}", axis_lower(h[0])),
        format!("{root}.v{}", axis_lower(h[1])),
        format!("{root}.vyaw"),
    ]
}

/// Per joint: its index among the rotating joints, and its translation channels.
type JointColumns = (Option<usize>, Vec<(usize, Axis)>);

/// Suffixes of the local translation columns of a joint below the root.
const TRANSLATIONS: [&str; 3] = ["tx", "ty", "tz"];

/// The position channels of joint `j` below the root: (channel index in the joint, axis).
fn translation_channels(sk: &Skeleton, j: usize) -> Vec<(usize, Axis)> {
    if j == 0 {
        return Vec::new();
    }
    sk.joints[j]
        .channels
        .iter()
        .enumerate()
        .filter_map(|(k, c)| match c {
            Channel::Position(a) => Some((k, *a)),
            Channel::Rotation(_) => None,
        })
        .collect()
}

/// True for the name of a joint's local translation column (`Joint.tx`, `.ty`, `.tz`), which
/// [`MotionData::from_bvh`] makes from position channels below the root.
pub fn is_translation_column(name: &str) -> bool {
    name.rsplit_once('.')
        .is_some_and(|(_, c)| TRANSLATIONS.contains(&c))
}

/// The root's height and heading-rate columns among `names` (`ROOT.p{up}` and `ROOT.vyaw`, as
/// [`MotionData::from_bvh`] and the C3D marker reading of a pelvis root write them), as
/// (height, heading rate); `None` when either is missing.
///
/// ```
/// use io_mocap::motion::root_columns;
/// let names: Vec<String> = ["Hips.py", "Hips.vz", "Hips.vx", "Hips.vyaw", "Knee.ex"]
///     .iter()
///     .map(|s| s.to_string())
///     .collect();
/// assert_eq!(root_columns(&names, "Hips"), Some((0, 3)));
/// assert_eq!(root_columns(&names, "Pelvis"), None);
/// ```
pub fn root_columns(names: &[String], root: &str) -> Option<(usize, usize)> {
    let component = |n: &String| {
        n.strip_prefix(root)
            .and_then(|s| s.strip_prefix('.'))
            .map(str::to_string)
    };
    let find = |pred: &dyn Fn(&str) -> bool| {
        names
            .iter()
            .position(|n| component(n).is_some_and(|c| pred(&c)))
    };
    Some((
        find(&|c| c.len() == 2 && c.starts_with('p'))?,
        find(&|c| c == "vyaw")?,
    ))
}

/// The exponential-map columns of `names`: for every joint whose `Joint.ex`, `Joint.ey` and
/// `Joint.ez` are all present, their indices in that order (joints in the order their `.ex`
/// column comes). Other columns (root velocities, heights, translations, markers) are not
/// rotations and are left out.
///
/// ```
/// use io_mocap::motion::rotation_columns;
/// let names: Vec<String> = ["Hips.py", "Hips.ex", "Hips.ey", "Hips.ez", "Knee.ex", "Knee.ez"]
///     .iter()
///     .map(|s| s.to_string())
///     .collect();
/// assert_eq!(rotation_columns(&names), vec![[1, 2, 3]]); // Knee.ey is missing
/// ```
pub fn rotation_columns(names: &[String]) -> Vec<[usize; 3]> {
    let find = |joint: &str, c: &str| {
        let want = format!("{joint}.{c}");
        names.iter().position(|n| *n == want)
    };
    names
        .iter()
        .filter_map(|n| n.strip_suffix(".ex"))
        .filter_map(|joint| Some([find(joint, "ex")?, find(joint, "ey")?, find(joint, "ez")?]))
        .collect()
}

/// Column names [`MotionData::from_bvh`] produces for a skeleton: the root's four, then per
/// joint in file order its exponential map (`.ex .ey .ez`) and, for position channels below the
/// root, its local translation (`.tx .ty .tz`, the axes it has).
pub fn column_names(sk: &Skeleton, up: Axis) -> Result<Vec<String>, MotionError> {
    let joints = rotating_joints(sk)?;
    let mut names: Vec<String> = root_names(&sk.joints[0].name, up).into();
    for j in 0..sk.joints.len() {
        if joints.contains(&j) {
            for c in COMPONENTS {
                names.push(format!("{}.{c}", sk.joints[j].name));
            }
        }
        for (_, a) in translation_channels(sk, j) {
            names.push(format!("{}.t{}", sk.joints[j].name, axis_lower(a)));
        }
    }
    Ok(names)
}

impl MotionData {
    /// Converts a BVH recording into motion data (see the [module docs](super) for the columns).
    ///
    /// Every joint other than the root must have 0 or 3 rotation channels; the root must have
    /// all three position channels and three rotation channels. Position channels below the
    /// root (six channels on every joint, as LAFAN1, Mixamo and Blender exports have) become
    /// the joint's local translation columns `Joint.tx/ty/tz` (the channel values: the
    /// translation replaces OFFSET, see [`Joint::local_transform`](crate::bvh::Joint::local_transform)).
    /// Exporters usually repeat the OFFSET there, so the columns are constant: a learner drops
    /// them as constant columns. To model the rotations only, drop them all with
    /// [`MotionData::without_translations`]; [`MotionData::to_bvh`] then writes the OFFSET.
    pub fn from_bvh(bvh: &Bvh, opts: &MotionOptions) -> Result<MotionData, MotionError> {
        let bvh = if opts.downsample > 1 {
            bvh.downsample(opts.downsample)
        } else {
            bvh.clone()
        };
        let sk = bvh.skeleton();
        let up = opts.up;
        let names = column_names(sk, up)?;
        let joints = rotating_joints(sk)?;
        let n = bvh.frames();
        // Root track and per-joint exp maps.
        let mut positions = Vec::with_capacity(n);
        let mut headings: Vec<f64> = Vec::with_capacity(n);
        let mut maps: Vec<Vec<[f64; 3]>> = vec![Vec::with_capacity(n); joints.len()];
        // Per joint in file order: (index into `maps` if rotating, translation channels).
        let layout: Vec<JointColumns> = (0..sk.joints.len())
            .map(|j| {
                (
                    joints.iter().position(|&r| r == j),
                    translation_channels(sk, j),
                )
            })
            .collect();
        for t in 0..n {
            let frame = bvh.frame(t);
            for (k, &j) in joints.iter().enumerate() {
                let joint = &sk.joints[j];
                let vals = &frame[joint.first_channel..joint.first_channel + joint.channels.len()];
                let (r, x) = joint.local_transform(vals);
                let r = if j == 0 {
                    positions.push(x);
                    let (psi, s) = split_heading(&r, up);
                    let psi = match headings.last() {
                        Some(&p) => p + wrap(psi - p),
                        None => psi,
                    };
                    headings.push(psi);
                    s
                } else {
                    r
                };
                maps[k].push(matrix_to_expmap(&r));
            }
        }
        for m in maps.iter_mut() {
            unwrap_expmaps(m);
        }
        let track = RootTrack {
            positions,
            headings,
        };
        let vel = to_velocities(&track, up);
        let c = names.len();
        let mut values = Vec::with_capacity(n * c);
        for t in 0..n {
            values.push(track.positions[t][up.index()]);
            values.extend_from_slice(&vel[t].0);
            values.push(vel[t].1);
            let frame = bvh.frame(t);
            for (j, (rot, trans)) in layout.iter().enumerate() {
                if let Some(k) = rot {
                    values.extend_from_slice(&maps[*k][t]);
                }
                let first = sk.joints[j].first_channel;
                values.extend(trans.iter().map(|&(c, _)| frame[first + c]));
            }
        }
        let h = horizontal_axes(up);
        let start = RootStart {
            position: track
                .positions
                .first()
                .map_or([0.0; 2], |p| [p[h[0].index()], p[h[1].index()]]),
            heading: track.headings.first().copied().unwrap_or(0.0),
            up,
        };
        MotionData::new(names, bvh.frame_time(), values, start)
    }

    /// Converts motion data back to BVH frames for `skeleton` (the inverse of
    /// [`MotionData::from_bvh`]), starting the trajectory at `start`
    /// (use [`MotionData::start`] to reproduce the recording's placement).
    ///
    /// Columns are matched to joints by name; a joint without columns stays at rest (identity
    /// rotation). Root: `x_{t+1} = x_t + R_up(ψ_t) d_t`, `ψ_{t+1} = ψ_t + ω_t`,
    /// `R = R_up(ψ_t) exp(e_t)`; each joint's rotation matrix is turned into its channels' Euler
    /// angles (degrees), each angle shifted by a multiple of 360° to be nearest its previous
    /// frame so the channel curves are continuous. The root's position channels are its world
    /// position minus its `OFFSET`; position channels below the root take the `Joint.tx/ty/tz` columns, or the
    /// joint's `OFFSET` where a column is absent.
    pub fn to_bvh(&self, skeleton: &Skeleton, start: &RootStart) -> Result<Bvh, MotionError> {
        let up = start.up;
        let joints = rotating_joints(skeleton)?;
        let root = &skeleton.joints[0];
        let rn = root_names(&root.name, up);
        let mut root_cols = [0usize; 4];
        for (k, name) in rn.iter().enumerate() {
            root_cols[k] = self
                .column_index(name)
                .ok_or_else(|| MotionError::MissingColumn(name.clone()))?;
        }
        // Column triple per rotating joint.
        let mut joint_cols: Vec<Option<[usize; 3]>> = vec![None; skeleton.joints.len()];
        let mut used = vec![false; self.columns()];
        for c in root_cols {
            used[c] = true;
        }
        for &j in &joints {
            let name = &skeleton.joints[j].name;
            let idx: Vec<Option<usize>> = COMPONENTS
                .iter()
                .map(|c| self.column_index(&format!("{name}.{c}")))
                .collect();
            match (idx[0], idx[1], idx[2]) {
                (Some(a), Some(b), Some(c)) => {
                    joint_cols[j] = Some([a, b, c]);
                    used[a] = true;
                    used[b] = true;
                    used[c] = true;
                }
                (None, None, None) if j > 0 => {}
                _ => {
                    let missing = COMPONENTS
                        .iter()
                        .zip(&idx)
                        .find(|(_, i)| i.is_none())
                        .map_or(String::new(), |(c, _)| format!("{name}.{c}"));
                    return Err(MotionError::MissingColumn(missing));
                }
            }
        }
        // Local translation columns of joints below the root (absent: the OFFSET).
        let mut trans_cols: Vec<Vec<(usize, Option<usize>)>> =
            vec![Vec::new(); skeleton.joints.len()];
        for (j, cols) in trans_cols.iter_mut().enumerate() {
            for (k, a) in translation_channels(skeleton, j) {
                let name = format!("{}.t{}", skeleton.joints[j].name, axis_lower(a));
                let c = self.column_index(&name);
                if let Some(c) = c {
                    used[c] = true;
                }
                cols.push((k, c));
            }
        }
        if let Some(j) = used.iter().position(|u| !u) {
            return Err(MotionError::UnknownColumn(self.names[j].clone()));
        }
        let n = self.frames;
        let vel: Vec<([f64; 2], f64)> = (0..n)
            .map(|t| {
                let r = self.row(t);
                ([r[root_cols[1]], r[root_cols[2]]], r[root_cols[3]])
            })
            .collect();
        let heights: Vec<f64> = (0..n).map(|t| self.row(t)[root_cols[0]]).collect();
        let track = integrate(&vel, &heights, start.position, start.heading, up);
        let nc = skeleton.channel_count();
        let mut values = vec![0.0; n * nc];
        let mut prev: Vec<[f64; 3]> = vec![[0.0; 3]; skeleton.joints.len()];
        for t in 0..n {
            let row = self.row(t);
            let frame = &mut values[t * nc..(t + 1) * nc];
            for (j, cols) in trans_cols.iter().enumerate() {
                let joint = &skeleton.joints[j];
                for &(k, c) in cols {
                    let Channel::Position(a) = joint.channels[k] else {
                        continue;
                    };
                    frame[joint.first_channel + k] = c.map_or(joint.offset[a.index()], |c| row[c]);
                }
            }
            for &j in &joints {
                let joint = &skeleton.joints[j];
                let Some(order) = joint.rotation_order() else {
                    continue;
                };
                let e = joint_cols[j].map_or([0.0; 3], |c| [row[c[0]], row[c[1]], row[c[2]]]);
                let mut r = expmap_to_matrix(e);
                if j == 0 {
                    r = mat3_mul(&axis_rotation(up, track.headings[t]), &r);
                }
                let mut ang = matrix_to_euler(&r, order).map(f64::to_degrees);
                if t > 0 {
                    for (a, p) in ang.iter_mut().zip(prev[j]) {
                        *a += 360.0 * ((p - *a) / 360.0).round();
                    }
                }
                prev[j] = ang;
                let mut k = 0;
                for (ci, ch) in joint.channels.iter().enumerate() {
                    match ch {
                        Channel::Rotation(_) => {
                            k += 1;
                            frame[joint.first_channel + ci] = ang[k - 1];
                        }
                        // The root's world position minus its OFFSET; joints below the root
                        // were written above.
                        Channel::Position(a) if j == 0 => {
                            frame[joint.first_channel + ci] =
                                track.positions[t][a.index()] - joint.offset[a.index()];
                        }
                        Channel::Position(_) => {}
                    }
                }
            }
        }
        Ok(Bvh::new(skeleton.clone(), self.frame_time, values)?)
    }
}
