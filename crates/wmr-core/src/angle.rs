//! Angle wrapping (§1: every angle difference is wrapped to (−π, π]).

use crate::real::{self, Real};

/// Wraps an angle to the half-open interval (−π, π].
///
/// Finite input gives a finite result; `NaN` stays `NaN` (a diverged run must not be hidden).
///
/// ```
/// use wmr_core::wrap_angle;
/// use core::f64::consts::PI;
/// assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
/// assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
/// assert!((wrap_angle(0.1 - 2.0 * PI) - 0.1).abs() < 1e-12);
/// ```
#[inline]
pub fn wrap_angle<T: Real>(a: T) -> T {
    let pi = T::pi();
    if a > -pi && a <= pi {
        return a;
    }
    let two_pi = T::two_pi();
    let mut w = real::remainder(a, two_pi); // in [−π, π]
    if w <= -pi {
        w += two_pi;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn wraps_into_half_open_interval() {
        for k in -50..50 {
            let a = k as f64 * 0.37;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            // Same direction: sin and cos agree.
            assert!((libm::sin(w) - libm::sin(a)).abs() < 1e-12);
            assert!((libm::cos(w) - libm::cos(a)).abs() < 1e-12);
        }
        assert!(wrap_angle(f64::NAN).is_nan());
    }
}
