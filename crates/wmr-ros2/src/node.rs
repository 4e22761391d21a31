//! The two nodes over DDS (ros2-client on RustDDS): [`track`] (a scenario's controller) and
//! [`sim`] (the scenario's true robot). Topic names, QoS, clocks and the stop signal.
//!
//! **QoS.** Odometry, joint states and commands are reliable, volatile, keep-last 10 by default
//! (ROS 2's default profile, `rmw_qos_profile_default`; ros2-client's own default subscription is
//! best-effort keep-last 1, so it is set explicitly), or as `--reliability` and `--depth` say;
//! the start topic is reliable keep-last 10; `/tf` keeps 100, as tf2's broadcaster does. `/clock`
//! is subscribed best-effort keep-last 1 (rclcpp's `ClockQoS`), which matches a reliable or a
//! best-effort publisher.

use crate::convert::{self, WheelJoints};
use crate::msg::{self, RosMessage};
use crate::track::{Level, Measurement, Output, TrackError, Tracker};
use mio::{Events, Interest, Poll, Token};
use nalgebra::Vector2;
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription};
use serde::{de::DeserializeOwned, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use wmr_core::control::{Command, ControlInput, Controller};
use wmr_core::kinematics;

/// An error that stops a node (exit code 2 for set-up errors, 1 for a fault while running).
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// DDS or ROS set-up failed.
    #[error("ROS 2: {0}")]
    Ros(String),
    /// Bad input (scenario, option).
    #[error("{0}")]
    Input(String),
    /// The controller faulted while running.
    #[error(transparent)]
    Track(#[from] TrackError),
    /// Writing an output file failed.
    #[error("{0}")]
    Output(String),
}

fn ros<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> NodeError + '_ {
    move |e| NodeError::Ros(format!("{what}: {e}"))
}

/// The QoS of ROS 2's default profile: reliable, volatile, keep-last `depth`.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth })
}

/// The QoS of `--reliability` and `--depth`: reliable (ROS 2's default profile) or best effort
/// (the sensor-data profile's reliability: a best-effort subscription also matches a reliable
/// publisher, a reliable one does not match a best-effort publisher), volatile, keep-last `depth`.
pub fn qos(best_effort: bool, depth: usize) -> QosProfile {
    let q = reliable(depth);
    if best_effort {
        q.reliability_best_effort()
    } else {
        q
    }
}

/// Topic remappings (`-r FROM:=TO` after `--ros-args`), applied to every topic name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Remaps(pub Vec<(String, String)>);

impl Remaps {
    /// The name `name` is remapped to (names compare with a leading `/` added to relative ones).
    pub fn apply(&self, name: &str) -> String {
        let abs = |s: &str| if s.starts_with('/') { s.to_string() } else { format!("/{s}") };
        let n = abs(name);
        // The first matching rule wins, as in rcl.
        self.0.iter().find(|(from, _)| abs(from) == n).map_or(n, |(_, to)| abs(to))
    }
}

/// A node with its context, a poll for its subscriptions and the stop flag.
pub struct RosNode {
    node: Node,
    poll: Poll,
    events: Events,
    next_token: usize,
    remaps: Remaps,
    /// Set by SIGINT or SIGTERM.
    pub stop: Arc<AtomicBool>,
    quiet: bool,
    name: String,
}

