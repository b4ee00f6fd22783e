//! Contraction of a [`Map`]: the largest log-norm of its Jacobian over a region, in the
//! identity metric and in one fitted to the region, and the transverse contraction along a
//! periodic orbit (see the [module documentation](super)).
//!
//! **Log-norm.** For the discrete map s_{t+1} = F(s_t) with Jacobian J(s) and a constant
//! metric M = ΘᵀΘ (Θ invertible), the discrete-time log-norm (a rate per frame) is
//!
//! ```text
//! γ_Θ(s) = ln ‖Θ J(s) Θ⁻¹‖₂            (‖·‖₂ = the largest singular value)
//! ```
//!
//! If γ_Θ(s) ≤ γ < 0 for every s of a convex region C, then any two trajectories that stay in
//! C approach each other, in the distance ‖Θ(a − b)‖₂, at least as fast as e^γ per frame: F
//! contracts on C and every motion in C converges to one and the same fixed point. A periodic
//! motion (a walk) can therefore never pass this test: for a limit cycle the constant-metric
//! test is expected to be inconclusive, and the relevant test is the transverse one below. An
//! order-2 model's map has the shift rows of the identity in its Jacobian, so ‖J‖₂ ≥ 1 and
//! its identity log-norm is never negative; only a fitted metric can show it contracting.
//!
//! **Region.** [`training_region`]: the training latents of a model as joint lagged states
//! s_t = [x_t, …, x_{t−p+1}] (every frame t ≥ p − 1 of every training sequence, the layout of
//! [`DynamicsMap`]), plus the midpoints (s_t + s_{t+1})/2 of consecutive states of a sequence.
//! It is a sample of the region the training motion occupies, not the region itself: a
//! negative maximum over the sample is evidence of contraction there, not a proof.
//!
//! **Fitted metric.** With the region-averaged Jacobian J̄ = (1/K) Σ_k J(s_k), M solves the
//! discrete Lyapunov equation
//!
//! ```text
//! J̄ᵀ M J̄ − M = −I,     M = Σ_{k ≥ 0} (J̄ᵀ)ᵏ J̄ᵏ   ([`discrete_lyapunov`], Smith's doubling)
//! ```
//!
//! which has a positive definite solution iff the spectral radius ρ(J̄) < 1; Θ = Lᵀ from the
//! Cholesky factor M = L Lᵀ. For a linear map (J = J̄) this metric always contracts:
//! ‖Θ J̄ Θ⁻¹‖₂² = 1 − 1/λ_max(M) < 1. When ρ(J̄) ≥ 1 there is no fitted metric
//! ([`RegionContraction::fitted`] is `None`, with ρ(J̄) reported).
//!
//! **Transverse contraction** ([`transverse_contraction`]) along an orbit s_0, s_1, … of the
//! map (after a burn-in, on the attractor): with the unit chord v_t = (s_{t+1} − s_t) / ‖·‖₂
//! (the discrete tangent) and the projector P_t = I − v_t v_tᵀ onto its complement,
//!
//! ```text
//! γ⊥_t = ln ‖P_{t+1} J(s_t) P_t‖₂,      max_t γ⊥_t,   mean_t γ⊥_t
//! ```
//!
//! A maximum below 0 says the orbit attracts its neighbourhood transversally (in the identity
//! metric): a stable limit cycle. Otherwise the test is inconclusive. Along the orbit the
//! tangent is carried into the tangent (J(s_t) v_t ∥ v_{t+1} to first order), so transverse
//! perturbations evolve by the products of P_{t+1} J(s_t) P_t and the mean rate is an upper
//! bound of the largest transverse exponent (λ_2 of a limit cycle), equal to it when the
//! transverse space is one-dimensional (the Hopf map): a negative mean with a positive
//! maximum says the orbit attracts on average but not at every point. The shift rows of an
//! order-2 model weigh here too: a transverse direction in the newest slot is copied into the
//! older one unshrunk, so its transverse rate in the identity metric is in general not below 0
//! either, and the test is expected to be inconclusive for such a model (a transverse test in a
//! fitted metric would be the next step).
//!
//! **Verdict** ([`ContractionVerdict`], in this order): contracting in the identity metric
//! when its largest log-norm is < 0; else contracting in the fitted metric when that exists
//! and its largest log-norm is < 0; else transversely contracting when the transverse maximum
//! is < 0; else inconclusive, with the numbers. Every threshold is strictly < 0, without a
//! tolerance: a rate of exactly 0 (a neutral direction, as along a cycle) is inconclusive.

