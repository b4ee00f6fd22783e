//! Gram matrix and the back-propagations through a Gram and a cross matrix
//! (dL/dθ and dL/dX together, one call each) of RBF + linear + white, the
//! default dynamics kernel, for N = 100, 400, 1600 inputs of dimension 6; and the
//! lower-triangle forms the models use (`gram_lower_into`, `backprop_gram_lower`
//! with a symmetric dL/dK).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::Mat;
use gp_kernels::{AnyKernel, Kernel};

const DIM: usize = 6;

fn kernel() -> AnyKernel {
    AnyKernel::rbf(1.0, 1.5) + AnyKernel::linear(0.2) + AnyKernel::white(1e-2)
}

fn inputs(n: usize) -> Mat<f64> {
    Mat::from_fn(n, DIM, |i, j| {
        ((i * DIM + j) as f64 * 0.618_033_988_7).fract() * 4.0 - 2.0
    })
}

fn bench_gram(c: &mut Criterion) {
    let k = kernel();
    let mut group = c.benchmark_group("rbf+linear+white");
    group.sample_size(10);
    for n in [100, 400, 1600] {
        let x = inputs(n);
        let mut out = Mat::zeros(n, n);
        group.bench_with_input(BenchmarkId::new("gram", n), &n, |bch, _| {
            bch.iter(|| k.gram_into(black_box(x.as_ref()), out.as_mut()).unwrap())
        });
        let g = Mat::from_fn(n, n, |i, j| ((i + 3 * j) as f64 * 0.1).sin());
        let mut dtheta = vec![0.0; k.n_params()];
        let mut dx = Mat::zeros(n, DIM);
        group.bench_with_input(BenchmarkId::new("backprop_gram", n), &n, |bch, _| {
            bch.iter(|| {
                k.backprop_gram(black_box(x.as_ref()), g.as_ref(), &mut dtheta, dx.as_mut())
                    .unwrap()
            })
        });
        let mut low = Mat::zeros(n, n);
        group.bench_with_input(BenchmarkId::new("gram_lower", n), &n, |bch, _| {
            bch.iter(|| {
                k.gram_lower_into(black_box(x.as_ref()), low.as_mut())
                    .unwrap()
            })
        });
        let gs = Mat::from_fn(n, n, |i, j| g[(i.max(j), i.min(j))]);
        group.bench_with_input(BenchmarkId::new("backprop_gram_lower", n), &n, |bch, _| {
            bch.iter(|| {
                k.backprop_gram_lower(black_box(x.as_ref()), gs.as_ref(), &mut dtheta, dx.as_mut())
                    .unwrap()
            })
        });
        // The cross back-propagation K(X, B) → dL/dθ, dL/dX (B: X shifted, held fixed).
        let b = Mat::from_fn(n, DIM, |i, j| x[(i, j)] + 0.1);
        group.bench_with_input(BenchmarkId::new("backprop_cross", n), &n, |bch, _| {
            bch.iter(|| {
                k.backprop_cross(
                    black_box(x.as_ref()),
                    b.as_ref(),
                    g.as_ref(),
                    &mut dtheta,
                    dx.as_mut(),
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_gram);
criterion_main!(benches);
