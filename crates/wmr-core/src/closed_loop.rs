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

use crate::control::computed_torque::{ComputedTorque, CtGains};
use crate::control::gain_tuning::{IdentifierGains, NnGainTuning, TuningGains};
use crate::control::mpc::{self, Mpc, MpcConfig};
use crate::control::nn::{NnController, NnGains, NnWeights};
use crate::control::pd::{KinematicPd, PdGains, WithWheelPd};
use crate::control::{Command, ControlInput, Controller, KinematicLaw};
use crate::integrate::rk4_step;
use crate::kinematics::Pose;
use crate::params::RobotParams;
use crate::plant::{self, ix, RigidState};
use crate::real::{self, Real};
use crate::reference::{Line, PreparedLine, RefPoint, Reference};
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
    reference: R,
    /// The controller under test.
    pub controller: C,
    dt: T,
    substeps: u32,
    h: T,
    m_bar: Vector2<T>,
    state: RigidState<T>,
    k: u32,
    /// The reference at [`time`](Self::time), evaluated once per tick for both the controller's
    /// input and the position error.
    now: RefPoint<T>,
    sum_e2: T,
}

impl<T: Real, R: Reference<T>, C: Controller<T>> ClosedLoop<T, R, C> {
    /// A loop starting at `pose` with body velocities `nu` (m/s, rad/s) at `t = 0`, control
    /// period `dt` (s) and `substeps ≥ 1` RK4 steps per period (the plant step is `dt/substeps`).
    pub fn new(robot: RobotParams<T>, reference: R, controller: C, pose: Pose<T>, nu: Vector2<T>, dt: T, substeps: u32) -> Self {
        let substeps = substeps.max(1);
        let h = dt / T::of(f64::from(substeps));
        let state = RigidState::from([pose.x, pose.y, pose.theta, nu[0], nu[1]]);
        let now = reference.eval(T::zero());
        Self { m_bar: robot.m_bar(), robot, reference, controller, dt, substeps, h, state, k: 0, now, sum_e2: T::zero() }
    }

    /// The reference trajectory.
    #[inline]
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The reference at [`time`](Self::time).
    #[inline]
    pub fn reference_point(&self) -> &RefPoint<T> {
        &self.now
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
        let s = &self.state;
        ControlInput {
            t: self.time(),
            dt: self.dt,
            pose: Pose::new(s[ix::X], s[ix::Y], s[ix::THETA]),
            nu: Vector2::new(s[ix::V], s[ix::OMEGA]),
            reference: self.now,
        }
    }

    /// Integrates the plant over one control period with `command` held, and advances the
    /// tick counter. The position error at the period's start enters
    /// [`rms_position_error`](Self::rms_position_error) (only for a period that is integrated,
    /// so that the RMS stays over the ticks counted).
    pub fn advance(&mut self, command: Command<T>) -> Result<(), LoopFault<T>> {
        let t = self.time();
        let Command::Torque(tau) = command else {
            return Err(LoopFault::NotTorque { t });
        };
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(LoopFault::Diverged { t, state: self.state() });
        }
        let e = self.position_error();
        self.sum_e2 += e * e;
        let (robot, m_bar, h) = (&self.robot, self.m_bar, self.h);
        let f_b = robot.b_bar(tau);
        let mut f = |_: T, s: &RigidState<T>| plant::rigid_rate(robot, m_bar, s[ix::THETA], Vector2::new(s[ix::V], s[ix::OMEGA]), f_b);
        let mut r = self.state;
        for j in 0..self.substeps {
            r = rk4_step(&mut f, t + T::of(f64::from(j)) * h, &r, h);
        }
        self.state = r;
        self.k += 1;
        self.now = self.reference.eval(self.time());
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

    /// RMS of the position error over the ticks run, `√(Σ_k e(t_k)² / k)` for `k = 0 … n−1`
    /// (the interval `[0, n T_c)`, as the simulator's metrics cover it), m; 0 before any tick.
    /// Accumulated in `T`.
    pub fn rms_position_error(&self) -> T {
        if self.k == 0 {
            return T::zero();
        }
        real::sqrt(self.sum_e2 / T::of(f64::from(self.k)))
    }

    /// Distance from point A to the reference position at [`time`](Self::time), m.
    pub fn position_error(&self) -> T {
        let r = &self.now.pose;
        let (dx, dy) = (r.x - self.state[ix::X], r.y - self.state[ix::Y]);
        real::sqrt(dx * dx + dy * dy)
    }
}