use std::fmt;

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::svd::{ComputeSvdVectors, svd, svd_scratch};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatRef, Par, Side};

use super::lyapunov::{bounded_step, finite_jacobian, norm};
use super::{DynamicsMap, Map, StabilityError, check_len};
use crate::Cgpdm;

/// A constant metric of the log-norm test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Metric {
    /// M = I: the Euclidean distance of the states.
    Identity,
    /// M solving J̄ᵀ M J̄ − M = −I for the region-averaged Jacobian J̄.
    Fitted,
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Metric::Identity => "identity",
            Metric::Fitted => "fitted",
        })
    }
}

/// The metric fitted to a region and the largest log-norm in it.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedMetric {
    /// M (n×n, symmetric positive definite), J̄ᵀ M J̄ − M = −I.
    pub metric: Mat<f64>,
    /// Θ (upper triangular), M = ΘᵀΘ.
    pub factor: Mat<f64>,
    /// max_s ln ‖Θ J(s) Θ⁻¹‖₂ over the region (per frame).
    pub max_log_norm: f64,
}

/// The log-norm test over a region ([`region_contraction`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionContraction {
    /// The states K of the region.
    pub points: usize,
    /// max_s ln ‖J(s)‖₂ over the region (per frame).
    pub identity_max: f64,
    /// The region-averaged Jacobian J̄.
    pub mean_jacobian: Mat<f64>,
    /// Its spectral radius ρ(J̄).
    pub mean_radius: f64,
    /// The fitted metric, `None` when ρ(J̄) ≥ 1 (or the Lyapunov equation could not be solved
    /// to precision, ρ(J̄) within rounding of 1).
    pub fitted: Option<FittedMetric>,
}

/// The transverse rates along an orbit ([`transverse_contraction`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransverseContraction {
    /// max_t γ⊥_t (per frame).
    pub max: f64,
    /// mean_t γ⊥_t (per frame; an upper bound of the largest transverse exponent).
    pub mean: f64,
    /// The points t the rates were taken at (orbit length − 2).
    pub points: usize,
}

/// What the contraction tests show (thresholds strictly < 0, see the
/// [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub enum ContractionVerdict {
    /// The largest log-norm over the region is `rate` < 0 in `metric`.
    Contracting {
        /// The metric that shows it (the identity when both do).
        metric: Metric,
        /// The largest log-norm (per frame).
        rate: f64,
    },
    /// The constant metrics do not contract, but the orbit attracts its neighbourhood: the
    /// largest transverse rate is `rate` < 0.
    TransverselyContracting {
        /// The largest transverse rate (per frame).
        rate: f64,
    },
    /// No test passed; `reason` gives the numbers in words.
    Inconclusive {
        /// Why, in words.
        reason: String,
    },
}

impl ContractionVerdict {
    /// A few words: `contracting (identity)`, `contracting (fitted)`,
    /// `transversely contracting` or `inconclusive`.
    pub fn label(&self) -> &'static str {
        match self {
            ContractionVerdict::Contracting {
                metric: Metric::Identity,
                ..
            } => "contracting (identity)",
            ContractionVerdict::Contracting {
                metric: Metric::Fitted,
                ..
            } => "contracting (fitted)",
            ContractionVerdict::TransverselyContracting { .. } => "transversely contracting",
            ContractionVerdict::Inconclusive { .. } => "inconclusive",
        }
    }
}

impl fmt::Display for ContractionVerdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ContractionVerdict::Contracting { metric, rate } => write!(
                f,
                "contracting in the {metric} metric: largest log-norm {rate:+.4} per frame"
            ),
            ContractionVerdict::TransverselyContracting { rate } => write!(
                f,
                "transversely contracting along the orbit: largest transverse rate {rate:+.4} \
                 per frame"
            ),
            ContractionVerdict::Inconclusive { reason } => write!(f, "inconclusive: {reason}"),
        }
    }
}

/// The outcome of [`contraction`].
#[derive(Debug, Clone, PartialEq)]
pub struct Contraction {
    /// The log-norm test over the region.
    pub region: RegionContraction,
    /// The transverse test along the orbit, `None` without an orbit (or one that stands still).
    pub transverse: Option<TransverseContraction>,
    /// What they show.
    pub verdict: ContractionVerdict,
}

