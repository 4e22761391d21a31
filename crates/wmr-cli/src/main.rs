//! The `wmr` binary: the command line with the built-in controller kinds ([`wmr_cli::main_with`]).

fn main() -> std::process::ExitCode {
    wmr_cli::main_with(wmr_sim::registry::Registry::builtin())
}
