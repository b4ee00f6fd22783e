//! The attractor of each part, and when a part comes to rest (see the
//! [module documentation](super)).

use std::ops::Range;

use faer::MatRef;

use super::classify::decays;
use super::lyapunov::{Welford, bounded_step};
use super::{
    Attractor, ClassifyOptions, LyapunovOptions, Map, StabilityError, check_len, check_start,
};
use crate::evaluate::measures::group_sd;

/// The amplitude of a group of state coordinates J over the first and the last counted block of
/// a run (the blocks of [`super::lyapunov_spectrum`]):
///
/// ```text
/// a(J) = (Σ_{c∈J} var_t(s_c))^½        (t over the block)
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockAmplitude {
    /// a over the last block.
    pub amplitude: f64,
    /// a over the first counted block (after the burn-in).
    pub first_amplitude: f64,
    /// |mean of s_J| over the last block.
    pub mean_norm: f64,
}

impl BlockAmplitude {
    /// Whether the motion of these coordinates decays by the fixed-point rule of [`super::classify`]:
    /// a ≤ `amplitude_floor` · (1 + |mean|) or a < `decay_ratio` · a_first.
    pub fn decays(&self, options: &ClassifyOptions) -> bool {
        decays(
            self.amplitude,
            self.first_amplitude,
            self.mean_norm,
            options,
        )
    }
}

/// The amplitudes of a run: of the whole state, and of each part's coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Amplitudes {
    /// Every coordinate of the state (the amplitude [`super::LyapunovSpectrum`] reports).
    pub whole: BlockAmplitude,
    /// The coordinates of each part (the `slots` given, in order).
    pub parts: Vec<BlockAmplitude>,
}

/// The amplitudes over the first and last counted block of the trajectory s_{k+1} = F(s_k) from
/// `s0`, with the burn-in, steps and blocks of `options` (the trajectory of
/// [`super::lyapunov_spectrum`] with the same options, without its Jacobians): of the whole
/// state and of the coordinates `slots[m]` of each part m (for a [`super::DynamicsMap`], its
/// current slot [`super::DynamicsMap::slot`]).
///
/// # Errors
/// Invalid options, a start state of the wrong length or non-finite, a slot out of range, a map
/// failure, [`StabilityError::Diverged`] when the state becomes non-finite or its norm passes
/// [`LyapunovOptions::max_norm`].
pub fn block_amplitudes<M: Map + ?Sized>(
    map: &M,
    s0: &[f64],
    slots: &[Range<usize>],
    options: &LyapunovOptions,
) -> Result<Amplitudes, StabilityError> {
    options.check()?;
    let n = map.dim();
    check_start(s0, n)?;
    if let Some(bad) = slots.iter().find(|r| r.end > n || r.start >= r.end) {
        return Err(StabilityError::InvalidSetting {
            name: "slots",
            reason: format!("coordinates {bad:?} of a state of {n}"),
        });
    }
    let block_len = options.steps / options.blocks;
    let last_start = (options.blocks - 1) * block_len;
    let fresh = |len: usize| (Welford::new(len), Welford::new(len));
    let mut whole = fresh(n);
    let mut parts: Vec<_> = slots.iter().map(|r| fresh(r.len())).collect();
    let mut s = s0.to_vec();
    let mut next = vec![0.0; n];
    for k in 0..options.burn_in + options.steps {
        bounded_step(map, &s, &mut next, k, options.max_norm)?;
        std::mem::swap(&mut s, &mut next);
        let Some(c) = k.checked_sub(options.burn_in) else {
            continue;
        };
        let add = |acc: &mut Welford| acc.push(&s);
        if c < block_len {
            add(&mut whole.0);
        }
        if c >= last_start {
            add(&mut whole.1);
        }
        for (acc, r) in parts.iter_mut().zip(slots) {
            if c < block_len {
                acc.0.push(&s[r.clone()]);
            }
            if c >= last_start {
                acc.1.push(&s[r.clone()]);
            }
        }
    }
    let amp = |(first, last): &(Welford, Welford)| BlockAmplitude {
        amplitude: last.amplitude(),
        first_amplitude: first.amplitude(),
        mean_norm: last.mean_norm(),
    };
    Ok(Amplitudes {
        whole: amp(&whole),
        parts: parts.iter().map(amp).collect(),
    })
}

/// The attractor of each part, given the whole's (`whole`, from [`super::classify`]) and the
/// amplitudes of the same run (`None` when the run diverged):
///
/// * the whole diverges or is at a fixed point: every part has the whole's attractor;
/// * else part m is at a [`Attractor::FixedPoint`] when its own amplitude decays by the
///   fixed-point rule ([`BlockAmplitude::decays`]: a_m ≤ `amplitude_floor` · (1 + |mean|) or
///   a_m < `decay_ratio` · a_m,first) while the whole keeps moving, or — given its training
///   amplitude a_m,train (`training[m]`, the same amplitude of its training latents) — when it
///   has died down by `evaluate`'s rule, a_m < `died_below` · a_m,train (a part that decayed
///   within the burn-in and is only dragged along at a vanishing amplitude);
/// * otherwise part m has the whole's attractor.
///
/// # Errors
/// Invalid thresholds, or `training` not empty and not one per part.
pub fn part_attractors(
    whole: Attractor,
    amplitudes: Option<&Amplitudes>,
    training: &[Option<f64>],
    died_below: f64,
    options: &ClassifyOptions,
) -> Result<Vec<Attractor>, StabilityError> {
    options.check()?;
    if !(died_below.is_finite() && died_below >= 0.0) {
        return Err(StabilityError::InvalidSetting {
            name: "died_below",
            reason: format!("{died_below} is not finite and ≥ 0"),
        });
    }
    let Some(a) = amplitudes else {
        return Ok(Vec::new());
    };
    if !training.is_empty() {
        check_len("training amplitudes", training.len(), a.parts.len())?;
    }
    Ok(a.parts
        .iter()
        .enumerate()
        .map(|(m, p)| {
            let died = training
                .get(m)
                .copied()
                .flatten()
                .is_some_and(|t| t.is_finite() && t > 0.0 && p.amplitude < died_below * t);
            match whole {
                Attractor::Diverging | Attractor::FixedPoint => whole,
                _ if p.decays(options) || died => Attractor::FixedPoint,
                _ => whole,
            }
        })
        .collect())
}

