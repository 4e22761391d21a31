//! What the CLI prints that comes from input files: names and messages with control and other
//! non-printing characters escaped ([`wmr_sim::diag::printable`]), unit-slip warnings, and the
//! per-run table of `wmr run` and `wmr compare`.

use std::borrow::Cow;
use wmr_sim::error::InputWarning;
use wmr_sim::metrics::Metrics;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::RunRecord;
use wmr_sim::scenario::LoadedScenario;

/// A name (scenario, controller) safe to print on one line.
pub fn name(s: &str) -> Cow<'_, str> {
    wmr_sim::diag::printable(s)
}

/// A whole message or table safe to print (newlines kept).
pub fn text(s: &str) -> Cow<'_, str> {
    wmr_sim::diag::printable_text(s)
}

/// Prints each warning to stderr as `warning: FILE:LINE:COL: key `K` = V: …`.
pub fn warnings(ws: &[InputWarning]) {
    for w in ws {
        eprintln!("warning: {}", text(&w.to_string()));
    }
}

/// Prints a loaded scenario's warnings (once, where the command loads it) and passes it on.
pub fn warned(loaded: LoadedScenario) -> LoadedScenario {
    warnings(&loaded.warnings);
    loaded
}

/// Restores an output folder that an earlier command left aside when it was stopped while it
/// replaced the folder ([`wmr_sim::io::StagedDir::recover`]), and says so on stderr (also with
/// `--quiet`: the user should know why the folder is back).
pub fn recovered(out: &std::path::Path) -> Result<(), wmr_sim::io::OutputError> {
    if let Some(r) = wmr_sim::io::StagedDir::recover(out)? {
        eprintln!(
            "note: {} was restored from {}: an earlier wmr command was stopped while it replaced that folder{}",
            name(&out.display().to_string()),
            name(&r.from.display().to_string()),
            r.unfinished.map_or(String::new(), |u| format!(" (its new output, complete, is at {})", name(&u.display().to_string())))
        );
    }
    Ok(())
}

/// The cell of a metric a run has no value for because it did not complete (a diverged run's
/// metrics cover only the part before the divergence, so the tables leave them out; metrics.csv
/// keeps them).
pub const NOT_COMPLETED: &str = "—";

/// The per-run table's metric columns (all metrics are in metrics.csv).
pub const RUN_HEADERS: [&str; 7] =
    ["pos RMS [m]", "RMS after transient [m]", "pos max [m]", "settling [s]", "heading RMS [rad]", "effort [N2m2s]", "peak tau [N m]"];

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// A completed run's metric cells, in [`RUN_HEADERS`] order (`-` for a metric that is not
/// defined, e.g. a settling time never reached).
fn metric_cells(m: &Metrics) -> Vec<String> {
    vec![
        format!("{:.4}", m.pos_rms_m),
        opt(m.pos_rms_after_transient_m, 4),
        format!("{:.4}", m.pos_max_m),
        opt(m.settling_time_s, 2),
        format!("{:.4}", m.heading_rms_rad),
        format!("{:.1}", m.torque_effort_N2m2_s),
        format!("{:.2}", m.torque_peak_Nm),
    ]
}

/// The per-run table of one scenario: one row per run, `controller, status` and the
/// [`RUN_HEADERS`] metrics — [`NOT_COMPLETED`] in each metric cell of a run that did not
/// complete; its message (when it diverged and in which state) goes below the table, not in
/// it. Cells are raw (escape them where they are printed).
pub fn run_table(runs: &[RunRecord]) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for r in runs {
        let mut v = vec![r.name.clone(), r.status.label().to_string()];
        if r.status == RunStatus::Completed {
            v.extend(metric_cells(&r.metrics));
        } else {
            v.extend(std::iter::repeat_n(NOT_COMPLETED.to_string(), RUN_HEADERS.len()));
        }
        rows.push(v);
    }
    rows
}

/// Prints rows as columns: the first `left` left-aligned, the others right-aligned; a rule
/// under the header (the first row). Cells are printed as given.
pub fn print_aligned(all: &[Vec<String>], left: usize) {
    let Some(head) = all.first() else { return };
    let ncol = head.len();
    let widths: Vec<usize> = (0..ncol).map(|c| all.iter().map(|r| r.get(c).map_or(0, |s| s.chars().count())).max().unwrap_or(0)).collect();
    for (i, r) in all.iter().enumerate() {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, s)| {
                let w = widths.get(c).copied().unwrap_or(0);
                if c < left {
                    format!("{s:<w$}")
                } else {
                    format!("{s:>w$}")
                }
            })
            .collect();
        println!("{}", cells.join("  ").trim_end());
        if i == 0 {
            println!("{}", widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>().join("  "));
        }
    }
}
