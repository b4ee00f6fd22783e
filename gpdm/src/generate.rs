//! Generation: roll-outs of the learned latent dynamics (paper eqn. 5) and Y from them.
//!
//! With the training inputs Z, outputs X_out, K_X = k_X(Z, Z) = L Lᵀ and
//! A = K_X⁻¹ X_out, the next state given the input z_t = [x_{t-1}, …, x_{t-p}] is
//! Gaussian,
//!
//! ```text
//! x_t | z_t ~ N( μ(z_t), s(z_t) I_q ),   μ(z) = k_X(z, Z) A,
//! s(z) = k_X(z, z) − k_X(z, Z) K_X⁻¹ k_X(Z, z)
//! ```
//!
//! (k_X(z, z) includes the white-noise variance). A **mean roll-out** iterates
//! x_t = μ(z_t); a **stochastic roll-out** draws x_t = μ(z_t) + √s(z_t) ε_t with
//! ε_t ~ N(0, I_q) from a caller-given RNG (so a seeded RNG gives a reproducible
//! path). Generated latents map to Y with [`crate::Gpdm::predict_y`]. A sparse dynamics
//! term predicts from its own posterior (inducing inputs Z_X, weights a_u; see
//! [`gplvm::predict`]), at O(M²) per step instead of O(N²).

use faer::{Mat, MatRef};
use gplvm::GpPosterior;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::{Gpdm, GpdmError};

/// The fitted dynamics GP, factorised once, predicting the next latent state (from the
/// exact posterior, or from the sparse term's posterior over its inducing inputs, at
/// O(M²) per step; see [`gplvm::predict`]).
#[derive(Debug)]
pub struct DynamicsPredictor {
    posterior: GpPosterior,
    order: usize,
    q: usize,
}

impl DynamicsPredictor {
    /// Factorises K_X (or K_uu and B of a sparse dynamics term) of a fitted model.
    ///
    /// # Errors
    /// Kernel errors, and K_X not positive definite after the jitter schedule.
    pub fn new(model: &Gpdm) -> Result<Self, GpdmError> {
        let index = model.lagged_index()?;
        let q = model.q();
        let m = index.n_out();
        let mut z = Mat::zeros(m, index.order() * q);
        let mut xout = Mat::zeros(m, q);
        index.inputs_into(model.latents(), z.as_mut());
        index.outputs_into(model.latents(), xout.as_mut());
        let posterior = GpPosterior::new(
            model.dynamics_kernel(),
            z.as_ref(),
            model.dynamics_inducing(),
            xout.as_ref(),
        )
        .map_err(crate::dynamics::dynamics_error)?;
        Ok(Self {
            posterior,
            order: index.order(),
            q,
        })
    }

    /// Jitter used in the factorisation of K_X (K_uu for a sparse term).
    pub fn jitter(&self) -> f64 {
        self.posterior.jitter()
    }

    /// The posterior of the dynamics GP.
    pub fn posterior(&self) -> &GpPosterior {
        &self.posterior
    }

    /// Mean μ(z) (written into `mean`, length q) and variance s(z) of the next state
    /// for one lagged input z (1 × p·q).
    ///
    /// # Errors
    /// Kernel errors.
    pub fn next(&self, z: MatRef<'_, f64>, mean: &mut [f64]) -> Result<f64, GpdmError> {
        let (mu, s) = self
            .posterior
            .mean_and_variance(z)
            .map_err(crate::dynamics::dynamics_error)?;
        for (c, m) in mean.iter_mut().enumerate() {
            *m = mu[(0, c)];
        }
        Ok(s[0])
    }

    fn rollout<F: FnMut(&mut [f64], f64)>(
        &self,
        init: MatRef<'_, f64>,
        n_frames: usize,
        mut perturb: F,
    ) -> Result<Rollout, GpdmError> {
        let (p, q) = (self.order, self.q);
        let steps = n_frames
            .checked_sub(p)
            .ok_or_else(|| GpdmError::InvalidSetting {
                name: "n_frames",
                reason: format!("{n_frames} frames asked, but the initial states alone have {p}"),
            })?;
        if init.nrows() != p || init.ncols() != q {
            return Err(GpdmError::Shape {
                what: "initial states",
                rows: p,
                cols: q,
                got_rows: init.nrows(),
                got_cols: init.ncols(),
            });
        }
        for i in 0..p {
            for c in 0..q {
                if !init[(i, c)].is_finite() {
                    return Err(GpdmError::Gplvm(gplvm::GplvmError::NonFiniteData {
                        what: "initial states",
                        row: i,
                        col: c,
                    }));
                }
            }
        }
        let mut x = Mat::zeros(p + steps, q);
        for i in 0..p {
            for c in 0..q {
                x[(i, c)] = init[(i, c)];
            }
        }
        let mut variance = vec![0.0; steps];
        let mut z = Mat::zeros(1, p * q);
        let mut mean = vec![0.0; q];
        for t in p..p + steps {
            for j in 0..p {
                for c in 0..q {
                    z[(0, j * q + c)] = x[(t - 1 - j, c)];
                }
            }
            let s = self.next(z.as_ref(), &mut mean)?;
            perturb(&mut mean, s);
            for c in 0..q {
                x[(t, c)] = mean[c];
            }
            variance[t - p] = s;
        }
        Ok(Rollout { x, variance })
    }

