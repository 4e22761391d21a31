//! Interop with an independent DDS implementation, Eclipse Cyclone DDS (PyPI `cyclonedds`),
//! through ROS 2's DDS names (`rt/odom`, `nav_msgs::msg::dds_::Odometry_`):
//!
//! - Cyclone drives `track`: it publishes the states of an in-process run as Odometry (and, for
//!   the torque-level controller, JointState), and the commands `track` answers with are exactly
//!   what the same controller computes in process for the same messages;
//! - Cyclone listens to `sim`: the Odometry and JointState it decodes are the scenario's
//!   initial state, stamped from 0 at the control period, in the REP 105 frames.

use crate::{in_netns, skip_or_fail, stderr, wait_limited, NodeProcess, TestDir};
use nalgebra::Vector2;
use std::process::Command;
use std::time::Duration;
use wmr_ros2::convert;
use wmr_ros2::track::{Level, Limits, Measurement, Tracker};

fn scripts() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/dds")
}

fn have_cyclonedds() -> bool {
    let ok = Command::new("python3").args(["-c", "import cyclonedds"]).output().is_ok_and(|o| o.status.success());
    if !ok {
        skip_or_fail("WMR_REQUIRE_CYCLONEDDS", "Python's cyclonedds is not installed (pip install cyclonedds)");
    }
    ok
}

fn python(args: &[&str], limit: Duration) -> std::process::Output {
    let c = Command::new("python3")
        .args(args)
        .current_dir(scripts())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_limited(c, limit)
}

const SCENARIO: &str = r#"
name = "interop"
[simulation]
duration = 2.0
plant_step = 0.001
control_period = 0.01
[initial]
pose = [0.1, -0.4, 0.3]
velocity = [0.05, 0.01]
[reference]
kind = "circle"
radius = 2.0
speed = 0.5
start_angle = -1.5708
[[controller]]
kind = "ramsete"
[[controller]]
kind = "computed_torque"
"#;

