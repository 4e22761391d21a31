//! Kinematics of the differential drive (§3; seed eqs. S-2, S-4, S-5, S-10, S-12, S-13).

use crate::params::RobotParams;
use crate::real::{self, Real};
use nalgebra::{Vector2, Vector3};

/// A planar pose of point A: position (m) and heading θ (rad, counter-clockwise from X).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose<T: Real = f64> {
    /// x, m.
    pub x: T,
    /// y, m.
    pub y: T,
    /// θ, rad. Not wrapped: the plant integrates it continuously.
    pub theta: T,
}

impl<T: Real> Pose<T> {
    /// A pose from its three coordinates.
    pub const fn new(x: T, y: T, theta: T) -> Self {
        Self { x, y, theta }
    }
}

/// Wheel speeds → body velocities (S-4, S-5): `v = r(φ̇_R + φ̇_L)/2`, `ω = r(φ̇_R − φ̇_L)/(2L)`.
#[inline]
pub fn body_velocity<T: Real>(p: &RobotParams<T>, phi_dot: Vector2<T>) -> Vector2<T> {
    let r = p.wheel_radius;
    Vector2::new(T::of(0.5) * r * (phi_dot[0] + phi_dot[1]), T::of(0.5) * r * (phi_dot[0] - phi_dot[1]) / p.half_track)
}

/// Body velocities → wheel speeds (S-2): `φ̇_R = (v + Lω)/r`, `φ̇_L = (v − Lω)/r`, rad/s.
#[inline]
pub fn wheel_speeds<T: Real>(p: &RobotParams<T>, nu: Vector2<T>) -> Vector2<T> {
    let r = p.wheel_radius;
    let lw = p.half_track * nu[1];
    Vector2::new((nu[0] + lw) / r, (nu[0] - lw) / r)
}

/// Velocity of point A in the world (S-10): `(v cos θ, v sin θ, ω)`.
#[inline]
pub fn pose_rate<T: Real>(theta: T, nu: Vector2<T>) -> Vector3<T> {
    let (s, c) = real::sincos(theta);
    Vector3::new(nu[0] * c, nu[0] * s, nu[1])
}

/// Velocity of the centre of mass C, `d` ahead of A (S-12):
/// `(v cos θ − d ω sin θ, v sin θ + d ω cos θ, ω)`.
#[inline]
pub fn com_rate<T: Real>(p: &RobotParams<T>, theta: T, nu: Vector2<T>) -> Vector3<T> {
    let (s, c) = real::sincos(theta);
    let d = p.com_offset;
    Vector3::new(nu[0] * c - d * nu[1] * s, nu[0] * s + d * nu[1] * c, nu[1])
}

/// World position of C for a pose of A.
#[inline]
pub fn com_position<T: Real>(p: &RobotParams<T>, pose: &Pose<T>) -> Vector2<T> {
    let (s, c) = real::sincos(pose.theta);
    Vector2::new(pose.x + p.com_offset * c, pose.y + p.com_offset * s)
}

/// The nonholonomic constraint of A (S-13): `A(q) q̇ = −ẋ sin θ + ẏ cos θ`, zero for a robot that
/// does not slip sideways. Returned so tests and logs can check it.
#[inline]
pub fn lateral_slip<T: Real>(theta: T, q_dot: Vector3<T>) -> T {
    let (s, c) = real::sincos(theta);
    -q_dot[0] * s + q_dot[1] * c
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn forward_after_inverse_is_identity(v in -3.0..3.0f64, w in -6.0..6.0f64,
                                             r in 0.02..0.5f64, l in 0.05..1.0f64) {
            let p = RobotParams { wheel_radius: r, half_track: l, ..RobotParams::default() };
            let nu = Vector2::new(v, w);
            let back = body_velocity(&p, wheel_speeds(&p, nu));
            prop_assert!((back - nu).norm() <= 1e-12 * (1.0 + nu.norm()));
            let phi = Vector2::new(v / r, w / r);
            let back = wheel_speeds(&p, body_velocity(&p, phi));
            prop_assert!((back - phi).norm() <= 1e-12 * (1.0 + phi.norm()));
        }

        /// S-12 is the time derivative of C's position `A + d(cos θ, sin θ)`; checked against a
        /// central difference of that position along an arc of constant ν.
        #[test]
        fn com_velocity_obeys_s12(theta in -4.0..4.0f64, v in -2.0..2.0f64, w in -3.0..3.0f64,
                                  d in -0.2..0.2f64) {
            let p = RobotParams { com_offset: d, ..RobotParams::default() };
            let nu = Vector2::new(v, w);
            // Exact pose of A after time t at constant ν (unicycle arc).
            let at = |t: f64| -> Pose {
                if w.abs() < 1e-12 {
                    Pose::new(v * t * libm::cos(theta), v * t * libm::sin(theta), theta)
                } else {
                    let th = theta + w * t;
                    Pose::new((v / w) * (libm::sin(th) - libm::sin(theta)),
                              -(v / w) * (libm::cos(th) - libm::cos(theta)), th)
                }
            };
            let h = 1e-5;
            let cp = com_position(&p, &at(h));
            let cm = com_position(&p, &at(-h));
            let fd = (cp - cm) / (2.0 * h);
            let rate = com_rate(&p, theta, nu);
            prop_assert!((fd[0] - rate[0]).abs() < 1e-7 && (fd[1] - rate[1]).abs() < 1e-7,
                         "fd {:?} vs S-12 {:?}", fd, rate);
            // Point A never slips sideways; C does whenever d ω ≠ 0 (by exactly d ω).
            prop_assert!(lateral_slip(theta, pose_rate(theta, nu)).abs() < 1e-12);
            prop_assert!((lateral_slip(theta, rate) - d * w).abs() < 1e-12);
        }
    }
}
