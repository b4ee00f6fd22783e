//! `cargo xtask <command>`: project tasks.
//!
//! - `cargo xtask check`: `cargo fmt --all -- --check`, `cargo clippy --workspace --all-targets
//!   -- -D warnings` (also with `--all-features`), `cargo test --workspace --all-features`,
//!   stopping at the first failure.
//! - `cargo xtask paper [toy|walking|treadmill|sync|page|evaluation|long|coupling|all] [--out DIR]`: regenerates the
//!   paper's figures and experiments (default folder `target/paper/`).

use std::process::ExitCode;

use xtask::{check, paper};

const USAGE: &str = "usage: cargo xtask <command>
  check                               fmt --check, clippy -D warnings, tests (stops at first failure)
  paper [STAGE...] [--out DIR]        reproduce the paper into DIR (default target/paper/)
        stages: toy walking treadmill sync page evaluation long coupling stability modular all (default: all)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("check") if args.len() == 1 => check::run(),
        Some("paper") => paper::run(&args[1..]),
        Some("help" | "--help" | "-h") | None => {
            println!("{USAGE}");
            Ok(())
        }
        Some(other) => Err(format!("unknown command `{other}`\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("xtask: {message}");
            ExitCode::FAILURE
        }
    }
}
