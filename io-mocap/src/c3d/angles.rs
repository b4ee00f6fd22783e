//! Joint rotations as exponential maps from a C3D file: Vicon model angle outputs
//! (Plug-in Gait) or segment frames built from marker triples.
//!
//! ## Plug-in Gait angle outputs
//!
//! Vicon Nexus stores model outputs as pseudo-points: `LKneeAngles`, `RHipAngles`,
//! `LPelvisAngles`, `LSpineAngles`, `LThoraxAngles`, … hold three Euler (Cardan) angles in
//! degrees (POINT:ANGLE_UNITS) in the X, Y, Z slots. Vicon documents ("Lower body angles as output
//! from Plug-in Gait", "Upper body angles …", Nexus 2.12 documentation) that the joint angles
//! are YXZ Cardan angles of the distal segment relative to the proximal segment (pelvis, thorax
//! and head angles: relative to the progression frame): the first output is the rotation about
//! the proximal segment's Y axis (flexion/extension, tilt), the second about the once-rotated
//! X′ axis (ab/adduction, obliquity), the third about the twice-rotated Z″ axis (rotation).
//! Exceptions: the ankle angles use YZX (dorsiflexion about Y, internal rotation about Z′,
//! inversion about X″) and the wrist angles XYZ.
//!
//! We therefore build `R = Ry(c₁) Rx(c₂) Rz(c₃)` for YXZ outputs (`c` = the stored X, Y, Z
//! values in radians; intrinsic order as in [`crate::rotation::euler_to_matrix`]),
//! `R = Ry(c₁) Rz(c₃) Rx(c₂)` for ankles, `R = Rx(c₁) Ry(c₂) Rz(c₃)` for wrists
//! ([`plug_in_gait_convention`], used by [`plug_in_gait_expmaps`]).
//!
//! **Signs.** Plug-in Gait flips the signs of components per side so that, e.g., left and right
//! internal rotation are both positive: Vicon's tables list each component as "clockwise" or
//! "anti-clockwise". Measured on the treadmill test file (test `c3d_angles`), the stored hip
//! and knee angles equal the YXZ Cardan angles of `R_proximalᵀ R_distal` of Vicon's own segment
//! frames (the exported `PELO/PELA/PELL`, `LFEO/…`, `LTIO/…` origin/anterior/lateral markers)
//! with sign +1 for "anti-clockwise" and −1 for "clockwise" components, to 1e-5 rad (the f32
//! precision of the stored values).
//! [`plug_in_gait_geometric_convention`] applies that sign table (hips and knees verified;
//! pelvis, spine, thorax, head, neck and shoulders taken from the same Vicon tables, not
//! verified on data) so the exponential maps are the geometric rotations between the segment
//! frames. The ankle (+90° foot offset and a differently oriented foot frame), foot
//! progression, elbow and wrist outputs have no geometric convention here. The default
//! ([`plug_in_gait_convention`]) uses the stored values unchanged: a smooth, invertible function
//! of the stored channels, mirror-consistent between sides, which is what a learner needs, but
//! not the geometric rotation.
//!
//! ## Marker triples
//!
//! [`segment_expmaps`] builds, per frame, an orthonormal frame from three markers by
//! Gram–Schmidt: `e₁ = (a − o)/|a − o|`, `e₂ = (p − o) − ((p − o)·e₁) e₁` normalised,
//! `e₃ = e₁ × e₂` (o = origin, a = axis marker, p = plane marker). The segment's rotation is
//! `R = [e₁ e₂ e₃]` (columns: segment axes in lab coordinates) and the joint rotation is
//! `R_parentᵀ R` (the lab frame for a root segment).

use super::C3d;
use super::data::Points;
use super::error::{C3dError, Result};
use crate::rotation::{
    EulerOrder, Mat3, euler_to_matrix, mat3_mul, mat3_transpose, matrix_to_expmap, unwrap_expmap,
};

