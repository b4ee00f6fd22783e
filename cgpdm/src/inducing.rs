//! The inducing inputs of a sparse CGPDM: where they live, how they start, how they are checked.
//!
//! Every one of the 2M Gaussian terms of an M-part model can be the collapsed bound of Titsias
//! (2009) ([`gplvm::sparse`]) instead of the exact term ([`crate::ModelSparsity`]):
//!
//! * part m's **observation term** (its latents X^m → its data Y^m) has M_Y inducing inputs in
//!   its own latent space (M_Y × q_m);
//! * part r's **dynamics term** (the product-of-experts GP K_r of eqn. 9) has M_X inducing
//!   inputs in the **joint lagged space of all parts** (M_X × Σ_m p·q_m), the input space of
//!   K_r itself. Expert k_{m,r} reads part m's block of the same inducing inputs, so
//!
//!   ```text
//!   K_uu,r = σ_r⁴ Σ_m k_{m,r}(Z^m_r, Z^m_r)/σ⁴_{m,r},   K_uf,r = σ_r⁴ Σ_m k_{m,r}(Z^m_r, Z^m)/σ⁴_{m,r}
//!   ```
//!
//!   and the white part σ_r² (plus the noise floor ν_r) is the noise of the bound.
//!
//! **Why the joint space.** The alternative, inducing inputs per expert (each in its part's
//! lagged space), gives each expert its own inducing function values; K_r is then not one GP
//! with inducing variables but a sum of M GPs, each with its own, and the bound has M blocks
//! of M_X inducing variables per part (M²·M_X in all, and cross terms between the blocks). In
//! the joint space the PoE kernel is an ordinary kernel on an ordinary input, the bound is the
//! same `gplvm` term as every other one, and a modulation of the couplings (which changes only
//! the experts' scale factors c_{m,r} = σ_r⁴/σ⁴_{m,r} and σ_r²) keeps the inducing inputs and
//! changes only K_uu,r and B_r. A cut expert (σ²_{m,r} = ∞) simply stops reading its block. For
//! prediction after a modulation the model keeps, per part r, the triangular factor of the
//! stacked cross covariances of its experts and its outputs, so that the new posterior of K_r
//! costs O(M² M_X²) and no pass over the training frames (`ExpertStatistics`, internal).
//!
//! **Initialisation.** From the data, deterministically: k-means ([`gplvm::inducing::kmeans`],
//! [`KMEANS_ITERATIONS`] rounds from evenly spaced frames) of each part's PCA latents for the
//! observation terms and of the joint lagged PCA latents for the dynamics terms (the same
//! start for every part's K_r; they are learned apart from there).

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gpdm::lagged::LaggedIndex;
use gplvm::compress::{BLOCK_ROWS, RowCompressor};
use gplvm::inducing::{KMEANS_ITERATIONS, check_count, check_inputs, kmeans};
use gplvm::{SparseStatistics, Sparsity};

use crate::model::{Part, layout_of};
use crate::predict::Predictor;
use crate::{Cgpdm, CgpdmError, Couplings};

/// Dense for no inducing inputs, sparse with their count otherwise.
pub(crate) fn sparsity_of(z: Option<&Mat<f64>>) -> Sparsity {
    z.map_or(Sparsity::Dense, |z| Sparsity::Inducing(z.nrows()))
}

/// The joint lagged inputs Z = [Z¹ | … | Z^M] of the latents of `parts` (N_out × Σ p·q_m).
pub(crate) fn joint_lagged(parts: &[Part], lagged: &LaggedIndex) -> Mat<f64> {
    joint_lagged_of(parts.iter().map(|p| p.latents.as_ref()), lagged)
}

/// The joint lagged inputs [Z¹ | … | Z^M] of the latent matrices `latents` (N × q_m each).
pub(crate) fn joint_lagged_of<'a>(
    latents: impl Iterator<Item = MatRef<'a, f64>> + Clone,
    lagged: &LaggedIndex,
) -> Mat<f64> {
    let width: usize = latents.clone().map(|x| lagged.order() * x.ncols()).sum();
    let mut z = Mat::zeros(lagged.n_out(), width);
    let mut at = 0;
    for x in latents {
        let w = lagged.order() * x.ncols();
        lagged.inputs_into(x, z.as_mut().subcols_mut(at, w));
        at += w;
    }
    z
}

