//! The `track` node's logic, without DDS: a scenario's controller stepped on measurements that
//! arrive as messages, with the reference's time origin, command levels and limits.
//!
//! The node ([`crate::node`]) feeds [`Tracker::step`] one measurement per odometry message and
//! publishes what it returns; everything that decides a command is here, so the in-process
//! computation that the interop tests compare the node's commands against is this same code.
//!
//! **Time.** The reference's time origin is the stamp of the first odometry message the tracker
//! steps on (after the start message, with `--start-topic`): `t = stamp − stamp₀`. The controller
//! is stepped at most at its rate: a message whose stamp is less than ¾ of a control period
//! after the last step's is skipped (so odometry faster than the rate is decimated, and jitter
//! does not drop ticks). Each step advances the controller's state by the measured interval
//! between the stamps — the control period `T_c` itself when they agree to 1 µs, as they do
//! when odometry comes at the rate — so a controller with integrators or tuning laws integrates
//! over the time that actually passed.

use nalgebra::Vector2;
use wmr_core::control::pd::WheelPd;
use wmr_core::control::{Command, ControlInput, Controller};
use wmr_core::kinematics::Pose;
use wmr_core::reference::Reference;
use wmr_sim::build::AnyController;
use wmr_sim::reference::AnyReference;

/// What the node publishes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Body velocities on `/cmd_vel` (`geometry_msgs/Twist` or `TwistStamped`), for a robot
    /// whose wheel-speed loops run below (ros2_control's `diff_drive_controller`): the command of
    /// a kinematic-level law (RAMSETE, MPC), or the velocity command `v_c` of a backstepping
    /// design's kinematic law (Kanayama's, for `kinematic_pd`, `computed_torque`, `nn`).
    Velocity,
    /// Wheel torques on `/effort_controller/commands` (`std_msgs/Float64MultiArray`, ros2_control's
    /// `JointGroupEffortController`): the command of a torque-level law; a kinematic-level law's
    /// velocities go through the scenario's wheel-speed PD loops (`simulation.velocity_loop`), as
    /// they do in the simulator.
    Effort,
}

impl Level {
    /// `"velocity"` or `"effort"`.
    pub fn label(self) -> &'static str {
        match self {
            Level::Velocity => "velocity",
            Level::Effort => "effort",
        }
    }
}

/// Bounds on what the node publishes (each component clamped to `±` its bound).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// |v| bound, m/s.
    pub linear: f64,
    /// |ω| bound, rad/s.
    pub angular: f64,
    /// |τ| bound per wheel, N·m.
    pub effort: f64,
}

impl Default for Limits {
    /// 1 m/s, 2 rad/s, 10 N·m: above what the built-in scenarios command (their references move
    /// at 0.5 m/s), below what would hurt a lab robot of the study's size (18 kg).
    fn default() -> Self {
        Self { linear: 1.0, angular: 2.0, effort: 10.0 }
    }
}

/// One measurement: the stamp (ns, on the robot's clock), the pose and the body velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Stamp of the odometry message, ns.
    pub stamp_ns: i64,
    /// Pose of point A in `odom`.
    pub pose: Pose,
    /// `(v m/s, ω rad/s)`.
    pub nu: Vector2<f64>,
}

/// A command to publish: `(v, ω)` for [`Level::Velocity`], `(τ_R, τ_L)` for [`Level::Effort`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    /// Which topic.
    pub level: Level,
    /// The two numbers, after the limits.
    pub value: Vector2<f64>,
    /// Whether a limit bound.
    pub limited: bool,
    /// Reference time of the step, s.
    pub t: f64,
}

/// Why the tracker cannot command.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// The controller reported a fault (a failed solve), or its command was not finite.
    #[error("controller fault at t = {t} s: {cause}")]
    Fault {
        /// Reference time, s.
        t: f64,
        /// In words.
        cause: String,
    },
    /// The controller's kind cannot be published at the requested level.
    #[error("{0}")]
    Level(String),
}

