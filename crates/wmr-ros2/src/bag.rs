//! rosbag2 files in MCAP format (rosbag2's default storage since Iron) as logged runs for
//! `wmr train --bag` and `wmr identify --bag`: the same rows (`t, v, ω, τ_R, τ_L` at every
//! control tick) that a CSV log of `wmr run` gives, under the same rules.
//!
//! **Rows.** Each message of the *velocity* topic is a tick: `/odom` (`nav_msgs/Odometry`, its
//! twist) by default, or `/joint_states` (`sensor_msgs/JointState`, the wheel speeds through
//! the nominal geometry, MODEL S-2) with [`VelocitySource::JointStates`]. Its time is the
//! header stamp, relative to the first tick's (stamps must increase). The
//! torque of the tick, held over the period that starts there:
//! - [`TorqueSource::EffortTopic`] (default): the first effort command
//!   (`std_msgs/Float64MultiArray`, `[left, right]` as ros2_control's
//!   `JointGroupEffortController` takes them) logged after the tick's message and before the next
//!   tick's — the command that answered that state; a tick that none answered keeps the
//!   previous command (ros2_control holds the last one); ticks before the first command are
//!   dropped.
//! - [`TorqueSource::JointStates`]: the `effort` of the next `/joint_states` logged after the
//!   tick's message (a robot driven by `/cmd_vel` whose hardware interface reports measured
//!   efforts: a state reports the effort that acted up to it, as `wmr-ros2 sim` publishes it).
//!   The last tick has no such report and is dropped.
//!
//! Messages must be CDR (`message_encoding = "cdr"`), as rosbag2 writes them; compressed chunks
//! need the crate feature `zstd` (a C build) — or record with `--storage-preset-profile
//! fastwrite`, which writes none.

use crate::convert::WheelJoints;
use crate::msg::{self, RosMessage};
use nalgebra::Vector2;
use std::path::Path;
use wmr_core::params::RobotParams;
use wmr_sim::error::{InputError, InputIssue};
use wmr_sim::log::LogRow;

/// Where a tick's body velocity comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocitySource {
    /// The odometry twist.
    #[default]
    Odometry,
    /// The wheel speeds of the joint states (nominal geometry).
    JointStates,
}

/// Where a tick's torques come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TorqueSource {
    /// The effort commands.
    #[default]
    EffortTopic,
    /// The joint states' efforts.
    JointStates,
}

/// The topics of a bag and how to read them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagTopics {
    /// Odometry topic.
    pub odom: String,
    /// Joint states topic.
    pub joint_states: String,
    /// Effort command topic.
    pub effort: String,
    /// The wheel joints.
    pub joints: WheelJoints,
    /// Velocity source.
    pub velocity: VelocitySource,
    /// Torque source.
    pub torque: TorqueSource,
}

impl Default for BagTopics {
    fn default() -> Self {
        Self {
            odom: "/odom".into(),
            joint_states: "/joint_states".into(),
            effort: "/effort_controller/commands".into(),
            joints: WheelJoints::default(),
            velocity: VelocitySource::default(),
            torque: TorqueSource::default(),
        }
    }
}

fn issue(file: &str, key: String, value: Option<String>, expected: String) -> InputError {
    InputError::one(file, InputIssue { key, value, expected, line: None })
}

enum Event {
    Tick { stamp_ns: i64, nu: Vector2<f64> },
    Effort(Vector2<f64>),
    JointEffort(Vector2<f64>),
}

