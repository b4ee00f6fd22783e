//! Marker trajectories as training data: model outputs left aside, pelvis root, gaps,
//! trimming, the default split, and generated markers written to C3D and read back.
#![allow(clippy::needless_range_loop)] // index loops over 3-vectors read best here
#![cfg(workspace_data)] // every test here reads ../data (see build.rs)

use io_mocap::c3d::markers::{
    GapFill, LongGaps, MarkerNote, MarkerOptions, MarkerRoot, marker_data, marker_labels,
    markers_c3d,
};
use io_mocap::c3d::{C3d, Processor, Storage, read_c3d, write_c3d};
use io_mocap::parts::{LOWER, UPPER};

fn treadmill() -> C3d {
    read_c3d(
        &std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../data/gaitalytics_treadmill_walk_events.c3d"
        ))
        .unwrap(),
    )
    .unwrap()
}

fn point(c: &C3d, label: &str) -> usize {
    c.points.index_of(label).unwrap()
}

#[test]
fn markers_without_model_outputs_relative_to_the_pelvis() {
    let c = treadmill();
    let labels: Vec<String> = marker_labels(&c).into_iter().map(|(_, l)| l).collect();
    for m in [
        "LASI", "RASI", "LPSI", "RPSI", "LKNE", "RTOE", "C7", "LLEK", "XIPH",
    ] {
        assert!(labels.iter().any(|l| l == m), "{m} missing from {labels:?}");
    }
    for out in ["LKneeAngles", "LHipAngles", "PELO", "LFEA"] {
        assert!(!labels.iter().any(|l| l == out), "{out} is a model output");
    }
    let md = marker_data(&c, &MarkerOptions::default()).unwrap();
    assert!(matches!(&md.root, MarkerRoot::Pelvis { left, .. } if left == "LASIS"));
    let d = &md.data;
    assert_eq!(
        &d.names()[..7],
        [
            "PELVIS.pz",
            "PELVIS.vx",
            "PELVIS.vy",
            "PELVIS.vyaw",
            "PELVIS.ex",
            "PELVIS.ey",
            "PELVIS.ez"
        ]
    );
    assert!(d.column_index("LKNE.x").is_some());
    // In the pelvis frame (x forward, y left, z up) the ASIS sit left and right of the origin
    // at a constant half width (a rigid segment: soft tissue moves them a few mm).
    let MarkerRoot::Pelvis { left, right, .. } = &md.root else {
        unreachable!()
    };
    let ly = d.column(d.column_index(&format!("{left}.y")).unwrap());
    let ry = d.column(d.column_index(&format!("{right}.y")).unwrap());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&ly) > 50.0 && (mean(&ly) + mean(&ry)).abs() < 1e-6,
        "{}",
        mean(&ly)
    );
    assert!(ly.iter().all(|v| (v - mean(&ly)).abs() < 5.0));
    // Heads are above the pelvis and feet below it.
    let z = |m: &str| mean(&d.column(d.column_index(&format!("{m}.z")).unwrap()));
    assert!(
        z("C7") > 300.0 && z("LTOE") < -500.0,
        "{} {}",
        z("C7"),
        z("LTOE")
    );
    // The split by marker-set names.
    let split = md.split();
    assert_eq!(split.part_of("PELVIS"), Some(LOWER));
    assert_eq!(split.part_of("LKNE"), Some(LOWER));
    assert_eq!(split.part_of("C7"), Some(UPPER));
    assert_eq!(split.part_of("XIPH"), Some(UPPER));
    assert_eq!(split.part_of("LLEK"), Some(LOWER));
    assert_eq!(split.part_of("RMT2"), Some(LOWER));
    let parts = split.assign(d.names()).unwrap();
    assert_eq!(parts.columns[0].len() + parts.columns[1].len(), d.columns());
    // The inverse gives the lab positions of the file back.
    let lab = md.to_lab(d, &d.start()).unwrap();
    let knee = md.markers.iter().position(|m| m == "LKNE").unwrap();
    for t in [0, 300, d.frames() - 1] {
        let f = md.first_frame + t;
        if let Some(s) = c.points.get(f, point(&c, "LKNE")) {
            for k in 0..3 {
                assert!(
                    (lab[t][knee][k] - s.xyz[k] as f64).abs() < 1e-6,
                    "frame {f}"
                );
            }
        }
    }
}

/// The treadmill file with `label` missing in `frames`.
fn with_gap(label: &str, frames: std::ops::Range<usize>) -> (C3d, C3d) {
    let c = treadmill();
    let mut g = c.clone();
    let p = point(&g, label);
    for f in frames {
        g.points.samples[f * g.points.n_points + p] = None;
    }
    (c, g)
}

