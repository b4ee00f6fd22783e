//! Coupling variances σ²_{m,r} and the product-of-experts quantities derived from them
//! (eqns. 6-9 of Velychko et al. 2014).
//!
//! Expert m predicts part r with isotropic variance σ²_{m,r}. Combining the experts of part r
//! by a product of Gaussians (eqn. 7) gives the total variance
//!
//! ```text
//! σ_r² = (Σ_m σ_{m,r}⁻²)⁻¹                                          (6)
//! ```
//!
//! the expert weights ρ_{m,r} = σ_r²/σ²_{m,r} (they add up to 1 over m), and the factors
//! c_{m,r} = ρ_{m,r}² = σ_r⁴/σ⁴_{m,r} that scale the expert kernels in eqns. 8-9.
//! σ²_{m,r} = ∞ (weight 0) *cuts* expert m out of part r; at least one expert per part stays.
//!
//! **Dynamics gain.** Each part r may also have a gain a_r > 0 that scales every expert into
//! it, c_{m,r} = a_r ρ²_{m,r} (a_r = 1 is the paper's model). Without it the amplitude of K_r's
//! experts is Σ_m ρ²_{m,r} a fixed expert amplitude, which depends on how the weights are split
//! (it is smallest, 1/M, for equal weights): a fit that needs a smaller amplitude, or a
//! smaller noise than the experts' own white terms give (their sum is Σ_m ρ²_{m,r} s_{m,r}),
//! can only get it by equalising the weights, and every relative coupling then reads ≈ 1
//! whatever the data (the coupling-validity suite, `cargo xtask paper coupling`). The gain
//! takes the amplitude, so that the split ρ_{m,r} (the couplings) says only which expert
//! predicts part r. Weight and gain are identified as long as the experts' kernels differ
//! (they read different parts). A learned gain is stored as ln a_r after the M² log
//! variances in the parameter vector ([`crate::Layout::gain_index`]).

use serde::{Deserialize, Serialize};

use crate::CgpdmError;

/// The M×M coupling variances σ²_{m,r} (row m drives column r), stored as ln σ²;
/// `None` marks a cut expert (σ² = ∞); and the dynamics gain a_r of each part.
///
/// Expert m predicts part r with variance σ²_{m,r}; the product of the experts (eqn. 7) has the
/// variance σ_r² = (Σ_m σ_{m,r}⁻²)⁻¹ (eqn. 6) and the weights ρ_{m,r} = σ_r²/σ²_{m,r}, and
/// expert m's kernel enters K_r scaled by c_{m,r} = a_r ρ²_{m,r} (eqn. 8', a_r = 1 in the
/// paper). The gain a_r takes the amplitude of all of part r's experts, so that the split
/// ρ_{m,r} says only which expert predicts part r: with a_r fixed at 1 and fixed expert
/// kernels, a fit can lower the amplitude Σ_m ρ²_{m,r} only by equalising the weights, and every
/// relative coupling reads ≈ 1 whatever the data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Couplings {
    n_parts: usize,
    /// ln σ²_{m,r} at index m·M + r; `None` = cut.
    ln_variance: Vec<Option<f64>>,
    /// ln a_r, the log dynamics gain of each part (all 0, a_r = 1, unless learned).
    #[serde(default)]
    ln_gain: Vec<f64>,
    /// Whether the gains are learned (free parameters of a fit).
    #[serde(default)]
    gain_learned: bool,
}

impl Couplings {
    /// All M² couplings equal to `variance`.
    ///
    /// # Errors
    /// [`CgpdmError::NoParts`] for M = 0, [`CgpdmError::InvalidCoupling`] for a variance that is
    /// not positive and finite.
    pub fn uniform(n_parts: usize, variance: f64) -> Result<Self, CgpdmError> {
        if n_parts == 0 {
            return Err(CgpdmError::NoParts);
        }
        if !(variance > 0.0 && variance.is_finite()) {
            return Err(CgpdmError::InvalidCoupling {
                m: 0,
                r: 0,
                value: variance,
            });
        }
        Ok(Self {
            n_parts,
            ln_variance: vec![Some(variance.ln()); n_parts * n_parts],
            ln_gain: vec![0.0; n_parts],
            gain_learned: false,
        })
    }