/// A scenario's controller, stepped on measurements.
#[derive(Clone, Debug)]
pub struct Tracker {
    controller: AnyController,
    reference: AnyReference,
    level: Level,
    period: f64,
    limits: Limits,
    velocity_loop: WheelPd,
    start_ns: Option<i64>,
    last_ns: Option<i64>,
}

impl Tracker {
    /// A tracker for `controller` (built from a scenario entry) on `reference`, stepped at most
    /// every `period` seconds (the scenario's `control_period` by default), publishing at
    /// `level` (`None`: the controller's own — [`Tracker::natural_level`]). `velocity_loop`
    /// turns velocity commands into torques at [`Level::Effort`].
    pub fn new(
        controller: AnyController,
        reference: AnyReference,
        level: Option<Level>,
        period: f64,
        limits: Limits,
        velocity_loop: WheelPd,
    ) -> Result<Self, TrackError> {
        let (command, velocity_command) = Self::probe(&controller, &reference, period);
        let natural = Self::level_of(command)?;
        let level = level.unwrap_or(natural);
        if level == Level::Velocity && natural == Level::Effort && velocity_command.is_none() {
            return Err(TrackError::Level(
                "this controller commands torques and has no kinematic level (no velocity command v_c): publish efforts (--level effort)"
                    .into(),
            ));
        }
        Ok(Self { controller, reference, level, period, limits, velocity_loop, start_ns: None, last_ns: None })
    }

    /// One step of a copy of the controller at the reference's start, on the reference: the
    /// command's kind and the velocity command, if any.
    fn probe(controller: &AnyController, reference: &AnyReference, period: f64) -> (Command, Option<Vector2<f64>>) {
        let mut c = controller.clone();
        let r = reference.eval(0.0);
        let cmd = c.step(&ControlInput { t: 0.0, dt: period, pose: r.pose, nu: Vector2::new(r.v, r.omega), reference: r });
        (cmd, c.velocity_command())
    }

    /// The level of the controller's own command: velocity for kinematic-level laws (RAMSETE,
    /// MPC), effort for torque-level ones. Voltage commands (open-loop playback of voltages)
    /// are refused: ROS's effort interface takes torques.
    pub fn natural_level(controller: &AnyController, reference: &AnyReference, period: f64) -> Result<Level, TrackError> {
        Self::level_of(Self::probe(controller, reference, period).0)
    }

    fn level_of(command: Command) -> Result<Level, TrackError> {
        match command {
            Command::Velocity(_) => Ok(Level::Velocity),
            Command::Torque(_) => Ok(Level::Effort),
            Command::Voltage(_) => {
                Err(TrackError::Level("the controller commands motor voltages: wmr-ros2 publishes torques or velocities only".into()))
            }
        }
    }

    /// The level it publishes at.
    pub fn level(&self) -> Level {
        self.level
    }

    /// The control period, s.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The stamp of the reference's time origin, once the first step ran.
    pub fn start_ns(&self) -> Option<i64> {
        self.start_ns
    }

    /// Starts over (a simulator reset): the controller back in its initial state, and the
    /// reference's time origin taken again from the next step's stamp.
    pub fn restart(&mut self) {
        self.controller.reset();
        self.velocity_loop.reset();
        self.start_ns = None;
        self.last_ns = None;
    }

    /// The limits it clamps to.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// The zero command of the tracker's level.
    pub fn zero(&self) -> Output {
        Output { level: self.level, value: Vector2::zeros(), limited: false, t: self.last_t() }
    }

