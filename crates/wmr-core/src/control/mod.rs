//! Tracking controllers (§7) and the interface every controller implements — the extension
//! point of wmr.
//!
//! A [`Controller`] receives, at each control tick, the measurement and the reference
//! ([`ControlInput`]), returns the [`Command`] to hold over the next period, and advances its
//! own state by one period (§8, steps 3–4). What it computed on the way — a velocity command,
//! a sliding surface, a weight norm, a solver status — it publishes as named [`Signal`]s,
//! read through a separate method only when a tick is logged, so a tick that is not logged
//! pays nothing for them. Nothing allocates; sizes are fixed; the trait is `no_std`.
//!
//! The seed study's three controllers are one module each ([`pd`], [`computed_torque`],
//! [`nn`], after the seed's Figs. 2, 3 and 6), built on the kinematic law of [`kinematic`].
//! The trackers of the wider field are one module each too: computed torque with integral
//! action ([`computed_torque_pi`]), adaptive computed torque ([`adaptive_ct`]), dynamic feedback
//! linearisation ([`feedback_linearization`]), sliding mode ([`sliding_mode`]) and RAMSETE
//! ([`ramsete`]), and the seed's announced online gain tuning through an NN direct model
//! ([`gain_tuning`]); the MPC, which needs a QP solver (and so `std`), lives in `wmr-sim`.
//! Their gains are typed structs with `validate()` ([`crate::params::Validate`]), as is what a
//! model-based controller believes about the robot ([`crate::params::RobotParams`]).
//!
//! # Writing a controller
//!
//! A controller is a struct with its gains, its nominal model and its state. Here is a
//! complete one: a proportional–derivative law on the body-frame errors that commands body
//! velocities (a *kinematic-level* law; the simulator, or the robot's motor drivers, track the
//! velocities with wheel-speed loops) and publishes its along-track correction as a signal.
//!
//! ```
//! use wmr_core::control::{Command, ControlInput, Controller, Signal, TrackingError};
//! use wmr_core::nalgebra::Vector2;
//!
//! /// `v = v_r + k_x e_x`, `ω = ω_r + k_y e_y + k_θ e_θ`: a linear tracking law.
//! #[derive(Clone, Debug)]
//! struct LinearTracker {
//!     /// Along-track gain, 1/s.
//!     kx: f64,
//!     /// Cross-track gain, rad/(m·s).
//!     ky: f64,
//!     /// Heading gain, 1/s.
//!     ktheta: f64,
//!     /// The last velocity command, for logs.
//!     last: Vector2<f64>,
//!     last_correction: f64,
//! }
//!
//! impl Controller for LinearTracker {
//!     fn step(&mut self, input: &ControlInput) -> Command {
//!         let r = &input.reference;
//!         let e = TrackingError::between(&input.pose, &r.pose);
//!         self.last_correction = self.kx * e.x;
//!         self.last = Vector2::new(r.v + self.last_correction, r.omega + self.ky * e.y + self.ktheta * e.theta);
//!         Command::Velocity(self.last)
//!     }
//!     fn reset(&mut self) {
//!         self.last = Vector2::zeros();
//!     }
//!     fn velocity_command(&self) -> Option<Vector2<f64>> {
//!         Some(self.last)
//!     }
//!     fn signals(&self) -> &[Signal] {
//!         const S: [Signal; 1] = [Signal { name: "along_track_correction_mps", unit: "m/s", description: "k_x e_x" }];
//!         &S
//!     }
//!     fn read_signals(&self, out: &mut [f64]) {
//!         out[0] = self.last_correction;
//!     }
//! }
//!
//! // One tick, by hand: the robot is 0.1 m behind a reference moving at 0.5 m/s.
//! use wmr_core::{reference::RefPoint, Pose};
//! let mut c = LinearTracker { kx: 2.0, ky: 4.0, ktheta: 3.0, last: Vector2::zeros(), last_correction: 0.0 };
//! let reference = RefPoint { pose: Pose::new(0.1, 0.0, 0.0), v: 0.5, ..Default::default() };
//! let cmd = c.step(&ControlInput { t: 0.0, dt: 1e-3, pose: Pose::default(), nu: Vector2::zeros(), reference });
//! assert_eq!(cmd, Command::Velocity(Vector2::new(0.5 + 2.0 * 0.1, 0.0)));
//! let mut s = [0.0; 1];
//! c.read_signals(&mut s);
//! assert!((s[0] - 0.2).abs() < 1e-15);
//! ```
//!
//! To run it through the whole toolchain (scenario files with its own `[controller.params]`,
//! `compare`, the report, `sweep`, `tune`, `bench`), register it as a controller kind in
//! `wmr-sim`'s registry (`wmr_sim::registry`) and call `wmr_cli::main_with(registry)`;
//! `crates/wmr-cli/examples/custom_controller.rs` is the worked example.

use crate::real::Real;
pub mod adaptive_ct;
pub mod computed_torque;
pub mod computed_torque_pi;
pub mod feedback_linearization;
pub mod gain_tuning;
pub mod kinematic;
pub mod mpc;
pub mod nn;
pub mod pd;
pub mod ramsete;
pub mod sliding_mode;

use crate::kinematics::Pose;
use crate::reference::RefPoint;
use nalgebra::Vector2;

