//! The setup of a run: everything a run needs that does not depend on the controller
//! ([`Setup`]), and the one way to make it in code ([`SetupBuilder`], `Setup::builder()`).
//! A scenario file becomes a `Setup` through the same builder ([`crate::build::setup`]).

use crate::disturbance::Disturbances;
use crate::grid;
use crate::integrate::DormandPrince;
use crate::log::Columns;
use crate::reference::AnyReference;
use nalgebra::Vector2;
use wmr_core::actuator::{Actuator, DcMotor};
use wmr_core::control::pd::PdGains;
use wmr_core::control::Signal;
use wmr_core::params::{RobotParams, Violation};
use wmr_core::plant::{self, Plant, PlantState};
use wmr_core::reference::Line;

/// Everything a run needs that does not depend on the controller. Built once per scenario and
/// shared (read-only) by the runs of all its controllers.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The true plant at t = 0.
    pub plant: Plant,
    /// Nominal motors used to turn torque commands into voltages (when the plant has motors).
    pub model_motors: Option<DcMotor>,
    /// The controllers' nominal robot (`[model]`): its geometry turns the measured ν into the
    /// wheel speeds of the nominal inverse motor model (§5: controllers know only the model).
    pub model: RobotParams,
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
    /// The disturbances, ready to apply: each run starts from a fresh copy (events pending,
    /// noise streams at their start).
    pub disturbances: Disturbances,
    /// Adaptive integrator settings, when the scenario asks for Dormand–Prince instead of RK4.
    pub dormand_prince: Option<DormandPrince>,
    /// Gains of the wheel-speed loops that track a [`wmr_core::control::Command::Velocity`] (on the nominal
    /// geometry of `model`).
    pub velocity_loop: PdGains,
}

impl Setup {
    /// A builder with the scenario file's defaults ([`SetupBuilder`]).
    pub fn builder() -> SetupBuilder {
        SetupBuilder::default()
    }

    /// Control period T_c, s.
    pub fn control_period(&self) -> f64 {
        self.plant_step * self.substeps as f64
    }

    /// The CSV columns of a run of this setup whose controller publishes `signals`.
    pub fn columns<'a>(&self, signals: &'a [Signal]) -> Columns<'a> {
        Columns { motors: matches!(self.plant.actuator, Actuator::Motor(_)), signals }
    }
}

/// Builds a [`Setup`] in code, without a scenario file, in the spirit of rapier's
/// `IntegrationParameters`: every setting starts at the scenario file's default
/// (docs/scenarios.md: the default robot as plant and model, ideal actuators, the line at
/// 0.5 m/s along +x, RK4 with h = T_c = 1 ms, 20 s, no disturbance), each method sets one, and
/// [`build`](Self::build) checks them all.
///
/// ```
/// use wmr_sim::run::{simulate_unlogged, RunStatus, Setup};
/// use wmr_core::control::computed_torque::ComputedTorque;
/// use wmr_core::reference::Circle;
///
/// let setup = Setup::builder()
///     .reference(Circle { centre: [0.0, 0.0], radius: 2.0, speed: 0.5, start_angle: -1.5708, clockwise: false })
///     .timing(0.001, 0.002, 5.0)
///     .build()
///     .unwrap();
/// let mut ct = ComputedTorque::new(Default::default(), Default::default(), setup.model);
/// assert_eq!(simulate_unlogged(&setup, &mut ct).status, RunStatus::Completed);
/// ```
#[derive(Clone, Debug)]
#[must_use]
pub struct SetupBuilder {
    robot: RobotParams,
    model: Option<RobotParams>,
    motors: Option<DcMotor>,
    model_motors: Option<DcMotor>,
    reference: AnyReference,
    plant_step: f64,
    control_period: f64,
    duration: f64,
    log_every: u64,
    torque_limit: Option<f64>,
    max_speed: f64,
    max_yaw_rate: f64,
    pose: [f64; 3],
    velocity: [f64; 2],
    disturbances: Disturbances,
    dormand_prince: Option<DormandPrince>,
    velocity_loop: PdGains,
}

