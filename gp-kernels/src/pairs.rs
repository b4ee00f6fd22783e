//! Column-oriented helpers for the O(N²) pair loops of the stationary kernels.
//!
//! The pair loops walk one column j of the output (or of dL/dK) at a time and treat all rows
//! i of that column as one vector: the scaled inputs are stored column-major (one contiguous
//! slice per input dimension), so the squared distances s²_ij = Σ_d (z_id − z_jd)² of a whole
//! column are d passes over contiguous memory, and the gradient passes are likewise
//! contiguous. For the symmetric Gram matrix only i > j is visited; the mirrored half of
//! dL/dK (row j) is read through a small block-transposed buffer, so no loop reads a matrix
//! with stride N.

use faer::{ColMut, ContiguousFwd, Mat, MatMut, MatRef};

/// Columns per block when the upper triangle of an N×N matrix is read or written through a
/// transposed buffer (`BLOCK × N` scratch).
pub(crate) const BLOCK: usize = 16;

/// Column-major copy of `x` (N×D, returned as D contiguous columns of length N), column `c`
/// multiplied by `scale[c]` (or `scale[0]` for every column when `scale` has length 1).
pub(crate) fn scaled_cols(x: MatRef<'_, f64>, scale: &[f64]) -> Vec<f64> {
    let (n, d) = (x.nrows(), x.ncols());
    let mut z = vec![0.0; n * d];
    for (c, zc) in z.chunks_exact_mut(n.max(1)).take(d).enumerate() {
        let s = if scale.len() == 1 { scale[0] } else { scale[c] };
        let xc = x.col(c);
        for (i, v) in zc.iter_mut().enumerate() {
            *v = xc[i] * s;
        }
    }
    z
}

/// Column `c` of a column-major buffer with `n` rows.
#[inline]
pub(crate) fn col(z: &[f64], n: usize, c: usize) -> &[f64] {
    &z[c * n..(c + 1) * n]
}

/// Defines `$name` (runs `$body`, compiled for AVX2 when the CPU has it, else for the
/// baseline target) for the vector loops below. The arithmetic is the same either way (no
/// fused multiply-add, the same partial sums), only the width of the registers changes, so
/// both give identical results. The compiler ends AVX2 code with `vzeroupper`, so callers'
/// scalar code (glibc's `exp`) does not pay the SSE transition penalty.
macro_rules! with_avx2 {
    ($(#[$m:meta])* fn $name:ident => $body:path [$avx:ident] ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {
        $(#[$m])*
        #[inline]
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above), the only
                    // requirement of the `target_feature` function.
                    return unsafe { $avx($($arg),*) };
                }
            }
            $body($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx($($arg: $ty),*) $(-> $ret)? {
            $body($($arg),*)
        }
    };
}

with_avx2! {
    /// Writes `s2[k] = Σ_c (za_c[lo + k] − p[c])²` for `k < s2.len()`: the scaled squared
    /// distances of rows `lo..lo + s2.len()` of `za` (column-major, `n` rows) to the point
    /// `p`. The sum runs over c in increasing order, as a scalar loop over the row would.
    fn sq_dists => sq_dists_body [sq_dists_avx2] (za: &[f64], n: usize, p: &[f64], lo: usize, s2: &mut [f64])
}

#[inline(always)]
fn sq_dists_body(za: &[f64], n: usize, p: &[f64], lo: usize, s2: &mut [f64]) {
    let m = s2.len();
    s2.fill(0.0);
    for (c, &pc) in p.iter().enumerate() {
        let zc = &col(za, n, c)[lo..lo + m];
        for (s, &v) in s2.iter_mut().zip(zc) {
            let t = v - pc;
            *s += t * t;
        }
    }
}

/// For each input dimension c, with t_k = za_c[lo + k] − p[c] and weights `w` (dL/ds²):
/// adds `w_k t_k` into `gz_c[lo + k]` (`gz` column-major, `n` rows) and writes
/// Σ_k w_k t_k into `sum_wt[c]`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn scatter_diffs(
    za: &[f64],
    n: usize,
    p: &[f64],
    lo: usize,
    w: &[f64],
    gz: &mut [f64],
    sum_wt: &mut [f64],
) {
    scatter::<false>(za, n, p, lo, w, gz, sum_wt, &mut []);
}

/// As [`scatter_diffs`], and also writes Σ_k w_k t_k² into `sum_wtt[c]` (ARD).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn scatter_diffs_sq(
    za: &[f64],
    n: usize,
    p: &[f64],
    lo: usize,
    w: &[f64],
    gz: &mut [f64],
    sum_wt: &mut [f64],
    sum_wtt: &mut [f64],
) {
    scatter::<true>(za, n, p, lo, w, gz, sum_wt, sum_wtt);
}

