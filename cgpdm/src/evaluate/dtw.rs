//! Dynamic time warping with a Sakoe-Chiba band, and the DTW-aligned mean squared error.
//!
//! For sequences a (n frames) and b (m frames) of D columns, with the frame cost
//! c(i, j) = Σ_d (a_id − b_jd)², the accumulated cost is
//!
//! ```text
//! C(i, j) = c(i, j) + min( C(i−1, j−1), C(i−1, j), C(i, j−1) ),   C(0, 0) = c(0, 0)
//! ```
//!
//! over the cells of the band, and a warping path runs from (0, 0) to (n−1, m−1) in steps of
//! (1, 1), (1, 0) or (0, 1) (Sakoe & Chiba 1978, symmetric step pattern without slope weights).
//! The Sakoe-Chiba band of radius r keeps the cells within r frames of the diagonal, measured
//! along b:
//!
//! ```text
//! |j·(n−1) − i·(m−1)| ≤ r·(n−1)        (n = m: |i − j| ≤ r)
//! ```
//!
//! The **DTW-MSE** averages the cost per aligned frame pair and per column,
//! C(n−1, m−1) / (L·D), with L the length (number of cells) of the optimal path; for r = 0 and
//! n = m it is the plain mean squared error. Where several paths have the least cost, the one
//! taken prefers the diagonal step, then the step along a, then along b.

use faer::MatRef;

use super::EvalError;

/// Width of the Sakoe-Chiba band.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Band {
    /// A radius in frames (of b, see the module documentation).
    Frames(usize),
    /// A radius as a fraction of the longer sequence's length, rounded up.
    Fraction(f64),
}

impl Default for Band {
    /// 10% of the longer sequence (a common choice since Sakoe & Chiba).
    fn default() -> Self {
        Band::Fraction(0.1)
    }
}

impl Band {
    /// The radius in frames for sequences of `n` and `m` frames.
    ///
    /// # Errors
    /// A fraction that is negative or not finite.
    pub fn radius(&self, n: usize, m: usize) -> Result<usize, EvalError> {
        match *self {
            Band::Frames(r) => Ok(r),
            Band::Fraction(f) => {
                if !(f.is_finite() && f >= 0.0) {
                    return Err(EvalError::setting(
                        "band",
                        format!("the band fraction must be finite and ≥ 0, got {f}"),
                    ));
                }
                Ok((f * n.max(m) as f64).ceil() as usize)
            }
        }
    }
}

/// The result of [`dtw`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dtw {
    /// Accumulated cost of the optimal path, C(n−1, m−1) (sum of squared differences).
    pub cost: f64,
    /// Number of cells (aligned frame pairs) on that path, between max(n, m) and n + m − 1.
    pub path_length: usize,
    /// The DTW-MSE: `cost / (path_length · D)`.
    pub mse: f64,
}

