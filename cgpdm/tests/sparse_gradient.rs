//! The analytic gradient of fitted sparse CGPDMs against finite differences.
//!
//! Fitted models are where the sparse gradient used to go wrong: long length-scales and a
//! small noise variance make K_uu badly conditioned, and dF/dK_uf was formed through an
//! explicit L⁻ᵀ(·)L⁻¹ whose round-off the cancellation between the K_uu, K_uf and diagonal
//! contributions does not damp. Before the fix the first hyperparameter of an observation
//! kernel (the RBF variance) was off by 4e-1 to 8 relative on such models; see [`TOL`] for
//! what remains.

use cgpdm::{Cgpdm, CgpdmConfig, DynamicsWeight, FitOptions, Learn, PartSpec};
use gp_kernels::Kernel;

mod common;

/// Settings of one model: parts' data widths, latent dimension, order, inducing inputs.
struct Case {
    dims: &'static [usize],
    q: usize,
    order: usize,
    inducing: usize,
    legacy: bool,
    balanced: bool,
}

/// Two sequences (30 + 26 frames), every part with scales W, fitted by the library
/// (SCG; legacy: free latents, no convergence rule).
fn fitted(c: &Case, seed: u64, iterations: usize) -> Cgpdm {
    let y = common::random_data(56, c.dims, seed);
    let mut at = 0;
    let parts = c
        .dims
        .iter()
        .enumerate()
        .map(|(m, &d)| {
            let cols = (at..at + d).collect();
            at += d;
            PartSpec::new(format!("p{m}"), cols, c.q).with_scales()
        })
        .collect();
    let mut config = if c.legacy {
        CgpdmConfig::legacy(parts)
    } else {
        CgpdmConfig::new(parts)
    };
    config = config.with_order(c.order).with_inducing(c.inducing);
    if c.balanced {
        config = config.with_dynamics_weight(DynamicsWeight::Balanced);
    }
    let mut model = Cgpdm::with_sequences(y.as_ref(), &[30, 26], config).unwrap();
    let options = if c.legacy {
        FitOptions::scg_fixed(iterations).with_back_constraint(None)
    } else {
        FitOptions::scg(iterations)
    };
    model.fit(&options).unwrap();
    model
}

/// Fourth-order central differences of every free parameter against the analytic gradient.
/// The FD is taken at h = 1e-3; its noise is measured as the largest spread of the FDs at
/// h = 2e-3, 1e-3, 5e-4 and 2.5e-4 (relative to 1 + |g|): on badly conditioned fits the
/// objective's round-off makes FDs at nearby steps disagree, and two steps alone can agree by
/// chance (see [`two_parts_three_latent_dimensions_sixteen_inducing`]). An entry fails when its
/// error exceeds `tol` plus four times its noise. Returns the worst error.
fn check(model: &Cgpdm, tol: f64, what: &str) -> f64 {
    let mut f = model.objective_fn(Learn::All).unwrap();
    let x = f.initial();
    let mut g = vec![0.0; x.len()];
    f.evaluate(&x, &mut g).unwrap();
    let mut scratch = vec![0.0; x.len()];
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        let mut fd = |h: f64| {
            let mut xp = x.clone();
            let mut at = |d: f64| {
                xp[i] = x[i] + d;
                f.evaluate(&xp, &mut scratch).unwrap()
            };
            (-at(2.0 * h) + 8.0 * at(h) - 8.0 * at(-h) + at(-2.0 * h)) / (12.0 * h)
        };
        let fds = [fd(1e-3), fd(2e-3), fd(5e-4), fd(2.5e-4)];
        let a = fds[0];
        let scale = 1.0 + g[i].abs();
        let (lo, hi) = fds
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let (err, noise) = ((a - g[i]).abs() / scale, (hi - lo) / scale);
        assert!(
            err <= tol + 4.0 * noise,
            "{what}: free parameter {i} (full {}): analytic {} vs FD {a} (FDs at 2h, h/2, h/4: \
             {:?}): error {err:.1e}, FD noise {noise:.1e}",
            f.free_indices()[i],
            g[i],
            &fds[1..]
        );
        worst = worst.max(err);
    }
    worst
}

/// The measured FD noise of these models' entries is 1e-8..1e-6 (median ~1e-7). After the
/// fix a few entries (latents, an inducing input) still differ by 4e-5..1e-4 beyond that
/// noise: a smaller round-off in the K_uu path that is not resolved yet. Before the fix the
/// worst entries of the first three cases were off by 4e-1..8.
const TOL: f64 = 2e-4;

