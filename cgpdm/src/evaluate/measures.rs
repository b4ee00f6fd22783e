//! Motion-quality measures of a roll-out against the training data of the same model.
//!
//! Every measure is taken per *column group*: each part of the model, and any named group of
//! columns the caller adds. For a group J of columns,
//!
//! ```text
//! s.d.(X; J)        = √( 1/|J| Σ_{j∈J} var_t(x_tj) )             (root-mean-square column s.d.)
//! amplitude ratio   = s.d.(roll-out window; J) / s.d.(training; J)
//! r(τ)              = Σ_j Σ_t d_tj d_(t+τ)j / #pairs(τ)  ÷  Σ_j Σ_t d_tj² / #pairs(0)   (d: centred)
//! dominant period   = the first local maximum of r after its first negative value whose height
//!                     is at least 0.8 × the highest such maximum (and above 0.3), refined by a
//!                     least-squares parabola through it and two neighbours on each side
//! period ratio      = period(roll-out window; J) / period(training; J)
//! motion died       = amplitude ratio < `died_below` (default 0.1)
//! ```
//!
//! The window is the last `window` fraction of the roll-out (default its last quarter). The
//! training statistics pool all training sequences (lagged products never cross a sequence
//! boundary). r(τ) is searched up to half the longest sequence (or window). The phase relation
//! between two parts is the cycle-mean phase error of [`super::phase`] measured on the data: each
//! part's phase plane is spanned by the first two principal components of its training columns
//! (one column: the signal's own phase plane, [`phase::SignalPhase`]); the learned relation is
//! the circular mean of the training phase difference, and the window of the cycle mean is one
//! training period of all columns together. Root drift (where the data have a root): the mean
//! height over the window minus the training mean height (data units), and the mean heading
//! rate over the window minus the training mean heading rate (radians per second).

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use super::EvalError;
use super::phase::{self, PhasePlane, SignalPhase};

/// A named group of columns (indices into the matrices the measures are given).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ColumnGroup {
    /// The group's name (a part's name, or for example `arms`).
    pub name: String,
    /// Its columns.
    pub columns: Vec<usize>,
}

impl ColumnGroup {
    /// A group named `name` of `columns`.
    pub fn new(name: impl Into<String>, columns: Vec<usize>) -> Self {
        Self {
            name: name.into(),
            columns,
        }
    }
}

/// The root's columns: its height and its heading rate (radians per frame), as
/// `io_mocap::motion` writes them (`Hips.py`, `Hips.vyaw`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RootColumns {
    /// Column of the root height.
    pub height: usize,
    /// Column of the heading change per frame (radians).
    pub heading_rate: usize,
}

/// Settings of the motion-quality measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QualitySettings {
    /// The measured window: this last fraction of the roll-out (0 < window ≤ 1; default 0.25).
    pub window: f64,
    /// A group whose amplitude ratio is below this has *died* (default 0.1).
    pub died_below: f64,
}

impl Default for QualitySettings {
    fn default() -> Self {
        Self {
            window: 0.25,
            died_below: 0.1,
        }
    }
}

impl QualitySettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// A window outside (0, 1] or a threshold that is negative or not finite.
    pub fn check(&self) -> Result<(), EvalError> {
        if !(self.window > 0.0 && self.window <= 1.0) {
            return Err(EvalError::setting(
                "window",
                format!(
                    "the measured window must be a fraction in (0, 1], got {}",
                    self.window
                ),
            ));
        }
        if !(self.died_below.is_finite() && self.died_below >= 0.0) {
            return Err(EvalError::setting(
                "died_below",
                format!("must be finite and ≥ 0, got {}", self.died_below),
            ));
        }
        Ok(())
    }
}

/// Root-mean-square column standard deviation of columns `cols` of `x` over all its rows.
pub fn group_sd(x: MatRef<'_, f64>, cols: &[usize]) -> f64 {
    let n = x.nrows();
    if n == 0 || cols.is_empty() {
        return 0.0;
    }
    let mut total = 0.0;
    for &j in cols {
        let c = x.col(j);
        let mean = (0..n).map(|i| c[i]).sum::<f64>() / n as f64;
        total += (0..n).map(|i| (c[i] - mean).powi(2)).sum::<f64>() / n as f64;
    }
    (total / cols.len() as f64).sqrt()
}

