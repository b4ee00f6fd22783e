//! Back-constraints: each part's latents learned as a smooth function of its own data.
//!
//! A back-constrained fit (Lawrence & Quiñonero-Candela 2006, as in GPmat's `kbr`/`linear`
//! back-constraints and GPy's BCGPLVM) does not learn the latents X^m freely; it learns the
//! weights A^m of a map from part m's centred data Y^m to its latents,
//!
//! ```text
//! X^m = Φ^m A^m,     Φ^m = [ φ(y_1) … φ(y_N) ]ᵀ  (N × B_m, fixed),
//! linear:  φ(y) = (y, 1)                                     B_m = D_m + 1
//! RBF:     φ(y) = (k(y, y_1), …, k(y, y_N), 1),  k(y, y') = exp(−|y − y'|²/(2ℓ²))   B_m = N + 1
//! ```
//!
//! with ℓ = `scale` × the median distance between two frames of the part's data. Frames whose
//! poses are alike get latents that are alike, so a latent trajectory cannot drift away from
//! itself while the motion repeats (an unconstrained MAP fit can "unroll" a weakly periodic
//! part into a drifting path that its dynamics then extrapolates; see the crate's README). The
//! objective is the model's own negative log posterior evaluated at X^m = Φ^m A^m; its
//! gradient is ∂L/∂A^m = Φ^mᵀ ∂L/∂X^m. The map is used only while fitting: the model keeps the
//! latents it produced. The start is the least-squares fit of A^m to the current latents
//! (ridge 10⁻⁸ of the mean diagonal of Φᵀ Φ), so a linear back-constraint starts exactly at
//! the PCA latents and an RBF one at their nearest representable neighbour.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatRef, Par, Side};
use gp_optim::Objective;
use serde::{Deserialize, Serialize};

use crate::{Cgpdm, CgpdmError, CgpdmObjective, Learn};

/// Which map from a part's data to its latents a back-constrained fit learns (see the module
/// documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BackConstraint {
    /// X^m = [Y^m 1] A^m: an affine map of the part's centred data.
    Linear,
    /// X^m = [K^m 1] A^m with K^m_ij = exp(−|y_i − y_j|²/(2ℓ²)), ℓ = `scale` × the median
    /// distance between two frames of the part's data.
    Rbf {
        /// ℓ relative to the median inter-frame distance (> 0).
        scale: f64,
    },
}

impl BackConstraint {
    /// A short name: `linear` or `rbf:SCALE`.
    pub fn describe(&self) -> String {
        match self {
            BackConstraint::Linear => "linear".into(),
            BackConstraint::Rbf { scale } => format!("rbf:{scale}"),
        }
    }

    /// The fixed features Φ (N × B) of centred data `y` (N × D), the last column all ones.
    ///
    /// # Errors
    /// [`CgpdmError::InvalidBackConstraint`] for a non-positive or non-finite RBF scale, or data
    /// whose frames are all alike (no length-scale).
    pub fn features(&self, y: MatRef<'_, f64>) -> Result<Mat<f64>, CgpdmError> {
        let (n, d) = (y.nrows(), y.ncols());
        match *self {
            BackConstraint::Linear => {
                Ok(Mat::from_fn(
                    n,
                    d + 1,
                    |i, j| {
                        if j < d { y[(i, j)] } else { 1.0 }
                    },
                ))
            }
            BackConstraint::Rbf { scale } => {
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(CgpdmError::InvalidBackConstraint(format!(
                        "the RBF scale must be a positive number, got {scale}"
                    )));
                }
                let sq = |a: usize, b: usize| {
                    (0..d).map(|j| (y[(a, j)] - y[(b, j)]).powi(2)).sum::<f64>()
                };
                let mut pairs: Vec<f64> = (0..n)
                    .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                    .map(|(a, b)| sq(a, b))
                    .collect();
                let median = if pairs.is_empty() {
                    0.0
                } else {
                    let k = pairs.len() / 2;
                    *pairs.select_nth_unstable_by(k, f64::total_cmp).1
                };
                if median.is_nan() || median <= 0.0 {
                    return Err(CgpdmError::InvalidBackConstraint(
                        "the part's frames are all alike: no length-scale for an RBF map".into(),
                    ));
                }
                let inv = 1.0 / (2.0 * scale * scale * median);
                Ok(Mat::from_fn(n, n + 1, |i, j| {
                    if j < n { (-sq(i, j) * inv).exp() } else { 1.0 }
                }))
            }
        }
    }
}