/// The band's columns j of row i, as an inclusive range clipped to 0..m (see the module
/// documentation); `None` where the row has no cell.
fn row_range(i: usize, n: usize, m: usize, r: usize) -> Option<(usize, usize)> {
    if n == 1 {
        return Some((0, m - 1));
    }
    // |j (n−1) − i (m−1)| ≤ r (n−1)  ⇔  ⌈(i(m−1) − r(n−1)) / (n−1)⌉ ≤ j ≤ ⌊(i(m−1) + r(n−1)) / (n−1)⌋
    let (n1, centre, slack) = (
        (n - 1) as u128,
        (i as u128) * (m as u128 - 1),
        (r as u128) * (n as u128 - 1),
    );
    let lo = if centre > slack {
        (centre - slack).div_ceil(n1)
    } else {
        0
    };
    let hi = ((centre + slack) / n1).min(m as u128 - 1);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

fn no_path(r: usize, n: usize, m: usize) -> EvalError {
    EvalError::input(
        "DTW",
        format!(
            "a band of radius {r} frames joins no path between sequences of {n} and {m} frames"
        ),
    )
}

/// Row-major copy of a matrix (frames × columns), so that a frame is contiguous.
fn row_major(x: MatRef<'_, f64>) -> Vec<f64> {
    let (n, d) = (x.nrows(), x.ncols());
    let mut out = vec![0.0; n * d];
    for j in 0..d {
        let col = x.col(j);
        for i in 0..n {
            out[i * d + j] = col[i];
        }
    }
    out
}

/// DTW of `a` (n × D) and `b` (m × D) within the band `band` (see the module documentation).
/// Memory is two band rows; time is O(n·(2r+1)·D).
///
/// # Errors
/// An empty sequence, different numbers of columns, a non-finite value, or a band so narrow
/// that no path joins the corners.
pub fn dtw(a: MatRef<'_, f64>, b: MatRef<'_, f64>, band: Band) -> Result<Dtw, EvalError> {
    let (n, m, d) = (a.nrows(), b.nrows(), a.ncols());
    if n == 0 || m == 0 || d == 0 {
        return Err(EvalError::input(
            "DTW",
            format!(
                "sequences must not be empty (got {n}×{d} and {m}×{})",
                b.ncols()
            ),
        ));
    }
    if b.ncols() != d {
        return Err(EvalError::input(
            "DTW",
            format!("the sequences have {d} and {} columns", b.ncols()),
        ));
    }
    let (ra, rb) = (row_major(a), row_major(b));
    if let Some(k) = ra.iter().chain(&rb).position(|v| !v.is_finite()) {
        let (which, k) = if k < ra.len() {
            ("first", k)
        } else {
            ("second", k - ra.len())
        };
        return Err(EvalError::input(
            "DTW",
            format!(
                "the {which} sequence is not finite at frame {}, column {}",
                k / d,
                k % d
            ),
        ));
    }
    let r = band.radius(n, m)?;
    // Accumulated cost and path length of the previous and the current row, indexed by j.
    let mut prev_cost = vec![f64::INFINITY; m];
    let mut prev_len = vec![0usize; m];
    let mut cost = vec![f64::INFINITY; m];
    let mut len = vec![0usize; m];
    let mut prev_range: Option<(usize, usize)> = None;
    for i in 0..n {
        let Some((lo, hi)) = row_range(i, n, m, r) else {
            return Err(no_path(r, n, m));
        };
        let ai = &ra[i * d..(i + 1) * d];
        for j in lo..=hi {
            let bj = &rb[j * d..(j + 1) * d];
            let c: f64 = ai.iter().zip(bj).map(|(x, y)| (x - y) * (x - y)).sum();
            // Candidates in order of preference: diagonal, along a (i−1, j), along b (i, j−1);
            // cells outside the band hold an infinite cost.
            let mut best = if i == 0 && j == 0 {
                (0.0, 0)
            } else {
                (f64::INFINITY, 0usize)
            };
            if j > 0 && prev_cost[j - 1] < best.0 {
                best = (prev_cost[j - 1], prev_len[j - 1]);
            }
            if prev_cost[j] < best.0 {
                best = (prev_cost[j], prev_len[j]);
            }
            if j > lo && cost[j - 1] < best.0 {
                best = (cost[j - 1], len[j - 1]);
            }
            cost[j] = c + best.0;
            len[j] = best.1 + 1;
        }
        if let Some((pl, ph)) = prev_range {
            prev_cost[pl..=ph].fill(f64::INFINITY);
        }
        prev_cost[lo..=hi].copy_from_slice(&cost[lo..=hi]);
        prev_len[lo..=hi].copy_from_slice(&len[lo..=hi]);
        cost[lo..=hi].fill(f64::INFINITY);
        prev_range = Some((lo, hi));
    }
    let total = prev_cost[m - 1];
    if !total.is_finite() {
        return Err(no_path(r, n, m));
    }
    let path_length = prev_len[m - 1];
    Ok(Dtw {
        cost: total,
        path_length,
        mse: total / (path_length * d) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use proptest::prelude::*;

    /// Independent reference: the least cost over every warping path within the band,
    /// enumerated by depth-first search (small inputs only).
    fn brute_force(a: &Mat<f64>, b: &Mat<f64>, r: usize) -> f64 {
        let (n, m) = (a.nrows(), b.nrows());
        let in_band = |i: usize, j: usize| {
            let lhs = (j as i64 * (n as i64 - 1) - i as i64 * (m as i64 - 1)).abs();
            lhs <= (r * (n - 1)) as i64 || n == 1
        };
        let c = |i: usize, j: usize| -> f64 {
            (0..a.ncols())
                .map(|k| (a[(i, k)] - b[(j, k)]).powi(2))
                .sum()
        };
        // Depth-first over (cell, cost so far).
        let mut best = f64::INFINITY;
        let mut stack = vec![(0usize, 0usize, 0.0f64)];
        while let Some((i, j, acc)) = stack.pop() {
            if !in_band(i, j) {
                continue;
            }
            let acc = acc + c(i, j);
            if i == n - 1 && j == m - 1 {
                best = best.min(acc);
                continue;
            }
            for (di, dj) in [(1, 1), (1, 0), (0, 1)] {
                if i + di < n && j + dj < m {
                    stack.push((i + di, j + dj, acc));
                }
            }
        }
        best
    }

    fn mat(v: &[f64], d: usize) -> Mat<f64> {
        Mat::from_fn(v.len() / d, d, |i, j| v[i * d + j])
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn matches_the_brute_force_reference(
            n in 1usize..6,
            m in 1usize..6,
            d in 1usize..3,
            r in 0usize..4,
            seed in proptest::collection::vec(-2.0f64..2.0, 60),
        ) {
            let a = mat(&seed[..n * d], d);
            let b = mat(&seed[30..30 + m * d], d);
            let reference = brute_force(&a, &b, r);
            match dtw(a.as_ref(), b.as_ref(), Band::Frames(r)) {
                Ok(got) => {
                    prop_assert!((got.cost - reference).abs() <= 1e-9 * (1.0 + reference));
                    prop_assert!(got.path_length >= n.max(m) && got.path_length < n + m);
                    prop_assert!((got.mse - got.cost / (got.path_length * d) as f64).abs() < 1e-12);
                }
                // Only where no path fits into the band.
                Err(_) => prop_assert!(reference.is_infinite()),
            }
        }
    }

    fn sine(n: usize, f: impl Fn(f64) -> f64) -> Mat<f64> {
        Mat::from_fn(n, 2, |t, j| {
            let s = f(t as f64);
            if j == 0 { s.sin() } else { (0.5 * s).cos() }
        })
    }

    #[test]
    fn a_sequence_against_itself_costs_nothing() {
        let a = sine(50, |t| 0.3 * t);
        for band in [Band::Frames(0), Band::Frames(3), Band::default()] {
            let r = dtw(a.as_ref(), a.as_ref(), band).unwrap();
            assert_eq!(r.cost, 0.0);
            assert_eq!(r.path_length, 50);
        }
    }

    #[test]
    fn a_time_warped_copy_aligns_at_almost_no_cost() {
        // b repeats frames of a (each a-frame appears, some twice): an exact warp, cost 0.
        let a = sine(40, |t| 0.3 * t);
        let idx: Vec<usize> = (0..40)
            .flat_map(|i| if i % 3 == 0 { vec![i, i] } else { vec![i] })
            .collect();
        let b = Mat::from_fn(idx.len(), 2, |t, j| a[(idx[t], j)]);
        let r = dtw(a.as_ref(), b.as_ref(), Band::Frames(8)).unwrap();
        assert_eq!(r.cost, 0.0);
        assert_eq!(r.path_length, idx.len());
        // A smooth warp of the time axis (same length): DTW-MSE far below the plain MSE.
        let a = sine(120, |t| 0.25 * t);
        let b = sine(120, |t| 0.25 * (t + 4.0 * (t / 19.0).sin()));
        let plain = dtw(a.as_ref(), b.as_ref(), Band::Frames(0)).unwrap().mse;
        let warped = dtw(a.as_ref(), b.as_ref(), Band::default()).unwrap().mse;
        assert!(
            warped < 0.02 * plain,
            "DTW-MSE {warped} against plain MSE {plain}"
        );
    }

    #[test]
    fn band_zero_is_the_plain_mse_and_a_narrow_band_cannot_undo_a_long_shift() {
        let a = sine(60, |t| 0.3 * t);
        let b = sine(60, |t| 0.3 * (t + 5.0));
        let plain: f64 = (0..60)
            .map(|i| (0..2).map(|j| (a[(i, j)] - b[(i, j)]).powi(2)).sum::<f64>())
            .sum::<f64>()
            / 120.0;
        let r0 = dtw(a.as_ref(), b.as_ref(), Band::Frames(0)).unwrap();
        assert!((r0.mse - plain).abs() < 1e-12);
        assert_eq!(r0.path_length, 60);
        // A shift of 5 frames: a radius of 2 can absorb only part of it, a radius of 5 all of
        // it (but for the ends), and the cost never grows with the band.
        let r2 = dtw(a.as_ref(), b.as_ref(), Band::Frames(2)).unwrap();
        let r5 = dtw(a.as_ref(), b.as_ref(), Band::Frames(5)).unwrap();
        assert!(r2.cost < r0.cost && r5.cost < r2.cost);
        assert!(
            r5.mse < 0.2 * r2.mse,
            "radius 5: {} radius 2: {}",
            r5.mse,
            r2.mse
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let a = sine(10, |t| t);
        let empty = Mat::<f64>::zeros(0, 2);
        assert!(dtw(a.as_ref(), empty.as_ref(), Band::default()).is_err());
        let other = Mat::<f64>::zeros(10, 3);
        assert!(dtw(a.as_ref(), other.as_ref(), Band::default()).is_err());
        let mut nan = a.clone();
        nan[(4, 1)] = f64::NAN;
        let e = dtw(a.as_ref(), nan.as_ref(), Band::default()).unwrap_err();
        assert!(e.to_string().contains("frame 4, column 1"), "{e}");
        // 3 frames against 12 with radius 0: the band rows do not connect.
        let long = sine(12, |t| t);
        let short = sine(3, |t| t);
        assert!(dtw(short.as_ref(), long.as_ref(), Band::Frames(0)).is_err());
        assert!(Band::Fraction(-0.1).radius(3, 3).is_err());
    }
}
