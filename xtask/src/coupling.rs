//! The coupling-validity suite: multi-part time series built with a known answer (which part
//! drives which, and how strongly), learned by a CGPDM, and the learned relative couplings
//! σ²_{r,r}/σ²_{m,r} held against the expected category.
//!
//! Every part is a 2-D state s^m_t (an oscillation), observed through a fixed random linear map
//! into 6 channels (entries N(0, ½), drawn from the seed) with i.i.d. Gaussian observation
//! noise of s.d. `noise`. The systems ([`System`]) and their answers ([`Expected`]):
//!
//! | system | dynamics | expected |
//! |---|---|---|
//! | `independent` | θ^A_t = 2πt/20 + φ_A, θ^B_t = 2πt/32.4 + φ_B, s = (cos θ, sin θ) | weak |
//! | `equal-periods` | θ^m_{t+1} = θ^m_t + 2π/25 + η^m_t, η ~ N(0, 0.05²) independent per part | weak |
//! | `lagged-copy` | A as `equal-periods`, s^B_t = s^A_{t−5} | A → B directed |
//! | `lagged-copy-clean` | the same without phase noise | strong (at least one way) |
//! | `kuramoto-one-way` | θ^B_{t+1} = θ^B_t + ω_B + K sin(θ^A_t − θ^B_t) + η^B, K = 0.3, η ~ N(0, 0.08²) | A → B directed |
//! | `kuramoto-both` | the same term in both parts | strong |
//! | `linear-cross` | A: phase oscillator with phase noise 0.05; s^B_{t+1} = 0.95 R(2π/32.4) s^B_t + 0.3 s^A_t + e, e ~ N(0, 0.05² I) | A → B directed |
//! | `nonlinear-drive` | the same with 0.3 tanh(2 s^A_t) in place of 0.3 s^A_t | A → B directed |
//! | `toy-a`, `toy-b` | Fig. 3 of the paper (three parts of three channels, 50 steps, noise 0.1) | all weak; E–F strong, D weak |
//!
//! Categories (for the pair m, r of parts): **weak**: both relative couplings m → r and r → m
//! ≤ 0.05; **strong**: the larger of the two ≥ 0.3; **directed** leader → follower: leader →
//! follower ≥ 0.1 and ≥ 3× follower → leader.
//!
//! What the relative coupling means: in the product of experts of eqn. 7, expert m predicts
//! part r with variance σ²_{m,r}, and the experts' predictions are averaged with weights
//! ρ_{m,r} = σ_r²/σ²_{m,r}. So σ²_{r,r}/σ²_{m,r} = ρ_{m,r}/ρ_{r,r} is the weight of part m's
//! expert against part r's own: how much of part r's next state the model takes from part m's
//! past. For the lagged copy with phase noise s.d. η and lag L (order-2 dynamics), part B's own
//! past predicts its next phase up to one step of noise (variance η²) and part A's recent past
//! up to L − 1 steps (variance (L − 1)η²): the precision-weighted combination is σ²_BB/σ²_AB =
//! 1/(L − 1) = 0.25 for L = 5, and A's past gains nothing from B's (B → A ≈ 0).

use std::f64::consts::PI;
use std::fmt;

use faer::Mat;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use cgpdm::{Cgpdm, CgpdmConfig, CgpdmError, CouplingInterval, FitOptions, PartSpec};

use crate::toy::{TOY_STEPS, ToyRow, toy_data};

/// Channels per part of the two-part systems.
pub const CHANNELS: usize = 6;
/// Lag of the `lagged-copy` systems, in frames.
pub const LAG: usize = 5;

/// A system of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum System {
    /// Two independent clean oscillators of incommensurate periods (20 and 32.4 frames).
    Independent,
    /// Two oscillators of equal period (25) with independent phase noise (s.d. 0.05 rad/frame).
    EqualPeriods,
    /// B copies A five frames later; A has phase noise 0.05.
    LaggedCopy,
    /// B copies A five frames later; no phase noise.
    LaggedCopyClean,
    /// Phase oscillators, A drives B through sin(θ_A − θ_B).
    KuramotoOneWay,
    /// Phase oscillators coupled both ways.
    KuramotoBoth,
    /// A drives a damped linear oscillator B through a linear cross term.
    LinearCross,
    /// A drives B through tanh.
    NonlinearDrive,
    /// Fig. 3, left row (three parts, all frequencies different).
    ToyA,
    /// Fig. 3, right row (E and F of the same frequency).
    ToyB,
}