impl Default for SetupBuilder {
    fn default() -> Self {
        Self {
            robot: RobotParams::default(),
            model: None,
            motors: None,
            model_motors: None,
            reference: AnyReference::Line(Line { start: [0.0, 0.0], heading: 0.0, speed: 0.5 }.into()),
            plant_step: 1e-3,
            control_period: 1e-3,
            duration: 20.0,
            log_every: 1,
            torque_limit: None,
            max_speed: 50.0,
            max_yaw_rate: 500.0,
            pose: [0.0; 3],
            velocity: [0.0; 2],
            disturbances: Disturbances::none(),
            dormand_prince: None,
            velocity_loop: PdGains::default(),
        }
    }
}

/// A setting [`SetupBuilder::build`] refused: which, its value, and what was expected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("setup: {key} = {value}: expected {expected}")]
pub struct SetupError {
    /// The setting, named as the scenario file's key (`simulation.control_period`, `robot.wheel_radius`).
    pub key: String,
    /// Its value, as text.
    pub value: String,
    /// What it must be, in words.
    pub expected: String,
}

impl SetupBuilder {
    /// The true robot (and, unless [`model`](Self::model) is set, the controllers' model too).
    pub fn robot(mut self, robot: RobotParams) -> Self {
        self.robot = robot;
        self
    }

    /// The controllers' nominal robot (`[model]`); default: the true robot.
    pub fn model(mut self, model: RobotParams) -> Self {
        self.model = Some(model);
        self
    }

    /// DC motors on the true robot (and, unless [`model_motors`](Self::model_motors) is set,
    /// the nominal ones); default: ideal torque actuators.
    pub fn motors(mut self, motors: DcMotor) -> Self {
        self.motors = Some(motors);
        self
    }

    /// The nominal motors that turn torque commands into voltages; default: the true ones.
    pub fn model_motors(mut self, motors: DcMotor) -> Self {
        self.model_motors = Some(motors);
        self
    }

    /// The reference: a `wmr_core::reference` curve or any [`AnyReference`].
    pub fn reference(mut self, reference: impl Into<AnyReference>) -> Self {
        self.reference = reference.into();
        self
    }

    /// Plant step `h`, control period `T_c` (a whole multiple of `h`) and duration (a whole
    /// number of control periods), s.
    pub fn timing(mut self, plant_step: f64, control_period: f64, duration: f64) -> Self {
        (self.plant_step, self.control_period, self.duration) = (plant_step, control_period, duration);
        self
    }

    /// Log every `k`-th tick (≥ 1).
    pub fn log_every(mut self, k: u64) -> Self {
        self.log_every = k;
        self
    }

    /// Symmetric limit on commanded torques, N·m.
    pub fn torque_limit(mut self, limit: f64) -> Self {
        self.torque_limit = Some(limit);
        self
    }

    /// Divergence bounds on |v| (m/s) and |ω| (rad/s).
    pub fn bounds(mut self, max_speed: f64, max_yaw_rate: f64) -> Self {
        (self.max_speed, self.max_yaw_rate) = (max_speed, max_yaw_rate);
        self
    }

    /// Initial pose `[x m, y m, θ rad]` and body velocities `[v m/s, ω rad/s]`.
    pub fn initial(mut self, pose: [f64; 3], velocity: [f64; 2]) -> Self {
        (self.pose, self.velocity) = (pose, velocity);
        self
    }

    /// The disturbances ([`Disturbances::none`] and its methods).
    pub fn disturbances(mut self, disturbances: Disturbances) -> Self {
        self.disturbances = disturbances;
        self
    }

    /// Integrate with adaptive Dormand–Prince instead of RK4.
    pub fn dormand_prince(mut self, settings: DormandPrince) -> Self {
        self.dormand_prince = Some(settings);
        self
    }

    /// Gains of the wheel-speed loops that track velocity commands.
    pub fn velocity_loop(mut self, gains: PdGains) -> Self {
        self.velocity_loop = gains;
        self
    }

