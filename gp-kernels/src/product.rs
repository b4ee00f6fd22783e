//! Product of kernels: k(x, x') = Π_t k_t(x, x').
//!
//! Unlike the other combinators, a product needs N×N temporaries: evaluation
//! keeps the running product and one factor (two N×N buffers), and
//! back-propagation keeps every factor's Gram K_t plus one buffer for
//! dL/dK_t = G ∘ Π_{s≠t} K_s (number of factors + 1 buffers of N×N).

use faer::{Mat, MatMut, MatRef};
use serde::{Deserialize, Serialize};

use crate::eval::{Eval, Part, mirror_lower};
use crate::sum::list_params_impl;
use crate::{AnyKernel, KernelError};

/// Product of kernels. Flat parameters: the factors' parameters concatenated in
/// order. Parameter names are prefixed `product[t].`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Product {
    pub(crate) terms: Vec<AnyKernel>,
}

const NAME: &str = "product";

impl Product {
    /// The factors, in order.
    pub fn terms(&self) -> &[AnyKernel] {
        &self.terms
    }

    /// Every factor's matrix k_t(a, b), each in its own Na×Nb buffer.
    fn factors(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        gram: bool,
    ) -> Result<Vec<Mat<f64>>, KernelError> {
        self.terms
            .iter()
            .map(|t| {
                let mut k = Mat::zeros(a.nrows(), b.nrows());
                if gram {
                    t.add_gram(a, 1.0, k.as_mut(), Part::Full)?;
                } else {
                    t.add_cross(a, b, 1.0, k.as_mut())?;
                }
                Ok(k)
            })
            .collect()
    }

    fn add_matrix(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        gram: bool,
        alpha: f64,
        mut out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        let (na, nb) = (a.nrows(), b.nrows());
        let mut p = Mat::<f64>::zeros(na, nb);
        let mut f = Mat::<f64>::zeros(na, nb);
        for (t, term) in self.terms.iter().enumerate() {
            let target = if t == 0 { p.as_mut() } else { f.as_mut() };
            if gram {
                term.add_gram(a, 1.0, target, Part::Full)?;
            } else {
                term.add_cross(a, b, 1.0, target)?;
            }
            if t > 0 {
                for j in 0..nb {
                    for i in 0..na {
                        p[(i, j)] *= f[(i, j)];
                    }
                }
                f.fill(0.0);
            }
        }
        for j in 0..nb {
            for i in 0..na {
                out[(i, j)] += alpha * p[(i, j)];
            }
        }
        Ok(())
    }

    /// Back-propagation for both the Gram (`gram = true`, dx gets both sides)
    /// and the cross case (`db`: dL/dB too).
    #[allow(clippy::too_many_arguments)]
    fn backprop(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        gram: bool,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        mut da: MatMut<'_, f64>,
        mut db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        let (na, nb) = (a.nrows(), b.nrows());
        let ks = self.factors(a, b, gram)?;
        let mut h = Mat::<f64>::zeros(na, nb);
        let mut dot = 0.0;
        let mut off = 0;
        for (t, term) in self.terms.iter().enumerate() {
            for j in 0..nb {
                for i in 0..na {
                    let mut v = alpha * g[(i, j)];
                    for (s, k) in ks.iter().enumerate() {
                        if s != t {
                            v *= k[(i, j)];
                        }
                    }
                    h[(i, j)] = v;
                    if t == 0 {
                        dot += v * ks[0][(i, j)];
                    }
                }
            }
            let n = term.n_params();
            let th = &mut dtheta[off..off + n];
            if gram {
                term.backprop_gram(a, h.as_ref(), 1.0, th, da.as_mut(), Part::Full)?;
            } else {
                term.backprop_cross(
                    a,
                    b,
                    h.as_ref(),
                    1.0,
                    th,
                    da.as_mut(),
                    db.as_mut().map(|d| d.as_mut()),
                )?;
            }
            off += n;
        }
        Ok(dot)
    }
}

