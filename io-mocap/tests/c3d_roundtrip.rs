//! Write → read round trips of the real files in every processor format and storage type.
#![cfg(workspace_data)] // every test here reads ../data (see build.rs)

use io_mocap::c3d::{
    C3d, ParamData, Parameter, PointSample, Processor, Storage, read_c3d, read_c3d_file, write_c3d,
};

const FILES: [&str; 3] = [
    "gaitalytics_treadmill_walk_events.c3d",
    "biomdp_kistler_COP_int16.c3d",
    "skinematics_LeftFoot-marche01_imu_analog.c3d",
];

fn load(name: &str) -> C3d {
    read_c3d_file(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Parameters the writer rewrites to describe the data it writes.
fn rewritten(group: &str, name: &str) -> bool {
    matches!(
        (group, name),
        ("POINT", "SCALE" | "USED" | "DATA_START" | "FRAMES" | "RATE")
            | (
                "ANALOG",
                "SCALE" | "OFFSET" | "GEN_SCALE" | "FORMAT" | "USED"
            )
    )
}

fn check_same(orig: &C3d, back: &C3d, processor: Processor, storage: Storage) {
    let tag = format!("{processor:?}/{storage:?}");
    assert_eq!(back.processor, processor, "{tag}");
    assert_eq!(back.storage, storage, "{tag}");
    let (p, q) = (&orig.points, &back.points);
    assert_eq!(q.n_frames, p.n_frames, "{tag}");
    assert_eq!(q.n_points, p.n_points, "{tag}");
    assert_eq!(q.first_frame, p.first_frame, "{tag}");
    assert_eq!(q.rate, p.rate, "{tag}");
    assert_eq!(q.labels, p.labels, "{tag}");
    assert_eq!(back.header.events, orig.header.events, "{tag}");
    assert_eq!(back.events(), orig.events(), "{tag}");
    // Points: validity identical; float exact; int to half a quantisation step.
    let step = q.scale.abs() as f64;
    for (a, b) in p.samples.iter().zip(&q.samples) {
        match (a, b) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                for k in 0..3 {
                    match storage {
                        Storage::Float => assert_eq!(a.xyz[k], b.xyz[k], "{tag}"),
                        Storage::Int16 => {
                            let err = (a.xyz[k] as f64 - b.xyz[k] as f64).abs();
                            assert!(
                                err <= 0.5 * step * (1.0 + 1e-6) + 1e-6 * (a.xyz[k].abs() as f64),
                                "{tag}: {err} > {step}/2"
                            );
                        }
                    }
                }
                if storage == Storage::Float || a.residual / (q.scale.abs()) < 255.0 {
                    assert!(
                        (a.residual - b.residual).abs() <= 0.5 * q.scale.abs() * 1.0001,
                        "{tag}"
                    );
                }
            }
            _ => panic!("{tag}: validity changed: {a:?} vs {b:?}"),
        }
    }
    // Analog: float exact; int to half a step of the written channel scale.
    let (a, b) = (&orig.analog, &back.analog);
    assert_eq!(b.n_channels, a.n_channels, "{tag}");
    assert_eq!(b.samples_per_frame, a.samples_per_frame, "{tag}");
    assert_eq!(b.rate, a.rate, "{tag}");
    assert_eq!(b.labels, a.labels, "{tag}");
    assert_eq!(b.units, a.units, "{tag}");
    for (i, (&x, &y)) in a.values.iter().zip(&b.values).enumerate() {
        match storage {
            Storage::Float => assert_eq!(x, y, "{tag}"),
            Storage::Int16 => {
                let s = b.scale[i % b.n_channels].abs();
                let err = (x as f64 - y as f64).abs();
                assert!(
                    err <= 0.5 * s * (1.0 + 1e-6) + 1e-6 * x.abs() as f64,
                    "{tag}: ch {} err {err} step {s}",
                    i % b.n_channels
                );
            }
        }
    }
    // Every other parameter survives unchanged (types, dimensions, values, descriptions, locks).
    for g in &orig.parameters.groups {
        let h = back
            .parameters
            .group(&g.name)
            .unwrap_or_else(|| panic!("{tag}: group {}", g.name));
        assert_eq!(
            (h.id, &h.description, h.locked),
            (g.id, &g.description, g.locked),
            "{tag}"
        );
        for par in &g.parameters {
            if rewritten(&g.name, &par.name) {
                continue;
            }
            let got = back.parameters.get(&g.name, &par.name).unwrap();
            assert_eq!(got, par, "{tag}: {}:{}", g.name, par.name);
        }
    }
}

