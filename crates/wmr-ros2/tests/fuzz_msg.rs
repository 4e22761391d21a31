//! Fuzz harness for what the ROS 2 nodes read off the wire (issue 26; docs/fuzzing.md, "ROS 2
//! messages"): the CDR decoders of every message type the nodes read, and the checks of the
//! `track` node's guard ([`wmr_ros2::guard`]) that stand between a decoded message and the
//! controller.
//!
//! - Decoders ([`msg::decode`] for Odometry, JointState, Float64MultiArray, Twist, TwistStamped,
//!   Clock, Empty, TFMessage and the diagnostic messages): random bytes, and valid encodings of
//!   random messages (NaN, ±∞, subnormal numbers, multi-byte strings, long sequences) mutated —
//!   cut, a length field set huge, bits flipped, NaN or ∞ written over a double — decoded as
//!   every type. No panic, and no more memory than a small multiple of the input's length (a
//!   counting allocator measures each decode's peak on its thread): a length prefix that
//!   declares 4·10⁹ elements must not allocate them. A valid encoding decodes and encodes back to
//!   the same bytes.
//! - The guard: odometry, joint states and `/clock` with arbitrary field values (non-finite,
//!   huge, tiny, zero quaternions, `nanosec` ≥ 10⁹, other frames) in arbitrary sequences with
//!   arbitrary clocks. No panic, and nothing accepted that is not finite or not plausible: every
//!   accepted odometry has finite values within the speed bounds, the configured frames, a valid
//!   stamp not ahead of the clock by more than the tolerance, a stamp on the node's time base
//!   after the last accepted one, and, unless it is a new anchor taken after N agreeing messages
//!   (it says so), a pose within the jump bound of the last accepted one.
//!
//! Cases per property: `WMR_FUZZ_CASES` (default 2000, CI's short run); seeds random per run,
//! `PROPTEST_RNG_SEED` fixes one. Failures are not persisted: each bug becomes a named test.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use wmr_ros2::convert::{self, WheelJoints};
use wmr_ros2::guard::{self, Bounds, ClockEvent, OdomGuard, SimClock};
use wmr_ros2::msg::{self, RosMessage};

// ---------------------------------------------------------------------------------------------
// A counting allocator: the peak of live bytes on the current thread.
// ---------------------------------------------------------------------------------------------

struct Counting;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn account(delta: isize) {
    let _ = LIVE.try_with(|l| {
        let v = l.get() + delta;
        l.set(v);
        let _ = PEAK.try_with(|p| p.set(p.get().max(v)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            account(l.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        account(-(l.size() as isize));
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            account(new as isize - l.size() as isize);
        }
        q
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Runs `f`; the most memory it held at once beyond what was live before, bytes.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let r = f();
    (r, (PEAK.with(Cell::get) - base).max(0) as usize)
}

// ---------------------------------------------------------------------------------------------
// Set-up
// ---------------------------------------------------------------------------------------------

const DEFAULT_CASES: u32 = 2000;

fn config(scale: f64) -> Config {
    let n = std::env::var("WMR_FUZZ_CASES").ok().and_then(|s| s.trim().parse::<u32>().ok()).unwrap_or(DEFAULT_CASES);
    Config { cases: ((n as f64 * scale).round() as u32).max(1), failure_persistence: None, max_shrink_iters: 2048, ..Config::default() }
}

fn no_panic<T>(what: &str, input: &dyn std::fmt::Debug, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(non-string panic payload)".into());
        TestCaseError::fail(format!("{what} panicked: {msg}\n  input: {input:?}"))
    })
}

/// The memory a decode may hold: a small multiple of its input (a `Vec<String>` of empty
/// strings holds 24 bytes per 4 input bytes, twice that while it grows), plus a constant.
fn allowed(len: usize) -> usize {
    16 * len + 16 * 1024
}

/// Decodes `bytes` as `M`: no panic, bounded memory; whether it decoded.
fn decode_one<M: RosMessage>(bytes: &[u8]) -> Result<bool, TestCaseError> {
    let (r, peak) = no_panic(&format!("decode::<{}>", M::ros_type_name()), &bytes, || peak_of(|| msg::decode::<M>(bytes).is_ok()))?;
    if peak > allowed(bytes.len()) {
        return Err(TestCaseError::fail(format!(
            "decode::<{}> of {} bytes held {peak} bytes at once\n  input: {bytes:?}",
            M::ros_type_name(),
            bytes.len()
        )));
    }
    Ok(r)
}

/// Decodes `bytes` as every type the nodes read.
fn decode_all(bytes: &[u8]) -> Result<(), TestCaseError> {
    decode_one::<msg::Odometry>(bytes)?;
    decode_one::<msg::JointState>(bytes)?;
    decode_one::<msg::Float64MultiArray>(bytes)?;
    decode_one::<msg::Twist>(bytes)?;
    decode_one::<msg::TwistStamped>(bytes)?;
    decode_one::<msg::Clock>(bytes)?;
    decode_one::<msg::Empty>(bytes)?;
    decode_one::<msg::TfMessage>(bytes)?;
    decode_one::<msg::DiagnosticArray>(bytes)?;
    decode_one::<msg::DiagnosticStatus>(bytes)?;
    decode_one::<msg::KeyValue>(bytes)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------------

fn f64s() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![
            0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 5e-324, 1e300, -1e300, 1e6, 1e-300,
        ]),
    ]
}