impl RosNode {
    /// Creates the node `name` (in namespace `/`, no rosout) on the DDS domain of
    /// `ROS_DOMAIN_ID` (0 when unset, as in ROS 2) and registers the stop signals.
    pub fn new(name: &str, remaps: Remaps, quiet: bool) -> Result<Self, NodeError> {
        let domain = match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => v
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| NodeError::Input(format!("ROS_DOMAIN_ID = \"{v}\": expected a domain id, 0 to 232")))?,
            _ => 0,
        };
        let ctx =
            Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).map_err(ros("creating the DDS participant"))?;
        let node = ctx
            .new_node(NodeName::new("/", name).map_err(ros("node name"))?, NodeOptions::new().enable_rosout(false))
            .map_err(ros("creating the node"))?;
        let stop = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(ros("signal handler"))?;
        }
        let poll = Poll::new().map_err(ros("poll"))?;
        Ok(Self { node, poll, events: Events::with_capacity(64), next_token: 0, remaps, stop, quiet, name: name.into() })
    }

    /// Whether a stop signal came.
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// A line on stderr, prefixed with the node's name (unless quiet, for notes; warnings always).
    pub fn say(&self, warning: bool, text: &str) {
        if warning || !self.quiet {
            eprintln!("[{}] {}{text}", self.name, if warning { "warning: " } else { "" });
        }
    }

    /// The remapped topic name.
    pub fn topic_name(&self, name: &str) -> String {
        self.remaps.apply(name)
    }

    fn topic<M: RosMessage>(&mut self, name: &str, qos: &QosProfile) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        let n = self.topic_name(name);
        let parsed = Name::parse(&n).map_err(|e| NodeError::Input(format!("topic name `{n}`: {e}")))?;
        self.node.create_topic(&parsed, MessageTypeName::new(M::TYPE.0, M::TYPE.1), qos).map_err(ros("creating a topic"))
    }

    /// A publisher on `name`.
    pub fn publisher<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> Result<Pub<M>, NodeError> {
        let t = self.topic::<M>(name, &qos)?;
        let p = self.node.create_publisher(&t, Some(qos)).map_err(ros("creating a publisher"))?;
        Ok(Pub { p, topic: self.topic_name(name) })
    }

    /// A subscription on `name`, woken by the node's poll.
    pub fn subscription<M: RosMessage + 'static>(&mut self, name: &str, qos: QosProfile) -> Result<Sub<M>, NodeError> {
        let t = self.topic::<M>(name, &qos)?;
        let mut s: Subscription<M> = self.node.create_subscription(&t, Some(qos)).map_err(ros("creating a subscription"))?;
        self.poll.registry().register(&mut s, Token(self.next_token), Interest::READABLE).map_err(ros("poll"))?;
        self.next_token += 1;
        Ok(Sub { s, topic: self.topic_name(name) })
    }

    /// Sleeps until a subscription has data or `timeout` passed (or a signal came).
    pub fn wait(&mut self, timeout: Duration) {
        // A signal interrupts the poll (EINTR); anything else is retried on the next call.
        let _ = self.poll.poll(&mut self.events, Some(timeout.min(Duration::from_millis(100))));
    }

    /// Subscriptions matched on a topic (remapped name).
    pub fn subscribers(&self, topic: &str) -> usize {
        self.node.subscription_count(topic)
    }

    /// Publishers matched on a topic (remapped name).
    pub fn publishers(&self, topic: &str) -> usize {
        self.node.publisher_count(topic)
    }
}

/// A publisher and its topic's name.
pub struct Pub<M: Serialize> {
    p: Publisher<M>,
    /// The topic, remapped.
    pub topic: String,
}

impl<M: Serialize> Pub<M> {
    /// Publishes; a failure (the reliable send window full for 100 ms) is returned in words.
    pub fn send(&self, m: M) -> Result<(), String> {
        self.p.publish(m).map_err(|e| format!("publishing on {}: {e}", self.topic))
    }
}

/// A subscription and its topic's name.
pub struct Sub<M: DeserializeOwned> {
    s: Subscription<M>,
    /// The topic, remapped.
    pub topic: String,
}

impl<M: DeserializeOwned + 'static> Sub<M> {
    /// The next message received, if any (messages that do not decode are skipped).
    pub fn take(&self) -> Option<M> {
        loop {
            match self.s.take() {
                Ok(Some((m, _))) => return Some(m),
                Ok(None) => return None,
                Err(_) => continue,
            }
        }
    }
}

/// The node's clock: `/clock` with `use_sim_time`, else the system clock (for stamps) and a
/// monotonic one (for ages).
pub struct NodeClock {
    sim: Option<Sub<msg::Clock>>,
    latest: Option<i64>,
    origin: Instant,
}

impl NodeClock {
    /// With `use_sim_time`, subscribes `/clock`.
    pub fn new(node: &mut RosNode, use_sim_time: bool, topic: &str) -> Result<Self, NodeError> {
        let sim = if use_sim_time { Some(node.subscription::<msg::Clock>(topic, QosProfile::subscription_default())?) } else { None };
        Ok(Self { sim, latest: None, origin: Instant::now() })
    }

    /// Now, ns: the latest `/clock` (None before the first), or monotonic time since start.
    pub fn now_ns(&mut self) -> Option<i64> {
        match &self.sim {
            Some(s) => {
                while let Some(c) = s.take() {
                    self.latest = Some(self.latest.map_or(c.clock.nanos(), |l| l.max(c.clock.nanos())));
                }
                self.latest
            }
            None => Some(self.origin.elapsed().as_nanos() as i64),
        }
    }
}