/// The seed's first experiment, as `wmr-sim`'s built-in `line` scenario sets it up with its
/// defaults (`crates/wmr-sim/scenarios/line.toml`): a straight line at 0.5 m/s along +x, the
/// robot starting at rest 0.5 m to the side and heading 0.5236 rad off; the true robot and every
/// controller's model the default 17 kg platform; ideal actuators, no disturbance, no noise;
/// `T_c = h = 1 ms`. The three controllers with the scenario's default gains; the NN from its
/// untrained start (10 hidden units, `V̂` uniform in ±1 from seed 1, `Ŵ = 0`). Beside them the
/// NN gain tuning (`nn_gain_tuning`, not one of the scenario's default controllers) with its
/// kind's defaults.
///
/// The firmware example and the host-side test that checks it build their loops here, so
/// both run the same set-up. In f64 the loop computes what `wmr run` computes for `line.toml`
/// (the firmware's f64 build was checked bit for bit against the CSV log).
#[derive(Clone, Copy, Debug)]
pub struct SeedLine;

/// The MPC of [`SeedLine::mpc`]: horizon [`SeedLine::MPC_HORIZON`], its buffers in arrays, the
/// wheel loops in front.
pub type SeedMpc<T> = WithWheelPd<T, Mpc<T, [T; mpc::real_len(SeedLine::MPC_HORIZON, 0)], [u16; mpc::index_len(SeedLine::MPC_HORIZON)]>>;

impl SeedLine {
    /// Control period `T_c` (= the RK4 step), s.
    pub const CONTROL_PERIOD: f64 = 1e-3;
    /// Hidden units of the NN.
    pub const NN_HIDDEN: usize = 10;
    /// Seed of the NN's random initial `V̂` (the scenario's `simulation.seed`).
    pub const NN_SEED: u64 = 1;
    /// Half-width of the NN's initial `V̂` (`network.init_scale`).
    pub const NN_INIT_SCALE: f64 = 1.0;
    /// Initial pose `[x m, y m, θ rad]` of point A: the scenario file's 0.5236 rad, not π/6.
    #[allow(clippy::approx_constant)]
    pub const START: [f64; 3] = [0.0, -0.5, 0.5236];

    /// The robot (true plant and nominal model).
    pub fn robot<T: Real>() -> RobotParams<T> {
        RobotParams::default()
    }

    /// The reference line.
    pub fn reference<T: Real>() -> PreparedLine<T> {
        PreparedLine::new(Line { start: [T::zero(); 2], heading: T::zero(), speed: T::of(0.5) })
    }

    /// Kanayama's law + PD wheel loops, default gains.
    pub fn pd<T: Real>() -> KinematicPd<T> {
        KinematicPd::new(KinematicLaw::default(), PdGains::default(), Self::robot())
    }

    /// Backstepping computed torque, default gains.
    pub fn computed_torque<T: Real>() -> ComputedTorque<T> {
        ComputedTorque::new(KinematicLaw::default(), CtGains::default(), Self::robot())
    }

    /// Computed torque whose gains adapt through an NN direct model
    /// ([`NnGainTuning`]), as `kind = "nn_gain_tuning"` builds it with no `[controller.params]`:
    /// the default kinematic law, [`TuningGains::default()`], [`IdentifierGains::default()`]
    /// (`Ŵ = 0`, `V̂` from seed 7) and the robot as its model.
    ///
    /// Infallible, like its siblings: [`NnGainTuning::new`] fails only when the initial gains
    /// lie outside the box `[k_min, k_max]`, and the defaults `(2, 16, 8, 10, 10)` lie inside
    /// `[0.5, 10] × [4, 100] × [2, 40] × [4, 50] × [4, 50]` in any [`Real`] (every value is
    /// exact in f32), so the `Err` arm is unreachable (the tests build it in f32 and f64).
    pub fn nn_gain_tuning<T: Real>() -> NnGainTuning<T> {
        match NnGainTuning::new(KinematicLaw::default(), TuningGains::default(), IdentifierGains::default(), Self::robot()) {
            Ok(c) => c,
            Err(_) => unreachable!("the default gains lie in the default box"),
        }
    }

    /// The NN controller sized for its 10 hidden units (the f64 draws of the simulator's
    /// initial weights, rounded to `T`).
    pub fn nn<T: Real>() -> NnController<T, { SeedLine::NN_HIDDEN }> {
        let w = NnWeights::random(Self::NN_HIDDEN, Self::NN_INIT_SCALE, Self::NN_SEED);
        NnController::new(KinematicLaw::default(), NnGains::default(), Self::robot(), w)
    }

    /// Horizon of [`SeedLine::mpc`].
    pub const MPC_HORIZON: usize = 10;

