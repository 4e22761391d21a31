//! `wmr run`: one scenario, one CSV per controller, `metrics.json`, and a table of the runs.

use crate::{progress, show, CliError, Outcome};
use std::path::Path;
use wmr_sim::io::{Existing, OutputNames, StagedDir};
use wmr_sim::registry::Registry;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{CsvLogs, Prepared, RunOptions};
use wmr_sim::scenario;

/// Every run's status and metrics at full precision (docs/output.md).
pub const METRICS_FILE: &str = "metrics.json";

/// The guards a user lifts explicitly: `--allow-large-logs` (logs over 2 GB) and `--allow-long`
/// (work over the limit of `wmr_sim::work`). `--force` lifts neither.
#[derive(Clone, Copy, Debug, Default)]
pub struct Limits {
    /// Lift the log-size guard.
    pub allow_large_logs: bool,
    /// Lift the work-estimate guard.
    pub allow_long: bool,
}

pub fn run(
    scenario_arg: &str,
    out: &Path,
    force: bool,
    limits: Limits,
    quiet: bool,
    animation: &crate::animation::AnimationArgs,
    registry: &Registry,
) -> Result<Outcome, CliError> {
    // Everything that can fail on bad input is checked before anything is written.
    let mut loaded = show::warned(scenario::load_any_with(scenario_arg, registry)?);
    crate::trained::resolve_nn_weights(&mut loaded, Path::new(crate::trained::DEFAULT_CACHE), quiet)?;
    let prepared = Prepared::new(loaded)?;
    prepared.check_log_size(limits.allow_large_logs)?;
    prepared.check_work(&format!("wmr run {scenario_arg}"), limits.allow_long)?;
    wmr_sim::runner::claim_csv_names(&prepared.loaded, "", &mut OutputNames::default())?;
    // Built aside and moved into place whole, under compare's rule (docs/output.md).
    show::recovered(out)?;
    let out_dir = StagedDir::prepare(out, if force { Existing::Force } else { Existing::Refuse }, "wmr run")?;
    let work = out_dir.path().to_path_buf();
    let opts = RunOptions { csv_dir: Some(CsvLogs::full(&work)), keep_rows: animation.keep_rows() };
    let bar = progress::bar(prepared.rows_per_run().saturating_mul(prepared.controllers.len() as u64), "log rows", quiet);
    let mut failed = false;
    let mut records = Vec::new();
    for i in 0..prepared.controllers.len() {
        let before = bar.position();
        let rec = prepared.run_with_progress(i, &opts, &|n| bar.inc(n))?;
        // A diverged run ends early: count its remaining rows as done.
        bar.set_position(before + prepared.rows_per_run());
        failed |= matches!(rec.status, RunStatus::Diverged { .. });
        // The log's name where it will be once the folder is in place.
        let csv = rec.csv.as_deref().and_then(Path::file_name).map(|n| out.join(n));
        records.push(wmr_sim::runner::RunRecord { csv, ..rec });
    }
    bar.finish_and_clear();
    if !quiet {
        print_table(&records);
    }
    // Below the table, on stderr (also with --quiet): when and in which state a run diverged.
    for rec in records.iter().filter(|r| matches!(r.status, RunStatus::Diverged { .. })) {
        eprintln!("run `{}` {}", show::name(&rec.name), rec.status);
    }
    let metrics = work.join(METRICS_FILE);
    wmr_sim::io::write_atomic(&metrics, wmr_sim::runner::metrics_json(&prepared.loaded.scenario.name, &records).as_bytes())
        .map_err(|e| format!("{}: {e}", metrics.display()))?;
    animation.write(&work, out, &prepared.loaded.scenario.name, &records, quiet)?;
    out_dir.commit()?;
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}

/// The runs as a table: `controller, status`, the headline metrics, the log file; the metrics
/// of a run that did not complete left out ([`show::NOT_COMPLETED`]; its message follows the
/// table on stderr).
fn print_table(records: &[wmr_sim::runner::RunRecord]) {
    let rows = show::run_table(records);
    let mut all =
        vec![["controller", "status"].iter().chain(&show::RUN_HEADERS).chain(&["log"]).map(|s| s.to_string()).collect::<Vec<_>>()];
    for (row, rec) in rows.into_iter().zip(records) {
        let mut line: Vec<String> = row.iter().map(|c| show::name(c).into_owned()).collect();
        line.push(rec.csv.as_deref().map(|p| show::name(&p.display().to_string()).into_owned()).unwrap_or_default());
        all.push(line);
    }
    show::print_aligned(&all, 2);
}
