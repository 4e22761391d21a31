//! (b) Backstepping computed torque (seed eqs. S-23, S-30, Fig. 3; Fierro & Lewis 1995).
//!
//! With the nominal model (hats): auxiliary input `u = v̇_c + K₄(v_c − ν)` (S-30) and the
//! linearising feedback `τ = B̄⁻¹[M̂ u + V̂(ω) ν + F̂(ν)]` (S-23). With an exact model and no
//! disturbance the closed velocity loop is `ė_c = −K₄ e_c`, so `e_c(t) = e_c(0) e^{−K₄ t}`.
//! When the model is wrong (payload, friction), the mismatch acts as a disturbance that only
//! the feedback `K₄` rejects — the point of the study.

use super::{Command, ControlInput, ControlOutput, Controller, KinematicLaw};
use crate::params::RobotParams;
use nalgebra::Vector2;

/// Backstepping computed-torque controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorque {
    /// The kinematic law.
    pub law: KinematicLaw,
    /// `K₄ = diag(k₄ᵥ, k₄ω)`, 1/s: bandwidth of the velocity loop. Default (10, 10). Choose it
    /// several times the kinematic loop's `v_r √K_y`.
    pub k4: Vector2<f64>,
    /// What the controller believes the robot is (M̂, V̂, F̂, B̄).
    pub model: RobotParams,
}

impl ComputedTorque {
    /// A controller with the given law, velocity-loop gains and nominal model.
    pub fn new(law: KinematicLaw, k4: Vector2<f64>, model: RobotParams) -> Self {
        Self { law, k4, model }
    }
}

impl Controller for ComputedTorque {
    #[inline]
    fn step(&mut self, input: &ControlInput) -> ControlOutput {
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let u = k.v_c_dot + self.k4.component_mul(&(k.v_c - input.nu));
        let tau_bar = crate::dynamics::generalised_force(&self.model, input.nu, input.nu, u);
        ControlOutput { command: Command::torque(self.model.b_bar_inv(tau_bar)), kinematic: k, nn: None }
    }

    fn reset(&mut self) {}
}
