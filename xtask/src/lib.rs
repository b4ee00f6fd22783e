//! Project tasks behind `cargo xtask`: checks, and the reproduction of the paper's figures and
//! experiments (see `main.rs` for the commands).

#![warn(missing_docs)]

pub mod check;
pub mod coupling;
pub mod csv;
pub mod oscillators;
pub mod page;
pub mod paper;
pub mod plot;
pub mod pool;
pub mod report;
pub mod timer;
pub mod toy;

use std::path::PathBuf;

/// The workspace root (the parent of this crate's manifest directory).
pub fn workspace_root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map(PathBuf::from).unwrap_or(here)
}
