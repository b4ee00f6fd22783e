//! Glitch frames: the zeroed first frame of the CMU conversions, clean exports without any,
//! and synthetic spikes that leave and come back versus a single fast jump.

#[cfg(workspace_data)]
use io_mocap::bvh::Bvh;
use io_mocap::bvh::read_bvh;
use io_mocap::glitch::{Feature, GlitchOptions, chordal, detect_glitches};

#[cfg(workspace_data)]
fn data(name: &str) -> Bvh {
    Bvh::from_file(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[cfg(workspace_data)]
#[test]
fn the_zeroed_first_frame_of_cmu_files_is_found_and_nothing_else() {
    for name in [
        "cmu_35_01_walk.bvh",
        "cmu_35_02_walk.bvh",
        "assimp_cmu_01_01.bvh",
    ] {
        let bvh = data(name);
        // Frame 0 of these conversions holds a rest pose (whole-number arm angles, far from
        // frame 1): a real glitch.
        let arm = bvh.skeleton().joint_index("LeftArm").unwrap();
        let c = bvh.skeleton().joints[arm].first_channel;
        let (f0, f1) = (&bvh.frame(0)[c..c + 3], &bvh.frame(1)[c..c + 3]);
        assert!(f0.iter().all(|v| v.fract() == 0.0), "{name}: {f0:?}");
        assert!(
            f0.iter().zip(f1).any(|(a, b)| (a - b).abs() > 20.0),
            "{name}"
        );
        let report = bvh.glitches(&GlitchOptions::default());
        assert_eq!(report.frames(), [0], "{name}: {report}");
        assert_eq!(report.suggested_skip, 1);
        assert!(report.to_string().contains("suggested skip: 1"), "{report}");
        assert!(
            report.runs[0].features.iter().any(|f| f.contains("Arm")),
            "{report}"
        );
        // Dropping the frames leaves a recording without glitches.
        let clean = bvh.without_frames(&report.frames());
        assert_eq!(clean.frames(), bvh.frames() - 1);
        assert_eq!(clean.frame(0), bvh.frame(1));
        assert!(
            clean.glitches(&GlitchOptions::default()).is_empty(),
            "{name}"
        );
    }
    for name in [
        "bvhtoolbox_mocapbank.bvh",
        "bvhtoolbox_freebvh_mixamo.bvh",
        "bvhtools_rigify_6ch_first200.bvh",
    ] {
        let report = data(name).glitches(&GlitchOptions::default());
        assert!(report.is_empty(), "{name}: {report}");
    }
}

/// Six smooth features (sines with noise from a seeded generator) of `n` frames.
fn smooth(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut state = seed;
    let mut noise = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
    };
    (0..6)
        .map(|k| {
            (0..n)
                .map(|t| (t as f64 * 0.05 + k as f64).sin() * 30.0 + noise())
                .collect()
        })
        .collect()
}

fn features(cols: &[Vec<f64>]) -> Vec<Feature> {
    cols.iter()
        .enumerate()
        .map(|(k, c)| Feature {
            name: format!("f{k}"),
            dims: 1,
            values: c.clone(),
            rotation: false,
            floor: 1e-3,
            min_jump: 3.0,
        })
        .collect()
}

#[test]
fn spikes_that_come_back_are_glitches_a_single_jump_is_not() {
    // Several seeds: the result must not depend on the noise.
    for seed in 1..=4 {
        let mut cols = smooth(300, seed);
        // Frames 0–1: a channel far off; frames 120–121: one channel far off and back;
        // frame 200: four channels together a little off.
        cols[2][0] = -100.0;
        cols[2][1] = -100.0;
        for t in [120, 121] {
            cols[4][t] += 60.0;
        }
        for col in cols.iter_mut().take(4) {
            col[200] += 10.0;
        }
        let r = detect_glitches(&features(&cols), 300, &GlitchOptions::default());
        assert_eq!(r.frames(), [0, 1, 120, 121, 200], "seed {seed}: {r}");
        assert_eq!(r.suggested_skip, 2);
        assert_eq!(r.runs[1].features[0], "f4");
        // A fast movement that stays (a step of 60 at frame 150 in every later frame) is no
        // glitch.
        let mut cols = smooth(300, seed);
        for v in cols[1].iter_mut().skip(150) {
            *v += 60.0;
        }
        let r = detect_glitches(&features(&cols), 300, &GlitchOptions::default());
        assert!(r.is_empty(), "seed {seed}: {r}");
    }
}

#[test]
fn rotations_are_compared_as_rotations() {
    // A channel that wraps from 179° to −179° is a 2° step, not a jump.
    let mut text = String::from(
        "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 100\nFrame Time: 0.01\n",
    );
    for t in 0..100 {
        let z = 170.0 + t as f64 * 0.2;
        let z = if z > 180.0 { z - 360.0 } else { z };
        text.push_str(&format!("0 0 {} {z} 0 0\n", t as f64 * 0.01));
    }
    let bvh = read_bvh(text.as_bytes()).unwrap();
    assert!(bvh.glitches(&GlitchOptions::default()).is_empty());
    assert!((chordal(180.0) - 2f64.sqrt()).abs() < 1e-12);
}
