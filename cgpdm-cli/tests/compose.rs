//! `cgpdm extract` and `cgpdm compose` (issue 20, items 1, 2 and 4), driven as a user would:
//! parts of two models fitted on two small CSV recordings, put together on a third.

mod common;

use common::{fails, fit_two_parts, ok, s};

/// The number after `key` in `text` (`objective -12.3` → -12.3).
fn number_after(text: &str, key: &str) -> f64 {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("no `{key}` in {text}"))
        + key.len();
    text[at..]
        .trim_start()
        .split(|c: char| !(c.is_ascii_digit() || "+-.e".contains(c)))
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn a_separate_models_parts_compose_back_into_it() {
    let dir = common::workdir("compose", "separate");
    let data = common::two_part_csv(&dir, "data.csv", 60, 1.0);
    let model = dir.join("separate.json");
    common::fit_two_parts_with(&data, &model, 20, &["--mode", "separate"]);
    let (pa, pb) = (dir.join("a.json"), dir.join("b.json"));
    let out = ok(&["extract", s(&model), "a", "-o", s(&pa)]);
    assert!(
        out.contains("extracted part `a`") && out.contains("2 columns"),
        "{out}"
    );
    ok(&["extract", s(&model), "1", "-o", s(&pb)]);
    let composed = dir.join("composed.json");
    let out = ok(&["compose", s(&pa), s(&pb), "-o", s(&composed)]);
    let want = number_after(
        &ok(&["inspect", s(&model)]),
        "objective (negative log posterior):",
    );
    let got = number_after(&out, "objective");
    assert!(
        (got - want).abs() <= 1e-3,
        "composed {got}, separate model {want}: {out}"
    );
    let inspected = ok(&["inspect", s(&composed)]);
    assert_eq!(
        number_after(&inspected, "objective (negative log posterior):").to_bits(),
        want.to_bits(),
        "{inspected}"
    );
    let motion = dir.join("motion.csv");
    ok(&["generate", s(&composed), "--frames", "30", "-o", s(&motion)]);
    assert_eq!(common::lines(&motion).len(), 31);
}

#[test]
fn parts_of_two_models_compose_on_a_clip_and_the_composition_generates() {
    let dir = common::workdir("compose", "clip");
    let (first, second) = (dir.join("first.json"), dir.join("second.json"));
    fit_two_parts(
        &common::two_part_csv(&dir, "first.csv", 60, 1.0),
        &first,
        20,
    );
    fit_two_parts(
        &common::two_part_csv(&dir, "second.csv", 60, 2.0),
        &second,
        20,
    );
    let (pa, pb) = (dir.join("a.json"), dir.join("b.json"));
    ok(&["extract", s(&first), "a", "-o", s(&pa)]);
    ok(&["extract", s(&second), "b", "-o", s(&pb)]);
    let clip = common::two_part_csv(&dir, "clip.csv", 40, 1.5);
    let composed = dir.join("composed.json");
    // Only the cross couplings, the clip's latents as inferred.
    let held = dir.join("held.json");
    let (_, err) = common::ok_with_stderr(&[
        "compose",
        s(&pa),
        s(&pb),
        "--fit-couplings",
        s(&clip),
        "--clip-latents",
        "inferred",
        "-o",
        s(&held),
    ]);
    assert!(
        err.contains("(6 free parameters, the primitives' kernels held)"),
        "{err}"
    );
    assert!(ok(&["inspect", s(&held)]).contains("6 free parameters"));
    // The default: the clip's latents learned with them.
    let (out, err) = common::ok_with_stderr(&[
        "compose",
        s(&pa),
        s(&pb),
        "--fit-couplings",
        s(&clip),
        "-o",
        s(&composed),
    ]);
    assert!(
        err.contains("with the clip's latents, the primitives' kernels held"),
        "{err}"
    );
    assert!(out.contains("composed a + b on 40 frames"), "{out}");
    assert!(
        number_after(&out, "->") <= number_after(&out, "objective"),
        "the couplings fit made the objective worse: {out}"
    );
    // The composed model is a model file like any other.
    let inspected = ok(&["inspect", s(&composed)]);
    assert!(inspected.contains("frames: 40"), "{inspected}");
    let motion = dir.join("motion.csv");
    ok(&[
        "generate",
        s(&composed),
        "--frames",
        "50",
        "--coupling",
        "decoupled",
        "-o",
        s(&motion),
    ]);
    assert_eq!(common::lines(&motion)[0], "a1,a2,b1,b2");
    assert_eq!(common::lines(&motion).len(), 51);
    let driven = dir.join("driven.csv");
    ok(&[
        "generate",
        s(&composed),
        "--frames",
        "30",
        "--drive",
        &format!("b={}", s(&clip)),
        "-o",
        s(&driven),
    ]);
    ok(&[
        "stability",
        s(&composed),
        "--setting",
        "learned",
        "--frames",
        "200",
    ]);
    // Cross-validated on the clip: the `composed` row beside the others.
    let table = ok(&[
        "evaluate",
        s(&clip),
        "--compose",
        s(&pa),
        "--compose",
        s(&pb),
        "--folds",
        "2",
        "--horizon",
        "5",
        "--iterations",
        "5",
        "--quiet",
    ]);
    let rows: Vec<&str> = table
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert!(
        rows.windows(2)
            .any(|w| w == ["cgpdm-couplings-only", "composed"]),
        "{table}"
    );
    let e = fails(&[
        "evaluate",
        s(&clip),
        "--compose",
        s(&pa),
        "--part",
        "a=a1,a2",
        "--quiet",
    ]);
    assert!(e.contains("--compose takes the parts"), "{e}");
    let e = fails(&[
        "compose",
        s(&pa),
        s(&pb),
        "--fit-couplings",
        s(&clip),
        "--clip-latents",
        "x",
        "-o",
        s(&held),
    ]);
    assert!(e.contains("--clip-latents `x`"), "{e}");
}