/// The pooled, normalised autocorrelation r(0..=max_lag) of columns `cols` of `x`, whose rows
/// are sequences of the given lengths (see the module documentation); r(0) = 1. Lags without
/// any pair, and every lag of a constant signal, are NaN.
pub fn autocorrelation(
    x: MatRef<'_, f64>,
    cols: &[usize],
    lengths: &[usize],
    max_lag: usize,
) -> Vec<f64> {
    let n = x.nrows();
    let means: Vec<f64> = cols
        .iter()
        .map(|&j| (0..n).map(|i| x[(i, j)]).sum::<f64>() / n.max(1) as f64)
        .collect();
    let mut num = vec![0.0; max_lag + 1];
    let mut pairs = vec![0usize; max_lag + 1];
    let mut start = 0;
    for &len in lengths {
        for (k, &j) in cols.iter().enumerate() {
            let c = x.col(j);
            for tau in 0..=max_lag.min(len.saturating_sub(1)) {
                let mut s = 0.0;
                for t in start..start + len - tau {
                    s += (c[t] - means[k]) * (c[t + tau] - means[k]);
                }
                num[tau] += s;
                pairs[tau] += len - tau;
            }
        }
        start += len;
    }
    let r0 = if pairs[0] > 0 {
        num[0] / pairs[0] as f64
    } else {
        0.0
    };
    num.iter()
        .zip(&pairs)
        .map(|(s, &p)| {
            if p == 0 || r0 <= 0.0 {
                f64::NAN
            } else {
                s / p as f64 / r0
            }
        })
        .collect()
}

/// Least height of an autocorrelation peak that counts as a period.
const MIN_PEAK: f64 = 0.3;

/// The dominant period (frames) from an autocorrelation r(0..) (see the module documentation),
/// `None` when there is no qualifying peak.
pub fn period_from_autocorrelation(r: &[f64]) -> Option<f64> {
    let first_negative = r.iter().position(|v| *v < 0.0)?;
    let peaks: Vec<usize> = (first_negative.max(1)..r.len().saturating_sub(1))
        .filter(|&t| r[t] > r[t - 1] && r[t] >= r[t + 1] && r[t] > MIN_PEAK)
        .collect();
    let highest = peaks
        .iter()
        .map(|&t| r[t])
        .fold(f64::NEG_INFINITY, f64::max);
    let t = *peaks.iter().find(|&&t| r[t] >= 0.8 * highest)?;
    // Least-squares parabola a + b u + c u² through r(t + u), u = −h..h (h = 2 where the lags
    // exist, else 1): b = Σ u r / Σ u², c = Σ (u² − ū²) r / Σ (u² − ū²)²; vertex at −b / 2c.
    let h: isize = if t >= 2 && t + 2 < r.len() { 2 } else { 1 };
    let us: Vec<isize> = (-h..=h).collect();
    let at = |u: isize| r[(t as isize + u) as usize];
    let u2_mean = us.iter().map(|u| (u * u) as f64).sum::<f64>() / us.len() as f64;
    let b = us.iter().map(|&u| u as f64 * at(u)).sum::<f64>()
        / us.iter().map(|&u| (u * u) as f64).sum::<f64>();
    let c = us
        .iter()
        .map(|&u| ((u * u) as f64 - u2_mean) * at(u))
        .sum::<f64>()
        / us.iter()
            .map(|&u| ((u * u) as f64 - u2_mean).powi(2))
            .sum::<f64>();
    let shift = if c < 0.0 { -b / (2.0 * c) } else { 0.0 };
    Some(t as f64 + shift.clamp(-1.0, 1.0))
}

/// The dominant period (frames) of columns `cols` of `x` (rows: sequences of `lengths`),
/// searching lags up to half the longest sequence.
pub fn dominant_period(x: MatRef<'_, f64>, cols: &[usize], lengths: &[usize]) -> Option<f64> {
    let longest = lengths.iter().copied().max().unwrap_or(0);
    let r = autocorrelation(x, cols, lengths, longest / 2);
    period_from_autocorrelation(&r)
}