    fn last_t(&self) -> f64 {
        match (self.start_ns, self.last_ns) {
            (Some(s), Some(l)) => (l - s) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// Steps the controller on a measurement; `Ok(None)` when the message comes sooner than
    /// ¾ of a period after the last step (decimated) or is older than it.
    pub fn step(&mut self, m: &Measurement) -> Result<Option<Output>, TrackError> {
        let start = *self.start_ns.get_or_insert(m.stamp_ns);
        let period_ns = (self.period * 1e9).round() as i64;
        let dt = match self.last_ns {
            Some(last) => {
                let interval = m.stamp_ns - last;
                if 4 * interval < 3 * period_ns {
                    return Ok(None);
                }
                if (interval - period_ns).abs() <= 1_000 {
                    self.period
                } else {
                    interval as f64 * 1e-9
                }
            }
            None => self.period,
        };
        self.last_ns = Some(m.stamp_ns);
        let t = (m.stamp_ns - start) as f64 * 1e-9;
        let reference = self.reference.eval(t);
        let cmd = self.controller.step(&ControlInput { t, dt, pose: m.pose, nu: m.nu, reference });
        if let Some(cause) = self.controller.fault() {
            return Err(TrackError::Fault { t, cause: cause.into() });
        }
        let value = match (self.level, cmd) {
            (Level::Effort, Command::Torque(tau)) => tau,
            (Level::Effort, Command::Velocity(v_c)) => self.velocity_loop.torque(v_c, m.nu, dt),
            (Level::Velocity, Command::Velocity(v_c)) => v_c,
            (Level::Velocity, Command::Torque(_)) => self.controller.velocity_command().unwrap_or(Vector2::new(f64::NAN, f64::NAN)),
            (_, Command::Voltage(_)) => return Err(TrackError::Level("the controller commanded motor voltages".into())),
        };
        if !value.iter().all(|x| x.is_finite()) {
            return Err(TrackError::Fault { t, cause: format!("command {:?} is not finite", value.as_slice()) });
        }
        let bound = match self.level {
            Level::Velocity => Vector2::new(self.limits.linear, self.limits.angular),
            Level::Effort => Vector2::new(self.limits.effort, self.limits.effort),
        };
        let clamped = value.zip_map(&bound, |x, b| x.clamp(-b, b));
        Ok(Some(Output { level: self.level, value: clamped, limited: clamped != value, t }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_sim::scenario::LoadedScenario;

    const TEXT: &str = r#"
name = "t"
[simulation]
control_period = 0.01
[initial]
pose = [0.0, -0.3, 0.2]
[reference]
kind = "line"
speed = 0.5
[[controller]]
kind = "ramsete"
[[controller]]
kind = "computed_torque"
"#;

    fn scenario() -> LoadedScenario {
        wmr_sim::scenario::parse(TEXT, "t.toml", ".".into()).unwrap()
    }

    fn tracker(name: &str, level: Option<Level>, limits: Limits) -> (Tracker, AnyController) {
        let s = scenario();
        let spec = crate::select_controller(&s, Some(name)).unwrap();
        let c = wmr_sim::build::controller(&s, &spec).unwrap();
        let pd = WheelPd::new(s.scenario.simulation.velocity_loop, s.model);
        (Tracker::new(c.clone(), wmr_sim::build::reference(&s).unwrap(), level, 0.01, limits, pd).unwrap(), c)
    }

    fn at(stamp_ns: i64, k: f64) -> Measurement {
        Measurement { stamp_ns, pose: Pose::new(0.4 * k, -0.3 + 0.01 * k, 0.2 - 0.02 * k), nu: Vector2::new(0.3 + 0.01 * k, 0.05) }
    }

    const BIG: Limits = Limits { linear: 1e9, angular: 1e9, effort: 1e9 };

    /// Stamps from an arbitrary origin at the control period: the commands of the controller
    /// stepped in process at t = k T_c (the time origin is the first stamp; dt is T_c).
    #[test]
    fn steps_like_the_in_process_controller() {
        for name in ["ramsete", "computed_torque"] {
            let (mut tr, mut c) = tracker(name, None, BIG);
            let r = wmr_sim::build::reference(&scenario()).unwrap();
            let origin = 1_700_000_000_123_456_789;
            for k in 0..50 {
                let m = at(origin + k * 10_000_000, k as f64);
                let out = tr.step(&m).unwrap().unwrap();
                let t = k as f64 * 0.01;
                let want = c.step(&ControlInput { t, dt: 0.01, pose: m.pose, nu: m.nu, reference: r.eval(t) }).value();
                assert!((out.t - t).abs() < 1e-12, "{name}: t {} vs {t}", out.t);
                assert!((out.value - want).norm() <= 1e-12 * want.norm().max(1.0), "{name} tick {k}: {:?} vs {want:?}", out.value);
            }
            assert_eq!(tr.start_ns(), Some(origin));
        }
    }

    /// Odometry faster than the rate is decimated: sooner than ¾ of a period after the last
    /// step, no step; a late message steps with the measured interval.
    #[test]
    fn decimates_and_integrates_over_the_measured_interval() {
        let (mut tr, _) = tracker("computed_torque", None, BIG);
        assert!(tr.step(&at(0, 0.0)).unwrap().is_some());
        assert!(tr.step(&at(7_400_000, 0.0)).unwrap().is_none());
        assert!(tr.step(&at(7_500_000, 0.0)).unwrap().is_some());
        // An older message than the last step: nothing.
        assert!(tr.step(&at(1_000_000, 0.0)).unwrap().is_none());
        let out = tr.step(&at(30_000_000, 0.0)).unwrap().unwrap();
        assert!((out.t - 0.03).abs() < 1e-15);
    }

    #[test]
    fn levels_and_limits() {
        let (ramsete, _) = tracker("ramsete", None, BIG);
        let (ct, _) = tracker("computed_torque", None, BIG);
        assert_eq!((ramsete.level(), ct.level()), (Level::Velocity, Level::Effort));
        // A backstepping law at the velocity level publishes its kinematic velocity command.
        let (mut ctv, mut c) = tracker("computed_torque", Some(Level::Velocity), BIG);
        let m = at(0, 1.0);
        let out = ctv.step(&m).unwrap().unwrap();
        let r = wmr_sim::build::reference(&scenario()).unwrap();
        c.step(&ControlInput { t: 0.0, dt: 0.01, pose: m.pose, nu: m.nu, reference: r.eval(0.0) });
        assert_eq!(Some(out.value), c.velocity_command());
        // A kinematic law at the effort level: the wheel-speed loops' torques, nonzero.
        let (mut re, _) = tracker("ramsete", Some(Level::Effort), BIG);
        let out = re.step(&m).unwrap().unwrap();
        assert_eq!(out.level, Level::Effort);
        assert!(out.value.norm() > 0.0);
        // Limits clamp each component and say so.
        let (mut lim, _) = tracker("ramsete", None, Limits { linear: 0.1, angular: 0.05, effort: 1.0 });
        let out = lim.step(&at(0, 0.0)).unwrap().unwrap();
        assert!(out.limited && out.value[0].abs() <= 0.1 && out.value[1].abs() <= 0.05, "{out:?}");
        assert_eq!(lim.zero().value, Vector2::zeros());
    }

    #[test]
    fn voltage_commands_are_refused() {
        let dir = std::env::temp_dir().join(format!("wmr-ros2-track-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("u.csv"), "t,left,right\n0,1,1\n1,1,1\n").unwrap();
        let text =
            "name = 'v'\n[motors]\n[reference]\nkind = 'line'\n[[controller]]\nkind = 'open_loop'\npath = 'u.csv'\ninput = 'voltage'\n";
        let s = wmr_sim::scenario::parse(text, "v.toml", dir.clone()).unwrap();
        let c = wmr_sim::build::controller(&s, &s.controllers()[0]).unwrap();
        let pd = WheelPd::new(s.scenario.simulation.velocity_loop, s.model);
        let e = Tracker::new(c, wmr_sim::build::reference(&s).unwrap(), None, 0.01, BIG, pd).unwrap_err();
        assert!(e.to_string().contains("voltages"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
