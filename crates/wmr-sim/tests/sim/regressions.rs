//! Regression tests for the bugs the fuzz harness (`tests/fuzz.rs`, `docs/fuzzing.md`) found:
//! one test per bug, named `issue_<what went wrong>`, with the minimal input as a literal; and
//! the regression tests of the messages of issue 9 (named after what they guard).

use std::path::PathBuf;
use wmr_sim::error::InputError;
use wmr_sim::scenario::{self, LoadedScenario};

fn parse(text: &str) -> Result<LoadedScenario, InputError> {
    scenario::parse(text, "regression.toml", PathBuf::from("."))
}

/// The issues of an invalid scenario as `(key, line)`.
fn issues(text: &str) -> Vec<(String, Option<(usize, usize)>)> {
    match parse(text) {
        Err(InputError::Invalid { file, issues }) => {
            assert_eq!(file, "regression.toml");
            issues.into_iter().map(|i| (i.key, i.line)).collect()
        }
        Err(e) => panic!("expected a list of issues, got {e}"),
        Ok(_) => panic!("expected the scenario to be refused:\n{text}"),
    }
}

/// Bug: the validation-error locator (`scenario::locate`) computed each line's byte offset as
/// the sum of `lines()` lengths + 1, which is one byte short per line in a CRLF file. The wrong
/// offset then sliced the text in the middle of a multi-byte character: a panic ("byte index 34
/// is not a char boundary; it is inside '本'") instead of an error message. Found by
/// `scenario_crlf_same_errors` / `scenario_mutated_builtin` (CRLF + a comment in Japanese).
/// Fix: track the real offset of every line (`split_inclusive('\n')`).
#[test]
fn issue_crlf_validation_error_panics_on_multibyte_comment() {
    let text = "name = \"x\"\r\n\r\n[simulation] # 日本\r\nduration = -1.0\r\n";
    let found = issues(text);
    assert!(found.iter().all(|(k, l)| k == "simulation.duration" && *l == Some((4, 1))), "{found:?}");
    let msg = parse(text).unwrap_err().to_string();
    assert!(msg.starts_with("regression.toml:4:1: key `simulation.duration` = -1"), "{msg}");
}

/// Bug (same root cause): without multi-byte text the wrong offset did not panic, but it made
/// the key at the offset a different one, so every validation error of a CRLF file came without
/// its line number, where the same file with LF endings had it. Found by
/// `scenario_crlf_same_errors` (minimal input: the `motors` built-in with a value replaced).
#[test]
fn issue_crlf_validation_errors_lose_their_line() {
    let lf = "name = \"motors\"\n\n[motors]\nback_emf_constant = -1e308\n";
    let crlf = lf.replace('\n', "\r\n");
    let expected = vec![("motors.back_emf_constant".to_string(), Some((4, 1)))];
    assert_eq!(issues(lf), expected);
    assert_eq!(issues(&crlf), expected);
}

/// Bug: a tiny `plant_step` makes `control_period / plant_step` astronomically large;
/// `SimulationSpec::substeps` saturates it to `u64::MAX`, validation accepted it, and
/// `Setup::new` truncated it with `as u32` — so the run silently used another control period
/// (4.3e-299 s here instead of 1 ms; with `plant_step = 2^-32`, `control_period = 1` it became 0
/// plant steps per tick and the plant never moved). Found by `scenario_mutated_builtin` (its
/// check that the run's `T_c` is the file's). Fix: validation refuses more than
/// `MAX_SUBSTEPS = u32::MAX` plant steps per control period, and `Setup::new` converts with
/// `u32::try_from` instead of `as`.
#[test]
fn issue_tiny_plant_step_truncates_substeps() {
    for (plant_step, control_period) in [("1e-308", "0.001"), ("2.3283064365386963e-10", "1.0")] {
        let text = format!("name = \"x\"\n[simulation]\nduration = 30.0\nplant_step = {plant_step}\ncontrol_period = {control_period}\n");
        let found = issues(&text);
        assert_eq!(found, vec![("simulation.plant_step".to_string(), Some((4, 1)))], "{text}");
        let msg = parse(&text).unwrap_err().to_string();
        assert!(msg.contains("at most 4294967295 plant steps per control period"), "{msg}");
    }
    // A scenario that skipped validation is refused by the run setup rather than truncated.
    let mut loaded = parse("name = \"x\"\n").unwrap();
    loaded.scenario.simulation.plant_step = 1e-308;
    let e = wmr_sim::build::setup(&loaded).unwrap_err().to_string();
    assert!(e.contains("simulation.control_period"), "{e}");
    // The largest accepted ratio still builds.
    let ok = parse("name = \"x\"\n[simulation]\nduration = 1.0\nplant_step = 0.25\ncontrol_period = 1.0\n").unwrap();
    assert_eq!(wmr_sim::build::setup(&ok).unwrap().substeps, 4);
}

/// Bug: `duration = 1e300` is a finite positive number, so validation accepted it; its tick
/// count `round(duration / T_c)` saturates to `u64::MAX`, and the runner's `ticks / log_every +
/// 1` overflowed: a panic ("attempt to add with overflow") before the first tick (and, in a
/// release build, a wrap to 0 and a run that never ends). Found while reviewing what the fuzz
/// harness has to skip (runs too long to simulate). Fix: validation refuses more than
/// `MAX_TICKS = 2^53` ticks (beyond which `t_k = k T_c` is not exact in f64), and the runner
/// adds with `saturating_add`.
#[test]
fn issue_huge_duration_overflows_tick_count() {
    let text = "name = \"x\"\n[simulation]\nduration = 1e300\n";
    assert_eq!(issues(text), vec![("simulation.duration".to_string(), Some((3, 1)))]);
    let msg = parse(text).unwrap_err().to_string();
    assert!(msg.contains("at most 9007199254740992 control periods"), "{msg}");
    // 10^9 s at 1 ms (10^12 ticks) is accepted; 10^13 s (10^16 > 2^53 ticks) is not.
    assert!(parse("name = \"x\"\n[simulation]\nduration = 1e9\n").is_ok());
    assert!(parse("name = \"x\"\n[simulation]\nduration = 1e13\n").is_err());
}

