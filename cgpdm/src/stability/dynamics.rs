//! The mean dynamics map of a fitted model and its Jacobian (see the
//! [module documentation](super)).

use std::ops::Range;

use faer::{Mat, MatMut, MatRef};
use gp_kernels::Kernel;
use gplvm::GpPosterior;

use super::{Map, StabilityError, check_len, check_square};
use crate::{Cgpdm, CgpdmError, InitialState};

/// The dynamics GP of one part inside the map.
#[derive(Debug, Clone)]
struct Term<'a> {
    posterior: &'a GpPosterior,
    /// Columns of the part's lagged state in the joint state (p·q wide).
    block: Range<usize>,
    q: usize,
}

/// The mean dynamics map s_{t+1} = F(s_t) of a fitted model on the joint lagged state
/// s_t = [s¹_t | … | s^M_t], s^m_t = [x^m_t, …, x^m_{t-p+1}] (newest first; for order 2,
/// s^m_t = [x^m_t, x^m_{t-1}] and F^m(s) = [m_m(s), x^m_t]), with its Jacobian ∂F/∂s
/// (equations in the [module documentation](super)). Dense and sparse dynamics GPs and any
/// kernel; built from the model as it is (its current couplings), and borrowing it, so that
/// the couplings cannot change under the map.
#[derive(Debug, Clone)]
pub struct DynamicsMap<'a> {
    terms: Vec<Term<'a>>,
    order: usize,
    dim: usize,
}

impl<'a> DynamicsMap<'a> {
    /// The mean dynamics map of `model` with its couplings as they are now.
    ///
    /// # Errors
    /// [`StabilityError::Model`] for a model without a dynamics predictor.
    pub fn new(model: &'a Cgpdm) -> Result<Self, StabilityError> {
        let n_parts = model.n_parts();
        if model.predictor.dynamics.len() != n_parts {
            return Err(CgpdmError::setting(
                "model",
                "the model has no dynamics predictor".to_string(),
            )
            .into());
        }
        let terms = (0..n_parts)
            .map(|r| Term {
                posterior: &model.predictor.dynamics[r].posterior,
                block: model.blocks[r].clone(),
                q: model.parts[r].latent_dim(),
            })
            .collect();
        Ok(Self {
            terms,
            order: model.order,
            dim: model.blocks.last().map_or(0, |b| b.end),
        })
    }

    /// The mean dynamics map of a plain GPDM (the `gpdm` crate's dynamics predictor, dense or
    /// sparse): one part, s_t = [x_t, …, x_{t-p+1}], the layout of its lagged inputs.
    ///
    /// # Errors
    /// [`StabilityError::InvalidSetting`] for a predictor whose centres are not p·q wide.
    pub fn from_gpdm(predictor: &'a gpdm::DynamicsPredictor) -> Result<Self, StabilityError> {
        let posterior = predictor.posterior();
        let q = posterior.weights().ncols();
        let width = posterior.centres().ncols();
        if q == 0 || width % q != 0 || !(1..=2).contains(&(width / q)) {
            return Err(StabilityError::InvalidSetting {
                name: "predictor",
                reason: format!("inputs {width} wide for outputs {q} wide: not order 1 or 2"),
            });
        }
        Ok(Self {
            terms: vec![Term {
                posterior,
                block: 0..width,
                q,
            }],
            order: width / q,
            dim: width,
        })
    }

    /// The dynamics order p (1 or 2).
    pub fn order(&self) -> usize {
        self.order
    }

    /// The number of parts M.
    pub fn n_parts(&self) -> usize {
        self.terms.len()
    }

    /// The columns of part m's lagged state s^m in the joint state (p·q_m wide; the same as
    /// [`Cgpdm::input_block`]).
    ///
    /// # Errors
    /// [`StabilityError::InvalidSetting`] for m ≥ M.
    pub fn block(&self, m: usize) -> Result<Range<usize>, StabilityError> {
        self.term(m).map(|t| t.block.clone())
    }

    /// The columns of part m's current slot x^m_t in the joint state (the first q_m columns of
    /// its block [`DynamicsMap::block`]).
    ///
    /// # Errors
    /// [`StabilityError::InvalidSetting`] for m ≥ M.
    pub fn slot(&self, m: usize) -> Result<Range<usize>, StabilityError> {
        self.term(m).map(|t| t.block.start..t.block.start + t.q)
    }

    /// The current slots of every part ([`DynamicsMap::slot`]).
    pub fn slots(&self) -> Vec<Range<usize>> {
        self.terms
            .iter()
            .map(|t| t.block.start..t.block.start + t.q)
            .collect()
    }

