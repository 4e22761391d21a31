//! The `wmr` binary end to end: bad input is a clear error with exit code 2 and no output.

use crate::wmr;
use std::process::Output;

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("cli-{tag}"))
}

/// `(case name, scenario text, substrings the message must contain)`. Each is one fault.
const BAD: &[(&str, &str, &[&str])] = &[
    ("unknown key", "name='a'\n[robot]\nplatform_mas = 17.0\n", &["bad.toml:3:1", "robot.platform_mas", "platform_mass"]),
    ("unknown section", "name='a'\n[robott]\n", &["robott", "expected"]),
    ("wrong type", "name='a'\n[robot]\nplatform_mass = 'heavy'\n", &["bad.toml:3:1", "robot.platform_mass", "\"heavy\"", "a number [kg]"]),
    ("negative mass", "name='a'\n[robot]\nplatform_mass = -1.0\n", &["robot.platform_mass", "-1", "> 0"]),
    ("zero radius", "name='a'\n[robot]\nwheel_radius = 0.0\n", &["robot.wheel_radius", "= 0", "> 0"]),
    ("NaN mass", "name='a'\n[robot]\nwheel_mass = nan\n", &["robot.wheel_mass", "NaN", "finite"]),
    ("infinite inertia", "name='a'\n[robot]\nplatform_inertia = inf\n", &["robot.platform_inertia", "inf", "finite"]),
    ("zero wheel yaw inertia", "name='a'\n[robot]\nwheel_yaw_inertia = 0.0\n", &["robot.wheel_yaw_inertia", "= 0", "> 0"]),
    ("negative friction", "name='a'\n[robot.friction]\nviscous = -0.1\n", &["robot.friction.viscous", "-0.1", ">= 0"]),
    ("zero smoothing", "name='a'\n[robot.friction]\nsmoothing = 0.0\n", &["robot.friction.smoothing", "> 0"]),
    (
        "period not multiple",
        "name='a'\n[simulation]\nplant_step = 0.001\ncontrol_period = 0.0025\n",
        &["simulation.control_period", "0.0025", "multiple"],
    ),
    ("zero duration", "name='a'\n[simulation]\nduration = 0.0\n", &["simulation.duration", "> 0"]),
    (
        "duration not a multiple of the period",
        "name='a'\n[simulation]\nduration = 1.0\nplant_step = 0.3\ncontrol_period = 0.3\n",
        &["bad.toml:3:1", "simulation.duration", "simulation.control_period", "0.9 s and 1.2 s"],
    ),
    ("negative step", "name='a'\n[simulation]\nplant_step = -0.001\n", &["simulation.plant_step", "-0.001"]),
    ("log_every zero", "name='a'\n[simulation]\nlog_every = 0\n", &["simulation.log_every", ">= 1"]),
    ("empty name", "name=''\n", &["name", "non-empty"]),
    ("missing name", "[robot]\n", &["name"]),
    ("bad motor efficiency", "name='a'\n[motors]\nefficiency = 1.5\n", &["motors.efficiency", "1.5", "(0, 1]"]),
    ("model negative radius", "name='a'\n[model]\nwheel_radius = -0.1\n", &["model.wheel_radius", "-0.1"]),
    ("model unknown key", "name='a'\n[model]\nmass = 3.0\n", &["model.mass", "platform_mass"]),
    ("initial pose NaN", "name='a'\n[initial]\npose = [0.0, nan, 0.0]\n", &["initial.pose[1]", "finite"]),
    ("initial pose too short", "name='a'\n[initial]\npose = [0.0, 1.0]\n", &["initial.pose", "three numbers", "found 2"]),
    ("line zero speed", "name='a'\n[reference]\nkind='line'\nspeed=0.0\n", &["reference.speed", "> 0"]),
    ("circle negative radius", "name='a'\n[reference]\nkind='circle'\nradius=-2.0\n", &["reference.radius", "-2"]),
    ("unknown reference kind", "name='a'\n[reference]\nkind='spiral'\n", &["reference.kind", "\"spiral\"", "circle"]),
    (
        "waypoint times not increasing",
        "name='a'\n[reference]\nkind='waypoints'\npoints=[[0.0,0.0,0.0],[2.0,1.0,0.0],[1.0,2.0,0.0]]\n",
        &["reference.points", "increasing"],
    ),
    ("too few waypoints", "name='a'\n[reference]\nkind='waypoints'\npoints=[[0.0,0.0,0.0]]\n", &["reference.points", "2"]),
    ("missing reference csv", "name='a'\n[reference]\nkind='csv'\npath='nope.csv'\n", &["reference.path", "nope.csv", "existing"]),
    ("unknown controller kind", "name='a'\n[[controller]]\nkind='pid'\n", &["controller[0].kind", "\"pid\"", "computed_torque"]),
    ("unknown gain", "name='a'\n[[controller]]\nkind='computed_torque'\n[controller.gains]\nk5 = 1.0\n", &["controller[0].gains.k5", "k4"]),
    (
        "negative gain",
        "name='a'\n[[controller]]\nkind='kinematic_pd'\n[controller.kinematic]\nky = -4.0\n",
        &["controller[0].kinematic.ky", "-4"],
    ),
    (
        "zero k4",
        "name='a'\n[[controller]]\nkind='computed_torque'\n[controller.gains]\nk4 = [0.0, 10.0]\n",
        &["controller[0].gains.k4[0]", "> 0"],
    ),
    (
        "nn hidden too large",
        "name='a'\n[[controller]]\nkind='nn'\n[controller.network]\nhidden = 500\n",
        &["controller[0].network.hidden", "500", "1..=64"],
    ),
    ("nn negative learning rate", "name='a'\n[[controller]]\nkind='nn'\n[controller.gains]\nf = -1.0\n", &["controller[0].gains.f", "-1"]),
    (
        "missing weight file",
        "name='a'\n[[controller]]\nkind='nn'\n[controller.network]\nweights='w.json'\n",
        &["controller[0].network.weights", "w.json"],
    ),
    ("duplicate controller names", "name='a'\n[[controller]]\nkind='nn'\n[[controller]]\nkind='nn'\n", &["controller[1].name", "\"nn\""]),
    ("open loop missing csv", "name='a'\n[[controller]]\nkind='open_loop'\npath='u.csv'\n", &["controller[0].path", "u.csv"]),
    (
        "voltage without motors",
        "name='a'\n[[controller]]\nkind='open_loop'\npath='bad.toml'\ninput='voltage'\n",
        &["controller[0].input", "motors"],
    ),
    (
        "disturbance window outside run",
        "name='a'\n[[disturbance]]\nkind='torque_step'\namplitude=[1.0,1.0]\nstart=30.0\n",
        &["disturbance[0].start", "30", "inside the run"],
    ),
    (
        "disturbance end before start",
        "name='a'\n[[disturbance]]\nkind='torque_step'\namplitude=[1.0,1.0]\nstart=5.0\nend=2.0\n",
        &["disturbance[0].end", "2"],
    ),
    (
        "event time outside run",
        "name='a'\n[[disturbance]]\nkind='velocity_jump'\ntime=-1.0\ndelta=[0.1,0.0]\n",
        &["disturbance[0].time", "-1"],
    ),
    ("payload negative mass", "name='a'\n[[disturbance]]\nkind='payload'\nmass=-3.0\n", &["disturbance[0].mass", "-3"]),
    (
        "pulse width over period",
        "name='a'\n[[disturbance]]\nkind='torque_pulse'\namplitude=[1.0,1.0]\nperiod=1.0\nwidth=2.0\n",
        &["disturbance[0].width", "2"],
    ),
    (
        "negative noise",
        "name='a'\n[[disturbance]]\nkind='sensor_noise'\npose_std=[0.01,-0.01,0.0]\n",
        &["disturbance[0].pose_std[1]", "-0.01"],
    ),
    ("zero delay", "name='a'\n[[disturbance]]\nkind='delay'\nticks=0\n", &["disturbance[0].ticks", "0"]),
    ("metrics transient too long", "name='a'\n[metrics]\ntransient = 50.0\n", &["metrics.transient", "50", "[0, duration)"]),
    ("malformed toml", "name='a'\n[robot\n", &["bad.toml:2"]),
    // Issue 9, items 7 and 11–12: every fixed-size array checked, full key paths and lines.
    (
        "extra array elements",
        "name='a'\n[initial]\npose = [0, -0.5, 0.5, 99, \"junk\", true]\n",
        &["bad.toml:3:1: key `initial.pose` = [0, -0.5, 0.5, 99, \"junk\", true]: expected a list of three numbers [m, m, rad] (found 6"],
    ),
    (
        "extra gain elements",
        "name='a'\n[[controller]]\nkind='computed_torque'\n[controller.gains]\nk4 = [10, 10, 10]\n",
        &["bad.toml:5:1", "controller[0].gains.k4", "two numbers [1/s, 1/s] (found 3"],
    ),
    (
        "type error in second controller",
        "name='a'\n[[controller]]\nkind='nn'\n[[controller]]\nkind='computed_torque'\n[controller.gains]\nk4 = 10\n",
        &["bad.toml:7:1: key `controller[1].gains.k4` = 10 (an integer): expected a list of two numbers [1/s, 1/s]"],
    ),
    (
        "model type error",
        "name='a'\n[model]\nwheel_radius = 'x'\n",
        &["bad.toml:3:1: key `model.wheel_radius` = \"x\" (a string): expected a number [m]"],
    ),
    (
        "model motors unknown key",
        "name='a'\n[model.motors]\nresistanse = 1.0\n",
        &["bad.toml:3:1", "model.motors.resistanse", "did you mean `resistance`?"],
    ),
    ("huge duration", "name='a'\n[simulation]\nduration = 1e300\n", &["bad.toml:3:1: key `simulation.duration` = 1e300: expected at most"]),
];

