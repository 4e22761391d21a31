//! `wmr bench` (in progress).

use crate::{CliError, Outcome};

/// Arguments of `wmr bench`.
#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn main(_args: Args) -> Result<Outcome, CliError> {
    Err("`wmr bench` is not implemented yet".into())
}
