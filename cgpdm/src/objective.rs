//! The negative log posterior of a CGPDM and its exact gradient.
//!
//! ```text
//! L = Σ_r [ D_r/2 ln|K_Y^r| + ½ tr(K_Y^r⁻¹ Y^r W_r² Y^rᵀ) − N Σ_d ln w^r_d ]          (eqns. 1-2)
//!   + Σ_r λ_r [ q_r/2 ln|K_r| + ½ tr(K_r⁻¹ X^r_out X^r_outᵀ) + N_out q_r/2 ln 2π ]   (eqns. 8-9)
//!   + Σ_r Σ_{initial rows i} ( ½|x^r_i|²/ε² + q_r/2 ln 2πε² )                       (eqn. 5)
//!   + Σ_i c_i θ_i                          (Wang's p(α) ∝ 1/α, optional; see [`crate::Priors`])
//!   + Σ_r [ κ q_r N/2 (v_r − 1 − ln v_r) + Σ_{s ∈ S_r} b v_r/s ]   (latent-scale and noise priors, optional)
//!   + Σ_{active m,r} τ/2 (ln σ²_{m,r})²                     (log-normal coupling prior, optional)
//!   + constants (N D_r/2 ln 2π)
//! ```
//!
//! λ_r is the dynamics weight ([`crate::DynamicsWeight`]): 1 by default, D_r/q_r for the
//! balanced model. It scales the whole dynamics term of part r, so dL/dK_r and
//! dL/dX^r_out = λ_r K_r⁻¹ X^r_out are scaled by λ_r before they are back-propagated (into the
//! latents of every part, the experts' hyperparameters and the coupling variances of column r).
//!
//! K_Y^r = k_Y^r(X^r, X^r) and K_r is the product-of-experts Gram of [`crate::poe`] on the joint
//! lagged input Z = [Z¹ | … | Z^M]. All 2M terms go through the one Gaussian term of `gplvm`,
//! [`gplvm::GpTerm`]: exact (one Cholesky factorisation each; only the lower triangles of the
//! Gram matrices and of the symmetric dL/dK are formed), or, for a sparse model
//! ([`crate::ModelSparsity`]), the collapsed bound of Titsias (2009) with inducing inputs (in
//! part m's latent space for its observation term, in the joint lagged space for K_r; see
//! [`crate::inducing`]), which replaces each −ln p by an upper bound and costs O(N M²). The
//! kernels back-propagate into the hyperparameters, the inputs and the inducing inputs; dL/dZ
//! is scattered back into the latents of every part, dL/dX^r_out (λ_r K_r⁻¹ X^r_out when
//! dense) into the outputs, and the gradients of the PoE kernel's white variance and factors
//! are chain-ruled to the coupling variances (see [`crate::Couplings::backprop_column`]).
//! Scales are learned as ln w (∂L/∂ln w = w ∂L/∂w).

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gp_optim::Objective;
use gplvm::params::{pack_matrix, unpack_checked};
use gplvm::threads::run_both;
use gplvm::{GpTerm, TermGrads};

use crate::layout::Learn;
use crate::poe::PoeKernel;
use crate::{Cgpdm, CgpdmError, Couplings};

/// Workspace and state of one evaluation of the negative log posterior; allocated once.
///
/// The observation terms and the dynamics terms depend on the latents and couplings but not
/// on each other, so they live in two halves ([`ObservationWork`], [`DynamicsWork`]) that
/// run side by side when [`Cgpdm::threads`] allows (`gplvm`'s two-term thread split); each
/// writes its own gradient buffers, summed in a fixed order afterwards.
#[derive(Debug)]
pub(crate) struct Evaluator {
    couplings: Couplings,
    x: Vec<Mat<f64>>,
    /// ∂L/∂X^m: the observation terms and priors write here, the dynamics terms into
    /// `dynamics.dx`, added at the end.
    dx: Vec<Mat<f64>>,
    observation: ObservationWork,
    dynamics: DynamicsWork,
    /// (full index, c_i) of every non-zero hyperprior coefficient.
    hyper: Vec<(usize, f64)>,
    /// Per part r, the full indices of the log variances of S_r in the noise prior (coupling
    /// variances into r and free expert white variances).
    noise: Vec<Vec<usize>>,
    /// Column means of each part's latents and their variance v_r (for the noise floor and
    /// the latent-variance priors).
    means: Vec<Vec<f64>>,
    variance: Vec<f64>,
    /// Largest jitter added in the last evaluation.
    pub(crate) jitter: f64,
}

