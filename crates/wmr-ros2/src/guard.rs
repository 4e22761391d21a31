//! What the `track` node lets through to its controller (issue 26), without DDS: the checks on
//! odometry, joint states and `/clock`, and warnings that do not flood. docs/ros2.md §6.
//!
//! **Odometry** ([`OdomGuard::check`]) is refused, with a [`Rejection`] that names the field,
//! its value and what was expected, when
//!
//! - its frames are not the configured ones (`header.frame_id` ≠ `--odom-frame`,
//!   `child_frame_id` ≠ `--base-frame`);
//! - a number the node uses is not finite (position x, y, the quaternion, and the twist's
//!   `linear.x`, `angular.z` when the body velocity comes from it);
//! - the quaternion has (nearly) zero norm; any other is normalised before its yaw is taken
//!   (one within 10⁻⁹ of unit norm is used as it is);
//! - the twist is faster than `--max-speed` or `--max-yaw-rate`;
//! - the stamp is not a time (`nanosec` ≥ 10⁹), lies more than `--stamp-tolerance` ahead of
//!   the node's clock, is not after the last accepted stamp (stamps that go back or stand still),
//!   or advanced more than the tolerance further than the node's clock did since the last
//!   accepted message (a jump ahead on stamps that are not on the node's clock, such as a
//!   simulation's without `--use-sim-time`; a stream replayed faster than real time, a little
//!   ahead at each message, passes);
//! - the pose moved further from the last accepted one than `--max-pose-jump` m plus
//!   `--max-speed` × the time between their stamps, or turned more than `--max-heading-jump`
//!   rad plus `--max-yaw-rate` × that time (REP 105: the pose in `odom` is continuous).
//!
//! **Recovery.** A robot's clock that steps, or odometry that restarts elsewhere, is refused
//! until `--accept-after` N consecutive refused messages agree with each other (advancing
//! stamps, no jump between them): the last of them is then accepted as the new anchor, with a
//! note. The node's time base stays continuous: the stamps after such a step are shifted so that
//! the reference time advances by the node's clock across it ([`Accepted::stamp_ns`]). Refusals
//! for a frame, a non-finite value, a zero quaternion, a speed, a `nanosec` or a stamp ahead of
//! the node's clock are never recovered from this way, and they break a run of agreeing ones.
//!
//! **`/clock`** ([`SimClock`]): a value behind the latest, or more than `--max-clock-jump` s
//! ahead of it, is refused; when N consecutive ones agree with each other (advancing, no jump
//! between them) the clock takes them: a simulator reset when they are behind, a jump when ahead.

use crate::convert::{self, WheelJoints};
use crate::msg;
use crate::num;
use nalgebra::Vector2;
use wmr_core::kinematics::Pose;

/// The bounds `track` holds its input to (the options of the same names, docs/ros2.md §6).
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// `header.frame_id` of odometry (`--odom-frame`).
    pub odom_frame: String,
    /// `child_frame_id` of odometry (`--base-frame`).
    pub base_frame: String,
    /// Whether the body velocity comes from the odometry twist (then it is checked too).
    pub use_twist: bool,
    /// How far a stamp may lie ahead of the node's clock, or of the stream, s.
    pub stamp_tolerance: f64,
    /// The highest plausible speed, m/s.
    pub max_speed: f64,
    /// The highest plausible yaw rate, rad/s.
    pub max_yaw_rate: f64,
    /// The jump a position may make between two messages beyond `max_speed` × their interval, m.
    pub max_pose_jump: f64,
    /// The turn a heading may make between two messages beyond `max_yaw_rate` × their interval, rad.
    pub max_heading_jump: f64,
    /// Consecutive refused messages that agree with each other after which they are taken (≥ 2).
    pub accept_after: u32,
}

impl Bounds {
    /// The defaults of `track` for a control period `period` (s): the node's frames `odom` and
    /// `base_link`, a stamp tolerance of max(0.1 s, 2 periods), 5 m/s, 10 rad/s, 0.1 m, 0.5 rad, 10.
    pub fn defaults(period: f64) -> Self {
        Self {
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
            use_twist: true,
            stamp_tolerance: (2.0 * period).max(0.1),
            max_speed: 5.0,
            max_yaw_rate: 10.0,
            max_pose_jump: 0.1,
            max_heading_jump: 0.5,
            accept_after: 10,
        }
    }

    /// `stamp_tolerance`, ns.
    fn tolerance_ns(&self) -> i64 {
        (self.stamp_tolerance * 1e9).round() as i64
    }
}

