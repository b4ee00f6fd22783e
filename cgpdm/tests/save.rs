//! Save/load of a model: round trip bit for bit, typed errors on bad files.

mod common;

use cgpdm::{Cgpdm, CgpdmError, DynamicsWeight, InitialState};

fn sample_model() -> Cgpdm {
    let mut model = common::random_model(&[3, 2], 2, &[7, 6], 2, 21);
    // A modulated model: the couplings in use differ from the learned ones.
    model.set_coupling(1, 0, f64::INFINITY).unwrap();
    model
}

#[test]
fn round_trip_is_bit_identical() {
    let model = sample_model();
    let json = model.to_json().unwrap();
    let back = Cgpdm::from_json(&json).unwrap();
    let (a, b) = (model.params(), back.params());
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.to_bits(), y.to_bits(), "parameter {i}");
    }
    assert_eq!(
        model.objective().unwrap().to_bits(),
        back.objective().unwrap().to_bits()
    );
    assert_eq!(model.couplings(), back.couplings());
    assert_eq!(model.learned_couplings(), back.learned_couplings());
    assert!(!back.couplings().is_active(1, 0));
    assert!(back.learned_couplings().is_active(1, 0));
    for (p, q) in model.parts().iter().zip(back.parts()) {
        assert_eq!(p, q);
    }
    // Generation is identical too.
    let init = vec![InitialState::training_start(1); 2];
    assert_eq!(
        model.rollout_mean(&init, 12).unwrap(),
        back.rollout_mean(&init, 12).unwrap()
    );
    // And saving the loaded model gives the same file.
    assert_eq!(json, back.to_json().unwrap());
}

#[test]
fn save_and_load_through_a_file() {
    let model = sample_model();
    let dir = std::env::temp_dir().join(format!("cgpdm-save-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    model.save(&path).unwrap();
    let back = Cgpdm::load(&path).unwrap();
    assert_eq!(
        model.objective().unwrap().to_bits(),
        back.objective().unwrap().to_bits()
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let e = Cgpdm::load(dir.join("missing.json")).unwrap_err();
    assert!(matches!(e, CgpdmError::File { .. }), "{e}");
}

fn edit(f: impl FnOnce(&mut serde_json::Value)) -> Result<Cgpdm, CgpdmError> {
    let mut v: serde_json::Value =
        serde_json::from_str(&sample_model().to_json().unwrap()).unwrap();
    f(&mut v);
    Cgpdm::from_json(&v.to_string())
}

#[test]
fn bad_files_give_typed_errors() {
    let e = edit(|v| v["format_version"] = 99.into()).unwrap_err();
    assert!(
        matches!(
            e,
            CgpdmError::UnknownFormatVersion {
                found: 99,
                supported: cgpdm::save::FORMAT_VERSION
            }
        ),
        "{e}"
    );
    let e = edit(|v| v["format"] = "gpdm".into()).unwrap_err();
    assert!(matches!(e, CgpdmError::BadSavedModel(_)), "{e}");
    // A latent matrix one number short.
    let e = edit(|v| {
        v["parts"][0]["latents"].as_array_mut().unwrap().pop();
    })
    .unwrap_err();
    assert!(
        matches!(e, CgpdmError::BadSavedModel(ref s) if s.contains("latents")),
        "{e}"
    );
    // A mean of the wrong length.
    let e = edit(|v| {
        v["parts"][1]["mean"]
            .as_array_mut()
            .unwrap()
            .push(0.0.into());
    })
    .unwrap_err();
    assert!(
        matches!(e, CgpdmError::BadSavedModel(ref s) if s.contains("mean")),
        "{e}"
    );
    // A coupling matrix that is not M×M.
    let e = edit(|v| {
        v["couplings"].as_array_mut().unwrap().pop();
    })
    .unwrap_err();
    assert!(matches!(e, CgpdmError::BadSavedModel(_)), "{e}");
    // Every expert of part 0 cut.
    let e = edit(|v| {
        v["couplings"][0][0] = serde_json::Value::Null;
    })
    .unwrap_err();
    assert!(matches!(e, CgpdmError::AllExpertsCut { r: 0 }), "{e}");
    // Sequences that do not add up to N.
    let e = edit(|v| v["sequence_lengths"] = serde_json::json!([7, 7])).unwrap_err();
    assert!(matches!(e, CgpdmError::Sequences(_)), "{e}");
    // Not JSON at all.
    assert!(matches!(
        Cgpdm::from_json("{ not json"),
        Err(CgpdmError::Json(_))
    ));
}

#[test]
fn dynamics_weight_is_saved_and_old_files_read_as_unit() {
    let model = common::random_model_weighted(&[3, 2], 2, &[7, 6], 2, 22, DynamicsWeight::Balanced);
    let json = model.to_json().unwrap();
    let back = Cgpdm::from_json(&json).unwrap();
    assert_eq!(back.dynamics_weight(), DynamicsWeight::Balanced);
    assert_eq!(
        model.objective().unwrap().to_bits(),
        back.objective().unwrap().to_bits()
    );
    // A file written before the field existed: no "dynamics_weight" key.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(
        v.as_object_mut()
            .unwrap()
            .remove("dynamics_weight")
            .is_some()
    );
    let old = Cgpdm::from_json(&v.to_string()).unwrap();
    assert_eq!(old.dynamics_weight(), DynamicsWeight::Unit);
    let unit = common::random_model(&[3, 2], 2, &[7, 6], 2, 22);
    assert_eq!(
        old.objective().unwrap().to_bits(),
        unit.objective().unwrap().to_bits()
    );
    assert_ne!(
        old.objective().unwrap().to_bits(),
        back.objective().unwrap().to_bits()
    );
}

#[test]
fn saving_replaces_a_file_whole_or_leaves_it() {
    let dir = std::env::temp_dir().join(format!("cgpdm-save-atomic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let path = dir.join("model.json");
    std::fs::write(&path, "old").unwrap();
    let model = sample_model();
    // A directory, or a path in a directory that does not exist: an error, nothing written.
    for bad in [dir.join("sub"), dir.join("missing/model.json")] {
        assert!(matches!(model.save(&bad), Err(CgpdmError::File { .. })));
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
    model.save(&path).unwrap();
    assert_eq!(
        Cgpdm::load(&path).unwrap().objective().unwrap().to_bits(),
        model.objective().unwrap().to_bits()
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["model.json", "sub"], "no temporary file is left");
    std::fs::remove_dir_all(&dir).unwrap();
}
