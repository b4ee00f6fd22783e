//! The `cgpdm` command line, driven as a user would: the built binary run with
//! `std::process::Command` on a small CSV written here and on short real recordings from
//! `data/`. Needs the `cli` feature (`cargo test -p cgpdm --features cli --test cli`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_cgpdm");

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// A fresh directory for one test.
fn workdir(test: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{test}-{}", std::process::id()));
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

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs and asserts success, returning stdout.
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "cgpdm {args:?} failed ({:?}): {}",
        o.status.code(),
        stderr(&o)
    );
    stdout(&o)
}

/// Runs, asserts exit status 1 and a single `cgpdm: error:` line on stderr (no panic, no
/// backtrace), and returns that line.
fn fails(args: &[&str]) -> String {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "cgpdm {args:?} should fail with status 1; stderr: {err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "a panic: {err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr, got: {err}");
    assert!(lines[0].starts_with("cgpdm: error: "), "{err}");
    lines[0].to_string()
}

/// Two coupled parts, 3 columns each, two sequences of 40 frames told apart by a `trial`
/// column; part a is a slow wave, part b a wave of twice its frequency locked to it; small
/// deterministic noise.
fn write_toy_csv(path: &Path) -> Vec<Vec<f64>> {
    let mut s = String::from("a1,a2,trial,a3,b1,b2,b3\n");
    let mut rows = Vec::new();
    let mut state: u64 = 12345;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.1
    };
    for trial in ["first", "second"] {
        let shift = if trial == "first" { 0.0 } else { 0.4 };
        for t in 0..40 {
            let ph = 2.0 * std::f64::consts::PI * t as f64 / 20.0 + shift;
            let v = [
                ph.sin() + noise(),
                ph.cos() + noise(),
                2.0 * (ph + 2.0).sin() + noise(),
                (2.0 * ph + 1.0).sin() + noise(),
                (2.0 * ph + 1.0).cos() + noise(),
                1.5 * (2.0 * ph + 2.0).sin() + noise(),
            ];
            s.push_str(&format!(
                "{},{},{trial},{},{},{},{}\n",
                v[0], v[1], v[2], v[3], v[4], v[5]
            ));
            rows.push(v.to_vec());
        }
    }
    std::fs::write(path, s).unwrap();
    rows
}

/// Reads a CSV written by `cgpdm generate`: header and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The sequences and parts of the toy CSV.
const TOY_PARTS: [&str; 6] = [
    "--sequence-column",
    "trial",
    "--part",
    "a=a1,a2,a3",
    "--part",
    "b=b1,b2,b3",
];

/// Fits the toy CSV and returns (directory, model path, training rows).
fn fit_toy(test: &str) -> (PathBuf, PathBuf, Vec<Vec<f64>>) {
    let dir = workdir(test);
    let csv = dir.join("toy.csv");
    let rows = write_toy_csv(&csv);
    let model = dir.join("toy.json");
    let mut args = vec!["fit", s(&csv)];
    args.extend(TOY_PARTS);
    args.extend(["--latent", "2", "--iterations", "40", "-o", s(&model)]);
    let out = ok(&args);
    assert!(out.contains("objective"), "{out}");
    (dir, model, rows)
}

fn column(rows: &[Vec<f64>], j: usize) -> Vec<f64> {
    rows.iter().map(|r| r[j]).collect()
}

