//! `wmr-ros2`: wmr's controllers and simulated robot as ROS 2 nodes (docs/ros2.md).
//!
//! `wmr-ros2 track SCENARIO --controller NAME [options] [--ros-args -r FROM:=TO -p NAME:=VALUE]`
//! `wmr-ros2 sim SCENARIO [options] [--ros-args …]`
//!
//! Every option is also a ROS parameter: `-p odom_topic:=/robot/odom` after `--ros-args` is
//! `--odom-topic /robot/odom` (flags take `true`/`false`: `-p lockstep:=true`); `-r
//! /odom:=/robot/odom` remaps a topic (the first matching rule wins, as in rcl); what follows
//! `--` is read as plain options again. Exit codes: 0 done (a clean stop on SIGINT or SIGTERM
//! too, once a run started), 1 the controller faulted or the simulated run diverged, 2 bad
//! input, a stop before the run started, or a DDS set-up failure.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use wmr_ros2::convert::WheelJoints;
use wmr_ros2::guard::Bounds;
use wmr_ros2::node::{self, NodeError, Remaps, RosNode, SimOptions, TrackOptions};
use wmr_ros2::num;
use wmr_ros2::track::{Level, Limits, Tracker};
use wmr_sim::scenario::{self, LoadedScenario};

#[derive(Parser, Debug)]
#[command(name = "wmr-ros2", version, about = "wmr's tracking controllers and simulated robot as ROS 2 nodes (docs/ros2.md)")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// A tracking-controller node: odometry in, velocity or effort commands out.
    #[command(allow_negative_numbers = true)]
    Track(TrackArgs),
    /// The scenario's true robot as a node: commands in, odometry, joint states, tf and clock out.
    #[command(allow_negative_numbers = true)]
    Sim(SimArgs),
}

/// Topics and frames both nodes share.
#[derive(clap::Args, Debug)]
struct Common {
    /// Scenario file or built-in name (`wmr run`'s argument): the reference, the controller and
    /// its nominal model (track); the true robot, its disturbances and the rates (sim).
    scenario: String,
    /// Odometry topic (nav_msgs/msg/Odometry).
    #[arg(long, default_value = "/odom")]
    odom_topic: String,
    /// Joint states topic (sensor_msgs/msg/JointState).
    #[arg(long, default_value = "/joint_states")]
    joint_states_topic: String,
    /// Velocity command topic.
    #[arg(long, default_value = "/cmd_vel")]
    cmd_vel_topic: String,
    /// Velocity commands as geometry_msgs/msg/Twist instead of TwistStamped (the default of
    /// Jazzy's diff_drive_controller).
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set, num_args = 0..=1, default_missing_value = "true")]
    unstamped: bool,
    /// Effort command topic (std_msgs/msg/Float64MultiArray, [left, right]).
    #[arg(long, default_value = "/effort_controller/commands")]
    effort_topic: String,
    /// The wheel joints, LEFT,RIGHT (the order of the effort command).
    #[arg(long, default_value = "left_wheel_joint,right_wheel_joint", value_parser = WheelJoints::parse)]
    joints: WheelJoints,
    /// The body frame (point A, the axle midpoint): odometry's child_frame_id.
    #[arg(long, default_value = "base_link")]
    base_frame: String,
    /// The odometry frame: odometry's header.frame_id.
    #[arg(long, default_value = "odom")]
    odom_frame: String,
    /// Clock topic.
    #[arg(long, default_value = "/clock")]
    clock_topic: String,
    /// Node name.
    #[arg(long)]
    node_name: Option<String>,
    /// QoS reliability of odometry, joint states and commands: `reliable` (ROS 2's default
    /// profile) or `best-effort` (the sensor-data profile's; matches publishers of either).
    #[arg(long, default_value = "reliable", value_parser = ["reliable", "best-effort", "best_effort"])]
    reliability: String,
    /// QoS history depth (keep-last) of odometry, joint states and commands, 1 to 10000.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=10_000))]
    depth: u16,
    /// Print warnings only.
    #[arg(long, short, default_value_t = false, action = clap::ArgAction::Set, num_args = 0..=1, default_missing_value = "true")]
    quiet: bool,
}

