//! `wmr`: the command-line front end, as a library.
//!
//! The `wmr` binary is [`main_with`] the built-in controller kinds. A user's crate that
//! [registers](wmr_sim::registry::Registry::register) its own kinds gets the whole toolchain —
//! `run`, `compare` (metrics, figures, report, verdicts), `sweep`, `tune`, `bench`, `train` —
//! for them by calling [`main_with`] with its registry from its own `main`: that binary is the
//! `wmr` CLI plus the user's controllers (`crates/wmr-cli/examples/custom_controller.rs`).
//!
//! ```no_run
//! use wmr_sim::registry::Registry;
//! fn main() -> std::process::ExitCode {
//!     let registry = Registry::builtin();
//!     // registry.register(MyKind).unwrap();
//!     wmr_cli::main_with(registry)
//! }
//! ```
//!
//! Exit codes: 0 success; 1 a run failed (diverged), or `wmr train --strict` refused weights
//! worse than the untrained network; 2 bad input or usage, or a job above a
//! documented limit without its flag (`--allow-large-logs`, `--allow-long`).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use wmr_sim::registry::Registry;

mod animation;
mod bag;
mod cmd_bench;
mod cmd_compare;
mod cmd_envelope;
mod cmd_identify;
mod cmd_run;
mod cmd_sweep;
mod cmd_tables;
mod cmd_train;
mod cmd_tune;
mod progress;
mod show;
mod threads;
mod trained;

/// Trajectory-tracking control of wheeled mobile robots: simulate, compare, train, sweep.
#[derive(Parser, Debug)]
#[command(name = "wmr", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scenario: one CSV per controller in the output folder.
    Run {
        /// Scenario file (TOML) or built-in scenario name (`wmr scenario list`).
        scenario: String,
        /// Output folder (created; must be absent or empty unless --force). Built aside and moved into place whole.
        #[arg(long, short)]
        out: PathBuf,
        /// Replace an earlier output of wmr in the output folder, or write into a non-empty folder wmr did not make.
        #[arg(long)]
        force: bool,
        /// Write logs even when they would exceed 2 GB in all (raise simulation.log_every instead).
        #[arg(long)]
        allow_large_logs: bool,
        /// Run even when the estimated work is above the limit (10^10 plant steps; docs/sweeps.md).
        #[arg(long)]
        allow_long: bool,
        /// Print nothing but errors (no progress bar).
        #[arg(long, short)]
        quiet: bool,
        #[command(flatten)]
        animation: animation::AnimationArgs,
    },
    /// Reproduce the seed study (built-in scenarios, or the given ones): all controllers, metrics,
    /// figures and an HTML report.
    Compare(cmd_compare::Args),
    /// The study's robustness envelope: which changes to the scenarios (named variants of
    /// key-path edits) flip which verdict (docs/envelope.md).
    Envelope(cmd_envelope::Args),
    /// Train the NN inverse model offline from excitation runs or logged CSVs.
    Train(cmd_train::Args),
    /// Identify the robot's dynamic parameters (m, I, m_c d, wheel friction) from logged runs.
    Identify(cmd_identify::Args),
    /// Closed-loop steps per second of each controller on one core.
    Bench(cmd_bench::Args),
    /// Monte-Carlo and grid sweeps over scenario keys.
    Sweep(cmd_sweep::Args),
    /// Search controller gains that minimise a metric over scenarios.
    Tune(cmd_tune::Args),
    /// Markdown tables of a study's output (results, verdicts, comparisons, envelope): printed,
    /// or written into / checked against the marked blocks of a document (docs/study.md).
    Tables(cmd_tables::Args),
    /// Built-in scenarios.
    Scenario {
        #[command(subcommand)]
        action: ScenarioAction,
    },
    /// Controller kinds a scenario's `[[controller]]` entries may name.
    Controller {
        #[command(subcommand)]
        action: ControllerAction,
    },
}

