//! The model side of the recording pipeline: the column set a model remembers, constant
//! columns left out, part lookup by name, a roll-out put back into all columns, and the column
//! set in saved files (format version 2, version 1 still read).

use cgpdm::{
    Cgpdm, CgpdmConfig, CgpdmError, InitialState, PartSpec, Rollout, drop_constant_columns,
};
use faer::Mat;

/// 30 frames of 6 columns: 0, 1 a wave, 2 constant, 3, 4 a wave, 5 constant (used by no part).
fn data() -> Mat<f64> {
    Mat::from_fn(30, 6, |t, c| match c {
        2 => -1.25,
        5 => 7.0,
        _ => ((t as f64) * 0.4 + c as f64).sin() * (1.0 + c as f64),
    })
}

fn model() -> Cgpdm {
    model_with_gain(true)
}

/// The test model, with the learned dynamics gain (the default) or the paper's fixed one.
fn model_with_gain(learned: bool) -> Cgpdm {
    let y = data();
    let config = CgpdmConfig::new(vec![
        PartSpec::new("upper", vec![0, 1], 1),
        PartSpec::new("lower", vec![3, 4], 1),
    ])
    .with_dynamics_gain(learned);
    let names = ["a", "b", "k", "c", "d", "z"].map(String::from).to_vec();
    Cgpdm::with_sequences(y.as_ref(), &[30], config)
        .unwrap()
        .with_column_names(names)
        .unwrap()
}

#[test]
fn constant_columns_are_removed_from_their_parts_and_reported() {
    let y = data();
    let mut parts = vec![vec![0, 1, 2], vec![3, 4]];
    let dropped = drop_constant_columns(y.as_ref(), &mut parts, 1e-6).unwrap();
    assert_eq!(parts, vec![vec![0, 1], vec![3, 4]]);
    assert_eq!(dropped.len(), 1);
    assert_eq!((dropped[0].part, dropped[0].column), (0, 2));
    assert_eq!(dropped[0].std, 0.0);
    // The threshold is the population s.d.: column 0 is sin(0.4 t) with s.d. well above 0.5,
    // so a threshold of 10 would empty part 0 — an error, and the lists stay as they were.
    let mut parts = vec![vec![0, 2], vec![3, 4]];
    let e = drop_constant_columns(y.as_ref(), &mut parts, 10.0).unwrap_err();
    assert!(matches!(e, CgpdmError::ConstantPart { part: 0, .. }), "{e}");
    assert_eq!(parts, vec![vec![0, 2], vec![3, 4]]);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(drop_constant_columns(y.as_ref(), &mut parts, bad).is_err());
    }
    assert!(drop_constant_columns(y.as_ref(), &mut [vec![9]], 0.0).is_err());
}

#[test]
fn a_model_remembers_every_column_and_finds_parts_by_name() {
    let m = model();
    let y = data();
    assert_eq!(m.columns().len(), 6);
    assert_eq!(m.columns().names()[5], "z");
    assert_eq!(m.columns().index_of("k"), Some(2));
    assert_eq!(m.unused_columns(), [2, 5]);
    for c in 0..6 {
        let mean = (0..30).map(|i| y[(i, c)]).sum::<f64>() / 30.0;
        assert!((m.columns().means()[c] - mean).abs() < 1e-12, "column {c}");
    }
    assert_eq!(m.part_index("lower").unwrap(), 1);
    let e = m.part_index("legs").unwrap_err();
    assert_eq!(
        e.to_string(),
        "unknown part `legs` (the model's parts: upper, lower)"
    );
    // Names: as many as columns, none empty, none twice.
    for names in [
        vec!["a"; 5],
        vec!["a", "b", "c", "d", "e", "a"],
        vec!["a", "b", "", "d", "e", "f"],
    ] {
        let names = names.into_iter().map(String::from).collect();
        assert!(matches!(
            model().with_column_names(names),
            Err(CgpdmError::BadColumns(_))
        ));
    }
}

