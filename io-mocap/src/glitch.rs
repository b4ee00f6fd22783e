//! Glitch frames: frames whose values jump far outside the rest of the recording and come
//! back (a zeroed arm in the first frames of a CMU file, a frame where many channels jump at
//! once), found so a user can skip or drop them. The readers never change data; this only
//! reports.
//!
//! Each *feature* (a joint's local rotation, the root's position, a marker) has a value per
//! frame and a distance between frames: for rotations the chordal distance of unit
//! quaternions `min(|q₁ − q₂|, |q₁ + q₂|)` (≈ half the rotation angle in radians), for
//! positions the Euclidean distance. With `s_f(t)` the step of feature `f` from frame `t` to
//! `t + 1`, `m_f` its typical step (the 90th percentile of its steps) and `r_f(t) = s_f(t) / max(m_f, floor_f)`, the boundary
//! between `t` and `t + 1` is a **jump** when
//! - one feature jumps far: `r_f(t) > factor` and `s_f(t) > min_jump_f` (10° of rotation, or
//!   5 % of the skeleton's size), or
//! - many features jump at once: at least `many` features have `r_f(t) > many_factor`.
//!
//! Jumps cut the recording into runs of frames. A run of at most `max_run` frames (and less
//! than half the recording) is a glitch when it
//! - starts the recording (frames `0..k`: a suggested skip of `k`), or ends it, or
//! - lies between two jumps and the frames on either side of it are close to each other (no
//!   jump from the frame before the run to the frame after it, the allowance scaled by the
//!   run's length): the values left and came back.
//!
//! A single jump that does not come back (a fast movement, a new take) is not a glitch.

use crate::bvh::{Bvh, Channel};
use crate::rotation::matrix_to_quat;

/// Options of the glitch detection (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlitchOptions {
    /// How many typical steps one feature's jump is (default 25).
    pub factor: f64,
    /// How many features jumping together make a jump (default 4)…
    pub many: usize,
    /// …each by this many typical steps (default 5).
    pub many_factor: f64,
    /// Longest run of frames that counts as a glitch (default 10).
    pub max_run: usize,
}

impl Default for GlitchOptions {
    fn default() -> Self {
        GlitchOptions {
            factor: 25.0,
            many: 4,
            many_factor: 5.0,
            max_run: 10,
        }
    }
}

/// One run of glitch frames.
#[derive(Clone, Debug, PartialEq)]
pub struct GlitchRun {
    /// First frame of the run (0-based).
    pub first: usize,
    /// Last frame of the run (inclusive).
    pub last: usize,
    /// The features that jump at the run's boundaries, largest jump first (at most five).
    pub features: Vec<String>,
}

/// What [`detect_glitches`] found.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct GlitchReport {
    /// Glitch runs in frame order.
    pub runs: Vec<GlitchRun>,
    /// Frames to skip at the start (the length of a glitch run that starts the recording).
    pub suggested_skip: usize,
}

impl GlitchReport {
    /// All glitch frame numbers, in order.
    pub fn frames(&self) -> Vec<usize> {
        self.runs.iter().flat_map(|r| r.first..=r.last).collect()
    }

    /// True when nothing was found.
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }
}

impl std::fmt::Display for GlitchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.runs.is_empty() {
            return write!(f, "no glitch frames");
        }
        let runs: Vec<String> = self
            .runs
            .iter()
            .map(|r| {
                let frames = if r.first == r.last {
                    format!("frame {}", r.first)
                } else {
                    format!("frames {}–{}", r.first, r.last)
                };
                format!("{frames} ({})", r.features.join(", "))
            })
            .collect();
        write!(f, "glitch {}", runs.join("; "))?;
        if self.suggested_skip > 0 {
            write!(f, "; suggested skip: {} frames", self.suggested_skip)?;
        }
        Ok(())
    }
}

/// One feature: `dims` values per frame, frame-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Feature {
    /// Name for the report (joint or marker).
    pub name: String,
    /// Values per frame.
    pub dims: usize,
    /// `frames × dims` values.
    pub values: Vec<f64>,
    /// A unit quaternion (`q` and `−q` are the same rotation).
    pub rotation: bool,
    /// Smallest typical step (a feature that barely moves is not judged by its noise).
    pub floor: f64,
    /// Smallest step that counts as a jump of this feature alone.
    pub min_jump: f64,
}

/// Chordal distance of unit quaternions for a rotation by `deg` degrees: `2 sin(θ/4)`.
pub fn chordal(deg: f64) -> f64 {
    2.0 * (deg.to_radians() / 4.0).sin()
}

