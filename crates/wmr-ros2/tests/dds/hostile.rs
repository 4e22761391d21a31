//! Issue 26: hostile input and faults against the `track` and `sim` nodes over DDS. A node of
//! the test plays the robot (odometry, joint states, `/clock` at 20 Hz, `track --rate 20`) or
//! the controller (against `sim`) and injects one kind of bad message; each test checks what a
//! robot relies on: that commands keep coming for the good messages (equal to the in-process
//! controller's where that is the question), that the watchdog publishes zero when the data the
//! controller could use stop, that the node lives, and that it says what it dropped, briefly.

use crate::{in_netns, in_netns_without_dds, stderr, wait_for, NodeProcess, RobotTopics, TestDir};
use nalgebra::Vector2;
use std::time::{Duration, Instant};
use wmr_core::kinematics::{self, Pose};
use wmr_ros2::convert::{self, WheelJoints};
use wmr_ros2::msg::{self, Time};
use wmr_ros2::node::{reliable, Pub, Remaps, RosNode, Sub};
use wmr_ros2::track::{Level, Limits, Measurement, Tracker};

/// The odometry period of the test robot, and `track --rate 20`'s control period, s.
const PERIOD: f64 = 0.05;
/// The first stamp, ns (not 0: a stamp of 0 is what an unset header carries).
const BASE_NS: i64 = 100_000_000_000;

fn stamp(k: i64) -> Time {
    Time::from_nanos(BASE_NS + k * (PERIOD * 1e9) as i64)
}

/// The test robot at tick `k`: along the built-in line (0.5 m/s), 0.1 m to its side, heading 0.3.
fn pose(k: i64) -> Pose {
    Pose::new(0.5 * k as f64 * PERIOD, -0.1, 0.3)
}

fn nu() -> Vector2<f64> {
    Vector2::new(0.5, 0.0)
}

/// The clean odometry of tick `k`.
fn good(k: i64) -> msg::Odometry {
    convert::odometry(stamp(k), "odom", "base_link", &pose(k), nu())
}

