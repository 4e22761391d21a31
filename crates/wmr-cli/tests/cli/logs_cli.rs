//! `wmr compare --logs none|decimated|full`, one file-name stem for every artefact of a
//! scenario, and the run table of a diverged run.

use crate::{files_under, wmr};
use std::path::{Path, PathBuf};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("logs-cli-{tag}"))
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A scenario whose name needs sanitising, 2.005 s at 1 kHz: 2006 logged rows, so the last
/// row (index 2005) is not on the 10-row grid of a decimated log.
const SCENARIO: &str = "name = 'my heavy circle'\n[simulation]\nduration = 2.005\n\
    [[controller]]\nkind = 'kinematic_pd'\n[[controller]]\nkind = 'computed_torque'\nname = 'c t'\n";

fn compare(dir: &Path, logs: &str) -> PathBuf {
    let out = format!("out_{logs}");
    let o = wmr(
        &[
            "compare",
            "heavy.toml",
            "--out",
            &out,
            "--cache",
            "cache",
            "--replicates",
            "2",
            "--sweep-replicates",
            "0",
            "--no-extra-rows",
            "--animation",
            "gif",
            "--quiet",
            "--logs",
            logs,
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(0), "--logs {logs}: {}", String::from_utf8_lossy(&o.stderr));
    dir.join(out)
}

/// The three modes give the same metrics, figures and report (all from the full-rate runs);
/// a decimated log is every 10th row of the full log, byte for byte, plus the last row, and
/// says so after its header; `none` writes no log; every artefact of the scenario starts with one stem.
#[test]
fn logs_modes_keep_metrics_and_decimate_exactly() {
    let dir = tmpdir("modes");
    std::fs::write(dir.join("heavy.toml"), SCENARIO).unwrap();
    let full = compare(&dir, "full");
    let dec = compare(&dir, "decimated");
    let none = compare(&dir, "none");
    for f in ["metrics.csv", "metrics.json", "replicates.csv", "report.html"] {
        let a = std::fs::read(full.join(f)).unwrap();
        assert!(a == std::fs::read(dec.join(f)).unwrap(), "{f} differs between --logs full and decimated");
        assert!(a == std::fs::read(none.join(f)).unwrap(), "{f} differs between --logs full and none");
    }
    let figures = |d: &Path| files_under(&d.join("figures")).into_iter().map(|p| std::fs::read(p).unwrap()).collect::<Vec<_>>();
    assert!(figures(&full) == figures(&dec) && figures(&full) == figures(&none), "the figures depend on --logs");
    assert!(!none.join("runs").exists(), "--logs none wrote runs/");

    let stem = wmr_sim::runner::scenario_stem("my heavy circle");
    assert!(stem.starts_with("my_heavy_circle-"), "{stem}");
    for c in ["kinematic_pd", "c t"] {
        let name = wmr_sim::runner::csv_name("my heavy circle", c);
        let (f, d) = (read(&full.join("runs").join(&name)), read(&dec.join("runs").join(&name)));
        let full_rows: Vec<&str> = f.lines().skip(1).collect();
        assert_eq!(full_rows.len(), 2006, "{name}: full log rows");
        assert!(!f.contains('#'), "a full log has no comment line");
        let mut lines = d.lines();
        assert_eq!(lines.next(), f.lines().next(), "{name}: the header differs");
        let comment = lines.next().unwrap();
        let rows: Vec<&str> = lines.collect();
        assert!(comment.starts_with("# decimated: every 10th logged row (one row every 0.01 s)"), "{comment}");
        // Each kept row is the full log's row 10·j (the same bytes), then the last row.
        let want: Vec<&str> = (0..full_rows.len()).filter(|k| k % 10 == 0 || *k == full_rows.len() - 1).map(|k| full_rows[k]).collect();
        assert_eq!(rows, want, "{name}: the decimated rows are not every 10th full row");
        assert_eq!(rows.len(), 202);
        for (j, r) in rows[..201].iter().enumerate() {
            let t: f64 = r.split(',').next().unwrap().parse().unwrap();
            assert!((t - 0.01 * j as f64).abs() < 1e-9, "row {j} at t = {t}");
        }
    }
    // One stem for every artefact of the scenario: logs, figures, box plots, animation.
    let mut n = 0;
    for p in files_under(&dec.join("runs")).into_iter().chain(files_under(&dec.join("figures"))) {
        let file = p.file_name().unwrap().to_str().unwrap().to_string();
        if file.starts_with("pareto") {
            continue; // one figure for all scenarios
        }
        assert!(file.starts_with(&format!("{stem}_")), "{file} does not start with {stem}_");
        n += 1;
    }
    assert!(dec.join("figures").join(format!("{stem}_animation.gif")).is_file());
    assert!(dec.join("figures").join(format!("{stem}_boxplots.svg")).is_file());
    assert!(dec.join("figures").join(format!("{stem}_trajectory.png")).is_file());
    assert!(n > 10, "only {n} artefacts");
}

/// A diverged run: the table has its status in the status column and no metrics ("—"), and
/// the message (when, which state) is on its own line after the table, not in a column.
#[test]
fn diverged_run_has_status_column_and_message_below() {
    let dir = tmpdir("diverge");
    std::fs::write(
        dir.join("absurd.toml"),
        "name = 'absurd'\n[simulation]\nduration = 1.0\n[initial]\npose = [0.0, -0.5, 0.0]\n\
         [[controller]]\nkind = 'computed_torque'\nname = 'wild'\n[controller.gains]\nk4 = [1e7, 1e7]\n\
         [[controller]]\nkind = 'kinematic_pd'\n",
    )
    .unwrap();
    let o = wmr(&["run", "absurd.toml", "--out", "run"], &dir);
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    let head: Vec<&str> = lines[0].split("  ").map(str::trim).filter(|s| !s.is_empty()).collect();
    assert_eq!(&head[..3], ["controller", "status", "pos RMS [m]"], "{stdout}");
    let cells = |name: &str| -> Vec<String> {
        let l = lines.iter().find(|l| l.starts_with(name)).unwrap_or_else(|| panic!("no row {name}: {stdout}"));
        l.split_whitespace().map(str::to_string).collect()
    };
    let wild = cells("wild");
    assert_eq!(wild[1], "diverged");
    assert!(wild[2..9].iter().all(|c| c == "—"), "metrics of a diverged run: {wild:?}");
    let pd = cells("kinematic_pd");
    assert_eq!(pd[1], "completed");
    assert!(pd[2].parse::<f64>().is_ok(), "pos RMS of a completed run: {pd:?}");
    assert!(!stdout.contains("diverged at"), "the message is in the table: {stdout}");
    let msg = stderr.lines().find(|l| l.starts_with("run `wild` diverged at t = ")).unwrap_or_else(|| panic!("{stderr}"));
    assert!(msg.contains("state [x, y, theta, v, omega, i_R, i_L] = ["), "{msg}");

    // compare: the report's metrics table likewise; the message in the run list.
    let o = wmr(&["compare", "absurd.toml", "--out", "cmp", "--cache", "cache", "--replicates", "2", "--sweep-replicates", "0"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let html = read(&dir.join("cmp/report.html"));
    assert!(html.contains("<tr><td>wild</td><td>diverged</td><td>—</td><td>—</td>"), "metrics row of the diverged run");
    assert!(!html.contains("<td>diverged at t ="), "a message in a table cell");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("run `wild` of `absurd` diverged at t = "), "{stderr}");
}