/// The inducing inputs of one sparse term and their gradient (empty for a dense term).
#[derive(Debug)]
struct Inducing {
    z: Option<Mat<f64>>,
    dz: Mat<f64>,
}

impl Inducing {
    fn new(z: Option<&Mat<f64>>) -> Self {
        Self {
            dz: z.map_or_else(|| Mat::zeros(0, 0), |z| Mat::zeros(z.nrows(), z.ncols())),
            z: z.cloned(),
        }
    }

    /// Takes the inducing inputs from their block of θ and clears their gradient.
    fn load(&mut self, what: &'static str, theta: &[f64]) -> Result<(), CgpdmError> {
        if let Some(z) = &mut self.z {
            unpack_checked(what, theta, z.as_mut()).map_err(CgpdmError::term(what))?;
            self.dz.fill(0.0);
        }
        Ok(())
    }

    /// Writes dL/dZ into its block of the gradient (nothing for a dense term).
    fn store(&self, grad: &mut [f64]) {
        if self.z.is_some() {
            pack_matrix(self.dz.as_ref(), grad);
        }
    }
}

/// The observation terms of all parts (paper eqns. 1-2), with their workspace.
#[derive(Debug)]
struct ObservationWork {
    kernels: Vec<AnyKernel>,
    terms: Vec<GpTerm>,
    inducing: Vec<Inducing>,
    w: Vec<Vec<f64>>,
    dl_dw: Vec<Vec<f64>>,
}

/// The product-of-experts dynamics terms of all parts (eqns. 8-9), with their workspace.
#[derive(Debug)]
struct DynamicsWork {
    poe: Vec<PoeKernel>,
    terms: Vec<GpTerm>,
    inducing: Vec<Inducing>,
    /// ∂L/∂X^m of the dynamics terms.
    dx: Vec<Mat<f64>>,
    z: Mat<f64>,
    dz: Mat<f64>,
    x_out: Vec<Mat<f64>>,
    /// ∂L/∂X^r_out of each part.
    d_out: Vec<Mat<f64>>,
    /// λ_r of every part.
    lambda: Vec<f64>,
    d_poe: Vec<Vec<f64>>,
    scratch: Vec<f64>,
    /// ν_r, the noise floor of each part (set by the caller before an evaluation).
    floor: Vec<f64>,
    /// ∂L/∂ν_r of the last evaluation.
    d_floor: Vec<f64>,
}

/// Value and largest jitter of one half of an evaluation.
type HalfResult = Result<(f64, f64), CgpdmError>;

