//! `wmr sweep`, `wmr sweep merge`, `wmr tune` and `wmr bench` end to end: determinism across
//! thread counts, shards + merge, a sweep killed part-way and resumed, diverged points as rows,
//! tuning that improves its metric, and bad input (exit code 2, nothing written).

use crate::wmr;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("sweepcli-{tag}"))
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn read(p: impl AsRef<Path>) -> Vec<u8> {
    std::fs::read(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

/// A grid × random sweep with seeds and sensor noise: 2 × 2 × 3 = 12 points, 2 seeds.
const SWEEP: &str = r#"
seed = 5
seeds = 2
samples = 3
[base]
name = "cli"
[base.simulation]
duration = 1.0
[[base.disturbance]]
kind = "sensor_noise"
pose_std = [0.001, 0.001, 0.001]
[[axis]]
key = "controller[1].gains.k4"
values = [[5.0, 5.0], [20.0, 20.0]]
[[axis]]
key = "robot.platform_mass"
values = [15.0, 25.0]
[[axis]]
key = "initial.pose[2]"
dist = "uniform"
min = -0.5
max = 0.5
"#;

#[test]
fn sweep_is_identical_with_1_and_2_threads_and_as_3_merged_shards() {
    let d = tmpdir("det");
    std::fs::write(d.join("s.toml"), SWEEP).unwrap();
    ok(&wmr(&["sweep", "s.toml", "--out", "t1", "--threads", "1", "--quiet"], &d));
    let table = ok(&wmr(&["sweep", "s.toml", "--out", "t2", "--threads", "2", "--chunk", "5"], &d));
    assert_eq!(read(d.join("t1/runs.csv")), read(d.join("t2/runs.csv")), "1 and 2 threads differ");
    assert_eq!(read(d.join("t1/summary.csv")), read(d.join("t2/summary.csv")));
    assert!(table.contains("completed") && table.contains("computed_torque") && table.contains("pos_rms_m"), "{table}");
    let json: serde_json::Value = serde_json::from_slice(&read(d.join("t1/summary.json"))).unwrap();
    assert_eq!(json["controllers"].as_array().unwrap().len(), 3);
    assert_eq!(json["controllers"][1]["completed"], 24);
    // Three shards (0-based), then merge: the very bytes of the unsharded run.
    for i in 0..3 {
        ok(&wmr(&["sweep", "s.toml", "--out", "shards", "--shard", &format!("{i}/3"), "--quiet"], &d));
    }
    assert!(!d.join("shards/summary.csv").exists(), "shards write no summary of their own");
    ok(&wmr(
        &["sweep", "merge", "merged", "shards/runs.shard-2-of-3.csv", "shards/runs.shard-0-of-3.csv", "shards/runs.shard-1-of-3.csv", "-q"],
        &d,
    ));
    assert_eq!(read(d.join("merged/runs.csv")), read(d.join("t1/runs.csv")), "merged shards differ from the unsharded run");
    assert_eq!(read(d.join("merged/summary.csv")), read(d.join("t1/summary.csv")));
    // Rerunning a complete sweep does nothing and succeeds (a requeued cluster task).
    let o = wmr(&["sweep", "s.toml", "--out", "t1"], &d);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("already complete"));
    // Merging an incomplete set, or over an existing file, is refused.
    let o = wmr(&["sweep", "merge", "m2", "shards/runs.shard-0-of-3.csv"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give every shard file"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("m2/runs.csv").exists());
    let o = wmr(
        &["sweep", "merge", "merged", "shards/runs.shard-0-of-3.csv", "shards/runs.shard-1-of-3.csv", "shards/runs.shard-2-of-3.csv"],
        &d,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
}

#[test]
fn killed_sweep_resumes_to_the_file_of_an_uninterrupted_run() {
    let d = tmpdir("kill");
    // 240 points of 2 s runs, three controllers: long enough to be killed part-way.
    let text = "base = 'line'\nsamples = 240\n[[axis]]\nkey = 'simulation.duration'\nvalues = [2.0]\n\
                [[axis]]\nkey = 'initial.pose[1]'\ndist = 'uniform'\nmin = -1.0\nmax = 1.0\n";
    std::fs::write(d.join("s.toml"), text).unwrap();
    let partial = d.join("k/runs.csv.partial");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmr"))
        .args(["sweep", "s.toml", "--out", "k", "--threads", "1", "--chunk", "4"])
        .current_dir(&d)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until at least three chunks (12 points x 3 rows) are on disk, then kill it.
    let start = Instant::now();
    loop {
        let lines = std::fs::read(&partial).map(|b| b.iter().filter(|&&c| c == b'\n').count()).unwrap_or(0);
        if lines >= 2 + 36 {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before it could be interrupted");
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!d.join("k/runs.csv").exists(), "the sweep finished before the kill");
    assert!(partial.exists());
    let o = wmr(&["sweep", "s.toml", "--out", "k", "--threads", "2"], &d);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    let done: u64 = err
        .split("resumed ")
        .nth(1)
        .and_then(|r| r.split(": ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no resume message: {err}"));
    assert!((12..240).contains(&done), "resumed with {done} points done: {err}");
    assert!(!partial.exists());
    ok(&wmr(&["sweep", "s.toml", "--out", "ref", "--threads", "2", "-q"], &d));
    assert_eq!(read(d.join("k/runs.csv")), read(d.join("ref/runs.csv")), "resumed file differs from an uninterrupted run");
}

#[test]
fn diverged_point_is_recorded_and_the_sweep_completes() {
    let d = tmpdir("div");
    let text = "base = 'line'\n[[axis]]\nkey = 'simulation.duration'\nvalues = [1.0]\n\
                [[axis]]\nkey = 'simulation.max_speed'\nvalues = [50.0, 0.1, 40.0]\n";
    std::fs::write(d.join("s.toml"), text).unwrap();
    let table = ok(&wmr(&["sweep", "s.toml", "--out", "o"], &d));
    let runs = String::from_utf8(read(d.join("o/runs.csv"))).unwrap();
    let status: Vec<&str> = runs.lines().skip(2).map(|l| if l.contains(",diverged,") { "diverged" } else { "completed" }).collect();
    assert_eq!(status, ["completed", "completed", "completed", "diverged", "diverged", "diverged", "completed", "completed", "completed"]);
    assert!(runs.contains("exceeds simulation.max_speed"));
    let summary = String::from_utf8(read(d.join("o/summary.csv"))).unwrap();
    assert!(summary.lines().any(|l| l.starts_with("computed_torque,pos_rms_m,2,1,0,2,")), "{summary}");
    assert!(table.lines().any(|l| l.split_whitespace().collect::<Vec<_>>() == ["nn", "2", "1", "0"]), "{table}");
}

#[test]
fn bad_sweep_input_exits_2_and_writes_nothing() {
    let d = tmpdir("bad");
    let cases: &[(&str, &str, &[&str])] = &[
        ("base='line'\n[[axis]]\nkey='robot.platform_mas'\nvalues=[17.0]\n", "", &["bad.toml:3:1", "axis[0].key", "platform_mass"]),
        (
            "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='uniform'\nmin=3.0\nmax=1.0\n",
            "",
            &["bad.toml:6:1", "axis[0].max", "> min"],
        ),
        ("base='nope'\n", "", &["bad.toml", "base", "nope"]),
        (
            "base='line'\n[[axis]]\nkey='robot'\nvalues=[{platform_mass=10.0}]\n[[axis]]\nkey='robot.platform_mass'\nvalues=[30.0]\n",
            "",
            &["bad.toml:6:1", "axis[1].key", "axis[0].key = \"robot\" (bad.toml:3)", "overlap"],
        ),
        ("base='line'\n", "--shard=3/3", &["--shard", "3/3", "0 <= I < N"]),
        ("base='line'\n", "--chunk=0", &["--chunk"]),
    ];
    for (text, flag, needles) in cases {
        std::fs::write(d.join("bad.toml"), text).unwrap();
        let mut args = vec!["sweep", "bad.toml", "--out", "out"];
        if !flag.is_empty() {
            args.push(flag);
        }
        let o = wmr(&args, &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{text}: message lacks {n:?}: {err}");
        }
        assert!(!d.join("out").exists(), "{text}: output folder was created");
        assert!(!err.contains("panicked"));
    }
    let o = wmr(&["sweep", "missing.toml", "--out", "out"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    let o = wmr(&["sweep", "merge", "out", "nothere.csv"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothere.csv"));
    assert!(!d.join("out").exists());
}

#[test]
fn tune_improves_the_metric_over_its_start_gains() {
    let d = tmpdir("tune");
    let text = "scenarios = ['line']\ncontroller = 'computed_torque'\nobjective = 'pos_iae_m_s'\nduration = 3.0\nmax_evals = 20\n\
                [[gain]]\nkey = ['gains.k4[0]', 'gains.k4[1]']\nstart = 1.0\nmin = 0.1\nmax = 200.0\n\
                [[gain]]\nkey = 'kinematic.kx'\nstart = 0.5\n";
    std::fs::write(d.join("t.toml"), text).unwrap();
    let o = wmr(&["tune", "t.toml", "--out", "best.toml"], &d);
    let out = ok(&o);
    let field = |name: &str| -> f64 {
        out.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{name}=")))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {name}: {out}"))
    };
    let (start, best) = (field("start_value"), field("best_value"));
    assert!(start.is_finite() && best < 0.9 * start, "tuning did not improve pos_iae_m_s: start {start}, best {best}");
    assert!(field("evals") <= 20.0);
    assert_eq!(String::from_utf8_lossy(&o.stderr).lines().filter(|l| l.starts_with("eval ")).count() as f64, field("evals"));
    // The snippet is a controller entry that runs as part of a scenario.
    let snippet = String::from_utf8(read(d.join("best.toml"))).unwrap();
    assert!(snippet.contains("[[controller]]") && snippet.contains("kind = \"computed_torque\""), "{snippet}");
    std::fs::write(d.join("tuned.toml"), format!("name = 'tuned'\n[simulation]\nduration = 0.5\n{snippet}")).unwrap();
    ok(&wmr(&["run", "tuned.toml", "--out", "run", "-q"], &d));
    // Existing output is not overwritten without --force.
    let o = wmr(&["tune", "t.toml", "--out", "best.toml", "-q"], &d);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bad_tune_input_exits_2_and_writes_nothing() {
    let d = tmpdir("badtune");
    let base = "scenarios = ['line']\ncontroller = 'computed_torque'\nobjective = 'pos_rms_m'\n";
    let cases: &[(&str, &[&str])] = &[
        ("[[gain]]\nkey = 'gains.k5'\nstart = 1.0\n", &["gain[0].key", "k5", "k4"]),
        ("[[gain]]\nkey = 'gains.k4[0]'\nstart = -1.0\n", &["gain[0].start", "-1", "> 0"]),
        ("[[gain]]\nkey = 'gains.k4[0]'\nstart = 1.0\nmin = 2.0\n", &["gain[0].min", "2"]),
        ("[[gain]]\nkey = 'gains.k4[3]'\nstart = 1.0\n", &["gain[0].key", "index 3"]),
    ];
    for (extra, needles) in cases {
        std::fs::write(d.join("t.toml"), format!("{base}{extra}")).unwrap();
        let o = wmr(&["tune", "t.toml", "--out", "best.toml"], &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra}: {err}");
        assert!(err.contains("t.toml"), "{extra}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{extra}: message lacks {n:?}: {err}");
        }
        assert!(!d.join("best.toml").exists());
    }
    for (bad, needle) in [("objective = 'pos_rms_m'", "objective = 'pos_rms'"), ("controller = 'computed_torque'", "controller = 'pid'")] {
        std::fs::write(d.join("t.toml"), format!("{}[[gain]]\nkey = 'gains.k4[0]'\nstart = 1.0\n", base.replace(bad, needle))).unwrap();
        let o = wmr(&["tune", "t.toml", "--out", "best.toml"], &d);
        assert_eq!(o.status.code(), Some(2), "{needle}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle.split('\'').nth(1).unwrap()), "{err}");
    }
}

#[test]
fn bench_prints_one_machine_readable_line_per_controller() {
    let d = tmpdir("bench");
    let out = ok(&wmr(&["bench", "--duration", "0.2", "--min-time", "0"], &d));
    let lines: Vec<&str> = out.lines().collect();
    // The built-in `line` lists no controllers: every kind is timed, the seed's first.
    let kinds: Vec<&str> = ["kinematic_pd", "computed_torque", "nn"].into_iter().chain(wmr_sim::kinds::LIBRARY_KINDS).collect();
    assert_eq!(lines.len(), kinds.len(), "{out}");
    for (l, name) in lines.iter().zip(kinds) {
        let w: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(&w[..2], ["bench", name], "{l}");
        let sps: f64 = w.iter().find_map(|x| x.strip_prefix("steps_per_s=")).and_then(|v| v.parse().ok()).unwrap();
        let us: f64 = w.iter().find_map(|x| x.strip_prefix("us_per_step=")).and_then(|v| v.parse().ok()).unwrap();
        assert!(sps > 0.0 && (us * 1e-6 * sps - 1.0).abs() < 0.01, "{l}");
        assert!(l.contains("ticks=200 ") && l.contains("metrics=off"), "{l}");
    }
    let out = ok(&wmr(&["bench", "motors", "--duration", "0.1", "--min-time", "0", "--controllers", "nn", "--metrics"], &d));
    assert!(out.starts_with("bench nn ") && out.contains("actuators=dc_motor") && out.contains("metrics=on"), "{out}");
    assert_eq!(wmr(&["bench", "--controllers", "pid"], &d).status.code(), Some(2));
}

/// Bug: `--threads 20000` on a 2-point sweep started 20 000 threads and took minutes. Threads
/// are capped at the points to run (and at a documented maximum), with a note; the output is
/// that of one thread.
#[test]
fn threads_are_capped_at_the_points_and_the_maximum() {
    let d = tmpdir("threads");
    let text = "base = 'line'\nsamples = 2\n[[axis]]\nkey = 'simulation.duration'\nvalues = [0.2]\n\
                [[axis]]\nkey = 'initial.pose[1]'\ndist = 'uniform'\nmin = -1.0\nmax = 1.0\n";
    std::fs::write(d.join("s.toml"), text).unwrap();
    let o = wmr(&["sweep", "s.toml", "--out", "many", "--threads", "20000"], &d);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("note: --threads 20000") && err.contains("using 2 worker thread"), "{err}");
    ok(&wmr(&["sweep", "s.toml", "--out", "one", "--threads", "1", "-q"], &d));
    assert_eq!(read(d.join("many/runs.csv")), read(d.join("one/runs.csv")));
    // --quiet: no note. tune: capped at its scenarios.
    let o = wmr(&["sweep", "s.toml", "--out", "q", "--threads", "20000", "-q"], &d);
    assert!(ok(&o).is_empty() && o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    let tune = "scenarios = ['line']\ncontroller = 'computed_torque'\nobjective = 'pos_rms_m'\nduration = 0.2\nmax_evals = 3\n\
                [[gain]]\nkey = 'gains.k4[0]'\nstart = 10.0\n";
    std::fs::write(d.join("t.toml"), tune).unwrap();
    let o = wmr(&["tune", "t.toml", "--out", "best.toml", "--threads", "20000"], &d);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("more than the scenarios to run in parallel (1); using 1 worker thread"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Sweep, tune, bench and train estimate their work before starting and refuse, with the
/// estimate and the way out, above the documented limit unless `--allow-long`; nothing is
/// written. `sweep --check` prints the estimate; a shard is judged by its own points.
///
/// The scenarios start beyond `max_speed` (they diverge at their first tick) and training may
/// stop early, so on a build without the guards the test fails quickly rather than running for
/// hours.
#[test]
fn long_jobs_are_refused_without_allow_long() {
    let d = tmpdir("long");
    let base = "name = 'long'\n[simulation]\nduration = 1e9\n[initial]\nvelocity = [100.0, 0.0]\n";
    std::fs::write(d.join("long.toml"), base).unwrap();
    // 8 points x 3 controllers x 10^12 steps = 2.4e13 plant steps.
    std::fs::write(
        d.join("s.toml"),
        "base = 'long.toml'\nsamples = 8\n[[axis]]\nkey = 'initial.pose[1]'\ndist = 'uniform'\nmin = -1.0\nmax = 1.0\n",
    )
    .unwrap();
    let refused = |args: &[&str], needles: &[&str]| {
        let o = wmr(args, &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: message lacks {n:?}: {err}");
        }
    };
    refused(&["sweep", "s.toml", "--out", "out"], &["wmr sweep s.toml", "2.40e13 plant steps", "8 points", "--allow-long", "--shard"]);
    assert!(!d.join("out").exists());
    let check = ok(&wmr(&["sweep", "s.toml", "--check"], &d));
    assert!(check.contains("about 2.40e13 plant steps"), "{check}");
    // A shard is judged by its own points (1 of 8: 3e12).
    let check = ok(&wmr(&["sweep", "s.toml", "--check", "--shard", "0/8"], &d));
    assert!(check.contains("about 3.00e12 plant steps"), "{check}");
    std::fs::write(
        d.join("t.toml"),
        "scenarios = ['long.toml', 'long.toml']\ncontroller = 'computed_torque'\nobjective = 'pos_rms_m'\nmax_evals = 10\n\
         [[gain]]\nkey = 'gains.k4[0]'\nstart = 10.0\n",
    )
    .unwrap();
    refused(&["tune", "t.toml", "--out", "best.toml"], &["wmr tune", "2.00e13 plant steps", "max_evals = 10", "--allow-long"]);
    assert!(!d.join("best.toml").exists());
    refused(
        &["bench", "long.toml", "--duration", "1e9", "--min-time", "0"],
        // A scenario without controllers is benched with every kind (ten).
        &["wmr bench", "1.00e13 plant steps", "10 controllers", "--allow-long", "--duration"],
    );
    std::fs::write(d.join("settings.toml"), "patience = 1\n").unwrap();
    refused(
        &["train", "--settings", "settings.toml", "--epochs", "100000000", "--out", "w.json"],
        &["wmr train", "epochs", "--allow-long"],
    );
    assert!(!d.join("w.json").exists());
}
