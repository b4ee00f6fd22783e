//! The product-of-experts kernel: its Gram equals eqn. 8 computed directly, and a Monte Carlo
//! simulation of the explicit expert model (eqn. 7) has the covariance of eqn. 8.

mod common;

use cgpdm::{Cgpdm, CgpdmConfig, Couplings, DynamicsKernels, PartSpec};
use faer::Mat;
use gp_kernels::AnyKernel;
use gp_kernels::Kernel;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// Joint lagged inputs built independently of the crate: for every sequence and t ≥ p, block m
/// of the row is [x^m_{t-1}, …, x^m_{t-p}].
fn lagged_by_hand(model: &Cgpdm) -> Mat<f64> {
    let p = model.order();
    let lengths = model.sequences().lengths().to_vec();
    let width: usize = model.parts().iter().map(|part| p * part.latent_dim()).sum();
    let mut rows = Vec::new();
    let mut start = 0;
    for len in lengths {
        for t in start + p..start + len {
            let mut row = Vec::with_capacity(width);
            for part in model.parts() {
                for lag in 1..=p {
                    for c in 0..part.latent_dim() {
                        row.push(part.latents()[(t - lag, c)]);
                    }
                }
            }
            rows.push(row);
        }
        start += len;
    }
    Mat::from_fn(rows.len(), width, |i, j| rows[i][j])
}

/// Eqn. 8 for part r with the dynamics gain a_r (eqn. 8', a_r = 1 in the paper):
/// σ_r² I + a_r Σ_m (σ_r²/σ²_{m,r})² K_{m,r}, with σ_r² = (Σ_m σ⁻²_{m,r})⁻¹ (eqn. 6) and each
/// K_{m,r} the expert kernel's own Gram on part m's columns.
fn eqn8(model: &Cgpdm, z: &Mat<f64>, r: usize) -> Mat<f64> {
    let var = model.couplings().variance_matrix();
    let n_parts = model.n_parts();
    let sigma_r2 = 1.0 / (0..n_parts).map(|m| 1.0 / var[m][r]).sum::<f64>();
    let n = z.nrows();
    let mut k = Mat::from_fn(n, n, |i, j| if i == j { sigma_r2 } else { 0.0 });
    let mut col = 0;
    for (m, row) in var.iter().enumerate() {
        let w = model.order() * model.parts()[m].latent_dim();
        let zm = z.as_ref().subcols(col, w).to_owned();
        col += w;
        let v = row[r];
        if v.is_infinite() {
            continue;
        }
        let km = model
            .dynamics_kernel(m, r)
            .unwrap()
            .gram(zm.as_ref())
            .unwrap();
        let c = model.couplings().gains()[r] * sigma_r2 * sigma_r2 / (v * v);
        for j in 0..n {
            for i in 0..n {
                k[(i, j)] += c * km[(i, j)];
            }
        }
    }
    k
}

fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut d: f64 = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    d
}

#[test]
fn poe_gram_equals_eqn_8() {
    for (dims, lengths, order, seed) in [
        (vec![3, 2, 3], vec![9, 7], 2, 1),
        (vec![2, 3], vec![10], 1, 2),
    ] {
        let mut model = common::random_model(&dims, 2, &lengths, order, seed);
        let z = lagged_by_hand(&model);
        assert!(
            max_abs_diff(&z, &model.lagged_inputs().to_owned()) == 0.0,
            "lagged inputs"
        );
        for round in 0..2 {
            for r in 0..model.n_parts() {
                let got = model.dynamics_gram(r).unwrap();
                let want = eqn8(&model, &z, r);
                let d = max_abs_diff(&got, &want);
                assert!(d < 1e-12, "round {round}, part {r}: |K_r − eqn. 8| = {d}");
            }
            // Second round: with a cut expert (σ² = ∞ drops its term).
            model.set_coupling(1, 0, f64::INFINITY).unwrap();
        }
    }
}

/// Lower Cholesky factor of a small SPD matrix (written here so the test shares no code with
/// the crate).
fn cholesky(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let mut l = Mat::zeros(n, n);
    for j in 0..n {
        let mut s = a[(j, j)];
        for k in 0..j {
            s -= l[(j, k)] * l[(j, k)];
        }
        assert!(s > 0.0, "not positive definite");
        l[(j, j)] = s.sqrt();
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / l[(j, j)];
        }
    }
    l
}