/// A message's stamp (ns) if it is a time (`nanosec` below 10⁹) at most `--stamp-tolerance`
/// ahead of the node's clock `clock_ns` (on the stamps' time base): the check odometry and joint
/// states share.
fn stamp_on_clock(b: &Bounds, st: &msg::Time, clock_ns: i64) -> Result<i64, Rejection> {
    if st.nanosec >= 1_000_000_000 {
        return Err(reject(Reason::Stamp, "header.stamp.nanosec", st.nanosec.to_string(), "0 to 999999999"));
    }
    let stamp = st.nanos();
    if stamp > clock_ns.saturating_add(b.tolerance_ns()) {
        return Err(reject(
            Reason::Stamp,
            "header.stamp",
            format!("{} s, {} s ahead of this node's clock", secs(stamp), secs(stamp - clock_ns)),
            format!("at most --stamp-tolerance = {} s ahead (are the clocks synchronised?)", num(b.stamp_tolerance)),
        ));
    }
    Ok(stamp)
}

/// What is wrong with a message: a class, the field, its value and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct Rejection {
    /// The class (for counting and for rate-limited warnings).
    pub reason: Reason,
    /// The field, as ROS names it (`pose.pose.position.x`).
    pub field: String,
    /// Its value, in words.
    pub value: String,
    /// What was expected.
    pub expected: String,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}: expected {}", self.field, self.value, self.expected)
    }
}

/// The classes of [`Rejection`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reason {
    /// A frame id other than the configured one.
    Frame,
    /// A number that is not finite.
    NotFinite,
    /// A quaternion of zero norm.
    Quaternion,
    /// A speed beyond the bounds.
    Speed,
    /// A stamp that is not plausible.
    Stamp,
    /// A pose that jumped.
    Jump,
    /// A joint missing from a joint state.
    Joint,
    /// A `/clock` that went back or jumped ahead.
    Clock,
}

impl Reason {
    /// In one word.
    pub fn label(self) -> &'static str {
        match self {
            Reason::Frame => "frame",
            Reason::NotFinite => "not finite",
            Reason::Quaternion => "quaternion",
            Reason::Speed => "speed",
            Reason::Stamp => "stamp",
            Reason::Jump => "jump",
            Reason::Joint => "joint",
            Reason::Clock => "clock",
        }
    }

    /// Whether a run of agreeing messages refused for this reason may become the new anchor.
    fn recoverable(self) -> bool {
        matches!(self, Reason::Stamp | Reason::Jump)
    }
}

fn reject(reason: Reason, field: impl Into<String>, value: impl Into<String>, expected: impl Into<String>) -> Rejection {
    Rejection { reason, field: field.into(), value: value.into(), expected: expected.into() }
}

/// Seconds of a stamp in nanoseconds, for messages.
fn secs(ns: i64) -> String {
    num(ns as f64 * 1e-9)
}

/// An odometry message the controller may step on.
#[derive(Clone, Debug, PartialEq)]
pub struct Accepted {
    /// The stamp on the node's continuous time base, ns: the message's own, shifted by every
    /// clock step taken since the first message (zero shift until one is).
    pub stamp_ns: i64,
    /// Its pose (yaw of the normalised quaternion).
    pub pose: Pose,
    /// Its twist `(v, ω)`.
    pub nu: Vector2<f64>,
    /// Something to say about it (a normalised quaternion, a new anchor).
    pub note: Option<String>,
}

/// The last accepted message, or the last of a run of refused ones.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Anchor {
    stamp: i64,
    arrival: i64,
    /// `stamp − arrival`.
    lead: i64,
    pose: Pose,
}

/// Checks odometry against [`Bounds`] and what came before (module docs).
#[derive(Clone, Debug)]
pub struct OdomGuard {
    bounds: Bounds,
    last: Option<Anchor>,
    /// Added to stamps: the node's time base.
    shift: i64,
    last_mapped: i64,
    /// Refused messages that agree with each other, and how many.
    run: Option<(Anchor, u32)>,
}

impl OdomGuard {
    /// A guard with nothing accepted yet.
    pub fn new(bounds: Bounds) -> Self {
        Self { bounds, last: None, shift: 0, last_mapped: 0, run: None }
    }

    /// Its bounds.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// Forgets what came before (a simulator reset: the next message is the first).
    pub fn reset(&mut self) {
        *self = Self::new(self.bounds.clone());
    }