#[test]
fn bad_scenarios_fail_with_exit_code_2_naming_the_key_and_write_nothing() {
    let dir = tmpdir("bad");
    assert!(BAD.len() >= 30);
    for (case, text, needles) in BAD {
        std::fs::write(dir.join("bad.toml"), text).unwrap();
        let out = dir.join("out");
        let o = wmr(&["run", "bad.toml", "--out", "out"], &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{case}: exit code {:?}, stderr {err}", o.status.code());
        assert!(err.contains("bad.toml"), "{case}: message does not name the file: {err}");
        for n in *needles {
            assert!(err.contains(n), "{case}: message lacks {n:?}: {err}");
        }
        assert!(!out.exists(), "{case}: output folder was created");
        assert!(!err.contains("panicked"), "{case}: panic: {err}");
    }
}

#[test]
fn all_problems_are_reported_together() {
    let dir = tmpdir("many");
    std::fs::write(dir.join("bad.toml"), "name='a'\n[robot]\nplatform_mass = -1.0\nwheel_radius = 0.0\n[simulation]\nduration = -5.0\n")
        .unwrap();
    let o = wmr(&["run", "bad.toml", "--out", "out"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    for k in ["robot.platform_mass", "robot.wheel_radius", "simulation.duration"] {
        assert!(err.contains(k), "missing {k}: {err}");
    }
}

#[test]
fn missing_file_and_bad_usage_exit_2() {
    let dir = tmpdir("missing");
    let o = wmr(&["run", "nope.toml", "--out", "out"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.toml"));
    assert!(!dir.join("out").exists());
    assert_eq!(wmr(&["run"], &dir).status.code(), Some(2));
    assert_eq!(wmr(&["frobnicate"], &dir).status.code(), Some(2));
    let o = wmr(&["scenario", "show", "nope"], &dir);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn existing_output_folder_is_not_overwritten_without_force() {
    let dir = tmpdir("force");
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/keep.txt"), "earlier results").unwrap();
    let o = wmr(&["run", "line", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_dir(dir.join("out")).unwrap().count(), 1);
    let o = wmr(&["run", "line", "--out", "out", "--quiet", "--force"], &dir);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(dir.join("out/keep.txt")).unwrap(), "earlier results");
}

#[test]
fn builtin_scenarios_list_show_and_run() {
    let dir = tmpdir("builtin");
    let o = wmr(&["scenario", "list"], &dir);
    let list = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success());
    for name in ["line", "circle", "figure_eight", "motors", "waypoints"] {
        assert!(list.lines().any(|l| l.starts_with(name)), "{name} not listed: {list}");
        // `show` prints a file that runs as it is once saved.
        let shown = wmr(&["scenario", "show", name], &dir);
        assert!(shown.status.success());
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, &shown.stdout).unwrap();
        let short = String::from_utf8_lossy(&shown.stdout).replace("duration = ", "duration = 0.5 # ");
        std::fs::write(&file, short).unwrap();
        let out = format!("out_{name}");
        let o = wmr(&["run", file.to_str().unwrap(), "--out", &out, "--quiet"], &dir);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let n = std::fs::read_dir(dir.join(&out))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "csv"))
            .count();
        assert_eq!(n, 3, "{name}: one CSV per controller");
    }
    // The motor scenario's CSV has the motor columns.
    let csv = std::fs::read_to_string(dir.join("out_motors/motors_computed_torque.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("u_r_V") && header.contains("i_l_A"), "{header}");
}

/// Bug: `--force` (write into a non-empty folder) also switched off the 2 GB log-size guard, so
/// `wmr run` with `duration = 20000` and `--force` wrote 28 GB. The guard has its own flag,
/// `--allow-large-logs`, on `run` and `compare`; lifting it still leaves the work estimate
/// (`--allow-long`). Nothing is written in any case (no case here gets past both guards).
///
/// Every scenario here starts beyond `max_speed`, so it diverges at its first tick: on a build
/// without the guards the test fails in a moment instead of writing gigabytes.
#[test]
fn force_does_not_disable_the_log_size_guard() {
    let dir = tmpdir("logguard");
    let diverge_at_once = "[initial]\nvelocity = [100.0, 0.0]\n";
    std::fs::write(dir.join("big.toml"), format!("name = 'big'\n[simulation]\nduration = 20000.0\n{diverge_at_once}")).unwrap();
    // 2e7 s at 1 kHz: 2e10 ticks; 6e10 plant steps for 3 controllers (over the work limit).
    std::fs::write(dir.join("huge.toml"), format!("name = 'huge'\n[simulation]\nduration = 2e7\n{diverge_at_once}")).unwrap();
    std::fs::write(
        dir.join("sparse.toml"),
        format!("name = 'sparse'\n[simulation]\nduration = 2e7\nlog_every = 1000000\n{diverge_at_once}"),
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/keep.txt"), "x").unwrap();
    let cmds: [&[&str]; 2] = [&["run", "--out", "out"], &["compare", "--out", "out", "--cache", "cache", "--no-figures"]];
    for cmd in cmds {
        let with = |file: &str, flags: &[&str]| {
            let o = wmr(&[&cmd[..1], &[file], &cmd[1..], flags].concat(), &dir);
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            assert_eq!(o.status.code(), Some(2), "{cmd:?} {file} {flags:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
            err
        };
        let err = with("big.toml", &["--force"]);
        assert!(err.contains("GB") && err.contains("--allow-large-logs") && !err.contains("--force"), "{cmd:?}: {err}");
        // The same guard without --force; then, lifted, the work estimate refuses the huge run.
        let err = with("huge.toml", &["--force"]);
        assert!(err.contains("GB") && err.contains("--allow-large-logs"), "{cmd:?}: {err}");
        let err = with("huge.toml", &["--force", "--allow-large-logs"]);
        // `run` is one run per controller; `compare` adds its replicates and gain sweeps.
        let steps = if cmd[0] == "run" { "6.00e10 plant steps" } else { "plant steps" };
        assert!(!err.contains("GB") && err.contains(steps) && err.contains("--allow-long"), "{cmd:?}: {err}");
        // Small logs, long run: only the work estimate.
        let err = with("sparse.toml", &["--force"]);
        assert!(err.contains("plant steps") && err.contains("--allow-long"), "{cmd:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.join("out")).unwrap().count(), 1, "files were written");
    assert!(!dir.join("cache").exists());
}

/// Issue 9, item 12: terminal escape sequences and bidi overrides in scenario and controller
/// names were printed raw (they can clear the screen or reorder text); now every name and
/// message is escaped (`\u{1b}`).
#[test]
fn control_characters_in_names_are_escaped() {
    let dir = tmpdir("escape");
    let evil = "name = \"\\u001b[2J\\u001b[31mwiped\"\n[simulation]\nduration = 0.01\n\
                [[controller]]\nkind = 'kinematic_pd'\nname = \"pd\\u202eevil\\u0007\"\n";
    std::fs::write(dir.join("evil.toml"), evil).unwrap();
    let raw = |s: &str| s.contains('\u{1b}') || s.contains('\u{202e}') || s.contains('\u{7}');
    let o = wmr(&["run", "evil.toml", "--out", "out"], &dir);
    let (out, err) = (String::from_utf8_lossy(&o.stdout).to_string(), String::from_utf8_lossy(&o.stderr).to_string());
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!raw(&out) && !raw(&err), "raw control characters printed: {out:?} {err:?}");
    assert!(out.lines().any(|l| l.starts_with("pd\\u{202e}evil\\u{7}")), "{out:?}");
    let o = wmr(&["bench", "evil.toml", "--duration", "0.01", "--min-time", "0"], &dir);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(o.status.code(), Some(0));
    assert!(
        !raw(&out) && out.starts_with("bench pd\\u{202e}evil\\u{7} ") && out.contains("scenario=\\u{1b}[2J\\u{1b}[31mwiped "),
        "{out:?}"
    );
    // Names inside error messages: a duplicated controller name, and an unknown key.
    let dup = format!("{evil}[[controller]]\nkind = 'nn'\nname = \"pd\\u202eevil\\u0007\"\n");
    std::fs::write(dir.join("dup.toml"), dup).unwrap();
    std::fs::write(dir.join("key.toml"), "name = 'a'\n[robot]\n\"\\u001b[2Jmass\" = 1.0\n").unwrap();
    for (file, needle) in [
        ("dup.toml", "dup.toml:9:1: key `controller[1].name` = \"pd\\u{202e}evil\\u{7}\""),
        ("key.toml", "key.toml:3:1: key `robot.\"\\u{1b}[2Jmass\"`"),
    ] {
        let o = wmr(&["run", file, "--out", "out2"], &dir);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(!raw(&err) && err.contains(needle), "{err:?}");
    }
}

/// Issue 9, item 12: `wmr train --settings FILE` errors named neither the file nor the line.
#[test]
fn train_settings_errors_name_the_file_and_key() {
    let dir = tmpdir("train-settings");
    for (text, needle) in [
        ("epochs = 5\nlearning_rate = -1\n", "error: s.toml:2:1: key `learning_rate` = -1: expected a finite number > 0"),
        ("epochs = -5\n", "error: s.toml:1:1: key `epochs` = -5: expected a whole number >= 1"),
        ("epoch = 5\n", "error: s.toml:1:1: key `epoch`: expected a known key (did you mean `epochs`?)"),
    ] {
        std::fs::write(dir.join("s.toml"), text).unwrap();
        let o = wmr(&["train", "--settings", "s.toml", "--out", "w.json"], &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!dir.join("w.json").exists());
    }
}

/// Issue 9, item 13: plausible unit slips (`heading = 30`, degrees meant; `wheel_radius = 95`,
/// millimetres meant) ran silently; they are now warnings on stderr with file, line and key —
/// once per file, even when a sweep re-parses the scenario for every point.
#[test]
fn unit_slips_are_warned_once_per_file() {
    let dir = tmpdir("warn");
    let text = "name = 'slips'\n[simulation]\nduration = 0.05\n[reference]\nkind = 'line'\nheading = 30\n[robot]\nwheel_radius = 95\n";
    std::fs::write(dir.join("slips.toml"), text).unwrap();
    let expected = [
        "warning: slips.toml:6:1: key `reference.heading` = 30 rad: more than 2π in magnitude; degrees? write 0.5236",
        "warning: slips.toml:8:1: key `robot.wheel_radius` = 95 m: outside 0.01–1 m, the range of wheeled robots; millimetres? write 0.095",
    ];
    let warnings = |o: &Output| -> Vec<String> {
        String::from_utf8_lossy(&o.stderr).lines().filter(|l| l.starts_with("warning:")).map(str::to_string).collect()
    };
    let o = wmr(&["run", "slips.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(warnings(&o), expected);
    std::fs::write(dir.join("sweep.toml"), "base = 'slips.toml'\n[[axis]]\nkey = 'simulation.duration'\nvalues = [0.02, 0.03, 0.04]\n")
        .unwrap();
    let o = wmr(&["sweep", "sweep.toml", "--out", "sw", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(warnings(&o), expected, "warnings must be printed once, not per point");
    // A scenario without slips prints none.
    let o = wmr(&["run", "line", "--out", "out_line", "--quiet"], &dir);
    assert!(warnings(&o).is_empty());
}

/// `wmr run`'s metrics.json: every run, its status, and metrics that agree with its own CSV
/// (the largest position error of the rows, the logged time), at full precision.
#[test]
fn run_writes_metrics_json() {
    let dir = tmpdir("metrics-json");
    let out = wmr(&["run", "line", "--out", "out", "--quiet"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("out/metrics.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(m["scenario"], "line");
    let runs = m["runs"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["kinematic_pd", "computed_torque", "nn"]);
    for r in runs {
        assert_eq!(r["status"], "completed");
        let csv = std::fs::read_to_string(dir.join(format!("out/line_{}.csv", r["name"].as_str().unwrap()))).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (ex, ey, t) = (col("ex_m"), col("ey_m"), col("t_s"));
        let mut max = 0.0f64;
        let mut last_t = 0.0;
        for line in lines {
            let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect();
            max = max.max(f[ex].hypot(f[ey]));
            last_t = f[t];
        }
        let metrics = &r["metrics"];
        assert!((metrics["pos_max_m"].as_f64().unwrap() - max).abs() <= 1e-15 * max, "{} vs {max}", metrics["pos_max_m"]);
        assert_eq!(metrics["logged_time_s"].as_f64(), Some(last_t));
        assert!(metrics["settling_time_s"].as_f64().is_some());
    }
}