/// Options of the `track` node.
#[derive(Clone, Debug)]
pub struct TrackOptions {
    /// Odometry topic (`nav_msgs/Odometry`).
    pub odom_topic: String,
    /// Joint states topic (`sensor_msgs/JointState`), read when `nu_from_joints`.
    pub joint_states_topic: String,
    /// Velocity command topic.
    pub cmd_vel_topic: String,
    /// Publish `TwistStamped` (Jazzy's `diff_drive_controller`) rather than `Twist`.
    pub stamped: bool,
    /// The body frame, for `TwistStamped`'s header.
    pub base_frame: String,
    /// Effort command topic.
    pub effort_topic: String,
    /// The wheel joints.
    pub joints: WheelJoints,
    /// Body velocity from the wheel speeds of `/joint_states` (through the nominal geometry)
    /// instead of the odometry twist.
    pub nu_from_joints: bool,
    /// Odometry (and joint states) older than this → zero command, s.
    pub timeout: f64,
    /// Follow `/clock`.
    pub use_sim_time: bool,
    /// The clock topic.
    pub clock_topic: String,
    /// Wait for a `std_msgs/Empty` on this topic before tracking.
    pub start_topic: Option<String>,
    /// The nominal geometry (wheel radius, half track) for joint speeds.
    pub model: wmr_core::params::RobotParams,
    /// QoS of odometry, joint states and commands ([`reliable`]`(10)` by default).
    pub qos: QosProfile,
}

enum CmdPub {
    Twist(Pub<msg::Twist>),
    Stamped(Pub<msg::TwistStamped>),
    Effort(Pub<msg::Float64MultiArray>),
}

impl CmdPub {
    fn send(&self, o: &Output, stamp: msg::Time, opts: &TrackOptions) -> Result<(), String> {
        match self {
            CmdPub::Twist(p) => p.send(convert::twist(o.value)),
            CmdPub::Stamped(p) => p.send(msg::TwistStamped {
                header: msg::Header { stamp, frame_id: opts.base_frame.clone() },
                twist: convert::twist(o.value),
            }),
            CmdPub::Effort(p) => p.send(opts.joints.efforts(o.value)),
        }
    }

    fn topic(&self) -> &str {
        match self {
            CmdPub::Twist(p) => &p.topic,
            CmdPub::Stamped(p) => &p.topic,
            CmdPub::Effort(p) => &p.topic,
        }
    }
}

/// What a `track` run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackStats {
    /// Controller steps.
    pub steps: u64,
    /// Steps whose command a limit bound.
    pub limited: u64,
    /// Zero commands sent for stale odometry.
    pub stale_zeros: u64,
}