impl Feature {
    fn distance(&self, a: usize, b: usize) -> f64 {
        let (x, y) = (
            &self.values[a * self.dims..(a + 1) * self.dims],
            &self.values[b * self.dims..(b + 1) * self.dims],
        );
        let d = |s: f64| {
            x.iter()
                .zip(y)
                .map(|(u, v)| (u - s * v).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        if self.rotation {
            d(1.0).min(d(-1.0))
        } else {
            d(1.0)
        }
    }
}

/// The `q` quantile of `v` (nearest rank).
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    v.select_nth_unstable_by(k, f64::total_cmp);
    v[k]
}

/// Finds glitch runs in `frames` frames of the given features (see the [module docs](self)).
pub fn detect_glitches(features: &[Feature], frames: usize, opts: &GlitchOptions) -> GlitchReport {
    if frames < 3 {
        return GlitchReport::default();
    }
    // Typical step per feature.
    let typical: Vec<f64> = features
        .iter()
        .map(|f| {
            let steps: Vec<f64> = (0..frames - 1).map(|t| f.distance(t, t + 1)).collect();
            quantile(steps, 0.9).max(f.floor).max(f64::MIN_POSITIVE)
        })
        .collect();
    // The features that jump from frame a to frame b (ratio, index), largest first; empty
    // when the step is no jump. `allowance` scales what counts as one step.
    let jumps_between = |a: usize, b: usize, allowance: f64| -> Vec<(f64, usize)> {
        let mut v: Vec<(f64, usize)> = Vec::new();
        let mut far = false;
        for (i, f) in features.iter().enumerate() {
            let s = f.distance(a, b);
            let r = s / (typical[i] * allowance);
            if r > opts.factor && s > f.min_jump * allowance.sqrt() {
                far = true;
            }
            if r > opts.many_factor {
                v.push((r, i));
            }
        }
        if !far && v.len() < opts.many {
            return Vec::new();
        }
        v.sort_by(|x, y| y.0.total_cmp(&x.0));
        v
    };
    let boundaries: Vec<Vec<(f64, usize)>> = (0..frames - 1)
        .map(|t| jumps_between(t, t + 1, 1.0))
        .collect();
    let cuts: Vec<usize> = (0..frames - 1)
        .filter(|&t| !boundaries[t].is_empty())
        .collect();
    let names = |list: &[&Vec<(f64, usize)>]| -> Vec<String> {
        let mut all: Vec<(f64, usize)> = list.iter().flat_map(|v| v.iter().copied()).collect();
        all.sort_by(|x, y| y.0.total_cmp(&x.0));
        let mut out: Vec<String> = Vec::new();
        for (_, i) in all {
            if !out.contains(&features[i].name) && out.len() < 5 {
                out.push(features[i].name.clone());
            }
        }
        out
    };
    let mut report = GlitchReport::default();
    // Runs between cuts: [start, end] inclusive.
    let mut start = 0;
    let mut bounds: Vec<(usize, usize)> = Vec::new();
    for &c in &cuts {
        bounds.push((start, c));
        start = c + 1;
    }
    bounds.push((start, frames - 1));
    if bounds.len() == 1 {
        return report;
    }
    for (k, &(a, b)) in bounds.iter().enumerate() {
        let len = b - a + 1;
        if len > opts.max_run || len * 2 >= frames {
            continue;
        }
        let glitch = if k == 0 {
            report.suggested_skip = len;
            Some(vec![&boundaries[b]])
        } else if k == bounds.len() - 1 {
            Some(vec![&boundaries[a - 1]])
        } else {
            // Left and came back: no jump from a − 1 to b + 1 (allowance grows with the gap).
            jumps_between(a - 1, b + 1, (len + 1) as f64)
                .is_empty()
                .then(|| vec![&boundaries[a - 1], &boundaries[b]])
        };
        if let Some(at) = glitch {
            report.runs.push(GlitchRun {
                first: a,
                last: b,
                features: names(&at),
            });
        }
    }
    report
}

impl Bvh {
    /// The glitch features of a BVH recording: each joint's local rotation (joints with
    /// rotation channels) and each joint's position channels (the root's trajectory).
    pub fn glitch_features(&self) -> Vec<Feature> {
        let sk = self.skeleton();
        let n = self.frames();
        // The skeleton's size: the longest root-to-leaf sum of bone lengths.
        let mut reach = vec![0.0f64; sk.joints.len()];
        for (j, joint) in sk.joints.iter().enumerate() {
            let len = joint.offset.iter().map(|v| v * v).sum::<f64>().sqrt();
            reach[j] = len + joint.parent.filter(|&p| p < j).map_or(0.0, |p| reach[p]);
        }
        let size = reach
            .iter()
            .copied()
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let mut out = Vec::new();
        for joint in &sk.joints {
            let has_rot = joint
                .channels
                .iter()
                .any(|c| matches!(c, Channel::Rotation(_)));
            let pos: Vec<usize> = joint
                .channels
                .iter()
                .enumerate()
                .filter(|(_, c)| matches!(c, Channel::Position(_)))
                .map(|(k, _)| k)
                .collect();
            let mut rot = Vec::with_capacity(if has_rot { 4 * n } else { 0 });
            let mut trans = Vec::with_capacity(pos.len() * n);
            for f in 0..n {
                let vals =
                    &self.frame(f)[joint.first_channel..joint.first_channel + joint.channels.len()];
                if has_rot {
                    rot.extend(matrix_to_quat(&joint.local_transform(vals).0));
                }
                trans.extend(pos.iter().map(|&k| vals[k]));
            }
            if has_rot {
                out.push(Feature {
                    name: joint.name.clone(),
                    dims: 4,
                    values: rot,
                    rotation: true,
                    floor: chordal(0.05),
                    min_jump: chordal(10.0),
                });
            }
            if !pos.is_empty() {
                out.push(Feature {
                    name: format!("{} position", joint.name),
                    dims: pos.len(),
                    values: trans,
                    rotation: false,
                    floor: 1e-3 * size,
                    min_jump: 0.05 * size,
                });
            }
        }
        out
    }

    /// Glitch frames of the recording ([`detect_glitches`] on [`Bvh::glitch_features`]).
    /// Drop them with [`Bvh::without_frames`]`(&report.frames())`, or skip the first
    /// `report.suggested_skip` frames.
    pub fn glitches(&self, opts: &GlitchOptions) -> GlitchReport {
        detect_glitches(&self.glitch_features(), self.frames(), opts)
    }
}