/// The latents of one back-constrained part: their features and where they sit among the
/// inner objective's free parameters.
#[derive(Debug)]
struct PartMap {
    phi: Mat<f64>,
    /// Offset of A^m (B × q, column-major) in the outer parameter vector.
    offset: usize,
    /// For latent entry (i, j) at position j·N + i: its index in the inner free vector.
    inner: Vec<usize>,
    /// Work space: X^m = Φ A^m and ∂L/∂X^m (N × q).
    x: Mat<f64>,
    dx: Mat<f64>,
}

/// The negative log posterior of a model over the weights of its back-constraints and its other
/// free parameters (built by [`Cgpdm::back_constrained_objective`]).
///
/// The parameter vector is [A^0 | A^1 | … | the inner objective's free parameters other than
/// latents, in their order], each A^m column-major (B_m × q_m).
#[derive(Debug)]
pub struct BackConstrainedObjective<'m> {
    inner: CgpdmObjective<'m>,
    parts: Vec<PartMap>,
    /// (outer index, inner free index) of every free parameter that is not a latent.
    rest: Vec<(usize, usize)>,
    n_free: usize,
    x_inner: Vec<f64>,
    g_inner: Vec<f64>,
    start: Vec<f64>,
}

impl<'m> BackConstrainedObjective<'m> {
    fn new(model: &'m Cgpdm, learn: Learn, bc: BackConstraint) -> Result<Self, CgpdmError> {
        if !learn.learns_latents() {
            return Err(CgpdmError::InvalidBackConstraint(
                "a fit of the couplings alone learns no latents to constrain".into(),
            ));
        }
        let inner = model.objective_fn(learn)?;
        let free = inner.free_indices().to_vec();
        let x0 = inner.initial();
        let n = model.n_frames();
        let mut position = vec![usize::MAX; model.layout().len()];
        for (k, &i) in free.iter().enumerate() {
            position[i] = k;
        }
        let mut parts = Vec::with_capacity(model.n_parts());
        let mut offset = 0;
        let mut start = Vec::new();
        let mut is_latent = vec![false; free.len()];
        for (m, part) in model.parts().iter().enumerate() {
            let range = model.layout().latents(m);
            let inner_pos: Vec<usize> = range.clone().map(|i| position[i]).collect();
            if inner_pos.contains(&usize::MAX) {
                return Err(CgpdmError::InvalidBackConstraint(format!(
                    "the latents of part {m} are not all learned"
                )));
            }
            for &k in &inner_pos {
                is_latent[k] = true;
            }
            let phi = bc.features(part.data())?;
            let q = part.latent_dim();
            let x = Mat::from_fn(n, q, |i, j| x0[inner_pos[j * n + i]]);
            let a = least_squares(phi.as_ref(), x.as_ref())?;
            for j in 0..q {
                for i in 0..a.nrows() {
                    start.push(a[(i, j)]);
                }
            }
            let b = phi.ncols();
            parts.push(PartMap {
                phi,
                offset,
                inner: inner_pos,
                x: Mat::zeros(n, q),
                dx: Mat::zeros(n, q),
            });
            offset += b * q;
        }
        let mut rest = Vec::new();
        for (k, latent) in is_latent.iter().enumerate() {
            if !latent {
                rest.push((offset + rest.len(), k));
                start.push(x0[k]);
            }
        }
        let n_free = offset + rest.len();
        Ok(Self {
            x_inner: x0,
            g_inner: vec![0.0; free.len()],
            inner,
            parts,
            rest,
            n_free,
            start,
        })
    }

    /// Number of parameters (weights of every part's map and the other free parameters).
    pub fn n_free(&self) -> usize {
        self.n_free
    }

    /// The start: each part's weights fitted to its current latents by least squares, and the
    /// other free parameters at the model's values.
    pub fn initial(&self) -> Vec<f64> {
        self.start.clone()
    }

    /// The inner objective's free parameters (latents X^m = Φ^m A^m) at the parameters `w`.
    ///
    /// # Errors
    /// [`CgpdmError::ParamLength`] when `w` has the wrong length.
    pub fn inner_params(&mut self, w: &[f64]) -> Result<Vec<f64>, CgpdmError> {
        self.map_in(w)?;
        Ok(self.x_inner.clone())
    }

