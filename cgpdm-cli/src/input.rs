//! Recordings for the command line: the data options as io-mocap's reading options
//! ([`io_mocap::recording`] reads every kind into one frames × named columns matrix), and
//! serialisable copies of what writing a recording's format back needs (the BVH skeleton, the
//! root start, the marker layout), validated when a model file is loaded.

use io_mocap::bvh::{Channel, Joint, Skeleton};
use io_mocap::c3d::markers::{MarkerLayout, MarkerRoot};
use io_mocap::motion::RootStart;
use io_mocap::recording::C3dContent;
pub use io_mocap::recording::{Format, ReadOptions, Recording, RecordingKind as Kind};
use io_mocap::rotation::Axis;
use serde::{Deserialize, Serialize};

use crate::{C3dArg, CliError, ReadArgs};

/// The reading options of the data arguments.
pub fn read_options(data: &ReadArgs) -> ReadOptions {
    ReadOptions {
        downsample: data.downsample,
        skip: data.skip,
        strict: data.strict,
        drop_glitches: data.drop_glitches,
        translations: !data.no_translations,
        c3d: match data.c3d {
            C3dArg::Auto => C3dContent::Auto,
            C3dArg::Angles => C3dContent::Angles,
            C3dArg::Markers => C3dContent::Markers,
        },
        sequence_column: data.sequence_column.clone(),
        frame_time: data.frame_time,
        ..ReadOptions::default()
    }
}

/// The kind of recording as the model file names it (`c3d` for C3D angles, as in the first
/// version of the file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SavedKind {
    /// BVH.
    Bvh,
    /// C3D Plug-in Gait angles.
    C3d,
    /// C3D markers.
    C3dMarkers,
    /// CSV.
    Csv,
}

impl SavedKind {
    /// The saved name of `kind`.
    pub fn of(kind: Kind) -> Self {
        match kind {
            Kind::Bvh => SavedKind::Bvh,
            Kind::C3dAngles => SavedKind::C3d,
            Kind::C3dMarkers => SavedKind::C3dMarkers,
            Kind::Csv => SavedKind::Csv,
        }
    }

    /// io-mocap's kind.
    pub fn kind(self) -> Kind {
        match self {
            SavedKind::Bvh => Kind::Bvh,
            SavedKind::C3d => Kind::C3dAngles,
            SavedKind::C3dMarkers => Kind::C3dMarkers,
            SavedKind::Csv => Kind::Csv,
        }
    }
}

/// A BVH skeleton in a form that serialises (io-mocap's [`Skeleton`] has no serde support).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedSkeleton {
    /// Joints in file (depth-first) order.
    pub joints: Vec<SavedJoint>,
}

/// One joint of a [`SavedSkeleton`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedJoint {
    /// Joint name.
    pub name: String,
    /// Parent index (`None` for the root).
    pub parent: Option<usize>,
    /// `OFFSET`.
    pub offset: [f64; 3],
    /// Channel names (`Xposition`, `Zrotation`, …) in file order.
    pub channels: Vec<String>,
    /// `End Site` offset.
    pub end_site: Option<[f64; 3]>,
}

fn field(msg: String) -> CliError {
    CliError::new(msg)
}

impl SavedSkeleton {
    /// The serialisable copy of `sk`.
    pub fn from_skeleton(sk: &Skeleton) -> Self {
        SavedSkeleton {
            joints: sk
                .joints
                .iter()
                .map(|j| SavedJoint {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: j.offset,
                    channels: j.channels.iter().map(|c| c.name().to_string()).collect(),
                    end_site: j.end_site,
                })
                .collect(),
        }
    }

