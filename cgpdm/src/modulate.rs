//! Coupling modulation after learning, without re-training (the paper's main claim).
//!
//! Changing the couplings σ²_{:,r} into part r changes only the PoE kernel K_r of eqn. 8; the
//! latents, the expert kernels k_{m,r} and every other part stay as learned. So every setter
//! here rebuilds and refactorises only the K_r whose column changed, and runs no optimiser.
//! Setting σ²_{m,r} = ∞ (relative weight 0) cuts expert m out of part r (its term is omitted
//! from K_r); cutting every expert of a part is an error and leaves the model unchanged.

use serde::{Deserialize, Serialize};

use crate::{Cgpdm, CgpdmError, Couplings};

/// Named coupling settings, each computed from the *learned* couplings (presets do not
/// compound: applying two in a row gives the second alone).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CouplingPreset {
    /// The couplings as learned.
    AsLearned,
    /// Every part driven only by itself: σ²_{m,r} = ∞ for every m ≠ r (only the k_{r,r} experts
    /// remain; σ²_{r,r} as learned).
    Decoupled,
    /// Part `driven` driven entirely by part `driver`: every expert of part `driven` except
    /// `driver` is cut (for `driver` ≠ `driven` this includes its own, σ²_{driven,driven} = ∞);
    /// σ²_{driver,driven} and all other parts' couplings stay as learned.
    DrivenBy {
        /// The part whose dynamics is replaced (column r).
        driven: usize,
        /// The only expert left for it (row m).
        driver: usize,
    },
    /// Every off-diagonal relative coupling σ²_{r,r}/σ²_{m,r} (m ≠ r) multiplied by `s ≥ 0`, that
    /// is σ²_{m,r} ← σ²_{m,r}/s with the diagonal σ²_{r,r} as learned. `s = 1` is as learned,
    /// `s = 0` is [`CouplingPreset::Decoupled`], `s > 1` couples more strongly. Learned couplings
    /// that are cut stay cut.
    ScaleOffDiagonal(f64),
}

impl CouplingPreset {
    /// The couplings this preset gives, starting from `learned`.
    ///
    /// # Errors
    /// A part index out of range, a negative or non-finite scale, or a result that cuts every
    /// expert of a part.
    pub fn couplings(&self, learned: &Couplings) -> Result<Couplings, CgpdmError> {
        let n = learned.n_parts();
        let mut c = learned.clone();
        match *self {
            Self::AsLearned => {}
            Self::Decoupled => {
                for m in 0..n {
                    for r in 0..n {
                        if m != r {
                            c.set_variance(m, r, f64::INFINITY)?;
                        }
                    }
                }
            }
            Self::DrivenBy { driven, driver } => {
                for index in [driven, driver] {
                    if index >= n {
                        return Err(CgpdmError::PartIndex { index, n_parts: n });
                    }
                }
                if !learned.is_active(driver, driven) {
                    return Err(CgpdmError::AllExpertsCut { r: driven });
                }
                for m in 0..n {
                    if m != driver {
                        c.set_variance(m, driven, f64::INFINITY)?;
                    }
                }
            }
            Self::ScaleOffDiagonal(s) => {
                if !(s >= 0.0 && s.is_finite()) {
                    return Err(CgpdmError::InvalidRelativeCoupling {
                        m: 0,
                        r: 0,
                        reason: format!("the off-diagonal scale must be finite and ≥ 0, got {s}"),
                    });
                }
                for m in 0..n {
                    for r in 0..n {
                        if m == r {
                            continue;
                        }
                        if let Some(l) = learned.ln_variance(m, r) {
                            let v = if s == 0.0 {
                                f64::INFINITY
                            } else {
                                (l - s.ln()).exp()
                            };
                            c.set_variance(m, r, v)?;
                        }
                    }
                }
            }
        }
        Ok(c)
    }
}

