//! Both optimisers on Rosenbrock functions in 20 dimensions from the standard start
//! (−1.2, 1, ...); prints the evaluations each uses.
//!
//! - `extended`: Σ_k 100 (x_{2k+1} − x_{2k}²)² + (1 − x_{2k})², ten independent 2-D problems
//!   (from the standard start all ten pairs move alike, so this is the 2-D path in 20-D);
//! - `chained`: Σ_i 100 (x_{i+1} − x_i²)² + (1 − x_i)², i = 0..18, where every coordinate is
//!   coupled to its neighbours.

use criterion::{Criterion, criterion_group, criterion_main};
use optim::{MinimizeOptions, Optimizer, ScgOptions};
use std::hint::black_box;

fn rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
    let mut f = 0.0;
    for k in 0..x.len() / 2 {
        let (i, j) = (2 * k, 2 * k + 1);
        let (a, b) = (1.0 - x[i], x[j] - x[i] * x[i]);
        g[i] = -2.0 * a - 400.0 * x[i] * b;
        g[j] = 200.0 * b;
        f += a * a + 100.0 * b * b;
    }
    f
}

fn chained(x: &[f64], g: &mut [f64]) -> f64 {
    g.iter_mut().for_each(|v| *v = 0.0);
    let mut f = 0.0;
    for i in 0..x.len() - 1 {
        let (a, b) = (1.0 - x[i], x[i + 1] - x[i] * x[i]);
        g[i] += -2.0 * a - 400.0 * x[i] * b;
        g[i + 1] += 200.0 * b;
        f += a * a + 100.0 * b * b;
    }
    f
}

fn bench(c: &mut Criterion) {
    let x0: Vec<f64> = (0..20)
        .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
        .collect();
    let optimisers = [
        (
            "minimize",
            Optimizer::Minimize(MinimizeOptions::from_length(1000)),
        ),
        ("scg", Optimizer::Scg(ScgOptions::default())),
    ];
    type Problem = fn(&[f64], &mut [f64]) -> f64;
    let problems: [(&str, Problem); 2] = [("extended", rosenbrock), ("chained", chained)];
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