/// `track` on the built-in line at 20 Hz, velocity level (stamped commands tell which odometry
/// they answer), with limits that do not bind unless a test asks for them.
fn track_args(extra: &[&'static str]) -> Vec<&'static str> {
    let mut a = vec!["track", "line", "--controller", "kinematic_pd", "--level", "velocity", "--rate", "20"];
    for (option, big) in [("--max-linear", "1e3"), ("--max-angular", "1e3")] {
        if !extra.contains(&option) {
            a.extend([option, big]);
        }
    }
    a.extend_from_slice(extra);
    a
}

/// The robot's side of the link: publishes what `track` reads, collects what it publishes.
struct Robot {
    node: RosNode,
    out: RobotTopics,
    cmd: Sub<msg::TwistStamped>,
    diag: Sub<msg::DiagnosticArray>,
    /// Commands received, with their arrival.
    commands: Vec<(Instant, msg::TwistStamped)>,
    diagnostics: Vec<msg::DiagnosticArray>,
}

impl Robot {
    fn new() -> Self {
        let mut node = RosNode::new("hostile_test", Remaps::default(), true).unwrap();
        let out = RobotTopics::new(&mut node);
        let cmd = node.subscription("/cmd_vel", reliable(10)).unwrap();
        let diag = node.subscription("/diagnostics", reliable(10)).unwrap();
        wait_for("track to appear", Duration::from_secs(20), || node.subscribers("/odom") > 0 && node.publishers("/cmd_vel") > 0);
        std::thread::sleep(Duration::from_millis(300));
        Self { node, out, cmd, diag, commands: Vec::new(), diagnostics: Vec::new() }
    }

    /// Collects for `seconds`.
    fn pump(&mut self, seconds: f64) {
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        loop {
            while let Some(c) = self.cmd.take() {
                self.commands.push((Instant::now(), c));
            }
            while let Some(d) = self.diag.take() {
                self.diagnostics.push(d);
            }
            let now = Instant::now();
            if now >= end {
                break;
            }
            self.node.wait(end - now);
        }
    }

    fn send(&self, o: msg::Odometry) {
        self.out.odom.send(o).unwrap();
    }

    fn send_clock(&self, t: Time) {
        self.out.clock.send(msg::Clock { clock: t }).unwrap();
    }

    /// The stamps (ns) of the commands that answered odometry (not the watchdog's zeros).
    fn answered(&self) -> Vec<i64> {
        self.commands.iter().map(|(_, c)| c.header.stamp.nanos()).filter(|&s| (BASE_NS..BASE_NS + 1_000_000_000_000).contains(&s)).collect()
    }

    /// Arrival of the first zero command after `after`.
    fn zero_after(&self, after: Instant) -> Option<Instant> {
        self.commands.iter().find(|(at, c)| *at > after && c.twist.linear.x == 0.0 && c.twist.angular.z == 0.0).map(|(at, _)| *at)
    }
}

/// A fresh folder, `track` started in it with `track_args(extra)`, and the robot's node matched with it.
fn start(name: &str, extra: &[&'static str]) -> (TestDir, NodeProcess, Robot) {
    let dir = TestDir::new(name);
    let track = NodeProcess::start(&dir, &track_args(extra));
    (dir, track, Robot::new())
}

/// Stops `track` with SIGINT: exit code 0, its stderr.
fn stop(track: NodeProcess) -> String {
    track.interrupt();
    let out = track.finish(Duration::from_secs(10));
    let text = stderr(&out);
    assert!(out.status.success(), "track did not stop cleanly: {text}");
    text
}

fn ks(stamps: &[i64]) -> Vec<i64> {
    stamps.iter().map(|s| (s - BASE_NS) / (PERIOD * 1e9) as i64).collect()
}

/// Item 1: one odometry stamped 3 s ahead, then the real ones. Before: it was stepped on, every
/// later message was "older" and skipped while it counted as fresh, so `track` never stepped
/// again nor published zero. Now it is rejected with a warning and tracking goes on; when the
/// odometry stops, the watchdog publishes zero.
#[test]
fn issue26_future_stamp_does_not_silence_track() {
    in_netns("hostile::issue26_future_stamp_does_not_silence_track", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("future-stamp", &[]);
        let future = Time::from_nanos(stamp(10).nanos() + 3_000_000_000);
        for k in 0..40 {
            if k == 10 {
                let mut f = good(k);
                f.header.stamp = future;
                r.send(f);
            }
            r.send(good(k));
            r.pump(PERIOD);
        }
        let last = Instant::now();
        r.pump(1.0);
        let answered = ks(&r.answered());
        let text = stop(track);
        eprintln!("answered ticks: {answered:?}");
        assert!(!r.commands.iter().any(|(_, c)| c.header.stamp == future), "the future stamp was stepped on: {text}");
        let after: Vec<i64> = answered.iter().copied().filter(|k| *k >= 10).collect();
        assert!(after.len() >= 28, "{} of the 30 good messages after the future stamp answered: {text}", after.len());
        assert!(r.zero_after(last).is_some(), "no zero after the odometry stopped: {text}");
        assert!(text.contains("header.stamp"), "no warning about the stamp: {text}");
    });
}

/// Item 1: stamps that go back, stamps that do not advance and a nanosec of 4·10⁹, 1 s of
/// them, after good odometry. Before: each counted as fresh (the watchdog judged arrivals), so
/// no zero came, and the nanosec one was stepped on (4 s ahead). Now none is used, and the
/// watchdog publishes zero within the timeout, as for silence.
#[test]
fn issue26_implausible_stamps_do_not_count_as_fresh() {
    in_netns("hostile::issue26_implausible_stamps_do_not_count_as_fresh", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("old-stamps", &[]);
        for k in 0..10 {
            r.send(good(k));
            r.pump(PERIOD);
        }
        let last_good = Instant::now();
        for _ in 0..20 {
            r.send(good(9)); // frozen
            r.send(good(3)); // back
            let mut n = good(9);
            n.header.stamp.nanosec = 4_000_000_000;
            r.send(n);
            r.pump(PERIOD);
        }
        let text = stop(track);
        let answered = ks(&r.answered());
        assert_eq!(answered.iter().filter(|&&k| !(0..10).contains(&k)).count(), 0, "a flood message was stepped on: {answered:?}");
        let zero = r.zero_after(last_good).unwrap_or_else(|| panic!("no zero during 1 s of implausible stamps: {text}"));
        let after = zero.duration_since(last_good).as_secs_f64();
        eprintln!("zero {:.0} ms after the last good odometry (timeout 150 ms)", after * 1e3);
        assert!(after <= 0.15 + 0.5, "zero only {after} s after the last good odometry");
        assert!(text.contains("header.stamp.nanosec"), "{text}");
    });
}

/// Item 2: with `--use-sim-time`, one `/clock` an hour ahead. Before: the node's clock kept the
/// maximum and stood still there, so when the odometry stopped (the clock going on) no zero
/// came. Now the jump is rejected and the watchdog follows the clock.
#[test]
fn issue26_a_clock_far_ahead_does_not_switch_off_the_watchdog() {
    in_netns("hostile::issue26_a_clock_far_ahead_does_not_switch_off_the_watchdog", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("clock-ahead", &["--use-sim-time"]);
        for k in 0..30 {
            if k == 20 {
                // Alone, so that the keep-last-1 clock subscription does not drop it unread.
                r.send_clock(Time::from_nanos(stamp(k).nanos() + 3_600_000_000_000));
                r.pump(0.02);
            }
            r.send_clock(stamp(k));
            r.send(good(k));
            r.pump(PERIOD);
        }
        let last = Instant::now();
        for k in 30..50 {
            r.send_clock(stamp(k));
            r.pump(PERIOD);
        }
        let text = stop(track);
        let answered = ks(&r.answered());
        assert!(answered.iter().filter(|&&k| (20..30).contains(&k)).count() >= 9, "{answered:?}: {text}");
        assert!(r.zero_after(last).is_some(), "no zero in 1 s of /clock without odometry: {text}");
        assert!(text.contains("/clock"), "no warning about the clock: {text}");
    });
}