/// Gives every part the initial inducing inputs of `sparsity` = (observation, dynamics): k-means
/// of its latents (observation) and of the joint lagged latents (dynamics); see the
/// [module documentation](self).
///
/// # Errors
/// An inducing count of 0 or above the term's number of inputs ([`CgpdmError::Term`]).
pub(crate) fn initialise(
    parts: &mut [Part],
    lagged: &LaggedIndex,
    sparsity: (Sparsity, Sparsity),
) -> Result<(), CgpdmError> {
    if let Sparsity::Inducing(count) = sparsity.0 {
        for (m, part) in parts.iter_mut().enumerate() {
            let place = format!("observation term of part {m}");
            check_count(count, part.latents.nrows(), "observation")
                .map_err(CgpdmError::term(place.clone()))?;
            part.inducing = Some(
                kmeans(part.latents.as_ref(), count, KMEANS_ITERATIONS)
                    .map_err(CgpdmError::term(place))?,
            );
        }
    }
    if let Sparsity::Inducing(count) = sparsity.1 {
        let place = "dynamics terms";
        check_count(count, lagged.n_out(), "dynamics").map_err(CgpdmError::term(place))?;
        let z = joint_lagged(parts, lagged);
        let start =
            kmeans(z.as_ref(), count, KMEANS_ITERATIONS).map_err(CgpdmError::term(place))?;
        for part in parts.iter_mut() {
            part.dynamics_inducing = Some(start.clone());
        }
    }
    Ok(())
}

/// Checks the inducing inputs of every part (observation: q_m wide, with a kernel that has a
/// white part; dynamics: `width` = Σ p·q_m wide, the PoE kernel always has one) and returns the
/// number of entries of each, for the parameter layout.
///
/// # Errors
/// [`CgpdmError::Term`] naming the term.
pub(crate) fn check(parts: &[Part], width: usize) -> Result<(Vec<usize>, Vec<usize>), CgpdmError> {
    let mut sizes = (
        Vec::with_capacity(parts.len()),
        Vec::with_capacity(parts.len()),
    );
    for (m, part) in parts.iter().enumerate() {
        let size = |z: Option<&Mat<f64>>| z.map_or(0, |z| z.nrows() * z.ncols());
        if let Some(z) = &part.inducing {
            check_inputs(z.as_ref(), part.latent_dim(), &part.kernel, "observation")
                .map_err(CgpdmError::term(format!("observation term of part {m}")))?;
        }
        if let Some(z) = &part.dynamics_inducing {
            let white = AnyKernel::white(1.0);
            check_inputs(z.as_ref(), width, &white, "dynamics")
                .map_err(CgpdmError::term(format!("dynamics term of part {m}")))?;
        }
        sizes.0.push(size(part.inducing.as_ref()));
        sizes.1.push(size(part.dynamics_inducing.as_ref()));
    }
    Ok(sizes)
}

/// What the sparse posterior of part r's dynamics GP needs besides the PoE kernel and the
/// inducing inputs Z_r, for any couplings: the triangular factor R of the stacked cross
/// covariances of all M experts of part r (cut ones included, so that an expert can be switched
/// back on) and the outputs,
///
/// ```text
/// [K¹_fu | … | K^M_fu | X^r_out] = Q R = Q [R_1 | … | R_M | R_x],   K^m_uf = k_{m,r}(Z^m_r, Z^m)
/// ```
///
/// (Q with orthonormal columns, [`gplvm::compress`]). With c_m = σ_r⁴/σ⁴_{m,r} for the active
/// experts, K_uf = Σ_m c_m K^m_uf = (Σ_m c_m R_m)ᵀ Qᵀ, so C = Σ_m c_m R_mᵀ and P = R_x are the
/// statistics of [`gplvm::SparseStatistics`] for these couplings: O(M² M_X²) instead of a pass
/// over the N_out training frames, and as accurate as the cross covariances themselves.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ExpertStatistics {
    /// R (k × (M·M_X + q_r)), k = min(N_out, M·M_X + q_r).
    pub(crate) factor: Mat<f64>,
    /// M_X, the number of inducing inputs.
    pub(crate) inducing: usize,
}

