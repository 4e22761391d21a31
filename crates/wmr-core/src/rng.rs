//! A small, seedable, portable pseudo-random generator (SplitMix64).
//!
//! Used for the NN's random initial input weights and, in `wmr-sim`, for noise and random
//! sweeps. It is deliberately self-contained so that the same seed gives the same bytes on every
//! platform and every version of every dependency.

/// SplitMix64 (Steele, Lea & Flood 2014): 64-bit state, passes BigCrush, trivially seedable.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from a seed; every seed (including 0) is valid.
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Derives an independent stream from `(seed, index)`, e.g. one per sweep run.
    pub fn for_stream(seed: u64, index: u64) -> Self {
        let mut g = Self::new(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        g.next_u64();
        g
    }

    /// Next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 53 bits of precision.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    #[inline]
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal by the Box–Muller transform (one value per call; the pair's second value
    /// is discarded so the stream position depends only on the number of calls). Where many
    /// values are drawn, [`normal_pair`](Self::normal_pair) gives two for the price of one.
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
    }

    /// Two independent standard normals from two uniforms by the Box–Muller transform (Box &
    /// Muller 1958): with `u₁ ∈ (0, 1]`, `u₂ ∈ [0, 1)`, `R = √(−2 ln u₁)`, `φ = 2π u₂`, the pair
    /// `(R cos φ, R sin φ)` is exactly bivariate standard normal. One `ln`, one `sqrt` and one
    /// `sincos` per two values. The first value is not the one [`normal`](Self::normal) would
    /// return (that uses `cos` alone, which may differ in the last bit).
    #[inline]
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = libm::sqrt(-2.0 * libm::log(u1));
        let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * u2);
        (r * c, r * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_moments_and_determinism() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = a.uniform();
            assert_eq!(x.to_bits(), b.uniform().to_bits());
            assert!((0.0..1.0).contains(&x));
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "var {var}");
    }

    /// Both values of a pair are standard normal and uncorrelated (means, variances, the
    /// covariance, and the fourth moment 3 of a normal).
    #[test]
    fn normal_pair_moments_and_independence() {
        let mut g = SplitMix64::new(42);
        let n = 200_000;
        let (mut s, mut s2, mut s4, mut sxy) = ([0.0; 2], [0.0; 2], [0.0; 2], 0.0);
        for _ in 0..n {
            let (a, b) = g.normal_pair();
            for (i, x) in [a, b].into_iter().enumerate() {
                s[i] += x;
                s2[i] += x * x;
                s4[i] += x * x * x * x;
            }
            sxy += a * b;
        }
        let nf = n as f64;
        for i in 0..2 {
            let mean = s[i] / nf;
            let var = s2[i] / nf - mean * mean;
            assert!(mean.abs() < 0.01, "value {i}: mean {mean}");
            assert!((var - 1.0).abs() < 0.015, "value {i}: var {var}");
            assert!((s4[i] / nf - 3.0).abs() < 0.1, "value {i}: fourth moment {}", s4[i] / nf);
        }
        assert!((sxy / nf).abs() < 0.01, "covariance {}", sxy / nf);
    }

    #[test]
    fn normal_moments() {
        let mut g = SplitMix64::new(42);
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = g.normal();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }
}