#[derive(Subcommand, Debug)]
enum ControllerAction {
    /// List the controller kinds (built-in and registered).
    List,
}

#[derive(Subcommand, Debug)]
enum ScenarioAction {
    /// List the built-in scenarios.
    List,
    /// Print a built-in scenario's TOML (copy it to a file and edit it).
    Show {
        /// Name, as listed by `wmr scenario list`.
        name: String,
    },
}

/// What a command returns: success, a failed run, or bad input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Outcome {
    /// Everything ran.
    Ok,
    /// At least one run diverged.
    RunFailed,
}

/// Errors that end the command with exit code 2.
pub type CliError = Box<dyn std::error::Error>;

/// Runs the `wmr` command line (`std::env::args`) with the controller kinds of `registry` and
/// returns the process's exit code: what a user's `main` calls.
pub fn main_with(registry: Registry) -> ExitCode {
    main_from(std::env::args_os(), &registry)
}

/// [`main_with`] on the given arguments (the first is the program name). Usage errors, `--help`
/// and `--version` are printed as by any clap program.
pub fn main_from<I, T>(args: I, registry: &Registry) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match dispatch(cli, registry) {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::RunFailed) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}", show::text(&e.to_string()));
            ExitCode::from(2)
        }
    }
}

/// Runs one command in-process and returns its outcome or its error (what a test of a user's
/// controller calls): like [`main_from`], but nothing is printed for an error and a usage error
/// is an `Err`.
pub fn run_from<I, T>(args: I, registry: &Registry) -> Result<Outcome, CliError>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    dispatch(Cli::try_parse_from(args)?, registry)
}

/// Checks that `args` (the first is the program name) parse as a `wmr` command line, without
/// running anything: `Err` holds clap's message. A request for `--help` or `--version` counts
/// as parsing. What the documentation test of every quoted `wmr …` command calls.
pub fn parse_args<I, T>(args: I) -> Result<(), String>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    use clap::error::ErrorKind;
    match Cli::try_parse_from(args) {
        Ok(_) => Ok(()),
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => Ok(()),
        Err(e) => Err(e.render().to_string()),
    }
}

fn dispatch(cli: Cli, registry: &Registry) -> Result<Outcome, CliError> {
    match cli.command {
        Command::Run { scenario, out, force, allow_large_logs, allow_long, quiet, animation } => {
            cmd_run::run(&scenario, &out, force, cmd_run::Limits { allow_large_logs, allow_long }, quiet, &animation, registry)
        }
        Command::Compare(a) => cmd_compare::main(a, registry),
        Command::Envelope(a) => cmd_envelope::main(a, registry),
        Command::Train(a) => cmd_train::main(a, registry),
        Command::Identify(a) => cmd_identify::main(a, registry),
        Command::Bench(a) => cmd_bench::main(a, registry),
        Command::Sweep(a) => cmd_sweep::main(a, registry),
        Command::Tune(a) => cmd_tune::main(a, registry),
        Command::Tables(a) => cmd_tables::main(a),
        Command::Scenario { action: ScenarioAction::List } => {
            for (name, text) in wmr_sim::scenario::BUILTIN {
                let desc = wmr_sim::scenario::parse(text, name, PathBuf::from(".")).map(|s| s.scenario.description).unwrap_or_default();
                println!("{name:<16} {desc}");
            }
            Ok(Outcome::Ok)
        }
        Command::Scenario { action: ScenarioAction::Show { name } } => match wmr_sim::scenario::BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => {
                print!("{text}");
                Ok(Outcome::Ok)
            }
            None => Err(format!("no built-in scenario `{name}` (see `wmr scenario list`)").into()),
        },
        Command::Controller { action: ControllerAction::List } => {
            let kinds = registry.kinds();
            let width = kinds.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
            for (kind, desc) in kinds {
                println!("{kind:<width$}  {desc}");
            }
            Ok(Outcome::Ok)
        }
    }
}
