//! Benettin's QR method for the Lyapunov spectrum of a [`Map`] (see the
//! [module documentation](super)).

use faer::{Mat, MatMut};

use super::{Map, StabilityError, check_start};

/// Settings of [`lyapunov_spectrum`].
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovOptions {
    /// Steps b run before counting (state and tangent frame both evolve).
    pub burn_in: usize,
    /// Steps n counted.
    pub steps: usize,
    /// Blocks B the counted steps are split into for the error estimate (2 ≤ B ≤ n).
    pub blocks: usize,
    /// The trajectory diverges when ‖s‖₂ passes this bound (> 0; ∞ for no bound: then only a
    /// non-finite state counts as divergence).
    pub max_norm: f64,
}

impl Default for LyapunovOptions {
    /// b = 1000, n = 10⁴, B = 10, bound 10⁶.
    fn default() -> Self {
        Self {
            burn_in: 1000,
            steps: 10_000,
            blocks: 10,
            max_norm: 1e6,
        }
    }
}

impl LyapunovOptions {
    /// `steps` counted steps after `burn_in`, the other settings as [`Default`].
    pub fn new(burn_in: usize, steps: usize) -> Self {
        Self {
            burn_in,
            steps,
            ..Self::default()
        }
    }

    pub(crate) fn check(&self) -> Result<(), StabilityError> {
        let bad = |name, reason: String| Err(StabilityError::InvalidSetting { name, reason });
        if self.blocks < 2 || self.blocks > self.steps {
            return bad(
                "blocks",
                format!(
                    "{} blocks for {} steps: need 2 ≤ blocks ≤ steps",
                    self.blocks, self.steps
                ),
            );
        }
        if self.max_norm.is_nan() || self.max_norm <= 0.0 {
            return bad("max_norm", format!("{} is not positive", self.max_norm));
        }
        Ok(())
    }
}

/// The Lyapunov spectrum of a trajectory, with the error estimate and what the trajectory did.
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovSpectrum {
    /// λ_1 ≥ … ≥ λ_n, per frame (per second after [`LyapunovSpectrum::per_second`]).
    pub exponents: Vec<f64>,
    /// The error of each exponent (same order): s.d. of the B block estimates / √B.
    pub errors: Vec<f64>,
    /// The frame rate the exponents were converted with (`None`: per frame).
    pub frame_rate: Option<f64>,
    /// Steps counted (n).
    pub steps: usize,
    /// Blocks (B).
    pub blocks: usize,
    /// The state after the last step.
    pub final_state: Vec<f64>,
    /// The amplitude of the motion over the last block: (Σ_c var(s_c))^½.
    pub amplitude: f64,
    /// The same amplitude over the first counted block (after the burn-in).
    pub first_amplitude: f64,
    /// |mean state| over the last block.
    pub mean_norm: f64,
    /// The largest ‖s‖₂ of the run (burn-in included).
    pub max_state_norm: f64,
}

impl LyapunovSpectrum {
    /// The sum Σ_i λ_i (the mean of ln |det J| along the trajectory).
    pub fn sum(&self) -> f64 {
        self.exponents.iter().sum()
    }

    /// The largest exponent λ_1.
    pub fn largest(&self) -> f64 {
        self.exponents.first().copied().unwrap_or(f64::NEG_INFINITY)
    }

    /// The spectrum per second, λ_i · `frame_rate` (errors alike), for exponents per frame.
    ///
    /// # Errors
    /// [`StabilityError::InvalidSetting`] for a frame rate that is not positive and finite, or
    /// a spectrum already converted.
    pub fn per_second(&self, frame_rate: f64) -> Result<Self, StabilityError> {
        if !(frame_rate.is_finite() && frame_rate > 0.0) {
            return Err(StabilityError::InvalidSetting {
                name: "frame_rate",
                reason: format!("{frame_rate} is not positive and finite"),
            });
        }
        if self.frame_rate.is_some() {
            return Err(StabilityError::InvalidSetting {
                name: "frame_rate",
                reason: "the spectrum is already per second".to_string(),
            });
        }
        let mut out = self.clone();
        out.exponents.iter_mut().for_each(|v| *v *= frame_rate);
        out.errors.iter_mut().for_each(|v| *v *= frame_rate);
        out.frame_rate = Some(frame_rate);
        Ok(out)
    }
}

/// A map's [`StabilityError::NonFinite`] (which does not know the iteration) at step `k`.
pub(super) fn at_step(e: StabilityError, k: usize) -> StabilityError {
    match e {
        StabilityError::NonFinite { what, .. } => StabilityError::NonFinite { what, step: k },
        e => e,
    }
}

