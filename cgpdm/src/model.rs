//! The [`Cgpdm`] model: data, latents, kernels and couplings, built and validated from a
//! [`CgpdmConfig`].

use std::ops::Range;

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gpdm::Sequences;
use gpdm::lagged::LaggedIndex;
use gplvm::Threads;
use gplvm::params::{pack_matrix, unpack_matrix};

use crate::columns::Columns;
use crate::layout::{Layout, Learn};
use crate::predict::Predictor;
use crate::{CgpdmConfig, CgpdmError, Couplings, DynamicsWeight, Priors};

/// One part m of a CGPDM: its observations Y^m, latents X^m and observation kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub(crate) name: String,
    pub(crate) columns: Vec<usize>,
    /// Column means of the part's data (removed before learning, added back on generation).
    pub(crate) mean: Vec<f64>,
    /// Centred data Y^m (N×D_m).
    pub(crate) y: Mat<f64>,
    /// Latents X^m (N×q_m).
    pub(crate) latents: Mat<f64>,
    pub(crate) kernel: AnyKernel,
    /// Scales w_d of Wang's W (natural units), if learned.
    pub(crate) scales: Option<Vec<f64>>,
    /// Inducing inputs of a sparse observation term (M_Y × q_m).
    pub(crate) inducing: Option<Mat<f64>>,
    /// Inducing inputs of a sparse dynamics term K_r of this part (M_X × Σ_m p·q_m, the joint
    /// lagged space of all parts).
    pub(crate) dynamics_inducing: Option<Mat<f64>>,
}

impl Part {
    /// The part's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The data columns the part observes.
    pub fn columns(&self) -> &[usize] {
        &self.columns
    }

    /// Column means of the part's data.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Centred observations Y^m (N×D_m).
    pub fn data(&self) -> MatRef<'_, f64> {
        self.y.as_ref()
    }

    /// Latents X^m (N×q_m).
    pub fn latents(&self) -> MatRef<'_, f64> {
        self.latents.as_ref()
    }

    /// Latent dimension q_m.
    pub fn latent_dim(&self) -> usize {
        self.latents.ncols()
    }

    /// Data dimension D_m.
    pub fn data_dim(&self) -> usize {
        self.y.ncols()
    }

    /// The observation kernel k_Y^m.
    pub fn observation_kernel(&self) -> &AnyKernel {
        &self.kernel
    }

    /// The scales w_d of W^m, if the part learns them.
    pub fn scales(&self) -> Option<&[f64]> {
        self.scales.as_deref()
    }

    /// The inducing inputs of the part's observation term (M_Y × q_m), if it is sparse.
    pub fn observation_inducing(&self) -> Option<MatRef<'_, f64>> {
        self.inducing.as_ref().map(Mat::as_ref)
    }

    /// The inducing inputs of the part's dynamics term K_r (M_X × Σ_m p·q_m, in the joint
    /// lagged space of [`Cgpdm::lagged_inputs`]), if it is sparse.
    pub fn dynamics_inducing(&self) -> Option<MatRef<'_, f64>> {
        self.dynamics_inducing.as_ref().map(Mat::as_ref)
    }

    /// Dense, or sparse with M_Y inducing inputs: the part's observation term.
    pub fn observation_sparsity(&self) -> crate::Sparsity {
        crate::inducing::sparsity_of(self.inducing.as_ref())
    }

    /// Dense, or sparse with M_X inducing inputs: the part's dynamics term.
    pub fn dynamics_sparsity(&self) -> crate::Sparsity {
        crate::inducing::sparsity_of(self.dynamics_inducing.as_ref())
    }
}

