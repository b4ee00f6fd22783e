//! Reader errors: line, column and what was expected.
#![allow(clippy::needless_range_loop)] // index loops over 3-vectors read best here

use io_mocap::bvh::{BvhError, Channel, read_bvh};
use io_mocap::rotation::{Axis, EulerOrder};

const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\n  JOINT Left Leg\n  {\n    OFFSET 1 -2 0\n    CHANNELS 3 Xrotation Zrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -3 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n1 2 3 10 20 30 1 2 3\n4 5 6 40 50 60 4 5 6\n";

#[test]
fn small_file_parses() {
    let b = read_bvh(SMALL.as_bytes()).unwrap();
    let sk = b.skeleton();
    assert_eq!(sk.joints.len(), 2);
    assert_eq!(sk.joints[1].name, "Left Leg");
    assert_eq!(sk.joints[1].parent, Some(0));
    assert_eq!(sk.joints[1].first_channel, 6);
    assert_eq!(sk.joints[0].rotation_order(), Some(EulerOrder::YXZ));
    assert_eq!(sk.joints[1].rotation_order(), Some(EulerOrder::XZY));
    assert_eq!(sk.joints[1].channels[1], Channel::Rotation(Axis::Z));
    assert_eq!(sk.joints[1].end_site, Some([0.0, -3.0, 0.0]));
    assert_eq!(
        b.frame(1),
        &[4.0, 5.0, 6.0, 40.0, 50.0, 60.0, 4.0, 5.0, 6.0]
    );
}

#[test]
fn any_whitespace_and_line_ends() {
    let crlf = SMALL.replace('\n', "\r\n");
    let cr = SMALL.replace('\n', "\r");
    let mixed: String = SMALL
        .split('\n')
        .enumerate()
        .map(|(i, l)| format!("{l}{}", if i % 2 == 0 { "\r\n" } else { "\n" }))
        .collect();
    let tabs = SMALL.replace("  ", "\t \t");
    let reference = read_bvh(SMALL.as_bytes()).unwrap();
    for v in [crlf, cr, mixed, tabs] {
        assert_eq!(read_bvh(v.as_bytes()).unwrap(), reference);
    }
}

fn err(text: &str) -> BvhError {
    read_bvh(text.as_bytes()).unwrap_err()
}

#[test]
fn errors_say_where_and_what() {
    let e = err(&SMALL.replace("OFFSET 1 -2 0", "OFFSET 1 x 0"));
    match &e {
        BvhError::Unexpected {
            line,
            column,
            expected,
            found,
        } => {
            assert_eq!((*line, *column), (8, 14));
            assert!(expected.contains("number"));
            assert_eq!(found, "`x`");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        e.to_string()
            .starts_with("line 8, column 14: expected a number")
    );

    let e = err(&SMALL.replace(
        "Xrotation Zrotation Yrotation",
        "Xrotation Zrotation Wrotation",
    ));
    assert!(
        matches!(
            e,
            BvhError::Unexpected {
                line: 9,
                column: 36,
                ..
            }
        ),
        "{e}"
    );

    let e = err(&SMALL.replace("HIERARCHY", "HIERARCHIE"));
    assert!(
        matches!(
            e,
            BvhError::Unexpected {
                line: 1,
                column: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn frame_and_channel_mismatches_are_errors() {
    // Frames says 3 but 2 lines follow.
    let e = err(&SMALL.replace("Frames: 2", "Frames: 3"));
    assert!(e.to_string().contains("ends after 2 frames"), "{e}");
    // Frames says 1 but 2 lines follow.
    let e = err(&SMALL.replace("Frames: 2", "Frames: 1"));
    assert!(
        matches!(
            e,
            BvhError::Invalid {
                line: 20,
                column: 1,
                ..
            }
        ),
        "{e}"
    );
    // A value missing on one line.
    let e = err(&SMALL.replace("4 5 6 40", "4 5 40"));
    assert!(e.to_string().contains("frame 2 has 8 values"), "{e}");
    // An extra value.
    let e = err(&SMALL.replace("1 2 3 10", "1 2 3 0 10"));
    assert!(matches!(e, BvhError::Invalid { line: 19, .. }), "{e}");
    // Truncated anywhere in the hierarchy.
    for cut in [5, 30, 100, 200, 250] {
        assert!(read_bvh(&SMALL.as_bytes()[..cut]).is_err());
    }
}

#[test]
fn invalid_values_are_errors() {
    assert!(
        err(&SMALL.replace("Frame Time: 0.04", "Frame Time: 0"))
            .to_string()
            .contains("not positive")
    );
    assert!(
        err(&SMALL.replace("4 5 6 40", "4 5 inf 40"))
            .to_string()
            .contains("not finite")
    );
    assert!(
        err(&SMALL.replace("CHANNELS 3", "CHANNELS 7"))
            .to_string()
            .contains("at most 6")
    );
    assert!(
        err(&SMALL.replace(
            "Xrotation Zrotation Yrotation",
            "Xrotation Zrotation Xrotation"
        ))
        .to_string()
        .contains("twice")
    );
    assert!(
        err(&SMALL.replace("Frames: 2", "Frames: -2"))
            .to_string()
            .contains("non-negative integer")
    );
    // A huge frame count does not allocate: it fails at the end of the data.
    assert!(
        err(&SMALL.replace("Frames: 2", "Frames: 18446744073709551615"))
            .to_string()
            .contains("overflows")
    );
    let e = err(&SMALL.replace("Frames: 2", "Frames: 100000000000"));
    assert!(e.to_string().contains("ends after 2 frames"), "{e}");
}
