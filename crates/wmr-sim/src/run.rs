//! The closed-loop run: exactly the model page's §8.
//!
//! A run has a plant step `h` and a control period `T_c = n·h`. At each tick `t_k = k T_c`,
//! `k = 0 … N` with `N = round(duration/T_c)`:
//!
//! 0. apply the disturbance events due at `t_k` (velocity or pose jumps, payload changes);
//!    stop with status `diverged` if the true state is non-finite or beyond the physical bounds;
//! 1. measure `(q, ν)` (plus sensor noise and delay, if configured);
//! 2. evaluate the reference at `t_k`;
//! 3. compute the command and hold it over `[t_k, t_k + T_c)` (torques through the nominal
//!    inverse motor model when the plant has DC motors; torque limit if configured);
//! 4. the controller advances its own state one tick (inside [`Controller::step`]); a controller
//!    that reports a [fault](Controller::fault) (a failed solve) stops the run with status
//!    `diverged` and the cause `controller fault: …`, before the tick is logged; so does a
//!    command the plant cannot take, whatever the controller: a number that is not finite
//!    (`controller command torque [NaN, 0] N·m is not finite`) or motor voltages for a robot
//!    without motors (`controller commanded motor voltages [1, 1] V, but the robot has no
//!    [motors]: …`);
//! 5. log row k (true state at `t_k`, the command of step 3), then integrate the plant n steps
//!    of classic RK4 with the held command and the disturbance torques evaluated at each RK4
//!    stage time (not after the last tick `k = N`).
//!
//! **Implementation notes** (speed only; none of them changes a bit of the trajectory, which the
//! tests below check): [`simulate_unlogged`] runs the same loop without building log rows (they
//! are outputs, never fed back); the true robot's `M̄` is computed once per run (and again after
//! a payload event) instead of at every RK4 stage; the event, measurement and torque steps of
//! the disturbances are skipped when the scenario has none; the plant is integrated by a
//! monomorphised [`PlantStepper`] (RK4 on the five rigid-body states for ideal actuators,
//! `integrate.rs`), which evaluates disturbance torques that depend on time alone once per
//! stage time (RK4's stages 2 and 3 share it). Nothing in the loop allocates
//! (`tests/no_alloc.rs`). Band-limited torque noise on the RK4 path is the one exception to
//! "not a bit": it is evaluated by rotating phasors, equal to the direct multisine to rounding
//! (`disturbance::StageTorques`).

use crate::integrate::{DpPlant, IntegrationFailure, Period, PlantStepper, Rk4Plant};
use crate::log::{LogRow, SignalValues};
pub use crate::setup::{Setup, SetupBuilder, SetupError};
use nalgebra::Vector2;
use wmr_core::actuator::Actuator;
use wmr_core::control::pd::WheelPd;
use wmr_core::control::{Command, ControlInput, Controller, TrackingError};
use wmr_core::kinematics;
use wmr_core::plant::{self, Plant, PlantState};
use wmr_core::reference::Reference;

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RunStatus {
    /// All ticks ran.
    Completed,
    /// The run was stopped: the true state became non-finite or left the physical bounds, the
    /// controller reported a fault, its command could not be applied, or the integrator failed
    /// ([`DivergeCause`]).
    Diverged {
        /// Tick time at which divergence was detected, s.
        t: f64,
        /// What was wrong (its `Display` is the sentence the logs and reports carry).
        cause: DivergeCause,
        /// The true state `[x, y, θ, v, ω, i_R, i_L]` at that time.
        state: [f64; plant::STATE_DIM],
    },
}

/// Why a run was stopped ([`RunStatus::Diverged`]), in the order the loop checks: the state,
/// the controller, its command, the integration.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum DivergeCause {
    /// An entry of the true state is not finite.
    NonFinite {
        /// Its name (`x`, `y`, `theta`, `v`, `omega`, `i_R`, `i_L`).
        state: &'static str,
        /// Its value.
        value: f64,
    },
    /// `|v|` beyond `max_speed`, m/s.
    Speed {
        /// `|v|`, m/s.
        speed: f64,
        /// The bound, m/s.
        limit: f64,
    },
    /// `|ω|` beyond `max_yaw_rate`, rad/s.
    YawRate {
        /// `|ω|`, rad/s.
        yaw_rate: f64,
        /// The bound, rad/s.
        limit: f64,
    },
    /// The controller reported a fault ([`Controller::fault`]: a failed solve, a stop).
    ControllerFault(&'static str),
    /// The controller's command holds a number that is not finite.
    CommandNotFinite(Command),
    /// The controller commanded motor voltages `[u_R, u_L]` (V) to a robot without motors.
    VoltageWithoutMotors([f64; 2]),
    /// The plant integrator failed over the period.
    Integration {
        /// The integrator's name (`RK4`, `Dormand-Prince`).
        integrator: &'static str,
        /// What went wrong.
        failure: IntegrationFailure,
    },
}

