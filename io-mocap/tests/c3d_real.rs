//! The real C3D files in `data/`: properties the file itself states, checked against an
//! independent decoding of the raw bytes in the test.

use io_mocap::c3d::read_c3d_file;
#[cfg(workspace_data)]
use io_mocap::c3d::{ParamData, Processor, Storage, read_c3d};

fn path(name: &str) -> String {
    format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[cfg(workspace_data)]
fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(path(name)).unwrap()
}

#[cfg(workspace_data)]
fn le_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

#[cfg(workspace_data)]
fn le_f32(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

#[cfg(workspace_data)]
#[test]
fn treadmill_header_counts_and_labels() {
    let raw = bytes("gaitalytics_treadmill_walk_events.c3d");
    let c = read_c3d(&raw).unwrap();
    assert_eq!(c.processor, Processor::Intel);
    assert_eq!(c.storage, Storage::Float);
    // Frames: header first/last and TRIAL:ACTUAL_*_FIELD agree; the README says 1206 at 100 Hz.
    let (first, last) = (le_u16(&raw, 6), le_u16(&raw, 8));
    assert_eq!(c.points.first_frame, first as u32);
    assert_eq!(c.points.n_frames, (last - first + 1) as usize);
    assert_eq!(c.points.n_frames, 1206);
    assert_eq!(c.points.rate, 100.0);
    assert_eq!(c.points.n_points, 124);
    let used = c.parameters.get("POINT", "USED").unwrap();
    assert_eq!(used.data, ParamData::Int16(vec![124]));
    // Analog: 24 channels × 10 samples per frame at 1 kHz.
    assert_eq!(c.analog.n_channels, 24);
    assert_eq!(c.analog.samples_per_frame, 10);
    assert_eq!(c.analog.rate, 1000.0);
    assert_eq!(
        c.analog.rate,
        c.points.rate * c.analog.samples_per_frame as f32
    );
    assert_eq!(c.analog.n_samples, 12060);
    assert_eq!(c.analog.values.len(), 12060 * 24);
    // The data section fills the file exactly.
    let frame_bytes = 4 * (4 * 124 + 240);
    let start = (le_u16(&raw, 16) as usize - 1) * 512;
    assert_eq!(raw.len(), start + 1206 * frame_bytes);
    // Known labels: raw markers and Plug-in Gait model outputs.
    for label in [
        "LASI",
        "RASI",
        "LKNE",
        "RTOE",
        "C7",
        "LHipAngles",
        "LKneeAngles",
        "RHipAngles",
        "RKneeAngles",
        "LAnkleAngles",
        "LPelvisAngles",
        "LSpineAngles",
        "LThoraxAngles",
        "RThoraxAngles",
        "LHipPower",
        "RKneeMoment",
    ] {
        assert!(c.points.index_of(label).is_some(), "{label} missing");
    }
    assert_eq!(c.points.units, "mm");
    assert_eq!(c.analog.labels[0], "Force.Fx1");
    assert_eq!(c.analog.units[2], "N");
    assert_eq!(
        c.parameters
            .get("FORCE_PLATFORM", "USED")
            .unwrap()
            .first_f64(),
        Some(2.0)
    );
}

#[cfg(workspace_data)]
#[test]
fn treadmill_samples_match_raw_bytes_and_missing_is_none() {
    let raw = bytes("gaitalytics_treadmill_walk_events.c3d");
    let c = read_c3d(&raw).unwrap();
    let start = (le_u16(&raw, 16) as usize - 1) * 512;
    let frame_bytes = 4 * (4 * 124 + 240);
    let mut raw_missing = 0;
    for f in 0..c.points.n_frames {
        for p in 0..124 {
            let at = start + f * frame_bytes + 16 * p;
            let word = le_f32(&raw, at + 12);
            match c.points.get(f, p) {
                None => {
                    assert!(word < 0.0);
                    raw_missing += 1;
                }
                Some(s) => {
                    assert!(word >= 0.0);
                    for k in 0..3 {
                        assert_eq!(s.xyz[k], le_f32(&raw, at + 4 * k));
                    }
                }
            }
        }
        // Analog with scale 1, offset 0, GEN_SCALE 1 in this file: raw floats.
        for i in (0..240).step_by(37) {
            let v = le_f32(&raw, start + f * frame_bytes + 16 * 124 + 4 * i);
            assert_eq!(c.analog.values[f * 240 + i], v);
        }
    }
    // The file does have missing markers, and they are reported as missing, not as zeros.
    assert!(raw_missing > 0);
    assert_eq!(
        c.points.samples.iter().filter(|s| s.is_none()).count(),
        raw_missing
    );
    let traj = c.points.trajectory("LASI").unwrap();
    assert_eq!(traj.len(), 1206);
}

#[cfg(workspace_data)]
#[test]
fn treadmill_parameters_of_every_type_and_shape() {
    let c = read_c3d_file(path("gaitalytics_treadmill_walk_events.c3d")).unwrap();
    let p = &c.parameters;
    let labels = p.get("POINT", "LABELS").unwrap();
    assert_eq!(labels.dims, vec![30, 124]);
    assert!(matches!(labels.data, ParamData::Char(ref v) if v.len() == 30 * 124));
    let flags = p.get("EVENT", "GENERIC_FLAGS").unwrap();
    assert!(matches!(flags.data, ParamData::Byte(ref v) if v.len() == 43));
    let corners = p.get("FORCE_PLATFORM", "CORNERS").unwrap();
    assert_eq!(corners.dims, vec![3, 4, 2]);
    assert!(matches!(corners.data, ParamData::Float(ref v) if v.len() == 24));
    let types = p.get("POINT", "TYPE_GROUPS").unwrap();
    assert_eq!(types.dims, vec![20, 2, 5]);
    assert_eq!(types.as_strings().len(), 10);
    assert!(matches!(
        p.get("ANALOG", "OFFSET").unwrap().data,
        ParamData::Int16(ref v) if v.len() == 24
    ));
    // Empty arrays (a zero dimension) are kept as such.
    assert!(p.get("POINT", "MOVIE_DELAY").unwrap().data.is_empty());
    // The treadmill force plates have 4 corners of 3 coordinates each: corners form a
    // rectangle (opposite sides equal) — a property of the geometry, not of the reader.
    let v = corners.as_f64s();
    let c0 = |i: usize, k: usize| v[i * 3 + k];
    let d =
        |a: usize, b: usize| ((0..3).map(|k| (c0(a, k) - c0(b, k)).powi(2)).sum::<f64>()).sqrt();
    assert!((d(0, 1) - d(2, 3)).abs() < 1.0, "{} {}", d(0, 1), d(2, 3));
    // Events: EVENT:USED = 43, all inside the trial.
    let events = c.events();
    assert_eq!(events.len(), 43);
    let t0 = (c.points.first_frame as f64 - 1.0) / 100.0;
    let t1 = t0 + c.points.n_frames as f64 / 100.0;
    for e in &events {
        assert!(e.time >= t0 - 0.01 && e.time <= t1 + 0.01, "{e:?}");
        assert!(
            e.context == "Left" || e.context == "Right" || e.context == "General",
            "{e:?}"
        );
    }
    assert!(events.iter().any(|e| e.label == "Foot Strike"));
}

#[cfg(workspace_data)]
#[test]
fn kistler_is_analog_only_int16() {
    let raw = bytes("biomdp_kistler_COP_int16.c3d");
    let c = read_c3d(&raw).unwrap();
    assert_eq!(c.storage, Storage::Int16);
    assert_eq!(c.points.n_points, 0);
    assert_eq!(c.analog.n_channels, 8);
    assert_eq!(c.analog.rate, 1000.0);
    assert_eq!(
        c.analog.n_samples,
        c.points.n_frames * c.analog.samples_per_frame
    );
    assert_eq!(
        c.analog.labels,
        ["Fx12", "Fx34", "Fy14", "Fy23", "Fz1", "Fz2", "Fz3", "Fz4"]
    );
    // Independent scaling of the raw int16 values: (raw − offset) · scale · gen_scale.
    let scale = c.parameters.get("ANALOG", "SCALE").unwrap().as_f64s();
    let offset = c.parameters.get("ANALOG", "OFFSET").unwrap().as_f64s();
    let gen_scale = c
        .parameters
        .get("ANALOG", "GEN_SCALE")
        .unwrap()
        .first_f64()
        .unwrap();
    let start = (le_u16(&raw, 16) as usize - 1) * 512;
    assert_eq!(raw.len(), start + c.analog.n_samples * 8 * 2);
    for s in (0..c.analog.n_samples).step_by(997) {
        for ch in 0..8 {
            let r = i16::from_le_bytes([
                raw[start + 16 * s + 2 * ch],
                raw[start + 16 * s + 2 * ch + 1],
            ]);
            let want = ((r as f64 - offset[ch]) * scale[ch] * gen_scale) as f32;
            assert_eq!(c.analog.values[s * 8 + ch], want);
        }
    }
    // The vertical load cells carry the subject's weight on average.
    let fz: f64 = (4..8)
        .map(|ch| c.analog.channel(ch).iter().map(|&v| v as f64).sum::<f64>())
        .sum();
    assert!(fz / c.analog.n_samples as f64 > 100.0);
}

#[cfg(workspace_data)]
#[test]
fn skinematics_imu_is_analog_only_at_1200_hz() {
    let c = read_c3d_file(path("skinematics_LeftFoot-marche01_imu_analog.c3d")).unwrap();
    assert_eq!(c.points.n_points, 0);
    assert_eq!(c.analog.n_channels, 15);
    assert_eq!(c.analog.rate, 1200.0);
    assert_eq!(c.analog.samples_per_frame, 24);
    assert_eq!(c.analog.n_samples, c.points.n_frames * 24);
    assert!(c.analog.index_of("accel.x").is_some());
    let gyro = c.analog.index_of("gyro.z").unwrap();
    assert_eq!(c.analog.units[gyro], "rad/s");
    // Gravity: in the stance phases the foot is still, so the quietest 0.1 s window of the
    // accelerometer magnitude reads about 1 g (the values are in m/s²) — a property of the
    // recording, not of the reader.
    let ax = c.analog.channel_by_label("accel.x").unwrap();
    let ay = c.analog.channel_by_label("accel.y").unwrap();
    let az = c.analog.channel_by_label("accel.z").unwrap();
    let norm: Vec<f64> = (0..ax.len())
        .map(|i| ((ax[i] as f64).powi(2) + (ay[i] as f64).powi(2) + (az[i] as f64).powi(2)).sqrt())
        .collect();
    let quietest = norm
        .windows(120)
        .step_by(60)
        .map(|w| {
            let m = w.iter().sum::<f64>() / w.len() as f64;
            let var = w.iter().map(|x| (x - m).powi(2)).sum::<f64>() / w.len() as f64;
            (var, m)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap();
    assert!(
        (quietest.1 - 9.81).abs() < 0.5,
        "quietest window: {quietest:?}"
    );
}

#[test]
fn missing_file_is_an_io_error() {
    let e = read_c3d_file(path("no_such_file.c3d")).unwrap_err();
    assert!(e.to_string().contains("no_such_file"));
}
