//! Clearing the upper halves of the AVX registers after optimised linear algebra.
//!
//! faer's matrix-product micro-kernels (the hand-written AVX/AVX-512 kernels of its gemm
//! back-end) can return with the upper bits of the vector registers still set. On Intel CPUs
//! every later non-VEX (SSE-encoded) instruction then pays a transition or false-dependency
//! penalty, and ordinary scalar code compiled for baseline x86-64, glibc's `exp` included,
//! runs many times slower: measured here, an RBF Gram matrix (N = 400, D = 6) took 0.65 ms
//! before a faer product and 12–18 ms after one, and 0.6 ms again after `vzeroupper`.
//!
//! [`clear_upper_simd_state`] issues `vzeroupper` (when the CPU has AVX). Every public
//! [`Kernel`](crate::Kernel) method (of every node) calls it on entry, the kernels call it
//! after their own faer products and [`Custom`](crate::Custom) after the user's code; models
//! that call faer (Cholesky, products) and then do scalar work of their own call it too, which
//! is why the function is public (hidden from the documentation: a user of the kernels never
//! needs it).

/// Issues `vzeroupper` on x86-64 CPUs with AVX (a no-op elsewhere), so that scalar SSE code
/// after a faer product runs at full speed. Cheap (a cached feature check and one
/// instruction); safe to call at any time.
#[inline]
pub fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked above), which is all `vzeroupper` needs.
            unsafe { zero_upper_avx() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zero_upper_avx() {
    // SAFETY: only called when AVX is available; the intrinsic is known to the compiler, which
    // treats the upper halves of all vector registers as clobbered. (The intrinsic is safe
    // inside an AVX function on newer compilers, unsafe on the 1.85 minimum.)
    #[allow(unused_unsafe)]
    unsafe {
        std::arch::x86_64::_mm256_zeroupper()
    }
}