/// The measures of one column group of a roll-out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupQuality {
    /// The group's name.
    pub name: String,
    /// s.d. over the window / training s.d.
    pub amplitude: f64,
    /// Dominant period over the window (frames), if it has one.
    pub period: Option<f64>,
    /// `period` / the training period, if both exist.
    pub period_ratio: Option<f64>,
    /// The amplitude ratio is below the threshold (false for a group constant in training,
    /// whose amplitude ratio is NaN).
    pub died: bool,
}

/// The phase relation of two parts over a roll-out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseRelation {
    /// The first part's group name.
    pub a: String,
    /// The second part's group name.
    pub b: String,
    /// Mean |cycle-mean phase error| over the window (radians), if the phase is defined there.
    pub final_error: Option<f64>,
    /// Frames until the cycle-mean phase error stays within 10% of π (`None`: never).
    pub frames_to_sync: Option<usize>,
}

/// Drift of the root over the window against the training data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RootDrift {
    /// Mean height over the window − training mean height (data units).
    pub height: f64,
    /// Mean heading rate over the window − training mean heading rate (radians per second).
    pub heading_rate: f64,
}

/// Every measure of one roll-out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Per group (the parts first, in part order, then the extra groups).
    pub groups: Vec<GroupQuality>,
    /// Per pair of parts (a before b).
    pub phase: Vec<PhaseRelation>,
    /// Root drift, where the data have a root.
    pub root: Option<RootDrift>,
}

impl Quality {
    /// Whether any group died.
    pub fn any_died(&self) -> bool {
        self.groups.iter().any(|g| g.died)
    }
}

#[derive(Debug, Clone)]
enum PartPhase {
    Plane(PhasePlane),
    Signal(SignalPhase),
}

impl PartPhase {
    fn phases(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        match self {
            PartPhase::Plane(p) => p.phases(x),
            PartPhase::Signal(s) => {
                let v: Vec<f64> = (0..x.nrows()).map(|i| x[(i, 0)]).collect();
                s.phases(&v)
            }
        }
    }
}

#[derive(Debug, Clone)]
struct GroupReference {
    group: ColumnGroup,
    sd: f64,
    period: Option<f64>,
}

#[derive(Debug, Clone)]
struct PairReference {
    a: usize,
    b: usize,
    phase_a: PartPhase,
    phase_b: PartPhase,
    relation: f64,
}

/// The training statistics the measures compare a roll-out with.
#[derive(Debug, Clone)]
pub struct QualityReference {
    settings: QualitySettings,
    n_columns: usize,
    groups: Vec<GroupReference>,
    pairs: Vec<PairReference>,
    window: usize,
    root: Option<(RootColumns, f64, f64)>,
    frame_time: f64,
}

fn columns_of(x: MatRef<'_, f64>, cols: &[usize]) -> Mat<f64> {
    Mat::from_fn(x.nrows(), cols.len(), |i, k| x[(i, cols[k])])
}

