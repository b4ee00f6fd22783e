//! `cargo xtask paper coupling`: the coupling-validity suite ([`crate::coupling`]) with the
//! library's default model and fit: every system over seeds 1-5, observation noise 0.005, 0.02
//! and 0.1 at 300 frames and lengths 50 and 1,000 at noise 0.02 (the paper's toys at their own
//! 50 steps and noise 0.1). Writes `coupling_suite.csv` (one row per case), the
//! `coupling_suite` figure (the learned relative couplings of every case against the category
//! thresholds) and a report section with the pass counts per system and setting.

use std::path::Path;

use cgpdm::{CgpdmConfig, FitOptions};

use crate::coupling::{
    Case, CaseResult, Category, DIRECTED_MIN, STRONG_MIN, System, WEAK_MAX, run_case,
};
use crate::csv::Table;
use crate::plot::{Figure, LinePlot, PALETTE, Panel, Series, format_number};
use crate::report::Report;
use crate::timer::Stages;

/// Seeds of every setting.
pub const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];
/// Observation noise levels of the noise sweep (at [`SWEEP_FRAMES`] frames).
pub const NOISES: [f64; 3] = [0.005, 0.02, 0.1];
/// Frames of the noise sweep.
pub const SWEEP_FRAMES: usize = 300;
/// Lengths of the length sweep (at noise 0.02).
pub const LENGTHS: [usize; 2] = [50, 1000];

/// Every case of the stage, in table order.
pub fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for system in System::ALL {
        let mut settings: Vec<(usize, f64)> = Vec::new();
        if system.fixed_size() {
            settings.push((0, 0.0));
        } else {
            settings.extend(NOISES.iter().map(|&n| (SWEEP_FRAMES, n)));
            settings.extend(LENGTHS.iter().map(|&l| (l, 0.02)));
        }
        for (frames, noise) in settings {
            for &seed in &SEEDS {
                out.push(Case {
                    system,
                    frames,
                    noise,
                    seed,
                });
            }
        }
    }
    out
}

/// Fits every case with the default model and fit (two at a time, one per core).
///
/// # Errors
/// The first case whose fit failed.
pub fn run_all(cases: &[Case]) -> Result<Vec<CaseResult>, String> {
    crate::pool::map_parallel(cases, |case| {
        run_case(case, CgpdmConfig::new, &FitOptions::default()).map_err(|e| e.to_string())
    })
    .into_iter()
    .collect()
}

fn bound(v: Option<f64>) -> String {
    v.map_or("".into(), |v| format!("{v:.4e}"))
}

fn setting_label(case: &Case) -> String {
    if case.system.fixed_size() {
        "50 steps, noise 0.1".into()
    } else {
        format!("N={}, noise {}", case.frames, case.noise)
    }
}

