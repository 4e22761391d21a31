//! The scalar type of the model and the controllers: `f64` (the simulator, the study) or `f32`
//! (a micro-controller whose FPU is single precision, such as the Cortex-M4F).
//!
//! Everything in the core that computes is generic over [`Real`]: the parameters
//! ([`RobotParams<T>`](crate::params::RobotParams)), the model, the references, the
//! [`Controller<T>`](crate::control::Controller) trait and every controller. Each
//! generic type defaults to `f64`, so `RobotParams` *is* `RobotParams<f64>` and code written for
//! the f64 core reads the same.
//!
//! **The f64 path is the core's result of record.** Arithmetic is spelled the same for every
//! `T` and literals convert exactly into f64 ([`Real::of`]), so an f64 instance computes the same
//! operations in the same order as the f64-only core did, bit for bit (the simulator's tests
//! compare trajectories bit for bit). The transcendental functions are the [`libm`] crate's
//! (`sin` for f64, `sinf` for f32), called through the free functions of this module
//! ([`sin`], [`cos`], [`sincos`], [`exp`], …): never the methods nalgebra's `RealField` also
//! provides (`x.sin()`), which with `std` call the platform's maths library and so could round
//! differently from one machine to the next. The workspace's `clippy.toml` denies those methods.
//!
//! ```
//! use wmr_core::real::{self, Real};
//! fn half_sin<T: Real>(x: T) -> T {
//!     T::of(0.5) * real::sin(x)
//! }
//! assert_eq!(half_sin(1.0_f64), 0.5 * libm::sin(1.0));
//! assert_eq!(half_sin(1.0_f32), 0.5 * libm::sinf(1.0));
//! ```

use core::fmt::Debug;
use core::iter::Sum;
use nalgebra::RealField;

/// A floating-point scalar the core computes in: `f32` or `f64`.
///
/// The arithmetic, comparisons and nalgebra's vector operations come from
/// [`RealField`]; this trait adds exact conversions and the [`libm`] functions of the type's
/// precision (called through this module's free functions, [`sin`] etc.).
pub trait Real: RealField + Copy + Default + Debug + Sum + Send + Sync + 'static {
    /// Short name of the type (`"f32"`, `"f64"`), for reports.
    const NAME: &'static str;

    /// Machine epsilon of the type (`f64::EPSILON`, `f32::EPSILON`), as an f64: for tolerances
    /// that scale with the precision.
    const EPSILON: f64;

    /// The nearest value of this type to `x` (exact for f64): how literals and f64
    /// configuration enter generic code, `T::of(0.5) * r`.
    fn of(x: f64) -> Self;

    /// The value as an f64 (exact for both types): for reports and validation messages.
    fn to_f64(self) -> f64;

    /// libm's `sin` of this precision.
    fn libm_sin(self) -> Self;
    /// libm's `cos` of this precision.
    fn libm_cos(self) -> Self;
    /// libm's `sincos` of this precision: `(sin x, cos x)`.
    fn libm_sincos(self) -> (Self, Self);
    /// libm's `atan2(self, x)` of this precision.
    fn libm_atan2(self, x: Self) -> Self;
    /// libm's `exp` of this precision.
    fn libm_exp(self) -> Self;
    /// libm's `tanh` of this precision.
    fn libm_tanh(self) -> Self;
    /// libm's `sqrt` of this precision (correctly rounded, as IEEE 754 requires).
    fn libm_sqrt(self) -> Self;
    /// libm's `remainder(self, y)` (IEEE remainder, quotient rounded to nearest) of this precision.
    fn libm_remainder(self, y: Self) -> Self;
    /// The primitive's `clamp` (`f64::clamp`: branch-free `max`/`min`; panics if `lo > hi` or
    /// either is NaN; a NaN `self` stays NaN).
    fn prim_clamp(self, lo: Self, hi: Self) -> Self;
}