/// Evaluates J(s) into `jac` and checks it is finite; `step` labels the errors.
pub(super) fn finite_jacobian<M: Map + ?Sized>(
    map: &M,
    s: &[f64],
    mut jac: MatMut<'_, f64>,
    step: usize,
) -> Result<(), StabilityError> {
    map.jacobian(s, jac.as_mut())
        .map_err(|e| at_step(e, step))?;
    for j in 0..jac.ncols() {
        if jac.as_ref().col(j).iter().any(|v| !v.is_finite()) {
            return Err(StabilityError::NonFinite {
                what: "Jacobian",
                step,
            });
        }
    }
    Ok(())
}

/// One step `next` = F(s) of a trajectory bounded by `max_norm`, returning ‖next‖₂: a
/// non-finite value (returned by the map, or reported by it as [`StabilityError::NonFinite`])
/// or a norm past the bound is [`StabilityError::Diverged`] at step `k + 1`.
pub(super) fn bounded_step<M: Map + ?Sized>(
    map: &M,
    s: &[f64],
    next: &mut [f64],
    k: usize,
    max_norm: f64,
) -> Result<f64, StabilityError> {
    match map.step(s, next) {
        Err(StabilityError::NonFinite { .. }) => {
            return Err(StabilityError::Diverged {
                step: k + 1,
                norm: f64::NAN,
            });
        }
        r => r?,
    }
    let nn = norm(next);
    if !(nn.is_finite() && nn <= max_norm) {
        return Err(StabilityError::Diverged {
            step: k + 1,
            norm: nn,
        });
    }
    Ok(nn)
}

/// The Euclidean norm ‖v‖₂.
pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// One QR step in place: the columns of `y` (n×n, column-major) are orthonormalised by
/// modified Gram-Schmidt with one re-orthogonalisation pass, and `log_r[j]` = ln R_jj.
fn orthonormalise(
    y: &mut [f64],
    n: usize,
    log_r: &mut [f64],
    step: usize,
) -> Result<(), StabilityError> {
    for (j, lr) in log_r.iter_mut().enumerate().take(n) {
        let (done, rest) = y.split_at_mut(j * n);
        let v = &mut rest[..n];
        for _pass in 0..2 {
            for i in 0..j {
                let qi = &done[i * n..(i + 1) * n];
                let r: f64 = qi.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(qi).for_each(|(x, q)| *x -= r * q);
            }
        }
        let nv = norm(v);
        if !(nv.is_finite() && nv > 1e-300) {
            return Err(StabilityError::DegenerateTangent { step, direction: j });
        }
        v.iter_mut().for_each(|x| *x /= nv);
        *lr = nv.ln();
    }
    Ok(())
}