#[test]
fn every_file_round_trips_in_every_format() {
    for name in FILES {
        let orig = load(name);
        for processor in Processor::ALL {
            for storage in [Storage::Int16, Storage::Float] {
                let bytes = write_c3d(&orig, processor, storage).unwrap();
                assert_eq!(bytes.len() % 512, 0);
                let back = read_c3d(&bytes).unwrap();
                check_same(&orig, &back, processor, storage);
                // A second generation is byte-identical: the writer is deterministic and the
                // reader loses nothing it wrote.
                let again = write_c3d(&back, processor, storage).unwrap();
                assert_eq!(again, bytes, "{name} {processor:?}/{storage:?}");
            }
        }
    }
}

#[test]
fn formats_differ_on_disk_but_not_in_content() {
    let orig = load("biomdp_kistler_COP_int16.c3d");
    let intel = write_c3d(&orig, Processor::Intel, Storage::Int16).unwrap();
    let mips = write_c3d(&orig, Processor::Mips, Storage::Int16).unwrap();
    assert_ne!(intel, mips);
    // Integer kept at the file's own scales: int16 → int16 reproduces the values exactly.
    let back = read_c3d(&intel).unwrap();
    assert_eq!(back.analog.values, orig.analog.values);
    assert_eq!(read_c3d(&mips).unwrap().analog.values, orig.analog.values);
    // DEC and Intel share integer byte order; their float fields differ.
    let dec = write_c3d(&orig, Processor::Dec, Storage::Float).unwrap();
    let intel_f = write_c3d(&orig, Processor::Intel, Storage::Float).unwrap();
    assert_ne!(dec, intel_f);
    assert_eq!(dec[512 + 3], 85);
    assert_eq!(intel_f[512 + 3], 84);
    assert_eq!(mips[512 + 3], 86);
}

#[test]
fn residuals_cameras_missing_and_locks_round_trip() {
    // A short piece of the treadmill file with hand-set residuals, camera masks, gaps and a
    // locked parameter.
    let mut c = load("gaitalytics_treadmill_walk_events.c3d");
    let n = c.points.n_points;
    let frames = 30;
    c.points.samples.truncate(frames * n);
    c.analog
        .values
        .truncate(frames * c.analog.n_channels * c.analog.samples_per_frame);
    c.points.n_frames = frames;
    c.analog.n_samples = frames * c.analog.samples_per_frame;
    c.parameters.remove("TRIAL", "ACTUAL_END_FIELD");
    c.parameters.remove("TRIAL", "ACTUAL_START_FIELD");
    for (i, s) in c.points.samples.iter_mut().enumerate() {
        if i % 7 == 0 {
            *s = None;
        } else if let Some(s) = s {
            s.residual = (i % 50) as f32 * 0.01;
            s.cameras = (i % 100) as u8;
        }
    }
    let mut locked = Parameter::new("NOTE", vec![3], ParamData::Int16(vec![-5, 0, 32767]));
    locked.locked = true;
    locked.description = "locked test parameter".into();
    c.parameters.set("PROCESSING", locked.clone());
    c.parameters.groups[0].locked = true;
    for processor in Processor::ALL {
        for storage in [Storage::Int16, Storage::Float] {
            let back = read_c3d(&write_c3d(&c, processor, storage).unwrap()).unwrap();
            assert_eq!(back.parameters.get("PROCESSING", "NOTE"), Some(&locked));
            assert!(back.parameters.groups[0].locked);
            let mut n_missing = 0;
            for (a, b) in c.points.samples.iter().zip(&back.points.samples) {
                match (a, b) {
                    (None, None) => n_missing += 1,
                    (Some(a), Some(b)) => {
                        let PointSample {
                            residual, cameras, ..
                        } = *b;
                        assert_eq!(cameras, a.cameras);
                        let step = back.points.scale.abs();
                        if storage == Storage::Float {
                            assert!((residual - a.residual).abs() <= 0.5 * step * 1.001);
                        } else {
                            // Int storage re-quantises residuals to the new scale (clamped at 255).
                            let want = (a.residual / step).round().min(255.0) * step;
                            assert!((residual - want).abs() <= 1e-3 * step);
                        }
                    }
                    _ => panic!("validity changed"),
                }
            }
            assert_eq!(
                n_missing,
                c.points.samples.iter().filter(|s| s.is_none()).count()
            );
        }
    }
}

#[test]
fn writer_rejects_inconsistent_recordings() {
    let mut c = load("biomdp_kistler_COP_int16.c3d");
    c.analog.values.pop();
    assert!(write_c3d(&c, Processor::Intel, Storage::Float).is_err());
    let mut c = load("skinematics_LeftFoot-marche01_imu_analog.c3d");
    c.analog.values[5] = f32::INFINITY;
    // Intel float can store inf but the reader rejects it; DEC cannot store it at all.
    assert!(write_c3d(&c, Processor::Dec, Storage::Float).is_err());
    let bytes = write_c3d(&c, Processor::Intel, Storage::Float).unwrap();
    assert!(read_c3d(&bytes).is_err());
}
