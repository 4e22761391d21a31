//! `wmr_sim::identify`: least-squares identification of m, I, m_c d and per-wheel friction,
//! checked against the true robots of simulations (ground truth), against synthetic data with a
//! known noise process (interval calibration), and on logs that cannot identify everything.

use std::path::PathBuf;
use wmr_core::params::{Friction, RobotParams};
use wmr_core::rng::SplitMix64;
use wmr_sim::disturbance_spec::DisturbanceSpec;
use wmr_sim::identify::{self, Estimate, IdentifyError, IdentifySettings};
use wmr_sim::log::LogRow;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario::{self, LoadedScenario};

fn rows_of(s: LoadedScenario) -> Vec<LogRow> {
    Prepared::new(s).unwrap().run(0, &RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows
}

/// The study's four excitation runs on the true robot of `target`.
fn excitation_rows(target: &LoadedScenario) -> Vec<Vec<LogRow>> {
    wmr_sim::study::excitation_for(target).unwrap().into_iter().map(rows_of).collect()
}

fn slices(runs: &[Vec<LogRow>]) -> Vec<&[LogRow]> {
    runs.iter().map(Vec::as_slice).collect()
}

/// The true values of every named estimate of `robot`.
fn truth(robot: &RobotParams) -> Vec<(&'static str, f64)> {
    let f = robot.friction;
    vec![
        ("m", robot.total_mass()),
        ("I", robot.yaw_inertia()),
        ("M_bar_11", robot.m_bar()[0]),
        ("M_bar_22", robot.m_bar()[1]),
        ("m_c_d", robot.platform_mass * robot.com_offset),
        ("friction.viscous_right", f.viscous),
        ("friction.coulomb_right", f.coulomb),
        ("friction.viscous_left", f.viscous),
        ("friction.coulomb_left", f.coulomb),
        ("platform_mass", robot.platform_mass),
        ("com_offset", robot.com_offset),
        ("platform_inertia", robot.platform_inertia),
        ("friction.viscous", f.viscous),
        ("friction.coulomb", f.coulomb),
    ]
}

fn est<'a>(id: &'a identify::Identification, name: &str) -> &'a Estimate {
    id.estimate(name).unwrap_or_else(|| panic!("no estimate {name}"))
}

/// Every estimate within `rel` of the truth and its interval containing the truth.
fn check_recovered(id: &identify::Identification, robot: &RobotParams, rel: f64) {
    for (name, t) in truth(robot) {
        let e = est(id, name);
        assert!(((e.value - t) / t).abs() < rel, "{name}: {} vs true {t}\n{}", e.value, id.report_text());
        assert!(e.ci95[0] <= t && t <= e.ci95[1], "{name}: true {t} outside [{}, {}]\n{}", e.ci95[0], e.ci95[1], id.report_text());
        assert!(e.ci95[0] < e.value && e.value < e.ci95[1] && e.std_error > 0.0, "{name}: {e:?}");
    }
}

/// The done-when test: the study's true robot (25 kg platform, d = 0.0788 m, friction 0.04 /
/// 0.15) from its excitation logs, every parameter within 2 % and inside its 95 % interval,
/// and the written `[model]` parses back as a scenario's model.
#[test]
fn study_robot_is_recovered_from_its_excitation_logs() {
    let target = scenario::builtin("study_line").unwrap().unwrap();
    let robot = target.scenario.robot;
    assert_eq!((robot.platform_mass, robot.com_offset, robot.friction.coulomb), (25.0, 0.0788, 0.15));
    let runs = excitation_rows(&target);
    // The geometry comes from the nominal model (17 kg, no friction): nothing but r, L, the
    // wheels and ε is taken from it.
    let id = identify::fit(&slices(&runs), &target.model).unwrap();
    check_recovered(&id, &robot, 0.02);
    // Far better than 2 % in fact (noise-free logs; the residual is the O(T²) discretisation).
    check_recovered(&id, &robot, 1e-4);
    assert_eq!(id.samples, runs.iter().map(|r| r.len() - 1).sum::<usize>());
    assert!(id.r_squared.iter().all(|&r| r > 0.9999), "{:?}", id.r_squared);
    assert!(id.rmse.iter().all(|&r| r < 1e-3), "{:?}", id.rmse);
    assert!(id.condition_number > 1.0 && id.condition_number < 100.0, "{}", id.condition_number);
    assert!(id.warnings.is_empty(), "{:?}", id.warnings);
    assert!(id.blocks >= 20, "{}", id.blocks);
    // The model: geometry given, the rest identified.
    let m = id.model;
    assert_eq!((m.wheel_radius, m.half_track, m.wheel_mass, m.wheel_spin_inertia, m.wheel_yaw_inertia), {
        let g = target.model;
        (g.wheel_radius, g.half_track, g.wheel_mass, g.wheel_spin_inertia, g.wheel_yaw_inertia)
    });
    assert!((m.platform_mass - 25.0).abs() < 1e-3 && (m.friction.viscous - 0.04).abs() < 1e-5);
    // It loads back as a scenario's [model], bit for bit.
    let text = id.model_toml("test");
    let back = identify::parse_model_toml(&text, "model.toml").unwrap();
    assert_eq!(back, m);
    let scen =
        scenario::parse(&format!("name = 'x'\n{text}\n[[controller]]\nkind = 'computed_torque'\n"), "x.toml", PathBuf::from(".")).unwrap();
    assert_eq!(scen.model, m);
    // The report names every estimate.
    let rep = id.report_text();
    for (name, _) in truth(&robot) {
        assert!(rep.contains(name), "{name} missing from\n{rep}");
    }
}