impl System {
    /// Every system, in the order of the tables.
    pub const ALL: [System; 10] = [
        System::Independent,
        System::EqualPeriods,
        System::LaggedCopy,
        System::LaggedCopyClean,
        System::KuramotoOneWay,
        System::KuramotoBoth,
        System::LinearCross,
        System::NonlinearDrive,
        System::ToyA,
        System::ToyB,
    ];

    /// The short name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            System::Independent => "independent",
            System::EqualPeriods => "equal-periods",
            System::LaggedCopy => "lagged-copy",
            System::LaggedCopyClean => "lagged-copy-clean",
            System::KuramotoOneWay => "kuramoto-one-way",
            System::KuramotoBoth => "kuramoto-both",
            System::LinearCross => "linear-cross",
            System::NonlinearDrive => "nonlinear-drive",
            System::ToyA => "toy-a",
            System::ToyB => "toy-b",
        }
    }

    /// The system of a name ([`System::name`]).
    ///
    /// # Errors
    /// [`SuiteError::UnknownSystem`].
    pub fn parse(name: &str) -> Result<System, SuiteError> {
        System::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| SuiteError::UnknownSystem(name.to_string()))
    }

    /// Number of parts.
    pub fn n_parts(self) -> usize {
        match self {
            System::ToyA | System::ToyB => 3,
            _ => 2,
        }
    }

    /// Whether the system has its own fixed length and noise (the paper's toys: 50 steps,
    /// noise 0.1), ignoring the case's.
    pub fn fixed_size(self) -> bool {
        matches!(self, System::ToyA | System::ToyB)
    }

    /// The expected answer, one entry per unordered pair of parts that has one.
    pub fn expected(self) -> Vec<Expected> {
        use Category::*;
        let pair = |m, r, c| Expected { m, r, category: c };
        match self {
            System::Independent | System::EqualPeriods => vec![pair(0, 1, Weak)],
            System::LaggedCopy
            | System::KuramotoOneWay
            | System::LinearCross
            | System::NonlinearDrive => vec![pair(0, 1, Directed)],
            System::LaggedCopyClean | System::KuramotoBoth => vec![pair(0, 1, Strong)],
            System::ToyA => vec![pair(0, 1, Weak), pair(0, 2, Weak), pair(1, 2, Weak)],
            System::ToyB => vec![pair(0, 1, Weak), pair(0, 2, Weak), pair(1, 2, Strong)],
        }
    }
}

impl fmt::Display for System {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An expected coupling category.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// Both relative couplings ≤ [`WEAK_MAX`].
    Weak,
    /// The larger relative coupling ≥ [`STRONG_MIN`].
    Strong,
    /// Leader (m) → follower (r) ≥ [`DIRECTED_MIN`] and ≥ [`DIRECTED_RATIO`] × the reverse.
    Directed,
}

impl Category {
    /// The name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            Category::Weak => "weak",
            Category::Strong => "strong",
            Category::Directed => "directed",
        }
    }
}

/// The largest relative coupling that still counts as weak.
pub const WEAK_MAX: f64 = 0.05;
/// The smallest relative coupling that counts as strong.
pub const STRONG_MIN: f64 = 0.3;
/// The smallest leader → follower coupling of a directed pair.
pub const DIRECTED_MIN: f64 = 0.1;
/// The smallest ratio leader → follower over follower → leader of a directed pair.
pub const DIRECTED_RATIO: f64 = 3.0;

/// The expected category of the pair (m, r); for [`Category::Directed`], m leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expected {
    /// First part (the leader of a directed pair).
    pub m: usize,
    /// Second part (the follower of a directed pair).
    pub r: usize,
    /// The category.
    pub category: Category,
}

impl Expected {
    /// Whether a relative coupling matrix (`rel[m][r]`: m drives r) has this category.
    pub fn holds(&self, rel: &[Vec<f64>]) -> bool {
        let (mr, rm) = (rel[self.m][self.r], rel[self.r][self.m]);
        match self.category {
            Category::Weak => mr <= WEAK_MAX && rm <= WEAK_MAX,
            Category::Strong => mr.max(rm) >= STRONG_MIN,
            Category::Directed => mr >= DIRECTED_MIN && mr >= DIRECTED_RATIO * rm,
        }
    }

