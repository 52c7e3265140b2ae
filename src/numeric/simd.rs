//! Runtime choice of the vector instruction set for the hot kernels.
//!
//! The release build targets baseline x86-64 (SSE2, two `f64` lanes) so the
//! binary runs on any x86-64 machine. The projection of a track's 12 box
//! sigma points ([`crate::tracker::measurement::BoxSigmaPoints::project_all`]) is
//! a set of loops over 12 numbers and worth four lanes where the CPU has
//! AVX2, so it has a copy compiled with `#[target_feature(enable = "avx2")]`,
//! chosen by [`has_avx2`] (CMC1: 39.6 M -> 36.7 M instructions in the
//! tracker; the same for the sigma points' construction and the moments
//! made no difference or added instructions, so they have one copy). FMA
//! is deliberately not enabled: both copies round every operation the same
//! way and give the same results to the bit.

/// Whether this CPU has AVX2 (a cached atomic load after the first call).
#[inline(always)]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
