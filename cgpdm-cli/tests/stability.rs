//! `cgpdm stability` and the rest warning of `cgpdm generate`, driven as a user would: the
//! built binary on small two-part CSV recordings written here (issue 19, items 2-3 and 5).

mod common;

use std::path::{Path, PathBuf};

use serde_json::Value;

use common::{fails, fit_two_parts, ok_with_stderr as ok, s};

const ATTRACTORS: [&str; 5] = [
    "fixed point",
    "limit cycle",
    "torus",
    "chaotic",
    "diverging",
];

fn workdir(test: &str) -> PathBuf {
    common::workdir("stability", test)
}

/// Two parts of two columns each oscillating independently: part a with period 20 frames,
/// part b with period 20·√2 ≈ 28.3 (incommensurate), 160 frames, phases set by `seed`, small
/// deterministic noise.
fn write_independent_csv(path: &Path, seed: u64) {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.04
    };
    let (pa, pb) = (0.7 * seed as f64, 1.9 * seed as f64);
    let mut text = String::from("a1,a2,b1,b2\n");
    for t in 0..160 {
        let wa = 2.0 * std::f64::consts::PI * t as f64 / 20.0 + pa;
        let wb = 2.0 * std::f64::consts::PI * t as f64 / (20.0 * 2f64.sqrt()) + pb;
        let v = [
            wa.sin() + noise(),
            (wa + 1.0).cos() + noise(),
            1.5 * wb.sin() + noise(),
            1.5 * (wb + 0.5).cos() + noise(),
        ];
        text.push_str(&format!("{},{},{},{}\n", v[0], v[1], v[2], v[3]));
    }
    std::fs::write(path, text).unwrap();
}

/// Fits the independent two-part CSV of `seed` (latent 2 per part, 40 iterations).
fn fit(dir: &Path, seed: u64) -> PathBuf {
    let csv = dir.join(format!("data{seed}.csv"));
    write_independent_csv(&csv, seed);
    let model = dir.join(format!("model{seed}.json"));
    fit_two_parts(&csv, &model, 40);
    model
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn row<'a>(table: &'a Value, setting: &str) -> &'a Value {
    table
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["setting"] == setting)
        .unwrap_or_else(|| panic!("no row `{setting}` in {table}"))
}

