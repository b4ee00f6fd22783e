//! The pipeline shared by the walking (BVH) and treadmill (C3D) experiments: a data matrix of
//! exponential maps with named columns, split into an upper and a lower part, a two-part CGPDM
//! (3-D latents per part, RBF + linear + white dynamics, order 2) fitted jointly to convergence,
//! its coupling matrix, its latent trajectories and the spread of its couplings over seeds.

use std::time::Instant;

use cgpdm::{Cgpdm, CgpdmConfig, FitOptions, FitReport, PartSpec};
use faer::Mat;
use gp_optim::{Control, Progress};

use crate::plot::{HeatMap, LinePlot, PALETTE, Panel, Series};

/// Training data: frames × columns, stacked from one or more sequences.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Column names (`Joint.component`).
    pub names: Vec<String>,
    /// Values (frames × columns).
    pub y: Mat<f64>,
    /// Frames of each sequence, in order.
    pub lengths: Vec<usize>,
    /// Seconds per frame (after down-sampling).
    pub frame_time: f64,
    /// Part names (`upper`, `lower`).
    pub part_names: Vec<String>,
    /// Columns each part observes.
    pub part_columns: Vec<Vec<usize>>,
    /// Columns left out of the model, with the reason (they are held at their mean when a
    /// motion is generated).
    pub excluded: Vec<(String, String)>,
}

impl Dataset {
    /// Column means over all frames.
    pub fn means(&self) -> Vec<f64> {
        let n = self.y.nrows().max(1) as f64;
        (0..self.y.ncols())
            .map(|j| (0..self.y.nrows()).map(|i| self.y[(i, j)]).sum::<f64>() / n)
            .collect()
    }

    /// Standard deviation of every column over all frames.
    pub fn stds(&self) -> Vec<f64> {
        let means = self.means();
        let n = self.y.nrows().max(1) as f64;
        (0..self.y.ncols())
            .map(|j| {
                ((0..self.y.nrows())
                    .map(|i| (self.y[(i, j)] - means[j]).powi(2))
                    .sum::<f64>()
                    / n)
                    .sqrt()
            })
            .collect()
    }

    /// Removes from every part the columns whose standard deviation is below `min_std`
    /// ([`cgpdm::drop_constant_columns`]: constant channels carry nothing a GP can learn and
    /// only add to the observation noise), noting each in `excluded`.
    pub fn drop_constant_columns(&mut self, min_std: f64) -> Result<(), String> {
        let dropped =
            cgpdm::drop_constant_columns(self.y.as_ref(), &mut self.part_columns, min_std)
                .map_err(|e| format!("leaving out constant columns: {e}"))?;
        for d in dropped {
            self.excluded.push((
                self.names[d.column].clone(),
                format!("constant (s.d. {:.1e} < {min_std:.0e})", d.std),
            ));
        }
        Ok(())
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.y.nrows()
    }
}

/// The model settings of both mocap experiments.
pub fn config(ds: &Dataset, latent_dim: usize) -> CgpdmConfig {
    let parts = ds
        .part_names
        .iter()
        .zip(&ds.part_columns)
        .map(|(n, c)| PartSpec::new(n.clone(), c.clone(), latent_dim))
        .collect();
    // Default dynamics kernels: RBF + linear + white for every pair (the paper's choice), with
    // the library's default settings (fixed dynamics hyperparameters, latent-scale prior).
    CgpdmConfig::new(parts).with_order(2)
}

/// A fitted model and what the fit did.
#[derive(Debug)]
pub struct Learned {
    /// The model.
    pub model: Cgpdm,
    /// The fit's report.
    pub report: FitReport,
    /// Seconds the fit took.
    pub seconds: f64,
}