/// Bug: with `control_period = inf` (> 0, so the metrics settings were still built) the
/// metrics check reported its own copy of the control period as `metrics.control_period`, a key
/// that exists neither in the file nor in the schema (next to the right
/// `simulation.control_period`). Found by
/// `every_parse_error_names_a_key_in_the_file_or_the_schema_with_its_line`. Fix: only the
/// metrics' own keys are reported from that check; the others are `[simulation]`'s, checked
/// there.
#[test]
fn issue_infinite_control_period_reported_under_metrics() {
    let text = "name = \"x\"\n[simulation]\ncontrol_period = inf\n";
    let found = issues(text);
    assert!(found.iter().all(|(k, _)| k.starts_with("simulation.")), "{found:?}");
    assert!(found.contains(&("simulation.control_period".to_string(), Some((3, 1)))), "{found:?}");
}

/// Finite waypoint times a subnormal apart (`[0, 5e-324, 1]`) made every spline coefficient
/// overflow: the reference was NaN and the run "diverged" blaming the state. Now the spline
/// refuses them, naming the waypoints.
#[test]
fn issue_subnormal_waypoint_spacing_gives_nan_reference() {
    let e = wmr_sim::spline::WaypointSpline::new(&[0.0, 5e-324, 1.0], &[0.0, 1.0, 2.0], &[0.0, 0.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("waypoints 0 and 1"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Issue 9 (hostile inputs, round 2): semantics and physics
// ---------------------------------------------------------------------------------------------

fn sweep_err(text: &str) -> String {
    match wmr_sim::sweep::Sweep::parse(text, "s.toml", std::path::Path::new(".")) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("expected the sweep to be refused:\n{text}"),
    }
}

/// Bug: two axes on one key (or one on a table and one on a key inside it) were accepted; the
/// later write won, so the rows recorded masses 10 and 20 for runs that both used 30. Overlapping
/// key paths are now an error on the later axis that names the earlier one with its line.
#[test]
fn overlapping_sweep_axes_are_an_error() {
    let cases: &[(&str, &str, &str, &str)] = &[
        ("robot.platform_mass", "[10.0, 20.0]", "robot.platform_mass", "[30.0]"),
        ("robot", "[{ platform_mass = 10.0 }]", "robot.platform_mass", "[30.0]"),
        ("robot.platform_mass", "[30.0]", "robot", "[{ platform_mass = 10.0 }]"),
        ("controller[1].gains.k4", "[[5.0, 5.0]]", "controller[1].gains.k4[1]", "[7.0]"),
        ("disturbance", "[[]]", "disturbance[0].mass", "[1.0]"),
    ];
    for (a, va, b, vb) in cases {
        let base = if a.starts_with("disturbance") || b.starts_with("disturbance") {
            "[base]\nname = 'x'\n[[base.disturbance]]\nkind = 'payload'\nmass = 2.0\n"
        } else {
            "base = 'line'\n"
        };
        let text = format!("{base}[[axis]]\nkey = '{a}'\nvalues = {va}\n[[axis]]\nkey = '{b}'\nname = 'second'\nvalues = {vb}\n");
        let msg = sweep_err(&text);
        let lines: Vec<&str> = text.lines().collect();
        let line_b = lines.iter().rposition(|l| *l == format!("key = '{b}'")).unwrap() + 1;
        let line_a = text.lines().position(|l| l == format!("key = '{a}'")).unwrap() + 1;
        assert!(msg.contains(&format!("s.toml:{line_b}:1: key `axis[1].key`")), "{a} / {b}: {msg}");
        assert!(msg.contains(&format!("axis[0].key = \"{a}\" (s.toml:{line_a})")), "{a} / {b}: {msg}");
        assert!(msg.contains("overlap"), "{msg}");
    }
    // Two keys of one axis that overlap, too.
    let msg = sweep_err("base = 'line'\n[[axis]]\nkey = ['robot.platform_mass', 'robot.platform_mass']\nvalues = [10.0]\n");
    assert!(msg.contains("axis[0].key[1]") && msg.contains("same axis"), "{msg}");
    // Neighbours that do not overlap are fine.
    for (a, b) in [("controller[1].gains.k4[0]", "controller[1].gains.k4[1]"), ("robot.wheel_radius", "model.wheel_radius")] {
        let text = format!("base = 'line'\n[[axis]]\nkey = '{a}'\nvalues = [1.0]\n[[axis]]\nkey = '{b}'\nvalues = [0.1]\n");
        wmr_sim::sweep::Sweep::parse(&text, "s.toml", std::path::Path::new(".")).unwrap();
    }
}

/// Bug: a tune file with the same gain twice (or `gains.k4` and `gains.k4[0]`) reported two
/// values for one gain.
#[test]
fn overlapping_tune_gains_are_an_error() {
    let base = "scenarios = ['line']\ncontroller = 'computed_torque'\nobjective = 'pos_rms_m'\n";
    for (a, b) in [("gains.k4[0]", "gains.k4[0]"), ("gains.k4[0]", "gains.k4"), ("kinematic", "kinematic.ky")] {
        let text = format!("{base}[[gain]]\nkey = '{a}'\nstart = 1.0\n[[gain]]\nkey = '{b}'\nstart = 2.0\n");
        let msg = wmr_sim::tune::Tuning::parse(&text, "t.toml", std::path::Path::new(".")).unwrap_err().to_string();
        assert!(msg.contains("t.toml:8:1: key `gain[1].key`") && msg.contains(&format!("gain[0].key = \"{a}\" (t.toml:5)")), "{msg}");
    }
}

/// Bug: a `uniform` axis over ±1.7e308 computed `lo + (hi − lo)·u` with an infinite width and
/// drew `inf` (and NaN at u = 0). Draws are now finite and inside the bounds; a `normal` axis
/// whose draws could overflow is refused.
#[test]
fn uniform_axis_over_huge_range_stays_finite() {
    let sweep = |dist: &str| {
        let text = format!("base = 'line'\nsamples = 500\n[[axis]]\nkey = 'initial.pose[2]'\n{dist}\n");
        wmr_sim::sweep::Sweep::parse(&text, "s.toml", std::path::Path::new("."))
    };
    for (dist, lo, hi) in [
        ("dist = 'uniform'\nmin = -1.7e308\nmax = 1.7e308", -1.7e308, 1.7e308),
        ("dist = 'uniform'\nmin = -1.7976931348623157e308\nmax = 1.7976931348623157e308", f64::MIN, f64::MAX),
        ("dist = 'log_uniform'\nmin = 1e-300\nmax = 1.7976931348623157e308", 1e-300, f64::MAX),
    ] {
        let s = sweep(dist).unwrap();
        for i in 0..s.points() {
            let x = s.point(i)[0].as_float().unwrap();
            assert!(x.is_finite() && (lo..=hi).contains(&x), "{dist}: point {i} drew {x}");
        }
    }
    let msg = sweep("dist = 'normal'\nmean = 0.0\nstd = 1e308").unwrap_err().to_string();
    assert!(msg.contains("axis[0].std") && msg.contains("finite"), "{msg}");
    let s = sweep("dist = 'normal'\nmean = 1e300\nstd = 1e300").unwrap();
    assert!((0..s.points()).all(|i| s.point(i)[0].as_float().unwrap().is_finite()));
}

/// Bug: `duration` not a whole number of control periods was rounded silently (1.0 s at
/// 0.4 s ran to 1.2 s; at 0.3 s it stopped at 0.9 s). Now an error naming both keys and the
/// nearest valid durations; `20.0 / 0.001` (not exact in binary) still passes.
#[test]
fn duration_not_a_multiple_of_control_period_is_an_error() {
    for (d, tc, near) in [("1.0", "0.4", "0.8 s and 1.2 s"), ("1.0", "0.3", "0.9 s and 1.2 s"), ("20.0005", "0.001", "20 s and 20.001 s")] {
        let text = format!("name = \"x\"\n[simulation]\nduration = {d}\nplant_step = {tc}\ncontrol_period = {tc}\n");
        assert_eq!(issues(&text), vec![("simulation.duration".to_string(), Some((3, 1)))], "{text}");
        let msg = parse(&text).unwrap_err().to_string();
        assert!(msg.contains("simulation.control_period") && msg.contains(near), "{msg}");
    }
    for (d, h, tc) in [("20.0", "0.001", "0.001"), ("0.9", "0.3", "0.3"), ("30.0", "0.0005", "0.001"), ("42.0", "0.001", "0.01")] {
        let text = format!("name = \"x\"\n[simulation]\nduration = {d}\nplant_step = {h}\ncontrol_period = {tc}\n");
        parse(&text).unwrap_or_else(|e| panic!("{d} / {tc}: {e}"));
    }
    // Every built-in scenario passes the rule.
    for (name, text) in scenario::BUILTIN {
        scenario::parse(text, name, PathBuf::from(".")).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

fn final_row(text: &str) -> wmr_sim::log::LogRow {
    let p = wmr_sim::runner::Prepared::new(parse(text).unwrap()).unwrap();
    let rec = p.run(0, &wmr_sim::runner::RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap();
    *rec.rows.last().unwrap()
}

/// Bug: with `duration` rounded down to the tick grid, a `pose_jump` validated as inside the run
/// (0.95 s of a 1.0 s run at T_c = 0.3 s) never fired. Every event before `duration` now fires at
/// the first tick at or after its time, the last tick included — also when the last tick falls a
/// rounding error (within the 1e-9 tolerance) short of `duration`.
#[test]
fn event_inside_the_run_fires_at_the_first_tick_at_or_after_it() {
    let run = |d: &str, tc: &str, time: &str| {
        final_row(&format!(
            "name = \"x\"\n[simulation]\nduration = {d}\nplant_step = {tc}\ncontrol_period = {tc}\n\
             [[controller]]\nkind = 'kinematic_pd'\n[controller.gains]\nkp = 0.01\nkd = 0.0\n\
             [[disturbance]]\nkind = 'pose_jump'\ntime = {time}\ndelta = [0.0, 5.0, 0.0]\n"
        ))
    };
    // At 0.89 s of a 0.9 s run with ticks every 0.3 s: fires at the last tick, t = 0.9 s.
    let row = run("0.9", "0.3", "0.89");
    assert!((row.t - 0.9).abs() < 1e-12 && row.pose[1] > 4.0, "{row:?}");
    // Just before the end of a run whose last tick is 1 ulp-ish short of `duration`.
    let row = run("1.0000000009", "0.001", "1.0000000008");
    assert!(row.pose[1] > 4.0, "the event never fired: {row:?}");
    // Between ticks: fires at the next one, not before.
    let p = wmr_sim::runner::Prepared::new(
        parse(
            "name = \"x\"\n[simulation]\nduration = 1.0\nplant_step = 0.1\ncontrol_period = 0.1\n[[controller]]\nkind = 'kinematic_pd'\n\
             [controller.gains]\nkp = 0.01\nkd = 0.0\n\
             [[disturbance]]\nkind = 'pose_jump'\ntime = 0.45\ndelta = [0.0, 5.0, 0.0]\n",
        )
        .unwrap(),
    )
    .unwrap();
    let rows = p.run(0, &wmr_sim::runner::RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows;
    let first = rows.iter().position(|r| r.pose[1] > 4.0).unwrap();
    assert!((rows[first].t - 0.5).abs() < 1e-12, "fired at {}", rows[first].t);
}

/// A measurement window with no control tick in it (sensor noise over [0.95, 0.99) s with ticks
/// every 0.1 s), or a torque window between two RK4 stage times, was accepted and never acted.
#[test]
fn disturbance_window_that_never_acts_is_an_error() {
    let sim = "name = \"x\"\n[simulation]\nduration = 1.0\nplant_step = 0.1\ncontrol_period = 0.1\n";
    for (d, key) in [
        ("kind = 'sensor_noise'\npose_std = [0.1, 0.1, 0.1]\nstart = 0.95\nend = 0.99\n", "disturbance[0].end"),
        ("kind = 'delay'\nticks = 2\nstart = 0.41\nend = 0.45\n", "disturbance[0].end"),
        ("kind = 'torque_step'\namplitude = [1.0, 1.0]\nstart = 0.41\nend = 0.44\n", "disturbance[0].end"),
    ] {
        let text = format!("{sim}[[disturbance]]\n{d}");
        let found = issues(&text);
        assert_eq!(found.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>(), [key], "{text}");
    }
    // A window holding a tick (the last one, too) or a stage time is accepted.
    for d in [
        "kind = 'sensor_noise'\npose_std = [0.1, 0.1, 0.1]\nstart = 0.95\n",
        "kind = 'delay'\nticks = 2\nstart = 0.4\nend = 0.41\n",
        "kind = 'torque_step'\namplitude = [1.0, 1.0]\nstart = 0.44\nend = 0.46\n",
        "kind = 'torque_step'\namplitude = [1.0, 1.0]\nstart = 0.98\nend = 1.0\n",
    ] {
        parse(&format!("{sim}[[disturbance]]\n{d}")).unwrap_or_else(|e| panic!("{d}: {e}"));
    }
}

/// Bug: with DC motors, the nominal inverse motor model turned the measured ν into wheel speeds
/// with the *true* robot's geometry, which a controller cannot know (MODEL §5; the PD loop of the
/// same tick used the model's). The applied voltage now follows the closed form
/// `u = R_a τ_cmd/(η N K_t) + K_b N φ̇` with `φ̇` from the model's wheel radius and half-track.
#[test]
fn voltage_conversion_uses_model_geometry() {
    let text = "name = \"geom\"\n[simulation]\nduration = 0.2\n[initial]\nvelocity = [0.4, 0.8]\n[motors]\n\
                [model]\nwheel_radius = 0.08\nhalf_track = 0.3\n[[controller]]\nkind = 'computed_torque'\n";
    let loaded = parse(text).unwrap();
    let (robot, model, motor) = (loaded.scenario.robot, loaded.model, loaded.model_motors.unwrap());
    assert!(robot.wheel_radius != model.wheel_radius && robot.half_track != model.half_track);
    let p = wmr_sim::runner::Prepared::new(loaded).unwrap();
    let rows = p.run(0, &wmr_sim::runner::RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap().rows;
    let (mut checked, mut distinct) = (0, 0);
    for row in rows.iter().step_by(20) {
        let nu = wmr_core::nalgebra::Vector2::new(row.nu[0], row.nu[1]);
        let phi = wmr_core::kinematics::wheel_speeds(&model, nu);
        let phi_true = wmr_core::kinematics::wheel_speeds(&robot, nu);
        for w in 0..2 {
            let u = motor.voltage_for_torque(row.torque_cmd[w], phi[w]);
            if u.abs() >= motor.voltage_limit {
                continue;
            }
            assert!(
                (row.voltage[w] - u).abs() <= 1e-9 * u.abs().max(1.0),
                "t = {}: applied {} V, model geometry gives {u} V",
                row.t,
                row.voltage[w]
            );
            let wrong = motor.voltage_for_torque(row.torque_cmd[w], phi_true[w]);
            distinct += usize::from((u - wrong).abs() > 1e-2);
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} unsaturated samples");
    assert!(distinct * 2 >= checked, "the true geometry gives the same voltages: the test would not see the bug");
}

/// Sweeps over `simulation.control_period` or `simulation.duration` keep working under the
/// whole-number-of-periods rule: a point that breaks it is a row of `invalid` runs naming both
/// keys, never an abort of the sweep.
#[test]
fn sweep_over_control_period_gives_invalid_rows_not_an_abort() {
    let text = "base = 'line'\n[[axis]]\nkey = 'simulation.duration'\nvalues = [0.9, 1.0]\n\
                [[axis]]\nkey = ['simulation.plant_step', 'simulation.control_period']\nname = 'tc'\nvalues = [0.001, 0.3]\n";
    let s = wmr_sim::sweep::Sweep::parse(text, "s.toml", std::path::Path::new(".")).unwrap();
    let status: Vec<Vec<wmr_sim::sweep::RowStatus>> =
        (0..s.points()).map(|i| s.run_point(i).rows.iter().map(|r| r.status).collect()).collect();
    // Points: (0.9, 1 ms), (0.9, 0.3 s), (1.0, 1 ms), (1.0, 0.3 s): only the last breaks the rule
    // (the second may diverge: a 0.3 s control period is too slow for these gains).
    let invalid: Vec<bool> = status.iter().map(|p| p.iter().all(|s| *s == wmr_sim::sweep::RowStatus::Invalid)).collect();
    assert_eq!(invalid, [false, false, false, true], "{status:?}");
    let bad = s.run_point(3);
    assert!(bad.rows[0].message.contains("simulation.duration") && bad.rows[0].message.contains("simulation.control_period"));
}

/// The work estimate of a sweep (`--allow-long`) follows axes over `simulation.duration` and
/// `simulation.plant_step`, and counts the points of its shard only.
#[test]
fn sweep_work_estimate_follows_duration_axes_and_shards() {
    let parse = |t: &str| wmr_sim::sweep::Sweep::parse(t, "s.toml", std::path::Path::new(".")).unwrap();
    let all = wmr_sim::sweep::Shard::ALL;
    // The base: 20 s at 1 kHz = 20 000 steps a run, 3 controllers.
    let s = parse("base = 'line'\nsamples = 10\n[[axis]]\nkey = 'initial.pose[1]'\ndist = 'uniform'\nmin = -1.0\nmax = 1.0\n");
    assert_eq!(s.work_estimate(all), (30, 20_000));
    let shard = wmr_sim::sweep::Shard::parse("1/4").unwrap();
    assert_eq!(s.work_estimate(shard), (9, 20_000)); // points 1, 5, 9
                                                     // A grid over the duration: the mean of its values; a random plant step: E[1/h].
    let s = parse("base = 'line'\n[[axis]]\nkey = 'simulation.duration'\nvalues = [10.0, 1000.0]\n");
    assert_eq!(s.work_estimate(all), (6, 505_000));
    let s = parse("base = 'line'\nsamples = 4\n[[axis]]\nkey = 'simulation.plant_step'\ndist = 'log_uniform'\nmin = 0.0005\nmax = 0.001\n");
    let (_, steps) = s.work_estimate(all);
    let expected = 20.0 * (1.0 / 0.0005 - 1.0 / 0.001) / 2f64.ln();
    assert!((steps as f64 - expected).abs() <= 1.0, "{steps} vs {expected}");
    // Above the limit: refused with the estimate unless allowed.
    let big = parse("base = 'line'\nsamples = 1000000\n[[axis]]\nkey = 'initial.pose[1]'\ndist = 'uniform'\nmin = -1.0\nmax = 1.0\n");
    let e = big.check_work(all, "wmr sweep big.toml", false).unwrap_err().to_string();
    assert!(
        e.contains("6.00e10 plant steps") && e.contains("1000000 points") && e.contains("--allow-long") && e.contains("--shard"),
        "{e}"
    );
    assert!(big.check_work(all, "x", true).is_ok());
    assert!(big.check_work(wmr_sim::sweep::Shard::parse("0/8").unwrap(), "x", false).is_ok());
}

// ---------------------------------------------------------------------------------------------
// Messages (issue 9, items 7, 11–13): every problem names its full key path and exact line.
// ---------------------------------------------------------------------------------------------

/// An issue as `(key, line, its line of the message)`.
type Located = (String, Option<(usize, usize)>, String);

/// The issues of an invalid scenario as `(key, line, message line)`.
fn full_issues(text: &str) -> Vec<Located> {
    match parse(text) {
        Err(e @ InputError::Invalid { .. }) => {
            let lines: Vec<String> = e.to_string().lines().map(str::to_string).collect();
            let InputError::Invalid { issues, .. } = e else { unreachable!() };
            assert_eq!(lines.len(), issues.len(), "one line per issue: {lines:?}");
            issues.into_iter().zip(lines).map(|(i, l)| (i.key, i.line, l)).collect()
        }
        Err(e) => panic!("expected a list of issues, got {e}"),
        Ok(_) => panic!("expected the scenario to be refused:\n{text}"),
    }
}

/// The one issue of a scenario `name = "x"` plus `section`: it names `key` at `line` and its
/// message contains `expected`; returns the message.
fn one_issue(section: &str, key: &str, line: (usize, usize), expected: &str) -> String {
    let text = format!("name = \"x\"\n{section}");
    let found = full_issues(&text);
    assert_eq!(found.len(), 1, "{text}\n{found:?}");
    let (k, l, msg) = found.into_iter().next().unwrap();
    assert_eq!((k.as_str(), l), (key, Some(line)), "{text}\n{msg}");
    assert!(msg.contains(expected), "{text}\n{msg}");
    msg
}

/// Item 7: serde reads the first N elements of a fixed-size array and TOML's deserializer never
/// looked at the rest, so `pose = [0, -0.5, 0.5, 99, "junk", true]` ran with the first three.
/// Every fixed-size array of a scenario file is covered by one mechanism (the diagnostics
/// deserializer counts what the type consumed), including inside `[[controller]]` and
/// `[[disturbance]]` entries and the elements of waypoint lists.
#[test]
fn extra_array_elements_are_an_error() {
    let cases: &[(&str, &str, (usize, usize), &str)] = &[
        (
            "[initial]\npose = [0, -0.5, 0.5, 99, \"junk\", true]\n",
            "initial.pose",
            (3, 1),
            "a list of three numbers [m, m, rad] (found 6 elements",
        ),
        ("[initial]\nvelocity = [0.1, 0.0, 0.0]\n", "initial.velocity", (3, 1), "a list of two numbers [m/s, rad/s] (found 3"),
        ("[reference]\nkind = 'line'\nstart = [0, 0, 1]\n", "reference.start", (4, 1), "a list of two numbers [m, m] (found 3"),
        ("[reference]\nkind = 'circle'\ncentre = [1, 2, 3]\n", "reference.centre", (4, 1), "two numbers [m, m]"),
        ("[reference]\nkind = 'figure_eight'\ncentre = [1, 2, 3]\n", "reference.centre", (4, 1), "two numbers [m, m]"),
        (
            "[reference]\nkind = 'waypoints'\npoints = [[0, 0, 0], [1, 1, 0, 'x'], [2, 2, 0]]\n",
            "reference.points[1]",
            (4, 22),
            "a list of three numbers [s, m, m] (found 4",
        ),
        (
            "[[controller]]\nkind = 'computed_torque'\n[controller.gains]\nk4 = [10, 10, 10]\n",
            "controller[0].gains.k4",
            (5, 1),
            "a list of two numbers [1/s, 1/s] (found 3",
        ),
        ("[[controller]]\nkind = 'nn'\ngains = { kv = [185, 6.7, 1] }\n", "controller[0].gains.kv", (4, 11), "[N·s/m, N·m·s/rad]"),
        ("[[disturbance]]\nkind = 'torque_step'\namplitude = [1, 1, 1]\n", "disturbance[0].amplitude", (4, 1), "[N·m, N·m] (found 3"),
        ("[[disturbance]]\nkind = 'torque_noise'\nstd = [1, 1, 1]\nbandwidth = 5.0\n", "disturbance[0].std", (4, 1), "[N·m, N·m]"),
        ("[[disturbance]]\nkind = 'velocity_jump'\ntime = 1.0\ndelta = [1, 1, 1]\n", "disturbance[0].delta", (5, 1), "[m/s, rad/s]"),
        ("[[disturbance]]\nkind = 'pose_jump'\ntime = 1.0\ndelta = [1, 1, 1, 1]\n", "disturbance[0].delta", (5, 1), "[m, m, rad] (found 4"),
        ("[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0, 0, 0, 0]\n", "disturbance[0].pose_std", (4, 1), "[m, m, rad]"),
        ("[[disturbance]]\nkind = 'sensor_noise'\nvelocity_std = [0, 0, 0]\n", "disturbance[0].velocity_std", (4, 1), "[m/s, rad/s]"),
    ];
    for (section, key, line, expected) in cases {
        let msg = one_issue(section, key, *line, expected);
        assert!(msg.contains(&format!("key `{key}` = [")), "{section}\n{msg}");
    }
    // Every extra array is reported, not only the first; too few elements name the key too.
    let text = "name = \"x\"\n[initial]\npose = [0, 0, 0, 0]\nvelocity = [0]\n";
    let found: Vec<_> = full_issues(text).into_iter().map(|(k, l, _)| (k, l)).collect();
    assert_eq!(found, vec![("initial.pose".to_string(), Some((3, 1))), ("initial.velocity".to_string(), Some((4, 1)))]);
    // The `[model]` overrides have no arrays; the same check runs there through `check_table`.
    let mut t: toml::Table = toml::from_str("name = \"x\"\n[initial]\npose = [1, 2, 3, 4]\n").unwrap();
    let e = scenario::check_table(&t).unwrap_err();
    assert_eq!(e.key, "initial.pose");
    t.remove("initial");
    assert!(scenario::check_table(&t).is_ok());
}

/// Item 11: an internally tagged `[[controller]]` entry was buffered by serde and its error
/// named the entry only — and the wrong one: `k4 = 10` in the second controller read
/// "loc.toml:4:1: key `controller[0]` = invalid type: integer `10`".
#[test]
fn type_error_in_second_controller_names_its_full_key_and_line() {
    let text = "name = \"x\"\n[[controller]]\nkind = \"nn\"\n[[controller]]\nkind = \"computed_torque\"\n[controller.gains]\nk4 = 10\n";
    let found = full_issues(text);
    assert_eq!(found.len(), 1);
    let (key, line, msg) = &found[0];
    assert_eq!((key.as_str(), *line), ("controller[1].gains.k4", Some((7, 1))));
    assert_eq!(msg, "regression.toml:7:1: key `controller[1].gains.k4` = 10 (an integer): expected a list of two numbers [1/s, 1/s]");
    // The same inside a disturbance entry written before its `kind`, and in an inline table.
    let text = "name = \"x\"\n[[disturbance]]\ntime = 1.0\ndelta = 'up'\nkind = 'pose_jump'\n";
    let (key, line, msg) = full_issues(text).remove(0);
    assert_eq!((key.as_str(), line), ("disturbance[0].delta", Some((4, 1))), "{msg}");
    assert!(msg.contains("= \"up\" (a string): expected a list of three numbers [m, m, rad]"), "{msg}");
    let text = "name = \"x\"\ncontroller = [{ kind = 'kinematic_pd' }, { kind = 'nn', network = { hidden = 'ten' } }]\n";
    let (key, line, _) = full_issues(text).remove(0);
    assert_eq!((key.as_str(), line), ("controller[1].network.hidden", Some((2, 69))));
    // Unknown kinds name the entry's `kind`.
    let (key, line, msg) = full_issues("name = \"x\"\n[[controller]]\nkind = 'nn'\n[[controller]]\nkind = 'nnn'\n").remove(0);
    assert_eq!((key.as_str(), line), ("controller[1].kind", Some((5, 1))));
    assert!(msg.contains("(did you mean \"nn\"?)"), "{msg}");
}

/// Item 11: `[model]` was re-deserialised after merging with `[robot]`, so its errors named only
/// `model`, with no line.
#[test]
fn errors_in_model_sections_name_their_full_key_and_line() {
    let cases: &[(&str, &str, (usize, usize), &str)] = &[
        ("[model]\nhalf_track = 0.2\nwheel_radius = 'big'\n", "model.wheel_radius", (4, 1), "= \"big\" (a string): expected a number [m]"),
        ("[model.friction]\nviscous = [1]\n", "model.friction.viscous", (3, 1), "= [1] (a list): expected a number [N·m·s/rad]"),
        ("[model.motors]\nresistance = true\n", "model.motors.resistance", (3, 1), "= true (a boolean): expected a number [Ω]"),
        ("[model]\nmotors = 3\n", "model.motors", (3, 1), "= 3 (an integer): expected a table of [motors] keys"),
        ("[model.motors]\nresistanse = 1.0\n", "model.motors.resistanse", (3, 1), "did you mean `resistance`?"),
        ("[model]\nplatform_mas = 1.0\n", "model.platform_mas", (3, 1), "did you mean `platform_mass`?"),
        ("[model]\nwheel_radius = -0.1\n", "model.wheel_radius", (3, 1), "= -0.1: expected a finite number > 0"),
    ];
    for (section, key, line, expected) in cases {
        one_issue(section, key, *line, expected);
    }
}

/// Item 11: unknown keys and kinds suggest the nearest valid name (edit distance, or the key as
/// a part of a longer one).
#[test]
fn unknown_keys_suggest_the_nearest_valid_one() {
    for (section, key, hint) in [
        ("[robot]\nplatform_mas = 17.0\n", "robot.platform_mas", "did you mean `platform_mass`?"),
        ("[robot]\nmass = 17.0\n", "robot.mass", "did you mean `platform_mass`?"),
        ("[simulaton]\n", "simulaton", "did you mean `simulation`?"),
        (
            "[[controller]]\nkind = 'kinematic_pd'\n[controller.kinematic]\nktheat = 1.0\n",
            "controller[0].kinematic.ktheat",
            "did you mean `ktheta`?",
        ),
        ("[simulation]\nintegrator = 'dormand_prince4'\n", "simulation.integrator", "did you mean \"dormand_prince\"?"),
    ] {
        let text = format!("name = \"x\"\n{section}");
        let (k, l, msg) = full_issues(&text).remove(0);
        assert_eq!(k, key, "{msg}");
        assert!(l.is_some() && msg.contains(hint), "{msg}");
    }
}

/// Item 11: validation issues were located by searching the text for `leaf =` lines, which
/// missed array elements other than `[0]`, inline tables, dotted keys and keys left at their
/// default; now the key path is looked up in the parsed document.
#[test]
fn validation_issues_are_located_by_key_path_exactly() {
    let cases: &[(&str, &str, (usize, usize))] = &[
        ("[[controller]]\nkind = 'computed_torque'\n[controller.gains]\nk4 = [10.0, 0.0]\n", "controller[0].gains.k4[1]", (5, 13)),
        ("robot = { wheel_mass = 0.5, platform_mass = -1.0 }\n", "robot.platform_mass", (2, 29)),
        ("robot.friction.viscous = -1.0\n", "robot.friction.viscous", (2, 16)),
        ("[[controller]]\nkind = 'nn'\n[[controller]]\nkind = 'nn'\n", "controller[1].name", (4, 1)),
        (
            "[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0.1, 0.1, 0.0]\n[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0.1, -0.1, 0.0]\n",
            "disturbance[1].pose_std[1]",
            (7, 18),
        ),
        ("[simulation]\nduration = 2.0\n[metrics]\ntransient = 3.0\n", "metrics.transient", (5, 1)),
    ];
    for (section, key, line) in cases {
        let text = format!("name = \"x\"\n{section}");
        let found: Vec<_> = full_issues(&text).into_iter().map(|(k, l, _)| (k, l)).collect();
        assert_eq!(found, vec![(key.to_string(), Some(*line))], "{text}");
    }
}

/// Item 12: numbers in messages are printed compactly (a `duration` of 1e300 printed 301
/// digits, a 5e-324 step 327).
#[test]
fn extreme_values_print_compactly() {
    for (section, needle) in [
        ("[simulation]\nduration = 1e300\n", "key `simulation.duration` = 1e300: expected at most 9007199254740992 control periods"),
        ("[simulation]\nplant_step = 5e-324\n", "a whole multiple of simulation.plant_step = 5e-324"),
        ("[robot]\nplatform_mass = -1.7976931348623157e308\n", "= -1.7976931348623157e308: expected a finite number > 0"),
        ("[[disturbance]]\nkind = 'torque_pulse'\namplitude = [1, 1]\nperiod = 1e-300\nwidth = 1.0\n", "a number in (0, period = 1e-300)"),
    ] {
        let msg = parse(&format!("name = \"x\"\n{section}")).unwrap_err().to_string();
        assert!(msg.contains(needle), "{msg}");
        assert!(!msg.contains("0000000000"), "{msg}");
    }
}

/// Item 13: plausible unit slips are accepted with a warning that names the key, its line and
/// the likely unit; an ordinary scenario has none.
#[test]
fn unit_slips_are_warned_not_refused() {
    let text = "name = \"x\"\n[reference]\nkind = 'line'\nheading = 30\n[robot]\nwheel_radius = 95\n[model]\nhalf_track = 240\n\
                [initial]\npose = [0, 0, -7.0]\n";
    let loaded = parse(text).expect("unit slips are not errors");
    let found: Vec<Located> = loaded.warnings.iter().map(|w| (w.key.clone(), w.line, w.to_string())).collect();
    let keys: Vec<(&str, Option<(usize, usize)>)> = found.iter().map(|(k, l, _)| (k.as_str(), *l)).collect();
    assert_eq!(
        keys,
        vec![
            ("initial.pose[2]", Some((10, 15))),
            ("reference.heading", Some((4, 1))),
            ("robot.wheel_radius", Some((6, 1))),
            ("model.half_track", Some((8, 1)))
        ]
    );
    assert_eq!(found[1].2, "regression.toml:4:1: key `reference.heading` = 30 rad: more than 2π in magnitude; degrees? write 0.5236");
    assert!(found[2].2.contains("= 95 m: outside 0.01–1 m") && found[2].2.contains("millimetres? write 0.095"), "{}", found[2].2);
    assert!(found[3].2.contains("= 240 m: outside 0.02–2 m") && found[3].2.contains("millimetres? write 0.24"), "{}", found[3].2);
    let half_track = parse("name = \"x\"\n[robot]\nhalf_track = 24\n").unwrap().warnings.remove(0).to_string();
    assert!(half_track.ends_with("centimetres? write 0.24"), "{half_track}");
    for (name, text) in scenario::BUILTIN {
        assert!(parse(text).unwrap().warnings.is_empty(), "{name}");
    }
}

/// The tagged entries (`[reference]`, `[[controller]]`, `[[disturbance]]`) now deserialise
/// through a shadow enum; `toml::from_str` (which yields `kind` in key order, after the
/// fields) must still give exactly what the diagnostics reader gives, and the scenario must
/// still round-trip through `toml::to_string`.
#[test]
fn tagged_entries_parse_the_same_through_toml() {
    for (name, text) in scenario::BUILTIN {
        let ours = parse(text).unwrap().scenario;
        let theirs: scenario::Scenario = toml::from_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Loading completes registered kinds' parameters with their defaults; so does
        // `from_scenario`.
        let registry = wmr_sim::registry::Registry::builtin();
        let theirs = scenario::from_scenario(theirs, name, PathBuf::from("."), &registry).unwrap().scenario;
        assert_eq!(ours, theirs, "{name}");
        let back: scenario::Scenario = toml::from_str(&toml::to_string(&ours).unwrap()).unwrap();
        assert_eq!(back, ours, "{name}");
    }
    // A `kind` that is not built in reads as an entry of a registered kind (issue 10); the
    // reader with the built-in registry refuses it, naming the key, the line and the kinds.
    let raw = toml::from_str::<scenario::Scenario>("name = 'x'\n[[controller]]\nkind = 'pid'\n").unwrap();
    assert!(matches!(&raw.controllers[0], scenario::ControllerSpec::Custom(c) if c.kind == "pid"), "{raw:?}");
    let e = parse("name = 'x'\n[[controller]]\nkind = 'pid'\n").unwrap_err().to_string();
    assert!(e.contains(":3:1: key `controller[0].kind` = \"pid\": expected one of \"kinematic_pd\", \"computed_torque\""), "{e}");
}

/// The issues of a sweep or tune file as `(key, line)`.
fn file_issues(r: Result<impl std::fmt::Debug, InputError>, origin: &str) -> Vec<(String, Option<(usize, usize)>)> {
    match r {
        Err(InputError::Invalid { file, issues }) => {
            assert_eq!(file, origin);
            issues.into_iter().map(|i| (i.key, i.line)).collect()
        }
        other => panic!("expected a list of issues, got {other:?}"),
    }
}

/// Item 12: negative integers in sweep and tune files gave a line and column but no key (the
/// sweep reader only named keys for "unknown field" messages).
#[test]
fn negative_integers_in_sweep_and_tune_files_name_their_key() {
    use std::path::Path;
    use wmr_sim::sweep::Sweep;
    use wmr_sim::tune::Tuning;
    for (text, key, line) in [
        ("base = 'line'\nseed = -1\n", "seed", (2, 1)),
        ("base = 'line'\nsamples = -3\n", "samples", (2, 1)),
        (
            "base = 'line'\n[[axis]]\nkey = 'robot.platform_mass'\nvalues = [1.0]\n[[axis]]\nkey = 'robot.wheel_mass'\ninteger = 3\n",
            "axis[1].integer",
            (7, 1),
        ),
    ] {
        assert_eq!(file_issues(Sweep::parse(text, "s.toml", Path::new(".")), "s.toml"), vec![(key.to_string(), Some(line))], "{text}");
    }
    let base = "scenarios = ['line']\ncontroller = 'computed_torque'\nobjective = 'pos_rms_m'\n";
    for (extra, key, line) in [
        ("max_evals = -5\n[[gain]]\nkey = 'gains.k4[0]'\nstart = 1.0\n", "max_evals", (4, 1)),
        ("[[gain]]\nkey = 'gains.k4[0]'\nstart = 1.0\n[[gain]]\nkey = -2\nstart = 1.0\n", "gain[1].key", (8, 1)),
        ("[[gain]]\nkey = 'gains.k4[0]'\nstrat = 1.0\n", "gain[0].strat", (6, 1)),
    ] {
        let text = format!("{base}{extra}");
        assert_eq!(file_issues(Tuning::parse(&text, "t.toml", Path::new(".")), "t.toml"), vec![(key.to_string(), Some(line))], "{text}");
    }
}

/// An inline `[base]` scenario of a sweep file was re-serialised before checking, so its
/// problems came without lines (and under the name `s.toml [base]`); they are now located in
/// the sweep file under `base.`, and a sweep axis whose value has too many elements is refused
/// (the structural check of axes used `toml`'s reader, which ignores extra elements).
#[test]
fn inline_base_problems_are_located_in_the_sweep_file() {
    use std::path::Path;
    use wmr_sim::sweep::Sweep;
    let text = "[base]\nname = 'b'\n[base.robot]\nplatform_mass = -2.0\n";
    assert_eq!(
        file_issues(Sweep::parse(text, "s.toml", Path::new(".")), "s.toml"),
        vec![("base.robot.platform_mass".into(), Some((4, 1)))]
    );
    let text = "[base]\nname = 'b'\n[base.initial]\npose = [0, 0, 0, 1]\n";
    assert_eq!(file_issues(Sweep::parse(text, "s.toml", Path::new(".")), "s.toml"), vec![("base.initial.pose".into(), Some((4, 1)))]);
    let text = "base = 'line'\n[[axis]]\nkey = 'initial.pose'\nvalues = [[0, 0, 0], [0, 0, 0, 9]]\n";
    let e = Sweep::parse(text, "s.toml", Path::new(".")).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:4:22: key `axis[0].values[1]`") && e.contains("three numbers [m, m, rad] (found 4"), "{e}");
    // Warnings of an inline base are located in the sweep file too.
    let text = "[base]\nname = 'b'\n[base.reference]\nkind = 'line'\nheading = 90\n";
    let sw = Sweep::parse(text, "s.toml", Path::new(".")).unwrap();
    let w: Vec<String> = sw.base.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(w, vec!["s.toml:5:1: key `base.reference.heading` = 90 rad: more than 2π in magnitude; degrees? write 1.5708"]);
}

/// Item 12: `wmr train --settings FILE` printed a range error without the file
/// ("setting `learning_rate` is -1; …"); every problem now names the file, key and line.
#[test]
fn train_settings_errors_name_the_file_key_and_line() {
    use wmr_sim::train::TrainSettings;
    for (text, key, line, needle) in [
        ("epochs = 5\nlearning_rate = -1\n", "learning_rate", (2, 1), "s.toml:2:1: key `learning_rate` = -1: expected a finite number > 0"),
        ("hidden = 500\n", "hidden", (1, 1), "key `hidden` = 500: expected an integer in 1..=64"),
        ("epochs = -1\n", "epochs", (1, 1), "key `epochs` = -1: expected a whole number >= 1"),
        ("learning_rat = 0.1\n", "learning_rat", (1, 1), "did you mean `learning_rate`?"),
    ] {
        let e = TrainSettings::parse(text, "s.toml").unwrap_err();
        assert!(e.to_string().contains(needle), "{e}");
        assert_eq!(file_issues(Err::<(), _>(e), "s.toml"), vec![(key.to_string(), Some(line))]);
    }
    assert_eq!(TrainSettings::parse("epochs = 7\n", "s.toml").unwrap().epochs, 7);
}

/// Bug (found while merging issue 9): `duration = 1e308` got, beside the right "at most 2^53
/// control periods", a second issue saying it is not a whole number of periods, with "the
/// nearest valid durations are inf s and inf s".
#[test]
fn issue_huge_duration_gets_one_issue_not_infinite_suggestions() {
    let e = parse("name = \"x\"\n[simulation]\nduration = 1e308\n").unwrap_err().to_string();
    assert!(e.contains("at most 9007199254740992 control periods"), "{e}");
    assert!(!e.contains("inf s"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

/// Issue 10: a table becomes a scenario without a round trip through TOML text
/// (`scenario::from_table`, what every sweep point and tuned gain goes through). It must give
/// exactly what the text gives — for every built-in scenario as written and as its full table
/// — and an invalid table the same problems, by key, as its text.
#[test]
fn tables_become_the_scenarios_their_text_gives() {
    let registry = wmr_sim::registry::Registry::builtin();
    let strip = |mut s: LoadedScenario| {
        s.warnings.iter_mut().for_each(|w| w.line = None);
        s.origin = String::new();
        s
    };
    for (name, text) in scenario::BUILTIN {
        let by_text = strip(parse(text).unwrap());
        let table: toml::Table = toml::from_str(text).unwrap();
        let by_table = strip(scenario::from_table(&table, "t", PathBuf::from("."), &registry).unwrap());
        assert_eq!(by_table, by_text, "{name}");
        let full = wmr_sim::edit::scenario_table(&by_text).unwrap();
        let mut expected = by_text.clone();
        expected.scenario.controllers = by_text.controllers();
        assert_eq!(strip(scenario::from_table(&full, "t", PathBuf::from("."), &registry).unwrap()), expected, "{name} (full table)");
    }
    let keys = |e: InputError| match e {
        InputError::Invalid { issues, .. } => issues.into_iter().map(|i| (i.key, i.value, i.expected)).collect::<Vec<_>>(),
        other => panic!("{other}"),
    };
    for bad in [
        "name = 'b'\n[robot]\nwheel_radius = -1.0\n[[controller]]\nkind = 'computed_torque'\ngains = { k4 = [0.0, 1.0] }\n",
        "name = 'b'\n[robot]\nwheel_radiuss = 0.1\n",
        "name = 'b'\n[model]\nwheel_radiuss = 0.1\n",
        "name = 'b'\n[[controller]]\nkind = 'nnn'\n",
    ] {
        let table: toml::Table = toml::from_str(bad).unwrap();
        let by_table = keys(scenario::from_table(&table, "t", PathBuf::from("."), &registry).unwrap_err());
        let by_text = keys(parse(bad).unwrap_err());
        assert_eq!(by_table, by_text, "{bad}");
    }
}