    /// The category that `rel` shows for this pair, in the same terms (weak, strong, directed
    /// with its direction, or "between").
    pub fn observed(&self, rel: &[Vec<f64>]) -> String {
        let (mr, rm) = (rel[self.m][self.r], rel[self.r][self.m]);
        if mr <= WEAK_MAX && rm <= WEAK_MAX {
            "weak".into()
        } else if mr >= DIRECTED_MIN && mr >= DIRECTED_RATIO * rm {
            format!("{}→{}", self.m, self.r)
        } else if rm >= DIRECTED_MIN && rm >= DIRECTED_RATIO * mr {
            format!("{}→{}", self.r, self.m)
        } else if mr.max(rm) >= STRONG_MIN {
            "strong".into()
        } else {
            "between".into()
        }
    }
}

/// Errors of the suite.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// A system name the suite does not know.
    #[error("unknown coupling-suite system '{0}' (known: {known})", known = known_systems())]
    UnknownSystem(String),
    /// A length the generator cannot use.
    #[error("coupling-suite case {system}: {frames} frames (at least 20 and at most 100000)")]
    BadLength {
        /// The system.
        system: System,
        /// The requested frames.
        frames: usize,
    },
    /// An observation noise that is negative or not finite.
    #[error("coupling-suite case {system}: observation noise {noise} (must be ≥ 0 and finite)")]
    BadNoise {
        /// The system.
        system: System,
        /// The requested noise s.d.
        noise: f64,
    },
    /// The model failed.
    #[error("coupling-suite case {case}: {source}")]
    Model {
        /// The case.
        case: String,
        /// The model error.
        #[source]
        source: Box<CgpdmError>,
    },
}

fn known_systems() -> String {
    System::ALL.map(System::name).join(", ")
}

/// One case: a system, its length, observation noise and seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// The system.
    pub system: System,
    /// Frames (ignored by the paper's toys, which have 50).
    pub frames: usize,
    /// Observation noise s.d. (ignored by the toys, which have 0.1).
    pub noise: f64,
    /// Seed of the phases, the observation map and every noise draw.
    pub seed: u64,
}

impl fmt::Display for Case {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.system.fixed_size() {
            write!(f, "{} seed {}", self.system, self.seed)
        } else {
            write!(
                f,
                "{} N={} noise={} seed {}",
                self.system, self.frames, self.noise, self.seed
            )
        }
    }
}

fn rotate(s: [f64; 2], angle: f64) -> [f64; 2] {
    let (c, si) = (angle.cos(), angle.sin());
    [c * s[0] - si * s[1], si * s[0] + c * s[1]]
}

fn normal(rng: &mut StdRng) -> f64 {
    rng.sample(StandardNormal)
}

