//! Conditional generation (`Cgpdm::rollout_mean_driven`): one part follows a given latent path
//! (a recording's latents, inferred through its observation GP) and the others are generated.

mod common;

use cgpdm::evaluate::dtw::{Band, dtw};
use cgpdm::faer::{Mat, MatRef};
use cgpdm::{CgpdmError, InitialState};

fn mse(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            s += (a[(i, j)] - b[(i, j)]).powi(2);
        }
    }
    s / (a.nrows() * a.ncols()) as f64
}

#[test]
fn without_a_driven_part_it_is_the_mean_roll_out_and_a_driven_part_keeps_its_path() {
    let model = common::random_model(&[3, 2], 2, &[30], 2, 4);
    let start = [
        InitialState::training_start(0),
        InitialState::FromTraining {
            sequence: 0,
            frame: 5,
        },
    ];
    assert_eq!(
        model.rollout_mean_driven(&start, &[], 25).unwrap(),
        model.rollout_mean(&start, 25).unwrap()
    );
    // Part 0 driven by its own training latents: its latents are the path, its observations
    // the observation GP's mean there; part 1 as its PoE dynamics predicts from that state.
    let path = model.parts()[0].latents().subrows(0, 25).to_owned();
    let r = model
        .rollout_mean_driven(&start, &[(0, path.as_ref())], 25)
        .unwrap();
    assert_eq!(r.latents[0], path);
    assert_eq!(r.observations[0], model.observe(0, path.as_ref()).unwrap());
    // Frame t of part 1 is the one-step prediction from the frames before it.
    for t in [2, 10, 24] {
        let states: Vec<Mat<f64>> = (0..2)
            .map(|m| r.latents[m].subrows(t - 2, 2).to_owned())
            .collect();
        let refs: Vec<MatRef<'_, f64>> = states.iter().map(|s| s.as_ref()).collect();
        let next = model.predict_next(&refs).unwrap();
        for (c, v) in next[1].iter().enumerate() {
            assert!(
                (r.latents[1][(t, c)] - v).abs() < 1e-12,
                "frame {t}, dim {c}: {} vs {v}",
                r.latents[1][(t, c)]
            );
        }
    }
}

#[test]
fn driving_a_part_by_its_recording_reproduces_the_other_parts_recording() {
    // The fitted two-part sinusoid; part b starts 10 frames out of phase. Unconditioned, both
    // parts meet somewhere between their starts; driven by part a's recording (latents
    // inferred frame by frame), b is pulled onto the recording's phase.
    let model = common::fitted_two_part_sinusoid(0.3);
    let y = common::sinusoid(0.3);
    let opt = gp_optim::Optimizer::Scg(gp_optim::ScgOptions {
        max_iterations: 100,
        ..gp_optim::ScgOptions::default()
    });
    let inferred = model.infer_latents(y.as_ref(), &opt).unwrap();
    let start = [
        InitialState::training_start(0),
        InitialState::FromTraining {
            sequence: 0,
            frame: 10,
        },
    ];
    let frames = 100;
    let driven = model
        .rollout_mean_driven(&start, &[(0, inferred[0].as_ref())], frames)
        .unwrap();
    let free = model.rollout_mean(&start, frames).unwrap();
    let target = y.subcols(2, 2).subrows(0, frames);
    // Past the first cycle (25 frames), where the pull has acted.
    let late = |m: &Mat<f64>| m.subrows(25, frames - 25).to_owned();
    let (e_driven, e_free) = (
        mse(
            late(&driven.observations[1]).as_ref(),
            late(&target.to_owned()).as_ref(),
        ),
        mse(
            late(&free.observations[1]).as_ref(),
            late(&target.to_owned()).as_ref(),
        ),
    );
    let band = Band::default();
    let (d_driven, d_free) = (
        dtw(driven.observations[1].as_ref(), target, band)
            .unwrap()
            .mse,
        dtw(free.observations[1].as_ref(), target, band)
            .unwrap()
            .mse,
    );
    eprintln!(
        "part b against its recording: frame-wise MSE driven {e_driven:.4} / free {e_free:.4}, \
         DTW-MSE driven {d_driven:.4} / free {d_free:.4}"
    );
    assert!(e_driven < 0.5 * e_free, "{e_driven} vs {e_free}");
    assert!(d_driven < d_free, "{d_driven} vs {d_free}");
}

#[test]
fn bad_drives_are_typed_errors() {
    let model = common::random_model(&[3, 2], 2, &[30], 2, 4);
    let start = model.training_start();
    let path = model.parts()[0].latents().to_owned();
    let err = |driven: &[(usize, MatRef<'_, f64>)], frames: usize| match model
        .rollout_mean_driven(&start, driven, frames)
    {
        Err(CgpdmError::InvalidDrive { part, reason }) => (part, reason),
        other => panic!("expected InvalidDrive, got {other:?}"),
    };
    let (p, r) = err(&[(2, path.as_ref())], 10);
    assert!(p == 2 && r.contains("2 parts"), "{r}");
    let (_, r) = err(&[(0, path.as_ref()), (0, path.as_ref())], 10);
    assert!(r.contains("twice"), "{r}");
    let (_, r) = err(&[(0, path.as_ref())], 31);
    assert!(r.contains("30 frames") && r.contains("31"), "{r}");
    let wide = Mat::<f64>::zeros(30, 3);
    let (_, r) = err(&[(0, wide.as_ref())], 10);
    assert!(r.contains("3 latent dimensions"), "{r}");
    let mut nan = path.clone();
    nan[(4, 1)] = f64::NAN;
    let (_, r) = err(&[(0, nan.as_ref())], 10);
    assert!(r.contains("frame 4"), "{r}");
    // beyond the roll-out a NaN does not matter
    assert!(
        model
            .rollout_mean_driven(&start, &[(0, nan.as_ref())], 4)
            .is_ok()
    );
}
