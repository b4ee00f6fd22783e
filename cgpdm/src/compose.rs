//! A CGPDM put together from [`Primitive`]s: parts learned in one model or in several.
//!
//! **On their own frames** ([`Cgpdm::compose`]): primitives of one model (the same
//! [`crate::primitive::PrimitiveSource::fingerprint`]) give back a model of those parts on that
//! model's frames, each part with its own expert and every cross expert cut. Composing every
//! part of a `separate` fit gives that model again (the same objective); re-attaching a joint
//! model's cross experts and couplings ([`Cgpdm::with_expert`]) gives the joint model.
//!
//! **On a joint recording** ([`Cgpdm::compose_on`]): primitives of different models have no
//! frames in common, and the cross experts k_{m,r} (m ≠ r) need frames where the parts move
//! together. The composed model's frames are those of a recording of the combination (the
//! *clip*, which may be short): each primitive reads its columns of the clip by name, its
//! latents for the clip's frames are inferred through its own observation GP
//! ([`crate::infer`]), and it keeps its observation kernel, scales, inducing inputs and own
//! expert. The cross expert k_{m,r} starts as part m's own expert (same input space, as
//! learned) at σ²_{m,r} = σ²_{r,r}/[`crate::COUPLINGS_ONLY_START`]. The couplings and gains
//! belong to the composition, not to a primitive (expert r's weight σ_r²/σ²_{r,r} changes as
//! soon as another expert joins it), so a fit with [`crate::Learn::LatentsAndCouplings`] (the
//! default of `cgpdm compose`) learns every coupling σ²_{m,r} and gain a_r together with the
//! clip's latents, or one with [`crate::Learn::CouplingsOnly`] the couplings and gains alone
//! with the latents as inferred; the primitives' kernels, scales and inducing inputs never
//! move. Learning the cross couplings alone, with each part's own coupling and gain held,
//! was tried first: a cross expert then can only take weight from the own expert the
//! separate fit tuned, and the fit drove every cross coupling to about 0.002 (CMU 07_01 arms
//! on CMU 35_01 legs, held-out DTW-MSE 0.53 against 0.20 with the couplings and gains free;
//! `cargo xtask paper modular`).
//!
//! What a composition on a clip can and cannot do: its Gaussian processes are conditioned on
//! the clip's frames, so it generates, modulates and is driven like any model, but the
//! poses and latent transitions it reproduces are those the clip shows, read through the
//! primitives' latent spaces, kernels and noise levels; the primitives' own training frames do
//! not enter it. A short clip therefore gives a model of that clip's repertoire whose parts
//! have the primitives' dynamics settings. Primitives of different models cannot be composed
//! without a clip: the cross experts would have no data, and there are no frames on which
//! both parts' latents are known ([`Cgpdm::compose`] refuses them, naming the primitives).
//!
//! A term that is sparse in the primitive stays sparse on the clip: the observation term with
//! the primitive's own inducing inputs (they live in its latent space); the dynamics term K_r,
//! whose inducing inputs live in the joint lagged space of the composition, with as many
//! inputs as the primitive had, started by k-means of the clip's joint lagged latents, or
//! dense when the clip has no more lagged frames than that.
//!
//! The upper part of one model and the lower part of another, composed on a clip of both and
//! their cross couplings learned:
//!
//! ```
//! use cgpdm::{faer::Mat, Cgpdm, CgpdmConfig, Clip, FitOptions, Learn, PartSpec};
//!
//! let walk = |f: f64, n: usize| Mat::from_fn(n, 4, |t, c| (f * t as f64 + c as f64).sin());
//! let parts = || vec![PartSpec::new("upper", vec![0, 1], 1), PartSpec::new("lower", vec![2, 3], 1)];
//! let mut a = Cgpdm::new(walk(0.30, 50).as_ref(), CgpdmConfig::new(parts()))?;
//! let mut b = Cgpdm::new(walk(0.35, 50).as_ref(), CgpdmConfig::new(parts()))?;
//! a.fit(&FitOptions::scg(20))?;
//! b.fit(&FitOptions::scg(20))?;
//! let primitives = [a.primitive(0)?, b.primitive(1)?];
//!
//! let clip = walk(0.32, 30);
//! let names: Vec<String> = (0..4).map(|c| format!("column{c}")).collect();
//! let clip = Clip { frames: clip.as_ref(), sequence_lengths: &[30], names: &names };
//! let inference = gp_optim::Optimizer::Scg(gp_optim::ScgOptions::default());
//! let mut composed = Cgpdm::compose_on(&primitives, clip, &inference)?;
//! composed.fit(&FitOptions::scg(50).with_learn(Learn::LatentsAndCouplings))?;
//! let motion = composed.rollout_mean(&composed.training_start(), 100)?;
//! assert_eq!(motion.observations[0].nrows(), 100);
//! # Ok::<(), cgpdm::CgpdmError>(())
//! ```