/// Per-frame exponential maps of one joint or segment; `None` in frames where the inputs are
/// missing (a missing marker or model output, or a degenerate marker triple).
#[derive(Debug, Clone, PartialEq)]
pub struct JointRotations {
    /// Joint name: the point label without its `Angles` suffix (e.g. `LKnee`), or the segment
    /// name.
    pub joint: String,
    /// Rotation vectors (radians), unwrapped across frames (Grassia 1998: each frame takes the
    /// equivalent vector θ ± 2πk closest to the previous valid frame).
    pub expmaps: Vec<Option<[f64; 3]>>,
}

/// How a model angle output is turned into a rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleConvention {
    /// Intrinsic Euler order of the rotation.
    pub order: EulerOrder,
    /// Which stored component (0 = X, 1 = Y, 2 = Z) is the first, second and third angle of
    /// `order`.
    pub components: [usize; 3],
    /// Sign applied to each stored component (indexed like the stored X, Y, Z) before use.
    pub signs: [f64; 3],
}

/// The Plug-in Gait convention for an angle output label (see the module docs): YXZ with the
/// stored components in order, YZX with components (X, Z, Y) for `…AnkleAngles`, XYZ for
/// `…WristAngles`. `None` for labels that do not end in `Angles` (e.g. the single angle
/// `LAbsAnkleAngle`, or markers).
pub fn plug_in_gait_convention(label: &str) -> Option<AngleConvention> {
    let stem = label.trim().strip_suffix("Angles")?;
    if stem.is_empty() {
        return None;
    }
    Some(if stem.ends_with("Ankle") {
        AngleConvention {
            order: EulerOrder::YZX,
            components: [0, 2, 1],
            signs: [1.0; 3],
        }
    } else if stem.ends_with("Wrist") {
        AngleConvention {
            order: EulerOrder::XYZ,
            components: [0, 1, 2],
            signs: [1.0; 3],
        }
    } else {
        AngleConvention {
            order: EulerOrder::YXZ,
            components: [0, 1, 2],
            signs: [1.0; 3],
        }
    })
}

/// The Plug-in Gait convention with the per-side sign table (see the module docs), so that the
/// rotation is the geometric YXZ rotation of the distal segment frame relative to the
/// proximal one (progression frame for pelvis, thorax, head). `None` for outputs without a
/// sign table entry (ankles, foot progression, elbows, wrists, non-angles).
pub fn plug_in_gait_geometric_convention(label: &str) -> Option<AngleConvention> {
    let label = label.trim();
    let stem = label.strip_suffix("Angles")?;
    let (side, joint) = (stem.get(..1)?, stem.get(1..)?);
    // +1 = "anti-clockwise", −1 = "clockwise" in Vicon's Plug-in Gait angle tables.
    const A: f64 = 1.0;
    const C: f64 = -1.0;
    let signs = match (side, joint) {
        ("L", "Hip") => [C, C, C],
        ("R", "Hip") => [C, A, A],
        ("L", "Knee") => [A, C, C],
        ("R", "Knee") => [A, A, A],
        ("L", "Pelvis") => [A, A, C],
        ("R", "Pelvis") => [A, C, A],
        ("L", "Spine") => [A, C, A],
        ("R", "Spine") => [A, A, C],
        ("L", "Thorax") | ("L", "Head") => [C, A, C],
        ("R", "Thorax") | ("R", "Head") => [C, C, A],
        ("L", "Neck") => [C, C, C],
        ("R", "Neck") => [C, A, A],
        ("L", "Shoulder") => [A, A, A],
        ("R", "Shoulder") => [A, C, C],
        _ => return None,
    };
    Some(AngleConvention {
        order: EulerOrder::YXZ,
        components: [0, 1, 2],
        signs,
    })
}

/// Unwraps in place across frames, skipping missing frames (each valid frame is unwrapped
/// against the previous valid one).
fn unwrap_masked(seq: &mut [Option<[f64; 3]>]) {
    let mut prev: Option<[f64; 3]> = None;
    for v in seq.iter_mut().flatten() {
        if let Some(p) = prev {
            *v = unwrap_expmap(p, *v);
        }
        prev = Some(*v);
    }
}

