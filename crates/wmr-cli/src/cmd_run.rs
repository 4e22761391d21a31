//! `wmr run`: one scenario, one CSV per controller.

use crate::{CliError, Outcome};
use std::io::Write;
use std::path::Path;
use wmr_sim::log::{csv_header, write_csv_row};
use wmr_sim::output::{check_out_dir, create_out_dir, sanitize, AtomicFile};
use wmr_sim::run::{build_controller, simulate, RunStatus, Setup};
use wmr_sim::scenario;

pub fn run(scenario_arg: &str, out: &Path, force: bool, quiet: bool) -> Result<Outcome, CliError> {
    // Everything that can fail on bad input is checked before anything is written.
    let loaded = scenario::load_any(scenario_arg)?;
    let setup = Setup::new(&loaded)?;
    let specs = loaded.controllers();
    let mut controllers = Vec::with_capacity(specs.len());
    for spec in &specs {
        controllers.push(build_controller(&loaded, spec)?);
    }
    check_out_dir(out, force)?;
    create_out_dir(out)?;
    let mut failed = false;
    for (spec, mut ctrl) in specs.iter().zip(controllers) {
        let name = sanitize(spec.name());
        let path = out.join(format!("{}_{}.csv", sanitize(&loaded.scenario.name), name));
        let cols = setup.columns(matches!(spec, scenario::ControllerSpec::Nn { .. }));
        let mut file = AtomicFile::create(&path)?;
        writeln!(file, "{}", csv_header(cols))?;
        let ky = spec.kinematic().map(|k| k.ky);
        let summary = simulate(&setup, &mut ctrl, ky, |row| write_csv_row(file.writer(), cols, row))?;
        if let RunStatus::Diverged { .. } = &summary.status {
            writeln!(file, "# status: {}", summary.status)?;
            failed = true;
        }
        file.commit()?;
        if !quiet {
            println!("{:<20} {:<10} {}", spec.name(), summary.status.label(), path.display());
        }
        if let RunStatus::Diverged { .. } = &summary.status {
            eprintln!("run `{}` {}", spec.name(), summary.status);
        }
    }
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}
