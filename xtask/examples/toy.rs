//! The toy experiment of Fig. 3: prints both learned relative coupling matrices and the
//! reproduction errors. Run with `cargo run --release -p xtask --example toy [-- SEED]`.

use xtask::toy::{TOY_ITERATIONS, ToyRow, run_toy};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Optional first argument: the noise seed (default 1, the seed of the tests).
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    println!("noise seed {seed}, {TOY_ITERATIONS} SCG iterations");
    for row in [ToyRow::ALL_DIFFERENT, ToyRow::TWO_SAME] {
        let t0 = std::time::Instant::now();
        let res = run_toy(&row, seed, TOY_ITERATIONS, &mut ())?;
        println!(
            "row {} (frequencies {:?} cycles per 50 steps): objective {:.3} -> {:.3} in {} iterations ({:?}), {:.1}s",
            row.name,
            row.frequencies,
            res.report.initial_value,
            res.report.final_value,
            res.report.optim.iterations,
            res.report.optim.stop,
            t0.elapsed().as_secs_f64()
        );
        println!("  relative coupling σ²_rr/σ²_mr (row m drives column r):");
        for r in res.relative_coupling() {
            println!(
                "    {}",
                r.iter()
                    .map(|v| format!("{v:8.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        println!("  coupling variances σ²_mr:");
        for r in res.model.learned_couplings().variance_matrix() {
            println!(
                "    {}",
                r.iter()
                    .map(|v| format!("{v:10.4e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        println!(
            "  reproduction RMSE per part (50 frames): {:?}",
            res.reproduction_rmse
        );
        println!(
            "  reproduction RMSE, all parts: {:.4}; continuation (frames 50-99) RMS / reproduction RMS per part: {:.3?}; continuation RMSE against the noise-free waves: {:.4}",
            res.reproduction_rmse_all, res.continuation_rms_ratio, res.continuation_rmse_clean
        );
    }
    Ok(())
}