impl Evaluator {
    pub(crate) fn new(model: &Cgpdm) -> Result<Self, CgpdmError> {
        let n = model.n_frames();
        let n_out = model.lagged.n_out();
        let n_parts = model.n_parts();
        let width = model.blocks.last().map_or(0, |b| b.end);
        let theta = model.params();
        let dyn_params = &theta[model.layout.dynamics.clone()];
        let refs: Vec<&AnyKernel> = model.dynamics.iter().collect();
        let mut poe = Vec::with_capacity(n_parts);
        for r in 0..n_parts {
            let experts: Vec<&AnyKernel> = (0..n_parts).map(|m| refs[m * n_parts + r]).collect();
            poe.push(PoeKernel::build(
                r,
                &experts,
                &model.blocks,
                &model.couplings,
                dyn_params,
                &model.layout.dyn_offsets,
                0.0,
            )?);
        }
        let term = |n: usize, d: usize, sparsity, place: String| {
            GpTerm::new(n, d, sparsity).map_err(CgpdmError::term(place))
        };
        let obs_terms = model
            .parts
            .iter()
            .enumerate()
            .map(|(m, p)| {
                term(
                    n,
                    p.data_dim(),
                    p.observation_sparsity(),
                    format!("observation term of part {m}"),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let dyn_terms = model
            .parts
            .iter()
            .enumerate()
            .map(|(r, p)| {
                term(
                    n_out,
                    p.latent_dim(),
                    p.dynamics_sparsity(),
                    format!("dynamics term of part {r}"),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let latents = || -> Vec<Mat<f64>> {
            model
                .parts
                .iter()
                .map(|p| Mat::zeros(n, p.latent_dim()))
                .collect()
        };
        let outputs = || -> Vec<Mat<f64>> {
            model
                .parts
                .iter()
                .map(|p| Mat::zeros(n_out, p.latent_dim()))
                .collect()
        };
        Ok(Self {
            couplings: model.couplings.clone(),
            x: latents(),
            dx: latents(),
            observation: ObservationWork {
                kernels: model.parts.iter().map(|p| p.kernel.clone()).collect(),
                terms: obs_terms,
                inducing: model
                    .parts
                    .iter()
                    .map(|p| Inducing::new(p.inducing.as_ref()))
                    .collect(),
                w: model
                    .parts
                    .iter()
                    .map(|p| p.scales.clone().unwrap_or_default())
                    .collect(),
                dl_dw: model
                    .parts
                    .iter()
                    .map(|p| vec![0.0; p.scales.as_ref().map_or(0, Vec::len)])
                    .collect(),
            },
            dynamics: DynamicsWork {
                d_poe: poe.iter().map(|k| vec![0.0; k.n_params()]).collect(),
                poe,
                terms: dyn_terms,
                inducing: model
                    .parts
                    .iter()
                    .map(|p| Inducing::new(p.dynamics_inducing.as_ref()))
                    .collect(),
                dx: latents(),
                z: Mat::zeros(n_out, width),
                dz: Mat::zeros(n_out, width),
                x_out: outputs(),
                d_out: outputs(),
                lambda: (0..n_parts).map(|r| model.dynamics_lambda(r)).collect(),
                scratch: vec![0.0; n_parts],
                floor: vec![0.0; n_parts],
                d_floor: vec![0.0; n_parts],
            },
            hyper: hyperprior_coefficients(model),
            noise: noise_prior_indices(model),
            means: model
                .parts
                .iter()
                .map(|p| vec![0.0; p.latent_dim()])
                .collect(),
            variance: vec![0.0; n_parts],
            jitter: 0.0,
        })
    }

    /// Evaluates L at the full parameter vector `theta`, writing ∂L/∂θ into `grad` (same
    /// length; every entry written, cut couplings get 0).
    pub(crate) fn evaluate(
        &mut self,
        model: &Cgpdm,
        theta: &[f64],
        grad: &mut [f64],
    ) -> Result<f64, CgpdmError> {
        let layout = &model.layout;
        let n = model.n_frames();
        let n_parts = model.n_parts();
        grad.fill(0.0);
        self.jitter = 0.0;
        let mut value = 0.0;

        // Latents and couplings from θ.
        for m in 0..n_parts {
            let src = MatRef::from_column_major_slice(
                &theta[layout.latents(m)],
                n,
                model.parts[m].latent_dim(),
            );
            self.x[m].copy_from(src);
            self.dx[m].fill(0.0);
            for r in 0..n_parts {
                if self.couplings.is_active(m, r) {
                    let v = theta[layout.coupling_index(m, r)];
                    if !v.is_finite() {
                        return Err(CgpdmError::NonFiniteObjective(format!(
                            "ln coupling {m} -> {r} = {v}"
                        )));
                    }
                    self.couplings.set_ln_active(m, r, v);
                }
            }
            if self.couplings.gain_learned() {
                let v = theta[layout.gain_index(m)];
                if !v.is_finite() {
                    return Err(CgpdmError::NonFiniteObjective(format!(
                        "ln dynamics gain of part {m} = {v}"
                    )));
                }
                self.couplings.set_ln_gain(m, v);
            }
        }

        for m in 0..n_parts {
            self.observation.inducing[m].load(
                "observation inducing inputs",
                &theta[layout.observation_inducing(m)],
            )?;
            self.dynamics.inducing[m].load(
                "dynamics inducing inputs",
                &theta[layout.dynamics_inducing(m)],
            )?;
        }

        // The variance v_r of each part's latents (for the noise floor ν_r = ρ v_r and the
        // latent-variance priors).
        let rho = model.priors.noise_floor;
        let needs_v = rho > 0.0 || model.priors.noise_prior > 0.0 || model.priors.scale_prior > 0.0;
        if needs_v {
            for m in 0..n_parts {
                self.variance[m] =
                    crate::init::latent_variance(self.x[m].as_ref(), &mut self.means[m]);
                self.dynamics.floor[m] = rho * self.variance[m];
            }
        }

        // The two halves; the gradient splits where the dynamics parameters begin (latents,
        // observation kernels and scales come first in the layout).
        let (head, tail) = grad.split_at_mut(layout.dynamics.start);
        let (x, couplings) = (&self.x, &self.couplings);
        let (observation, dx) = (&mut self.observation, &mut self.dx);
        let dynamics = &mut self.dynamics;
        let (obs, dyn_) = run_both(
            model.threads.for_frames(n),
            || observation.evaluate(model, theta, x, dx, head),
            || dynamics.evaluate(model, theta, x, couplings, tail),
        );
        for (v, j) in [obs?, dyn_?] {
            value += v;
            self.jitter = self.jitter.max(j);
        }
        for (d, e) in self.dx.iter_mut().zip(&self.dynamics.dx) {
            *d += e;
        }

        // Prior N(0, ε² I) on the initial points of every sequence (with its normalising constant).
        let inv_eps = 1.0 / model.priors.initial_variance;
        let ln_norm = 0.5 * (gplvm::gaussian::LN_2PI + model.priors.initial_variance.ln());
        for m in 0..n_parts {
            value += ln_norm * (model.lagged.initial_rows().len() * self.x[m].ncols()) as f64;
            for &i in model.lagged.initial_rows() {
                for j in 0..self.x[m].ncols() {
                    let v = self.x[m][(i, j)];
                    value += 0.5 * v * v * inv_eps;
                    self.dx[m][(i, j)] += v * inv_eps;
                }
            }
        }

        // Hyperprior Σ c_i θ_i (Wang's p(α) ∝ 1/α; coefficients from `hyperprior_coefficients`).
        for &(i, c) in &self.hyper {
            value += c * theta[i];
            grad[i] += c;
        }

        // Log-normal prior on every active coupling variance, median 1: τ/2 (ln σ²_mr)².
        let tau = model.priors.coupling_prior;
        if tau > 0.0 {
            for m in 0..n_parts {
                for r in 0..n_parts {
                    if self.couplings.is_active(m, r) {
                        let i = layout.coupling_index(m, r);
                        value += 0.5 * tau * theta[i] * theta[i];
                        grad[i] += tau * theta[i];
                    }
                }
            }
        }

        // Terms in the latent variance v_r of each part (see `crate::Priors`): the noise floor
        // ν_r = ρ v_r (its ∂L/∂ν_r came from the dynamics half), the noise prior
        // Σ_{s ∈ S_r} b v_r / s and the scale prior κ q_r N/2 (v_r − 1 − ln v_r).
        let (b, kappa) = (model.priors.noise_prior, model.priors.scale_prior);
        if needs_v {
            for r in 0..n_parts {
                let x = &self.x[r];
                let (rows, q) = (x.nrows(), x.ncols());
                let count = (rows * q) as f64;
                let means = &self.means[r];
                let v = self.variance[r];
                // dv accumulates ∂L/∂v_r, starting with the floor's ∂L/∂ν_r · ρ.
                let mut dv = rho * self.dynamics.d_floor[r];
                for &i in &self.noise[r] {
                    let inv = (-theta[i]).exp();
                    value += b * v * inv;
                    grad[i] -= b * v * inv;
                    dv += b * inv;
                }
                if kappa > 0.0 {
                    if v <= 0.0 {
                        return Err(CgpdmError::NonFiniteObjective(format!(
                            "the latents of part {r} have no variance (scale prior)"
                        )));
                    }
                    let c = 0.5 * kappa * count;
                    value += c * (v - 1.0 - v.ln());
                    dv += c * (1.0 - 1.0 / v);
                }
                // ∂v_r/∂x_ij = 2 (x_ij − x̄_j)/(N q).
                for (j, mean) in means.iter().enumerate() {
                    for i in 0..rows {
                        self.dx[r][(i, j)] += dv * 2.0 * (x[(i, j)] - mean) / count;
                    }
                }
            }
        }

        for m in 0..n_parts {
            pack_matrix(self.dx[m].as_ref(), &mut grad[layout.latents(m)]);
            self.observation.inducing[m].store(&mut grad[layout.observation_inducing(m)]);
            self.dynamics.inducing[m].store(&mut grad[layout.dynamics_inducing(m)]);
        }
        if !value.is_finite() {
            return Err(CgpdmError::NonFiniteObjective(
                "the current parameters".into(),
            ));
        }
        Ok(value)
    }
}

impl ObservationWork {
    /// Σ_m of the observation terms: adds ∂L/∂X^m into `dx[m]`, writes the kernels' and
    /// scales' gradients into `grad` (the full gradient up to the dynamics parameters) and
    /// ∂L/∂Z into the inducing inputs' own buffers. Returns (value, largest jitter).
    fn evaluate(
        &mut self,
        model: &Cgpdm,
        theta: &[f64],
        x: &[Mat<f64>],
        dx: &mut [Mat<f64>],
        grad: &mut [f64],
    ) -> HalfResult {
        let layout = &model.layout;
        let (mut value, mut jitter) = (0.0, 0.0f64);
        for m in 0..model.n_parts() {
            let place = || format!("observation term of part {m}");
            let kernel = &mut self.kernels[m];
            let range = layout.observation(m);
            kernel
                .set_params(&theta[range.clone()])
                .map_err(|source| CgpdmError::Kernel {
                    place: format!("observation kernel of part {m}"),
                    source,
                })?;
            let scales = layout.scales(m);
            let has_w = !scales.is_empty();
            for (w, t) in self.w[m].iter_mut().zip(&theta[scales.clone()]) {
                *w = t.exp();
            }
            self.dl_dw[m].fill(0.0);
            let inducing = &mut self.inducing[m];
            let z = inducing.z.as_ref().map(Mat::as_ref);
            let dz = z.is_some().then(|| inducing.dz.as_mut());
            let eval = self.terms[m]
                .evaluate(
                    kernel,
                    x[m].as_ref(),
                    z,
                    model.parts[m].y.as_ref(),
                    has_w.then_some(self.w[m].as_slice()),
                    1.0,
                    TermGrads {
                        dx: dx[m].as_mut(),
                        dtheta: &mut grad[range],
                        dy: None,
                        dw: has_w.then_some(self.dl_dw[m].as_mut_slice()),
                        dz,
                    },
                )
                .map_err(CgpdmError::term(place()))?;
            value += eval.value;
            jitter = jitter.max(eval.jitter);
            for ((g, d), w) in grad[scales].iter_mut().zip(&self.dl_dw[m]).zip(&self.w[m]) {
                *g += d * w;
            }
        }

        Ok((value, jitter))
    }
}

impl DynamicsWork {
    /// Σ_r of the dynamics terms: writes ∂L/∂X^m into `self.dx[m]`, the experts' and
    /// couplings' gradients into `grad` (the full gradient from the dynamics parameters on)
    /// and ∂L/∂Z into the inducing inputs' own buffers. Returns (value, largest jitter).
    fn evaluate(
        &mut self,
        model: &Cgpdm,
        theta: &[f64],
        x: &[Mat<f64>],
        couplings: &Couplings,
        grad: &mut [f64],
    ) -> HalfResult {
        let layout = &model.layout;
        let n_parts = model.n_parts();
        let (mut value, mut jitter) = (0.0, 0.0f64);
        for d in &mut self.dx {
            d.fill(0.0);
        }
        // One PoE term per part on the joint lagged input.
        for ((xm, block), out) in x.iter().zip(&model.blocks).zip(&mut self.x_out) {
            model.lagged.inputs_into(
                xm.as_ref(),
                self.z.as_mut().subcols_mut(block.start, block.len()),
            );
            model.lagged.outputs_into(xm.as_ref(), out.as_mut());
        }
        self.dz.fill(0.0);
        let dyn_theta = &theta[layout.dynamics.clone()];
        // `grad` starts at the dynamics parameters; the couplings follow them.
        let (d_dyn, tail) = grad.split_at_mut(layout.dynamics.len());
        let d_coupling = &mut tail[..n_parts * n_parts + n_parts];
        for r in 0..n_parts {
            let place = || format!("dynamics term of part {r}");
            let poe = &mut self.poe[r];
            poe.refresh(dyn_theta, &layout.dyn_offsets, couplings, self.floor[r])?;
            let lambda = self.lambda[r];
            let d_full = &mut self.d_poe[r];
            d_full.fill(0.0);
            self.d_out[r].fill(0.0);
            let inducing = &mut self.inducing[r];
            let z = inducing.z.as_ref().map(Mat::as_ref);
            let dz = z.is_some().then(|| inducing.dz.as_mut());
            let eval = self.terms[r]
                .evaluate(
                    poe.full(),
                    self.z.as_ref(),
                    z,
                    self.x_out[r].as_ref(),
                    None,
                    lambda,
                    TermGrads {
                        dx: self.dz.as_mut(),
                        dtheta: d_full,
                        dy: Some(self.d_out[r].as_mut()),
                        dw: None,
                        dz,
                    },
                )
                .map_err(CgpdmError::term(place()))?;
            value += eval.value;
            jitter = jitter.max(eval.jitter);
            // ∂L/∂ν_r (λ_r included); chain-ruled to the latents by the caller.
            let d_floor = poe.split_gradient(
                d_full,
                couplings,
                &layout.dyn_offsets,
                d_dyn,
                d_coupling,
                &mut self.scratch,
            );
            self.d_floor[r] = if self.floor[r] > 0.0 { d_floor } else { 0.0 };
            model
                .lagged
                .scatter_outputs_grad(self.d_out[r].as_ref(), self.dx[r].as_mut());
        }
        for m in 0..n_parts {
            let b = &model.blocks[m];
            model.lagged.scatter_inputs_grad(
                self.dz.as_ref().subcols(b.start, b.len()),
                self.dx[m].as_mut(),
            );
        }

        Ok((value, jitter))
    }
}

/// The coefficients c_i of the hyperprior term Σ c_i θ_i over the full parameter vector, as
/// (index, c_i) pairs.
///
/// With [`crate::Priors::hyperprior`] this is Wang et al.'s p(α) ∝ 1/α, exactly as the `gpdm`
/// crate applies it ([`gplvm::Hyperprior::Wang`]): for every free kernel parameter of every
/// observation kernel and of every active expert k_{m,r}, c = +1 for a variance or factor,
/// −2 for a length-scale (α = ℓ⁻²), −1 for a white-noise variance (α = σ⁻²). The coupling
/// variances σ²_{m,r} are the noise variances of the Gaussian experts of eqn. 7, so they are
/// treated like white-noise variances: c = −1 (α = σ⁻²_{m,r}). With M = 1 this makes the
/// CGPDM objective equal to the GPDM's whose dynamics kernel has a white term σ² = σ²_{1,1}.
/// Cut experts contribute nothing. Without the hyperprior the list is empty.
fn hyperprior_coefficients(model: &Cgpdm) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    if !model.priors.hyperprior {
        return out;
    }
    let wang = gplvm::Hyperprior::Wang;
    let layout = &model.layout;
    let n_parts = model.n_parts();
    for (m, part) in model.parts.iter().enumerate() {
        let c = wang.coefficients(&part.kernel);
        out.extend(layout.observation(m).zip(c).filter(|(_, c)| *c != 0.0));
    }
    for m in 0..n_parts {
        for r in 0..n_parts {
            if !model.couplings.is_active(m, r) {
                continue;
            }
            let c = wang.coefficients(&model.dynamics[m * n_parts + r]);
            out.extend(layout.dynamics_pair(m, r).zip(c).filter(|(_, c)| *c != 0.0));
            out.push((layout.coupling_index(m, r), -1.0));
        }
    }
    out
}

/// Per part r, the full indices of the log variances the noise prior charges (see
/// [`crate::Priors`]): ln σ²_{m,r} of every active expert m and every free white-noise variance
/// of k_{m,r}. Empty lists when the prior is off.
fn noise_prior_indices(model: &Cgpdm) -> Vec<Vec<usize>> {
    let n_parts = model.n_parts();
    let mut out = vec![Vec::new(); n_parts];
    if model.priors.noise_prior == 0.0 {
        return out;
    }
    let layout = &model.layout;
    for (r, list) in out.iter_mut().enumerate() {
        for m in 0..n_parts {
            if !model.couplings.is_active(m, r) {
                continue;
            }
            list.push(layout.coupling_index(m, r));
            let k = &model.dynamics[m * n_parts + r];
            let names = k.param_names();
            let fixed = k.fixed_mask();
            for ((i, name), f) in layout.dynamics_pair(m, r).zip(names).zip(fixed) {
                if !f && name.ends_with("white.variance") {
                    list.push(i);
                }
            }
        }
    }
    out
}

/// The negative log posterior of a model as an [`gp_optim::Objective`] over its free parameters.
///
/// Built by [`Cgpdm::objective_fn`]. The free parameters are the entries
/// [`Cgpdm::free_indices`] picks out of the full vector [`Cgpdm::params`]; the rest are held
/// at the model's values. An evaluation that fails (a matrix that is not positive definite even
/// with the largest jitter, a non-finite value) returns NaN, which the optimisers treat as "not
/// allowed here"; [`CgpdmObjective::last_error`] keeps the reason.
#[derive(Debug)]
pub struct CgpdmObjective<'m> {
    model: &'m Cgpdm,
    evaluator: Evaluator,
    free: Vec<usize>,
    theta: Vec<f64>,
    grad: Vec<f64>,
    last_error: Option<CgpdmError>,
}

impl<'m> CgpdmObjective<'m> {
    pub(crate) fn new(model: &'m Cgpdm, learn: Learn) -> Result<Self, CgpdmError> {
        model.require_data("the objective")?;
        let theta = model.params();
        Ok(Self {
            evaluator: Evaluator::new(model)?,
            free: model.free_indices(learn),
            grad: vec![0.0; theta.len()],
            theta,
            model,
            last_error: None,
        })
    }

    /// Number of free parameters.
    pub fn n_free(&self) -> usize {
        self.free.len()
    }

    /// The indices of the free parameters in the full vector.
    pub fn free_indices(&self) -> &[usize] {
        &self.free
    }

    /// The free parameters at the model's current values (the optimiser's start).
    pub fn initial(&self) -> Vec<f64> {
        let theta = self.model.params();
        self.free.iter().map(|&i| theta[i]).collect()
    }

    /// The full parameter vector with the free entries taken from `x`.
    ///
    /// # Errors
    /// [`CgpdmError::ParamLength`] when `x` does not have [`CgpdmObjective::n_free`] entries.
    pub fn full_params(&self, x: &[f64]) -> Result<Vec<f64>, CgpdmError> {
        if x.len() != self.free.len() {
            return Err(CgpdmError::ParamLength {
                expected: self.free.len(),
                got: x.len(),
            });
        }
        let mut theta = self.theta.clone();
        for (&i, &v) in self.free.iter().zip(x) {
            theta[i] = v;
        }
        Ok(theta)
    }

    /// L and ∂L/∂x at the free parameters `x`.
    ///
    /// # Errors
    /// A wrong length, or any failure of the evaluation (see [`CgpdmError`]).
    pub fn evaluate(&mut self, x: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError> {
        if x.len() != self.free.len() || grad.len() != self.free.len() {
            return Err(CgpdmError::ParamLength {
                expected: self.free.len(),
                got: x.len().min(grad.len()),
            });
        }
        for (&i, &v) in self.free.iter().zip(x) {
            self.theta[i] = v;
        }
        let value = self
            .evaluator
            .evaluate(self.model, &self.theta, &mut self.grad)?;
        for (g, &i) in grad.iter_mut().zip(&self.free) {
            *g = self.grad[i];
        }
        Ok(value)
    }

    /// L and ∂L/∂θ at a full parameter vector (layout of [`crate::layout`]); `grad` gets the
    /// gradient with respect to every entry (0 for cut couplings).
    ///
    /// # Errors
    /// A wrong length, or any failure of the evaluation.
    pub fn evaluate_full(&mut self, theta: &[f64], grad: &mut [f64]) -> Result<f64, CgpdmError> {
        let len = self.theta.len();
        if theta.len() != len || grad.len() != len {
            return Err(CgpdmError::ParamLength {
                expected: len,
                got: theta.len().min(grad.len()),
            });
        }
        self.evaluator.evaluate(self.model, theta, grad)
    }

    /// The largest jitter added to a diagonal in the last evaluation (0 if none).
    pub fn last_jitter(&self) -> f64 {
        self.evaluator.jitter
    }

    /// Why the last evaluation failed, if it did.
    pub fn last_error(&self) -> Option<&CgpdmError> {
        self.last_error.as_ref()
    }
}

impl Objective for CgpdmObjective<'_> {
    fn value_and_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        match self.evaluate(x, grad) {
            Ok(v) => {
                self.last_error = None;
                v
            }
            Err(e) => {
                self.last_error = Some(e);
                grad.fill(0.0);
                f64::NAN
            }
        }
    }
}

impl Cgpdm {
    /// The negative log posterior over the free parameters of a fit of kind `learn`, for
    /// evaluating it or handing it to an optimiser.
    ///
    /// # Errors
    /// A kernel or a term that cannot be built, or a compact model ([`CgpdmError::Compact`]).
    pub fn objective_fn(&self, learn: Learn) -> Result<CgpdmObjective<'_>, CgpdmError> {
        CgpdmObjective::new(self, learn)
    }

    /// The value of the negative log posterior at the model's current parameters (with the
    /// couplings in use).
    ///
    /// # Errors
    /// A factorisation failure.
    pub fn objective(&self) -> Result<f64, CgpdmError> {
        let mut f = self.objective_fn(Learn::All)?;
        let theta = self.params();
        let mut g = vec![0.0; theta.len()];
        f.evaluate_full(&theta, &mut g)
    }
}