/// Runs the `track` node until SIGINT/SIGTERM: a clean stop publishes a zero command.
pub fn track(mut node: RosNode, mut tracker: Tracker, opts: &TrackOptions) -> Result<TrackStats, NodeError> {
    let odom = node.subscription::<msg::Odometry>(&opts.odom_topic, opts.qos.clone())?;
    let joints =
        if opts.nu_from_joints { Some(node.subscription::<msg::JointState>(&opts.joint_states_topic, opts.qos.clone())?) } else { None };
    let start = match &opts.start_topic {
        Some(t) => Some(node.subscription::<msg::Empty>(t, reliable(10))?),
        None => None,
    };
    let mut clock = NodeClock::new(&mut node, opts.use_sim_time, &opts.clock_topic)?;
    let cmd = match (tracker.level(), opts.stamped) {
        (Level::Velocity, false) => CmdPub::Twist(node.publisher(&opts.cmd_vel_topic, opts.qos.clone())?),
        (Level::Velocity, true) => CmdPub::Stamped(node.publisher(&opts.cmd_vel_topic, opts.qos.clone())?),
        (Level::Effort, _) => CmdPub::Effort(node.publisher(&opts.effort_topic, opts.qos.clone())?),
    };
    node.say(
        false,
        &format!(
            "tracking at up to {} Hz, {} on {}; odometry on {}{}; stale after {} s",
            1.0 / tracker.period(),
            tracker.level().label(),
            cmd.topic(),
            odom.topic,
            joints.as_ref().map_or(String::new(), |j| format!(", wheel speeds on {}", j.topic)),
            opts.timeout
        ),
    );
    let timeout_ns = (opts.timeout * 1e9).round() as i64;
    let mut started = start.is_none();
    let mut last_odom: Option<i64> = None;
    // Recent wheel speeds: (arrival, stamp, (φ̇_R, φ̇_L)).
    let mut wheels: std::collections::VecDeque<(i64, i64, Vector2<f64>)> = Default::default();
    let mut stale = false;
    let mut last_zero: Option<i64> = None;
    let mut stats = TrackStats::default();
    let stamp_now = |clock_now: Option<i64>| match (opts.use_sim_time, clock_now) {
        (true, Some(n)) => msg::Time::from_nanos(n),
        _ => msg::Time::from_nanos(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)),
    };
    let result = loop {
        if node.stopping() {
            break Ok(());
        }
        node.wait(Duration::from_secs_f64((tracker.period() / 2.0).max(1e-4)));
        // With simulated time there is no time before the first /clock (as in ROS): messages
        // wait in their queues until it comes, so that every arrival has a time.
        let Some(now) = clock.now_ns() else { continue };
        if let Some(s) = &start {
            if s.take().is_some() && !started {
                started = true;
                node.say(false, "start received: tracking from the next odometry message");
            }
        }
        let drain_joints = |wheels: &mut std::collections::VecDeque<(i64, i64, Vector2<f64>)>| {
            if let Some(j) = &joints {
                while let Some(m) = j.take() {
                    match opts.joints.pick(&m, &m.velocity) {
                        Some(phi) => {
                            wheels.push_back((now, m.header.stamp.nanos(), phi));
                            if wheels.len() > 16 {
                                wheels.pop_front();
                            }
                        }
                        None => node.say(true, &format!("{}: no velocity for joints {:?}: message ignored", j.topic, opts.joints.names())),
                    }
                }
            }
        };
        drain_joints(&mut wheels);
        let mut fault = None;
        while let Some(o) = odom.take() {
            last_odom = Some(now);
            if !started {
                continue;
            }
            let stamp = o.header.stamp.nanos();
            let nu = if joints.is_some() {
                // The wheel speeds of the odometry's stamp (they may arrive just after it), else
                // the latest before it, else the latest; none fresh: no step.
                if !wheels.iter().any(|w| w.1 >= stamp) {
                    drain_joints(&mut wheels);
                }
                let pick =
                    wheels.iter().rev().find(|w| w.1 == stamp).or_else(|| wheels.iter().rev().find(|w| w.1 <= stamp)).or(wheels.back());
                match pick {
                    Some(&(at, _, phi)) if now - at <= timeout_ns => kinematics::body_velocity(&opts.model, phi),
                    _ => continue,
                }
            } else {
                convert::nu_of(&o)
            };
            let m = Measurement { stamp_ns: stamp, pose: convert::pose_of(&o), nu };
            match tracker.step(&m) {
                Ok(Some(out)) => {
                    stats.steps += 1;
                    stats.limited += out.limited as u64;
                    if let Err(e) = cmd.send(&out, o.header.stamp, opts) {
                        node.say(true, &e);
                    }
                    if stale {
                        node.say(false, "odometry fresh again: tracking");
                        stale = false;
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    fault = Some(e);
                    break;
                }
            }
        }
        if let Some(e) = fault {
            break Err(NodeError::Track(e));
        }
        // Stale odometry (or wheel speeds): zero, once per period, while it lasts.
        if started && tracker.start_ns().is_some() {
            let odom_age = last_odom.map_or(i64::MAX, |t| now - t);
            let wheel_age = if joints.is_some() { wheels.back().map_or(i64::MAX, |w| now - w.0) } else { 0 };
            let age = odom_age.max(wheel_age);
            if age > timeout_ns && last_zero.is_none_or(|z| now - z >= (tracker.period() * 1e9) as i64) {
                if !stale {
                    node.say(
                        true,
                        &format!(
                            "{} is {:.3} s old (timeout {} s): publishing zero until it is fresh",
                            if odom_age >= wheel_age { &odom.topic } else { joints.as_ref().map_or(&odom.topic, |j| &j.topic) },
                            age as f64 * 1e-9,
                            opts.timeout
                        ),
                    );
                    stale = true;
                }
                if let Err(e) = cmd.send(&tracker.zero(), stamp_now(Some(now)), opts) {
                    node.say(true, &e);
                }
                stats.stale_zeros += 1;
                last_zero = Some(now);
            }
        }
    };
    // A clean stop, or a fault: zero, then a moment for the reliable writer to deliver it.
    let zero_stamp = stamp_now(clock.now_ns());
    if let Err(e) = cmd.send(&tracker.zero(), zero_stamp, opts) {
        node.say(true, &e);
    }
    std::thread::sleep(Duration::from_millis(200));
    match &result {
        Ok(()) => node.say(
            false,
            &format!(
                "stopped: published zero on {} ({} steps, {} limited, {} stale zeros)",
                cmd.topic(),
                stats.steps,
                stats.limited,
                stats.stale_zeros
            ),
        ),
        Err(e) => node.say(true, &format!("{e}: published zero on {}", cmd.topic())),
    }
    result.map(|()| stats)
}