/// Monte Carlo check of the derivation of eqns. 7-8.
///
/// For fixed inputs, each sample draws every expert function f_{m,r} at the N_out inputs from
/// its GP N(0, K_{m,r}) (jointly in time), takes the expert predictions x^{m,r}_i = f_{m,r}(z^m_i),
/// and then draws x^r_i from the *product* of the expert densities Π_m N(x | x^{m,r}_i, σ²_{m,r})
/// by rejection sampling (propose from expert 0, accept with Π_{m≥1} exp(−(x − x^{m,r}_i)²/2σ²_{m,r})),
/// i.e. without using the closed form of eqn. 7. The sample covariance of x^r over S samples is
/// compared with eqn. 8.
///
/// Statistical tolerance: x^r is Gaussian with zero mean, so the estimate ĉ_ij = (1/S) Σ x_i x_j
/// has standard deviation sd_ij = sqrt((C_ii C_jj + C_ij²)/S). Every entry must be within
/// 4.5 sd_ij (per-entry false alarm 7e-6; 21 entries; the seed is fixed, so the test is
/// deterministic). The same samples must reject (some entry beyond 4.5 sd) the plausible wrong
/// formula with σ_r²/σ²_{m,r} instead of its square, which shows the test has power.
#[test]
fn monte_carlo_of_the_expert_model_has_the_covariance_of_eqn_8() {
    // Expert kernels with small variance and coupling variances of order 1 keep the rejection
    // sampler efficient: with proposal N(x^{0,r}, σ²_{0,r}) the expected number of tries is
    // finite only when 2 Var(x^{0,r} − x^{1,r}) < σ²_{0,r} + σ²_{1,r}.
    let y = common::random_data(8, &[3, 2], 7);
    let parts = vec![
        PartSpec::new("a", vec![0, 1, 2], 2),
        PartSpec::new("b", vec![3, 4], 2),
    ];
    let config =
        CgpdmConfig::new(parts)
            .with_order(2)
            .with_dynamics_kernels(DynamicsKernels::PerPair(vec![
                vec![AnyKernel::rbf(0.3, 1.0), AnyKernel::rbf(0.3, 1.0)],
                vec![AnyKernel::rbf(0.25, 1.4), AnyKernel::rbf(0.3, 1.0)],
            ]));
    let mut model = Cgpdm::with_sequences(y.as_ref(), &[8], config).unwrap();
    model
        .set_couplings(Couplings::from_variances(&[vec![1.0, 1.0], vec![1.5, 1.0]]).unwrap())
        .unwrap();
    let r = 0;
    let z = model.lagged_inputs().to_owned();
    let n = z.nrows();
    assert_eq!(n, 6);
    let var = model.couplings().variance_matrix();
    let s2 = [var[0][r], var[1][r]];
    let mut chol = Vec::new();
    let mut k_experts = Vec::new();
    for m in 0..2 {
        let b = model.input_block(m).unwrap();
        let km = model
            .dynamics_kernel(m, r)
            .unwrap()
            .gram(z.as_ref().subcols(b.start, b.len()))
            .unwrap();
        chol.push(cholesky(&km));
        k_experts.push(km);
    }
    let mut rng = StdRng::seed_from_u64(2014);
    let samples = 20_000;
    let mut c_hat = Mat::<f64>::zeros(n, n);
    let mut f = [vec![0.0; n], vec![0.0; n]];
    let mut x = vec![0.0; n];
    let mut tries = 0usize;
    for _ in 0..samples {
        for m in 0..2 {
            let e: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
            for i in 0..n {
                f[m][i] = (0..=i).map(|k| chol[m][(i, k)] * e[k]).sum();
            }
        }
        for i in 0..n {
            loop {
                tries += 1;
                assert!(tries < 100 * samples * n, "rejection sampler stuck");
                let e: f64 = rng.sample(StandardNormal);
                let cand = f[0][i] + s2[0].sqrt() * e;
                let d = cand - f[1][i];
                if rng.random::<f64>() < (-0.5 * d * d / s2[1]).exp() {
                    x[i] = cand;
                    break;
                }
            }
        }
        for j in 0..n {
            for i in 0..n {
                c_hat[(i, j)] += x[i] * x[j] / samples as f64;
            }
        }
    }
    assert!(
        tries < 10 * samples * n,
        "rejection sampler too slow: {tries} tries"
    );

    let sigma_r2 = 1.0 / (1.0 / s2[0] + 1.0 / s2[1]);
    let cov = |power: i32| {
        Mat::from_fn(n, n, |i, j| {
            let mut c = if i == j { sigma_r2 } else { 0.0 };
            for m in 0..2 {
                c += (sigma_r2 / s2[m]).powi(power) * k_experts[m][(i, j)];
            }
            c
        })
    };
    let max_z = |c: &Mat<f64>| {
        let mut worst: f64 = 0.0;
        for j in 0..n {
            for i in 0..=j {
                let sd = ((c[(i, i)] * c[(j, j)] + c[(i, j)] * c[(i, j)]) / samples as f64).sqrt();
                worst = worst.max((c_hat[(i, j)] - c[(i, j)]).abs() / sd);
            }
        }
        worst
    };
    let eqn8 = cov(2);
    // Eqn. 8 is the crate's Gram too.
    assert!(max_abs_diff(&eqn8, &model.dynamics_gram(r).unwrap()) < 1e-12);
    let z8 = max_z(&eqn8);
    assert!(
        z8 < 4.5,
        "sample covariance differs from eqn. 8 by {z8} standard deviations"
    );
    let wrong = max_z(&cov(1));
    eprintln!(
        "max |ĉ − C|/sd: eqn. 8 {z8:.2}, wrong formula {wrong:.2}; {tries} tries for {} points",
        samples * n
    );
    assert!(
        wrong > 4.5,
        "the test cannot tell eqn. 8 from the wrong formula (max z {wrong})"
    );
}