    fn term(&self, m: usize) -> Result<&Term<'a>, StabilityError> {
        self.terms
            .get(m)
            .ok_or_else(|| StabilityError::InvalidSetting {
                name: "part",
                reason: format!("part {m} out of range ({} parts)", self.terms.len()),
            })
    }

    /// The joint state from one `order × q_m` matrix per part, rows in time order (oldest
    /// first, as [`InitialState::Latent`] and [`Cgpdm::predict_next`] take them): the newest
    /// row goes first into each block.
    ///
    /// # Errors
    /// Not one matrix per part, a matrix of the wrong shape, or a non-finite entry.
    pub fn state(&self, parts: &[MatRef<'_, f64>]) -> Result<Vec<f64>, StabilityError> {
        check_len("part states", parts.len(), self.terms.len())?;
        let p = self.order;
        let mut s = vec![0.0; self.dim];
        for (t, x) in self.terms.iter().zip(parts) {
            check_len("part state rows", x.nrows(), p)?;
            check_len("part state columns", x.ncols(), t.q)?;
            for j in 0..p {
                for c in 0..t.q {
                    s[t.block.start + j * t.q + c] = x[(p - 1 - j, c)];
                }
            }
        }
        if s.iter().any(|v| !v.is_finite()) {
            return Err(StabilityError::NonFinite {
                what: "state",
                step: 0,
            });
        }
        Ok(s)
    }

    /// The joint state of `model` (the one this map was built from) at the initial states
    /// `initial`, one per part ([`Cgpdm::initial_latents`]).
    ///
    /// # Errors
    /// As [`Cgpdm::initial_latents`] and [`DynamicsMap::state`].
    pub fn state_from(
        &self,
        model: &Cgpdm,
        initial: &[InitialState],
    ) -> Result<Vec<f64>, StabilityError> {
        check_len("initial states", initial.len(), self.terms.len())?;
        let x = initial
            .iter()
            .enumerate()
            .map(|(m, st)| model.initial_latents(m, st))
            .collect::<Result<Vec<_>, _>>()?;
        let refs: Vec<MatRef<'_, f64>> = x.iter().map(Mat::as_ref).collect();
        self.state(&refs)
    }

    /// The inverse of [`DynamicsMap::state`]: one `order × q_m` matrix per part, oldest row
    /// first.
    ///
    /// # Errors
    /// A state of the wrong length.
    pub fn parts(&self, s: &[f64]) -> Result<Vec<Mat<f64>>, StabilityError> {
        check_len("state", s.len(), self.dim)?;
        let p = self.order;
        Ok(self
            .terms
            .iter()
            .map(|t| Mat::from_fn(p, t.q, |i, c| s[t.block.start + (p - 1 - i) * t.q + c]))
            .collect())
    }

    /// The newest latent point x^m_t of part m in the state `s` (q_m entries).
    ///
    /// # Errors
    /// A state of the wrong length or m ≥ M.
    pub fn latest<'s>(&self, s: &'s [f64], m: usize) -> Result<&'s [f64], StabilityError> {
        check_len("state", s.len(), self.dim)?;
        let t = self.term(m)?;
        Ok(&s[t.block.start..t.block.start + t.q])
    }

    fn check_state(&self, s: &[f64]) -> Result<(), StabilityError> {
        check_len("state", s.len(), self.dim)?;
        if s.iter().any(|v| !v.is_finite()) {
            return Err(StabilityError::NonFinite {
                what: "state",
                step: 0,
            });
        }
        Ok(())
    }
}

fn place(r: usize) -> String {
    format!("dynamics GP of part {r}")
}

impl Map for DynamicsMap<'_> {
    fn dim(&self) -> usize {
        self.dim
    }

    /// F(s): every part's posterior mean m_r(s) into the newest slot of its block, the older
    /// slots shifted (for order 2).
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        self.check_state(s)?;
        check_len("output", out.len(), self.dim)?;
        let z = MatRef::from_row_major_slice(s, 1, self.dim);
        for (r, t) in self.terms.iter().enumerate() {
            let mean = t.posterior.mean(z).map_err(CgpdmError::term(place(r)))?;
            let b = t.block.start;
            for c in 0..t.q {
                let v = mean[(0, c)];
                if !v.is_finite() {
                    return Err(StabilityError::NonFinite {
                        what: "mean of the dynamics map",
                        step: 0,
                    });
                }
                out[b + c] = v;
            }
            for j in 1..self.order {
                for c in 0..t.q {
                    out[b + j * t.q + c] = s[b + (j - 1) * t.q + c];
                }
            }
        }
        Ok(())
    }

    /// ∂F/∂s: the rows of m_r by back-propagating A_rᵀ through k_r(S, C_r), S = q_r copies of
    /// s; the shift rows are rows of the identity.
    fn jacobian(&self, s: &[f64], mut out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        self.check_state(s)?;
        check_square(&out, self.dim)?;
        out.fill(0.0);
        let w = self.dim;
        for (r, t) in self.terms.iter().enumerate() {
            let post = t.posterior;
            let kernel = post.kernel();
            let copies = Mat::from_fn(t.q, w, |_, j| s[j]);
            let dl_dk = post.weights().transpose();
            let mut dtheta = vec![0.0; kernel.n_params()];
            let mut ds = Mat::<f64>::zeros(t.q, w);
            kernel
                .backprop_cross(
                    copies.as_ref(),
                    post.centres(),
                    dl_dk,
                    &mut dtheta,
                    ds.as_mut(),
                )
                .map_err(|source| CgpdmError::Kernel {
                    place: place(r),
                    source,
                })?;
            gp_kernels::clear_upper_simd_state();
            let b = t.block.start;
            for d in 0..t.q {
                for j in 0..w {
                    let v = ds[(d, j)];
                    if !v.is_finite() {
                        return Err(StabilityError::NonFinite {
                            what: "Jacobian of the dynamics map",
                            step: 0,
                        });
                    }
                    out[(b + d, j)] = v;
                }
            }
            for k in t.q..t.block.len() {
                out[(b + k, b + k - t.q)] = 1.0;
            }
        }
        Ok(())
    }
}
