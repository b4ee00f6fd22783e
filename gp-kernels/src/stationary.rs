//! Stationary kernels on scaled squared distances: RBF and Matérn 3/2, 5/2.
//!
//! All three are k(x, x') = σ² f(s²) with s² = Σ_d (x_d − x'_d)²/ℓ_d²
//! (one ℓ for every column in the isotropic form, one per column in ARD form):
//!
//! * RBF: f = exp(−s²/2),
//! * Matérn 3/2: f = (1 + √3 s) exp(−√3 s),
//! * Matérn 5/2: f = (1 + √5 s + 5 s²/3) exp(−√5 s).
//!
//! Gradients use the chain rule through s²: with f' = df/ds²,
//! ∂k/∂ln σ² = k, ∂k/∂ln ℓ_d = −2 σ² f' (x_d − x'_d)²/ℓ_d², and
//! ∂k/∂x_d = 2 σ² f' (x_d − x'_d)/ℓ_d². For both Matérn profiles f' is finite at
//! s = 0 (f' = −3/2 exp(−√3 s) and −5/6 (1 + √5 s) exp(−√5 s)), so inputs that
//! coincide need no special case.

use std::marker::PhantomData;

use faer::{MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::KernelError;
use crate::eval::{
    Eval, FixedMarks, Part, backprop_constant_diag, exact_width, first_non_finite_in, same_width,
};
use crate::exp::{exp, exp_in_place};
use crate::pairs::{
    self, BLOCK, Cols, add_cols_into, point, put_col, scaled_cols, scatter_diffs, scatter_diffs_sq,
    sq_dists,
};

/// The radial profile f(s²) of a stationary kernel.
pub trait Profile {
    /// Kernel name, for example `"rbf"`.
    const NAME: &'static str;
    /// Returns (f(s²), df/ds²) with f(0) = 1.
    fn eval(s2: f64) -> (f64, f64);

    /// Overwrites each s² in `v` with f(s²). The kernels call this (and
    /// [`Profile::values_and_slopes`]) once per column of pairs; the built-in profiles
    /// override both with vectorised forms that give exactly the values of
    /// [`Profile::eval`].
    fn values_in_place(v: &mut [f64]) {
        for s2 in v {
            *s2 = Self::eval(*s2).0;
        }
    }

    /// Writes f(s²) into `f` and df/ds² into `df` for each s² in `s2` (all three of the
    /// same length).
    fn values_and_slopes(s2: &[f64], f: &mut [f64], df: &mut [f64]) {
        for ((&s, fv), dv) in s2.iter().zip(f.iter_mut()).zip(df.iter_mut()) {
            (*fv, *dv) = Self::eval(s);
        }
    }
}

/// RBF (squared exponential) profile f = exp(−s²/2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RbfProfile;

impl Profile for RbfProfile {
    const NAME: &'static str = "rbf";
    fn eval(s2: f64) -> (f64, f64) {
        let f = exp(-0.5 * s2);
        (f, -0.5 * f)
    }

    fn values_in_place(v: &mut [f64]) {
        for s2 in v.iter_mut() {
            *s2 *= -0.5;
        }
        exp_in_place(v);
    }

    fn values_and_slopes(s2: &[f64], f: &mut [f64], df: &mut [f64]) {
        f.copy_from_slice(s2);
        Self::values_in_place(f);
        for (d, &fv) in df.iter_mut().zip(f.iter()) {
            *d = -0.5 * fv;
        }
    }
}

/// Matérn ν = 3/2 profile f = (1 + √3 s) exp(−√3 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Matern32Profile;

impl Profile for Matern32Profile {
    const NAME: &'static str = "matern32";
    fn eval(s2: f64) -> (f64, f64) {
        let r = (3.0 * s2).sqrt();
        let e = exp(-r);
        ((1.0 + r) * e, -1.5 * e)
    }

    fn values_and_slopes(s2: &[f64], f: &mut [f64], df: &mut [f64]) {
        // df holds e^(−r) until the last loop.
        for (d, &s) in df.iter_mut().zip(s2) {
            *d = -(3.0 * s).sqrt();
        }
        exp_in_place(df);
        for ((fv, d), &s) in f.iter_mut().zip(df.iter_mut()).zip(s2) {
            let (r, e) = ((3.0 * s).sqrt(), *d);
            (*fv, *d) = ((1.0 + r) * e, -1.5 * e);
        }
    }

    fn values_in_place(v: &mut [f64]) {
        with_scratch(v, Self::values_and_slopes);
    }
}

/// Matérn ν = 5/2 profile f = (1 + √5 s + 5 s²/3) exp(−√5 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Matern52Profile;

impl Profile for Matern52Profile {
    const NAME: &'static str = "matern52";
    fn eval(s2: f64) -> (f64, f64) {
        let r = (5.0 * s2).sqrt();
        let e = exp(-r);
        ((1.0 + r + 5.0 * s2 / 3.0) * e, -(5.0 / 6.0) * (1.0 + r) * e)
    }

    fn values_and_slopes(s2: &[f64], f: &mut [f64], df: &mut [f64]) {
        // df holds e^(−r) until the last loop.
        for (d, &s) in df.iter_mut().zip(s2) {
            *d = -(5.0 * s).sqrt();
        }
        exp_in_place(df);
        for ((fv, d), &s) in f.iter_mut().zip(df.iter_mut()).zip(s2) {
            let (r, e) = ((5.0 * s).sqrt(), *d);
            (*fv, *d) = ((1.0 + r + 5.0 * s / 3.0) * e, -(5.0 / 6.0) * (1.0 + r) * e);
        }
    }

    fn values_in_place(v: &mut [f64]) {
        with_scratch(v, Self::values_and_slopes);
    }
}

/// Runs `values_and_slopes(s², f, df)` in pieces of at most 256 through stack buffers and
/// writes f back over s² (for the Matérn profiles, whose f needs r as well as e^(−r)).
fn with_scratch(v: &mut [f64], values_and_slopes: fn(&[f64], &mut [f64], &mut [f64])) {
    let (mut f, mut df) = ([0.0; 256], [0.0; 256]);
    for piece in v.chunks_mut(256) {
        let m = piece.len();
        values_and_slopes(piece, &mut f[..m], &mut df[..m]);
        piece.copy_from_slice(&f[..m]);
    }
}

/// A stationary kernel σ² f(s²) with profile `P`.
///
/// Flat parameters: `[ln σ², ln ℓ]` (isotropic) or `[ln σ², ln ℓ_1, …, ln ℓ_D]` (ARD).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Stationary<P> {
    log_variance: f64,
    log_lengthscales: Vec<f64>,
    ard: bool,
    fixed: FixedMarks,
    #[serde(skip)]
    profile: PhantomData<P>,
}