#[test]
fn three_parts_eight_inducing_balanced_with_scales() {
    let c = Case {
        dims: &[3, 2, 3],
        q: 2,
        order: 2,
        inducing: 8,
        legacy: false,
        balanced: true,
    };
    for seed in [1, 2] {
        check(&fitted(&c, seed, 100), TOL, &format!("seed {seed}"));
    }
}

/// The case issue 23 reported as open: with learned gains the fit of seed 1 had an
/// observation inducing input (full index 449) 7.3e-4 away from its FD at a measured noise of
/// 4e-11 (two steps). Measured on that fit's part-1 observation term alone: K_uu has condition
/// number 7e8 (RBF variance 237, length-scale 25, noise variance 5e-6), and the term's FDs at
/// h = 1e-3 and 3e-4 differ by up to 4e-3 relative on its inducing inputs, more than the
/// reported error: the objective's round-off, not a missing term of the gradient (which
/// agrees with FD on the well-conditioned part 0 to 1e-5). With the noise measured over four
/// steps the check sees it.
#[test]
fn two_parts_three_latent_dimensions_sixteen_inducing() {
    let c = Case {
        dims: &[4, 3],
        q: 3,
        order: 2,
        inducing: 16,
        legacy: false,
        balanced: false,
    };
    check(&fitted(&c, 1, 60), TOL, "seed 1");
}

#[test]
fn three_parts_order_one_sixteen_inducing() {
    let c = Case {
        dims: &[3, 2, 3],
        q: 2,
        order: 1,
        inducing: 16,
        legacy: false,
        balanced: false,
    };
    for seed in [2, 3] {
        check(&fitted(&c, seed, 60), TOL, &format!("seed {seed}"));
    }
}

#[test]
fn legacy_settings_free_latents_eight_inducing() {
    let c = Case {
        dims: &[3, 2],
        q: 2,
        order: 2,
        inducing: 8,
        legacy: true,
        balanced: false,
    };
    for seed in [1, 3] {
        check(&fitted(&c, seed, 100), TOL, &format!("seed {seed}"));
    }
}

/// The observation term of a fitted part alone: its gradient does not change when the
/// inducing inputs are merely permuted (before the fix the RBF variance's changed by 30 %).
#[test]
fn the_sparse_term_gradient_does_not_depend_on_the_order_of_the_inducing_inputs() {
    use faer::Mat;
    use gplvm::{SparseTerm, TermGrads};
    let c = Case {
        dims: &[4, 3],
        q: 3,
        order: 2,
        inducing: 16,
        legacy: false,
        balanced: false,
    };
    let model = fitted(&c, 1, 60);
    for part in model.parts() {
        let x = part.latents();
        let z = part.observation_inducing().unwrap();
        let kernel = part.observation_kernel();
        let (n, q, m, d) = (x.nrows(), x.ncols(), z.nrows(), part.data_dim());
        let grad = |z: Mat<f64>| {
            let mut term = SparseTerm::new(n, m, d).unwrap();
            let (mut dx, mut dz) = (Mat::zeros(n, q), Mat::zeros(m, q));
            let mut dtheta = vec![0.0; kernel.n_params()];
            term.evaluate(
                kernel,
                x,
                z.as_ref(),
                part.data(),
                part.scales(),
                1.0,
                TermGrads {
                    dx: dx.as_mut(),
                    dtheta: &mut dtheta,
                    dy: None,
                    dw: None,
                    dz: Some(dz.as_mut()),
                },
            )
            .unwrap();
            (dtheta, dx)
        };
        let (g, dx) = grad(z.to_owned());
        let (gp, dxp) = grad(Mat::from_fn(m, q, |i, j| z[((i * 5 + 3) % m, j)]));
        for (i, (a, b)) in g.iter().zip(&gp).enumerate() {
            // Measured after the fix: up to 2.2e-6 (before: 3e-1).
            assert!(
                (a - b).abs() <= 1e-5 * (1.0 + a.abs()),
                "{}: dθ[{i}] {a} vs {b} permuted",
                part.name()
            );
        }
        for j in 0..q {
            for i in 0..n {
                let (a, b) = (dx[(i, j)], dxp[(i, j)]);
                // Measured after the fix: up to 1.5e-5 (part 1), round-off left in the K_uu path.
                assert!((a - b).abs() <= 5e-5 * (1.0 + a.abs()), "dX {a} vs {b}");
            }
        }
    }
}
