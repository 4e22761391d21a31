//! `wmr compare` end to end, divergence as a result, safe output under hostile names, kills.

use crate::{files_under, wmr};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("study-cli-{tag}"))
}

/// The main job: the built-in study writes the report, every figure (SVG and PNG), per-run
/// CSVs and the metrics as CSV and JSON, and prints the table and the verdicts; its outcomes do
/// not depend on the master seed. (One test, so that the default study runs once in the suite.)
/// It runs the main job twice (about a minute on two cores), so the README's test command skips
/// it; `.ci/run` runs it: `cargo test --release -p wmr-cli --test cli -- --ignored`.
#[test]
#[ignore = "the main job, twice (about 1 min): .ci/run runs it with --ignored"]
fn compare_on_builtin_defaults_writes_everything() {
    let dir = tmpdir("compare");
    let o = wmr(&["compare", "--out", "out", "--cache", "cache"], &dir);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("out");
    assert!(out.join("report.html").is_file());
    for s in ["study_line", "study_eight", "study_disturbed"] {
        let library = wmr_sim::kinds::LIBRARY_KINDS;
        for c in ["kinematic_pd", "computed_torque", "nn"].into_iter().chain(library) {
            assert!(out.join(format!("runs/{s}_{c}.csv")).is_file(), "{s}_{c}.csv");
            assert!(stdout.lines().any(|l| l.starts_with(s) && l.contains(c) && l.contains("completed")), "table lacks {s} {c}:\n{stdout}");
        }
        for f in ["trajectory", "velocity_errors", "posture_errors", "nn_weights", "torques", "lyapunov"] {
            for ext in ["svg", "png"] {
                assert!(out.join(format!("figures/{s}_{f}.{ext}")).is_file(), "{s}_{f}.{ext}");
            }
        }
        // Each library tracker has its own figure of its signals.
        for c in library {
            assert!(out.join(format!("figures/{s}_signals_{c}.png")).is_file(), "{s}_signals_{c}.png");
        }
    }
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 10, "{csv}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().map(Vec::len), Some(3 * 10));
    assert!(json[0]["metrics"]["pos_rms_m"].is_number());
    // Claim 1 as written and its extension, claim 2 (untrained, trained on the nominal robot),
    // claim 3 (online gain tuning, on the trajectory population), each with one of the three
    // outcomes, in verdicts.json with their evidence and setup.
    let verdicts: Vec<&str> = stdout.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(verdicts.len(), 6, "{stdout}");
    assert!(verdicts.iter().all(|l| ["[REPRODUCED]", "[REFUTED]", "[INCONCLUSIVE]"].iter().any(|w| l.starts_with(w))), "{verdicts:?}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("verdicts.json")).unwrap()).unwrap();
    let v = v.as_array().unwrap();
    let ids: Vec<&str> = v.iter().map(|x| x["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["claim_1", "claim_1_extension", "claim_2_untrained", "claim_2_other_robot", "claim_3a", "claim_3b"]);
    for x in v {
        assert!(["reproduced", "refuted", "inconclusive"].contains(&x["outcome"].as_str().unwrap()), "{x}");
        assert!(x["claim"].is_string() && x["setup"].as_str().unwrap().contains("replicates"), "{x}");
        let c = &x["evidence"]["comparisons"][0];
        for k in ["subject", "opponent", "margin", "outcome"] {
            assert!(!c[k].is_null(), "{k} missing in {c}");
        }
        for k in ["n", "mean_a", "mean_b", "low", "high", "confidence"] {
            assert!(c["interval"][k].is_number(), "{k} missing in {c}");
        }
        for k in ["replicates", "subject_completed", "opponent_completed", "subject_only_failed", "opponent_only_failed"] {
            assert!(c["completion"][k].is_number(), "completion.{k} missing in {c}");
        }
        // The scope of the inference: what was drawn and what was fixed.
        let setup = x["setup"].as_str().unwrap();
        assert!(setup.contains("Scope:") && setup.contains("platform_mass") && setup.contains("fixed"), "{setup}");
        // Claim 3's replicates are the 32 trajectories of the built-in set.
        let claim3 = x["id"].as_str().unwrap().starts_with("claim_3");
        assert_eq!(x["evidence"]["replicates"], if claim3 { 32 } else { 20 });
    }
    // Claim 3 per reference family, and every trajectory's three rows in trajectories.csv.
    for k in [4, 5] {
        let fams: Vec<&str> = v[k]["evidence"]["comparisons"].as_array().unwrap().iter().map(|c| c["scenario"].as_str().unwrap()).collect();
        assert_eq!(fams, ["trajectories: line", "trajectories: circle", "trajectories: figure_eight", "trajectories: waypoints"]);
    }
    assert_eq!(std::fs::read_to_string(out.join("trajectories.csv")).unwrap().lines().count(), 1 + 32 * 3);
    // Claim 1 as written compares the NN with computed torque; the extension with every other
    // controller, the identified-model CT included.
    let opponents = |k: usize| -> Vec<&str> {
        v[k]["evidence"]["comparisons"].as_array().unwrap().iter().map(|c| c["opponent"].as_str().unwrap()).collect()
    };
    assert_eq!(opponents(0), ["computed_torque"; 3]);
    let c1 = opponents(1);
    assert!(c1.contains(&"kinematic_pd") && c1.contains(&"mpc") && c1.contains(&"computed_torque_identified"), "{c1:?}");
    // A population of robots: the replicates of the line differ after the transient by far more
    // than start-pose jitter would (which left them within 1e-13 m of each other).
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("statistics.json")).unwrap()).unwrap();
    let line_ct = stats
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["scenario"] == "study_line" && r["controller"] == "computed_torque" && r["metric"] == "pos_rms_after_transient_m")
        .unwrap_or_else(|| panic!("no study_line computed_torque row in statistics.json"));
    assert!(line_ct["stats"]["std"].as_f64().unwrap() > 1e-4, "{line_ct}");
    // The population: every replicate of every row, statistics, the gain sweeps and their figures.
    let rep = std::fs::read_to_string(out.join("replicates.csv")).unwrap();
    assert_eq!(rep.lines().count(), 1 + 3 * 20 * (10 + 7), "replicates.csv rows");
    for f in ["statistics.csv", "statistics.json", "differences.csv", "pareto.csv", "figures/pareto.svg", "figures/pareto.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for s in ["study_line", "study_eight", "study_disturbed"] {
        assert!(out.join(format!("figures/{s}_boxplots.svg")).is_file(), "{s} box plots");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("study_disturbed") && !html.contains("http://") && !html.contains("https://"), "report must be self-contained");

    // Another master seed gives the same outcome for every claim, and the replicates really
    // differ. (The gain sweeps do not enter the outcomes: left out to halve the second run.)
    let o = wmr(
        &[
            "compare",
            "--seed",
            "2",
            "--sweep-replicates",
            "0",
            "--no-figures",
            "--logs",
            "none",
            "-q",
            "--out",
            "seed2",
            "--cache",
            "cache",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let w: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("seed2/verdicts.json")).unwrap()).unwrap();
    let w = w.as_array().unwrap();
    assert_eq!(v.len(), w.len());
    let (mut agree, mut all) = (0, 0);
    for (x, y) in v.iter().zip(w) {
        assert_eq!(x["outcome"], y["outcome"], "{}: {} vs {}", x["id"], x["evidence"]["summary"], y["evidence"]["summary"]);
        let (cx, cy) = (x["evidence"]["comparisons"].as_array().unwrap(), y["evidence"]["comparisons"].as_array().unwrap());
        assert_eq!(cx.len(), cy.len());
        agree += cx.iter().zip(cy).filter(|(a, b)| a["outcome"] == b["outcome"]).count();
        all += cx.len();
    }
    assert!(agree * 10 >= all * 9, "only {agree} of {all} comparisons agree between seeds");
    // The replicate seeds (third column) are drawn from the master seed.
    let seeds = |file: &str| -> Vec<String> {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        text.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().to_string()).collect()
    };
    let (s1, s2) = (seeds("out/replicates.csv"), seeds("seed2/replicates.csv"));
    assert_eq!(s1.len(), s2.len());
    assert!(s1.iter().zip(&s2).all(|(a, b)| a != b), "the master seed must change every replicate's draws");
}

