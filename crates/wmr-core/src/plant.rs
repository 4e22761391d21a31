//! The plant: robot dynamics plus actuators, as one ODE `ẋ = f(x, input, τ_d)` for the
//! integrators.
//!
//! State layout ([`PlantState`], 7 entries): `[x, y, θ, v, ω, i_R, i_L]`. The armature currents
//! are states only for DC motors with inductance; otherwise they stay 0 and their rate is 0, and
//! the first five entries ([`RigidState`]) evolve on their own ([`rigid_rate`]).
//!
//! There is one right-hand side, [`Plant::derivative_with`] (built on [`rigid_rate`]);
//! [`Plant::derivative`] is it with `M̄` computed on the spot. No allocation, `no_std`.

use crate::actuator::Actuator;
use crate::dynamics;
use crate::kinematics::{self, Pose};
use crate::params::RobotParams;
use crate::real::Real;
use nalgebra::{SVector, Vector2};

/// Number of plant states.
pub const STATE_DIM: usize = 7;
/// The plant state `[x, y, θ, v, ω, i_R, i_L]` (m, m, rad, m/s, rad/s, A, A).
pub type PlantState<T = f64> = SVector<T, STATE_DIM>;

/// Index of each state.
pub mod ix {
    /// x of A, m.
    pub const X: usize = 0;
    /// y of A, m.
    pub const Y: usize = 1;
    /// Heading θ, rad (continuous, not wrapped).
    pub const THETA: usize = 2;
    /// Forward speed v, m/s.
    pub const V: usize = 3;
    /// Yaw rate ω, rad/s.
    pub const OMEGA: usize = 4;
    /// Right armature current, A.
    pub const I_R: usize = 5;
    /// Left armature current, A.
    pub const I_L: usize = 6;
}

/// Builds a state from a pose, body velocities and (zero) currents.
pub fn state<T: Real>(pose: Pose<T>, nu: Vector2<T>) -> PlantState<T> {
    let mut s = PlantState::zeros();
    s[ix::X] = pose.x;
    s[ix::Y] = pose.y;
    s[ix::THETA] = pose.theta;
    s[ix::V] = nu[0];
    s[ix::OMEGA] = nu[1];
    s
}

/// Pose of a state.
#[inline]
pub fn pose<T: Real>(s: &PlantState<T>) -> Pose<T> {
    Pose::new(s[ix::X], s[ix::Y], s[ix::THETA])
}

/// Body velocities of a state.
#[inline]
pub fn nu<T: Real>(s: &PlantState<T>) -> Vector2<T> {
    Vector2::new(s[ix::V], s[ix::OMEGA])
}

/// The true robot and its actuators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant<T: Real = f64> {
    /// The true robot.
    pub robot: RobotParams<T>,
    /// Its actuators.
    pub actuator: Actuator<T>,
}

impl<T: Real> Default for Plant<T> {
    fn default() -> Self {
        Self { robot: RobotParams::default(), actuator: Actuator::default() }
    }
}

/// What the actuators deliver at a state: wheel torques and armature currents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorOutput<T: Real = f64> {
    /// Wheel torques `(τ_R, τ_L)`, N·m.
    pub torque: Vector2<T>,
    /// Armature currents, A (zero for ideal actuators).
    pub current: Vector2<T>,
    /// Applied (clipped) voltages, V (zero for ideal actuators).
    pub voltage: Vector2<T>,
}

impl<T: Real> Plant<T> {
    /// Actuator output for `input` — wheel torques (N·m) for ideal actuators, voltages (V) for
    /// motors — at state `s`.
    #[inline]
    pub fn actuate(&self, s: &PlantState<T>, input: Vector2<T>) -> ActuatorOutput<T> {
        match &self.actuator {
            Actuator::Ideal => ActuatorOutput { torque: input, current: Vector2::zeros(), voltage: Vector2::zeros() },
            Actuator::Motor(m) => {
                let phi = kinematics::wheel_speeds(&self.robot, nu(s));
                let u = Vector2::new(m.clip(input[0]), m.clip(input[1]));
                let i = if m.has_inductance() {
                    Vector2::new(s[ix::I_R], s[ix::I_L])
                } else {
                    Vector2::new(m.algebraic_current(u[0], phi[0]), m.algebraic_current(u[1], phi[1]))
                };
                ActuatorOutput { torque: Vector2::new(m.torque(i[0]), m.torque(i[1])), current: i, voltage: u }
            }
        }
    }