    /// The same couplings with learned (`true`) or fixed dynamics gains (see [`Couplings`]);
    /// the gains keep their values.
    #[must_use]
    pub fn with_gain_learned(mut self, learned: bool) -> Self {
        self.gain_learned = learned;
        self
    }

    /// Whether the dynamics gains a_r are learned.
    pub fn gain_learned(&self) -> bool {
        self.gain_learned
    }

    /// ln a_r, the log dynamics gain of part r (0 unless learned). Panics on r ≥ M.
    pub fn ln_gain(&self, r: usize) -> f64 {
        self.ln_gain[r]
    }

    /// The dynamics gains a_r of every part.
    pub fn gains(&self) -> Vec<f64> {
        self.ln_gain.iter().map(|g| g.exp()).collect()
    }

    /// Sets ln a_r (the value must be finite; used by the optimiser and by loading).
    pub(crate) fn set_ln_gain(&mut self, r: usize, ln_gain: f64) {
        self.ln_gain[r] = ln_gain;
    }

    /// The gains of `other` (same number of parts), learned or not as there.
    pub(crate) fn copy_gains_from(&mut self, other: &Couplings) {
        if other.n_parts == self.n_parts {
            self.ln_gain.clone_from(&other.ln_gain);
            self.gain_learned = other.gain_learned;
        }
    }

    /// Couplings from an M×M matrix of variances (`variances[m][r]` = σ²_{m,r}; `f64::INFINITY`
    /// cuts the expert).
    ///
    /// # Errors
    /// A matrix that is not square or empty, a value that is not positive, or a column with
    /// every expert cut.
    pub fn from_variances(variances: &[Vec<f64>]) -> Result<Self, CgpdmError> {
        let n = variances.len();
        if n == 0 {
            return Err(CgpdmError::NoParts);
        }
        let mut c = Self::uniform(n, 1.0)?;
        for (m, row) in variances.iter().enumerate() {
            if row.len() != n {
                return Err(CgpdmError::setting(
                    "couplings",
                    format!(
                        "coupling matrix row {m} has {} entries, expected {n}",
                        row.len()
                    ),
                ));
            }
            for (r, &v) in row.iter().enumerate() {
                c.ln_variance[m * n + r] = Self::checked_ln(m, r, v)?;
            }
        }
        c.check_columns()?;
        Ok(c)
    }

