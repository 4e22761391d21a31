//! `wmr run`: one scenario, one CSV per controller.

use crate::{show, CliError, Outcome};
use std::path::Path;
use wmr_sim::output::{check_out_dir, create_out_dir};
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

pub fn run(scenario_arg: &str, out: &Path, force: bool, quiet: bool) -> Result<Outcome, CliError> {
    // Everything that can fail on bad input is checked before anything is written.
    let prepared = Prepared::new(show::warned(scenario::load_any(scenario_arg)?))?;
    prepared.check_log_size(force)?;
    check_out_dir(out, force)?;
    create_out_dir(out)?;
    let opts = RunOptions { csv_dir: Some(out.to_path_buf()), keep_rows: None };
    let mut failed = false;
    for i in 0..prepared.controllers.len() {
        let rec = prepared.run(i, &opts)?;
        let csv = rec.csv.as_deref().map(|p| p.display().to_string()).unwrap_or_default();
        if !quiet {
            println!("{:<20} {:<10} pos_rms_m={:<12.6} {}", show::name(&rec.name), rec.status.label(), rec.metrics.pos_rms_m, csv);
        }
        if let RunStatus::Diverged { .. } = &rec.status {
            eprintln!("run `{}` {}", show::name(&rec.name), rec.status);
            failed = true;
        }
    }
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}
