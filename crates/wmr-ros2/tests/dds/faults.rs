//! Issue 26: the closed loop `track` + `sim` over DDS with faults injected between them. `sim`
//! publishes on `/sim/…`; a relay node of the test forwards each tick's `/clock`, joint states
//! and odometry to `track`'s topics in that order, and at chosen ticks sends one bad message
//! before the good one: odometry stamped 3 s ahead, odometry with a NaN position and a joint
//! state with a NaN wheel speed, odometry 10⁶ m off in y, a `/clock` of 0 (a reset that does not
//! last) and a `/clock` an hour ahead. In lockstep with `--use-sim-time` the run does not depend
//! on timing; its position RMS must stay within 10 % of the clean run's, and `track` must have
//! said what it dropped.

use crate::{in_netns, stderr, wait_for, NodeProcess, RobotTopics, TestDir};
use std::time::{Duration, Instant};
use wmr_ros2::msg;
use wmr_ros2::node::{reliable, Remaps, RosNode, Sub};

/// Which fault the relay injects at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    FutureStamp,
    NotFinite,
    PoseJump,
    ClockReset,
    ClockAhead,
}

/// Ticks (at 100 Hz) and their faults.
const FAULTS: [(i64, Fault); 5] =
    [(100, Fault::FutureStamp), (150, Fault::NotFinite), (200, Fault::PoseJump), (250, Fault::ClockReset), (300, Fault::ClockAhead)];

struct Relay {
    node: RosNode,
    clock_in: Sub<msg::Clock>,
    joints_in: Sub<msg::JointState>,
    odom_in: Sub<msg::Odometry>,
    out: RobotTopics,
}

impl Relay {
    /// Publishers first, matched with `track`'s subscriptions, then the subscriptions `sim` waits for.
    fn new() -> Self {
        let mut node = RosNode::new("fault_relay", Remaps::default(), true).unwrap();
        let out = RobotTopics::new(&mut node);
        wait_for("track to subscribe", Duration::from_secs(20), || {
            ["/clock", "/joint_states", "/odom"].iter().all(|t| node.subscribers(t) > 0)
        });
        let clock_in = node.subscription("/sim/clock", reliable(10)).unwrap();
        let joints_in = node.subscription("/sim/joint_states", reliable(10)).unwrap();
        let odom_in = node.subscription("/sim/odom", reliable(10)).unwrap();
        Self { node, clock_in, joints_in, odom_in, out }
    }

    /// Forwards until `sim` exits: each tick's messages once all three came, with the fault of
    /// the tick, if any, sent first.
    fn run(&mut self, sim: &mut NodeProcess, faults: &[(i64, Fault)], period_ns: i64) {
        let (mut clocks, mut joints, mut odoms) = (Vec::new(), Vec::new(), Vec::new());
        let end = Instant::now() + Duration::from_secs(120);
        while !sim.exited() {
            assert!(Instant::now() < end, "the run did not end");
            self.node.wait(Duration::from_millis(5));
            clocks.extend(std::iter::from_fn(|| self.clock_in.take()));
            joints.extend(std::iter::from_fn(|| self.joints_in.take()));
            odoms.extend(std::iter::from_fn(|| self.odom_in.take()));
            while !clocks.is_empty() && !joints.is_empty() && !odoms.is_empty() {
                let (c, j, o): (msg::Clock, msg::JointState, msg::Odometry) = (clocks.remove(0), joints.remove(0), odoms.remove(0));
                let k = o.header.stamp.nanos() / period_ns;
                let fault = faults.iter().find(|f| f.0 == k).map(|f| f.1);
                let pause = || std::thread::sleep(Duration::from_millis(20));
                match fault {
                    Some(Fault::ClockReset) => {
                        self.out.clock.send(msg::Clock { clock: msg::Time::default() }).unwrap();
                        pause();
                    }
                    Some(Fault::ClockAhead) => {
                        self.out.clock.send(msg::Clock { clock: msg::Time::from_nanos(c.clock.nanos() + 3_600_000_000_000) }).unwrap();
                        pause();
                    }
                    _ => {}
                }
                self.out.clock.send(c).unwrap();
                if fault == Some(Fault::NotFinite) {
                    let mut bad = j.clone();
                    bad.velocity[0] = f64::NAN;
                    self.out.joints.send(bad).unwrap();
                }
                self.out.joints.send(j).unwrap();
                let mut bad = o.clone();
                match fault {
                    Some(Fault::FutureStamp) => bad.header.stamp = msg::Time::from_nanos(o.header.stamp.nanos() + 3_000_000_000),
                    Some(Fault::NotFinite) => bad.pose.pose.position.x = f64::NAN,
                    Some(Fault::PoseJump) => bad.pose.pose.position.y = 1e6,
                    _ => {}
                }
                if bad != o {
                    self.out.odom.send(bad).unwrap();
                }
                self.out.odom.send(o).unwrap();
            }
        }
    }
}