    /// Rebuilds couplings from stored ln σ² values (`None` = cut), checking them.
    pub(crate) fn from_ln(
        n_parts: usize,
        ln_variance: Vec<Option<f64>>,
    ) -> Result<Self, CgpdmError> {
        if n_parts == 0 {
            return Err(CgpdmError::NoParts);
        }
        if ln_variance.len() != n_parts * n_parts {
            return Err(CgpdmError::setting(
                "couplings",
                format!(
                    "{} coupling values for {n_parts} parts (expected {})",
                    ln_variance.len(),
                    n_parts * n_parts
                ),
            ));
        }
        for (i, v) in ln_variance.iter().enumerate() {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(CgpdmError::InvalidCoupling {
                        m: i / n_parts,
                        r: i % n_parts,
                        value: v.exp(),
                    });
                }
            }
        }
        let c = Self {
            n_parts,
            ln_variance,
            ln_gain: vec![0.0; n_parts],
            gain_learned: false,
        };
        c.check_columns()?;
        Ok(c)
    }

    fn checked_ln(m: usize, r: usize, v: f64) -> Result<Option<f64>, CgpdmError> {
        if v == f64::INFINITY {
            Ok(None)
        } else if v > 0.0 && v.is_finite() {
            Ok(Some(v.ln()))
        } else {
            Err(CgpdmError::InvalidCoupling { m, r, value: v })
        }
    }

    fn check_columns(&self) -> Result<(), CgpdmError> {
        for r in 0..self.n_parts {
            if (0..self.n_parts).all(|m| self.ln_variance[m * self.n_parts + r].is_none()) {
                return Err(CgpdmError::AllExpertsCut { r });
            }
        }
        Ok(())
    }

    fn check_pair(&self, m: usize, r: usize) -> Result<(), CgpdmError> {
        for index in [m, r] {
            if index >= self.n_parts {
                return Err(CgpdmError::PartIndex {
                    index,
                    n_parts: self.n_parts,
                });
            }
        }
        Ok(())
    }

    /// Number of parts M.
    pub fn n_parts(&self) -> usize {
        self.n_parts
    }

    /// ln σ²_{m,r}, or `None` if expert m is cut out of part r. Panics on an index ≥ M
    /// (programmer error; see [`Couplings::variance`] for the checked form).
    pub fn ln_variance(&self, m: usize, r: usize) -> Option<f64> {
        self.ln_variance[m * self.n_parts + r]
    }

    /// Sets ln σ²_{m,r} of an active expert (used by the optimiser; the value must be finite).
    pub(crate) fn set_ln_active(&mut self, m: usize, r: usize, ln_var: f64) {
        let slot = &mut self.ln_variance[m * self.n_parts + r];
        debug_assert!(slot.is_some());
        *slot = Some(ln_var);
    }

    /// σ²_{m,r} (`f64::INFINITY` if cut).
    ///
    /// # Errors
    /// [`CgpdmError::PartIndex`] on an index ≥ M.
    pub fn variance(&self, m: usize, r: usize) -> Result<f64, CgpdmError> {
        self.check_pair(m, r)?;
        Ok(self.ln_variance(m, r).map_or(f64::INFINITY, f64::exp))
    }

    /// Whether expert m takes part in the dynamics of part r (σ²_{m,r} < ∞).
    pub fn is_active(&self, m: usize, r: usize) -> bool {
        self.ln_variance(m, r).is_some()
    }

    /// Sets σ²_{m,r}; `f64::INFINITY` cuts expert m out of part r.
    ///
    /// # Errors
    /// An index out of range, a value that is not positive (or NaN), or a cut that would leave
    /// part r without any expert ([`CgpdmError::AllExpertsCut`]); on error nothing changes.
    pub fn set_variance(&mut self, m: usize, r: usize, variance: f64) -> Result<(), CgpdmError> {
        self.check_pair(m, r)?;
        let new = Self::checked_ln(m, r, variance)?;
        let old = self.ln_variance[m * self.n_parts + r];
        self.ln_variance[m * self.n_parts + r] = new;
        if new.is_none() {
            if let Err(e) = self.check_columns() {
                self.ln_variance[m * self.n_parts + r] = old;
                return Err(e);
            }
        }
        Ok(())
    }

    /// ln σ_r², the log of the total product-of-experts variance of part r (eqn. 6),
    /// computed as −ln Σ_m exp(−ln σ²_{m,r}) over the active experts (log-sum-exp, stable).
    pub fn ln_poe_variance(&self, r: usize) -> f64 {
        let n = self.n_parts;
        let min_ln = (0..n)
            .filter_map(|m| self.ln_variance[m * n + r])
            .fold(f64::INFINITY, f64::min);
        let s: f64 = (0..n)
            .filter_map(|m| self.ln_variance[m * n + r])
            .map(|l| (min_ln - l).exp())
            .sum();
        min_ln - s.ln()
    }

    /// σ_r² = (Σ_m σ_{m,r}⁻²)⁻¹ (eqn. 6).
    pub fn poe_variance(&self, r: usize) -> f64 {
        self.ln_poe_variance(r).exp()
    }

    /// The expert weight ρ_{m,r} = σ_r²/σ²_{m,r} ∈ [0, 1] (0 for a cut expert; Σ_m ρ_{m,r} = 1).
    /// It is the weight of expert m's prediction in the PoE mean of eqn. 7.
    pub fn weight(&self, m: usize, r: usize) -> f64 {
        self.ln_variance(m, r)
            .map_or(0.0, |l| (self.ln_poe_variance(r) - l).exp())
    }

    /// ln c_{m,r} = ln a_r + 2 ln σ_r² − 2 ln σ²_{m,r}, the log of the factor a_r σ_r⁴/σ⁴_{m,r}
    /// that scales k_{m,r} in eqns. 8-9 (a_r the dynamics gain, 1 in the paper); `None` for a
    /// cut expert.
    pub fn ln_factor(&self, m: usize, r: usize) -> Option<f64> {
        let lr = self.ln_poe_variance(r);
        let g = self.ln_gain[r];
        self.ln_variance(m, r).map(|l| g + 2.0 * (lr - l))
    }

    /// The relative coupling σ²_{r,r}/σ²_{m,r} of Fig. 3 (row m drives column r; the diagonal is 1;
    /// larger means stronger coupling). Conventions where a variance is infinite: a cut expert
    /// (σ²_{m,r} = ∞) gives 0; a finite expert into a part whose own expert is cut
    /// (σ²_{r,r} = ∞) gives `f64::INFINITY`.
    pub fn relative(&self, m: usize, r: usize) -> f64 {
        match (self.ln_variance(r, r), self.ln_variance(m, r)) {
            (_, None) => 0.0,
            (None, Some(_)) => f64::INFINITY,
            (Some(lrr), Some(lmr)) => (lrr - lmr).exp(),
        }
    }

    /// The matrix of [`Couplings::relative`]: `out[m][r]` = σ²_{r,r}/σ²_{m,r}.
    pub fn relative_matrix(&self) -> Vec<Vec<f64>> {
        (0..self.n_parts)
            .map(|m| (0..self.n_parts).map(|r| self.relative(m, r)).collect())
            .collect()
    }

    /// The matrix of variances: `out[m][r]` = σ²_{m,r} (`f64::INFINITY` where cut).
    pub fn variance_matrix(&self) -> Vec<Vec<f64>> {
        (0..self.n_parts)
            .map(|m| {
                (0..self.n_parts)
                    .map(|r| self.ln_variance(m, r).map_or(f64::INFINITY, f64::exp))
                    .collect()
            })
            .collect()
    }

    /// The matrix of weights: `out[m][r]` = ρ_{m,r} = σ_r²/σ²_{m,r} (columns add up to 1).
    pub fn weight_matrix(&self) -> Vec<Vec<f64>> {
        (0..self.n_parts)
            .map(|m| (0..self.n_parts).map(|r| self.weight(m, r)).collect())
            .collect()
    }

    /// Chain rule from the PoE kernel's own log parameters to the log coupling variances of
    /// column r.
    ///
    /// Given g_w = ∂L/∂ln σ_r² (the kernel's white variance) and g_m = ∂L/∂ln c_{m,r} (the
    /// kernel's fixed factors; 0 for cut experts), *adds* into `out[k·M + r]` (an M×M row-major
    /// matrix), for every active k,
    ///
    /// ```text
    /// ∂L/∂ln σ²_{k,r} = ρ_k g_w + Σ_m g_m (2ρ_k − 2δ_{mk}),
    /// ```
    ///
    /// since ∂ln σ_r²/∂ln σ²_{k,r} = ρ_k and ∂ln c_m/∂ln σ²_{k,r} = 2ρ_k − 2δ_{mk}
    /// (ρ_k = σ_r²/σ²_{k,r}); and, when `out` has M² + M entries and the gains are learned,
    /// ∂L/∂ln a_r = Σ_m g_m into `out[M² + r]` (a fixed gain is not read from the parameter
    /// vector, so its place gets nothing: the objective does not depend on it).
    pub fn backprop_column(&self, r: usize, d_ln_poe: f64, d_ln_factor: &[f64], out: &mut [f64]) {
        let n = self.n_parts;
        let lr = self.ln_poe_variance(r);
        let g_sum: f64 = (0..n)
            .filter(|&m| self.is_active(m, r))
            .map(|m| d_ln_factor[m])
            .sum();
        for k in 0..n {
            if let Some(lk) = self.ln_variance(k, r) {
                let rho = (lr - lk).exp();
                out[k * n + r] += rho * d_ln_poe + 2.0 * rho * g_sum - 2.0 * d_ln_factor[k];
            }
        }
        if self.gain_learned && out.len() >= n * n + n {
            out[n * n + r] += g_sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poe_variance_is_harmonic_combination() {
        let c = Couplings::from_variances(&[vec![0.5, 2.0], vec![1.5, f64::INFINITY]]).unwrap();
        let want0 = 1.0 / (1.0 / 0.5 + 1.0 / 1.5);
        assert!((c.poe_variance(0) - want0).abs() < 1e-14);
        assert!((c.poe_variance(1) - 2.0).abs() < 1e-14);
        let w: f64 = (0..2).map(|m| c.weight(m, 0)).sum();
        assert!((w - 1.0).abs() < 1e-14);
        assert_eq!(c.weight(1, 1), 0.0);
        assert_eq!(c.relative(1, 1), 0.0);
        assert_eq!(c.relative(0, 1), f64::INFINITY);
        assert!((c.relative(1, 0) - 0.5 / 1.5).abs() < 1e-14);
        // ln c = 2 ln ρ
        let lf = c.ln_factor(0, 0).unwrap();
        assert!((lf - 2.0 * c.weight(0, 0).ln()).abs() < 1e-14);
    }

    #[test]
    fn cutting_every_expert_is_refused_and_changes_nothing() {
        let mut c = Couplings::uniform(2, 1.0).unwrap();
        c.set_variance(0, 1, f64::INFINITY).unwrap();
        let before = c.clone();
        let e = c.set_variance(1, 1, f64::INFINITY).unwrap_err();
        assert!(matches!(e, CgpdmError::AllExpertsCut { r: 1 }));
        assert_eq!(c, before);
        assert!(c.set_variance(0, 0, -1.0).is_err());
        assert!(c.set_variance(0, 0, f64::NAN).is_err());
        assert!(c.set_variance(2, 0, 1.0).is_err());
    }

    #[test]
    fn column_chain_rule_matches_finite_differences() {
        // L(ln σ²) = a ln σ_r² + Σ_m b_m ln c_m, whose derivative backprop_column must give.
        let mut c = Couplings::from_variances(&[
            vec![0.3, 1.0, 2.0],
            vec![0.7, f64::INFINITY, 0.2],
            vec![1.1, 0.4, 0.9],
        ])
        .unwrap();
        let (a, b) = (0.7, [0.3, -1.2, 2.5]);
        for r in 0..3 {
            let f = |c: &Couplings| {
                let mut v = a * c.ln_poe_variance(r);
                for (m, bm) in b.iter().enumerate() {
                    if let Some(l) = c.ln_factor(m, r) {
                        v += bm * l;
                    }
                }
                v
            };
            let mut g9 = [0.0; 9];
            c.backprop_column(r, a, &b, &mut g9);
            let g: Vec<f64> = (0..3).map(|k| g9[k * 3 + r]).collect();
            for (k, &gk) in g.iter().enumerate() {
                let Some(l0) = c.ln_variance(k, r) else {
                    continue;
                };
                let h = 1e-6;
                c.set_ln_active(k, r, l0 + h);
                let fp = f(&c);
                c.set_ln_active(k, r, l0 - h);
                let fm = f(&c);
                c.set_ln_active(k, r, l0);
                let fd = (fp - fm) / (2.0 * h);
                assert!((fd - gk).abs() < 1e-8, "r={r} k={k}: fd {fd} vs {gk}");
            }
        }
    }
}
