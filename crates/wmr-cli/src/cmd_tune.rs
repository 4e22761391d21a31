//! `wmr tune` (in progress).

use crate::{CliError, Outcome};

/// Arguments of `wmr tune`.
#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn main(_args: Args) -> Result<Outcome, CliError> {
    Err("`wmr tune` is not implemented yet".into())
}
