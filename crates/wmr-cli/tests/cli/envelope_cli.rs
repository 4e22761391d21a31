//! `wmr envelope` end to end: its files, a variant's edits taking effect, bad variants files,
//! and the same bytes with one and two worker threads; `wmr tables`. The two tests that run
//! studies are `#[ignore]`d to keep the README's test command inside its budget; `.ci/run` runs
//! them (`cargo test --release -p wmr-cli --test cli -- --ignored`). Small (a 3 s scenario, 2
//! replicates, two variants): a few seconds. The default envelope (six variants of the three study scenarios,
//! 20 replicates) is run by `.ci/run`, whose `wmr tables --check` compares it with docs/study.md.

use crate::{files_under, wmr};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("envelope-cli-{tag}"))
}

/// A short scenario with the study's kind of model error (payload and friction unmodelled) and
/// the seed's three controllers.
const TINY: &str = r#"name = "tiny"
[simulation]
duration = 3.0
plant_step = 0.001
control_period = 0.001
[robot]
platform_mass = 25.0
[robot.friction]
viscous = 0.04
coulomb = 0.15
[model]
platform_mass = 17.0
[model.friction]
viscous = 0.0
coulomb = 0.0
[initial]
pose = [0.0, -0.5, 0.5236]
[reference]
kind = "line"
speed = 0.5
[[controller]]
kind = "kinematic_pd"
[[controller]]
kind = "computed_torque"
[[controller]]
kind = "nn"
"#;

