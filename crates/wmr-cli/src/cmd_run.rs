//! `wmr run`: one scenario, one CSV per controller.

use crate::{progress, show, CliError, Outcome};
use std::path::Path;
use wmr_sim::io::{OutDir, OutputNames};
use wmr_sim::registry::Registry;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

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
    crate::cmd_train::resolve_nn_weights(&mut loaded, Path::new(crate::cmd_train::DEFAULT_CACHE), quiet)?;
    let prepared = Prepared::new(loaded)?;
    prepared.check_log_size(limits.allow_large_logs)?;
    prepared.check_work(&format!("wmr run {scenario_arg}"), limits.allow_long)?;
    wmr_sim::runner::claim_csv_names(&prepared.loaded, "", &mut OutputNames::default())?;
    let out_dir = OutDir::prepare(out, force)?;
    let opts = RunOptions { csv_dir: Some(out.to_path_buf()), keep_rows: animation.keep_rows() };
    let bar = progress::bar(prepared.rows_per_run().saturating_mul(prepared.controllers.len() as u64), "log rows", quiet);
    let mut failed = false;
    let mut records = Vec::new();
    for i in 0..prepared.controllers.len() {
        let before = bar.position();
        let rec = prepared.run_with_progress(i, &opts, &|n| bar.inc(n))?;
        // A diverged run ends early: count its remaining rows as done.
        bar.set_position(before + prepared.rows_per_run());
        let csv = rec.csv.as_deref().map(|p| p.display().to_string()).unwrap_or_default();
        if !quiet {
            bar.suspend(|| {
                println!("{:<20} {:<10} pos_rms_m={:<12.6} {}", show::name(&rec.name), rec.status.label(), rec.metrics.pos_rms_m, csv)
            });
        }
        if let RunStatus::Diverged { .. } = &rec.status {
            bar.suspend(|| eprintln!("run `{}` {}", show::name(&rec.name), rec.status));
            failed = true;
        }
        records.push(rec);
    }
    bar.finish_and_clear();
    animation.write(out, &prepared.loaded.scenario.name, &records, quiet)?;
    out_dir.keep();
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}