/// Item 2: a simulator reset, `/clock` restarting at 0 while the odometry stops. Before: the
/// clock stayed at its maximum (2 s) until the new one passed it, so no zero came for that long.
/// Now the reset is taken as one (zero, tracking restarts), and odometry stamped on the new clock
/// is tracked again.
#[test]
fn issue26_a_simulator_reset_keeps_the_watchdog_and_restarts_tracking() {
    in_netns("hostile::issue26_a_simulator_reset_keeps_the_watchdog_and_restarts_tracking", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("clock-reset", &["--use-sim-time"]);
        for k in 0..40 {
            r.send_clock(stamp(k));
            r.send(good(k));
            r.pump(PERIOD);
        }
        let reset = Instant::now();
        let after_reset = |j: i64| Time::from_nanos(j * (PERIOD * 1e9) as i64);
        for j in 0..20 {
            r.send_clock(after_reset(j));
            r.pump(PERIOD);
        }
        let zero = r.zero_after(reset);
        // Tracking again on the new clock.
        for j in 20..30 {
            r.send_clock(after_reset(j));
            r.send(convert::odometry(after_reset(j), "odom", "base_link", &pose(j - 20), nu()));
            r.pump(PERIOD);
        }
        let text = stop(track);
        let zero = zero.unwrap_or_else(|| panic!("no zero in 1 s after the clock restarted: {text}"));
        eprintln!("zero {:.0} ms after the reset", zero.duration_since(reset).as_secs_f64() * 1e3);
        let new: Vec<&msg::TwistStamped> = r
            .commands
            .iter()
            .map(|(_, c)| c)
            .filter(|c| (20..30).any(|j| c.header.stamp == after_reset(j)) && c.twist.linear.x != 0.0)
            .collect();
        assert!(new.len() >= 9, "{} commands for the 10 odometry messages after the reset: {text}", new.len());
        assert!(text.contains("reset"), "{text}");
    });
}