/// A coupled Gaussian process dynamical model (Velychko et al. 2014, section 4).
///
/// M parts share the frames of one or several sequences. Part m has observations Y^m, latents
/// X^m and an observation GP (eqns. 1-2). The latent dynamics of part r is a GP whose kernel is
/// the product-of-experts kernel of eqn. 9 over the lagged latents of *all* parts, with one
/// expert kernel k_{m,r} and one coupling variance σ²_{m,r} per ordered pair. The negative log
/// posterior (see [`crate::CgpdmObjective`]) is
///
/// ```text
/// L = Σ_r L_Y^r + Σ_r λ_r [ q_r/2 ln|K_r| + ½ tr(K_r⁻¹ X^r_out X^r_outᵀ) ] + priors,
/// K_r = σ_r² I + σ_r⁴ Σ_m K_{m,r}/σ⁴_{m,r}                               (8)
/// ```
///
/// with λ_r = 1 (the paper's model, the default) or λ_r = D_r/q_r (balanced, see
/// [`crate::DynamicsWeight`]).
///
/// After [`Cgpdm::fit`], the couplings can be changed without re-training
/// ([`Cgpdm::set_coupling`], [`Cgpdm::apply_preset`]) and the model generates at once
/// ([`Cgpdm::rollout_mean`], [`Cgpdm::rollout_stochastic`]).
#[derive(Debug, Clone)]
pub struct Cgpdm {
    pub(crate) parts: Vec<Part>,
    /// k_{m,r} at index m·M + r.
    pub(crate) dynamics: Vec<AnyKernel>,
    /// The couplings in use (possibly modulated).
    pub(crate) couplings: Couplings,
    /// The couplings as learned (what the presets start from).
    pub(crate) learned: Couplings,
    pub(crate) sequences: Sequences,
    pub(crate) lagged: LaggedIndex,
    pub(crate) order: usize,
    pub(crate) priors: Priors,
    pub(crate) dynamics_weight: DynamicsWeight,
    pub(crate) layout: Layout,
    /// Column blocks of the joint lagged input Z (part m: p·q_m columns).
    pub(crate) blocks: Vec<Range<usize>>,
    pub(crate) predictor: Predictor,
    /// Threads an objective evaluation may use (a runtime choice, not saved).
    pub(crate) threads: Threads,
    /// Every column of the training matrix, used by a part or not.
    pub(crate) columns: Columns,
    /// What a compact model keeps instead of its training data (see [`crate::compact`]).
    pub(crate) compact: Option<crate::compact::Compact>,
}

/// What a model is put together from ([`Cgpdm::assemble`]): built from a
/// [`crate::ValidConfig`] or read from a saved model.
pub(crate) struct Pieces {
    pub(crate) parts: Vec<Part>,
    /// k_{m,r} at index m·M + r.
    pub(crate) dynamics: Vec<AnyKernel>,
    pub(crate) couplings: Couplings,
    pub(crate) learned: Couplings,
    pub(crate) sequences: Sequences,
    pub(crate) lagged: LaggedIndex,
    pub(crate) order: usize,
    pub(crate) priors: Priors,
    pub(crate) dynamics_weight: DynamicsWeight,
}

impl Cgpdm {
    /// Builds a model for the observations `y` (N frames × any number of columns; each part
    /// takes its columns), one sequence of N frames, with the settings `config`: nothing is
    /// learned yet (see [`Cgpdm::with_sequences`], which this is with the lengths `[N]`).
    ///
    /// # Errors
    /// As [`Cgpdm::with_sequences`].
    pub fn new(y: MatRef<'_, f64>, config: CgpdmConfig) -> Result<Self, CgpdmError> {
        Self::with_sequences(y, &[y.nrows()], config)
    }

    /// Builds a model for the observations `y` (N frames × any number of columns; each part
    /// takes its columns) stacked from sequences of the given lengths, with the settings
    /// `config`. Nothing is learned yet: each part's latents are initialised by PCA of its
    /// centred data, every coupling variance is `config.initial_coupling`.
    ///
    /// # Errors
    /// No parts, a part with no columns, a column out of range or shared by two parts, a
    /// latent dimension of 0 or above D_m, non-finite data, an order other than 1 or 2,
    /// sequence lengths that do not add up to N or a sequence shorter than order + 1, a kernel
    /// that is invalid or does not accept its inputs, a non-positive prior variance.
    pub fn with_sequences(
        y: MatRef<'_, f64>,
        sequence_lengths: &[usize],
        config: CgpdmConfig,
    ) -> Result<Self, CgpdmError> {
        Self::from_valid(config.check(y, sequence_lengths)?)
    }

    /// Puts a model together from checked pieces and builds its predictor from the training
    /// data.
    pub(crate) fn assemble(pieces: Pieces) -> Result<Self, CgpdmError> {
        let mut model = Self::assemble_checked(pieces)?;
        model.predictor = Predictor::build(&model)?;
        Ok(model)
    }

