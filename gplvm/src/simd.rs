//! Work-around for the AVX-to-SSE transition penalty after faer's matrix products.
//!
//! faer's matrix multiplication (through the `gemm` crate's AVX/AVX-512 micro-kernels)
//! can return with the upper halves of the vector registers "dirty". On Intel CPUs every
//! later legacy-SSE instruction then pays a state-transition or false-dependency penalty;
//! glibc's `exp` is such code, so after one matrix product every kernel evaluation
//! (one `exp` per pair of points) became 20-40× slower here (measured: the RBF Gram
//! matrix of 400 points took 1.3 ms before a faer product and 25-33 ms after it).
//! [`clear_upper_simd_state`] (the function of `gp-kernels`, re-exported) issues
//! `vzeroupper`, which ends that state; the models call it after their faer calls. It is a
//! no-op on CPUs without AVX and on other architectures.

pub use gp_kernels::clear_upper_simd_state;
