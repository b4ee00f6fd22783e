//! Sets `cfg(workspace_data)` when the workspace's real recordings (`../data`) are present.
//!
//! The command-line tests on BVH and C3D files read those recordings. The crate as published on
//! crates.io does not ship them, so there those tests are compiled out (with a build warning
//! saying so) and the tests on CSV files they write themselves run alone.

use std::path::Path;

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let marker = Path::new(&dir).join("../data/README.md");
    println!("cargo::rustc-check-cfg=cfg(workspace_data)");
    if marker.is_file() {
        // Rerun if the recordings go away. Only while the file exists: Cargo treats a missing
        // `rerun-if-changed` path as changed on every build, which would rebuild the crate
        // each time for everyone who depends on it from crates.io.
        println!("cargo::rerun-if-changed={}", marker.display());
        println!("cargo::rustc-cfg=workspace_data");
    } else {
        println!("cargo::rerun-if-changed=build.rs");
        println!(
            "cargo::warning=cgpdm-cli: the workspace recordings (../data/README.md) are not here, \
             so the tests that read them are skipped; the tests on CSV files they write \
             themselves still run"
        );
    }
}
