//! Reduced Lagrangian dynamics (§4; seed S-11 … S-16, corrected per the model page).
//!
//! `M̄ ν̇ + V̄(ω) ν + F̄(ν) + Ḡ + τ̄_d = B̄ τ` on flat ground (Ḡ = 0), with the disturbance
//! entered as wheel torques `τ_d` added to the motor torques, `τ̄_d = −B̄ τ_d`. Eliminating the
//! constraint force with `S(q)ᵀ` (S-13) leaves this 2-dimensional system in ν = (v, ω).
//!
//! The friction term `F̄(ν)` is [`RobotParams::friction_force`], defined here rather than with
//! the other terms in [`params`](crate::params): it turns ν into wheel speeds with
//! [`kinematics::wheel_speeds`], and the parameters sit below the kinematics.

use crate::kinematics;
use crate::params::RobotParams;
use crate::real::Real;
use nalgebra::Vector2;

impl<T: Real> RobotParams<T> {
    /// Generalised friction `F̄(ν) = B̄ τ_f(φ̇_R, φ̇_L)` (§4).
    #[inline]
    pub fn friction_force(&self, nu: Vector2<T>) -> Vector2<T> {
        if self.friction.is_zero() {
            return Vector2::zeros();
        }
        let phi = kinematics::wheel_speeds(self, nu);
        self.b_bar(Vector2::new(self.friction.torque(phi[0]), self.friction.torque(phi[1])))
    }
}

/// Body acceleration `ν̇ = M̄⁻¹ (B̄(τ + τ_d) − V̄(ω)ν − F̄(ν))`, in (m/s², rad/s²).
///
/// `tau` are the actuator torques at the wheels and `tau_d` disturbance torques at the wheels,
/// both `(right, left)` in N·m.
#[inline]
pub fn acceleration<T: Real>(p: &RobotParams<T>, nu: Vector2<T>, tau: Vector2<T>, tau_d: Vector2<T>) -> Vector2<T> {
    acceleration_from_force(p, p.m_bar(), nu, p.b_bar(tau + tau_d))
}

/// Body acceleration `ν̇ = M̄⁻¹ (f_B − V̄(ω)ν − F̄(ν))` (§4) from the generalised input force
/// `f_B = B̄(τ + τ_d)` (N, N·m) and the reduced inertia `m_bar = diag(M̄)` (kg, kg·m²), both
/// computed by the caller: the plant's integrators compute `M̄` once per run (again after a
/// payload event) and `f_B` once per control period when no disturbance torque acts, instead of
/// at every RK4 stage. [`acceleration`] is this function with both computed on the spot, so the
/// two agree to the bit.
///
/// Without friction `F̄(ν)` is exactly zero and skipped (`f − 0 = f` for every `f`).
#[inline(always)]
pub fn acceleration_from_force<T: Real>(p: &RobotParams<T>, m_bar: Vector2<T>, nu: Vector2<T>, f_b: Vector2<T>) -> Vector2<T> {
    let mut f = f_b - p.coriolis(nu[1], nu);
    if !p.friction.is_zero() {
        f -= p.friction_force(nu);
    }
    Vector2::new(f[0] / m_bar[0], f[1] / m_bar[1])
}

/// The inverse model `τ̄ = M̄ ν̇ + V̄(ω) w + F̄(ν)`: the generalised force that produces the
/// acceleration `nu_dot` (the NN's target, S-37, with `w = v_c` there and `w = ν` for logs).
#[inline]
pub fn generalised_force<T: Real>(p: &RobotParams<T>, nu: Vector2<T>, w: Vector2<T>, nu_dot: Vector2<T>) -> Vector2<T> {
    let m = p.m_bar();
    Vector2::new(m[0] * nu_dot[0], m[1] * nu_dot[1]) + p.coriolis(nu[1], w) + p.friction_force(nu)
}

/// The computed-torque map `τ = B̄⁻¹[M̄ a + V̄(ω)ν + F̄(ν)]` of the model `p`: the wheel torques
/// that give the body acceleration `a` at the measured `nu` (S-23). The torque stage of every
/// computed-torque design here (the seed's, with integral action, feedback linearisation,
/// sliding mode), with `a` its auxiliary input.
#[inline(always)]
pub fn computed_torque<T: Real>(p: &RobotParams<T>, nu: Vector2<T>, a: Vector2<T>) -> Vector2<T> {
    p.b_bar_inv(generalised_force(p, nu, nu, a))
}

/// Mechanical power delivered by the wheel torques, `τᵀ φ̇ = (B̄τ)ᵀ ν`, W. With no friction and no
/// disturbance, `dE/dt` equals it exactly (V̄ is skew-symmetric and does no work).
#[inline]
pub fn input_power<T: Real>(p: &RobotParams<T>, nu: Vector2<T>, tau: Vector2<T>) -> T {
    p.b_bar(tau).dot(&nu)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coriolis_does_no_work() {
        let p: RobotParams = RobotParams::default();
        let nu = Vector2::new(0.8, -1.7);
        assert!(p.coriolis(nu[1], nu).dot(&nu).abs() < 1e-14);
    }

    #[test]
    fn inverse_model_inverts_forward_model() {
        let p = RobotParams { friction: crate::params::Friction { viscous: 0.02, coulomb: 0.1, smoothing: 0.1 }, ..Default::default() };
        let nu = Vector2::new(0.4, 0.9);
        let tau = Vector2::new(0.3, -0.2);
        let a = acceleration(&p, nu, tau, Vector2::zeros());
        let back = p.b_bar_inv(generalised_force(&p, nu, nu, a));
        assert!((back - tau).norm() < 1e-12);
    }
}