use std::collections::HashMap;

use faer::{Mat, MatRef};
use gp_kernels::AnyKernel;
use gp_optim::Optimizer;
use gpdm::Sequences;
use gpdm::lagged::LaggedIndex;
use gplvm::inducing::{KMEANS_ITERATIONS, kmeans};

use crate::primitive::{Primitive, SavedPrimitive, column_blocks};
use crate::save::{FORMAT, FORMAT_VERSION, SavedCgpdm, SavedColumns, SavedMatrix, SavedPart};
use crate::{COUPLINGS_ONLY_START, Cgpdm, CgpdmError};

/// The frames a composition's couplings are learned on ([`Cgpdm::compose_on`]).
#[derive(Debug, Clone, Copy)]
pub struct Clip<'a> {
    /// Frames × columns, raw (uncentred).
    pub frames: MatRef<'a, f64>,
    /// Sequence lengths (adding up to the number of frames).
    pub sequence_lengths: &'a [usize],
    /// The name of each column (the primitives find theirs by name).
    pub names: &'a [String],
}

fn invalid(primitive: &str, field: &'static str, reason: String) -> CgpdmError {
    CgpdmError::InvalidComposition {
        primitive: primitive.to_string(),
        field,
        reason,
    }
}

/// Checks that the primitives agree on the settings a model has once: order, priors, dynamics
/// weight, and whether the gains are learned.
fn check_agree(primitives: &[Primitive]) -> Result<&SavedPrimitive, CgpdmError> {
    let first = primitives.first().ok_or(CgpdmError::NoParts)?.to_saved();
    for p in &primitives[1..] {
        let s = p.to_saved();
        let differ = |field: &'static str, a: String, b: String| {
            invalid(
                p.name(),
                field,
                format!("{b}, but primitive `{}` has {a}", first.part.name),
            )
        };
        if s.order != first.order {
            return Err(differ(
                "order",
                first.order.to_string(),
                s.order.to_string(),
            ));
        }
        if s.priors != first.priors {
            return Err(differ(
                "priors",
                format!("{:?}", first.priors),
                format!("{:?}", s.priors),
            ));
        }
        if s.dynamics_weight != first.dynamics_weight {
            return Err(differ(
                "dynamics_weight",
                format!("{:?}", first.dynamics_weight),
                format!("{:?}", s.dynamics_weight),
            ));
        }
        if s.ln_gain.is_some() != first.ln_gain.is_some() {
            let g = |x: Option<f64>| {
                if x.is_some() {
                    "learned gains"
                } else {
                    "fixed gains"
                }
            };
            return Err(differ(
                "ln_gain",
                g(first.ln_gain).into(),
                g(s.ln_gain).into(),
            ));
        }
    }
    Ok(first)
}

/// The M×M coupling rows: ln σ²_{m,m} on the diagonal, `cross(m, r)` elsewhere.
fn coupling_rows(
    primitives: &[Primitive],
    cross: impl Fn(usize, usize) -> Option<f64>,
) -> Vec<Vec<Option<f64>>> {
    let n = primitives.len();
    (0..n)
        .map(|m| {
            (0..n)
                .map(|r| match m == r {
                    true => Some(primitives[m].to_saved().ln_own_coupling),
                    false => cross(m, r),
                })
                .collect()
        })
        .collect()
}

/// k_{m,r} = k_{m,m} of primitive m for every r: the own expert, and the start (or the
/// placeholder, while cut) of each cross expert reading part m.
fn expert_rows(primitives: &[Primitive]) -> Vec<Vec<AnyKernel>> {
    primitives
        .iter()
        .map(|p| vec![p.to_saved().own_expert.clone(); primitives.len()])
        .collect()
}

fn rows_of(m: MatRef<'_, f64>) -> Vec<f64> {
    SavedMatrix::of(m).values
}