/// RBF kernel σ² exp(−½ Σ_d (x_d − x'_d)²/ℓ_d²).
pub type Rbf = Stationary<RbfProfile>;
/// Matérn 3/2 kernel σ²(1 + √3 r/ℓ) exp(−√3 r/ℓ).
pub type Matern32 = Stationary<Matern32Profile>;
/// Matérn 5/2 kernel σ²(1 + √5 r/ℓ + 5r²/3ℓ²) exp(−√5 r/ℓ).
pub type Matern52 = Stationary<Matern52Profile>;

impl<P: Profile> Stationary<P> {
    /// Isotropic kernel with variance σ² and one length-scale ℓ (natural units).
    pub fn isotropic(variance: f64, lengthscale: f64) -> Self {
        Self {
            log_variance: variance.ln(),
            log_lengthscales: vec![lengthscale.ln()],
            ard: false,
            fixed: FixedMarks::learned(2),
            profile: PhantomData,
        }
    }

    /// ARD kernel with one length-scale per input column.
    ///
    /// # Errors
    /// [`KernelError::Invalid`] on an empty slice.
    pub fn ard(variance: f64, lengthscales: &[f64]) -> Result<Self, KernelError> {
        if lengthscales.is_empty() {
            return Err(KernelError::Invalid {
                kernel: P::NAME,
                reason: "ARD needs at least one length-scale".into(),
            });
        }
        Ok(Self {
            log_variance: variance.ln(),
            log_lengthscales: lengthscales.iter().map(|l| l.ln()).collect(),
            ard: true,
            fixed: FixedMarks::learned(1 + lengthscales.len()),
            profile: PhantomData,
        })
    }

    /// The variance σ².
    pub fn variance(&self) -> f64 {
        self.log_variance.exp()
    }

    /// The length-scales ℓ (one entry when isotropic).
    pub fn lengthscales(&self) -> Vec<f64> {
        self.log_lengthscales.iter().map(|l| l.exp()).collect()
    }

    /// Whether the kernel has one length-scale per column.
    pub fn is_ard(&self) -> bool {
        self.ard
    }