    fn tolerance_ns(&self) -> i64 {
        self.bounds.tolerance_ns()
    }

    /// Why `pose` at `stamp` cannot follow `a` (a jump), if it cannot.
    fn jump(&self, a: &Anchor, stamp: i64, pose: &Pose) -> Option<Rejection> {
        let b = &self.bounds;
        let dt = (stamp - a.stamp) as f64 * 1e-9;
        let dist = (pose.x - a.pose.x).hypot(pose.y - a.pose.y);
        let reach = b.max_pose_jump + b.max_speed * dt;
        if dist.is_nan() || dist > reach {
            return Some(reject(
                Reason::Jump,
                "pose.pose.position",
                format!(
                    "({}, {}), {} m from the last accepted ({}, {}) {} s before",
                    num(pose.x),
                    num(pose.y),
                    num(dist),
                    num(a.pose.x),
                    num(a.pose.y),
                    num(dt)
                ),
                format!("at most --max-pose-jump + --max-speed × {} s = {} m", num(dt), num(reach)),
            ));
        }
        let turn = wmr_core::angle::wrap_angle(pose.theta - a.pose.theta).abs();
        let reach = b.max_heading_jump + b.max_yaw_rate * dt;
        if turn > reach {
            return Some(reject(
                Reason::Jump,
                "pose.pose.orientation",
                format!("yaw {} rad, {} rad from the last accepted {} s before", num(pose.theta), num(turn), num(dt)),
                format!("at most --max-heading-jump + --max-yaw-rate × {} s = {} rad", num(dt), num(reach)),
            ));
        }
        None
    }

    /// Why a message stamped `stamp`, arriving with `lead = stamp − arrival`, cannot follow `a`.
    fn stamp_after(&self, a: &Anchor, stamp: i64, lead: i64) -> Option<Rejection> {
        if stamp <= a.stamp {
            return Some(reject(
                Reason::Stamp,
                "header.stamp",
                format!("{} s", secs(stamp)),
                format!("a stamp after the last accepted one, {} s", secs(a.stamp)),
            ));
        }
        if lead > a.lead + self.tolerance_ns() {
            return Some(reject(
                Reason::Stamp,
                "header.stamp",
                format!("{} s, {} s after the last accepted one", secs(stamp), secs(stamp - a.stamp)),
                format!(
                    "stamps that advance as this node's clock does (at most --stamp-tolerance = {} s more than it since the last accepted one)",
                    num(self.bounds.stamp_tolerance)
                ),
            ));
        }
        None
    }

    /// Checks one message. `clock_ns` is the node's clock on the stamps' time base (the system
    /// time, or `/clock`), `arrival_ns` the node's clock for intervals (monotonic, or `/clock`).
    pub fn check(&mut self, o: &msg::Odometry, clock_ns: i64, arrival_ns: i64) -> Result<Accepted, Rejection> {
        let r = self.check_inner(o, clock_ns, arrival_ns);
        if let Err(e) = &r {
            if !e.reason.recoverable() {
                self.run = None;
            }
        }
        r
    }

