//! Robustness: random bytes and mutated (truncated, bit-flipped, line-dropped) versions of a real
//! BVH file give a clean `Err` or a valid result, never a panic.

use io_mocap::bvh::{Bvh, WriteOptions, read_bvh};
use proptest::prelude::*;

#[cfg(workspace_data)]
fn original() -> &'static [u8] {
    static DATA: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    DATA.get_or_init(|| {
        std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/cmu_35_01_walk.bvh"
        ))
        .unwrap()
    })
}

/// A result is valid if it is self-consistent and survives write → read unchanged.
fn check_valid(b: &Bvh) -> Result<(), TestCaseError> {
    prop_assert_eq!(b.values().len(), b.frames() * b.channels());
    prop_assert!(b.values().iter().all(|v| v.is_finite()));
    prop_assert!(b.frame_time() > 0.0 && b.frame_time().is_finite());
    let mut first = 0;
    for (j, joint) in b.skeleton().joints.iter().enumerate() {
        prop_assert!(joint.parent.is_none_or(|p| p < j));
        prop_assert_eq!(joint.first_channel, first);
        first += joint.channels.len();
    }
    let back = read_bvh(b.to_bvh_string(&WriteOptions::default()).as_bytes());
    prop_assert_eq!(back.as_ref(), Ok(b));
    Ok(())
}

fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
    match read_bvh(bytes) {
        Ok(b) => check_valid(&b),
        Err(e) => {
            // Errors are displayable and say where.
            prop_assert!(!e.to_string().is_empty());
            Ok(())
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check(&bytes)?;
    }

    #[test]
    fn random_tokens(tokens in prop::collection::vec(prop::sample::select(vec![
        "HIERARCHY", "ROOT", "JOINT", "End", "Site", "{", "}", "OFFSET", "CHANNELS", "3", "6",
        "Xrotation", "Yposition", "Zrotation", "MOTION", "Frames:", "Frame", "Time:", "1", "0.5",
        "-2e3", "\n", "\r\n", "\r", " ", "\t", "nan", "99999999999999999999",
    ]), 0..80)) {
        check(tokens.concat().as_bytes())?;
    }

    #[cfg(workspace_data)]
    #[test]
    fn truncated(cut in 0usize..270_282) {
        let data = original();
        let cut = cut.min(data.len());
        check(&data[..cut])?;
        // Cutting inside the hierarchy or the frames is always an error.
        if cut + 1000 < data.len() {
            prop_assert!(read_bvh(&data[..cut]).is_err());
        }
    }

    #[cfg(workspace_data)]
    #[test]
    fn bit_flips(flips in prop::collection::vec((0usize..270_282, 0u8..8), 1..8)) {
        let mut data = original().to_vec();
        for (pos, bit) in flips {
            let p = pos % data.len();
            data[p] ^= 1 << bit;
        }
        check(&data)?;
    }

    #[cfg(workspace_data)]
    #[test]
    fn dropped_or_repeated_lines(line in 0usize..546, repeat in any::<bool>()) {
        let text = std::str::from_utf8(original()).unwrap();
        let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
        let l = line % lines.len();
        let changed = lines[l];
        if repeat {
            lines.insert(l, changed);
        } else {
            lines.remove(l);
        }
        let mutated = lines.concat();
        check(mutated.as_bytes())?;
        // A changed frame count in the motion block is always an error.
        if l > 187 && !changed.trim().is_empty() {
            prop_assert!(read_bvh(mutated.as_bytes()).is_err());
        }
    }
}
