//! Amplitude and period of 600-frame mean roll-outs from the training start of a model file
//! written by `cgpdm fit`, as learned and decoupled:
//! `cargo run --release -p xtask --example rollout_amplitude -- MODEL.json [FRAMES]`.
//! Amplitude: s.d. over the last quarter (frames 450-600 of 600) over the training s.d., per
//! part (all of its columns); period: the pooled autocorrelation peak over frames 300-600 over
//! the training one.

use cgpdm::evaluate::measures::{dominant_period, group_sd};
use cgpdm::{Cgpdm, CouplingPreset, InitialState};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .ok_or("usage: rollout_amplitude MODEL.json [FRAMES]")?;
    let frames: usize = args.get(1).map_or(Ok(600), |s| s.parse())?;
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let saved = serde_json::from_value(v["model"].clone())?;
    let mut model = Cgpdm::from_saved(saved)?;
    let rel = model.learned_couplings().relative_matrix();
    println!(
        "relative couplings {rel:?} variances {:?} gains {:?}",
        model.learned_couplings().variance_matrix(),
        model.couplings().gains()
    );
    for (name, preset) in [
        ("learned", CouplingPreset::AsLearned),
        ("decoupled", CouplingPreset::Decoupled),
    ] {
        model.apply_preset(preset)?;
        let init = vec![InitialState::training_start(0); model.n_parts()];
        let out = model.rollout_mean(&init, frames)?;
        let mut line = format!("{name}:");
        for (m, part) in model.parts().iter().enumerate() {
            let y = out.observations[m].as_ref();
            let cols: Vec<usize> = (0..y.ncols()).collect();
            let train = group_sd(part.data(), &cols);
            let last = y.subrows(frames * 3 / 4, frames - frames * 3 / 4);
            let amp = group_sd(last, &cols) / train;
            let tail = y.subrows(frames / 2, frames - frames / 2);
            let p = dominant_period(tail, &cols, &[tail.nrows()]);
            let pt = dominant_period(part.data(), &cols, model.sequences().lengths());
            let ratio = match (p, pt) {
                (Some(a), Some(b)) => format!("{:.2}", a / b),
                _ => "none".into(),
            };
            line += &format!(" {} amp {amp:.2} period {ratio};", part.name());
        }
        println!("{line}");
    }
    Ok(())
}
