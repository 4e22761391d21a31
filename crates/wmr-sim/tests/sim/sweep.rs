//! Sweeps: determinism across thread counts, shards + merge, resume after an interruption,
//! diverged and invalid points as rows, and clear errors for bad sweep files.

use std::fs;
use std::path::{Path, PathBuf};
use wmr_sim::sweep::{self, merge, partial_path, run_to_file, summarize, RowStatus, RunConfig, Shard, Sweep, SweepError};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("sweep-{tag}"))
}

/// A small but non-trivial sweep: a grid (two axes, one linking two keys) times random draws
/// of three distributions, two seeds, sensor noise (so seeds matter), 1 s runs.
const SWEEP: &str = r#"
seed = 99
seeds = 2
samples = 3
[base]
name = "t"
[base.simulation]
duration = 1.0
[base.initial]
pose = [0.0, -0.3, 0.3]
[[base.disturbance]]
kind = "sensor_noise"
pose_std = [0.001, 0.001, 0.001]
[[base.disturbance]]
kind = "payload"
mass = 2.0

[[axis]]
key = ["controller[1].gains.k4[0]", "controller[1].gains.k4[1]"]
name = "k4"
values = [5.0, 20.0]

[[axis]]
key = "robot.friction.viscous"
values = [0.0, 0.01]

[[axis]]
key = "disturbance[1].mass"
dist = "uniform"
min = 0.5
max = 8.0

[[axis]]
key = "initial.pose[1]"
dist = "normal"
mean = -0.3
std = 0.1

[[axis]]
key = "controller[2].network.hidden"
dist = "log_uniform"
min = 2.0
max = 20.0
"#;

fn sweep() -> Sweep {
    Sweep::parse(SWEEP, "test.toml", Path::new(".")).unwrap()
}

fn run(s: &Sweep, dir: &Path, cfg: RunConfig) -> (PathBuf, sweep::RunReport) {
    let path = dir.join(cfg.shard.file_name());
    let r = run_to_file(s, &path, &cfg, &|_, _| {}).unwrap();
    (path, r)
}

#[test]
fn output_is_byte_identical_with_one_and_two_threads_and_chunk_sizes() {
    let s = sweep();
    assert_eq!(s.points(), 2 * 2 * 3);
    let (d1, d2) = (tmpdir("t1"), tmpdir("t2"));
    let (p1, _) = run(&s, &d1, RunConfig { threads: 1, chunk: 5, ..Default::default() });
    let (p2, _) = run(&s, &d2, RunConfig { threads: 2, chunk: 3, ..Default::default() });
    let (a, b) = (fs::read(&p1).unwrap(), fs::read(&p2).unwrap());
    assert_eq!(a, b, "1 and 2 threads differ");
    let text = String::from_utf8(a).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() as u64, 2 + s.points() * 2 * 3, "provenance + header + points x seeds x controllers");
    assert!(lines[0].starts_with("# wmr-sweep v1 hash=") && lines[0].ends_with("shard=0/1"), "{}", lines[0]);
    assert!(lines[1].starts_with("index,replicate,seed,controller,k4,robot.friction.viscous,disturbance[1].mass,"), "{}", lines[1]);
    assert!(!partial_path(&p1).exists());
    // Random draws: integer axis rounded, seeds differ by replicate, all rows completed.
    let rows: Vec<Vec<String>> = lines[2..].iter().map(|l| sweep::split_csv_line(l)).collect();
    let hidden: Vec<i64> = rows.iter().map(|r| r[8].parse().unwrap()).collect();
    assert!(hidden.iter().all(|h| (2..=20).contains(h)), "{hidden:?}");
    assert_ne!(rows[0][2], rows[3][2], "replicates share a seed");
    assert!(rows.iter().all(|r| r[9] == "completed"), "{:?}", rows.iter().map(|r| &r[9]).collect::<Vec<_>>());
}