/// Reads a bag's ticks as log rows (`t`, `nu`, `torque`; the rest default), in tick order.
pub fn read_training_rows(path: &Path, topics: &BagTopics, geometry: &RobotParams) -> Result<Vec<LogRow>, InputError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| InputError::io(path, e))?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| mcap_error(&file, e))?;
    let (vel_topic, vel_type) = match topics.velocity {
        VelocitySource::Odometry => (topics.odom.as_str(), msg::Odometry::ros_type_name()),
        VelocitySource::JointStates => (topics.joint_states.as_str(), msg::JointState::ros_type_name()),
    };
    let mut events: Vec<(u64, usize, Event)> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    let mut counts = [0usize; 3];
    for (i, m) in stream.enumerate() {
        let m = m.map_err(|e| mcap_error(&file, e))?;
        let topic = m.channel.topic.as_str();
        if !seen.iter().any(|s| s == topic) {
            seen.push(topic.to_string());
        }
        let wanted_joint_efforts = topics.torque == TorqueSource::JointStates && topic == topics.joint_states;
        if topic != vel_topic && topic != topics.effort && !wanted_joint_efforts {
            continue;
        }
        let index = counts_index(&counts, topic, vel_topic, &topics.effort);
        let key = |what: &str| format!("{topic} message {index}{what}");
        if m.channel.message_encoding != "cdr" {
            return Err(issue(
                &file,
                key(" encoding"),
                Some(format!("\"{}\"", m.channel.message_encoding)),
                "\"cdr\" (rosbag2's encoding)".into(),
            ));
        }
        let schema = m.channel.schema.as_ref().map(|s| s.name.clone());
        let check_type = |expected: String| -> Result<(), InputError> {
            match &schema {
                Some(s) if *s != expected => {
                    Err(issue(&file, format!("{topic} type"), Some(format!("\"{s}\"")), format!("\"{expected}\"")))
                }
                _ => Ok(()),
            }
        };
        let decode_err = |e: msg::CdrError| issue(&file, key(""), None, format!("a CDR-encoded message of its type ({e})"));
        let finite = |name: &str, v: Vector2<f64>| -> Result<Vector2<f64>, InputError> {
            match v.iter().find(|x| !x.is_finite()) {
                Some(bad) => Err(issue(&file, key(&format!(" {name}")), Some(bad.to_string()), "a finite number".into())),
                None => Ok(v),
            }
        };
        // `velocity` or `effort` of the two wheel joints, by name.
        let joint = |j: &msg::JointState, field: &str| -> Result<Vector2<f64>, InputError> {
            let values = if field == "velocity" { &j.velocity } else { &j.effort };
            let v = topics.joints.pick(j, values).ok_or_else(|| {
                issue(
                    &file,
                    key(&format!(" {field}")),
                    Some(format!("names {:?}, {} {field} values", j.name, values.len())),
                    format!("a {field} for each of the joints {:?}", topics.joints.names()),
                )
            })?;
            finite(field, v)
        };
        if topic == vel_topic {
            check_type(vel_type.clone())?;
            let (stamp, nu) = match topics.velocity {
                VelocitySource::Odometry => {
                    let o: msg::Odometry = msg::decode(&m.data).map_err(decode_err)?;
                    (o.header.stamp.nanos(), finite("twist", crate::convert::nu_of(&o))?)
                }
                VelocitySource::JointStates => {
                    let j: msg::JointState = msg::decode(&m.data).map_err(decode_err)?;
                    (j.header.stamp.nanos(), wmr_core::kinematics::body_velocity(geometry, joint(&j, "velocity")?))
                }
            };
            events.push((m.log_time, i, Event::Tick { stamp_ns: stamp, nu }));
            counts[0] += 1;
        }
        if topic == topics.effort && topics.torque == TorqueSource::EffortTopic {
            check_type(msg::Float64MultiArray::ros_type_name())?;
            let e: msg::Float64MultiArray = msg::decode(&m.data).map_err(decode_err)?;
            let tau = topics
                .joints
                .from_efforts(&e)
                .ok_or_else(|| issue(&file, key(" data"), Some(format!("{:?}", e.data)), "two efforts, [left, right]".into()))?;
            events.push((m.log_time, i, Event::Effort(finite("data", tau)?)));
            counts[1] += 1;
        }
        if wanted_joint_efforts {
            check_type(msg::JointState::ros_type_name())?;
            let j: msg::JointState = msg::decode(&m.data).map_err(decode_err)?;
            // Sorted before a tick of the same message: a state's effort answers the tick before.
            events.push((m.log_time, i, Event::JointEffort(joint(&j, "effort")?)));
            counts[2] += 1;
        }
    }
    let torque_topic = match topics.torque {
        TorqueSource::EffortTopic => &topics.effort,
        TorqueSource::JointStates => &topics.joint_states,
    };
    for (topic, n) in [(vel_topic, counts[0]), (torque_topic.as_str(), counts[1] + counts[2])] {
        if n == 0 {
            return Err(issue(
                &file,
                format!("topic {topic}"),
                None,
                format!("messages on {topic} (the bag has {})", if seen.is_empty() { "no messages".into() } else { seen.join(", ") }),
            ));
        }
    }
    // Log order; a joint state's effort sorts before a tick logged at the same time.
    events.sort_by_key(|(t, i, e)| (*t, matches!(e, Event::Tick { .. }), *i));
    let mut rows: Vec<LogRow> = Vec::new();
    let mut held: Option<Vector2<f64>> = None;
    let mut open: Option<(i64, Vector2<f64>, Option<Vector2<f64>>)> = None; // the last tick, and what answered it
    let mut first_stamp: Option<i64> = None;
    let mut last_stamp: Option<i64> = None;
    let mut push = |rows: &mut Vec<LogRow>, stamp: i64, nu: Vector2<f64>, tau: Vector2<f64>| -> Result<(), InputError> {
        let s0 = *first_stamp.get_or_insert(stamp);
        if let Some(l) = last_stamp {
            if stamp <= l {
                return Err(issue(
                    &file,
                    format!("{vel_topic} stamps"),
                    Some(format!("{} s after {} s", stamp as f64 * 1e-9, l as f64 * 1e-9)),
                    "increasing stamps".into(),
                ));
            }
        }
        last_stamp = Some(stamp);
        rows.push(LogRow { t: (stamp - s0) as f64 / 1e9, nu: nu.into(), torque: tau.into(), ..LogRow::default() });
        Ok(())
    };
    for (_, _, e) in events {
        match e {
            Event::Tick { stamp_ns, nu } => {
                // The previous tick: its answer, else the command held since before it.
                if let Some((s, n, answer)) = open.take() {
                    if let Some(tau) = answer.or(held) {
                        push(&mut rows, s, n, tau)?;
                    }
                }
                open = Some((stamp_ns, nu, None));
            }
            Event::Effort(tau) | Event::JointEffort(tau) => {
                if let Some((_, _, answer @ None)) = &mut open {
                    *answer = Some(tau);
                }
                held = Some(tau);
            }
        }
    }
    // The last tick: a command answered it or is held; a joint state after it must report it.
    if let Some((s, n, answer)) = open {
        let tau = match topics.torque {
            TorqueSource::EffortTopic => answer.or(held),
            TorqueSource::JointStates => answer,
        };
        if let Some(tau) = tau {
            push(&mut rows, s, n, tau)?;
        }
    }
    Ok(rows)
}

