//! Nothing lost, nothing overwritten (issue 9, items 1–3, 5 and 10): output names that collide,
//! links planted at output and temporary names, concurrent processes, hostile input files, and
//! failed commits. Each test is named after what it guards.

use crate::wmr;
use std::fs;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs wmr, killing it (and failing) if it has not ended after `limit`: for inputs that once
/// made it block forever.
fn wmr_bounded(args: &[&str], cwd: &Path, limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmr"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run wmr");
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            child.kill().unwrap();
            panic!("wmr {args:?} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("safety-{tag}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// A short scenario with kinematic + PD controllers of the given names (no training needed).
fn scenario(name: &str, controllers: &[&str]) -> String {
    let mut s = format!("name = {name:?}\n[simulation]\nduration = 0.2\n");
    for c in controllers {
        s.push_str(&format!("[[controller]]\nkind = \"kinematic_pd\"\nname = {c:?}\n"));
    }
    s
}

#[test]
fn controller_names_equal_after_sanitising_get_distinct_logs() {
    let dir = tmpdir("sanitise");
    let long = "x".repeat(120);
    let (la, lb) = (format!("{long}a"), format!("{long}b"));
    fs::write(dir.join("coll.toml"), scenario("coll", &["ctl.a", "ctl_a", &la, &lb])).unwrap();
    let o = wmr(&["run", "coll.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let files: Vec<String> = names_in(&dir.join("out")).into_iter().filter(|f| f.ends_with(".csv")).collect();
    assert_eq!(files.len(), 4, "one log per controller, none overwritten: {files:?}");
    // Each log holds one whole run: a header and 201 rows (t = 0 … 0.2 s), no interleaving.
    for f in &files {
        let text = fs::read_to_string(dir.join("out").join(f)).unwrap();
        assert_eq!(text.lines().count(), 202, "{f}");
        assert_eq!(text.lines().filter(|l| l.starts_with("t_s,")).count(), 1, "{f}");
    }
}

#[test]
fn controller_names_differing_only_in_case_are_refused_before_any_run() {
    let dir = tmpdir("case");
    fs::write(dir.join("case.toml"), scenario("case", &["NN", "nn"])).unwrap();
    let o = wmr(&["run", "case.toml", "--out", "out"], &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("case.toml") && err.contains("controller[1].name") && err.contains("\"nn\""), "{err}");
    assert!(err.contains("controller[0] \"NN\""), "names the other entry: {err}");
    assert!(!dir.join("out").exists(), "nothing is created before the error");
}

#[test]
fn compare_refuses_log_names_colliding_across_scenarios() {
    let dir = tmpdir("cross");
    fs::write(dir.join("one.toml"), scenario("a", &["b_c"])).unwrap();
    fs::write(dir.join("two.toml"), scenario("a_b", &["c"])).unwrap();
    let o = wmr(&["compare", "one.toml", "two.toml", "--out", "out", "--no-figures", "--quiet"], &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("two.toml") && err.contains("controller[0].name") && err.contains("runs/a_b_c.csv"), "{err}");
    assert!(err.contains("one.toml controller[0] \"b_c\""), "names the first entry: {err}");
    assert!(!dir.join("out").exists(), "nothing is created before the error");
    // Scenario names that collide after sanitising (their figures would share files).
    fs::write(dir.join("three.toml"), scenario("A", &["x"])).unwrap();
    fs::write(dir.join("four.toml"), scenario("a", &["y"])).unwrap();
    let o = wmr(&["compare", "three.toml", "four.toml", "--out", "out", "--no-figures", "--quiet"], &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("four.toml") && err.contains("key `name`") && err.contains("three.toml"), "{err}");
}

#[cfg(unix)]
#[test]
fn train_never_writes_through_a_planted_link() {
    use std::os::unix::fs::symlink;
    let dir = tmpdir("train-link");
    fs::write(dir.join("victim.txt"), "precious").unwrap();
    symlink("victim.txt", dir.join("w.json.tmp")).unwrap();
    let o = wmr(&["train", "--out", "w.json", "--epochs", "1"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.join("victim.txt")).unwrap(), "precious");
    assert!(fs::read_to_string(dir.join("w.json")).unwrap().contains("wmr-nn-weights"));
    // An existing file, or a missing folder, is refused before any training.
    let o = wmr(&["train", "--out", "w.json", "--epochs", "1"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("w.json: exists; use --force"), "{}", stderr(&o));
    let o = wmr(&["train", "--out", "nodir/w.json", "--epochs", "1"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nodir: the output file's folder does not exist"), "{}", stderr(&o));
    // A link at the output path itself is refused, even with --force, before any training.
    symlink("victim.txt", dir.join("v.json")).unwrap();
    let o = wmr(&["train", "--out", "v.json", "--epochs", "1", "--force"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.join("victim.txt")).unwrap(), "precious");
    // A folder at the output path is refused before training, not after.
    fs::create_dir(dir.join("d.json")).unwrap();
    let o = wmr(&["train", "--out", "d.json", "--epochs", "1", "--force"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("folder"), "{}", stderr(&o));
    let left: Vec<String> = names_in(&dir).into_iter().filter(|n| n.ends_with(".tmp") && n != "w.json.tmp").collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[cfg(unix)]
#[test]
fn compare_never_writes_report_figures_or_cache_through_planted_links() {
    use std::os::unix::fs::symlink;
    let dir = tmpdir("compare-link");
    fs::write(dir.join("victim.txt"), "precious").unwrap();
    let text = "name = \"s\"\n[simulation]\nduration = 0.3\n[[controller]]\nkind = \"kinematic_pd\"\n[[controller]]\nkind = \"nn\"\n";
    fs::write(dir.join("s.toml"), text).unwrap();
    fs::create_dir_all(dir.join("out/figures")).unwrap();
    fs::create_dir_all(dir.join("out/runs")).unwrap();
    fs::create_dir_all(dir.join("cache")).unwrap();
    // Every predictable temporary name the report, figures and logs once used.
    for p in [
        "out/report.html.tmp",
        "out/metrics.csv.tmp",
        "out/metrics.json.tmp",
        "out/figures/s_trajectory.svg.tmp",
        "out/figures/s_trajectory.png.tmp",
    ] {
        symlink(dir.join("victim.txt"), dir.join(p)).unwrap();
    }
    let o = wmr(&["compare", "s.toml", "--out", "out", "--force", "--quiet", "--cache", "cache"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.join("victim.txt")).unwrap(), "precious");
    assert!(dir.join("out/report.html").is_file() && !dir.join("out/report.html").is_symlink());
    // The cache's (old, predictable) temporary name of the entry just written, planted before
    // a retrain: not followed either.
    let entry = names_in(&dir.join("cache")).into_iter().find(|n| n.ends_with(".json")).expect("cache entry");
    symlink(dir.join("victim.txt"), dir.join("cache").join(format!("{entry}.tmp"))).unwrap();
    let o = wmr(&["compare", "s.toml", "--out", "out2", "--quiet", "--cache", "cache", "--retrain", "--no-figures"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.join("victim.txt")).unwrap(), "precious");
    // A link at an output path is refused, not followed.
    fs::remove_file(dir.join("out/report.html")).unwrap();
    symlink(dir.join("victim.txt"), dir.join("out/report.html")).unwrap();
    let o = wmr(&["compare", "s.toml", "--out", "out", "--force", "--quiet", "--cache", "cache"], &dir);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(dir.join("victim.txt")).unwrap(), "precious");
}

#[cfg(unix)]
#[test]
fn sweep_refuses_a_planted_partial_file_link() {
    use std::os::unix::fs::symlink;
    let dir = tmpdir("sweep-link");
    fs::write(dir.join("base.toml"), scenario("b", &["pd"])).unwrap();
    fs::write(dir.join("sw.toml"), "base = \"base.toml\"\n[[axis]]\nkey = \"robot.platform_mass\"\nvalues = [10.0, 12.0]\n").unwrap();
    fs::create_dir_all(dir.join("out")).unwrap();
    // The folder of an earlier sweep (wmr's marker), in which a link was planted.
    fs::write(dir.join("out/.wmr-output"), "wmr output folder: written by `wmr sweep`\n").unwrap();
    let outside = dir.join("outside.csv");
    symlink(&outside, dir.join("out/runs.csv.partial")).unwrap();
    let o = wmr(&["sweep", "sw.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("runs.csv.partial") && stderr(&o).contains("symbolic link"), "{}", stderr(&o));
    assert!(!outside.exists(), "the sweep wrote through the link, outside --out");
    assert!(!dir.join("out/runs.csv").exists());
    // Once the link is gone the sweep runs, and its files are plain files.
    fs::remove_file(dir.join("out/runs.csv.partial")).unwrap();
    let o = wmr(&["sweep", "sw.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!dir.join("out/runs.csv").is_symlink() && dir.join("out/runs.csv").is_file());
    // A link at the finished runs file is refused too.
    let _ = fs::remove_file(dir.join("out/runs.csv"));
    symlink(&outside, dir.join("out/runs.csv")).unwrap();
    let o = wmr(&["sweep", "sw.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!outside.exists());
}

#[cfg(unix)]
#[test]
fn output_folder_in_use_by_another_process_is_refused() {
    let dir = tmpdir("busy");
    fs::create_dir_all(dir.join("out")).unwrap();
    // This test process plays the other wmr process: it holds the folder's lock.
    let held = fs::File::open(dir.join("out")).unwrap();
    held.try_lock().unwrap();
    let o = wmr(&["run", "line", "--out", "out", "--force", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("in use by another wmr process"), "{}", stderr(&o));
    assert!(names_in(&dir.join("out")).is_empty(), "nothing was written");
    drop(held);
    let o = wmr(&["run", "line", "--out", "out", "--force", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn concurrent_trains_to_one_file_never_overwrite_each_other() {
    let dir = tmpdir("train-race");
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_wmr"))
            .args(["train", "--out", "w.json", "--epochs", "3"])
            .current_dir(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    for round in 0..3 {
        let _ = fs::remove_file(dir.join("w.json"));
        let (a, b) = (spawn(), spawn());
        let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
        let ok = outs.iter().filter(|o| o.status.success()).count();
        assert_eq!(ok, 1, "round {round}: exactly one may write w.json without --force: {:?}", outs.iter().map(stderr).collect::<Vec<_>>());
        let refused = outs.iter().find(|o| !o.status.success()).unwrap();
        assert_eq!(refused.status.code(), Some(2));
        assert!(stderr(refused).contains("w.json"), "{}", stderr(refused));
        assert!(fs::read_to_string(dir.join("w.json")).unwrap().contains("wmr-nn-weights"));
        let left: Vec<String> = names_in(&dir).into_iter().filter(|n| n.ends_with(".tmp")).collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }
}

#[test]
fn concurrent_compares_share_a_cold_cache() {
    let dir = tmpdir("cache-race");
    let text = "name = \"s\"\n[simulation]\nduration = 0.3\n[[controller]]\nkind = \"nn\"\n";
    fs::write(dir.join("s.toml"), text).unwrap();
    let spawn = |out: &str| {
        Command::new(env!("CARGO_BIN_EXE_wmr"))
            .args(["compare", "s.toml", "--out", out, "--no-figures", "--cache", "cache"])
            .current_dir(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("out_a"), spawn("out_b"));
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    for o in &outs {
        assert_eq!(o.status.code(), Some(0), "{}", stderr(o));
    }
    let trained = outs.iter().filter(|o| stderr(o).contains("NN trained offline")).count();
    assert_eq!(
        trained,
        1,
        "the cache entry is trained once; the other process waits and loads it: {:?}",
        outs.iter().map(stderr).collect::<Vec<_>>()
    );
    let entries: Vec<String> = names_in(&dir.join("cache")).into_iter().filter(|n| n.ends_with(".json")).collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
}

#[cfg(unix)]
#[test]
fn non_regular_input_files_are_refused_without_blocking() {
    let dir = tmpdir("devices");
    let status = Command::new("mkfifo").arg(dir.join("pipe.toml")).status().unwrap();
    assert!(status.success());
    fs::write(dir.join("base.toml"), scenario("b", &["pd"])).unwrap();
    fs::write(dir.join("zero_base.toml"), "base = \"/dev/zero\"\n[[axis]]\nkey = \"robot.platform_mass\"\nvalues = [10.0]\n").unwrap();
    let limit = Duration::from_secs(60);
    let cases: &[(&[&str], &str)] = &[
        (&["run", "/dev/zero", "--out", "o"], "character device"),
        (&["run", "/dev/urandom", "--out", "o"], "character device"),
        (&["run", "pipe.toml", "--out", "o"], "named pipe"),
        (&["compare", "pipe.toml", "--out", "o"], "named pipe"),
        (&["sweep", "/dev/zero", "--out", "o"], "character device"),
        (&["sweep", "zero_base.toml", "--out", "o"], "character device"),
        (&["tune", "/dev/zero", "--out", "o.toml"], "character device"),
        (&["train", "--csv", "/dev/zero", "/dev/zero", "--out", "w.json"], "character device"),
        (&["train", "--settings", "/dev/zero", "--out", "w.json"], "character device"),
        (&["sweep", "merge", "m", "/dev/zero"], "/dev/zero"),
    ];
    for (args, needle) in cases {
        let o = wmr_bounded(args, &dir, limit);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked") && !err.contains("memory allocation"), "{args:?}: {err}");
    }
    for p in ["o", "o.toml", "w.json", "m"] {
        assert!(!dir.join(p).exists(), "{p} was created");
    }
}

#[test]
fn oversized_inputs_are_refused_with_the_limit() {
    let dir = tmpdir("big");
    // A sparse 65 MiB scenario file (zeros): over the 64 MiB limit for TOML inputs.
    let f = fs::File::create(dir.join("big.toml")).unwrap();
    f.set_len(65 << 20).unwrap();
    drop(f);
    let o = wmr(&["run", "big.toml", "--out", "o"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("big.toml") && stderr(&o).contains("64 MiB"), "{}", stderr(&o));
    // A reference CSV with a 2 MiB line: over the 1 MiB line limit.
    let mut csv = String::from("t,x,y\n0,");
    csv.push_str(&"1".repeat(2 << 20));
    fs::write(dir.join("ref.csv"), csv).unwrap();
    fs::write(dir.join("r.toml"), "name = \"r\"\n[reference]\nkind = \"csv\"\npath = \"ref.csv\"\n").unwrap();
    let o = wmr(&["run", "r.toml", "--out", "o"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("ref.csv") && stderr(&o).contains("line longer than 1 MiB"), "{}", stderr(&o));
    // The same for a training log without a single line break.
    fs::write(dir.join("a.csv"), "1".repeat(2 << 20)).unwrap();
    let o = wmr(&["train", "--csv", "a.csv", "a.csv", "--out", "w.json"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("line longer than 1 MiB"), "{}", stderr(&o));
    assert!(!dir.join("o").exists() && !dir.join("w.json").exists());
}

/// Runs `wmr ARGS` in `dir` with a file-size limit of `kib` KiB and SIGXFSZ ignored: writes
/// beyond it fail with EFBIG, as on a full disk.
#[cfg(target_os = "linux")]
fn wmr_with_file_limit(dir: &Path, kib: u64, args: &str) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("trap '' XFSZ; ulimit -f {kib}; exec '{}' {args}", env!("CARGO_BIN_EXE_wmr")))
        .current_dir(dir)
        .output()
        .unwrap()
}

#[cfg(target_os = "linux")]
#[test]
fn failed_writes_leave_no_temporary_or_partial_files() {
    let dir = tmpdir("efbig");
    let left = |out: &str| if dir.join(out).exists() { names_in(&dir.join(out)) } else { Vec::new() };
    // While streaming: the run's 20 s log (~6 MB) cannot be written.
    let o = wmr_with_file_limit(&dir, 256, "run line --out out --quiet");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("line_"), "names the file: {}", stderr(&o));
    assert!(left("out").is_empty(), "half-written or temporary files left: {:?}", left("out"));
    // At the commit: a 0.1 s log (~40 kB) fits in the write buffer, so the disk fills only when
    // the file is flushed to be renamed into place.
    fs::write(dir.join("short.toml"), scenario("short", &["pd"]).replace("duration = 0.2", "duration = 0.1")).unwrap();
    let o = wmr_with_file_limit(&dir, 16, "run short.toml --out out2 --quiet");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(left("out2").is_empty(), "a failed commit left files: {:?}", left("out2"));
    // A folder where the log should go: refused, and no temporary file left beside it.
    fs::create_dir_all(dir.join("out3/short_pd.csv/inside")).unwrap();
    let o = wmr(&["run", "short.toml", "--out", "out3", "--force", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("short_pd.csv") && stderr(&o).contains("folder"), "{}", stderr(&o));
    assert_eq!(left("out3"), ["short_pd.csv"], "a temporary file was left");
}

#[test]
fn refused_merge_creates_no_output_folder() {
    let dir = tmpdir("merge");
    fs::write(dir.join("junk.csv"), "not,a,runs,file\n").unwrap();
    let o = wmr(&["sweep", "merge", "new/merged", "junk.csv"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("junk.csv"), "{}", stderr(&o));
    assert!(!dir.join("new").exists(), "a refused merge left its output folder");
}