impl std::fmt::Display for DivergeCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DivergeCause::NonFinite { state, value } => write!(f, "state {state} is not finite ({value})"),
            DivergeCause::Speed { speed, limit } => write!(f, "|v| = {speed} m/s exceeds simulation.max_speed = {limit} m/s"),
            DivergeCause::YawRate { yaw_rate, limit } => {
                write!(f, "|omega| = {yaw_rate} rad/s exceeds simulation.max_yaw_rate = {limit} rad/s")
            }
            DivergeCause::ControllerFault(cause) => write!(f, "controller fault: {cause}"),
            DivergeCause::CommandNotFinite(command) => {
                let v = command.value();
                let (kind, unit) = match command {
                    Command::Torque(_) => ("torque", "N·m"),
                    Command::Voltage(_) => ("voltage", "V"),
                    Command::Velocity(_) => ("velocity", "(m/s, rad/s)"),
                };
                write!(f, "controller command {kind} [{}, {}] {unit} is not finite", v[0], v[1])
            }
            DivergeCause::VoltageWithoutMotors(u) => write!(
                f,
                "controller commanded motor voltages [{}, {}] V, but the robot has no [motors]: give the scenario a [motors] table, \
                 or command wheel torques or body velocities",
                u[0], u[1]
            ),
            DivergeCause::Integration { integrator, failure } => write!(f, "{integrator} integration failed: {failure}"),
        }
    }
}

/// Written as its sentence (the `Display` form), as the logs and JSON files carry it.
impl serde::Serialize for DivergeCause {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl RunStatus {
    /// `"completed"` or `"diverged"`.
    pub fn label(&self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Diverged { .. } => "diverged",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Completed => write!(f, "completed"),
            RunStatus::Diverged { t, cause, state } => {
                write!(f, "diverged at t = {t} s: {cause}; state [x, y, theta, v, omega, i_R, i_L] = {state:?}")
            }
        }
    }
}

/// The result of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// How it ended.
    pub status: RunStatus,
    /// Ticks simulated.
    pub ticks: u64,
    /// Final true state.
    pub final_state: PlantState,
}

/// Branch-free fast check that [`check_state`] has nothing to report: every entry finite
/// (`x·0 = 0` exactly for finite `x`, NaN otherwise) and both speeds within their bounds.
#[inline(always)]
fn state_ok(s: &PlantState, setup: &Setup) -> bool {
    // A tree rather than a fold: independent products, scalar loads of the freshly stored state.
    let z = |i: usize| s[i] * 0.0;
    let zero = ((z(0) + z(1)) + (z(2) + z(3))) + ((z(4) + z(5)) + z(6));
    zero == 0.0 && s[plant::ix::V].abs() <= setup.max_speed && s[plant::ix::OMEGA].abs() <= setup.max_yaw_rate
}

#[cold]
#[inline(never)]
fn check_state(s: &PlantState, setup: &Setup) -> Option<DivergeCause> {
    const NAMES: [&str; plant::STATE_DIM] = ["x", "y", "theta", "v", "omega", "i_R", "i_L"];
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Some(DivergeCause::NonFinite { state: NAMES[i], value: s[i] });
    }
    let (v, w) = (s[plant::ix::V], s[plant::ix::OMEGA]);
    if v.abs() > setup.max_speed {
        return Some(DivergeCause::Speed { speed: v.abs(), limit: setup.max_speed });
    }
    if w.abs() > setup.max_yaw_rate {
        return Some(DivergeCause::YawRate { yaw_rate: w.abs(), limit: setup.max_yaw_rate });
    }
    None
}

