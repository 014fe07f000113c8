//! Seeded, platform-stable random streams: the Brownian increments ΔW_k,
//! the switching signal's draws and the latency model's draws come from
//! three different PCG streams of the same seed, so changing the switching
//! or the latency never changes the noise path (nor each other).
//!
//! Generator: `rand_pcg::Pcg64` (= `Lcg128Xsl64`, PCG XSL-RR 128/64), a
//! fully specified algorithm whose output does not depend on the platform.
//! For a scenario seed `seed` and a stream constant `STREAM`:
//!
//! ```text
//! state  = (seed as u128).wrapping_mul(SEED_MIX) ^ STREAM
//! rng    = Lcg128Xsl64::new(state, STREAM)
//! ```
//!
//! `SEED_MIX` is odd, so seed ↦ state is a bijection for each stream; the
//! XOR with the stream constant gives the two streams different starting
//! states as well as different increments (PCG streams that share a state
//! are related by an affine map; different states avoid that).

use rand_pcg::Lcg128Xsl64;

use crate::normal::standard_normal;

/// Odd 128-bit multiplier mixing the 64-bit seed into the 128-bit PCG state
/// (the golden-ratio constant ⌊2¹²⁸/φ⌋ made odd).
pub const SEED_MIX: u128 = 0x9E37_79B9_7F4A_7C15_F39C_C060_5CED_C835;
/// Stream constant of the noise ΔW_k (PCG's reference default stream).
pub const NOISE_STREAM: u128 = 0x0a02_bdbf_7bb3_c0a7_ac28_fa16_a64a_bf96;
/// Stream constant of the switching signal's draws (dwell times, jumps):
/// PCG's 64-bit LCG multiplier followed by PCG32's default increment.
pub const SWITCH_STREAM: u128 = 0x5851_f42d_4c95_7f2d_1405_7b7e_f767_814f;

/// Stream constant of the latency model's draws (losses, delays).
pub const LATENCY_STREAM: u128 = 0xda3e_39cb_94b9_5bdb_9e37_79b9_7f4a_7c15;

/// The PCG generator of `seed` on stream `stream` (see the module doc).
pub fn stream_rng(seed: u64, stream: u128) -> Lcg128Xsl64 {
    let state = u128::from(seed).wrapping_mul(SEED_MIX) ^ stream;
    Lcg128Xsl64::new(state, stream)
}

/// The Brownian increments ΔW_k ~ N(0, dt) = √dt·Z_k, Z_k standard normal
/// (the ziggurat of `normal.rs`: `rand_distr::StandardNormal`'s algorithm
/// over the `libm` crate) from the noise stream [`NOISE_STREAM`] of the seed.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rng: Lcg128Xsl64,
    sqrt_dt: f64,
}

impl NoiseStream {
    /// Stream for a seed and a step.
    ///
    /// * `seed` — `sim.seed`, the scenario seed (shared with the switching,
    ///   which uses a different stream).
    /// * `dt` — dt, the integration step [s]; ΔW_k has variance dt.
    pub fn new(seed: u64, dt: f64) -> Self {
        NoiseStream {
            rng: stream_rng(seed, NOISE_STREAM),
            sqrt_dt: dt.sqrt(),
        }
    }

    /// Next ΔW_k = √dt · Z_k.
    #[inline]
    pub fn next_dw(&mut self) -> f64 {
        self.sqrt_dt * standard_normal(&mut self.rng)
    }
}