#[test]
fn bad_compositions_and_primitive_files_are_refused_and_nothing_is_written() {
    let dir = common::workdir("compose", "errors");
    let (first, second) = (dir.join("first.json"), dir.join("second.json"));
    let data = common::two_part_csv(&dir, "first.csv", 60, 1.0);
    fit_two_parts(&data, &first, 10);
    fit_two_parts(
        &common::two_part_csv(&dir, "second.csv", 60, 2.0),
        &second,
        10,
    );
    let (pa, pb) = (dir.join("a.json"), dir.join("b.json"));
    ok(&["extract", s(&first), "a", "-o", s(&pa)]);
    ok(&["extract", s(&second), "b", "-o", s(&pb)]);
    let out = dir.join("out.json");
    std::fs::write(&out, "keep me").unwrap();
    let keep = || assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");

    // Parts of two models without a clip.
    let e = fails(&["compose", s(&pa), s(&pb), "-o", s(&out)]);
    assert!(
        e.contains("primitive `b`, source") && e.contains("recording of the combination"),
        "{e}"
    );
    keep();
    // A clip without a primitive's columns.
    let narrow = dir.join("narrow.csv");
    std::fs::write(&narrow, "a1,a2,b1\n").unwrap();
    let mut text = String::from("a1,a2,b1\n");
    for t in 0..30 {
        text.push_str(&format!(
            "{},{},{}\n",
            (t as f64 * 0.3).sin(),
            (t as f64 * 0.3).cos(),
            t as f64 * 0.01
        ));
    }
    std::fs::write(&narrow, text).unwrap();
    let e = fails(&[
        "compose",
        s(&pa),
        s(&pb),
        "--fit-couplings",
        s(&narrow),
        "-o",
        s(&out),
    ]);
    assert!(
        e.contains("primitive `b`, columns") && e.contains("b2"),
        "{e}"
    );
    keep();
    // A clip at another frame rate.
    let e = fails(&[
        "compose",
        s(&pa),
        s(&pb),
        "--fit-couplings",
        s(&data),
        "--frame-time",
        "0.01",
        "-o",
        s(&out),
    ]);
    assert!(
        e.contains("frame time") && e.contains("source.frame_time"),
        "{e}"
    );
    keep();
    // A primitive file of a newer version, a damaged one, a model file given as a primitive.
    let text = std::fs::read_to_string(&pa).unwrap();
    let newer = dir.join("newer.json");
    std::fs::write(&newer, text.replacen("\"version\":1", "\"version\":2", 1)).unwrap();
    let e = fails(&["compose", s(&newer), "-o", s(&out)]);
    assert!(
        e.contains("newer.json") && e.contains("file version 2"),
        "{e}"
    );
    let damaged = dir.join("damaged.json");
    std::fs::write(
        &damaged,
        text.replacen("\"latent_dims\":[2,2]", "\"latent_dims\":[3,2]", 1),
    )
    .unwrap();
    let e = fails(&["compose", s(&damaged), "-o", s(&out)]);
    assert!(
        e.contains("damaged.json") && e.contains("latent_dims"),
        "{e}"
    );
    let e = fails(&["compose", s(&first), "-o", s(&out)]);
    assert!(e.contains("cgpdm-cli-primitive"), "{e}");
    keep();
    // Extract: an unknown part, a compact model, an output that is not JSON.
    let e = fails(&["extract", s(&first), "c", "-o", s(&out)]);
    assert!(e.contains("`c`"), "{e}");
    keep();
    let e = fails(&["extract", s(&first), "a", "-o", s(&dir.join("a.txt"))]);
    assert!(e.contains(".json"), "{e}");
    let compact = dir.join("compact.json");
    common::fit_two_parts_with(&data, &compact, 5, &["--inducing", "8", "--compact"]);
    let e = fails(&["extract", s(&compact), "a", "-o", s(&out)]);
    assert!(e.contains("compact"), "{e}");
    keep();
}
