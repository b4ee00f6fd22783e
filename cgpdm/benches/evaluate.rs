//! Criterion benchmarks of the evaluation's own cost (`cgpdm::evaluate`).
//!
//! * `dtw/1000x1000x60`: DTW of two 1000-frame, 60-column sequences with the default
//!   Sakoe-Chiba band (10%: radius 100 frames).
//! * `measures/600x60`: every motion-quality measure of a 600-frame (20 s at 30 fps) roll-out of
//!   two 30-column parts against 200 training frames (amplitude and period of both parts, their
//!   phase relation).
//!
//! Run: `cargo bench -p cgpdm --bench evaluate -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use cgpdm::evaluate::{Band, ColumnGroup, QualityReference, QualitySettings, dtw};
use criterion::{Criterion, criterion_group, criterion_main};
use faer::Mat;

/// `n` frames of `d` smooth channels (sines of different frequencies and phases), time scaled
/// by `speed`.
fn motion(n: usize, d: usize, speed: f64) -> Mat<f64> {
    Mat::from_fn(n, d, |t, c| {
        let a = speed * t as f64 * 2.0 * std::f64::consts::PI / 33.0 + 0.37 * c as f64;
        (1.0 + 0.02 * c as f64) * a.sin() + 0.3 * (2.0 * a + 0.5).cos()
    })
}

fn bench(c: &mut Criterion) {
    let a = motion(1000, 60, 1.0);
    let b = motion(1000, 60, 1.05);
    c.bench_function("dtw/1000x1000x60", |bench| {
        bench.iter(|| {
            dtw(
                black_box(a.as_ref()),
                black_box(b.as_ref()),
                Band::default(),
            )
            .unwrap()
        })
    });
    let train = motion(200, 60, 1.0);
    let parts = [
        ColumnGroup::new("upper", (0..30).collect()),
        ColumnGroup::new("lower", (30..60).collect()),
    ];
    let reference = QualityReference::new(
        train.as_ref(),
        &[200],
        &parts,
        &[],
        None,
        1.0 / 30.0,
        QualitySettings::default(),
    )
    .unwrap();
    let roll = motion(600, 60, 0.95);
    c.bench_function("measures/600x60", |bench| {
        bench.iter(|| reference.measure(black_box(roll.as_ref())).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