/// The largest singular value of n×n matrices, in buffers allocated once.
struct SpectralNorm {
    s: Diag<f64>,
    stack: MemBuffer,
}

impl SpectralNorm {
    fn new(n: usize) -> Self {
        let req = svd_scratch::<f64>(
            n,
            n,
            ComputeSvdVectors::No,
            ComputeSvdVectors::No,
            Par::Seq,
            Default::default(),
        );
        Self {
            s: Diag::zeros(n),
            stack: MemBuffer::new(req),
        }
    }

    /// ‖a‖₂ of a finite matrix.
    fn norm(&mut self, a: MatRef<'_, f64>, step: usize) -> Result<f64, StabilityError> {
        if a.nrows() == 0 {
            return Ok(0.0);
        }
        svd(
            a,
            self.s.as_mut(),
            None,
            None,
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        )
        .map_err(|_| StabilityError::NonFinite {
            what: "largest singular value of the Jacobian (no convergence)",
            step,
        })?;
        Ok(self.s.column_vector()[0])
    }
}

/// Checks a set of states (rows) of width n: not empty, finite.
fn check_states(
    name: &'static str,
    states: MatRef<'_, f64>,
    n: usize,
    min_rows: usize,
) -> Result<(), StabilityError> {
    check_len(name, states.ncols(), n)?;
    if states.nrows() < min_rows {
        return Err(StabilityError::InvalidSetting {
            name,
            reason: format!("{} states: at least {min_rows} are needed", states.nrows()),
        });
    }
    for i in 0..states.nrows() {
        if states.row(i).iter().any(|v| !v.is_finite()) {
            return Err(StabilityError::NonFinite {
                what: "state of the region or orbit",
                step: i,
            });
        }
    }
    Ok(())
}

/// Copies row `i` of `states` into `out`.
fn row_into(states: MatRef<'_, f64>, i: usize, out: &mut [f64]) {
    for (o, v) in out.iter_mut().zip(states.row(i).iter()) {
        *o = *v;
    }
}

/// The spectral radius max |λ_i(a)| of a square matrix.
///
/// # Errors
/// A matrix that is not square or not finite, or an eigenvalue computation that fails.
pub fn spectral_radius(a: MatRef<'_, f64>) -> Result<f64, StabilityError> {
    check_len("matrix columns", a.ncols(), a.nrows())?;
    if (0..a.ncols()).any(|j| a.col(j).iter().any(|v| !v.is_finite())) {
        return Err(StabilityError::NonFinite {
            what: "matrix",
            step: 0,
        });
    }
    if a.nrows() == 0 {
        return Ok(0.0);
    }
    let eig = a
        .to_owned()
        .eigenvalues()
        .map_err(|_| StabilityError::NonFinite {
            what: "eigenvalues (no convergence)",
            step: 0,
        })?;
    Ok(eig.iter().map(|z| z.re.hypot(z.im)).fold(0.0, f64::max))
}

/// The solution M of the discrete Lyapunov equation aᵀ M a − M = −I, M = Σ_k (aᵀ)ᵏ aᵏ, by
/// Smith's doubling M ← M + A_kᵀ M A_k, A_{k+1} = A_k² (from M = I, A_0 = a), until the
/// increment is below 10⁻¹⁵ of M (at most 64 doublings: 2⁶⁴ terms). `None` when
/// ρ(a) ≥ 1 (no positive definite solution) or the doubling does not converge.
///
/// # Errors
/// As [`spectral_radius`].
pub fn discrete_lyapunov(a: MatRef<'_, f64>) -> Result<Option<Mat<f64>>, StabilityError> {
    if spectral_radius(a)? >= 1.0 {
        return Ok(None);
    }
    let n = a.nrows();
    let mut m = Mat::<f64>::identity(n, n);
    let mut ak = a.to_owned();
    let mut tmp = Mat::<f64>::zeros(n, n);
    let mut incr = Mat::<f64>::zeros(n, n);
    let mut sq = Mat::<f64>::zeros(n, n);
    for _ in 0..64 {
        // incr = A_kᵀ M A_k
        matmul(
            tmp.as_mut(),
            Accum::Replace,
            m.as_ref(),
            ak.as_ref(),
            1.0,
            Par::Seq,
        );
        matmul(
            incr.as_mut(),
            Accum::Replace,
            ak.transpose(),
            tmp.as_ref(),
            1.0,
            Par::Seq,
        );
        m += &incr;
        let (ni, nm) = (incr.norm_l2(), m.norm_l2());
        if !(ni.is_finite() && nm.is_finite()) {
            return Ok(None);
        }
        if ni <= 1e-15 * nm {
            let sym = Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
            return Ok(Some(sym));
        }
        matmul(
            sq.as_mut(),
            Accum::Replace,
            ak.as_ref(),
            ak.as_ref(),
            1.0,
            Par::Seq,
        );
        std::mem::swap(&mut ak, &mut sq);
    }
    Ok(None)
}

