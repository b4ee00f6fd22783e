//! The `cgpdm` command line, driven as a user would: the built binary run with
//! `std::process::Command` on a small CSV written here and on short real recordings from
//! `data/` (those only inside the workspace: see `build.rs`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_cgpdm");

#[cfg(workspace_data)]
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
fn dynamics_kernel_expressions_are_parsed_by_gp_kernels() {
    let dir = workdir("dynamics-kernel");
    let csv = dir.join("toy.csv");
    write_toy_csv(&csv);
    let model = dir.join("toy.json");
    let fit = |kernel: &str| {
        let mut args = vec!["fit", s(&csv)];
        args.extend(TOY_PARTS);
        args.extend(["--latent", "1", "--iterations", "2", "--quiet"]);
        args.extend(["--dynamics-kernel", kernel, "-o", s(&model)]);
        args.iter().map(|a| a.to_string()).collect::<Vec<String>>()
    };
    let args = fit("Matern52 + white");
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let k = &json(&model)["model"]["dynamics_kernels"][0][1];
    assert!(
        k.to_string().contains("matern52") && k.to_string().contains("white"),
        "{k}"
    );
    let args = fit("rbf+cosine");
    let e = fails(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        e.contains("--dynamics-kernel: kernel `rbf+cosine`: unknown term `cosine`"),
        "{e}"
    );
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
    let columns: Vec<&str> = file["model"]["columns"]["names"]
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
    // version 4: a sparse model with learned dynamics gains (the default)
    assert_eq!(file["model"]["format_version"], 4);
    assert_eq!(
        file["model"]["dynamics_gain"].as_array().map(Vec::len),
        Some(2)
    );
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
#[cfg(workspace_data)]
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
#[cfg(workspace_data)]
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
#[cfg(workspace_data)]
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

/// Every class of recording in `data/`, read as a new user would: no options but a few
/// iterations and down-sampling to keep the test fast. (file, how the data is read, extra
/// reading option, down-sampling, output format of `generate`.)
#[cfg(workspace_data)]
const CLASSES: [(&str, &str, &str, &str, &str); 8] = [
    ("cmu_35_01_walk.bvh", "CMU cgspeed BVH", "", "12", "bvh"),
    (
        "assimp_cmu_01_01.bvh",
        "CMU BVH, LFingers naming",
        "",
        "24",
        "bvh",
    ),
    (
        "bvhtools_rigify_6ch_first200.bvh",
        "Blender Rigify, 6 channels",
        "",
        "4",
        "bvh",
    ),
    (
        "bvhtoolbox_freebvh_mixamo.bvh",
        "Mixamo rig",
        "",
        "2",
        "bvh",
    ),
    (
        "bvhtoolbox_mocapbank.bvh",
        "Biovision naming",
        "",
        "10",
        "bvh",
    ),
    (
        "gaitalytics_treadmill_walk_events.c3d",
        "C3D angles (auto)",
        "",
        "20",
        "csv",
    ),
    (
        "gaitalytics_treadmill_walk_events.c3d",
        "C3D markers",
        "markers",
        "20",
        "c3d",
    ),
    (
        "gaitalytics_treadmill_walk_events.c3d",
        "C3D angles",
        "angles",
        "20",
        "csv",
    ),
];

/// The model of class `i` of [`CLASSES`], fitted once for every test that asks (2 iterations,
/// no part options), with the stderr of the fit.
#[cfg(workspace_data)]
fn class_model(i: usize) -> (PathBuf, String) {
    use std::sync::{Mutex, OnceLock};
    type Slot = Mutex<Option<(PathBuf, String)>>;
    static MODELS: OnceLock<Vec<Slot>> = OnceLock::new();
    let slots = MODELS.get_or_init(|| (0..CLASSES.len()).map(|_| Mutex::new(None)).collect());
    let mut slot = slots[i].lock().unwrap();
    if let Some(m) = slot.as_ref() {
        return m.clone();
    }
    let (file, _, c3d, downsample, _) = CLASSES[i];
    let dir = workdir(&format!("class{i}"));
    let model = dir.join("model.json");
    let src = data(file);
    let mut args = vec![
        "fit",
        s(&src),
        "--downsample",
        downsample,
        "--iterations",
        "2",
    ];
    if !c3d.is_empty() {
        args.extend(["--c3d", c3d]);
    }
    args.extend(["-o", s(&model)]);
    let o = run(&args);
    assert!(o.status.success(), "{file} {c3d}: {}", stderr(&o));
    *slot = Some((model, stderr(&o)));
    slot.clone().unwrap()
}

#[test]
#[cfg(workspace_data)]
fn every_class_of_recording_fits_with_no_options_and_generates_back() {
    for (i, &(file, class, c3d, _, ext)) in CLASSES.iter().enumerate() {
        let (model, log) = class_model(i);
        let text = ok(&["inspect", s(&model)]);
        assert!(
            text.contains("upper: ") && text.contains("lower: "),
            "{class}: {text}"
        );
        let out = model.with_extension(ext);
        ok(&["generate", s(&model), "--frames", "12", "-o", s(&out)]);
        let csv = model.with_extension("csv");
        ok(&["generate", s(&model), "--frames", "12", "-o", s(&csv)]);
        let (header, rows) = read_csv(&csv);
        assert_eq!(rows.len(), 12, "{class}");
        assert!(rows.iter().flatten().all(|v| v.is_finite()), "{class}");
        let names = &json(&model)["model"]["columns"]["names"];
        assert_eq!(header.len(), names.as_array().unwrap().len(), "{class}");
        match ext {
            "bvh" => {
                // The generated BVH has the recording's skeleton and reads back to the columns
                // of the CSV of the same roll-out.
                let original = io_mocap::bvh::Bvh::from_file(data(file)).unwrap();
                let generated = io_mocap::bvh::Bvh::from_file(&out).unwrap();
                assert_eq!(generated.frames(), 12, "{class}");
                let names = |b: &io_mocap::bvh::Bvh| {
                    b.skeleton()
                        .joints
                        .iter()
                        .map(|j| (j.name.clone(), j.parent, j.channels.clone()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(names(&original), names(&generated), "{class}");
                let back = io_mocap::motion::MotionData::from_bvh(&generated, &Default::default())
                    .unwrap();
                assert_eq!(back.names(), header.as_slice(), "{class}");
                let worst = rows
                    .iter()
                    .take(11)
                    .enumerate()
                    .flat_map(|(t, r)| r.iter().enumerate().map(move |(j, v)| (t, j, *v)))
                    .map(|(t, j, v)| (back.row(t)[j] - v).abs() / v.abs().max(1.0))
                    .fold(0.0, f64::max);
                assert!(worst < 1e-3, "{class}: BVH read back differs by {worst}");
            }
            "c3d" => {
                // Generated markers as C3D: every marker of the model, in lab coordinates near
                // the recording's (the root starts where the recording's does).
                let back = io_mocap::c3d::read_c3d_file(&out).unwrap();
                assert_eq!(back.points.n_frames, 12, "{class}");
                let markers: Vec<&str> =
                    header.iter().filter_map(|h| h.strip_suffix(".x")).collect();
                assert_eq!(back.points.labels, markers, "{class}");
                assert!((back.points.rate - 5.0).abs() < 1e-3, "100 Hz / 20");
                let orig = io_mocap::c3d::read_c3d_file(data(file)).unwrap();
                let k = orig.points.index_of("LKNE").unwrap();
                let first = (0..orig.points.n_frames)
                    .find_map(|f| orig.points.get(f, k))
                    .unwrap();
                let got = back
                    .points
                    .get(0, back.points.index_of("LKNE").unwrap())
                    .unwrap();
                let d: f32 = (0..3).map(|c| (got.xyz[c] - first.xyz[c]).powi(2)).sum();
                assert!(
                    d.sqrt() < 200.0,
                    "LKNE starts {} mm from the recording's",
                    d.sqrt()
                );
            }
            _ => {
                assert!(header.iter().any(|h| h == "LKnee.ex"), "{class}");
                // No skeleton, no markers: only CSV.
                for other in ["x.bvh", "x.c3d"] {
                    let e = fails(&["generate", s(&model), "-o", s(&model.with_file_name(other))]);
                    assert!(e.contains("write .csv instead"), "{class}: {e}");
                }
            }
        }
        if c3d == "markers" {
            assert!(
                text.contains("markers: C7") || text.contains(" markers: "),
                "{text}"
            );
            let e = fails(&[
                "generate",
                s(&model),
                "-o",
                s(&model.with_file_name("x.bvh")),
            ]);
            assert!(
                e.contains("no skeleton") && e.contains(".c3d or .csv"),
                "{e}"
            );
        }
        if file.starts_with("cmu_35") {
            // The rest-pose frame 0 is reported, with the skip that drops it.
            assert!(
                log.contains("glitch frame 0 (") && log.contains("use --skip 1"),
                "{log}"
            );
        }
        if file.contains("rigify") {
            // Position channels that repeat the OFFSET are constant columns, left out.
            assert!(
                log.contains("constant column(s) left out") && log.contains(".tx"),
                "{log}"
            );
        }
    }
}

#[test]
#[cfg(workspace_data)]
fn show_parts_prints_the_split_joint_by_joint_and_part_takes_markers() {
    // Structure, not names: the Biovision naming (Chest, LeftHip) and CMU's LFingers.
    let out = ok(&["fit", s(&data("bvhtoolbox_mocapbank.bvh")), "--show-parts"]);
    let line = |name: &str| {
        out.lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no line for {name}: {out}"))
            .to_string()
    };
    assert!(line("Chest").contains("upper"), "{out}");
    assert!(
        line("LeftHip").contains("lower") && line("LeftHip").contains("leg chain"),
        "{out}"
    );
    assert!(
        line("Hips").contains("lower") && line("Hips").contains("root/pelvis"),
        "{out}"
    );
    let out = ok(&[
        "fit",
        s(&data("assimp_cmu_01_01.bvh")),
        "--show-parts",
        "-q",
    ]);
    assert!(
        out.lines()
            .any(|l| l.starts_with("LFingers") && l.contains("upper")),
        "{out}"
    );
    // Markers: marker-set conventions, and --part with marker names and prefixes.
    let c3d = data("gaitalytics_treadmill_walk_events.c3d");
    let out = ok(&["fit", s(&c3d), "--c3d", "markers", "--show-parts", "-q"]);
    assert!(
        out.lines()
            .any(|l| l.starts_with("C7 ") && l.contains("upper") && l.contains("thorax")),
        "{out}"
    );
    let out = ok(&[
        "fit",
        s(&c3d),
        "--c3d",
        "markers",
        "--part",
        "trunk=C7,T10,CLAV,STRN",
        "--part",
        "left=L*",
        "--show-parts",
        "-q",
    ]);
    assert!(
        out.lines()
            .any(|l| l.starts_with("LKNE ") && l.contains("left") && l.contains("--part left")),
        "{out}"
    );
    assert!(
        out.contains("columns in no part (held at their mean): PELVIS.pz"),
        "{out}"
    );
    assert!(out.contains("RKNE.x"), "{out}");
    let e = fails(&[
        "fit",
        s(&c3d),
        "--c3d",
        "markers",
        "--part",
        "a=NOSE",
        "--show-parts",
    ]);
    assert!(e.contains("unknown marker `NOSE`"), "{e}");
    // Angles asked of a file without them; no motion at all.
    let e = fails(&[
        "fit",
        s(&data("biomdp_kistler_COP_int16.c3d")),
        "--c3d",
        "angles",
        "--show-parts",
    ]);
    assert!(e.contains("no Plug-in Gait angle outputs"), "{e}");
}

#[test]
#[cfg(workspace_data)]
fn lenient_frame_counts_glitches_and_translations_are_options() {
    let dir = workdir("lenient");
    let walk = data("cmu_35_01_walk.bvh");
    // One frame fewer than `Frames:` declares: read with a note; --strict refuses.
    let text = std::fs::read_to_string(&walk).unwrap();
    let off = dir.join("off.bvh");
    std::fs::write(&off, text.replace("Frames: 359", "Frames: 360")).unwrap();
    let model = dir.join("off.json");
    let args = [
        "fit",
        s(&off),
        "--downsample",
        "12",
        "--iterations",
        "2",
        "-o",
        s(&model),
    ];
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("declares 360 frames"), "{}", stderr(&o));
    let e = fails(&[&args[..], &["--strict"]].concat());
    assert!(e.contains("360"), "{e}");
    // --drop-glitches drops the rest-pose frame 0: 358 frames, every 12th kept.
    let o = run(&[&args[..], &["--drop-glitches"]].concat());
    assert!(
        stderr(&o).contains("dropped 1 glitch frame(s)"),
        "{}",
        stderr(&o)
    );
    assert!(ok(&["inspect", s(&model)]).contains("frames: 30 in 1 sequence(s)"));
    // --no-translations: the Rigify export's position channels are not columns at all.
    let rigify = data("bvhtools_rigify_6ch_first200.bvh");
    let m2 = dir.join("rigify.json");
    let o = run(&[
        "fit",
        s(&rigify),
        "--downsample",
        "4",
        "--iterations",
        "2",
        "--no-translations",
        "-o",
        s(&m2),
    ]);
    assert!(
        o.status.success() && !stderr(&o).contains(".tx"),
        "{}",
        stderr(&o)
    );
    let names = json(&m2)["model"]["columns"]["names"].to_string();
    assert!(
        !names.contains(".tx") && names.contains("thigh.L.ex"),
        "{names}"
    );
    let out = dir.join("rigify.bvh");
    ok(&["generate", s(&m2), "--frames", "10", "-o", s(&out)]);
    // The OFFSETs go into the position channels.
    let back = io_mocap::bvh::Bvh::from_file(&out).unwrap();
    let j = back.skeleton().joint_index("thigh.L").unwrap();
    let joint = &back.skeleton().joints[j];
    assert!(joint.has_translation());
    assert_eq!(back.frame(3)[joint.first_channel], joint.offset[0]);
}

#[test]
fn outputs_are_checked_first_and_never_lost() {
    let (dir, model, _) = fit_toy("outputs");
    let out = dir.join("out.csv");
    std::fs::write(&out, "precious").unwrap();
    let listing = || {
        let mut v: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let before = listing();
    // The latents go to a directory that does not exist: nothing is written, out.csv stays.
    let e = fails(&[
        "generate",
        s(&model),
        "--latents",
        s(&dir.join("missing_dir/l.csv")),
        "-o",
        s(&out),
    ]);
    assert!(
        e.contains("--latents") && e.contains("does not exist"),
        "{e}"
    );
    // A failure after the outputs were checked (an unknown part) leaves them as they were too.
    let e = fails(&["generate", s(&model), "--phase-shift", "c=2", "-o", s(&out)]);
    assert!(e.contains("unknown part `c`"), "{e}");
    let e = fails(&["generate", s(&model), "--latents", s(&out), "-o", s(&out)]);
    assert!(e.contains("both name"), "{e}");
    let e = fails(&["generate", s(&model), "-o", s(&model)]);
    assert!(
        e.contains("one of the inputs") || e.contains(".bvh, .c3d or .csv"),
        "{e}"
    );
    // fit: the output is checked before the recordings are read.
    let e = fails(&[
        "fit",
        s(&dir.join("nothing.bvh")),
        "-o",
        s(&dir.join("no/m.json")),
    ]);
    assert!(e.contains("-o") && e.contains("does not exist"), "{e}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    assert_eq!(
        listing(),
        before,
        "no file appeared or went (temporary files included)"
    );
    // A good run replaces the file whole.
    ok(&["generate", s(&model), "--frames", "5", "-o", s(&out)]);
    assert_eq!(read_csv(&out).1.len(), 5);
    assert_eq!(listing(), before);
}

#[test]
fn csv_cells_and_byte_order_marks_are_handled_at_read_time() {
    let dir = workdir("csvcells");
    let f = dir.join("huge.csv");
    std::fs::write(&f, "x,y\n1,2\n3,1e308\n4,5\n").unwrap();
    let out = dir.join("m.json");
    let e = fails(&["fit", s(&f), "--part", "p=x,y", "-o", s(&out)]);
    assert!(
        e.contains("huge.csv: line 3: data row 2, column `y`: `1e308`"),
        "{e}"
    );
    std::fs::write(&f, "x,y\n1,2\n3,nan\n4,5\n").unwrap();
    let e = fails(&["fit", s(&f), "--part", "p=x,y", "-o", s(&out)]);
    assert!(e.contains("column `y`: `nan` is not finite"), "{e}");
    // A spreadsheet's byte-order mark is not part of the first column's name.
    let bom = dir.join("bom.csv");
    let mut text = String::from("\u{feff}x,y\n");
    for t in 0..12 {
        text.push_str(&format!(
            "{},{}\n",
            (t as f64 * 0.5).sin(),
            (t as f64 * 0.5).cos()
        ));
    }
    std::fs::write(&bom, text).unwrap();
    ok(&[
        "fit",
        s(&bom),
        "--part",
        "p=x,y",
        "--latent",
        "1",
        "--iterations",
        "2",
        "-q",
        "-o",
        s(&out),
    ]);
    assert_eq!(
        json(&out)["model"]["columns"]["names"],
        serde_json::json!(["x", "y"])
    );
}

/// A fitted BVH model file damaged one field at a time: each is refused by `inspect` (and so
/// by every command) naming the field, instead of passing and failing later when BVH is
/// written (or showing a coupling of 1e300 as 0).
#[test]
#[cfg(workspace_data)]
fn model_files_are_validated_at_load_naming_the_field() {
    let (model, _) = class_model(0);
    let original = json(&model);
    let dir = workdir("validate");
    let file = dir.join("damaged.json");
    type Damage = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, Damage)> = vec![
        (
            "skeleton.joints[3]",
            Box::new(|v| v["skeleton"]["joints"][3]["parent"] = 7.into()),
        ),
        (
            "unknown channel `Qrotation`",
            Box::new(|v| v["skeleton"]["joints"][2]["channels"][0] = "Qrotation".into()),
        ),
        (
            "the columns do not fit the skeleton",
            Box::new(|v| v["skeleton"]["joints"][5]["name"] = "Elbow".into()),
        ),
        (
            "the columns do not fit the skeleton",
            Box::new(|v| {
                // A leaf joint dropped from the skeleton.
                let joints = v["skeleton"]["joints"].as_array_mut().unwrap();
                let leaf = (0..joints.len())
                    .rev()
                    .find(|&j| !joints.iter().any(|o| o["parent"] == j))
                    .unwrap();
                joints.remove(leaf);
            }),
        ),
        (
            "root_start.up `Q`",
            Box::new(|v| v["root_start"]["up"] = "Q".into()),
        ),
        (
            "learned_couplings[0][1]",
            Box::new(|v| v["model"]["learned_couplings"][0][1] = 1e300.into()),
        ),
        (
            "needs `skeleton`",
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("skeleton");
            }),
        ),
        ("versions 1 and 2", Box::new(|v| v["version"] = 3.into())),
    ];
    for (says, damage) in cases {
        let mut v = original.clone();
        damage(&mut v);
        std::fs::write(&file, v.to_string()).unwrap();
        let e = fails(&["inspect", s(&file)]);
        assert!(
            e.contains("not a usable cgpdm model file") && e.contains(says),
            "{says}: {e}"
        );
    }
    // A version 1 file (columns and fixed columns in the wrapper) still loads and generates.
    let mut v = original.clone();
    let names = v["model"]["columns"]["names"].clone();
    let means = v["model"]["columns"]["means"].as_array().unwrap().clone();
    let used: Vec<u64> = v["model"]["parts"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| {
            p["columns"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap())
        })
        .collect();
    let fixed: Vec<Value> = (0..means.len() as u64)
        .filter(|c| !used.contains(c))
        .map(|c| serde_json::json!({"column": c, "value": means[c as usize]}))
        .collect();
    v["version"] = 1.into();
    v["columns"] = names;
    v["fixed_columns"] = Value::Array(fixed);
    v["model"]["format_version"] = 1.into();
    v["model"].as_object_mut().unwrap().remove("columns");
    std::fs::write(&file, v.to_string()).unwrap();
    let a = dir.join("v1.csv");
    let b = dir.join("v2.csv");
    ok(&["generate", s(&file), "--frames", "6", "-o", s(&a)]);
    ok(&["generate", s(&model), "--frames", "6", "-o", s(&b)]);
    assert_eq!(read_csv(&a), read_csv(&b));
}

#[test]
#[cfg(workspace_data)]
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
    // An unknown back-constraint, and an RBF scale that is not positive.
    for bc in ["cubic", "rbf:0", "rbf:x"] {
        let e = fails(&[
            "fit",
            s(&dir.join("toy.csv")),
            "--sequence-column",
            "trial",
            "--part",
            "a=a1,a2",
            "--back-constraint",
            bc,
            "-o",
            &out,
        ]);
        assert!(e.contains(&format!("--back-constraint `{bc}`")), "{e}");
    }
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
    assert!(e.contains("no/such/dir does not exist"), "{e}");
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
/// frequencies (row a), the same-frequency pair E, F coupled strongly (≥ 0.3 one way, the
/// suite's category) and far more strongly than D is to either (row b), at the paper's noise
/// and at 2.5 times it.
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
            // strong as the coupling-validity suite defines it (the larger direction ≥ 0.3),
            // and both directions far above any coupling with D
            assert!(rel[e][f].max(rel[f][e]) >= 0.3, "E-F is not strong, {case}");
            assert!(rel[e][f] > 10.0 * rel[d][f], "E->F vs D->F, {case}");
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
        "cgpdm-separate",
        "cgpdm-couplings-only",
        "gpdm",
        "mean-pose",
        "nearest-neighbour",
        "zero-velocity",
        "constant-velocity",
        "dmp",
    ] {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().next() == Some(model)),
            "no row {model}: {out}"
        );
    }
    assert!(
        out.contains("mse@5")
            && out.contains("dtw")
            && out.contains("amp_a")
            && out.contains("err@80ms")
            && out.contains("err@1s"),
        "{out}"
    );
    // A progress line per fold and model (two sequences: leave one out).
    let err = stderr(&o);
    assert_eq!(err.matches("cgpdm: fold ").count(), 2 * (1 + 10), "{err}");
    let text = std::fs::read_to_string(&table).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..2], ["model", "folds"]);
    assert!(header.contains(&"dtw_mean") && header.contains(&"fit_s_sd"));
    assert!(header.contains(&"err@400ms_mean") && header.contains(&"err@1s_sd"));
    assert_eq!(text.lines().count(), 11);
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
    assert!(e.contains("one of the inputs"), "{e}");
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

