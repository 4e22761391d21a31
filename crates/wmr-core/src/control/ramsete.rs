//! The RAMSETE nonlinear unicycle tracking law, in the form WPILib implements it
//! (`edu.wpi.first.math.controller.RamseteController`, `frc::RamseteController`).
//!
//! Source: A. De Luca, G. Oriolo, M. Vendittelli, "Control of wheeled mobile robots: an
//! experimental overview", in *RAMSETE — Articulated and Mobile Robotics for Services and
//! Technologies*, LNCIS 270, Springer, 2001, eq. (5.12) (the nonlinear time-varying tracking
//! law with gains `k₁ = k₃ = 2ζ√(ω_r² + b v_r²)`, `k₂ = b`), as restated in T. Veness,
//! *Controls Engineering in the FIRST Robotics Competition* and implemented in WPILib.
//!
//! With the body-frame error `e = (e_x, e_y, e_θ)` of [`TrackingError::between`] (S-18):
//!
//! - gain `k = 2ζ √(ω_r² + b v_r²)` (1/s);
//! - velocity command `v_c = (v_r cos e_θ + k e_x,  ω_r + k e_θ + b v_r sinc(e_θ) e_y)`,
//!   `sinc(x) = sin x / x` (and 1 at 0).
//!
//! Lyapunov function (De Luca et al. 2001): `V = (b/2)(e_x² + e_y²) + e_θ²/2`. For a robot
//! that follows `v_c` exactly the error dynamics (S-20) become `ė_x = ω e_y − k e_x`,
//! `ė_y = −ω e_x + v_r sin e_θ`, `ė_θ = −k e_θ − b v_r sinc(e_θ) e_y`, and the cross terms
//! cancel: `V̇ = −k (b e_x² + e_θ²) ≤ 0` — negative while `k > 0`, i.e. while the reference
//! moves (`v_r ≠ 0` or `ω_r ≠ 0`); convergence of `e_y` needs a persistently moving reference.
//!
//! WPILib's `sinc` switches to `1 − x²/6` below `|x| < 10⁻⁹`; [`sinc`] uses the Taylor series
//! `1 − x²/6 + x⁴/120` below `|x| < 10⁻³` (its truncation error `x⁶/5040 < 2·10⁻²²` is below
//! one ulp of 1), so it is exact to rounding everywhere and smooth through 0.

use crate::kinematics::Pose;
use crate::real::{self, Real};
use crate::reference::RefPoint;
use nalgebra::Vector2;

use super::kinematic::TrackingError;

/// `sin x / x`, and 1 at `x = 0`: exact to rounding for every `x`, in f64 and so in f32 too
/// (Taylor series `1 − x²/6 + x⁴/120` for `|x| < 10⁻³`, whose truncation error `< x⁶/5040` is
/// below `10⁻²¹`).
#[inline]
pub fn sinc<T: Real>(x: T) -> T {
    if x.abs() < T::of(1e-3) {
        let x2 = x * x;
        T::one() - x2 / T::of(6.0) * (T::one() - x2 / T::of(20.0))
    } else {
        real::sin(x) / x
    }
}

/// Gains of the RAMSETE law.
///
/// Defaults `b = 16`, `ζ = 0.7` — **not** WPILib's `b = 2` ([`RamseteGains::WPILIB`]): the
/// linearised cross-track loop about a straight reference is `ë_y + k ė_y + b v_r² e_y = 0`,
/// natural frequency `v_r √b`, damping `ζ`; WPILib tuned `b = 2` for FRC robots at several m/s,
/// which at this project's 0.5 m/s gives 0.7 rad/s (an RMS error after the transient of
/// 1.2 cm on the built-in line, 2.6 cm on the circle). `b = 16` gives 2 rad/s at 0.5 m/s, the
/// bandwidth of the default Kanayama law (`v_r √K_y`, `K_y = 16`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct RamseteGains<T: Real = f64> {
    /// `b`, rad²/m² (> 0): the cross-track gain, like a proportional term — the yaw-rate
    /// correction is `b v_r sinc(e_θ) e_y`, and `b` sets the speed-dependent part of `k`; the
    /// linearised cross-track loop has natural frequency `v_r √b`. Default 16 (WPILib: 2).
    pub b: T,
    /// `ζ`, 1/rad (> 0; WPILib recommends 0 < ζ < 1): the damping ratio of the linearised
    /// error loop, `k = 2ζ √(ω_r² + b v_r²)`. Default 0.7 (WPILib: 0.7).
    pub zeta: T,
}