    fn check_input(&self, x: MatRef<'_, f64>) -> Result<(), KernelError> {
        if self.ard {
            exact_width(P::NAME, x, self.log_lengthscales.len())
        } else {
            Ok(())
        }
    }

    fn inv_lengthscales(&self) -> Vec<f64> {
        self.log_lengthscales.iter().map(|l| (-l).exp()).collect()
    }

    /// Adds the length-scale gradients (∂L/∂ln ℓ_d = −2 Σ (dL/ds²) t_d², or −2 Σ (dL/ds²) s²
    /// when isotropic) and dL/dX = 2 gz / ℓ.
    fn finish_backprop(
        &self,
        inv: &[f64],
        gz: &[f64],
        dl: &[f64],
        dl_iso: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) {
        if self.ard {
            for (t, l) in dtheta[1..].iter_mut().zip(dl) {
                *t -= 2.0 * l;
            }
        } else {
            dtheta[1] -= 2.0 * dl_iso;
        }
        let two_inv: Vec<f64> = inv.iter().map(|v| 2.0 * v).collect();
        add_cols_into(gz, &two_inv, dx);
    }

    /// `out += alpha K` (`ADD`) or `out = alpha K`: column by column of the lower triangle
    /// (one profile evaluation per pair i > j), the upper triangle through a block buffer
    /// unless `LOWER` (then the strict upper triangle is not touched).
    fn gram_impl<const ADD: bool, const LOWER: bool>(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.check_input(x)?;
        let (n, d) = (x.nrows(), x.ncols());
        let z = scaled_cols(x, &self.inv_lengthscales());
        let s = alpha * self.variance();
        let mut p = vec![0.0; d];
        let mut kcol = vec![0.0; n];
        // Rows j0..j1 of the upper triangle, filled column by column of the lower one.
        let mut upper = vec![0.0; if LOWER { 0 } else { BLOCK * n }];
        let mut seg = [0.0; BLOCK];
        for j0 in (0..n).step_by(BLOCK) {
            let j1 = (j0 + BLOCK).min(n);
            for j in j0..j1 {
                let lo = j + 1;
                let k = &mut kcol[..n - lo];
                point(&z, n, j, &mut p);
                sq_dists(&z, n, &p, lo, k);
                P::values_in_place(k);
                for v in k.iter_mut() {
                    *v *= s;
                }
                if ADD {
                    out[(j, j)] += s;
                } else {
                    out[(j, j)] = s;
                }
                put_col::<ADD>(out.as_mut().col_mut(j), lo, k);
                if !LOWER {
                    upper[(j - j0) * n + lo..(j - j0 + 1) * n].copy_from_slice(k);
                }
            }
            if LOWER {
                continue;
            }
            // out[(j, i)] += K_ij for j0 <= j < min(j1, i): one short contiguous piece of
            // column i each.
            for i in j0 + 1..n {
                let bw = j1.min(i) - j0;
                for (jj, v) in seg[..bw].iter_mut().enumerate() {
                    *v = upper[jj * n + i];
                }
                put_col::<ADD>(out.as_mut().col_mut(i), j0, &seg[..bw]);
            }
        }
        Ok(())
    }

    /// Back-propagation through the Gram matrix; `LOWER`: G is symmetric and only its lower
    /// triangle is read, otherwise the pair i > j reads g_ij and g_ji (the rows of G through
    /// a block-transposed buffer).
    fn backprop_gram_impl<const LOWER: bool>(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        self.check_input(x)?;
        let g = Cols::new(g);
        let (n, d) = (x.nrows(), x.ncols());
        let inv = self.inv_lengthscales();
        let z = scaled_cols(x, &inv);
        let scale = alpha * self.variance();
        // gz = Σ_j (dL/ds²_ij)(z_i − z_j), column-major; dL/dX = 2 gz / ℓ.
        let mut gz = vec![0.0; n * d];
        let mut p = vec![0.0; d];
        let mut s2 = vec![0.0; n];
        let mut wcol = vec![0.0; n];
        let mut fcol = vec![0.0; n];
        // Rows j0..j1 of G (the mirrored half), block-transposed.
        let mut rows = vec![0.0; if LOWER { 0 } else { BLOCK * n }];
        let (mut sum_wt, mut sum_wtt, mut dl) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        let mut dl_iso = 0.0;
        let mut dot = 0.0;
        for j0 in (0..n).step_by(BLOCK) {
            let j1 = (j0 + BLOCK).min(n);
            if !LOWER {
                transpose_rows(&g, j0, j1, n, &mut rows);
            }
            for j in j0..j1 {
                let lo = j + 1;
                let m = n - lo;
                let gj = g.col(j);
                dot += scale * gj[j];
                point(&z, n, j, &mut p);
                let s2 = &mut s2[..m];
                sq_dists(&z, n, &p, lo, s2);
                let row = if LOWER {
                    &gj[lo..]
                } else {
                    &rows[(j - j0) * n + lo..(j - j0 + 1) * n]
                };
                let (f, w) = (&mut fcol[..m], &mut wcol[..m]);
                // w holds df/ds² until pair_weights overwrites it with dL/ds².
                P::values_and_slopes(s2, f, w);
                dot += pairs::pair_weights(scale, &gj[lo..], row, f, w);
                if self.ard {
                    scatter_diffs_sq(&z, n, &p, lo, w, &mut gz, &mut sum_wt, &mut sum_wtt);
                    for (l, t) in dl.iter_mut().zip(&sum_wtt) {
                        *l += t;
                    }
                } else {
                    dl_iso += pairs::dot(w, s2);
                    scatter_diffs(&z, n, &p, lo, w, &mut gz, &mut sum_wt);
                }
                for (c, st) in sum_wt.iter().enumerate() {
                    gz[c * n + j] -= st;
                }
            }
        }
        dtheta[0] += dot;
        self.finish_backprop(&inv, &gz, &dl, dl_iso, dtheta, dx);
        Ok(dot)
    }
}