fn strings() -> impl Strategy<Value = String> {
    let chars = prop_oneof![
        4 => prop::sample::select(vec!['o', 'd', 'm', '_', '/', 'a', 'b', 'l', 'k', 'i', 'n', 'e']),
        1 => prop::sample::select(vec!['é', '日', '本', '🚀', '\0', '\n', '"']),
        1 => any::<char>(),
    ];
    prop::collection::vec(chars, 0..12).prop_map(String::from_iter)
}

fn times() -> impl Strategy<Value = msg::Time> {
    prop_oneof![
        3 => (0..1_000i32, 0..1_000_000_000u32).prop_map(|(sec, nanosec)| msg::Time { sec, nanosec }),
        1 => (any::<i32>(), any::<u32>()).prop_map(|(sec, nanosec)| msg::Time { sec, nanosec }),
    ]
}

fn header() -> impl Strategy<Value = msg::Header> {
    (times(), strings()).prop_map(|(stamp, frame_id)| msg::Header { stamp, frame_id })
}

fn vec3() -> impl Strategy<Value = msg::Vector3> {
    (f64s(), f64s(), f64s()).prop_map(|(x, y, z)| msg::Vector3 { x, y, z })
}

fn quaternion() -> impl Strategy<Value = msg::Quaternion> {
    prop_oneof![
        3 => (-4.0..4.0f64).prop_map(convert::quaternion),
        1 => (f64s(), f64s(), f64s(), f64s()).prop_map(|(x, y, z, w)| msg::Quaternion { x, y, z, w }),
        1 => Just(msg::Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }),
    ]
}

fn twist() -> impl Strategy<Value = msg::Twist> {
    (vec3(), vec3()).prop_map(|(linear, angular)| msg::Twist { linear, angular })
}

fn covariance() -> impl Strategy<Value = [[f64; 6]; 6]> {
    prop::collection::vec(f64s(), 36).prop_map(|v| std::array::from_fn(|i| std::array::from_fn(|j| v[6 * i + j])))
}

fn odometry() -> impl Strategy<Value = msg::Odometry> {
    (header(), strings(), vec3(), quaternion(), covariance(), twist(), covariance()).prop_map(
        |(header, child_frame_id, p, q, pc, t, tc)| msg::Odometry {
            header,
            child_frame_id,
            pose: msg::PoseWithCovariance {
                pose: msg::Pose { position: msg::Point { x: p.x, y: p.y, z: p.z }, orientation: q },
                covariance: pc,
            },
            twist: msg::TwistWithCovariance { twist: t, covariance: tc },
        },
    )
}

fn doubles(max: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(f64s(), 0..max)
}

fn joint_state() -> impl Strategy<Value = msg::JointState> {
    let names = prop_oneof![
        2 => Just(vec!["left_wheel_joint".to_string(), "right_wheel_joint".to_string()]),
        1 => Just(vec!["right_wheel_joint".to_string(), "left_wheel_joint".to_string(), "caster".to_string()]),
        1 => prop::collection::vec(strings(), 0..5),
    ];
    (header(), names, doubles(5), doubles(5), doubles(5)).prop_map(|(header, name, position, velocity, effort)| msg::JointState {
        header,
        name,
        position,
        velocity,
        effort,
    })
}

fn multi_array() -> impl Strategy<Value = msg::Float64MultiArray> {
    let dim = (strings(), any::<u32>(), any::<u32>()).prop_map(|(label, size, stride)| msg::MultiArrayDimension { label, size, stride });
    (prop::collection::vec(dim, 0..3), prop_oneof![Just(0u32), any::<u32>()], doubles(40))
        .prop_map(|(dim, data_offset, data)| msg::Float64MultiArray { layout: msg::MultiArrayLayout { dim, data_offset }, data })
}