/// Runs the stage into `out`.
///
/// # Errors
/// A failed fit or an unwritable file.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let cases = cases();
    let results = timer.step("fit every case of the suite", || run_all(&cases))?;
    let mut csv = Table::new(&[
        "system",
        "frames",
        "noise",
        "seed",
        "pair",
        "expected",
        "observed",
        "pass",
        "m_to_r",
        "m_to_r_low95",
        "m_to_r_high95",
        "r_to_m",
        "r_to_m_low95",
        "r_to_m_high95",
        "within_intervals",
        "iterations",
        "converged",
        "fit_s",
    ]);
    for r in &results {
        for (e, ok, obs) in &r.checks {
            csv.row(&[
                r.case.system.name().to_string(),
                r.case.frames.to_string(),
                r.case.noise.to_string(),
                r.case.seed.to_string(),
                format!("{}-{}", e.m, e.r),
                e.category.name().to_string(),
                obs.clone(),
                ok.to_string(),
                format!("{:.4e}", r.relative[e.m][e.r]),
                bound(r.interval(e.m, e.r).map(|i| i.lower)),
                bound(r.interval(e.m, e.r).map(|i| i.upper)),
                format!("{:.4e}", r.relative[e.r][e.m]),
                bound(r.interval(e.r, e.m).map(|i| i.lower)),
                bound(r.interval(e.r, e.m).map(|i| i.upper)),
                r.consistent_within_intervals().to_string(),
                r.iterations.to_string(),
                r.converged.to_string(),
                format!("{:.2}", r.fit_seconds),
            ]);
        }
    }
    csv.write(&out.join("coupling_suite.csv"))?;

    // One panel per system: log10 of both relative couplings of its first expected pair (for
    // the toys, every pair) over the cases, with the category thresholds.
    let mut panels = Vec::new();
    for system in System::ALL {
        let of: Vec<&CaseResult> = results.iter().filter(|r| r.case.system == system).collect();
        let mut series = Vec::new();
        for (k, e) in system.expected().iter().enumerate() {
            let x: Vec<f64> = (0..of.len()).map(|i| i as f64).collect();
            let lg = |v: f64| v.max(1e-8).log10();
            let a: Vec<f64> = of.iter().map(|r| lg(r.relative[e.m][e.r])).collect();
            let b: Vec<f64> = of.iter().map(|r| lg(r.relative[e.r][e.m])).collect();
            series.push(Series::xy(
                format!("{}→{} ({})", e.m, e.r, e.category.name()),
                x.clone(),
                a,
                PALETTE[(2 * k) % PALETTE.len()],
            ));
            series.push(Series::xy(
                format!("{}→{}", e.r, e.m),
                x,
                b,
                PALETTE[(2 * k + 1) % PALETTE.len()],
            ));
        }
        panels.push(Panel::Lines(LinePlot {
            title: format!("{system}"),
            x_label: "case (settings × seeds)".into(),
            y_label: "log10 relative coupling".into(),
            series,
            vlines: Vec::new(),
            hlines: vec![WEAK_MAX.log10(), DIRECTED_MIN.log10(), STRONG_MIN.log10()],
        }));
    }
    let fig = Figure {
        title: "Coupling-validity suite: learned relative couplings (lines: 0.05, 0.1, 0.3)".into(),
        columns: 2,
        panels,
        panel_size: (560, 300),
    };
    fig.save(&out.join("coupling_suite"))?;

    let mut report = Report::new();
    report.heading(2, "Coupling-validity suite");
    report.paragraph(&format!(
        "Synthetic systems with a known answer (see `xtask/src/coupling.rs`), fitted with the \
         library's defaults (`CgpdmConfig::new`, `FitOptions::default()`), seeds {SEEDS:?}. \
         Categories of a pair: weak = both relative couplings ≤ {WEAK_MAX}; strong = the larger \
         ≥ {STRONG_MIN}; directed = leader → follower ≥ {DIRECTED_MIN} and ≥ 3× the reverse."
    ));
    let mut rows = Vec::new();
    let (mut pass_all, mut total_all) = (0, 0);
    let fit_total: f64 = results.iter().map(|r| r.fit_seconds).sum();
    for system in System::ALL {
        let of: Vec<&CaseResult> = results.iter().filter(|r| r.case.system == system).collect();
        let mut settings: Vec<String> = of.iter().map(|r| setting_label(&r.case)).collect();
        settings.dedup();
        for s in settings {
            let group: Vec<&&CaseResult> =
                of.iter().filter(|r| setting_label(&r.case) == s).collect();
            let pass = group.iter().filter(|r| r.passes()).count();
            let undecided = group
                .iter()
                .filter(|r| !r.passes() && r.consistent_within_intervals())
                .count();
            pass_all += pass;
            total_all += group.len();
            let e = system.expected()[system.expected().len() - 1];
            let vals: Vec<String> = group
                .iter()
                .map(|r| {
                    format!(
                        "{}/{}",
                        format_number(r.relative[e.m][e.r]),
                        format_number(r.relative[e.r][e.m])
                    )
                })
                .collect();
            let expected: Vec<String> = system
                .expected()
                .iter()
                .map(|e| match e.category {
                    Category::Directed => format!("{}→{}", e.m, e.r),
                    c => format!("{}-{} {}", e.m, e.r, c.name()),
                })
                .collect();
            rows.push(vec![
                system.name().to_string(),
                s,
                expected.join(", "),
                format!("{pass}/{}", group.len()),
                undecided.to_string(),
                vals.join(" "),
                format!(
                    "{}/{}",
                    group.iter().filter(|r| r.converged).count(),
                    group.len()
                ),
            ]);
        }
    }
    report.table(
        &[
            "system",
            "setting",
            "expected",
            "seeds passing",
            "failing, but expected category within the 95 % intervals",
            "last pair m→r / r→m per seed",
            "converged",
        ],
        &rows,
    );
    report.paragraph(&format!(
        "{pass_all} of {total_all} cases get their expected category. Intervals: 95 % \
         Laplace intervals of each relative coupling (`Cgpdm::coupling_intervals`). Fits took \
         {fit_total:.0} s in all (two at a time)."
    ));
    report.image("coupling suite", "coupling_suite.png");
    Ok(report)
}
