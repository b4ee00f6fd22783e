//! Scaling of the CGPDM objective plus gradient in the number of frames N: the sparse model
//! (every part's observation and dynamics term with M = 64 or 128 inducing inputs) at N = 250,
//! 500, 1k, 2k, 4k, 16k, 64k, and the dense model beside it up to 4k, so that the dense/sparse
//! crossover can be read off. Two parts of D = 30 smooth channels each, q = 3, order 2, the
//! default kernels (dynamics fixed), one sequence; the gradient with respect to every free
//! parameter (latents, inducing inputs, observation kernels, couplings); the available
//! threads, as a fit uses them. The sparse time should grow linearly in N (target:
//! 64k/16k ≤ 4.5).
//!
//! ```text
//! cargo bench -p cgpdm --bench sparse -- --warm-up-time 1 --measurement-time 3
//! cargo bench -p cgpdm --bench sparse -- --warm-up-time 1 --measurement-time 3 'sparse M=128/64000'
//! ```

use std::hint::black_box;

use cgpdm::{Cgpdm, CgpdmConfig, Learn, ModelSparsity, PartSpec};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
#[path = "common/long_data.rs"]
mod long_data;
use long_data::{D, data};

const Q: usize = 3;
const SIZES: [usize; 7] = [250, 500, 1_000, 2_000, 4_000, 16_000, 64_000];
const DENSE_UP_TO: usize = 4_000;

/// The two-part model of [`data`] with the given terms.
pub fn model(n: usize, sparsity: ModelSparsity) -> Cgpdm {
    let parts = (0..2)
        .map(|m| PartSpec::new(format!("p{m}"), (m * D..(m + 1) * D).collect(), Q))
        .collect();
    let config = CgpdmConfig::new(parts).with_sparsity(sparsity);
    Cgpdm::with_sequences(data(n).as_ref(), &[n], config).expect("model")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("cgpdm scaling");
    group.sample_size(10);
    for n in SIZES {
        let mut kinds = vec![
            ("sparse M=64", ModelSparsity::inducing(64)),
            ("sparse M=128", ModelSparsity::inducing(128)),
        ];
        if n <= DENSE_UP_TO {
            kinds.push(("dense", ModelSparsity::DENSE));
        }
        for (name, sparsity) in kinds {
            // Built on the first call, so a benchmark filtered out costs no set-up (PCA and
            // k-means of 64k frames).
            let mut built = None;
            group.bench_function(BenchmarkId::new(name, n), |b| {
                let (m, x, g) = built.get_or_insert_with(|| {
                    let m = model(n, sparsity);
                    let x = m.objective_fn(Learn::All).unwrap().initial();
                    let g = vec![0.0; x.len()];
                    (m, x, g)
                });
                let mut f = m.objective_fn(Learn::All).unwrap();
                b.iter(|| f.evaluate(black_box(x), g).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
