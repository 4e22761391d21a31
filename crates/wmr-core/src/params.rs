//! Physical parameters of the robot (§2) and the quantities derived from them (§4), and their
//! validation ([`Validate`], [`Violation`] and the `check_*` helpers, which the actuators' and
//! the controllers' parameters use too).
//!
//! The lowest layer of the model: it imports no other module but [`real`]. The one §4 quantity
//! that needs the kinematics, the friction force `F̄(ν)` ([`RobotParams::friction_force`]), is
//! therefore defined in [`dynamics`](crate::dynamics).
//!
//! Defaults are the 18 kg research platform of Dhaouadi & Abu Hatab (2013), the reference the
//! project's model page uses.

use crate::real::{self, Real};
use nalgebra::Vector2;

/// A parameter that failed validation: the key (as written in scenario files), the value and
/// what was expected. Collected by the caller, so the core needs no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// Key of the offending value, relative to its section (e.g. `"wheel_radius"`).
    pub key: &'static str,
    /// The value found (as an f64, whatever the scalar type of the parameters).
    pub value: f64,
    /// What was expected, in words (e.g. `"a finite number > 0"`).
    pub expected: &'static str,
}

/// Parameters that can check themselves: gains, nominal models, a user controller's
/// parameters. `validate` reports every out-of-range value (all of them, not the first) as a
/// [`Violation`] whose key is relative to the struct (`"kp"`, `"k4[0]"`); the caller prefixes
/// the section (`controller[1].gains.`) and collects them, so nothing here allocates.
pub trait Validate {
    /// Reports every out-of-range value; reports nothing when the parameters are valid.
    fn validate(&self, report: &mut dyn FnMut(Violation));
}

/// Implements [`Validate`] by the type's inherent `validate` method.
macro_rules! validate_by_inherent {
    ($($t:ident<T>),* $(,)?) => {
        $(
            impl<T: crate::real::Real> Validate for $t<T> {
                fn validate(&self, report: &mut dyn FnMut(Violation)) {
                    <$t<T>>::validate(self, report)
                }
            }
        )*
    };
    ($($t:ty),* $(,)?) => {
        $(
            impl Validate for $t {
                fn validate(&self, report: &mut dyn FnMut(Violation)) {
                    <$t>::validate(self, report)
                }
            }
        )*
    };
}
pub(crate) use validate_by_inherent;

validate_by_inherent!(Friction<T>, RobotParams<T>);

/// Checks `value` is finite and `> 0`, reporting a [`Violation`] otherwise.
pub fn check_positive<T: Real>(key: &'static str, value: T, report: &mut dyn FnMut(Violation)) {
    if !(value.is_finite() && value > T::zero()) {
        report(Violation { key, value: value.to_f64(), expected: "a finite number > 0" });
    }
}

/// Checks `value` is finite and `≥ 0`, reporting a [`Violation`] otherwise.
pub fn check_non_negative<T: Real>(key: &'static str, value: T, report: &mut dyn FnMut(Violation)) {
    if !(value.is_finite() && value >= T::zero()) {
        report(Violation { key, value: value.to_f64(), expected: "a finite number >= 0" });
    }
}

/// Checks `value` is finite, reporting a [`Violation`] otherwise.
pub fn check_finite<T: Real>(key: &'static str, value: T, report: &mut dyn FnMut(Violation)) {
    if !value.is_finite() {
        report(Violation { key, value: value.to_f64(), expected: "a finite number" });
    }
}

/// Wheel friction torque per wheel, `τ_f(φ̇) = b φ̇ + c tanh(φ̇/ε)` (§4): viscous plus Coulomb
/// friction smoothed by `tanh` so the right-hand side stays Lipschitz for the integrators.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Friction<T: Real = f64> {
    /// Viscous coefficient `b`, N·m·s/rad (per wheel). Default 0. Typical 0.001–0.05.
    pub viscous: T,
    /// Coulomb level `c`, N·m (per wheel). Default 0. Typical 0.01–0.5.
    pub coulomb: T,
    /// Smoothing speed `ε` of the Coulomb term, rad/s. Default 0.1; must be > 0.
    pub smoothing: T,
}

impl<T: Real> Default for Friction<T> {
    fn default() -> Self {
        Self { viscous: T::zero(), coulomb: T::zero(), smoothing: T::of(0.1) }
    }
}

impl<T: Real> Friction<T> {
    /// Friction torque of one wheel turning at `phi_dot` (rad/s), N·m, opposing the motion.
    #[inline]
    pub fn torque(&self, phi_dot: T) -> T {
        self.viscous * phi_dot + self.coulomb * real::tanh(phi_dot / self.smoothing)
    }

