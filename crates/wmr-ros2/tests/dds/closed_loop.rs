//! `track` + `sim` over DDS on the built-in line and circle, for a kinematic-level controller
//! (RAMSETE: `/cmd_vel`) and a torque-level one (computed torque: `/effort_controller/commands`
//! and `/joint_states`): the tracking error of the run over DDS against the same scenario run
//! in process, at the same rates (100 Hz control, 1 kHz RK4).
//!
//! - In lockstep (the sim waits for each command) the loop over DDS is the in-process loop up
//!   to the stamps' rounding to whole nanoseconds: position RMS equal to 1e-6.
//! - In real time (the sim paced by the wall clock, a command applied from the period in which
//!   it arrives): within 10 %, the bound; the command latency is printed, and the run
//!   with every command one period late (`--delay-periods 1`) too.

use crate::{in_netns, stderr, NodeProcess, TestDir};
use std::time::Duration;
use wmr_sim::runner::{Prepared, RunOptions};

/// The built-in `name` at 100 Hz for `duration` s with the two controllers.
fn scenario(name: &str, duration: f64) -> String {
    let base = wmr_sim::scenario::builtin(name).unwrap().unwrap();
    let mut t = toml::Table::try_from(&base.scenario).unwrap();
    let sim = t.get_mut("simulation").unwrap().as_table_mut().unwrap();
    sim.insert("duration".into(), duration.into());
    sim.insert("control_period".into(), 0.01.into());
    sim.insert("plant_step".into(), 0.001.into());
    let c = |kind: &str| toml::Value::Table([("kind".to_string(), toml::Value::from(kind))].into_iter().collect());
    t.insert("controller".into(), toml::Value::Array(vec![c("ramsete"), c("computed_torque")]));
    toml::to_string(&t).unwrap()
}

/// Position RMS of the in-process run of each controller.
fn in_process(text: &str) -> Vec<(String, f64)> {
    let s = wmr_sim::scenario::parse(text, "s.toml", ".".into()).unwrap();
    let p = Prepared::new(s).unwrap();
    (0..p.controllers.len())
        .map(|i| {
            let r = p.run(i, &RunOptions::default()).unwrap();
            assert_eq!(r.status.label(), "completed");
            (r.name, r.metrics.pos_rms_m)
        })
        .collect()
}

/// One run over DDS: position RMS and the median command latency, s.
fn over_dds(dir: &std::path::Path, file: &str, controller: &str, sim_flags: &[&str]) -> (f64, f64) {
    let summary = format!("{file}-{controller}-{}.json", sim_flags.join(""));
    let _ = std::fs::remove_file(dir.join(&summary));
    let mut args = vec!["sim", file, "--controller", controller, "--summary", &summary, "-q"];
    args.extend_from_slice(sim_flags);
    let sim = NodeProcess::start(dir, &args);
    // No limits that the in-process run does not have.
    // In lockstep the watchdog follows the simulated clock (docs/ros2.md).
    let mut track_args =
        vec!["track", file, "--controller", controller, "--max-effort", "1e6", "--max-linear", "1e3", "--max-angular", "1e3", "-q"];
    if sim_flags.contains(&"--lockstep") {
        track_args.push("--use-sim-time");
    }
    let track = NodeProcess::start(dir, &track_args);
    let s = sim.finish(Duration::from_secs(60));
    assert!(s.status.success(), "sim: {}", stderr(&s));
    track.interrupt();
    let t = track.finish(Duration::from_secs(10));
    assert!(t.status.success(), "track: {}", stderr(&t));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(&summary)).unwrap()).unwrap();
    assert_eq!(v["status"], "completed", "{v}");
    (v["metrics"]["pos_rms_m"].as_f64().unwrap(), v["latency_median_s"].as_f64().unwrap())
}

#[test]
fn track_and_sim_over_dds_match_the_in_process_run() {
    in_netns("closed_loop::track_and_sim_over_dds_match_the_in_process_run", Duration::from_secs(240), || {
        let d = TestDir::new("closed-loop");
        for (name, duration) in [("line", 5.0), ("circle", 8.0)] {
            let text = scenario(name, duration);
            let file = format!("{name}.toml");
            std::fs::write(d.join(&file), &text).unwrap();
            for (controller, rms) in in_process(&text) {
                let (lock, lat) = over_dds(&d, &file, &controller, &["--lockstep", "--real-time-factor", "0"]);
                eprintln!(
                    "{name} {controller}: position RMS in process {rms:.6} m, over DDS in lockstep {lock:.6} m (median latency {:.3} ms)",
                    lat * 1e3
                );
                assert!((lock - rms).abs() <= 1e-6 * rms, "{name} {controller}: lockstep {lock} vs in process {rms}");
                let (rt, lat) = over_dds(&d, &file, &controller, &["--real-time-factor", "1"]);
                eprintln!(
                    "{name} {controller}: over DDS in real time {rt:.6} m ({:+.2} %, median latency {:.3} ms)",
                    100.0 * (rt - rms) / rms,
                    lat * 1e3
                );
                assert!((rt - rms).abs() <= 0.1 * rms, "{name} {controller}: real time {rt} vs in process {rms}");
                if name == "line" {
                    // Drives that take the command at their next cycle: one period of delay.
                    let (late, _) = over_dds(&d, &file, &controller, &["--real-time-factor", "1", "--delay-periods", "1"]);
                    eprintln!(
                        "{name} {controller}: over DDS in real time, commands one period late: {late:.6} m ({:+.2} %)",
                        100.0 * (late - rms) / rms
                    );
                    assert!(late.is_finite() && late != rt, "{name} {controller}: a period of delay changed nothing");
                }
            }
        }
    });
}
