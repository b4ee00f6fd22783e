//! Cross-validation of small models end to end: folds never train on held-out frames, every
//! table row is there with its exact name, and bad settings are clear errors.

use cgpdm::evaluate::{
    Baseline, EvalError, EvalSettings, FoldPlan, Progress, cross_validate, evaluate_fold, folds,
};
use cgpdm::{CgpdmConfig, FitOptions, PartSpec};
use faer::Mat;

/// Two coupled parts of two columns each, oscillating with period ~16 frames, with a
/// seed-dependent phase and frequency.
fn data(n: usize, seed: u64) -> Mat<f64> {
    let f = 0.4 + 0.01 * seed as f64;
    Mat::from_fn(n, 5, |t, c| {
        let a = t as f64 * f + 0.3 * seed as f64;
        match c {
            0 => a.sin(),
            1 => (a + 1.0).sin(),
            2 => 0.8 * (a - 0.7).sin(),
            3 => 0.8 * (a + 0.4).cos(),
            _ => 7.0, // used by no part
        }
    })
}

fn config() -> CgpdmConfig {
    CgpdmConfig::new(vec![
        PartSpec::new("upper", vec![0, 1], 1),
        PartSpec::new("lower", vec![2, 3], 1),
    ])
}

fn settings() -> EvalSettings {
    let mut s = EvalSettings::new(1.0 / 10.0);
    s.horizon = Some(4);
    s.quality_seconds = 6.0;
    s
}

#[test]
fn the_fit_never_sees_a_held_out_frame() {
    // Dense and sparse models (8 inducing inputs per term for 32 training frames) alike.
    for (seed, config) in [(0, config()), (1, config()), (0, config().with_inducing(8))] {
        let y = data(48, seed);
        let lengths = [48];
        let plan = FoldPlan::Auto { folds: 3 };
        for fold in folds::split(&lengths, plan, 2).unwrap() {
            // Poison the held-out frames in the copy that training is drawn from: a model that
            // read one of them would fail on a non-finite value.
            let mut poisoned = y.clone();
            for i in fold.held_out.clone() {
                for j in 0..y.ncols() {
                    poisoned[(i, j)] = f64::NAN;
                }
            }
            let train = fold.training_data(poisoned.as_ref());
            assert_eq!(train.nrows(), 32);
            let held_out = fold.held_out_data(y.as_ref());
            let mut s = settings();
            s.models = vec![Baseline::Cgpdm, Baseline::Gpdm, Baseline::NearestNeighbour];
            let scores = evaluate_fold(
                fold.index,
                train.as_ref(),
                &fold.training_lengths(),
                held_out.as_ref(),
                &config,
                &FitOptions::scg(15),
                &s,
                &mut |_| {},
            )
            .unwrap();
            assert_eq!(scores.len(), 3);
            for m in &scores {
                let e = &m.errors;
                for v in [e.step1, e.step_k, e.rollout, e.dtw] {
                    assert!(v.mse.is_finite() && v.mse >= 0.0, "{}: {e:?}", m.model);
                }
            }
        }
    }
}

#[test]
fn every_row_on_every_fold_with_progress() {
    let y = Mat::from_fn(60, 5, |i, j| {
        if i < 30 {
            data(30, 0)[(i, j)]
        } else {
            data(30, 1)[(i - 30, j)]
        }
    });
    let mut lines = Vec::new();
    let eval = cross_validate(
        y.as_ref(),
        &[30, 30],
        &config(),
        &FitOptions::scg(15),
        &settings(),
        &mut |p| match p {
            Progress::Fold { fold, of } => lines.push(format!("fold {}/{of}", fold.index + 1)),
            Progress::Model { fold, model } => lines.push(format!("{fold} {}", model.name())),
            Progress::Scored { .. } => {}
        },
    )
    .unwrap();
    assert_eq!(eval.folds.len(), 2, "leave one sequence out");
    assert_eq!(eval.horizon, 4);
    assert_eq!(lines.len(), 2 * (1 + 10));
    let csv = eval.summary.to_csv();
    let names: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "cgpdm",
            "cgpdm-decoupled",
            "cgpdm-separate",
            "cgpdm-couplings-only",
            "gpdm",
            "mean-pose",
            "nearest-neighbour",
            "zero-velocity",
            "constant-velocity",
            "dmp"
        ]
    );
    for c in [
        "mse@4",
        "dtw",
        "amp_upper",
        "amp_lower",
        "period_upper",
        "fit_s",
        "err@80ms",
        "err@160ms",
        "err@320ms",
        "err@400ms",
        "err@1s",
    ] {
        assert!(eval.summary.columns.iter().any(|k| k == c), "no column {c}");
    }
    // The mean pose has no amplitude and dies; its held-out roll-out error is about the
    // held-out variance (it is the training mean, not the held-out one).
    let amp = eval.summary.get("mean-pose", "amp_upper").unwrap();
    assert!(amp.mean < 1e-12, "{amp:?}");
    assert_eq!(eval.summary.get("mean-pose", "died").unwrap().mean, 1.0);
    let rel = eval.summary.get("mean-pose", "dtw_rel").unwrap();
    assert!(rel.mean > 0.8 && rel.mean < 1.5, "{rel:?}");
    // The decoupled model is the same fit.
    let fit = |m: &str| eval.summary.get(m, "fit_s").unwrap().mean;
    assert_eq!(fit("cgpdm"), fit("cgpdm-decoupled"));
    // The couplings-only row is the separate fit and its couplings stage: it takes longer.
    assert!(fit("cgpdm-couplings-only") >= fit("cgpdm-separate"));
    for f in &eval.folds {
        let it = |m: &str| {
            let s = f.models.iter().find(|s| s.model == m).unwrap();
            s.fit.as_ref().unwrap().iterations
        };
        assert!(it("cgpdm-couplings-only") > it("cgpdm-separate"));
    }
    // The JSON holds everything and reads back.
    let json = serde_json::to_string(&eval).unwrap();
    let back: cgpdm::evaluate::Evaluation = serde_json::from_str(&json).unwrap();
    assert_eq!(back.summary.rows.len(), 10);
    // Every row has the err@ columns (1 s at 10 frames per second: the 10th predicted frame).
    for r in &eval.summary.rows {
        let e = eval.summary.get(&r.model, "err@1s").unwrap();
        assert!(
            e.mean.is_finite() && e.mean >= 0.0 && e.n == 2,
            "{}: {e:?}",
            r.model
        );
    }
    assert_eq!(eval.folds[0].models[0].horizons[4].step, 10);
    assert!(!eval.summary.to_text(&[]).is_empty());
}

