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

/// Layers of the [`Ziggurat`].
const ZIG_LAYERS: usize = 256;
/// Start of the tail: the right edge `r` of the base layer (Marsaglia & Tsang 2000, for 256
/// layers).
const ZIG_R: f64 = 3.654_152_885_361_009;
/// Area of every layer, base strip and tail included, under `f(x) = e^{−x²/2}`.
const ZIG_V: f64 = 0.004_928_673_233_99;

/// Standard normal variates by the ziggurat method (Marsaglia & Tsang, "The Ziggurat Method for
/// Generating Random Variables", J. Stat. Softw. 5(8), 2000), with 256 layers of equal area
/// under `f(x) = e^{−x²/2}` and double-precision uniforms (as in Doornik's 2005 correction:
/// the layer index and the uniform come from disjoint bits of one 64-bit draw, so they are
/// independent).
///
/// Each draw is one 64-bit random number, a multiply and a compare 98.8 % of the time; the
/// rest evaluates one `exp` (or, in the tail beyond `r ≈ 3.654`, two `ln`). Exact: the result
/// has the standard normal distribution whatever the path (tested by moments and by the
/// Kolmogorov–Smirnov distance). The tables (4 kB) are computed once by [`Ziggurat::new`];
/// nothing allocates.
#[derive(Clone, Debug, PartialEq)]
pub struct Ziggurat {
    /// Layer edges: `x[0] = V/f(r)` (the base strip's equivalent width), `x[1] = r`, decreasing
    /// to `x[256] = 0`.
    x: [f64; ZIG_LAYERS + 1],
    /// `f(x[i])`.
    f: [f64; ZIG_LAYERS + 1],
}

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    /// The tables: `x[i+1] = f⁻¹(V/x[i] + f(x[i]))`, each layer of area `V`.
    pub fn new() -> Self {
        let f = |x: f64| libm::exp(-0.5 * x * x);
        let mut x = [0.0; ZIG_LAYERS + 1];
        x[0] = ZIG_V / f(ZIG_R);
        x[1] = ZIG_R;
        for i in 1..ZIG_LAYERS {
            // The top layer's rounding can put the argument a hair above 1: its edge is 0.
            x[i + 1] = libm::sqrt((-2.0 * libm::log(ZIG_V / x[i] + f(x[i]))).max(0.0));
        }
        x[ZIG_LAYERS] = 0.0;
        let mut ft = [0.0; ZIG_LAYERS + 1];
        for (fi, xi) in ft.iter_mut().zip(&x) {
            *fi = f(*xi);
        }
        Self { x, f: ft }
    }

    /// A standard normal variate from `rng`.
    #[inline]
    pub fn sample(&self, rng: &mut SplitMix64) -> f64 {
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xff) as usize;
            // Symmetric uniform in [−1, 1) from the top 53 bits (disjoint from the index's).
            let u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
            let x = u * self.x[i];
            if x.abs() < self.x[i + 1] {
                return x; // inside the layer's rectangle under the next one: accept
            }
            if i == 0 {
                // The tail beyond r (Marsaglia 1964): exponential proposals, accepted with
                // probability e^{−t²/2}.
                loop {
                    let t = -libm::log(1.0 - rng.uniform()) / ZIG_R;
                    let y = -libm::log(1.0 - rng.uniform());
                    if 2.0 * y >= t * t {
                        return if u < 0.0 { -(ZIG_R + t) } else { ZIG_R + t };
                    }
                }
            }
            // The wedge between the layer's edges: accept under the density.
            if self.f[i + 1] + (self.f[i] - self.f[i + 1]) * rng.uniform() < libm::exp(-0.5 * x * x) {
                return x;
            }
        }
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

    /// The ziggurat's tables are consistent (edges decreasing from r to 0, every layer of area
    /// V) and its variates are standard normal: moments up to the fourth, the tail mass beyond
    /// r, and the Kolmogorov–Smirnov distance to Φ over 200 000 draws.
    #[test]
    fn ziggurat_is_standard_normal() {
        let z = Ziggurat::new();
        assert_eq!(z.x[1], ZIG_R);
        assert_eq!(z.x[ZIG_LAYERS], 0.0);
        for i in 1..ZIG_LAYERS {
            assert!(z.x[i + 1] < z.x[i], "edges must decrease at {i}");
            // Layer i: width x[i] between heights f(x[i]) and f(x[i+1]).
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area - ZIG_V).abs() < 1e-9, "layer {i}: area {area}");
        }
        let mut g = SplitMix64::new(2024);
        let n = 200_000;
        let mut xs = std::vec::Vec::with_capacity(n);
        let (mut m1, mut m2, mut m4, mut tail) = (0.0, 0.0, 0.0, 0usize);
        for _ in 0..n {
            let x = z.sample(&mut g);
            assert!(x.is_finite());
            m1 += x;
            m2 += x * x;
            m4 += x * x * x * x;
            tail += usize::from(x.abs() > ZIG_R);
            xs.push(x);
        }
        let nf = n as f64;
        assert!((m1 / nf).abs() < 0.01, "mean {}", m1 / nf);
        assert!((m2 / nf - 1.0).abs() < 0.015, "variance {}", m2 / nf);
        assert!((m4 / nf - 3.0).abs() < 0.08, "fourth moment {}", m4 / nf);
        // P(|X| > r) = erfc(r/√2) ≈ 2.58e-4: about 52 of 200 000.
        let p = libm::erfc(ZIG_R / core::f64::consts::SQRT_2);
        let sd = (nf * p).sqrt();
        assert!((tail as f64 - nf * p).abs() < 4.0 * sd, "tail {tail} vs {}", nf * p);
        xs.sort_by(f64::total_cmp);
        let phi = |x: f64| 0.5 * libm::erfc(-x / core::f64::consts::SQRT_2);
        let ks = xs
            .iter()
            .enumerate()
            .map(|(k, &x)| ((k + 1) as f64 / nf - phi(x)).abs().max((phi(x) - k as f64 / nf).abs()))
            .fold(0.0, f64::max);
        // The 1 % critical value of the KS statistic is 1.63/√n.
        assert!(ks < 1.63 / nf.sqrt(), "KS distance {ks}");
    }
}
