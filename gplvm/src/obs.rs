//! [`ObservationTerm`]: the GP observation model of one set of outputs (paper eqn. 2).
//!
//! For latents X (N×q), outputs Y (N×D, centred) and kernel k_Y:
//!
//! ```text
//! K   = k_Y(X, X)              (the kernel's white term supplies the noise β² I)
//! L_Y = D/2 ln|K| + 1/2 tr(K⁻¹ Y W² Yᵀ) − N Σ_d ln w_d + N D/2 ln 2π
//! ```
//!
//! The value comes from [`GaussianTerm`]; only lower triangles of K and of the symmetric
//! dL/dK are formed ([`gp_kernels::Kernel::gram_lower_into`],
//! [`GaussianTerm::evaluate_lower`], [`gp_kernels::Kernel::backprop_gram_lower`]). dL/dK is
//! back-propagated through the kernel into dL/dX and dL/dθ, which are **added** into the caller's buffers
//! (so a model can sum several terms into one gradient), and dL/dw is added too.
//! The CGPDM uses one term per part.

use faer::{Mat, MatMut, MatRef};
use gp_kernels::{AnyKernel, Kernel};

use crate::GplvmError;
use crate::gaussian::{GaussianEval, GaussianTerm};

/// Observation term of one output block, with its workspace (Gram matrix, dL/dK).
#[derive(Debug)]
pub struct ObservationTerm {
    gauss: GaussianTerm,
    k: Mat<f64>,
    dl_dk: Mat<f64>,
    dw: Vec<f64>,
}

impl ObservationTerm {
    /// A term for N observations of dimension D.
    pub fn new(n: usize, d: usize) -> Self {
        Self {
            gauss: GaussianTerm::new(n, d),
            k: Mat::zeros(n, n),
            dl_dk: Mat::zeros(n, n),
            dw: vec![0.0; d],
        }
    }

    /// The Gaussian term (its factorisation and K⁻¹ Y W after [`Self::evaluate`]).
    pub fn gaussian(&self) -> &GaussianTerm {
        &self.gauss
    }

    /// dL/dK of the last evaluation: its lower triangle (diagonal included); the strict
    /// upper triangle is scratch (dL/dK is symmetric).
    pub fn dl_dk(&self) -> MatRef<'_, f64> {
        self.dl_dk.as_ref()
    }

    /// Evaluates L_Y (see the [module documentation](self)) and **adds** dL/dX into
    /// `dx` (N×q), dL/dθ into `dtheta` (all kernel parameters, fixed ones
    /// included) and, with `w`, dL/dw into `dw`.
    ///
    /// # Errors
    /// Kernel errors (input width, parameters), and the errors of
    /// [`GaussianTerm::evaluate`] (shape, non-finite, not positive definite).
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        w: Option<&[f64]>,
        dx: MatMut<'_, f64>,
        dtheta: &mut [f64],
        dw: Option<&mut [f64]>,
    ) -> Result<GaussianEval, GplvmError> {
        // A kernel with a linear part leaves the SIMD state dirty (faer matmul); see
        // [`crate::simd`]. Clean it before and after each kernel call.
        crate::simd::clear_upper_simd_state();
        kernel.gram_lower_into(x, self.k.as_mut())?;
        crate::simd::clear_upper_simd_state();
        let want_dw = w.is_some() && dw.is_some();
        let eval = self.gauss.evaluate_lower(
            self.k.as_ref(),
            y,
            w,
            self.dl_dk.as_mut(),
            if want_dw { Some(&mut self.dw) } else { None },
        )?;
        kernel.backprop_gram_lower(x, self.dl_dk.as_ref(), dtheta, dx)?;
        crate::simd::clear_upper_simd_state();
        if let (true, Some(dw)) = (want_dw, dw) {
            if dw.len() != self.dw.len() {
                return Err(GplvmError::Shape {
                    what: "dw",
                    rows: self.dw.len(),
                    cols: 1,
                    got_rows: dw.len(),
                    got_cols: 1,
                });
            }
            for (a, b) in dw.iter_mut().zip(&self.dw) {
                *a += *b;
            }
        }
        Ok(eval)
    }
}
