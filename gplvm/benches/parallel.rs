//! Does faer's rayon parallelism inside the dense Gaussian term pay? The dense term's
//! evaluation (`GaussianTerm::evaluate_lower`: Cholesky factorisation of K, K⁻¹ from it,
//! K⁻¹ Y, dL/dK) for N = 250 .. 4000, D = 30, sequential (`Par::Seq`, the default) and on
//! two threads (`Par::rayon(2)`), on the same K: the crossover is where two threads start
//! to win.
//!
//! ```text
//! cargo bench -p gplvm --features parallel --bench parallel -- --warm-up-time 1 --measurement-time 3
//! ```
//!
//! On the 2-core VM of the README, shared with other work at the time, two threads gained
//! nothing at any N (the second core was busy: a sequential N = 4000 Cholesky got 0.6 CPU
//! seconds per 0.92 s of wall time), so the models stay sequential inside each term and use
//! the second core for their second term instead ([`gplvm::Threads`]).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::{Mat, Par};
use gp_kernels::{AnyKernel, Kernel};
use gplvm::GaussianTerm;

const D: usize = 30;
const SIZES: [usize; 5] = [250, 500, 1_000, 2_000, 4_000];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("dense term parallelism");
    group.sample_size(10);
    for n in SIZES {
        let x = Mat::from_fn(n, 3, |i, j| ((i as f64 * 0.01 + j as f64) * 1.7).sin());
        let y = Mat::from_fn(n, D, |i, j| ((i * 7 + j) as f64 * 0.01).cos());
        let kernel = AnyKernel::rbf(1.0, 1.0) + AnyKernel::white(0.01);
        let k = kernel.gram(x.as_ref()).unwrap();
        let mut dl_dk = Mat::zeros(n, n);
        for (name, par) in [("Par::Seq", Par::Seq), ("Par::rayon(2)", Par::rayon(2))] {
            let mut term = GaussianTerm::new(n, D);
            term.set_parallelism(par);
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    term.evaluate_lower(
                        black_box(k.as_ref()),
                        y.as_ref(),
                        None,
                        dl_dk.as_mut(),
                        None,
                    )
                    .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
