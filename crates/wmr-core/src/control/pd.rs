//! (a) Kinematic law + PD wheel loops (seed Fig. 2).
//!
//! `v_c` (S-19) is turned into wheel-speed set-points by inverse kinematics (S-2),
//! `φ̇_c = ((v_c + L ω_c)/r, (v_c − L ω_c)/r)`, and each wheel runs a PD loop on its speed error
//! `e_φ = φ̇_c − φ̇`: `τ = K_p e_φ + K_d (e_φ,k − e_φ,k−1)/T_c` (backward difference over one
//! control period; zero on the first tick). The loop needs only the geometry (`r`, `L`).
//!
//! The wheel loops alone are [`WheelPd`]: what the simulator uses to track the body-velocity
//! set-points of a kinematic-level controller ([`super::Command::Velocity`]).

use super::{Command, ControlInput, Controller, KinematicLaw, KinematicOutput};
use crate::kinematics::wheel_speeds;
use crate::params::{RobotParams, Validate, Violation};
use crate::real::Real;
use nalgebra::Vector2;

/// PD gains per wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PdGains<T: Real = f64> {
    /// `K_p`, N·m·s/rad: wheel-speed error → torque. Default 3. With a per-wheel effective
    /// inertia J ≈ 0.07 kg·m² (default robot) the loop's time constant is ≈ J/K_p ≈ 25 ms.
    pub kp: T,
    /// `K_d`, N·m·s²/rad: rate of the speed error → torque. Default 0.005. Keep
    /// `K_d/T_c` well below `J/T_c` (i.e. `K_d < J`) or the discrete loop rings.
    pub kd: T,
}

impl<T: Real> Default for PdGains<T> {
    fn default() -> Self {
        Self { kp: T::of(3.0), kd: T::of(0.005) }
    }
}

impl<T: Real> Validate for PdGains<T> {
    /// `K_p` finite and > 0, `K_d` finite and ≥ 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        crate::params::check_positive("kp", self.kp, report);
        crate::params::check_non_negative("kd", self.kd, report);
    }
}

/// The two wheel-speed PD loops: body-velocity set-point → wheel torques.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelPd<T: Real = f64> {
    /// PD gains.
    pub gains: PdGains<T>,
    /// Geometry used for inverse kinematics (only `wheel_radius` and `half_track` are read).
    pub model: RobotParams<T>,
    prev_error: Option<Vector2<T>>,
}

impl<T: Real> WheelPd<T> {
    /// Wheel loops with the given gains and nominal geometry.
    pub fn new(gains: PdGains<T>, model: RobotParams<T>) -> Self {
        Self { gains, model, prev_error: None }
    }

    /// Torques `(τ_R, τ_L)` that drive the measured body velocities `nu` towards `v_c`, and the
    /// loops' state advanced one period of `dt` s.
    #[inline]
    pub fn torque(&mut self, v_c: Vector2<T>, nu: Vector2<T>, dt: T) -> Vector2<T> {
        let e = wheel_speeds(&self.model, v_c) - wheel_speeds(&self.model, nu);
        let de = match self.prev_error {
            Some(p) => (e - p) / dt,
            None => Vector2::zeros(),
        };
        self.prev_error = Some(e);
        e * self.gains.kp + de * self.gains.kd
    }

    /// Forgets the previous error (the derivative term is zero on the next tick).
    pub fn reset(&mut self) {
        self.prev_error = None;
    }
}

/// A velocity-level controller ([`Command::Velocity`]) with the PD wheel-speed loops in front
/// of the wheels: its body-velocity command becomes wheel torques, as the simulator's
/// `simulation.velocity_loop` turns it (the same [`WheelPd`], on the measured ν, every tick).
/// Torque and voltage commands pass through. For a micro-controller that drives the wheels
/// itself (the firmware's `mpc`).
#[derive(Clone, Debug)]
pub struct WithWheelPd<T: Real, C> {
    /// The velocity-level controller.
    pub inner: C,
    /// The wheel loops.
    pub wheels: WheelPd<T>,
}

impl<T: Real, C: Controller<T>> WithWheelPd<T, C> {
    /// `inner` with wheel loops of the given gains on the nominal geometry `model`.
    pub fn new(inner: C, gains: PdGains<T>, model: RobotParams<T>) -> Self {
        Self { inner, wheels: WheelPd::new(gains, model) }
    }
}

impl<T: Real, C: Controller<T>> Controller<T> for WithWheelPd<T, C> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        match self.inner.step(input) {
            Command::Velocity(v_c) => Command::Torque(self.wheels.torque(v_c, input.nu, input.dt)),
            other => other,
        }
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.wheels.reset();
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        self.inner.velocity_command()
    }

    fn signals(&self) -> &[super::Signal] {
        self.inner.signals()
    }

    fn read_signals(&self, out: &mut [T]) {
        self.inner.read_signals(out)
    }

    fn fault(&self) -> Option<&'static str> {
        self.inner.fault()
    }
}

/// Kinematic law + PD wheel-speed loops.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicPd<T: Real = f64> {
    /// The kinematic law.
    pub law: KinematicLaw<T>,
    /// The wheel loops.
    pub wheels: WheelPd<T>,
    last: KinematicOutput<T>,
}

impl<T: Real> KinematicPd<T> {
    /// A controller with the given law, gains and nominal geometry.
    pub fn new(law: KinematicLaw<T>, gains: PdGains<T>, model: RobotParams<T>) -> Self {
        Self { law, wheels: WheelPd::new(gains, model), last: KinematicOutput::default() }
    }

    /// The kinematic law's output at the last step.
    pub fn kinematic(&self) -> &KinematicOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for KinematicPd<T> {
    // Inlined into the run loop: the input then never goes through memory (as a call it
    // cost ~3 % of a computed-torque step).
    #[inline(always)]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        self.last = self.law.evaluate(&input.pose, input.nu, &input.reference);
        Command::Torque(self.wheels.torque(self.last.v_c, input.nu, input.dt))
    }

    fn reset(&mut self) {
        self.wheels.reset();
        self.last = KinematicOutput::default();
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }
}
