//! The GPDM objective: finite differences (order 1 and 2, one and two sequences, W),
//! and the value against an independent dense formula.

use faer::Mat;
use gp_kernels::AnyKernel;
use gpdm::{DynamicsWeight, Gpdm, GpdmError, GpdmSettings, Sequences};
use gplvm::gaussian::LN_2PI;
use gplvm::{GplvmError, Hyperprior, Threads};

mod common;
use common::{data, fd_check, inverse_and_logdet, perturbed};

#[test]
fn gradient_matches_finite_differences_for_orders_sequences_and_w() {
    let y = data(14, 4);
    for order in [1, 2] {
        for lengths in [vec![14], vec![6, 8]] {
            for (learn_w, weight) in [
                (false, DynamicsWeight::Unit),
                (true, DynamicsWeight::Balanced),
            ] {
                let seqs = Sequences::new(lengths.clone(), 14, order).unwrap();
                let settings = GpdmSettings {
                    order,
                    learn_w,
                    dynamics_weight: weight,
                    ..Default::default()
                };
                let m = perturbed(Gpdm::new(y.as_ref(), 2, seqs, settings).unwrap());
                fd_check(&m);
            }
        }
    }
}

#[test]
fn gradient_with_flat_prior_and_fixed_dynamics_parameter() {
    let y = data(10, 3);
    let mut k = AnyKernel::rbf(1.0, 1.0) + AnyKernel::linear(0.5) + AnyKernel::white(0.05);
    k.set_fixed(3, true).unwrap();
    let settings = GpdmSettings {
        dynamics_kernel: Some(k),
        hyperprior: Hyperprior::Flat,
        ..Default::default()
    };
    let m = Gpdm::new(y.as_ref(), 2, Sequences::single(10), settings).unwrap();
    // 20 latents + 4 observation + 3 free dynamics parameters.
    assert_eq!(m.free_params().len(), 27);
    fd_check(&perturbed(m));
}

/// D/2 ln|K| + 1/2 Σ_d w_d² y_dᵀ K⁻¹ y_d − N Σ ln w + N D/2 ln 2π, by the dense inverse.
fn gaussian_direct(k: &Mat<f64>, y: &Mat<f64>, w: &[f64]) -> f64 {
    let (n, d) = (y.nrows(), y.ncols());
    let (kinv, logdet) = inverse_and_logdet(k);
    let mut quad = 0.0;
    for c in 0..d {
        for i in 0..n {
            for j in 0..n {
                quad += w[c] * w[c] * y[(i, c)] * kinv[(i, j)] * y[(j, c)];
            }
        }
    }
    0.5 * d as f64 * logdet + 0.5 * quad - n as f64 * w.iter().map(|v| v.ln()).sum::<f64>()
        + 0.5 * (n * d) as f64 * LN_2PI
}

