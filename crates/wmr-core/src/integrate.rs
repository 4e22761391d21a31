//! The classic fixed-step Runge–Kutta 4 step (§8), generic over the state size and the scalar
//! type: the simulator's plant integrator (`wmr_sim::integrate` builds its steppers on it) and the
//! on-chip plant of [`crate::closed_loop`].

use crate::real::Real;
use nalgebra::SVector;

/// One classic Runge–Kutta 4 step of size `h` from `(t, x)`:
/// `k₁ = f(t, x)`, `k₂ = f(t + h/2, x + h k₁/2)`, `k₃ = f(t + h/2, x + h k₂/2)`,
/// `k₄ = f(t + h, x + h k₃)`, `x⁺ = x + h (k₁ + 2k₂ + 2k₃ + k₄)/6`. Local error O(h⁵).
///
/// Always inlined: as a call, the state went through memory on every step of the run loop.
#[inline(always)]
pub fn rk4_step<T: Real, const N: usize, F>(f: &mut F, t: T, x: &SVector<T, N>, h: T) -> SVector<T, N>
where
    F: FnMut(T, &SVector<T, N>) -> SVector<T, N>,
{
    rk4_step_at(&mut |_, ts, s: &SVector<T, N>| f(ts, s), t, x, h)
}

/// [`rk4_step`] with the right-hand side told which of the step's three stage times it is
/// evaluated at: `0` for `t` (k₁), `1` for `t + h/2` (k₂ and k₃), `2` for `t + h` (k₄). The
/// arithmetic is that of `rk4_step` (which calls this).
#[inline(always)]
pub fn rk4_step_at<T: Real, const N: usize, F>(f: &mut F, t: T, x: &SVector<T, N>, h: T) -> SVector<T, N>
where
    F: FnMut(usize, T, &SVector<T, N>) -> SVector<T, N>,
{
    let half = T::of(0.5) * h;
    let k1 = f(0, t, x);
    let k2 = f(1, t + half, &(x + k1 * half));
    let k3 = f(1, t + half, &(x + k2 * half));
    let k4 = f(2, t + h, &(x + k3 * h));
    x + (k1 + (k2 + k3) * T::of(2.0) + k4) * (h / T::of(6.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    /// Fourth order: on `ẋ = x` over [0, 1], halving h divides the error by ≈ 16.
    #[test]
    fn converges_with_order_four() {
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let mut x = Vector1::new(1.0);
            for k in 0..n {
                x = rk4_step(&mut |_, s: &Vector1<f64>| *s, k as f64 * h, &x, h);
            }
            (x[0] - core::f64::consts::E).abs()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 0.5, "error ratio {ratio}");
        // The f32 step is the same formula: its error is f32 rounding above the truncation.
        let mut y = Vector1::new(1.0_f32);
        for k in 0..20 {
            y = rk4_step(&mut |_, s: &Vector1<f32>| *s, k as f32 * 0.05, &y, 0.05);
        }
        assert!((f64::from(y[0]) - core::f64::consts::E).abs() < err(20) + 1e-6);
    }
}