fn diagnostics() -> impl Strategy<Value = msg::DiagnosticArray> {
    let kv = (strings(), strings()).prop_map(|(key, value)| msg::KeyValue { key, value });
    let status = (any::<u8>(), strings(), strings(), strings(), prop::collection::vec(kv, 0..4))
        .prop_map(|(level, name, message, hardware_id, values)| msg::DiagnosticStatus { level, name, message, hardware_id, values });
    (header(), prop::collection::vec(status, 0..3)).prop_map(|(header, status)| msg::DiagnosticArray { header, status })
}

/// A valid encoding of a random message of one of the types the nodes read (and its type's name).
fn encoded() -> impl Strategy<Value = (&'static str, Vec<u8>)> {
    let tf = (header(), strings(), vec3(), quaternion()).prop_map(|(header, child_frame_id, translation, rotation)| msg::TfMessage {
        transforms: vec![msg::TransformStamped { header, child_frame_id, transform: msg::Transform { translation, rotation } }],
    });
    prop_oneof![
        odometry().prop_map(|m| ("Odometry", msg::encode(&m))),
        joint_state().prop_map(|m| ("JointState", msg::encode(&m))),
        multi_array().prop_map(|m| ("Float64MultiArray", msg::encode(&m))),
        twist().prop_map(|m| ("Twist", msg::encode(&m))),
        (header(), twist()).prop_map(|(header, twist)| ("TwistStamped", msg::encode(&msg::TwistStamped { header, twist }))),
        times().prop_map(|clock| ("Clock", msg::encode(&msg::Clock { clock }))),
        any::<u8>().prop_map(|b| ("Empty", msg::encode(&msg::Empty { structure_needs_at_least_one_member: b }))),
        tf.prop_map(|m| ("TFMessage", msg::encode(&m))),
        diagnostics().prop_map(|m| ("DiagnosticArray", msg::encode(&m))),
    ]
}