#[inline]
#[allow(clippy::too_many_arguments)]
fn scatter<const SQUARES: bool>(
    za: &[f64],
    n: usize,
    p: &[f64],
    lo: usize,
    w: &[f64],
    gz: &mut [f64],
    sum_wt: &mut [f64],
    sum_wtt: &mut [f64],
) {
    let m = w.len();
    for (c, &pc) in p.iter().enumerate() {
        let zc = &col(za, n, c)[lo..lo + m];
        let gc = &mut gz[c * n + lo..c * n + lo + m];
        #[cfg(target_arch = "x86_64")]
        let (s, s_2) = if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { scatter_col_avx2::<SQUARES>(zc, pc, w, gc) }
        } else {
            scatter_col::<SQUARES>(zc, pc, w, gc)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (s, s_2) = scatter_col::<SQUARES>(zc, pc, w, gc);
        sum_wt[c] = s;
        if SQUARES {
            sum_wtt[c] = s_2;
        }
    }
}

/// One column of [`scatter_diffs`]: `g_k += w_k t_k` with t_k = z_k − pc; returns
/// (Σ w_k t_k, Σ w_k t_k²), each with four partial sums (lane l takes k ≡ l mod 4).
#[inline]
fn scatter_col<const SQUARES: bool>(zc: &[f64], pc: f64, w: &[f64], gc: &mut [f64]) -> (f64, f64) {
    let mut acc = [0.0f64; 4];
    let mut acc2 = [0.0f64; 4];
    let mut zc4 = zc.chunks_exact(4);
    let mut w4 = w.chunks_exact(4);
    let mut g4 = gc.chunks_exact_mut(4);
    for ((zs, ws), gs) in (&mut zc4).zip(&mut w4).zip(&mut g4) {
        for l in 0..4 {
            let t = zs[l] - pc;
            let wt = ws[l] * t;
            gs[l] += wt;
            acc[l] += wt;
            if SQUARES {
                acc2[l] += wt * t;
            }
        }
    }
    scatter_tail::<SQUARES>(
        acc,
        acc2,
        zc4.remainder(),
        pc,
        w4.remainder(),
        g4.into_remainder(),
    )
}

/// Adds the partial sums and handles the last `len % 4` entries.
#[inline(always)]
fn scatter_tail<const SQUARES: bool>(
    acc: [f64; 4],
    acc2: [f64; 4],
    zc: &[f64],
    pc: f64,
    w: &[f64],
    gc: &mut [f64],
) -> (f64, f64) {
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    let mut s_2 = (acc2[0] + acc2[1]) + (acc2[2] + acc2[3]);
    for ((&zv, &wv), gv) in zc.iter().zip(w).zip(gc) {
        let t = zv - pc;
        let wt = wv * t;
        *gv += wt;
        s += wt;
        if SQUARES {
            s_2 += wt * t;
        }
    }
    (s, s_2)
}

/// [`scatter_col`] with AVX2 intrinsics: the same operations lane by lane, so the same
/// results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scatter_col_avx2<const SQUARES: bool>(
    zc: &[f64],
    pc: f64,
    w: &[f64],
    gc: &mut [f64],
) -> (f64, f64) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd,
        _mm256_storeu_pd, _mm256_sub_pd,
    };
    let m = zc.len().min(w.len()).min(gc.len());
    let m4 = m - m % 4;
    let (mut acc, mut acc2) = ([0.0f64; 4], [0.0f64; 4]);
    // SAFETY: every access is at k..k + 4 with k + 4 <= m4 <= the length of each slice;
    // unaligned loads and stores are used throughout.
    #[allow(unused_unsafe)]
    unsafe {
        let pv = _mm256_set1_pd(pc);
        let mut va = _mm256_setzero_pd();
        let mut va2 = _mm256_setzero_pd();
        let mut k = 0;
        while k < m4 {
            let t = _mm256_sub_pd(_mm256_loadu_pd(zc.as_ptr().add(k)), pv);
            let wt = _mm256_mul_pd(_mm256_loadu_pd(w.as_ptr().add(k)), t);
            let g = _mm256_add_pd(_mm256_loadu_pd(gc.as_ptr().add(k)), wt);
            _mm256_storeu_pd(gc.as_mut_ptr().add(k), g);
            va = _mm256_add_pd(va, wt);
            if SQUARES {
                va2 = _mm256_add_pd(va2, _mm256_mul_pd(wt, t));
            }
            k += 4;
        }
        _mm256_storeu_pd(acc.as_mut_ptr(), va);
        _mm256_storeu_pd(acc2.as_mut_ptr(), va2);
    }
    scatter_tail::<SQUARES>(acc, acc2, &zc[m4..m], pc, &w[m4..m], &mut gc[m4..m])
}