/// Exponential maps of one angle output stored as a point (angles in degrees).
pub fn angle_point_expmaps(
    points: &Points,
    label: &str,
    convention: AngleConvention,
) -> Result<JointRotations> {
    let trajectory = points.trajectory(label)?;
    let c = convention.components;
    if c.iter().any(|&i| i > 2) {
        return Err(C3dError::Invalid {
            what: "angle convention".into(),
            offset: 0,
            reason: format!("component indices {c:?} must be 0, 1 or 2"),
        });
    }
    let mut expmaps: Vec<Option<[f64; 3]>> = trajectory
        .iter()
        .map(|s| {
            s.map(|xyz| {
                let a = |i: usize| (convention.signs[c[i]] * xyz[c[i]] as f64).to_radians();
                matrix_to_expmap(&euler_to_matrix([a(0), a(1), a(2)], convention.order))
            })
        })
        .collect();
    unwrap_masked(&mut expmaps);
    let label = label.trim();
    Ok(JointRotations {
        joint: label.strip_suffix("Angles").unwrap_or(label).to_string(),
        expmaps,
    })
}

/// The labels of the model angle outputs in file order: the entries of POINT:ANGLES when the
/// file has that parameter, else every point label; in both cases only labels ending in
/// `Angles` that are points of the file.
pub fn model_angle_labels(c3d: &C3d) -> Vec<String> {
    let candidates: Vec<String> = match c3d.parameters.get("POINT", "ANGLES") {
        Some(p) => p.as_strings(),
        None => c3d.points.labels.clone(),
    };
    candidates
        .into_iter()
        .filter(|l| plug_in_gait_convention(l).is_some() && c3d.points.index_of(l).is_some())
        .collect()
}

/// All Plug-in Gait angle outputs of the file as joint rotations (exponential maps), in the
/// order of [`model_angle_labels`], each with [`plug_in_gait_convention`] (stored values,
/// no sign changes).
///
/// Errors if POINT:ANGLE_UNITS is present and is not degrees (`deg`).
pub fn plug_in_gait_expmaps(c3d: &C3d) -> Result<Vec<JointRotations>> {
    model_expmaps(c3d, plug_in_gait_convention)
}

/// The Plug-in Gait angle outputs that have a [`plug_in_gait_geometric_convention`] (hips,
/// knees, pelvis, spine, thorax, head, neck, shoulders), as geometric joint rotations, in the
/// order of [`model_angle_labels`]; outputs without one are left out.
pub fn plug_in_gait_geometric_expmaps(c3d: &C3d) -> Result<Vec<JointRotations>> {
    model_expmaps(c3d, plug_in_gait_geometric_convention)
}

fn model_expmaps(
    c3d: &C3d,
    convention: fn(&str) -> Option<AngleConvention>,
) -> Result<Vec<JointRotations>> {
    if let Some(units) = c3d
        .parameters
        .get("POINT", "ANGLE_UNITS")
        .and_then(|p| p.as_strings().first().cloned())
        .filter(|units| !units.is_empty() && !units.to_ascii_lowercase().starts_with("deg"))
    {
        return Err(C3dError::Invalid {
            what: "POINT:ANGLE_UNITS".into(),
            offset: 0,
            reason: format!("{units:?} (expected degrees)"),
        });
    }
    model_angle_labels(c3d)
        .iter()
        .filter_map(|l| convention(l).map(|conv| angle_point_expmaps(&c3d.points, l, conv)))
        .collect()
}

/// A segment whose orientation comes from three markers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SegmentDef {
    /// Segment (joint) name.
    pub name: String,
    /// Parent segment name; `None` for a root (rotation relative to the lab).
    pub parent: Option<String>,
    /// Label of the origin marker `o`.
    pub origin: String,
    /// Label of the marker `a` giving the first axis `e₁ ∥ a − o`.
    pub axis: String,
    /// Label of the marker `p` fixing the plane of `e₁, e₂`.
    pub plane: String,
}

