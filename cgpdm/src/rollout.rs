//! Generation: roll-outs of all parts jointly, each part from its own initial lagged state.
//!
//! At every step t ≥ p the joint lagged state z_t = [z¹_t | … | z^M_t] with
//! z^m_t = [x^m_{t-1}, …, x^m_{t-p}] is formed from the frames generated so far, and every part r
//! gets its next latent point from the PoE dynamics GP of part r (see [`crate::predict`]):
//! the mean (mean-prediction roll-out) or a draw from N(mean, var·I) (stochastic roll-out).
//! Then the observations of every part are the observation GP's mean at the generated latents.
//!
//! Because each part starts from its own state, parts can start out of phase: for example
//! part 0 from frame 0 of a training sequence and part 1 from frame 20 (the paper's phase shift).
//!
//! The couplings can also change during a roll-out ([`Cgpdm::rollout_mean_switched`]): from a
//! given frame on, the parts continue under another setting, from the state reached so far.
//!
//! **Conditional generation** ([`Cgpdm::rollout_mean_driven`]): some parts follow a given latent
//! path (say, the latents of a recorded walk's legs, from [`Cgpdm::infer_latents`]) and only
//! the others are generated, their lagged state z_t holding the driven parts' given points:
//! x^r_t = E[f_r(z_t)] for the generated parts r, x^d_t = the given path for the driven ones.

use faer::{Mat, MatRef};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use crate::{Cgpdm, CgpdmError, Couplings};

/// Where a part's roll-out starts: its first `order` latent points.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialState {
    /// The learned latents of frames `frame, …, frame + order − 1` of training sequence
    /// `sequence` (frames counted from 0 within the sequence).
    FromTraining {
        /// Training sequence index.
        sequence: usize,
        /// First frame of the initial window within the sequence.
        frame: usize,
    },
    /// Given latent points: an `order × q_m` matrix whose rows are in time order (oldest first).
    Latent(Mat<f64>),
}

impl InitialState {
    /// The start of training sequence `sequence`.
    pub fn training_start(sequence: usize) -> Self {
        Self::FromTraining { sequence, frame: 0 }
    }
}

/// A generated motion: latents and observations of every part, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Latents of each part (T × q_m); the first `order` rows are the initial state.
    pub latents: Vec<Mat<f64>>,
    /// Observation means of each part (T × D_m, data mean added back), columns in the order of
    /// the part's data columns.
    pub observations: Vec<Mat<f64>>,
}

impl Rollout {
    /// Number of frames T.
    pub fn n_frames(&self) -> usize {
        self.latents.first().map_or(0, Mat::nrows)
    }
}

enum Mode<'a, R: Rng + ?Sized> {
    Mean,
    Sample(&'a mut R),
}

impl Cgpdm {
    /// The default start of a roll-out: every part from the start of training sequence 0
    /// ([`InitialState::training_start`], one per part), as the training motion began.
    pub fn training_start(&self) -> Vec<InitialState> {
        vec![InitialState::training_start(0); self.n_parts()]
    }

    /// The initial lagged state of one part as an `order × q` matrix (oldest row first).
    ///
    /// # Errors
    /// [`CgpdmError::InvalidInitialState`] for an unknown sequence, a window that runs past the
    /// end of the sequence, or a matrix of the wrong shape or with non-finite entries.
    pub fn initial_latents(
        &self,
        part: usize,
        state: &InitialState,
    ) -> Result<Mat<f64>, CgpdmError> {
        let p = self.order;
        let q = self.part(part)?.latent_dim();
        let bad = |reason: String| CgpdmError::InvalidInitialState { part, reason };
        match state {
            InitialState::FromTraining { sequence, frame } => {
                let range = self.sequences.range(*sequence).ok_or_else(|| {
                    bad(format!(
                        "sequence {sequence} does not exist ({} sequences)",
                        self.sequences.count()
                    ))
                })?;
                if frame.saturating_add(p) > range.len() {
                    return Err(bad(format!(
                        "frames {frame}..{} run past the end of sequence {sequence} ({} frames)",
                        frame.saturating_add(p),
                        range.len()
                    )));
                }
                if self.is_compact() {
                    return self
                        .compact_start(part, *sequence, *frame)
                        .map(|x| x.to_owned())
                        .ok_or_else(|| {
                            bad(format!(
                                "a compact model keeps only the first {} latent frames of \
                                 sequence {sequence}: frames {frame}..{} are not among them",
                                self.compact_start_frames(*sequence),
                                frame + p
                            ))
                        });
                }
                let x = &self.parts[part].latents;
                Ok(Mat::from_fn(p, q, |i, j| x[(range.start + frame + i, j)]))
            }
            InitialState::Latent(m) => {
                if m.nrows() != p || m.ncols() != q {
                    return Err(bad(format!(
                        "latent state is {}x{}, expected {p}x{q}",
                        m.nrows(),
                        m.ncols()
                    )));
                }
                for j in 0..q {
                    for i in 0..p {
                        if !m[(i, j)].is_finite() {
                            return Err(bad(format!(
                                "latent state entry ({i}, {j}) is not finite"
                            )));
                        }
                    }
                }
                Ok(m.clone())
            }
        }
    }

