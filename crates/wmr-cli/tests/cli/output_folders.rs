//! One rule for every command that writes a folder (issue 26, items 16–18; docs/output.md, "How
//! files are written"): a folder that wmr did not make is written into only with `--force`, a
//! symbolic link at the output's name never, and `wmr run`'s folder lands whole like
//! `wmr compare`'s. Each test is named after what it guards.

use crate::{wmr, TestDir};
use std::fs;
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A folder of the user's with a thesis and a hand-made report in it.
fn users_folder(dir: &Path, name: &str) -> std::path::PathBuf {
    let d = dir.join(name);
    fs::create_dir_all(d.join("figures")).unwrap();
    for f in ["report.html", "summary.csv", "summary.json", "thesis.tex", "figures/sweep_heatmap.svg"] {
        fs::write(d.join(f), format!("precious {f}")).unwrap();
    }
    d
}

fn untouched(d: &Path) {
    for f in ["report.html", "summary.csv", "summary.json", "thesis.tex", "figures/sweep_heatmap.svg"] {
        assert_eq!(fs::read_to_string(d.join(f)).unwrap(), format!("precious {f}"), "{f} was overwritten");
    }
}

const BASE: &str = "name = \"b\"\n[simulation]\nduration = 0.2\n[[controller]]\nkind = \"kinematic_pd\"\nname = \"pd\"\n";
const SWEEP: &str = "base = \"base.toml\"\n[[axis]]\nkey = \"robot.platform_mass\"\nvalues = [10.0, 12.0]\n";

/// Issue 26, item 16: `wmr sweep --out DIR` overwrote report.html, summary.* and figures/* in a
/// non-empty folder wmr did not make (exit 0, no --force). Refused now, and with --force written
/// into; the folder it makes itself is its own to resume.
#[test]
fn issue26_sweep_does_not_overwrite_a_folder_wmr_did_not_make() {
    let dir = TestDir::new("folders-sweep");
    fs::write(dir.join("base.toml"), BASE).unwrap();
    fs::write(dir.join("sw.toml"), SWEEP).unwrap();
    let mine = users_folder(&dir, "mine");
    let o = wmr(&["sweep", "sw.toml", "--out", "mine", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mine") && stderr(&o).contains("was not written by wmr") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    untouched(&mine);
    assert!(!mine.join("runs.csv").exists() && !mine.join("runs.csv.partial").exists());
    // The merge and the one-point rerun follow the same rule.
    let o = wmr(&["sweep", "sw.toml", "--out", "own", "--quiet", "--no-report"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = wmr(&["sweep", "merge", "mine", "own/runs.csv", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    untouched(&mine);
    let o = wmr(&["sweep", "sw.toml", "--point", "1", "--out", "mine", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!mine.join("point-1.csv").exists());
    // Its own folder: run again, it resumes (here: already complete) without --force.
    let o = wmr(&["sweep", "sw.toml", "--out", "own", "--quiet", "--no-report"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // --force writes into the user's folder.
    let o = wmr(&["sweep", "sw.toml", "--out", "mine", "--quiet", "--force"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(mine.join("runs.csv").is_file() && fs::read_to_string(mine.join("thesis.tex")).unwrap() == "precious thesis.tex");
}

/// Issue 26, item 16: `wmr sweep` wrote through a symbolic link to a folder, which `wmr
/// compare` refuses. Every command that writes a folder refuses a link at its name, with or
/// without --force.
#[cfg(unix)]
#[test]
fn issue26_no_command_writes_through_a_linked_output_folder() {
    let dir = TestDir::new("folders-link");
    fs::write(dir.join("base.toml"), BASE).unwrap();
    fs::write(dir.join("sw.toml"), SWEEP).unwrap();
    fs::create_dir(dir.join("elsewhere")).unwrap();
    std::os::unix::fs::symlink("elsewhere", dir.join("link")).unwrap();
    let o = wmr(&["sweep", "sw.toml", "--out", "own", "--quiet", "--no-report"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let commands: [&[&str]; 5] = [
        &["sweep", "sw.toml", "--out", "link", "--quiet"],
        &["sweep", "merge", "link", "own/runs.csv", "--quiet"],
        &["sweep", "sw.toml", "--point", "0", "--out", "link", "--quiet"],
        &["run", "base.toml", "--out", "link", "--quiet"],
        &["compare", "base.toml", "--out", "link", "--quiet", "--no-figures", "--replicates", "2", "--sweep-replicates", "0"],
    ];
    for args in commands {
        for force in [false, true] {
            let mut a = args.to_vec();
            if force {
                a.push("--force");
            }
            let o = wmr(&a, &dir);
            assert_eq!(o.status.code(), Some(2), "{a:?}: {}", stderr(&o));
            assert!(stderr(&o).contains("symbolic link"), "{a:?}: {}", stderr(&o));
            assert!(fs::read_dir(dir.join("elsewhere")).unwrap().next().is_none(), "{a:?} wrote through the link");
        }
    }
}

/// `wmr run` lands its folder whole, under compare's rule: an earlier output of wmr is refused
/// without --force and replaced whole with it (no stale logs of controllers the scenario no
/// longer has); a folder wmr did not make is written into only with --force.
#[test]
fn run_replaces_its_own_output_whole_and_writes_into_others_only_with_force() {
    let dir = TestDir::new("folders-run");
    let two = format!("{BASE}[[controller]]\nkind = \"computed_torque\"\nname = \"ct\"\n");
    fs::write(dir.join("two.toml"), two).unwrap();
    fs::write(dir.join("one.toml"), BASE).unwrap();
    let o = wmr(&["run", "two.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.join("out/b_ct.csv").is_file() && dir.join("out/.wmr-output").is_file());
    let o = wmr(&["run", "one.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("earlier output of wmr"), "{}", stderr(&o));
    let o = wmr(&["run", "one.toml", "--out", "out", "--quiet", "--force"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.join("out/b_pd.csv").is_file() && !dir.join("out/b_ct.csv").exists(), "replaced whole");
    let names: Vec<String> = fs::read_dir(&*dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "a staging folder was left: {names:?}");
    // The table names the logs where they are once the folder is in place.
    let o = wmr(&["run", "one.toml", "--out", "out", "--force"], &dir);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("out/b_pd.csv") && !table.contains("wmr-new"), "{table}");
    let mine = users_folder(&dir, "mine");
    let o = wmr(&["run", "one.toml", "--out", "mine", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = wmr(&["run", "one.toml", "--out", "mine", "--quiet", "--force"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    untouched(&mine);
    assert!(mine.join("b_pd.csv").is_file() && !mine.join(".wmr-output").exists());
}
