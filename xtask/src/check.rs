//! `cargo xtask check`: the CI's fmt, clippy and test commands, in order, stopping at the first failure.

use std::process::Command;

/// The commands `check` runs, in order (program, arguments).
pub const STEPS: [(&str, &[&str]); 4] = [
    ("cargo", &["fmt", "--all", "--", "--check"]),
    (
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    ),
    (
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--all-features",
            "--",
            "-D",
            "warnings",
        ],
    ),
    ("cargo", &["test", "--workspace", "--all-features"]),
];

/// Runs [`STEPS`] from the workspace root; returns the first failing step's description.
pub fn run() -> Result<(), String> {
    let root = crate::workspace_root();
    for (program, args) in STEPS {
        let line = format!("{program} {}", args.join(" "));
        eprintln!("== {line}");
        let status = Command::new(program)
            .args(args)
            .current_dir(&root)
            .status()
            .map_err(|e| format!("could not start `{line}`: {e}"))?;
        if !status.success() {
            return Err(format!("`{line}` failed ({status})"));
        }
    }
    eprintln!("== all checks passed");
    Ok(())
}