    /// Mean-prediction roll-out of `n_frames` frames (the first `order` are the initial states,
    /// one per part), every part's next point being its PoE dynamics GP's predictive mean.
    ///
    /// # Errors
    /// Not one initial state per part, an invalid initial state, `n_frames < order`, or a
    /// kernel failure (a generated point that is not finite).
    pub fn rollout_mean(
        &self,
        initial: &[InitialState],
        n_frames: usize,
    ) -> Result<Rollout, CgpdmError> {
        self.rollout::<rand::rngs::StdRng>(initial, n_frames, Mode::Mean)
    }

    /// Stochastic roll-out: like [`Cgpdm::rollout_mean`], but every part's next point is drawn
    /// from its predictive Gaussian N(mean, var·I) with the caller's (seeded) random number
    /// generator; var = k_r(z, z) − k_r(z, Z) K_r⁻¹ k_r(Z, z) includes the PoE noise σ_r².
    ///
    /// # Errors
    /// As [`Cgpdm::rollout_mean`].
    pub fn rollout_stochastic<R: Rng + ?Sized>(
        &self,
        initial: &[InitialState],
        n_frames: usize,
        rng: &mut R,
    ) -> Result<Rollout, CgpdmError> {
        self.rollout(initial, n_frames, Mode::Sample(rng))
    }

    /// Mean-prediction roll-out whose couplings follow a schedule: `switches[i] = (frame,
    /// couplings)` means that from frame `frame` on (the frame generated from the lagged state of
    /// frames `frame − order, …, frame − 1`), every part's next point is predicted under
    /// `couplings`, until the next switch. Before the first switch the model's current couplings
    /// apply. With no switches this is [`Cgpdm::rollout_mean`] bit for bit, and the frames before
    /// the first switch are always those of [`Cgpdm::rollout_mean`].
    ///
    /// The couplings are used as by [`Cgpdm::set_couplings`] (so only the PoE kernels K_r whose
    /// column changes are refactorised, and the dynamics gains stay the model's); the model
    /// itself is left as it was: the schedule runs on a copy. A switch at a frame below `order`
    /// applies to every generated frame (the initial state is given, not generated).
    ///
    /// # Errors
    /// [`CgpdmError::InvalidSwitch`] for a switch at a frame ≥ `n_frames`, switches whose frames
    /// are not strictly increasing, or couplings for a different number of parts; a factorisation
    /// failure under a switched setting; and every error of [`Cgpdm::rollout_mean`].
    pub fn rollout_mean_switched(
        &self,
        initial: &[InitialState],
        n_frames: usize,
        switches: &[(usize, Couplings)],
    ) -> Result<Rollout, CgpdmError> {
        self.rollout_switched::<rand::rngs::StdRng>(initial, n_frames, switches, Mode::Mean)
    }

    /// Stochastic roll-out whose couplings follow a schedule: [`Cgpdm::rollout_stochastic`] with
    /// the couplings switched as in [`Cgpdm::rollout_mean_switched`]. The random numbers are
    /// drawn in the same order as by [`Cgpdm::rollout_stochastic`], so with no switches the two
    /// agree bit for bit for the same seed.
    ///
    /// # Errors
    /// As [`Cgpdm::rollout_mean_switched`].
    pub fn rollout_stochastic_switched<R: Rng + ?Sized>(
        &self,
        initial: &[InitialState],
        n_frames: usize,
        switches: &[(usize, Couplings)],
        rng: &mut R,
    ) -> Result<Rollout, CgpdmError> {
        self.rollout_switched(initial, n_frames, switches, Mode::Sample(rng))
    }