    /// The right-hand side `ẋ = f(x, input, τ_d)`; `tau_d` are disturbance torques at the wheels.
    /// It is [`derivative_with`](Self::derivative_with) with the true robot's `M̄` computed on
    /// the spot.
    #[inline]
    pub fn derivative(&self, s: &PlantState<T>, input: Vector2<T>, tau_d: Vector2<T>) -> PlantState<T> {
        self.derivative_with(self.robot.m_bar(), s, input, tau_d)
    }

    /// The plant's one right-hand side, `ẋ = f(x, input, τ_d)`, with the true robot's reduced
    /// inertia `m_bar = diag(M̄)` (kg, kg·m²) passed in: the run loop computes it once per run
    /// (and again after a payload event) instead of at every RK4 stage.
    ///
    /// - `ẋ, ẏ, θ̇` and `ν̇`: [`rigid_rate`] with the delivered torques (the input itself for ideal
    ///   actuators, the motors' `k_t i` otherwise, [`actuate`](Self::actuate)) plus `tau_d`
    ///   (§3, S-10; §4, S-11 … S-16).
    /// - `di/dt` for DC motors with inductance (§5, the armature equation
    ///   `L_a di/dt = u − R_a i − k_e φ̇`, [`DcMotor::current_rate`](crate::actuator::DcMotor::current_rate));
    ///   0 otherwise.
    #[inline(always)]
    pub fn derivative_with(&self, m_bar: Vector2<T>, s: &PlantState<T>, input: Vector2<T>, tau_d: Vector2<T>) -> PlantState<T> {
        let n = nu(s);
        let torque = match &self.actuator {
            Actuator::Ideal => input,
            Actuator::Motor(_) => self.actuate(s, input).torque,
        };
        let r = rigid_rate(&self.robot, m_bar, s[ix::THETA], n, self.robot.b_bar(torque + tau_d));
        let mut d = PlantState::zeros();
        d.fixed_rows_mut::<RIGID_DIM>(0).copy_from(&r);
        if let Actuator::Motor(m) = &self.actuator {
            if m.has_inductance() {
                let phi = kinematics::wheel_speeds(&self.robot, n);
                d[ix::I_R] = m.current_rate(input[0], s[ix::I_R], phi[0]);
                d[ix::I_L] = m.current_rate(input[1], s[ix::I_L], phi[1]);
            }
        }
        d
    }
}

/// Number of rigid-body states: the plant state without the armature currents.
pub const RIGID_DIM: usize = 5;
/// The rigid-body part `[x, y, θ, v, ω]` of a [`PlantState`] (its first [`RIGID_DIM`] entries,
/// same units). With ideal actuators it is the whole dynamic state: the currents' rate is 0.
pub type RigidState<T = f64> = SVector<T, RIGID_DIM>;

