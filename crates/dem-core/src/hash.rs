//! A stable hash of the bits of a state, for determinism checks and run summaries.

/// 64-bit FNV-1a over a stream of `f64` bit patterns and integers.
#[derive(Clone, Copy, Debug)]
pub struct StateHasher(u64);

impl Default for StateHasher {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl StateHasher {
    /// Feeds one 64-bit word.
    #[inline]
    pub fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Feeds the bit pattern of an `f64`.
    #[inline]
    pub fn f64(&mut self, x: f64) {
        self.word(x.to_bits());
    }
    /// The hash value.
    pub fn finish(&self) -> u64 {
        self.0
    }
}