fn counts_index(counts: &[usize; 3], topic: &str, vel: &str, effort: &str) -> usize {
    if topic == vel {
        counts[0]
    } else if topic == effort {
        counts[1]
    } else {
        counts[2]
    }
}

fn mcap_error(file: &str, e: mcap::McapError) -> InputError {
    let text = e.to_string();
    let hint = if text.to_lowercase().contains("compression") || text.contains("zstd") || text.contains("lz4") {
        " (this build reads uncompressed MCAP only: record with `ros2 bag record -s mcap --storage-preset-profile fastwrite`, or build wmr-ros2 with the feature `zstd`)"
    } else {
        ""
    };
    issue(file, "MCAP".into(), Some(text), format!("a readable rosbag2 MCAP file{hint}"))
}

/// How [`write_rows_with`] lays out a bag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// Messages in chunks (the mcap crate's default, and rosbag2's with its default storage
    /// profile); `false`: every record at the top level, no chunk.
    pub chunked: bool,
    /// CRCs of the chunks, the data section and the summary section; `false` writes zeros ("not
    /// computed"). `chunked: false, crcs: false` is what rosbag2 writes with
    /// `--storage-preset-profile fastwrite` ([`WriteOptions::FASTWRITE`]).
    pub crcs: bool,
    /// Other topics, as a bag records topics wmr does not read: `/other/K` for K = 0, 1, …, each
    /// with its own schema and one message, written before the rows.
    pub other_topics: usize,
}

impl WriteOptions {
    /// rosbag2's `fastwrite` storage preset: no chunks, no CRCs.
    pub const FASTWRITE: Self = Self { chunked: false, crcs: false, other_topics: 0 };
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self { chunked: true, crcs: true, other_topics: 0 }
    }
}

/// Writes log rows as a rosbag2 MCAP file that [`read_training_rows`] reads back as the same
/// rows (for converting a `wmr run` CSV log, and for tests): at each row a `JointState` (wheel
/// speeds on `geometry`, and as efforts the torques of the row before, which acted up to this
/// one), an `Odometry` (pose and twist) and then, 1 µs later in log time, the effort command.
/// Stamps are the rows' times; uncompressed; [`WriteOptions::default`].
pub fn write_rows(path: &Path, rows: &[LogRow], topics: &BagTopics, geometry: &RobotParams) -> Result<(), String> {
    write_rows_with(path, rows, topics, geometry, &WriteOptions::default())
}