    /// Mean-prediction roll-out of `n_frames` frames: the `order` initial states `init` (rows
    /// in time order, oldest first), then `n_frames − order` generated ones, each the dynamics
    /// GP's predictive mean (the same count as the `cgpdm` crate's roll-outs).
    ///
    /// # Errors
    /// Wrong shape or non-finite initial states, `n_frames < order`, kernel errors.
    pub fn rollout_mean(
        &self,
        init: MatRef<'_, f64>,
        n_frames: usize,
    ) -> Result<Rollout, GpdmError> {
        self.rollout(init, n_frames, |_, _| {})
    }

    /// Stochastic roll-out of `n_frames` frames: each generated state drawn from the
    /// predictive Gaussian with `rng`.
    ///
    /// # Errors
    /// As [`Self::rollout_mean`].
    pub fn rollout_stochastic<R: Rng + ?Sized>(
        &self,
        init: MatRef<'_, f64>,
        n_frames: usize,
        rng: &mut R,
    ) -> Result<Rollout, GpdmError> {
        self.rollout(init, n_frames, |mean, s| {
            let sd = s.sqrt();
            for m in mean.iter_mut() {
                let e: f64 = StandardNormal.sample(rng);
                *m += sd * e;
            }
        })
    }
}

/// A generated latent path.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// The states: the `order` initial ones, then the generated ones (n_frames × q).
    pub x: Mat<f64>,
    /// Predictive variance s(z_t) of each generated step (T).
    pub variance: Vec<f64>,
}

impl Rollout {
    /// The generated states only (T × q), without the initial ones.
    pub fn generated(&self) -> MatRef<'_, f64> {
        let p = self.x.nrows() - self.variance.len();
        self.x.as_ref().subrows(p, self.variance.len())
    }
}

impl Gpdm {
    /// The first `order` latent states of training sequence `seq` (the default start
    /// of a roll-out).
    ///
    /// # Errors
    /// [`GpdmError::InvalidSetting`] when there is no sequence `seq`.
    pub fn initial_states(&self, seq: usize) -> Result<Mat<f64>, GpdmError> {
        let r = self
            .sequences()
            .range(seq)
            .ok_or_else(|| GpdmError::InvalidSetting {
                name: "sequence",
                reason: format!(
                    "no sequence {seq} (the model has {})",
                    self.sequences().count()
                ),
            })?;
        let q = self.q();
        Ok(Mat::from_fn(self.order(), q, |i, c| {
            self.latents()[(r.start + i, c)]
        }))
    }

    /// The dynamics predictor of this model.
    ///
    /// # Errors
    /// As [`DynamicsPredictor::new`].
    pub fn dynamics_predictor(&self) -> Result<DynamicsPredictor, GpdmError> {
        DynamicsPredictor::new(self)
    }

    /// Mean-prediction roll-out of `n_frames` frames (the `order` initial states included)
    /// from `init` (`None` = the first states of training sequence 0).
    ///
    /// # Errors
    /// As [`DynamicsPredictor::rollout_mean`].
    pub fn rollout_mean(
        &self,
        init: Option<MatRef<'_, f64>>,
        n_frames: usize,
    ) -> Result<Rollout, GpdmError> {
        let pred = self.dynamics_predictor()?;
        match init {
            Some(i) => pred.rollout_mean(i, n_frames),
            None => pred.rollout_mean(self.initial_states(0)?.as_ref(), n_frames),
        }
    }

    /// Stochastic roll-out of `n_frames` frames (the `order` initial states included) from
    /// `init` (`None` = the first states of training sequence 0), sampling with `rng`.
    ///
    /// # Errors
    /// As [`DynamicsPredictor::rollout_stochastic`].
    pub fn rollout_stochastic<R: Rng + ?Sized>(
        &self,
        init: Option<MatRef<'_, f64>>,
        n_frames: usize,
        rng: &mut R,
    ) -> Result<Rollout, GpdmError> {
        let pred = self.dynamics_predictor()?;
        match init {
            Some(i) => pred.rollout_stochastic(i, n_frames, rng),
            None => pred.rollout_stochastic(self.initial_states(0)?.as_ref(), n_frames, rng),
        }
    }
}
