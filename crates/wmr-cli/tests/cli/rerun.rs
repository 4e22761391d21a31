//! The README's main command runs twice: `wmr compare` without `--out` replaces its own
//! earlier output in `wmr-out` whole, while a folder the user named, or one wmr did not make, is
//! not replaced without `--force`.

use crate::wmr;
use std::path::Path;
use std::process::Output;

/// A small study: two replicates, no gain sweeps.
const SMALL: [&str; 7] = ["compare", "line", "--replicates", "2", "--sweep-replicates", "0", "-q"];

fn small(extra: &[&str], cwd: &Path) -> Output {
    let args: Vec<&str> = SMALL.iter().chain(extra).copied().collect();
    wmr(&args, cwd)
}

fn rows(file: &Path) -> usize {
    std::fs::read_to_string(file).unwrap().lines().count()
}

#[test]
fn the_default_folder_is_replaced_whole_and_other_folders_are_not() {
    let dir = crate::TestDir::new("rerun");
    let o = small(&["--cache", "cache"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("wmr-out");
    assert!(out.join("figures").is_dir() && out.join(".wmr-output").is_file());
    let before = rows(&out.join("replicates.csv"));
    // Again, with another population and without figures: the folder is the new run's alone
    // (three replicates; the first run's figures are gone, not left beside the new files).
    let o = wmr(&["compare", "line", "--replicates", "3", "--sweep-replicates", "0", "--no-figures", "-q", "--cache", "cache"], &dir);
    assert_eq!(o.status.code(), Some(0), "the README's command must run twice: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(rows(&out.join("replicates.csv")) - 1, (before - 1) / 2 * 3);
    assert!(!out.join("figures").exists(), "stale files of the earlier run were left");
    let left: Vec<String> = std::fs::read_dir(&*dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|n| !n.contains("wmr-new")), "a staging folder was left: {left:?}");

    // Named with --out: an earlier wmr output needs --force, and is then replaced.
    let o = small(&["--out", "wmr-out", "--cache", "cache"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("earlier output of wmr"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = small(&["--out", "wmr-out", "--force", "--cache", "cache"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("figures").is_dir());

    // A folder wmr did not make is never replaced, not even as the default folder.
    let mine = dir.join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    for args in [&["--out", "mine"][..], &["--out", "mine", "--cache", "cache"]] {
        let o = small(args, &dir);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("mine") && err.contains("not written by wmr"), "{err}");
    }
    let cwd2 = crate::TestDir::new("rerun-foreign");
    std::fs::create_dir(cwd2.join("wmr-out")).unwrap();
    std::fs::write(cwd2.join("wmr-out/notes.txt"), "keep me").unwrap();
    let o = small(&["--cache", "cache"], &cwd2);
    assert_eq!(o.status.code(), Some(2), "a foreign wmr-out must not be replaced");
    assert_eq!(std::fs::read_dir(cwd2.join("wmr-out")).unwrap().count(), 1);
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "keep me");
}