    /// Whether this friction model dissipates nothing (`b = c = 0`).
    pub fn is_zero(&self) -> bool {
        self.viscous == T::zero() && self.coulomb == T::zero()
    }

    /// Reports every out-of-range coefficient.
    pub fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_non_negative("friction.viscous", self.viscous, report);
        check_non_negative("friction.coulomb", self.coulomb, report);
        check_positive("friction.smoothing", self.smoothing, report);
    }
}

/// Geometry, masses and inertias of the robot (§2), plus its wheel friction (§4).
///
/// Point **A** is the mid-point of the driving-wheel axle (the pose is A's); **C**, the platform's
/// centre of mass, is `com_offset` ahead of A.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct RobotParams<T: Real = f64> {
    /// `m_c`, kg: the platform without its driving wheels. Default 17.
    pub platform_mass: T,
    /// `m_w`, kg: each driving wheel (with its motor rotor). Default 0.5.
    pub wheel_mass: T,
    /// `I_c`, kg·m²: platform yaw inertia about C. Default 0.537.
    pub platform_inertia: T,
    /// `I_w`, kg·m²: each wheel about its axle; add the reflected rotor inertia `N² J_rotor`
    /// here when motors are modelled. Default 0.0023.
    pub wheel_spin_inertia: T,
    /// `I_m`, kg·m²: each wheel about a diameter. Default 0.0011.
    pub wheel_yaw_inertia: T,
    /// `d`, m: C ahead of A along the body x-axis (the seed's `a`). Default 0.05. May be negative.
    pub com_offset: T,
    /// `L`, m: A to each wheel (half the track). Default 0.24.
    pub half_track: T,
    /// `r`, m: wheel radius (the seed's `R_a`). Default 0.095.
    pub wheel_radius: T,
    /// Wheel friction (none by default).
    pub friction: Friction<T>,
}

impl<T: Real> Default for RobotParams<T> {
    fn default() -> Self {
        Self {
            platform_mass: T::of(17.0),
            wheel_mass: T::of(0.5),
            platform_inertia: T::of(0.537),
            wheel_spin_inertia: T::of(0.0023),
            wheel_yaw_inertia: T::of(0.0011),
            com_offset: T::of(0.05),
            half_track: T::of(0.24),
            wheel_radius: T::of(0.095),
            friction: Friction::default(),
        }
    }
}

impl<T: Real> RobotParams<T> {
    /// Total mass `m = m_c + 2 m_w`, kg (§2).
    #[inline]
    pub fn total_mass(&self) -> T {
        self.platform_mass + T::of(2.0) * self.wheel_mass
    }

    /// Yaw inertia about A, `I = I_c + m_c d² + 2 m_w L² + 2 I_m`, kg·m² (§2; parallel-axis
    /// theorem for the platform and the wheels).
    #[inline]
    pub fn yaw_inertia(&self) -> T {
        let d = self.com_offset;
        let l = self.half_track;
        self.platform_inertia + self.platform_mass * d * d + T::of(2.0) * self.wheel_mass * l * l + T::of(2.0) * self.wheel_yaw_inertia
    }

    /// Diagonal of the reduced inertia matrix
    /// `M̄ = diag(m + 2 I_w/r², I + 2 L² I_w/r²)` (§4), in kg and kg·m².
    #[inline]
    pub fn m_bar(&self) -> Vector2<T> {
        let r2 = self.wheel_radius * self.wheel_radius;
        let l = self.half_track;
        Vector2::new(
            self.total_mass() + T::of(2.0) * self.wheel_spin_inertia / r2,
            self.yaw_inertia() + T::of(2.0) * l * l * self.wheel_spin_inertia / r2,
        )
    }

    /// `V̄(ω) w = (−m_c d ω w₂, m_c d ω w₁)` (§4): the Coriolis/centripetal matrix applied to a
    /// vector `w` (the body velocity ν in the dynamics, `v_c` in the NN target).
    #[inline]
    pub fn coriolis(&self, omega: T, w: Vector2<T>) -> Vector2<T> {
        let k = self.platform_mass * self.com_offset * omega;
        Vector2::new(-k * w[1], k * w[0])
    }

    /// `B̄ τ = (1/r)(τ_R + τ_L, L(τ_R − τ_L))` (§4): wheel torques → generalised forces
    /// (force along the body x-axis in N, yaw torque in N·m).
    #[inline]
    pub fn b_bar(&self, tau: Vector2<T>) -> Vector2<T> {
        let r = self.wheel_radius;
        Vector2::new((tau[0] + tau[1]) / r, self.half_track * (tau[0] - tau[1]) / r)
    }

