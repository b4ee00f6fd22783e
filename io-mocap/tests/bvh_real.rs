//! The real BVH recordings in `../data`: counts from the file text, FK bone lengths, write/read.
#![allow(clippy::needless_range_loop)] // index loops over 3-vectors read best here
#![cfg(workspace_data)] // every test here reads ../data (see build.rs)

use io_mocap::bvh::{Bvh, Pose, WriteOptions, read_bvh};

const FILES: [&str; 3] = [
    "cmu_35_01_walk.bvh",
    "cmu_35_02_walk.bvh",
    "assimp_cmu_01_01.bvh",
];

fn path(name: &str) -> String {
    format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Frame count, frame time and values-per-line read from the text independently of the parser.
fn header_facts(text: &str) -> (usize, f64, usize, usize) {
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    let fi = lines.iter().position(|l| l.starts_with("Frames:")).unwrap();
    let frames: usize = lines[fi]["Frames:".len()..].trim().parse().unwrap();
    let dt: f64 = lines[fi + 1]["Frame Time:".len()..].trim().parse().unwrap();
    let data: Vec<&&str> = lines[fi + 2..]
        .iter()
        .filter(|l| !l.trim().is_empty())
        .collect();
    let per_line = data[0].split_whitespace().count();
    (frames, dt, data.len(), per_line)
}

#[test]
fn counts_match_the_file_text() {
    for name in FILES {
        let text = std::fs::read_to_string(path(name)).unwrap();
        let (frames, dt, lines, per_line) = header_facts(&text);
        let bvh = Bvh::from_file(path(name)).unwrap();
        assert_eq!(bvh.frames(), frames, "{name}");
        assert_eq!(lines, frames, "{name}: data lines");
        assert_eq!(bvh.frame_time(), dt, "{name}");
        assert_eq!(bvh.channels(), per_line, "{name}");
        assert_eq!(bvh.values().len(), frames * per_line);
        // The text's numbers: check the last value of the last line.
        let last: f64 = text.split_whitespace().last().unwrap().parse().unwrap();
        assert_eq!(*bvh.values().last().unwrap(), last, "{name}");
        let sk = bvh.skeleton();
        assert_eq!(sk.joints.len(), text.matches("JOINT").count() + 1, "{name}");
        assert_eq!(sk.joints[0].name, "Hips");
        assert!(sk.joints[0].has_translation());
    }
    let b = Bvh::from_file(path("cmu_35_01_walk.bvh")).unwrap();
    assert_eq!(b.frames(), 359);
    assert!((1.0 / b.frame_time() - 120.0).abs() < 1e-2);
}

#[test]
fn bone_lengths_constant_across_frames() {
    for name in FILES {
        let bvh = Bvh::from_file(path(name)).unwrap();
        let sk = bvh.skeleton();
        let mut pose = Pose::default();
        for f in 0..bvh.frames() {
            bvh.pose(f, &mut pose);
            for (j, joint) in sk.joints.iter().enumerate() {
                let Some(p) = joint.parent else { continue };
                let d: f64 = (0..3)
                    .map(|k| (pose.positions[j][k] - pose.positions[p][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let l: f64 = joint.offset.iter().map(|o| o * o).sum::<f64>().sqrt();
                assert!(
                    (d - l).abs() < 1e-9,
                    "{name} frame {f} joint {}",
                    joint.name
                );
                if let (Some(e), Some(es)) = (joint.end_site, pose.end_sites[j]) {
                    let le: f64 = e.iter().map(|o| o * o).sum::<f64>().sqrt();
                    let de: f64 = (0..3)
                        .map(|k| (es[k] - pose.positions[j][k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    assert!((de - le).abs() < 1e-9);
                }
            }
            // The root sits at its translation channels (offset 0 in these files).
            let v = bvh.frame(f);
            for k in 0..3 {
                assert!((pose.positions[0][k] - v[k] - sk.joints[0].offset[k]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn write_read_round_trip() {
    for name in ["cmu_35_01_walk.bvh", "cmu_35_02_walk.bvh"] {
        let bvh = Bvh::from_file(path(name)).unwrap();
        // Shortest round-trip printing: identical.
        let text = bvh.to_bvh_string(&WriteOptions::default());
        let back = read_bvh(text.as_bytes()).unwrap();
        assert_eq!(back, bvh, "{name}");
        // Fixed decimals: equal to the printed precision.
        let text = bvh.to_bvh_string(&WriteOptions { decimals: Some(4) });
        let back = read_bvh(text.as_bytes()).unwrap();
        assert_eq!(back.skeleton().joints.len(), bvh.skeleton().joints.len());
        for (a, b) in back.skeleton().joints.iter().zip(&bvh.skeleton().joints) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.parent, b.parent);
            assert_eq!(a.channels, b.channels);
            for k in 0..3 {
                assert!((a.offset[k] - b.offset[k]).abs() <= 0.5e-4 + 1e-12);
            }
        }
        assert_eq!(back.frames(), bvh.frames());
        for (a, b) in back.values().iter().zip(bvh.values()) {
            assert!((a - b).abs() <= 0.5e-4 + 1e-9, "{a} vs {b}");
        }
    }
}

#[test]
fn downsample_keeps_every_kth_frame() {
    let bvh = Bvh::from_file(path("cmu_35_01_walk.bvh")).unwrap();
    let d = bvh.downsample(4);
    assert_eq!(d.frames(), 359_usize.div_ceil(4));
    assert_eq!(d.frame(2), bvh.frame(8));
    assert!((d.frame_time() - 4.0 * bvh.frame_time()).abs() < 1e-15);
}
