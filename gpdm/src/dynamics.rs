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
//! The Gaussian part is a [`gplvm::GpTerm`] with W = I: exact, or the sparse bound with
//! inducing inputs in the lagged space (M × p·q, shared by all q output columns), which
//! replaces ln p(X_out | Z) by its lower bound (so L_X by an upper bound). Its dL/dZ and
//! dL/dX_out are scattered back into dL/dX (both added into the caller's buffer).

use faer::{Mat, MatMut, MatRef};
use gp_kernels::AnyKernel;
use gplvm::{GaussianEval, GpTerm, Sparsity, TermGrads};

use crate::GpdmError;
use crate::lagged::LaggedIndex;

/// The dynamics term with its workspace (allocated once).
#[derive(Debug)]
pub struct DynamicsTerm {
    index: LaggedIndex,
    z: Mat<f64>,
    xout: Mat<f64>,
    dz: Mat<f64>,
    dout: Mat<f64>,
    term: GpTerm,
}

impl DynamicsTerm {
    /// A term for latents of dimension q with the given lagged index, dense or sparse.
    ///
    /// # Errors
    /// [`gplvm::GplvmError::InvalidSetting`] for `Sparsity::Inducing(0)`.
    pub fn new(index: LaggedIndex, q: usize, sparsity: Sparsity) -> Result<Self, GpdmError> {
        let m = index.n_out();
        let p = index.order();
        Ok(Self {
            z: Mat::zeros(m, p * q),
            xout: Mat::zeros(m, q),
            dz: Mat::zeros(m, p * q),
            dout: Mat::zeros(m, q),
            term: GpTerm::new(m, q, sparsity).map_err(dynamics_error)?,
            index,
        })
    }

    /// The lagged index.
    pub fn index(&self) -> &LaggedIndex {
        &self.index
    }

    /// The Gaussian term of the dynamics GP.
    pub fn term(&self) -> &GpTerm {
        &self.term
    }

    /// Evaluates λ·L_X (see the [module documentation](self)), **adding** dL/dX into `dx`
    /// (N×q), dL/dθ_X into `dtheta` (all kernel parameters) and, for a sparse term with
    /// inducing inputs `inducing` (M × p·q), dL/dZ into `d_inducing`.
    ///
    /// # Errors
    /// Shapes, kernel errors and the errors of [`GpTerm::evaluate`].
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        kernel: &AnyKernel,
        x: MatRef<'_, f64>,
        inducing: Option<MatRef<'_, f64>>,
        weight: f64,
        dx: MatMut<'_, f64>,
        dtheta: &mut [f64],
        d_inducing: Option<MatMut<'_, f64>>,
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
        self.dz.fill(0.0);
        self.dout.fill(0.0);
        let eval = self
            .term
            .evaluate(
                kernel,
                self.z.as_ref(),
                inducing,
                self.xout.as_ref(),
                None,
                weight,
                TermGrads {
                    dx: self.dz.as_mut(),
                    dtheta,
                    dy: Some(self.dout.as_mut()),
                    dw: None,
                    dz: d_inducing,
                },
            )
            .map_err(dynamics_error)?;
        let mut dx = dx;
        self.index
            .scatter_inputs_grad(self.dz.as_ref(), dx.as_mut());
        self.index
            .scatter_outputs_grad(self.dout.as_ref(), dx.as_mut());
        Ok(eval)
    }
}

/// An error of the dynamics GP: kernel and Gaussian errors keep the dynamics' own variants
/// ("dynamics kernel: …", "dynamics term: …"), so a message says which term failed.
pub(crate) fn dynamics_error(e: gplvm::GplvmError) -> GpdmError {
    match e {
        gplvm::GplvmError::Kernel(k) => GpdmError::Kernel(k),
        gplvm::GplvmError::Gaussian(g) => GpdmError::Gaussian(g),
        other => GpdmError::Gplvm(other),
    }
}
