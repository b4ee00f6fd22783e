//! Fuzz target of the C3D reader: any bytes give `Ok` or `Err`, never a panic or an allocation
//! from an unchecked count, and every `Ok` is internally consistent.
#![no_main]

use io_mocap::c3d::read_c3d;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(c) = read_c3d(data) else { return };
    let p = &c.points;
    assert_eq!(p.samples.len(), p.n_frames * p.n_points);
    assert_eq!(p.labels.len(), p.n_points);
    for s in p.samples.iter().flatten() {
        assert!(s.xyz.iter().all(|v| v.is_finite()));
        assert!(s.residual.is_finite() && s.residual >= 0.0);
    }
    let a = &c.analog;
    assert_eq!(a.n_samples, p.n_frames * a.samples_per_frame);
    assert_eq!(a.values.len(), a.n_samples * a.n_channels);
    assert_eq!(a.labels.len(), a.n_channels);
    assert!(a.values.iter().all(|v| v.is_finite()));
    assert!(p.rate.is_finite() && a.rate.is_finite());
    let _ = c.events();
});
