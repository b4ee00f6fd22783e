//! Kernels written outside the crate, as a user would, for the integration tests: a
//! polynomial [`CustomKernel`] (diagonal through the trait's defaults) and a
//! rational-quadratic [`Profile`] for [`Stationary`].
#![allow(dead_code)]

use faer::{MatMut, MatRef};
use gp_kernels::{AnyKernel, CustomKernel, KernelError, Profile, Stationary};

/// k(x, x') = (v xᵀx' + c)², a polynomial kernel of degree 2 (PSD: the square of the
/// PSD kernel v xᵀx' + c). Flat parameters `[ln v, ln c]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    pub log_v: f64,
    pub log_c: f64,
}

impl Polynomial {
    pub fn new(v: f64, c: f64) -> Self {
        Self {
            log_v: v.ln(),
            log_c: c.ln(),
        }
    }

    /// (v, c, u_ij = v a_iᵀb_j + c).
    fn inner(&self, a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize) -> (f64, f64, f64) {
        let (v, c) = (self.log_v.exp(), self.log_c.exp());
        let dot: f64 = (0..a.ncols()).map(|d| a[(i, d)] * b[(j, d)]).sum();
        (v, c, v * dot + c)
    }
}

impl CustomKernel for Polynomial {
    fn name(&self) -> &'static str {
        "polynomial"
    }

    fn n_params(&self) -> usize {
        2
    }

    fn param_name(&self, index: usize) -> String {
        ["variance", "offset"][index].to_string()
    }

    fn params_into(&self, out: &mut [f64]) {
        out.copy_from_slice(&[self.log_v, self.log_c]);
    }

    fn set_params(&mut self, params: &[f64]) {
        (self.log_v, self.log_c) = (params[0], params[1]);
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        for j in 0..b.nrows() {
            for i in 0..a.nrows() {
                let (_, _, u) = self.inner(a, i, b, j);
                out[(i, j)] += alpha * u * u;
            }
        }
        Ok(())
    }

    /// ∂k/∂ln v = 2u (u − c), ∂k/∂ln c = 2u c, ∂k/∂a_i = 2u v b_j.
    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut da: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        for j in 0..b.nrows() {
            for i in 0..a.nrows() {
                let (v, c, u) = self.inner(a, i, b, j);
                let w = alpha * g[(i, j)] * 2.0 * u;
                dtheta[0] += w * (u - c);
                dtheta[1] += w * c;
                for d in 0..a.ncols() {
                    da[(i, d)] += w * v * b[(j, d)];
                }
            }
        }
        Ok(())
    }
}

/// Rational-quadratic profile with α = 2: f(s²) = (1 + s²/4)⁻², df/ds² = −½ (1 + s²/4)⁻³.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RationalQuadratic;

impl Profile for RationalQuadratic {
    const NAME: &'static str = "rational_quadratic";

    fn eval(s2: f64) -> (f64, f64) {
        let t = 1.0 / (1.0 + 0.25 * s2);
        (t * t, -0.5 * t * t * t)
    }
}

/// A polynomial user kernel in a tree.
pub fn polynomial(v: f64, c: f64) -> AnyKernel {
    AnyKernel::custom(Polynomial::new(v, c))
}

/// A rational-quadratic kernel (a user profile) in a tree.
pub fn rational_quadratic(variance: f64, lengthscale: f64) -> AnyKernel {
    AnyKernel::boxed(Stationary::<RationalQuadratic>::isotropic(
        variance,
        lengthscale,
    ))
}

/// Whether a white leaf sits in `k` (with `only_in_product`: one below a product).
pub fn has_white(k: &AnyKernel, only_in_product: bool) -> bool {
    white_leaf(k, only_in_product, false)
}

fn white_leaf(k: &AnyKernel, only_in_product: bool, below_product: bool) -> bool {
    let any = |ks: &[AnyKernel], below| ks.iter().any(|t| white_leaf(t, only_in_product, below));
    match k {
        AnyKernel::White(_) => below_product || !only_in_product,
        AnyKernel::Sum(s) => any(s.terms(), below_product),
        AnyKernel::Product(p) => any(p.terms(), true),
        AnyKernel::Scale(s) => white_leaf(s.inner(), only_in_product, below_product),
        AnyKernel::OnColumns(c) => white_leaf(c.inner(), only_in_product, below_product),
        _ => false,
    }
}

/// Whether a boxed node sits anywhere in `k`.
pub fn has_boxed(k: &AnyKernel) -> bool {
    match k {
        AnyKernel::Boxed(_) => true,
        AnyKernel::Sum(s) => s.terms().iter().any(has_boxed),
        AnyKernel::Product(p) => p.terms().iter().any(has_boxed),
        AnyKernel::Scale(s) => has_boxed(s.inner()),
        AnyKernel::OnColumns(c) => has_boxed(c.inner()),
        _ => false,
    }
}