/// Item 3: one odometry with a NaN position, one with an infinite quaternion, one joint state
/// with a NaN wheel speed. Before: the first ended the node (exit code 1, the controller blamed
/// for a command [NaN, NaN]). Now each is dropped with a warning that names the field, and the
/// node answers every other message.
#[test]
fn issue26_non_finite_odometry_or_joint_state_is_dropped_and_the_node_lives() {
    in_netns("hostile::issue26_non_finite_odometry_or_joint_state_is_dropped_and_the_node_lives", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("nan", &["--velocity-from", "joints"]);
        let model = wmr_sim::scenario::builtin("line").unwrap().unwrap().model;
        let j = WheelJoints::default();
        for k in 0..30 {
            let mut phi = kinematics::wheel_speeds(&model, nu());
            if k == 8 {
                phi[0] = f64::NAN;
            }
            r.out.joints.send(j.joint_state(stamp(k), Vector2::zeros(), phi, Vector2::zeros())).unwrap();
            std::thread::sleep(Duration::from_millis(2));
            let mut o = good(k);
            if k == 5 {
                o.pose.pose.position.x = f64::NAN;
            }
            if k == 6 {
                o.pose.pose.orientation.w = f64::INFINITY;
            }
            r.send(o);
            r.pump(PERIOD);
        }
        let text = stop(track);
        let answered = ks(&r.answered());
        assert!(!answered.contains(&5) && !answered.contains(&6), "{answered:?}");
        assert!(answered.len() >= 26, "{} of 28 good messages answered: {answered:?}: {text}", answered.len());
        assert!(r.commands.iter().all(|(_, c)| c.twist.linear.x.is_finite() && c.twist.angular.z.is_finite()));
        for field in ["pose.pose.position.x", "pose.pose.orientation", "velocity"] {
            assert!(text.contains(field), "no warning naming {field}: {text}");
        }
    });
}

/// Item 4: one odometry 10⁶ m off (y), one with the zero quaternion, one with a quaternion of
/// norm 2. The first two are refused (no command answers them), the third is normalised: every
/// command equals the in-process controller's, stepped on the good messages only.
#[test]
fn issue26_pose_glitches_and_bad_quaternions_do_not_reach_the_controller() {
    in_netns("hostile::issue26_pose_glitches_and_bad_quaternions_do_not_reach_the_controller", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("glitch", &[]);
        for k in 0..30 {
            let mut o = good(k);
            match k {
                10 => o.pose.pose.position.y = 1e6,
                14 => o.pose.pose.orientation = msg::Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 },
                18 => {
                    let q = &mut o.pose.pose.orientation;
                    (q.z, q.w) = (2.0 * q.z, 2.0 * q.w);
                }
                _ => {}
            }
            r.send(o);
            r.pump(PERIOD);
        }
        let text = stop(track);
        // The in-process controller on the good messages.
        let s = wmr_sim::scenario::builtin("line").unwrap().unwrap();
        let spec = wmr_ros2::select_controller(&s, Some("kinematic_pd")).unwrap();
        let mut tracker = Tracker::new(
            wmr_sim::build::controller(&s, &spec).unwrap(),
            wmr_sim::build::reference(&s).unwrap(),
            Some(Level::Velocity),
            PERIOD,
            Limits { linear: 1e3, angular: 1e3, effort: 1e6 },
            wmr_core::control::pd::WheelPd::new(s.scenario.simulation.velocity_loop, s.model),
        )
        .unwrap();
        let mut want = Vec::new();
        for k in (0..30).filter(|k| *k != 10 && *k != 14) {
            let o = good(k);
            let m = Measurement { stamp_ns: stamp(k).nanos(), pose: convert::pose_of(&o), nu: convert::nu_of(&o) };
            want.push((stamp(k), tracker.step(&m).unwrap().unwrap().value));
        }
        let got: Vec<(Time, Vector2<f64>)> = r
            .commands
            .iter()
            .filter(|(_, c)| (0..30).any(|k| c.header.stamp == stamp(k)))
            .map(|(_, c)| (c.header.stamp, Vector2::new(c.twist.linear.x, c.twist.angular.z)))
            .collect();
        assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), want.iter().map(|w| w.0).collect::<Vec<_>>(), "answered stamps: {text}");
        for ((t, g), (_, w)) in got.iter().zip(&want) {
            assert!((g - w).norm() <= 1e-12 * w.norm().max(1.0), "at {t:?}: over DDS {g:?}, in process {w:?}");
        }
        assert!(text.contains("pose.pose.position"), "no warning about the jump: {text}");
        assert!(text.contains("pose.pose.orientation"), "no warning about the quaternion: {text}");
    });
}