/// The cause of a `sim` run stopped by SIGINT or SIGTERM.
pub const STOPPED_BY_SIGNAL: &str = "stopped by a signal (SIGINT or SIGTERM)";

/// Options of the `sim` node.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Published: odometry.
    pub odom_topic: String,
    /// Published: joint states.
    pub joint_states_topic: String,
    /// Published: tf.
    pub tf_topic: String,
    /// Published: clock.
    pub clock_topic: String,
    /// Subscribed: velocity commands.
    pub cmd_vel_topic: String,
    /// Subscribed velocity commands are `TwistStamped`.
    pub stamped: bool,
    /// Subscribed: effort commands.
    pub effort_topic: String,
    /// The wheel joints.
    pub joints: WheelJoints,
    /// `odom` frame.
    pub odom_frame: String,
    /// Body frame.
    pub base_frame: String,
    /// Simulated seconds per wall second; 0 runs as fast as the commands come.
    pub real_time_factor: f64,
    /// Wait for the command answering each state before integrating (Gazebo's lockstep).
    pub lockstep: bool,
    /// Longest wait for a command in lockstep, wall s.
    pub command_timeout: f64,
    /// Longest wait for a subscriber on odometry and a publisher of commands, wall s.
    pub wait_peers: f64,
    /// QoS of odometry, joint states and commands ([`reliable`]`(10)` by default).
    pub qos: QosProfile,
    /// Apply each command this many control periods after the state it answers (zero torque
    /// until then): a robot whose drives take a command at their next cycle has 1.
    pub delay_periods: u32,
}

/// What a `sim` run measured about the link.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkStats {
    /// Ticks that got a new command in time.
    pub answered: u64,
    /// Ticks without a new command in time (the last one was held).
    pub late: u64,
    /// Wall time from publishing a state to receiving the command that answered it, s (one
    /// entry per answered tick).
    pub latencies: Vec<f64>,
}

/// The remote controller: at each tick it publishes the measured state and returns the command
/// that comes back — the run loop of wmr-sim (`run::simulate`) does the rest, exactly as in
/// process.
struct Remote<'a> {
    node: &'a mut RosNode,
    odom: Pub<msg::Odometry>,
    joint_states: Pub<msg::JointState>,
    tf: Pub<msg::TfMessage>,
    clock: Pub<msg::Clock>,
    cmd_vel: Option<Sub<msg::Twist>>,
    cmd_vel_stamped: Option<Sub<msg::TwistStamped>>,
    effort: Sub<msg::Float64MultiArray>,
    opts: &'a SimOptions,
    geometry: wmr_core::params::RobotParams,
    wheel_angle: Vector2<f64>,
    last_torque: std::rc::Rc<std::cell::Cell<[f64; 2]>>,
    command: Command,
    /// The commands answered but not applied yet (`--delay-periods`), oldest first.
    pending: std::collections::VecDeque<Command>,
    wall_start: Instant,
    stats: LinkStats,
    fault: Option<&'static str>,
    warned_late: bool,
}

impl Remote<'_> {
    /// Takes every command received; whether there was one.
    fn drain(&mut self) -> bool {
        let mut got = false;
        if let Some(s) = &self.cmd_vel {
            while let Some(t) = s.take() {
                self.command = Command::Velocity(Vector2::new(t.linear.x, t.angular.z));
                got = true;
            }
        }
        if let Some(s) = &self.cmd_vel_stamped {
            while let Some(t) = s.take() {
                self.command = Command::Velocity(Vector2::new(t.twist.linear.x, t.twist.angular.z));
                got = true;
            }
        }
        while let Some(e) = self.effort.take() {
            match self.opts.joints.from_efforts(&e) {
                Some(tau) => {
                    self.command = Command::Torque(tau);
                    got = true;
                }
                None => {
                    self.node.say(true, &format!("{}: {} values, expected 2 ([left, right]): ignored", self.effort.topic, e.data.len()))
                }
            }
        }
        got
    }
}

