//! Shared by the tests of the library's controller kinds (`tests/kind_*.rs`): run a built-in
//! scenario with one controller entry and read its tracking error.
#![allow(dead_code)]

use std::path::PathBuf;
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};

/// The TOML of built-in scenario `name` (`line`, `circle`, `figure_eight`, …) without its
/// controller list (the study scenarios list theirs last), so that a test appends its own.
pub fn builtin_text(name: &str) -> &'static str {
    let full = wmr_sim::scenario::BUILTIN.iter().find(|(n, _)| *n == name).unwrap_or_else(|| panic!("no built-in {name}")).1;
    full.find("\n[[controller]]").map_or(full, |i| &full[..i])
}

/// Every run of a scenario's text, with all rows kept.
pub fn run_text(text: &str) -> Vec<RunRecord> {
    let s = wmr_sim::scenario::parse(text, "test.toml", PathBuf::from(".")).unwrap_or_else(|e| panic!("{e}"));
    Prepared::new(s).unwrap_or_else(|e| panic!("{e}")).run_all(&RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap()
}

/// Built-in scenario `name` (`line`, `circle`, `figure_eight`: exact model, its `[model]` is
/// its `[robot]`) run with only the controller `entry` (one `[[controller]]` table, e.g.
/// `"[[controller]]\nkind = \"ramsete\"\n"`) instead of the scenario's own list, after
/// appending `extra` TOML (other tables) before it.
pub fn run_builtin(name: &str, extra: &str, entry: &str) -> RunRecord {
    let text = format!("{}\n{extra}\n{entry}", builtin_text(name));
    let mut runs = run_text(&text);
    assert_eq!(runs.len(), 1, "one controller expected");
    runs.remove(0)
}

/// RMS position error `√mean(e_x² + e_y²)` of the rows at `t ≥ t0`, m.
pub fn rms_after(rec: &RunRecord, t0: f64) -> f64 {
    let v: Vec<f64> = rec.rows.iter().filter(|r| r.t >= t0).map(|r| r.error[0].powi(2) + r.error[1].powi(2)).collect();
    assert!(!v.is_empty(), "no rows after t = {t0}");
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

/// The logged values of signal `name` of a run, one per kept row.
pub fn signal(rec: &RunRecord, name: &str) -> Vec<f64> {
    let i = rec.signals.iter().position(|s| s.name == name).unwrap_or_else(|| panic!("{} has no signal {name}", rec.name));
    rec.rows.iter().map(|r| r.signals.as_slice()[i]).collect()
}