impl QualityReference {
    /// The statistics of the training data `training` (frames × columns, rows stacked from
    /// sequences of `lengths`) for the parts `parts` (their phase relations are measured) and
    /// the extra groups `groups`; `root` names the root's columns, if any; `frame_time` is in
    /// seconds.
    ///
    /// # Errors
    /// Invalid settings, lengths that do not add up to the rows, an empty group, a column out
    /// of range, a non-positive frame time, or non-finite data.
    pub fn new(
        training: MatRef<'_, f64>,
        lengths: &[usize],
        parts: &[ColumnGroup],
        groups: &[ColumnGroup],
        root: Option<RootColumns>,
        frame_time: f64,
        settings: QualitySettings,
    ) -> Result<Self, EvalError> {
        settings.check()?;
        let (n, c) = (training.nrows(), training.ncols());
        if lengths.iter().sum::<usize>() != n || lengths.contains(&0) {
            return Err(EvalError::input(
                "training data",
                format!("sequence lengths {lengths:?} do not split its {n} frames"),
            ));
        }
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(EvalError::setting(
                "frame_time",
                format!("must be a positive number of seconds, got {frame_time}"),
            ));
        }
        check_finite("training data", training)?;
        let all: Vec<usize> = (0..c).collect();
        for g in parts.iter().chain(groups) {
            if g.columns.is_empty() {
                return Err(EvalError::input(
                    format!("column group `{}`", g.name),
                    "has no columns",
                ));
            }
            if let Some(j) = g.columns.iter().find(|&&j| j >= c) {
                return Err(EvalError::input(
                    format!("column group `{}`", g.name),
                    format!("column {j} out of range ({c} columns)"),
                ));
            }
        }
        if let Some(r) = root {
            if r.height >= c || r.heading_rate >= c {
                return Err(EvalError::input(
                    "root columns",
                    format!("{r:?} out of range ({c} columns)"),
                ));
            }
        }
        let group_refs = parts
            .iter()
            .chain(groups)
            .map(|g| GroupReference {
                sd: group_sd(training, &g.columns),
                period: dominant_period(training, &g.columns, lengths),
                group: g.clone(),
            })
            .collect();
        let period_all = dominant_period(training, &all, lengths);
        let window = period_all.map_or(1, |p| p.round().max(1.0) as usize);
        let mut pairs = Vec::new();
        for a in 0..parts.len() {
            for b in a + 1..parts.len() {
                if let Some(pair) = pair_reference(training, lengths, parts, a, b, period_all) {
                    pairs.push(pair);
                }
            }
        }
        let root = root.map(|r| {
            let mean = |j: usize| (0..n).map(|i| training[(i, j)]).sum::<f64>() / n as f64;
            (r, mean(r.height), mean(r.heading_rate))
        });
        Ok(Self {
            settings,
            n_columns: c,
            groups: group_refs,
            pairs,
            window,
            root,
            frame_time,
        })
    }

    /// The training s.d. of every group (parts first).
    pub fn training_sd(&self) -> Vec<f64> {
        self.groups.iter().map(|g| g.sd).collect()
    }

    /// The training period (frames) of every group (parts first).
    pub fn training_period(&self) -> Vec<Option<f64>> {
        self.groups.iter().map(|g| g.period).collect()
    }

    /// The measures of a roll-out (frames × the training data's columns).
    ///
    /// # Errors
    /// A roll-out with other columns, with fewer than 4 frames, or with non-finite values.
    pub fn measure(&self, rollout: MatRef<'_, f64>) -> Result<Quality, EvalError> {
        if rollout.ncols() != self.n_columns || rollout.nrows() < 4 {
            return Err(EvalError::input(
                "roll-out",
                format!(
                    "{}×{} given; the measures need ≥ 4 frames of the {} training columns",
                    rollout.nrows(),
                    rollout.ncols(),
                    self.n_columns
                ),
            ));
        }
        check_finite("roll-out", rollout)?;
        let t = rollout.nrows();
        let w = ((self.settings.window * t as f64).round() as usize).clamp(2, t);
        let tail = rollout.subrows(t - w, w);
        let groups = self
            .groups
            .iter()
            .map(|g| {
                let amplitude = if g.sd > 0.0 {
                    group_sd(tail, &g.group.columns) / g.sd
                } else {
                    f64::NAN
                };
                let period = dominant_period(tail, &g.group.columns, &[w]);
                GroupQuality {
                    name: g.group.name.clone(),
                    amplitude,
                    period,
                    period_ratio: period.zip(g.period).map(|(p, q)| p / q),
                    died: amplitude < self.settings.died_below,
                }
            })
            .collect();
        let phase = self
            .pairs
            .iter()
            .map(|p| {
                let ga = &self.groups[p.a].group;
                let gb = &self.groups[p.b].group;
                let pa = p.phase_a.phases(columns_of(rollout, &ga.columns).as_ref());
                let pb = p.phase_b.phases(columns_of(rollout, &gb.columns).as_ref());
                let r = phase::analyse_phases(&pa, &pb, p.relation, self.window);
                let tail = &r.error[t - w..];
                let final_error = tail
                    .iter()
                    .all(|e| e.is_finite())
                    .then(|| tail.iter().map(|e| e.abs()).sum::<f64>() / tail.len() as f64);
                PhaseRelation {
                    a: ga.name.clone(),
                    b: gb.name.clone(),
                    final_error,
                    frames_to_sync: r.frames_to_sync,
                }
            })
            .collect();
        let root = self.root.map(|(r, h, v)| {
            let mean = |j: usize| (0..w).map(|i| tail[(i, j)]).sum::<f64>() / w as f64;
            RootDrift {
                height: mean(r.height) - h,
                heading_rate: (mean(r.heading_rate) - v) / self.frame_time,
            }
        });
        Ok(Quality {
            groups,
            phase,
            root,
        })
    }
}