with_avx2! {
    /// The pair weights of a Gram back-propagation: with v_k = `scale`·(ga_k + gb_k), writes
    /// `w[k] = v_k · w[k]` (w holds df/ds² on entry, dL/ds² on return) and returns
    /// Σ_k v_k f_k with four partial sums (lane l takes k ≡ l mod 4).
    fn pair_weights => pair_weights_body [pair_weights_avx2] (scale: f64, ga: &[f64], gb: &[f64], f: &[f64], w: &mut [f64]) -> f64
}

#[inline(always)]
fn pair_weights_body(scale: f64, ga: &[f64], gb: &[f64], f: &[f64], w: &mut [f64]) -> f64 {
    let m = w.len();
    let (ga, gb, f) = (&ga[..m], &gb[..m], &f[..m]);
    let mut acc = [0.0f64; 4];
    let m4 = m - m % 4;
    for k in (0..m4).step_by(4) {
        for l in 0..4 {
            let v = scale * (ga[k + l] + gb[k + l]);
            acc[l] += v * f[k + l];
            w[k + l] *= v;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for k in m4..m {
        let v = scale * (ga[k] + gb[k]);
        s += v * f[k];
        w[k] *= v;
    }
    s
}

with_avx2! {
    /// Σ_k a_k b_k with four partial sums.
    fn dot => dot_body [dot_avx2] (a: &[f64], b: &[f64]) -> f64
}

#[inline(always)]
fn dot_body(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Read access to the columns of a matrix as contiguous slices: the matrix itself when its
/// rows are adjacent in memory (faer's usual layout), otherwise a column-major copy.
pub(crate) enum Cols<'a> {
    /// A view with unit row stride.
    Borrowed(MatRef<'a, f64, usize, usize, ContiguousFwd>),
    /// A column-major copy of a strided view.
    Owned(Mat<f64>),
}

impl<'a> Cols<'a> {
    pub(crate) fn new(g: MatRef<'a, f64>) -> Self {
        match g.try_as_col_major() {
            Some(m) => Cols::Borrowed(m),
            None => Cols::Owned(g.to_owned()),
        }
    }

    /// Column `j` as a slice.
    #[inline]
    pub(crate) fn col(&self, j: usize) -> &[f64] {
        match self {
            Cols::Borrowed(m) => m.col(j).as_slice(),
            Cols::Owned(m) => m.col_as_slice(j),
        }
    }
}

/// Adds (`ADD`) or writes `vals` into rows `lo..lo + vals.len()` of an output column (any
/// stride).
#[inline]
pub(crate) fn put_col<const ADD: bool>(out: ColMut<'_, f64>, lo: usize, vals: &[f64]) {
    let mut seg = out.subrows_mut(lo, vals.len());
    if let Some(s) = seg.as_mut().try_as_col_major_mut() {
        let s = s.as_slice_mut();
        if ADD {
            for (o, &v) in s.iter_mut().zip(vals) {
                *o += v;
            }
        } else {
            s.copy_from_slice(vals);
        }
        return;
    }
    for (k, &v) in vals.iter().enumerate() {
        if ADD {
            seg[k] += v;
        } else {
            seg[k] = v;
        }
    }
}

/// Adds a column-major N×D buffer, column c scaled by `scale[c]` (or `scale[0]`), into `dx`.
pub(crate) fn add_cols_into(gz: &[f64], scale: &[f64], mut dx: MatMut<'_, f64>) {
    let (n, d) = (dx.nrows(), dx.ncols());
    for c in 0..d {
        let s = if scale.len() == 1 { scale[0] } else { scale[c] };
        let mut out = dx.as_mut().col_mut(c);
        let vals = col(gz, n, c);
        if let Some(o) = out.as_mut().try_as_col_major_mut() {
            for (o, &v) in o.as_slice_mut().iter_mut().zip(vals) {
                *o += s * v;
            }
            continue;
        }
        for (k, &v) in vals.iter().enumerate() {
            out[k] += s * v;
        }
    }
}
/// Copies the coordinates of row `j` of a column-major buffer (`n` rows) into `p`.
#[inline]
pub(crate) fn point(z: &[f64], n: usize, j: usize, p: &mut [f64]) {
    for (c, v) in p.iter_mut().enumerate() {
        *v = z[c * n + j];
    }
}