/// [`write_rows`] with the layout of `options`.
pub fn write_rows_with(
    path: &Path,
    rows: &[LogRow],
    topics: &BagTopics,
    geometry: &RobotParams,
    options: &WriteOptions,
) -> Result<(), String> {
    let err = |e: mcap::McapError| format!("{}: {e}", path.display());
    // Written whole or not at all: a temporary file renamed into place.
    let mut file = wmr_sim::io::AtomicFile::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let layout = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .use_chunks(options.chunked)
        .calculate_chunk_crcs(options.crcs)
        .calculate_data_section_crc(options.crcs)
        .calculate_summary_section_crc(options.crcs);
    let mut w = mcap::Writer::with_options(file.writer(), layout).map_err(err)?;
    let channel = |w: &mut mcap::Writer<_>, topic: &str, ty: String| -> Result<u16, String> {
        let schema = w.add_schema(&ty, "ros2msg", b"").map_err(err)?;
        w.add_channel(schema, topic, "cdr", &Default::default()).map_err(err)
    };
    for k in 0..options.other_topics {
        let id = channel(&mut w, &format!("/other/{k}"), format!("wmr_test/msg/Other{k}"))?;
        let header = mcap::records::MessageHeader { channel_id: id, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, &msg::encode(&msg::Empty::default())).map_err(err)?;
    }
    let odom = channel(&mut w, &topics.odom, msg::Odometry::ros_type_name())?;
    let joints = channel(&mut w, &topics.joint_states, msg::JointState::ros_type_name())?;
    let effort = channel(&mut w, &topics.effort, msg::Float64MultiArray::ros_type_name())?;
    for (i, r) in rows.iter().enumerate() {
        let stamp = msg::Time::from_seconds(r.t);
        let log = stamp.nanos() as u64 + 1_000_000_000;
        let nu = Vector2::from(r.nu);
        let tau = Vector2::from(r.torque);
        let pose = wmr_core::kinematics::Pose::new(r.pose[0], r.pose[1], r.pose[2]);
        let phi = wmr_core::kinematics::wheel_speeds(geometry, nu);
        let acted = if i == 0 { Vector2::zeros() } else { Vector2::from(rows[i - 1].torque) };
        let messages = [
            (joints, log, msg::encode(&topics.joints.joint_state(stamp, Vector2::zeros(), phi, acted))),
            (odom, log, msg::encode(&crate::convert::odometry(stamp, "odom", "base_link", &pose, nu))),
            (effort, log + 1_000, msg::encode(&topics.joints.efforts(tau))),
        ];
        for (channel_id, log_time, data) in messages {
            let header = mcap::records::MessageHeader { channel_id, sequence: i as u32, log_time, publish_time: log_time };
            w.write_to_known_channel(&header, &data).map_err(err)?;
        }
    }
    w.finish().map_err(err)?;
    drop(w);
    file.commit().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<LogRow> {
        (0..40)
            .map(|k| {
                let t = k as f64 * 0.01;
                LogRow { t, nu: [0.2 + 0.1 * t, 0.3 * t], torque: [0.5 - t, 0.25 + t], ..LogRow::default() }
            })
            .collect()
    }

    /// Every source reads back the rows written: velocities from the odometry exactly, from the
    /// wheel speeds to rounding; torques from the commands, or from the next joint state's
    /// report (then the last tick, which none reports, is dropped).
    #[test]
    fn every_source_reads_back_the_rows() {
        let dir = std::env::temp_dir().join(format!("wmr-ros2-bag-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = RobotParams::default();
        let path = dir.join("b.mcap");
        write_rows(&path, &rows(), &BagTopics::default(), &g).unwrap();
        for velocity in [VelocitySource::Odometry, VelocitySource::JointStates] {
            for torque in [TorqueSource::EffortTopic, TorqueSource::JointStates] {
                let back = read_training_rows(&path, &BagTopics { velocity, torque, ..BagTopics::default() }, &g).unwrap();
                let want = rows();
                let n = if torque == TorqueSource::JointStates { want.len() - 1 } else { want.len() };
                assert_eq!(back.len(), n, "{velocity:?} {torque:?}");
                for (a, b) in want.iter().zip(&back) {
                    assert_eq!(a.torque, b.torque, "{velocity:?} {torque:?} at {}", a.t);
                    assert!((a.t - b.t).abs() < 1e-12);
                    let tol = if velocity == VelocitySource::Odometry { 0.0 } else { 1e-15 };
                    assert!((a.nu[0] - b.nu[0]).abs() <= tol && (a.nu[1] - b.nu[1]).abs() <= tol, "{:?} vs {:?}", a.nu, b.nu);
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