impl SegmentDef {
    /// Shorthand constructor.
    pub fn new(name: &str, parent: Option<&str>, origin: &str, axis: &str, plane: &str) -> Self {
        SegmentDef {
            name: name.into(),
            parent: parent.map(Into::into),
            origin: origin.into(),
            axis: axis.into(),
            plane: plane.into(),
        }
    }
}

/// Orthonormal frame `[e₁ e₂ e₃]` (as matrix columns) from origin, axis and plane points by
/// Gram–Schmidt; `None` when the points are (nearly) coincident or collinear (|e₂| before
/// normalisation below 1e-9 of |a − o| · |p − o|).
pub fn frame_from_triple(o: [f64; 3], a: [f64; 3], p: [f64; 3]) -> Option<Mat3> {
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let u = sub(a, o);
    let v = sub(p, o);
    let nu = dot(u, u).sqrt();
    let nv = dot(v, v).sqrt();
    if !(nu > 0.0 && nv > 0.0 && nu.is_finite() && nv.is_finite()) {
        return None;
    }
    let e1 = [u[0] / nu, u[1] / nu, u[2] / nu];
    let d = dot(v, e1);
    let w = [v[0] - d * e1[0], v[1] - d * e1[1], v[2] - d * e1[2]];
    let nw = dot(w, w).sqrt();
    if nw <= 1e-9 * nv {
        return None;
    }
    let e2 = [w[0] / nw, w[1] / nw, w[2] / nw];
    let e3 = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    Some([
        [e1[0], e2[0], e3[0]],
        [e1[1], e2[1], e3[1]],
        [e1[2], e2[2], e3[2]],
    ])
}

/// Per-frame segment frames (lab coordinates) of one segment definition.
pub fn segment_frames(points: &Points, def: &SegmentDef) -> Result<Vec<Option<Mat3>>> {
    let o = points.trajectory(&def.origin)?;
    let a = points.trajectory(&def.axis)?;
    let p = points.trajectory(&def.plane)?;
    let widen = |x: [f32; 3]| [x[0] as f64, x[1] as f64, x[2] as f64];
    Ok((0..points.n_frames)
        .map(|f| match (o[f], a[f], p[f]) {
            (Some(o), Some(a), Some(p)) => frame_from_triple(widen(o), widen(a), widen(p)),
            _ => None,
        })
        .collect())
}

/// Joint rotations of marker-defined segments: for each definition (in the given order), the
/// exponential map of `R_parentᵀ R_segment` per frame (of `R_segment` for a root), unwrapped
/// across frames; `None` where any of the six markers is missing or a triple is degenerate.
///
/// Errors name a marker label that is not in the file or a parent that is not defined.
pub fn segment_expmaps(points: &Points, defs: &[SegmentDef]) -> Result<Vec<JointRotations>> {
    let frames: Vec<Vec<Option<Mat3>>> = defs
        .iter()
        .map(|d| segment_frames(points, d))
        .collect::<Result<_>>()?;
    defs.iter()
        .zip(&frames)
        .map(|(def, own)| {
            let parent = match &def.parent {
                None => None,
                Some(name) => {
                    let i = defs.iter().position(|d| &d.name == name).ok_or_else(|| {
                        C3dError::MissingLabel {
                            kind: "parent segment",
                            label: name.clone(),
                        }
                    })?;
                    Some(&frames[i])
                }
            };
            let mut expmaps: Vec<Option<[f64; 3]>> = (0..points.n_frames)
                .map(|f| {
                    let r = own[f]?;
                    let rel = match parent {
                        None => r,
                        Some(pf) => mat3_mul(&mat3_transpose(&pf[f]?), &r),
                    };
                    Some(matrix_to_expmap(&rel))
                })
                .collect();
            unwrap_masked(&mut expmaps);
            Ok(JointRotations {
                joint: def.name.clone(),
                expmaps,
            })
        })
        .collect()
}