    /// `B̄⁻¹ τ̄ = (r/2)(F + T/L, F − T/L)`: generalised forces → wheel torques.
    #[inline]
    pub fn b_bar_inv(&self, tau_bar: Vector2<T>) -> Vector2<T> {
        let r = self.wheel_radius;
        let t = tau_bar[1] / self.half_track;
        Vector2::new(T::of(0.5) * r * (tau_bar[0] + t), T::of(0.5) * r * (tau_bar[0] - t))
    }

    /// Kinetic energy `½ νᵀ M̄ ν`, J.
    #[inline]
    pub fn kinetic_energy(&self, nu: Vector2<T>) -> T {
        let m = self.m_bar();
        T::of(0.5) * (m[0] * nu[0] * nu[0] + m[1] * nu[1] * nu[1])
    }

    /// Reports every out-of-range parameter: masses, inertias, radius and track must be finite and
    /// positive; the centre-of-mass offset finite.
    ///
    /// No ordering between `I_m` and `I_w` is imposed. For a rigid, axisymmetric wheel on its
    /// own the perpendicular-axis theorem gives `2 I_m ≥ I_w` (`I_m = I_w/2` for a thin disc;
    /// a thicker or wider wheel has more, and a wide one can have `I_m > I_w`), so the bound
    /// that once stood here (`I_m ≤ I_w`) refused real wheels. The lower bound is not checked
    /// either: §2 tells users to fold the reflected rotor inertia `N² J_rotor` into `I_w`, which
    /// adds nothing to `I_m`, so with a gearbox `I_w` may be many times `2 I_m`; and the
    /// defaults themselves (a thin disc rounded to two figures) have `I_m = 0.48 I_w`. No bound
    /// `I_w ≤ m_w r²` is imposed for the same reason.
    pub fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("platform_mass", self.platform_mass, report);
        check_positive("wheel_mass", self.wheel_mass, report);
        check_positive("platform_inertia", self.platform_inertia, report);
        check_positive("wheel_spin_inertia", self.wheel_spin_inertia, report);
        check_positive("wheel_yaw_inertia", self.wheel_yaw_inertia, report);
        check_finite("com_offset", self.com_offset, report);
        check_positive("half_track", self.half_track, report);
        check_positive("wheel_radius", self.wheel_radius, report);
        self.friction.validate(report);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn b_bar_inverse_is_inverse() {
        let p = RobotParams::default();
        let tau = Vector2::new(0.7, -1.3);
        let back = p.b_bar_inv(p.b_bar(tau));
        assert!((back - tau).norm() < 1e-12);
    }

    fn violations(p: &RobotParams) -> usize {
        let mut n = 0;
        p.validate(&mut |_| n += 1);
        n
    }

    /// A wide wheel (a roller, a tyre wider than √3 r) has more inertia about a diameter than
    /// about its axle; it used to be refused by a bound `I_m ≤ I_w` that no rigid body obeys.
    #[test]
    fn wide_wheel_yaw_inertia_is_accepted() {
        // A solid cylinder of mass m, radius r and width w: I_w = m r²/2, I_m = m (3r² + w²)/12.
        let (m, r, w) = (0.5, 0.095, 0.3);
        let (iw, im) = (0.5 * m * r * r, m * (3.0 * r * r + w * w) / 12.0);
        assert!(im > iw);
        let p = RobotParams { wheel_mass: m, wheel_radius: r, wheel_spin_inertia: iw, wheel_yaw_inertia: im, ..Default::default() };
        assert_eq!(violations(&p), 0);
        // Reflected rotor inertia folded into I_w (MODEL §2) makes I_w ≫ 2 I_m: also accepted.
        let geared = RobotParams { wheel_spin_inertia: 0.0023 + 38.3f64.powi(2) * 3e-6, ..Default::default() };
        assert!(geared.wheel_yaw_inertia < 0.5 * geared.wheel_spin_inertia);
        assert_eq!(violations(&geared), 0);
        // Non-positive values are still refused.
        assert_eq!(violations(&RobotParams { wheel_yaw_inertia: 0.0, ..Default::default() }), 1);
    }

    #[test]
    fn default_rigid_wheel_is_valid() {
        let mut n = 0;
        RobotParams::<f64>::default().validate(&mut |_| n += 1);
        assert_eq!(n, 0);
    }
}