/// A second robot (lighter, centre of mass behind the axle, other wheels, more Coulomb and less
/// viscous friction, another ε) is recovered just as well: nothing is tuned to the study robot.
#[test]
fn second_robot_is_recovered() {
    let text = "name = 'other'\n[robot]\nplatform_mass = 11.0\nwheel_mass = 0.8\nplatform_inertia = 0.21\n\
                wheel_spin_inertia = 0.004\nwheel_yaw_inertia = 0.002\ncom_offset = -0.03\nhalf_track = 0.19\n\
                wheel_radius = 0.075\n[robot.friction]\nviscous = 0.012\ncoulomb = 0.35\nsmoothing = 0.05\n";
    let target = scenario::parse(text, "other.toml", PathBuf::from(".")).unwrap();
    let robot = target.scenario.robot;
    // The geometry given: the true robot's wheels and track (its masses are not used).
    let geometry = RobotParams {
        platform_mass: 1.0,
        platform_inertia: 1.0,
        com_offset: 0.0,
        friction: Friction { smoothing: 0.05, ..Friction::default() },
        ..robot
    };
    let id = identify::fit(&slices(&excitation_rows(&target)), &geometry).unwrap();
    check_recovered(&id, &robot, 0.02);
    assert_eq!(id.smoothing, 0.05);
    assert!(id.model.com_offset < 0.0);
}