#[test]
fn three_shards_merged_equal_the_unsharded_file() {
    let s = sweep();
    let d = tmpdir("shards");
    let (whole, _) = run(&s, &d, RunConfig { threads: 2, ..Default::default() });
    let mut files = Vec::new();
    for i in [2, 0, 1] {
        let (p, r) = run(&s, &d, RunConfig { shard: Shard { index: i, count: 3 }, threads: 1, chunk: 2, ..Default::default() });
        assert_eq!(r.points, 4);
        files.push(p);
    }
    let out = d.join("merged.csv");
    merge(&out, &files).unwrap();
    assert_eq!(fs::read(&out).unwrap(), fs::read(&whole).unwrap(), "merged shards differ from the unsharded run");
    // Summaries agree too, and count every run.
    let (a, b) = (summarize(&out).unwrap(), summarize(&whole).unwrap());
    assert_eq!((a.to_csv(), a.to_json()), (b.to_csv(), b.to_json()));
    assert_eq!(a.controllers.len(), 3);
    for c in &a.controllers {
        assert_eq!(c.completed + c.diverged + c.invalid, s.points() * 2);
    }
    // A missing or duplicated shard is refused.
    assert!(matches!(merge(&d.join("x.csv"), &files[..2]), Err(SweepError::Conflict { .. })));
    assert!(matches!(merge(&d.join("x.csv"), &[files[0].clone(), files[0].clone(), files[1].clone()]), Err(SweepError::Conflict { .. })));
    assert!(!d.join("x.csv").exists());
}

#[test]
fn interrupted_sweep_resumes_to_the_same_file_without_redoing_points() {
    let s = sweep();
    let d = tmpdir("resume");
    let (whole, _) = run(&s, &d, RunConfig::default());
    let full = fs::read(&whole).unwrap();
    let text = String::from_utf8(full.clone()).unwrap();
    let line_ends: Vec<usize> = text.match_indices('\n').map(|(i, _)| i + 1).collect();
    let rpp = s.rows_per_point() as usize;
    // Cut points: inside the provenance line, after the header, mid-line, on a line boundary in
    // the middle of a point, on a point boundary, and just before the end.
    let after_point = |k: usize| line_ends[1 + k * rpp];
    let cuts = [
        (10, 0),
        (line_ends[1], 0),
        (after_point(2) + 7, 2),
        (after_point(3) + (line_ends[2 + 3 * rpp] - after_point(3)), 3),
        (after_point(5), 5),
        (full.len() - 1, s.points() as usize - 1),
    ];
    for (cut, done) in cuts {
        let dir = tmpdir(&format!("resume-{cut}"));
        let path = dir.join("runs.csv");
        fs::write(partial_path(&path), &full[..cut]).unwrap();
        let r = run_to_file(&s, &path, &RunConfig { threads: 2, chunk: 4, ..Default::default() }, &|_, _| {}).unwrap();
        assert_eq!(r.already_done, done as u64, "cut at byte {cut}");
        assert_eq!(fs::read(&path).unwrap(), full, "cut at byte {cut}: resumed file differs");
        assert!(!partial_path(&path).exists());
        // Running again finds it complete and does nothing.
        let again = run_to_file(&s, &path, &RunConfig::default(), &|_, _| {}).unwrap();
        assert!(again.was_complete);
    }
}

#[test]
fn a_partial_file_of_another_sweep_is_refused() {
    let s = sweep();
    let d = tmpdir("conflict");
    let path = d.join("runs.csv");
    let other = Sweep::parse(&SWEEP.replace("seed = 99", "seed = 100"), "test.toml", Path::new(".")).unwrap();
    assert_ne!(s.hash(), other.hash());
    fs::write(partial_path(&path), format!("{}\n{}\n", other.provenance(Shard::ALL), other.header())).unwrap();
    let e = run_to_file(&s, &path, &RunConfig::default(), &|_, _| {}).unwrap_err();
    assert!(matches!(e, SweepError::Conflict { .. }), "{e}");
    assert!(e.to_string().contains("--force"), "{e}");
    // --force (restart) starts over.
    run_to_file(&s, &path, &RunConfig { restart: true, ..Default::default() }, &|_, _| {}).unwrap();
    assert!(path.exists());
    // A complete file of another sweep is refused as well.
    let e = run_to_file(&other, &path, &RunConfig::default(), &|_, _| {}).unwrap_err();
    assert!(matches!(e, SweepError::Conflict { .. }), "{e}");
}

