//! Both optimisers on Rosenbrock functions in 20 dimensions from the standard start
//! (−1.2, 1, ...); prints the evaluations each uses.
//!
//! - `extended`: Σ_k 100 (x_{2k+1} − x_{2k}²)² + (1 − x_{2k})², ten independent 2-D problems
//!   (from the standard start all ten pairs move alike, so this is the 2-D path in 20-D);
//! - `chained`: Σ_i 100 (x_{i+1} − x_i²)² + (1 − x_i)², i = 0..18, where every coordinate is
//!   coupled to its neighbours.

// The test problems, shared with the integration tests.
#[path = "../tests/common/mod.rs"]
mod common;

use common::{chained_rosenbrock, rosenbrock, rosenbrock_start};
use criterion::{Criterion, criterion_group, criterion_main};
use gp_optim::{MinimizeOptions, Optimizer, ScgOptions};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let x0 = rosenbrock_start(20);
    let optimisers = [
        (
            "minimize",
            Optimizer::Minimize(MinimizeOptions::from_length(1000)),
        ),
        ("scg", Optimizer::Scg(ScgOptions::default())),
    ];
    type Problem = fn(&[f64], &mut [f64]) -> f64;
    let problems: [(&str, Problem); 2] =
        [("extended", rosenbrock), ("chained", chained_rosenbrock)];
    let mut group = c.benchmark_group("rosenbrock20");
    group.sample_size(20);
    for (problem, f) in problems {
        for (name, opt) in &optimisers {
            let mut f = f;
            let r = opt.run(&mut f, &x0, &mut ()).expect("valid start");
            let dist = r.x.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
            eprintln!(
                "{problem}/{name}: {} evaluations, {} iterations, f = {:e}, max |x - 1| = {:e}, stop {:?}",
                r.evaluations, r.iterations, r.value, dist, r.stop
            );
            group.bench_function(format!("{problem}/{name}"), |b| {
                b.iter(|| {
                    opt.run(&mut f, black_box(&x0), &mut ())
                        .expect("valid start")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
