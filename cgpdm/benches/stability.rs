//! Criterion benchmark of the stability tools (`cgpdm::stability`).
//!
//! * `lyapunov/walk-size/600`: the Lyapunov spectrum (Benettin's QR method, 10 blocks) of a
//!   600-frame trajectory of the mean dynamics map of a model the size of the CMU 35 walking
//!   model: two parts of 25 channels, 3 latent dimensions each, order 2 (a 12-dimensional
//!   state), 90 + 102 training frames, the default kernels, fitted for 30 SCG iterations.
//!   Issue 19's target: at most 1 s (median).
//!
//! Run: `cargo bench -p cgpdm --bench stability -- --warm-up-time 1 --measurement-time 5`.

use std::hint::black_box;

use cgpdm::stability::{DynamicsMap, LyapunovOptions, lyapunov_spectrum};
use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, InitialState, PartSpec};
use criterion::{Criterion, criterion_group, criterion_main};
use faer::Mat;

const D: usize = 25;
const Q: usize = 3;
const LENGTHS: [usize; 2] = [90, 102];

/// Two parts of D smooth channels that oscillate together (sines of one gait frequency with
/// other phases and a harmonic), as two sequences, fitted briefly.
fn walk_sized_model() -> Cgpdm {
    let n: usize = LENGTHS.iter().sum();
    let y = Mat::from_fn(n, 2 * D, |t, c| {
        let (m, d) = (c / D, c % D);
        let a = 2.0 * std::f64::consts::PI * t as f64 / 34.0 + 0.37 * d as f64 + 1.1 * m as f64;
        (1.0 + 0.05 * d as f64) * a.sin() + 0.3 * (2.0 * a + 0.5).cos()
    });
    let parts = (0..2)
        .map(|m| PartSpec::new(format!("p{m}"), (m * D..(m + 1) * D).collect(), Q))
        .collect();
    let mut model =
        Cgpdm::with_sequences(y.as_ref(), &LENGTHS, CgpdmConfig::new(parts)).expect("model");
    model.fit(&FitOptions::scg(30)).expect("fit");
    model
}

fn bench(c: &mut Criterion) {
    let model = walk_sized_model();
    let map = DynamicsMap::new(&model).expect("map");
    let start = vec![InitialState::training_start(0); 2];
    let s0 = map.state_from(&model, &start).expect("start state");
    let options = LyapunovOptions::new(0, 600);
    let mut group = c.benchmark_group("lyapunov");
    group.sample_size(10);
    group.bench_function("walk-size/600", |b| {
        b.iter(|| lyapunov_spectrum(&map, black_box(&s0), &options).expect("spectrum"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
