//! Tracking controllers (§7): one module per block of the seed's Figs. 2, 3 and 6.
//!
//! Every controller implements [`Controller`]: at each control tick it receives the measurement
//! and the reference, returns the command to hold over the next period, and advances its own
//! state by one period (§8, steps 3–4). Nothing allocates; sizes are fixed.

pub mod computed_torque;
pub mod kinematic;
pub mod nn;
pub mod pd;

use crate::kinematics::Pose;
use crate::reference::RefPoint;
use nalgebra::Vector2;

pub use kinematic::{KinematicLaw, KinematicOutput, TrackingError};

/// What the controller sees at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput {
    /// Tick time `t_k`, s.
    pub t: f64,
    /// Control period `T_c`, s.
    pub dt: f64,
    /// Measured pose (with sensor noise, if any).
    pub pose: Pose,
    /// Measured body velocities `(v, ω)`.
    pub nu: Vector2<f64>,
    /// Reference at `t_k`.
    pub reference: RefPoint,
}

/// What a command means to the actuators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandKind {
    /// Wheel torques `(τ_R, τ_L)`, N·m. With DC motors the simulator (or the robot's firmware)
    /// turns them into voltages by the nominal inverse motor model (§5).
    Torque,
    /// Motor voltages `(u_R, u_L)`, V (only meaningful with DC motors).
    Voltage,
}

/// A command held over one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Torque or voltage.
    pub kind: CommandKind,
    /// `(right, left)`.
    pub value: Vector2<f64>,
}

impl Command {
    /// Wheel torques, N·m.
    pub fn torque(t: Vector2<f64>) -> Self {
        Self { kind: CommandKind::Torque, value: t }
    }
}

/// Internal signals of the NN controller, for logs and figures (seed Figs. 10, 12, 16).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NnDiagnostics {
    /// Frobenius norm of the output weights Ŵ.
    pub w_norm: f64,
    /// Frobenius norm of the input weights V̂.
    pub v_norm: f64,
    /// Selected output weights: `Ŵ[1][0]` (hidden unit 1 → force) and `Ŵ[2][1]` (hidden unit
    /// 2 → yaw torque); row 0 is the bias unit. See `nn::NnWeights` for the layout.
    pub w_sel: [f64; 2],
    /// Selected input weights: `V̂[0][1]` (hidden unit 1 ← v_c) and `V̂[1][2]` (hidden unit 2 ←
    /// ω_c).
    pub v_sel: [f64; 2],
    /// The network's estimate f̂ = Ŵᵀσ̂ of the inverse dynamics, (N, N·m).
    pub f_hat: Vector2<f64>,
}

/// What a controller returns at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// The command to hold until the next tick.
    pub command: Command,
    /// The kinematic law's quantities at this tick (errors, `v_c`, `v̇_c`, V₁).
    pub kinematic: KinematicOutput,
    /// NN internals, for the NN controller only.
    pub nn: Option<NnDiagnostics>,
}

/// A tracking controller (§7). Implementations are `no_std` and allocation-free.
pub trait Controller {
    /// Computes the command for this tick and advances the controller's own state one period.
    fn step(&mut self, input: &ControlInput) -> ControlOutput;
    /// Returns the controller to its initial state (for reuse across runs).
    fn reset(&mut self);
}

impl<C: Controller + ?Sized> Controller for &mut C {
    fn step(&mut self, input: &ControlInput) -> ControlOutput {
        (**self).step(input)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}
