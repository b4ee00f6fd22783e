//! Packing of model parameters into the flat vector the optimiser sees.
//!
//! Layout used by the models: the latents X column by column (entry (i, c) at
//! c·N + i), then the inducing inputs of each sparse term (column by column, in the order
//! of the terms), then each kernel's **free** parameters in the kernel's own flat
//! order (fixed ones are left out and never change), then ln w_d when W is learned.

use gp_kernels::{AnyKernel, Kernel, KernelError};

/// The free parameters of a kernel: indices into its flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParams {
    free: Vec<usize>,
    full: Vec<f64>,
}

impl FreeParams {
    /// The free parameters of `kernel` (respecting its fixed mask).
    pub fn new(kernel: &AnyKernel) -> Self {
        let free = kernel
            .fixed_mask()
            .iter()
            .enumerate()
            .filter(|(_, f)| !**f)
            .map(|(i, _)| i)
            .collect();
        Self {
            free,
            full: kernel.params(),
        }
    }

    /// Number of free parameters.
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// Whether there is no free parameter.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// Indices of the free parameters.
    pub fn indices(&self) -> &[usize] {
        &self.free
    }

    /// Writes the free parameters of `kernel` into `out`.
    pub fn get(&mut self, kernel: &AnyKernel, out: &mut [f64]) {
        kernel.params_into(&mut self.full);
        for (o, &i) in out.iter_mut().zip(&self.free) {
            *o = self.full[i];
        }
    }

    /// Sets the free parameters of `kernel` from `values` (fixed ones unchanged).
    ///
    /// # Errors
    /// [`KernelError::NonFiniteParam`] on a non-finite value.
    pub fn set(&mut self, kernel: &mut AnyKernel, values: &[f64]) -> Result<(), KernelError> {
        kernel.params_into(&mut self.full);
        for (&v, &i) in values.iter().zip(&self.free) {
            self.full[i] = v;
        }
        kernel.set_params(&self.full)
    }

    /// Gathers the gradient of the free parameters from a full gradient.
    pub fn gather(&self, full_grad: &[f64], out: &mut [f64]) {
        for (o, &i) in out.iter_mut().zip(&self.free) {
            *o = full_grad[i];
        }
    }
}

/// Copies X (N×q) column by column into `out` (length N·q).
pub fn pack_matrix(x: faer::MatRef<'_, f64>, out: &mut [f64]) {
    let n = x.nrows();
    for c in 0..x.ncols() {
        for i in 0..n {
            out[c * n + i] = x[(i, c)];
        }
    }
}

/// Copies `src` (length N·q, column by column) into X (N×q).
pub fn unpack_matrix(src: &[f64], mut x: faer::MatMut<'_, f64>) {
    let n = x.nrows();
    for c in 0..x.ncols() {
        for i in 0..n {
            x[(i, c)] = src[c * n + i];
        }
    }
}

/// Unpacks a column-major block of the parameter vector into `m`, refusing a non-finite entry.
///
/// # Errors
/// [`crate::GplvmError::NonFiniteData`] naming `what`, row and column.
pub fn unpack_checked(
    what: &'static str,
    src: &[f64],
    m: faer::MatMut<'_, f64>,
) -> Result<(), crate::GplvmError> {
    let rows = m.nrows().max(1);
    if let Some(i) = src.iter().position(|v| !v.is_finite()) {
        return Err(crate::GplvmError::NonFiniteData {
            what,
            row: i % rows,
            col: i / rows,
        });
    }
    unpack_matrix(src, m);
    Ok(())
}