    /// The full parameter vector of the model at the parameters `w`.
    ///
    /// # Errors
    /// A wrong length.
    pub fn full_params(&mut self, w: &[f64]) -> Result<Vec<f64>, CgpdmError> {
        let x = self.inner_params(w)?;
        self.inner.full_params(&x)
    }

    /// L and ∂L/∂w at `w`.
    ///
    /// # Errors
    /// A wrong length, or any failure of the model's objective.
    pub fn evaluate(&mut self, w: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError> {
        if grad.len() != self.n_free {
            return Err(CgpdmError::ParamLength {
                expected: self.n_free,
                got: grad.len(),
            });
        }
        self.map_in(w)?;
        let value = self.inner.evaluate(&self.x_inner, &mut self.g_inner)?;
        for p in &mut self.parts {
            let (n, q) = (p.dx.nrows(), p.dx.ncols());
            for j in 0..q {
                for i in 0..n {
                    p.dx[(i, j)] = self.g_inner[p.inner[j * n + i]];
                }
            }
            let b = p.phi.ncols();
            let out = &mut grad[p.offset..p.offset + b * q];
            let ga = faer::MatMut::from_column_major_slice_mut(out, b, q);
            matmul(
                ga,
                Accum::Replace,
                p.phi.transpose(),
                p.dx.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        for &(o, k) in &self.rest {
            grad[o] = self.g_inner[k];
        }
        Ok(value)
    }

    /// Writes X^m = Φ^m A^m and the other parameters of `w` into the inner free vector.
    fn map_in(&mut self, w: &[f64]) -> Result<(), CgpdmError> {
        if w.len() != self.n_free {
            return Err(CgpdmError::ParamLength {
                expected: self.n_free,
                got: w.len(),
            });
        }
        for p in &mut self.parts {
            let (n, q) = (p.x.nrows(), p.x.ncols());
            let b = p.phi.ncols();
            let a = MatRef::from_column_major_slice(&w[p.offset..p.offset + b * q], b, q);
            matmul(
                p.x.as_mut(),
                Accum::Replace,
                p.phi.as_ref(),
                a,
                1.0,
                Par::Seq,
            );
            for j in 0..q {
                for i in 0..n {
                    self.x_inner[p.inner[j * n + i]] = p.x[(i, j)];
                }
            }
        }
        for &(o, k) in &self.rest {
            self.x_inner[k] = w[o];
        }
        Ok(())
    }
}

impl Objective for BackConstrainedObjective<'_> {
    fn value_and_gradient(&mut self, w: &[f64], grad: &mut [f64]) -> f64 {
        match self.evaluate(w, grad) {
            Ok(v) => v,
            Err(_) => {
                grad.fill(0.0);
                f64::NAN
            }
        }
    }
}

/// argmin_A |Φ A − X|² + ε |A|², ε = 10⁻⁸ · mean diag(ΦᵀΦ).
fn least_squares(phi: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Result<Mat<f64>, CgpdmError> {
    let mut gram = phi.transpose() * phi;
    let b = gram.nrows();
    let mean_diag = (0..b).map(|i| gram[(i, i)]).sum::<f64>() / b.max(1) as f64;
    for i in 0..b {
        gram[(i, i)] += 1e-8 * mean_diag.max(f64::MIN_POSITIVE);
    }
    let rhs = phi.transpose() * x;
    let llt = gram.llt(Side::Lower).map_err(|e| {
        CgpdmError::InvalidBackConstraint(format!(
            "cannot fit the map to the starting latents ({e:?})"
        ))
    })?;
    Ok(llt.solve(&rhs))
}

impl Cgpdm {
    /// The negative log posterior over the weights of the back-constraint `bc` (each part's
    /// latents X^m = Φ^m A^m, see [`BackConstraint`]) and the other free parameters of a fit of
    /// kind `learn`.
    ///
    /// # Errors
    /// [`CgpdmError::InvalidBackConstraint`] for [`Learn::CouplingsOnly`] (no latents are
    /// learned) or an invalid map; the errors of [`Cgpdm::objective`].
    pub fn back_constrained_objective(
        &self,
        learn: Learn,
        bc: BackConstraint,
    ) -> Result<BackConstrainedObjective<'_>, CgpdmError> {
        BackConstrainedObjective::new(self, learn, bc)
    }
}