/// Absurd gains make a run diverge: the status says when and why, the exit code is 1, the
/// partial CSV is kept and marked, and the other controller of the same comparison finishes.
#[test]
fn divergence_is_a_result_not_a_crash() {
    let dir = tmpdir("diverge");
    std::fs::write(
        dir.join("absurd.toml"),
        "name = 'absurd'\n[simulation]\nduration = 5.0\n[initial]\npose = [0.0, -0.5, 0.0]\n\
         [[controller]]\nkind = 'computed_torque'\nname = 'wild'\n[controller.gains]\nk4 = [1e7, 1e7]\n\
         [[controller]]\nkind = 'kinematic_pd'\n",
    )
    .unwrap();
    let o = wmr(&["compare", "absurd.toml", "--out", "out", "--no-figures"], &dir);
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(stderr.contains("wild") && stderr.contains("diverged at t ="), "{stderr}");
    assert!(stdout.contains("diverged at t ="), "table must show the status: {stdout}");
    let csv = std::fs::read_to_string(dir.join("out/runs/absurd_wild.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    assert!(last.starts_with("# status: diverged at t = "), "{last}");
    assert!(csv.lines().count() > 2, "partial log kept");
    let other = std::fs::read_to_string(dir.join("out/runs/absurd_kinematic_pd.csv")).unwrap();
    assert!(other.lines().last().unwrap().starts_with("5.0,"), "the other controller did not finish");
    // `wmr run` reports the same with exit code 1.
    let o = wmr(&["run", "absurd.toml", "--out", "out_run", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(1));
}

/// Names from scenario files cannot escape the output folder, and text from them is escaped
/// in the report.
#[test]
fn hostile_names_are_sanitised_and_escaped() {
    let dir = tmpdir("hostile");
    std::fs::create_dir_all(dir.join("work")).unwrap();
    std::fs::write(
        dir.join("work/evil.toml"),
        "name = '<script>alert(1)</script>'\ndescription = '<img src=x onerror=alert(2)>'\n[simulation]\nduration = 1.0\n\
         [[controller]]\nkind = 'kinematic_pd'\nname = '../../x'\n[[controller]]\nkind = 'computed_torque'\nname = '/etc/passwd'\n",
    )
    .unwrap();
    let o = wmr(&["compare", "evil.toml", "--out", "out"], &dir.join("work"));
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    // Nothing was written outside work/out (dir holds only work/).
    let outside: Vec<PathBuf> =
        files_under(&dir).into_iter().filter(|p| !p.starts_with(dir.join("work/out")) && !p.ends_with("work/evil.toml")).collect();
    assert!(outside.is_empty(), "written outside the output folder: {outside:?}");
    let html = std::fs::read_to_string(dir.join("work/out/report.html")).unwrap();
    assert!(!html.contains("<script>alert(1)</script>") && html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(!html.contains("<img src=x"));
    for p in files_under(&dir.join("work/out")) {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        assert!(name.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)), "odd file name {name}");
    }
}

/// Killing `wmr run` mid-write leaves no file under a final name.
#[test]
fn killed_run_leaves_no_file_under_the_final_name() {
    let dir = tmpdir("kill");
    std::fs::write(dir.join("long.toml"), "name = 'long'\n[simulation]\nduration = 2000.0\n[[controller]]\nkind = 'computed_torque'\n")
        .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmr"))
        .args(["run", "long.toml", "--out", "out", "--quiet"])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until it is writing (its temporary file in the staging folder has grown), then kill it.
    let staging = || {
        std::fs::read_dir(&*dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.file_name().unwrap().to_string_lossy().starts_with(".out.wmr-new-"))
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    loop {
        let size: u64 = staging()
            .and_then(|s| std::fs::read_dir(s).ok())
            .map(|d| d.flatten().filter_map(|e| e.metadata().ok()).map(|m| m.len()).sum())
            .unwrap_or(0);
        if size > 100_000 || std::time::Instant::now() > deadline {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // The folder lands whole or not at all: nothing under the final name, a hidden folder beside.
    assert!(!dir.join("out").exists(), "a half-written output is under the final name");
    let staged = staging().expect("the run was not writing when killed");
    let names: Vec<String> = std::fs::read_dir(staged).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| n.starts_with('.')), "{names:?}");
    assert!(names.iter().any(|n| n.ends_with(".tmp")), "the run was not writing when killed: {names:?}");
}

#[test]
fn oversized_log_is_refused_with_an_estimate() {
    let dir = tmpdir("size");
    std::fs::write(dir.join("big.toml"), "name = 'big'\n[simulation]\nduration = 1e9\n").unwrap();
    let o = wmr(&["run", "big.toml", "--out", "out"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("simulation.duration") && err.contains("GB") && err.contains("log_every"), "{err}");
    assert!(!dir.join("out").exists());
}

/// Same scenarios and seeds give the same bytes whatever the thread count.
#[test]
fn compare_output_is_identical_on_1_and_2_threads() {
    let dir = tmpdir("threads");
    std::fs::write(
        dir.join("noisy.toml"),
        "name = 'noisy'\n[simulation]\nduration = 3.0\n[[disturbance]]\nkind = 'sensor_noise'\npose_std = [0.01, 0.01, 0.01]\n\
         [[disturbance]]\nkind = 'torque_noise'\nstd = [0.2, 0.2]\nbandwidth = 3.0\n",
    )
    .unwrap();
    let run = |threads: &str, out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_wmr"))
            .args(["compare", "noisy.toml", "circle", "--out", out, "--no-figures", "--quiet", "--cache", "cache"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run("1", "one");
    run("2", "two");
    let (a, b) = (files_under(&dir.join("one")), files_under(&dir.join("two")));
    assert_eq!(a.len(), b.len());
    assert!(a.len() >= 8);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap(), "{} differs from {}", x.display(), y.display());
    }
}

/// A trajectory set of one's own (`--trajectories`): claim 3 is decided on it, next to named
/// scenarios, with the same bytes on 1 and 2 threads; a bad set is refused before anything runs,
/// naming the file and the key.
#[test]
#[ignore = "two studies with 4 trajectories' tuning (about 5 s): .ci/run runs it with --ignored"]
fn compare_decides_claim_3_on_a_trajectory_set_of_ones_own() {
    let dir = tmpdir("claim3");
    std::fs::write(
        dir.join("set.toml"),
        "scenario = 'study_trajectories'\nstart_offset = [0.2, 0.2, 0.3]\n\
         [[trajectory]]\nname = 'east'\nreference = { kind = 'line', heading = 0.0, speed = 0.5 }\n\
         [[trajectory]]\nname = 'north'\nreference = { kind = 'line', heading = 1.5708, speed = 0.4 }\n\
         [[trajectory]]\nname = 'round'\nreference = { kind = 'circle', radius = 2.0, speed = 0.5 }\n\
         [[trajectory]]\nname = 'round_cw'\nreference = { kind = 'circle', radius = 3.0, speed = 0.4, clockwise = true }\n",
    )
    .unwrap();
    let run = |threads: &str, out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_wmr"))
            .args(["compare", "line", "--replicates", "2", "--sweep-replicates", "0", "--no-extra-rows", "--no-figures"])
            .args(["--logs", "none", "--trajectories", "set.toml", "--out", out, "--cache", "cache"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let stdout = run("1", "one");
    run("2", "two");
    assert!(stdout.contains("claim 3: 4 trajectories") && stdout.contains("offline tuning"), "{stdout}");
    for f in ["verdicts.json", "trajectories.csv"] {
        assert_eq!(std::fs::read(dir.join("one").join(f)).unwrap(), std::fs::read(dir.join("two").join(f)).unwrap(), "{f}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("one/verdicts.json")).unwrap()).unwrap();
    let c3: Vec<&serde_json::Value> = v.as_array().unwrap().iter().filter(|x| x["id"].as_str().unwrap().starts_with("claim_3")).collect();
    assert_eq!(c3.len(), 2);
    for x in c3 {
        let fams: Vec<&str> = x["evidence"]["comparisons"].as_array().unwrap().iter().map(|c| c["scenario"].as_str().unwrap()).collect();
        assert_eq!(fams, ["trajectories: line", "trajectories: circle"]);
        assert_eq!(x["evidence"]["replicates"], 4);
    }
    let csv = std::fs::read_to_string(dir.join("one/trajectories.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 3, "{csv}");
    // The tuned row ran with the gains the tuner found, inside the box, after its 40 runs at most.
    for l in csv.lines().filter(|l| l.contains(",computed_torque_tuned,")) {
        let f: Vec<&str> = l.split(',').collect();
        let runs: usize = f[14].parse().unwrap();
        assert!((5..=40).contains(&runs), "{l}");
        let kx: f64 = f[9].parse().unwrap();
        assert!((0.5..=10.0).contains(&kx), "{l}");
    }
    // A bad set: the file, the key, the value, what was expected; nothing written.
    std::fs::write(
        dir.join("bad.toml"),
        "scenario = 'study_trajectories'\nstart_offset = [0.2, -0.2, 0.3]\n[[trajectory]]\nname = 'a'\nreference = { kind = 'line' }\n",
    )
    .unwrap();
    let o = wmr(&["compare", "--trajectories", "bad.toml", "--out", "bad_out"], &dir);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.toml") && stderr.contains("start_offset[1]") && stderr.contains("-0.2"), "{stderr}");
    assert!(!dir.join("bad_out").exists());
}

/// The report's header and title are generated from the scenarios and controllers as run: with
/// the model made exact the header says so, and without an NN the title does not name one.
#[test]
fn report_header_follows_the_setup() {
    let dir = tmpdir("header");
    let body = "[simulation]\nduration = 6.0\n[robot]\nplatform_mass = 25.0\n[initial]\npose = [0.0, -0.3, 0.0]\n\
                [[controller]]\nkind = 'kinematic_pd'\n[[controller]]\nkind = 'computed_torque'\n";
    std::fs::write(dir.join("wrong.toml"), format!("name = 'wrong'\n{body}[model]\nplatform_mass = 17.0\n")).unwrap();
    std::fs::write(dir.join("exact.toml"), format!("name = 'exact'\n{body}")).unwrap();
    let html = |file: &str| {
        let out = format!("out_{file}");
        let o = wmr(&["compare", &format!("{file}.toml"), "--out", &out, "--replicates", "2", "--sweep-replicates", "0", "-q"], &dir);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(dir.join(out).join("report.html")).unwrap()
    };
    let wrong = html("wrong");
    assert!(wrong.contains("wrong (model error: platform_mass 25 kg (model 17)"), "header lacks the model error");
    assert!(!wrong.contains("exact model"));
    let exact = html("exact");
    assert!(exact.contains("exact (exact model"), "header lacks the exact model");
    assert!(!exact.contains("exact (model error") && !exact.contains("differs from the controllers"), "the header claims a model error");
    for h in [&wrong, &exact] {
        let title = &h[h.find("<title>").unwrap()..h.find("</title>").unwrap()];
        assert!(title.contains("kinematic + PD vs backstepping CT") && !title.contains("NN"), "{title}");
    }
}

/// The population's files are the same bytes whatever the thread count.
#[test]
fn population_files_do_not_depend_on_threads() {
    let dir = tmpdir("population-threads");
    std::fs::write(
        dir.join("short.toml"),
        "name = 'short'\n[simulation]\nduration = 4.0\n[robot]\nplatform_mass = 22.0\n[model]\nplatform_mass = 17.0\n\
         [initial]\npose = [0.0, -0.3, 0.2]\n[[disturbance]]\nkind = 'torque_noise'\nstd = [0.2, 0.2]\nbandwidth = 5.0\n\
         [[controller]]\nkind = 'kinematic_pd'\n[[controller]]\nkind = 'computed_torque'\n",
    )
    .unwrap();
    let files = |threads: &str| {
        let out = format!("out{threads}");
        let o = Command::new(env!("CARGO_BIN_EXE_wmr"))
            .args(["compare", "short.toml", "--out", &out, "--replicates", "6", "--sweep-replicates", "2", "--no-figures", "-q"])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        ["replicates.csv", "statistics.csv", "pareto.csv", "verdicts.json"].map(|f| std::fs::read(dir.join(&out).join(f)).unwrap())
    };
    let (one, two) = (files("1"), files("2"));
    assert!(one == two, "outputs differ between 1 and 2 threads");
    let rep = String::from_utf8(one[0].clone()).unwrap();
    // kinematic_pd, computed_torque and computed torque with the identified model.
    assert_eq!(rep.lines().count(), 1 + 6 * 3);
    // The replicates differ from each other (noise seed and start pose are drawn).
    let seeds: std::collections::HashSet<&str> = rep.lines().skip(1).map(|l| l.split(',').nth(2).unwrap()).collect();
    assert_eq!(seeds.len(), 6);
}
