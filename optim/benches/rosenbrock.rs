//! Both optimisers on the extended Rosenbrock function in 20 dimensions from the standard
//! start (−1.2, 1, ...); prints the evaluations each uses.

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
    let mut group = c.benchmark_group("rosenbrock20");
    group.sample_size(20);
    for (name, opt) in optimisers {
        let r = opt.run(&mut rosenbrock, &x0, &mut ()).expect("valid start");
        eprintln!(
            "{name}: {} evaluations, {} iterations, f = {:e}, stop {:?}",
            r.evaluations, r.iterations, r.value, r.stop
        );
        group.bench_function(name, |b| {
            b.iter(|| {
                opt.run(&mut rosenbrock, black_box(&x0), &mut ())
                    .expect("valid start")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