fn read(p: &std::path::Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
#[ignore = "runs small envelopes (a few seconds): .ci/run runs it with --ignored"]
fn envelope_writes_its_files_applies_the_edits_and_is_the_same_with_any_thread_count() {
    let dir = tmpdir("small");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let run = |out: &str, threads: &str| {
        let args = [
            "envelope",
            "tiny.toml",
            "--replicates",
            "2",
            "--sweep-replicates",
            "0",
            "--variant",
            "default",
            "--variant",
            "exact_model",
            "--out",
            out,
            "--cache",
            "cache",
            "-j",
            threads,
        ];
        let o = wmr(&args, &dir);
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert_eq!(o.status.code(), Some(0), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
        stdout
    };
    let stdout = run("one", "1");
    let out = dir.join("one");
    for f in ["envelope.csv", "envelope.json", "envelope.html", "figures/envelope.svg", "figures/envelope.png", "verdicts/default.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // The terminal table: a header with the claims, one line per variant.
    assert!(stdout.lines().any(|l| l.starts_with("variant") && l.contains("claim_1")), "{stdout}");
    assert!(stdout.lines().any(|l| l.starts_with("exact_model")), "{stdout}");

    let csv = read(&out.join("envelope.csv"));
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(wmr_sim::envelope::CSV_HEADER));
    let rows: Vec<&str> = lines.collect();
    let per = |v: &str| rows.iter().filter(|l| l.starts_with(&format!("{v},"))).count();
    assert!(per("default") >= 3 && per("default") == per("exact_model") && rows.len() == 2 * per("default"), "{csv}");
    assert!(rows.iter().any(|l| l.starts_with("exact_model,unset model,")), "{csv}");

    // The edit took effect: the scenario under `exact_model` has no model error, and the
    // verdicts' setup and the claim about model error say so.
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("envelope.json"))).unwrap();
    let variants = json["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 2);
    assert!(variants[0]["setup"].as_str().unwrap().contains("model error: platform_mass 25"), "{}", variants[0]);
    assert!(variants[1]["setup"].as_str().unwrap().contains("exact model"), "{}", variants[1]);
    assert_eq!(variants[1]["edits"][0]["op"], "unset");
    let v: serde_json::Value = serde_json::from_str(&read(&out.join("verdicts/exact_model.json"))).unwrap();
    assert!(v[0]["setup"].as_str().unwrap().contains("exact model"), "{v}");
    let json_rows = json["rows"].as_array().unwrap();
    assert_eq!(json_rows.len(), rows.len());
    let claim1 = |variant: &str| json_rows.iter().find(|r| r["variant"] == variant && r["claim"] == "claim_1").unwrap().clone();
    assert!(claim1("default")["comparisons"].as_u64().unwrap() > 0);
    assert_eq!(claim1("exact_model")["comparisons"], 0, "claim 1 is about model error; the exact model has none");
    let d = &claim1("default")["details"][0];
    assert_eq!(d["subject_completed"], 2, "{d}");
    assert_eq!(d["replicates"], 2, "{d}");
    let html = read(&out.join("envelope.html"));
    assert!(html.contains("exact_model") && html.contains("data:image/svg+xml;base64,") && !html.contains("http"), "self-contained");

    // Two threads: the same bytes (the cache is warm now, which must not matter either).
    run("two", "2");
    let two = dir.join("two");
    for f in ["envelope.csv", "envelope.json", "verdicts/default.json", "verdicts/exact_model.json"] {
        assert!(read(&out.join(f)) == read(&two.join(f)), "{f} differs between 1 and 2 threads");
    }
    let names = |d: &std::path::Path| files_under(d).iter().map(|p| p.strip_prefix(d).unwrap().to_path_buf()).collect::<Vec<_>>();
    assert_eq!(names(&out), names(&two));
}

#[test]
fn bad_variants_are_clear_errors_before_anything_runs() {
    let dir = tmpdir("bad");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "unknown scenario key",
            "[[variant]]\nname = \"typo\"\n[variant.set]\nrobot.platform_mas = 30.0\n",
            &["v.toml:4:7", "key `variant[0].set.robot.platform_mas` = 30.0", "platform_mass", "tiny"],
        ),
        (
            "wrong type",
            "[[variant]]\nname = \"heavy\"\n[variant.set]\nrobot.platform_mass = \"heavy\"\n",
            &["v.toml:4:7", "variant[0].set.robot.platform_mass", "\"heavy\"", "a number [kg]"],
        ),
        (
            "no such controller",
            "[[variant]]\nname = \"k\"\n[variant.set]\ncontroller.pid.gains.k4 = [1.0, 1.0]\n",
            &["v.toml:4:", "controller entry named or of kind `pid`", "kinematic_pd, computed_torque, nn"],
        ),
        (
            "unknown variant key",
            "[[variant]]\nname = \"x\"\nsett = 1\n",
            &["v.toml:3:1", "variant[0].sett", "one of name, description, unset, set"],
        ),
        (
            "unset of a missing key",
            "[[variant]]\nname = \"x\"\nunset = [\"robot.nope\"]\n",
            &["v.toml:3:1", "variant[0].unset[0]", "robot.nope"],
        ),
        ("malformed", "[[variant]\n", &["v.toml:1", "valid TOML"]),
        ("taken name", "[[variant]]\nname = \"default\"\n", &["v.toml", "\"default\"", "replace = true"]),
    ];
    for (case, text, want) in cases {
        std::fs::write(dir.join("v.toml"), text).unwrap();
        let o = wmr(&["envelope", "tiny.toml", "--replicates", "2", "--variants", "v.toml", "--out", "o", "--cache", "cache", "-q"], &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{case}: {err}");
        for w in *want {
            assert!(err.contains(w), "{case}: `{w}` not in: {err}");
        }
        assert!(!dir.join("o").exists(), "{case}: nothing is written");
        assert!(!dir.join("cache").exists(), "{case}: nothing is trained");
    }
    let o = wmr(&["envelope", "tiny.toml", "--variant", "nope", "--out", "o", "-q"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("\"nope\"") && err.contains("exact_model") && err.contains("stiff_k4"), "{err}");
}

/// `wmr tables` on a small compare and envelope: it prints every block; `--check` fails (exit 1)
/// on a stale document naming the line, `--update` rewrites only the marked blocks, after which
/// `--check` passes; a folder that is not wmr's output is a clear error (exit 2).
#[test]
#[ignore = "runs a compare and an envelope (a few seconds): .ci/run runs it with --ignored"]
fn tables_regenerate_and_check_the_marked_blocks_of_a_document() {
    let dir = tmpdir("tables");
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let common = ["tiny.toml", "--replicates", "2", "--sweep-replicates", "0", "--no-figures", "-q", "--cache", "cache"];
    let o = wmr(&[&["compare", "--out", "cmp", "--logs", "none"][..], &common[..]].concat(), &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wmr(&[&["envelope", "--out", "env", "--variant", "default", "--variant", "exact_model"][..], &common[..]].concat(), &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wmr(&["tables", "cmp", "--envelope", "env"], &dir);
    let printed = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    for b in ["results", "verdicts", "comparisons", "envelope"] {
        assert!(printed.contains(&format!("<!-- wmr tables: {b} -->")), "{b}: {printed}");
    }
    assert!(printed.contains("| `claim_1` |") && printed.contains("`exact_model`") && printed.contains("2/2 vs 2/2"), "{printed}");
    let doc = "# Notes\n\nKept.\n\n<!-- wmr tables: verdicts -->\n| stale |\n<!-- /wmr tables -->\n\nAlso kept.\n";
    std::fs::write(dir.join("doc.md"), doc).unwrap();
    let o = wmr(&["tables", "cmp", "--check", "doc.md"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("doc.md:6:") && err.contains("| stale |") && err.contains("--update doc.md"), "{err}");
    let o = wmr(&["tables", "cmp", "--update", "doc.md"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let new = read(&dir.join("doc.md"));
    assert!(
        new.starts_with("# Notes\n\nKept.\n\n<!-- wmr tables: verdicts -->\n| verdict | outcome |")
            && new.ends_with("<!-- /wmr tables -->\n\nAlso kept.\n"),
        "{new}"
    );
    assert!(!new.contains("stale"));
    let o = wmr(&["tables", "cmp", "--check", "doc.md"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wmr(&["tables", "nowhere"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("nowhere") && err.contains("verdicts.json") && err.contains("output folder of wmr"), "{err}");
    // The envelope in the report: its outcome counts on the first screen, its grid one click away.
    let with_figures: Vec<&str> = common.iter().copied().filter(|a| *a != "--no-figures").collect();
    let o = wmr(&[&["compare", "--out", "cmp2", "--logs", "none", "--envelope", "env"][..], &with_figures[..]].concat(), &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let html = read(&dir.join("cmp2/report.html"));
    for needle in ["<section id=\"envelope\">", "<th>exact_model</th>", "variants agree", "(2 replicates, seed 1)"] {
        assert!(html.contains(needle), "{needle} not in the report");
    }
    // The envelope changes the report only.
    assert!(read(&dir.join("cmp2/verdicts.json")) == read(&dir.join("cmp/verdicts.json")), "--envelope changed the verdicts");
}

/// `wmr compare --envelope` on a folder that is not an envelope's output fails before the study
/// runs, naming the file.
#[test]
fn compare_envelope_of_a_wrong_folder_is_a_clear_error() {
    let dir = tmpdir("envelope-wrong");
    let o = wmr(&["compare", "--envelope", "nowhere", "--out", "cmp", "-q"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--envelope") && err.contains("nowhere/envelope.json") && err.contains("output folder of wmr"), "{err}");
    assert!(!dir.join("cmp").exists(), "a failed compare left an output folder");
    std::fs::create_dir_all(dir.join("bad")).unwrap();
    std::fs::write(dir.join("bad/envelope.json"), r#"{"rows": [{"variant": "v", "claim": "claim_1", "outcome": "maybe"}]}"#).unwrap();
    let o = wmr(&["compare", "--envelope", "bad", "--out", "cmp", "-q"], &dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bad/envelope.json") && err.contains("\"maybe\"") && err.contains("reproduced, refuted or inconclusive"), "{err}");
}