#[test]
fn objective_matches_direct_formula_on_two_sequences() {
    let (n, d, q) = (9usize, 3usize, 2usize);
    let y = data(n, d);
    let (vy, ly, by, ny) = (1.2, 0.9, 0.15, 0.05);
    let (vx, lx, ax, nx) = (0.8, 1.4, 0.3, 0.02);
    let settings = GpdmSettings {
        order: 2,
        observation_kernel: Some(
            AnyKernel::rbf(vy, ly) + AnyKernel::bias(by) + AnyKernel::white(ny),
        ),
        dynamics_kernel: Some(
            AnyKernel::rbf(vx, lx) + AnyKernel::linear(ax) + AnyKernel::white(nx),
        ),
        learn_w: true,
        hyperprior: Hyperprior::Wang,
        dynamics_weight: DynamicsWeight::Custom(1.7),
        initial_prior_variance: 0.6,
        ..Default::default()
    };
    let mut m = Gpdm::new(
        y.as_ref(),
        q,
        Sequences::new(vec![4, 5], n, 2).unwrap(),
        settings,
    )
    .unwrap();
    let w = [0.7, 1.3, 1.1];
    let mut p = m.free_params();
    let off = n * q + 4 + 4;
    for k in 0..3 {
        p[off + k] = f64::ln(w[k]);
    }
    m.set_free_params(&p).unwrap();
    let x = m.latents().to_owned();
    let yc = Mat::from_fn(n, d, |i, j| {
        y[(i, j)] - (0..n).map(|r| y[(r, j)]).sum::<f64>() / n as f64
    });
    let ky = Mat::from_fn(n, n, |i, j| {
        let r2: f64 = (0..q).map(|c| (x[(i, c)] - x[(j, c)]).powi(2)).sum();
        vy * (-0.5 * r2 / (ly * ly)).exp() + by + if i == j { ny } else { 0.0 }
    });
    // Dynamics pairs: sequence 0 rows 0..4, sequence 1 rows 4..9; order 2.
    let outs: Vec<usize> = vec![2, 3, 6, 7, 8];
    let z =
        |t: usize| -> Vec<f64> { vec![x[(t - 1, 0)], x[(t - 1, 1)], x[(t - 2, 0)], x[(t - 2, 1)]] };
    let m_out = outs.len();
    let kx = Mat::from_fn(m_out, m_out, |a, b| {
        let (za, zb) = (z(outs[a]), z(outs[b]));
        let r2: f64 = za.iter().zip(&zb).map(|(u, v)| (u - v).powi(2)).sum();
        let dot: f64 = za.iter().zip(&zb).map(|(u, v)| u * v).sum();
        vx * (-0.5 * r2 / (lx * lx)).exp() + ax * dot + if a == b { nx } else { 0.0 }
    });
    let xout = Mat::from_fn(m_out, q, |a, c| x[(outs[a], c)]);
    let init = [0usize, 1, 4, 5];
    let eps2 = 0.6;
    let prior: f64 = init
        .iter()
        .map(|&i| (0..q).map(|c| x[(i, c)].powi(2)).sum::<f64>())
        .sum::<f64>()
        / (2.0 * eps2)
        + 0.5 * (init.len() * q) as f64 * (LN_2PI + f64::ln(eps2));
    let hyper = (vy.ln() - 2.0 * ly.ln() + by.ln() - ny.ln())
        + (vx.ln() - 2.0 * lx.ln() + ax.ln() - nx.ln());
    let direct = gaussian_direct(&ky, &yc, &w)
        + 1.7 * gaussian_direct(&kx, &xout, &[1.0; 2])
        + prior
        + hyper;
    let v = m.objective().unwrap();
    assert!(
        (v - direct).abs() < 1e-9 * direct.abs().max(1.0),
        "{v} vs {direct}"
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut y = data(10, 3);
    let s = GpdmSettings::default;
    assert!(matches!(
        Gpdm::new(y.as_ref(), 0, Sequences::single(10), s()),
        Err(GpdmError::Gplvm(GplvmError::LatentDim { q: 0, d: 3 }))
    ));
    assert!(matches!(
        Gpdm::new(y.as_ref(), 4, Sequences::single(10), s()),
        Err(GpdmError::Gplvm(GplvmError::LatentDim { q: 4, d: 3 }))
    ));
    assert_eq!(
        Gpdm::new(y.as_ref(), 2, Sequences::single(9), s()).unwrap_err(),
        GpdmError::LengthsMismatch { sum: 9, n: 10 }
    );
    assert!(matches!(
        Sequences::new(vec![8, 2], 10, 2),
        Err(GpdmError::SequenceTooShort {
            index: 1,
            length: 2,
            order: 2
        })
    ));
    let short = Sequences::new(vec![8, 2], 10, 1).unwrap();
    assert_eq!(
        Gpdm::new(y.as_ref(), 2, short, s()).unwrap_err(),
        GpdmError::SequenceTooShort {
            index: 1,
            length: 2,
            order: 2
        }
    );
    assert_eq!(
        Gpdm::new(
            y.as_ref(),
            2,
            Sequences::single(10),
            GpdmSettings { order: 3, ..s() }
        )
        .unwrap_err(),
        GpdmError::BadOrder { order: 3 }
    );
    y[(4, 2)] = f64::NEG_INFINITY;
    assert!(matches!(
        Gpdm::new(y.as_ref(), 2, Sequences::single(10), s()),
        Err(GpdmError::Gplvm(GplvmError::NonFiniteData {
            what: "Y",
            row: 4,
            col: 2
        }))
    ));
}

/// With two threads the observation and the dynamics terms run side by side; the value and
/// the gradient are bit for bit those of one thread (N = 170 is above
/// `PARALLEL_MIN_FRAMES`, so the threaded path runs; two sequences, learned W).
#[test]
fn threads_do_not_change_value_or_gradient() {
    const { assert!(170 >= gpdm::model::PARALLEL_MIN_FRAMES) };
    let y = data(170, 5);
    let settings = GpdmSettings {
        learn_w: true,
        threads: Threads::AtMost(std::num::NonZeroUsize::new(2).unwrap()),
        ..Default::default()
    };
    let seqs = Sequences::new(vec![90, 80], 170, 2).unwrap();
    let m = perturbed(Gpdm::new(y.as_ref(), 2, seqs, settings).unwrap());
    let mut obj = m.objective_fn().unwrap();
    let p = m.free_params();
    let (mut g2, mut g1) = (vec![0.0; p.len()], vec![0.0; p.len()]);
    let v2 = obj.evaluate(&p, &mut g2).unwrap();
    obj.set_threads(Threads::Sequential);
    let v1 = obj.evaluate(&p, &mut g1).unwrap();
    assert_eq!(v1.to_bits(), v2.to_bits());
    assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(g1.iter().any(|&v| v != 0.0));
}