    /// Back to an io-mocap skeleton, checked field by field: a root first and only there, every
    /// parent before its child, known channel names, finite offsets, no name twice. Each
    /// joint's `first_channel` is the count of the channels before it.
    pub fn to_skeleton(&self) -> Result<Skeleton, CliError> {
        let mut joints = Vec::with_capacity(self.joints.len());
        let mut first_channel = 0;
        if self.joints.is_empty() {
            return Err(field("skeleton.joints is empty".into()));
        }
        for (i, j) in self.joints.iter().enumerate() {
            let at = |what: String| field(format!("skeleton.joints[{i}] (`{}`): {what}", j.name));
            match (i, j.parent) {
                (0, None) => {}
                (0, Some(p)) => return Err(at(format!("the root has parent {p}"))),
                (_, None) => return Err(at("a second root (parent null)".into())),
                (_, Some(p)) if p >= i => {
                    return Err(at(format!("parent {p} does not come before the joint")));
                }
                _ => {}
            }
            if let Some(k) = self.joints[..i].iter().position(|o| o.name == j.name) {
                return Err(at(format!("the same name as joint {k}")));
            }
            if j.name.trim().is_empty() {
                return Err(at("empty name".into()));
            }
            if !j
                .offset
                .iter()
                .chain(j.end_site.iter().flatten())
                .all(|v| v.is_finite())
            {
                return Err(at("an offset is not finite".into()));
            }
            let channels = j
                .channels
                .iter()
                .map(|c| {
                    Channel::from_name(c.as_bytes())
                        .ok_or_else(|| at(format!("unknown channel `{c}`")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let n_channels = channels.len();
            joints.push(Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset,
                first_channel,
                channels,
                end_site: j.end_site,
            });
            first_channel += n_channels;
        }
        Ok(Skeleton { joints })
    }
}

/// Where the root trajectory of generated motion starts (io-mocap's [`RootStart`],
/// serialisable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SavedRootStart {
    /// Horizontal position.
    pub position: [f64; 2],
    /// Heading (radians).
    pub heading: f64,
    /// Up axis letter (`X`, `Y`, `Z`).
    pub up: char,
}

impl SavedRootStart {
    /// The serialisable copy.
    pub fn from_start(s: &RootStart) -> Self {
        SavedRootStart {
            position: s.position,
            heading: s.heading,
            up: s.up.letter(),
        }
    }

    /// Back to io-mocap's type, checked.
    pub fn to_start(self) -> Result<RootStart, CliError> {
        let up = Axis::from_char(self.up)
            .ok_or_else(|| field(format!("root_start.up `{}` is not X, Y or Z", self.up)))?;
        if !(self.position.iter().all(|v| v.is_finite()) && self.heading.is_finite()) {
            return Err(field(
                "root_start: position or heading is not finite".into(),
            ));
        }
        Ok(RootStart {
            position: self.position,
            heading: self.heading,
            up,
        })
    }
}

/// The marker layout of a model fitted on C3D markers (io-mocap's [`MarkerLayout`] and the
/// position unit, serialisable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedMarkers {
    /// The markers, in column order.
    pub markers: Vec<String>,
    /// The pelvis markers of the root frame (left and right anterior, the posterior ones), or
    /// `None` for a centroid root.
    pub pelvis: Option<(String, String, Vec<String>)>,
    /// POINT:UNITS of the recording (for example `mm`).
    pub units: String,
}

impl SavedMarkers {
    /// The serialisable copy.
    pub fn from_layout(layout: &MarkerLayout, units: &str) -> Self {
        SavedMarkers {
            markers: layout.markers.clone(),
            pelvis: match &layout.root {
                MarkerRoot::Pelvis { left, right, back } => {
                    Some((left.clone(), right.clone(), back.clone()))
                }
                MarkerRoot::Centroid => None,
            },
            units: units.to_string(),
        }
    }

