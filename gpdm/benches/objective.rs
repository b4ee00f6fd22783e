//! Objective plus gradient of the second-order GPDM (D = 50, q = 3, default kernels:
//! observation RBF + bias + white, dynamics RBF + linear + white, unit weight) on the
//! synthetic closed curve for N = 100, 200, 400, 800, on one thread and with the available
//! threads (the observation and dynamics terms side by side, [`gplvm::Threads`]), and in
//! the same run the floor: one Cholesky factorisation of an N×N matrix (the model's
//! observation Gram matrix) plus the inverse from it, in faer (sequential, `Par::Seq`, as
//! the model's own factorisations). The GPDM factorises and inverts two matrices (K_Y,
//! N×N, and K_X, (N−2)×(N−2)), so on one thread about 2× the floor is its own floor.
//!
//! ```text
//! cargo bench -p gpdm -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::Mat;
use faer::Par;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use gp_kernels::Kernel;
use gpdm::synthetic::ClosedCurve;
use gpdm::{Gpdm, GpdmSettings, Sequences};
use gplvm::Threads;

const D: usize = 50;
const Q: usize = 3;
const SIZES: [usize; 4] = [100, 200, 400, 800];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("gpdm");
    for n in SIZES {
        group.sample_size(if n >= 400 { 10 } else { 30 });
        let curve = ClosedCurve::new(D, 50.0, 7);
        let y = curve.noisy(n, 0.05, 11);
        let model =
            Gpdm::new(y.as_ref(), Q, Sequences::single(n), GpdmSettings::default()).unwrap();
        let mut obj = model.objective_fn().unwrap();
        let p = model.free_params();
        let mut g = vec![0.0; p.len()];
        obj.set_threads(Threads::Sequential);
        group.bench_with_input(
            BenchmarkId::new("objective+gradient, 1 thread", n),
            &n,
            |b, _| b.iter(|| obj.evaluate(black_box(&p), &mut g).unwrap()),
        );
        obj.set_threads(Threads::Available);
        group.bench_with_input(
            BenchmarkId::new("objective+gradient, available threads", n),
            &n,
            |b, _| b.iter(|| obj.evaluate(black_box(&p), &mut g).unwrap()),
        );

        let k = model.observation_kernel().gram(model.latents()).unwrap();
        let mut l = Mat::<f64>::zeros(n, n);
        let mut kinv = Mat::<f64>::zeros(n, n);
        let mut mem = MemBuffer::new(StackReq::any_of(&[
            llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default()),
            llt::inverse::inverse_scratch::<f64>(n, Par::Seq),
        ]));
        group.bench_with_input(
            BenchmarkId::new("floor: cholesky+inverse", n),
            &n,
            |b, _| {
                b.iter(|| {
                    l.copy_from_triangular_lower(black_box(k.as_ref()));
                    llt::factor::cholesky_in_place(
                        l.as_mut(),
                        Default::default(),
                        Par::Seq,
                        MemStack::new(&mut mem),
                        Default::default(),
                    )
                    .unwrap();
                    llt::inverse::inverse(
                        kinv.as_mut(),
                        l.as_ref(),
                        Par::Seq,
                        MemStack::new(&mut mem),
                    );
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
