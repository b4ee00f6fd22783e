//! Work-around for the AVX-to-SSE transition penalty after faer's matrix products.
//!
//! faer's matrix multiplication (through the `gemm` crate's AVX/AVX-512 micro-kernels)
//! can return with the upper halves of the vector registers "dirty". On Intel CPUs every
//! later legacy-SSE instruction then pays a state-transition or false-dependency penalty;
//! glibc's `exp` is such code, so after one matrix product every kernel evaluation
//! (one `exp` per pair of points) became 20-40× slower here (measured: the RBF Gram
//! matrix of 400 points took 1.3 ms before a faer product and 25-33 ms after it).
//! [`clear_upper_simd_state`] issues `vzeroupper`, which ends that state; the models
//! call it after their faer calls. It is a no-op on CPUs without AVX and on other
//! architectures.

/// Clears the upper halves of the AVX registers (`vzeroupper`) when the CPU has AVX;
/// does nothing elsewhere. Cheap (one cached feature test and one instruction); call
/// it after faer matrix products and before scalar code that calls `libm`.
#[inline(never)]
pub fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX is present (checked at run time). `vzeroupper` only zeroes bits
            // 128 and above of the vector registers; the compiler knows this intrinsic's
            // effect, and no value lives in those bits across this non-inlined call.
            unsafe { std::arch::x86_64::_mm256_zeroupper() }
        }
    }
}