/// The 2-D states of both parts of a two-part system (`frames` × 2 each).
fn states(system: System, frames: usize, rng: &mut StdRng) -> [Vec<[f64; 2]>; 2] {
    let circle = |th: f64| [th.cos(), th.sin()];
    let mut a = Vec::with_capacity(frames);
    let mut b = Vec::with_capacity(frames);
    let (pa, pb) = (
        rng.random::<f64>() * 2.0 * PI,
        rng.random::<f64>() * 2.0 * PI,
    );
    match system {
        System::Independent => {
            for t in 0..frames {
                let t = t as f64;
                a.push(circle(2.0 * PI * t / 20.0 + pa));
                b.push(circle(2.0 * PI * t / 32.4 + pb));
            }
        }
        System::EqualPeriods => {
            let (mut ta, mut tb) = (pa, pb);
            for _ in 0..frames {
                a.push(circle(ta));
                b.push(circle(tb));
                ta += 2.0 * PI / 25.0 + 0.05 * normal(rng);
                tb += 2.0 * PI / 25.0 + 0.05 * normal(rng);
            }
        }
        System::LaggedCopy | System::LaggedCopyClean => {
            let eta = if system == System::LaggedCopy {
                0.05
            } else {
                0.0
            };
            let mut ta = pa;
            let mut all = Vec::with_capacity(frames + LAG);
            for _ in 0..frames + LAG {
                all.push(circle(ta));
                ta += 2.0 * PI / 25.0 + eta * normal(rng);
            }
            a.extend_from_slice(&all[LAG..]);
            b.extend_from_slice(&all[..frames]);
        }
        System::KuramotoOneWay | System::KuramotoBoth => {
            let k = 0.3;
            let k_ba = if system == System::KuramotoBoth {
                k
            } else {
                0.0
            };
            let (wa, wb) = (2.0 * PI / 25.0, 2.0 * PI / 28.0);
            let (mut ta, mut tb) = (pa, pb);
            for _ in 0..frames {
                a.push(circle(ta));
                b.push(circle(tb));
                let na = ta + wa + k_ba * (tb - ta).sin() + 0.08 * normal(rng);
                let nb = tb + wb + k * (ta - tb).sin() + 0.08 * normal(rng);
                (ta, tb) = (na, nb);
            }
        }
        System::LinearCross | System::NonlinearDrive => {
            let mut ta = pa;
            let mut sb = [0.0, 0.0];
            // burn in B so that it starts on its stationary distribution
            for t in 0..frames + 100 {
                let sa = circle(ta);
                if t >= 100 {
                    a.push(sa);
                    b.push(sb);
                }
                let drive = if system == System::LinearCross {
                    sa
                } else {
                    [(2.0 * sa[0]).tanh(), (2.0 * sa[1]).tanh()]
                };
                let next = rotate(sb, 2.0 * PI / 32.4);
                sb = [
                    0.95 * next[0] + 0.3 * drive[0] + 0.05 * normal(rng),
                    0.95 * next[1] + 0.3 * drive[1] + 0.05 * normal(rng),
                ];
                ta += 2.0 * PI / 25.0 + 0.05 * normal(rng);
            }
        }
        System::ToyA | System::ToyB => unreachable!("the toys are generated by toy_data"),
    }
    [a, b]
}

/// The observations of a case (frames × 6·parts; part m has columns 6m..6m+6, or 3m..3m+3 for
/// the toys) and the parts of its model (latent dimension 2 each, as the data are 2-D
/// oscillations).
///
/// # Errors
/// [`SuiteError::BadLength`] for fewer than 20 or more than 100,000 frames,
/// [`SuiteError::BadNoise`] for a negative or non-finite noise.
pub fn generate(case: &Case) -> Result<(Mat<f64>, Vec<PartSpec>), SuiteError> {
    let system = case.system;
    if system.fixed_size() {
        let row = if system == System::ToyA {
            ToyRow::ALL_DIFFERENT
        } else {
            ToyRow::TWO_SAME
        };
        let y = toy_data(&row, TOY_STEPS, case.seed);
        let parts = (0..3)
            .map(|m| PartSpec::new(["D", "E", "F"][m], vec![3 * m, 3 * m + 1, 3 * m + 2], 2))
            .collect();
        return Ok((y, parts));
    }
    if !(20..=100_000).contains(&case.frames) {
        return Err(SuiteError::BadLength {
            system,
            frames: case.frames,
        });
    }
    if !(case.noise >= 0.0 && case.noise.is_finite()) {
        return Err(SuiteError::BadNoise {
            system,
            noise: case.noise,
        });
    }
    let mut rng = case_rng(case.seed);
    let s = states(system, case.frames, &mut rng);
    Ok(observe(&s, case.noise, &mut rng))
}

/// The random stream of a case's seed (phases, observation maps, noise).
pub fn case_rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xC0)
}