#[derive(clap::Args, Debug)]
struct TrackArgs {
    #[command(flatten)]
    common: Common,
    /// The scenario's controller entry (needed when it has several).
    #[arg(long)]
    controller: Option<String>,
    /// What to publish: `velocity` (/cmd_vel) or `effort` (/effort_controller/commands).
    /// Default: the controller's own level (velocity for RAMSETE and MPC, effort for the
    /// torque-level laws); `velocity` for a backstepping law publishes its kinematic part v_c.
    #[arg(long, value_parser = ["velocity", "effort"])]
    level: Option<String>,
    /// Highest control rate, Hz, 0.001 to 10000 (default: 1 / the scenario's control_period).
    #[arg(long)]
    rate: Option<f64>,
    /// No step on fresh data for this long: zero command, s, 0.0001 to 3600 (default: 3 control periods).
    #[arg(long)]
    timeout: Option<f64>,
    /// How far a stamp may lie ahead of this node's clock, or advance beyond it, s (default:
    /// max(0.1, 2 control periods)).
    #[arg(long)]
    stamp_tolerance: Option<f64>,
    /// The highest plausible speed of the robot, m/s: faster odometry twists or poses are
    /// refused (default: 5, or twice --max-linear when that is more).
    #[arg(long)]
    max_speed: Option<f64>,
    /// The highest plausible yaw rate, rad/s (default: 10, or twice --max-angular when that is more).
    #[arg(long)]
    max_yaw_rate: Option<f64>,
    /// The jump a position may make between two odometry messages beyond --max-speed × their interval, m.
    #[arg(long, default_value_t = Bounds::defaults(1.0).max_pose_jump)]
    max_pose_jump: f64,
    /// The turn a heading may make between two odometry messages beyond --max-yaw-rate × their interval, rad.
    #[arg(long, default_value_t = Bounds::defaults(1.0).max_heading_jump)]
    max_heading_jump: f64,
    /// Refused odometry (a clock step, a move) or /clock values (a reset) are taken after this
    /// many consecutive ones agree with each other, 2 to 10000.
    #[arg(long, default_value_t = Bounds::defaults(1.0).accept_after, value_parser = clap::value_parser!(u32).range(2..=10_000))]
    accept_after: u32,
    /// With --use-sim-time: the largest jump ahead of /clock taken at once, s.
    #[arg(long, default_value_t = 1.0)]
    max_clock_jump: f64,
    /// The health report (diagnostic_msgs/msg/DiagnosticArray, once per second).
    #[arg(long, default_value = "/diagnostics")]
    diagnostics_topic: String,
    /// Body velocity from the wheel speeds of /joint_states (default for the effort level) or
    /// from the odometry twist (default for the velocity level).
    #[arg(long, value_parser = ["joints", "odom"])]
    velocity_from: Option<String>,
    /// Follow /clock (simulation time) instead of the system clock.
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set, num_args = 0..=1, default_missing_value = "true")]
    use_sim_time: bool,
    /// Start tracking on a std_msgs/msg/Empty on this topic (default: on the first odometry).
    #[arg(long)]
    start_topic: Option<String>,
    /// |v| bound, m/s.
    #[arg(long, default_value_t = Limits::default().linear)]
    max_linear: f64,
    /// |ω| bound, rad/s.
    #[arg(long, default_value_t = Limits::default().angular)]
    max_angular: f64,
    /// |τ| bound per wheel, N·m (default: the scenario's simulation.torque_limit, else 10).
    #[arg(long)]
    max_effort: Option<f64>,
    /// Cache of offline-trained NN weights for `weights = "trained"` (wmr's).
    #[arg(long, default_value = ".wmr-cache")]
    cache: PathBuf,
}

