//! The default upper/lower split of C3D markers: marker-set conventions first, height second.
//!
//! A label is matched after removing a subject prefix (`Subject:`), keeping letters and digits
//! and upper-casing (`L.ASIS` → `LASIS`), and removing a side letter or word in front (`L`,
//! `R`, `LEFT`, `RIGHT`) or at the end (`ASIS_L`). The conventions:
//!
//! | segment | Plug-in Gait / Helen Hayes | IOR (Leardini 2007) and common names |
//! |---|---|---|
//! | head | `FHD`, `BHD` | `HEAD`, `FHEAD`, `TEMP` |
//! | thorax | `C7`, `T10`, `CLAV`, `STRN`, `BAK` | `T8`, `IJ`, `PX`, `SJN`, `SXS`, `XIPH`, `JN` |
//! | arm | `SHO`, `UPA`, `ELB`, `FRM`, `WRA`, `WRB`, `FIN` | `AC`, `ELBM`, `WRI`, `HAND` |
//! | pelvis | `ASI`, `PSI`, `SACR` | `ASIS`, `PSIS`, `IAS`, `IPS`, `SACRUM`, `SACRAL`, `VSACRAL` |
//! | leg | `THI`, `KNE`, `KNM`, `TIB`, `ANK`, `MED`, `HEE`, `TOE`, `KAD` | `GT`, `LE`, `ME`, `HF`, `TT`, `LM`, `MM`, `CA`, `FM`, `SM`, `VM`, `MT1`, `MT2`, `MT5`, `HEEL`, `LEK`, `MEK`, `LTHI`, `LSHA` |
//!
//! Head, thorax and arms are the upper body; pelvis and legs the lower body. A marker no
//! convention names is placed by its mean height relative to the pelvis: above the highest
//! pelvis marker → upper, else lower ([`Placement::Height`]). (A hand hangs near hip height
//! when standing, so height alone would misplace it: names come first.)

use super::hierarchy::{LOWER, UPPER};
use super::split::{ItemPart, ItemSplit, Placement};

/// A body segment of a marker-set convention.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerSegment {
    /// Head markers.
    Head,
    /// Thorax and spine markers.
    Thorax,
    /// Shoulder, arm, wrist and hand markers.
    Arm,
    /// Pelvis markers (anterior and posterior iliac spines, sacrum).
    Pelvis,
    /// Thigh, knee, shank, ankle and foot markers.
    Leg,
}

impl MarkerSegment {
    /// Upper body (head, thorax, arms) or lower body (pelvis, legs).
    pub fn part(self) -> usize {
        match self {
            MarkerSegment::Head | MarkerSegment::Thorax | MarkerSegment::Arm => UPPER,
            MarkerSegment::Pelvis | MarkerSegment::Leg => LOWER,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            MarkerSegment::Head => "head",
            MarkerSegment::Thorax => "thorax",
            MarkerSegment::Arm => "arm",
            MarkerSegment::Pelvis => "pelvis",
            MarkerSegment::Leg => "leg",
        }
    }
}

const PIG: &str = "Plug-in Gait/Helen Hayes";
const IOR: &str = "IOR";