/// Observes the 2-D states of every part (each `frames` long) as the suite does: each state
/// coordinate scaled to unit RMS, mapped into [`CHANNELS`] channels by a fixed random linear
/// map (entries N(0, ½), drawn from `rng`), plus i.i.d. N(0, noise²); part m gets columns
/// 6m..6m+6 and a [`PartSpec`] named A, B, … with latent dimension 2.
pub fn observe(
    states: &[Vec<[f64; 2]>],
    noise: f64,
    rng: &mut StdRng,
) -> (Mat<f64>, Vec<PartSpec>) {
    let frames = states.first().map_or(0, Vec::len);
    let mut y = Mat::zeros(frames, states.len() * CHANNELS);
    for (m, sm) in states.iter().enumerate() {
        // unit RMS per state coordinate, so that every system has the same signal size
        let rms = (sm.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>()
            / (2.0 * sm.len() as f64))
            .sqrt()
            .max(1e-12);
        let map: Vec<[f64; 2]> = (0..CHANNELS)
            .map(|_| [normal(rng) * 0.5f64.sqrt(), normal(rng) * 0.5f64.sqrt()])
            .collect();
        for (t, v) in sm.iter().enumerate().take(frames) {
            for (c, w) in map.iter().enumerate() {
                y[(t, CHANNELS * m + c)] = (w[0] * v[0] + w[1] * v[1]) / rms + noise * normal(rng);
            }
        }
    }
    let parts = (0..states.len())
        .map(|m| {
            let name = char::from(b'A' + (m % 26) as u8).to_string();
            PartSpec::new(name, (CHANNELS * m..CHANNELS * (m + 1)).collect(), 2)
        })
        .collect();
    (y, parts)
}

/// The learned answer to one case.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// The learned relative coupling matrix (`[m][r]`: m drives r).
    pub relative: Vec<Vec<f64>>,
    /// Per expected pair: whether its category holds, and what was observed.
    pub checks: Vec<(Expected, bool, String)>,
    /// SCG iterations.
    pub iterations: usize,
    /// Whether the fit stopped by its convergence rule.
    pub converged: bool,
    /// The 95 % Laplace intervals of the relative couplings ([`Cgpdm::coupling_intervals`]).
    pub intervals: Vec<CouplingInterval>,
    /// Seconds of the fit.
    pub fit_seconds: f64,
    /// The fitted model.
    pub model: Cgpdm,
}

impl CaseResult {
    /// Whether every expected pair has its category.
    pub fn passes(&self) -> bool {
        self.checks.iter().all(|c| c.1)
    }

    /// The interval of the relative coupling m → r, if computed.
    pub fn interval(&self, m: usize, r: usize) -> Option<&CouplingInterval> {
        self.intervals.iter().find(|i| i.from == m && i.to == r)
    }

    /// Whether every expected pair's category is reachable within the 95 % intervals of its two
    /// couplings (weak: both lower ends ≤ [`WEAK_MAX`]; strong: an upper end ≥ [`STRONG_MIN`];
    /// directed: the leader's upper end ≥ [`DIRECTED_MIN`] and ≥ [`DIRECTED_RATIO`] × the
    /// follower's lower end): a case that fails its category but passes this is one the data
    /// do not decide.
    pub fn consistent_within_intervals(&self) -> bool {
        self.checks.iter().all(|(e, _, _)| {
            let (Some(a), Some(b)) = (self.interval(e.m, e.r), self.interval(e.r, e.m)) else {
                return false;
            };
            match e.category {
                Category::Weak => a.lower <= WEAK_MAX && b.lower <= WEAK_MAX,
                Category::Strong => a.upper.max(b.upper) >= STRONG_MIN,
                Category::Directed => {
                    a.upper >= DIRECTED_MIN && a.upper >= DIRECTED_RATIO * b.lower
                }
            }
        })
    }
}

/// Fits the model `config(parts)` to a case with `options` and checks the learned couplings.
///
/// # Errors
/// A bad case ([`generate`]) or a model error.
pub fn run_case(
    case: &Case,
    config: impl Fn(Vec<PartSpec>) -> CgpdmConfig,
    options: &FitOptions,
) -> Result<CaseResult, SuiteError> {
    let (y, parts) = generate(case)?;
    let wrap = |e: CgpdmError| SuiteError::Model {
        case: case.to_string(),
        source: Box::new(e),
    };
    let mut model = Cgpdm::new(y.as_ref(), config(parts)).map_err(wrap)?;
    let start = std::time::Instant::now();
    let report = model.fit(options).map_err(wrap)?;
    let fit_seconds = start.elapsed().as_secs_f64();
    let intervals = model.coupling_intervals().map_err(wrap)?;
    let relative = model.learned_couplings().relative_matrix();
    let checks = case
        .system
        .expected()
        .into_iter()
        .map(|e| (e, e.holds(&relative), e.observed(&relative)))
        .collect();
    Ok(CaseResult {
        case: *case,
        relative,
        checks,
        iterations: report.optim.iterations,
        converged: report.converged(),
        intervals,
        fit_seconds,
        model,
    })
}
