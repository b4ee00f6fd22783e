//! `cgpdm generate --drive PART=RECORDING`: conditional generation (issue 20, item 6), driven as
//! a user would: the built binary on a small two-part CSV written here.

mod common;

use std::path::Path;

use common::{fails, fit, lines, ok, s};

/// The frames of a generated CSV (header dropped) as numbers.
fn frames(path: &Path) -> Vec<Vec<f64>> {
    lines(path)
        .iter()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Mean squared difference of columns `cols` over frames `from..to`.
fn mse(
    a: &[Vec<f64>],
    b: &[Vec<f64>],
    cols: std::ops::Range<usize>,
    from: usize,
    to: usize,
) -> f64 {
    let mut sum = 0.0;
    for t in from..to {
        for c in cols.clone() {
            sum += (a[t][c] - b[t][c]).powi(2);
        }
    }
    sum / ((to - from) * cols.len()) as f64
}

#[test]
fn a_part_driven_by_its_recording_pulls_the_other_onto_the_recording() {
    let dir = common::workdir("drive", "recording");
    let model = fit(&dir);
    let data = dir.join("data.csv");
    let training = frames(&data);
    // The recording: the training frames from frame 7 on. Under `a-drives-b` part b follows
    // part a's expert. Free, a (and so b) runs from the training start, 7 frames behind the
    // recording; driven, a follows the recording (its latents inferred frame by frame) and b
    // is pulled onto the recorded phase.
    let shifted = dir.join("shifted.csv");
    let mut text = lines(&data)[..1].join("\n");
    for l in &lines(&data)[8..] {
        text.push('\n');
        text.push_str(l);
    }
    text.push('\n');
    std::fs::write(&shifted, text).unwrap();
    let target: Vec<Vec<f64>> = training[7..].to_vec();
    let (driven, free) = (dir.join("driven.csv"), dir.join("free.csv"));
    let setting = ["--coupling", "a-drives-b", "--frames", "53"];
    let drive = format!("a={}", s(&shifted));
    let mut args = vec!["generate", s(&model), "--drive", &drive, "-o", s(&driven)];
    args.extend(setting);
    let out = ok(&args);
    assert!(out.contains("wrote 53"), "{out}");
    let mut args = vec!["generate", s(&model), "-o", s(&free)];
    args.extend(setting);
    ok(&args);
    let (d, f) = (frames(&driven), frames(&free));
    assert_eq!(d.len(), 53);
    // Part a reproduces its recording (the observation GP at the inferred latents).
    let a_err = mse(&d, &target, 0..2, 0, 53);
    assert!(a_err < 1e-2, "part a against its recording: {a_err}");
    // Part b, after the first frames: nearer the recording's b when a is driven.
    let (e_driven, e_free) = (mse(&d, &target, 2..4, 5, 53), mse(&f, &target, 2..4, 5, 53));
    eprintln!("part b against the recording, frames 5-53: driven {e_driven:.4}, free {e_free:.4}");
    assert!(
        e_driven < 0.25 * e_free,
        "driven {e_driven} vs free {e_free}"
    );

    // Both parts start from the recording by default; from the training start, b has to be
    // pulled there first, and with the learned coupling (b mostly its own) it is not.
    let (rec_start, train_start) = (dir.join("rec_start.csv"), dir.join("train_start.csv"));
    ok(&[
        "generate",
        s(&model),
        "--drive",
        &drive,
        "--frames",
        "53",
        "-o",
        s(&rec_start),
    ]);
    ok(&[
        "generate",
        s(&model),
        "--drive",
        &drive,
        "--drive-start",
        "training",
        "--frames",
        "53",
        "-o",
        s(&train_start),
    ]);
    let (e_rec, e_train) = (
        mse(&frames(&rec_start), &target, 2..4, 0, 53),
        mse(&frames(&train_start), &target, 2..4, 0, 53),
    );
    eprintln!(
        "part b, learned coupling: start from the recording {e_rec:.4}, from training {e_train:.4}"
    );
    assert!(e_rec < 0.5 * e_train, "{e_rec} vs {e_train}");

    // A drive shorter than --frames shortens the roll-out, with a note.
    let short = dir.join("short.csv");
    let mut text = lines(&data)[..31].join("\n");
    text.push('\n');
    std::fs::write(&short, text).unwrap();
    let out_short = dir.join("out_short.csv");
    let drive_short = format!("a={}", s(&short));
    let out = ok(&[
        "generate",
        s(&model),
        "--drive",
        &drive_short,
        "-o",
        s(&out_short),
    ]);
    assert!(out.contains("wrote 30"), "{out}");
    assert_eq!(frames(&out_short).len(), 30);
    let skipped = dir.join("out_skip.csv");
    let out = ok(&[
        "generate",
        s(&model),
        "--drive",
        &drive_short,
        "--drive-skip",
        "10",
        "-o",
        s(&skipped),
    ]);
    assert!(out.contains("wrote 20"), "{out}");
}

#[test]
fn bad_drives_are_one_error_line_and_nothing_is_written() {
    let dir = common::workdir("drive", "errors");
    let model = fit(&dir);
    let data = dir.join("data.csv");
    let out = dir.join("out.csv");
    let drive = format!("a={}", s(&data));
    let e = fails(&["generate", s(&model), "--drive", "a", "-o", s(&out)]);
    assert!(
        e.contains("--drive a") && e.contains("PART=RECORDING"),
        "{e}"
    );
    let bad_part = format!("c={}", s(&data));
    let e = fails(&["generate", s(&model), "--drive", &bad_part, "-o", s(&out)]);
    assert!(e.contains("--drive c=") && e.contains('c'), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--drive",
        &drive,
        "--drive",
        &drive,
        "-o",
        s(&out),
    ]);
    assert!(e.contains("driven twice"), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--drive",
        &drive,
        "--stochastic",
        "-o",
        s(&out),
    ]);
    assert!(e.contains("--stochastic"), "{e}");
    // A recording without the part's columns.
    let other = dir.join("other.csv");
    std::fs::write(&other, "x1,x2\n0,1\n1,0\n0,1\n1,0\n").unwrap();
    let drive_other = format!("a={}", s(&other));
    let e = fails(&[
        "generate",
        s(&model),
        "--drive",
        &drive_other,
        "-o",
        s(&out),
    ]);
    assert!(e.contains("no column a1"), "{e}");
    let missing = format!("a={}", s(&dir.join("missing.csv")));
    let e = fails(&["generate", s(&model), "--drive", &missing, "-o", s(&out)]);
    assert!(e.contains("missing.csv"), "{e}");
    assert!(!out.exists(), "nothing is written on an error");
}
