//! Parts of a recording chosen by name: `NAME=ITEM,ITEM,…` specifications (joint names for BVH
//! and C3D angles, marker names for C3D markers, column names for CSV; a trailing `*` matches a
//! prefix), or the recording's default split.

use super::{Recording, RecordingKind};
use crate::parts::{Parts, joint_of_column};

/// A part specification that does not fit the recording.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SelectError {
    /// No specification for a recording without a default split (CSV).
    #[error("a CSV recording needs its parts given by column names (NAME=COLUMN,COLUMN,…)")]
    NoDefault,
    /// The default split could not place the recording's items.
    #[error("default split: {reason}")]
    Default {
        /// What the split said.
        reason: String,
    },
    /// A specification that is not `NAME=ITEMS`, or has no name.
    #[error("`{spec}`: expected NAME={item}S separated by commas, with a name before `=`")]
    Syntax {
        /// The specification.
        spec: String,
        /// `JOINT`, `MARKER` or `COLUMN`.
        item: String,
    },
    /// A part named twice.
    #[error("part `{name}` given twice")]
    Duplicate {
        /// The part.
        name: String,
    },
    /// An item the recording does not have.
    #[error("part `{part}`: unknown {what} `{item}` in {file} (its {what}s: {available})")]
    Unknown {
        /// The part.
        part: String,
        /// `joint`, `marker` or `column`.
        what: &'static str,
        /// The item as given.
        item: String,
        /// The recording's first file.
        file: String,
        /// The recording's items (the first 40).
        available: String,
    },
    /// An item in two parts.
    #[error("{what} `{item}` is in part `{first}` and in part `{second}`")]
    Overlap {
        /// `joint`, `marker` or `column`.
        what: &'static str,
        /// The item.
        item: String,
        /// The part that has it first.
        first: String,
        /// The part that names it again.
        second: String,
    },
    /// A part without items.
    #[error("part `{part}`: no {what}s given")]
    Empty {
        /// The part.
        part: String,
        /// `joint`, `marker` or `column`.
        what: &'static str,
    },
}