/// Runs one controller on a setup, handing each logged row to `sink` (which may stop the run
/// with an I/O error). `observer` computes the logged Lyapunov functions of the true error.
pub fn simulate<C, S, E>(setup: &Setup, controller: &mut C, observer: LyapunovObserver, sink: S) -> Result<RunSummary, E>
where
    C: Controller + ?Sized,
    S: FnMut(&LogRow) -> Result<(), E>,
{
    with_stepper!(setup, st => simulate_impl::<C, S, E, true, _>(setup, controller, observer, sink, st))
}

/// Runs one controller on a setup without building log rows: exactly the same trajectory,
/// status and final state as [`simulate`] (the rows are only outputs, never fed back), for
/// callers that need neither a log nor metrics (benchmarks, final-state studies).
pub fn simulate_unlogged<C>(setup: &Setup, controller: &mut C) -> RunSummary
where
    C: Controller + ?Sized,
{
    let sink = |_: &LogRow| Ok::<(), std::convert::Infallible>(());
    let r = with_stepper!(setup, st => simulate_impl::<C, _, std::convert::Infallible, false, _>(setup, controller, LyapunovObserver::none(), sink, st));
    match r {
        Ok(s) => s,
        Err(e) => match e {},
    }
}

/// Evaluates `$body` with `$st` bound to the setup's plant stepper: Dormand–Prince when the
/// scenario asks for it, else RK4 (on the five rigid-body states for ideal actuators).
macro_rules! with_stepper {
    ($setup:expr, $st:ident => $body:expr) => {{
        let setup: &Setup = $setup;
        let torques = setup.disturbances.torque_kind();
        match (&setup.dormand_prince, &setup.plant.actuator) {
            (Some(dp), _) => {
                let $st = DpPlant::new(*dp, torques);
                $body
            }
            (None, Actuator::Ideal) => {
                let $st = Rk4Plant::<true>::new(setup.plant_step, setup.substeps, torques);
                $body
            }
            (None, Actuator::Motor(_)) => {
                let $st = Rk4Plant::<false>::new(setup.plant_step, setup.substeps, torques);
                $body
            }
        }
    }};
}
use with_stepper;

/// The run loop; `LOG = false` skips building the rows (and never calls `sink`); `St` integrates
/// the plant over each control period (RK4, or Dormand–Prince). Each instantiation is one
/// self-contained function (not inlined into its caller): its speed does not depend on the
/// caller, and the RK4 loop carries no trace of the adaptive path (which cost it 20 % when it
/// was a run-time branch inside the loop) — keep the stepper a type parameter, not a value
/// matched on inside the loop.
#[inline(never)]
fn simulate_impl<C, S, E, const LOG: bool, St>(
    setup: &Setup,
    controller: &mut C,
    observer: LyapunovObserver,
    mut sink: S,
    mut stepper: St,
) -> Result<RunSummary, E>
where
    C: Controller + ?Sized,
    S: FnMut(&LogRow) -> Result<(), E>,
    St: PlantStepper,
{
    let dt = setup.control_period();
    let mut plant = setup.plant;
    let mut m_bar = plant.robot.m_bar();
    let mut dist = setup.disturbances.clone();
    stepper.start(&dist);
    // Which per-tick disturbance steps can do anything: without events `apply_events` and
    // without sensor noise or delay `measure` are the identity, so they are skipped.
    let (has_events, has_measurement) = (dist.has_events(), dist.has_measurement());
    let mut x = setup.initial;
    // Tracks the set-points of a controller that commands body velocities (built for every run:
    // a few words, no allocation).
    let mut velocity_loop = WheelPd::new(setup.velocity_loop, setup.model);
    let mut status = RunStatus::Completed;
    let mut k = 0u64;
    loop {
        let t = k as f64 * dt;
        // An event fires at the first tick at or after its time; validation keeps every event
        // before `duration`, so whatever is still pending at the last tick fires there (`t_N`
        // may fall a rounding error short of `duration`).
        let event_slack = if k == setup.ticks { f64::INFINITY } else { 0.5 * dt };
        if has_events && dist.apply_events(t, event_slack, &mut x, &mut plant.robot) {
            m_bar = plant.robot.m_bar();
        }
        if !state_ok(&x, setup) {
            if let Some(cause) = check_state(&x, setup) {
                status = RunStatus::Diverged { t, cause, state: x.into() };
                break;
            }
        }
        let true_pose = plant::pose(&x);
        let true_nu = plant::nu(&x);
        let (pose, nu) = if has_measurement { dist.measure(t, true_pose, true_nu) } else { (true_pose, true_nu) };
        let reference = setup.reference.eval(t);
        let command = controller.step(&ControlInput { t, dt, pose, nu, reference });
        if let Some(cause) = controller.fault() {
            status = RunStatus::Diverged { t, cause: DivergeCause::ControllerFault(cause), state: x.into() };
            break;
        }
        let Some((input, torque_cmd, saturated)) = actuator_input(setup, &plant, command, nu, &mut velocity_loop, dt) else {
            status = RunStatus::Diverged { t, cause: command_fault(command), state: x.into() };
            break;
        };
        if LOG && k.is_multiple_of(setup.log_every) {
            let act = plant.actuate(&x, input);
            let error = TrackingError::between(&true_pose, &reference.pose);
            let v1 = observer.v1(&error);
            let v_c = controller.velocity_command().unwrap_or(Vector2::new(f64::NAN, f64::NAN));
            let e_c = v_c - true_nu;
            let row = LogRow {
                t,
                pose: [true_pose.x, true_pose.y, true_pose.theta],
                nu: [true_nu[0], true_nu[1]],
                ref_pose: [reference.pose.x, reference.pose.y, reference.pose.theta],
                ref_nu: [reference.v, reference.omega],
                error: [error.x, error.y, error.theta],
                v_c: v_c.into(),
                e_c: e_c.into(),
                torque: act.torque.into(),
                torque_cmd: torque_cmd.into(),
                voltage: act.voltage.into(),
                current: act.current.into(),
                saturated,
                v1,
                v2: observer.v2(v1, m_bar, e_c),
                signals: SignalValues::read(&*controller),
            };
            sink(&row)?;
        }
        if k == setup.ticks {
            break;
        }
        // Integrate the plant over [t, t + T_c) with the command held (one stepper call).
        let period = Period { plant: &plant, m_bar, input, dist: &dist, t, dt };
        if let Err(e) = stepper.advance(&period, &mut x) {
            status = RunStatus::Diverged { t, cause: DivergeCause::Integration { integrator: St::NAME, failure: e }, state: x.into() };
            k += 1;
            break;
        }
        k += 1;
    }
    Ok(RunSummary { status, ticks: k, final_state: x })
}

