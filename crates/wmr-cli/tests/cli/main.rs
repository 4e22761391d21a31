//! The `wmr` command's integration tests, one binary: one module per topic.

mod animation_cli;
#[cfg(feature = "ros2")]
mod bag_cli;
mod cli;
mod docs_commands;
mod envelope_cli;
mod extend;
mod identify_cli;
mod logs_cli;
mod output_folders;
mod output_safety;
mod rerun;
mod study_cli;
mod sweep_cli;
mod sweep_report_cli;
mod train_cli;
mod trained_weights_cli;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `wmr` binary with `args` in `cwd` and returns what it did.
pub fn wmr(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr")).args(args).current_dir(cwd).output().expect("run wmr")
}

/// Every file under `dir`, recursively.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// A scratch folder under Cargo's target/tmp for one test, removed when the test passes (kept,
/// for a look, when it panics). Dereferences to its path.
pub struct TestDir(std::path::PathBuf);

impl TestDir {
    /// A fresh, empty folder named `name` (plus the process id). Each name may be taken once per
    /// test process: two tests with one name would empty each other's folder while they run (two
    /// tests named `threads` once did).
    pub fn new(name: &str) -> Self {
        static TAKEN: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
        let mut taken = TAKEN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        assert!(!taken.iter().any(|n| n == name), "TestDir `{name}` is used by two tests: give each its own name");
        taken.push(name.to_string());
        drop(taken);
        let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TestDir(d)
    }
}

impl std::ops::Deref for TestDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TestDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
