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

/// The CSV log of `wmr run` on the slalom excitation (study robot: 25 kg platform, d = 0.0788 m,
/// I_c = 0.5811, friction 0.04 / 0.15; ideal actuators, every tick), in `d/logs`.
fn slalom_log(d: &Path) -> PathBuf {
    let slalom = wmr_sim::study::EXCITATION.iter().find(|(n, _)| *n == "excite_slalom").unwrap().1;
    let robot =
        "[robot]\nplatform_mass = 25.0\ncom_offset = 0.0788\nplatform_inertia = 0.5811\n[robot.friction]\nviscous = 0.04\ncoulomb = 0.15\n";
    let text =
        format!("{}\n{robot}\n[[controller]]\nkind = \"kinematic_pd\"\n", slalom.replace("[[controller]]\nkind = \"kinematic_pd\"", ""));
    std::fs::write(d.join("slalom.toml"), text).unwrap();
    let o = wmr(&["run", "slalom.toml", "--out", "logs", "-q"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read_dir(d.join("logs")).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|e| e == "csv")).unwrap()
}

/// A user's logs: a run CSV written by `wmr run` (the slalom excitation on the study robot)
/// identifies the robot; the same log with a bad value is an error naming file, column, line.
#[test]
fn identify_from_logged_csv_and_bad_csv() {
    let d = tmpdir("csv");
    let csv = slalom_log(&d);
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

/// The log's lines with `f` applied to the fields of every data row (`header` is the first line).
fn edit_rows(csv: &Path, mut f: impl FnMut(&[&str], &mut Vec<String>)) -> String {
    let log = std::fs::read_to_string(csv).unwrap();
    let mut lines = log.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut out = vec![header.join(",")];
    for l in lines {
        let mut fields: Vec<String> = l.split(',').map(str::to_string).collect();
        if !l.starts_with('#') {
            f(&header, &mut fields);
        }
        out.push(fields.join(","));
    }
    out.join("\n") + "\n"
}

/// Issue 26, item 10: `wmr identify` printed any fit and exited 0, however absurd (m =
/// 4·10²⁹⁷ kg from one corrupted torque). The same log with every torque × 5·10⁴ (each still
/// within the readers' bound of 10⁶ N m) identifies a 1.3·10⁶ kg platform: refused, exit code
/// 2, naming the parameter and the bound, and neither --out nor --json written.
#[test]
fn issue26_10_identify_refuses_an_absurd_fit() {
    let d = tmpdir("absurd");
    let csv = slalom_log(&d);
    let scaled = edit_rows(&csv, |h, f| {
        for col in ["tau_r_Nm", "tau_l_Nm"] {
            let j = h.iter().position(|c| *c == col).unwrap();
            f[j] = format!("{:?}", f[j].parse::<f64>().unwrap() * 5e4);
        }
    });
    std::fs::write(d.join("scaled.csv"), scaled).unwrap();
    let o = wmr(&["identify", "scaled.csv", "--out", "m.toml", "--json", "r.json"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("scaled.csv") && e.contains("not physical") && e.contains("model.platform_mass"), "{e}");
    assert!(!d.join("m.toml").exists() && !d.join("r.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 12: a log that wmr marked `# decimated` (what `wmr compare` writes by default:
/// every 10th tick) gave m = 25.1 kg for an 18 kg robot. `wmr identify` and `wmr train` refuse
/// it, saying why and how to get a full log; nothing is written.
#[test]
fn issue26_12_identify_and_train_refuse_a_decimated_log() {
    let d = tmpdir("decimated");
    let csv = slalom_log(&d);
    // As `wmr compare --logs decimated` writes it (tests/cli/logs_cli.rs checks that byte for byte).
    let log = std::fs::read_to_string(&csv).unwrap();
    let mut lines = log.lines();
    let mut text = format!("{}\n{}\n", lines.next().unwrap(), wmr_sim::log::decimation_comment(10, 0.01));
    for l in lines.step_by(10) {
        text.push_str(l);
        text.push('\n');
    }
    std::fs::write(d.join("dec.csv"), text).unwrap();
    for args in [&["identify", "dec.csv", "--out", "m.toml"][..], &["train", "--csv", "dec.csv", "dec.csv", "--out", "w.json"][..]] {
        let o = wmr(args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("dec.csv:2:") && e.contains("decimated") && e.contains("every control tick"), "{args:?}: {e}");
        assert!(e.contains("wmr run") && e.contains("--logs full"), "{args:?}: {e}");
    }
    assert!(!d.join("m.toml").exists() && !d.join("w.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 12: a duplicated column was read from its first position, silently. Refused,
/// naming the column and both positions.
#[test]
fn issue26_12_identify_refuses_a_duplicated_column() {
    let d = tmpdir("dup");
    let csv = slalom_log(&d);
    let dup = edit_rows(&csv, |h, f| {
        let j = h.iter().position(|c| *c == "tau_l_Nm").unwrap();
        let v = f[j].clone();
        f.push(v);
    });
    let (first, rest) = dup.split_once('\n').unwrap();
    let n = first.split(',').count();
    std::fs::write(d.join("dup.csv"), format!("{first},tau_l_Nm\n{rest}")).unwrap();
    let o = wmr(&["identify", "dup.csv"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    let j = first.split(',').position(|c| c == "tau_l_Nm").unwrap();
    assert!(e.contains("dup.csv:1:") && e.contains(&format!("`tau_l_Nm` at columns {} and {}", j + 1, n + 1)), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}
