//! `wmr train` (issue 13): a warning when the trained network predicts the validation run worse
//! than the untrained one, `--strict` (exit code 1, no weight file), and `--settings` starting
//! from the values `wmr train` uses without it (hidden = 10).

use crate::wmr;
use std::path::Path;
use std::process::Output;

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("train-cli-{tag}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A log of `n` rows at 10 ms with a varied motion and the wheel torques `tau`.
fn log(n: usize, phase: f64, tau: [f64; 2]) -> String {
    let mut s = String::from("t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm\n");
    for k in 0..n {
        let t = k as f64 * 0.01;
        let v = 0.5 + 0.3 * (0.7 * t + phase).sin();
        let w = 0.8 * (0.45 * t + 2.0 * phase).cos();
        s.push_str(&format!("{t},{v},{w},{},{}\n", tau[0], tau[1]));
    }
    s
}

/// Training runs with a constant torque, a validation run with none: the untrained network
/// (output 0) is exactly right there and any trained one worse.
fn poor_data(d: &Path) {
    std::fs::write(d.join("a.csv"), log(2000, 0.0, [1.0, 0.4])).unwrap();
    std::fs::write(d.join("b.csv"), log(2000, 1.3, [1.0, 0.4])).unwrap();
    std::fs::write(d.join("val.csv"), log(1000, 0.6, [0.0, 0.0])).unwrap();
}

#[test]
fn worse_than_untrained_warns_and_strict_refuses() {
    let d = tmpdir("poor");
    poor_data(&d);
    let csv = ["--csv", "a.csv", "b.csv", "val.csv"];
    // Without --strict: a warning, the file is written, exit 0.
    let o = wmr(&[&["train", "-q", "--out", "w.json"][..], &csv].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("warning:") && err.contains("worse than the untrained"), "{err}");
    assert!(err.contains("N (force)"), "{err}");
    assert!(d.join("w.json").is_file());
    // With --strict: the same warning, exit code 1, nothing written.
    let o = wmr(&[&["train", "-q", "--strict", "--out", "strict.json"][..], &csv].concat(), &d);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("worse than the untrained") && stderr(&o).contains("not written"), "{}", stderr(&o));
    assert!(!d.join("strict.json").exists());
    assert!(std::fs::read_dir(&d).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains("strict")), "no temporary left");

    // Good data (the validation run has the training runs' torque law): no warning, and
    // --strict writes the file.
    std::fs::write(d.join("val_ok.csv"), log(1000, 0.6, [1.0, 0.4])).unwrap();
    let o = wmr(&["train", "-q", "--strict", "--out", "ok.json", "--csv", "a.csv", "b.csv", "val_ok.csv"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    assert!(d.join("ok.json").is_file());
}

/// The width of a weight file.
fn hidden_of(path: &Path) -> usize {
    wmr_sim::weights::load(path).unwrap().hidden
}

#[test]
fn settings_file_starts_from_the_study_settings() {
    let d = tmpdir("settings");
    poor_data(&d);
    std::fs::write(d.join("val_ok.csv"), log(1000, 0.6, [1.0, 0.4])).unwrap();
    let csv = ["--csv", "a.csv", "b.csv", "val_ok.csv"];
    // A settings file without `hidden`: 10, as without --settings (the NN controller's width).
    std::fs::write(d.join("s.toml"), "epochs = 5\n").unwrap();
    let o = wmr(&[&["train", "-q", "--settings", "s.toml", "--out", "a.json"][..], &csv].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(hidden_of(&d.join("a.json")), 10);
    // The file's keys and the flags still apply.
    std::fs::write(d.join("s2.toml"), "epochs = 5\nhidden = 6\n").unwrap();
    let o = wmr(&[&["train", "-q", "--settings", "s2.toml", "--out", "b.json"][..], &csv].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(hidden_of(&d.join("b.json")), 6);
    let o = wmr(&[&["train", "-q", "--settings", "s2.toml", "--hidden", "4", "--out", "c.json"][..], &csv].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(hidden_of(&d.join("c.json")), 4);
    // A bad key is still located in the file.
    std::fs::write(d.join("bad.toml"), "epochs = 5\nhiden = 6\n").unwrap();
    let o = wmr(&[&["train", "-q", "--settings", "bad.toml", "--out", "d.json"][..], &csv].concat(), &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.toml:2"), "{}", stderr(&o));
    // The library keeps its own default (20) for a file read with `load`.
    let s = wmr_sim::train::TrainSettings::parse("epochs = 5\n", "x").unwrap();
    assert_eq!(s.hidden, 20);
    let s = wmr_sim::train::TrainSettings::parse_over("epochs = 5\n", "x", &wmr_sim::study::study_train_settings()).unwrap();
    assert_eq!((s.hidden, s.epochs), (10, 5));
}