/// Builds and fits the model with `options` (the library's default: SCG until the default
/// convergence rule holds, at most `cgpdm::DEFAULT_MAX_ITERATIONS`), printing a progress line
/// every 100 iterations. With `seed`, the PCA initialisation of the latents is perturbed by
/// N(0, 0.1²) noise drawn from that seed first (for the seed-spread study).
pub fn fit(
    ds: &Dataset,
    latent_dim: usize,
    options: &FitOptions,
    seed: Option<u64>,
) -> Result<Learned, String> {
    fit_config(ds, config(ds, latent_dim), options, seed)
}

/// [`fit`] with the given model settings.
pub fn fit_config(
    ds: &Dataset,
    config: CgpdmConfig,
    options: &FitOptions,
    seed: Option<u64>,
) -> Result<Learned, String> {
    let mut model = Cgpdm::with_sequences(ds.y.as_ref(), &ds.lengths, config)
        .and_then(|m| m.with_column_names(ds.names.clone()))
        .map_err(|e| format!("building the model: {e}"))?;
    if let Some(seed) = seed {
        perturb_latents(&mut model, seed)?;
    }
    let t0 = Instant::now();
    let mut observer = |p: &Progress<'_>| {
        if p.iteration % 100 == 0 {
            eprintln!(
                "        iteration {:>4}: objective {:.3}, {:.3} s/iteration",
                p.iteration,
                p.value,
                t0.elapsed().as_secs_f64() / p.iteration.max(1) as f64
            );
        }
        Control::Continue
    };
    let report = model
        .fit_observed(options, &mut observer)
        .map_err(|e| format!("fitting the model: {e}"))?;
    Ok(Learned {
        model,
        report,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Adds N(0, 0.1²) noise (seeded) to every latent coordinate of `model`.
fn perturb_latents(model: &mut Cgpdm, seed: u64) -> Result<(), String> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut theta = model.params();
    for m in 0..model.n_parts() {
        for i in model.layout().latents(m) {
            let e: f64 = rng.sample(rand_distr::StandardNormal);
            theta[i] += 0.1 * e;
        }
    }
    model.set_params(&theta).map_err(|e| e.to_string())
}

/// Amplitude ratio and period ratio of every part of a roll-out (`cgpdm::evaluate`'s measures:
/// the last quarter of the roll-out against the part's training data, all its columns as one
/// group), formatted `amplitude (period)`.
pub fn part_quality(
    model: &Cgpdm,
    rollout: &cgpdm::Rollout,
    lengths: &[usize],
    frame_time: f64,
) -> Result<Vec<String>, String> {
    use cgpdm::evaluate::{ColumnGroup, QualityReference, QualitySettings};
    model
        .parts()
        .iter()
        .zip(&rollout.observations)
        .map(|(part, obs)| {
            let group = ColumnGroup::new(part.name(), (0..part.data_dim()).collect());
            let reference = QualityReference::new(
                part.data(),
                lengths,
                &[group],
                &[],
                None,
                frame_time,
                QualitySettings::default(),
            )
            .map_err(|e| e.to_string())?;
            let q = reference.measure(obs.as_ref()).map_err(|e| e.to_string())?;
            let g = &q.groups[0];
            Ok(format!(
                "{:.2} ({})",
                g.amplitude,
                g.period_ratio
                    .map_or("–".to_string(), |r| format!("{r:.2}"))
            ))
        })
        .collect()
}

/// The seed-spread study of a recording: the default fit from the PCA start, from five perturbed
/// starts (seeds 1-5), and once without the convergence rule for twice the iterations the
/// default fit took; per fit its iterations, why it stopped, the off-diagonal relative
/// couplings and the 600-frame mean roll-out's amplitude and period ratio per part (frames
/// 450-600, as learned and decoupled; [`part_quality`]). Returns the report rows and the spread (largest / smallest) of each
/// off-diagonal coupling over all seven fits.
pub fn seed_spread(
    ds: &Dataset,
    latent_dim: usize,
    base: &Learned,
) -> Result<(Vec<Vec<String>>, Vec<f64>), String> {
    use cgpdm::{CouplingPreset, InitialState};
    let n_parts = ds.part_names.len();
    let twice = FitOptions::scg_fixed(2 * base.report.optim.iterations.max(1));
    let mut fits: Vec<(String, Learned)> = Vec::new();
    for seed in 1..=5u64 {
        eprintln!("      seed {seed}");
        fits.push((
            format!("seed {seed}"),
            fit(ds, latent_dim, &FitOptions::default(), Some(seed))?,
        ));
    }
    eprintln!("      twice the iterations");
    fits.push((
        format!(
            "PCA start, {} iterations, no rule",
            2 * base.report.optim.iterations
        ),
        fit(ds, latent_dim, &twice, None)?,
    ));
    let mut rows = Vec::new();
    let mut offdiag: Vec<Vec<f64>> = Vec::new();
    let mut all: Vec<(&str, &Learned)> = vec![("PCA start (the fit above)", base)];
    all.extend(fits.iter().map(|(n, l)| (n.as_str(), l)));
    for (name, l) in all {
        let rel = l.model.learned_couplings().relative_matrix();
        let off: Vec<f64> = rel
            .iter()
            .enumerate()
            .flat_map(|(m, row)| {
                row.iter()
                    .enumerate()
                    .filter(move |(r, _)| *r != m)
                    .map(|(_, v)| *v)
            })
            .collect();
        let mut model = l.model.clone();
        let mut amps = Vec::new();
        for preset in [CouplingPreset::AsLearned, CouplingPreset::Decoupled] {
            model.apply_preset(preset).map_err(|e| e.to_string())?;
            let start = vec![InitialState::training_start(0); n_parts];
            let ro = model.rollout_mean(&start, 600).map_err(|e| e.to_string())?;
            amps.push(part_quality(&model, &ro, &ds.lengths, ds.frame_time)?.join(" / "));
        }
        rows.push(vec![
            name.to_string(),
            l.report.optim.iterations.to_string(),
            l.report.stop_description(),
            off.iter()
                .map(|v| crate::plot::format_number(*v))
                .collect::<Vec<_>>()
                .join(", "),
            amps[0].clone(),
            amps[1].clone(),
        ]);
        offdiag.push(off);
    }
    let spread = (0..offdiag[0].len())
        .map(|k| {
            let (lo, hi) = offdiag
                .iter()
                .map(|o| o[k])
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            hi / lo
        })
        .collect();
    Ok((rows, spread))
}

/// Writes the seed-spread study of [`seed_spread`] (its rows and spread) into `rep`: a paragraph
/// that says what was fitted and the spread of each off-diagonal coupling, then the table.
pub fn seed_spread_section(rep: &mut crate::report::Report, rows: &[Vec<String>], spread: &[f64]) {
    rep.paragraph(&format!(
        "Seed spread of the learned couplings: the same fit from five perturbed starts (PCA \
         latents plus N(0, 0.1²) noise, seeds 1-5) and once from the PCA start without the \
         rule for twice the iterations. Off-diagonal relative couplings in the order \
         upper→lower, lower→upper; amplitude ratio (period ratio) of each part's 600-frame \
         mean roll-out over frames 450-600 against its training data, upper / lower \
         (`cgpdm::evaluate` measures). Spread (largest / smallest over \
         the seven fits): upper→lower {:.1}×, lower→upper {:.1}×.",
        spread.first().copied().unwrap_or(f64::NAN),
        spread.get(1).copied().unwrap_or(f64::NAN)
    ));
    rep.table(
        &[
            "fit",
            "iterations",
            "stopped by",
            "relative couplings (u→l, l→u)",
            "amplitude (period) as learned",
            "amplitude (period) decoupled",
        ],
        rows,
    );
}

/// The coupling matrix as a heat-map panel.
pub fn coupling_panel(title: &str, names: &[String], matrix: &[Vec<f64>]) -> Panel {
    Panel::Heat(HeatMap {
        title: title.into(),
        rows: names.to_vec(),
        cols: names.to_vec(),
        values: matrix.concat(),
        x_label: "to part r".into(),
        y_label: "from part m".into(),
    })
}

/// Column `j` of `x` over rows `range`.
pub fn column(x: faer::MatRef<'_, f64>, j: usize, range: std::ops::Range<usize>) -> Vec<f64> {
    range.map(|i| x[(i, j)]).collect()
}

/// Panels of one part's latents: the (x1, x2) and (x1, x3) planes of every training sequence
/// (blue shades) and of the given roll-outs (red and further colours), and x1..x3 over time.
pub fn latent_panels(
    part: &str,
    training: faer::MatRef<'_, f64>,
    lengths: &[usize],
    generated: &[(&str, faer::MatRef<'_, f64>)],
) -> Vec<Panel> {
    let q = training.ncols();
    let mut panels = Vec::new();
    let planes: Vec<(usize, usize)> = if q >= 3 {
        vec![(0, 1), (0, 2)]
    } else {
        vec![(0, 1.min(q - 1))]
    };
    let train_colours = [
        PALETTE[0],
        plotters::style::RGBColor(100, 160, 240),
        plotters::style::RGBColor(20, 40, 120),
    ];
    let gen_colours = [PALETTE[1], PALETTE[2], PALETTE[3], PALETTE[4]];
    for (a, b) in planes {
        let mut series = Vec::new();
        let mut start = 0;
        for (s, &len) in lengths.iter().enumerate() {
            series.push(Series::xy(
                format!("training seq. {}", s + 1),
                column(training, a, start..start + len),
                column(training, b, start..start + len),
                train_colours[s % train_colours.len()],
            ));
            start += len;
        }
        for (k, (name, x)) in generated.iter().enumerate() {
            let mut s = Series::xy(
                name.to_string(),
                column(*x, a, 0..x.nrows()),
                column(*x, b, 0..x.nrows()),
                gen_colours[k % gen_colours.len()],
            );
            s.width = 1;
            series.push(s);
        }
        panels.push(Panel::Lines(LinePlot {
            title: format!("{part}: latent x{} vs x{}", a + 1, b + 1),
            x_label: format!("x{}", a + 1),
            y_label: format!("x{}", b + 1),
            series,
            ..Default::default()
        }));
    }
    let mut series = Vec::new();
    for j in 0..q {
        series.push(Series::indexed(
            format!("x{} training", j + 1),
            column(training, j, 0..training.nrows()),
            PALETTE[j % PALETTE.len()],
        ));
    }
    panels.push(Panel::Lines(LinePlot {
        title: format!("{part}: latents over training frames"),
        x_label: "frame".into(),
        y_label: "latent".into(),
        series,
        vlines: lengths
            .iter()
            .scan(0, |acc, &l| {
                *acc += l;
                Some(*acc as f64)
            })
            .take(lengths.len().saturating_sub(1))
            .collect(),
        ..Default::default()
    }));
    panels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_columns_are_dropped_and_named() {
        let y = Mat::from_fn(10, 3, |i, j| match j {
            0 => i as f64,
            1 => 2.5,
            _ => (i as f64).sin(),
        });
        let mut ds = Dataset {
            names: vec!["A.ex".into(), "B.ex".into(), "C.ex".into()],
            y,
            lengths: vec![10],
            frame_time: 0.1,
            part_names: vec!["upper".into(), "lower".into()],
            part_columns: vec![vec![0, 1], vec![2]],
            excluded: Vec::new(),
        };
        // s.d. of 0..9 is sqrt(8.25).
        assert!((ds.stds()[0] - 8.25_f64.sqrt()).abs() < 1e-12);
        ds.drop_constant_columns(1e-6).unwrap();
        assert_eq!(ds.part_columns, vec![vec![0], vec![2]]);
        assert_eq!(ds.excluded.len(), 1);
        assert_eq!(ds.excluded[0].0, "B.ex");
    }
}