/// Θ and Θ⁻¹ with M = ΘᵀΘ, Θ = Lᵀ from the Cholesky factor M = L Lᵀ; `None` when M is not
/// positive definite.
fn metric_factor(m: MatRef<'_, f64>) -> Option<(Mat<f64>, Mat<f64>)> {
    let llt = m.llt(Side::Lower).ok()?;
    let l = llt.L();
    let n = m.nrows();
    let mut l_inv = Mat::<f64>::identity(n, n);
    solve_lower_triangular_in_place(l, l_inv.as_mut(), Par::Seq);
    Some((l.transpose().to_owned(), l_inv.transpose().to_owned()))
}

/// The log-norm test of `map` over the states `region` (rows, K × n): the largest identity
/// log-norm max ln ‖J(s)‖₂, the region-averaged Jacobian J̄, its spectral radius, and, when
/// ρ(J̄) < 1, the metric fitted by [`discrete_lyapunov`] with the largest log-norm
/// max ln ‖Θ J(s) Θ⁻¹‖₂ in it (equations in the [module documentation](self)). The Jacobians
/// are evaluated twice (once per metric), in buffers allocated once.
///
/// # Errors
/// A region of the wrong width, empty ([`StabilityError::InvalidSetting`]) or with a
/// non-finite state; a map failure; a non-finite Jacobian ([`StabilityError::NonFinite`], its
/// step the row of the region).
pub fn region_contraction<M: Map + ?Sized>(
    map: &M,
    region: MatRef<'_, f64>,
) -> Result<RegionContraction, StabilityError> {
    let n = map.dim();
    check_states("region", region, n, 1)?;
    let k = region.nrows();
    let mut s = vec![0.0; n];
    let mut jac = Mat::<f64>::zeros(n, n);
    let mut mean = Mat::<f64>::zeros(n, n);
    let mut sn = SpectralNorm::new(n);
    let mut identity_max = f64::NEG_INFINITY;
    for i in 0..k {
        row_into(region, i, &mut s);
        finite_jacobian(map, &s, jac.as_mut(), i)?;
        identity_max = identity_max.max(sn.norm(jac.as_ref(), i)?.ln());
        mean += &jac;
    }
    mean *= faer::Scale(1.0 / k as f64);
    let mean_radius = spectral_radius(mean.as_ref())?;
    let fitted = match discrete_lyapunov(mean.as_ref())? {
        Some(metric) => match metric_factor(metric.as_ref()) {
            Some((factor, factor_inv)) => {
                let mut tmp = Mat::<f64>::zeros(n, n);
                let mut b = Mat::<f64>::zeros(n, n);
                let mut max_log_norm = f64::NEG_INFINITY;
                for i in 0..k {
                    row_into(region, i, &mut s);
                    finite_jacobian(map, &s, jac.as_mut(), i)?;
                    matmul(
                        tmp.as_mut(),
                        Accum::Replace,
                        factor.as_ref(),
                        jac.as_ref(),
                        1.0,
                        Par::Seq,
                    );
                    matmul(
                        b.as_mut(),
                        Accum::Replace,
                        tmp.as_ref(),
                        factor_inv.as_ref(),
                        1.0,
                        Par::Seq,
                    );
                    max_log_norm = max_log_norm.max(sn.norm(b.as_ref(), i)?.ln());
                }
                Some(FittedMetric {
                    metric,
                    factor,
                    max_log_norm,
                })
            }
            None => None,
        },
        None => None,
    };
    Ok(RegionContraction {
        points: k,
        identity_max,
        mean_jacobian: mean,
        mean_radius,
        fitted,
    })
}