/// The intervals are calibrated: synthetic logs generated exactly from the regression model
/// with a known, strongly autocorrelated noise (AR(1), correlation time 0.2 s) on the torques.
/// Over 60 replicates the 95 % intervals of the seven parameters cover the truth about 95 % of
/// the time; intervals that ignore the correlation (one-tick blocks: White's estimator) are far
/// too narrow on the same data.
#[test]
fn intervals_are_calibrated_under_autocorrelated_noise() {
    let geometry: RobotParams = RobotParams::default();
    let (r, l, eps) = (geometry.wheel_radius, geometry.half_track, 0.1);
    let theta = [20.0, 0.7, 1.2, 0.03, 0.12, 0.05, 0.09];
    let names = identify::THETA_NAMES;
    let dt = 0.01;
    let n = 6000; // 60 s
    let rho = (-dt / 0.2f64).exp();
    let (mut covered, mut covered_white, mut total) = (0, 0, 0);
    for rep in 0..60u64 {
        let mut g = SplitMix64::new(1000 + rep);
        // Smooth velocities: sums of sinusoids with random phases.
        let ph: Vec<f64> = (0..6).map(|_| g.uniform_in(0.0, std::f64::consts::TAU)).collect();
        let nu = |t: f64| {
            [
                0.5 + 0.4 * (0.7 * t + ph[0]).sin() + 0.2 * (1.9 * t + ph[1]).sin() + 0.1 * (3.1 * t + ph[2]).sin(),
                0.9 * (0.5 * t + ph[3]).sin() + 0.5 * (1.3 * t + ph[4]).sin() + 0.3 * (2.9 * t + ph[5]).sin(),
            ]
        };
        let mut noise = [0.0f64; 2];
        let mut rows = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let t = k as f64 * dt;
            let (a, b) = (nu(t), nu(t + dt));
            // The regression model itself (docs/identify.md): midpoint velocity, forward difference.
            let (vd, wd) = ((b[0] - a[0]) / dt, (b[1] - a[1]) / dt);
            let (v, w) = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
            let (pr, pl) = ((v + l * w) / r, (v - l * w) / r);
            let common = 0.5 * r * (theta[0] * vd - theta[2] * w * w);
            let yaw = 0.5 * r * (theta[1] * wd + theta[2] * v * w) / l;
            for e in &mut noise {
                *e = rho * *e + (1.0 - rho * rho).sqrt() * 0.05 * g.normal();
            }
            let tau_r = common + yaw + theta[3] * pr + theta[4] * (pr / eps).tanh() + noise[0];
            let tau_l = common - yaw + theta[5] * pl + theta[6] * (pl / eps).tanh() + noise[1];
            rows.push(LogRow { t, nu: a, torque: [tau_r, tau_l], ..LogRow::default() });
        }
        let settings = IdentifySettings { bias_allowance: false, block_duration: 3.0, ..Default::default() };
        let id = identify::fit_with(&[&rows], &geometry, &settings).unwrap();
        let white =
            identify::fit_with(&[&rows], &geometry, &IdentifySettings { block_duration: dt / 2.0, min_blocks: 2, ..settings }).unwrap();
        for (j, name) in names.iter().enumerate() {
            let (e, w) = (est(&id, name), est(&white, name));
            assert_eq!(e.value, w.value);
            covered += usize::from(e.ci95[0] <= theta[j] && theta[j] <= e.ci95[1]);
            covered_white += usize::from(w.ci95[0] <= theta[j] && theta[j] <= w.ci95[1]);
            total += 1;
        }
    }
    let (p, pw) = (covered as f64 / total as f64, covered_white as f64 / total as f64);
    eprintln!("coverage: blocks {p}, one-tick blocks {pw}");
    assert!((0.88..=0.995).contains(&p), "block intervals cover {p}");
    assert!(pw < 0.6, "one-tick blocks cover {pw}: the test cannot tell good intervals from bad");
}

/// A straight line only (ω ≡ 0): the yaw inertia and m_c d are not excited; the fit refuses
/// and names them, instead of returning numbers.
#[test]
fn straight_line_only_names_the_unexcited_parameters() {
    let text = "name = 'straight'\n[simulation]\nduration = 10.0\n[initial]\npose = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0]\n\
                [reference]\nkind = 'line'\nspeed = 0.5\n[robot.friction]\nviscous = 0.04\ncoulomb = 0.15\n[[controller]]\nkind = 'kinematic_pd'\n";
    let s = scenario::parse(text, "straight.toml", PathBuf::from(".")).unwrap();
    let geometry = s.model;
    let rows = rows_of(s);
    assert!(rows.iter().all(|r| r.nu[1] == 0.0), "the run should not turn");
    assert!(rows.iter().any(|r| r.nu[0] > 0.4), "the run should move");
    match identify::fit(&[&rows], &geometry) {
        Err(IdentifyError::NotExcited { parameters, .. }) => {
            assert_eq!(parameters, ["M_bar_22", "m_c_d"]);
        }
        other => panic!("expected NotExcited, got {other:?}"),
    }
    let msg = identify::fit(&[&rows], &geometry).unwrap_err().to_string();
    assert!(msg.contains("M_bar_22") && msg.contains("m_c_d") && msg.contains("yaw acceleration"), "{msg}");
}

/// A robot standing still excites nothing: every parameter is named.
#[test]
fn standing_still_names_every_parameter() {
    let rows: Vec<LogRow> = (0..1000).map(|k| LogRow { t: k as f64 * 1e-3, ..LogRow::default() }).collect();
    let err = identify::fit(&[&rows], &RobotParams::default()).unwrap_err();
    match &err {
        IdentifyError::NotExcited { parameters, condition_number, .. } => {
            assert_eq!(parameters.len(), identify::N_THETA);
            assert!(condition_number.is_infinite());
        }
        other => panic!("expected NotExcited, got {other:?}"),
    }
}

