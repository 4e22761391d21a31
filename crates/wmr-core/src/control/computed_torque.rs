//! (b) Backstepping computed torque (seed eqs. S-23, S-30, Fig. 3; Fierro & Lewis 1995).
//!
//! With the nominal model (hats): auxiliary input `u = v̇_c + K₄(v_c − ν)` (S-30) and the
//! linearising feedback `τ = B̄⁻¹[M̂ u + V̂(ω) ν + F̂(ν)]` (S-23). With an exact model and no
//! disturbance the closed velocity loop is `ė_c = −K₄ e_c`, so `e_c(t) = e_c(0) e^{−K₄ t}`.
//! When the model is wrong (payload, friction), the mismatch acts as a disturbance that only
//! the feedback `K₄` rejects — the point of the study.

use super::{Command, ControlInput, Controller, KinematicLaw, KinematicOutput};
use crate::params::{RobotParams, Validate, Violation};
use crate::real::Real;
use nalgebra::Vector2;

/// Gains of computed torque (`[controller.gains]` of `kind = "computed_torque"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CtGains<T: Real = f64> {
    /// `K₄ = diag(k4[0], k4[1])`, 1/s: bandwidth of the velocity loop (v and ω). Default
    /// `[10, 10]`. Choose it several times the kinematic loop's `v_r √K_y`.
    pub k4: [T; 2],
}

impl<T: Real> Default for CtGains<T> {
    fn default() -> Self {
        Self { k4: [T::of(10.0), T::of(10.0)] }
    }
}

impl<T: Real> Validate for CtGains<T> {
    /// Both entries finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        crate::params::check_positive("k4[0]", self.k4[0], report);
        crate::params::check_positive("k4[1]", self.k4[1], report);
    }
}

/// Backstepping computed-torque controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorque<T: Real = f64> {
    /// The kinematic law.
    pub law: KinematicLaw<T>,
    /// `K₄ = diag(k₄ᵥ, k₄ω)`, 1/s: bandwidth of the velocity loop. Default (10, 10). Choose it
    /// several times the kinematic loop's `v_r √K_y`.
    pub k4: Vector2<T>,
    /// What the controller believes the robot is (M̂, V̂, F̂, B̄).
    pub model: RobotParams<T>,
    last: KinematicOutput<T>,
}

impl<T: Real> ComputedTorque<T> {
    /// A controller with the given law, velocity-loop gains and nominal model.
    pub fn new(law: KinematicLaw<T>, gains: CtGains<T>, model: RobotParams<T>) -> Self {
        Self { law, k4: Vector2::from(gains.k4), model, last: KinematicOutput::default() }
    }

    /// The kinematic law's output at the last step.
    pub fn kinematic(&self) -> &KinematicOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for ComputedTorque<T> {
    // Inlined into the run loop: the input then never goes through memory (as a call it
    // cost ~3 % of a computed-torque step).
    #[inline(always)]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let u = k.v_c_dot + self.k4.component_mul(&(k.v_c - input.nu));
        self.last = k;
        Command::Torque(crate::dynamics::computed_torque(&self.model, input.nu, u))
    }

    fn reset(&mut self) {
        self.last = KinematicOutput::default();
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }
}
