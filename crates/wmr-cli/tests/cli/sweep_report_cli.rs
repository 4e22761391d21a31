//! `wmr sweep` writes `report.html`; the worst runs it lists are the worst of `runs.csv`, in
//! order, and the command printed beside each reruns that point alone with the very rows (and
//! the scenario file it writes runs to the very metrics) of `runs.csv`; `sweep merge --sweep`
//! checks the sweep's hash; `--no-report`; the built-in example tune file runs.

use crate::wmr;
use std::path::Path;
use std::process::Output;
use wmr_sim::runner::{Prepared, RunOptions};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("sweepreport-{tag}"))
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn read(p: impl AsRef<Path>) -> String {
    std::fs::read_to_string(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

/// Computed torque on a short circle with sensor noise: a 3 × 2 gain grid, 2 seeds a point
/// (12 runs, well under a second). K4 = 0.3 is slow enough to track badly.
const SWEEP: &str = r#"
seeds = 2
controllers = ["computed_torque"]
[base]
name = "grid"
[base.simulation]
duration = 2.0
[base.reference]
kind = "circle"
[[base.disturbance]]
kind = "sensor_noise"
pose_std = [0.002, 0.002, 0.002]
[[axis]]
key = ["controller[1].gains.k4[0]", "controller[1].gains.k4[1]"]
name = "k4"
values = [0.3, 5.0, 50.0]
[[axis]]
key = "controller[1].kinematic.ky"
name = "ky"
values = [4.0, 36.0]
"#;

/// The data rows of a runs file (after provenance and header), split into fields.
fn rows(text: &str) -> Vec<(String, Vec<String>)> {
    text.lines().skip(2).map(|l| (l.to_string(), wmr_sim::sweep::split_csv_line(l))).collect()
}

/// `(point, replicate, controller, command)` of every worst-run row of the report, in order.
fn worst_rows(html: &str) -> Vec<(u64, u64, String, String)> {
    let mut out = Vec::new();
    for part in html.split("<tr class=\"").skip(1) {
        let Some(rest) = part.strip_prefix("diverged\" ").or_else(|| part.strip_prefix("completed\" ")) else { continue };
        let attr = |name: &str| rest.split(&format!("{name}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
        let cmd = rest.split("<code class=\"rerun\">").nth(1).unwrap().split("</code>").next().unwrap().to_string();
        out.push((attr("data-point").parse().unwrap(), attr("data-replicate").parse().unwrap(), attr("data-controller"), cmd));
    }
    out
}

#[test]
fn report_lists_the_worst_runs_in_order_and_their_commands_reproduce_them() {
    let d = tmpdir("grid");
    std::fs::write(d.join("g.toml"), SWEEP).unwrap();
    ok(&wmr(&["sweep", "g.toml", "--out", "o", "-q"], &d));
    for f in ["report.html", "figures/sweep_heatmap.svg", "figures/sweep_heatmap.png", "figures/sweep_boxplots.svg"] {
        assert!(d.join("o").join(f).is_file(), "{f} missing");
    }
    let runs = read(d.join("o/runs.csv"));
    let all = rows(&runs);
    assert_eq!(all.len(), 12);
    let header = wmr_sim::sweep::split_csv_line(runs.lines().nth(1).unwrap());
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let (c_status, c_rms) = (col("status"), col("pos_rms_m"));
    // The ranking, from runs.csv: diverged first, then pos_rms_m, largest first.
    let mut ranked: Vec<&(String, Vec<String>)> = all.iter().filter(|r| r.1[c_status] != "invalid").collect();
    let key = |r: &(String, Vec<String>)| (r.1[c_status] != "diverged", -r.1[c_rms].parse::<f64>().unwrap_or(f64::INFINITY));
    ranked.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
    let html = read(d.join("o/report.html"));
    let listed = worst_rows(&html);
    assert_eq!(listed.len(), 10);
    for ((p, r, c, _), want) in listed.iter().zip(&ranked) {
        assert_eq!((p.to_string(), r.to_string(), c.as_str()), (want.1[0].clone(), want.1[1].clone(), want.1[3].as_str()));
    }
    // Rerun the three worst runs' points with the printed commands.
    for (p, r, c, cmd) in listed.iter().take(3) {
        let words: Vec<&str> = cmd.split(' ').collect();
        assert_eq!(&words[..2], ["wmr", "sweep"], "{cmd}");
        let o = wmr(&words[1..], &d);
        ok(&o);
        let point = read(d.join(format!("o/points/point-{p}.csv")));
        assert_eq!(point.lines().nth(1), runs.lines().nth(1), "another header");
        let mine: Vec<&str> = all.iter().filter(|x| x.1[0] == p.to_string()).map(|x| x.0.as_str()).collect();
        assert_eq!(point.lines().skip(2).collect::<Vec<_>>(), mine, "point {p}: the rerun's rows differ from runs.csv");
        // The point's scenario, with the replicate's seed, runs to the same metric.
        let want = all.iter().find(|x| x.1[0] == p.to_string() && x.1[1] == r.to_string() && x.1[3] == *c).unwrap();
        let loaded = wmr_sim::scenario::load(&d.join(format!("o/points/point-{p}-r{r}.toml"))).unwrap();
        assert_eq!(loaded.scenario.simulation.seed.to_string(), want.1[2]);
        let prepared = Prepared::new(loaded).unwrap();
        let k = prepared.controllers.iter().position(|(s, _)| s.name() == c).unwrap();
        let rec = prepared.run(k, &RunOptions::default()).unwrap();
        assert_eq!(
            format!("{}", rec.metrics.pos_rms_m),
            want.1[c_rms],
            "point {p} replicate {r}: `wmr run` of point-{p}-r{r}.toml differs"
        );
    }
    // A command run again replaces its own files (the same bytes); a file it did not write is
    // refused without --force.
    let p0 = listed[0].0;
    let before = read(d.join(format!("o/points/point-{p0}.csv")));
    let words: Vec<&str> = listed[0].3.split(' ').collect();
    ok(&wmr(&words[1..], &d));
    assert_eq!(read(d.join(format!("o/points/point-{p0}.csv"))), before);
    std::fs::write(d.join(format!("o/points/point-{p0}-r0.toml")), "# mine\n").unwrap();
    let o = wmr(&words[1..], &d);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read(d.join(format!("o/points/point-{p0}-r0.toml"))), "# mine\n");
    // A point that does not exist.
    let o = wmr(&["sweep", "g.toml", "--point", "6", "--out", "o/points"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("has 6 points"), "{}", String::from_utf8_lossy(&o.stderr));
    // --no-report.
    ok(&wmr(&["sweep", "g.toml", "--out", "bare", "-q", "--no-report"], &d));
    assert!(d.join("bare/summary.csv").is_file() && !d.join("bare/report.html").exists() && !d.join("bare/figures").exists());
    // Merged shards: with --sweep the same heat map and worst runs as the unsharded run.
    for i in 0..2 {
        ok(&wmr(&["sweep", "g.toml", "--out", "shards", "--shard", &format!("{i}/2"), "-q"], &d));
    }
    assert!(!d.join("shards/report.html").exists(), "a shard writes no report");
    let shards = ["shards/runs.shard-0-of-2.csv", "shards/runs.shard-1-of-2.csv"];
    ok(&wmr(&["sweep", "merge", "m", shards[0], shards[1], "--sweep", "g.toml", "-q"], &d));
    assert_eq!(read(d.join("m/figures/sweep_heatmap.svg")), read(d.join("o/figures/sweep_heatmap.svg")));
    let merged = worst_rows(&read(d.join("m/report.html")));
    assert_eq!(merged.iter().map(|w| (w.0, w.1)).collect::<Vec<_>>(), listed.iter().map(|w| (w.0, w.1)).collect::<Vec<_>>());
    assert!(merged[0].3.ends_with("--out m/points"), "{}", merged[0].3);
    // Without --sweep: axes inferred, no commands; with another sweep: refused.
    ok(&wmr(&["sweep", "merge", "m2", shards[0], shards[1], "-q"], &d));
    let h = read(d.join("m2/report.html"));
    assert!(h.contains("inferred from the values") && !h.contains("class=\"rerun\""));
    std::fs::write(d.join("other.toml"), SWEEP.replace("seeds = 2", "seeds = 3")).unwrap();
    let o = wmr(&["sweep", "merge", "m3", shards[0], shards[1], "--sweep", "other.toml"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("hash"), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_built_in_example_tune_file_runs_and_improves_its_objective() {
    let d = tmpdir("tune");
    let help = ok(&wmr(&["tune", "--help"], &d));
    assert!(help.contains("ct_gains"), "{help}");
    let line = ok(&wmr(&["tune", "ct_gains", "--out", "best.toml", "-q"], &d));
    let value = |k: &str| -> f64 { line.split(&format!("{k}=")).nth(1).unwrap().split(' ').next().unwrap().parse().unwrap() };
    assert!(value("best_value") < value("start_value"), "{line}");
    let best = read(d.join("best.toml"));
    assert!(best.contains("[[controller]]") && best.contains("computed_torque"), "{best}");
    // Its text is the file in crates/wmr-sim/tunes/.
    let (_, text) = wmr_sim::tune::EXAMPLES.iter().find(|(n, _)| *n == "ct_gains").unwrap();
    assert_eq!(*text, read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../wmr-sim/tunes/ct_gains.toml")));
    let o = wmr(&["tune", "no_such_tune", "--out", "x.toml"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("ct_gains"), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&d);
}
