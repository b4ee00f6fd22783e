//! The product-of-experts dynamics kernel of part r (eqn. 9), built from `gp-kernels` combinators.
//!
//! On the joint lagged input Z = [Z¹ | … | Z^M] (block m has the p·q_m columns of part m's
//! lagged latents [x^m_{t-1}, …, x^m_{t-p}]),
//!
//! ```text
//! k_r(z, z') = σ_r² δ(z, z') + Σ_{m active} c_{m,r} k_{m,r}(z^m, z'^m),   c_{m,r} = σ_r⁴/σ⁴_{m,r}   (9)
//! ```
//!
//! is exactly `white(σ_r²) + Σ_m scale_fixed(c_{m,r}, on_columns(block m, k_{m,r}))`, so its Gram
//! matrix on the training inputs is eqn. 8, σ_r² I + σ_r⁴ Σ_m K_{m,r}/σ⁴_{m,r}. A cut expert
//! (σ²_{m,r} = ∞) has no term at all.
//!
//! Flat parameter layout of the built kernel (the pinned `gp-kernels` layout of a sum of a white
//! term and scaled terms): `[ln (σ_r² + ν_r), (ln c_{m,r}, θ_{m,r}…) for each active m in order]`.
//! The white variance and the factors are functions of the coupling variances; their gradients
//! are chain-ruled to ln σ²_{m,r} by [`Couplings::backprop_column`].
//!
//! **Noise floor** ([`crate::Priors::noise_floor`] ρ > 0): the Gram matrix used in training and
//! prediction is K_r + ν_r I with ν_r = ρ v_r, v_r the variance of part r's latents (the signal
//! the dynamics predicts). The floor is part of the white term, whose variance is
//! s_r = σ_r² + ν_r (stored as ln s_r), so that a sparse K_r has it in the noise of its bound
//! like a dense one on its diagonal. ν_r depends on the latents only: from ∂L/∂ln s_r,
//! ∂L/∂ln σ_r² = ∂L/∂ln s_r · σ_r²/s_r goes to the couplings and ∂L/∂ν_r = ∂L/∂ln s_r / s_r
//! (returned by [`PoeKernel::split_gradient`]) to the latents, as ∂L/∂ν_r · ρ ∂v_r/∂X^r.

use std::ops::Range;

use gp_kernels::{AnyKernel, Kernel};

use crate::{CgpdmError, Couplings};

/// The PoE kernel of one part and the bookkeeping to refresh its parameters and split its
/// gradient.
#[derive(Debug, Clone)]
pub struct PoeKernel {
    r: usize,
    /// The full kernel of eqn. 9 (white + scaled experts): Gram matrices, training, and (its
    /// cross covariances hold no white part) prediction.
    full: AnyKernel,
    /// Active experts m, in order.
    active: Vec<usize>,
    /// For each active expert, where its factor sits in `full`'s parameters (its θ follows).
    offsets: Vec<usize>,
    params: Vec<f64>,
    /// The noise floor ν_r in the white term.
    floor: f64,
}

fn kernel_err(place: String) -> impl FnOnce(gp_kernels::KernelError) -> CgpdmError {
    move |source| CgpdmError::Kernel { place, source }
}

impl PoeKernel {
    /// Builds the kernel of part `r` from the expert kernels `experts[m]` = k_{m,r}, the
    /// column blocks of the joint input, the couplings and the noise floor ν_r = `floor`, with
    /// the parameters taken from `dyn_params` (layout of [`PoeKernel::refresh`]).
    ///
    /// # Errors
    /// A kernel error from the combinators (an empty column block).
    pub fn build(
        r: usize,
        experts: &[&AnyKernel],
        blocks: &[Range<usize>],
        couplings: &Couplings,
        dyn_params: &[f64],
        dyn_offsets: &[usize],
        floor: f64,
    ) -> Result<Self, CgpdmError> {
        let n = couplings.n_parts();
        let poe_var = couplings.poe_variance(r);
        let mut white = AnyKernel::white(poe_var.max(f64::MIN_POSITIVE));
        white.fix_all(true);
        let mut terms = Vec::with_capacity(n + 1);
        let mut active = Vec::new();
        let mut offsets = Vec::new();
        let mut offset = 1;
        for m in 0..n {
            if !couplings.is_active(m, r) {
                continue;
            }
            let cols: Vec<usize> = blocks[m].clone().collect();
            let on = AnyKernel::on_columns(cols, experts[m].clone())
                .map_err(kernel_err(format!("dynamics {m} -> {r}")))?;
            let term = AnyKernel::scale_fixed(1.0, on);
            active.push(m);
            offsets.push(offset);
            offset += 1 + experts[m].n_params();
            terms.push(term);
        }
        let mut all = vec![white];
        all.extend(terms);
        let full = AnyKernel::sum(all);
        debug_assert_eq!(full.n_params(), offset);
        let mut k = Self {
            r,
            full,
            active,
            offsets,
            params: vec![0.0; offset],
            floor,
        };
        k.refresh(dyn_params, dyn_offsets, couplings, floor)?;
        Ok(k)
    }

