//! The synthetic long recording shared by the `sparse` benchmark and the `long_fit` example.

use faer::Mat;

/// Channels per part.
pub const D: usize = 30;

/// N frames of two parts of D smooth channels (sines of different frequencies and phases,
/// one slow drift so that frames do not repeat exactly).
pub fn data(n: usize) -> Mat<f64> {
    Mat::from_fn(n, 2 * D, |t, c| {
        let (m, d) = (c / D, c % D);
        let f = 0.11 + 0.013 * m as f64;
        let ph = 0.37 * d as f64 + 1.1 * m as f64;
        let t = t as f64;
        (1.0 + 0.05 * d as f64) * (f * t + ph).sin()
            + 0.3 * (2.0 * f * t + 0.5 * ph).cos()
            + 0.2 * (0.0007 * t + 0.1 * d as f64).sin()
    })
}