    fn rollout_switched<R: Rng + ?Sized>(
        &self,
        initial: &[InitialState],
        n_frames: usize,
        switches: &[(usize, Couplings)],
        mut mode: Mode<'_, R>,
    ) -> Result<Rollout, CgpdmError> {
        let n_parts = self.n_parts();
        for (index, (frame, couplings)) in switches.iter().enumerate() {
            let bad = |reason: String| CgpdmError::InvalidSwitch {
                index,
                frame: *frame,
                reason,
            };
            if *frame >= n_frames {
                return Err(bad(format!(
                    "the roll-out has {n_frames} frames (0..{}), so a switch must be at a frame \
                     below {n_frames}",
                    n_frames.saturating_sub(1)
                )));
            }
            if index > 0 && *frame <= switches[index - 1].0 {
                return Err(bad(format!(
                    "switches must be in strictly increasing frame order, but the one before is \
                     at frame {}",
                    switches[index - 1].0
                )));
            }
            if couplings.n_parts() != n_parts {
                return Err(bad(format!(
                    "couplings for {} parts given to a model with {n_parts} parts",
                    couplings.n_parts()
                )));
            }
        }
        let mut latents = self.start_latents(initial, n_frames)?;
        let p = self.order;
        let first = switches.first().map_or(n_frames, |s| s.0).max(p);
        let all = vec![true; n_parts];
        self.rollout_steps(&mut latents, p, first, &all, &mut mode)?;
        if !switches.is_empty() {
            let mut model = self.clone();
            for (index, (frame, couplings)) in switches.iter().enumerate() {
                model.set_couplings(couplings.clone())?;
                let from = (*frame).max(p);
                let to = switches.get(index + 1).map_or(n_frames, |s| s.0).max(p);
                model.rollout_steps(&mut latents, from, to, &all, &mut mode)?;
            }
        }
        self.observe_rollout(latents)
    }

    fn rollout<R: Rng + ?Sized>(
        &self,
        initial: &[InitialState],
        n_frames: usize,
        mut mode: Mode<'_, R>,
    ) -> Result<Rollout, CgpdmError> {
        let mut latents = self.start_latents(initial, n_frames)?;
        let all = vec![true; self.n_parts()];
        self.rollout_steps(&mut latents, self.order, n_frames, &all, &mut mode)?;
        self.observe_rollout(latents)
    }

