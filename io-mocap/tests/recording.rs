//! The recording pipeline's reading and writing half on every class of real file in `data/`:
//! each reads with default options into named columns with a default split that places every
//! column, and frames of those columns written back in the recording's format read again to the
//! same columns; CSV cells, byte-order marks, frame counts, glitches and outputs.

use std::path::{Path, PathBuf};

use io_mocap::recording::{ReadOptions, read_recording, read_recordings};
#[cfg(workspace_data)]
use io_mocap::{
    bvh::Bvh,
    c3d::read_c3d_file,
    motion::{MotionData, MotionOptions},
    recording::{C3dContent, Format, OutputKind, RecordingError, RecordingKind, write_frames},
};

#[cfg(workspace_data)]
fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

fn tmp(test: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("rec-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[cfg(workspace_data)]
const BVH_FILES: [&str; 6] = [
    "cmu_35_01_walk.bvh",
    "cmu_35_02_walk.bvh",
    "assimp_cmu_01_01.bvh",
    "bvhtools_rigify_6ch_first200.bvh",
    "bvhtoolbox_freebvh_mixamo.bvh",
    "bvhtoolbox_mocapbank.bvh",
];

#[cfg(workspace_data)]
#[test]
fn every_bvh_reads_splits_and_writes_back() {
    let dir = tmp("bvh");
    for name in BVH_FILES {
        let opts = ReadOptions {
            downsample: 8,
            ..ReadOptions::default()
        };
        let rec = read_recording(&data(name), &opts).unwrap();
        assert_eq!(rec.kind, RecordingKind::Bvh, "{name}");
        // The same columns as MotionData of the file, every 8th frame.
        let bvh = Bvh::from_file(data(name)).unwrap();
        let md = MotionData::from_bvh(
            &bvh,
            &MotionOptions {
                downsample: 8,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(rec.names, md.names(), "{name}");
        assert_eq!(rec.values, md.values(), "{name}");
        assert_eq!(rec.sequence_lengths, [md.frames()], "{name}");
        // The default split places every column, in both parts.
        let split = rec.default_split.as_ref().unwrap();
        let parts = split
            .assign(&rec.names)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            parts.columns.iter().all(|c| !c.is_empty()),
            "{name}: {split}"
        );
        rec.format.check_columns(&rec.names).unwrap();
        // Written back as BVH and read again: the same columns to the 6 decimals written.
        let out = dir.join(name);
        write_frames(&out, &rec.format, &rec.names, rec.frame_time, &rec.values).unwrap();
        let back = read_recording(&out, &ReadOptions::default()).unwrap();
        assert_eq!(back.names, rec.names, "{name}");
        assert_eq!(back.frames(), rec.frames(), "{name}");
        let worst = back
            .values
            .iter()
            .zip(&rec.values)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-3,
            "{name}: written and read back differs by {worst}"
        );
    }
}

#[cfg(workspace_data)]
#[test]
fn the_columns_of_a_model_file_must_fit_the_skeleton() {
    let rec = read_recording(
        &data("bvhtools_rigify_6ch_first200.bvh"),
        &ReadOptions::default(),
    )
    .unwrap();
    // Translation columns may be left out (the writer puts the OFFSET there) ...
    let rotations: Vec<String> = rec
        .names
        .iter()
        .filter(|n| !io_mocap::motion::is_translation_column(n))
        .cloned()
        .collect();
    assert!(rotations.len() < rec.names.len());
    rec.format.check_columns(&rotations).unwrap();
    // ... a renamed, a dropped or an added column may not.
    let mut renamed = rec.names.clone();
    renamed[5] = "elbow.ex".into();
    let e = rec.format.check_columns(&renamed).unwrap_err();
    assert!(e.to_string().contains("`elbow.ex`"), "{e}");
    let dropped: Vec<String> = rec
        .names
        .iter()
        .filter(|n| !n.starts_with("spine."))
        .cloned()
        .collect();
    assert!(rec.format.check_columns(&dropped).is_err());
    let mut added = rec.names.clone();
    added.push("tail.ex".into());
    assert!(rec.format.check_columns(&added).is_err());
}

#[cfg(workspace_data)]
#[test]
fn lenient_frame_counts_strict_errors_and_glitches() {
    let dir = tmp("lenient");
    let text = std::fs::read_to_string(data("cmu_35_01_walk.bvh")).unwrap();
    let off = text.replace("Frames: 359", "Frames: 360");
    assert_ne!(off, text);
    let f = dir.join("off.bvh");
    std::fs::write(&f, off).unwrap();
    let rec = read_recording(&f, &ReadOptions::default()).unwrap();
    assert!(
        rec.notes.iter().any(|n| n.contains("declares 360 frames")),
        "{:?}",
        rec.notes
    );
    let strict = ReadOptions {
        strict: true,
        ..ReadOptions::default()
    };
    assert!(matches!(
        read_recording(&f, &strict),
        Err(RecordingError::Bvh { .. })
    ));
    // Frame 0 of the cgspeed conversions is the rest pose: a glitch with a suggested skip of 1.
    let rec = read_recording(&data("cmu_35_01_walk.bvh"), &ReadOptions::default()).unwrap();
    assert_eq!(rec.glitches.len(), 1);
    assert_eq!(rec.glitches[0].report.frames(), [0]);
    assert_eq!(rec.glitches[0].report.suggested_skip, 1);
    assert_eq!(rec.frames(), 359);
    let dropped = read_recording(
        &data("cmu_35_01_walk.bvh"),
        &ReadOptions {
            drop_glitches: true,
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(dropped.frames(), 358);
    assert!(dropped.glitches[0].dropped);
    assert!(
        dropped
            .notes
            .iter()
            .any(|n| n.contains("dropped 1 glitch frame"))
    );
    let skipped = ReadOptions {
        skip: 1,
        ..ReadOptions::default()
    };
    let rec = read_recording(&data("cmu_35_01_walk.bvh"), &skipped).unwrap();
    assert!(rec.glitches.is_empty(), "{:?}", rec.glitches);
    assert_eq!(rec.values, dropped.values);
}

#[cfg(workspace_data)]
#[test]
fn the_treadmill_c3d_as_angles_and_as_markers() {
    let dir = tmp("c3d");
    let path = data("gaitalytics_treadmill_walk_events.c3d");
    let opts = ReadOptions {
        downsample: 10,
        ..ReadOptions::default()
    };
    let angles = read_recording(&path, &opts).unwrap();
    assert_eq!(angles.kind, RecordingKind::C3dAngles);
    assert!(angles.names.iter().any(|n| n == "LKnee.ex"));
    let split = angles.default_split.as_ref().unwrap();
    let parts = split.assign(&angles.names).unwrap();
    assert!(split.items_of(0).contains(&"LThorax") && split.items_of(1).contains(&"LKnee"));
    assert!(parts.columns.iter().all(|c| !c.is_empty()));
    assert!(angles.format.check_output(OutputKind::Bvh).is_err());
    assert!(angles.format.check_output(OutputKind::C3d).is_err());

    let markers = read_recording(
        &path,
        &ReadOptions {
            c3d: C3dContent::Markers,
            ..opts.clone()
        },
    )
    .unwrap();
    assert_eq!(markers.kind, RecordingKind::C3dMarkers);
    assert!(markers.names.iter().any(|n| n == "PELVIS.vyaw"));
    assert!(markers.names.iter().any(|n| n == "LKNE.x"));
    assert!(
        (markers.frame_time - 0.1).abs() < 1e-6,
        "100 Hz every 10th frame"
    );
    let split = markers.default_split.as_ref().unwrap();
    let parts = split.assign(&markers.names).unwrap();
    assert!(parts.columns.iter().all(|c| !c.is_empty()));
    markers.format.check_columns(&markers.names).unwrap();
    // The training frames written as C3D are the file's own marker positions (lab frame).
    let out = dir.join("markers.c3d");
    write_frames(
        &out,
        &markers.format,
        &markers.names,
        markers.frame_time,
        &markers.values,
    )
    .unwrap();
    let back = read_c3d_file(&out).unwrap();
    let original = read_c3d_file(&path).unwrap();
    let Format::C3dMarkers { layout, .. } = &markers.format else {
        panic!("marker format")
    };
    assert_eq!(back.points.labels, layout.markers);
    assert_eq!(back.points.n_frames, markers.frames());
    assert!((back.points.rate - 10.0).abs() < 1e-4);
    let first = markers
        .notes
        .iter()
        .find_map(|n| n.split("kept frames ").nth(1))
        .and_then(|s| s.split('–').next())
        .map_or(0, |s| s.parse::<usize>().unwrap());
    let (mut worst, mut compared): (f64, usize) = (0.0, 0);
    for (k, label) in layout.markers.iter().enumerate() {
        let j = original.points.index_of(label).unwrap();
        for t in 0..markers.frames() {
            let (Some(a), Some(b)) = (
                back.points.get(t, k),
                original.points.get(10 * (first + t), j),
            ) else {
                continue;
            };
            compared += 1;
            for c in 0..3 {
                worst = worst.max(f64::from((a.xyz[c] - b.xyz[c]).abs()));
            }
        }
    }
    assert!(
        compared > 30 * markers.frames(),
        "{compared} samples compared"
    );
    assert!(
        worst < 0.01,
        "written markers are {worst} mm from the recording's"
    );
    // Read back as a recording: the same columns.
    let again = read_recording(&out, &ReadOptions::default()).unwrap();
    assert_eq!(again.kind, RecordingKind::C3dMarkers);
    assert_eq!(again.names, markers.names);
}

#[cfg(workspace_data)]
#[test]
fn c3d_files_without_motion_say_so() {
    for name in [
        "biomdp_kistler_COP_int16.c3d",
        "skinematics_LeftFoot-marche01_imu_analog.c3d",
    ] {
        let e = read_recording(&data(name), &ReadOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(name) && msg.contains("marker"), "{msg}");
        let e = read_recording(
            &data(name),
            &ReadOptions {
                c3d: C3dContent::Angles,
                ..ReadOptions::default()
            },
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("no Plug-in Gait angle outputs"),
            "{e}"
        );
    }
}

#[test]
fn csv_cells_are_checked_at_read_time_naming_file_row_and_column() {
    let dir = tmp("csv");
    let f = dir.join("huge.csv");
    for (text, says) in [
        (
            "x,y\n1,2\n3,1e308\n",
            "line 3: data row 2, column `y`: `1e308` is beyond",
        ),
        (
            "x,y\n1,2\n3,nan\n",
            "line 3: data row 2, column `y`: `nan` is not finite",
        ),
        (
            "x,y\n# comment\n1,2\n-inf,1\n",
            "line 4: data row 2, column `x`: `-inf` is not finite",
        ),
        (
            "x,y\n1,abc\n",
            "line 2: data row 1, column `y`: `abc` is not a number",
        ),
    ] {
        std::fs::write(&f, text).unwrap();
        let e = read_recording(&f, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&f.display().to_string()), "{e}");
        assert!(e.contains(says), "{text:?}: {e}");
    }
    // A byte-order mark is not part of the first column's name.
    std::fs::write(&f, "\u{feff}x,y\n1,2\n2,3\n").unwrap();
    let rec = read_recording(&f, &ReadOptions::default()).unwrap();
    assert_eq!(rec.names, ["x", "y"]);
    // Two files: one sequence each; other columns are an error naming the file.
    let g = dir.join("other.csv");
    std::fs::write(&g, "x,z\n1,2\n").unwrap();
    let e = read_recordings(&[f.clone(), g.clone()], &ReadOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("other.csv") && e.to_string().contains("`z`"),
        "{e}"
    );
    std::fs::write(&g, "x,y\n1,2\n5,5\n7,1\n").unwrap();
    let two = read_recordings(&[f, g], &ReadOptions::default()).unwrap();
    assert_eq!(two.sequence_lengths, [2, 3]);
}

#[cfg(workspace_data)]
#[test]
fn a_failed_write_leaves_an_existing_file_as_it_was() {
    let dir = tmp("write");
    let rec = read_recording(&data("bvhtoolbox_mocapbank.bvh"), &ReadOptions::default()).unwrap();
    let out = dir.join("out.c3d");
    std::fs::write(&out, "precious").unwrap();
    // BVH data cannot be written as C3D: refused before anything is written.
    let e = write_frames(&out, &rec.format, &rec.names, rec.frame_time, &rec.values).unwrap_err();
    assert!(e.to_string().contains("write .bvh or .csv instead"), "{e}");
    // Values that do not fit the columns fail while encoding.
    let bvh_out = dir.join("out.bvh");
    std::fs::write(&bvh_out, "precious").unwrap();
    let mut bad = rec.values.clone();
    bad[3] = f64::NAN;
    assert!(write_frames(&bvh_out, &rec.format, &rec.names, rec.frame_time, &bad).is_err());
    for p in [&out, &bvh_out] {
        assert_eq!(std::fs::read_to_string(p).unwrap(), "precious");
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        2,
        "no temporary file left"
    );
}
