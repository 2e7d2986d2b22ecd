//! The simulator's seeded random source: every draw of a trial comes from its seed, so a trial
//! is a pure function of (scenario, configuration, seed).

use vinepilot_hal::fault::SplitMix64;

/// A seeded random source with the draws the simulator needs.
pub struct Rng(pub(crate) SplitMix64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Approximately standard normal: the sum of four uniforms (16 bits each, from one draw),
    /// centred and scaled to unit variance (Irwin–Hall; tails end at ±3.46 σ). Cheap enough for
    /// per-pixel depth noise, and deterministic.
    pub fn gauss(&mut self) -> f64 {
        let b = self.0.next_u64();
        let sum: u64 = (0..4).map(|k| (b >> (16 * k)) & 0xFFFF).sum();
        (sum as f64 / 65536.0 - 2.0) * 3f64.sqrt()
    }
    /// 64 random bits.
    pub fn bits(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// An independent generator derived from this one.
    pub fn fork(&mut self) -> SplitMix64 {
        SplitMix64::new(self.0.next_u64())
    }
}
