//! Robustness: random, truncated and bit-flipped versions of the real files give a clean `Err`
//! or a valid recording, never a panic or an allocation from an unchecked count.

#[cfg(workspace_data)]
use std::sync::OnceLock;

use io_mocap::c3d::{C3d, read_c3d};
#[cfg(workspace_data)]
use io_mocap::c3d::{Processor, Storage, write_c3d};
use proptest::prelude::*;

#[cfg(workspace_data)]
fn data(name: &str) -> Vec<u8> {
    std::fs::read(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The seeds: the two small real files and the first 40 frames of the treadmill file
/// (rewritten by our writer in each processor format, keeping all its parameters), so a case
/// stays fast.
#[cfg(workspace_data)]
fn seeds() -> &'static [Vec<u8>] {
    static SEEDS: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut c = read_c3d(&data("gaitalytics_treadmill_walk_events.c3d")).unwrap();
        let frames = 40;
        c.points.samples.truncate(frames * c.points.n_points);
        c.analog
            .values
            .truncate(frames * c.analog.n_channels * c.analog.samples_per_frame);
        c.points.n_frames = frames;
        c.analog.n_samples = frames * c.analog.samples_per_frame;
        c.parameters.remove("TRIAL", "ACTUAL_END_FIELD");
        c.parameters.remove("TRIAL", "ACTUAL_START_FIELD");
        let mut seeds = vec![
            data("biomdp_kistler_COP_int16.c3d"),
            data("skinematics_LeftFoot-marche01_imu_analog.c3d")[..200_000].to_vec(),
        ];
        for (p, s) in [
            (Processor::Intel, Storage::Float),
            (Processor::Dec, Storage::Int16),
            (Processor::Mips, Storage::Float),
        ] {
            seeds.push(write_c3d(&c, p, s).unwrap());
        }
        seeds
    })
}

/// A successful read must be internally consistent.
fn check_valid(c: &C3d) -> Result<(), TestCaseError> {
    let p = &c.points;
    prop_assert_eq!(p.samples.len(), p.n_frames * p.n_points);
    prop_assert_eq!(p.labels.len(), p.n_points);
    for s in p.samples.iter().flatten() {
        prop_assert!(s.xyz.iter().all(|v| v.is_finite()));
        prop_assert!(s.residual.is_finite() && s.residual >= 0.0);
    }
    let a = &c.analog;
    prop_assert_eq!(a.n_samples, p.n_frames * a.samples_per_frame);
    prop_assert_eq!(a.values.len(), a.n_samples * a.n_channels);
    prop_assert_eq!(a.labels.len(), a.n_channels);
    prop_assert!(a.values.iter().all(|v| v.is_finite()));
    prop_assert!(p.rate.is_finite() && a.rate.is_finite());
    let _ = c.events();
    Ok(())
}

fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
    match read_c3d(bytes) {
        Ok(c) => check_valid(&c),
        Err(e) => {
            // Errors say what and where.
            prop_assert!(!e.to_string().is_empty());
            Ok(())
        }
    }
}

#[cfg(workspace_data)]
#[test]
fn the_seeds_themselves_read() {
    // The skinematics seed is a truncated prefix: a clean error naming the data section.
    for (i, s) in seeds().iter().enumerate() {
        match read_c3d(s) {
            Ok(c) => assert!(i != 1, "{:?}", c.points.n_frames),
            Err(e) => {
                assert_eq!(i, 1);
                assert!(e.to_string().contains("data section"), "{e}");
            }
        }
    }
}

#[cfg(workspace_data)]
#[test]
fn truncation_inside_the_parameters_names_the_offset() {
    let b = data("biomdp_kistler_COP_int16.c3d");
    for cut in [0, 1, 100, 511, 512, 515, 600, 1000, 1536, 1537, 161_535] {
        let e = read_c3d(&b[..cut]).unwrap_err();
        assert!(e.to_string().contains("offset"), "{cut}: {e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[cfg(workspace_data)]
    #[test]
    fn truncated_files(seed in 0usize..5, frac in 0.0f64..1.0) {
        let s = &seeds()[seed];
        let cut = ((s.len() as f64) * frac) as usize;
        check(&s[..cut])?;
        // A truncated full file is always an error (the data section is incomplete), except
        // when only the zero padding after the data was cut.
        if seed != 1 && cut < 4096 {
            prop_assert!(read_c3d(&s[..cut]).is_err());
        }
    }

    #[cfg(workspace_data)]
    #[test]
    fn bit_flips_in_header_and_parameters(
        seed in 0usize..5,
        flips in proptest::collection::vec((0usize..8192, 0u8..8), 1..8),
    ) {
        let mut s = seeds()[seed].clone();
        for (at, bit) in flips {
            let at = at % s.len();
            s[at] ^= 1 << bit;
        }
        check(&s)?;
    }

    #[cfg(workspace_data)]
    #[test]
    fn bit_flips_anywhere(
        seed in 0usize..5,
        flips in proptest::collection::vec((any::<usize>(), 0u8..8), 1..16),
    ) {
        let mut s = seeds()[seed].clone();
        for (at, bit) in flips {
            let at = at % s.len();
            s[at] ^= 1 << bit;
        }
        check(&s)?;
    }

    #[test]
    fn random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        check(&bytes)?;
    }

    /// Random bytes behind a plausible header and parameter-section header, so the parameter
    /// parser and the count checks see garbage.
    #[test]
    fn random_parameters_and_counts(
        body in proptest::collection::vec(any::<u8>(), 0..3000),
        counts in proptest::array::uniform8(any::<u16>()),
        proc_code in 84u8..=86,
    ) {
        let mut s = vec![0u8; 512];
        s[0] = 2;
        s[1] = 0x50;
        for (i, c) in counts.iter().enumerate() {
            s[2 + 2 * i..4 + 2 * i].copy_from_slice(&c.to_le_bytes());
        }
        s.extend([1, 0x50, 4, proc_code]);
        s.extend(body);
        check(&s)?;
    }
}