impl ExpertStatistics {
    /// The statistics of part `r` from the expert kernels `experts[m]` = k_{m,r} (on their own
    /// part's lagged latents), the column blocks of the joint input, the inducing inputs `z_r`
    /// (M_X × W), the joint lagged training inputs `inputs` (N_out × W) and outputs `x_out`
    /// (N_out × q_r), over blocks of training rows.
    pub(crate) fn new(
        experts: &[&AnyKernel],
        blocks: &[std::ops::Range<usize>],
        z_r: MatRef<'_, f64>,
        inputs: MatRef<'_, f64>,
        x_out: MatRef<'_, f64>,
    ) -> Result<Self, CgpdmError> {
        let (n_parts, mx, q, n) = (experts.len(), z_r.nrows(), x_out.ncols(), inputs.nrows());
        let cols = n_parts * mx + q;
        let mut compressor = RowCompressor::new(cols);
        let mut start = 0;
        while start < n {
            let len = BLOCK_ROWS.min(n - start);
            let mut rows = Mat::zeros(len, cols);
            for (m, k) in experts.iter().enumerate() {
                let b = &blocks[m];
                gplvm::clear_upper_simd_state();
                let kuf = k
                    .cross(
                        z_r.subcols(b.start, b.len()),
                        inputs.subrows(start, len).subcols(b.start, b.len()),
                    )
                    .map_err(|source| CgpdmError::Kernel {
                        place: format!("dynamics kernel {m} (statistics)"),
                        source,
                    })?;
                gplvm::clear_upper_simd_state();
                rows.as_mut()
                    .subcols_mut(m * mx, mx)
                    .copy_from(kuf.as_ref().transpose());
            }
            rows.as_mut()
                .subcols_mut(n_parts * mx, q)
                .copy_from(x_out.subrows(start, len));
            compressor.push(rows.as_ref());
            start += len;
        }
        Ok(Self {
            factor: compressor.finish(),
            inducing: mx,
        })
    }

    /// The statistics of K_r for the couplings `couplings` (column `r`).
    pub(crate) fn combine(&self, couplings: &Couplings, r: usize) -> SparseStatistics {
        let (n_parts, mx) = (couplings.n_parts(), self.inducing);
        let r_mat = self.factor.as_ref();
        let k = r_mat.nrows().min(n_parts * mx);
        let mut cross = Mat::zeros(mx, k);
        for m in 0..n_parts {
            let Some(ln_c) = couplings.ln_factor(m, r) else {
                continue;
            };
            let c = ln_c.exp();
            let block = r_mat.subrows(0, k).subcols(m * mx, mx);
            for j in 0..k {
                for i in 0..mx {
                    cross[(i, j)] += c * block[(j, i)];
                }
            }
        }
        SparseStatistics {
            cross,
            projected: r_mat
                .subrows(0, k)
                .subcols(n_parts * mx, r_mat.ncols() - n_parts * mx)
                .to_owned(),
        }
    }
}