/// `steps` states of the trajectory of `map` from `s0` (rows; s0 first).
///
/// # Errors
/// An invalid start state, a map failure, [`StabilityError::Diverged`] when a state becomes
/// non-finite.
pub fn orbit<M: Map + ?Sized>(
    map: &M,
    s0: &[f64],
    steps: usize,
) -> Result<Mat<f64>, StabilityError> {
    let n = map.dim();
    super::check_start(s0, n)?;
    let mut out = Mat::<f64>::zeros(steps, n);
    let mut s = s0.to_vec();
    let mut next = vec![0.0; n];
    for t in 0..steps {
        for (c, v) in s.iter().enumerate() {
            out[(t, c)] = *v;
        }
        if t + 1 == steps {
            break;
        }
        bounded_step(map, &s, &mut next, t, f64::INFINITY)?;
        std::mem::swap(&mut s, &mut next);
    }
    Ok(out)
}

/// The unit chord (b − a)/‖b − a‖₂ into `v`; `false` when the step is below
/// 10⁻¹² (1 + ‖a‖₂) (the orbit stands still: no tangent).
fn unit_chord(a: &[f64], b: &[f64], v: &mut [f64]) -> bool {
    for ((o, x), y) in v.iter_mut().zip(a).zip(b) {
        *o = y - x;
    }
    let l = norm(v);
    if !(l.is_finite() && l > 1e-12 * (1.0 + norm(a))) {
        return false;
    }
    v.iter_mut().for_each(|x| *x /= l);
    true
}

/// The transverse rates γ⊥_t = ln ‖P_{t+1} J(s_t) P_t‖₂ along `orbit` (rows s_0, s_1, …, a
/// trajectory of `map`, at least 3 states), t = 0 … K − 3, with P_t = I − v_t v_tᵀ for the unit
/// chord v_t = (s_{t+1} − s_t)/‖·‖₂ (equations in the [module documentation](self)); their
/// maximum and mean. `None` when the orbit stands still somewhere (a step below
/// 10⁻¹² (1 + ‖s_t‖₂): a fixed point has no tangent). Buffers allocated once.
///
/// # Errors
/// An orbit of the wrong width, with fewer than 3 states
/// ([`StabilityError::InvalidSetting`]) or a non-finite state; a map failure; a non-finite
/// Jacobian.
pub fn transverse_contraction<M: Map + ?Sized>(
    map: &M,
    orbit: MatRef<'_, f64>,
) -> Result<Option<TransverseContraction>, StabilityError> {
    let n = map.dim();
    check_states("orbit", orbit, n, 3)?;
    let k = orbit.nrows();
    let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut v, mut w) = (vec![0.0; n], vec![0.0; n]);
    let (mut jv, mut u) = (vec![0.0; n], vec![0.0; n]);
    let mut jac = Mat::<f64>::zeros(n, n);
    let mut sn = SpectralNorm::new(n);
    let (mut max, mut sum) = (f64::NEG_INFINITY, 0.0);
    row_into(orbit, 0, &mut a);
    row_into(orbit, 1, &mut b);
    if !unit_chord(&a, &b, &mut v) {
        return Ok(None);
    }
    for t in 0..k - 2 {
        row_into(orbit, t + 2, &mut c);
        if !unit_chord(&b, &c, &mut w) {
            return Ok(None);
        }
        finite_jacobian(map, &a, jac.as_mut(), t)?;
        // J P_t = J − (J v) vᵀ
        for (i, o) in jv.iter_mut().enumerate() {
            *o = (0..n).map(|j| jac[(i, j)] * v[j]).sum();
        }
        for j in 0..n {
            for i in 0..n {
                jac[(i, j)] -= jv[i] * v[j];
            }
        }
        // P_{t+1} (J P_t) = (J P_t) − w (wᵀ J P_t)
        for (j, o) in u.iter_mut().enumerate() {
            *o = (0..n).map(|i| w[i] * jac[(i, j)]).sum();
        }
        for j in 0..n {
            for i in 0..n {
                jac[(i, j)] -= w[i] * u[j];
            }
        }
        let rate = sn.norm(jac.as_ref(), t)?.ln();
        max = max.max(rate);
        sum += rate;
        std::mem::swap(&mut a, &mut b);
        std::mem::swap(&mut b, &mut c);
        std::mem::swap(&mut v, &mut w);
    }
    Ok(Some(TransverseContraction {
        max,
        mean: sum / (k - 2) as f64,
        points: k - 2,
    }))
}