/// The actuate phase: turns the controller's command into the plant input, `(input, commanded
/// torque, saturated)`. A velocity command goes through the wheel-speed loops first and is then
/// a torque command. `None` for a command the plant cannot take ([`command_fault`] says why): a
/// number that is not finite, or motor voltages for a robot without motors (torques and
/// velocities run on both kinds of actuator). Inlined into the run loop (as a call it cost a few
/// per cent of a computed-torque step); the check costs two products and one compare.
#[inline(always)]
fn actuator_input(
    setup: &Setup,
    plant: &Plant,
    command: Command,
    nu_meas: Vector2<f64>,
    velocity_loop: &mut WheelPd,
    dt: f64,
) -> Option<(Vector2<f64>, Vector2<f64>, bool)> {
    let value = command.value();
    // `x·0 = 0` exactly for finite `x`, NaN otherwise (as in `state_ok`).
    if value[0] * 0.0 + value[1] * 0.0 != 0.0 {
        return None;
    }
    let tau = match command {
        Command::Torque(tau) => tau,
        Command::Velocity(v_c) => velocity_loop.torque(v_c, nu_meas, dt),
        Command::Voltage(u) => {
            return match &plant.actuator {
                Actuator::Motor(true_motor) => {
                    let lim = true_motor.voltage_limit;
                    Some((u, Vector2::new(f64::NAN, f64::NAN), u.iter().any(|v| v.abs() >= lim)))
                }
                // Voltages need motors: applying them as torques (1 V as 1 N·m) would run a
                // made-up plant.
                Actuator::Ideal => None,
            };
        }
    };
    Some(match &plant.actuator {
        Actuator::Ideal => {
            let mut tau = tau;
            let mut sat = false;
            if let Some(l) = setup.torque_limit {
                for v in tau.iter_mut() {
                    if v.abs() >= l {
                        *v = v.clamp(-l, l);
                        sat = true;
                    }
                }
            }
            (tau, tau, sat)
        }
        Actuator::Motor(true_motor) => {
            let m = setup.model_motors.unwrap_or(*true_motor);
            // The controller's side of the loop: the measured ν through the *model's* geometry
            // (as the PD wheel loops do), never the true robot's.
            let phi = kinematics::wheel_speeds(&setup.model, nu_meas);
            let mut tau = tau;
            if let Some(l) = setup.torque_limit {
                tau = tau.map(|v| v.clamp(-l, l));
            }
            let u = Vector2::new(m.voltage_for_torque(tau[0], phi[0]), m.voltage_for_torque(tau[1], phi[1]));
            let lim = true_motor.voltage_limit;
            (u, tau, u.iter().any(|v| v.abs() >= lim))
        }
    })
}

