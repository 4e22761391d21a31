//! (a) Kinematic law + PD wheel loops (seed Fig. 2).
//!
//! `v_c` (S-19) is turned into wheel-speed set-points by inverse kinematics (S-2),
//! `φ̇_c = ((v_c + L ω_c)/r, (v_c − L ω_c)/r)`, and each wheel runs a PD loop on its speed error
//! `e_φ = φ̇_c − φ̇`: `τ = K_p e_φ + K_d (e_φ,k − e_φ,k−1)/T_c` (backward difference over one
//! control period; zero on the first tick). The loop needs only the geometry (`r`, `L`).

use super::{Command, ControlInput, ControlOutput, Controller, KinematicLaw};
use crate::kinematics::wheel_speeds;
use crate::params::RobotParams;
use nalgebra::Vector2;

/// PD gains per wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PdGains {
    /// `K_p`, N·m·s/rad: wheel-speed error → torque. Default 3. With a per-wheel effective
    /// inertia J ≈ 0.07 kg·m² (default robot) the loop's time constant is ≈ J/K_p ≈ 25 ms.
    pub kp: f64,
    /// `K_d`, N·m·s²/rad: rate of the speed error → torque. Default 0.005. Keep
    /// `K_d/T_c` well below `J/T_c` (i.e. `K_d < J`) or the discrete loop rings.
    pub kd: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        Self { kp: 3.0, kd: 0.005 }
    }
}

/// Kinematic law + PD wheel-speed loops.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicPd {
    /// The kinematic law.
    pub law: KinematicLaw,
    /// PD gains.
    pub gains: PdGains,
    /// Geometry used for inverse kinematics (only `wheel_radius` and `half_track` are read).
    pub model: RobotParams,
    prev_error: Option<Vector2<f64>>,
}

impl KinematicPd {
    /// A controller with the given law, gains and nominal geometry.
    pub fn new(law: KinematicLaw, gains: PdGains, model: RobotParams) -> Self {
        Self { law, gains, model, prev_error: None }
    }
}

impl Controller for KinematicPd {
    fn step(&mut self, input: &ControlInput) -> ControlOutput {
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let e = wheel_speeds(&self.model, k.v_c) - wheel_speeds(&self.model, input.nu);
        let de = match self.prev_error {
            Some(p) => (e - p) / input.dt,
            None => Vector2::zeros(),
        };
        self.prev_error = Some(e);
        let tau = e * self.gains.kp + de * self.gains.kd;
        ControlOutput { command: Command::torque(tau), kinematic: k, nn: None }
    }

    fn reset(&mut self) {
        self.prev_error = None;
    }
}