#[test]
fn bad_settings_are_clear_errors() {
    let y = data(40, 0);
    let fit = FitOptions::scg(2);
    let run = |lengths: &[usize], s: &EvalSettings| {
        cross_validate(
            y.subrows(0, lengths.iter().sum()),
            lengths,
            &config(),
            &fit,
            s,
            &mut |_| {},
        )
    };
    let mut s = settings();
    s.folds = FoldPlan::Auto { folds: 1 };
    assert!(matches!(run(&[40], &s), Err(EvalError::TooFewFolds(1))));
    s.folds = FoldPlan::Auto { folds: 11 };
    let e = run(&[40], &s).unwrap_err();
    assert!(matches!(e, EvalError::FoldTooShort { fold: 0, .. }), "{e}");
    let mut s = settings();
    s.horizon = Some(0);
    let e = run(&[40], &s).unwrap_err();
    assert!(e.to_string().contains("horizon"), "{e}");
    // A horizon longer than a held-out fold allows names the setting.
    s.horizon = Some(12);
    let e = run(&[40], &s).unwrap_err();
    assert!(e.to_string().contains("horizon"), "{e}");
    // A single short sequence.
    let e = run(&[6], &settings()).unwrap_err();
    assert!(matches!(e, EvalError::FoldTooShort { .. }), "{e}");
    assert!(
        run(&[20, 10], &{
            let mut s = settings();
            s.frame_time = 0.0;
            s
        })
        .is_err()
    );
}

#[test]
fn velocity_baselines_on_a_ramp_and_horizons_past_the_fold() {
    // Two sequences of a ramp in every column (slopes differ per column): constant velocity
    // predicts the held-out ramp exactly, zero velocity falls behind by k × slope; the
    // baselines need no fit.
    let slope = [0.1, -0.2, 0.05, 0.3, 0.0];
    let ramp = |t: usize, j: usize, start: f64| start + slope[j] * t as f64;
    let y = Mat::from_fn(50, 5, |i, j| {
        if i < 25 {
            ramp(i, j, 0.0)
        } else {
            ramp(i - 25, j, 1.0)
        }
    });
    let mut s = settings();
    s.models = vec![Baseline::ConstantVelocity, Baseline::ZeroVelocity];
    // 100 ms … 2 s at 10 frames per second: frames 1, 5, 20; 5 s (frame 50) is past the
    // 25-frame held-out sequences.
    s.horizons_ms = vec![100, 500, 2000, 5000];
    let eval = cross_validate(
        y.as_ref(),
        &[25, 25],
        &config(),
        &FitOptions::scg(1),
        &s,
        &mut |_| {},
    )
    .unwrap();
    let names: Vec<&str> = eval.summary.rows.iter().map(|r| r.model.as_str()).collect();
    assert_eq!(names, ["zero-velocity", "constant-velocity"], "table order");
    let rms = (slope[..4].iter().map(|b| b * b).sum::<f64>() / 4.0).sqrt();
    for (column, k) in [("err@100ms", 1.0), ("err@500ms", 5.0), ("err@2s", 20.0)] {
        let cv = eval.summary.get("constant-velocity", column).unwrap();
        assert!(cv.mean < 1e-12 && cv.n == 2, "{column}: {cv:?}");
        let zv = eval.summary.get("zero-velocity", column).unwrap();
        assert!((zv.mean - k * rms).abs() < 1e-12, "{column}: {zv:?}");
    }
    for m in ["constant-velocity", "zero-velocity"] {
        assert_eq!(eval.summary.get(m, "err@5s"), None);
        for f in &eval.folds {
            let h = f.models.iter().find(|s| s.model == m).unwrap().horizons[3];
            assert_eq!((h.ms, h.step, h.rmse), (5000, 50, None));
        }
    }
    let cv = eval.summary.get("constant-velocity", "dtw").unwrap();
    assert!(cv.mean < 1e-20, "{cv:?}");
    let zv = eval.summary.get("zero-velocity", "step1").unwrap();
    assert!((zv.mean - rms * rms).abs() < 1e-12, "{zv:?}");
    // The held constant pose has no motion; the ramp is every measure's business alike.
    assert_eq!(eval.summary.get("zero-velocity", "died").unwrap().mean, 1.0);
    // "—" in the printed table, empty cells in the CSV.
    let (header, rows) = eval.summary.cells(&["err@2s", "err@5s"]);
    assert_eq!(header, ["model", "err@2s", "err@5s"]);
    assert!(rows.iter().all(|r| r[2] == "—"), "{rows:?}");
    assert!(eval.summary.columns.iter().any(|c| c == "err@5s"));
    let csv = eval.summary.to_csv();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let at = header.iter().position(|c| *c == "err@5s_mean").unwrap();
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!((cells[at], cells[at + 1]), ("", ""), "{line}");
    }
}
