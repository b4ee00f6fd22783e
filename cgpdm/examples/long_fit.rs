//! A whole fit of a long recording with a sparse CGPDM, timed: two parts of D = 30 smooth
//! channels each (the data of the `sparse` benchmark), q = 3, order 2, every term with M
//! inducing inputs, a fixed number of SCG iterations (no convergence rule), on the available
//! threads. Prints the time of the set-up (PCA, k-means) and of the fit, the time per
//! objective evaluation, the objective before and after, and the peak resident memory.
//!
//! ```text
//! cargo run --release -p cgpdm --example long_fit -- 100000 128 500
//! cargo run --release -p cgpdm --example long_fit -- 1000000 128 500
//! ```
//! (arguments: frames, inducing inputs per term, iterations; defaults 100000, 128, 500).

use std::time::Instant;

use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, ModelSparsity, PartSpec};
use gp_optim::{Control, Progress};
#[path = "../benches/common/long_data.rs"]
mod long_data;
use long_data::{D, data};

const Q: usize = 3;

/// Peak resident memory of this process (VmHWM), in MiB, where /proc has it.
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let n = args.first().copied().unwrap_or(100_000);
    let m = args.get(1).copied().unwrap_or(128);
    let iterations = args.get(2).copied().unwrap_or(500);
    let started = Instant::now();
    let y = data(n);
    let parts = (0..2)
        .map(|p| PartSpec::new(format!("p{p}"), (p * D..(p + 1) * D).collect(), Q))
        .collect();
    let config = CgpdmConfig::new(parts).with_sparsity(ModelSparsity::inducing(m));
    let mut model = Cgpdm::with_sequences(y.as_ref(), &[n], config)?;
    drop(y);
    let setup = started.elapsed().as_secs_f64();
    println!("{n} frames, 2 parts of D = {D}, q = {Q}, M = {m} per term: set-up {setup:.1} s");
    let fit_start = Instant::now();
    let mut last = Instant::now();
    let mut observer = |p: &Progress<'_>| {
        if last.elapsed().as_secs_f64() > 30.0 {
            last = Instant::now();
            eprintln!(
                "  iteration {} objective {:.1} ({:.0} s)",
                p.iteration,
                p.value,
                fit_start.elapsed().as_secs_f64()
            );
        }
        Control::Continue
    };
    let report = model.fit_observed(&FitOptions::scg_fixed(iterations), &mut observer)?;
    let fit = fit_start.elapsed().as_secs_f64();
    println!(
        "fit: {} iterations, {} evaluations in {fit:.1} s ({:.3} s per evaluation); objective {:.1} -> {:.1}",
        report.optim.iterations,
        report.optim.evaluations,
        fit / report.optim.evaluations.max(1) as f64,
        report.initial_value,
        report.final_value
    );
    if let Some(mib) = peak_rss_mib() {
        println!("peak resident memory {mib:.0} MiB");
    }
    Ok(())
}