/// The phase reference of parts a and b, `None` where either has no phase (a constant part).
fn pair_reference(
    training: MatRef<'_, f64>,
    lengths: &[usize],
    parts: &[ColumnGroup],
    a: usize,
    b: usize,
    period: Option<f64>,
) -> Option<PairReference> {
    let part_phase = |g: &ColumnGroup| -> Option<PartPhase> {
        let x = columns_of(training, &g.columns);
        if g.columns.len() >= 2 {
            PhasePlane::from_training(x.as_ref())
                .ok()
                .map(PartPhase::Plane)
        } else {
            let v: Vec<f64> = (0..x.nrows()).map(|i| x[(i, 0)]).collect();
            SignalPhase::from_training(&v, period?)
                .ok()
                .map(PartPhase::Signal)
        }
    };
    let phase_a = part_phase(&parts[a])?;
    let phase_b = part_phase(&parts[b])?;
    // Phases of every training sequence on its own (unwrapped within it).
    let mut diff = Vec::new();
    let mut start = 0;
    for &len in lengths {
        let xa = columns_of(training.subrows(start, len), &parts[a].columns);
        let xb = columns_of(training.subrows(start, len), &parts[b].columns);
        diff.extend(phase::phase_difference(
            &phase_a.phases(xa.as_ref()),
            &phase_b.phases(xb.as_ref()),
        ));
        start += len;
    }
    let relation = phase::circular_mean(&diff);
    relation.is_finite().then_some(PairReference {
        a,
        b,
        phase_a,
        phase_b,
        relation,
    })
}