const BASES: &[(&str, MarkerSegment, &str)] = {
    use MarkerSegment::*;
    &[
        ("FHD", Head, PIG),
        ("BHD", Head, PIG),
        ("HEAD", Head, IOR),
        ("FHEAD", Head, IOR),
        ("TEMP", Head, IOR),
        ("C7", Thorax, PIG),
        ("T10", Thorax, PIG),
        ("CLAV", Thorax, PIG),
        ("STRN", Thorax, PIG),
        ("BAK", Thorax, PIG),
        ("T8", Thorax, IOR),
        ("IJ", Thorax, IOR),
        ("PX", Thorax, IOR),
        ("SJN", Thorax, IOR),
        ("SXS", Thorax, IOR),
        ("XIPH", Thorax, IOR),
        ("JN", Thorax, IOR),
        ("SHO", Arm, PIG),
        ("UPA", Arm, PIG),
        ("ELB", Arm, PIG),
        ("FRM", Arm, PIG),
        ("WRA", Arm, PIG),
        ("WRB", Arm, PIG),
        ("FIN", Arm, PIG),
        ("AC", Arm, IOR),
        ("ELBM", Arm, IOR),
        ("WRI", Arm, IOR),
        ("HAND", Arm, IOR),
        ("ASI", Pelvis, PIG),
        ("PSI", Pelvis, PIG),
        ("SACR", Pelvis, PIG),
        ("ASIS", Pelvis, IOR),
        ("PSIS", Pelvis, IOR),
        ("IAS", Pelvis, IOR),
        ("IPS", Pelvis, IOR),
        ("SACRUM", Pelvis, IOR),
        ("SACRAL", Pelvis, IOR),
        ("VSACRAL", Pelvis, IOR),
        ("THI", Leg, PIG),
        ("KNE", Leg, PIG),
        ("KNM", Leg, PIG),
        ("TIB", Leg, PIG),
        ("ANK", Leg, PIG),
        ("MED", Leg, PIG),
        ("HEE", Leg, PIG),
        ("TOE", Leg, PIG),
        ("KAD", Leg, PIG),
        ("GT", Leg, IOR),
        ("TT", Leg, IOR),
        ("LM", Leg, IOR),
        ("MM", Leg, IOR),
        ("HEEL", Leg, IOR),
        ("LEK", Leg, IOR),
        ("MEK", Leg, IOR),
        ("LTHI", Leg, IOR),
        ("LSHA", Leg, IOR),
        ("MT2", Leg, IOR),
    ]
};

/// Two-letter IOR leg landmarks that are also side-letter + one letter (kept apart so `LE`
/// means lateral epicondyle only on its own or after a side: `LLE`, `R_LE`).
const IOR_LEG_EXTRA: [&str; 8] = ["LE", "ME", "HF", "CA", "FM", "SM", "VM", "MT1"];

fn lookup(base: &str) -> Option<(MarkerSegment, &'static str)> {
    if let Some(&(_, s, c)) = BASES.iter().find(|(b, _, _)| *b == base) {
        return Some((s, c));
    }
    (IOR_LEG_EXTRA.contains(&base) || base == "MT5").then_some((MarkerSegment::Leg, IOR))
}

/// The convention segment of a marker label, and the convention's name (see the
/// [module docs](self) for the tables and how labels are matched).
pub fn marker_segment(label: &str) -> Option<(MarkerSegment, &'static str)> {
    let name = label.rsplit_once(':').map_or(label, |(_, n)| n);
    let key: String = name
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_uppercase())
        .collect();
    if key.is_empty() {
        return None;
    }
    for side in ["LEFT", "RIGHT", "L", "R"] {
        if let Some(rest) = key.strip_prefix(side).filter(|r| !r.is_empty()) {
            if let Some(hit) = lookup(rest) {
                return Some(hit);
            }
        }
    }
    if let Some(hit) = lookup(&key) {
        return Some(hit);
    }
    for side in ["LEFT", "RIGHT", "L", "R"] {
        if let Some(rest) = key.strip_suffix(side).filter(|r| r.len() > 1) {
            if let Some(hit) = lookup(rest) {
                return Some(hit);
            }
        }
    }
    None
}

/// The upper/lower split of markers (see the [module docs](self)). `heights[i]` is marker
/// `i`'s mean height relative to the highest pelvis marker (positive above), used only for
/// markers no convention names (`None`: unknown, goes to the lower body).
pub fn marker_split(labels: &[String], heights: &[Option<f64>]) -> ItemSplit {
    let items = labels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let (part, placement) = match marker_segment(l) {
                Some((seg, conv)) => (
                    seg.part(),
                    Placement::MarkerSet(format!("{} ({conv})", seg.name())),
                ),
                None => match heights.get(i).copied().flatten() {
                    Some(h) if h > 0.0 => (UPPER, Placement::Height(h)),
                    Some(h) => (LOWER, Placement::Height(h)),
                    None => (LOWER, Placement::Height(f64::NAN)),
                },
            };
            ItemPart {
                item: l.clone(),
                part,
                placement,
            }
        })
        .collect();
    ItemSplit {
        part_names: vec!["upper".into(), "lower".into()],
        items,
    }
}