    /// The MPC (`kind = "mpc"` with no `[controller.params]`: horizon 10, no rate bounds, a QP
    /// every tick) behind the PD wheel loops of the scenario's `simulation.velocity_loop`
    /// (default gains, the robot's geometry), its buffers in arrays: 10 256 bytes of state in f32
    /// (the firmware's `controller_bytes`).
    pub fn mpc<T: Real>() -> SeedMpc<T> {
        let cfg = MpcConfig::default();
        let reals = [T::zero(); mpc::real_len(SeedLine::MPC_HORIZON, 0)];
        let indices = [0u16; mpc::index_len(SeedLine::MPC_HORIZON)];
        match Mpc::new(cfg, T::of(Self::CONTROL_PERIOD), reals, indices) {
            Ok(m) => WithWheelPd::new(m, PdGains::default(), Self::robot()),
            Err(_) => unreachable!("the buffers have the lengths of horizon 10 without rate bounds"),
        }
    }

    /// The closed loop of `controller` on this experiment, at `t = 0`.
    pub fn closed_loop<T: Real, C: Controller<T>>(controller: C) -> ClosedLoop<T, PreparedLine<T>, C> {
        let [x, y, theta] = Self::START.map(T::of);
        let start = Pose::new(x, y, theta);
        ClosedLoop::new(Self::robot(), Self::reference(), controller, start, Vector2::zeros(), T::of(Self::CONTROL_PERIOD), 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 10 s of each seed controller (and the NN gain tuning) in f32 and in f64: the f32 loop
    /// stays within 1e-4 m of the f64 one (the firmware's criterion against the host's f64) and
    /// both converge: the seed's three to below 1e-4 m at 10 s, the gain tuning to below 1 mm
    /// (3.7e-4 m: on this exact-model line it lowers k_y and k₄ω below computed torque's, so it
    /// converges more slowly).
    #[test]
    fn f32_loop_follows_f64_loop() {
        fn run<T: Real, C: Controller<T>>(c: C) -> (f64, f64) {
            let mut l = SeedLine::closed_loop::<T, C>(c);
            for _ in 0..10_000 {
                l.tick().unwrap();
            }
            (l.position_error().to_f64(), l.rms_position_error().to_f64())
        }
        let cases = [
            ("pd", 1e-4, run::<f32, _>(SeedLine::pd()), run::<f64, _>(SeedLine::pd())),
            ("ct", 1e-4, run::<f32, _>(SeedLine::computed_torque()), run::<f64, _>(SeedLine::computed_torque())),
            ("nn", 1e-4, run::<f32, _>(SeedLine::nn()), run::<f64, _>(SeedLine::nn())),
            ("gt", 1e-3, run::<f32, _>(SeedLine::nn_gain_tuning()), run::<f64, _>(SeedLine::nn_gain_tuning())),
            ("mpc", 1e-3, run::<f32, _>(SeedLine::mpc()), run::<f64, _>(SeedLine::mpc())),
        ];
        for (name, converged, (e32, rms32), (e64, rms64)) in cases {
            assert!(e64 < converged, "{name}: f64 final error {e64} m");
            assert!((e32 - e64).abs() < 1e-4, "{name}: f32 {e32} m vs f64 {e64} m");
            assert!((rms32 - rms64).abs() < 1e-4, "{name}: RMS f32 {rms32} m vs f64 {rms64} m");
        }
    }

    /// A command the rigid plant cannot apply is a fault, not a silent zero.
    #[test]
    fn a_velocity_command_is_refused() {
        struct Vel;
        impl Controller for Vel {
            fn step(&mut self, _: &ControlInput) -> Command {
                Command::Velocity(Vector2::zeros())
            }
            fn reset(&mut self) {}
        }
        let mut l = SeedLine::closed_loop::<f64, _>(Vel);
        assert_eq!(l.tick(), Err(LoopFault::NotTorque { t: 0.0 }));
        assert_eq!(l.ticks(), 0);
    }

    /// A non-finite torque stops the loop with the state it had.
    #[test]
    fn a_nan_command_is_a_divergence() {
        struct Nan;
        impl Controller for Nan {
            fn step(&mut self, _: &ControlInput) -> Command {
                Command::Torque(Vector2::new(f64::NAN, 0.0))
            }
            fn reset(&mut self) {}
        }
        let mut l = SeedLine::closed_loop::<f64, _>(Nan);
        match l.tick() {
            Err(LoopFault::Diverged { t, state }) => assert_eq!((t, state), (0.0, [0.0, -0.5, SeedLine::START[2], 0.0, 0.0])),
            other => panic!("{other:?}"),
        }
    }
}
