//! The two nodes over DDS (ros2-client on RustDDS): [`track`] (a scenario's controller) and
//! [`sim`] (the scenario's true robot). Topic names, QoS, clocks and the stop signal.
//!
//! **QoS.** Odometry, joint states and commands are reliable, volatile, keep-last 10 by default
//! (ROS 2's default profile, `rmw_qos_profile_default`; ros2-client's own default subscription is
//! best-effort keep-last 1, so it is set explicitly), or as `--reliability` and `--depth` say;
//! the start topic and `/diagnostics` are reliable keep-last 10; `/tf` keeps 100, as tf2's
//! broadcaster does. `/clock` is subscribed best-effort keep-last 1 (rclcpp's `ClockQoS`), which
//! matches a reliable or a best-effort publisher. Discovery announces reliability and durability
//! but no history (RustDDS sends none: peers read keep-last 1) and no USER_DATA (docs/ros2.md §2).
//!
//! **What `track` steps on.** Every odometry message and joint state passes
//! [`crate::guard`]'s checks first (a refused one is a rate-limited warning and a count on
//! `/diagnostics`, never the end of the node); the watchdog judges the time since the last step.

use crate::convert::{self, WheelJoints};
use crate::guard::{self, Bounds, ClockEvent, OdomGuard, Rejection, SimClock, Warnings};
use crate::msg::{self, RosMessage};
use crate::num;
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

    /// The node's name.
    pub fn name(&self) -> &str {
        &self.name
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

/// The node's clock: `/clock` with `use_sim_time` (through [`SimClock`]: implausible values
/// refused, resets and jumps taken after `--accept-after` agreeing values), else the system clock
/// (for stamps) and a monotonic one (for ages).
pub struct NodeClock {
    sim: Option<(Sub<msg::Clock>, SimClock)>,
    origin: Instant,
}

impl NodeClock {
    /// With `use_sim_time`, subscribes `/clock`, refusing jumps ahead over `max_jump` s.
    pub fn new(node: &mut RosNode, use_sim_time: bool, topic: &str, max_jump: f64, accept_after: u32) -> Result<Self, NodeError> {
        let sim = if use_sim_time {
            Some((node.subscription::<msg::Clock>(topic, QosProfile::subscription_default())?, SimClock::new(max_jump, accept_after)))
        } else {
            None
        };
        Ok(Self { sim, origin: Instant::now() })
    }

    /// Now, ns: the simulated clock (None before the first `/clock`), or monotonic time since
    /// start. What the `/clock` messages taken on the way did goes into `events` (not
    /// [`ClockEvent::Advanced`]).
    pub fn now_ns(&mut self, events: &mut Vec<ClockEvent>) -> Option<i64> {
        match &mut self.sim {
            Some((s, c)) => {
                while let Some(m) = s.take() {
                    match c.update(m.clock) {
                        ClockEvent::Advanced => {}
                        e => events.push(e),
                    }
                }
                c.now()
            }
            None => Some(self.origin.elapsed().as_nanos() as i64),
        }
    }

    /// The clock that stamps are compared with, ns: `now` with simulated time, else the system time.
    pub fn stamp_clock_ns(&self, now: i64) -> i64 {
        if self.sim.is_some() {
            now
        } else {
            system_ns()
        }
    }

    /// The `/clock` topic, with simulated time.
    pub fn topic(&self) -> Option<&str> {
        self.sim.as_ref().map(|(s, _)| s.topic.as_str())
    }
}

fn system_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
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
    /// Effort command topic.
    pub effort_topic: String,
    /// The health report's topic (`diagnostic_msgs/DiagnosticArray`, once per second).
    pub diagnostics_topic: String,
    /// The wheel joints.
    pub joints: WheelJoints,
    /// Body velocity from the wheel speeds of `/joint_states` (through the nominal geometry)
    /// instead of the odometry twist.
    pub nu_from_joints: bool,
    /// No step on fresh data for longer than this → zero command, s.
    pub timeout: f64,
    /// Follow `/clock`.
    pub use_sim_time: bool,
    /// The clock topic.
    pub clock_topic: String,
    /// The largest jump ahead of `/clock` taken at once, s.
    pub max_clock_jump: f64,
    /// Wait for a `std_msgs/Empty` on this topic before tracking.
    pub start_topic: Option<String>,
    /// The nominal geometry (wheel radius, half track) for joint speeds.
    pub model: wmr_core::params::RobotParams,
    /// What odometry and joint states must satisfy (frames, stamps, jumps, speeds); its
    /// `base_frame` also stamps `TwistStamped` commands.
    pub bounds: Bounds,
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
                header: msg::Header { stamp, frame_id: opts.bounds.base_frame.clone() },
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
    /// Zero commands sent for stale data.
    pub stale_zeros: u64,
    /// Messages refused (odometry, joint states, `/clock`).
    pub refused: u64,
    /// Simulator resets taken (`/clock` restarting lower).
    pub resets: u64,
}