#[test]
fn diverged_and_invalid_points_are_rows_and_the_sweep_completes() {
    // max_speed below the reference speed: the robot diverges once it speeds up; a negative
    // mass is invalid. The middle value runs normally.
    let text = r#"
base = "line"
controllers = ["computed_torque"]
[[axis]]
key = "simulation.max_speed"
values = [0.2, 50.0]
[[axis]]
key = "robot.platform_mass"
values = [17.0, -1.0]
[[axis]]
key = "simulation.duration"
values = [2.0]
"#;
    let s = Sweep::parse(text, "div.toml", Path::new(".")).unwrap();
    let d = tmpdir("div");
    let (p, _) = run(&s, &d, RunConfig::default());
    let text = fs::read_to_string(&p).unwrap();
    let rows: Vec<Vec<String>> = text.lines().skip(2).map(sweep::split_csv_line).collect();
    assert_eq!(rows.len(), 4);
    let status: Vec<&str> = rows.iter().map(|r| r[7].as_str()).collect();
    assert_eq!(status, ["diverged", "invalid", "completed", "invalid"]);
    let msg = |r: &Vec<String>| r.last().unwrap().clone();
    assert!(msg(&rows[0]).contains("max_speed") && msg(&rows[0]).contains("diverged at t ="), "{}", msg(&rows[0]));
    assert!(!rows[0][9].is_empty(), "a diverged run keeps the metrics up to the divergence");
    assert!(msg(&rows[1]).contains("robot.platform_mass") && msg(&rows[1]).contains("-1"), "{}", msg(&rows[1]));
    assert!(rows[1][8..rows[1].len() - 1].iter().all(|f| f.is_empty()), "an invalid point has no metrics");
    assert!(msg(&rows[2]).is_empty());
    let sum = summarize(&p).unwrap();
    let c = &sum.controllers[0];
    assert_eq!((c.completed, c.diverged, c.invalid), (1, 1, 2));
    assert_eq!(c.metrics.iter().find(|(m, _)| m == "pos_rms_m").unwrap().1.n, 1, "statistics over completed runs only");
    assert_eq!(RowStatus::from_label("diverged"), Some(RowStatus::Diverged));
}

#[test]
fn point_parameters_depend_only_on_the_index() {
    let s = sweep();
    let again = sweep();
    for i in (0..s.points()).rev() {
        assert_eq!(s.point(i), again.point(i));
    }
    // Grid layout: cell = i / samples, last grid axis fastest.
    let k4 = |i| s.point(i)[0].as_float().unwrap();
    let visc = |i| s.point(i)[1].as_float().unwrap();
    assert_eq!((k4(0), visc(0), k4(3), visc(3), k4(6)), (5.0, 0.0, 5.0, 0.01, 20.0));
    // Random draws differ between points, but not with common random numbers across cells.
    assert_ne!(s.point(0)[2], s.point(3)[2]);
    let crn = Sweep::parse(&format!("common_random_numbers = true\n{SWEEP}"), "t.toml", Path::new(".")).unwrap();
    assert_eq!(crn.point(0)[2], crn.point(3)[2]);
    assert_eq!(crn.run_seed(1, 1), crn.run_seed(4, 1));
    assert_ne!(crn.point(0)[2], crn.point(1)[2]);
    assert_ne!(crn.hash(), s.hash());
}