/// Why [`actuator_input`] refused a command: a number that is not finite, or motor voltages
/// for a robot without motors.
#[cold]
#[inline(never)]
fn command_fault(command: Command) -> DivergeCause {
    let v = command.value();
    if v[0].is_finite() && v[1].is_finite() {
        DivergeCause::VoltageWithoutMotors(v.into())
    } else {
        DivergeCause::CommandNotFinite(command)
    }
}

/// The observe phase: the Lyapunov functions of the *true* tracking error that the logs carry,
/// with the `K_y` of the controller's own kinematic law (MODEL §7; Fierro & Lewis 1995):
/// `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y` and `V₂ = V₁ + ½ e_cᵀ M̄ e_c` with the true M̄.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LyapunovObserver {
    ky: f64,
}

impl LyapunovObserver {
    /// An observer with the controller's `K_y`, 1/m² (`None`: V₁ and V₂ are NaN).
    pub fn new(ky: Option<f64>) -> Self {
        Self { ky: ky.unwrap_or(f64::NAN) }
    }

    /// No Lyapunov function (V₁ and V₂ are NaN).
    pub fn none() -> Self {
        Self::new(None)
    }

    /// `V₁` of the true error, m².
    #[inline]
    pub fn v1(&self, e: &TrackingError) -> f64 {
        wmr_core::control::kinematic::lyapunov_v1(e, self.ky)
    }