#[derive(clap::Args, Debug)]
struct SimArgs {
    #[command(flatten)]
    common: Common,
    /// The scenario's controller entry whose K_y the logged Lyapunov function uses.
    #[arg(long)]
    controller: Option<String>,
    /// Transform topic (tf2_msgs/msg/TFMessage).
    #[arg(long, default_value = "/tf")]
    tf_topic: String,
    /// Simulated seconds per wall second; 0: as fast as the commands come.
    #[arg(long, default_value_t = 1.0)]
    real_time_factor: f64,
    /// Wait for the command that answers each state before integrating the period.
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set, num_args = 0..=1, default_missing_value = "true")]
    lockstep: bool,
    /// Longest wait for a command in lockstep (or with --real-time-factor 0), wall s.
    #[arg(long, default_value_t = 1.0)]
    command_timeout: f64,
    /// Longest wait for the controller to appear (a subscriber of odometry and a publisher of
    /// commands), wall s.
    #[arg(long, default_value_t = 10.0)]
    wait_peers: f64,
    /// Apply each command this many control periods after the state it answers (zero torque
    /// until then; 1: drives that take a command at their next cycle), 0 to 10000.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=10_000))]
    delay_periods: u32,
    /// Write the run's CSV log (every tick) here.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write a JSON summary (status, metrics, command latency) here.
    #[arg(long)]
    summary: Option<PathBuf>,
}

/// `--ros-args -r FROM:=TO -p NAME:=VALUE [--]`: the remaps, and the parameters as long options.
fn split_ros_args(args: Vec<String>) -> Result<(Vec<String>, Remaps), String> {
    let Some(at) = args.iter().position(|a| a == "--ros-args") else {
        return Ok((args, Remaps::default()));
    };
    let mut out = args[..at].to_vec();
    let mut remaps = Remaps::default();
    let mut rest = args[at + 1..].iter();
    while let Some(a) = rest.next() {
        let pair = |v: Option<&String>, what: &str| -> Result<(String, String), String> {
            let v = v.ok_or_else(|| format!("--ros-args: {what} needs FROM:=TO"))?;
            v.split_once(":=")
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .ok_or_else(|| format!("--ros-args: `{v}`: expected NAME:=VALUE"))
        };
        match a.as_str() {
            "--" => {
                out.extend(rest.cloned());
                break;
            }
            "-r" | "--remap" => {
                let (from, to) = pair(rest.next(), a)?;
                remaps.0.push((from, to));
            }
            "-p" | "--param" => {
                let (name, value) = pair(rest.next(), a)?;
                out.push(format!("--{}={value}", name.replace('_', "-")));
            }
            other => return Err(format!("--ros-args: `{other}` is not supported (only -r FROM:=TO and -p NAME:=VALUE)")),
        }
    }
    Ok((out, remaps))
}

fn load(arg: &str, cache: Option<&std::path::Path>) -> Result<LoadedScenario, NodeError> {
    let mut s = scenario::load_any(arg).map_err(|e| NodeError::Input(e.to_string()))?;
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(cache) = cache {
        wmr_sim::study::resolve_trained(&mut s, cache, &|p| {
            eprintln!("waiting for another wmr process that is training {} ...", p.display())
        })
        .map_err(|e| NodeError::Input(e.to_string()))?;
    }
    Ok(s)
}

/// `--NAME V` in `[lo, hi]`, else an error naming the option, the value and the range.
fn within(name: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<f64, NodeError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(NodeError::Input(format!("--{name} {}: expected {what} from {} to {}", num(v), num(lo), num(hi))))
    }
}

/// `--NAME V` in `(0, hi]` (unit `unit`), else an error naming the option, the value and the range.
fn positive(name: &str, v: f64, hi: f64, unit: &str) -> Result<f64, NodeError> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(v)
    } else {
        Err(NodeError::Input(format!("--{name} {}: expected a number above 0 and at most {} ({unit})", num(v), num(hi))))
    }
}

