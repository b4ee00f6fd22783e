//! `cargo xtask paper [toy|walking|treadmill|sync|page|evaluation|long|coupling|stability|modular|all] [--out DIR]`: reproduces the
//! paper's experiments from the data shipped in `data/` into one folder (default
//! `target/paper/`), with a progress line per stage, a `report.md` and a summary of where the
//! time went.
//!
//! Stages:
//! - `toy`: Fig. 3, both rows ([`toy`]);
//! - `walking`: the two-part CGPDM of CMU subject-35 walking and its six generated motions
//!   a)–f) as BVH ([`walking`]);
//! - `treadmill`: the same pipeline on the treadmill C3D's Plug-in Gait angles ([`treadmill`]);
//! - `sync`: the phase difference between upper and lower body in b), c), f) ([`walking`]);
//! - `page`: the HTML page that plays a)–f) side by side ([`walking`]);
//! - `evaluation`: cross-validated held-out errors and motion quality of the walking and
//!   treadmill models next to the baselines, and against the number of fit iterations
//!   ([`evaluation`]);
//! - `long`: the walking and treadmill data at their own frame rates (not down-sampled),
//!   dense against sparse terms: fit time, objective, cross-validated evaluation ([`long`]);
//! - `coupling`: the coupling-validity suite, synthetic systems with known couplings
//!   ([`coupling`]);
//! - `stability`: attractors of oscillator models with a known answer, and lock time against
//!   coupling scale and panels a)–f) of the walking and treadmill models ([`stability`]);
//! - `modular`: the training modes on CMU 35, and primitives of two recordings composed on a
//!   short clip of a third ([`modular`]).
//!
//! `sync` and `page` need the walking model: asking for either runs `walking` too.

pub mod coupling;
pub mod evaluation;
pub mod long;
pub mod mocap;
pub mod modular;
pub mod stability;
pub mod toy;
pub mod treadmill;
pub mod walking;

use std::path::{Path, PathBuf};

use crate::report::Report;
use crate::timer::Stages;

/// The fixed seed of every random choice (toy noise).
pub const SEED: u64 = 1;

/// One stage of `cargo xtask paper`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Fig. 3.
    Toy,
    /// The walking model and its six motions.
    Walking,
    /// The treadmill C3D model.
    Treadmill,
    /// Synchronisation of b), c), f).
    Sync,
    /// The HTML page.
    Page,
    /// Cross-validation of the walking and treadmill models.
    Evaluation,
    /// Full-rate recordings, dense against sparse.
    Long,
    /// The coupling-validity suite.
    Coupling,
    /// Attractors and synchronisation of the learned and modulated dynamics.
    Stability,
    /// Training modes and primitives composed across recordings.
    Modular,
}

impl Stage {
    /// Every stage, in the order they run.
    pub const ALL: [Stage; 10] = [
        Stage::Toy,
        Stage::Walking,
        Stage::Treadmill,
        Stage::Sync,
        Stage::Page,
        Stage::Evaluation,
        Stage::Long,
        Stage::Coupling,
        Stage::Stability,
        Stage::Modular,
    ];

    fn parse(s: &str) -> Option<Vec<Stage>> {
        Some(match s {
            "toy" => vec![Stage::Toy],
            "walking" => vec![Stage::Walking],
            "treadmill" => vec![Stage::Treadmill],
            "sync" => vec![Stage::Sync],
            "page" => vec![Stage::Page],
            "evaluation" => vec![Stage::Evaluation],
            "long" => vec![Stage::Long],
            "coupling" => vec![Stage::Coupling],
            "stability" => vec![Stage::Stability],
            "modular" => vec![Stage::Modular],
            "all" => Stage::ALL.to_vec(),
            _ => return None,
        })
    }
}

/// Parsed arguments of `cargo xtask paper`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Args {
    /// The stages to run (sorted, without repeats; `sync`/`page` add `walking`).
    pub stages: Vec<Stage>,
    /// Output folder.
    pub out: PathBuf,
}

/// Parses the arguments after `paper`.
pub fn parse_args(args: &[String]) -> Result<Args, String> {
    let mut stages = Vec::new();
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--out" {
            let dir = it.next().ok_or("`--out` needs a folder")?;
            out = Some(PathBuf::from(dir));
        } else if let Some(dir) = a.strip_prefix("--out=") {
            out = Some(PathBuf::from(dir));
        } else if let Some(s) = Stage::parse(a) {
            stages.extend(s);
        } else {
            return Err(format!(
                "unknown stage `{a}` (stages: toy walking treadmill sync page evaluation long coupling stability modular all)"
            ));
        }
    }
    if stages.is_empty() {
        stages = Stage::ALL.to_vec();
    }
    if stages
        .iter()
        .any(|s| matches!(s, Stage::Sync | Stage::Page))
    {
        stages.push(Stage::Walking);
    }
    stages.sort();
    stages.dedup();
    let out = out.unwrap_or_else(|| crate::workspace_root().join("target").join("paper"));
    Ok(Args { stages, out })
}