    /// Puts a model together from checked pieces, without a predictor (a compact model builds
    /// its own, see [`crate::compact`]).
    pub(crate) fn assemble_checked(pieces: Pieces) -> Result<Self, CgpdmError> {
        let Pieces {
            parts,
            dynamics,
            couplings,
            learned,
            sequences,
            lagged,
            order,
            priors,
            dynamics_weight,
        } = pieces;
        check_dynamics_weight(dynamics_weight)?;
        let n_parts = parts.len();
        let parts_columns: Vec<(&[usize], &[f64])> = parts
            .iter()
            .map(|p| (p.columns.as_slice(), p.mean.as_slice()))
            .collect();
        let parts_columns = Columns::of_parts(&parts_columns);
        let mut blocks = Vec::with_capacity(n_parts);
        let mut at = 0;
        for part in &parts {
            let w = order * part.latent_dim();
            blocks.push(at..at + w);
            at += w;
        }
        for m in 0..n_parts {
            for r in 0..n_parts {
                let k = &dynamics[m * n_parts + r];
                let place = || format!("dynamics kernel {m} -> {r}");
                k.validate().map_err(|source| CgpdmError::Kernel {
                    place: place(),
                    source,
                })?;
                if let Some(w) = k.input_dim() {
                    if w > blocks[m].len() {
                        return Err(CgpdmError::Kernel {
                            place: place(),
                            source: gp_kernels::KernelError::InputDim {
                                kernel: k.name(),
                                expected: w,
                                got: blocks[m].len(),
                            },
                        });
                    }
                }
            }
        }
        let layout = layout_of(&parts, &dynamics, at)?;
        let model = Self {
            parts,
            dynamics,
            couplings,
            learned,
            sequences,
            lagged,
            order,
            priors,
            dynamics_weight,
            layout,
            blocks,
            predictor: Predictor::default(),
            threads: Threads::Available,
            columns: parts_columns,
            compact: None,
        };
        Ok(model)
    }

    /// Number of parts M.
    pub fn n_parts(&self) -> usize {
        self.parts.len()
    }

    /// Number of frames N.
    pub fn n_frames(&self) -> usize {
        self.sequences.n_total()
    }

    /// The parts.
    pub fn parts(&self) -> &[Part] {
        &self.parts
    }