/// The states (pose, ν) of an in-process run of `controller`, every tick, as the messages'
/// numbers; and the tracker the node builds from the same scenario.
fn states_and_tracker(controller: &str) -> (Vec<serde_json::Value>, Vec<Measurement>, Tracker) {
    let s = wmr_sim::scenario::parse(SCENARIO, "interop.toml", ".".into()).unwrap();
    let spec = wmr_ros2::select_controller(&s, Some(controller)).unwrap();
    let p = wmr_sim::runner::Prepared::new(s.clone()).unwrap();
    let i = p.controllers.iter().position(|(c, _)| c.name() == controller).unwrap();
    let rows = p.run(i, &wmr_sim::runner::RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows;
    let joints = convert::WheelJoints::default();
    let (mut json, mut meas) = (Vec::new(), Vec::new());
    for r in rows.iter().take(60) {
        let stamp = wmr_ros2::msg::Time::from_seconds(r.t);
        let pose = wmr_core::kinematics::Pose::new(r.pose[0], r.pose[1], r.pose[2]);
        let nu = Vector2::from(r.nu);
        // What the message carries, and so what the node sees.
        let msg = convert::odometry(stamp, "odom", "base_link", &pose, nu);
        let phi = wmr_core::kinematics::wheel_speeds(&s.model, nu);
        let q = msg.pose.pose.orientation;
        json.push(serde_json::json!({
            "sec": stamp.sec, "nanosec": stamp.nanosec, "x": pose.x, "y": pose.y, "qz": q.z, "qw": q.w,
            "v": nu[0], "w": nu[1], "wheels": [phi[1], phi[0]],
        }));
        let nu_seen = if controller == "computed_torque" { wmr_core::kinematics::body_velocity(&s.model, phi) } else { nu };
        meas.push(Measurement { stamp_ns: stamp.nanos(), pose: convert::pose_of(&msg), nu: nu_seen });
        let _ = &joints;
    }
    let tracker = Tracker::new(
        wmr_sim::build::controller(&s, &spec).unwrap(),
        wmr_sim::build::reference(&s).unwrap(),
        None,
        s.scenario.simulation.control_period,
        Limits { linear: 1e3, angular: 1e3, effort: 1e6 },
        wmr_core::control::pd::WheelPd::new(s.scenario.simulation.velocity_loop, s.model),
    )
    .unwrap();
    (json, meas, tracker)
}

#[test]
fn cyclone_dds_drives_track_and_reads_sim() {
    if !have_cyclonedds() {
        return;
    }
    in_netns("cyclone::cyclone_dds_drives_track_and_reads_sim", Duration::from_secs(180), || {
        let d = TestDir::new("cyclone");
        std::fs::write(d.join("interop.toml"), SCENARIO).unwrap();
        for (controller, level) in [("ramsete", "velocity"), ("computed_torque", "effort")] {
            let (states, meas, mut tracker) = states_and_tracker(controller);
            assert_eq!(tracker.level().label(), level);
            let input = d.join(format!("{controller}-in.json"));
            let output = d.join(format!("{controller}-out.json"));
            let spec = serde_json::json!({ "level": level, "joints": ["left_wheel_joint", "right_wheel_joint"], "states": states });
            std::fs::write(&input, spec.to_string()).unwrap();
            let track = NodeProcess::start(
                &d,
                &[
                    "track",
                    "interop.toml",
                    "--controller",
                    controller,
                    "--max-effort",
                    "1e6",
                    "--max-linear",
                    "1e3",
                    "--max-angular",
                    "1e3",
                ],
            );
            let py = python(&["cdds_drive.py", input.to_str().unwrap(), output.to_str().unwrap()], Duration::from_secs(90));
            assert!(py.status.success(), "cdds_drive.py: {}", String::from_utf8_lossy(&py.stderr));
            track.interrupt();
            let t = track.finish(Duration::from_secs(10));
            assert!(t.status.success(), "track: {}", stderr(&t));
            let got: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
            assert_eq!(got.len(), meas.len());
            for (k, (m, g)) in meas.iter().zip(&got).enumerate() {
                let want = tracker.step(m).unwrap().expect("a step at every tick");
                let have = match tracker.level() {
                    Level::Velocity => {
                        assert_eq!(g["frame"], "base_link");
                        assert_eq!(
                            (g["sec"].as_i64().unwrap(), g["nanosec"].as_i64().unwrap()),
                            (m.stamp_ns / 1_000_000_000, m.stamp_ns % 1_000_000_000),
                            "stamp"
                        );
                        Vector2::new(g["v"].as_f64().unwrap(), g["w"].as_f64().unwrap())
                    }
                    // [left, right] on the wire.
                    Level::Effort => Vector2::new(g["data"][1].as_f64().unwrap(), g["data"][0].as_f64().unwrap()),
                };
                assert_eq!(have, want.value, "{controller}, tick {k}: over DDS {have:?}, in process {:?}", want.value);
            }
            eprintln!("{controller}: {} commands from track over Cyclone DDS equal the in-process ones", got.len());
        }
        // The reverse: Cyclone reads sim.
        let out = d.join("listen.json");
        let sim = NodeProcess::start(
            &d,
            &["sim", "interop.toml", "--controller", "computed_torque", "--lockstep", "--real-time-factor", "0", "-q"],
        );
        let py = python(&["cdds_listen.py", "20", "2.0", out.to_str().unwrap()], Duration::from_secs(60));
        assert!(py.status.success(), "cdds_listen.py: {}", String::from_utf8_lossy(&py.stderr));
        let s = sim.finish(Duration::from_secs(30));
        assert!(s.status.success(), "sim: {}", stderr(&s));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert!((v["last_stamp"].as_f64().unwrap() - 2.0).abs() < 1e-9, "{}", v["last_stamp"]);
        let odom = v["odom"].as_array().unwrap();
        assert_eq!(odom.len(), 20);
        for (k, o) in odom.iter().enumerate() {
            assert_eq!((o["frame"].as_str(), o["child"].as_str()), (Some("odom"), Some("base_link")));
            let ns = o["sec"].as_i64().unwrap() * 1_000_000_000 + o["nanosec"].as_i64().unwrap();
            assert_eq!(ns, k as i64 * 10_000_000, "stamp of message {k}");
        }
        let o = &odom[0];
        let f = |k: &str| o[k].as_f64().unwrap();
        let yaw = convert::yaw(&wmr_ros2::msg::Quaternion { x: 0.0, y: 0.0, z: f("qz"), w: f("qw") });
        assert_eq!((f("x"), f("y"), f("v"), f("w")), (0.1, -0.4, 0.05, 0.01));
        assert!((yaw - 0.3).abs() < 1e-15, "yaw {yaw}");
        let js = v["joint_states"].as_array().unwrap();
        assert!(!js.is_empty() && js[0]["name"] == serde_json::json!(["left_wheel_joint", "right_wheel_joint"]), "{js:?}");
    });
}

/// Issue 26, item 6: what `track`'s endpoints announce on the wire, as Cyclone DDS reads it from
/// discovery, is what docs/ros2.md §2 says: reliability and durability as configured (odometry,
/// joint states, commands and `/diagnostics` reliable and volatile, or best effort with
/// `--reliability best-effort`; `/clock` best effort), and no HISTORY (RustDDS, like the DDS
/// specification's builtin topic data, does not announce it: peers read their default,
/// keep-last 1) and no USER_DATA (no ROS 2 type hash). The documentation before this said
/// keep-last 10 without saying that it is not announced.
#[test]
fn announced_qos_is_the_documented_one() {
    if !have_cyclonedds() {
        return;
    }
    in_netns("cyclone::announced_qos_is_the_documented_one", Duration::from_secs(120), || {
        let d = TestDir::new("announced");
        for (extra, reliability) in
            [(&[][..], "Policy.Reliability.Reliable"), (&["--reliability", "best-effort"][..], "Policy.Reliability.BestEffort")]
        {
            let mut args = vec!["track", "line", "--controller", "computed_torque", "--use-sim-time", "-q"];
            args.extend_from_slice(extra);
            let track = NodeProcess::start(&d, &args);
            let out = d.join("endpoints.json");
            let py = python(&["cdds_endpoints.py", "3", out.to_str().unwrap()], Duration::from_secs(60));
            assert!(py.status.success(), "cdds_endpoints.py: {}", String::from_utf8_lossy(&py.stderr));
            track.interrupt();
            let t = track.finish(Duration::from_secs(10));
            assert!(t.status.success(), "track: {}", stderr(&t));
            let all: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
            let find = |kind: &str, topic: &str| {
                all.iter()
                    .find(|e| e["kind"] == kind && e["topic"] == topic)
                    .unwrap_or_else(|| panic!("no {kind} on {topic}: {all:?}"))
                    .clone()
            };
            let expected = [
                ("subscription", "rt/odom", reliability, "nav_msgs::msg::dds_::Odometry_"),
                ("subscription", "rt/joint_states", reliability, "sensor_msgs::msg::dds_::JointState_"),
                ("publication", "rt/effort_controller/commands", reliability, "std_msgs::msg::dds_::Float64MultiArray_"),
                ("publication", "rt/diagnostics", "Policy.Reliability.Reliable", "diagnostic_msgs::msg::dds_::DiagnosticArray_"),
                ("subscription", "rt/clock", "Policy.Reliability.BestEffort", "rosgraph_msgs::msg::dds_::Clock_"),
            ];
            for (kind, topic, rel, ty) in expected {
                let e = find(kind, topic);
                eprintln!("{kind} {topic}: {} {} {} user data {}", e["reliability"], e["durability"], e["history"], e["user_data"]);
                assert_eq!(e["type"], ty, "{e}");
                assert!(e["reliability"].as_str().unwrap().starts_with(rel), "{e}");
                assert_eq!(e["durability"], "Policy.Durability.Volatile", "{e}");
                // Not announced: read as the default.
                assert_eq!(e["history"], "Policy.History.KeepLast(depth=1)", "{e}");
                assert!(e["user_data"].is_null(), "{e}");
            }
        }
    });
}
