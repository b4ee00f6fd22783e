//! BVH files as exporters write them, and damaged ones: frame counts that disagree with
//! `Frames:` (lenient and strict), duplicate joint names, empty and absurd `Frame Time:`, and
//! nesting depth.

use io_mocap::bvh::{
    Bvh, BvhReadOptions, BvhWarning, FRAME_TIME_RANGE, MAX_DEPTH, Skeleton, WriteOptions, read_bvh,
    read_bvh_with,
};

const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\n  JOINT Leg\n  {\n    OFFSET 1 -2 0\n    CHANNELS 3 Xrotation Zrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -3 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n1 2 3 10 20 30 1 2 3\n4 5 6 40 50 60 4 5 6\n";

fn lenient(text: &str) -> io_mocap::bvh::BvhRead {
    read_bvh_with(text.as_bytes(), &BvhReadOptions::default()).unwrap()
}

#[test]
fn one_frame_more_or_fewer_than_declared_reads_with_a_warning() {
    // Declared 3, present 2; declared 1, present 2.
    for (declared, found) in [(3, 2), (1, 2), (0, 2)] {
        let text = SMALL.replace("Frames: 2", &format!("Frames: {declared}"));
        let r = lenient(&text);
        assert_eq!(r.bvh.frames(), found);
        assert_eq!(
            r.bvh.frame(1),
            [4.0, 5.0, 6.0, 40.0, 50.0, 60.0, 4.0, 5.0, 6.0]
        );
        assert_eq!(
            r.warnings,
            [BvhWarning::FrameCount {
                declared,
                found,
                line: 17
            }]
        );
        assert!(r.warnings[0].to_string().contains("declares"));
        // Strict reading keeps the error, and read_bvh is strict.
        assert!(read_bvh_with(text.as_bytes(), &BvhReadOptions::strict()).is_err());
        assert!(read_bvh(text.as_bytes()).is_err());
    }
    // A clean file gives no warning; a short line is an error in both modes.
    assert!(lenient(SMALL).warnings.is_empty());
    let short = SMALL.replace("4 5 6 40", "4 5 40");
    assert!(read_bvh_with(short.as_bytes(), &BvhReadOptions::default()).is_err());
}

#[cfg(workspace_data)]
#[test]
fn a_real_file_with_a_frame_missing_or_added() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/cmu_35_01_walk.bvh");
    let text = std::fs::read_to_string(path).unwrap();
    let full = read_bvh(text.as_bytes()).unwrap();
    // Drop the last frame line: 358 frames present, 359 declared.
    let cut = text.trim_end().rfind('\n').unwrap();
    let r = lenient(&text[..cut]);
    assert_eq!(r.bvh.frames(), full.frames() - 1);
    assert_eq!(r.bvh.frame(100), full.frame(100));
    assert_eq!(r.warnings.len(), 1);
    // Repeat the last frame: 360 present.
    let last = text.trim_end()[cut..].to_string();
    let r = lenient(&format!("{}{last}\n", text.trim_end()));
    assert_eq!(r.bvh.frames(), full.frames() + 1);
}

#[test]
fn duplicate_joint_names_are_rejected_naming_both_lines() {
    let text = SMALL.replace(
        "    End Site\n    {\n      OFFSET 0 -3 0\n    }\n",
        "    JOINT Leg\n    {\n      OFFSET 0 -3 0\n      CHANNELS 3 Xrotation Zrotation Yrotation\n    }\n",
    );
    let text = text
        .replace("1 2 3\n", "1 2 3 0 0 0\n")
        .replace("4 5 6\n", "4 5 6 0 0 0\n");
    let e = read_bvh(text.as_bytes()).unwrap_err().to_string();
    assert!(
        e.contains("`Leg`") && e.contains("line 6") && e.contains("line 10"),
        "{e}"
    );
    // Bvh::new rejects them as well.
    let mut sk: Skeleton = read_bvh(SMALL.as_bytes()).unwrap().skeleton().clone();
    sk.joints[1].name = "Hips".into();
    assert!(Bvh::new(sk, 0.04, vec![0.0; 9]).is_err());
}

#[test]
fn an_empty_frame_time_is_named() {
    // Before: the next line's first number (−44 here) was taken as the frame time.
    let text = SMALL.replace("Frame Time: 0.04\n1 2 3", "Frame Time:\n-44 2 3");
    let e = read_bvh(text.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("`Frame Time:` on line 18 has no value"), "{e}");
    let text = SMALL.replace("Frames: 2", "Frames:");
    let e = read_bvh(text.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("`Frames:` on line 17 has no value"), "{e}");
}

#[test]
fn frame_times_no_recording_has_are_rejected() {
    for dt in ["1e-320", "1e308", "1e-7", "4000"] {
        let text = SMALL.replace("0.04", dt);
        let e = read_bvh(text.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("no recording has it"), "{dt}: {e}");
    }
    for dt in ["1e-6", "0.0083333", "3600"] {
        assert!(
            read_bvh(SMALL.replace("0.04", dt).as_bytes()).is_ok(),
            "{dt}"
        );
    }
    let sk = read_bvh(SMALL.as_bytes()).unwrap().skeleton().clone();
    for dt in [1e-320, 1e308, f64::NAN] {
        assert!(Bvh::new(sk.clone(), dt, vec![0.0; 9]).is_err(), "{dt}");
    }
    assert_eq!(*FRAME_TIME_RANGE.start(), 1e-6);
}

/// A chain of `depth` nested joints with one rotation channel set each.
fn chain(depth: usize) -> String {
    let mut s = String::from(
        "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n",
    );
    for d in 1..depth {
        s.push_str(&format!(
            "JOINT J{d}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n"
        ));
    }
    s.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    for _ in 0..depth {
        s.push_str("}\n");
    }
    s.push_str(&format!(
        "MOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0{}\n",
        " 1".repeat(depth - 1)
    ));
    s
}

#[test]
fn nesting_is_capped_and_the_writer_stays_linear() {
    let ok = read_bvh(chain(MAX_DEPTH).as_bytes()).unwrap();
    // The written text grows with depth × joints, bounded by the cap: 256 levels ⇒ < 300 kB.
    let text = ok.to_bvh_string(&WriteOptions::default());
    assert!(text.len() < 300_000, "{} bytes", text.len());
    assert_eq!(read_bvh(text.as_bytes()).unwrap(), ok);
    // One level more is an error naming the line of the joint that goes too deep.
    let e = read_bvh(chain(MAX_DEPTH + 1).as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains(&format!("more than {MAX_DEPTH} levels")), "{e}");
    assert!(
        e.starts_with(&format!("line {},", 6 + 4 * (MAX_DEPTH - 1))),
        "{e}"
    );
    // 200 000 nested joints (the mutation-testing case) fail fast instead of writing ~40 GB.
    let deep = chain(200_000);
    let t0 = std::time::Instant::now();
    assert!(read_bvh(deep.as_bytes()).is_err());
    assert!(t0.elapsed().as_secs_f64() < 5.0);
}
