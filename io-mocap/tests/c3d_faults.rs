//! Faults found by mutation testing of the C3D reader: unchecked scales, offsets and rates,
//! quadratic parameter parsing, and raw bytes in messages.

mod common;

use common::many_params::many_parameters_c3d;
use io_mocap::c3d::read_c3d;
#[cfg(workspace_data)]
use io_mocap::c3d::{C3dError, ParamData, Parameter, Processor, Storage, write_c3d};

#[cfg(workspace_data)]
fn data(name: &str) -> Vec<u8> {
    std::fs::read(format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The integer-stored Kistler file with one ANALOG or POINT parameter replaced, written back
/// in integer storage (the writer keeps the file's own analog scales and offsets, so the
/// replaced parameter reaches the reader as it is).
#[cfg(workspace_data)]
fn kistler_with(group: &str, param: Parameter) -> Vec<u8> {
    let mut c = read_c3d(&data("biomdp_kistler_COP_int16.c3d")).unwrap();
    assert_eq!(c.storage, Storage::Int16);
    c.parameters.set(group, param);
    write_c3d(&c, Processor::Intel, Storage::Int16).unwrap()
}

#[cfg(workspace_data)]
#[test]
fn a_nan_analog_offset_in_an_integer_file_is_an_error() {
    let c = read_c3d(&data("biomdp_kistler_COP_int16.c3d")).unwrap();
    let n = c.analog.n_channels;
    // Re-typed as float and NaN for channel 2: before the fix this read as Ok with NaN values.
    let mut offsets = vec![0.0f32; n];
    offsets[2] = f32::NAN;
    let bytes = kistler_with(
        "ANALOG",
        Parameter::new("OFFSET", vec![n as u8], ParamData::Float(offsets)),
    );
    let e = read_c3d(&bytes).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, C3dError::Invalid { .. }), "{msg}");
    assert!(
        msg.contains("ANALOG:OFFSET") && msg.contains("channel 2"),
        "{msg}"
    );
    // A finite float offset is accepted and used.
    let offsets = vec![3.0f32; n];
    let bytes = kistler_with(
        "ANALOG",
        Parameter::new("OFFSET", vec![n as u8], ParamData::Float(offsets)),
    );
    let shifted = read_c3d(&bytes).unwrap();
    let (a, b) = (&c.analog, &shifted.analog);
    let k = 5 * n + 1;
    let expected = a.values[k] as f64 - 3.0 * a.scale[1];
    assert!((b.values[k] as f64 - expected).abs() < 1e-3 * a.scale[1].abs().max(1.0));
}

#[cfg(workspace_data)]
#[test]
fn every_scale_and_rate_is_checked_in_integer_files() {
    let n = read_c3d(&data("biomdp_kistler_COP_int16.c3d"))
        .unwrap()
        .analog
        .n_channels;
    let bad = [
        (
            "ANALOG",
            Parameter::new("GEN_SCALE", vec![], ParamData::Float(vec![f32::NAN])),
            "ANALOG:SCALE",
        ),
        (
            "ANALOG",
            Parameter::new(
                "SCALE",
                vec![n as u8],
                ParamData::Float(vec![f32::INFINITY; n]),
            ),
            "ANALOG:SCALE",
        ),
        (
            "ANALOG",
            Parameter::new("RATE", vec![], ParamData::Float(vec![f32::NAN])),
            "ANALOG:RATE",
        ),
        (
            "ANALOG",
            Parameter::new("OFFSET", vec![n as u8], ParamData::Float(vec![1e30; n])),
            "ANALOG:OFFSET",
        ),
    ];
    for (group, p, what) in bad {
        let name = p.name.clone();
        let e = read_c3d(&kistler_with(group, p)).unwrap_err().to_string();
        assert!(e.contains(what), "{group}:{name}: {e}");
    }
}

