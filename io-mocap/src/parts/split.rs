//! A split of named items (joints or markers) into parts, item by item, with the reason for
//! each placement, so a user can print it and a program can turn it into column lists.

use super::{Parts, UnmatchedJoints, joint_of_column};

/// Why an item went to its part.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// The root, or a joint on the single chain from the root down to the first branching
    /// joint (the pelvis): lower body.
    Pelvis,
    /// A joint of a leg chain: one of the two mirror-image subtrees that hang from the pelvis
    /// or from a hip joint below it.
    Leg,
    /// The spine chain (the subtree of the pelvis that rises highest above it) and everything
    /// attached to it: arms, hands, fingers, neck, head.
    Spine,
    /// Not placed otherwise: the part of its nearest placed ancestor (named).
    Ancestor(String),
    /// A marker named by a marker-set convention (Plug-in Gait, Helen Hayes, IOR); the
    /// convention's segment is given.
    MarkerSet(String),
    /// A marker the conventions do not name, placed by its mean height relative to the pelvis
    /// (`height`, in the recording's unit, above the highest pelvis marker when positive).
    Height(f64),
}

impl std::fmt::Display for Placement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Placement::Pelvis => write!(f, "root/pelvis"),
            Placement::Leg => write!(f, "leg chain"),
            Placement::Spine => write!(f, "spine chain and above"),
            Placement::Ancestor(a) => write!(f, "as its ancestor `{a}`"),
            Placement::MarkerSet(s) => write!(f, "marker set: {s}"),
            Placement::Height(h) => write!(f, "by height ({h:+.3} relative to the pelvis)"),
        }
    }
}

/// One item and its part.
#[derive(Clone, Debug, PartialEq)]
pub struct ItemPart {
    /// The joint or marker name.
    pub item: String,
    /// Index into [`ItemSplit::part_names`].
    pub part: usize,
    /// Why.
    pub placement: Placement,
}

/// A split of items into parts, item by item.
#[derive(Clone, Debug, PartialEq)]
pub struct ItemSplit {
    /// Part names (`upper`, `lower` for the default splits).
    pub part_names: Vec<String>,
    /// Every item once, in the order of the skeleton or the marker list.
    pub items: Vec<ItemPart>,
}

impl ItemSplit {
    /// The part index of an item.
    pub fn part_of(&self, item: &str) -> Option<usize> {
        self.items.iter().find(|i| i.item == item).map(|i| i.part)
    }

    /// Assigns every column (`Item.component`) to the part of its item; an error lists the
    /// items that are not in the split.
    pub fn assign<S: AsRef<str>>(&self, columns: &[S]) -> Result<Parts, UnmatchedJoints> {
        let index: std::collections::HashMap<&str, usize> = self
            .items
            .iter()
            .map(|i| (i.item.as_str(), i.part))
            .collect();
        let mut out = vec![Vec::new(); self.part_names.len()];
        let mut unmatched: Vec<String> = Vec::new();
        for (j, c) in columns.iter().enumerate() {
            let item = joint_of_column(c.as_ref());
            match index.get(item) {
                Some(&p) => out[p].push(j),
                None if !unmatched.iter().any(|u| u == item) => unmatched.push(item.to_string()),
                None => {}
            }
        }
        if unmatched.is_empty() {
            Ok(Parts {
                names: self.part_names.clone(),
                columns: out,
            })
        } else {
            Err(UnmatchedJoints { joints: unmatched })
        }
    }

    /// The items of part `p`, in order.
    pub fn items_of(&self, p: usize) -> Vec<&str> {
        self.items
            .iter()
            .filter(|i| i.part == p)
            .map(|i| i.item.as_str())
            .collect()
    }
}

/// One line per item: name, part and reason, in aligned columns (for `--show-parts`).
impl std::fmt::Display for ItemSplit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let w = self
            .items
            .iter()
            .map(|i| i.item.chars().count())
            .max()
            .unwrap_or(0);
        let pw = self.part_names.iter().map(|n| n.len()).max().unwrap_or(0);
        for i in &self.items {
            let part = self.part_names.get(i.part).map_or("?", String::as_str);
            writeln!(f, "{:<w$}  {part:<pw$}  {}", i.item, i.placement)?;
        }
        Ok(())
    }
}