#[test]
fn csv_fit_inspect_generate() {
    let (dir, model, rows) = fit_toy("csv");
    let file = json(&model);
    assert_eq!(file["source"]["kind"], "csv");
    assert_eq!(
        file["model"]["sequence_lengths"],
        serde_json::json!([40, 40])
    );
    let columns: Vec<&str> = file["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(columns, ["a1", "a2", "a3", "b1", "b2", "b3"]);
    let initial = file["fit"]["initial_objective"].as_f64().unwrap();
    let fin = file["fit"]["final_objective"].as_f64().unwrap();
    assert!(
        fin < initial - 1.0,
        "the fit lowered the objective: {initial} -> {fin}"
    );

    // inspect recomputes the objective from the loaded model: it must equal the fit's value.
    let text = ok(&["inspect", s(&model)]);
    assert!(
        text.contains("a: 3 data dimensions, latent dimension 2, 3 columns: a1, a2, a3"),
        "{text}"
    );
    assert!(
        text.contains("b: 3 data dimensions, latent dimension 2, 3 columns: b1, b2, b3"),
        "{text}"
    );
    assert!(
        text.contains("0 = toy.csv:first (40), 1 = toy.csv:second (40)"),
        "{text}"
    );
    let line = text
        .lines()
        .find(|l| l.starts_with("objective (negative log posterior):"))
        .unwrap();
    let shown: f64 = line.rsplit(' ').next().unwrap().parse().unwrap();
    assert!(
        (shown - fin).abs() < 1e-3 * fin.abs().max(1.0),
        "inspect {shown} vs fit {fin}"
    );
    // The relative coupling matrix: two rows of two numbers with unit diagonal.
    let at = text
        .lines()
        .position(|l| l.starts_with("relative coupling"))
        .unwrap();
    let m: Vec<Vec<f64>> = text
        .lines()
        .skip(at + 2)
        .take(2)
        .map(|l| {
            l.split_whitespace()
                .skip(1)
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(m[0][0], 1.0);
    assert_eq!(m[1][1], 1.0);
    assert!(m[0][1] > 0.0 && m[1][0] > 0.0, "{m:?}");

    // A mean roll-out from sequence 1 reproduces its start: the first frames are the observation
    // GP's mean at the learned latents, close to the (noisy) training frames.
    let out = dir.join("gen.csv");
    let lat = dir.join("lat.csv");
    ok(&[
        "generate",
        s(&model),
        "--frames",
        "60",
        "--sequence",
        "1",
        "--latents",
        s(&lat),
        "-o",
        s(&out),
    ]);
    let (header, gen_rows) = read_csv(&out);
    assert_eq!(header, columns);
    assert_eq!(gen_rows.len(), 60);
    assert!(gen_rows.iter().flatten().all(|v| v.is_finite()));
    for t in 0..2 {
        for j in 0..6 {
            let d = (gen_rows[t][j] - rows[40 + t][j]).abs();
            assert!(
                d < 0.25,
                "frame {t} column {j}: generated {} vs training {}",
                gen_rows[t][j],
                rows[40 + t][j]
            );
        }
    }
    let (lat_header, lat_rows) = read_csv(&lat);
    assert_eq!(lat_header, ["a.x1", "a.x2", "b.x1", "b.x2"]);
    assert_eq!(lat_rows.len(), 60);
    // The sequence can be named as well as numbered.
    let out2 = dir.join("gen2.csv");
    ok(&[
        "generate",
        s(&model),
        "--frames",
        "60",
        "--sequence",
        "toy.csv:second",
        "-o",
        s(&out2),
    ]);
    assert_eq!(read_csv(&out2).1, gen_rows);
}

#[test]
fn sparse_and_compact_fits_with_inducing() {
    let dir = workdir("sparse");
    let csv = dir.join("toy.csv");
    write_toy_csv(&csv);
    let fit = |extra: &[&str], out: &Path| {
        let mut args = vec!["fit", s(&csv)];
        args.extend(TOY_PARTS);
        args.extend(["--latent", "2", "--iterations", "25", "-q"]);
        args.extend(extra);
        args.extend(["-o", s(out)]);
        args.iter().map(|a| a.to_string()).collect::<Vec<_>>()
    };
    let sparse = dir.join("sparse.json");
    let args = fit(&["--inducing", "10"], &sparse);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let file = json(&sparse);
    assert_eq!(file["model"]["format_version"], 2);
    assert_eq!(
        file["model"]["parts"][1]["observation_inducing"]["rows"],
        10
    );
    assert_eq!(file["model"]["parts"][0]["dynamics_inducing"]["cols"], 8);
    let text = ok(&["inspect", s(&sparse)]);
    assert!(
        text.contains("observation term sparse, 10 inducing inputs, dynamics term sparse, 10"),
        "{text}"
    );
    assert!(
        text.contains("objective (negative log posterior)"),
        "{text}"
    );

    // The same fit written compactly: no data, the same motion.
    let compact = dir.join("compact.json");
    let args = fit(&["--inducing", "10", "--compact"], &compact);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let file = json(&compact);
    assert_eq!(file["model"]["parts"][0]["data"], serde_json::json!([]));
    assert!(file["model"]["parts"][0]["compact"].is_object());
    let text = ok(&["inspect", s(&compact)]);
    assert!(text.contains("compact model"), "{text}");
    let generate = |model: &Path, out: &Path| {
        ok(&[
            "generate",
            s(model),
            "--frames",
            "50",
            "--coupling",
            "decoupled",
            "--phase-shift",
            "b=5",
            "-o",
            s(out),
        ])
    };
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    generate(&sparse, &a);
    generate(&compact, &b);
    assert_eq!(read_csv(&a), read_csv(&b));

    // Bad values are one-line errors.
    for (extra, needle) in [
        (vec!["--inducing", "0"], "--inducing"),
        (vec!["--inducing", "lots"], "--inducing"),
        (vec!["--inducing", "500"], "500 inducing inputs"),
        (vec!["--inducing", "dense", "--compact"], "--compact"),
    ] {
        let args = fit(&extra, &dir.join("bad.json"));
        let e = fails(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(e.contains(needle), "{extra:?}: {e}");
    }
}

#[test]
fn coupling_presets_and_phase_shift_act_as_documented() {
    let (dir, model, _) = fit_toy("coupling");
    let make = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec!["generate", s(&model), "--frames", "30"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", s(&out)]);
        ok(&args);
        read_csv(&out).1
    };
    let a_cols = |rows: &[Vec<f64>]| (0..3).map(|j| column(rows, j)).collect::<Vec<_>>();
    let b_cols = |rows: &[Vec<f64>]| (3..6).map(|j| column(rows, j)).collect::<Vec<_>>();

    // Decoupled: part a's dynamics uses only its own expert, so shifting b's start changes b but
    // leaves a exactly as it was.
    let d0 = make("d0.csv", &["--coupling", "decoupled"]);
    let d5 = make(
        "d5.csv",
        &["--coupling", "decoupled", "--phase-shift", "b=5"],
    );
    assert_eq!(a_cols(&d0), a_cols(&d5));
    assert_ne!(b_cols(&d0), b_cols(&d5));
    // scale=0 is documented to be the decoupled preset.
    assert_eq!(make("s0.csv", &["--coupling", "scale=0"]), d0);
    // Coupled as learned: b's shifted start reaches a through the b -> a expert.
    let l0 = make("l0.csv", &[]);
    let l5 = make("l5.csv", &["--phase-shift", "b=5"]);
    assert_ne!(a_cols(&l0), a_cols(&l5));
    assert_eq!(make("learned.csv", &["--coupling", "learned"]), l0);
    // Pairs after a preset: decouple, then let a drive b (σ²_ab = σ²_bb). Shifting a changes b;
    // a itself runs exactly as when decoupled (its column of couplings is the same).
    let p0 = make("p0.csv", &["--coupling", "decoupled;a,b=1"]);
    let p5 = make(
        "p5.csv",
        &[
            "--coupling",
            "decoupled",
            "--coupling",
            "a,b=1",
            "--phase-shift",
            "a=5",
        ],
    );
    assert_ne!(b_cols(&p0), b_cols(&p5), "b is driven by a");
    assert_eq!(
        a_cols(&make(
            "pa.csv",
            &["--coupling", "decoupled", "--phase-shift", "a=5"]
        )),
        a_cols(&p5)
    );
    // The presets parse by part name and give finite motion.
    for preset in ["a-drives-b", "b-drives-a", "scale=2"] {
        let rows = make("p.csv", &["--coupling", preset]);
        assert!(rows.iter().flatten().all(|v| v.is_finite()), "{preset}");
    }

    // Stochastic roll-outs: the seed fixes them, another seed changes them.
    let r1 = make("r1.csv", &["--stochastic", "--seed", "7"]);
    let r2 = make("r2.csv", &["--stochastic", "--seed", "7"]);
    let r3 = make("r3.csv", &["--stochastic", "--seed", "8"]);
    assert_eq!(r1, r2);
    assert_ne!(r1, r3);
    assert_ne!(r1, l0);
}

#[test]
fn bvh_fit_writes_bvh_with_the_recording_skeleton() {
    let dir = workdir("bvh");
    let model = dir.join("walk.json");
    let src = data("cmu_35_01_walk.bvh");
    let out = ok(&[
        "fit",
        s(&src),
        "--skip",
        "1",
        "--downsample",
        "12",
        "--iterations",
        "8",
        "--latent",
        "2",
        "-o",
        s(&model),
    ]);
    assert!(out.contains("8 iterations"), "{out}");
    let text = ok(&["inspect", s(&model)]);
    assert!(
        text.contains("down-sampled by 12, 10.00 frames/s"),
        "{text}"
    );
    // 358 frames after the skipped T-pose, every 12th kept.
    assert!(text.contains("frames: 30 in 1 sequence(s)"), "{text}");
    assert!(
        text.contains("upper: ") && text.contains("lower: "),
        "default upper/lower split: {text}"
    );
    assert!(
        text.contains("Hips") && text.contains("LeftForeArm"),
        "{text}"
    );

    let bvh_out = dir.join("walk.bvh");
    ok(&[
        "generate",
        s(&model),
        "--frames",
        "25",
        "--phase-shift",
        "upper=3",
        "-o",
        s(&bvh_out),
    ]);
    let original = io_mocap::bvh::Bvh::from_file(&src).unwrap();
    let generated = io_mocap::bvh::Bvh::from_file(&bvh_out).unwrap();
    assert_eq!(generated.frames(), 25);
    assert!((generated.frame_time() - 12.0 * original.frame_time()).abs() < 1e-9);
    let (a, b) = (original.skeleton(), generated.skeleton());
    assert_eq!(a.joints.len(), b.joints.len());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert_eq!(
            (&x.name, x.parent, &x.channels),
            (&y.name, y.parent, &y.channels)
        );
        for k in 0..3 {
            assert!(
                (x.offset[k] - y.offset[k]).abs() < 1e-5,
                "offset of {}",
                x.name
            );
        }
    }
    assert!(generated.values().iter().all(|v| v.is_finite()));
    // The trajectory starts where the recording's first kept frame (frame 1) is.
    for k in [0, 2] {
        assert!(
            (generated.frame(0)[k] - original.frame(1)[k]).abs() < 1e-5,
            "root channel {k}"
        );
    }

    // Writing BVH is the inverse of reading it: the generated BVH read back as motion data gives
    // the columns `generate -o .csv` writes for the same roll-out (to the 6 decimals of the file).
    let csv_out = dir.join("walk.csv");
    ok(&[
        "generate",
        s(&model),
        "--frames",
        "25",
        "--phase-shift",
        "upper=3",
        "-o",
        s(&csv_out),
    ]);
    let (header, rows) = read_csv(&csv_out);
    let back = io_mocap::motion::MotionData::from_bvh(&generated, &Default::default()).unwrap();
    assert_eq!(back.names(), header.as_slice());
    let mut worst: f64 = 0.0;
    for (t, row) in rows.iter().enumerate().take(24) {
        for (j, v) in row.iter().enumerate() {
            worst = worst.max((back.row(t)[j] - v).abs());
        }
    }
    assert!(
        worst < 1e-3,
        "BVH read back differs from the CSV by {worst}"
    );
}

#[test]
fn bvh_explicit_parts_keep_other_joints_at_their_mean() {
    let dir = workdir("parts");
    let model = dir.join("legs.json");
    ok(&[
        "fit",
        s(&data("cmu_35_02_walk.bvh")),
        "--skip",
        "1",
        "--downsample",
        "12",
        "--iterations",
        "4",
        "--latent",
        "2",
        "--part",
        "left=LeftUpLeg,LeftLeg",
        "--part",
        "right=RightUp*,RightLeg",
        "-q",
        "-o",
        s(&model),
    ]);
    let text = ok(&["inspect", s(&model)]);
    // Each part has 6 columns (two joints × 3 exp-map components) less those that are constant
    // (s.d. < 1e-6, the default --min-std) in the data, counted here from io-mocap directly.
    let raw = io_mocap::bvh::Bvh::from_file(data("cmu_35_02_walk.bvh")).unwrap();
    let c = raw.channels();
    let skipped = io_mocap::bvh::Bvh::new(
        raw.skeleton().clone(),
        raw.frame_time(),
        raw.values()[c..].to_vec(),
    )
    .unwrap();
    let md = io_mocap::motion::MotionData::from_bvh(
        &skipped,
        &io_mocap::motion::MotionOptions {
            downsample: 12,
            ..Default::default()
        },
    )
    .unwrap();
    let varying = |joints: &[&str]| {
        let mut n = 0;
        for j in joints {
            for comp in ["ex", "ey", "ez"] {
                let col = md.column(md.column_index(&format!("{j}.{comp}")).unwrap());
                let mean = col.iter().sum::<f64>() / col.len() as f64;
                let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64;
                n += usize::from(var.sqrt() >= 1e-6);
            }
        }
        n
    };
    let (nl, nr) = (
        varying(&["LeftUpLeg", "LeftLeg"]),
        varying(&["RightUpLeg", "RightLeg"]),
    );
    assert!(nl >= 4 && nr >= 4, "{nl} {nr}");
    assert!(
        text.contains(&format!("left: {nl} data dimensions")),
        "{text}"
    );
    assert!(
        text.contains(&format!("right: {nr} data dimensions")),
        "{text}"
    );
    assert!(
        text.contains("columns in no part (held at their mean): Hips.py"),
        "{text}"
    );
    let csv = dir.join("legs.csv");
    ok(&["generate", s(&model), "--frames", "20", "-o", s(&csv)]);
    let (header, rows) = read_csv(&csv);
    let head = header.iter().position(|h| h == "Head.ex").unwrap();
    let knee = header.iter().position(|h| h == "LeftLeg.ex").unwrap();
    let h = column(&rows, head);
    assert!(
        h.iter().all(|v| *v == h[0]),
        "an unmodelled joint stays at its mean"
    );
    let k = column(&rows, knee);
    assert!(
        k.iter().any(|v| (*v - k[0]).abs() > 1e-6),
        "a modelled joint moves"
    );
    // The BVH writer accepts the model too (the root moves with its mean velocity).
    ok(&[
        "generate",
        s(&model),
        "--frames",
        "20",
        "-o",
        s(&dir.join("legs.bvh")),
    ]);
}

#[test]
fn c3d_plug_in_gait_angles_fit_and_generate_csv() {
    let dir = workdir("c3d");
    let model = dir.join("gait.json");
    ok(&[
        "fit",
        s(&data("gaitalytics_treadmill_walk_events.c3d")),
        "--downsample",
        "20",
        "--iterations",
        "4",
        "-q",
        "-o",
        s(&model),
    ]);
    let text = ok(&["inspect", s(&model)]);
    assert!(text.contains("LKnee") && text.contains("LThorax"), "{text}");
    let csv = dir.join("gait.csv");
    ok(&["generate", s(&model), "--frames", "15", "-o", s(&csv)]);
    let (header, rows) = read_csv(&csv);
    assert!(header.iter().any(|h| h == "LKnee.ex"), "{header:?}");
    assert_eq!(rows.len(), 15);
    // No skeleton in a C3D model: BVH output is refused with a clear message.
    let e = fails(&["generate", s(&model), "-o", s(&dir.join("gait.bvh"))]);
    assert!(e.contains("no skeleton") && e.contains(".csv"), "{e}");
}

#[test]
fn bad_input_is_one_line_and_a_non_zero_exit() {
    let (dir, model, _) = fit_toy("errors");
    let walk = data("cmu_35_01_walk.bvh");
    let out = s(&dir.join("out.json")).to_string();

    // Unknown joint.
    let e = fails(&[
        "fit",
        s(&walk),
        "--part",
        "upper=Spine,Elbow",
        "--part",
        "lower=Hips",
        "-o",
        &out,
    ]);
    assert!(e.contains("unknown joint `Elbow`"), "{e}");
    // A joint in two parts.
    let e = fails(&[
        "fit",
        s(&walk),
        "--part",
        "a=Spine",
        "--part",
        "b=Spine",
        "-o",
        &out,
    ]);
    assert!(e.contains("`Spine`"), "{e}");
    // Unknown CSV column.
    let e = fails(&[
        "fit",
        s(&dir.join("toy.csv")),
        "--sequence-column",
        "trial",
        "--part",
        "a=a1,zz",
        "-o",
        &out,
    ]);
    assert!(e.contains("unknown column `zz`"), "{e}");
    // Files that are not BVH/C3D/CSV, or not what their extension says.
    let txt = dir.join("notes.txt");
    std::fs::write(&txt, "hello").unwrap();
    let e = fails(&["fit", s(&txt), "-o", &out]);
    assert!(e.contains("expected a .bvh, .c3d or .csv file"), "{e}");
    let fake_bvh = dir.join("fake.bvh");
    std::fs::write(&fake_bvh, "this is not a hierarchy\n").unwrap();
    let e = fails(&["fit", s(&fake_bvh), "-o", &out]);
    assert!(e.contains("not a readable BVH file"), "{e}");
    let fake_c3d = dir.join("fake.c3d");
    std::fs::write(&fake_c3d, [7u8; 100]).unwrap();
    let e = fails(&["fit", s(&fake_c3d), "-o", &out]);
    assert!(e.contains("not a readable C3D file"), "{e}");
    let e = fails(&["fit", s(&data("biomdp_kistler_COP_int16.c3d")), "-o", &out]);
    assert!(e.contains("no Plug-in Gait angle outputs"), "{e}");
    // A bad CSV value names its line and column.
    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, "x,y\n1,2\n3,abc\n4,5\n").unwrap();
    let e = fails(&["fit", s(&bad_csv), "--part", "p=x,y", "-o", &out]);
    assert!(e.contains("line 3") && e.contains("`abc`"), "{e}");

    // Corrupt model files: truncated, another JSON document, a model whose arrays do not fit.
    let text = std::fs::read_to_string(&model).unwrap();
    let truncated = dir.join("truncated.json");
    std::fs::write(&truncated, &text[..text.len() / 2]).unwrap();
    let e = fails(&["inspect", s(&truncated)]);
    assert!(e.contains("not a usable cgpdm model file"), "{e}");
    let other = dir.join("other.json");
    std::fs::write(&other, "{\"format\": \"something-else\"}").unwrap();
    let e = fails(&["generate", s(&other), "-o", s(&dir.join("x.csv"))]);
    assert!(e.contains("format tag `something-else`"), "{e}");
    let mut v = json(&model);
    v["model"]["parts"][0]["latents"] = serde_json::json!([1.0, 2.0]);
    let broken = dir.join("broken.json");
    std::fs::write(&broken, v.to_string()).unwrap();
    let e = fails(&["inspect", s(&broken)]);
    assert!(e.contains("not a usable cgpdm model file"), "{e}");
    let e = fails(&["inspect", s(&dir.join("missing.json"))]);
    assert!(e.contains("cannot read"), "{e}");

    // Couplings that cut every expert of a part.
    let gen_out = s(&dir.join("g.csv")).to_string();
    let e = fails(&[
        "generate",
        s(&model),
        "--coupling",
        "a-drives-b",
        "--coupling",
        "a,b=0",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("cuts every expert of part `b`"), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--coupling",
        "a,a=0;b,a=0",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("cuts every expert of part `a`"), "{e}");
    // Unknown part, unknown preset, a shift past the sequence, BVH from a CSV model.
    let e = fails(&[
        "generate",
        s(&model),
        "--coupling",
        "c-drives-a",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("unknown part `c`"), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--coupling",
        "sideways",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("unknown coupling"), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--phase-shift",
        "b=400",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("a shift of at most 38 fits"), "{e}");
    let e = fails(&["generate", s(&model), "-o", s(&dir.join("x.bvh"))]);
    assert!(e.contains("no skeleton"), "{e}");
    let e = fails(&[
        "generate",
        s(&model),
        "--frames",
        "1000000000000",
        "-o",
        &gen_out,
    ]);
    assert!(e.contains("at most 1000000 frames"), "{e}");
    let e = fails(&["generate", s(&model), "--frames", "1", "-o", &gen_out]);
    assert!(e.contains("at least the 2 initial frames"), "{e}");

    // Arguments that do not parse: one line too, exit status 2.
    for args in [
        &["fit", s(&walk)][..],
        &["fit", s(&walk), "--latent", "two", "-o", &out],
        &["generate", s(&model), "--frobnicate", "-o", &gen_out],
        &["transmogrify"],
    ] {
        let o = run(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("cgpdm: error: "), "{err}");
    }
    // Help still works (and lists the subcommands).
    let help = ok(&["--help"]);
    assert!(
        help.contains("fit") && help.contains("inspect") && help.contains("generate"),
        "{help}"
    );

    // Malformed CSV recordings: each names what is wrong.
    let parts = ["--part", "p=x", "--part", "q=y"];
    for (text, expected) in [
        ("", "no header row"),
        ("x,y\n", "no data rows"),
        ("x,x\n1,2\n", "names column `x` twice"),
        ("x,,y\n1,2,3\n", "header column 2 has no name"),
        ("x,y\n1,2\n3\n", "line 3: 1 fields, the header has 2"),
        ("x,y\n1,NaN\n", "is not finite"),
        ("x,y\n1,inf\n", "is not finite"),
    ] {
        let f = dir.join("malformed.csv");
        std::fs::write(&f, text).unwrap();
        let mut args = vec!["fit", s(&f)];
        args.extend_from_slice(&parts);
        args.extend_from_slice(&["-o", &out]);
        let e = fails(&args);
        assert!(e.contains(expected), "{text:?}: {e}");
    }
    let f = dir.join("seq.csv");
    std::fs::write(
        &f,
        "s,x,y\na,1,2\na,2,3\na,3,1\nb,1,1\nb,2,2\nb,0,1\na,5,5\n",
    )
    .unwrap();
    let e = fails(&[
        "fit",
        s(&f),
        "--sequence-column",
        "s",
        "--part",
        "p=x",
        "--part",
        "q=y",
        "-o",
        &out,
    ]);
    assert!(
        e.contains("sequence `a` continues here") && e.contains("line 8"),
        "{e}"
    );
    let e = fails(&[
        "fit",
        s(&f),
        "--sequence-column",
        "trial",
        "--part",
        "p=x",
        "-o",
        &out,
    ]);
    assert!(e.contains("no sequence column `trial`"), "{e}");
    let good = dir.join("good.csv");
    std::fs::write(&good, "s,x,y\na,1,2\na,2,3\na,3,1\nb,1,1\nb,2,2\nb,0,1\n").unwrap();
    let e = fails(&["fit", s(&good), "--sequence-column", "s", "-o", &out]);
    assert!(e.contains("needs its parts"), "{e}");
    let e = fails(&["fit", s(&walk), "--sequence-column", "s", "-o", &out]);
    assert!(e.contains("--sequence-column is for CSV"), "{e}");
    let e = fails(&["fit", s(&walk), "--downsample", "200", "-o", &out]);
    assert!(e.contains("has 2 frames after down-sampling by 200"), "{e}");
    let e = fails(&[
        "fit",
        s(&walk),
        "--order",
        "3",
        "--downsample",
        "20",
        "-o",
        &out,
    ]);
    assert!(e.contains("order"), "{e}");

    // A model file written where no directory exists.
    let e = fails(&[
        "generate",
        s(&model),
        "-o",
        s(&dir.join("no/such/dir/x.csv")),
    ]);
    assert!(e.contains("cannot write"), "{e}");
}

/// Every scalar of a small model file replaced by hostile values (negative, zero, huge, wrong
/// type) and every object key removed: `inspect` either works or fails with one error line;
/// it never panics (exit status 101) or aborts.
#[test]
fn mutated_model_files_never_panic() {
    let (dir, model, _) = fit_toy("mutate");
    let original = json(&model);
    // Paths to leaves and keys, taking at most the first two entries of each array.
    fn walk(v: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    path.push(Value::String(k.clone()));
                    out.push(path.clone());
                    walk(x, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate().take(2) {
                    path.push(Value::from(i));
                    walk(x, path, out);
                    path.pop();
                }
            }
            _ => out.push(path.clone()),
        }
    }
    let mut paths = Vec::new();
    walk(&original, &mut Vec::new(), &mut paths);
    paths.dedup();
    fn slot<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
        path.iter().fold(v, |v, p| match p {
            Value::String(k) => &mut v[k.as_str()],
            Value::Number(i) => &mut v[i.as_u64().unwrap() as usize],
            _ => unreachable!(),
        })
    }
    let hostile = [
        serde_json::json!(-1),
        serde_json::json!(0),
        serde_json::json!(1e300),
        serde_json::json!(4_000_000_000u64),
        serde_json::json!("x"),
        Value::Null,
    ];
    let file = dir.join("mutated.json");
    let mut runs = 0;
    for path in &paths {
        let mut variants = Vec::new();
        if slot(&mut original.clone(), path).is_number() {
            variants.extend(hostile.iter().cloned().map(Some));
        }
        if let Some((Value::String(_), parent)) = path.split_last() {
            if slot(&mut original.clone(), parent).is_object() {
                variants.push(None); // remove the key
            }
        }
        for h in variants {
            let mut v = original.clone();
            match h {
                Some(h) => *slot(&mut v, path) = h,
                None => {
                    let (Value::String(k), parent) = path.split_last().unwrap() else {
                        unreachable!()
                    };
                    slot(&mut v, parent).as_object_mut().unwrap().remove(k);
                }
            }
            std::fs::write(&file, v.to_string()).unwrap();
            let o = run(&["inspect", s(&file)]);
            let err = stderr(&o);
            assert!(
                matches!(o.status.code(), Some(0) | Some(1)) && !err.contains("internal error"),
                "path {path:?}: status {:?}, stderr {err}",
                o.status.code()
            );
            if o.status.code() == Some(1) {
                assert_eq!(err.lines().count(), 1, "path {path:?}: {err}");
            }
            runs += 1;
        }
    }
    eprintln!("{runs} mutated model files");
    assert!(runs > 50, "{runs} mutations");
}

/// A constant column is left out of its part (and generated at its value); a part of constant
/// columns only is an error.
#[test]
fn constant_csv_columns_are_left_out() {
    let dir = workdir("constant");
    let csv = dir.join("c.csv");
    let mut text = String::from("x,y,k,z\n");
    for t in 0..30 {
        let p = t as f64 * 0.4;
        text.push_str(&format!(
            "{},{},2.5,{}\n",
            p.sin(),
            p.cos(),
            (2.0 * p).sin()
        ));
    }
    std::fs::write(&csv, text).unwrap();
    let model = dir.join("c.json");
    let o = run(&[
        "fit",
        s(&csv),
        "--part",
        "a=x,y,k",
        "--part",
        "b=z",
        "--latent",
        "1",
        "--iterations",
        "5",
        "-o",
        s(&model),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 constant column(s) left out"),
        "{}",
        stderr(&o)
    );
    let text = ok(&["inspect", s(&model)]);
    assert!(
        text.contains("a: 2 data dimensions, latent dimension 1, 2 columns: x, y"),
        "{text}"
    );
    assert!(
        text.contains("columns in no part (held at their mean): k"),
        "{text}"
    );
    let out = dir.join("g.csv");
    ok(&["generate", s(&model), "--frames", "12", "-o", s(&out)]);
    let (header, rows) = read_csv(&out);
    assert_eq!(header, ["x", "y", "k", "z"]);
    assert!(rows.iter().all(|r| r[2] == 2.5));
    let e = fails(&[
        "fit",
        s(&csv),
        "--part",
        "a=x,y",
        "--part",
        "b=k",
        "-o",
        s(&model),
    ]);
    assert!(e.contains("part `b`: every column is constant"), "{e}");
}

/// Fig. 3's toy data (50 steps, three parts of three waves, amplitudes 1, 2, 3, phases 2πj/3
/// apart; row a: frequencies 2, 3, 5; row b: 2, 3, 3 with F one radian after E) with Gaussian
/// noise of s.d. `sd` (Box-Muller on a fixed generator seeded with `seed`), as CSV.
fn write_fig3_csv(path: &Path, same_ef: bool, sd: f64, seed: u64) {
    let (freq, phase) = if same_ef {
        ([2.0, 3.0, 3.0], [0.0, 0.0, 1.0])
    } else {
        ([2.0, 3.0, 5.0], [0.0, 0.0, 0.0])
    };
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut text = String::from("D0,D1,D2,E0,E1,E2,F0,F1,F2\n");
    let tau = 2.0 * std::f64::consts::PI;
    for t in 0..50 {
        let mut row = Vec::new();
        for m in 0..3 {
            for j in 0..3 {
                let ph = tau * freq[m] * t as f64 / 50.0 + phase[m] + tau * j as f64 / 3.0;
                let gauss = (-2.0 * uniform().ln()).sqrt() * (tau * uniform()).cos();
                row.push(format!("{}", (j + 1) as f64 * ph.sin() + sd * gauss));
            }
        }
        text.push_str(&row.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

/// The relative coupling matrix σ²_rr/σ²_mr of a model file's learned couplings.
fn relative_couplings(model: &Path) -> Vec<Vec<f64>> {
    let v = json(model);
    let ln: Vec<Vec<f64>> = v["model"]["learned_couplings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    (0..3)
        .map(|m| (0..3).map(|r| (ln[r][r] - ln[m][r]).exp()).collect())
        .collect()
}

/// With nothing but the parts, a CSV fit of the toy picks 2-D latents per part from the PCA
/// spectrum, converges, and learns Fig. 3's pattern: no coupling between parts of different
/// frequencies (row a), the same-frequency pair E, F coupled far more strongly than D is to
/// either (row b), at the paper's noise and at 2.5 times it.
#[test]
fn fig3_toy_from_csv_with_only_the_parts() {
    let dir = workdir("fig3csv");
    for (same_ef, sd, seed) in [(false, 0.1, 1), (true, 0.1, 1), (true, 0.25, 2)] {
        let csv = dir.join(format!("toy_{same_ef}_{sd}.csv"));
        write_fig3_csv(&csv, same_ef, sd, seed);
        let model = dir.join(format!("toy_{same_ef}_{sd}.json"));
        let o = run(&[
            "fit",
            s(&csv),
            "--part",
            "D=D0,D1,D2",
            "--part",
            "E=E0,E1,E2",
            "--part",
            "F=F0,F1,F2",
            "-o",
            s(&model),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let err = stderr(&o);
        for part in ["D", "E", "F"] {
            assert!(
                err.contains(&format!(
                    "part `{part}`: latent dimension 2 from the PCA spectrum"
                )),
                "{err}"
            );
        }
        let file = json(&model);
        assert_eq!(file["model"]["parts"][0]["latent_dim"], 2);
        let rel = relative_couplings(&model);
        let case = format!(
            "row {}, noise {sd}: {rel:?}",
            if same_ef { "b" } else { "a" }
        );
        if same_ef {
            let (d, e, f) = (0, 1, 2);
            assert!(rel[e][f] > 10.0 * rel[d][f], "E->F vs D->F, {case}");
            assert!(rel[e][f] > 0.5, "E->F is not strong, {case}");
            assert!(rel[f][e] > 10.0 * rel[d][e], "F->E vs D->E, {case}");
        } else {
            for (m, row) in rel.iter().enumerate() {
                for (r, v) in row.iter().enumerate() {
                    if m != r {
                        assert!(*v < 0.1, "{m}->{r}, {case}");
                    }
                }
            }
        }
        let stop = file["fit"]["stop"].as_str().unwrap();
        assert!(
            stop.starts_with("converged") || stop == "iteration limit",
            "{stop}"
        );
    }
}

#[test]
fn evaluate_prints_every_model_and_writes_the_table() {
    let dir = workdir("evaluate");
    let csv = dir.join("toy.csv");
    let rows = write_toy_csv(&csv);
    let table = dir.join("table.csv");
    let mut common = vec!["evaluate", s(&csv)];
    common.extend(TOY_PARTS);
    common.extend(["--latent", "1", "--iterations", "10", "--frame-time", "0.1"]);
    let mut args = common.to_vec();
    args.extend(["--horizon", "5", "-o", s(&table)]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for model in [
        "cgpdm",
        "cgpdm-decoupled",
        "gpdm",
        "mean-pose",
        "nearest-neighbour",
    ] {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().next() == Some(model)),
            "no row {model}: {out}"
        );
    }
    assert!(
        out.contains("mse@5") && out.contains("dtw") && out.contains("amp_a"),
        "{out}"
    );
    // A progress line per fold and model (two sequences: leave one out).
    let err = stderr(&o);
    assert_eq!(err.matches("cgpdm: fold ").count(), 2 * (1 + 5), "{err}");
    let text = std::fs::read_to_string(&table).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..2], ["model", "folds"]);
    assert!(header.contains(&"dtw_mean") && header.contains(&"fit_s_sd"));
    assert_eq!(text.lines().count(), 6);
    // JSON keeps every fold.
    let js = dir.join("table.json");
    let mut args = common.to_vec();
    args.extend(["--quiet", "-o", s(&js)]);
    ok(&args);
    assert_eq!(json(&js)["folds"].as_array().unwrap().len(), 2);

    // Bad settings: one line, exit status 1, nothing written.
    for (extra, says) in [
        (&["--folds", "1"][..], "at least 2 folds"),
        (&["--horizon", "0"][..], "at least 1 frame"),
        (&["--horizon", "-3"][..], "at least 1 frame"),
        (&["--horizon", "39"][..], "horizon"),
        (&["-o", "table.txt"][..], ".csv or .json"),
    ] {
        let mut args = common.to_vec();
        args.extend(extra);
        let e = fails(&args);
        assert!(e.contains(says), "{extra:?}: {e}");
    }
    let mut args = common.to_vec();
    args.extend(["-o", s(&csv)]);
    let e = fails(&args);
    assert!(e.contains("one of the recordings"), "{e}");
    // A single sequence of 40 frames in 11 folds of 3 frames (order 2 needs 4).
    let single = dir.join("single.csv");
    let mut text = String::from("a1,a2,a3,b1,b2,b3\n");
    for r in rows.iter().take(40) {
        let r: Vec<String> = r.iter().map(f64::to_string).collect();
        text.push_str(&(r.join(",") + "\n"));
    }
    std::fs::write(&single, text).unwrap();
    let mut args = common.to_vec();
    args.retain(|a| *a != "--sequence-column" && *a != "trial");
    args[1] = s(&single);
    let e = fails(&[&args[..], &["--folds", "11"]].concat());
    assert!(e.contains("fold 0") && e.contains("use fewer folds"), "{e}");
}
