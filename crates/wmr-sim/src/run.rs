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
//! 4. the controller advances its own state one tick (inside [`Controller::step`]);
//! 5. log row k (true state at `t_k`, the command of step 3), then integrate the plant n steps
//!    of classic RK4 with the held command and the disturbance torques evaluated at each RK4
//!    stage time (not after the last tick `k = N`).

use crate::disturbance::Disturbances;
use crate::error::{InputError, InputIssue};
use crate::integrate::rk4_step;
use crate::log::{Columns, LogRow};
use crate::reference::AnyReference;
use crate::scenario::{ControllerSpec, LoadedScenario, OpenLoopInput};
use nalgebra::Vector2;
use wmr_core::actuator::{Actuator, DcMotor};
use wmr_core::control::computed_torque::ComputedTorque;
use wmr_core::control::nn::{NnController, NnWeights};
use wmr_core::control::pd::KinematicPd;
use wmr_core::control::{CommandKind, ControlInput, ControlOutput, Controller, KinematicLaw, TrackingError};
use wmr_core::kinematics;
use wmr_core::plant::{self, Plant, PlantState};
use wmr_core::reference::Reference;

/// Everything a run needs that does not depend on the controller. Built once per scenario and
/// shared (read-only) by the runs of all its controllers.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The true plant at t = 0.
    pub plant: Plant,
    /// Nominal motors used to turn torque commands into voltages (when the plant has motors).
    pub model_motors: Option<DcMotor>,
    /// The reference.
    pub reference: AnyReference,
    /// Plant step h, s.
    pub plant_step: f64,
    /// Plant steps per control period.
    pub substeps: u32,
    /// Control ticks N (the run logs N + 1 rows, t_0 … t_N).
    pub ticks: u64,
    /// Log every k-th tick.
    pub log_every: u64,
    /// Optional limit on commanded torques, N·m.
    pub torque_limit: Option<f64>,
    /// Divergence bound on |v|, m/s.
    pub max_speed: f64,
    /// Divergence bound on |ω|, rad/s.
    pub max_yaw_rate: f64,
    /// Initial true state.
    pub initial: PlantState,
    /// Disturbance specifications (instantiated per run).
    pub disturbances: Vec<crate::disturbance::DisturbanceSpec>,
    /// Seed of the run's random elements.
    pub seed: u64,
}

impl Setup {
    /// Builds the setup of a validated scenario (reads its reference CSV, if any).
    pub fn new(s: &LoadedScenario) -> Result<Self, InputError> {
        let sc = &s.scenario;
        let sim = &sc.simulation;
        let substeps = sim.substeps().and_then(|n| u32::try_from(n).ok()).ok_or_else(|| {
            InputError::one(
                &s.origin,
                InputIssue::new(
                    "simulation.control_period",
                    sim.control_period,
                    format!("a whole multiple of simulation.plant_step (at most {} of them)", crate::scenario::MAX_SUBSTEPS),
                ),
            )
        })?;
        let actuator = match sc.motors {
            Some(m) => Actuator::Motor(m),
            None => Actuator::Ideal,
        };
        let p = sc.initial.pose;
        Ok(Self {
            plant: Plant { robot: sc.robot, actuator },
            model_motors: s.model_motors.or(sc.motors),
            reference: crate::reference::build(s)?,
            plant_step: sim.plant_step,
            substeps,
            ticks: sim.ticks(),
            log_every: sim.log_every,
            torque_limit: sim.torque_limit,
            max_speed: sim.max_speed,
            max_yaw_rate: sim.max_yaw_rate,
            initial: plant::state(wmr_core::Pose::new(p[0], p[1], p[2]), Vector2::from(sc.initial.velocity)),
            disturbances: sc.disturbances.clone(),
            seed: sim.seed,
        })
    }

    /// Control period T_c, s.
    pub fn control_period(&self) -> f64 {
        self.plant_step * self.substeps as f64
    }