impl RamseteGains<f64> {
    /// WPILib's defaults, `b = 2 rad²/m²`, `ζ = 0.7 1/rad` (tested by WPILib "when all units are
    /// in meters", on FRC robots at several m/s). In f64 (a `const` cannot convert a literal
    /// into a generic `T`); for f32, `RamseteGains { b: 2.0_f32, zeta: 0.7 }`.
    pub const WPILIB: RamseteGains = RamseteGains { b: 2.0, zeta: 0.7 };
}

impl<T: Real> Default for RamseteGains<T> {
    fn default() -> Self {
        Self { b: T::of(16.0), zeta: T::of(0.7) }
    }
}

impl<T: Real> crate::params::Validate for RamseteGains<T> {
    /// `b` and `zeta` finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(crate::params::Violation)) {
        crate::params::check_positive("b", self.b, report);
        crate::params::check_positive("zeta", self.zeta, report);
    }
}

/// What the law computes at a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RamseteOutput<T: Real = f64> {
    /// Tracking error (S-18).
    pub error: TrackingError<T>,
    /// The time-varying gain `k = 2ζ √(ω_r² + b v_r²)`, 1/s.
    pub k: T,
    /// Velocity command `v_c = (v m/s, ω rad/s)`.
    pub v_c: Vector2<T>,
}

impl<T: Real> RamseteGains<T> {
    /// The gain `k = 2ζ √(ω_r² + b v_r²)`, 1/s, for reference velocities `v_r`, `ω_r`.
    #[inline]
    pub fn k(&self, v_r: T, omega_r: T) -> T {
        T::of(2.0) * self.zeta * real::sqrt(omega_r * omega_r + self.b * v_r * v_r)
    }

    /// The law's Lyapunov function `V = (b/2)(e_x² + e_y²) + e_θ²/2` (rad²; module docs).
    #[inline]
    pub fn lyapunov(&self, e: &TrackingError<T>) -> T {
        T::of(0.5) * self.b * (e.x * e.x + e.y * e.y) + T::of(0.5) * e.theta * e.theta
    }

    /// Evaluates the law at a measured pose against the reference.
    #[inline]
    pub fn evaluate(&self, pose: &Pose<T>, r: &RefPoint<T>) -> RamseteOutput<T> {
        let e = TrackingError::between(pose, &r.pose);
        let k = self.k(r.v, r.omega);
        let v_c = Vector2::new(r.v * real::cos(e.theta) + k * e.x, r.omega + k * e.theta + self.b * r.v * sinc(e.theta) * e.y);
        RamseteOutput { error: e, k, v_c }
    }
}

/// The RAMSETE law as a [`Controller`](super::Controller): it returns
/// [`Command::Velocity`](super::Command::Velocity), tracked by the wheel loops.
#[derive(Clone, Debug, PartialEq)]
pub struct Ramsete<T: Real = f64> {
    /// The gains.
    pub gains: RamseteGains<T>,
    last: RamseteOutput<T>,
}

impl<T: Real> Ramsete<T> {
    /// A RAMSETE controller with the given gains.
    pub fn new(gains: RamseteGains<T>) -> Self {
        Self { gains, last: RamseteOutput::default() }
    }

    /// What the last step computed.
    pub fn last(&self) -> &RamseteOutput<T> {
        &self.last
    }
}

/// The signals of [`Ramsete`].
const SIGNALS: [super::Signal; 2] = [
    super::Signal { name: "ramsete_k_1ps", unit: "1/s", description: "gain k = 2ζ√(ω_r² + b v_r²)" },
    super::Signal { name: "ramsete_lyapunov_rad2", unit: "rad²", description: "V = (b/2)(e_x² + e_y²) + e_θ²/2" },
];

impl<T: Real> super::Controller<T> for Ramsete<T> {
    #[inline]
    fn step(&mut self, input: &super::ControlInput<T>) -> super::Command<T> {
        self.last = self.gains.evaluate(&input.pose, &input.reference);
        super::Command::Velocity(self.last.v_c)
    }

    fn reset(&mut self) {
        self.last = RamseteOutput::default();
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }

    fn signals(&self) -> &[super::Signal] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        out[0] = self.last.k;
        out[1] = self.gains.lyapunov(&self.last.error);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::kinematic::tests::unicycle_step;
    use crate::reference::{Circle, FigureEight, Line, Reference};
    use crate::test_support::{row, worst_deviation};