impl Recording {
    /// The parts of `specs`: `NAME=ITEM,ITEM,…` with joint names (BVH, C3D angles), marker names
    /// (C3D markers) or column names (CSV), a trailing `*` matching a prefix; or, for no
    /// specification, the recording's default split (parts it leaves empty are left out),
    /// with notes for the user (parts left out, items in no part).
    ///
    /// # Errors
    /// [`SelectError`], naming the part and the item.
    pub fn select_parts(&self, specs: &[String]) -> Result<(Parts, Vec<String>), SelectError> {
        let mut notes = Vec::new();
        let what = self.kind.item();
        let mut split = Parts {
            names: Vec::new(),
            columns: Vec::new(),
        };
        if specs.is_empty() {
            let default = self.default_split.as_ref().ok_or(SelectError::NoDefault)?;
            // The default splits place every item of the recording they came from.
            let parts = default
                .assign(&self.names)
                .map_err(|e| SelectError::Default {
                    reason: e.to_string(),
                })?;
            for (name, cols) in parts.names.into_iter().zip(parts.columns) {
                if cols.is_empty() {
                    notes.push(format!(
                        "default split: no {what} of the recording belongs to part `{name}`; left out"
                    ));
                } else {
                    split.names.push(name);
                    split.columns.push(cols);
                }
            }
            return Ok((split, notes));
        }
        let by_joint = self.kind != RecordingKind::Csv;
        let key = |c: &str| {
            if by_joint {
                joint_of_column(c).to_string()
            } else {
                c.to_string()
            }
        };
        let mut available: Vec<String> = Vec::new();
        for c in &self.names {
            let k = key(c);
            if !available.contains(&k) {
                available.push(k);
            }
        }
        let mut owner: Vec<Option<usize>> = vec![None; self.names.len()];
        for spec in specs {
            let syntax = || SelectError::Syntax {
                spec: spec.clone(),
                item: what.to_uppercase(),
            };
            let (name, items) = spec.split_once('=').ok_or_else(syntax)?;
            let name = name.trim();
            if name.is_empty() {
                return Err(syntax());
            }
            if split.names.iter().any(|n| n == name) {
                return Err(SelectError::Duplicate { name: name.into() });
            }
            let p = split.names.len();
            let mut cols = Vec::new();
            for item in items.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                let (prefix, is_prefix) = match item.strip_suffix('*') {
                    Some(p) => (p, true),
                    None => (item, false),
                };
                let matched: Vec<usize> = (0..self.names.len())
                    .filter(|&c| {
                        let k = key(&self.names[c]);
                        if is_prefix {
                            k.starts_with(prefix)
                        } else {
                            k == item
                        }
                    })
                    .collect();
                if matched.is_empty() {
                    let shown: Vec<&str> = available.iter().take(40).map(String::as_str).collect();
                    let more = if available.len() > 40 { ", …" } else { "" };
                    return Err(SelectError::Unknown {
                        part: name.into(),
                        what,
                        item: item.into(),
                        file: self
                            .files
                            .first()
                            .map_or(String::new(), |f| f.display().to_string()),
                        available: format!("{}{more}", shown.join(", ")),
                    });
                }
                for c in matched {
                    match owner[c] {
                        Some(q) if q == p => {}
                        Some(q) => {
                            return Err(SelectError::Overlap {
                                what,
                                item: key(&self.names[c]),
                                first: split.names[q].clone(),
                                second: name.into(),
                            });
                        }
                        None => {
                            owner[c] = Some(p);
                            cols.push(c);
                        }
                    }
                }
            }
            if cols.is_empty() {
                return Err(SelectError::Empty {
                    part: name.into(),
                    what,
                });
            }
            cols.sort_unstable();
            split.names.push(name.to_string());
            split.columns.push(cols);
        }
        let mut unused: Vec<String> = Vec::new();
        for (c, o) in owner.iter().enumerate() {
            let k = key(&self.names[c]);
            if o.is_none() && !unused.contains(&k) {
                unused.push(k);
            }
        }
        if !unused.is_empty() {
            notes.push(format!(
                "{} {what}s in no part (generated motion keeps their training mean): {}",
                unused.len(),
                unused.join(", ")
            ));
        }
        Ok((split, notes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::{ReadOptions, read_recordings};

    /// A CSV recording of columns a1, a2, b1, b2, c written to the temporary file `name`.
    fn csv(name: &str) -> Recording {
        let dir = std::env::temp_dir().join(format!("io-mocap-select-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        let mut text = String::from("a1,a2,b1,b2,c\n");
        for t in 0..6 {
            text.push_str(&format!("{t},{},{},{},{}\n", t * 2, t * 3, t * 4, t * 5));
        }
        std::fs::write(&path, text).unwrap();
        read_recordings(&[path], &ReadOptions::default()).unwrap()
    }

    fn specs(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parts_by_name_and_prefix_with_the_unused_items_noted() {
        let rec = csv("names.csv");
        let (parts, notes) = rec.select_parts(&specs(&["b=b*", "a=a2, a1"])).unwrap();
        assert_eq!(parts.names, ["b", "a"]);
        assert_eq!(parts.columns, [vec![2, 3], vec![0, 1]]);
        assert_eq!(notes.len(), 1);
        assert!(
            notes[0].contains("1 columns in no part") && notes[0].ends_with(": c"),
            "{notes:?}"
        );
    }

    #[test]
    fn bad_specifications_are_typed_errors_naming_part_and_item() {
        let rec = csv("errors.csv");
        let e = |s: &[&str]| rec.select_parts(&specs(s)).unwrap_err();
        assert_eq!(rec.select_parts(&[]).unwrap_err(), SelectError::NoDefault);
        assert!(matches!(e(&["a1,a2"]), SelectError::Syntax { .. }));
        assert!(matches!(e(&["=a1"]), SelectError::Syntax { .. }));
        assert_eq!(
            e(&["a=a1", "a=a2"]),
            SelectError::Duplicate { name: "a".into() }
        );
        match e(&["a=a1,elbow"]) {
            SelectError::Unknown {
                part,
                item,
                what,
                available,
                ..
            } => {
                assert_eq!(
                    (part.as_str(), item.as_str(), what),
                    ("a", "elbow", "column")
                );
                assert!(available.contains("b2"), "{available}");
            }
            other => panic!("{other}"),
        }
        assert_eq!(
            e(&["a=a*", "b=a1"]),
            SelectError::Overlap {
                what: "column",
                item: "a1".into(),
                first: "a".into(),
                second: "b".into()
            }
        );
        assert!(matches!(e(&["a= , "]), SelectError::Empty { .. }));
    }
}
