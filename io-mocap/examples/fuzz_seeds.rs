//! Writes the fuzzers' seed inputs, `fuzz/seeds/{bvh,c3d}/`, from the real recordings in
//! `data/`: the first two or three frames of each file, rewritten by this crate's writers (BVH
//! with 4 decimals; C3D in the Intel, DEC and MIPS formats with float and int16 storage), so
//! the seeds are small enough for libFuzzer and cover every processor format.
//!
//! `cargo run -p io-mocap --example fuzz_seeds`

use io_mocap::bvh::{Bvh, WriteOptions, read_bvh};
use io_mocap::c3d::{Processor, Storage, read_c3d, read_c3d_file, write_c3d};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let (data, out) = (format!("{root}/data"), format!("{root}/fuzz/seeds"));
    std::fs::create_dir_all(format!("{out}/bvh"))?;
    std::fs::create_dir_all(format!("{out}/c3d"))?;
    for (name, frames) in [("cmu_35_01_walk", 3usize), ("assimp_cmu_01_01", 2)] {
        let b = Bvh::from_file(format!("{data}/{name}.bvh"))?;
        let values = b.values()[..frames * b.channels()].to_vec();
        let small = Bvh::new(b.skeleton().clone(), b.frame_time(), values)?;
        let text = small.to_bvh_string(&WriteOptions { decimals: Some(4) });
        read_bvh(text.as_bytes())?;
        let path = format!("{out}/bvh/{name}_{frames}frames.bvh");
        std::fs::write(&path, text)?;
        println!("{path}");
    }
    for (name, p, s) in [
        (
            "gaitalytics_treadmill_walk_events",
            Processor::Intel,
            Storage::Float,
        ),
        (
            "gaitalytics_treadmill_walk_events",
            Processor::Dec,
            Storage::Int16,
        ),
        ("biomdp_kistler_COP_int16", Processor::Mips, Storage::Int16),
        (
            "skinematics_LeftFoot-marche01_imu_analog",
            Processor::Dec,
            Storage::Float,
        ),
    ] {
        let frames = 2;
        let mut c = read_c3d_file(format!("{data}/{name}.c3d"))?;
        c.points.samples.truncate(frames * c.points.n_points);
        let analog = frames * c.analog.samples_per_frame;
        c.analog.values.truncate(analog * c.analog.n_channels);
        c.points.n_frames = frames;
        c.analog.n_samples = analog;
        // These would point past the shortened data.
        c.parameters.remove("TRIAL", "ACTUAL_END_FIELD");
        c.parameters.remove("TRIAL", "ACTUAL_START_FIELD");
        let bytes = write_c3d(&c, p, s)?;
        read_c3d(&bytes)?;
        let path = format!("{out}/c3d/{name}_{frames}frames_{p:?}_{s:?}.c3d");
        std::fs::write(&path, bytes)?;
        println!("{path}");
    }
    Ok(())
}
