//! The plant: robot dynamics plus actuators, as one ODE `ẋ = f(x, input, τ_d)` for the
//! integrators.
//!
//! State layout ([`PlantState`], 7 entries): `[x, y, θ, v, ω, i_R, i_L]`. The armature currents
//! are states only for DC motors with inductance; otherwise they stay 0 and their rate is 0.

use crate::actuator::Actuator;
use crate::dynamics;
use crate::kinematics::{self, Pose};
use crate::params::RobotParams;
use nalgebra::{SVector, Vector2};

/// Number of plant states.
pub const STATE_DIM: usize = 7;
/// The plant state `[x, y, θ, v, ω, i_R, i_L]` (m, m, rad, m/s, rad/s, A, A).
pub type PlantState = SVector<f64, STATE_DIM>;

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
pub fn state(pose: Pose, nu: Vector2<f64>) -> PlantState {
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
pub fn pose(s: &PlantState) -> Pose {
    Pose::new(s[ix::X], s[ix::Y], s[ix::THETA])
}

/// Body velocities of a state.
#[inline]
pub fn nu(s: &PlantState) -> Vector2<f64> {
    Vector2::new(s[ix::V], s[ix::OMEGA])
}

/// The true robot and its actuators.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Plant {
    /// The true robot.
    pub robot: RobotParams,
    /// Its actuators.
    pub actuator: Actuator,
}

/// What the actuators deliver at a state: wheel torques and armature currents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorOutput {
    /// Wheel torques `(τ_R, τ_L)`, N·m.
    pub torque: Vector2<f64>,
    /// Armature currents, A (zero for ideal actuators).
    pub current: Vector2<f64>,
    /// Applied (clipped) voltages, V (zero for ideal actuators).
    pub voltage: Vector2<f64>,
}

impl Plant {
    /// Actuator output for `input` — wheel torques (N·m) for ideal actuators, voltages (V) for
    /// motors — at state `s`.
    #[inline]
    pub fn actuate(&self, s: &PlantState, input: Vector2<f64>) -> ActuatorOutput {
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
    #[inline]
    pub fn derivative(&self, s: &PlantState, input: Vector2<f64>, tau_d: Vector2<f64>) -> PlantState {
        let n = nu(s);
        let out = self.actuate(s, input);
        let q = kinematics::pose_rate(s[ix::THETA], n);
        let a = dynamics::acceleration(&self.robot, n, out.torque, tau_d);
        let mut d = PlantState::zeros();
        d[ix::X] = q[0];
        d[ix::Y] = q[1];
        d[ix::THETA] = q[2];
        d[ix::V] = a[0];
        d[ix::OMEGA] = a[1];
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
