//! Scaling of the GPDM objective plus gradient in the number of frames N: the sparse model
//! (observation and dynamics terms with M = 64 or 128 inducing inputs each) at N = 250, 500,
//! 1k, 4k, 16k, 64k, and the dense model beside it up to 4k, so that the dense/sparse
//! crossover can be read off. Second-order GPDM, D = 30, q = 3, default kernels, unit weight, one
//! sequence of the synthetic closed curve; the available threads (the two terms side by
//! side), as a fit uses them. The sparse time should grow linearly in N (target:
//! 64k/16k ≤ 4.5).
//!
//! ```text
//! cargo bench -p gpdm --bench scaling -- --warm-up-time 1 --measurement-time 3
//! cargo bench -p gpdm --bench scaling -- --warm-up-time 1 --measurement-time 3 'sparse M=128/64000'
//! ```

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gpdm::synthetic::ClosedCurve;
use gpdm::{Gpdm, GpdmSettings, Sequences};
use gplvm::Sparsity;

const D: usize = 30;
const Q: usize = 3;
const SIZES: [usize; 6] = [250, 500, 1_000, 4_000, 16_000, 64_000];
const DENSE_UP_TO: usize = 4_000;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("gpdm scaling");
    group.sample_size(10);
    let curve = ClosedCurve::new(D, 50.0, 7);
    for n in SIZES {
        let y = curve.noisy(n, 0.05, 11);
        let mut kinds = vec![("sparse M=64", Sparsity::Inducing(64))];
        kinds.push(("sparse M=128", Sparsity::Inducing(128)));
        if n <= DENSE_UP_TO {
            kinds.push(("dense", Sparsity::Dense));
        }
        for (name, sparsity) in kinds {
            // The model is built on the first call, so a benchmark filtered out costs no
            // set-up (PCA and k-means of 64k frames).
            let mut state = None;
            group.bench_function(BenchmarkId::new(name, n), |b| {
                let (obj, p, g) = state.get_or_insert_with(|| {
                    let settings = GpdmSettings {
                        observation_sparsity: sparsity,
                        dynamics_sparsity: sparsity,
                        ..Default::default()
                    };
                    let model = Gpdm::new(y.as_ref(), Q, Sequences::single(n), settings).unwrap();
                    let p = model.free_params();
                    let g = vec![0.0; p.len()];
                    (model.objective_fn().unwrap(), p, g)
                });
                b.iter(|| obj.evaluate(black_box(p), g).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