impl Eval for Product {
    fn name(&self) -> &'static str {
        NAME
    }

    list_params_impl!();

    fn add_gram(
        &self,
        x: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
        _part: Part,
    ) -> Result<(), KernelError> {
        // The whole matrix, which serves every part.
        self.add_matrix(x, x, true, alpha, out)
    }

    fn add_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        out: MatMut<'_, f64>,
    ) -> Result<(), KernelError> {
        self.add_matrix(a, b, false, alpha, out)
    }

    fn add_diag(&self, x: MatRef<'_, f64>, alpha: f64, out: &mut [f64]) -> Result<(), KernelError> {
        let mut p = vec![1.0; x.nrows()];
        let mut f = vec![0.0; x.nrows()];
        for term in &self.terms {
            f.iter_mut().for_each(|v| *v = 0.0);
            term.add_diag(x, 1.0, &mut f)?;
            p.iter_mut().zip(&f).for_each(|(p, f)| *p *= f);
        }
        out.iter_mut().zip(&p).for_each(|(o, p)| *o += alpha * p);
        Ok(())
    }

    fn backprop_gram(
        &self,
        x: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        dx: MatMut<'_, f64>,
        part: Part,
    ) -> Result<f64, KernelError> {
        match part {
            Part::Full => self.backprop(x, x, true, g, alpha, dtheta, dx, None),
            // The factors' products need the whole symmetric matrix.
            Part::Lower => {
                let full = mirror_lower(g);
                self.backprop(x, x, true, full.as_ref(), alpha, dtheta, dx, None)
            }
        }
    }

    /// d = Π_t d_t: factor t gets dL/dd_t = g ∘ Π_{s≠t} d_s.
    fn backprop_diag(
        &self,
        x: MatRef<'_, f64>,
        g: &[f64],
        alpha: f64,
        dtheta: &mut [f64],
        mut dx: MatMut<'_, f64>,
    ) -> Result<f64, KernelError> {
        let n = x.nrows();
        let mut ds = Vec::with_capacity(self.terms.len());
        for term in &self.terms {
            let mut d = vec![0.0; n];
            term.add_diag(x, 1.0, &mut d)?;
            ds.push(d);
        }
        let mut h = vec![0.0; n];
        let mut dot = 0.0;
        let mut off = 0;
        for (t, term) in self.terms.iter().enumerate() {
            for (i, hi) in h.iter_mut().enumerate() {
                let mut v = alpha * g[i];
                for (s, d) in ds.iter().enumerate() {
                    if s != t {
                        v *= d[i];
                    }
                }
                *hi = v;
                if t == 0 {
                    dot += v * ds[0][i];
                }
            }
            let np = term.n_params();
            term.backprop_diag(x, &h, 1.0, &mut dtheta[off..off + np], dx.as_mut())?;
            off += np;
        }
        Ok(dot)
    }

    /// 0 when no factor has a white part. A white factor δ_ij times k makes the δ part
    /// δ_ij k(x_i, x_i), which is not a constant variance in general: an error.
    fn white_variance(&self) -> Result<f64, KernelError> {
        for term in &self.terms {
            if term.white_variance()? != 0.0 {
                return Err(KernelError::Invalid {
                    kernel: NAME,
                    reason: "white noise inside a product is not a constant noise variance \
                             (put the white term in a sum)"
                        .into(),
                });
            }
        }
        Ok(0.0)
    }

    fn backprop_white_variance(
        &self,
        _alpha: f64,
        _dtheta: &mut [f64],
    ) -> Result<f64, KernelError> {
        self.white_variance().map(|_| 0.0)
    }

    fn backprop_cross(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        g: MatRef<'_, f64>,
        alpha: f64,
        dtheta: &mut [f64],
        da: MatMut<'_, f64>,
        db: Option<MatMut<'_, f64>>,
    ) -> Result<f64, KernelError> {
        self.backprop(a, b, false, g, alpha, dtheta, da, db)
    }
}