#[test]
fn short_gaps_are_interpolated_and_reported() {
    // 5 frames (0.05 s at 100 Hz) of the left knee marker removed.
    let (c, g) = with_gap("LKNE", 400..405);
    let truth: Vec<[f32; 3]> = (400..405)
        .map(|f| c.points.get(f, point(&c, "LKNE")).unwrap().xyz)
        .collect();
    for (fill, tol) in [(GapFill::Cubic, 3.0), (GapFill::Linear, 10.0)] {
        let md = marker_data(
            &g,
            &MarkerOptions {
                fill,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(md.notes.iter().any(|n| matches!(n, MarkerNote::Filled { marker, gaps: 1, frames: 5 } if marker == "LKNE")), "{:?}", md.notes);
        let lab = md.to_lab(&md.data, &md.data.start()).unwrap();
        let m = md.markers.iter().position(|x| x == "LKNE").unwrap();
        for (i, f) in (400..405).enumerate() {
            let t = f - md.first_frame;
            let err: f64 = (0..3)
                .map(|k| (lab[t][m][k] - truth[i][k] as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(err < tol, "{fill:?} frame {f}: {err} mm");
        }
    }
}

#[test]
fn long_gaps_trim_or_leave_the_marker_out() {
    // 300 frames (3 s) of the right toe marker missing in the middle.
    let (_, g) = with_gap("RTOE", 300..600);
    let auto = marker_data(&g, &MarkerOptions::default()).unwrap();
    // The longest complete run (frames 600–1205) covers more than half: trimmed, kept.
    assert!(auto.markers.iter().any(|m| m == "RTOE"));
    assert!(
        auto.notes
            .iter()
            .any(|n| matches!(n, MarkerNote::Trimmed { first: 600, .. })),
        "{:?}",
        auto.notes
    );
    let out = marker_data(
        &g,
        &MarkerOptions {
            long_gaps: LongGaps::LeaveOut,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!out.markers.iter().any(|m| m == "RTOE"));
    assert!(
        out.notes
            .iter()
            .any(|n| matches!(n, MarkerNote::LeftOut { marker, missing: 300 } if marker == "RTOE"))
    );
    assert!(out.data.frames() > auto.data.frames());
    // Missing in most frames: Auto leaves it out instead of trimming to almost nothing.
    let (_, g) = with_gap("RTOE", 100..1100);
    let auto = marker_data(&g, &MarkerOptions::default()).unwrap();
    assert!(!auto.markers.iter().any(|m| m == "RTOE"));
    for n in &auto.notes {
        assert!(!n.to_string().is_empty());
    }
}

#[test]
fn without_pelvis_markers_the_root_is_the_centroid() {
    let mut c = treadmill();
    for l in c.points.labels.iter_mut() {
        if [
            "LASI", "RASI", "LPSI", "RPSI", "LASIS", "RASIS", "LPSIS", "RPSIS",
        ]
        .contains(&l.as_str())
        {
            l.insert(0, 'X');
        }
    }
    let md = marker_data(&c, &MarkerOptions::default()).unwrap();
    assert_eq!(md.root, MarkerRoot::Centroid);
    assert!(md.notes.contains(&MarkerNote::CentroidRoot));
    assert_eq!(
        &md.data.names()[..3],
        ["CENTROID.pz", "CENTROID.vx", "CENTROID.vy"]
    );
    let lab = md.to_lab(&md.data, &md.data.start()).unwrap();
    let m = md.markers.iter().position(|x| x == "LKNE").unwrap();
    let s = c
        .points
        .get(md.first_frame + 10, point(&c, "LKNE"))
        .unwrap();
    assert!((lab[10][m][0] - s.xyz[0] as f64).abs() < 1e-6);
}

#[test]
fn generated_markers_are_written_as_c3d_and_read_back() {
    let md = marker_data(&treadmill(), &MarkerOptions::default()).unwrap();
    // "Generated" data: the recording's own rows, slightly changed.
    let mut values = md.data.values().to_vec();
    for v in values.iter_mut().skip(7).step_by(11) {
        *v += 1.0;
    }
    let generated = io_mocap::motion::MotionData::new(
        md.data.names().to_vec(),
        md.data.frame_time(),
        values,
        md.data.start(),
    )
    .unwrap();
    let lab = md.to_lab(&generated, &generated.start()).unwrap();
    let frames: Vec<Vec<Option<[f64; 3]>>> = lab
        .iter()
        .map(|f| f.iter().map(|&x| Some(x)).collect())
        .collect();
    let c3d = markers_c3d(&md.markers, &frames, 100.0, "mm").unwrap();
    for (p, s) in [
        (Processor::Intel, Storage::Float),
        (Processor::Mips, Storage::Int16),
    ] {
        let back = read_c3d(&write_c3d(&c3d, p, s).unwrap()).unwrap();
        assert_eq!(back.points.labels, md.markers);
        assert_eq!((back.points.n_frames, back.points.rate), (lab.len(), 100.0));
        let tol = if s == Storage::Float { 1e-3 } else { 0.1 };
        for t in [0, lab.len() / 2] {
            for (m, x) in lab[t].iter().enumerate() {
                let y = back.points.get(t, m).unwrap().xyz;
                assert!(
                    (0..3).all(|k| (x[k] - y[k] as f64).abs() < tol),
                    "{p:?} {s:?}"
                );
            }
        }
        // Read as markers again: the same layout.
        let again = marker_data(&back, &MarkerOptions::default()).unwrap();
        assert_eq!(again.data.names(), md.data.names());
    }
    assert!(markers_c3d(&md.markers, &[vec![None]], 100.0, "mm").is_err());
}
