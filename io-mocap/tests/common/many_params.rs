//! A C3D file whose parameter section holds `n` parameters (shared by the `c3d_faults` test and
//! the `c3d_many_parameters` example, which times the reader on it).
//!
//! The file has no points and no analog channels. Its parameter section (block count 0: it runs
//! to the end of the file) holds `groups` group records (ids cycling through 1..=127, so ids
//! repeat) and then `n` one-character parameters of group 1 called `LABELS`, `LABELS2`,
//! `LABELS3`, … — the numbered-label pattern a reader looks up one name after the other.

/// The bytes of the file.
pub fn many_parameters_c3d(groups: usize, n: usize) -> Vec<u8> {
    let mut b = vec![0u8; 512];
    b[0] = 2; // parameters at block 2
    b[1] = 0x50;
    b[6..8].copy_from_slice(&1u16.to_le_bytes()); // first frame 1
    b[8..10].copy_from_slice(&1u16.to_le_bytes()); // last frame 1
    b[12..16].copy_from_slice(&(-1.0f32).to_le_bytes()); // float storage
    b[16..18].copy_from_slice(&2u16.to_le_bytes()); // data start block (0 bytes of data)
    b[20..24].copy_from_slice(&100.0f32.to_le_bytes()); // 100 Hz
    b.extend([1, 0x50, 0, 84]);
    let mut record = |name: &[u8], id: i8, body: &[u8]| {
        b.push(name.len() as u8);
        b.push(id as u8);
        b.extend(name);
        b.extend(((2 + body.len()) as u16).to_le_bytes());
        b.extend(body);
    };
    for g in 0..groups {
        let id = (g % 127 + 1) as i8;
        let name = if g == 0 {
            "POINT".to_string()
        } else {
            format!("G{g}")
        };
        record(name.as_bytes(), -id, &[0]);
    }
    for k in 1..=n {
        let name = if k == 1 {
            "LABELS".to_string()
        } else {
            format!("LABELS{k}")
        };
        // type −1 (char), one dimension of 1, the character, an empty description
        record(name.as_bytes(), 1, &[0xff, 1, 1, b'A', 0]);
    }
    b.push(0);
    b
}
