//! The plain draws from one 64-bit output of a PCG stream
//! ([`crate::noise::stream_rng`]): uniform floats, a uniform index and the
//! exponential. Data path: a stream's `Lcg128Xsl64` → these →
//! the switching signal's dwell and mode ([`crate::switching`]), the
//! latency model's draws ([`crate::latency`]) and the ziggurat's wedge
//! test (`normal.rs`).

use rand::Rng;
use rand_pcg::Lcg128Xsl64;

/// Uniform in (0, 1]: the top 53 bits of one 64-bit output, plus one, times
/// 2⁻⁵³. Never 0, so −ln of it is finite.
#[inline]
pub(crate) fn uniform_open0(rng: &mut Lcg128Xsl64) -> f64 {
    ((rng.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform in [0, 1): the top 53 bits of one 64-bit output times 2⁻⁵³.
#[inline]
pub(crate) fn uniform_01(rng: &mut Lcg128Xsl64) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform integer in 0..k (k ≥ 1) by the widening multiply ⌊r·k / 2⁶⁴⌋ of
/// one 64-bit output r (bias < k/2⁶⁴, negligible for k ≤ 64 modes).
#[inline]
pub(crate) fn uniform_index(rng: &mut Lcg128Xsl64, k: usize) -> usize {
    ((u128::from(rng.next_u64()) * k as u128) >> 64) as usize
}

/// Exponential with mean `mean`, by inversion: −mean·ln(U), U ∈ (0, 1]
/// (ln by the `libm` crate, so the draw does not depend on the host).
#[inline]
pub(crate) fn exponential(rng: &mut Lcg128Xsl64, mean: f64) -> f64 {
    -mean * libm::log(uniform_open0(rng))
}