/// One lockstep run of `controller` through the relay: position RMS, and `track`'s stderr.
fn run(dir: &std::path::Path, controller: &str, faults: &[(i64, Fault)]) -> (f64, String) {
    let summary = format!("{controller}-{}.json", faults.len());
    let _ = std::fs::remove_file(dir.join(&summary));
    let mut relay = Relay::new_with_track(dir, controller);
    let mut sim = NodeProcess::start(
        dir,
        &[
            "sim",
            "s.toml",
            "--controller",
            controller,
            "--lockstep",
            "--real-time-factor",
            "0",
            "--command-timeout",
            "0.5",
            "--odom-topic",
            "/sim/odom",
            "--joint-states-topic",
            "/sim/joint_states",
            "--clock-topic",
            "/sim/clock",
            "--summary",
            &summary,
            "-q",
        ],
    );
    relay.1.run(&mut sim, faults, 10_000_000);
    let s = sim.finish(Duration::from_secs(10));
    relay.0.interrupt();
    let t = relay.0.finish(Duration::from_secs(10));
    let track_text = stderr(&t);
    assert!(s.status.success(), "sim: {}\ntrack: {track_text}", stderr(&s));
    assert!(t.status.success(), "track: {track_text}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(&summary)).unwrap()).unwrap();
    assert_eq!(v["status"], "completed", "{v}");
    eprintln!("{controller}: {} ticks answered, {} late", v["ticks_answered"], v["ticks_late"]);
    (v["metrics"]["pos_rms_m"].as_f64().unwrap(), track_text)
}

impl Relay {
    /// `track` (started first, on the scenario's controller `controller`) and the relay matched with it.
    fn new_with_track(dir: &std::path::Path, controller: &str) -> (NodeProcess, Relay) {
        let track = NodeProcess::start(dir, &["track", "s.toml", "--controller", controller, "--use-sim-time"]);
        (track, Relay::new())
    }
}

#[test]
fn issue26_faults_injected_between_sim_and_track_leave_the_rms_within_10_percent() {
    in_netns("faults::issue26_faults_injected_between_sim_and_track_leave_the_rms_within_10_percent", Duration::from_secs(300), || {
        let d = TestDir::new("faults");
        let base = wmr_sim::scenario::builtin("line").unwrap().unwrap();
        let mut t = toml::Table::try_from(&base.scenario).unwrap();
        let sim = t.get_mut("simulation").unwrap().as_table_mut().unwrap();
        sim.insert("duration".into(), 5.0.into());
        sim.insert("control_period".into(), 0.01.into());
        sim.insert("plant_step".into(), 0.001.into());
        std::fs::write(d.join("s.toml"), toml::to_string(&t).unwrap()).unwrap();
        for controller in ["computed_torque", "nn"] {
            let (clean, _) = run(&d, controller, &[]);
            let (faulted, text) = run(&d, controller, &FAULTS);
            eprintln!(
                "{controller}: position RMS clean {clean:.6} m, with the faults {faulted:.6} m ({:+.3} %)",
                100.0 * (faulted - clean) / clean
            );
            assert!((faulted - clean).abs() <= 0.1 * clean, "{controller}: faulted {faulted} vs clean {clean}\ntrack: {text}");
            for said in ["header.stamp", "pose.pose.position.x", "velocity", "pose.pose.position", "/clock"] {
                assert!(text.contains(said), "{controller}: track did not warn about {said}: {text}");
            }
        }
    });
}
