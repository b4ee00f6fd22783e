//! The toy experiment of Fig. 3: prints both learned relative coupling matrices and the
//! reproduction errors. Run with `cargo run --release -p cgpdm --example toy`.

use cgpdm::toy::{TOY_ITERATIONS, ToyRow, run_toy};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for row in [ToyRow::ALL_DIFFERENT, ToyRow::TWO_SAME] {
        let t0 = std::time::Instant::now();
        let res = run_toy(&row, 1, TOY_ITERATIONS, &mut ())?;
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
        let amp = |a: usize, b: usize, m: usize| {
            let mut mx: f64 = 0.0;
            for t in a..b {
                mx = mx.max(res.rollout[(t, 3 * m + 2)].abs());
            }
            mx
        };
        for m in 0..3 {
            println!(
                "  part {m}: peak |y| of the 3-amplitude wave, frames 0-49: {:.3}, 50-99: {:.3}",
                amp(0, 50, m),
                amp(50, 100, m)
            );
        }
    }
    Ok(())
}