#[test]
fn evaluate_on_bvh_reports_joint_angle_errors() {
    // The rotation channels (exponential maps) of a BVH recording give the angle@h columns:
    // the mean geodesic angle in degrees between predicted and recorded joint rotations.
    let dir = workdir("evaluate-angles");
    let table = dir.join("angles.csv");
    let out = ok(&[
        "evaluate",
        s(&data("cmu_35_01_walk.bvh")),
        "--skip",
        "1",
        "--downsample",
        "8",
        "--folds",
        "2",
        "--horizon",
        "5",
        "--iterations",
        "3",
        "--quiet",
        "-o",
        s(&table),
    ]);
    assert!(
        out.contains("angle@80ms") && out.contains("angle@320ms"),
        "{out}"
    );
    let text = std::fs::read_to_string(&table).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|c| *c == "angle@160ms_mean")
        .expect("angle column");
    for line in text.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let v: f64 = cells[col].parse().unwrap();
        let model = cells[0];
        assert!((0.0..=180.0).contains(&v), "{model}: {v}");
        if model == "zero-velocity" {
            // Holding the last frame is off by the motion of 160 ms: more than nothing.
            assert!(v > 0.1, "{v}");
        }
    }
}

#[test]
fn the_model_file_records_the_settings_default_and_legacy() {
    // The defaults (linear back-constraint, coupling prior τ = 1, scale prior, no hyperprior)
    // and `--legacy` (free latents, Wang's hyperprior, no scale or coupling prior) are both
    // written to the model file, where a later reader can see how it was fitted.
    let dir = workdir("settings");
    let csv = dir.join("toy.csv");
    write_toy_csv(&csv);
    let check = |extra: &[&str], name: &str| -> Value {
        let model = dir.join(name);
        let mut args = vec!["fit", s(&csv)];
        args.extend(TOY_PARTS);
        args.extend(["--latent", "2", "--iterations", "5"]);
        args.extend(extra);
        args.extend(["-o", s(&model)]);
        ok(&args);
        json(&model)
    };
    let d = check(&[], "default.json");
    assert_eq!(d["fit"]["back_constraint"].as_str(), Some("linear"));
    assert_eq!(d["fit"]["legacy"].as_bool(), Some(false));
    let p = &d["model"]["priors"];
    assert_eq!(p["coupling_prior"].as_f64(), Some(1.0));
    assert_eq!(p["scale_prior"].as_f64(), Some(3.0));
    assert_eq!(p["hyperprior"].as_bool(), Some(false));

    let l = check(&["--legacy"], "legacy.json");
    assert!(l["fit"]["back_constraint"].is_null(), "{}", l["fit"]);
    assert_eq!(l["fit"]["legacy"].as_bool(), Some(true));
    let p = &l["model"]["priors"];
    assert_eq!(p["coupling_prior"].as_f64(), Some(0.0));
    assert_eq!(p["scale_prior"].as_f64(), Some(0.0));
    assert_eq!(p["hyperprior"].as_bool(), Some(true));

    // Explicit options override both.
    let o = check(
        &["--back-constraint", "none", "--coupling-prior", "0.25"],
        "options.json",
    );
    assert!(o["fit"]["back_constraint"].is_null());
    assert_eq!(o["model"]["priors"]["coupling_prior"].as_f64(), Some(0.25));
}