/// Copies rows `j0..j1` of G (columns `j0..n`) into `rows` (row `j` at `(j − j0)·n`), through
/// 8-column tiles so that both the reads (short column pieces) and the writes (short row
/// pieces) are contiguous.
fn transpose_rows(g: &Cols<'_>, j0: usize, j1: usize, n: usize, rows: &mut [f64]) {
    const W: usize = 8;
    let bw = j1 - j0;
    let mut tile = [[0.0f64; W]; BLOCK];
    for i0 in (j0..n).step_by(W) {
        let wd = (n - i0).min(W);
        for c in 0..wd {
            for (t, &v) in tile.iter_mut().zip(&g.col(i0 + c)[j0..j1]) {
                t[c] = v;
            }
        }
        for (r, t) in rows.chunks_exact_mut(n).zip(&tile).take(bw) {
            r[i0..i0 + wd].copy_from_slice(&t[..wd]);
        }
    }
}

impl<P: Profile> Eval for Stationary<P> {
    fn name(&self) -> &'static str {
        P::NAME
    }

    fn input_dim(&self) -> Option<usize> {
        self.ard.then_some(self.log_lengthscales.len())
    }

    fn n_params(&self) -> usize {
        1 + self.log_lengthscales.len()
    }

    fn params_into(&self, out: &mut [f64]) {
        out[0] = self.log_variance;
        out[1..].copy_from_slice(&self.log_lengthscales);
    }

    fn load_params(&mut self, params: &[f64]) {
        self.log_variance = params[0];
        self.log_lengthscales.copy_from_slice(&params[1..]);
    }

    fn param_names_into(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(format!("{prefix}{}.variance", P::NAME));
        if self.ard {
            for d in 0..self.log_lengthscales.len() {
                out.push(format!("{prefix}{}.lengthscale[{d}]", P::NAME));
            }
        } else {
            out.push(format!("{prefix}{}.lengthscale", P::NAME));
        }
    }

    fn fixed_mask_into(&self, out: &mut Vec<bool>) {
        self.fixed.mask_into(self.n_params(), out);
    }

    fn mark_fixed(&mut self, index: usize, fixed: bool) {
        self.fixed.mark(self.n_params(), index, fixed);
    }

    fn mark_all(&mut self, fixed: bool) {
        self.fixed.mark_all(self.n_params(), fixed);
    }

    fn check_structure(&self) -> Result<(), KernelError> {
        if self.log_lengthscales.is_empty() || (!self.ard && self.log_lengthscales.len() != 1) {
            return Err(KernelError::Invalid {
                kernel: P::NAME,
                reason: format!(
                    "{} length-scales for an {} kernel",
                    self.log_lengthscales.len(),
                    if self.ard { "ARD" } else { "isotropic" }
                ),
            });
        }
        self.fixed.check(P::NAME, self.n_params())
    }

    fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        if !self.log_variance.is_finite() {
            return Some((0, P::NAME));
        }
        first_non_finite_in(&self.log_lengthscales).map(|i| (1 + i, P::NAME))
    }

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        match part {
            Part::Full => self.gram_impl::<true, false>(x, alpha, out),
            Part::Lower => self.gram_impl::<true, true>(x, alpha, out),
        }
    }

    fn set_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        part: Part,
    ) -> Result<(), KernelError> {
        match part {
            Part::Full => self.gram_impl::<false, false>(x, alpha, out),
            Part::Lower => self.gram_impl::<false, true>(x, alpha, out),
        }
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.check_input(a)?;
        same_width(P::NAME, a, b)?;
        let (na, nb, d) = (a.nrows(), b.nrows(), a.ncols());
        let inv = self.inv_lengthscales();
        let (za, zb) = (scaled_cols(a, &inv), scaled_cols(b, &inv));
        let s = alpha * self.variance();
        let mut p = vec![0.0; d];
        let mut kcol = vec![0.0; na];
        for j in 0..nb {
            point(&zb, nb, j, &mut p);
            sq_dists(&za, na, &p, 0, &mut kcol);
            P::values_in_place(&mut kcol);
            for v in kcol.iter_mut() {
                *v *= s;
            }
            put_col::<true>(out.as_mut().col_mut(j), 0, &kcol);
        }
        Ok(())
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        self.check_input(x)?;
        let s = alpha * self.variance();
        out.iter_mut().for_each(|o| *o += s);
        Ok(())
    }

    /// d_i = σ² for every input: only ∂/∂ln σ² is non-zero.
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        _dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        self.check_input(x)?;
        Ok(backprop_constant_diag(self.variance(), g, alpha, dtheta))
    }

    /// Visits each pair i > j once with the weight α(g_ij + g_ji) (K is symmetric; 2α g_ij
    /// for [`Part::Lower`]), column by column: s² for the whole column, then f and f' (one
    /// profile evaluation per pair), then dL/dZ and the length-scale sums; all sums are kept
    /// in locals.
    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        match part {
            Part::Full => self.backprop_gram_impl::<false>(x, g, alpha, dtheta, dx),
            Part::Lower => self.backprop_gram_impl::<true>(x, g, alpha, dtheta, dx),
        }
    }

    /// dL/dB from the same pass: the weight Σ_i w_ij (z_a,i − z_b,j) of column j that dL/dA
    /// scatters is, negated, the gradient at b_j.
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        self.check_input(a)?;
        same_width(P::NAME, a, b)?;
        let g = Cols::new(g);
        let (na, nb, d) = (a.nrows(), b.nrows(), a.ncols());
        let inv = self.inv_lengthscales();
        let (za, zb) = (scaled_cols(a, &inv), scaled_cols(b, &inv));
        let var = self.variance();
        let mut gz = vec![0.0; na * d];
        let mut gzb = vec![0.0; if db.is_some() { nb * d } else { 0 }];
        let mut p = vec![0.0; d];
        let mut s2 = vec![0.0; na];
        let mut w = vec![0.0; na];
        let mut fcol = vec![0.0; na];
        let (mut sum_wt, mut sum_wtt, mut dl) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        let mut dl_iso = 0.0;
        let mut dot = 0.0;
        for j in 0..nb {
            point(&zb, nb, j, &mut p);
            sq_dists(&za, na, &p, 0, &mut s2);
            // w holds df/ds² until it is overwritten with dL/ds².
            P::values_and_slopes(&s2, &mut fcol, &mut w);
            for ((wk, &f), &gk) in w.iter_mut().zip(&fcol).zip(g.col(j)) {
                let df = *wk;
                let wv = alpha * gk * var;
                dot += wv * f;
                *wk = wv * df;
            }
            if self.ard {
                scatter_diffs_sq(&za, na, &p, 0, &w, &mut gz, &mut sum_wt, &mut sum_wtt);
                for (l, t) in dl.iter_mut().zip(&sum_wtt) {
                    *l += t;
                }
            } else {
                dl_iso += pairs::dot(&w, &s2);
                scatter_diffs(&za, na, &p, 0, &w, &mut gz, &mut sum_wt);
            }
            if !gzb.is_empty() {
                for (c, st) in sum_wt.iter().enumerate() {
                    gzb[c * nb + j] = -st;
                }
            }
        }
        dtheta[0] += dot;
        self.finish_backprop(&inv, &gz, &dl, dl_iso, dtheta, da);
        if let Some(db) = db {
            let two_inv: Vec<f64> = inv.iter().map(|v| 2.0 * v).collect();
            add_cols_into(&gzb, &two_inv, db);
        }
        Ok(dot)
    }
}
