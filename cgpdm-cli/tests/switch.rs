//! `cgpdm generate --switch FRAME:SPEC`: couplings that change during a roll-out (issue 19,
//! item 7), driven as a user would: the built binary on a small two-part CSV written here.

mod common;

use std::path::Path;

use common::{fails, fit, lines, ok, s};

#[test]
fn switch_writes_output_keeps_the_frames_before_and_rejects_bad_schedules() {
    let dir = common::workdir("switch", "generate");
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