#[test]
fn a_roll_out_goes_back_into_all_columns() {
    let m = model();
    let start = vec![InitialState::training_start(0); 2];
    let r = m.rollout_mean(&start, 12).unwrap();
    let all = r.to_matrix(&m).unwrap();
    let rows = r.to_rows(&m).unwrap();
    assert_eq!((all.nrows(), all.ncols()), (12, 6));
    for t in 0..12 {
        for c in 0..6 {
            assert_eq!(rows[t * 6 + c], all[(t, c)]);
        }
        // Part columns are the part's observations, in the part's column order.
        assert_eq!(all[(t, 1)], r.observations[0][(t, 1)]);
        assert_eq!(all[(t, 3)], r.observations[1][(t, 0)]);
        // Unused columns at their training mean.
        assert_eq!(all[(t, 2)], -1.25);
        assert_eq!(all[(t, 5)], 7.0);
    }
    // A roll-out of another shape is refused.
    let wrong = Rollout {
        latents: r.latents.clone(),
        observations: vec![r.observations[0].clone()],
    };
    assert!(matches!(
        wrong.to_matrix(&m),
        Err(CgpdmError::RolloutMismatch(_))
    ));
    let wrong = Rollout {
        latents: r.latents.clone(),
        observations: vec![
            r.observations[0].as_ref().subrows(0, 5).to_owned(),
            r.observations[1].clone(),
        ],
    };
    assert!(matches!(
        wrong.to_rows(&m),
        Err(CgpdmError::RolloutMismatch(_))
    ));
}

#[test]
fn the_column_set_is_saved_and_version_1_files_still_load() {
    // With learned gains the file is version 4 and keeps its columns.
    let m = model();
    let back = Cgpdm::from_json(&m.to_json().unwrap()).unwrap();
    assert_eq!(back.columns(), m.columns());
    let v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    assert_eq!(v["format_version"], cgpdm::save::FORMAT_VERSION);
    // The paper's model (fixed gains) is still written as version 2, which older readers read.
    let m = model_with_gain(false);
    let back = Cgpdm::from_json(&m.to_json().unwrap()).unwrap();
    assert_eq!(back.columns(), m.columns());
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    assert_eq!(v["format_version"], cgpdm::save::DENSE_FORMAT_VERSION);
    // Version 2 without a column set is damaged.
    let mut no_cols = v.clone();
    no_cols.as_object_mut().unwrap().remove("columns");
    let e = Cgpdm::from_json(&no_cols.to_string()).unwrap_err();
    assert!(e.to_string().contains("needs `columns`"), "{e}");
    // A column set too short for the parts.
    let mut short = v.clone();
    short["columns"]["names"] = serde_json::json!(["a", "b", "c"]);
    short["columns"]["means"] = serde_json::json!([0.0, 0.0, 0.0]);
    let e = Cgpdm::from_json(&short.to_string()).unwrap_err();
    assert!(matches!(e, CgpdmError::BadColumns(_)), "{e}");
    // A version 1 file (no column set): columns up to the last one a part uses, generic names,
    // the unused one between held at 0; everything else identical.
    v["format_version"] = 1.into();
    v.as_object_mut().unwrap().remove("columns");
    let old = Cgpdm::from_json(&v.to_string()).unwrap();
    assert_eq!(old.columns().len(), 5);
    assert_eq!(old.columns().names()[4], "column4");
    assert_eq!(old.columns().means()[2], 0.0);
    assert_eq!(old.columns().means()[0], m.parts()[0].mean()[0]);
    assert_eq!(
        old.objective().unwrap().to_bits(),
        m.objective().unwrap().to_bits()
    );
}

#[test]
fn couplings_out_of_range_are_rejected_naming_the_field() {
    let m = model();
    for (value, field) in [
        (1e300, "learned_couplings[0][1]"),
        (-400.0, "couplings[1][0]"),
    ] {
        let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
        let (key, a, b) = if field.starts_with("learned") {
            ("learned_couplings", 0, 1)
        } else {
            ("couplings", 1, 0)
        };
        v[key][a][b] = value.into();
        let e = Cgpdm::from_json(&v.to_string()).unwrap_err();
        assert!(
            matches!(e, CgpdmError::BadSavedModel(ref s) if s.contains(field)),
            "{e}"
        );
    }
}
