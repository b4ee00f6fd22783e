//! Fuzz target of the BVH reader: any bytes give `Ok` or `Err`, never a panic, and every `Ok`
//! is a consistent recording that survives write → read unchanged and goes through forward
//! kinematics and the conversion to exponential maps without panicking.
#![no_main]

use io_mocap::bvh::{Pose, WriteOptions, read_bvh};
use io_mocap::motion::{MotionData, MotionOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(bvh) = read_bvh(data) else { return };
    assert_eq!(bvh.values().len(), bvh.frames() * bvh.channels());
    assert!(bvh.values().iter().all(|v| v.is_finite()));
    assert!(bvh.frame_time().is_finite() && bvh.frame_time() > 0.0);
    let mut first = 0;
    for (j, joint) in bvh.skeleton().joints.iter().enumerate() {
        assert!(joint.parent.is_none_or(|p| p < j));
        assert_eq!(joint.first_channel, first);
        first += joint.channels.len();
    }
    let text = bvh.to_bvh_string(&WriteOptions::default());
    assert_eq!(read_bvh(text.as_bytes()).as_ref(), Ok(&bvh));
    let mut pose = Pose::default();
    for f in 0..bvh.frames().min(4) {
        bvh.pose(f, &mut pose);
    }
    // May be a clean error (e.g. no root translation), never a panic.
    let _ = MotionData::from_bvh(&bvh, &MotionOptions::default());
});
