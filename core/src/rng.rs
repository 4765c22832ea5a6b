//! Deterministic random numbers: one independent PCG32 stream per
//! (seed, pixel, sample), so images do not depend on the thread count.

use rand_core::Rng as _;
use rand_pcg::Pcg32;

/// A small PCG32 random number generator with f32 helpers.
#[derive(Clone, Debug)]
pub struct Rng(Pcg32);

/// SplitMix64 finalizer: a bijective 64-bit mixer.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for the given seed and stream.
    pub fn new(seed: u64, stream: u64) -> Self {
        Rng(Pcg32::new(mix64(seed), stream))
    }

    /// The generator of one camera sample: independent of every other
    /// (seed, pixel, sample) triple.
    pub fn for_sample(seed: u64, pixel: u64, sample: u64) -> Self {
        let state = mix64(seed ^ mix64(pixel ^ mix64(sample.wrapping_add(0x5851_f42d))));
        Rng(Pcg32::new(state, 0x0a02_bdbf_7bb3_c0a7))
    }

    /// A uniform number in [0, 1) with 24 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniform numbers in [0, 1).
    #[inline]
    pub fn uniform2(&mut self) -> [f32; 2] {
        [self.uniform(), self.uniform()]
    }

    /// A raw 32-bit value.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        self.0.next_u32()
    }
}
