//! Latent points for new observations, the model fixed.
//!
//! Each part's observation GP is a GPLVM (eqns. 1-2), so the latent point of a new frame y* of
//! part m is the one of [`gplvm::infer`]: it minimises the negative log predictive density of
//! y*'s columns of part m plus the Gaussian prior N(0, ε² I) of the first latent points of a
//! sequence (eqn. 5, ε² = [`crate::Priors::initial_variance`]); each frame on its own, the
//! training latents, the kernels and the scales W^m held fixed. The dynamics is not used, so a
//! frame's latent point never depends on the frames after it. A dense or sparse observation GP
//! alike: the model's own fitted posterior is used. The search starts at the training latent
//! whose frame is nearest to y*; a compact model, which keeps no training frames, starts it at
//! the inducing input whose predicted frame is nearest.

use faer::{Mat, MatRef};
use gp_optim::Optimizer;

use crate::{Cgpdm, CgpdmError};

impl Cgpdm {
    /// The latent points of every part for the rows of `y` (new frames with the columns of the
    /// training data, raw, uncentred; each part reads its own columns), the model fixed: one
    /// `T × q_m` matrix per part (see the [module documentation](crate::infer)).
    ///
    /// # Errors
    /// `y` with too few columns or a non-finite value in a part's column, or an optimiser that
    /// refuses to start ([`CgpdmError::Inference`]).
    pub fn infer_latents(
        &self,
        y: MatRef<'_, f64>,
        optimizer: &Optimizer,
    ) -> Result<Vec<Mat<f64>>, CgpdmError> {
        (0..self.n_parts())
            .map(|m| self.infer_part_latents(m, y, optimizer))
            .collect()
    }

    /// The latent points of part `m` alone for the rows of `y` (as [`Cgpdm::infer_latents`]:
    /// new frames with the columns of the training data; only part m's columns are read, the
    /// others may hold anything): a `T × q_m` matrix.
    ///
    /// # Errors
    /// An unknown part, `y` without part m's columns or with a non-finite value in them, or an
    /// optimiser that refuses to start ([`CgpdmError::Inference`]).
    pub fn infer_part_latents(
        &self,
        m: usize,
        y: MatRef<'_, f64>,
        optimizer: &Optimizer,
    ) -> Result<Mat<f64>, CgpdmError> {
        let part = self.parts.get(m).ok_or_else(|| CgpdmError::InvalidPart {
            part: m,
            name: String::new(),
            reason: format!("the model has {} parts", self.n_parts()),
        })?;
        let err = |source| CgpdmError::Inference { part: m, source };
        if let Some(&c) = part.columns.iter().find(|&&c| c >= y.ncols()) {
            return Err(CgpdmError::InvalidPart {
                part: m,
                name: part.name.clone(),
                reason: format!(
                    "reads column {c}, but the new observations have {} columns",
                    y.ncols()
                ),
            });
        }
        let y_part = Mat::from_fn(y.nrows(), part.columns.len(), |i, k| {
            y[(i, part.columns[k])]
        });
        let predictor = &self.predictor.observation[m];
        let inferred = if self.compact.is_some() {
            // No training frames: start from the inducing inputs and their predictions.
            let centres = predictor.posterior().centres();
            let outputs = predictor.posterior().mean(centres).map_err(err)?;
            predictor.infer_latents(
                centres,
                outputs.as_ref(),
                self.priors.initial_variance,
                y_part.as_ref(),
                optimizer,
            )
        } else {
            predictor.infer_latents(
                part.latents.as_ref(),
                part.y.as_ref(),
                self.priors.initial_variance,
                y_part.as_ref(),
                optimizer,
            )
        };
        Ok(inferred.map_err(err)?.x)
    }
}

#[cfg(test)]
mod tests {
    use gp_optim::ScgOptions;

    use crate::{CgpdmConfig, FitOptions, PartSpec};

    use super::*;

    #[test]
    fn training_frames_reconstruct_as_well_as_their_own_latents() {
        for seed in 0..3u32 {
            let f = 0.3 + 0.02 * f64::from(seed);
            let y = Mat::from_fn(60, 4, |t, c| (t as f64 * f + c as f64).sin());
            let parts = vec![
                PartSpec::new("a", vec![0, 1, 2], 2),
                PartSpec::new("b", vec![3], 1),
            ];
            let mut model =
                Cgpdm::with_sequences(y.as_ref(), &[60], CgpdmConfig::new(parts)).unwrap();
            model.fit(&FitOptions::scg(30)).unwrap();
            let opt = Optimizer::Scg(ScgOptions {
                max_iterations: 100,
                ..ScgOptions::default()
            });
            let rows = y.subrows(10, 8);
            let x = model.infer_latents(rows, &opt).unwrap();
            assert_eq!((x[0].ncols(), x[1].ncols()), (2, 1));
            for (m, xm) in x.iter().enumerate() {
                let part = &model.parts()[m];
                let back = model.observe(m, xm.as_ref()).unwrap();
                let own = model.observe(m, part.latents().subrows(10, 8)).unwrap();
                for i in 0..8 {
                    for (k, &c) in part.columns().iter().enumerate() {
                        let e = (back[(i, k)] - rows[(i, c)]).abs();
                        let e_own = (own[(i, k)] - rows[(i, c)]).abs();
                        assert!(
                            e < e_own + 0.05,
                            "seed {seed} part {m} frame {i}: error {e}, with its own latent {e_own}"
                        );
                    }
                }
            }
            let bad = Mat::<f64>::zeros(3, 3);
            assert!(model.infer_latents(bad.as_ref(), &opt).is_err());
            let mut nan = y.subrows(0, 3).to_owned();
            nan[(1, 2)] = f64::NAN;
            assert!(matches!(
                model.infer_latents(nan.as_ref(), &opt),
                Err(CgpdmError::Inference { part: 0, .. })
            ));
        }
    }
}