    fn check_inner(&mut self, o: &msg::Odometry, clock_ns: i64, arrival_ns: i64) -> Result<Accepted, Rejection> {
        let b = &self.bounds;
        if o.header.frame_id != b.odom_frame {
            return Err(reject(
                Reason::Frame,
                "header.frame_id",
                format!("{:?}", o.header.frame_id),
                format!("{:?} (--odom-frame)", b.odom_frame),
            ));
        }
        if o.child_frame_id != b.base_frame {
            return Err(reject(
                Reason::Frame,
                "child_frame_id",
                format!("{:?}", o.child_frame_id),
                format!("{:?} (--base-frame)", b.base_frame),
            ));
        }
        let p = &o.pose.pose;
        let (q, tw) = (&p.orientation, &o.twist.twist);
        let mut used = vec![
            ("pose.pose.position.x", p.position.x),
            ("pose.pose.position.y", p.position.y),
            ("pose.pose.orientation.x", q.x),
            ("pose.pose.orientation.y", q.y),
            ("pose.pose.orientation.z", q.z),
            ("pose.pose.orientation.w", q.w),
        ];
        if b.use_twist {
            used.extend([("twist.twist.linear.x", tw.linear.x), ("twist.twist.angular.z", tw.angular.z)]);
        }
        if let Some((field, v)) = used.into_iter().find(|(_, v)| !v.is_finite()) {
            return Err(reject(Reason::NotFinite, field, num(v), "a finite number"));
        }
        let (unit, norm) = normalise(q).ok_or_else(|| {
            reject(
                Reason::Quaternion,
                "pose.pose.orientation",
                format!("({}, {}, {}, {})", num(q.x), num(q.y), num(q.z), num(q.w)),
                "a rotation (a quaternion of nonzero norm)",
            )
        })?;
        let note = ((norm - 1.0).abs() > 1e-3).then(|| format!("pose.pose.orientation has norm {}: normalised", num(norm)));
        // A unit quaternion to rounding is used as it is (the same yaw, to the bit, as before).
        let unit = if (norm - 1.0).abs() <= 1e-9 { *q } else { unit };
        let pose = Pose::new(p.position.x, p.position.y, convert::yaw(&unit));
        let nu = convert::nu_of(o);
        if b.use_twist {
            speed_ok(b, "twist.twist", nu)?;
        }
        let stamp = stamp_on_clock(b, &o.header.stamp, clock_ns)?;
        let lead = stamp - arrival_ns;
        let Some(a) = self.last else {
            self.last = Some(Anchor { stamp, arrival: arrival_ns, lead, pose });
            self.last_mapped = stamp;
            return Ok(Accepted { stamp_ns: stamp, pose, nu, note });
        };
        let Some(rejection) = self.stamp_after(&a, stamp, lead).or_else(|| self.jump(&a, stamp, &pose)) else {
            self.run = None;
            self.last = Some(Anchor { stamp, arrival: arrival_ns, lead, pose });
            self.last_mapped = stamp + self.shift;
            return Ok(Accepted { stamp_ns: self.last_mapped, pose, nu, note });
        };
        // A run of refused messages that agree with each other.
        let this = Anchor { stamp, arrival: arrival_ns, lead, pose };
        let run = match self.run {
            Some((r, n)) if self.stamp_after(&r, stamp, lead).is_none() && self.jump(&r, stamp, &pose).is_none() => (this, n + 1),
            _ => (this, 1),
        };
        if run.1 < self.bounds.accept_after {
            self.run = Some(run);
            return Err(rejection);
        }
        // The new anchor: the time base goes on by the node's clock across the step.
        self.run = None;
        let mapped = self.last_mapped + (arrival_ns - a.arrival).max(1);
        self.shift = mapped - stamp;
        self.last_mapped = mapped;
        self.last = Some(run.0);
        let note = format!(
            "{} consecutive messages agreed with each other but not with the last accepted one ({rejection}): taking them from now on",
            run.1
        );
        Ok(Accepted { stamp_ns: mapped, pose, nu, note: Some(note) })
    }
}

/// The unit quaternion and the norm of `q`, unless its norm is (nearly) zero or not finite.
/// Scaled by its largest component first, so that neither tiny nor huge components over- or
/// underflow.
pub fn normalise(q: &msg::Quaternion) -> Option<(msg::Quaternion, f64)> {
    let m = q.x.abs().max(q.y.abs()).max(q.z.abs()).max(q.w.abs());
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    let (x, y, z, w) = (q.x / m, q.y / m, q.z / m, q.w / m);
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let norm = n * m;
    if !(norm >= 1e-6 && norm.is_finite()) {
        return None;
    }
    Some((msg::Quaternion { x: x / n, y: y / n, z: z / n, w: w / n }, norm))
}

fn speed_ok(b: &Bounds, field: &str, nu: Vector2<f64>) -> Result<(), Rejection> {
    let checks = [
        ("linear.x", nu[0], "|v| ≤ --max-speed", b.max_speed, "m/s"),
        ("angular.z", nu[1], "|ω| ≤ --max-yaw-rate", b.max_yaw_rate, "rad/s"),
    ];
    match checks.into_iter().find(|c| c.1.abs() > c.3) {
        Some((part, value, bound, max, unit)) => {
            Err(reject(Reason::Speed, format!("{field}.{part}"), num(value), format!("{bound} = {} {unit}", num(max))))
        }
        None => Ok(()),
    }
}