    /// Part m.
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] for m ≥ M.
    pub fn part(&self, m: usize) -> Result<&Part, CgpdmError> {
        self.parts.get(m).ok_or(CgpdmError::PartIndex {
            index: m,
            n_parts: self.n_parts(),
        })
    }

    /// The training sequences.
    pub fn sequences(&self) -> &Sequences {
        &self.sequences
    }

    /// The dynamics order p.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The priors.
    pub fn priors(&self) -> &Priors {
        &self.priors
    }

    /// The dynamics weight setting.
    pub fn dynamics_weight(&self) -> DynamicsWeight {
        self.dynamics_weight
    }

    /// Sets the dynamics weight for later objectives and fits (for example the stages of an
    /// annealed fit); nothing else changes.
    ///
    /// # Errors
    /// A custom weight that is not positive and finite.
    pub fn set_dynamics_weight(&mut self, weight: DynamicsWeight) -> Result<(), CgpdmError> {
        check_dynamics_weight(weight)?;
        self.dynamics_weight = weight;
        Ok(())
    }

    /// λ_r, the weight of part `r`'s dynamics term (1, or D_r/q_r when balanced); 1 for a part
    /// index out of range.
    pub fn dynamics_lambda(&self, r: usize) -> f64 {
        self.parts.get(r).map_or(1.0, |p| {
            self.dynamics_weight.value(p.data_dim(), p.latent_dim())
        })
    }

    /// The dynamics kernel k_{m,r} (expert m's kernel for part r).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] on an index ≥ M.
    pub fn dynamics_kernel(&self, m: usize, r: usize) -> Result<&AnyKernel, CgpdmError> {
        let n = self.n_parts();
        for index in [m, r] {
            if index >= n {
                return Err(CgpdmError::PartIndex { index, n_parts: n });
            }
        }
        Ok(&self.dynamics[m * n + r])
    }

    /// The couplings in use (after any modulation).
    pub fn couplings(&self) -> &Couplings {
        &self.couplings
    }

    /// The couplings as learned by the last fit (the presets start from these).
    pub fn learned_couplings(&self) -> &Couplings {
        &self.learned
    }

    /// The relative coupling matrix σ²_{r,r}/σ²_{m,r} of the couplings in use (row m drives
    /// column r; Fig. 3), see [`Couplings::relative`].
    pub fn relative_coupling_matrix(&self) -> Vec<Vec<f64>> {
        self.couplings.relative_matrix()
    }

    /// The flat parameter layout (see [`crate::layout`]).
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The threads an objective evaluation may use: with two or more, the observation terms
    /// and the dynamics terms are evaluated side by side (same results bit for bit; models
    /// with fewer than [`gplvm::PARALLEL_MIN_FRAMES`] frames stay on one thread). Not
    /// saved with the model; [`Threads::Available`] after building or loading.
    pub fn threads(&self) -> Threads {
        self.threads
    }

    /// Sets the threads for later objectives and fits.
    pub fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
    }

    /// Every parameter, fixed ones included, in the layout of [`crate::layout`] (cut couplings
    /// hold 0); a fit learns those of [`Cgpdm::free_indices`].
    pub fn params(&self) -> Vec<f64> {
        let mut theta = vec![0.0; self.layout.len()];
        let n_parts = self.n_parts();
        for (m, part) in self.parts.iter().enumerate() {
            pack_matrix(part.latents.as_ref(), &mut theta[self.layout.latents(m)]);
            part.kernel
                .params_into(&mut theta[self.layout.observation(m)]);
            if let Some(w) = &part.scales {
                for (t, w) in theta[self.layout.scales(m)].iter_mut().zip(w) {
                    *t = w.ln();
                }
            }
            if let Some(z) = &part.inducing {
                pack_matrix(z.as_ref(), &mut theta[self.layout.observation_inducing(m)]);
            }
            if let Some(z) = &part.dynamics_inducing {
                pack_matrix(z.as_ref(), &mut theta[self.layout.dynamics_inducing(m)]);
            }
        }
        for m in 0..n_parts {
            for r in 0..n_parts {
                self.dynamics[m * n_parts + r]
                    .params_into(&mut theta[self.layout.dynamics_pair(m, r)]);
                theta[self.layout.coupling_index(m, r)] =
                    self.couplings.ln_variance(m, r).unwrap_or(0.0);
            }
            theta[self.layout.gain_index(m)] = self.couplings.ln_gain(m);
        }
        theta
    }

    /// Sets every parameter from a full vector (layout of [`crate::layout`]); the couplings in
    /// use take the new values (cut experts stay cut; the learned couplings are not touched),
    /// and the predictor is rebuilt.
    ///
    /// # Errors
    /// [`CgpdmError::ParamLength`], [`CgpdmError::NonFiniteParam`], a factorisation failure, or a compact
    /// model ([`CgpdmError::Compact`]).
    pub fn set_params(&mut self, theta: &[f64]) -> Result<(), CgpdmError> {
        self.require_data("setting the parameters")?;
        if theta.len() != self.layout.len() {
            return Err(CgpdmError::ParamLength {
                expected: self.layout.len(),
                got: theta.len(),
            });
        }
        if let Some(i) = theta.iter().position(|v| !v.is_finite()) {
            return Err(CgpdmError::NonFiniteParam {
                index: i,
                value: theta[i],
            });
        }
        let n_parts = self.n_parts();
        for m in 0..n_parts {
            let part = &mut self.parts[m];
            unpack_matrix(&theta[self.layout.latents(m)], part.latents.as_mut());
            part.kernel
                .set_params(&theta[self.layout.observation(m)])
                .map_err(|source| CgpdmError::Kernel {
                    place: format!("observation kernel of part {m}"),
                    source,
                })?;
            if let Some(w) = &mut part.scales {
                for (w, t) in w.iter_mut().zip(&theta[self.layout.scales(m)]) {
                    *w = t.exp();
                }
            }
            if let Some(z) = &mut part.inducing {
                unpack_matrix(&theta[self.layout.observation_inducing(m)], z.as_mut());
            }
            if let Some(z) = &mut part.dynamics_inducing {
                unpack_matrix(&theta[self.layout.dynamics_inducing(m)], z.as_mut());
            }
        }
        for m in 0..n_parts {
            for r in 0..n_parts {
                let range = self.layout.dynamics_pair(m, r);
                self.dynamics[m * n_parts + r]
                    .set_params(&theta[range])
                    .map_err(|source| CgpdmError::Kernel {
                        place: format!("dynamics kernel {m} -> {r}"),
                        source,
                    })?;
                if self.couplings.is_active(m, r) {
                    let v = theta[self.layout.coupling_index(m, r)];
                    self.couplings.set_ln_active(m, r, v);
                }
            }
            if self.couplings.gain_learned() {
                self.couplings
                    .set_ln_gain(m, theta[self.layout.gain_index(m)]);
            }
        }
        // The gains scale the experts, they are not a coupling setting: the learned couplings
        // (what the presets modulate and `AsLearned` restores) carry the model's gains.
        self.learned.copy_gains_from(&self.couplings);
        self.predictor = Predictor::build(self)?;
        Ok(())
    }

    /// The indices of the free parameters (in the full vector) for a fit of kind `learn`:
    /// latents, scales, every parameter a kernel does not mark fixed and the inducing inputs of
    /// sparse terms, as `learn` selects (in the order of the full vector); parameters of cut
    /// experts are never free.
    pub fn free_indices(&self, learn: Learn) -> Vec<usize> {
        let n_parts = self.n_parts();
        let latents = learn.learns_latents();
        let parts = matches!(learn, Learn::All | Learn::FixedCouplings);
        let couplings = !matches!(learn, Learn::FixedCouplings);
        let mut free = Vec::new();
        if latents {
            for m in 0..n_parts {
                free.extend(self.layout.latents(m));
            }
        }
        if parts {
            for (m, part) in self.parts.iter().enumerate() {
                let mask = part.kernel.fixed_mask();
                free.extend(
                    self.layout
                        .observation(m)
                        .zip(mask)
                        .filter(|(_, f)| !f)
                        .map(|(i, _)| i),
                );
            }
            for m in 0..n_parts {
                free.extend(self.layout.scales(m));
            }
            for m in 0..n_parts {
                for r in 0..n_parts {
                    if !self.couplings.is_active(m, r) {
                        continue;
                    }
                    let mask = self.dynamics[m * n_parts + r].fixed_mask();
                    free.extend(
                        self.layout
                            .dynamics_pair(m, r)
                            .zip(mask)
                            .filter(|(_, f)| !f)
                            .map(|(i, _)| i),
                    );
                }
            }
        }
        if couplings {
            for m in 0..n_parts {
                for r in 0..n_parts {
                    if self.couplings.is_active(m, r) {
                        free.push(self.layout.coupling_index(m, r));
                    }
                }
            }
            if self.couplings.gain_learned() {
                free.extend((0..n_parts).map(|r| self.layout.gain_index(r)));
            }
        }
        if parts {
            for m in 0..n_parts {
                free.extend(self.layout.observation_inducing(m));
            }
            for m in 0..n_parts {
                free.extend(self.layout.dynamics_inducing(m));
            }
        }
        free
    }
}

