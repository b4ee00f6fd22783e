//! [`LaggedIndex`]: which rows of X are dynamics inputs and outputs (paper eqns. 3-4).
//!
//! For dynamics of order p, every frame t with t ≥ p inside its sequence (counting
//! from 0) is an output x_t, and its input is the row
//! z_t = [x_{t-1}, x_{t-2}, …, x_{t-p}] of width p·q (column block j holds
//! x_{t-1-j}). The first p frames of each sequence are outputs of no pair; they get
//! the Gaussian prior of the initial states ([`LaggedIndex::initial_rows`]).
//! No pair crosses a sequence boundary.

use faer::reborrow::ReborrowMut;
use faer::{MatMut, MatRef};

use crate::{GpdmError, Sequences};

/// Row bookkeeping of the lagged dynamics data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaggedIndex {
    order: usize,
    n_total: usize,
    /// Global row of each output x_t.
    out_rows: Vec<usize>,
    /// The first `order` rows of each sequence.
    initial: Vec<usize>,
}

impl LaggedIndex {
    /// The index for `seqs` and dynamics order `order` (1 or 2).
    ///
    /// # Errors
    /// [`GpdmError::BadOrder`] unless order is 1 or 2,
    /// [`GpdmError::SequenceTooShort`] if a sequence has fewer than order + 1 frames.
    pub fn new(seqs: &Sequences, order: usize) -> Result<Self, GpdmError> {
        if !(1..=2).contains(&order) {
            return Err(GpdmError::BadOrder { order });
        }
        seqs.check(seqs.n_total(), order)?;
        let mut out_rows = Vec::new();
        let mut initial = Vec::new();
        for (&start, &len) in seqs.starts().iter().zip(seqs.lengths()) {
            initial.extend(start..start + order);
            out_rows.extend(start + order..start + len);
        }
        Ok(Self {
            order,
            n_total: seqs.n_total(),
            out_rows,
            initial,
        })
    }

    /// The dynamics order p.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Number of rows of X this index is for (N).
    pub fn n_total(&self) -> usize {
        self.n_total
    }

    /// Number of dynamics pairs: N minus p per sequence.
    pub fn n_out(&self) -> usize {
        self.out_rows.len()
    }

    /// Global row of each output x_t.
    pub fn output_rows(&self) -> &[usize] {
        &self.out_rows
    }

    /// The first `order` rows of each sequence (they get the Gaussian prior).
    pub fn initial_rows(&self) -> &[usize] {
        &self.initial
    }

    fn check(&self, what: &str, x: (usize, usize), out: (usize, usize), width: usize) {
        assert!(
            x.0 == self.n_total && out == (self.n_out(), width),
            "LaggedIndex::{what}: X is {}x{}, out is {}x{}; expected X {}x{} and out {}x{}",
            x.0,
            x.1,
            out.0,
            out.1,
            self.n_total,
            x.1,
            self.n_out(),
            width
        );
    }

    /// Writes the inputs z_t = [x_{t-1}, …, x_{t-p}] as the rows of `out` (n_out × p·q).
    ///
    /// # Panics
    /// If X is not N×q or `out` is not n_out × p·q (a programming error).
    pub fn inputs_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) {
        let q = x.ncols();
        self.check(
            "inputs_into",
            (x.nrows(), q),
            (out.nrows(), out.ncols()),
            self.order * q,
        );
        let mut out = out;
        for j in 0..self.order {
            for c in 0..q {
                let src = x.col(c);
                let mut dst = out.rb_mut().col_mut(j * q + c);
                for (i, &t) in self.out_rows.iter().enumerate() {
                    dst[i] = src[t - 1 - j];
                }
            }
        }
    }

    /// Writes the outputs x_t as the rows of `out` (n_out × q).
    ///
    /// # Panics
    /// If X is not N×q or `out` is not n_out × q (a programming error).
    pub fn outputs_into(&self, x: MatRef<'_, f64>, out: MatMut<'_, f64>) {
        let q = x.ncols();
        self.check(
            "outputs_into",
            (x.nrows(), q),
            (out.nrows(), out.ncols()),
            q,
        );
        let mut out = out;
        for c in 0..q {
            let src = x.col(c);
            let mut dst = out.rb_mut().col_mut(c);
            for (i, &t) in self.out_rows.iter().enumerate() {
                dst[i] = src[t];
            }
        }
    }

    /// Adds dL/dZ (n_out × p·q, the gradient w.r.t. the inputs) into dL/dX (N×q).
    ///
    /// # Panics
    /// On shapes that disagree (a programming error).
    pub fn scatter_inputs_grad(&self, d_in: MatRef<'_, f64>, dx: MatMut<'_, f64>) {
        let q = dx.ncols();
        self.check(
            "scatter_inputs_grad",
            (dx.nrows(), q),
            (d_in.nrows(), d_in.ncols()),
            self.order * q,
        );
        let mut dx = dx;
        for j in 0..self.order {
            for c in 0..q {
                let src = d_in.col(j * q + c);
                let mut dst = dx.rb_mut().col_mut(c);
                for (i, &t) in self.out_rows.iter().enumerate() {
                    dst[t - 1 - j] += src[i];
                }
            }
        }
    }

    /// Adds dL/dX_out (n_out × q) into dL/dX (N×q).
    ///
    /// # Panics
    /// On shapes that disagree (a programming error).
    pub fn scatter_outputs_grad(&self, d_out: MatRef<'_, f64>, dx: MatMut<'_, f64>) {
        let q = dx.ncols();
        self.check(
            "scatter_outputs_grad",
            (dx.nrows(), q),
            (d_out.nrows(), d_out.ncols()),
            q,
        );
        let mut dx = dx;
        for c in 0..q {
            let src = d_out.col(c);
            let mut dst = dx.rb_mut().col_mut(c);
            for (i, &t) in self.out_rows.iter().enumerate() {
                dst[t] += src[i];
            }
        }
    }
}