macro_rules! impl_real {
    ($t:ty, $name:literal, $sin:ident, $cos:ident, $sincos:ident, $atan2:ident, $exp:ident, $tanh:ident, $sqrt:ident, $remainder:ident) => {
        impl Real for $t {
            const NAME: &'static str = $name;
            const EPSILON: f64 = <$t>::EPSILON as f64;
            #[inline(always)]
            fn of(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn libm_sin(self) -> Self {
                libm::$sin(self)
            }
            #[inline(always)]
            fn libm_cos(self) -> Self {
                libm::$cos(self)
            }
            #[inline(always)]
            fn libm_sincos(self) -> (Self, Self) {
                libm::$sincos(self)
            }
            #[inline(always)]
            fn libm_atan2(self, x: Self) -> Self {
                libm::$atan2(self, x)
            }
            #[inline(always)]
            fn libm_exp(self) -> Self {
                libm::$exp(self)
            }
            #[inline(always)]
            fn libm_tanh(self) -> Self {
                libm::$tanh(self)
            }
            #[inline(always)]
            fn libm_sqrt(self) -> Self {
                libm::$sqrt(self)
            }
            #[inline(always)]
            fn libm_remainder(self, y: Self) -> Self {
                libm::$remainder(self, y)
            }
            #[inline(always)]
            fn prim_clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
        }
    };
}

impl_real!(f64, "f64", sin, cos, sincos, atan2, exp, tanh, sqrt, remainder);
impl_real!(f32, "f32", sinf, cosf, sincosf, atan2f, expf, tanhf, sqrtf, remainderf);

/// `sin x` (libm).
#[inline(always)]
pub fn sin<T: Real>(x: T) -> T {
    x.libm_sin()
}

/// `cos x` (libm).
#[inline(always)]
pub fn cos<T: Real>(x: T) -> T {
    x.libm_cos()
}

/// `(sin x, cos x)` (libm's `sincos`: one argument reduction for both).
#[inline(always)]
pub fn sincos<T: Real>(x: T) -> (T, T) {
    x.libm_sincos()
}

/// `atan2(y, x)` (libm), in (−π, π].
#[inline(always)]
pub fn atan2<T: Real>(y: T, x: T) -> T {
    y.libm_atan2(x)
}

/// `eˣ` (libm).
#[inline(always)]
pub fn exp<T: Real>(x: T) -> T {
    x.libm_exp()
}

/// `tanh x` (libm).
#[inline(always)]
pub fn tanh<T: Real>(x: T) -> T {
    x.libm_tanh()
}

/// `√x` (libm; correctly rounded).
#[inline(always)]
pub fn sqrt<T: Real>(x: T) -> T {
    x.libm_sqrt()
}

/// IEEE remainder `x − n y`, `n = round(x / y)` to nearest (libm).
#[inline(always)]
pub fn remainder<T: Real>(x: T, y: T) -> T {
    x.libm_remainder(y)
}

/// `x` clamped to `[lo, hi]`: the primitive's `clamp`, which compiles to `max`/`min` (nalgebra's
/// `RealField::clamp`, which `x.clamp(lo, hi)` on a generic `T` would call, branches, and cost
/// the clamping controllers 3–6 % of their speed). Panics if `lo > hi` or either is NaN, as
/// `f64::clamp` does: callers pass validated bounds.
#[inline(always)]
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    x.prim_clamp(lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_are_exact_for_f64_and_nearest_for_f32() {
        for x in [0.1, 1.0 / 3.0, 1e-300, -2.5e10, core::f64::consts::PI] {
            assert_eq!(f64::of(x).to_bits(), x.to_bits());
            assert_eq!(f32::of(x).to_bits(), (x as f32).to_bits());
            assert_eq!(f32::of(x).to_f64(), x as f32 as f64);
        }
    }

    #[test]
    fn functions_are_libms_of_each_precision() {
        for x in [-3.0_f64, -0.4, 0.0, 0.7, 2.9] {
            assert_eq!(sin(x).to_bits(), libm::sin(x).to_bits());
            assert_eq!(sincos(x), libm::sincos(x));
            assert_eq!(exp(x).to_bits(), libm::exp(x).to_bits());
            assert_eq!(tanh(x).to_bits(), libm::tanh(x).to_bits());
            let y = x as f32;
            assert_eq!(sin(y).to_bits(), libm::sinf(y).to_bits());
            assert_eq!(atan2(y, 0.3).to_bits(), libm::atan2f(y, 0.3).to_bits());
        }
    }
}
