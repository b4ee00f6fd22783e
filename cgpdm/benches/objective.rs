//! Criterion benchmarks of the CGPDM.
//!
//! * `objective+gradient, 1 thread/M{2,3}/N` and `…, available threads/…`: one evaluation of
//!   the negative log posterior and its full gradient (all latents, kernel hyperparameters, log
//!   coupling variances), N = 100, 200, 400, 800 frames, every part D_m = 25, q_m = 3, order 2,
//!   default kernels; on one thread, and with the observation and dynamics terms side by side
//!   ([`Cgpdm::set_threads`]).
//! * `floor/M{2,3}/N`: in the same run, the floor for that objective: one Cholesky factorisation
//!   plus the inverse from it (faer, in place, sequential, preallocated scratch) of every N×N
//!   matrix the objective needs, M observation Gram matrices (N×N) and M product-of-experts
//!   dynamics Gram matrices ((N−2)×(N−2)).
//! * `modulate+rollout/M2/N400`: a coupling change (rebuild and refactorise K_r) followed by a
//!   500-step mean roll-out of both parts.
//!
//! Run: `cargo bench -p cgpdm --bench objective -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use cgpdm::{Cgpdm, CgpdmConfig, InitialState, Learn, ModelSparsity, PartSpec};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::{Mat, Par};
use gp_kernels::Kernel;
use gplvm::Threads;

const D: usize = 25;
const Q: usize = 3;

/// N frames of M parts of D smooth channels (sines of different frequencies and phases).
fn model(n_parts: usize, n: usize) -> Cgpdm {
    let y = Mat::from_fn(n, n_parts * D, |t, c| {
        let (m, d) = (c / D, c % D);
        let f = 0.11 + 0.013 * m as f64;
        let ph = 0.37 * d as f64 + 1.1 * m as f64;
        (1.0 + 0.05 * d as f64) * (f * t as f64 + ph).sin()
            + 0.3 * (2.0 * f * t as f64 + 0.5 * ph).cos()
    });
    let parts = (0..n_parts)
        .map(|m| PartSpec::new(format!("p{m}"), (m * D..(m + 1) * D).collect(), Q))
        .collect();
    Cgpdm::with_sequences(
        y.as_ref(),
        &[n],
        CgpdmConfig::new(parts).with_sparsity(ModelSparsity::DENSE),
    )
    .expect("model")
}

/// The Gram matrices the objective factorises at the model's parameters.
fn matrices(model: &Cgpdm) -> Vec<Mat<f64>> {
    let mut out = Vec::new();
    for part in model.parts() {
        out.push(part.observation_kernel().gram(part.latents()).unwrap());
    }
    for r in 0..model.n_parts() {
        out.push(model.dynamics_gram(r).unwrap());
    }
    out
}

struct Floor {
    mats: Vec<Mat<f64>>,
    work: Vec<Mat<f64>>,
    inv: Vec<Mat<f64>>,
    stack: MemBuffer,
}

impl Floor {
    fn new(mats: Vec<Mat<f64>>) -> Self {
        let n = mats.iter().map(Mat::nrows).max().unwrap();
        let req = StackReq::any_of(&[
            llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default()),
            llt::inverse::inverse_scratch::<f64>(n, Par::Seq),
        ]);
        Self {
            work: mats
                .iter()
                .map(|m| Mat::zeros(m.nrows(), m.nrows()))
                .collect(),
            inv: mats
                .iter()
                .map(|m| Mat::zeros(m.nrows(), m.nrows()))
                .collect(),
            mats,
            stack: MemBuffer::new(req),
        }
    }

    fn run(&mut self) -> f64 {
        let mut s = 0.0;
        for ((k, w), inv) in self.mats.iter().zip(&mut self.work).zip(&mut self.inv) {
            w.copy_from(k);
            llt::factor::cholesky_in_place(
                w.as_mut(),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.stack),
                Default::default(),
            )
            .expect("positive definite");
            llt::inverse::inverse(
                inv.as_mut(),
                w.as_ref(),
                Par::Seq,
                MemStack::new(&mut self.stack),
            );
            s += inv[(0, 0)];
        }
        s
    }
}

fn bench_objective(c: &mut Criterion) {
    for n_parts in [2, 3] {
        let mut group = c.benchmark_group(format!("M{n_parts}"));
        group.sample_size(10);
        for n in [100, 200, 400, 800] {
            let mut model = model(n_parts, n);
            for (label, threads) in [
                ("objective+gradient, 1 thread", Threads::Sequential),
                ("objective+gradient, available threads", Threads::Available),
            ] {
                model.set_threads(threads);
                let mut f = model.objective_fn(Learn::All).unwrap();
                let x = f.initial();
                let mut g = vec![0.0; x.len()];
                group.bench_with_input(BenchmarkId::new(label, n), &n, |b, _| {
                    b.iter(|| f.evaluate(black_box(&x), &mut g).unwrap())
                });
            }
            let mut floor = Floor::new(matrices(&model));
            group.bench_with_input(BenchmarkId::new("floor", n), &n, |b, _| {
                b.iter(|| black_box(floor.run()))
            });
        }
        group.finish();
    }
}

fn bench_modulation(c: &mut Criterion) {
    let mut model = model(2, 400);
    let start = vec![InitialState::training_start(0); 2];
    let learned = model.couplings().variance(0, 1).unwrap();
    let mut flip = false;
    let mut group = c.benchmark_group("M2");
    group.sample_size(10);
    group.bench_function("modulate+rollout500/400", |b| {
        b.iter(|| {
            flip = !flip;
            let v = if flip { 4.0 * learned } else { learned };
            model.set_coupling(0, 1, v).unwrap();
            black_box(model.rollout_mean(&start, 500).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, bench_objective, bench_modulation);
criterion_main!(benches);