/// The parameter layout of a model with these parts, dynamics kernels and joint lagged width
/// (the inducing inputs checked on the way).
pub(crate) fn layout_of(
    parts: &[Part],
    dynamics: &[AnyKernel],
    width: usize,
) -> Result<Layout, CgpdmError> {
    // The latents' rows: N, or none for a compact model.
    let n = parts.first().map_or(0, |p| p.latents.nrows());
    let inducing_sizes = crate::inducing::check(parts, width)?;
    Ok(Layout::new(
        n,
        &parts.iter().map(Part::latent_dim).collect::<Vec<_>>(),
        &parts
            .iter()
            .map(|p| p.kernel.n_params())
            .collect::<Vec<_>>(),
        &parts
            .iter()
            .map(|p| p.scales.as_ref().map_or(0, Vec::len))
            .collect::<Vec<_>>(),
        &dynamics.iter().map(Kernel::n_params).collect::<Vec<_>>(),
        (&inducing_sizes.0, &inducing_sizes.1),
    ))
}

fn check_dynamics_weight(w: DynamicsWeight) -> Result<(), CgpdmError> {
    if let DynamicsWeight::Custom(l) = w {
        if !(l.is_finite() && l > 0.0) {
            return Err(CgpdmError::setting(
                "dynamics_weight",
                format!("the dynamics weight must be positive and finite, got {l}"),
            ));
        }
    }
    Ok(())
}

pub(crate) fn check_priors(p: &Priors) -> Result<(), CgpdmError> {
    if !(p.initial_variance > 0.0 && p.initial_variance.is_finite()) {
        return Err(CgpdmError::setting(
            "priors.initial_variance",
            format!(
                "initial-state prior variance must be positive and finite, got {}",
                p.initial_variance
            ),
        ));
    }
    for (name, v) in [
        ("noise prior", p.noise_prior),
        ("noise floor", p.noise_floor),
        ("scale prior", p.scale_prior),
        ("coupling prior", p.coupling_prior),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(CgpdmError::setting(
                "priors",
                format!("the {name} must be a finite number ≥ 0, got {v}"),
            ));
        }
    }
    Ok(())
}
