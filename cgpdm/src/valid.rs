//! A [`CgpdmConfig`] checked against the data it is for: [`CgpdmConfig::check`] validates
//! everything once (the parts and their columns, the data, the order and sequences, the
//! kernels, the couplings, the priors) and gives a [`ValidConfig`], from which
//! [`Cgpdm::from_valid`] builds the model without further checks of the settings (linfa's
//! `ParamGuard` pattern).

use faer::{Mat, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gpdm::Sequences;
use gpdm::lagged::LaggedIndex;

use crate::columns::Columns;
use crate::config::{DynamicsKernels, default_observation_kernel, fixed_dynamics_kernel};
use crate::model::{Part, Pieces, check_priors};
use crate::{Cgpdm, CgpdmConfig, CgpdmError, Couplings, PartSpec};

/// Settings checked against a data matrix and its sequences: what [`Cgpdm::from_valid`]
/// builds a model from. Made by [`CgpdmConfig::check`].
#[derive(Debug, Clone)]
pub struct ValidConfig<'y> {
    y: MatRef<'y, f64>,
    config: CgpdmConfig,
    sequences: Sequences,
    lagged: LaggedIndex,
    /// The observation kernel of each part (the default where the spec has none).
    observation: Vec<AnyKernel>,
    /// k_{m,r} at index m·M + r.
    dynamics: Vec<AnyKernel>,
    couplings: Couplings,
}

impl ValidConfig<'_> {
    /// The checked settings.
    pub fn config(&self) -> &CgpdmConfig {
        &self.config
    }

    /// The training sequences.
    pub fn sequences(&self) -> &Sequences {
        &self.sequences
    }
}

fn invalid_part(part: usize, spec: &PartSpec, reason: String) -> CgpdmError {
    CgpdmError::InvalidPart {
        part,
        name: spec.name.clone(),
        reason,
    }
}

impl CgpdmConfig {
    /// Checks these settings against the observations `y` (N frames × any number of
    /// columns) stacked from sequences of the given lengths.
    ///
    /// # Errors
    /// No parts, a part with no columns, a column out of range or shared by two parts, a
    /// latent dimension of 0 or above D_m, non-finite data, an order other than 1 or 2,
    /// sequence lengths that do not add up to N or a sequence shorter than order + 1, a
    /// kernel that is invalid or does not accept its inputs, a per-pair kernel matrix that is
    /// not M×M, an invalid initial coupling, a non-positive prior variance.
    pub fn check<'y>(
        self,
        y: MatRef<'y, f64>,
        sequence_lengths: &[usize],
    ) -> Result<ValidConfig<'y>, CgpdmError> {
        let n_parts = self.parts.len();
        if n_parts == 0 {
            return Err(CgpdmError::NoParts);
        }
        if !(1..=2).contains(&self.order) {
            return Err(CgpdmError::InvalidOrder(self.order));
        }
        let sequences = Sequences::new(sequence_lengths.to_vec(), y.nrows(), self.order)?;
        let lagged = LaggedIndex::new(&sequences, self.order)?;
        check_priors(&self.priors)?;
        let mut owner = vec![usize::MAX; y.ncols()];
        let mut observation = Vec::with_capacity(n_parts);
        for (p, spec) in self.parts.iter().enumerate() {
            check_columns(p, spec, y, &mut owner)?;
            check_finite(spec, y)?;
            observation.push(check_observation_kernel(p, spec)?);
        }
        let dynamics = expand_dynamics_kernels(&self.dynamics_kernels, n_parts)?;
        let couplings = Couplings::uniform(n_parts, self.initial_coupling)?
            .with_gain_learned(self.dynamics_gain);
        Ok(ValidConfig {
            y,
            config: self,
            sequences,
            lagged,
            observation,
            dynamics,
            couplings,
        })
    }
}

/// Part `p`'s columns exist, are its own (`owner` marks the columns of earlier parts) and
/// are at least its latent dimension in number.
fn check_columns(
    p: usize,
    spec: &PartSpec,
    y: MatRef<'_, f64>,
    owner: &mut [usize],
) -> Result<(), CgpdmError> {
    if spec.columns.is_empty() {
        return Err(invalid_part(p, spec, "no data columns".into()));
    }
    for &c in &spec.columns {
        if c >= y.ncols() {
            return Err(invalid_part(
                p,
                spec,
                format!(
                    "column {c} out of range: the data has {} columns",
                    y.ncols()
                ),
            ));
        }
        if owner[c] != usize::MAX {
            return Err(CgpdmError::OverlappingParts {
                column: c,
                first: owner[c],
                second: p,
            });
        }
        owner[c] = p;
    }
    let d = spec.columns.len();
    if spec.latent_dim == 0 || spec.latent_dim > d {
        return Err(invalid_part(
            p,
            spec,
            format!(
                "latent dimension {} must be between 1 and the part's {d} columns",
                spec.latent_dim
            ),
        ));
    }
    Ok(())
}

