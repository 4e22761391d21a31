//! `wmr identify`: least-squares identification of the robot's dynamic parameters from logged
//! runs (skeleton; filled in by the identification work).

use crate::{CliError, Outcome};
use std::path::PathBuf;
use wmr_sim::registry::Registry;

/// Arguments of `wmr identify`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Logged runs (CSV logs of `wmr run`), with ideal actuators.
    logs: Vec<PathBuf>,
    /// Where to write the identified `[model]` table (TOML).
    #[arg(long, short)]
    out: Option<PathBuf>,
}

pub fn main(_a: Args, _registry: &Registry) -> Result<Outcome, CliError> {
    Err("wmr identify: not implemented yet".into())
}