    /// Conditional mean roll-out: the parts in `driven` follow their given latent paths
    /// (`(part, path)`, the path at least `n_frames` × q_part, finite; for a recording, its
    /// latents from [`Cgpdm::infer_latents`]) and every other part is generated from its
    /// initial state in `initial` as by [`Cgpdm::rollout_mean`], its PoE dynamics reading the
    /// driven parts' given points in the lagged state (module documentation). The driven parts'
    /// entries of `initial` are not used (their first frames are the path's); their
    /// observations are the observation GP's mean at the path. With no driven part this is
    /// [`Cgpdm::rollout_mean`] bit for bit.
    ///
    /// # Errors
    /// [`CgpdmError::InvalidDrive`] for an unknown or repeated part, a path of the wrong width,
    /// fewer than `n_frames` rows or a non-finite value; and every error of
    /// [`Cgpdm::rollout_mean`].
    pub fn rollout_mean_driven(
        &self,
        initial: &[InitialState],
        driven: &[(usize, MatRef<'_, f64>)],
        n_frames: usize,
    ) -> Result<Rollout, CgpdmError> {
        let n_parts = self.n_parts();
        let mut generate = vec![true; n_parts];
        for &(m, path) in driven {
            let bad = |reason: String| CgpdmError::InvalidDrive { part: m, reason };
            let Some(part) = self.parts.get(m) else {
                return Err(bad(format!("the model has {n_parts} parts (0..{n_parts})")));
            };
            if !generate[m] {
                return Err(bad("the part is driven twice".into()));
            }
            generate[m] = false;
            let q = part.latents.ncols();
            if path.ncols() != q {
                return Err(bad(format!(
                    "the path has {} latent dimensions, part `{}` has {q}",
                    path.ncols(),
                    part.name
                )));
            }
            if path.nrows() < n_frames {
                return Err(bad(format!(
                    "the path has {} frames, the roll-out asks for {n_frames}",
                    path.nrows()
                )));
            }
            if let Some(t) = (0..n_frames).find(|&t| (0..q).any(|c| !path[(t, c)].is_finite())) {
                return Err(bad(format!("the path is not finite at frame {t}")));
            }
        }
        let mut latents = self.start_latents(initial, n_frames)?;
        for &(m, path) in driven {
            latents[m].copy_from(path.subrows(0, n_frames));
        }
        self.rollout_steps::<rand::rngs::StdRng>(
            &mut latents,
            self.order,
            n_frames,
            &generate,
            &mut Mode::Mean,
        )?;
        self.observe_rollout(latents)
    }

    /// The latents of a roll-out of `n_frames` frames with the initial states filled in and the
    /// rest zero.
    fn start_latents(
        &self,
        initial: &[InitialState],
        n_frames: usize,
    ) -> Result<Vec<Mat<f64>>, CgpdmError> {
        let n_parts = self.n_parts();
        let p = self.order;
        if initial.len() != n_parts {
            return Err(CgpdmError::InvalidInitialState {
                part: initial.len().min(n_parts),
                reason: format!("{} initial states given for {n_parts} parts", initial.len()),
            });
        }
        if n_frames < p {
            return Err(CgpdmError::InvalidInitialState {
                part: 0,
                reason: format!("{n_frames} frames asked, but the initial state alone has {p}"),
            });
        }
        let mut latents = Vec::with_capacity(n_parts);
        for (m, state) in initial.iter().enumerate() {
            let x0 = self.initial_latents(m, state)?;
            let mut x = Mat::zeros(n_frames, x0.ncols());
            x.as_mut().subrows_mut(0, p).copy_from(x0.as_ref());
            latents.push(x);
        }
        Ok(latents)
    }

    /// Generates frames `from..to` of the parts r with `generate[r]` in `latents` (every earlier
    /// frame already filled in, `from ≥ order`; the other parts' frames are given) under this
    /// model's current couplings.
    // Part r indexes its dynamics cache, its latents and its error message together.
    #[allow(clippy::needless_range_loop)]
    fn rollout_steps<R: Rng + ?Sized>(
        &self,
        latents: &mut [Mat<f64>],
        from: usize,
        to: usize,
        generate: &[bool],
        mode: &mut Mode<'_, R>,
    ) -> Result<(), CgpdmError> {
        let n_parts = self.n_parts();
        let p = self.order;
        let pred = &self.predictor;
        let width = self.blocks.last().map_or(0, |b| b.end);
        let mut z = Mat::<f64>::zeros(1, width);
        for t in from..to {
            for (m, x) in latents.iter().enumerate() {
                let b = &self.blocks[m];
                let q = x.ncols();
                for j in 0..p {
                    for c in 0..q {
                        z[(0, b.start + j * q + c)] = x[(t - 1 - j, c)];
                    }
                }
            }
            for r in 0..n_parts {
                if !generate[r] {
                    continue;
                }
                let post = &pred.dynamics[r].posterior;
                let place = || format!("dynamics GP of part {r}");
                let (mean, std) = match &*mode {
                    Mode::Mean => (
                        post.mean(z.as_ref()).map_err(CgpdmError::term(place()))?,
                        0.0,
                    ),
                    Mode::Sample(_) => {
                        let (mean, var) = post
                            .mean_and_variance(z.as_ref())
                            .map_err(CgpdmError::term(place()))?;
                        (mean, var[0].sqrt())
                    }
                };
                for c in 0..mean.ncols() {
                    let value = match &mut *mode {
                        Mode::Mean => mean[(0, c)],
                        Mode::Sample(rng) => {
                            let e: f64 = rng.sample(StandardNormal);
                            mean[(0, c)] + std * e
                        }
                    };
                    if !value.is_finite() {
                        return Err(CgpdmError::NonFiniteRollout { part: r, frame: t });
                    }
                    latents[r][(t, c)] = value;
                }
            }
        }
        Ok(())
    }

    /// The roll-out of these latents: every part's observation means added.
    fn observe_rollout(&self, latents: Vec<Mat<f64>>) -> Result<Rollout, CgpdmError> {
        let observations = latents
            .iter()
            .enumerate()
            .map(|(m, x)| self.predictor.observe(m, x.as_ref()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Rollout {
            latents,
            observations,
        })
    }

    /// The one-step predictive mean of every part at a joint lagged state given per part as an
    /// `order × q_m` matrix (oldest row first): `out[r]` has q_r entries.
    ///
    /// # Errors
    /// States of the wrong shape, or a kernel failure.
    pub fn predict_next(&self, states: &[MatRef<'_, f64>]) -> Result<Vec<Vec<f64>>, CgpdmError> {
        let initial: Vec<InitialState> = states
            .iter()
            .map(|s| InitialState::Latent(s.to_owned()))
            .collect();
        let r = self.rollout_mean(&initial, self.order + 1)?;
        Ok(r.latents
            .iter()
            .map(|x| (0..x.ncols()).map(|c| x[(self.order, c)]).collect())
            .collect())
    }
}
