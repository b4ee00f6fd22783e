//! Maps with known Lyapunov spectra, for checking [`super::lyapunov_spectrum`] and
//! [`super::classify`], and as building blocks ([`ProductMap`]).

use faer::{Mat, MatMut};

use super::{Map, StabilityError, check_len, check_square};

/// The linear map s ↦ A s; its Lyapunov exponents are ln |λ_i(A)| (with multiplicity; a complex
/// pair gives two equal ones).
#[derive(Debug, Clone)]
pub struct LinearMap {
    a: Mat<f64>,
}

impl LinearMap {
    /// The map of the square matrix `a`.
    ///
    /// # Errors
    /// A matrix that is not square or has non-finite entries.
    pub fn new(a: Mat<f64>) -> Result<Self, StabilityError> {
        check_len("matrix columns", a.ncols(), a.nrows())?;
        for j in 0..a.ncols() {
            if a.col(j).iter().any(|v| !v.is_finite()) {
                return Err(StabilityError::NonFinite {
                    what: "matrix",
                    step: 0,
                });
            }
        }
        Ok(Self { a })
    }
}

impl Map for LinearMap {
    fn dim(&self) -> usize {
        self.a.nrows()
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        let n = self.dim();
        check_len("state", s.len(), n)?;
        check_len("output", out.len(), n)?;
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..n).map(|j| self.a[(i, j)] * s[j]).sum();
        }
        Ok(())
    }
    fn jacobian(&self, s: &[f64], mut out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        check_len("state", s.len(), self.dim())?;
        check_square(&out, self.dim())?;
        out.copy_from(self.a.as_ref());
        Ok(())
    }
}

/// The Hénon map (x, y) ↦ (1 − a x² + y, b x), Jacobian [[−2 a x, 1], [b, 0]] with
/// det = −b, so λ_1 + λ_2 = ln |b|; for a = 1.4, b = 0.3, λ_1 ≈ 0.419.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Henon {
    /// a.
    pub a: f64,
    /// b.
    pub b: f64,
}

impl Henon {
    /// The classical parameters a = 1.4, b = 0.3.
    pub fn classical() -> Self {
        Self { a: 1.4, b: 0.3 }
    }
}

impl Map for Henon {
    fn dim(&self) -> usize {
        2
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        check_len("state", s.len(), 2)?;
        check_len("output", out.len(), 2)?;
        out[0] = 1.0 - self.a * s[0] * s[0] + s[1];
        out[1] = self.b * s[0];
        Ok(())
    }
    fn jacobian(&self, s: &[f64], mut out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        check_len("state", s.len(), 2)?;
        check_square(&out, 2)?;
        out[(0, 0)] = -2.0 * self.a * s[0];
        out[(0, 1)] = 1.0;
        out[(1, 0)] = self.b;
        out[(1, 1)] = 0.0;
        Ok(())
    }
}

/// The Euler-discretised Hopf normal form r' = r + h(μ r − r³), θ' = θ + h ω, in Cartesian
/// coordinates u = (x, y) = r (cos θ, sin θ):
///
/// ```text
/// u' = f(r) R(hω) u,   f(r) = 1 + h(μ − r²),   ∂u'/∂u = R(hω) (f(r) I − 2h u uᵀ)
/// ```
///
/// For μ > 0 (and 0 < 2hμ < 2) the circle r*² = μ is an attracting invariant circle with
/// exponents 0 (the rotation) and ln |1 + h(μ − 3 r*²)| = ln |1 − 2hμ| (radial).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hopf {
    /// μ.
    pub mu: f64,
    /// ω.
    pub omega: f64,
    /// The step h.
    pub h: f64,
}

impl Hopf {
    /// The radial exponent ln |1 + h(μ − 3 r*²)| at r*² = μ.
    pub fn radial_exponent(&self) -> f64 {
        (1.0 + self.h * (self.mu - 3.0 * self.mu)).abs().ln()
    }
}

impl Map for Hopf {
    fn dim(&self) -> usize {
        2
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        check_len("state", s.len(), 2)?;
        check_len("output", out.len(), 2)?;
        let f = 1.0 + self.h * (self.mu - s[0] * s[0] - s[1] * s[1]);
        let (sn, cs) = (self.h * self.omega).sin_cos();
        out[0] = f * (cs * s[0] - sn * s[1]);
        out[1] = f * (sn * s[0] + cs * s[1]);
        Ok(())
    }
    fn jacobian(&self, s: &[f64], mut out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        check_len("state", s.len(), 2)?;
        check_square(&out, 2)?;
        let f = 1.0 + self.h * (self.mu - s[0] * s[0] - s[1] * s[1]);
        let (sn, cs) = (self.h * self.omega).sin_cos();
        let m = |i: usize, j: usize| {
            let delta = if i == j { 1.0 } else { 0.0 };
            f * delta - 2.0 * self.h * s[i] * s[j]
        };
        for j in 0..2 {
            out[(0, j)] = cs * m(0, j) - sn * m(1, j);
            out[(1, j)] = sn * m(0, j) + cs * m(1, j);
        }
        Ok(())
    }
}

/// The product of two maps, (s_a, s_b) ↦ (F_a(s_a), F_b(s_b)): block-diagonal Jacobian, the
/// union of the two spectra (two uncoupled Hopf oscillators give a torus).
#[derive(Debug, Clone)]
pub struct ProductMap<A, B> {
    /// The map of the first dim(A) coordinates.
    pub a: A,
    /// The map of the rest.
    pub b: B,
}

impl<A: Map, B: Map> Map for ProductMap<A, B> {
    fn dim(&self) -> usize {
        self.a.dim() + self.b.dim()
    }
    fn step(&self, s: &[f64], out: &mut [f64]) -> Result<(), StabilityError> {
        check_len("state", s.len(), self.dim())?;
        check_len("output", out.len(), self.dim())?;
        let na = self.a.dim();
        let (sa, sb) = s.split_at(na);
        let (oa, ob) = out.split_at_mut(na);
        self.a.step(sa, oa)?;
        self.b.step(sb, ob)
    }
    fn jacobian(&self, s: &[f64], mut out: MatMut<'_, f64>) -> Result<(), StabilityError> {
        let n = self.dim();
        check_len("state", s.len(), n)?;
        check_square(&out, n)?;
        let na = self.a.dim();
        out.fill(0.0);
        self.a
            .jacobian(&s[..na], out.as_mut().submatrix_mut(0, 0, na, na))?;
        self.b
            .jacobian(&s[na..], out.submatrix_mut(na, na, n - na, n - na))
    }
}
