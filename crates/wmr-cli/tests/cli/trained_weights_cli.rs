//! `[controller.network] weights = "trained"` (issue 13): `wmr run` and `wmr sweep` use the
//! offline weights `wmr compare` trains for the scenario's true robot (same settings, same
//! cache file, byte for byte), so the `nn` numbers agree with compare's `nn` row; without
//! `weights` they print a note that the NN starts from Ŵ = 0.

use crate::wmr;
use std::path::{Path, PathBuf};
use std::process::Output;

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("trained-cli-{tag}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// study_line's robot and model, 3 s, the kinematic PD and the NN (`weights` line given).
fn scenario(weights: &str) -> String {
    format!(
        "name = \"tw\"\n[simulation]\nduration = 3.0\nplant_step = 0.001\ncontrol_period = 0.001\n\
         [robot]\nplatform_mass = 25.0\ncom_offset = 0.0788\nplatform_inertia = 0.5811\n\
         [robot.friction]\nviscous = 0.04\ncoulomb = 0.15\nsmoothing = 0.1\n\
         [model]\nplatform_mass = 17.0\ncom_offset = 0.05\nplatform_inertia = 0.537\n[model.friction]\nviscous = 0.0\ncoulomb = 0.0\n\
         [initial]\npose = [0.0, -0.5, 0.5236]\n[reference]\nkind = \"line\"\nspeed = 0.5\n\
         [[controller]]\nkind = \"kinematic_pd\"\n[[controller]]\nkind = \"nn\"\n{weights}"
    )
}

/// The one weight file of a cache folder.
fn cache_file(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir.join(".wmr-cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files[0].clone()
}

/// The metrics fields of the `nn` row of compare's metrics.csv (after scenario, controller,
/// kind, status).
fn compare_nn_metrics(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let line = text.lines().find(|l| l.split(',').nth(1) == Some("nn")).unwrap_or_else(|| panic!("no nn row:\n{text}"));
    line.splitn(5, ',').nth(4).unwrap().to_string()
}

#[test]
fn run_and_sweep_with_trained_weights_match_compare() {
    let trained = "[controller.network]\nweights = \"trained\"\n";
    // compare (where "trained" means the same as no weights) trains into ./.wmr-cache.
    let d = tmpdir("compare");
    std::fs::write(d.join("s.toml"), scenario(trained)).unwrap();
    let o = wmr(
        &["compare", "s.toml", "--out", "cmp", "--replicates", "2", "--sweep-replicates", "0", "--no-extra-rows", "--no-figures", "-q"],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let compare_row = compare_nn_metrics(&d.join("cmp"));

    // wmr run in a fresh folder trains the same weights, byte for byte, and says so.
    let f = tmpdir("fresh");
    std::fs::write(f.join("s.toml"), scenario(trained)).unwrap();
    let o = wmr(&["run", "s.toml", "--out", "r"], &f);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("weights = \"trained\"") && err.contains(".wmr-cache"), "{err}");
    assert!(!err.contains("starts from Ŵ = 0"), "no note without an untrained NN: {err}");
    assert_eq!(std::fs::read(cache_file(&f)).unwrap(), std::fs::read(cache_file(&d)).unwrap(), "run trained other weights than compare");

    // The same run in-process, with compare's cache: its metrics are compare's nn row, and its
    // log is wmr run's, byte for byte.
    let mut s = wmr_sim::scenario::load(&f.join("s.toml")).unwrap();
    let t = wmr_sim::study::resolve_trained(&mut s, &d.join(".wmr-cache"), &|_| {}).unwrap().expect("resolved");
    assert!(t.report.is_none(), "compare's cache is used, not trained again");
    let p = wmr_sim::runner::Prepared::new(s).unwrap();
    let nn = p.controllers.iter().position(|(c, _)| c.name() == "nn").unwrap();
    let lib = d.join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    let rec =
        p.run(nn, &wmr_sim::runner::RunOptions { csv_dir: Some(wmr_sim::runner::CsvLogs::full(lib.clone())), keep_rows: None }).unwrap();
    let mut row = Vec::new();
    rec.metrics.write_csv_row(&mut row).unwrap();
    assert_eq!(String::from_utf8(row).unwrap().trim_end(), compare_row, "wmr run's nn differs from compare's nn row");
    let csv = rec.csv.unwrap();
    let name = csv.file_name().unwrap();
    assert_eq!(std::fs::read(f.join("r").join(name)).unwrap(), std::fs::read(&csv).unwrap(), "wmr run's nn log");

    // wmr sweep over the base's robot mass (25 is the base's): the base's point is that run.
    std::fs::write(
        d.join("sw.toml"),
        "base = \"s.toml\"\ncontrollers = [\"nn\"]\n[[axis]]\nkey = \"robot.platform_mass\"\nvalues = [25.0, 27.0]\n",
    )
    .unwrap();
    let o = wmr(&["sweep", "sw.toml", "--out", "sw", "-q", "--no-report"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let runs = std::fs::read_to_string(d.join("sw/runs.csv")).unwrap();
    let expected_metrics = compare_row.clone();
    let point0 = runs.lines().find(|l| l.starts_with("0,")).unwrap_or_else(|| panic!("{runs}"));
    assert!(point0.contains(&format!(",completed,{expected_metrics},")), "{point0}\nexpected metrics {expected_metrics}");
    // The sweep file's hash is that of the file as written (with "trained", not a cache path).
    let o = wmr(&["sweep", "sw.toml", "--check"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn untrained_nn_note_and_unresolved_literal() {
    let d = tmpdir("note");
    std::fs::write(d.join("s.toml"), scenario("")).unwrap();
    let o = wmr(&["run", "s.toml", "--out", "r"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.matches("starts from Ŵ = 0").count(), 1, "{err}");
    assert!(err.contains("weights = \"trained\"") && err.contains("`nn`"), "{err}");
    assert!(!d.join(".wmr-cache").exists(), "nothing trained without \"trained\"");
    let o = wmr(&["run", "s.toml", "--out", "r2", "-q"], &d);
    assert!(o.status.success() && stderr(&o).is_empty(), "{}", stderr(&o));

    // The library's builder refuses an unresolved "trained", naming the key.
    let s = wmr_sim::scenario::parse(&scenario("[controller.network]\nweights = \"trained\"\n"), "s.toml", d.to_path_buf()).unwrap();
    let e = wmr_sim::runner::Prepared::new(s).err().expect("refused").to_string();
    assert!(e.contains("controller[1].network.weights") && e.contains("resolve_trained") && e.contains("./trained"), "{e}");

    // A file named `trained` is `./trained`: validated as a file.
    std::fs::write(d.join("s2.toml"), scenario("[controller.network]\nweights = \"./trained\"\n")).unwrap();
    let o = wmr(&["run", "s2.toml", "--out", "r3"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("network.weights") && stderr(&o).contains("an existing weight file"), "{}", stderr(&o));
}
