//! Objective plus gradient of the GPLVM (D = 50, q = 3, default kernel RBF + bias +
//! white) for N = 100, 200, 400, 800, and in the same run the floor: one Cholesky
//! factorisation of an N×N matrix plus the inverse from it, in faer (sequential,
//! `Par::Seq`, as the model uses). The gradient needs K⁻¹ whole, so no
//! implementation of this objective can go much below the floor.
//!
//! ```text
//! cargo bench -p gplvm -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::Mat;
use faer::Par;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use gp_kernels::Kernel;
use gplvm::{Gplvm, GplvmSettings};

const D: usize = 50;
const Q: usize = 3;
const SIZES: [usize; 4] = [100, 200, 400, 800];

/// N points on a noisy 3-D spiral seen through a fixed smooth map into D dimensions.
fn data(n: usize) -> Mat<f64> {
    Mat::from_fn(n, D, |i, j| {
        let t = i as f64 * 6.0 / n as f64;
        let c = [t.cos(), t.sin(), 0.3 * t];
        let (a, b, e) = (
            ((j * 7 + 1) as f64 * 0.618).fract() - 0.5,
            ((j * 3 + 2) as f64 * 0.414).fract() - 0.5,
            ((j * 5 + 3) as f64 * 0.732).fract() - 0.5,
        );
        (a * c[0] + b * c[1] + e * c[2] + 0.1 * j as f64).tanh()
            + 0.01 * (((i * 31 + j * 17) % 13) as f64 - 6.0)
    })
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("gplvm");
    for n in SIZES {
        group.sample_size(if n >= 400 { 10 } else { 30 });
        let y = data(n);
        let model = Gplvm::new(y.as_ref(), Q, GplvmSettings::default()).unwrap();
        let mut obj = model.objective_fn().unwrap();
        let p = model.free_params();
        let mut g = vec![0.0; p.len()];
        group.bench_with_input(BenchmarkId::new("objective+gradient", n), &n, |b, _| {
            b.iter(|| obj.evaluate(black_box(&p), &mut g).unwrap())
        });

        // The floor: Cholesky of K (the model's own Gram matrix) and K⁻¹ from it.
        let k = model.kernel().gram(model.latents()).unwrap();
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