impl Controller for Remote<'_> {
    fn step(&mut self, input: &ControlInput) -> Command {
        let rtf = self.opts.real_time_factor;
        if rtf > 0.0 {
            let due = self.wall_start + Duration::from_secs_f64(input.t / rtf);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        let stamp = msg::Time::from_seconds(input.t);
        let phi = kinematics::wheel_speeds(&self.geometry, input.nu);
        let tau = self.last_torque.get();
        // Commands that came while the plant was integrated answer an earlier state.
        self.drain();
        let sent = Instant::now();
        // Odometry last: a controller that steps on odometry has this tick's wheel speeds by then.
        let results = [
            self.clock.send(msg::Clock { clock: stamp }),
            self.joint_states.send(self.opts.joints.joint_state(stamp, self.wheel_angle, phi, Vector2::new(tau[0], tau[1]))),
            self.tf.send(msg::TfMessage {
                transforms: vec![convert::transform(stamp, &self.opts.odom_frame, &self.opts.base_frame, &input.pose)],
            }),
            self.odom.send(convert::odometry(stamp, &self.opts.odom_frame, &self.opts.base_frame, &input.pose, input.nu)),
        ];
        for e in results.into_iter().filter_map(Result::err) {
            self.node.say(true, &e);
        }
        self.wheel_angle += phi * input.dt;
        let deadline = if self.opts.lockstep || rtf <= 0.0 {
            sent + Duration::from_secs_f64(self.opts.command_timeout)
        } else {
            self.wall_start + Duration::from_secs_f64((input.t + input.dt) / rtf)
        };
        loop {
            if self.drain() {
                self.stats.answered += 1;
                self.stats.latencies.push(sent.elapsed().as_secs_f64());
                break;
            }
            let now = Instant::now();
            if self.node.stopping() {
                self.fault = Some(STOPPED_BY_SIGNAL);
                break;
            }
            if now >= deadline {
                self.stats.late += 1;
                if !self.warned_late {
                    self.node
                        .say(true, &format!("no command for the state at t = {} s in time: holding the last one (reported once)", input.t));
                    self.warned_late = true;
                }
                break;
            }
            self.node.wait(deadline - now);
        }
        // With a delay of n periods, the answer to this state applies n periods from now.
        self.pending.push_back(self.command);
        if self.pending.len() > self.opts.delay_periods as usize {
            self.pending.pop_front().unwrap_or(self.command)
        } else {
            Command::Torque(Vector2::zeros())
        }
    }

    fn reset(&mut self) {}

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

/// Everything the `sim` node reports at the end.
pub struct SimResult {
    /// The run's record (status, metrics).
    pub status: wmr_sim::run::RunStatus,
    /// Metrics of the true tracking error over the run.
    pub metrics: wmr_sim::metrics::Metrics,
    /// Link statistics.
    pub link: LinkStats,
}

/// Runs the scenario's true robot as a node: waits for its peers, then integrates the plant
/// under the commands that come back, publishing the state every control period. `log`, if
/// given, gets the run's CSV log (every tick; docs/output.md's columns).
pub fn sim(
    mut node: RosNode,
    s: &wmr_sim::scenario::LoadedScenario,
    spec: &wmr_sim::scenario::ControllerSpec,
    opts: &SimOptions,
    log: Option<&std::path::Path>,
) -> Result<SimResult, NodeError> {
    let mut setup = wmr_sim::run::Setup::new(s).map_err(|e| NodeError::Input(e.to_string()))?;
    setup.log_every = 1;
    let odom = node.publisher::<msg::Odometry>(&opts.odom_topic, opts.qos.clone())?;
    let joint_states = node.publisher::<msg::JointState>(&opts.joint_states_topic, opts.qos.clone())?;
    let tf = node.publisher::<msg::TfMessage>(&opts.tf_topic, reliable(100))?;
    let clock = node.publisher::<msg::Clock>(&opts.clock_topic, reliable(10))?;
    let (cmd_vel, cmd_vel_stamped) = if opts.stamped {
        (None, Some(node.subscription::<msg::TwistStamped>(&opts.cmd_vel_topic, opts.qos.clone())?))
    } else {
        (Some(node.subscription::<msg::Twist>(&opts.cmd_vel_topic, opts.qos.clone())?), None)
    };
    let effort = node.subscription::<msg::Float64MultiArray>(&opts.effort_topic, opts.qos.clone())?;
    // Peers: a reader of the state and a writer of commands, then a moment for the writers to match.
    let until = Instant::now() + Duration::from_secs_f64(opts.wait_peers);
    let cmd_topics =
        [cmd_vel.as_ref().map(|s| s.topic.clone()), cmd_vel_stamped.as_ref().map(|s| s.topic.clone()), Some(effort.topic.clone())];
    loop {
        let state_readers = node.subscribers(&odom.topic);
        let cmd_writers: usize = cmd_topics.iter().flatten().map(|t| node.publishers(t)).sum();
        if state_readers > 0 && cmd_writers > 0 {
            std::thread::sleep(Duration::from_millis(300));
            break;
        }
        if node.stopping() {
            return Err(NodeError::Input("stopped by a signal before the run started".into()));
        }
        if Instant::now() >= until {
            node.say(
                true,
                &format!(
                    "after {} s: {state_readers} subscriber(s) of {}, {cmd_writers} command publisher(s): starting anyway",
                    opts.wait_peers, odom.topic
                ),
            );
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    node.say(
        false,
        &format!(
            "running {} ({} s at {} Hz{})",
            s.origin,
            s.scenario.simulation.duration,
            1.0 / setup.control_period(),
            if opts.lockstep { ", lockstep" } else { "" }
        ),
    );
    let last_torque = std::rc::Rc::new(std::cell::Cell::new([0.0; 2]));
    let geometry = setup.plant.robot;
    let mut remote = Remote {
        node: &mut node,
        odom,
        joint_states,
        tf,
        clock,
        cmd_vel,
        cmd_vel_stamped,
        effort,
        opts,
        geometry,
        wheel_angle: Vector2::zeros(),
        last_torque: last_torque.clone(),
        command: Command::Torque(Vector2::zeros()),
        pending: Default::default(),
        wall_start: Instant::now(),
        stats: LinkStats::default(),
        fault: None,
        warned_late: false,
    };
    let signals: [wmr_core::control::Signal; 0] = [];
    let cols = setup.columns(&signals);
    let mut csv = match log {
        Some(p) => {
            let mut f = wmr_sim::io::AtomicFile::create(p).map_err(|e| NodeError::Output(format!("{}: {e}", p.display())))?;
            use std::io::Write;
            writeln!(f.writer(), "{}", wmr_sim::log::csv_header(cols)).map_err(|e| NodeError::Output(format!("{}: {e}", p.display())))?;
            Some((f, p))
        }
        None => None,
    };
    let settings = s.scenario.metrics.settings(setup.control_period(), s.scenario.simulation.duration, setup.torque_limit);
    let mut acc = wmr_sim::metrics::MetricsAccumulator::new(settings);
    let observer = wmr_sim::build::observer(s, spec);
    let summary = wmr_sim::run::simulate(&setup, &mut remote, observer, |row| {
        last_torque.set(row.torque);
        if settings.covers(row.t) {
            acc.push(row);
        }
        if let Some((f, _)) = &mut csv {
            wmr_sim::log::write_csv_row(f.writer(), cols, row)?;
        }
        Ok::<(), std::io::Error>(())
    })
    .map_err(|e| NodeError::Output(format!("{}: {e}", log.map_or(String::new(), |p| p.display().to_string()))))?;
    let link = std::mem::take(&mut remote.stats);
    drop(remote);
    if let Some((f, p)) = csv {
        f.commit().map_err(|e| NodeError::Output(format!("{}: {e}", p.display())))?;
    }
    Ok(SimResult { status: summary.status, metrics: acc.finish(), link })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::{History, Reliability};

    #[test]
    fn qos_profiles() {
        let r = qos(false, 10);
        assert!(matches!(r.reliability, Reliability::Reliable { .. }) && r.history == History::KeepLast { depth: 10 });
        let b = qos(true, 5);
        assert_eq!((b.reliability, b.history), (Reliability::BestEffort, History::KeepLast { depth: 5 }));
    }
}