/// Checks a joint state: its stamp (a time, not ahead of the node's clock by more than the
/// tolerance), both wheels present with finite speeds, and the body velocity they give on
/// `model`'s geometry within the speed bounds. The stamp (ns) and the wheel speeds
/// `(φ̇_R, φ̇_L)`.
pub fn check_joints(
    b: &Bounds,
    j: &msg::JointState,
    joints: &WheelJoints,
    model: &wmr_core::params::RobotParams,
    clock_ns: i64,
) -> Result<(i64, Vector2<f64>), Rejection> {
    let stamp = stamp_on_clock(b, &j.header.stamp, clock_ns)?;
    let mut phi = Vector2::zeros();
    for (slot, name) in [(0, &joints.right), (1, &joints.left)] {
        let Some(i) = j.name.iter().position(|n| n == name) else {
            return Err(reject(Reason::Joint, "name", format!("{:?}", j.name), format!("the joints {:?} (--joints)", joints.names())));
        };
        let v = j.velocity.get(i).copied().ok_or_else(|| {
            reject(Reason::Joint, "velocity", format!("{} values", j.velocity.len()), format!("a velocity for {name:?} (index {i})"))
        })?;
        if !v.is_finite() {
            return Err(reject(Reason::NotFinite, format!("velocity[{i}] ({name})"), num(v), "a finite number"));
        }
        phi[slot] = v;
    }
    speed_ok(b, "velocity (as a body velocity)", wmr_core::kinematics::body_velocity(model, phi))?;
    Ok((stamp, phi))
}

/// What a `/clock` message did to [`SimClock`].
#[derive(Clone, Debug, PartialEq)]
pub enum ClockEvent {
    /// Taken: the clock stands at it.
    Advanced,
    /// Refused (the clock stays).
    Refused(Rejection),
    /// N agreeing values behind the latest: a simulator reset, from the old time to the new, ns.
    Reset {
        /// The clock before, ns.
        from: i64,
        /// The clock now, ns.
        to: i64,
    },
    /// N agreeing values further ahead than the bound: taken, from the old time to the new, ns.
    Jumped {
        /// The clock before, ns.
        from: i64,
        /// The clock now, ns.
        to: i64,
    },
}

/// The simulated clock of `--use-sim-time`: the latest plausible `/clock` (module docs).
#[derive(Clone, Debug)]
pub struct SimClock {
    latest: Option<i64>,
    max_jump_ns: i64,
    accept_after: u32,
    run: Option<(i64, u32)>,
}

impl SimClock {
    /// A clock with no time yet, refusing jumps ahead over `max_jump` s, taking `accept_after`
    /// agreeing values.
    pub fn new(max_jump: f64, accept_after: u32) -> Self {
        Self { latest: None, max_jump_ns: (max_jump * 1e9).round() as i64, accept_after, run: None }
    }

    /// The time, ns (none before the first `/clock`).
    pub fn now(&self) -> Option<i64> {
        self.latest
    }

    /// Takes one `/clock` value.
    pub fn update(&mut self, t: msg::Time) -> ClockEvent {
        if t.nanosec >= 1_000_000_000 {
            self.run = None;
            return ClockEvent::Refused(reject(Reason::Stamp, "clock.nanosec", t.nanosec.to_string(), "0 to 999999999"));
        }
        let t = t.nanos();
        let Some(l) = self.latest else {
            self.latest = Some(t);
            return ClockEvent::Advanced;
        };
        if t >= l && t - l <= self.max_jump_ns {
            self.latest = Some(t);
            self.run = None;
            return ClockEvent::Advanced;
        }
        let n = match self.run {
            Some((r, n)) if t > r && t - r <= self.max_jump_ns => n + 1,
            _ => 1,
        };
        if n >= self.accept_after {
            self.latest = Some(t);
            self.run = None;
            return if t < l { ClockEvent::Reset { from: l, to: t } } else { ClockEvent::Jumped { from: l, to: t } };
        }
        self.run = Some((t, n));
        let expected = format!(
            "a time from the latest ({} s) to --max-clock-jump = {} s after it (or {} such values in a row: a reset or a jump)",
            secs(l),
            num(self.max_jump_ns as f64 * 1e-9),
            self.accept_after
        );
        let value = if t < l {
            format!("{} s, {} s behind the latest", secs(t), secs(l - t))
        } else {
            format!("{} s, {} s ahead", secs(t), secs(t - l))
        };
        ClockEvent::Refused(reject(Reason::Clock, "clock", value, expected))
    }
}

/// Warnings that do not flood: the first of a kind is shown at once, the next ones within
/// `interval` are counted, and the count is shown (with the last of them) at most once per
/// interval ([`Warnings::due`]).
#[derive(Clone, Debug)]
pub struct Warnings {
    interval_ns: i64,
    kinds: Vec<(String, Slot)>,
}