    /// Which optional CSV columns runs of this setup have.
    pub fn columns(&self, nn: bool) -> Columns {
        Columns { motors: matches!(self.plant.actuator, Actuator::Motor(_)), nn }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// All ticks ran.
    Completed,
    /// The run was stopped: the true state became non-finite or left the physical bounds.
    Diverged {
        /// Tick time at which divergence was detected, s.
        t: f64,
        /// What was wrong, in words.
        cause: String,
        /// The true state `[x, y, θ, v, ω, i_R, i_L]` at that time.
        state: [f64; plant::STATE_DIM],
    },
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

fn check_state(s: &PlantState, setup: &Setup) -> Option<String> {
    const NAMES: [&str; plant::STATE_DIM] = ["x", "y", "theta", "v", "omega", "i_R", "i_L"];
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Some(format!("state {} is not finite ({})", NAMES[i], s[i]));
    }
    let (v, w) = (s[plant::ix::V], s[plant::ix::OMEGA]);
    if v.abs() > setup.max_speed {
        return Some(format!("|v| = {} m/s exceeds simulation.max_speed = {} m/s", v.abs(), setup.max_speed));
    }
    if w.abs() > setup.max_yaw_rate {
        return Some(format!("|omega| = {} rad/s exceeds simulation.max_yaw_rate = {} rad/s", w.abs(), setup.max_yaw_rate));
    }
    None
}

/// Runs one controller on a setup, handing each logged row to `sink` (which may stop the run
/// with an I/O error). `ky` is the controller's `K_y`, for the logged V₁ of the true error
/// (`None`: V₁ and V₂ are NaN).
pub fn simulate<C, S, E>(setup: &Setup, controller: &mut C, ky: Option<f64>, mut sink: S) -> Result<RunSummary, E>
where
    C: Controller + ?Sized,
    S: FnMut(&LogRow) -> Result<(), E>,
{
    let dt = setup.control_period();
    let h = setup.plant_step;
    let mut plant = setup.plant;
    let mut m_bar = plant.robot.m_bar();
    let mut dist = Disturbances::new(&setup.disturbances, setup.seed);
    let has_torques = dist.has_torques();
    let mut x = setup.initial;
    let ky = ky.unwrap_or(f64::NAN);
    let mut status = RunStatus::Completed;
    let mut k = 0u64;
    loop {
        let t = k as f64 * dt;
        if dist.apply_events(t, 0.5 * dt, &mut x, &mut plant.robot) {
            m_bar = plant.robot.m_bar();
        }
        if let Some(cause) = check_state(&x, setup) {
            status = RunStatus::Diverged { t, cause, state: x.into() };
            break;
        }
        let true_pose = plant::pose(&x);
        let true_nu = plant::nu(&x);
        let (pose, nu) = dist.measure(t, true_pose, true_nu);
        let reference = setup.reference.eval(t);
        let out: ControlOutput = controller.step(&ControlInput { t, dt, pose, nu, reference });
        let (input, torque_cmd, saturated) = actuator_input(setup, &plant, &out, nu);
        if k % setup.log_every == 0 {
            let act = plant.actuate(&x, input);
            let error = TrackingError::between(&true_pose, &reference.pose);
            let v1 = KinematicLaw { kx: 1.0, ky, ktheta: 1.0 }.lyapunov(&error);
            let e_c = out.kinematic.v_c - true_nu;
            let row = LogRow {
                t,
                pose: [true_pose.x, true_pose.y, true_pose.theta],
                nu: [true_nu[0], true_nu[1]],
                ref_pose: [reference.pose.x, reference.pose.y, reference.pose.theta],
                ref_nu: [reference.v, reference.omega],
                error: [error.x, error.y, error.theta],
                v_c: out.kinematic.v_c.into(),
                e_c: e_c.into(),
                torque: act.torque.into(),
                torque_cmd: torque_cmd.into(),
                voltage: act.voltage.into(),
                current: act.current.into(),
                saturated,
                v1,
                v2: v1 + 0.5 * (m_bar[0] * e_c[0] * e_c[0] + m_bar[1] * e_c[1] * e_c[1]),
                nn: out.nn,
            };
            sink(&row)?;
        }
        if k == setup.ticks {
            break;
        }
        let p = &plant;
        for j in 0..setup.substeps {
            let t0 = t + j as f64 * h;
            let mut f = |ts: f64, s: &PlantState| {
                let td = if has_torques { dist.torque(ts, t0, t0 + h, &p.robot, plant::nu(s)) } else { Vector2::zeros() };
                p.derivative(s, input, td)
            };
            x = rk4_step(&mut f, t0, &x, h);
        }
        k += 1;
    }
    Ok(RunSummary { status, ticks: k, final_state: x })
}

/// Turns the controller's command into the plant input: `(input, commanded torque, saturated)`.
#[inline]
fn actuator_input(setup: &Setup, plant: &Plant, out: &ControlOutput, nu_meas: Vector2<f64>) -> (Vector2<f64>, Vector2<f64>, bool) {
    let cmd = out.command;
    match (&plant.actuator, cmd.kind) {
        (Actuator::Ideal, _) => {
            let mut tau = cmd.value;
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
        (Actuator::Motor(true_motor), CommandKind::Torque) => {
            let m = setup.model_motors.unwrap_or(*true_motor);
            let phi = kinematics::wheel_speeds(&plant.robot, nu_meas);
            let mut tau = cmd.value;
            if let Some(l) = setup.torque_limit {
                tau = tau.map(|v| v.clamp(-l, l));
            }
            let u = Vector2::new(m.voltage_for_torque(tau[0], phi[0]), m.voltage_for_torque(tau[1], phi[1]));
            let lim = true_motor.voltage_limit;
            (u, tau, u.iter().any(|v| v.abs() >= lim))
        }
        (Actuator::Motor(true_motor), CommandKind::Voltage) => {
            let lim = true_motor.voltage_limit;
            (cmd.value, Vector2::new(f64::NAN, f64::NAN), cmd.value.iter().any(|v| v.abs() >= lim))
        }
    }
}

/// A controller built from a scenario entry (static dispatch over the four kinds).
#[derive(Clone, Debug)]
pub enum AnyController {
    /// (a) Kinematic + PD.
    KinematicPd(KinematicPd),
    /// (b) Computed torque.
    ComputedTorque(ComputedTorque),
    /// (c) NN inverse model.
    Nn(Box<NnController>),
    /// Open-loop playback.
    OpenLoop(crate::open_loop::OpenLoop),
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, input: &ControlInput) -> ControlOutput {
        match self {
            AnyController::KinematicPd(c) => c.step(input),
            AnyController::ComputedTorque(c) => c.step(input),
            AnyController::Nn(c) => c.step(input),
            AnyController::OpenLoop(c) => c.step(input),
        }
    }
    fn reset(&mut self) {
        match self {
            AnyController::KinematicPd(c) => c.reset(),
            AnyController::ComputedTorque(c) => c.reset(),
            AnyController::Nn(c) => c.reset(),
            AnyController::OpenLoop(c) => c.reset(),
        }
    }
}

/// Builds the controller of a scenario entry (reading its weight or command file, if any).
pub fn build_controller(s: &LoadedScenario, spec: &ControllerSpec) -> Result<AnyController, InputError> {
    Ok(match spec {
        ControllerSpec::KinematicPd { kinematic, gains, .. } => AnyController::KinematicPd(KinematicPd::new(*kinematic, *gains, s.model)),
        ControllerSpec::ComputedTorque { kinematic, gains, .. } => AnyController::ComputedTorque(s.computed_torque(*kinematic, gains)),
        ControllerSpec::Nn { kinematic, gains, network, .. } => {
            let w = match &network.weights {
                Some(p) => {
                    let path = s.resolve(p);
                    let w = crate::weights::load(&path).map_err(|e| InputError::Data(e.to_string()))?;
                    if w.hidden != network.hidden {
                        return Err(InputError::one(
                            path.display().to_string(),
                            InputIssue::new(
                                "hidden",
                                w.hidden,
                                format!("the width the scenario asks for (network.hidden = {})", network.hidden),
                            ),
                        ));
                    }
                    w
                }
                None => NnWeights::random(network.hidden, network.init_scale, network.seed.unwrap_or(s.scenario.simulation.seed)),
            };
            AnyController::Nn(Box::new(NnController::new(*kinematic, *gains, s.model, w)))
        }
        ControllerSpec::OpenLoop { path, input, .. } => {
            let kind = match input {
                OpenLoopInput::Torque => CommandKind::Torque,
                OpenLoopInput::Voltage => CommandKind::Voltage,
            };
            AnyController::OpenLoop(crate::open_loop::OpenLoop::from_csv_path(&s.resolve(path), kind)?)
        }
    })
}