/// Path of a data file shipped in the tree (`data/<name>`).
pub fn data_file(name: &str) -> PathBuf {
    crate::workspace_root().join("data").join(name)
}

/// Creates `dir` (and parents).
pub fn ensure_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))
}

/// Runs `cargo xtask paper` with the arguments after `paper`.
pub fn run(args: &[String]) -> Result<(), String> {
    let args = parse_args(args)?;
    ensure_dir(&args.out)?;
    let out = &args.out;
    let mut timer = Stages::new(args.stages.len());
    let mut report = Report::new();
    report.heading(1, "Reproduction of Velychko et al. (ICANN 2014)");
    report.paragraph(&format!(
        "Generated by `cargo xtask paper {}` (release build) from the data in `data/`; \
         all seeds fixed (seed {SEED}). Every figure is written as PNG and SVG, every number \
         also as CSV, in this folder.",
        args.stages
            .iter()
            .map(|s| format!("{s:?}").to_lowercase())
            .collect::<Vec<_>>()
            .join(" ")
    ));
    let mut walking_result = None;
    for &stage in &args.stages {
        match stage {
            Stage::Toy => {
                let r = timer.run("toy (Fig. 3)", |t| toy::run(out, t))?;
                report.append(&r);
            }
            Stage::Walking => {
                let w = timer.run("walking (CMU 35, BVH)", |t| walking::run(out, t))?;
                report.append(&w.report);
                walking_result = Some(w);
            }
            Stage::Treadmill => {
                let r = timer.run("treadmill (C3D)", |t| treadmill::run(out, t))?;
                report.append(&r);
            }
            Stage::Sync => {
                let w = walking_result
                    .as_ref()
                    .ok_or("internal: sync without walking")?;
                let r = timer.run("sync (phase of b, c, f)", |t| walking::sync(w, out, t))?;
                report.append(&r);
            }
            Stage::Page => {
                let w = walking_result
                    .as_ref()
                    .ok_or("internal: page without walking")?;
                let r = timer.run("page (HTML player)", |t| walking::page(w, out, t))?;
                report.append(&r);
            }
            Stage::Evaluation => {
                let r = timer.run("evaluation (cross-validation)", |t| evaluation::run(out, t))?;
                report.append(&r);
            }
            Stage::Long => {
                let r = timer.run("long recordings (dense and sparse)", |t| long::run(out, t))?;
                report.append(&r);
            }
            Stage::Coupling => {
                let r = timer.run("coupling-validity suite", |t| coupling::run(out, t))?;
                report.append(&r);
            }
            Stage::Stability => {
                let r = timer.run("stability and synchronisation", |t| stability::run(out, t))?;
                report.append(&r);
            }
            Stage::Modular => {
                let r = timer.run("modular primitives", |t| modular::run(out, t))?;
                report.append(&r);
            }
        }
    }
    let summary = timer.summary();
    report.heading(2, "Where the time went");
    report.paragraph(&format!(
        "Wall-clock seconds on the machine that ran the command:\n\n```text\n{summary}```"
    ));
    let report_path = out.join("report.md");
    report.write(&report_path)?;
    eprintln!("{summary}");
    eprintln!("xtask paper: everything is in {}", out.display());
    eprintln!("xtask paper: report: {}", report_path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn stages_default_to_all_and_sync_pulls_in_walking() {
        assert_eq!(parse_args(&[]).unwrap().stages, Stage::ALL.to_vec());
        let a = parse_args(&strings(&["sync", "toy", "--out", "/tmp/x"])).unwrap();
        assert_eq!(a.stages, vec![Stage::Toy, Stage::Walking, Stage::Sync]);
        assert_eq!(a.out, PathBuf::from("/tmp/x"));
        assert_eq!(
            parse_args(&strings(&["evaluation"])).unwrap().stages,
            vec![Stage::Evaluation]
        );
        assert_eq!(
            parse_args(&strings(&["long"])).unwrap().stages,
            vec![Stage::Long]
        );
        assert!(parse_args(&strings(&["fig9"])).is_err());
        assert!(parse_args(&strings(&["--out"])).is_err());
    }
}
