//! The flat parameter vector of a CGPDM: where each group of parameters lives.
//!
//! Order (all groups for part 0 come before part 1 within a group):
//!
//! 1. latents X^m, for m = 0..M: N·q_m values, column-major (column j of X^m is contiguous);
//! 2. observation kernel parameters of each part (the kernel's own flat layout);
//! 3. ln w^m_d, the log scales of each part that learns W (none otherwise);
//! 4. dynamics kernel parameters of k_{m,r}, pairs in row-major order (m·M + r);
//! 5. ln σ²_{m,r}, row-major (m·M + r); entries of cut experts are present but never free;
//!    then ln a_r, the dynamics gain of each part (free only when the model learns gains,
//!    see [`crate::Couplings`]);
//! 6. the inducing inputs of each part's sparse observation term (M_Y × q_m, column-major;
//!    none for a dense term);
//! 7. the inducing inputs of each part's sparse dynamics term (M_X × Σ_m p·q_m, column-major, in
//!    the joint lagged space; none for a dense term).
//!
//! A dense model has no entries in groups 6 and 7, so its layout is the one of the dense
//! models of earlier releases.
//!
//! The *free* parameters an optimiser sees are a subset of this vector, chosen by [`Learn`] and
//! the kernels' fixed masks; [`crate::CgpdmObjective`] maps between the two.

use std::ops::Range;

use serde::{Deserialize, Serialize};

/// Which parameters a fit learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Learn {
    /// Joint MAP over every latent, every free kernel hyperparameter, the scales W and every
    /// coupling variance (the paper's learning).
    #[default]
    All,
    /// Everything except the coupling variances and the dynamics gains, which are held at their
    /// current values.
    FixedCouplings,
    /// Only the coupling variances σ²_{m,r} and (where learned) the dynamics gains a_r;
    /// latents, kernels and scales are held.
    CouplingsOnly,
    /// [`Learn::CouplingsOnly`] and the latents of every part: the fit of a composition of
    /// primitives on a clip ([`crate::compose`]), whose latents for the clip's frames are
    /// re-estimated under its dynamics with the couplings and gains, the primitives' kernels,
    /// scales and inducing inputs held.
    LatentsAndCouplings,
}

impl Learn {
    /// Whether a fit of this kind learns the latents.
    pub fn learns_latents(self) -> bool {
        matches!(
            self,
            Learn::All | Learn::FixedCouplings | Learn::LatentsAndCouplings
        )
    }
}

/// Offsets of the parameter groups in the full vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub(crate) n: usize,
    pub(crate) n_parts: usize,
    pub(crate) latent: Vec<Range<usize>>,
    pub(crate) observation: Vec<Range<usize>>,
    pub(crate) scales: Vec<Range<usize>>,
    pub(crate) dynamics: Range<usize>,
    /// Offsets of k_{m,r}'s parameters relative to `dynamics.start` (length M² + 1).
    pub(crate) dyn_offsets: Vec<usize>,
    pub(crate) coupling: Range<usize>,
    pub(crate) observation_inducing: Vec<Range<usize>>,
    pub(crate) dynamics_inducing: Vec<Range<usize>>,
}

impl Layout {
    /// Builds the layout from the sizes of each group.
    pub(crate) fn new(
        n: usize,
        latent_dims: &[usize],
        obs_params: &[usize],
        scale_dims: &[usize],
        dyn_params: &[usize],
        inducing_sizes: (&[usize], &[usize]),
    ) -> Self {
        let n_parts = latent_dims.len();
        let mut at = 0;
        let mut take = |len: usize| {
            let r = at..at + len;
            at += len;
            r
        };
        let latent = latent_dims.iter().map(|&q| take(n * q)).collect();
        let observation = obs_params.iter().map(|&p| take(p)).collect();
        let scales = scale_dims.iter().map(|&d| take(d)).collect();
        let mut dyn_offsets = vec![0];
        for &p in dyn_params {
            dyn_offsets.push(dyn_offsets.last().copied().unwrap_or(0) + p);
        }
        let dynamics = take(*dyn_offsets.last().unwrap_or(&0));
        let coupling = take(n_parts * n_parts + n_parts);
        let observation_inducing = inducing_sizes.0.iter().map(|&s| take(s)).collect();
        let dynamics_inducing = inducing_sizes.1.iter().map(|&s| take(s)).collect();
        Self {
            n,
            n_parts,
            latent,
            observation,
            scales,
            dynamics,
            dyn_offsets,
            coupling,
            observation_inducing,
            dynamics_inducing,
        }
    }

    /// Length of the full parameter vector.
    pub fn len(&self) -> usize {
        self.dynamics_inducing
            .last()
            .map_or(self.coupling.end, |r| r.end)
    }

    /// Whether the vector is empty (never, for a valid model).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index of ln a_r, the log dynamics gain of part r, in the full vector.
    pub fn gain_index(&self, r: usize) -> usize {
        self.coupling.start + self.n_parts * self.n_parts + r
    }

    /// The range of k_{m,r}'s parameters in the full vector.
    pub fn dynamics_pair(&self, m: usize, r: usize) -> Range<usize> {
        let i = m * self.n_parts + r;
        self.dynamics.start + self.dyn_offsets[i]..self.dynamics.start + self.dyn_offsets[i + 1]
    }

    /// The index of ln σ²_{m,r} in the full vector.
    pub fn coupling_index(&self, m: usize, r: usize) -> usize {
        self.coupling.start + m * self.n_parts + r
    }

    /// The range of part m's latents (column-major N×q_m).
    pub fn latents(&self, m: usize) -> Range<usize> {
        self.latent[m].clone()
    }

    /// The range of part m's observation kernel parameters.
    pub fn observation(&self, m: usize) -> Range<usize> {
        self.observation[m].clone()
    }

    /// The range of the inducing inputs of part m's observation term (column-major; empty for
    /// a dense term).
    pub fn observation_inducing(&self, m: usize) -> Range<usize> {
        self.observation_inducing[m].clone()
    }

    /// The range of the inducing inputs of part r's dynamics term (column-major, joint lagged
    /// space; empty for a dense term).
    pub fn dynamics_inducing(&self, r: usize) -> Range<usize> {
        self.dynamics_inducing[r].clone()
    }

    /// The range of part m's log scales (empty if the part has none).
    pub fn scales(&self, m: usize) -> Range<usize> {
        self.scales[m].clone()
    }
}
