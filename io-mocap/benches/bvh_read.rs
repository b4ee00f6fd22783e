//! Read speed of the BVH reader on the largest real file (MB/s via `Throughput::Bytes`).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use io_mocap::bvh::{WriteOptions, read_bvh};
use io_mocap::motion::{MotionData, MotionOptions};

fn bench(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/assimp_cmu_01_01.bvh");
    let Ok(bytes) = std::fs::read(path) else {
        eprintln!("bvh_read: {path} not found (the workspace's recordings): nothing to time");
        return;
    };
    let mut g = c.benchmark_group("bvh");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("read assimp_cmu_01_01 (2.07 MB)", |b| {
        b.iter(|| read_bvh(black_box(&bytes)).expect("valid file"))
    });
    let bvh = read_bvh(&bytes).expect("valid file");
    g.bench_function("write assimp_cmu_01_01", |b| {
        b.iter(|| black_box(&bvh).to_bvh_string(&WriteOptions::default()))
    });
    g.bench_function("to MotionData assimp_cmu_01_01", |b| {
        b.iter(|| MotionData::from_bvh(black_box(&bvh), &MotionOptions::default()).expect("ok"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
