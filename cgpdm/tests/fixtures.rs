//! Saved models of every kind and format version, written by the library of 2026-12 with their
//! objective values and a short mean roll-out (`tests/fixtures/`): every later library must
//! read them and compute the same numbers (the parameter layout and the terms may be rebuilt
//! inside; the files and their meaning stay).
//!
//! The files are written by the ignored test `write_fixtures`
//! (`cargo test -p cgpdm --test fixtures -- --ignored write_fixtures`); do that only when a new
//! kind or version is added, never to make `saved_models_of_every_kind_keep_their_numbers` pass.

mod common;

use std::path::{Path, PathBuf};

use cgpdm::{BackConstraint, Cgpdm, CgpdmConfig, FitOptions, ModelSparsity, PartSpec};
use serde::{Deserialize, Serialize};

/// Frames of the stored roll-out.
const ROLLOUT_FRAMES: usize = 8;

/// The numbers a fixture must reproduce.
#[derive(Debug, Serialize, Deserialize)]
struct Expected {
    /// File name in `tests/fixtures/`.
    file: String,
    /// What it holds.
    kind: String,
    /// The saved format version.
    format_version: u32,
    /// The negative log posterior (none for a compact model, which has no training data).
    objective: Option<f64>,
    /// The mean roll-out from the training start: frames × all columns, row by row.
    rollout: Vec<Vec<f64>>,
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn rollout(model: &Cgpdm) -> Vec<Vec<f64>> {
    let r = model
        .rollout_mean(&model.training_start(), ROLLOUT_FRAMES)
        .and_then(|r| r.to_matrix(model))
        .unwrap();
    (0..r.nrows())
        .map(|i| (0..r.ncols()).map(|j| r[(i, j)]).collect())
        .collect()
}

/// A two-part model of 36 + 30 frames of smooth random data (the first part with scales W),
/// fitted `iterations` SCG iterations with `options`' back-constraint.
fn fitted(config: impl FnOnce(CgpdmConfig) -> CgpdmConfig, bc: Option<BackConstraint>) -> Cgpdm {
    let y = common::random_data(66, &[3, 2], 5);
    let parts = vec![
        PartSpec::new("upper", vec![0, 1, 2], 2).with_scales(),
        PartSpec::new("lower", vec![3, 4], 1),
    ];
    let mut model = Cgpdm::with_sequences(y.as_ref(), &[36, 30], config(CgpdmConfig::new(parts)))
        .unwrap()
        .with_column_names(["a", "b", "c", "d", "e"].map(String::from).to_vec())
        .unwrap();
    model
        .fit(&FitOptions::scg_fixed(30).with_back_constraint(bc))
        .unwrap();
    model
}

#[test]
#[ignore = "writes tests/fixtures/ (only when a kind or version is added)"]
fn write_fixtures() {
    let dense_fixed = fitted(|c| c.with_dynamics_gain(false), None);
    let sparse_fixed = fitted(
        |c| {
            c.with_dynamics_gain(false)
                .with_sparsity(ModelSparsity::inducing(8))
        },
        None,
    );
    let dense = fitted(|c| c, None);
    let sparse = fitted(|c| c.with_sparsity(ModelSparsity::inducing(8)), None);
    let back = fitted(|c| c, Some(BackConstraint::Linear));
    let legacy = fitted(|c| CgpdmConfig::legacy(c.parts).with_order(1), None);
    let json = |m: &Cgpdm| serde_json::to_value(m.to_saved()).unwrap();
    let compact = |m: &Cgpdm| serde_json::to_value(m.to_saved_compact().unwrap()).unwrap();
    // Version 1: the dense model of the first releases, without a column set (its columns load
    // as column0.. with the unused ones at 0; these models use every column).
    let mut v1 = json(&dense_fixed);
    v1["format_version"] = 1.into();
    v1.as_object_mut().unwrap().remove("columns");
    let cases: Vec<(&str, &str, serde_json::Value)> = vec![
        (
            "cgpdm_v1_dense.json",
            "dense, fixed gains, no column set",
            v1,
        ),
        (
            "cgpdm_v2_dense.json",
            "dense, fixed gains",
            json(&dense_fixed),
        ),
        (
            "cgpdm_v3_sparse.json",
            "sparse (8 inducing inputs per term), fixed gains",
            json(&sparse_fixed),
        ),
        (
            "cgpdm_v3_compact.json",
            "compact (sparse, no training data), fixed gains",
            compact(&sparse_fixed),
        ),
        ("cgpdm_v4_dense.json", "dense, learned gains", json(&dense)),
        (
            "cgpdm_v4_sparse.json",
            "sparse, learned gains",
            json(&sparse),
        ),
        (
            "cgpdm_v4_compact.json",
            "compact, learned gains",
            compact(&sparse),
        ),
        (
            "cgpdm_v4_back_constrained.json",
            "dense, learned gains, latents learned through the linear back-constraint",
            json(&back),
        ),
        (
            "cgpdm_v2_legacy_order1.json",
            "the first releases' settings, order 1",
            json(&legacy),
        ),
    ];
    std::fs::create_dir_all(dir()).unwrap();
    let mut expected = Vec::new();
    for (file, kind, value) in cases {
        let text = serde_json::to_string(&value).unwrap();
        std::fs::write(dir().join(file), &text).unwrap();
        let model = Cgpdm::from_json(&text).unwrap();
        expected.push(Expected {
            file: file.into(),
            kind: kind.into(),
            format_version: value["format_version"].as_u64().unwrap() as u32,
            objective: model.objective().ok(),
            rollout: rollout(&model),
        });
    }
    let primitive = sparse.primitive(0).unwrap();
    std::fs::write(
        dir().join("primitive_v1.json"),
        primitive.to_json().unwrap(),
    )
    .unwrap();
    expected.push(Expected {
        file: "primitive_v1.json".into(),
        kind: "primitive: part upper of the sparse model with learned gains".into(),
        format_version: 1,
        objective: Some(primitive.model().objective().unwrap()),
        rollout: rollout(primitive.model()),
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
fn saved_models_of_every_kind_keep_their_numbers() {
    let text = std::fs::read_to_string(dir().join("expected.json")).unwrap();
    let expected: Vec<Expected> = serde_json::from_str(&text).unwrap();
    assert!(expected.len() >= 10, "{} fixtures", expected.len());
    let mut versions: Vec<u32> = expected.iter().map(|e| e.format_version).collect();
    versions.sort_unstable();
    versions.dedup();
    assert_eq!(
        versions,
        [1, 2, 3, 4],
        "every model format version has a fixture"
    );
    for e in &expected {
        let json = std::fs::read_to_string(dir().join(&e.file)).unwrap();
        let (objective, roll) = if e.file.starts_with("primitive") {
            let p = cgpdm::Primitive::from_json(&json).unwrap();
            (p.model().objective().ok(), rollout(p.model()))
        } else {
            let m = Cgpdm::from_json(&json).unwrap();
            (m.objective().ok(), rollout(&m))
        };
        match (objective, e.objective) {
            (Some(got), Some(want)) => assert!(
                close(got, want, 1e-10),
                "{} ({}): objective {got} against {want}",
                e.file,
                e.kind
            ),
            (None, None) => {}
            (got, want) => panic!("{}: objective {got:?} against {want:?}", e.file),
        }
        assert_eq!(roll.len(), e.rollout.len(), "{}", e.file);
        for (t, (a, b)) in roll.iter().zip(&e.rollout).enumerate() {
            assert_eq!(a.len(), b.len(), "{}", e.file);
            for (c, (x, y)) in a.iter().zip(b).enumerate() {
                assert!(
                    close(*x, *y, 1e-9),
                    "{} ({}): roll-out frame {t} column {c}: {x} against {y}",
                    e.file,
                    e.kind
                );
            }
        }
    }
}