/// The rigid-body rate `[ẋ, ẏ, θ̇, v̇, ω̇]` at heading `theta` (rad) and body velocities `nu`,
/// under the generalised input force `f_b = B̄(τ + τ_d)` (N, N·m; wheel torques through S-11's
/// input matrix): the kinematics `q̇ = S(q) ν` (S-10, [`kinematics::pose_rate`]) and the reduced
/// dynamics `ν̇ = M̄⁻¹ (f_b − V̄(ω)ν − F̄(ν))` (S-16, [`dynamics::acceleration_from_force`]), with
/// `m_bar = diag(M̄)` passed in. This is the right-hand side [`Plant::derivative_with`] uses for
/// the first five states; the ideal-actuator integrators call it directly on a [`RigidState`].
#[inline(always)]
pub fn rigid_rate<T: Real>(robot: &RobotParams<T>, m_bar: Vector2<T>, theta: T, nu: Vector2<T>, f_b: Vector2<T>) -> RigidState<T> {
    let q = kinematics::pose_rate(theta, nu);
    let a = dynamics::acceleration_from_force(robot, m_bar, nu, f_b);
    RigidState::new(q[0], q[1], q[2], a[0], a[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::DcMotor;
    use crate::params::Friction;
    use crate::rng::SplitMix64;

    /// The right-hand side as it was written before `M̄` was hoisted (issue 10): actuator
    /// output, `dynamics::acceleration` with `M̄` recomputed and the friction term always
    /// subtracted, currents. The reference the hoisted form must match to the bit.
    fn derivative_unhoisted(p: &Plant, s: &PlantState, input: Vector2<f64>, tau_d: Vector2<f64>) -> PlantState {
        let n = nu(s);
        let out = p.actuate(s, input);
        let q = kinematics::pose_rate(s[ix::THETA], n);
        let m = p.robot.m_bar();
        let f = p.robot.b_bar(out.torque + tau_d) - p.robot.coriolis(n[1], n) - p.robot.friction_force(n);
        let mut d = PlantState::zeros();
        d[ix::X] = q[0];
        d[ix::Y] = q[1];
        d[ix::THETA] = q[2];
        d[ix::V] = f[0] / m[0];
        d[ix::OMEGA] = f[1] / m[1];
        if let Actuator::Motor(m) = &p.actuator {
            if m.has_inductance() {
                let phi = kinematics::wheel_speeds(&p.robot, n);
                d[ix::I_R] = m.current_rate(input[0], s[ix::I_R], phi[0]);
                d[ix::I_L] = m.current_rate(input[1], s[ix::I_L], phi[1]);
            }
        }
        d
    }

    /// `derivative`, `derivative_with` (hoisted `M̄`) and, for the first five states,
    /// `rigid_rate` are the unhoisted right-hand side to the bit: ideal actuators and DC motors
    /// (with and without inductance), with and without friction, any centre-of-mass offset,
    /// random states (signed zeros included), inputs and disturbance torques.
    #[test]
    fn hoisted_right_hand_side_is_bitwise_the_unhoisted_one() {
        let mut g = SplitMix64::new(11);
        let friction = Friction { viscous: 0.03, coulomb: 0.2, smoothing: 0.1 };
        let robots = [
            RobotParams::default(),
            RobotParams { friction, com_offset: -0.07, ..Default::default() },
            RobotParams { platform_mass: 24.5, com_offset: 0.12, platform_inertia: 0.9, ..Default::default() },
        ];
        let motors = [DcMotor::default(), DcMotor { inductance: 0.0, ..DcMotor::default() }];
        for robot in robots {
            for actuator in [Actuator::Ideal, Actuator::Motor(motors[0]), Actuator::Motor(motors[1])] {
                let p = Plant { robot, actuator };
                for k in 0..2000 {
                    let pick = |g: &mut SplitMix64, a: f64| {
                        if k % 7 == 0 {
                            [0.0, -0.0][(g.next_u64() & 1) as usize]
                        } else {
                            g.uniform_in(-a, a)
                        }
                    };
                    let mut s = PlantState::zeros();
                    for x in s.iter_mut() {
                        *x = pick(&mut g, 3.0);
                    }
                    let input = Vector2::new(pick(&mut g, 5.0), pick(&mut g, 5.0));
                    let td = Vector2::new(pick(&mut g, 1.0), pick(&mut g, 1.0));
                    let a = derivative_unhoisted(&p, &s, input, td);
                    let b = p.derivative(&s, input, td);
                    let c = p.derivative_with(robot.m_bar(), &s, input, td);
                    for i in 0..STATE_DIM {
                        assert_eq!(a[i].to_bits(), b[i].to_bits(), "derivative, state {i}: {} vs {}", a[i], b[i]);
                        assert_eq!(a[i].to_bits(), c[i].to_bits(), "derivative_with, state {i}: {} vs {}", a[i], c[i]);
                    }
                    if actuator == Actuator::Ideal {
                        let r = rigid_rate(&robot, robot.m_bar(), s[ix::THETA], nu(&s), robot.b_bar(input + td));
                        for i in 0..RIGID_DIM {
                            assert_eq!(a[i].to_bits(), r[i].to_bits(), "rigid_rate, state {i}");
                        }
                    }
                }
            }
        }
    }
}