/// Item 5: limits that bind (`--max-linear 0.1` on a 0.5 m/s reference). Before: only a count
/// at exit. Now a warning on the first clamp, and `/diagnostics` reports the clamps (WARN)
/// while tracking and the stale input (ERROR) once the odometry stops.
#[test]
fn issue26_clamps_warn_and_diagnostics_report_the_health() {
    in_netns("hostile::issue26_clamps_warn_and_diagnostics_report_the_health", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("diagnostics", &["--max-linear", "0.1"]);
        for k in 0..50 {
            r.send(good(k));
            r.pump(PERIOD);
        }
        let tracking = r.diagnostics.len();
        r.pump(2.5);
        let text = stop(track);
        let status: Vec<&msg::DiagnosticStatus> = r.diagnostics.iter().flat_map(|a| &a.status).collect();
        let split: usize = r.diagnostics[..tracking].iter().map(|a| a.status.len()).sum();
        let value = |s: &msg::DiagnosticStatus, key: &str| s.values.iter().find(|v| v.key == key).map(|v| v.value.clone());
        assert!(tracking >= 1, "no /diagnostics in 2.5 s of tracking: {text}");
        let clamped = |s: &msg::DiagnosticStatus| value(s, "clamped steps").and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
        assert!(
            status[..split].iter().any(|s| s.level == msg::DiagnosticStatus::WARN && clamped(s) > 0),
            "no WARN with clamped steps while clamping: {status:?}"
        );
        assert!(status[split..].iter().any(|s| s.level == msg::DiagnosticStatus::ERROR), "no ERROR once stale: {status:?}");
        assert!(text.contains("clamped"), "no warning on the first clamp: {text}");
    });
}

/// Item 6: odometry in another frame (`map`, or a twist in `camera_link`) is not the robot's
/// pose in `odom` nor its velocity in `base_link`. Before: used all the same, without a word.
/// Now refused with a warning naming the field.
#[test]
fn issue26_odometry_in_other_frames_is_refused() {
    in_netns("hostile::issue26_odometry_in_other_frames_is_refused", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("frames", &[]);
        for k in 0..20 {
            let mut o = good(k);
            if (5..10).contains(&k) {
                o.header.frame_id = "map".into();
            }
            if (10..15).contains(&k) {
                o.child_frame_id = "camera_link".into();
            }
            r.send(o);
            r.pump(PERIOD);
        }
        let text = stop(track);
        let answered = ks(&r.answered());
        assert!(!answered.iter().any(|k| (5..15).contains(k)), "{answered:?}");
        assert!(answered.iter().filter(|k| !(5..15).contains(*k)).count() >= 9, "{answered:?}");
        assert!(text.contains("header.frame_id") && text.contains("child_frame_id"), "{text}");
    });
}

/// Item 6: 4000 bad messages in about a second (joint states without the wheels). Before: one
/// warning line each. Now the first, then a count at most once per second.
#[test]
fn issue26_warnings_about_bad_messages_are_rate_limited() {
    in_netns("hostile::issue26_warnings_about_bad_messages_are_rate_limited", Duration::from_secs(60), || {
        let (_dir, track, mut r) = start("flood", &["--velocity-from", "joints"]);
        let bad = msg::JointState { name: vec!["a".into(), "b".into()], velocity: vec![1.0, 2.0], ..Default::default() };
        for _ in 0..40 {
            for _ in 0..100 {
                r.out.joints.send(bad.clone()).unwrap();
            }
            r.pump(0.025);
        }
        r.pump(1.2);
        let text = stop(track);
        let lines = text.lines().filter(|l| l.contains("warning")).count();
        eprintln!("{lines} warning lines for 4000 bad joint states");
        assert!(lines <= 8, "{lines} warning lines: {text}");
        assert!(text.contains("more"), "no count of the messages not shown: {text}");
    });
}