fn run_track(a: TrackArgs, remaps: Remaps) -> Result<ExitCode, NodeError> {
    let s = load(&a.common.scenario, Some(&a.cache))?;
    let spec = wmr_ros2::select_controller(&s, a.controller.as_deref()).map_err(NodeError::Input)?;
    let controller = wmr_sim::build::controller(&s, &spec).map_err(|e| NodeError::Input(e.to_string()))?;
    let reference = wmr_sim::build::reference(&s).map_err(|e| NodeError::Input(e.to_string()))?;
    let sim = &s.scenario.simulation;
    let period = match a.rate {
        Some(r) => 1.0 / within("rate", r, 1e-3, 1e4, "a rate in Hz")?,
        None => sim.control_period,
    };
    let timeout = within("timeout", a.timeout.unwrap_or(3.0 * period), 1e-4, 3600.0, "seconds")?;
    let limits = Limits {
        linear: positive("max-linear", a.max_linear, 1e3, "m/s")?,
        angular: positive("max-angular", a.max_angular, 1e3, "rad/s")?,
        effort: positive("max-effort", a.max_effort.or(sim.torque_limit).unwrap_or(Limits::default().effort), 1e6, "N·m")?,
    };
    let c = &a.common;
    let defaults = Bounds::defaults(period);
    let bounds = Bounds {
        odom_frame: c.odom_frame.clone(),
        base_frame: c.base_frame.clone(),
        use_twist: true,
        stamp_tolerance: positive("stamp-tolerance", a.stamp_tolerance.unwrap_or(defaults.stamp_tolerance), 3600.0, "s")?,
        max_speed: positive("max-speed", a.max_speed.unwrap_or(defaults.max_speed.max(2.0 * limits.linear)), 1e4, "m/s")?,
        max_yaw_rate: positive("max-yaw-rate", a.max_yaw_rate.unwrap_or(defaults.max_yaw_rate.max(2.0 * limits.angular)), 1e4, "rad/s")?,
        max_pose_jump: within("max-pose-jump", a.max_pose_jump, 0.0, 1e6, "metres")?,
        max_heading_jump: within("max-heading-jump", a.max_heading_jump, 0.0, std::f64::consts::PI, "radians")?,
        accept_after: a.accept_after,
    };
    let max_clock_jump = positive("max-clock-jump", a.max_clock_jump, 86_400.0, "s")?;
    let level = a.level.as_deref().map(|l| if l == "velocity" { Level::Velocity } else { Level::Effort });
    let velocity_loop = wmr_core::control::pd::WheelPd::new(sim.velocity_loop, s.model);
    let tracker = Tracker::new(controller, reference, level, period, limits, velocity_loop)?;
    let nu_from_joints = match a.velocity_from.as_deref() {
        Some(v) => v == "joints",
        None => tracker.level() == Level::Effort,
    };
    let c = a.common;
    let opts = TrackOptions {
        odom_topic: c.odom_topic,
        joint_states_topic: c.joint_states_topic,
        cmd_vel_topic: c.cmd_vel_topic,
        stamped: !c.unstamped,
        effort_topic: c.effort_topic,
        diagnostics_topic: a.diagnostics_topic,
        joints: c.joints,
        nu_from_joints,
        timeout,
        use_sim_time: a.use_sim_time,
        clock_topic: c.clock_topic,
        max_clock_jump,
        start_topic: a.start_topic,
        model: s.model,
        bounds: Bounds { use_twist: !nu_from_joints, ..bounds },
        qos: node::qos(c.reliability != "reliable", c.depth as usize),
    };
    let ros = RosNode::new(c.node_name.as_deref().unwrap_or("wmr_track"), remaps, c.quiet)?;
    node::track(ros, tracker, &opts)?;
    Ok(ExitCode::SUCCESS)
}

