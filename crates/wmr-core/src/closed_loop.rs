//! A closed loop that fits on a micro-controller: a controller, a reference and an on-chip copy
//! of the robot (the rigid model with ideal actuators, integrated by RK4), with no allocation.
//!
//! Each [`tick`](ClosedLoop::tick) is one control period of §8: read the state at `t_k = k T_c`
//! (exact, no noise), evaluate the reference, step the controller, then integrate the plant over
//! `T_c` in `substeps` RK4 steps with the wheel torques held. It is the simulator's loop for a
//! scenario with ideal actuators, no disturbance and no sensor noise; the firmware example
//! (`firmware/`) runs it on a Cortex-M4F, and the host runs the same code in f32 and f64 to check
//! the firmware's numbers (`crates/wmr-sim/tests/sim/firmware.rs`).
//!
//! ```
//! use wmr_core::closed_loop::ClosedLoop;
//! use wmr_core::control::{computed_torque::{ComputedTorque, CtGains}, KinematicLaw};
//! use wmr_core::params::RobotParams;
//! use wmr_core::reference::Line;
//! use wmr_core::{nalgebra::Vector2, Pose};
//!
//! // The seed's line experiment in single precision, 2 s at 1 kHz.
//! let robot = RobotParams::<f32>::default();
//! let ct = ComputedTorque::new(KinematicLaw::default(), CtGains::default(), robot);
//! let line = Line { start: [0.0, 0.0], heading: 0.0, speed: 0.5 };
//! let mut l = ClosedLoop::new(robot, line, ct, Pose::new(0.0, -0.5, 0.5236), Vector2::zeros(), 1e-3, 1);
//! let e0 = l.position_error();
//! for _ in 0..2000 {
//!     l.tick().unwrap();
//! }
//! assert!(l.position_error() < 0.5 * e0);
//! ```

use crate::control::{Command, ControlInput, Controller};
use crate::integrate::rk4_step;
use crate::kinematics::Pose;
use crate::params::RobotParams;
use crate::plant::{self, ix, RigidState};
use crate::real::{self, Real};
use crate::reference::Reference;
use nalgebra::Vector2;

/// Why a closed loop stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopFault<T: Real = f64> {
    /// The controller commanded something other than wheel torques (the on-chip plant has ideal
    /// torque actuators); the time of the tick, s.
    NotTorque {
        /// Tick time `t_k`, s.
        t: T,
    },
    /// The command or the state became non-finite (NaN or ±∞).
    Diverged {
        /// Tick time `t_k` of the period that diverged, s.
        t: T,
        /// The state `[x, y, θ, v, ω]` at the end of that period (or before it, if the command
        /// was the non-finite value).
        state: [T; 5],
    },
}

/// Controller + reference + rigid plant, stepped one control period at a time.
#[derive(Clone, Debug)]
pub struct ClosedLoop<T: Real, R, C> {
    /// The true robot (the plant the loop integrates).
    pub robot: RobotParams<T>,
    /// The reference trajectory.
    pub reference: R,
    /// The controller under test.
    pub controller: C,
    dt: T,
    substeps: u32,
    h: T,
    m_bar: Vector2<T>,
    state: RigidState<T>,
    k: u32,
}

impl<T: Real, R: Reference<T>, C: Controller<T>> ClosedLoop<T, R, C> {
    /// A loop starting at `pose` with body velocities `nu` (m/s, rad/s) at `t = 0`, control
    /// period `dt` (s) and `substeps ≥ 1` RK4 steps per period (the plant step is `dt/substeps`).
    pub fn new(robot: RobotParams<T>, reference: R, controller: C, pose: Pose<T>, nu: Vector2<T>, dt: T, substeps: u32) -> Self {
        let substeps = substeps.max(1);
        let h = dt / T::of(f64::from(substeps));
        let state = RigidState::from([pose.x, pose.y, pose.theta, nu[0], nu[1]]);
        Self { m_bar: robot.m_bar(), robot, reference, controller, dt, substeps, h, state, k: 0 }
    }

    /// Time `t_k = k T_c` of the next tick, s.
    #[inline]
    pub fn time(&self) -> T {
        T::of(f64::from(self.k)) * self.dt
    }

    /// Number of ticks run.
    #[inline]
    pub fn ticks(&self) -> u32 {
        self.k
    }

    /// The state `[x, y, θ, v, ω]` (m, m, rad, m/s, rad/s) at [`time`](Self::time).
    #[inline]
    pub fn state(&self) -> [T; 5] {
        self.state.into()
    }

    /// What the controller sees at this tick: the exact state and the reference at `t_k`.
    #[inline]
    pub fn input(&self) -> ControlInput<T> {
        let t = self.time();
        let s = &self.state;
        ControlInput {
            t,
            dt: self.dt,
            pose: Pose::new(s[ix::X], s[ix::Y], s[ix::THETA]),
            nu: Vector2::new(s[ix::V], s[ix::OMEGA]),
            reference: self.reference.eval(t),
        }
    }

    /// Integrates the plant over one control period with `command` held, and advances the
    /// tick counter.
    pub fn advance(&mut self, command: Command<T>) -> Result<(), LoopFault<T>> {
        let t = self.time();
        let Command::Torque(tau) = command else {
            return Err(LoopFault::NotTorque { t });
        };
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(LoopFault::Diverged { t, state: self.state() });
        }
        let (robot, m_bar, h) = (&self.robot, self.m_bar, self.h);
        let f_b = robot.b_bar(tau);
        let mut f = |_: T, s: &RigidState<T>| plant::rigid_rate(robot, m_bar, s[ix::THETA], Vector2::new(s[ix::V], s[ix::OMEGA]), f_b);
        let mut r = self.state;
        for j in 0..self.substeps {
            r = rk4_step(&mut f, t + T::of(f64::from(j)) * h, &r, h);
        }
        self.state = r;
        self.k += 1;
        if r.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(LoopFault::Diverged { t, state: self.state() })
        }
    }

    /// One control period: [`input`](Self::input), the controller's `step`, [`advance`](Self::advance).
    #[inline]
    pub fn tick(&mut self) -> Result<(), LoopFault<T>> {
        let input = self.input();
        let command = self.controller.step(&input);
        self.advance(command)
    }

    /// Distance from point A to the reference position at [`time`](Self::time), m.
    pub fn position_error(&self) -> T {
        let r = self.reference.eval(self.time());
        let (dx, dy) = (r.pose.x - self.state[ix::X], r.pose.y - self.state[ix::Y]);
        real::sqrt(dx * dx + dy * dy)
    }
}