    #[test]
    fn sinc_is_exact_near_zero_and_continuous_at_the_switch() {
        assert_eq!(sinc(0.0), 1.0);
        // Against a high-precision reference: sin x / x = Σ (−x²)ⁿ/(2n+1)!, summed to 8 terms
        // (exact to rounding for |x| ≤ 0.1), compared at points on both sides of the switch.
        let series = |x: f64| {
            let (mut term, mut sum) = (1.0f64, 0.0f64);
            for n in 0..8 {
                sum += term;
                term *= -x * x / (((2 * n + 2) * (2 * n + 3)) as f64);
            }
            sum
        };
        for &x in &[1e-12, 1e-9, 1e-6, 3e-4, 9.99e-4, 1e-3, 1.0001e-3, 0.01, 0.1, -1e-7, -0.05] {
            let s = sinc(x);
            assert!((s - series(x)).abs() <= 2.0 * f64::EPSILON, "x={x}: {s} vs {}", series(x));
        }
        assert!((sinc(core::f64::consts::PI)).abs() < 1e-15);
        assert!((sinc(core::f64::consts::FRAC_PI_2) - 2.0 / core::f64::consts::PI).abs() < 1e-15);
    }

    #[test]
    fn law_matches_the_closed_form_at_one_point() {
        let g = RamseteGains::WPILIB;
        // Robot at the origin heading +x; reference at (0.2, 0.1), heading 0.3, v_r 0.5, ω_r 0.25.
        let r = RefPoint { pose: Pose::new(0.2, 0.1, 0.3), v: 0.5, omega: 0.25, ..Default::default() };
        let out = g.evaluate(&Pose::new(0.0, 0.0, 0.0), &r);
        let k = 2.0 * 0.7 * (0.25f64 * 0.25 + 2.0 * 0.25).sqrt();
        assert!((out.k - k).abs() < 1e-15);
        assert!((out.v_c[0] - (0.5 * 0.3f64.cos() + k * 0.2)).abs() < 1e-15);
        assert!((out.v_c[1] - (0.25 + k * 0.3 + 2.0 * 0.5 * (0.3f64.sin() / 0.3) * 0.1)).abs() < 1e-15);
    }

