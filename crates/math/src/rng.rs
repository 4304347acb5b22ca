//! One small seeded generator for everything that must come out the same
//! on every run: RANSAC's samples, synthetic scenes and their noise, the
//! examples' and benchmarks' inputs.

/// SplitMix64 (Steele, Lea and Flood, 2014): 64 bits of state, a fixed
/// stream per seed on every platform. Not for cryptography.
///
/// ```
/// use phalanx_math::SplitMix64;
/// let mut a = SplitMix64::new(7);
/// let mut b = SplitMix64::new(7);
/// assert_eq!(a.next_u64(), b.next_u64());
/// let u = a.uniform();
/// assert!((0.0..1.0).contains(&u));
/// assert!(a.below(10) < 10);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// The stream of `seed`.
    pub const fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n`; 0 for `n == 0`.
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// Uniform in `[0, 1)`, on a grid of 2⁻⁵³.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[-1, 1)`, on a grid of 2⁻⁵².
    pub fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// A standard normal draw (Box–Muller on two draws from `(0, 1)`,
    /// so the logarithm is finite).
    pub fn gaussian(&mut self) -> f64 {
        let mut open = || ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (a, b) = (open(), open());
        (-2.0 * a.ln()).sqrt() * (2.0 * core::f64::consts::PI * b).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_is_splitmix64s() {
        // The first outputs of SplitMix64 from seed 0, as its reference
        // implementation prints them.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn draws_stay_in_their_ranges_and_look_like_their_laws() {
        let mut r = SplitMix64::new(42);
        let n = 20_000;
        let (mut sum_u, mut sum_s, mut sum_g, mut sum_g2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (u, s, g) = (r.uniform(), r.symmetric(), r.gaussian());
            assert!((0.0..1.0).contains(&u) && (-1.0..1.0).contains(&s) && g.is_finite());
            assert!(r.below(7) < 7);
            sum_u += u;
            sum_s += s;
            sum_g += g;
            sum_g2 += g * g;
        }
        let n = f64::from(n);
        assert!((sum_u / n - 0.5).abs() < 0.01);
        assert!((sum_s / n).abs() < 0.02);
        assert!((sum_g / n).abs() < 0.03 && (sum_g2 / n - 1.0).abs() < 0.05);
        assert_eq!(r.below(0), 0);
    }
}
