//! Issue 27 §6: the 95 % intervals of `wmr_sim::identify` cover the true parameters of robots
//! the tool has not seen. A seeded loop over random robots (platform mass, inertia, centre-of-mass
//! offset, friction, ε, wheel geometry) and random excitation runs (figure-eights and circles of
//! random size and speed, started from rest or moving, from an offset pose; four controllers;
//! with and without sensor noise, which the controller sees but the log does not) simulates each
//! run, identifies it and counts, per parameter, how often the truth lies in its interval.
//!
//! Before issue 27 a start from rest (a wheel crossing the Coulomb smoothing zone within one
//! tick, which neither the regressor's mid-point tanh nor the plant's RK4 resolve) biased the
//! estimates by tens of standard errors and the allowance `|θ(2T) − θ(T)|/3` did not bound it:
//! over the 1000 cases of `identify_coverage` the intervals covered the truth in 56 % (I) to 90 %
//! (c_L) of them; now 98.7–99.7 % (docs/identify.md §6).

use std::path::PathBuf;
use wmr_core::rng::SplitMix64;
use wmr_sim::identify;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

/// The parameters checked, with their true values from the robot.
fn truth(robot: &wmr_core::params::RobotParams) -> Vec<(&'static str, f64)> {
    let f = robot.friction;
    vec![
        ("m", robot.total_mass()),
        ("I", robot.yaw_inertia()),
        ("m_c_d", robot.platform_mass * robot.com_offset),
        ("platform_mass", robot.platform_mass),
        ("com_offset", robot.com_offset),
        ("platform_inertia", robot.platform_inertia),
        ("friction.viscous_right", f.viscous),
        ("friction.coulomb_right", f.coulomb),
        ("friction.viscous_left", f.viscous),
        ("friction.coulomb_left", f.coulomb),
    ]
}

/// One random case: a scenario text (true robot in `[robot]`, the geometry in `[model]`).
fn case(g: &mut SplitMix64) -> String {
    let (r, l) = (g.uniform_in(0.06, 0.12), g.uniform_in(0.15, 0.3));
    let eps = [0.05, 0.1, 0.2][(g.uniform_in(0.0, 3.0) as usize).min(2)];
    let robot = format!(
        "platform_mass = {}\nplatform_inertia = {}\ncom_offset = {}\nwheel_mass = {}\nwheel_radius = {r}\nhalf_track = {l}\n\
         [robot.friction]\nviscous = {}\ncoulomb = {}\nsmoothing = {eps}\n",
        g.uniform_in(8.0, 40.0),
        g.uniform_in(0.2, 1.5),
        g.uniform_in(-0.08, 0.1),
        g.uniform_in(0.3, 1.0),
        g.uniform_in(0.0, 0.1),
        g.uniform_in(0.02, 0.4),
    );
    // The geometry given to the fit: the true wheels and track, nothing else of the robot.
    let model = format!("wheel_radius = {r}\nhalf_track = {l}\n[model.friction]\nsmoothing = {eps}\n");
    let reference = if g.uniform_in(0.0, 1.0) < 0.6 {
        format!("kind = 'figure_eight'\namplitude = {}\nfrequency = {}\n", g.uniform_in(1.5, 3.5), g.uniform_in(0.15, 0.4))
    } else {
        format!("kind = 'circle'\nradius = {}\nspeed = {}\n", g.uniform_in(0.8, 3.0), g.uniform_in(0.3, 1.2))
    };
    let controller = ["kinematic_pd", "computed_torque", "sliding_mode", "ramsete"][(g.uniform_in(0.0, 4.0) as usize).min(3)];
    let velocity = if g.uniform_in(0.0, 1.0) < 0.5 { "[0.0, 0.0]".to_string() } else { format!("[{}, 0.0]", g.uniform_in(0.2, 1.0)) };
    let pose = format!("[{}, {}, {}]", g.uniform_in(-0.3, 0.3), g.uniform_in(-0.3, 0.3), g.uniform_in(-0.5, 0.5));
    let noise = if g.uniform_in(0.0, 1.0) < 0.4 {
        format!(
            "[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0.002, 0.002, 0.002]\nvelocity_std = [{}, {}]\n",
            g.uniform_in(0.002, 0.02),
            g.uniform_in(0.005, 0.05)
        )
    } else {
        String::new()
    };
    format!(
        "name = 'coverage'\n[simulation]\nduration = 12.0\nseed = {}\n[initial]\npose = {pose}\nvelocity = {velocity}\n\
         [reference]\n{reference}[robot]\n{robot}[model]\n{model}[[controller]]\nkind = '{controller}'\n{noise}",
        g.next_u64() % 1000
    )
}

/// Runs `n` cases from `seed`; returns (cases fitted, per parameter the cases covered). With
/// `WMR_COVERAGE_VERBOSE` set, each miss is printed with its scenario.
fn coverage(seed: u64, n: usize) -> (usize, Vec<(&'static str, usize)>) {
    let mut g = SplitMix64::new(seed);
    let mut fitted = 0;
    let mut covered: Vec<(&'static str, usize)> = Vec::new();
    for i in 0..n {
        let text = case(&mut g);
        let s = scenario::parse(&text, "coverage.toml", PathBuf::from(".")).unwrap_or_else(|e| panic!("case {i}: {e}\n{text}"));
        let (robot, geometry) = (s.scenario.robot, s.model);
        let rows = Prepared::new(s).unwrap().run(0, &RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows;
        let id = match identify::fit(&[&rows], &geometry) {
            Ok(id) => id,
            // A run that does not excite everything is refused, not a miss.
            Err(identify::IdentifyError::NotExcited { .. }) => continue,
            Err(e) => panic!("case {i}: {e}\n{text}"),
        };
        fitted += 1;
        let t = truth(&robot);
        if covered.is_empty() {
            covered = t.iter().map(|(name, _)| (*name, 0)).collect();
        }
        for ((name, value), slot) in t.iter().zip(&mut covered) {
            let e = id.estimate(name).unwrap();
            if e.ci95[0] <= *value && *value <= e.ci95[1] {
                slot.1 += 1;
            } else if std::env::var_os("WMR_COVERAGE_VERBOSE").is_some() {
                eprintln!(
                    "case {i}: {name} true {value} outside [{}, {}] (value {}, allowance {})\n{text}",
                    e.ci95[0], e.ci95[1], e.value, e.bias_allowance
                );
            }
        }
    }
    (fitted, covered)
}

fn check(seed: u64, n: usize) {
    let (fitted, covered) = coverage(seed, n);
    assert!(fitted * 10 >= n * 9, "only {fitted} of {n} cases could be identified");
    let table: Vec<String> = covered.iter().map(|(name, c)| format!("{name} {c}/{fitted}")).collect();
    eprintln!("identify coverage over {fitted} cases: {}", table.join(", "));
    for (name, c) in &covered {
        assert!(*c as f64 >= 0.95 * fitted as f64, "{name}: the 95 % interval covers the truth in {c} of {fitted} cases\n{table:?}");
    }
}

/// The default run's share: 100 cases (about 2 s in a release build).
#[test]
fn identify_coverage_quick() {
    check(27, 100);
}

/// The full check, 1000 cases (about 20 s): `cargo test --release -p wmr-sim --test sim
/// identify_coverage -- --ignored`.
#[test]
#[ignore]
fn identify_coverage() {
    check(2027, 1000);
}
