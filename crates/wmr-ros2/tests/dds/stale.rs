//! The stale-odometry watchdog and the clean stop: `track` gets odometry at 20 Hz from a node of
//! the test, which then stops publishing; within the timeout (3 periods, 0.15 s) plus one check
//! (half a period) `track` publishes zero, and not before the timeout. SIGINT then publishes a
//! zero and exits with code 0.

use crate::{in_netns, stderr, wait_for, NodeProcess, TestDir};
use std::time::{Duration, Instant};
use wmr_ros2::msg;
use wmr_ros2::node::{reliable, Remaps, RosNode};

#[test]
fn stale_odometry_gives_zero_within_the_timeout_and_sigint_stops_with_zero() {
    in_netns("stale::stale_odometry_gives_zero_within_the_timeout_and_sigint_stops_with_zero", Duration::from_secs(60), || {
        let d = TestDir::new("stale");
        let period = 0.05;
        let timeout = 3.0 * period;
        let track = NodeProcess::start(&d, &["track", "line", "--controller", "kinematic_pd", "--level", "velocity", "--rate", "20"]);
        let mut node = RosNode::new("stale_test", Remaps::default(), true).unwrap();
        let odom = node.publisher::<msg::Odometry>("/odom", reliable(10)).unwrap();
        let cmd = node.subscription::<msg::TwistStamped>("/cmd_vel", reliable(10)).unwrap();
        wait_for("track to appear", Duration::from_secs(20), || node.subscribers("/odom") > 0 && node.publishers("/cmd_vel") > 0);
        std::thread::sleep(Duration::from_millis(300));
        // 1 s of odometry along the reference (the line at 0.5 m/s), 0.1 m to its side.
        let mut commands = Vec::new();
        let mut last_sent = Instant::now();
        for k in 0..20 {
            let t = k as f64 * period;
            let pose = wmr_core::kinematics::Pose::new(0.5 * t, -0.1, 0.0);
            odom.send(wmr_ros2::convert::odometry(
                msg::Time::from_seconds(t),
                "odom",
                "base_link",
                &pose,
                nalgebra::Vector2::new(0.5, 0.0),
            ))
            .unwrap();
            last_sent = Instant::now();
            let next = last_sent + Duration::from_secs_f64(period);
            while Instant::now() < next {
                node.wait(next - Instant::now());
                while let Some(c) = cmd.take() {
                    commands.push((Instant::now(), c));
                }
            }
        }
        // Then silence: the first zero command.
        let zero_at = loop {
            assert!(last_sent.elapsed() < Duration::from_secs(3), "no zero command 3 s after the odometry stopped");
            node.wait(Duration::from_millis(5));
            if let Some(c) = cmd.take() {
                if c.twist.linear.x == 0.0 && c.twist.angular.z == 0.0 {
                    break Instant::now();
                }
                commands.push((Instant::now(), c));
            }
        };
        assert!(commands.len() >= 18, "{} commands for 20 odometry messages", commands.len());
        assert!(commands.iter().all(|(_, c)| c.twist.linear.x > 0.0), "a zero command before the odometry went stale");
        let after = zero_at.duration_since(last_sent).as_secs_f64();
        eprintln!("zero command {:.1} ms after the last odometry (timeout {:.0} ms)", after * 1e3, timeout * 1e3);
        assert!(after >= timeout, "zero after {after} s, before the timeout {timeout} s");
        // The timeout, plus one check (half a period), plus delivery and scheduling on a busy machine.
        assert!(after <= timeout + 0.5 * period + 0.05, "zero after {after} s (timeout {timeout} s)");
        // SIGINT: a zero, and exit code 0.
        while cmd.take().is_some() {}
        track.interrupt();
        // Read while it stops (a writer that leaves may take its samples with it).
        let mut zero = false;
        let end = Instant::now() + Duration::from_secs(1);
        while Instant::now() < end {
            node.wait(Duration::from_millis(10));
            while let Some(c) = cmd.take() {
                zero |= c.twist.linear.x == 0.0 && c.twist.angular.z == 0.0;
            }
        }
        let out = track.finish(Duration::from_secs(10));
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(stderr(&out).contains("stopped: published zero on /cmd_vel"), "{}", stderr(&out));
        assert!(stderr(&out).contains("warning: no step on /odom") && stderr(&out).contains("publishing zero"), "{}", stderr(&out));
        assert!(zero, "no zero command on SIGINT");
    });
}