/// The Lyapunov spectrum of `map` along the trajectory from `s0` by Benettin's QR method
/// (equations in the [module documentation](super)): `burn_in` steps, then `steps` counted
/// steps split into `blocks` for the error estimate. Allocation-free in the loop (apart from
/// whatever the map allocates).
///
/// # Errors
/// Invalid options or start state, a map failure, a non-finite Jacobian,
/// [`StabilityError::Diverged`] when the state becomes non-finite (the map returns a
/// non-finite value or reports one as [`StabilityError::NonFinite`]) or its norm passes
/// [`LyapunovOptions::max_norm`], and [`StabilityError::DegenerateTangent`] for a singular
/// Jacobian.
pub fn lyapunov_spectrum<M: Map + ?Sized>(
    map: &M,
    s0: &[f64],
    options: &LyapunovOptions,
) -> Result<LyapunovSpectrum, StabilityError> {
    options.check()?;
    let n = map.dim();
    check_start(s0, n)?;
    let (b_steps, n_steps, n_blocks) = (options.burn_in, options.steps, options.blocks);
    let block_len = n_steps / n_blocks;
    let block_of = |k: usize| (k / block_len).min(n_blocks - 1);
    let last_start = (n_blocks - 1) * block_len;

    let mut s = s0.to_vec();
    let mut next = vec![0.0; n];
    let mut jac = Mat::<f64>::zeros(n, n);
    let mut q = vec![0.0; n * n];
    for i in 0..n {
        q[i * n + i] = 1.0;
    }
    let mut y = vec![0.0; n * n];
    let mut log_r = vec![0.0; n];
    let mut block_sums = vec![0.0; n_blocks * n];
    let mut last_block = Welford::new(n);
    let mut first_block = Welford::new(n);
    let mut max_state_norm = norm(&s);

    for k in 0..b_steps + n_steps {
        finite_jacobian(map, &s, jac.as_mut(), k)?;
        let nn = bounded_step(map, &s, &mut next, k, options.max_norm)?;
        max_state_norm = max_state_norm.max(nn);
        // Y = J Q (column-major).
        for j in 0..n {
            let qj = &q[j * n..(j + 1) * n];
            let yj = &mut y[j * n..(j + 1) * n];
            yj.fill(0.0);
            for (l, &qlj) in qj.iter().enumerate() {
                if qlj != 0.0 {
                    for (i, yi) in yj.iter_mut().enumerate() {
                        *yi += jac[(i, l)] * qlj;
                    }
                }
            }
        }
        orthonormalise(&mut y, n, &mut log_r, k)?;
        std::mem::swap(&mut q, &mut y);
        std::mem::swap(&mut s, &mut next);
        if k >= b_steps {
            let c = k - b_steps;
            let b = block_of(c);
            for (acc, lr) in block_sums[b * n..(b + 1) * n].iter_mut().zip(&log_r) {
                *acc += lr;
            }
            if c >= last_start {
                last_block.push(&s);
            }
            if c < block_len {
                first_block.push(&s);
            }
        }
    }

    let len = |b: usize| {
        if b + 1 == n_blocks {
            n_steps - last_start
        } else {
            block_len
        }
    } as f64;
    let mut exponents = vec![0.0; n];
    let mut errors = vec![0.0; n];
    let bf = n_blocks as f64;
    for i in 0..n {
        let total: f64 = (0..n_blocks).map(|b| block_sums[b * n + i]).sum();
        let lam = total / n_steps as f64;
        let var = (0..n_blocks)
            .map(|b| (block_sums[b * n + i] / len(b) - lam).powi(2))
            .sum::<f64>()
            / (bf - 1.0);
        exponents[i] = lam;
        errors[i] = (var / bf).sqrt();
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| exponents[b].total_cmp(&exponents[a]));

    Ok(LyapunovSpectrum {
        exponents: order.iter().map(|&i| exponents[i]).collect(),
        errors: order.iter().map(|&i| errors[i]).collect(),
        frame_rate: None,
        steps: n_steps,
        blocks: n_blocks,
        amplitude: last_block.amplitude(),
        first_amplitude: first_block.amplitude(),
        mean_norm: last_block.mean_norm(),
        final_state: s,
        max_state_norm,
    })
}

/// Running mean and sum of squared deviations of a group of coordinates.
#[derive(Clone)]
pub(super) struct Welford {
    count: f64,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl Welford {
    pub(super) fn new(n: usize) -> Self {
        Self {
            count: 0.0,
            mean: vec![0.0; n],
            m2: vec![0.0; n],
        }
    }
    pub(super) fn push(&mut self, s: &[f64]) {
        self.count += 1.0;
        for ((&v, mu), q) in s.iter().zip(self.mean.iter_mut()).zip(self.m2.iter_mut()) {
            let d = v - *mu;
            *mu += d / self.count;
            *q += d * (v - *mu);
        }
    }
    pub(super) fn amplitude(&self) -> f64 {
        (self.m2.iter().sum::<f64>() / self.count).sqrt()
    }
    pub(super) fn mean_norm(&self) -> f64 {
        self.mean.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Gram-Schmidt step is a QR factorisation: QᵀQ = I and Q R = Y with
    /// R_jj = exp(log_r[j]) > 0.
    #[test]
    fn orthonormalise_is_a_qr_factorisation() {
        let n = 4;
        let y0: Vec<f64> = (0..n * n)
            .map(|k| ((k * 7 % 11) as f64 - 5.0) + if k % (n + 1) == 0 { 4.0 } else { 0.0 })
            .collect();
        let mut y = y0.clone();
        let mut log_r = vec![0.0; n];
        orthonormalise(&mut y, n, &mut log_r, 0).unwrap();
        let col = |v: &[f64], j: usize| v[j * n..(j + 1) * n].to_vec();
        for i in 0..n {
            for j in 0..n {
                let d: f64 = col(&y, i).iter().zip(col(&y, j)).map(|(a, b)| a * b).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-12);
            }
        }
        // R = Qᵀ Y0 is upper triangular with the diagonal exp(log_r).
        for (j, lr) in log_r.iter().enumerate() {
            for i in 0..n {
                let r: f64 = col(&y, i).iter().zip(col(&y0, j)).map(|(a, b)| a * b).sum();
                if i > j {
                    assert!(r.abs() < 1e-12);
                } else if i == j {
                    assert!((r - lr.exp()).abs() < 1e-12);
                }
            }
        }
        let mut zero = vec![0.0; n * n];
        assert!(matches!(
            orthonormalise(&mut zero, n, &mut log_r, 3),
            Err(StabilityError::DegenerateTangent {
                step: 3,
                direction: 0
            })
        ));
    }
}