/// Nearly collinear columns (the two wheels' friction on a steady circle, where each wheel turns
/// at one speed so `b φ̇` and `c tanh(φ̇/ε)` are both constant) are refused by the condition
/// number, naming the friction parameters.
#[test]
fn steady_circle_cannot_separate_viscous_from_coulomb() {
    let geometry = RobotParams::default();
    // Exact steady circle: constant ν, torque of the model; tiny sinusoidal wobble so no column is
    // exactly zero.
    let (v0, w0) = (0.5, 0.5);
    let rows: Vec<LogRow> = (0..5000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let nu = [v0 + 1e-9 * (3.0 * t).sin(), w0 + 1e-9 * (2.0 * t).cos()];
            LogRow { t, nu, torque: [0.3, 0.2], ..LogRow::default() }
        })
        .collect();
    match identify::fit(&[&rows], &geometry) {
        Err(IdentifyError::NotExcited { parameters, condition_number, detail }) => {
            eprintln!("{parameters:?} {condition_number} {detail}");
            assert!(condition_number > 1e5, "{condition_number}");
            assert!(parameters.iter().any(|p| p.starts_with("friction.")), "{parameters:?}");
            assert!(detail.contains("condition number"), "{detail}");
        }
        other => panic!("expected NotExcited, got {other:?}"),
    }
}

/// Rows with non-finite values and concatenated logs (time restarting) are skipped pairwise, not
/// fatal; the estimates are unchanged to within their intervals.
#[test]
fn bad_rows_and_concatenated_logs_are_skipped() {
    let target = scenario::builtin("study_line").unwrap().unwrap();
    let runs = excitation_rows(&target);
    let mut joined: Vec<LogRow> = runs.iter().flatten().copied().collect();
    joined[5000].torque[1] = f64::NAN;
    joined[7000].nu[0] = f64::INFINITY;
    let id = identify::fit(&[&joined], &target.model).unwrap();
    // Two pairs per bad row, one per restart of the clock between the four runs.
    assert_eq!(id.skipped, 2 + 2 + 3);
    check_recovered(&id, &target.scenario.robot, 1e-4);
    assert!(id.warnings.iter().any(|w| w.contains("skipped")), "{:?}", id.warnings);
}

/// Unlogged disturbance torques act on the plant, and in closed loop the acceleration responds to
/// them: the fit warns that the estimates are biased (R² well below 1).
#[test]
fn disturbed_logs_warn_about_bias() {
    let target = scenario::builtin("study_line").unwrap().unwrap();
    let mut s = wmr_sim::study::excitation_for(&target).unwrap().swap_remove(1);
    s.scenario.disturbances.push(DisturbanceSpec::TorqueNoise {
        std: [0.3, 0.3],
        bandwidth: 5.0,
        seed: Some(3),
        start: 0.0,
        end: f64::INFINITY,
    });
    let rows = rows_of(s);
    let id = identify::fit(&[&rows], &target.model).unwrap();
    assert!(id.r_squared.iter().all(|&r| r < identify::R2_WARN), "{:?}", id.r_squared);
    assert!(id.warnings.iter().any(|w| w.contains("biases the estimates")), "{:?}", id.warnings);
}

#[test]
fn bad_settings_and_too_few_rows_are_errors() {
    let g = RobotParams::default();
    let rows: Vec<LogRow> = (0..10).map(|k| LogRow { t: k as f64, ..LogRow::default() }).collect();
    assert!(matches!(identify::fit(&[&rows], &g), Err(IdentifyError::TooFewSamples { found: 9, .. })));
    let bad = IdentifySettings { smoothing: Some(0.0), ..Default::default() };
    let msg = identify::fit_with(&[&rows], &g, &bad).unwrap_err().to_string();
    assert!(msg.contains("smoothing") && msg.contains("> 0"), "{msg}");
    let bad_geo = RobotParams { wheel_radius: -0.1, ..g };
    let msg = identify::fit(&[&rows], &bad_geo).unwrap_err().to_string();
    assert!(msg.contains("wheel_radius") && msg.contains("-0.1"), "{msg}");
}

/// A log with a bad value is an error naming the file, the column and the line.
#[test]
fn bad_log_value_names_file_column_and_line() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("wmr-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.csv");
    std::fs::write(&p, "t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm\n0.0,0.1,0.0,0.2,0.2\n0.001,0.1,0.0,nan,0.2\n").unwrap();
    let msg = wmr_sim::log::read_training_columns(&p).unwrap_err().to_string();
    assert!(msg.contains("bad.csv") && msg.contains("tau_r_Nm") && msg.contains(":3:4") && msg.contains("nan"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}