impl Cgpdm {
    /// The model of primitives learned in one model, on that model's frames: each part with
    /// its own expert, every cross expert cut (see the [module documentation](crate::compose)).
    ///
    /// # Errors
    /// No primitives ([`CgpdmError::NoParts`]); [`CgpdmError::InvalidComposition`] naming the
    /// primitive and the field for primitives of different models (`source`), the same part
    /// twice, or settings that differ; and the errors of building the model.
    pub fn compose(primitives: &[Primitive]) -> Result<Self, CgpdmError> {
        let first = check_agree(primitives)?;
        let mut seen = HashMap::new();
        for p in primitives {
            let s = p.source();
            if s.fingerprint != first.source.fingerprint
                || s.latent_dims != first.source.latent_dims
            {
                return Err(invalid(
                    p.name(),
                    "source",
                    format!(
                        "learned on other frames than primitive `{}` (fingerprint {}, theirs {}): \
                         primitives of different models are composed on a recording of the \
                         combination, whose frames their couplings are learned on",
                        first.part.name, s.fingerprint, first.source.fingerprint
                    ),
                ));
            }
            if let Some(other) = seen.insert(s.part, p.name()) {
                return Err(invalid(
                    p.name(),
                    "source.part",
                    format!(
                        "part {} of the source model is also primitive `{other}`",
                        s.part
                    ),
                ));
            }
        }
        if primitives
            .iter()
            .any(|p| p.to_saved().source_columns != first.source_columns)
        {
            return Err(invalid(
                &first.part.name,
                "source_columns",
                "primitives of one model with different column sets".into(),
            ));
        }
        // The composition's joint lagged space: the source's blocks of the composed parts.
        let blocks: Vec<_> = primitives
            .iter()
            .map(|p| first.source.block(p.source().part, first.order))
            .collect();
        let parts = primitives
            .iter()
            .map(|p| {
                let mut part = p.to_saved().part.clone();
                part.dynamics_inducing = part.dynamics_inducing.map(|z| column_blocks(&z, &blocks));
                part
            })
            .collect();
        let couplings = coupling_rows(primitives, |_, _| None);
        Self::from_saved(composition(
            primitives,
            first.sequence_lengths.clone(),
            parts,
            couplings,
            first.source_columns.clone(),
        ))
    }

    /// The model of primitives (of one model or of several) on the frames of `clip`, a
    /// recording of the combination: latents inferred through each primitive's observation
    /// GP with `optimizer`, cross experts started at σ²_{r,r}/[`COUPLINGS_ONLY_START`], ready
    /// for a fit with [`crate::Learn::LatentsAndCouplings`] or [`crate::Learn::CouplingsOnly`]
    /// (see the
    /// [module documentation](crate::compose)).
    ///
    /// # Errors
    /// No primitives; [`CgpdmError::InvalidComposition`] naming the primitive and the field for
    /// a column the clip does not have (`columns`) or settings that differ; clip sequences
    /// that do not fit its frames; a non-finite clip value in a primitive's columns; an
    /// inference that fails; and the errors of building the model.
    pub fn compose_on(
        primitives: &[Primitive],
        clip: Clip<'_>,
        optimizer: &Optimizer,
    ) -> Result<Self, CgpdmError> {
        let first = check_agree(primitives)?;
        let y = clip.frames;
        if clip.names.len() != y.ncols() {
            return Err(CgpdmError::BadColumns(format!(
                "the clip has {} columns and {} names",
                y.ncols(),
                clip.names.len()
            )));
        }
        let order = first.order;
        let sequences = Sequences::new(clip.sequence_lengths.to_vec(), y.nrows(), order)?;
        let lagged = LaggedIndex::new(&sequences, order)?;
        let mut means: Vec<f64> = (0..y.ncols())
            .map(|c| (0..y.nrows()).map(|i| y[(i, c)]).sum::<f64>() / y.nrows().max(1) as f64)
            .collect();
        let mut parts: Vec<SavedPart> = Vec::with_capacity(primitives.len());
        let mut latents = Vec::with_capacity(primitives.len());
        for p in primitives {
            let columns = p.columns_in(clip.names)?;
            let raw = Mat::from_fn(y.nrows(), columns.len(), |i, k| y[(i, columns[k])]);
            if let Some((i, k)) = (0..raw.nrows())
                .flat_map(|i| (0..raw.ncols()).map(move |k| (i, k)))
                .find(|&(i, k)| !raw[(i, k)].is_finite())
            {
                return Err(CgpdmError::NonFiniteData {
                    row: i,
                    column: columns[k],
                    value: raw[(i, k)],
                });
            }
            let x = p.model().infer_part_latents(0, raw.as_ref(), optimizer)?;
            let saved = p.to_saved();
            let mean = &saved.part.mean;
            for (&c, &v) in columns.iter().zip(mean) {
                means[c] = v;
            }
            let centred = Mat::from_fn(raw.nrows(), raw.ncols(), |i, k| raw[(i, k)] - mean[k]);
            let mut part = saved.part.clone();
            part.columns = columns;
            part.data = rows_of(centred.as_ref());
            part.latents = rows_of(x.as_ref());
            part.dynamics_inducing = None;
            parts.push(part);
            latents.push(x);
        }
        // Sparse dynamics terms: as many inducing inputs as the primitive had, from k-means of
        // the clip's joint lagged latents (dense when the clip has no more lagged frames).
        let z = crate::inducing::joint_lagged_of(latents.iter().map(Mat::as_ref), &lagged);
        for (p, part) in primitives.iter().zip(&mut parts) {
            if let Some(count) = p.to_saved().part.dynamics_inducing.as_ref().map(|z| z.rows) {
                if count < lagged.n_out() {
                    let start = kmeans(z.as_ref(), count, KMEANS_ITERATIONS).map_err(
                        CgpdmError::term(format!("dynamics term of part `{}`", p.name())),
                    )?;
                    part.dynamics_inducing = Some(SavedMatrix::of(start.as_ref()));
                }
            }
        }
        let ln_start = COUPLINGS_ONLY_START.ln();
        let couplings = coupling_rows(primitives, |_, r| {
            Some(primitives[r].to_saved().ln_own_coupling - ln_start)
        });
        let columns = SavedColumns {
            names: clip.names.to_vec(),
            means,
        };
        Self::from_saved(composition(
            primitives,
            clip.sequence_lengths.to_vec(),
            parts,
            couplings,
            columns,
        ))
    }