    /// The setup, or the first setting that is out of range: the robot, model and motor
    /// parameters (their own validation), the time steps (`plant_step > 0`, `control_period`
    /// a whole multiple of it, `duration` a whole number of control periods, to 1e-9
    /// relative), `log_every ≥ 1`, positive bounds and torque limit.
    pub fn build(self) -> Result<Setup, SetupError> {
        let refuse = |key: &str, value: &dyn std::fmt::Display, expected: &str| {
            Err(SetupError { key: key.into(), value: value.to_string(), expected: expected.into() })
        };
        fn first(check: impl FnOnce(&mut dyn FnMut(Violation))) -> Option<Violation> {
            let mut first = None;
            check(&mut |v| {
                first.get_or_insert(v);
            });
            first
        }
        let model = self.model.unwrap_or(self.robot);
        for (section, params) in [("robot", &self.robot), ("model", &model)] {
            if let Some(v) = first(|r| params.validate(r)) {
                return refuse(&format!("{section}.{}", v.key), &v.value, v.expected);
            }
        }
        for (section, m) in [("motors", &self.motors), ("model.motors", &self.model_motors)] {
            if let Some(v) = m.as_ref().and_then(|m| first(|r| m.validate(r))) {
                return refuse(&format!("{section}.{}", v.key), &v.value, v.expected);
            }
        }
        let Some(substeps) = grid::substeps(self.plant_step, self.control_period).and_then(|n| u32::try_from(n).ok()) else {
            return refuse(
                "simulation.control_period",
                &self.control_period,
                &format!("a whole multiple of simulation.plant_step = {} (at most {} of them)", self.plant_step, u32::MAX),
            );
        };
        if grid::whole_ticks(self.duration, self.control_period).is_none() {
            return refuse("simulation.duration", &self.duration, "a whole number (>= 1) of control periods");
        }
        if self.log_every == 0 {
            return refuse("simulation.log_every", &self.log_every, "an integer >= 1");
        }
        for (key, x) in [("simulation.max_speed", self.max_speed), ("simulation.max_yaw_rate", self.max_yaw_rate)]
            .into_iter()
            .chain(self.torque_limit.map(|l| ("simulation.torque_limit", l)))
        {
            if x.is_nan() || x <= 0.0 {
                return refuse(key, &x, "a number > 0");
            }
        }
        Ok(self.build_unchecked(substeps))
    }

    /// The setup with `substeps` plant steps per control period, the settings taken as they
    /// are (the scenario's build, whose validation checked them).
    pub(crate) fn build_unchecked(self, substeps: u32) -> Setup {
        let p = self.pose;
        Setup {
            plant: Plant { robot: self.robot, actuator: self.motors.map_or(Actuator::Ideal, Actuator::Motor) },
            model_motors: self.model_motors.or(self.motors),
            model: self.model.unwrap_or(self.robot),
            reference: self.reference,
            plant_step: self.plant_step,
            substeps,
            ticks: grid::ticks(self.duration, self.control_period),
            log_every: self.log_every,
            torque_limit: self.torque_limit,
            max_speed: self.max_speed,
            max_yaw_rate: self.max_yaw_rate,
            initial: plant::state(wmr_core::Pose::new(p[0], p[1], p[2]), Vector2::from(self.velocity)),
            disturbances: self.disturbances,
            dormand_prince: self.dormand_prince,
            velocity_loop: self.velocity_loop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The builder's defaults are the scenario file's: a file that sets nothing but its name
    /// (and no controller-dependent section) gives the same setup, field for field.
    #[test]
    fn builder_defaults_are_the_file_defaults() {
        let s = crate::scenario::parse("name = 'defaults'\n", "t", std::path::PathBuf::from(".")).unwrap();
        let from_file = crate::build::setup(&s).unwrap();
        let in_code = Setup::builder().build().unwrap();
        assert_eq!(format!("{in_code:?}"), format!("{from_file:?}"));
    }

    /// Each refused setting is named by its scenario key, with its value and what was expected.
    #[test]
    fn build_names_the_refused_setting() {
        let e = Setup::builder().timing(0.001, 0.0025, 1.0).build().unwrap_err();
        assert_eq!(e.key, "simulation.control_period");
        assert_eq!(e.value, "0.0025");
        let e = Setup::builder().timing(0.001, 0.002, 1.001).build().unwrap_err();
        assert_eq!(e.key, "simulation.duration");
        let e = Setup::builder().robot(RobotParams { wheel_radius: -1.0, ..RobotParams::default() }).build().unwrap_err();
        assert_eq!(e.key, "robot.wheel_radius");
        let e = Setup::builder().bounds(f64::NAN, 1.0).build().unwrap_err();
        assert_eq!(e.key, "simulation.max_speed");
        let ok = Setup::builder().timing(0.0005, 0.002, 3.0).build().unwrap();
        assert_eq!((ok.substeps, ok.ticks, ok.control_period()), (4, 1500, 0.002));
    }
}
