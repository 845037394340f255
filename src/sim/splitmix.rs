//! A small seeded generator for random sweep plans and test states.

/// splitmix64: seeded, platform-independent, one `u64` of state. Not for
/// noise models (the sensor uses ChaCha8); for picking sample points.
///
/// ```
/// let mut a = adpsim::sim::SplitMix64(7);
/// let mut b = adpsim::sim::SplitMix64(7);
/// assert_eq!(a.unit(), b.unit());
/// assert!((0.0..1.0).contains(&a.uniform(0.0, 1.0)));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next value, uniform in `[0, 1)` with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// `n` uniform values in `[lo, hi)`.
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}