    /// The same model with expert k_{m,r} set to `kernel` at coupling variance σ²_{m,r} =
    /// `variance` (`f64::INFINITY` cuts it), both in use and as learned: how a composition of
    /// a joint model's primitives gets that model's cross experts back.
    ///
    /// # Errors
    /// An unknown part, a variance that is not positive, a kernel that does not accept part
    /// m's lagged latents, cutting the last expert of a part, and the errors of building the
    /// model.
    pub fn with_expert(
        &self,
        m: usize,
        r: usize,
        kernel: AnyKernel,
        variance: f64,
    ) -> Result<Self, CgpdmError> {
        self.part(m)?;
        self.part(r)?;
        if variance.is_nan() || variance <= 0.0 {
            return Err(CgpdmError::InvalidCoupling {
                m,
                r,
                value: variance,
            });
        }
        let mut s = self.to_saved();
        s.format_version = FORMAT_VERSION;
        s.dynamics_kernels[m][r] = kernel;
        let ln = variance.is_finite().then(|| variance.ln());
        s.couplings[m][r] = ln;
        s.learned_couplings[m][r] = ln;
        let mut model = Self::from_saved(s)?;
        model.threads = self.threads;
        Ok(model)
    }
}

/// The saved form of a composition of `primitives` (which agree on order, priors, dynamics
/// weight and gains: [`check_agree`]) on frames of `sequence_lengths`: its parts, the experts of
/// [`expert_rows`], the couplings `couplings` (in use and as learned) and the column set
/// `columns`.
fn composition(
    primitives: &[Primitive],
    sequence_lengths: Vec<usize>,
    parts: Vec<SavedPart>,
    couplings: Vec<Vec<Option<f64>>>,
    columns: SavedColumns,
) -> SavedCgpdm {
    let first = primitives[0].to_saved();
    SavedCgpdm {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        n_frames: sequence_lengths.iter().sum(),
        order: first.order,
        sequence_lengths,
        priors: first.priors,
        dynamics_weight: first.dynamics_weight,
        parts,
        dynamics_kernels: expert_rows(primitives),
        learned_couplings: couplings.clone(),
        couplings,
        columns: Some(columns),
        dynamics_gain: gains(primitives),
    }
}

/// The gains of a composition: ln a_m of each primitive, if learned.
fn gains(primitives: &[Primitive]) -> Option<Vec<f64>> {
    primitives
        .iter()
        .map(|p| p.to_saved().ln_gain)
        .collect::<Option<Vec<f64>>>()
}
