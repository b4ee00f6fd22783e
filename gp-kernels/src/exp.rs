//! The exponential function for the stationary kernels, four lanes at a time.
//!
//! The profile of every stationary kernel calls `exp` once per pair of points, which made
//! glibc's scalar `exp` the largest single cost of a Gram matrix and its back-propagation.
//! [`exp_in_place`] evaluates a whole slice with AVX2 and FMA when the CPU has both (four
//! values per instruction), and [`exp`] is the same computation for one value; both give
//! identical results on every machine, because the arithmetic is the same sequence of
//! correctly rounded operations and fused multiply-adds whether it runs in vector lanes or
//! through [`f64::mul_add`].
//!
//! The method is the classical one:
//!
//! ```text
//! x = k ln 2 + r,   k = round(x / ln 2),   |r| ≤ ln 2 / 2
//! r = (x − k ln2_hi) − k ln2_lo          (Cody–Waite: ln2_hi has 32 trailing zero bits,
//!                                          so k ln2_hi is exact)
//! eʳ ≈ Σ_{n=0}^{13} rⁿ / n!              (Horner; truncation error < 5e-18 eʳ)
//! eˣ = eʳ · 2^⌊k/2⌋ · 2^(k−⌊k/2⌋)       (two power-of-two factors, so results near the
//!                                          overflow threshold and in the subnormal range
//!                                          are scaled correctly)
//! ```
//!
//! x is first clamped to [−746, 710], outside of which eˣ rounds to 0 or overflows to +∞
//! anyway; NaN stays NaN. The error is within 1 ulp of the exact value over the whole range
//! (checked against glibc's `exp` in the tests below).

/// log₂ e.
const LOG2E: f64 = std::f64::consts::LOG2_E;
/// 1.5 · 2⁵²: adding it rounds a value of magnitude < 2⁵¹ to an integer, which then sits in
/// the low mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// High part of ln 2 (0.6931471803691238, 32 trailing zero bits; fdlibm's `ln2_hi`).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
/// ln 2 − `LN2_HI`, rounded (fdlibm's `ln2_lo`, 1.9082149292705877e-10).
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// Below this eˣ rounds to 0.
const X_MIN: f64 = -746.0;
/// Above this eˣ overflows.
const X_MAX: f64 = 710.0;

/// 1/n! for n = 0..=13, the Taylor coefficients of eʳ.
const C: [f64; 14] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// eˣ for one value (the same result as [`exp_in_place`] gives for it).
#[inline]
pub(crate) fn exp(x: f64) -> f64 {
    let x = if x.is_nan() { x } else { x.clamp(X_MIN, X_MAX) };
    let t = x.mul_add(LOG2E, SHIFT);
    let k = t - SHIFT;
    let r = (-k).mul_add(LN2_HI, x);
    let r = (-k).mul_add(LN2_LO, r);
    let p = poly(r);
    let ki = t.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    let (s1, s2) = scales(ki);
    p * s1 * s2
}

/// Σ_{n=0}^{13} rⁿ/n! as 1 + r(1 + r t(r)), with t(r) = Σ_{n=2}^{13} rⁿ⁻²/n! by Estrin's
/// scheme (pairs, then powers r², r⁴), so the chain of dependent multiply-adds is 7 long
/// instead of Horner's 13; the last two steps are Horner's, which keeps the leading terms
/// to one rounding each. The vector path repeats these operations lane by lane.
#[inline(always)]
fn poly(r: f64) -> f64 {
    let r2 = r * r;
    let r4 = r2 * r2;
    let e0 = C[3].mul_add(r, C[2]);
    let e1 = C[5].mul_add(r, C[4]);
    let e2 = C[7].mul_add(r, C[6]);
    let e3 = C[9].mul_add(r, C[8]);
    let e4 = C[11].mul_add(r, C[10]);
    let e5 = C[13].mul_add(r, C[12]);
    let q0 = e1.mul_add(r2, e0);
    let q1 = e3.mul_add(r2, e2);
    let q2 = e5.mul_add(r2, e4);
    let tail = q2.mul_add(r4, q1).mul_add(r4, q0);
    tail.mul_add(r, C[1]).mul_add(r, C[0])
}