/// An error naming the first non-finite entry of `x`.
pub(crate) fn check_finite(what: &str, x: MatRef<'_, f64>) -> Result<(), EvalError> {
    for j in 0..x.ncols() {
        let c = x.col(j);
        if let Some(i) = (0..x.nrows()).find(|&i| !c[i].is_finite()) {
            return Err(EvalError::input(
                what,
                format!("frame {i}, column {j} is not finite ({})", c[i]),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::StandardNormal;

    use super::*;

    /// Columns A_j sin(2π t / period + φ_j) + noise.
    fn sines(
        n: usize,
        period: f64,
        amps: &[f64],
        phases: &[f64],
        noise: f64,
        seed: u64,
    ) -> Mat<f64> {
        let mut rng = StdRng::seed_from_u64(seed);
        Mat::from_fn(n, amps.len(), |t, j| {
            let e: f64 = rng.sample(StandardNormal);
            amps[j] * (2.0 * PI * t as f64 / period + phases[j]).sin() + noise * e
        })
    }

    #[test]
    fn amplitude_of_sines_is_their_rms_sd() {
        // Whole periods: the s.d. of A sin is A/√2.
        let x = sines(120, 30.0, &[2.0, 1.0], &[0.0, 1.0], 0.0, 0);
        let sd = group_sd(x.as_ref(), &[0]);
        assert!((sd - 2.0 / 2f64.sqrt()).abs() < 1e-12, "{sd}");
        let both = group_sd(x.as_ref(), &[0, 1]);
        assert!(
            (both - ((4.0 + 1.0) / 4.0_f64).sqrt()).abs() < 1e-12,
            "{both}"
        );
    }

    #[test]
    fn period_of_noisy_sines_is_found_for_several_seeds() {
        for seed in 0..5 {
            for period in [12.0, 25.5, 33.0] {
                let x = sines(200, period, &[1.0, 0.7], &[0.3, 2.0], 0.3, seed);
                let p = dominant_period(x.as_ref(), &[0, 1], &[200]).unwrap();
                assert!(
                    (p - period).abs() < 0.5,
                    "seed {seed}: period {p}, expected {period}"
                );
            }
        }
        // A second harmonic of half the amplitude does not halve the period.
        let x = Mat::from_fn(200, 1, |t, _| {
            let a = 2.0 * PI * t as f64 / 30.0;
            a.sin() + 0.5 * (2.0 * a).sin()
        });
        let p = dominant_period(x.as_ref(), &[0], &[200]).unwrap();
        assert!((p - 30.0).abs() < 0.5, "{p}");
        // Pooled over two sequences of different phase: the same period.
        let a = sines(80, 20.0, &[1.0], &[0.0], 0.0, 0);
        let b = sines(70, 20.0, &[1.0], &[2.0], 0.0, 0);
        let ab = Mat::from_fn(
            150,
            1,
            |i, _| if i < 80 { a[(i, 0)] } else { b[(i - 80, 0)] },
        );
        let p = dominant_period(ab.as_ref(), &[0], &[80, 70]).unwrap();
        assert!((p - 20.0).abs() < 0.3, "{p}");
        // Pure noise and a constant have no period.
        for seed in 0..5 {
            let noise = sines(200, 30.0, &[0.0], &[0.0], 1.0, seed);
            assert_eq!(
                dominant_period(noise.as_ref(), &[0], &[200]),
                None,
                "seed {seed}"
            );
        }
        let flat = Mat::from_fn(50, 1, |_, _| 2.0);
        assert_eq!(dominant_period(flat.as_ref(), &[0], &[50]), None);
    }

    fn two_parts() -> Vec<ColumnGroup> {
        vec![
            ColumnGroup::new("a", vec![0, 1]),
            ColumnGroup::new("b", vec![2, 3]),
        ]
    }

    /// Part a: a circle of period 30; part b: the same circle `lag` radians behind.
    fn circles(
        n: usize,
        amp_a: f64,
        amp_b: f64,
        lag: impl Fn(usize) -> f64,
        period: f64,
    ) -> Mat<f64> {
        Mat::from_fn(n, 4, |t, j| {
            let w = 2.0 * PI * t as f64 / period;
            match j {
                0 => amp_a * w.cos(),
                1 => amp_a * 0.8 * w.sin(),
                2 => amp_b * (w - lag(t)).cos(),
                _ => amp_b * 0.8 * (w - lag(t)).sin(),
            }
        })
    }

    #[test]
    fn quality_of_known_roll_outs() {
        let train = circles(150, 1.0, 2.0, |_| 0.8, 30.0);
        let reference = QualityReference::new(
            train.as_ref(),
            &[150],
            &two_parts(),
            &[ColumnGroup::new("first", vec![0])],
            None,
            1.0 / 30.0,
            QualitySettings::default(),
        )
        .unwrap();
        let periods = reference.training_period();
        assert!((periods[0].unwrap() - 30.0).abs() < 0.3);
        // Half the amplitude in part a, a 20% longer period, part b 0.5 rad further behind.
        let roll = circles(400, 0.5, 2.0, |_| 1.3, 36.0);
        let q = reference.measure(roll.as_ref()).unwrap();
        assert_eq!(q.groups.len(), 3);
        assert!(
            (q.groups[0].amplitude - 0.5).abs() < 0.02,
            "{:?}",
            q.groups[0]
        );
        assert!(
            (q.groups[1].amplitude - 1.0).abs() < 0.02,
            "{:?}",
            q.groups[1]
        );
        assert_eq!(q.groups[2].name, "first");
        assert!(
            (q.groups[2].amplitude - 0.5).abs() < 0.03,
            "{:?}",
            q.groups[2]
        );
        for g in &q.groups {
            assert!((g.period_ratio.unwrap() - 1.2).abs() < 0.03, "{g:?}");
            assert!(!g.died);
        }
        let phase = &q.phase[0];
        assert_eq!((phase.a.as_str(), phase.b.as_str()), ("a", "b"));
        assert!((phase.final_error.unwrap() - 0.5).abs() < 0.05, "{phase:?}");
        assert_eq!(phase.frames_to_sync, None);
        // The learned relation itself: synchronised from the start, error ≈ 0.
        let same = circles(400, 1.0, 2.0, |_| 0.8, 30.0);
        let q = reference.measure(same.as_ref()).unwrap();
        assert!(q.phase[0].final_error.unwrap() < 0.02);
        assert_eq!(q.phase[0].frames_to_sync, Some(0));
        // A lag that decays to the learned one synchronises.
        let decaying = circles(
            400,
            1.0,
            2.0,
            |t| 0.8 + 1.5 * (-0.03 * t as f64).exp(),
            30.0,
        );
        let q = reference.measure(decaying.as_ref()).unwrap();
        let f = q.phase[0].frames_to_sync.unwrap();
        assert!(f > 30 && f < 120, "{f}");
        // A motion that fades out dies, and its phase is undefined at the end.
        let fading = Mat::from_fn(400, 4, |t, j| same[(t, j)] * (-0.02 * t as f64).exp());
        let q = reference.measure(fading.as_ref()).unwrap();
        assert!(q.groups.iter().all(|g| g.died), "{:?}", q.groups);
        assert_eq!(q.phase[0].final_error, None);
    }

    #[test]
    fn root_drift_and_noise() {
        for seed in 0..3 {
            // Columns: a sine, the root height, the heading rate (radians per frame).
            let mut train = sines(120, 30.0, &[1.0, 0.1, 0.01], &[0.0, 0.0, 0.0], 0.0, seed);
            let mut rng = StdRng::seed_from_u64(seed);
            for t in 0..120 {
                train[(t, 1)] += 90.0;
                train[(t, 2)] += 0.002 + 0.001 * rng.random::<f64>();
            }
            let reference = QualityReference::new(
                train.as_ref(),
                &[120],
                &[ColumnGroup::new("all", vec![0, 1, 2])],
                &[],
                Some(RootColumns {
                    height: 1,
                    heading_rate: 2,
                }),
                0.04,
                QualitySettings::default(),
            )
            .unwrap();
            let h_mean = (0..120).map(|t| train[(t, 1)]).sum::<f64>() / 120.0;
            let v_mean = (0..120).map(|t| train[(t, 2)]).sum::<f64>() / 120.0;
            // The roll-out sinks by 5 and turns 0.01 rad per frame faster.
            let roll = Mat::from_fn(200, 3, |t, j| match j {
                1 => h_mean - 5.0,
                2 => v_mean + 0.01,
                _ => (2.0 * PI * t as f64 / 30.0).sin(),
            });
            let q = reference.measure(roll.as_ref()).unwrap();
            let root = q.root.unwrap();
            assert!((root.height + 5.0).abs() < 1e-9, "{root:?}");
            assert!((root.heading_rate - 0.01 / 0.04).abs() < 1e-9, "{root:?}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let train = circles(60, 1.0, 1.0, |_| 0.0, 30.0);
        let parts = two_parts();
        let make = |lengths: &[usize], groups: &[ColumnGroup], ft: f64, s: QualitySettings| {
            QualityReference::new(train.as_ref(), lengths, &parts, groups, None, ft, s)
        };
        let ok = QualitySettings::default();
        assert!(make(&[50], &[], 0.1, ok).is_err());
        assert!(make(&[60], &[ColumnGroup::new("x", vec![])], 0.1, ok).is_err());
        let e = make(&[60], &[ColumnGroup::new("x", vec![7])], 0.1, ok).unwrap_err();
        assert!(e.to_string().contains("column 7"), "{e}");
        assert!(make(&[60], &[], 0.0, ok).is_err());
        let bad_window = QualitySettings { window: 0.0, ..ok };
        assert!(make(&[60], &[], 0.1, bad_window).is_err());
        let r = make(&[60], &[], 0.1, ok).unwrap();
        assert!(r.measure(Mat::<f64>::zeros(10, 3).as_ref()).is_err());
        let mut nan = Mat::<f64>::zeros(10, 4);
        nan[(3, 2)] = f64::NAN;
        let e = r.measure(nan.as_ref()).unwrap_err();
        assert!(e.to_string().contains("frame 3, column 2"), "{e}");
    }
}