/// The node's health over the last report's interval, for `/diagnostics`.
#[derive(Clone, Debug, Default)]
struct Health {
    total: TrackStats,
    /// Steps, clamped steps and refusals since the last report.
    steps: u64,
    limited: u64,
    refused: u64,
    by_reason: Vec<(String, u64)>,
    last_refusal: Option<String>,
    stale: bool,
}

impl Health {
    fn refuse(&mut self, topic: &str, r: &Rejection) {
        self.total.refused += 1;
        self.refused += 1;
        let key = format!("refused on {topic}: {}", r.reason.label());
        match self.by_reason.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) => *n += 1,
            None => self.by_reason.push((key, 1)),
        }
        self.last_refusal = Some(format!("{topic}: {r}"));
    }

    /// The report, and a new interval.
    fn report(&mut self, name: &str, tracker: &Tracker, odom_topic: &str, seconds: f64, stamp: msg::Time) -> msg::DiagnosticArray {
        let rate = self.steps as f64 / seconds.max(1e-9);
        let (level, message) = if self.stale {
            (msg::DiagnosticStatus::ERROR, format!("no fresh data to step on: publishing zero ({odom_topic})"))
        } else if self.total.steps == 0 {
            (msg::DiagnosticStatus::WARN, format!("waiting for odometry to step on ({odom_topic})"))
        } else if self.refused > 0 || self.limited > 0 {
            (
                msg::DiagnosticStatus::WARN,
                format!(
                    "{} messages refused, {} of {} steps clamped in the last {} s",
                    self.refused,
                    self.limited,
                    self.steps,
                    num(seconds)
                ),
            )
        } else {
            (msg::DiagnosticStatus::OK, format!("tracking at {} Hz", num(rate)))
        };
        let l = tracker.limits();
        let kv = |k: &str, v: String| msg::KeyValue { key: k.into(), value: v };
        let mut values = vec![
            kv("level", tracker.level().label().into()),
            kv("steps", self.total.steps.to_string()),
            kv("step rate (Hz)", num(rate)),
            kv("clamped steps", self.total.limited.to_string()),
            kv(
                "limits",
                match tracker.level() {
                    Level::Velocity => format!("|v| ≤ {} m/s, |ω| ≤ {} rad/s", num(l.linear), num(l.angular)),
                    Level::Effort => format!("|τ| ≤ {} N·m", num(l.effort)),
                },
            ),
            kv("stale", self.stale.to_string()),
            kv("stale zeros", self.total.stale_zeros.to_string()),
            kv("refused messages", self.total.refused.to_string()),
        ];
        values.extend(self.by_reason.iter().map(|(k, n)| kv(k, n.to_string())));
        if let Some(r) = &self.last_refusal {
            values.push(kv("last refusal", r.clone()));
        }
        values.push(kv("clock resets", self.total.resets.to_string()));
        (self.steps, self.limited, self.refused) = (0, 0, 0);
        msg::DiagnosticArray {
            header: msg::Header { stamp, frame_id: String::new() },
            status: vec![msg::DiagnosticStatus { level, name: format!("{name}: tracking"), message, hardware_id: String::new(), values }],
        }
    }
}

/// Recent wheel speeds: (arrival, stamp, (φ̇_R, φ̇_L)).
type Wheels = std::collections::VecDeque<(i64, i64, Vector2<f64>)>;