fn run_sim(a: SimArgs, remaps: Remaps) -> Result<ExitCode, NodeError> {
    let s = load(&a.common.scenario, None)?;
    let spec = match wmr_ros2::select_controller(&s, a.controller.as_deref()) {
        Ok(spec) => spec,
        Err(_) if a.controller.is_none() => s.controllers()[0].clone(),
        Err(e) => return Err(NodeError::Input(e)),
    };
    for p in a.log.iter().chain(&a.summary) {
        wmr_sim::io::check_output_file(p, false).map_err(|e| NodeError::Output(e.to_string()))?;
    }
    if a.real_time_factor != 0.0 {
        within("real-time-factor", a.real_time_factor, 1e-3, 1e3, "0 (as fast as the commands come) or a factor")?;
    }
    within("command-timeout", a.command_timeout, 0.0, 86_400.0, "seconds")?;
    within("wait-peers", a.wait_peers, 0.0, 86_400.0, "seconds")?;
    let c = a.common;
    let opts = SimOptions {
        odom_topic: c.odom_topic,
        joint_states_topic: c.joint_states_topic,
        tf_topic: a.tf_topic,
        clock_topic: c.clock_topic,
        cmd_vel_topic: c.cmd_vel_topic,
        stamped: !c.unstamped,
        effort_topic: c.effort_topic,
        joints: c.joints,
        odom_frame: c.odom_frame,
        base_frame: c.base_frame,
        real_time_factor: a.real_time_factor,
        lockstep: a.lockstep,
        command_timeout: a.command_timeout,
        wait_peers: a.wait_peers,
        qos: node::qos(c.reliability != "reliable", c.depth as usize),
        delay_periods: a.delay_periods,
    };
    let ros = RosNode::new(c.node_name.as_deref().unwrap_or("wmr_sim"), remaps, c.quiet)?;
    let r = node::sim(ros, &s, &spec, &opts, a.log.as_deref())?;
    let lat = &r.link.latencies;
    let mut sorted = lat.clone();
    sorted.sort_by(f64::total_cmp);
    let q = |p: f64| if sorted.is_empty() { f64::NAN } else { sorted[((sorted.len() - 1) as f64 * p).round() as usize] };
    eprintln!(
        "[{}] {}: position RMS {:.4} m; {} ticks answered, {} late; command latency median {:.3} ms, p95 {:.3} ms, max {:.3} ms",
        c.node_name.as_deref().unwrap_or("wmr_sim"),
        r.status,
        r.metrics.pos_rms_m,
        r.link.answered,
        r.link.late,
        q(0.5) * 1e3,
        q(0.95) * 1e3,
        q(1.0) * 1e3
    );
    if let Some(p) = &a.summary {
        let metrics: serde_json::Map<String, serde_json::Value> =
            r.metrics.fields().iter().map(|(k, v)| (k.to_string(), v.map_or(serde_json::Value::Null, serde_json::Value::from))).collect();
        let v = serde_json::json!({
            "scenario": s.origin,
            "status": r.status.label(),
            "status_detail": r.status.to_string(),
            "metrics": metrics,
            "ticks_answered": r.link.answered,
            "ticks_late": r.link.late,
            "latency_median_s": q(0.5),
            "latency_p95_s": q(0.95),
            "latency_max_s": q(1.0),
        });
        let text = serde_json::to_string_pretty(&v).map_err(|e| NodeError::Output(e.to_string()))?;
        wmr_sim::io::write_new_atomic(p, text.as_bytes()).map_err(|e| NodeError::Output(format!("{}: {e}", p.display())))?;
    }
    Ok(match &r.status {
        wmr_sim::run::RunStatus::Completed => ExitCode::SUCCESS,
        // A clean stop: the run ends where the signal came.
        wmr_sim::run::RunStatus::Diverged { cause: wmr_sim::run::DivergeCause::ControllerFault(fault), .. }
            if *fault == node::STOPPED_BY_SIGNAL =>
        {
            ExitCode::SUCCESS
        }
        _ => ExitCode::from(1),
    })
}

fn main() -> ExitCode {
    let (args, remaps) = match split_ros_args(std::env::args().collect()) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let r = match cli.command {
        Cmd::Track(a) => run_track(a, remaps),
        Cmd::Sim(a) => run_sim(a, remaps),
    };
    match r {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                NodeError::Track(wmr_ros2::track::TrackError::Fault { .. }) => 1,
                _ => 2,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn ros_args_become_options_and_remaps() {
        let (a, r) = split_ros_args(args(
            "wmr-ros2 track line --ros-args -r /odom:=/robot/odom -r odom:=/x -p use_sim_time:=true -p odom_topic:=/y -- --quiet",
        ))
        .unwrap();
        assert_eq!(a, args("wmr-ros2 track line --use-sim-time=true --odom-topic=/y --quiet"));
        // The first matching rule wins; relative names compare as absolute ones.
        assert_eq!(r.apply("/odom"), "/robot/odom");
        assert_eq!(r.apply("odom"), "/robot/odom");
        assert_eq!(r.apply("/cmd_vel"), "/cmd_vel");
        assert!(split_ros_args(args("x --ros-args -r /odom")).is_err());
        assert!(split_ros_args(args("x --ros-args --log-level debug")).unwrap_err().contains("--log-level"));
        // Flags take values, as ROS parameters do.
        let (a, _) = split_ros_args(args("wmr-ros2 sim line --ros-args -p lockstep:=true -p quiet:=false")).unwrap();
        let cli = Cli::try_parse_from(a).unwrap();
        match cli.command {
            Cmd::Sim(s) => assert!(s.lockstep && !s.common.quiet),
            _ => panic!(),
        }
    }
}
