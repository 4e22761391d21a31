//! Every disturbance kind acts at the right time and not outside its window (issue 4).
//!
//! Most checks drive a frictionless robot with d = 0 open loop at zero torque, so that without a
//! disturbance ν stays exactly constant: any change of ν is the disturbance's, and closed forms
//! apply (a wheel-torque pair τ for Δt changes v by 2τΔt/(r M̄₁₁)).

use std::path::PathBuf;
use wmr_sim::log::LogRow;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

const ROBOT: &str = "[robot]\ncom_offset = 0.0\n";

/// A command file of zero torques, written once (tests run in parallel).
fn zero_commands() -> &'static PathBuf {
    static FILE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    FILE.get_or_init(|| {
        let p = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("wmr-dist-zero-{}.csv", std::process::id()));
        std::fs::write(&p, "t,left,right\n0,0,0\n").unwrap();
        p
    })
}

/// Runs `[[controller]]` text + disturbances for `duration` s and returns the rows.
fn rows(controller: &str, disturbances: &str, initial_v: [f64; 2], duration: f64) -> Vec<LogRow> {
    let text = format!(
        "name = 'd'\n[simulation]\nduration = {duration}\n{ROBOT}[initial]\nvelocity = [{}, {}]\n[reference]\nkind = 'line'\n{controller}\n{disturbances}",
        initial_v[0], initial_v[1]
    );
    let loaded = scenario::parse(&text, "d.toml", PathBuf::from("/")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let p = Prepared::new(loaded).unwrap();
    p.run(0, &RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows
}

fn open_loop() -> String {
    format!("[[controller]]\nkind = 'open_loop'\npath = '{}'\n", zero_commands().display())
}

fn at(rows: &[LogRow], t: f64) -> &LogRow {
    rows.iter().find(|r| (r.t - t).abs() < 1e-9).unwrap_or_else(|| panic!("no row at {t}"))
}

fn m11() -> f64 {
    let r = wmr_core::params::RobotParams { com_offset: 0.0, ..Default::default() };
    r.wheel_radius * r.m_bar()[0]
}

#[test]
fn torque_step_acts_only_inside_its_window() {
    let tau = 0.7;
    let r = rows(
        &open_loop(),
        &format!("[[disturbance]]\nkind = 'torque_step'\namplitude = [{tau}, {tau}]\nstart = 1.0\nend = 2.0\n"),
        [0.0, 0.0],
        3.0,
    );
    assert!(r.iter().filter(|r| r.t <= 1.0).all(|r| r.nu == [0.0, 0.0]), "moved before the window");
    let dv = 2.0 * tau * 1.0 / m11();
    for row in r.iter().filter(|r| r.t >= 2.0) {
        assert!((row.nu[0] - dv).abs() < 1e-9 && row.nu[1] == 0.0, "t = {}: v = {} (expected {dv})", row.t, row.nu[0]);
    }
    assert!((at(&r, 1.5).nu[0] - dv / 2.0).abs() < 1e-9);
}

#[test]
fn torque_pulse_acts_during_pulses_only() {
    let tau = 0.5;
    let r = rows(
        &open_loop(),
        &format!(
            "[[disturbance]]\nkind = 'torque_pulse'\namplitude = [{tau}, {tau}]\nperiod = 1.0\nwidth = 0.25\nstart = 1.0\nend = 3.0\n"
        ),
        [0.0, 0.0],
        4.0,
    );
    let dv = 2.0 * tau * 0.25 / m11();
    assert_eq!(at(&r, 1.0).nu[0], 0.0);
    assert!((at(&r, 1.25).nu[0] - dv).abs() < 1e-9 && (at(&r, 1.9).nu[0] - dv).abs() < 1e-9, "flat between pulses");
    assert!((at(&r, 2.25).nu[0] - 2.0 * dv).abs() < 1e-9 && (at(&r, 3.9).nu[0] - 2.0 * dv).abs() < 1e-9, "two pulses, then nothing");
}

#[test]
fn torque_sine_of_one_period_returns_the_yaw_rate_to_zero() {
    let r = rows(
        &open_loop(),
        "[[disturbance]]\nkind = 'torque_sine'\namplitude = [0.4, -0.4]\nfrequency = 1.0\nstart = 1.0\nend = 2.0\n",
        [0.0, 0.0],
        3.0,
    );
    assert!(r.iter().filter(|r| r.t <= 1.0).all(|r| r.nu == [0.0, 0.0]));
    assert!(at(&r, 1.5).nu[1] > 1e-3, "no yaw during the window");
    for row in r.iter().filter(|r| r.t >= 2.0) {
        assert!(row.nu[1].abs() < 1e-9 && row.nu[0].abs() < 1e-12, "t = {}: ν = {:?}", row.t, row.nu);
    }
}

#[test]
fn torque_noise_is_zero_outside_its_window() {
    let r = rows(
        &open_loop(),
        "[[disturbance]]\nkind = 'torque_noise'\nstd = [0.3, 0.3]\nbandwidth = 5.0\nseed = 9\nstart = 1.0\nend = 2.0\n",
        [0.0, 0.0],
        3.0,
    );
    assert!(r.iter().filter(|r| r.t <= 1.0).all(|r| r.nu == [0.0, 0.0]));
    let after = at(&r, 2.0).nu;
    assert!(after[0] != 0.0 && after[1] != 0.0);
    assert!(r.iter().filter(|r| r.t >= 2.0).all(|r| r.nu == after), "ν changed after the window");
}

#[test]
fn unmodelled_friction_brakes_only_inside_its_window() {
    let r =
        rows(&open_loop(), "[[disturbance]]\nkind = 'friction'\nviscous = 0.05\ncoulomb = 0.1\nstart = 1.0\nend = 2.0\n", [1.0, 0.0], 3.0);
    assert!(r.iter().filter(|r| r.t <= 1.0).all(|r| r.nu == [1.0, 0.0]));
    let after = at(&r, 2.0).nu;
    assert!(after[0] < 0.98 && after[0] > 0.0, "v after braking {}", after[0]);
    assert!(r.iter().filter(|r| r.t >= 2.0).all(|r| r.nu == after));
}

#[test]
fn velocity_jump_happens_at_the_first_tick_at_or_after_its_time() {
    let r = rows(&open_loop(), "[[disturbance]]\nkind = 'velocity_jump'\ntime = 1.0005\ndelta = [0.2, -0.3]\n", [0.5, 0.0], 2.0);
    assert!(r.iter().filter(|r| r.t <= 1.0).all(|r| r.nu == [0.5, 0.0]));
    assert!(r.iter().filter(|r| r.t >= 1.001).all(|r| (r.nu[0] - 0.7).abs() < 1e-15 && (r.nu[1] + 0.3).abs() < 1e-15));
}

#[test]
fn pose_jump_moves_the_robot_once() {
    let r = rows(&open_loop(), "[[disturbance]]\nkind = 'pose_jump'\ntime = 1.0\ndelta = [0.1, -0.2, 0.3]\n", [0.5, 0.0], 2.0);
    let before = at(&r, 0.999);
    assert!((before.pose[0] - 0.5 * 0.999).abs() < 1e-12 && before.pose[1] == 0.0 && before.pose[2] == 0.0);
    let p = at(&r, 1.0).pose;
    assert!((p[0] - (0.5 + 0.1)).abs() < 1e-12 && (p[1] + 0.2).abs() < 1e-15 && (p[2] - 0.3).abs() < 1e-15, "{p:?}");
    // Afterwards it drives straight along its new heading at the same speed.
    let q = at(&r, 2.0).pose;
    assert!((q[0] - (p[0] + 0.5 * 0.3f64.cos())).abs() < 1e-9 && (q[1] - (p[1] + 0.5 * 0.3f64.sin())).abs() < 1e-9);
}

#[test]
fn payload_changes_the_inertia_from_its_time_on() {
    let tau = 0.5;
    let m_p = 10.0;
    let r = rows(
        &open_loop(),
        &format!("[[disturbance]]\nkind = 'torque_step'\namplitude = [{tau}, {tau}]\n[[disturbance]]\nkind = 'payload'\ntime = 1.0\nmass = {m_p}\n"),
        [0.0, 0.0],
        3.0,
    );
    let v1 = 2.0 * tau / m11();
    let m_new = m11() + wmr_core::params::RobotParams::<f64>::default().wheel_radius * m_p;
    assert!((at(&r, 1.0).nu[0] - v1).abs() < 1e-9);
    assert!((at(&r, 3.0).nu[0] - (v1 + 2.0 * tau * 2.0 / m_new)).abs() < 1e-9, "v(3) = {}", at(&r, 3.0).nu[0]);
}

/// Sensor noise and delay change only what the controller sees: a closed-loop run is
/// bit-identical to the undisturbed one until the window opens, and differs after.
#[test]
fn measurement_faults_act_from_their_start() {
    let ct = "[[controller]]\nkind = 'computed_torque'\n";
    let base = rows(ct, "", [0.0, 0.0], 3.0);
    for d in [
        "[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0.01, 0.01, 0.01]\nvelocity_std = [0.01, 0.01]\nstart = 1.0\nend = 2.0\n",
        "[[disturbance]]\nkind = 'delay'\nticks = 40\nstart = 1.0\n",
    ] {
        let r = rows(ct, d, [0.0, 0.0], 3.0);
        for (a, b) in base.iter().zip(&r).filter(|(a, _)| a.t <= 1.0) {
            assert_eq!(a.pose, b.pose, "{d}: differs before the window at t = {}", a.t);
        }
        assert_ne!(at(&base, 1.5).pose, at(&r, 1.5).pose, "{d}: no effect inside the window");
    }
}