/// Runs the `track` node until SIGINT/SIGTERM: a clean stop publishes a zero command.
pub fn track(mut node: RosNode, mut tracker: Tracker, opts: &TrackOptions) -> Result<TrackStats, NodeError> {
    let odom = node.subscription::<msg::Odometry>(&opts.odom_topic, opts.qos.clone())?;
    let joints =
        if opts.nu_from_joints { Some(node.subscription::<msg::JointState>(&opts.joint_states_topic, opts.qos.clone())?) } else { None };
    let start = match &opts.start_topic {
        Some(t) => Some(node.subscription::<msg::Empty>(t, reliable(10))?),
        None => None,
    };
    let b = &opts.bounds;
    let mut clock = NodeClock::new(&mut node, opts.use_sim_time, &opts.clock_topic, opts.max_clock_jump, b.accept_after)?;
    let cmd = match (tracker.level(), opts.stamped) {
        (Level::Velocity, false) => CmdPub::Twist(node.publisher(&opts.cmd_vel_topic, opts.qos.clone())?),
        (Level::Velocity, true) => CmdPub::Stamped(node.publisher(&opts.cmd_vel_topic, opts.qos.clone())?),
        (Level::Effort, _) => CmdPub::Effort(node.publisher(&opts.effort_topic, opts.qos.clone())?),
    };
    let diagnostics = node.publisher::<msg::DiagnosticArray>(&opts.diagnostics_topic, reliable(10))?;
    node.say(
        false,
        &format!(
            "tracking at up to {} Hz, {} on {}; odometry on {}{}; stale after {} s; health on {}",
            num(1.0 / tracker.period()),
            tracker.level().label(),
            cmd.topic(),
            odom.topic,
            joints.as_ref().map_or(String::new(), |j| format!(", wheel speeds on {}", j.topic)),
            num(opts.timeout),
            diagnostics.topic
        ),
    );
    let timeout_ns = (opts.timeout * 1e9).round() as i64;
    let period_ns = (tracker.period() * 1e9).round() as i64;
    let mut guard = OdomGuard::new(b.clone());
    let mut started = start.is_none();
    // The node's time of the last step: the watchdog judges what the controller used.
    let mut last_step: Option<i64> = None;
    let mut wheels = Wheels::new();
    let mut last_zero: Option<i64> = None;
    let mut clamping = false;
    let mut health = Health::default();
    let mut warnings = Warnings::new(1.0);
    let wall = Instant::now();
    let wall_ns = || wall.elapsed().as_nanos() as i64;
    let mut last_report = Instant::now();
    let mut clock_events = Vec::new();
    let stamp_now = |clock_now: Option<i64>| match (opts.use_sim_time, clock_now) {
        (true, Some(n)) => msg::Time::from_nanos(n),
        _ => msg::Time::from_nanos(system_ns()),
    };
    // A warning through the rate limit.
    let warn = |node: &RosNode, warnings: &mut Warnings, kind: &str, text: String| {
        if let Some(line) = warnings.warn(kind, text, wall_ns()) {
            node.say(true, &line);
        }
    };
    let result = loop {
        if node.stopping() {
            break Ok(());
        }
        node.wait(Duration::from_secs_f64((tracker.period() / 2.0).max(1e-4)));
        for line in warnings.due(wall_ns()) {
            node.say(true, &line);
        }
        // With simulated time there is no time before the first /clock (as in ROS): messages
        // wait in their queues until it comes, so that every arrival has a time.
        let now = clock.now_ns(&mut clock_events);
        let clock_topic = clock.topic().unwrap_or_default().to_string();
        for e in clock_events.drain(..) {
            match e {
                ClockEvent::Refused(r) => {
                    health.refuse(&clock_topic, &r);
                    warn(&node, &mut warnings, &format!("{clock_topic} ({})", r.reason.label()), format!("{clock_topic}: refused: {r}"));
                }
                ClockEvent::Jumped { from, to } => node.say(
                    true,
                    &format!(
                        "{clock_topic} jumped ahead from {} s to {} s and went on from there: taken",
                        num(from as f64 * 1e-9),
                        num(to as f64 * 1e-9)
                    ),
                ),
                ClockEvent::Reset { from, to } => {
                    node.say(
                        true,
                        &format!(
                            "{clock_topic} went back from {} s to {} s and went on from there: a simulator reset; zero published, \
                             tracking starts over (controller reset, reference time from the next odometry)",
                            num(from as f64 * 1e-9),
                            num(to as f64 * 1e-9)
                        ),
                    );
                    health.total.resets += 1;
                    tracker.restart();
                    guard.reset();
                    wheels.clear();
                    if let Err(e) = cmd.send(&tracker.zero(), msg::Time::from_nanos(to), opts) {
                        node.say(true, &e);
                    }
                    // The watchdog, if armed, counts from the reset.
                    last_step = last_step.map(|_| to);
                    last_zero = Some(to);
                }
                ClockEvent::Advanced => {}
            }
        }
        let Some(now) = now else { continue };
        let stamp_clock = clock.stamp_clock_ns(now);
        if let Some(s) = &start {
            if s.take().is_some() && !started {
                started = true;
                node.say(false, "start received: tracking from the next odometry message");
            }
        }
        let drain_joints = |wheels: &mut Wheels, health: &mut Health, warnings: &mut Warnings| {
            if let Some(j) = &joints {
                while let Some(m) = j.take() {
                    match guard::check_joints(b, &m, &opts.joints, &opts.model, stamp_clock) {
                        Ok((stamp, phi)) => {
                            wheels.push_back((now, stamp, phi));
                            if wheels.len() > 16 {
                                wheels.pop_front();
                            }
                        }
                        Err(r) => {
                            health.refuse(&j.topic, &r);
                            warn(
                                &node,
                                warnings,
                                &format!("{} ({})", j.topic, r.reason.label()),
                                format!("{}: message dropped: {r}", j.topic),
                            );
                        }
                    }
                }
            }
        };
        drain_joints(&mut wheels, &mut health, &mut warnings);
        let mut fault = None;
        while let Some(o) = odom.take() {
            if !started {
                continue;
            }
            let accepted = match guard.check(&o, stamp_clock, now) {
                Ok(a) => a,
                Err(r) => {
                    health.refuse(&odom.topic, &r);
                    warn(
                        &node,
                        &mut warnings,
                        &format!("{} ({})", odom.topic, r.reason.label()),
                        format!("{}: message dropped: {r}", odom.topic),
                    );
                    continue;
                }
            };
            if let Some(note) = &accepted.note {
                warn(&node, &mut warnings, &format!("{} (note)", odom.topic), format!("{}: {note}", odom.topic));
            }
            let stamp = o.header.stamp.nanos();
            let nu = if joints.is_some() {
                // The wheel speeds of the odometry's stamp (they may arrive just after it), else
                // the latest before it, else the latest; none fresh: no step.
                if !wheels.iter().any(|w| w.1 >= stamp) {
                    drain_joints(&mut wheels, &mut health, &mut warnings);
                }
                let pick =
                    wheels.iter().rev().find(|w| w.1 == stamp).or_else(|| wheels.iter().rev().find(|w| w.1 <= stamp)).or(wheels.back());
                match pick {
                    Some(&(at, _, phi)) if now - at <= timeout_ns => kinematics::body_velocity(&opts.model, phi),
                    _ => continue,
                }
            } else {
                accepted.nu
            };
            let m = Measurement { stamp_ns: accepted.stamp_ns, pose: accepted.pose, nu };
            match tracker.step(&m) {
                Ok(Some(out)) => {
                    health.total.steps += 1;
                    health.steps += 1;
                    last_step = Some(now);
                    if out.limited {
                        health.total.limited += 1;
                        health.limited += 1;
                        if !clamping {
                            let l = tracker.limits();
                            let bounds = match out.level {
                                Level::Velocity => format!("--max-linear {} m/s, --max-angular {} rad/s", num(l.linear), num(l.angular)),
                                Level::Effort => format!("--max-effort {} N·m", num(l.effort)),
                            };
                            warn(
                                &node,
                                &mut warnings,
                                "clamp",
                                format!(
                                    "command clamped at t = {} s to [{}, {}] ({bounds}); counted on {}",
                                    num(out.t),
                                    num(out.value[0]),
                                    num(out.value[1]),
                                    diagnostics.topic
                                ),
                            );
                        }
                    }
                    clamping = out.limited;
                    if let Err(e) = cmd.send(&out, o.header.stamp, opts) {
                        node.say(true, &e);
                    }
                    if health.stale {
                        node.say(false, "fresh data again: tracking");
                        health.stale = false;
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
        // No step on fresh data (or stale wheel speeds): zero, once per period, while it lasts.
        if started && last_step.is_some() {
            let step_age = last_step.map_or(i64::MAX, |t| now - t);
            let wheel_age = if joints.is_some() { wheels.back().map_or(i64::MAX, |w| now - w.0) } else { 0 };
            let age = step_age.max(wheel_age);
            if age > timeout_ns && last_zero.is_none_or(|z| now - z >= period_ns || now < z) {
                if !health.stale {
                    let what = if step_age >= wheel_age {
                        format!("no step on {} for {} s", odom.topic, num(age as f64 * 1e-9))
                    } else {
                        format!("{} is {} s old", joints.as_ref().map_or(&odom.topic, |j| &j.topic), num(age as f64 * 1e-9))
                    };
                    node.say(true, &format!("{what} (timeout {} s): publishing zero until fresh data come", num(opts.timeout)));
                    health.stale = true;
                }
                if let Err(e) = cmd.send(&tracker.zero(), stamp_now(Some(now)), opts) {
                    node.say(true, &e);
                }
                health.total.stale_zeros += 1;
                last_zero = Some(now);
            }
        }
        if last_report.elapsed() >= Duration::from_secs(1) {
            let seconds = last_report.elapsed().as_secs_f64();
            last_report = Instant::now();
            let report = health.report(node.name(), &tracker, &odom.topic, seconds, stamp_now(Some(now)));
            if let Err(e) = diagnostics.send(report) {
                node.say(true, &e);
            }
        }
    };
    // A clean stop, or a fault: zero, then a moment for the reliable writer to deliver it.
    let zero_stamp = stamp_now(clock.now_ns(&mut clock_events));
    if let Err(e) = cmd.send(&tracker.zero(), zero_stamp, opts) {
        node.say(true, &e);
    }
    std::thread::sleep(Duration::from_millis(200));
    for line in warnings.due(i64::MAX / 2) {
        node.say(true, &line);
    }
    let s = &health.total;
    match &result {
        Ok(()) => node.say(
            false,
            &format!(
                "stopped: published zero on {} ({} steps, {} clamped, {} stale zeros, {} messages refused, {} resets)",
                cmd.topic(),
                s.steps,
                s.limited,
                s.stale_zeros,
                s.refused,
                s.resets
            ),
        ),
        Err(e) => node.say(true, &format!("{e}: published zero on {}", cmd.topic())),
    }
    result.map(|()| health.total)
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
    warnings: Warnings,
}

impl Remote<'_> {
    /// Takes every command received; whether there was one. A command that is not finite ends
    /// the run as a fault that names it and its topic (a robot's drives given NaN do not model).
    fn drain(&mut self) -> bool {
        let mut got = false;
        let mut take = |r: &mut Self, c: Command, what: &str, values: &[f64], topic: &str| {
            if r.fault.is_none() && !values.iter().all(|v| v.is_finite()) {
                // Leaked once: the run stops at this fault.
                let cause = format!("{what} command {values:?} received on {topic} is not finite");
                r.fault = Some(Box::leak(cause.into_boxed_str()));
            }
            r.command = c;
            got = true;
        };
        if let Some(s) = self.cmd_vel.take() {
            while let Some(t) = s.take() {
                let v = [t.linear.x, t.angular.z];
                take(self, Command::Velocity(Vector2::from(v)), "velocity", &v, &s.topic);
            }
            self.cmd_vel = Some(s);
        }
        if let Some(s) = self.cmd_vel_stamped.take() {
            while let Some(t) = s.take() {
                let v = [t.twist.linear.x, t.twist.angular.z];
                take(self, Command::Velocity(Vector2::from(v)), "velocity", &v, &s.topic);
            }
            self.cmd_vel_stamped = Some(s);
        }
        while let Some(e) = self.effort.take() {
            match self.opts.joints.from_efforts(&e) {
                Some(tau) => {
                    let topic = self.effort.topic.clone();
                    take(self, Command::Torque(tau), "effort", &e.data, &topic);
                }
                None => {
                    let text = format!("{}: {} values, expected 2 ([left, right]): ignored", self.effort.topic, e.data.len());
                    if let Some(line) = self.warnings.warn("effort", text, self.wall_start.elapsed().as_nanos() as i64) {
                        self.node.say(true, &line);
                    }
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
            if self.fault.is_some() {
                // A command that is not finite: the run stops here (the run loop reads the fault).
                return Command::Torque(Vector2::zeros());
            }
            if self.drain() && self.fault.is_none() {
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
                    self.node.say(
                        true,
                        &format!("no command for the state at t = {} s in time: holding the last one (reported once)", num(input.t)),
                    );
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
    let mut setup = wmr_sim::build::setup(s).map_err(|e| NodeError::Input(e.to_string()))?;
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
        warnings: Warnings::new(1.0),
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
