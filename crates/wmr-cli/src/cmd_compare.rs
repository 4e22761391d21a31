//! `wmr compare` (in progress).

use crate::{CliError, Outcome};

/// Arguments of `wmr compare`.
#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn main(_args: Args) -> Result<Outcome, CliError> {
    Err("`wmr compare` is not implemented yet".into())
}
