//! `cgpdm generate --switch FRAME:SPEC`: couplings that change during a roll-out (issue 19,
//! item 7), driven as a user would: the built binary on a small two-part CSV written here.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_cgpdm");

fn workdir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("switch-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the cgpdm binary runs")
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "cgpdm {args:?} failed: {err}");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit status 1 and one `cgpdm: error:` line (no panic); returns the line.
fn fails(args: &[&str]) -> String {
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

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Two coupled parts of two columns each (b at twice a's frequency, locked to it), 60 frames.
fn fit(dir: &Path) -> PathBuf {
    let csv = dir.join("data.csv");
    let mut text = String::from("a1,a2,b1,b2\n");
    for t in 0..60 {
        let w = 2.0 * std::f64::consts::PI * t as f64 / 20.0;
        let e = 0.01 * ((t * 37 % 11) as f64 - 5.0);
        text.push_str(&format!(
            "{},{},{},{}\n",
            w.sin() + e,
            w.cos() - e,
            (2.0 * w + 1.0).sin() + e,
            (2.0 * w + 1.0).cos()
        ));
    }
    std::fs::write(&csv, text).unwrap();
    let model = dir.join("model.json");
    ok(&[
        "fit",
        s(&csv),
        "--part",
        "a=a1,a2",
        "--part",
        "b=b1,b2",
        "--latent",
        "2",
        "--iterations",
        "25",
        "--quiet",
        "-o",
        s(&model),
    ]);
    model
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn switch_writes_output_keeps_the_frames_before_and_rejects_bad_schedules() {
    let dir = workdir("generate");
    let model = fit(&dir);
    let generate = |out: &Path, lat: &Path, extra: &[&str]| {
        let mut args = vec![
            "generate",
            s(&model),
            "--frames",
            "40",
            "-o",
            s(out),
            "--latents",
            s(lat),
        ];
        args.extend(extra);
        ok(&args)
    };
    let (plain, plain_lat) = (dir.join("plain.csv"), dir.join("plain-lat.csv"));
    let (sw, sw_lat) = (dir.join("switched.csv"), dir.join("switched-lat.csv"));
    generate(&plain, &plain_lat, &["--coupling", "scale=2"]);
    let out = generate(
        &sw,
        &sw_lat,
        &[
            "--coupling",
            "scale=2",
            "--switch",
            "15:decoupled",
            "--switch",
            "25:scale=10",
        ],
    );
    assert!(out.contains("wrote 40"), "{out}");
    assert!(out.contains("15:decoupled, 25:scale=10"), "{out}");
    let (p, q) = (lines(&plain), lines(&sw));
    let (pl, ql) = (lines(&plain_lat), lines(&sw_lat));
    // Header + 40 frames each.
    assert_eq!(p.len(), 41);
    assert_eq!(q.len(), 41);
    // The frames before the switch are those of the run without it (line 0 is the header).
    assert_eq!(p[..16], q[..16]);
    assert_eq!(pl[..16], ql[..16]);
    // And the switch changes what follows.
    assert_ne!(pl[16..], ql[16..]);

    // Switching to the setting already in force changes nothing.
    let (same, same_lat) = (dir.join("same.csv"), dir.join("same-lat.csv"));
    generate(
        &same,
        &same_lat,
        &["--coupling", "scale=2", "--switch", "10:scale=2"],
    );
    assert_eq!(lines(&same), p);

    // Bad schedules: one clear line naming the flag and the value; nothing written.
    let bad = dir.join("bad.csv");
    let err = |extra: &[&str]| {
        let mut args = vec!["generate", s(&model), "--frames", "40", "-o", s(&bad)];
        args.extend(extra);
        let e = fails(&args);
        assert!(!bad.exists(), "{e}");
        e
    };
    let e = err(&["--switch", "40:decoupled"]);
    assert!(
        e.contains("--switch `40:decoupled`") && e.contains("40"),
        "{e}"
    );
    let e = err(&["--switch", "20:decoupled", "--switch", "10:learned"]);
    assert!(
        e.contains("--switch `10:learned`") && e.contains("increase"),
        "{e}"
    );
    let e = err(&["--switch", "20:decoupled", "--switch", "20:learned"]);
    assert!(e.contains("increase"), "{e}");
    let e = err(&["--switch", "decoupled"]);
    assert!(
        e.contains("--switch `decoupled`") && e.contains("FRAME:SPEC"),
        "{e}"
    );
    let e = err(&["--switch", "x:decoupled"]);
    assert!(e.contains("`x` is not a whole number"), "{e}");
    let e = err(&["--switch", "10:bogus"]);
    assert!(
        e.contains("--switch `10:bogus`") && e.contains("unknown coupling"),
        "{e}"
    );
    let e = err(&["--switch", "10:a,b=0;b,b=0"]);
    assert!(
        e.contains("--switch") && e.contains("cuts every expert"),
        "{e}"
    );
}
