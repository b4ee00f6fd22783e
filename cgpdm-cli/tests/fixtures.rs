//! Model files of every version `cgpdm` writes or has written (the wrapper version 1 and 2, of a
//! BVH and a CSV recording) and a primitive file, written by the program of 2026-12 with their
//! objective values and the first frames `generate` writes (`tests/fixtures/`): every later
//! program must read them, print the same objective and generate the same frames.
//!
//! The files are written by the ignored test `write_fixtures`
//! (`cargo test -p cgpdm-cli --test fixtures -- --ignored write_fixtures`); do that only when a
//! new version is added, never to make `model_files_of_every_version_keep_their_numbers` pass.

mod common;

use std::path::{Path, PathBuf};

use common::{ok, s};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// Frames of the stored generated motion.
const FRAMES: usize = 8;

#[derive(Debug, Serialize, Deserialize)]
struct Expected {
    file: String,
    kind: String,
    /// The wrapper's version (`version`).
    version: u64,
    /// The objective of the library's model inside.
    objective: f64,
    /// The first frames `cgpdm generate --frames 8 -o x.csv` writes, as numbers.
    generated: Vec<Vec<f64>>,
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn recording(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// The objective of the library model inside a model file.
fn objective(file: &Path) -> f64 {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    // (A version 1 wrapper keeps the column set outside its version 1 model, which the
    // library reads without one; the objective does not depend on it.)
    let m = cgpdm::Cgpdm::from_saved(serde_json::from_value(v["model"].clone()).unwrap()).unwrap();
    m.objective().unwrap()
}

/// The frames `generate` writes for `file` (CSV, header dropped).
fn generated(file: &Path, work: &Path) -> Vec<Vec<f64>> {
    let out = work.join(format!(
        "{}.csv",
        file.file_stem().unwrap().to_str().unwrap()
    ));
    ok(&[
        "generate",
        s(file),
        "--frames",
        &FRAMES.to_string(),
        "-o",
        s(&out),
    ]);
    common::lines(&out)
        .iter()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect()
}

/// The version 1 wrapper of a version 2 model file: the column set and the means of the
/// columns no part uses in the wrapper, the model without them.
fn downgrade(v2: &Value) -> Value {
    let model = &v2["model"];
    let names = model["columns"]["names"].clone();
    let means = model["columns"]["means"].as_array().unwrap().clone();
    let used: Vec<u64> = model["parts"]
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
    let fixed: Vec<Value> = means
        .iter()
        .enumerate()
        .filter(|(c, _)| !used.contains(&(*c as u64)))
        .map(|(c, m)| json!({"column": c, "value": m}))
        .collect();
    let mut inner = model.clone();
    inner.as_object_mut().unwrap().remove("columns");
    inner["format_version"] = 1.into();
    let mut v1 = json!({
        "format": v2["format"],
        "version": 1,
        "source": v2["source"],
        "columns": names,
        "fixed_columns": fixed,
        "fit": v2["fit"],
        "model": inner,
    });
    for key in ["skeleton", "root_start"] {
        if let Some(x) = v2.get(key) {
            v1[key] = x.clone();
        }
    }
    v1
}

#[test]
#[ignore = "writes tests/fixtures/ (only when a version is added)"]
fn write_fixtures() {
    let work = common::workdir("fixtures", "write");
    std::fs::create_dir_all(dir()).unwrap();
    // A BVH walk (fixed gains: a model version 1 wrapper can hold) and a CSV model.
    let bvh_v2 = dir().join("model_v2_bvh.json");
    ok(&[
        "fit",
        s(&recording("cmu_35_01_walk.bvh")),
        "--skip",
        "1",
        "--downsample",
        "8",
        "--iterations",
        "20",
        "--dynamics-gain",
        "fixed",
        "--quiet",
        "-o",
        s(&bvh_v2),
    ]);
    let csv_v2 = common::fit(&work);
    std::fs::copy(&csv_v2, dir().join("model_v2_csv.json")).unwrap();
    let v2: Value = serde_json::from_str(&std::fs::read_to_string(&bvh_v2).unwrap()).unwrap();
    let bvh_v1 = dir().join("model_v1_bvh.json");
    std::fs::write(&bvh_v1, serde_json::to_string(&downgrade(&v2)).unwrap()).unwrap();
    let primitive = dir().join("primitive_file_v1.json");
    ok(&["extract", s(&bvh_v2), "lower", "-o", s(&primitive)]);
    let mut expected = Vec::new();
    for (file, kind, version) in [
        (
            "model_v1_bvh.json",
            "BVH walk, wrapper version 1 (columns in the wrapper)",
            1,
        ),
        ("model_v2_bvh.json", "BVH walk, wrapper version 2", 2),
        (
            "model_v2_csv.json",
            "two-part CSV, wrapper version 2, learned gains",
            2,
        ),
    ] {
        let path = dir().join(file);
        expected.push(Expected {
            file: file.into(),
            kind: kind.into(),
            version,
            objective: objective(&path),
            generated: generated(&path, &work),
        });
    }
    // The primitive composed alone: a one-part model file to generate from.
    let alone = work.join("alone.json");
    ok(&["compose", s(&primitive), "-o", s(&alone)]);
    expected.push(Expected {
        file: "primitive_file_v1.json".into(),
        kind: "primitive file of the BVH walk's lower part, composed alone".into(),
        version: 1,
        objective: objective(&alone),
        generated: generated(&alone, &work),
    });
    std::fs::write(
        dir().join("expected.json"),
        serde_json::to_string_pretty(&expected).unwrap(),
    )
    .unwrap();
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

#[test]
fn model_files_of_every_version_keep_their_numbers() {
    let work = common::workdir("fixtures", "check");
    let expected: Vec<Expected> =
        serde_json::from_str(&std::fs::read_to_string(dir().join("expected.json")).unwrap())
            .unwrap();
    assert_eq!(expected.len(), 4);
    for e in &expected {
        let mut file = dir().join(&e.file);
        if e.file.starts_with("primitive") {
            let alone = work.join("alone.json");
            ok(&["compose", s(&file), "-o", s(&alone)]);
            file = alone;
        } else {
            // The program reads it, and prints the objective it holds.
            let out = ok(&["inspect", s(&file)]);
            let key = "objective (negative log posterior):";
            let at = out.find(key).unwrap_or_else(|| panic!("{out}")) + key.len();
            let printed: f64 = out[at..]
                .split_whitespace()
                .next()
                .unwrap()
                .parse()
                .unwrap();
            assert!(
                (printed - e.objective).abs() <= 1e-4 * e.objective.abs().max(1.0),
                "{}: inspect prints {printed}, expected {}",
                e.file,
                e.objective
            );
        }
        let got = objective(&file);
        assert!(
            close(got, e.objective, 1e-10),
            "{} ({}): objective {got} against {}",
            e.file,
            e.kind,
            e.objective
        );
        let frames = generated(&file, &work);
        assert_eq!(frames.len(), e.generated.len(), "{}", e.file);
        for (t, (a, b)) in frames.iter().zip(&e.generated).enumerate() {
            assert_eq!(a.len(), b.len(), "{}", e.file);
            for (c, (x, y)) in a.iter().zip(b).enumerate() {
                assert!(
                    close(*x, *y, 1e-6),
                    "{} ({}): generated frame {t} column {c}: {x} against {y}",
                    e.file,
                    e.kind
                );
            }
        }
    }
}