#[derive(Clone, Debug)]
struct Slot {
    shown_at: i64,
    hidden: u64,
    last: String,
}

impl Warnings {
    /// At most one line per kind per `interval` s.
    pub fn new(interval: f64) -> Self {
        Self { interval_ns: (interval * 1e9).round() as i64, kinds: Vec::new() }
    }

    /// A warning of kind `kind` at `now_ns` (a monotonic clock): the line to show now, if any.
    pub fn warn(&mut self, kind: &str, text: String, now_ns: i64) -> Option<String> {
        let interval = self.interval_ns;
        match self.kinds.iter_mut().find(|(k, _)| k == kind) {
            Some((_, s)) if s.hidden > 0 || now_ns - s.shown_at < interval => {
                s.hidden += 1;
                s.last = text;
                None
            }
            Some((_, s)) => {
                s.shown_at = now_ns;
                Some(text)
            }
            None => {
                self.kinds.push((kind.into(), Slot { shown_at: now_ns, hidden: 0, last: String::new() }));
                Some(text)
            }
        }
    }

    /// The counts due at `now_ns`: one line per kind with warnings not shown, once its interval passed.
    pub fn due(&mut self, now_ns: i64) -> Vec<String> {
        let interval = self.interval_ns;
        let mut out = Vec::new();
        for (kind, s) in &mut self.kinds {
            if s.hidden > 0 && now_ns - s.shown_at >= interval {
                out.push(format!(
                    "{kind}: {} more like it in the last {} s; the last: {}",
                    s.hidden,
                    num((now_ns - s.shown_at) as f64 * 1e-9),
                    s.last
                ));
                s.hidden = 0;
                s.shown_at = now_ns;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;
    const BASE: i64 = 1_000 * 1_000 * MS;

    fn bounds() -> Bounds {
        Bounds::defaults(0.01)
    }

    /// Odometry at tick `k` of 10 ms, moving at 0.5 m/s along x.
    fn odom(k: i64) -> msg::Odometry {
        let t = msg::Time::from_nanos(BASE + k * 10 * MS);
        convert::odometry(t, "odom", "base_link", &Pose::new(0.005 * k as f64, 0.0, 0.1), Vector2::new(0.5, 0.0))
    }

    /// Feeds `msgs` (message, arrival in ticks) with the node's clock = the arrival: which were accepted.
    fn feed(g: &mut OdomGuard, msgs: &[(msg::Odometry, i64)]) -> Vec<bool> {
        msgs.iter().map(|(o, at)| g.check(o, BASE + at * 10 * MS, BASE + at * 10 * MS).is_ok()).collect()
    }

    #[test]
    fn issue26_a_future_stamp_is_refused_and_the_stream_goes_on() {
        let mut g = OdomGuard::new(bounds());
        let mut msgs: Vec<_> = (0..5).map(|k| (odom(k), k)).collect();
        let mut f = odom(5);
        f.header.stamp = msg::Time::from_nanos(f.header.stamp.nanos() + 3_000 * MS);
        msgs.push((f, 5));
        msgs.extend((5..20).map(|k| (odom(k), k)));
        let ok = feed(&mut g, &msgs);
        assert_eq!(ok.iter().filter(|a| !**a).count(), 1);
        assert!(!ok[5]);
        // With a clock: a stamp ahead of it is refused even as the first message.
        let mut g = OdomGuard::new(bounds());
        let e = g.check(&odom(0), BASE - 1_000 * MS, 0).unwrap_err();
        assert!(e.to_string().contains("ahead of this node's clock"), "{e}");
    }

    #[test]
    fn issue26_stamps_going_back_frozen_or_invalid_are_refused() {
        let mut g = OdomGuard::new(bounds());
        assert!(feed(&mut g, &[(odom(0), 0), (odom(1), 1)]).iter().all(|a| *a));
        let mut bad = odom(2);
        bad.header.stamp.nanosec = 4_000_000_000;
        for (o, field) in [(odom(1), "header.stamp"), (odom(0), "header.stamp"), (bad, "header.stamp.nanosec")] {
            let e = g.check(&o, BASE + 30 * MS, BASE + 30 * MS).unwrap_err();
            assert_eq!((e.reason, e.field.as_str()), (Reason::Stamp, field), "{e}");
        }
        // A flood of them, however long, is never taken: frozen stamps do not agree with each other.
        for k in 0..100 {
            assert!(g.check(&odom(1), BASE + (3 + k) * 10 * MS, BASE + (3 + k) * 10 * MS).is_err());
        }
        assert!(g.check(&odom(104), BASE + 104 * 10 * MS, BASE + 104 * 10 * MS).is_ok());
    }

    /// A robot clock that steps back 10 s for good: refused until N agree, then taken, with the
    /// time base going on by the node's clock (no step in the reference time).
    #[test]
    fn issue26_a_persistent_clock_step_is_taken_after_n_agreeing_messages() {
        let mut g = OdomGuard::new(bounds());
        let n = g.bounds().accept_after as i64;
        for k in 0..10 {
            assert!(g.check(&odom(k), BASE + k * 10 * MS, BASE + k * 10 * MS).is_ok());
        }
        let mut stepped = |k: i64| {
            let mut o = odom(k);
            o.header.stamp = msg::Time::from_nanos(o.header.stamp.nanos() - 10_000 * MS);
            g.check(&o, BASE + k * 10 * MS, BASE + k * 10 * MS)
        };
        for k in 10..10 + n - 1 {
            assert_eq!(stepped(k).unwrap_err().reason, Reason::Stamp);
        }
        let a = stepped(10 + n - 1).unwrap();
        assert!(a.note.as_deref().unwrap().contains("agreed"), "{a:?}");
        // On the node's time base the message is where the node's clock says: no jump of 10 s.
        assert_eq!(a.stamp_ns, BASE + (10 + n - 1) * 10 * MS);
        let b = stepped(10 + n).unwrap();
        assert_eq!(b.stamp_ns - a.stamp_ns, 10 * MS);
    }

    #[test]
    fn issue26_pose_jumps_are_refused_and_a_real_move_is_taken_after_n() {
        let mut g = OdomGuard::new(bounds());
        assert!(g.check(&odom(0), BASE, BASE).is_ok());
        let mut o = odom(1);
        o.pose.pose.position.y = 1e6;
        let e = g.check(&o, BASE + 10 * MS, BASE + 10 * MS).unwrap_err();
        assert_eq!((e.reason, e.field.as_str()), (Reason::Jump, "pose.pose.position"), "{e}");
        // Within the bound: 0.1 m + 5 m/s × 10 ms = 0.15 m.
        let mut o = odom(2);
        o.pose.pose.position.y = 0.14;
        assert!(g.check(&o, BASE + 20 * MS, BASE + 20 * MS).is_ok());
        // A heading glitch.
        let mut o = odom(3);
        o.pose.pose.orientation = convert::quaternion(2.0);
        assert_eq!(g.check(&o, BASE + 30 * MS, BASE + 30 * MS).unwrap_err().field, "pose.pose.orientation");
        // Odometry that restarts 5 m away, for good: taken at the N-th agreeing message.
        let n = g.bounds().accept_after as i64;
        let moved = |k: i64| {
            let mut o = odom(k);
            o.pose.pose.position.x += 5.0;
            o.pose.pose.position.y = 0.14;
            o
        };
        for k in 4..4 + n - 1 {
            assert!(g.check(&moved(k), BASE + k * 10 * MS, BASE + k * 10 * MS).is_err());
        }
        assert!(g.check(&moved(4 + n - 1), BASE + (3 + n) * 10 * MS, BASE + (3 + n) * 10 * MS).is_ok());
    }

    #[test]
    fn issue26_quaternions_are_normalised_and_zero_ones_refused() {
        let q45 = convert::quaternion(std::f64::consts::FRAC_PI_4);
        let twice = msg::Quaternion { x: 2.0 * q45.x, y: 2.0 * q45.y, z: 2.0 * q45.z, w: 2.0 * q45.w };
        // The formula of a unit quaternion on a norm-2 one: 93.5°, not 45°.
        assert!((convert::yaw(&twice).to_degrees() - 93.5).abs() < 0.1);
        let (u, n) = normalise(&twice).unwrap();
        assert!((n - 2.0).abs() < 1e-15 && (convert::yaw(&u) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        let mut o = odom(0);
        o.pose.pose.orientation = twice;
        let a = OdomGuard::new(bounds()).check(&o, BASE, BASE).unwrap();
        assert!((a.pose.theta - std::f64::consts::FRAC_PI_4).abs() < 1e-15 && a.note.is_some());
        for q in [(0.0, 0.0, 0.0, 0.0), (1e-300, 0.0, 0.0, 0.0)] {
            o.pose.pose.orientation = msg::Quaternion { x: q.0, y: q.1, z: q.2, w: q.3 };
            assert_eq!(OdomGuard::new(bounds()).check(&o, BASE, BASE).unwrap_err().reason, Reason::Quaternion);
        }
        // Huge components do not overflow.
        let (u, _) = normalise(&msg::Quaternion { x: 0.0, y: 0.0, z: 1e300, w: 1e300 }).unwrap();
        assert!((convert::yaw(&u) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    #[test]
    fn issue26_non_finite_values_and_frames_name_the_field() {
        type Edit = fn(&mut msg::Odometry);
        let cases: [(Edit, &str); 5] = [
            (|o| o.pose.pose.position.x = f64::NAN, "pose.pose.position.x"),
            (|o| o.pose.pose.orientation.w = f64::INFINITY, "pose.pose.orientation.w"),
            (|o| o.twist.twist.angular.z = f64::NAN, "twist.twist.angular.z"),
            (|o| o.header.frame_id = "map".into(), "header.frame_id"),
            (|o| o.child_frame_id = "camera_link".into(), "child_frame_id"),
        ];
        for (edit, field) in cases {
            let mut o = odom(0);
            edit(&mut o);
            let e = OdomGuard::new(bounds()).check(&o, BASE, BASE).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        let mut o = odom(0);
        o.twist.twist.linear.x = 1e6;
        assert_eq!(OdomGuard::new(bounds()).check(&o, BASE, BASE).unwrap_err().reason, Reason::Speed);
        // Without the twist in use, its values are not looked at.
        let mut o = odom(0);
        o.twist.twist.linear.x = f64::NAN;
        assert!(OdomGuard::new(Bounds { use_twist: false, ..bounds() }).check(&o, BASE, BASE).is_ok());
    }

    #[test]
    fn issue26_joint_states_are_checked() {
        let j = WheelJoints::default();
        let model = wmr_core::params::RobotParams::default();
        let good = j.joint_state(msg::Time::from_nanos(BASE), Vector2::zeros(), Vector2::new(1.0, 2.0), Vector2::zeros());
        assert_eq!(check_joints(&bounds(), &good, &j, &model, BASE).unwrap(), (BASE, Vector2::new(1.0, 2.0)));
        let mut nan = good.clone();
        nan.velocity[1] = f64::NAN;
        assert_eq!(check_joints(&bounds(), &nan, &j, &model, BASE).unwrap_err().field, "velocity[1] (right_wheel_joint)");
        let mut fast = good.clone();
        fast.velocity = vec![1e4, 1e4];
        assert_eq!(check_joints(&bounds(), &fast, &j, &model, BASE).unwrap_err().reason, Reason::Speed);
        let other = msg::JointState { name: vec!["a".into()], ..good };
        assert_eq!(check_joints(&bounds(), &other, &j, &model, BASE).unwrap_err().reason, Reason::Joint);
    }

    #[test]
    fn issue26_sim_clock_refuses_jumps_and_takes_resets_after_n() {
        let t = |s: f64| msg::Time::from_seconds(s);
        let mut c = SimClock::new(1.0, 10);
        assert_eq!(c.update(t(5.0)), ClockEvent::Advanced);
        assert!(matches!(c.update(t(3605.0)), ClockEvent::Refused(_)));
        assert!(matches!(c.update(t(0.0)), ClockEvent::Refused(_)));
        assert_eq!((c.update(t(5.01)), c.now()), (ClockEvent::Advanced, Some(5_010_000_000)));
        // A reset: ten values from 0 that agree.
        for k in 0..9 {
            assert!(matches!(c.update(t(k as f64 * 0.01)), ClockEvent::Refused(_)));
        }
        assert_eq!(c.update(t(0.09)), ClockEvent::Reset { from: 5_010_000_000, to: 90_000_000 });
        assert_eq!(c.now(), Some(90_000_000));
    }

    #[test]
    fn issue26_warnings_are_rate_limited() {
        let mut w = Warnings::new(1.0);
        let mut shown = 0;
        for k in 0..10_000i64 {
            let now = k * 250_000; // 4 kHz for 2.5 s
            shown += w.warn("/odom (stamp)", format!("message {k}"), now).is_some() as usize;
            shown += w.due(now).len();
        }
        assert_eq!(shown, 3, "the first, then a count once per second");
        let last = w.due(3_000_000_000);
        assert_eq!(last.len(), 1);
        assert!(last[0].contains("more like it") && last[0].contains("message 9999"), "{last:?}");
    }
}