pub use kinematic::{KinematicLaw, KinematicOutput, TrackingError};

/// What the controller sees at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput<T: Real = f64> {
    /// Tick time `t_k`, s.
    pub t: T,
    /// Control period `T_c`, s.
    pub dt: T,
    /// Measured pose (with sensor noise, if any).
    pub pose: Pose<T>,
    /// Measured body velocities `(v, ω)`.
    pub nu: Vector2<T>,
    /// Reference at `t_k`.
    pub reference: RefPoint<T>,
}

/// A command held over one control period, `(right, left)` for the wheel-level kinds.
///
/// Deliberately exhaustive: the simulator (and a robot's firmware) must know what to do with
/// every kind of command, so adding one is a breaking change by design.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command<T: Real = f64> {
    /// Wheel torques `(τ_R, τ_L)`, N·m. With DC motors the simulator (or the robot's firmware)
    /// turns them into voltages by the nominal inverse motor model (§5).
    Torque(Vector2<T>),
    /// Motor voltages `(u_R, u_L)`, V (only meaningful with DC motors).
    Voltage(Vector2<T>),
    /// Body velocities `(v m/s, ω rad/s)`, for kinematic-level laws: the simulator tracks them
    /// with wheel-speed PD loops on the nominal geometry (`simulation.velocity_loop`, §8), as a
    /// robot whose motor drivers take speed set-points would.
    Velocity(Vector2<T>),
}

impl<T: Real> Command<T> {
    /// Wheel torques, N·m.
    #[inline]
    pub fn torque(t: Vector2<T>) -> Self {
        Command::Torque(t)
    }

    /// The two numbers of the command, whatever its kind.
    #[inline]
    pub fn value(&self) -> Vector2<T> {
        match *self {
            Command::Torque(v) | Command::Voltage(v) | Command::Velocity(v) => v,
        }
    }
}

/// A named quantity a controller publishes for logs and figures (a column of the run's CSV).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Signal {
    /// Column name in logs: `[A-Za-z0-9_]`, ending in its unit by the project's convention
    /// (`nn_fhat_F_N`, `s_v_mps`); unique within the controller.
    pub name: &'static str,
    /// Unit, for axis labels (`"N·m"`, `"m/s"`, `"1"` for dimensionless).
    pub unit: &'static str,
    /// What it is, in a few words (legend and documentation).
    pub description: &'static str,
}

/// Most signals one controller may publish (the log rows are fixed-size).
pub const MAX_SIGNALS: usize = 16;

/// A tracking controller (§7): the extension point of wmr (see the [module docs](self) for a
/// complete example). Implementations should be `no_std` and allocation-free: `step` runs
/// at every control tick, on the robot as in the simulator.
pub trait Controller<T: Real = f64> {
    /// Computes the command for this tick and advances the controller's own state one period.
    fn step(&mut self, input: &ControlInput<T>) -> Command<T>;

    /// Returns the controller to its initial state (for reuse across runs).
    fn reset(&mut self);

    /// The velocity command `v_c = (v_c m/s, ω_c rad/s)` of the last step, for controllers
    /// with a kinematic level (backstepping designs): logged as `vc_mps, omegac_radps`, with
    /// the velocity error `e_c = v_c − ν` and `V₂`. `None` (the default): those columns are NaN.
    fn velocity_command(&self) -> Option<Vector2<T>> {
        None
    }

    /// The signals this controller publishes, in the order of
    /// [`read_signals`](Self::read_signals); at most [`MAX_SIGNALS`]. The list must not change
    /// between steps. Default: none.
    fn signals(&self) -> &[Signal] {
        &[]
    }

    /// Writes the values of [`signals`](Self::signals) as of the last step into `out`, whose
    /// length is the number of signals. Called only on logged ticks, after `step`.
    fn read_signals(&self, out: &mut [T]) {
        let _ = out;
    }

    /// A fault of the last step that makes its command meaningless (an optimiser that failed
    /// to solve, a singular model), in words; checked by the run loop after every step. A
    /// faulted run stops and is reported like a divergence (when, the true state, this cause),
    /// never continued with a made-up command. Default: never.
    #[inline]
    fn fault(&self) -> Option<&'static str> {
        None
    }
}

impl<T: Real, C: Controller<T> + ?Sized> Controller<T> for &mut C {
    #[inline]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        (**self).step(input)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn velocity_command(&self) -> Option<Vector2<T>> {
        (**self).velocity_command()
    }
    fn signals(&self) -> &[Signal] {
        (**self).signals()
    }
    fn read_signals(&self, out: &mut [T]) {
        (**self).read_signals(out)
    }
    #[inline]
    fn fault(&self) -> Option<&'static str> {
        (**self).fault()
    }
}

#[cfg(feature = "std")]
impl<T: Real, C: Controller<T> + ?Sized> Controller<T> for std::boxed::Box<C> {
    #[inline]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        (**self).step(input)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn velocity_command(&self) -> Option<Vector2<T>> {
        (**self).velocity_command()
    }
    fn signals(&self) -> &[Signal] {
        (**self).signals()
    }
    fn read_signals(&self, out: &mut [T]) {
        (**self).read_signals(out)
    }
    #[inline]
    fn fault(&self) -> Option<&'static str> {
        (**self).fault()
    }
}