/// 2^⌊k/2⌋ and 2^(k−⌊k/2⌋) as doubles, by integer operations on the exponent field (the
/// same operations as the vector path: no arithmetic shift of 64-bit lanes in AVX2, so
/// ⌊k/2⌋ is taken as ((k + 2048) >> 1) − 1024 with a logical shift).
#[inline(always)]
fn scales(k: i64) -> (f64, f64) {
    let half = (((k.wrapping_add(2048)) as u64) >> 1) as i64 - 1024;
    let s1 = ((half + 1023) as u64) << 52;
    let s2 = ((k - half + 1023) as u64) << 52;
    (f64::from_bits(s1), f64::from_bits(s2))
}

/// Replaces every value of `v` by its exponential.
#[inline]
pub(crate) fn exp_in_place(v: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above), the only
            // requirement of the `target_feature` function.
            unsafe { exp_in_place_avx2(v) };
            return;
        }
    }
    for x in v {
        *x = exp(*x);
    }
}

/// [`exp_in_place`] with AVX2 and FMA: four values per step, the last `len % 4` through a
/// padded register, so every value takes the same path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_in_place_avx2(v: &mut [f64]) {
    use std::arch::x86_64::{
        __m256d, _mm256_add_epi64, _mm256_castpd_si256, _mm256_castsi256_pd, _mm256_fmadd_pd,
        _mm256_loadu_pd, _mm256_max_pd, _mm256_min_pd, _mm256_mul_pd, _mm256_set1_epi64x,
        _mm256_set1_pd, _mm256_slli_epi64, _mm256_srli_epi64, _mm256_storeu_pd, _mm256_sub_epi64,
        _mm256_sub_pd,
    };

    #[inline(always)]
    unsafe fn lanes(x: __m256d) -> __m256d {
        // SAFETY: register-only intrinsics, in a function compiled with AVX2 and FMA.
        #[allow(unused_unsafe)]
        unsafe {
            // max/min return their second operand when either is NaN, so NaN passes through.
            let x = _mm256_min_pd(
                _mm256_set1_pd(X_MAX),
                _mm256_max_pd(_mm256_set1_pd(X_MIN), x),
            );
            let shift = _mm256_set1_pd(SHIFT);
            let t = _mm256_fmadd_pd(x, _mm256_set1_pd(LOG2E), shift);
            let k = _mm256_sub_pd(t, shift);
            let nk = _mm256_sub_pd(_mm256_set1_pd(0.0), k);
            let r = _mm256_fmadd_pd(nk, _mm256_set1_pd(LN2_HI), x);
            let r = _mm256_fmadd_pd(nk, _mm256_set1_pd(LN2_LO), r);
            // poly(r), operation by operation.
            let c = |i: usize| _mm256_set1_pd(C[i]);
            let r2 = _mm256_mul_pd(r, r);
            let r4 = _mm256_mul_pd(r2, r2);
            let e0 = _mm256_fmadd_pd(c(3), r, c(2));
            let e1 = _mm256_fmadd_pd(c(5), r, c(4));
            let e2 = _mm256_fmadd_pd(c(7), r, c(6));
            let e3 = _mm256_fmadd_pd(c(9), r, c(8));
            let e4 = _mm256_fmadd_pd(c(11), r, c(10));
            let e5 = _mm256_fmadd_pd(c(13), r, c(12));
            let q0 = _mm256_fmadd_pd(e1, r2, e0);
            let q1 = _mm256_fmadd_pd(e3, r2, e2);
            let q2 = _mm256_fmadd_pd(e5, r2, e4);
            let tail = _mm256_fmadd_pd(_mm256_fmadd_pd(q2, r4, q1), r4, q0);
            let p = _mm256_fmadd_pd(_mm256_fmadd_pd(tail, r, c(1)), r, c(0));
            let ki = _mm256_sub_epi64(
                _mm256_castpd_si256(t),
                _mm256_set1_epi64x(SHIFT.to_bits() as i64),
            );
            let half = _mm256_sub_epi64(
                _mm256_srli_epi64::<1>(_mm256_add_epi64(ki, _mm256_set1_epi64x(2048))),
                _mm256_set1_epi64x(1024),
            );
            let bias = _mm256_set1_epi64x(1023);
            let s1 = _mm256_slli_epi64::<52>(_mm256_add_epi64(half, bias));
            let s2 = _mm256_slli_epi64::<52>(_mm256_add_epi64(_mm256_sub_epi64(ki, half), bias));
            _mm256_mul_pd(
                _mm256_mul_pd(p, _mm256_castsi256_pd(s1)),
                _mm256_castsi256_pd(s2),
            )
        }
    }

    let mut chunks = v.chunks_exact_mut(4);
    for c in &mut chunks {
        // SAFETY: `c` has exactly four elements; unaligned loads and stores.
        unsafe {
            let y = lanes(_mm256_loadu_pd(c.as_ptr()));
            _mm256_storeu_pd(c.as_mut_ptr(), y);
        }
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let mut pad = [0.0f64; 4];
        pad[..rest.len()].copy_from_slice(rest);
        // SAFETY: `pad` has four elements.
        unsafe {
            let y = lanes(_mm256_loadu_pd(pad.as_ptr()));
            _mm256_storeu_pd(pad.as_mut_ptr(), y);
        }
        rest.copy_from_slice(&pad[..rest.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place between two finite positive doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    fn check_against_libm(xs: &[f64]) {
        let mut v = xs.to_vec();
        exp_in_place(&mut v);
        for (&x, &y) in xs.iter().zip(&v) {
            assert_eq!(
                y.to_bits(),
                exp(x).to_bits(),
                "slice and scalar differ at {x}"
            );
            let want = x.exp();
            if want == 0.0 || want.is_infinite() {
                assert_eq!(y, want, "at {x}");
            } else if want < f64::MIN_POSITIVE {
                // Subnormal results: absolute error within one subnormal step.
                assert!(ulps(y, want) <= 1, "at {x}: {y} vs {want}");
            } else {
                assert!(
                    ulps(y, want) <= 1,
                    "at {x}: {y} vs {want} ({} ulp)",
                    ulps(y, want)
                );
            }
        }
    }

    #[test]
    fn special_values() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(1000.0), f64::INFINITY);
        assert_eq!(exp(-1000.0), 0.0);
        let mut v = [0.0, f64::NAN, f64::NEG_INFINITY, f64::INFINITY, 1.0];
        exp_in_place(&mut v);
        assert_eq!(v[0], 1.0);
        assert!(v[1].is_nan());
        assert_eq!((v[2], v[3]), (0.0, f64::INFINITY));
        assert_eq!(v[4].to_bits(), exp(1.0).to_bits());
    }

    #[test]
    fn edges_of_the_range() {
        // Near overflow, around the smallest normal, through the subnormals to zero, and
        // every length of tail.
        let xs: Vec<f64> = [
            709.78, 709.0, 708.4, -708.39, -708.4, -720.0, -740.0, -745.1, -745.2,
        ]
        .into_iter()
        .chain((0..200).map(|i| -0.5 * i as f64 * 0.0173))
        .collect();
        for len in 0..xs.len() {
            check_against_libm(&xs[..len]);
        }
    }

    #[test]
    fn dense_grid_of_kernel_arguments() {
        // −s²/2 for s² on a fine grid: the range the RBF profile uses.
        let xs: Vec<f64> = (0..200_001).map(|i| -(i as f64) * 3.7e-3).collect();
        check_against_libm(&xs);
    }

    proptest! {
        #[test]
        fn within_one_ulp_of_libm(xs in proptest::collection::vec(-746.0f64..710.0, 0..40)) {
            check_against_libm(&xs);
        }
    }
}
