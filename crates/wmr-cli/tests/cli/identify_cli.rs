//! `wmr identify` end to end: the identified `[model]` loads back as a scenario's model and holds
//! the true robot's parameters; bad input is exit code 2 naming the file, column and value.

use crate::wmr;
use std::path::{Path, PathBuf};
use std::process::Output;

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("identify-cli-{tag}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The `[model]` of a written file, through the scenario parser.
fn model_of(path: &Path) -> wmr_core::params::RobotParams {
    let text = std::fs::read_to_string(path).unwrap();
    let s = wmr_sim::scenario::parse(&format!("name = 'x'\n{text}"), "model.toml", PathBuf::from("."))
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    s.model
}

/// No logs: the built-in excitation runs on the true robot of `study_line` (25 kg platform,
/// d = 0.0788 m, I_c = 0.5811, friction 0.04 / 0.15), within 2 %; the JSON report has every
/// estimate; an existing output is refused without --force.
#[test]
fn identify_from_builtin_excitation() {
    let d = tmpdir("builtin");
    let o = wmr(&["identify", "--out", "model.toml", "--json", "report.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = model_of(&d.join("model.toml"));
    let close = |a: f64, b: f64| ((a - b) / b).abs() < 0.02;
    assert!(close(m.platform_mass, 25.0) && close(m.com_offset, 0.0788) && close(m.platform_inertia, 0.5811), "{m:?}");
    assert!(close(m.friction.viscous, 0.04) && close(m.friction.coulomb, 0.15) && m.friction.smoothing == 0.1, "{m:?}");
    // Geometry from --robot's [model] (study_line's nominal model has the default wheels).
    let g = wmr_core::params::RobotParams::default();
    assert_eq!((m.wheel_radius, m.half_track, m.wheel_mass), (g.wheel_radius, g.half_track, g.wheel_mass));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    let est = json["estimates"].as_array().unwrap();
    let mass = est.iter().find(|e| e["name"] == "m").unwrap();
    let ci = [mass["ci95"][0].as_f64().unwrap(), mass["ci95"][1].as_f64().unwrap()];
    assert!(ci[0] <= 26.0 && 26.0 <= ci[1], "{mass}");
    assert!(json["samples"].as_u64().unwrap() > 100_000);
    let out = String::from_utf8_lossy(&o.stdout);
    for needle in ["residual RMS", "R²", "condition number", "platform_inertia", "friction.coulomb_left", "95 % interval"] {
        assert!(out.contains(needle), "{needle} missing from\n{out}");
    }
    // Refused without --force (and the file is untouched), replaced with it.
    let before = std::fs::read(d.join("model.toml")).unwrap();
    let o = wmr(&["identify", "--out", "model.toml"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("model.toml") && stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("model.toml")).unwrap(), before);
    let _ = std::fs::remove_dir_all(&d);
}

/// A user's logs: a run CSV written by `wmr run` (the slalom excitation on the study robot)
/// identifies the robot; the same log with a bad value is an error naming file, column, line.
#[test]
fn identify_from_logged_csv_and_bad_csv() {
    let d = tmpdir("csv");
    let slalom = wmr_sim::study::EXCITATION.iter().find(|(n, _)| *n == "excite_slalom").unwrap().1;
    let robot =
        "[robot]\nplatform_mass = 25.0\ncom_offset = 0.0788\nplatform_inertia = 0.5811\n[robot.friction]\nviscous = 0.04\ncoulomb = 0.15\n";
    let text =
        format!("{}\n{robot}\n[[controller]]\nkind = \"kinematic_pd\"\n", slalom.replace("[[controller]]\nkind = \"kinematic_pd\"", ""));
    std::fs::write(d.join("slalom.toml"), text).unwrap();
    let o = wmr(&["run", "slalom.toml", "--out", "logs", "-q"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv =
        std::fs::read_dir(d.join("logs")).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|e| e == "csv")).unwrap();
    let o = wmr(&["identify", csv.to_str().unwrap(), "--out", "m.toml"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = model_of(&d.join("m.toml"));
    assert!(((m.platform_mass - 25.0) / 25.0).abs() < 0.02 && ((m.friction.coulomb - 0.15) / 0.15).abs() < 0.02, "{m:?}");

    // A bad value on line 4 of the log.
    let log = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = log.lines().map(str::to_string).collect();
    let col = lines[0].split(',').position(|c| c == "tau_l_Nm").unwrap();
    let mut f: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    f[col] = "abc".into();
    lines[3] = f.join(",");
    std::fs::write(d.join("bad.csv"), lines.join("\n")).unwrap();
    let o = wmr(&["identify", "bad.csv", "--out", "bad.toml"], &d);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("bad.csv") && e.contains("tau_l_Nm") && e.contains("abc") && e.contains(&format!(":4:{}", col + 1)), "{e}");
    assert!(!d.join("bad.toml").exists());
    // A log without a needed column.
    std::fs::write(d.join("nocol.csv"), "t_s,v_mps,omega_radps,tau_r_Nm\n0,0,0,0\n").unwrap();
    let o = wmr(&["identify", "nocol.csv"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nocol.csv") && stderr(&o).contains("tau_l_Nm"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// A log that never turns: exit code 2 naming the unexcited parameters; nothing written.
#[test]
fn unexcited_log_is_refused() {
    let d = tmpdir("unexcited");
    let mut csv = String::from("t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm\n");
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let v = 0.5 * (1.0 - (-t).exp());
        csv.push_str(&format!("{t},{v},0.0,{},{}\n", 0.3 * (-t).exp() + 0.1, 0.3 * (-t).exp() + 0.1));
    }
    std::fs::write(d.join("straight.csv"), csv).unwrap();
    let o = wmr(&["identify", "straight.csv", "--out", "m.toml"], &d);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("M_bar_22") && e.contains("m_c_d") && e.contains("straight.csv"), "{e}");
    assert!(!d.join("m.toml").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Without the feature `ros2`, `--bag` is an error that says how to build wmr with it.
#[cfg(not(feature = "ros2"))]
#[test]
fn bags_without_the_feature_say_how_to_get_it() {
    let d = tmpdir("no-ros2");
    std::fs::write(d.join("run.mcap"), b"").unwrap();
    for args in [&["identify", "--bag", "run.mcap"][..], &["train", "--bag", "run.mcap", "run.mcap", "--out", "w.json"][..]] {
        let o = wmr(args, &d);
        assert_eq!(o.status.code(), Some(2));
        let e = stderr(&o);
        assert!(e.contains("run.mcap") && e.contains("--features ros2"), "{e}");
    }
    assert!(!d.join("w.json").exists());
}