    /// A robot that follows v_c exactly (ν := v_c, held over each tick, exact arcs): the
    /// Lyapunov function V = (b/2)(e_x² + e_y²) + e_θ²/2 never rises by more than the
    /// zero-order hold allows, it falls like −k(b e_x² + e_θ²) at the tick (checked against
    /// the closed form V̇ = −k(b e_x² + e_θ²) by the one-tick difference), and the error converges:
    /// to < 1e-6 on a line and a circle (constant curvature, which a held ν follows exactly) and
    /// to the O(T_c) residual of the hold on the figure-eight, whose curvature changes within a tick.
    #[test]
    fn lyapunov_decreases_and_error_converges_for_an_ideal_robot() {
        let refs: [(&dyn Reference, f64); 3] = [
            (&Line { start: [0.0, 0.0], heading: 0.0, speed: 0.5 }, 1e-6),
            (&Circle { centre: [0.0, 0.0], radius: 2.0, speed: 0.5, start_angle: -core::f64::consts::FRAC_PI_2, clockwise: false }, 1e-6),
            (&FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.2 }, 3e-4),
        ];
        let gains = [RamseteGains::WPILIB, RamseteGains::default(), RamseteGains { b: 8.0, zeta: 0.4 }];
        let starts = [(-0.3, 0.5, 0.5), (0.4, -0.3, -1.0), (0.0, 0.2, 2.5)];
        let h = 1e-3;
        for (reference, tol) in refs {
            for g in gains {
                for &(ex, ey, eth) in &starts {
                    let r0 = reference.eval(0.0);
                    let th = r0.pose.theta - eth;
                    let (s, c) = libm::sincos(th);
                    let mut pose = Pose::new(r0.pose.x - (c * ex - s * ey), r0.pose.y - (s * ex + c * ey), th);
                    let mut t = 0.0;
                    let mut v_prev = f64::INFINITY;
                    for _ in 0..60_000 {
                        let out = g.evaluate(&pose, &reference.eval(t));
                        let v = g.lyapunov(&out.error);
                        // One-tick change vs the closed-form rate at the tick: agree to O(h²).
                        let rate = -out.k * (g.b * out.error.x * out.error.x + out.error.theta * out.error.theta);
                        if v_prev.is_finite() {
                            assert!(v <= v_prev + 25.0 * h * h * (1.0 + v), "V rose at t={t}: {v_prev} -> {v}");
                        }
                        let next_pose = unicycle_step(&pose, out.v_c, h);
                        let next = g.lyapunov(&TrackingError::between(&next_pose, &reference.eval(t + h).pose));
                        let scale = 1.0 + v + out.v_c.norm();
                        assert!((next - v - rate * h).abs() < 50.0 * h * h * scale, "t={t}: ΔV {} vs V̇h {}", next - v, rate * h);
                        v_prev = v;
                        pose = next_pose;
                        t += h;
                    }
                    let e = TrackingError::between(&pose, &reference.eval(t).pose);
                    assert!(
                        e.x.abs() < tol && e.y.abs() < tol && e.theta.abs() < tol,
                        "tol {tol} {g:?} start ({ex},{ey},{eth}): final {e:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn validate_reports_every_bad_gain() {
        use crate::params::Validate;
        let mut keys = [""; 2];
        let mut n = 0;
        RamseteGains { b: 0.0, zeta: f64::NAN }.validate(&mut |v| {
            keys[n] = v.key;
            n += 1;
        });
        assert_eq!(&keys[..n], &["b", "zeta"]);
    }

    /// The f32 instance against the f64 one on the same 200 inputs, made by hand (RAMSETE
    /// commands velocities, which the on-chip loop does not take): reference points of a circle,
    /// poses displaced from them by body-frame errors of up to 0.3 m and 0.6 rad, every tenth
    /// with `e_θ = 0` and every tenth with `|e_θ| < 10⁻³` (the Taylor branch of [`sinc`]). The
    /// inputs are made in f64 and rounded to f32, so both see the same input to f32 precision.
    ///
    /// Tolerance: 1e-5 of each column's scale `1 + max |x|`. There is no state, so nothing
    /// accumulates: one evaluation rounds a handful of times at f32's `u = 6e-8` (the error
    /// `T_e (q_r − q)` loses the positions' absolute precision, ~2 u × 2.5 m), and the gains
    /// (`k = 2ζ√(ω_r² + b v_r²) ≈ 2.8`, `b v_r = 8`) scale it by ~10. Measured: 4e-7, a margin
    /// of 25.
    #[test]
    fn f32_instance_agrees_with_f64_on_given_inputs() {
        fn input<T: Real>(k: usize) -> super::super::ControlInput<T> {
            let circle = Circle { centre: [0.5, -0.3], radius: 2.0, speed: 0.5, start_angle: 0.0, clockwise: false };
            let t = 0.05 * k as f64;
            let r = circle.eval(t);
            let kf = k as f64;
            let (ex, ey) = (0.3 * libm::cos(0.7 * kf), -0.2 * libm::sin(0.3 * kf));
            let eth = match k % 10 {
                0 => 0.0,
                1 => 8e-4 * libm::sin(kf),
                _ => 0.6 * libm::sin(0.5 * kf),
            };
            let th = r.pose.theta - eth;
            let (s, c) = libm::sincos(th);
            let pose = Pose::new(r.pose.x - (c * ex - s * ey), r.pose.y - (s * ex + c * ey), th);
            let p = |q: Pose| Pose::new(T::of(q.x), T::of(q.y), T::of(q.theta));
            let reference = RefPoint {
                pose: p(r.pose),
                v: T::of(r.v),
                omega: T::of(r.omega),
                v_dot: T::of(r.v_dot),
                omega_dot: T::of(r.omega_dot),
                v_ddot: T::of(r.v_ddot),
            };
            super::super::ControlInput { t: T::of(t), dt: T::of(0.05), pose: p(pose), nu: Vector2::zeros(), reference }
        }
        fn run<T: Real>() -> std::vec::Vec<[f64; 4]> {
            use super::super::Controller;
            let mut c = Ramsete::new(RamseteGains::<T>::default());
            let mut rows = std::vec::Vec::new();
            for k in 0..200 {
                let v_c = c.step(&input::<T>(k)).value();
                let mut sig = [T::zero(); 2];
                c.read_signals(&mut sig);
                rows.push(row(v_c.iter().copied().chain(sig)));
            }
            rows
        }
        let (a, b) = (run::<f64>(), run::<f32>());
        let worst = worst_deviation(&a, &b, 0..4);
        std::println!("f32 vs f64: {worst:?}");
        assert!(worst.0 < 1e-5, "(deviation, column): {worst:?}");
    }
}