/// One edit of an encoding.
#[derive(Clone, Debug)]
enum Mutation {
    /// Cut to this fraction of its length.
    Cut(f64),
    /// A u32 at this (4-aligned, as CDR lengths are) fraction of the length set to this value.
    Length(f64, u32),
    /// One bit flipped.
    Flip(f64, u8),
    /// A double (8-aligned in the body) overwritten with this value.
    Double(f64, f64),
    /// The encapsulation header replaced.
    Header([u8; 4]),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let huge = prop::sample::select(vec![u32::MAX, u32::MAX - 3, 0x7fff_ffff, 0x1000_0000, 1 << 20, 65_537, 0]);
    prop_oneof![
        (0.0..1.0f64).prop_map(Mutation::Cut),
        (0.0..1.0f64, huge).prop_map(|(at, v)| Mutation::Length(at, v)),
        (0.0..1.0f64, 0..8u8).prop_map(|(at, bit)| Mutation::Flip(at, bit)),
        (0.0..1.0f64, prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -0.0, 5e-324]))
            .prop_map(|(at, v)| Mutation::Double(at, v)),
        prop::array::uniform4(any::<u8>()).prop_map(Mutation::Header),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let at = |f: f64, align: usize, width: usize| -> Option<usize> {
        let body = bytes.len().checked_sub(4 + width)?;
        let i = ((f * (body + 1) as f64) as usize).min(body) / align * align;
        Some(4 + i)
    };
    match *m {
        Mutation::Cut(f) => bytes.truncate((f * bytes.len() as f64) as usize),
        Mutation::Length(f, v) => {
            if let Some(i) = at(f, 4, 4) {
                bytes[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        Mutation::Flip(f, bit) => {
            if !bytes.is_empty() {
                let i = ((f * bytes.len() as f64) as usize).min(bytes.len() - 1);
                bytes[i] ^= 1 << bit;
            }
        }
        Mutation::Double(f, v) => {
            if let Some(i) = at(f, 8, 8) {
                bytes[i..i + 8].copy_from_slice(&v.to_le_bytes());
            }
        }
        Mutation::Header(h) => {
            if bytes.len() >= 4 {
                bytes[..4].copy_from_slice(&h);
            }
        }
    }
}

/// A valid encoding decodes as its own type and encodes back to the same bytes.
fn round_trips(name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    fn back<M: RosMessage>(bytes: &[u8]) -> Option<Vec<u8>> {
        msg::decode::<M>(bytes).ok().map(|m| msg::encode(&m))
    }
    let again = match name {
        "Odometry" => back::<msg::Odometry>(bytes),
        "JointState" => back::<msg::JointState>(bytes),
        "Float64MultiArray" => back::<msg::Float64MultiArray>(bytes),
        "Twist" => back::<msg::Twist>(bytes),
        "TwistStamped" => back::<msg::TwistStamped>(bytes),
        "Clock" => back::<msg::Clock>(bytes),
        "Empty" => back::<msg::Empty>(bytes),
        "TFMessage" => back::<msg::TfMessage>(bytes),
        "DiagnosticArray" => back::<msg::DiagnosticArray>(bytes),
        _ => unreachable!("{name}"),
    };
    prop_assert_eq!(again.as_deref(), Some(bytes), "{} does not decode and encode back to its bytes", name);
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The guard
// ---------------------------------------------------------------------------------------------

/// The guard's bounds for the fuzzed sequences: small tolerances, so that they are reached.
fn bounds() -> Bounds {
    Bounds { accept_after: 3, ..Bounds::defaults(0.01) }
}

/// One odometry message of a sequence: mostly near a moving robot, often edited to garbage.
fn odometry_case() -> impl Strategy<Value = (msg::Odometry, i64, i64)> {
    let frames = prop_oneof![8 => Just(("odom".to_string(), "base_link".to_string())), 1 => (strings(), strings())];
    let sane_stamp = (0..2_000i64).prop_map(|k| msg::Time::from_nanos(1_000_000_000 + k * 5_000_000));
    let stamp = prop_oneof![6 => sane_stamp, 1 => times()];
    let position = prop_oneof![6 => (-2.0..2.0f64, -2.0..2.0f64), 1 => (f64s(), f64s())];
    let nu = prop_oneof![6 => (-1.0..1.0f64, -2.0..2.0f64), 1 => (f64s(), f64s())];
    // The node's clocks: the stamps' (around the sane stamps, or anywhere) and arrivals.
    let clocks = prop_oneof![4 => (0..12_000_000_000i64, 0..12_000_000_000i64), 1 => (any::<i64>(), any::<i64>())];
    (frames, stamp, position, quaternion(), nu, clocks).prop_map(|((frame, child), stamp, (x, y), q, (v, w), (clock, arrival))| {
        let mut o = convert::odometry(stamp, &frame, &child, &wmr_core::kinematics::Pose::new(0.0, 0.0, 0.0), nalgebra::Vector2::new(v, w));
        o.pose.pose.position.x = x;
        o.pose.pose.position.y = y;
        o.pose.pose.orientation = q;
        (o, clock, arrival)
    })
}

/// Checks a sequence through one guard: what it accepts is finite and plausible.
fn check_guard(seq: &[(msg::Odometry, i64, i64)]) -> Result<(), TestCaseError> {
    let b = bounds();
    let mut g = OdomGuard::new(b.clone());
    let mut last: Option<(i64, i64, wmr_core::kinematics::Pose)> = None;
    for (i, (o, clock, arrival)) in seq.iter().enumerate() {
        let r = no_panic("OdomGuard::check", &(i, o, clock, arrival), || g.check(o, *clock, *arrival))?;
        let Ok(a) = r else { continue };
        let what = || format!("accepted message {i}: {o:?} (clock {clock}, arrival {arrival}) as {a:?}");
        prop_assert!(o.header.frame_id == b.odom_frame && o.child_frame_id == b.base_frame, "{}", what());
        prop_assert!(a.pose.x.is_finite() && a.pose.y.is_finite() && a.pose.theta.is_finite(), "{}", what());
        prop_assert!(a.pose.theta.abs() <= std::f64::consts::PI, "{}", what());
        prop_assert!(a.nu.iter().all(|x| x.is_finite()), "{}", what());
        prop_assert!(a.nu[0].abs() <= b.max_speed && a.nu[1].abs() <= b.max_yaw_rate, "{}", what());
        prop_assert!(o.header.stamp.nanosec < 1_000_000_000, "{}", what());
        let stamp = o.header.stamp.nanos();
        prop_assert!(stamp as i128 <= *clock as i128 + (b.stamp_tolerance * 1e9) as i128, "{}", what());
        if let Some((raw, mapped, pose)) = last {
            prop_assert!(a.stamp_ns > mapped, "{}: not after the last accepted one on the node's time base", what());
            if a.note.as_deref().is_none_or(|n| !n.contains("agreed")) {
                let dt = (stamp - raw) as f64 * 1e-9;
                prop_assert!(stamp > raw, "{}", what());
                let dist = (a.pose.x - pose.x).hypot(a.pose.y - pose.y);
                prop_assert!(dist <= b.max_pose_jump + b.max_speed * dt + 1e-9, "{}: jumped {} m", what(), dist);
            }
        }
        last = Some((stamp, a.stamp_ns, a.pose));
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Random bytes, with or without a valid encapsulation header, as every type.
    #[test]
    fn decode_arbitrary_bytes(header in prop::sample::select(vec![vec![], vec![0u8, 1, 0, 0], vec![0u8, 0, 0, 0]]),
                              body in prop::collection::vec(any::<u8>(), 0..1024)) {
        let mut bytes = header;
        bytes.extend(body);
        decode_all(&bytes)?;
    }

    /// Valid encodings of random messages round-trip; mutated ones never panic nor allocate
    /// what a length field declares.
    #[test]
    fn decode_mutated_encodings((name, bytes) in encoded(), edits in prop::collection::vec(mutation(), 0..4)) {
        round_trips(name, &bytes)?;
        let mut m = bytes.clone();
        for e in &edits {
            apply(&mut m, e);
        }
        decode_all(&m)?;
    }

    /// A length prefix declaring up to 4·10⁹ elements at any sequence or string of a message.
    #[test]
    fn decode_huge_declared_lengths((_, bytes) in encoded(), at in 0..64usize, v in prop::sample::select(vec![u32::MAX, 0x8000_0000, 0x4000_0000, 1 << 24])) {
        // Every 4-aligned u32 of the body, one at a time (lengths sit at 4-aligned offsets).
        let i = 4 + (at * 4) % bytes.len().saturating_sub(7).max(1);
        let mut m = bytes.clone();
        if i + 4 <= m.len() {
            m[i..i + 4].copy_from_slice(&v.to_le_bytes());
        }
        decode_all(&m)?;
    }

    /// Sequences of odometry with arbitrary values and clocks: the guard never panics and never
    /// accepts what is not finite or plausible.
    #[test]
    fn guard_accepts_only_plausible_odometry(seq in prop::collection::vec(odometry_case(), 1..40)) {
        check_guard(&seq)?;
    }

    /// Joint states with arbitrary values: accepted ones have both wheels, finite speeds within
    /// the bounds, and a valid stamp.
    #[test]
    fn guard_accepts_only_plausible_joint_states(j in joint_state(), clock in any::<i64>()) {
        let b = bounds();
        let model = wmr_core::params::RobotParams::default();
        let r = no_panic("check_joints", &j, || guard::check_joints(&b, &j, &WheelJoints::default(), &model, clock))?;
        if let Ok((stamp, phi)) = r {
            prop_assert!(phi.iter().all(|x| x.is_finite()) && j.header.stamp.nanosec < 1_000_000_000, "{j:?}");
            prop_assert_eq!(stamp, j.header.stamp.nanos());
            let nu = wmr_core::kinematics::body_velocity(&model, phi);
            prop_assert!(nu[0].abs() <= b.max_speed && nu[1].abs() <= b.max_yaw_rate, "{j:?}: {nu:?}");
        }
    }

    /// `/clock` values in any order: the clock moves only by a bounded step, or by a reset or
    /// jump that N agreeing values announced.
    #[test]
    fn sim_clock_moves_only_by_bounded_steps_or_announced_resets(ts in prop::collection::vec(times(), 1..60)) {
        let mut c = SimClock::new(1.0, 3);
        for t in &ts {
            let before = c.now();
            let e = no_panic("SimClock::update", t, || c.update(*t))?;
            let after = c.now();
            match (&e, before, after) {
                (ClockEvent::Advanced, Some(b), Some(a)) => prop_assert!(a >= b && a - b <= 1_000_000_000, "{b} -> {a}"),
                (ClockEvent::Refused(_), b, a) => prop_assert_eq!(b, a),
                (ClockEvent::Reset { from, to }, Some(b), Some(a)) => prop_assert!(*from == b && *to == a && a < b),
                (ClockEvent::Jumped { from, to }, Some(b), Some(a)) => prop_assert!(*from == b && *to == a && a > b),
                (ClockEvent::Advanced, None, Some(_)) => {}
                other => prop_assert!(false, "{other:?}"),
            }
            if after != before {
                prop_assert!(t.nanosec < 1_000_000_000);
            }
        }
    }
}
