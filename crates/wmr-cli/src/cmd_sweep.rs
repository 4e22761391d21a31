//! `wmr sweep` (in progress).

use crate::{CliError, Outcome};

/// Arguments of `wmr sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn main(_args: Args) -> Result<Outcome, CliError> {
    Err("`wmr sweep` is not implemented yet".into())
}