#[test]
fn parameter_parsing_is_linear_in_the_number_of_parameters() {
    // 100 000 numbered LABELS parameters and 20 000 group records (ids repeat). A parser that
    // looks up `LABELSk` one by one, or searches the groups for every parameter, does
    // ~5·10⁹ name comparisons here (minutes); a linear one needs well under a second. The
    // budget is generous for a loaded 2-core machine; `cargo run --release -p io-mocap
    // --example c3d_many_parameters` gives the figures.
    let bytes = many_parameters_c3d(20_000, 100_000);
    let t0 = std::time::Instant::now();
    let c = read_c3d(&bytes).unwrap();
    let elapsed = t0.elapsed().as_secs_f64();
    let point = c.parameters.group("POINT").unwrap();
    assert_eq!(point.parameters.len(), 100_000);
    assert_eq!(
        c.parameters
            .get("POINT", "LABELS100000")
            .unwrap()
            .as_strings(),
        ["A"]
    );
    assert!(elapsed < 5.0, "reading took {elapsed:.2} s");
}

/// A minimal file whose parameter section holds one group and one parameter record with the
/// given raw name and body.
fn one_parameter(name: &[u8], body: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 512];
    b[0] = 2;
    b[1] = 0x50;
    b[6] = 1;
    b[8] = 1;
    b[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    b[16] = 3;
    b.extend([1, 0x50, 1, 84]);
    b.extend([5u8, (-1i8) as u8]);
    b.extend(b"POINT");
    b.extend(3u16.to_le_bytes());
    b.push(0);
    b.push(name.len() as u8);
    b.push(1);
    b.extend(name);
    b.extend(((2 + body.len()) as u16).to_le_bytes());
    b.extend(body);
    b.resize(1024, 0);
    b
}

#[test]
fn messages_escape_raw_bytes_and_shorten_long_dimension_lists() {
    // A name with a terminal escape sequence and a non-UTF-8 byte, and a bad type code.
    let e = read_c3d(&one_parameter(b"\x1b[2J\xffX", &[7, 0]))
        .unwrap_err()
        .to_string();
    assert!(!e.chars().any(char::is_control), "{e:?}");
    assert!(e.contains(r"\x1b[2J\xffX"), "{e}");
    // 255 dimensions of 255 elements overflow: the message names the count, not 255 numbers.
    let mut body = vec![4u8, 255];
    body.extend([255u8; 255]);
    let e = read_c3d(&one_parameter(b"BIG", &body))
        .unwrap_err()
        .to_string();
    assert!(e.contains("255 dimensions"), "{e}");
    assert!(e.len() < 200, "{} characters: {e}", e.len());
    // A name longer than a line is shortened.
    let long = vec![b'N'; 120];
    let e = read_c3d(&one_parameter(&long, &[7, 0]))
        .unwrap_err()
        .to_string();
    assert!(e.len() < 160 && e.contains('…'), "{e}");
}

#[cfg(workspace_data)]
#[test]
fn a_nan_analog_offset_in_a_float_file_is_an_error() {
    // The treadmill file in float storage; our writer stores ANALOG:OFFSET as 24 int16 zeros.
    // Re-type that record in place as 12 floats (same byte count) with a NaN first entry.
    let c = read_c3d(&data("gaitalytics_treadmill_walk_events.c3d")).unwrap();
    let n = c.analog.n_channels;
    assert_eq!(n, 24);
    let mut bytes = write_c3d(&c, Processor::Intel, Storage::Float).unwrap();
    let at = (2..bytes.len() - 16)
        .find(|&i| {
            &bytes[i..i + 6] == b"OFFSET" && bytes[i - 2] == 6 && bytes[i + 8..i + 11] == [2, 1, 24]
        })
        .expect("the ANALOG:OFFSET record");
    bytes[at + 8] = 4;
    bytes[at + 10] = 12;
    bytes[at + 11..at + 15].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = read_c3d(&bytes).unwrap_err().to_string();
    assert!(
        e.contains("ANALOG:OFFSET") && e.contains("channel 0"),
        "{e}"
    );
    // The same record with a finite first entry reads, and shifts channel 0 only.
    bytes[at + 11..at + 15].copy_from_slice(&2.5f32.to_le_bytes());
    let back = read_c3d(&bytes).unwrap();
    assert_eq!(back.analog.offset[0], 2.5);
    assert!(back.analog.offset[1..].iter().all(|&o| o == 0.0));
    assert!((back.analog.values[0] - (c.analog.values[0] - 2.5)).abs() < 1e-4);
}
