//! Saved GPDMs of every kind and format version, written by the library of 2026-12 with their
//! objective values and a short mean latent roll-out (`tests/fixtures/`): every later library
//! must read them and compute the same numbers.
//!
//! The files are written by the ignored test `write_fixtures`
//! (`cargo test -p gpdm --test fixtures -- --ignored write_fixtures`); do that only when a new
//! kind or version is added, never to make `saved_models_of_every_kind_keep_their_numbers` pass.

mod common;

use std::path::{Path, PathBuf};

use gp_optim::{Optimizer, ScgOptions};
use gpdm::{Gpdm, GpdmSettings, Sequences, fixed_dynamics_kernel};
use gplvm::Sparsity;
use serde::{Deserialize, Serialize};

/// Frames of the stored roll-out.
const ROLLOUT_FRAMES: usize = 8;

/// The numbers a fixture must reproduce.
#[derive(Debug, Serialize, Deserialize)]
struct Expected {
    file: String,
    kind: String,
    format_version: u32,
    objective: f64,
    /// The mean latent roll-out from the start of sequence 0: frames × q, row by row.
    rollout: Vec<Vec<f64>>,
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn rollout(model: &Gpdm) -> Vec<Vec<f64>> {
    let r = model.rollout_mean(None, ROLLOUT_FRAMES).unwrap().x;
    (0..r.nrows())
        .map(|i| (0..r.ncols()).map(|j| r[(i, j)]).collect())
        .collect()
}

fn fitted(settings: GpdmSettings) -> Gpdm {
    let y = common::data(50, 4);
    let order = settings.order;
    let sequences = Sequences::new(vec![28, 22], 50, order).unwrap();
    let mut model = Gpdm::new(y.as_ref(), 2, sequences, settings).unwrap();
    let scg = Optimizer::Scg(ScgOptions {
        max_iterations: 30,
        ..ScgOptions::default()
    });
    model.fit(&scg).unwrap();
    model
}

#[test]
#[ignore = "writes tests/fixtures/ (only when a kind or version is added)"]
fn write_fixtures() {
    let dense = fitted(GpdmSettings {
        learn_w: true,
        ..GpdmSettings::default()
    });
    let sparse = fitted(GpdmSettings {
        observation_sparsity: Sparsity::Inducing(8),
        dynamics_sparsity: Sparsity::Inducing(8),
        ..GpdmSettings::default()
    });
    let first_order = fitted(GpdmSettings {
        order: 1,
        dynamics_kernel: Some(fixed_dynamics_kernel()),
        ..GpdmSettings::default()
    });
    let cases = [
        (
            "gpdm_v1_dense.json",
            "dense, order 2, scales W, learned dynamics kernel",
            &dense,
        ),
        (
            "gpdm_v2_sparse.json",
            "sparse, 8 inducing inputs per term",
            &sparse,
        ),
        (
            "gpdm_v1_order1_fixed.json",
            "dense, order 1, fixed dynamics kernel",
            &first_order,
        ),
    ];
    std::fs::create_dir_all(dir()).unwrap();
    let mut expected = Vec::new();
    for (file, kind, model) in cases {
        let text = model.to_json().unwrap();
        std::fs::write(dir().join(file), &text).unwrap();
        let back = Gpdm::from_json(&text).unwrap();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        expected.push(Expected {
            file: file.into(),
            kind: kind.into(),
            format_version: value["format_version"].as_u64().unwrap() as u32,
            objective: back.objective().unwrap(),
            rollout: rollout(&back),
        });
    }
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
    let mut versions: Vec<u32> = expected.iter().map(|e| e.format_version).collect();
    versions.sort_unstable();
    versions.dedup();
    assert_eq!(versions, [1, 2], "every format version has a fixture");
    for e in &expected {
        let model =
            Gpdm::from_json(&std::fs::read_to_string(dir().join(&e.file)).unwrap()).unwrap();
        let got = model.objective().unwrap();
        assert!(
            close(got, e.objective, 1e-10),
            "{} ({}): objective {got} against {}",
            e.file,
            e.kind,
            e.objective
        );
        let roll = rollout(&model);
        assert_eq!(roll.len(), e.rollout.len());
        for (t, (a, b)) in roll.iter().zip(&e.rollout).enumerate() {
            for (c, (x, y)) in a.iter().zip(b).enumerate() {
                assert!(
                    close(*x, *y, 1e-9),
                    "{} ({}): roll-out frame {t} latent {c}: {x} against {y}",
                    e.file,
                    e.kind
                );
            }
        }
    }
}
