//! Helpers of the command-line tests that drive the built binary on a small two-part CSV.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built `cgpdm` binary.
pub const BIN: &str = env!("CARGO_BIN_EXE_cgpdm");

/// A fresh folder `<group>-<test>-<pid>` under the target's tmp folder.
pub fn workdir(group: &str, test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("{group}-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the binary.
pub fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the cgpdm binary runs")
}

/// Runs the binary, which must succeed; returns its standard output.
pub fn ok(args: &[&str]) -> String {
    ok_with_stderr(args).0
}

/// Runs the binary, which must succeed; returns its standard output and error.
pub fn ok_with_stderr(args: &[&str]) -> (String, String) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "cgpdm {args:?} failed: {err}");
    (String::from_utf8_lossy(&o.stdout).into_owned(), err)
}

/// Exit status 1 and one `cgpdm: error:` line (no panic); returns the line.
pub fn fails(args: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "cgpdm {args:?}: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    assert!(lines[0].starts_with("cgpdm: error: "), "{err}");
    lines[0].to_string()
}

/// A path as text.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A CSV `name` in `dir` of two coupled parts of two columns each, `n` frames: a1, a2 a
/// sinusoid of period 20 frames, b1, b2 one at twice its frequency, `phase` ahead (locked to it).
pub fn two_part_csv(dir: &Path, name: &str, n: usize, phase: f64) -> PathBuf {
    let csv = dir.join(name);
    let mut text = String::from("a1,a2,b1,b2\n");
    for t in 0..n {
        let w = 2.0 * std::f64::consts::PI * t as f64 / 20.0;
        let e = 0.01 * ((t * 37 % 11) as f64 - 5.0);
        text.push_str(&format!(
            "{},{},{},{}\n",
            w.sin() + e,
            w.cos() - e,
            (2.0 * w + phase).sin() + e,
            (2.0 * w + phase).cos()
        ));
    }
    std::fs::write(&csv, text).unwrap();
    csv
}

/// Two coupled parts of two columns each ([`two_part_csv`], 60 frames, phase 1) in
/// `data.csv`, fitted by 25 iterations ([`fit_two_parts`]) into `model.json`.
pub fn fit(dir: &Path) -> PathBuf {
    let csv = two_part_csv(dir, "data.csv", 60, 1.0);
    let model = dir.join("model.json");
    fit_two_parts(&csv, &model, 25);
    model
}

/// Fits a CSV with columns a1, a2, b1, b2 as parts a and b of latent dimension 2 with
/// `iterations` SCG iterations into `model`.
pub fn fit_two_parts(csv: &Path, model: &Path, iterations: usize) {
    fit_two_parts_with(csv, model, iterations, &[]);
}

/// [`fit_two_parts`] with the `fit` options `extra` too.
pub fn fit_two_parts_with(csv: &Path, model: &Path, iterations: usize, extra: &[&str]) {
    let iterations = iterations.to_string();
    let mut args = vec![
        "fit",
        s(csv),
        "--part",
        "a=a1,a2",
        "--part",
        "b=b1,b2",
        "--latent",
        "2",
        "--iterations",
        &iterations,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    args.extend(["-o", s(model)]);
    ok(&args);
}

/// The lines of a text file.
pub fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}