    /// `V₂ = V₁ + ½ e_cᵀ M̄ e_c` (mixed units, as in Fierro & Lewis).
    #[inline]
    pub fn v2(&self, v1: f64, m_bar: Vector2<f64>, e_c: Vector2<f64>) -> f64 {
        v1 + 0.5 * (m_bar[0] * e_c[0] * e_c[0] + m_bar[1] * e_c[1] * e_c[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn final_state(text: &str) -> (RunSummary, u64) {
        let s = crate::scenario::parse(text, "t", std::path::PathBuf::from(".")).unwrap();
        let setup = crate::build::setup(&s).unwrap();
        let spec = s.controllers()[1].clone();
        let mut c = crate::build::controller(&s, &spec).unwrap();
        let mut rows = 0;
        let logged = simulate(&setup, &mut c.clone(), LyapunovObserver::new(Some(16.0)), |_| {
            rows += 1;
            Ok::<(), ()>(())
        })
        .unwrap();
        let unlogged = simulate_unlogged(&setup, &mut c);
        assert_eq!(logged, unlogged, "simulate_unlogged differs from simulate");
        (logged, rows)
    }

    /// Time-only disturbance torques evaluated once per stage time (`StageTorques`) give the
    /// trajectory of fresh evaluations at every stage to the bit (a zero friction entry,
    /// appended so the seeds keep their entry index, forces the fresh-evaluation path), and
    /// the unlogged run equals the logged one. With band-limited noise (rotating phasors on the
    /// half-step grid instead of `sin` at each stage time) the two agree to rounding: the same
    /// multisine.
    #[test]
    fn stage_torques_and_unlogged_runs_are_exact() {
        let base = "name='c'\n[simulation]\nduration=1.0\nplant_step=0.0005\ncontrol_period=0.001\n\
                    [[disturbance]]\nkind='torque_pulse'\namplitude=[0.4,-0.2]\nperiod=0.25\nwidth=0.1\nstart=0.1\n\
                    [[disturbance]]\nkind='torque_sine'\namplitude=[0.2,0.1]\nfrequency=1.5\n\
                    [[disturbance]]\nkind='torque_step'\namplitude=[0.1,0.3]\nstart=0.4005\nend=0.7\n\
                    [[disturbance]]\nkind='payload'\ntime=0.3\nmass=4.0\n";
        let friction = "[[disturbance]]\nkind='friction'\nviscous=0.0\ncoulomb=0.0\n";
        let (staged, rows) = final_state(base);
        assert_eq!(rows, 1001);
        let fresh = final_state(&format!("{base}{friction}")).0;
        assert_eq!(staged.status, RunStatus::Completed);
        for i in 0..plant::STATE_DIM {
            assert_eq!(staged.final_state[i].to_bits(), fresh.final_state[i].to_bits(), "state {i}");
        }
        let noisy = format!("{base}[[disturbance]]\nkind='torque_noise'\nstd=[0.3,0.2]\nbandwidth=8.0\n");
        let (grid, direct) = (final_state(&noisy).0, final_state(&format!("{noisy}{friction}")).0);
        assert!(grid.final_state.iter().all(|x| x.is_finite()));
        for i in 0..plant::STATE_DIM {
            let (a, b) = (grid.final_state[i], direct.final_state[i]);
            assert!((a - b).abs() <= 1e-11 * (1.0 + b.abs()), "state {i}: {a} vs {b}");
        }
        assert!((grid.final_state - staged.final_state).norm() > 1e-6, "the noise acts");
    }

    /// The five-state RK4 path for ideal actuators (`Rk4Plant<true>`) gives the seven-state
    /// path's runs to the bit — every logged row, the status and the final state (currents
    /// included) — with no disturbance torques, time-only ones (cached), state-dependent ones
    /// (friction), payload events, robot friction and a centre-of-mass offset, for every
    /// controller kind; and so does `simulate_unlogged`.
    #[test]
    fn rigid_rk4_path_is_bitwise_the_seven_state_path() {
        let cases = [
            "",
            "[[disturbance]]\nkind='torque_noise'\nstd=[0.3,0.2]\nbandwidth=8.0\n\
             [[disturbance]]\nkind='torque_pulse'\namplitude=[0.5,-0.2]\nperiod=0.3\nwidth=0.1\n\
             [[disturbance]]\nkind='payload'\ntime=0.3\nmass=4.0\noffset=0.1\n",
            "[robot]\ncom_offset=-0.04\n[robot.friction]\nviscous=0.02\ncoulomb=0.05\n\
             [[disturbance]]\nkind='friction'\nviscous=0.01\ncoulomb=0.03\n\
             [[disturbance]]\nkind='torque_sine'\namplitude=[0.2,0.1]\nfrequency=1.5\n\
             [[disturbance]]\nkind='velocity_jump'\ntime=0.5\ndelta=[0.2,-0.3]\n",
        ];
        for (i, extra) in cases.iter().enumerate() {
            let text = format!("name='r'\n[simulation]\nduration=1.0\nplant_step=0.0005\ncontrol_period=0.001\n{extra}");
            let s = crate::scenario::parse(&text, "t", std::path::PathBuf::from(".")).unwrap();
            let setup = crate::build::setup(&s).unwrap();
            assert_eq!(setup.plant.actuator, Actuator::Ideal);
            let torques = setup.disturbances.torque_kind();
            for spec in s.controllers() {
                let c = crate::build::controller(&s, &spec).unwrap();
                let ky = crate::build::observer(&s, &spec);
                let run = |rigid: bool| {
                    let mut rows = Vec::new();
                    let sink = |r: &LogRow| {
                        rows.push(*r);
                        Ok::<(), ()>(())
                    };
                    let (h, n) = (setup.plant_step, setup.substeps);
                    let sum = if rigid {
                        simulate_impl::<_, _, _, true, _>(&setup, &mut c.clone(), ky, sink, Rk4Plant::<true>::new(h, n, torques))
                    } else {
                        simulate_impl::<_, _, _, true, _>(&setup, &mut c.clone(), ky, sink, Rk4Plant::<false>::new(h, n, torques))
                    };
                    (sum.unwrap(), rows)
                };
                let (a, rows_a) = run(true);
                let (b, rows_b) = run(false);
                assert_eq!(a.status, RunStatus::Completed, "case {i} {}", spec.name());
                assert_eq!(rows_a.len(), 1001);
                for j in 0..plant::STATE_DIM {
                    assert_eq!(a.final_state[j].to_bits(), b.final_state[j].to_bits(), "case {i}, state {j}");
                }
                for (ra, rb) in rows_a.iter().zip(&rows_b) {
                    assert_eq!(format!("{ra:?}"), format!("{rb:?}"), "case {i} {} at t = {}", spec.name(), ra.t);
                }
                assert_eq!(simulate_unlogged(&setup, &mut c.clone()), a);
            }
        }
    }
}