    /// The part this kernel predicts.
    pub fn part(&self) -> usize {
        self.r
    }

    /// The active experts of the part, in order.
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// The full kernel of eqn. 9.
    pub fn full(&self) -> &AnyKernel {
        &self.full
    }

    /// The noise floor ν_r in the white term.
    pub fn floor(&self) -> f64 {
        self.floor
    }

    /// Sets the parameters from the flat vector of all expert parameters (`dyn_params`, where
    /// k_{m,r}'s parameters are `dyn_params[dyn_offsets[m·M + r]..dyn_offsets[m·M + r + 1]]`),
    /// the couplings and the noise floor ν_r = `floor`. Allocation-free.
    ///
    /// # Errors
    /// A non-finite parameter.
    pub fn refresh(
        &mut self,
        dyn_params: &[f64],
        dyn_offsets: &[usize],
        couplings: &Couplings,
        floor: f64,
    ) -> Result<(), CgpdmError> {
        let (r, n) = (self.r, couplings.n_parts());
        self.floor = floor;
        self.params[0] = if floor == 0.0 {
            couplings.ln_poe_variance(r)
        } else {
            (couplings.poe_variance(r) + floor).ln()
        };
        for (a, &m) in self.active.iter().enumerate() {
            let o = self.offsets[a];
            self.params[o] = couplings.ln_factor(m, r).unwrap_or(0.0);
            let src = &dyn_params[dyn_offsets[m * n + r]..dyn_offsets[m * n + r + 1]];
            self.params[o + 1..o + 1 + src.len()].copy_from_slice(src);
        }
        self.full
            .set_params(&self.params)
            .map_err(kernel_err(format!("product-of-experts kernel of part {r}")))?;
        Ok(())
    }

    /// Number of parameters of the full kernel.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Splits a gradient with respect to the full kernel's parameters (`d_full`, as returned by
    /// `backprop_gram`) and *adds* it into
    /// * `d_dyn` (layout of [`PoeKernel::refresh`]): ∂L/∂θ_{m,r} for each active m, and
    /// * `d_ln_coupling[k·M + r]`: ∂L/∂ln σ²_{k,r} (chain rule of [`Couplings::backprop_column`]),
    ///
    /// and returns ∂L/∂ν_r, the gradient with respect to the noise floor (see the
    /// [module documentation](self)). `scratch` has length M.
    pub fn split_gradient(
        &self,
        d_full: &[f64],
        couplings: &Couplings,
        dyn_offsets: &[usize],
        d_dyn: &mut [f64],
        d_ln_coupling: &mut [f64],
        scratch: &mut [f64],
    ) -> f64 {
        let (r, n) = (self.r, couplings.n_parts());
        scratch.fill(0.0);
        for (a, &m) in self.active.iter().enumerate() {
            let o = self.offsets[a];
            scratch[m] = d_full[o];
            let dst = &mut d_dyn[dyn_offsets[m * n + r]..dyn_offsets[m * n + r + 1]];
            for (g, d) in dst.iter_mut().zip(&d_full[o + 1..]) {
                *g += d;
            }
        }
        let (poe, s) = (
            couplings.poe_variance(r),
            couplings.poe_variance(r) + self.floor,
        );
        let d_ln_poe = if self.floor == 0.0 {
            d_full[0]
        } else {
            d_full[0] * poe / s
        };
        couplings.backprop_column(r, d_ln_poe, scratch, d_ln_coupling);
        d_full[0] / s
    }
}
