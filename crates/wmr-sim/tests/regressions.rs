//! Regression tests for the bugs the fuzz harness (`tests/fuzz.rs`, `docs/fuzzing.md`) found:
//! one test per bug, named `issue_<what went wrong>`, with the minimal input as a literal.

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
    let e = wmr_sim::run::Setup::new(&loaded).unwrap_err().to_string();
    assert!(e.contains("simulation.control_period"), "{e}");
    // The largest accepted ratio still builds.
    let ok = parse("name = \"x\"\n[simulation]\nduration = 1.0\nplant_step = 0.25\ncontrol_period = 1.0\n").unwrap();
    assert_eq!(wmr_sim::run::Setup::new(&ok).unwrap().substeps, 4);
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

/// Finite waypoint times a subnormal apart (`[0, 5e-324, 1]`) made every spline coefficient
/// overflow: the reference was NaN and the run "diverged" blaming the state. Now the spline
/// refuses them, naming the waypoints.
#[test]
fn issue_subnormal_waypoint_spacing_gives_nan_reference() {
    let e = wmr_sim::spline::WaypointSpline::new(&[0.0, 5e-324, 1.0], &[0.0, 1.0, 2.0], &[0.0, 0.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("waypoints 0 and 1"), "{e}");
}
