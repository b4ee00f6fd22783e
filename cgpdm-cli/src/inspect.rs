//! `cgpdm inspect`.

use crate::input::{self, Kind};
use crate::modelfile;
use crate::{CliError, InspectArgs};

/// Formats a square matrix with row and column labels.
pub fn matrix_table(names: &[&str], m: &[Vec<f64>]) -> String {
    let w = names
        .iter()
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(0)
        .max(9);
    let mut out = format!("{:w$}", "");
    for n in names {
        out.push_str(&format!("  {n:>w$}"));
    }
    out.push('\n');
    for (name, row) in names.iter().zip(m) {
        out.push_str(&format!("{name:w$}"));
        for v in row {
            let s = if *v == 0.0 {
                "0".to_string()
            } else if !v.is_finite() {
                "inf".to_string()
            } else if (1e-3..1e5).contains(&v.abs()) {
                format!("{v:.4}")
            } else {
                format!("{v:.3e}")
            };
            out.push_str(&format!("  {s:>w$}"));
        }
        out.push('\n');
    }
    out
}

/// Runs `cgpdm inspect`.
pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let loaded = modelfile::load(&args.model)?;
    let (file, model) = (&loaded.file, &loaded.model);
    let mut out = String::new();
    let src = &file.source;
    out.push_str(&format!(
        "model {}: CGPDM of {} {} recording(s) ({})",
        args.model.display(),
        src.files.len(),
        src.kind.kind().name(),
        src.files.join(", ")
    ));
    if src.downsample > 1 {
        out.push_str(&format!(", down-sampled by {}", src.downsample));
    }
    out.push_str(&format!(", {:.2} frames/s\n", 1.0 / src.frame_time));
    let lengths = &file.model.sequence_lengths;
    out.push_str(&format!(
        "frames: {} in {} sequence(s): {}\n",
        model.n_frames(),
        lengths.len(),
        src.sequence_names
            .iter()
            .zip(lengths)
            .enumerate()
            .map(|(i, (n, l))| format!("{i} = {n} ({l})"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    out.push_str(&format!("dynamics order: {}\n", model.order()));
    out.push_str(&format!("parts: {}\n", model.n_parts()));
    let kind = src.kind.kind();
    let names = model.columns().names();
    for part in model.parts() {
        let cols: Vec<&str> = part.columns().iter().map(|&c| names[c].as_str()).collect();
        let mut items: Vec<&str> = if kind == Kind::Csv {
            cols.clone()
        } else {
            cols.iter().map(|c| input::joint_of(c)).collect()
        };
        items.dedup();
        let term = |s: cgpdm::Sparsity| match s {
            cgpdm::Sparsity::Dense => "dense".to_string(),
            cgpdm::Sparsity::Inducing(m) => format!("sparse, {m} inducing inputs"),
        };
        out.push_str(&format!(
            "  {}: {} data dimensions, latent dimension {}, {} {}s: {}; observation term {}, \
             dynamics term {}\n",
            part.name(),
            part.data_dim(),
            part.latent_dim(),
            items.len(),
            kind.item(),
            items.join(", "),
            term(part.observation_sparsity()),
            term(part.dynamics_sparsity())
        ));
    }
    if model.is_compact() {
        out.push_str(
            "compact model: no training data (it generates, modulates and infers latents; it \
             cannot be refitted)\n",
        );
    }
    let unused = model.unused_columns();
    if !unused.is_empty() {
        out.push_str(&format!(
            "columns in no part (held at their mean): {}\n",
            unused
                .iter()
                .map(|&c| names[c].as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !model.is_compact() {
        let objective = model
            .objective()
            .map_err(|e| CliError::new(format!("objective of the loaded model: {e}")))?;
        out.push_str(&format!(
            "objective (negative log posterior): {objective:.4}\n"
        ));
    }
    if let Some(fit) = &file.fit {
        out.push_str(&format!(
            "fit: {} of at most {} SCG iterations in {:.1} s ({}), objective {:.4} -> {:.4}, {} free parameters\n",
            fit.iterations,
            fit.max_iterations,
            fit.seconds,
            fit.stop,
            fit.initial_objective,
            fit.final_objective,
            fit.free_parameters
        ));
    }
    let names: Vec<&str> = model.parts().iter().map(|p| p.name()).collect();
    out.push_str("relative coupling σ²_rr/σ²_mr (learned; row m drives column r, 0 = cut):\n");
    out.push_str(&matrix_table(
        &names,
        &model.learned_couplings().relative_matrix(),
    ));
    if model.couplings() != model.learned_couplings() {
        out.push_str("relative coupling in use (modulated):\n");
        out.push_str(&matrix_table(&names, &model.couplings().relative_matrix()));
    }
    out.push_str("coupling variances σ²_mr (learned):\n");
    out.push_str(&matrix_table(
        &names,
        &model.learned_couplings().variance_matrix(),
    ));
    if model.learned_couplings().gain_learned() {
        let gains = model.learned_couplings().gains();
        out.push_str(&format!(
            "dynamics gains a_r (learned): {}\n",
            names
                .iter()
                .zip(&gains)
                .map(|(n, a)| format!("{n} {a:.4e}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    match model.coupling_intervals() {
        Ok(intervals) if !intervals.is_empty() => {
            out.push_str(
                "95 % intervals of the relative couplings (Laplace in ln σ², conditional on the \
                 fitted latents and kernels):\n",
            );
            for i in intervals {
                let range = if i.identified {
                    format!(
                        "[{:.3e}, {:.3e}] (ln s.d. {:.2})",
                        i.lower, i.upper, i.ln_sd
                    )
                } else {
                    "not identified (the objective is flat in this direction)".to_string()
                };
                out.push_str(&format!(
                    "  {} -> {}: {:.3e} {range}\n",
                    names[i.from], names[i.to], i.relative
                ));
            }
        }
        Ok(_) => {}
        Err(e) => out.push_str(&format!("coupling intervals: not computed ({e})\n")),
    }
    print!("{out}");
    Ok(())
}