/// The amplitude (Σ_c var_t(x_tc))^½ of a part's training latents `x` (frames × q; `None` for
/// fewer than 2 frames, as in a compact model), the reference of [`part_attractors`].
pub fn training_amplitude(x: MatRef<'_, f64>) -> Option<f64> {
    let n = x.nrows();
    if n < 2 {
        return None;
    }
    let total: f64 = (0..x.ncols())
        .map(|c| {
            let col = x.col(c);
            let mean = col.iter().sum::<f64>() / n as f64;
            col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64
        })
        .sum();
    Some(total.sqrt()).filter(|a| a.is_finite())
}

/// The running amplitude ratio of columns `cols` of a roll-out `x` (frames × columns) against
/// the training s.d. σ_train of the same columns (as `evaluate` measures a window,
/// [`group_sd`]):
///
/// ```text
/// ρ(t) = s.d.(x_{t−w+1..t}; J) / σ_train,    t = w−1, …, T−1   (the first w−1 frames: none)
/// ```
///
/// Returned for every frame t ≥ w − 1 (entry t − w + 1).
///
/// # Errors
/// A window below 2 or longer than the roll-out, a column out of range, a training s.d. that
/// is not positive and finite, a non-finite roll-out value.
pub fn running_amplitude(
    x: MatRef<'_, f64>,
    cols: &[usize],
    training_sd: f64,
    window: usize,
) -> Result<Vec<f64>, StabilityError> {
    let bad = |name, reason: String| Err(StabilityError::InvalidSetting { name, reason });
    if window < 2 || window > x.nrows() {
        return bad(
            "window",
            format!("{window} frames for a roll-out of {}", x.nrows()),
        );
    }
    if cols.is_empty() || cols.iter().any(|&c| c >= x.ncols()) {
        return bad(
            "columns",
            format!("{cols:?} of a roll-out of {} columns", x.ncols()),
        );
    }
    if !(training_sd.is_finite() && training_sd > 0.0) {
        return bad(
            "training_sd",
            format!("{training_sd} is not positive and finite"),
        );
    }
    for &c in cols {
        if x.col(c).iter().any(|v| !v.is_finite()) {
            return Err(StabilityError::NonFinite {
                what: "roll-out",
                step: 0,
            });
        }
    }
    Ok((window - 1..x.nrows())
        .map(|t| group_sd(x.subrows(t + 1 - window, window), cols) / training_sd)
        .collect())
}

/// When a part comes to rest: "after about `frames` frames".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComesToRest {
    /// The frame (counted from the roll-out's first) from which the part's running amplitude
    /// stays below the threshold.
    pub frames: f64,
    /// Whether `frames` is extrapolated from the decay rate (the roll-out ended before the
    /// amplitude fell below the threshold) rather than seen in the roll-out.
    pub extrapolated: bool,
}

/// The slowest decay [`comes_to_rest`] extrapolates: 10⁻⁴ per frame (an e-fold in 10⁴ frames).
pub const MIN_DECAY_RATE: f64 = 1e-4;

/// When the running amplitude ratio ρ (of [`running_amplitude`] with window w, so entry i is
/// frame i + w − 1) stays below `threshold` (`died_below` of `evaluate`, 0.1): the first frame
/// t* after which every ρ(t) < threshold, seen in the roll-out. If the last ρ is still at or
/// above the threshold, extrapolated from the decay rate over the last window,
///
/// ```text
/// k = ln(ρ(T−1) / ρ(T−1−w)) / w    (per frame),   t* = T−1 + ln(threshold / ρ(T−1)) / k
/// ```
///
/// and `None` when the amplitude does not decay (k > −[`MIN_DECAY_RATE`], or too short a
/// roll-out to tell).
pub fn comes_to_rest(ratio: &[f64], window: usize, threshold: f64) -> Option<ComesToRest> {
    let offset = window.saturating_sub(1);
    let last = *ratio.last()?;
    if last.is_finite() && last < threshold {
        let mut first = ratio.len() - 1;
        while first > 0 && ratio[first - 1] < threshold {
            first -= 1;
        }
        return Some(ComesToRest {
            frames: (first + offset) as f64,
            extrapolated: false,
        });
    }
    let back = ratio.len().checked_sub(1 + window.max(1))?;
    let w = (ratio.len() - 1 - back) as f64;
    let k = (last / ratio[back]).ln() / w;
    (k.is_finite() && k < -MIN_DECAY_RATE && last > 0.0 && threshold > 0.0).then(|| ComesToRest {
        frames: (ratio.len() - 1 + offset) as f64 + (threshold / last).ln() / k,
        extrapolated: true,
    })
}
