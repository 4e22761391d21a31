//! Bring your own controller: a kind registered from outside the built-ins (the example's
//! integral sliding-mode controller, compiled in from `examples/custom_controller.rs`) goes
//! through `compare` (its metrics row, figures, report and verdict row), `sweep` and `tune`,
//! and problems in its parameters are reported like any other key: file, line, key path.

#[path = "../../examples/custom_controller.rs"]
#[allow(dead_code)]
mod example;

use std::path::{Path, PathBuf};
use wmr_cli::{run_from, Outcome};

fn tmpdir(name: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("extend-{name}"))
}

/// `wmr ARGS…` in-process with the example's registry.
fn wmr(args: &[&str]) -> Result<Outcome, String> {
    run_from(std::iter::once("wmr").chain(args.iter().copied()), &example::registry()).map_err(|e| e.to_string())
}

/// The example's scenario without the NN (no offline training in a test) and `duration` s long.
fn scenario(dir: &Path, duration: f64) -> PathBuf {
    let text =
        example::SCENARIO.replace("[[controller]]\nkind = \"nn\"\n", "").replace("duration = 20.0", &format!("duration = {duration}"));
    assert!(!text.contains("kind = \"nn\""));
    let p = dir.join("smc.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The value of `column` in the row of `controller` of a metrics or runs CSV.
fn cell(csv: &str, controller: &str, column: &str) -> String {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (ci, ki) = (header.iter().position(|h| *h == "controller").unwrap(), header.iter().position(|h| *h == column).unwrap());
    let row =
        lines.map(|l| l.split(',').collect::<Vec<_>>()).find(|f| f[ci] == controller).unwrap_or_else(|| panic!("no row of {controller}"));
    row[ki].to_string()
}

#[test]
fn registered_kind_goes_through_compare_to_the_report() {
    let d = tmpdir("compare");
    let s = scenario(&d, 20.0);
    let out = d.join("out");
    assert_eq!(wmr(&["compare", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]), Ok(Outcome::Ok));
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(cell(&metrics, "integral_smc", "kind"), "integral_smc");
    assert_eq!(cell(&metrics, "integral_smc", "status"), "completed");
    // It converges: the steady-state position error is far below the 2 cm settling band, and
    // (its integral action against the unmodelled payload and friction) below computed
    // torque's, which keeps a steady offset under model error.
    let ss = |c: &str| cell(&metrics, c, "ss_pos_mean_m").parse::<f64>().unwrap();
    assert!(ss("integral_smc") < 1e-3, "steady-state error {}", ss("integral_smc"));
    assert!(ss("integral_smc") < ss("computed_torque"), "{} vs {}", ss("integral_smc"), ss("computed_torque"));
    // Its own log, with its signals as the last columns, and its figures.
    let log = std::fs::read_to_string(out.join("runs/smc_vs_study_integral_smc.csv")).unwrap();
    assert!(log.lines().next().unwrap().ends_with(",smc_s_v_mps,smc_s_omega_radps"), "{}", log.lines().next().unwrap());
    assert!(out.join("figures/smc_vs_study_signals_integral_smc.svg").is_file());
    let svg = std::fs::read_to_string(out.join("figures/smc_vs_study_trajectory.svg")).unwrap();
    assert!(svg.contains("integral_smc"), "the trajectory figure has no line labelled integral_smc");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("integral_smc (registered kind `integral_smc`) tracks at least as well as computed torque"), "no verdict row");
    assert!(html.contains("integral_smc signals"), "the report lacks its signals figure");
}

#[test]
fn registered_kind_goes_through_sweep_and_tune() {
    let d = tmpdir("sweep");
    let s = scenario(&d, 2.0);
    // A grid over one of its parameters (a key its file leaves at the default).
    let sweep = format!(
        "base = '{}'\ncontrollers = ['integral_smc']\n[[axis]]\nkey = 'controller[2].params.phi[0]'\nvalues = [0.02, 0.2]\n",
        s.display()
    );
    std::fs::write(d.join("s.toml"), sweep).unwrap();
    let out = d.join("sw");
    assert_eq!(wmr(&["sweep", d.join("s.toml").to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]), Ok(Outcome::Ok));
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let rows: Vec<&str> = runs.lines().filter(|l| l.contains(",integral_smc,")).collect();
    assert_eq!(rows.len(), 2, "{runs}");
    assert!(rows.iter().all(|r| r.contains(",completed,")), "{runs}");

    let tune = format!(
        "scenarios = ['{}']\ncontroller = 'integral_smc'\nobjective = 'pos_iae_m_s'\nmax_evals = 6\n\
         [[gain]]\nkey = 'params.lambda[0]'\nstart = 2.0\n",
        s.display()
    );
    std::fs::write(d.join("t.toml"), tune).unwrap();
    let best = d.join("best.toml");
    assert_eq!(wmr(&["tune", d.join("t.toml").to_str().unwrap(), "--out", best.to_str().unwrap(), "-q"]), Ok(Outcome::Ok));
    let text = std::fs::read_to_string(&best).unwrap();
    assert!(text.contains("kind = \"integral_smc\"") && text.contains("lambda"), "{text}");
    // The snippet is a valid entry of the kind: appended to a scenario, it parses.
    let scenario_text = format!("name = 'back'\n{text}");
    wmr_sim::scenario::parse_with(&scenario_text, "back.toml", d.to_path_buf(), &example::registry())
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
}

#[test]
fn parameter_problems_are_located_like_any_key() {
    let d = tmpdir("errors");
    let good = example::SCENARIO.replace("[[controller]]\nkind = \"nn\"\n", "");
    let line_of = |text: &str, needle: &str| text.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    // A typo and a value out of range, in the scenario file.
    for (bad, key, expect) in [
        ("lamda = [5.0, 5.0]", "controller[2].params.lamda", "did you mean `lambda`?"),
        ("lambda = [-5.0, 5.0]", "controller[2].params.lambda[0]", "expected a finite number > 0"),
    ] {
        let text = good.replace("lambda = [5.0, 5.0]", bad);
        std::fs::write(d.join("bad.toml"), &text).unwrap();
        let path = d.join("bad.toml");
        let line = line_of(&text, bad.split(' ').next().unwrap());
        for args in [
            vec!["run", path.to_str().unwrap(), "--out", d.join("o").to_str().unwrap()],
            vec!["bench", path.to_str().unwrap(), "--min-time", "0"],
        ] {
            let e = wmr(&args).unwrap_err();
            assert!(e.contains(&format!("bad.toml:{line}:")) && e.contains(&format!("key `{key}`")) && e.contains(expect), "{args:?}: {e}");
        }
        // Through a sweep and a tune that use the file: the scenario's file and line.
        std::fs::write(d.join("s.toml"), format!("base = '{}'\n", path.display())).unwrap();
        let e = wmr(&["sweep", d.join("s.toml").to_str().unwrap(), "--check"]).unwrap_err();
        assert!(e.contains(&format!("bad.toml:{line}:")) && e.contains(&format!("key `{key}`")), "sweep: {e}");
        let tune = format!(
            "scenarios = ['{}']\ncontroller = 'integral_smc'\nobjective = 'pos_rms_m'\n[[gain]]\nkey = 'params.k[0]'\nstart = 1.0\n",
            path.display()
        );
        std::fs::write(d.join("t.toml"), tune).unwrap();
        let e = wmr(&["tune", d.join("t.toml").to_str().unwrap(), "--out", d.join("b.toml").to_str().unwrap()]).unwrap_err();
        assert!(e.contains(&format!("bad.toml:{line}:")) && e.contains(&format!("key `{key}`")), "tune: {e}");
    }
    // A sweep axis or a tuned gain on a parameter the kind does not have: the sweep or tune
    // file's own line and key.
    let s = scenario(&d, 1.0);
    std::fs::write(d.join("s.toml"), format!("base = '{}'\n[[axis]]\nkey = 'controller[2].params.kappa'\nvalues = [1.0]\n", s.display()))
        .unwrap();
    let e = wmr(&["sweep", d.join("s.toml").to_str().unwrap(), "--check"]).unwrap_err();
    assert!(e.contains("s.toml:3:") && e.contains("axis[0].key") && e.contains("kappa"), "{e}");
    let tune = format!(
        "scenarios = ['{}']\ncontroller = 'integral_smc'\nobjective = 'pos_rms_m'\n[[gain]]\nkey = 'params.kappa'\nstart = 1.0\n",
        s.display()
    );
    std::fs::write(d.join("t.toml"), tune).unwrap();
    let e = wmr(&["tune", d.join("t.toml").to_str().unwrap(), "--out", d.join("b.toml").to_str().unwrap()]).unwrap_err();
    assert!(e.contains("t.toml:5:") && e.contains("gain[0].key") && e.contains("kappa"), "{e}");
    // Without the registry, the kind is unknown, with the list of kinds.
    let e = wmr_sim::scenario::load(&s).unwrap_err().to_string();
    assert!(e.contains("key `controller[2].kind` = \"integral_smc\": expected one of \"kinematic_pd\""), "{e}");
}

/// The library's trackers are registered kinds of the plain `wmr` binary: each runs through
/// `run` (its log with its signals), and a parameter of each can be swept and tuned.
#[test]
fn library_kinds_go_through_run_sweep_and_tune() {
    let d = tmpdir("library");
    let builtin = |args: &[&str]| {
        run_from(std::iter::once("wmr").chain(args.iter().copied()), &wmr_sim::registry::Registry::builtin()).map_err(|e| e.to_string())
    };
    // One parameter of each kind (its path below `params`) and a value to try.
    let params = [
        ("computed_torque_pi", "gains.ki[0]", "16.0"),
        ("adaptive_computed_torque", "gains.k4[0]", "8.0"),
        ("dynamic_feedback_linearization", "kp[0]", "3.0"),
        ("sliding_mode", "p[0]", "4.0"),
        ("ramsete", "zeta", "0.8"),
        ("mpc", "horizon", "8"),
        ("nn_gain_tuning", "tuning.rate", "0.5"),
    ];
    assert_eq!(params.map(|p| p.0), wmr_sim::kinds::LIBRARY_KINDS);
    let mut text =
        String::from("name = 'lib'\n[simulation]\nduration = 2.0\n[initial]\npose = [0.0, -0.2, 0.3]\n[reference]\nkind = 'line'\n");
    for (kind, _, _) in params {
        text.push_str(&format!("[[controller]]\nkind = '{kind}'\n"));
    }
    let s = d.join("lib.toml");
    std::fs::write(&s, &text).unwrap();
    let out = d.join("run");
    assert_eq!(builtin(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]), Ok(Outcome::Ok));
    for (kind, _, _) in params {
        let log = std::fs::read_to_string(out.join(format!("lib_{kind}.csv"))).unwrap();
        assert_eq!(log.lines().count(), 1 + 2001, "{kind}");
    }
    let mut sweep = format!("base = '{}'\n", s.display());
    for (i, (_, key, value)) in params.iter().enumerate() {
        sweep.push_str(&format!("[[axis]]\nkey = 'controller[{i}].params.{key}'\nvalues = [{value}]\n"));
    }
    std::fs::write(d.join("s.toml"), sweep).unwrap();
    let sw = d.join("sw");
    assert_eq!(builtin(&["sweep", d.join("s.toml").to_str().unwrap(), "--out", sw.to_str().unwrap(), "-q"]), Ok(Outcome::Ok));
    let runs = std::fs::read_to_string(sw.join("runs.csv")).unwrap();
    for (kind, _, _) in params {
        assert_eq!(runs.lines().filter(|l| l.contains(&format!(",{kind},")) && l.contains(",completed,")).count(), 1, "{kind}: {runs}");
    }
    let tune = format!(
        "scenarios = ['{}']\ncontroller = 'ramsete'\nobjective = 'pos_iae_m_s'\nmax_evals = 4\n[[gain]]\nkey = 'params.zeta'\nstart = 0.7\n",
        s.display()
    );
    std::fs::write(d.join("t.toml"), tune).unwrap();
    let best = d.join("best.toml");
    assert_eq!(builtin(&["tune", d.join("t.toml").to_str().unwrap(), "--out", best.to_str().unwrap(), "-q"]), Ok(Outcome::Ok));
    assert!(std::fs::read_to_string(&best).unwrap().contains("kind = \"ramsete\""));
}