/// The JSON keys and types of every row.
fn check_row(r: &Value) {
    assert!(r["setting"].is_string(), "{r}");
    let attractor = r["attractor"].as_str().unwrap();
    assert!(ATTRACTORS.contains(&attractor), "{attractor}");
    let parts = r["part_attractor"].as_object().unwrap();
    assert_eq!(parts.keys().collect::<Vec<_>>(), ["a", "b"]);
    for v in parts.values() {
        assert!(ATTRACTORS.contains(&v.as_str().unwrap()), "{v}");
    }
    let amplitude = r["amplitude"].as_object().unwrap();
    assert_eq!(amplitude.keys().collect::<Vec<_>>(), ["a", "b"]);
    for v in amplitude.values() {
        assert!(v.as_f64().is_some_and(|a| a.is_finite() && a >= 0.0), "{r}");
    }
    assert!(r["period_frames"].is_null() || r["period_frames"].as_f64().unwrap() > 1.0);
    // The state of 2 parts × 2 latent dimensions × order 2: 8 exponents, descending.
    let lyap: Vec<f64> = r["lyapunov"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(lyap.len(), 8, "{r}");
    assert!(lyap.windows(2).all(|w| w[0] >= w[1]), "{lyap:?}");
    for key in ["lock_frames_measured", "lock_frames_predicted"] {
        assert!(r.get(key).is_some(), "{key} missing: {r}");
    }
    check_contraction(r);
}

const VERDICTS: [&str; 4] = [
    "contracting (identity)",
    "contracting (fitted)",
    "transversely contracting",
    "inconclusive",
];

/// The contraction object of a row that did not diverge: its keys, a verdict that agrees with
/// its numbers (each threshold strictly < 0), finite numbers or null where a test was not made.
fn check_contraction(r: &Value) {
    let c = r["contraction"]
        .as_object()
        .unwrap_or_else(|| panic!("{r}"));
    let keys: Vec<&str> = c.keys().map(String::as_str).collect();
    for key in [
        "verdict",
        "reason",
        "identity_max",
        "fitted_max",
        "mean_jacobian_radius",
        "transverse_max",
        "transverse_mean",
    ] {
        assert!(keys.contains(&key), "{key} missing: {r}");
    }
    let verdict = c["verdict"].as_str().unwrap();
    assert!(VERDICTS.contains(&verdict), "{verdict}");
    let reason = c["reason"].as_str().unwrap();
    let finite = |k: &str| c[k].as_f64().filter(|v| v.is_finite());
    let identity = finite("identity_max").expect("the identity test is always made");
    let radius = finite("mean_jacobian_radius").unwrap();
    assert!(radius >= 0.0, "{r}");
    // A fitted metric exactly when ρ(J̄) < 1.
    let fitted = finite("fitted_max");
    assert_eq!(fitted.is_some(), c["fitted_max"].is_number(), "{r}");
    if radius >= 1.0 {
        assert!(fitted.is_none(), "{r}");
    }
    // The transverse numbers come together, mean ≤ max; only for a limit cycle.
    let (t_max, t_mean) = (finite("transverse_max"), finite("transverse_mean"));
    assert_eq!(t_max.is_some(), t_mean.is_some(), "{r}");
    assert_eq!(t_max.is_some(), c["transverse_max"].is_number(), "{r}");
    if let (Some(max), Some(mean)) = (t_max, t_mean) {
        assert!(mean <= max + 1e-12, "{r}");
        assert_eq!(r["attractor"], "limit cycle", "{r}");
    }
    let expected = if identity < 0.0 {
        "contracting (identity)"
    } else if fitted.is_some_and(|f| f < 0.0) {
        "contracting (fitted)"
    } else if t_max.is_some_and(|t| t < 0.0) {
        "transversely contracting"
    } else {
        "inconclusive"
    };
    assert_eq!(verdict, expected, "{r}");
    if verdict == "inconclusive" {
        assert!(
            reason.starts_with("inconclusive: ") && reason.contains("identity"),
            "{r}"
        );
    }
}

/// Decoupled, the two independent oscillators keep their own phases: a torus, every part a
/// torus, with a period; as learned, a limit cycle or a torus (the suite's two outcomes for
/// independent parts), never a fixed point, chaos or divergence; the amplitudes near the
/// training ones. Data seeds 1-3.
#[test]
fn decoupled_independent_oscillators_are_a_torus() {
    let dir = workdir("torus");
    for seed in 1..=3 {
        let model = fit(&dir, seed);
        let table = dir.join(format!("t{seed}.json"));
        let (out, _) = ok(&[
            "stability",
            s(&model),
            "--setting",
            "learned",
            "--setting",
            "decoupled",
            "--frames",
            "400",
            "-o",
            s(&table),
        ]);
        eprintln!("seed {seed}:\n{out}");
        let t = json(&table);
        assert_eq!(t.as_array().unwrap().len(), 2);
        for r in t.as_array().unwrap() {
            check_row(r);
            // No --phase-shift: no lock.
            assert!(r["lock_frames_measured"].is_null() && r["lock_frames_predicted"].is_null());
        }
        let d = row(&t, "decoupled");
        assert_eq!(d["attractor"], "torus", "seed {seed}: {d}");
        assert_eq!(d["part_attractor"]["a"], "torus");
        assert_eq!(d["part_attractor"]["b"], "torus");
        // Two exponents ≈ 0 (the two phases), the rest contracting.
        let lyap: Vec<f64> = d["lyapunov"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(lyap[..2].iter().all(|l| l.abs() < 0.01), "{lyap:?}");
        assert!(lyap[2] < -0.005, "{lyap:?}");
        for part in ["a", "b"] {
            let a = d["amplitude"][part].as_f64().unwrap();
            assert!((0.5..1.5).contains(&a), "seed {seed}: amplitude {part} {a}");
        }
        let l = row(&t, "learned");
        let attractor = l["attractor"].as_str().unwrap();
        assert!(
            ["limit cycle", "torus"].contains(&attractor),
            "seed {seed}: {l}"
        );
    }
}

/// With --phase-shift, the lock times: a torus never locks (both null or measured only by
/// chance within the tolerance); the predicted lock of a setting whose spectrum has a
/// contracting relative phase is a positive number of frames. The default settings: learned,
/// decoupled, both drives, 12 scales; the CSV has one row each.
#[test]
fn default_settings_phase_shift_and_csv() {
    let dir = workdir("defaults");
    let model = fit(&dir, 1);
    let table = dir.join("all.json");
    ok(&[
        "stability",
        s(&model),
        "--phase-shift",
        "b=7",
        "--frames",
        "300",
        "-o",
        s(&table),
    ]);
    let t = json(&table);
    let settings: Vec<&str> = t
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["setting"].as_str().unwrap())
        .collect();
    assert_eq!(
        settings,
        [
            "learned",
            "decoupled",
            "a-drives-b",
            "b-drives-a",
            "scale=0.01",
            "scale=0.0231",
            "scale=0.0534",
            "scale=0.123",
            "scale=0.285",
            "scale=0.658",
            "scale=1.52",
            "scale=3.51",
            "scale=8.11",
            "scale=18.7",
            "scale=43.3",
            "scale=100",
        ]
    );
    for r in t.as_array().unwrap() {
        if r["attractor"] != "diverging" {
            check_row(r);
        } else {
            assert!(r["contraction"].is_null(), "{r}");
        }
        let predicted = &r["lock_frames_predicted"];
        assert!(
            predicted.is_null() || predicted.as_f64().unwrap() >= 0.0,
            "{r}"
        );
        let measured = &r["lock_frames_measured"];
        assert!(measured.is_null() || measured.as_u64().is_some(), "{r}");
        assert!(r["initial_phase_error"].as_f64().is_some(), "{r}");
        if r["attractor"] == "torus" {
            assert!(
                predicted.is_null() || predicted.as_f64() == Some(0.0),
                "{r}"
            );
        }
    }
    // scale=0.01 is nearly decoupled: the same attractor as decoupled.
    assert_eq!(
        row(&t, "scale=0.01")["attractor"],
        row(&t, "decoupled")["attractor"]
    );
    let csv = dir.join("all.csv");
    ok(&[
        "stability",
        s(&model),
        "--setting",
        "decoupled",
        "--setting",
        "a,b=0.5;b,a=2",
        "--frames",
        "200",
        "-o",
        s(&csv),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(
        lines[0].starts_with("setting,attractor,part_attractor.a,part_attractor.b,period_frames"),
        "{}",
        lines[0]
    );
    assert!(lines[2].starts_with("\"a,b=0.5;b,a=2\","), "{}", lines[2]);
    assert!(
        lines[0].ends_with(
            ",contraction,contraction_identity_max,contraction_fitted_max,\
             contraction_transverse_max,contraction_transverse_mean"
        ),
        "{}",
        lines[0]
    );
    // The decoupled row: a verdict and a finite identity maximum.
    let fields: Vec<&str> = lines[1].split(',').collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(fields.len(), header.len(), "{text}");
    let at = |name: &str| fields[header.iter().position(|h| *h == name).unwrap()];
    assert!(VERDICTS.contains(&at("contraction")), "{text}");
    assert!(
        at("contraction_identity_max")
            .parse::<f64>()
            .unwrap()
            .is_finite()
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = workdir("errors");
    let model = fit(&dir, 2);
    let m = s(&model);
    let e = fails(&["stability", m, "--setting", "c-drives-a"]);
    assert!(e.contains("c-drives-a") && e.contains("part"), "{e}");
    let e = fails(&["stability", m, "--setting", "sideways"]);
    assert!(e.contains("unknown coupling"), "{e}");
    let e = fails(&["stability", m, "--setting", "scale=nan"]);
    assert!(e.contains("scale"), "{e}");
    let e = fails(&["stability", m, "--phase-shift", "c=3"]);
    assert!(e.contains("--phase-shift `c=3`"), "{e}");
    let e = fails(&["stability", m, "--phase-shift", "b=1000"]);
    assert!(e.contains("at most"), "{e}");
    let e = fails(&["stability", m, "--frames", "3"]);
    assert!(e.contains("--frames"), "{e}");
    let e = fails(&["stability", m, "-o", s(&dir.join("t.txt"))]);
    assert!(e.contains(".csv or .json"), "{e}");
    let e = fails(&["stability", m, "-o", m]);
    assert!(e.contains("inputs"), "{e}");
    // A NaN (or a value out of range) in the model file.
    let text = std::fs::read_to_string(&model).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let needle = serde_json::to_string(&v["model"]["parts"][0]["latents"]).unwrap();
    let first = needle
        .split(['[', ',', ']', '{', ':'])
        .find(|t| t.parse::<f64>().is_ok_and(|x| x != 0.0 && x.fract() != 0.0))
        .expect("a latent value")
        .to_string();
    for bad in ["NaN", "1e999"] {
        let damaged = dir.join("damaged.json");
        std::fs::write(&damaged, text.replacen(&first, bad, 1)).unwrap();
        let e = fails(&["stability", s(&damaged)]);
        assert!(e.contains("damaged.json"), "{e}");
    }
    // The table is not written (nor left half-written) on error.
    let out = dir.join("never.json");
    fails(&[
        "stability",
        m,
        "--setting",
        "learned",
        "--setting",
        "sideways",
        "-o",
        s(&out),
    ]);
    assert!(!out.exists());
}

/// `generate` warns when the setting drives a part to a fixed point: part a driven only by a
/// faint expert of b (its own cut; relative weight 10⁻⁸) dies down to a vanishing amplitude;
/// the learned setting warns of nothing. Data seeds 1 and 3.
#[test]
fn generate_warns_when_a_part_comes_to_rest() {
    let dir = workdir("warn");
    for seed in [1, 3] {
        let model = fit(&dir, seed);
        let out = dir.join("g.csv");
        let (_, err) = ok(&["generate", s(&model), "--frames", "100", "-o", s(&out)]);
        assert!(!err.contains("comes to rest"), "seed {seed}: {err}");
        let (_, err) = ok(&[
            "generate",
            s(&model),
            "--frames",
            "100",
            "--coupling",
            "b,a=1e-8;a,a=0",
            "-o",
            s(&out),
        ]);
        eprintln!("seed {seed}: {err}");
        assert!(
            err.contains("cgpdm: warning: part a comes to rest after about"),
            "seed {seed}: {err}"
        );
        assert!(!err.contains("part b comes to rest"), "seed {seed}: {err}");
        // The stability table agrees: part a at a fixed point, b still moving.
        let table = dir.join("w.json");
        ok(&[
            "stability",
            s(&model),
            "--setting",
            "b,a=1e-8;a,a=0",
            "--frames",
            "300",
            "-o",
            s(&table),
        ]);
        let t = json(&table);
        let r = &t[0];
        assert_eq!(r["part_attractor"]["a"], "fixed point", "{r}");
        assert_ne!(r["part_attractor"]["b"], "fixed point", "{r}");
        assert!(r["rest_frames"]["a"].as_f64().is_some(), "{r}");
    }
}

/// Two parts seeing one sinusoid (period 25 frames) with phase offsets, 100 frames, phase set by
/// `seed`: the learned model locks them.
fn write_locked_csv(path: &Path, seed: u64) {
    let phase = 0.3 * seed as f64;
    let mut text = String::from("a1,a2,b1,b2\n");
    for t in 0..100 {
        let w = 2.0 * std::f64::consts::PI / 25.0;
        let v: Vec<String> = (0..4)
            .map(|c| {
                let c = c as f64;
                ((w * t as f64 + phase + 0.8 * c).sin() * (1.0 + 0.2 * c)).to_string()
            })
            .collect();
        text.push_str(&v.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

/// Phase-locked parts, b started 6 frames late: as learned a limit cycle that locks back
/// (measured and predicted lock times both finite; the prediction, from the slowest
/// contracting mode, is not exceeded by more than half); decoupled a torus whose relative phase
/// never contracts (no predicted lock) and whose error stays out of the tolerance. Data seeds
/// 1-3.
#[test]
fn locked_parts_lock_back_after_a_phase_shift() {
    let dir = workdir("lock");
    for seed in 1..=3 {
        let csv = dir.join(format!("locked{seed}.csv"));
        write_locked_csv(&csv, seed);
        let model = dir.join(format!("locked{seed}.json"));
        fit_two_parts(&csv, &model, 40);
        let table = dir.join(format!("lock{seed}.json"));
        let (out, _) = ok(&[
            "stability",
            s(&model),
            "--setting",
            "learned",
            "--setting",
            "decoupled",
            "--phase-shift",
            "b=6",
            "--frames",
            "400",
            "-o",
            s(&table),
        ]);
        eprintln!("seed {seed}:\n{out}");
        let t = json(&table);
        let l = row(&t, "learned");
        check_row(l);
        assert_eq!(l["attractor"], "limit cycle", "seed {seed}: {l}");
        let measured = l["lock_frames_measured"].as_f64().expect("learned locks");
        let predicted = l["lock_frames_predicted"]
            .as_f64()
            .expect("a predicted lock");
        assert!(
            predicted > 0.0 && measured <= 1.5 * predicted + 3.0,
            "seed {seed}: {l}"
        );
        // A shift of 6 of 25 frames is a phase error of about 1.5 rad.
        let e0 = l["initial_phase_error"].as_f64().unwrap().abs();
        assert!((1.0..2.5).contains(&e0), "seed {seed}: e0 {e0}");
        let d = row(&t, "decoupled");
        assert_eq!(d["attractor"], "torus", "seed {seed}: {d}");
        assert!(d["lock_frames_predicted"].is_null(), "{d}");
        assert!(d["lock_frames_measured"].is_null(), "{d}");
    }
}

/// A compact model (no training data or latents) of the locked parts: the attractor, spectrum
/// and period, no amplitude ratio (null), and a clear error for --phase-shift (the phase planes need the
/// training latents).
#[test]
fn compact_models_have_no_amplitude_ratio_nor_phase() {
    let dir = workdir("compact");
    let csv = dir.join("locked.csv");
    write_locked_csv(&csv, 1);
    let model = dir.join("compact.json");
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
        "40",
        "--inducing",
        "12",
        "--compact",
        "--quiet",
        "-o",
        s(&model),
    ]);
    let table = dir.join("c.json");
    ok(&[
        "stability",
        s(&model),
        "--setting",
        "learned",
        "--frames",
        "400",
        "-o",
        s(&table),
    ]);
    let t = json(&table);
    let r = &t[0];
    assert!(
        ATTRACTORS.contains(&r["attractor"].as_str().unwrap()),
        "{r}"
    );
    assert_eq!(r["lyapunov"].as_array().unwrap().len(), 8, "{r}");
    assert!(
        r["amplitude"]["a"].is_null() && r["amplitude"]["b"].is_null(),
        "{r}"
    );
    // No training latents: no region for the contraction tests.
    assert!(r["contraction"].is_null(), "{r}");
    // Locked parts: a limit cycle of the training period, found from the roll-out alone.
    assert_eq!(r["attractor"], "limit cycle", "{r}");
    let p = r["period_frames"].as_f64().unwrap();
    assert!((p - 25.0).abs() < 2.0, "{r}");
    let e = fails(&["stability", s(&model), "--phase-shift", "b=3"]);
    assert!(e.contains("compact model"), "{e}");
}