/// Every value of the part's columns is finite (the first one that is not, column by column).
fn check_finite(spec: &PartSpec, y: MatRef<'_, f64>) -> Result<(), CgpdmError> {
    for &c in &spec.columns {
        for i in 0..y.nrows() {
            let value = y[(i, c)];
            if !value.is_finite() {
                return Err(CgpdmError::NonFiniteData {
                    row: i,
                    column: c,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// The part's observation kernel (the default where it has none), valid and reading at most
/// the part's latent dimension.
fn check_observation_kernel(p: usize, spec: &PartSpec) -> Result<AnyKernel, CgpdmError> {
    let kernel = spec
        .observation_kernel
        .clone()
        .unwrap_or_else(default_observation_kernel);
    kernel.validate().map_err(|source| CgpdmError::Kernel {
        place: format!("observation kernel of part {p}"),
        source,
    })?;
    if let Some(w) = kernel.input_dim() {
        if w > spec.latent_dim {
            return Err(invalid_part(
                p,
                spec,
                format!(
                    "observation kernel reads {w} columns, latent dimension is {}",
                    spec.latent_dim
                ),
            ));
        }
    }
    Ok(kernel)
}

/// The M² dynamics kernels k_{m,r} (at index m·M + r) the setting gives.
fn expand_dynamics_kernels(
    kernels: &DynamicsKernels,
    n_parts: usize,
) -> Result<Vec<AnyKernel>, CgpdmError> {
    Ok(match kernels {
        DynamicsKernels::Default => vec![fixed_dynamics_kernel(); n_parts * n_parts],
        DynamicsKernels::Same(k) => vec![k.clone(); n_parts * n_parts],
        DynamicsKernels::PerPair(rows) => {
            if rows.len() != n_parts || rows.iter().any(|r| r.len() != n_parts) {
                return Err(CgpdmError::setting(
                    "dynamics_kernels",
                    format!("per-pair dynamics kernels must form a {n_parts}x{n_parts} matrix"),
                ));
            }
            rows.iter().flatten().cloned().collect()
        }
    })
}

/// Centred data Y^m of a part's columns and their means.
fn centred_columns(y: MatRef<'_, f64>, columns: &[usize]) -> (Mat<f64>, Vec<f64>) {
    let n = y.nrows();
    let mean: Vec<f64> = columns
        .iter()
        .map(|&c| (0..n).map(|i| y[(i, c)]).sum::<f64>() / n as f64)
        .collect();
    let data = Mat::from_fn(n, columns.len(), |i, j| y[(i, columns[j])] - mean[j]);
    (data, mean)
}

impl Cgpdm {
    /// Builds a model from checked settings: each part's data centred, its latents
    /// initialised by PCA of the centred data, every coupling variance the configured initial
    /// one. Nothing is learned yet.
    ///
    /// # Errors
    /// A dynamics kernel that does not accept its part's lagged latents, an invalid dynamics
    /// weight, or a factorisation failure of the predictor.
    pub fn from_valid(valid: ValidConfig<'_>) -> Result<Self, CgpdmError> {
        let ValidConfig {
            y,
            config,
            sequences,
            lagged,
            observation,
            dynamics,
            couplings,
        } = valid;
        let mut parts: Vec<Part> = config
            .parts
            .iter()
            .zip(observation)
            .map(|(spec, kernel)| {
                let (data, mean) = centred_columns(y, &spec.columns);
                Part {
                    name: spec.name.clone(),
                    columns: spec.columns.clone(),
                    mean,
                    latents: crate::init::pca_latents(data.as_ref(), spec.latent_dim),
                    y: data,
                    kernel,
                    scales: spec.scales.then(|| vec![1.0; spec.columns.len()]),
                    inducing: None,
                    dynamics_inducing: None,
                }
            })
            .collect();
        crate::inducing::initialise(&mut parts, &lagged, config.sparsity.resolve(y.nrows()))?;
        let mut model = Self::assemble(Pieces {
            parts,
            dynamics,
            learned: couplings.clone(),
            couplings,
            sequences,
            lagged,
            order: config.order,
            priors: config.priors,
            dynamics_weight: config.dynamics_weight,
        })?;
        model.columns = Columns::of_matrix(y);
        Ok(model)
    }
}