/// The verdict of the tests (see the [module documentation](self)).
fn verdict(
    region: &RegionContraction,
    transverse: Option<&TransverseContraction>,
) -> ContractionVerdict {
    if region.identity_max < 0.0 {
        return ContractionVerdict::Contracting {
            metric: Metric::Identity,
            rate: region.identity_max,
        };
    }
    if let Some(f) = region.fitted.as_ref().filter(|f| f.max_log_norm < 0.0) {
        return ContractionVerdict::Contracting {
            metric: Metric::Fitted,
            rate: f.max_log_norm,
        };
    }
    if let Some(t) = transverse.filter(|t| t.max < 0.0) {
        return ContractionVerdict::TransverselyContracting { rate: t.max };
    }
    let fitted = match &region.fitted {
        Some(f) => format!("{:+.4} in the fitted one", f.max_log_norm),
        None if region.mean_radius >= 1.0 => format!(
            "no fitted metric (the mean Jacobian has spectral radius {:.4}, not < 1)",
            region.mean_radius
        ),
        None => format!(
            "no fitted metric (the Lyapunov equation of the mean Jacobian, spectral radius \
             {:.4}, could not be solved to precision)",
            region.mean_radius
        ),
    };
    let transverse = match transverse {
        Some(t) => format!(
            "transverse max {:+.4} / mean {:+.4} per frame",
            t.max, t.mean
        ),
        None => "no transverse test (no limit-cycle orbit)".to_string(),
    };
    ContractionVerdict::Inconclusive {
        reason: format!(
            "largest log-norm {:+.4} per frame in the identity metric, {fitted}; {transverse}",
            region.identity_max
        ),
    }
}

/// The contraction tests of `map`: the log-norm test over `region` ([`region_contraction`]),
/// the transverse test along `orbit` when given ([`transverse_contraction`]), and the
/// verdict ([`ContractionVerdict`]).
///
/// # Errors
/// As [`region_contraction`] and [`transverse_contraction`].
pub fn contraction<M: Map + ?Sized>(
    map: &M,
    region: MatRef<'_, f64>,
    orbit: Option<MatRef<'_, f64>>,
) -> Result<Contraction, StabilityError> {
    let region = region_contraction(map, region)?;
    let transverse = match orbit {
        Some(o) => transverse_contraction(map, o)?,
        None => None,
    };
    let verdict = verdict(&region, transverse.as_ref());
    Ok(Contraction {
        region,
        transverse,
        verdict,
    })
}

/// The training latents of `model` as joint lagged states of its [`DynamicsMap`] (rows): first
/// s_t = [x_t, …, x_{t−p+1}] for every frame t ≥ p − 1 of every training sequence, in order,
/// then the midpoints (s_t + s_{t+1})/2 of consecutive states of each sequence.
///
/// # Errors
/// [`StabilityError::InvalidSetting`] for a compact model (no training latents), a model
/// without a dynamics predictor.
pub fn training_region(model: &Cgpdm) -> Result<Mat<f64>, StabilityError> {
    if model.is_compact() {
        return Err(StabilityError::InvalidSetting {
            name: "region",
            reason: "a compact model keeps no training latents".into(),
        });
    }
    let map = DynamicsMap::new(model)?;
    let p = map.order();
    let n = map.dim();
    let lengths = model.sequences().lengths();
    let per_seq: Vec<usize> = lengths.iter().map(|&l| (l + 1).saturating_sub(p)).collect();
    let states: usize = per_seq.iter().sum();
    let mids: usize = per_seq.iter().map(|&c| c.saturating_sub(1)).sum();
    let mut out = Mat::<f64>::zeros(states + mids, n);
    let mut row = 0;
    let mut mid = states;
    let mut start = 0;
    for &len in lengths {
        for (i, t) in (start + p - 1..start + len).enumerate() {
            for (m, part) in model.parts().iter().enumerate() {
                let x = part.latents();
                let block = map.block(m)?;
                let q = part.latent_dim();
                for j in 0..p {
                    for c in 0..q {
                        out[(row, block.start + j * q + c)] = x[(t - j, c)];
                    }
                }
            }
            if i > 0 {
                for c in 0..n {
                    out[(mid, c)] = 0.5 * (out[(row - 1, c)] + out[(row, c)]);
                }
                mid += 1;
            }
            row += 1;
        }
        start += len;
    }
    Ok(out)
}