impl Cgpdm {
    /// Sets the inducing inputs of part `m`'s observation term (M_Y × q_m) and dynamics term
    /// (M_X × Σ p·q_m, the joint lagged space of [`Cgpdm::lagged_inputs`]); `None` makes a term
    /// dense. The parameter layout and the predictor are rebuilt; nothing is learned. Any
    /// M ≥ 1 is accepted here (the bound holds for any inducing inputs; `Cgpdm::new` refuses
    /// counts above a term's inputs as a setting).
    ///
    /// # Errors
    /// A part index out of range, inducing inputs of the wrong width or not finite, an
    /// observation kernel without a white part, a compact model, or a factorisation failure;
    /// on error the model is unchanged.
    pub fn set_inducing(
        &mut self,
        m: usize,
        observation: Option<Mat<f64>>,
        dynamics: Option<Mat<f64>>,
    ) -> Result<(), CgpdmError> {
        self.part(m)?;
        self.require_data("changing the inducing inputs")?;
        let mut parts = self.parts.clone();
        parts[m].inducing = observation;
        parts[m].dynamics_inducing = dynamics;
        let width = self.blocks.last().map_or(0, |b| b.end);
        let layout = layout_of(&parts, &self.dynamics, width)?;
        let old_parts = std::mem::replace(&mut self.parts, parts);
        let old_layout = std::mem::replace(&mut self.layout, layout);
        match Predictor::build(self) {
            Ok(p) => {
                self.predictor = p;
                Ok(())
            }
            Err(e) => {
                self.parts = old_parts;
                self.layout = old_layout;
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Par};

    use super::*;
    use crate::poe::PoeKernel;

    /// The statistics of K_r combined from the experts' equal those of the PoE kernel itself
    /// (one cross covariance of the sum), for several couplings, a cut expert among them.
    #[test]
    fn combined_expert_statistics_are_those_of_the_poe_kernel() {
        let experts = [
            AnyKernel::rbf(0.7, 1.3) + AnyKernel::linear(0.4) + AnyKernel::white(0.01),
            AnyKernel::matern52(1.2, 0.8) + AnyKernel::bias(0.3),
        ];
        let refs: Vec<&AnyKernel> = experts.iter().collect();
        let blocks = [0..4, 4..6];
        let inputs = Mat::from_fn(23, 6, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let z = Mat::from_fn(5, 6, |i, j| ((i * 5 + j) as f64 * 0.61).cos());
        let x_out = Mat::from_fn(23, 2, |i, j| ((i + 3 * j) as f64 * 0.29).sin());
        let stats =
            ExpertStatistics::new(&refs, &blocks, z.as_ref(), inputs.as_ref(), x_out.as_ref())
                .unwrap();
        let mut params = Vec::new();
        let mut offsets = vec![0];
        for k in [&experts[0], &experts[0], &experts[1], &experts[1]] {
            params.extend(k.params());
            offsets.push(params.len());
        }
        for variances in [
            vec![vec![1.0, 2.0], vec![0.5, 3.0]],
            vec![vec![0.3, f64::INFINITY], vec![1.7, 0.9]],
        ] {
            let couplings = Couplings::from_variances(&variances).unwrap();
            for r in 0..2 {
                let kernels = [&experts[0], &experts[1]];
                let poe =
                    PoeKernel::build(r, &kernels, &blocks, &couplings, &params, &offsets, 0.0)
                        .unwrap();
                let want =
                    SparseStatistics::new(poe.full(), inputs.as_ref(), z.as_ref(), x_out.as_ref())
                        .unwrap();
                let got = stats.combine(&couplings, r);
                // C Cᵀ and C P are what the posterior sees (the factors differ by an orthogonal
                // transformation).
                let prod = |a: MatRef<'_, f64>, b: MatRef<'_, f64>| {
                    let mut out = Mat::zeros(a.nrows(), b.ncols());
                    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
                    out
                };
                for (a, b) in [
                    (
                        prod(got.cross.as_ref(), got.cross.transpose()),
                        prod(want.cross.as_ref(), want.cross.transpose()),
                    ),
                    (
                        prod(got.cross.as_ref(), got.projected.as_ref()),
                        prod(want.cross.as_ref(), want.projected.as_ref()),
                    ),
                ] {
                    for j in 0..a.ncols() {
                        for i in 0..a.nrows() {
                            let (x, y) = (a[(i, j)], b[(i, j)]);
                            assert!((x - y).abs() <= 1e-11 * (1.0 + y.abs()), "{x} vs {y}");
                        }
                    }
                }
            }
        }
    }
}
