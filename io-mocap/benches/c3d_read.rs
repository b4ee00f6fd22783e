//! C3D read speed (MB/s) on the largest real file, and on the same recording rewritten in the
//! DEC and MIPS formats and integer storage.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use io_mocap::c3d::{Processor, Storage, read_c3d, write_c3d};

fn bench(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/gaitalytics_treadmill_walk_events.c3d"
    );
    let Ok(intel) = std::fs::read(path) else {
        eprintln!("c3d_read: {path} not found (the workspace's recordings): nothing to time");
        return;
    };
    let parsed = read_c3d(&intel).expect("treadmill file parses");
    let mut group = c.benchmark_group("c3d_read");
    let variants = [
        ("treadmill_intel_float", intel.clone()),
        (
            "treadmill_dec_float",
            write_c3d(&parsed, Processor::Dec, Storage::Float).unwrap(),
        ),
        (
            "treadmill_mips_int16",
            write_c3d(&parsed, Processor::Mips, Storage::Int16).unwrap(),
        ),
    ];
    for (name, bytes) in &variants {
        group.throughput(Throughput::Bytes(bytes.len() as u64));
        group.bench_function(*name, |b| b.iter(|| read_c3d(black_box(bytes)).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
