//! `wmr train` (in progress).

use crate::{CliError, Outcome};

/// Arguments of `wmr train`.
#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn main(_args: Args) -> Result<Outcome, CliError> {
    Err("`wmr train` is not implemented yet".into())
}