/// `(case, sweep text, substrings the message must contain)`.
const BAD: &[(&str, &str, &[&str])] = &[
    ("unknown top-level key", "base='line'\nsamplez=3\n", &["samplez", "expected"]),
    ("unknown axis field", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nvalue=[1.0]\n", &["value", "values"]),
    ("missing base", "[[axis]]\nkey='robot.platform_mass'\nvalues=[1.0]\n", &["base"]),
    ("unknown base", "base='nope'\n", &["nope", "built-in"]),
    ("typo in scenario key", "base='line'\n[[axis]]\nkey='robot.platform_mas'\nvalues=[17.0]\n", &["axis[0]", "robot.platform_mas", "platform_mass"]),
    ("wrong value type", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nvalues=['heavy']\n", &["axis[0].values[0]", "heavy"]),
    ("index out of range", "base='line'\n[[axis]]\nkey='controller[5].gains.kp'\nvalues=[1.0]\n", &["axis[0].key", "controller[5]", "index 5", "3 entries"]),
    ("index into a table", "base='line'\n[[axis]]\nkey='robot[0]'\nvalues=[1.0]\n", &["axis[0].key", "robot", "not an array"]),
    ("bad key syntax", "base='line'\n[[axis]]\nkey='robot..mass'\nvalues=[1.0]\n", &["axis[0].key", "robot..mass"]),
    ("values and dist", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nvalues=[1.0]\ndist='uniform'\n", &["axis[0].dist", "not both"]),
    ("neither values nor dist", "base='line'\n[[axis]]\nkey='robot.platform_mass'\n", &["axis[0].values", "dist"]),
    ("unknown distribution", "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='cauchy'\n", &["axis[0].dist", "cauchy", "log_uniform"]),
    ("uniform without max", "base='line'\nsamples=2\n[[axis]]\nkey='robot.platform_mass'\ndist='uniform'\nmin=1.0\n", &["axis[0].max"]),
    ("min above max", "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='uniform'\nmin=5.0\nmax=1.0\n", &["axis[0].max", "> min"]),
    ("log-uniform from zero", "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='log_uniform'\nmin=0.0\nmax=1.0\n", &["axis[0].min", "> 0"]),
    ("normal negative std", "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='normal'\nmean=17.0\nstd=-1.0\n", &["axis[0].std", ">= 0"]),
    ("normal with min", "base='line'\n[[axis]]\nkey='robot.platform_mass'\ndist='normal'\nmean=17.0\nstd=1.0\nmin=0.0\n", &["axis[0].min"]),
    ("empty grid", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nvalues=[]\n", &["axis[0].values", "at least one"]),
    ("zero seeds", "base='line'\nseeds=0\n", &["seeds", "1..="]),
    ("samples without random axis", "base='line'\nsamples=5\n", &["samples", "random"]),
    ("seed axis with seeds", "base='line'\nseeds=2\n[[axis]]\nkey='simulation.seed'\nvalues=[1, 2]\n", &["axis[0].key", "simulation.seed"]),
    ("unknown controller", "base='line'\ncontrollers=['pid']\n", &["controllers[0]", "pid", "computed_torque"]),
    ("duplicate column", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nvalues=[1.0]\n[[axis]]\nkey='robot.wheel_mass'\nname='robot.platform_mass'\nvalues=[1.0]\n", &["axis[1].name"]),
    ("reserved column", "base='line'\n[[axis]]\nkey='robot.platform_mass'\nname='status'\nvalues=[1.0]\n", &["axis[0].name", "status"]),
    ("key not a string", "base='line'\n[[axis]]\nkey=3\nvalues=[1.0]\n", &["axis[0].key", "3"]),
    ("invalid base", "[base]\nname='b'\n[base.robot]\nplatform_mass=-2.0\n", &["robot.platform_mass", "-2"]),
    ("malformed toml", "base='line'\n[[axis]\n", &["bad.toml:2"]),
];

#[test]
fn bad_sweep_files_name_the_key_value_and_expectation() {
    for (case, text, needles) in BAD {
        let e = match Sweep::parse(text, "bad.toml", Path::new(".")) {
            Ok(_) => panic!("{case}: accepted"),
            Err(e) => e.to_string(),
        };
        for n in *needles {
            assert!(e.contains(n), "{case}: message lacks {n:?}: {e}");
        }
    }
}
