//! GPLVMs of every kind (dense, sparse, with and without scales W), written by the library of
//! 2026-12 with their objective values and predictions (`tests/fixtures/gplvm.json`): every
//! later library must build the same models from the same parts and compute the same numbers.
//! The crate has no model file of its own, so a fixture holds the parts a model is made of.
//!
//! The file is written by the ignored test `write_fixtures`
//! (`cargo test -p gplvm --test fixtures -- --ignored write_fixtures`); do that only when a new
//! kind is added, never to make `models_of_every_kind_keep_their_numbers` pass.

use std::path::{Path, PathBuf};

use faer::Mat;
use gp_kernels::AnyKernel;
use gp_optim::{Optimizer, ScgOptions};
use gplvm::{Gplvm, GplvmSettings, Hyperprior, Sparsity};
use serde::{Deserialize, Serialize};

/// One model: its parts and the numbers they give.
#[derive(Debug, Serialize, Deserialize)]
struct Fixture {
    kind: String,
    /// Centred data, row by row.
    y_centered: Vec<Vec<f64>>,
    mean: Vec<f64>,
    /// Latents, row by row.
    latents: Vec<Vec<f64>>,
    kernel: AnyKernel,
    w: Option<Vec<f64>>,
    hyperprior: Hyperprior,
    latent_prior_variance: f64,
    /// Inducing inputs of a sparse model, row by row.
    inducing: Option<Vec<Vec<f64>>>,
    objective: f64,
    /// The predictive mean at the first three latents (data mean added), row by row.
    prediction: Vec<Vec<f64>>,
}

fn path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gplvm.json")
}

fn rows(m: faer::MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn mat(r: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(r.len(), r.first().map_or(0, Vec::len), |i, j| r[i][j])
}

fn prediction(m: &Gplvm) -> Vec<Vec<f64>> {
    rows(m.predict(m.latents().subrows(0, 3)).unwrap().mean.as_ref())
}

fn build(f: &Fixture) -> Gplvm {
    let mut m = Gplvm::from_parts(
        mat(&f.y_centered),
        f.mean.clone(),
        mat(&f.latents),
        f.kernel.clone(),
        f.w.clone(),
        f.hyperprior,
        f.latent_prior_variance,
    )
    .unwrap();
    m.set_inducing(f.inducing.as_ref().map(|z| mat(z))).unwrap();
    m
}

#[test]
#[ignore = "writes tests/fixtures/gplvm.json (only when a kind is added)"]
fn write_fixtures() {
    let y = Mat::from_fn(40, 5, |i, j| {
        let t = i as f64 * 0.3;
        (t * (1.0 + 0.2 * j as f64) + j as f64).sin() + 0.03 * ((i * 13 + j * 7) % 5) as f64
    });
    let scg = Optimizer::Scg(ScgOptions {
        max_iterations: 30,
        ..ScgOptions::default()
    });
    let kinds = [
        ("dense", GplvmSettings::default()),
        (
            "dense with scales W",
            GplvmSettings {
                learn_w: true,
                ..GplvmSettings::default()
            },
        ),
        (
            "sparse, 10 inducing inputs, flat hyperprior",
            GplvmSettings {
                sparsity: Sparsity::Inducing(10),
                hyperprior: Hyperprior::Flat,
                ..GplvmSettings::default()
            },
        ),
    ];
    let mut out = Vec::new();
    for (kind, settings) in kinds {
        let mut m = Gplvm::new(y.as_ref(), 2, settings).unwrap();
        m.fit(&scg).unwrap();
        out.push(Fixture {
            kind: kind.into(),
            y_centered: rows(m.y_centered()),
            mean: m.mean().to_vec(),
            latents: rows(m.latents()),
            kernel: m.kernel().clone(),
            w: m.w().map(<[f64]>::to_vec),
            hyperprior: m.hyperprior(),
            latent_prior_variance: m.latent_prior_variance(),
            inducing: m.inducing().map(rows),
            objective: m.objective().unwrap(),
            prediction: prediction(&m),
        });
    }
    std::fs::create_dir_all(path().parent().unwrap()).unwrap();
    std::fs::write(path(), serde_json::to_string_pretty(&out).unwrap()).unwrap();
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

#[test]
fn models_of_every_kind_keep_their_numbers() {
    let fixtures: Vec<Fixture> =
        serde_json::from_str(&std::fs::read_to_string(path()).unwrap()).unwrap();
    assert_eq!(fixtures.len(), 3);
    assert!(fixtures.iter().any(|f| f.inducing.is_some()));
    assert!(fixtures.iter().any(|f| f.w.is_some()));
    for f in &fixtures {
        let m = build(f);
        let got = m.objective().unwrap();
        assert!(
            close(got, f.objective, 1e-10),
            "{}: objective {got} against {}",
            f.kind,
            f.objective
        );
        for (a, b) in prediction(&m).iter().zip(&f.prediction) {
            for (x, y) in a.iter().zip(b) {
                assert!(
                    close(*x, *y, 1e-9),
                    "{}: prediction {x} against {y}",
                    f.kind
                );
            }
        }
    }
}