    /// Back to io-mocap's layout, checked: markers named once each, the pelvis markers among
    /// them.
    pub fn to_layout(&self) -> Result<MarkerLayout, CliError> {
        for (i, m) in self.markers.iter().enumerate() {
            if m.is_empty() || self.markers[..i].contains(m) {
                return Err(field(format!(
                    "markers.markers[{i}] `{m}` is empty or given twice"
                )));
            }
        }
        let root = match &self.pelvis {
            None => MarkerRoot::Centroid,
            Some((left, right, back)) => {
                if let Some(m) = [left, right]
                    .into_iter()
                    .chain(back)
                    .find(|m| !self.markers.contains(m))
                {
                    return Err(field(format!(
                        "markers.pelvis names `{m}`, which is not one of the markers"
                    )));
                }
                if back.is_empty() || back.len() > 2 {
                    return Err(field(
                        "markers.pelvis needs one or two posterior markers".into(),
                    ));
                }
                MarkerRoot::Pelvis {
                    left: left.clone(),
                    right: right.clone(),
                    back: back.clone(),
                }
            }
        };
        Ok(MarkerLayout {
            markers: self.markers.clone(),
            root,
        })
    }
}

/// What the model file keeps of a recording's [`Format`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SavedFormat {
    /// The skeleton (BVH).
    pub skeleton: Option<SavedSkeleton>,
    /// The root start (BVH, C3D markers).
    pub root_start: Option<SavedRootStart>,
    /// The marker layout (C3D markers).
    pub markers: Option<SavedMarkers>,
}

impl SavedFormat {
    /// The serialisable parts of `format`.
    pub fn of(format: &Format) -> Self {
        match format {
            Format::Bvh { skeleton, start } => SavedFormat {
                skeleton: Some(SavedSkeleton::from_skeleton(skeleton)),
                root_start: Some(SavedRootStart::from_start(start)),
                markers: None,
            },
            Format::C3dMarkers {
                layout,
                start,
                units,
            } => SavedFormat {
                skeleton: None,
                root_start: Some(SavedRootStart::from_start(start)),
                markers: Some(SavedMarkers::from_layout(layout, units)),
            },
            Format::C3dAngles | Format::Csv => SavedFormat::default(),
        }
    }

    /// The format of a recording of `kind` from these parts, checked: exactly the parts the
    /// kind needs, each valid.
    pub fn to_format(&self, kind: Kind) -> Result<Format, CliError> {
        let need = |what: &str| field(format!("a model of {} data needs `{what}`", kind.name()));
        let extra = |what: &str| {
            field(format!(
                "`{what}` does not belong to a model of {} data",
                kind.name()
            ))
        };
        match kind {
            Kind::Bvh => {
                if self.markers.is_some() {
                    return Err(extra("markers"));
                }
                Ok(Format::Bvh {
                    skeleton: self
                        .skeleton
                        .as_ref()
                        .ok_or_else(|| need("skeleton"))?
                        .to_skeleton()?,
                    start: self
                        .root_start
                        .ok_or_else(|| need("root_start"))?
                        .to_start()?,
                })
            }
            Kind::C3dMarkers => {
                if self.skeleton.is_some() {
                    return Err(extra("skeleton"));
                }
                let m = self.markers.as_ref().ok_or_else(|| need("markers"))?;
                Ok(Format::C3dMarkers {
                    layout: m.to_layout()?,
                    start: self
                        .root_start
                        .ok_or_else(|| need("root_start"))?
                        .to_start()?,
                    units: m.units.clone(),
                })
            }
            Kind::C3dAngles | Kind::Csv => {
                for (present, what) in [
                    (self.skeleton.is_some(), "skeleton"),
                    (self.root_start.is_some(), "root_start"),
                    (self.markers.is_some(), "markers"),
                ] {
                    if present {
                        return Err(extra(what));
                    }
                }
                Ok(if kind == Kind::Csv {
                    Format::Csv
                } else {
                    Format::C3dAngles
                })
            }
        }
    }
}

/// The joint (or marker) of a column name: the text before the last `.` (BVH and C3D columns
/// are `Item.component`).
pub fn joint_of(column: &str) -> &str {
    io_mocap::parts::joint_of_column(column)
}