/// Item 6: numeric options out of range are errors that name the option and the value (exit
/// code 2), before any DDS entity exists. Before: `--rate 1e-30` panicked, `--timeout 1e-300`
/// became 0 ns and ran, and huge values printed with 300 digits.
#[test]
fn issue26_numeric_options_are_range_checked() {
    in_netns_without_dds("hostile::issue26_numeric_options_are_range_checked", Duration::from_secs(120), || {
        let d = TestDir::new("options");
        let cases: &[(&[&str], &str)] = &[
            (&["track", "line", "--controller", "kinematic_pd", "--rate", "1e-30"], "--rate"),
            (&["track", "line", "--controller", "kinematic_pd", "--rate", "0"], "--rate"),
            (&["track", "line", "--controller", "kinematic_pd", "--timeout", "1e-300"], "--timeout"),
            (&["track", "line", "--controller", "kinematic_pd", "--max-effort", "1e300"], "--max-effort"),
            (&["track", "line", "--controller", "kinematic_pd", "--max-linear", "nan"], "--max-linear"),
            (&["track", "line", "--controller", "kinematic_pd", "--ros-args", "-p", "timeout:=inf"], "--timeout"),
            (&["sim", "line", "--real-time-factor", "1e300"], "--real-time-factor"),
            (&["sim", "line", "--delay-periods", "4000000000"], "--delay-periods"),
            (&["sim", "line", "--command-timeout", "-1"], "--command-timeout"),
        ];
        for (args, option) in cases {
            let out = NodeProcess::start(&d, args).finish(Duration::from_secs(20));
            let text = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {text}");
            assert!(text.contains(option), "{args:?}: the error does not name {option}: {text}");
            assert!(!text.contains("0000000000"), "{args:?}: a number printed with all its digits: {text}");
            assert!(text.lines().count() <= 3, "{args:?}: {text}");
        }
    });
}

/// Item 7: a controller that sends `sim` an effort command [NaN, 0]. Before: the run ended
/// diverged with "state x is not finite", blaming the robot. Now the cause names the command and
/// the topic it came on.
#[test]
fn issue26_sim_names_a_non_finite_command_and_its_topic() {
    in_netns("hostile::issue26_sim_names_a_non_finite_command_and_its_topic", Duration::from_secs(60), || {
        let d = TestDir::new("sim-nan");
        let sim = NodeProcess::start(
            &d,
            &["sim", "line", "--controller", "computed_torque", "--lockstep", "--real-time-factor", "0", "--summary", "s.json", "-q"],
        );
        let mut node = RosNode::new("nan_controller", Remaps::default(), true).unwrap();
        let odom: Sub<msg::Odometry> = node.subscription("/odom", reliable(10)).unwrap();
        let effort: Pub<msg::Float64MultiArray> = node.publisher("/effort_controller/commands", reliable(10)).unwrap();
        let end = Instant::now() + Duration::from_secs(30);
        let mut n = 0;
        while n < 10 && Instant::now() < end {
            node.wait(Duration::from_millis(10));
            while let Some(_o) = odom.take() {
                let data = if n == 3 { vec![f64::NAN, 0.0] } else { vec![0.0, 0.0] };
                effort.send(msg::Float64MultiArray { layout: Default::default(), data }).unwrap();
                n += 1;
            }
        }
        let out = sim.finish(Duration::from_secs(30));
        let text = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{text}");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
        assert_eq!(v["status"], "diverged");
        let detail = v["status_detail"].as_str().unwrap();
        assert!(detail.contains("effort command [NaN, 0.0] received on /effort_controller/commands is not finite"), "{detail}");
    });
}
