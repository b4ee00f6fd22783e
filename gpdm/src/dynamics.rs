//! [`DynamicsTerm`]: the latent dynamics term of the GPDM (paper eqns. 3-4).
//!
//! With the lagged inputs Z (rows z_t = [x_{t-1}, …, x_{t-p}]) and outputs
//! X_out (rows x_t) of a [`LaggedIndex`], K_X = k_X(Z, Z) and weight λ:
//!
//! ```text
//! L_X   = λ [ q/2 ln|K_X| + 1/2 tr(K_X⁻¹ X_out X_outᵀ) + n_out q/2 ln 2π ]
//! dL_X/dX_out = λ K_X⁻¹ X_out,       dL_X/dK_X = λ/2 (q K_X⁻¹ − K_X⁻¹ X_out X_outᵀ K_X⁻¹)
//! ```
//!
//! dL/dK_X goes through the kernel into dL/dZ and dL/dθ_X; dL/dZ and dL/dX_out
//! are scattered back into dL/dX (both added into the caller's buffer). The
//! Gaussian part is [`gplvm::GaussianTerm`] with W = I; only the lower triangles of K_X and
//! dL/dK_X are formed.

use faer::{Mat, MatMut, MatRef};
use gp_kernels::{AnyKernel, Kernel};
use gplvm::{GaussianEval, GaussianTerm};

use crate::GpdmError;
use crate::lagged::LaggedIndex;

/// The dynamics term with its workspace (allocated once).
#[derive(Debug)]
pub struct DynamicsTerm {
    index: LaggedIndex,
    z: Mat<f64>,
    xout: Mat<f64>,
    k: Mat<f64>,
    dl_dk: Mat<f64>,
    dz: Mat<f64>,
    dout: Mat<f64>,
    gauss: GaussianTerm,
}

impl DynamicsTerm {
    /// A term for latents of dimension q with the given lagged index.
    pub fn new(index: LaggedIndex, q: usize) -> Self {
        let m = index.n_out();
        let p = index.order();
        Self {
            z: Mat::zeros(m, p * q),
            xout: Mat::zeros(m, q),
            k: Mat::zeros(m, m),
            dl_dk: Mat::zeros(m, m),
            dz: Mat::zeros(m, p * q),
            dout: Mat::zeros(m, q),
            gauss: GaussianTerm::new(m, q),
            index,
        }
    }

    /// The lagged index.
    pub fn index(&self) -> &LaggedIndex {
        &self.index
    }

    /// The Gaussian term (factor of K_X and K_X⁻¹ X_out after an evaluation).
    pub fn gaussian(&self) -> &GaussianTerm {
        &self.gauss
    }

    /// Evaluates λ·L_X (see the [module documentation](self)), **adding**
    /// dL/dX into `dx` (N×q) and dL/dθ_X into `dtheta` (all kernel parameters).
    ///
    /// # Errors
    /// Kernel errors and the errors of [`GaussianTerm::evaluate`].
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        weight: f64,
        dx: MatMut<'_, f64>,
        dtheta: &mut [f64],
    ) -> Result<GaussianEval, GpdmError> {
        let q = self.xout.ncols();
        if x.nrows() != self.index.n_total() || x.ncols() != q {
            return Err(GpdmError::Shape {
                what: "X",
                rows: self.index.n_total(),
                cols: q,
                got_rows: x.nrows(),
                got_cols: x.ncols(),
            });
        }
        self.index.inputs_into(x, self.z.as_mut());
        self.index.outputs_into(x, self.xout.as_mut());
        // The linear part of the kernel leaves the SIMD state dirty (faer matmul);
        // see [`gplvm::simd`]. Clean it around each kernel call.
        gplvm::clear_upper_simd_state();
        kernel.gram_lower_into(self.z.as_ref(), self.k.as_mut())?;
        gplvm::clear_upper_simd_state();
        let eval = self.gauss.evaluate_lower(
            self.k.as_ref(),
            self.xout.as_ref(),
            None,
            self.dl_dk.as_mut(),
            None,
        )?;
        let m = self.index.n_out();
        if weight != 1.0 {
            gplvm::gaussian::scale_lower(self.dl_dk.as_mut(), weight);
        }
        self.dz.fill(0.0);
        kernel.backprop_gram_lower(
            self.z.as_ref(),
            self.dl_dk.as_ref(),
            dtheta,
            self.dz.as_mut(),
        )?;
        gplvm::clear_upper_simd_state();
        let alpha = self.gauss.alpha();
        for j in 0..q {
            for i in 0..m {
                self.dout[(i, j)] = weight * alpha[(i, j)];
            }
        }
        let mut dx = dx;
        self.index
            .scatter_inputs_grad(self.dz.as_ref(), dx.as_mut());
        self.index
            .scatter_outputs_grad(self.dout.as_ref(), dx.as_mut());
        Ok(GaussianEval {
            value: weight * eval.value,
            jitter: eval.jitter,
        })
    }
}