impl Cgpdm {
    /// Replaces the couplings in use by `couplings` and refactorises the PoE kernel of every
    /// part whose column changed (only those). The learned couplings are kept, and so are the
    /// model's dynamics gains (those of `couplings` are ignored).
    ///
    /// # Errors
    /// Couplings for a different number of parts, or a factorisation failure (then the model is
    /// left as it was).
    pub fn set_couplings(&mut self, mut couplings: Couplings) -> Result<(), CgpdmError> {
        let n = self.n_parts();
        if couplings.n_parts() != n {
            return Err(CgpdmError::setting(
                "couplings",
                format!(
                    "couplings for {} parts given to a model with {n} parts",
                    couplings.n_parts()
                ),
            ));
        }
        // The dynamics gains are learned parameters of the model, not part of a setting.
        couplings.copy_gains_from(&self.couplings);
        let changed: Vec<usize> = (0..n)
            .filter(|&r| {
                (0..n).any(|m| couplings.ln_variance(m, r) != self.couplings.ln_variance(m, r))
            })
            .collect();
        let old = std::mem::replace(&mut self.couplings, couplings);
        let mut predictor = std::mem::take(&mut self.predictor);
        let mut result = Ok(());
        let mut saved = Vec::new();
        for &r in &changed {
            saved.push((r, predictor.dynamics[r].clone()));
            if let Err(e) = predictor.rebuild_dynamics(self, r) {
                result = Err(e);
                break;
            }
        }
        if result.is_err() {
            for (r, d) in saved {
                predictor.dynamics[r] = d;
            }
            self.couplings = old;
        }
        self.predictor = predictor;
        result
    }

    /// Sets σ²_{m,r} (expert m into part r); `f64::INFINITY` cuts the expert. Only K_r is
    /// rebuilt.
    ///
    /// # Errors
    /// An index out of range, a variance that is not positive, a cut of the last expert of part
    /// r, or a factorisation failure; on error nothing changes.
    pub fn set_coupling(&mut self, m: usize, r: usize, variance: f64) -> Result<(), CgpdmError> {
        let mut c = self.couplings.clone();
        c.set_variance(m, r, variance)?;
        self.set_couplings(c)
    }

    /// Sets the relative coupling σ²_{r,r}/σ²_{m,r} of an off-diagonal pair (m ≠ r) to `weight`,
    /// keeping σ²_{r,r}: σ²_{m,r} ← σ²_{r,r}/weight; weight 0 cuts the expert. Only K_r is rebuilt.
    ///
    /// # Errors
    /// m = r (the diagonal is 1 by definition), σ²_{r,r} = ∞ (undefined), a negative or
    /// non-finite weight, or any error of [`Cgpdm::set_coupling`].
    pub fn set_relative_coupling(
        &mut self,
        m: usize,
        r: usize,
        weight: f64,
    ) -> Result<(), CgpdmError> {
        let bad = |reason: &str| CgpdmError::InvalidRelativeCoupling {
            m,
            r,
            reason: reason.into(),
        };
        if m == r {
            return Err(bad(
                "the diagonal relative coupling is 1 by definition; set the variance instead",
            ));
        }
        let own = self.couplings.variance(r, r)?;
        self.couplings.variance(m, r)?;
        if own == f64::INFINITY {
            return Err(bad(
                "part r's own expert is cut, so relative couplings into r are undefined",
            ));
        }
        if !(weight >= 0.0 && weight.is_finite()) {
            return Err(bad("the weight must be finite and ≥ 0"));
        }
        let variance = if weight == 0.0 {
            f64::INFINITY
        } else {
            own / weight
        };
        self.set_coupling(m, r, variance)
    }

    /// Applies a named preset (computed from the learned couplings); only the parts whose
    /// column changed are refactorised.
    ///
    /// # Errors
    /// As [`CouplingPreset::couplings`] and [`Cgpdm::set_couplings`].
    pub fn apply_preset(&mut self, preset: CouplingPreset) -> Result<(), CgpdmError> {
        let c = preset.couplings(&self.learned)?;
        self.set_couplings(c)
    }
}
