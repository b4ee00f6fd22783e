//! Small allocation-free vector kernels on slices.

/// Σ aᵢ bᵢ.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Σ (aᵢ − bᵢ) cᵢ, summed in index order (as a BLAS `ddot` of the difference with c).
pub(crate) fn diff_dot(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    a.iter().zip(b).zip(c).map(|((x, y), z)| (x - y) * z).sum()
}

/// out = x + t·d.
pub(crate) fn step_into(out: &mut [f64], x: &[f64], t: f64, d: &[f64]) {
    for ((o, &xi), &di) in out.iter_mut().zip(x).zip(d) {
        *o = xi + t * di;
    }
}

/// out = −g.
pub(crate) fn negate_into(out: &mut [f64], g: &[f64]) {
    for (o, &gi) in out.iter_mut().zip(g) {
        *o = -gi;
    }
}

/// d = β·d − g.
pub(crate) fn scale_sub(d: &mut [f64], beta: f64, g: &[f64]) {
    for (di, &gi) in d.iter_mut().zip(g) {
        *di = beta * *di - gi;
    }
}
