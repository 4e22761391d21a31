//! `wmr tune TUNE.toml --out BEST.toml`: Nelder–Mead search of a controller's gains that
//! minimise a metric (or a weighted sum) over scenarios; writes the best controller entry as a
//! scenario snippet. `TUNE` may name a built-in example (`wmr_sim::tune::EXAMPLES`). Format and
//! method: `docs/sweeps.md`, `wmr_sim::tune`.

use crate::{show, CliError, Outcome};
use std::path::PathBuf;
use wmr_sim::diag::num;
use wmr_sim::io::{write_atomic, write_new_atomic};
use wmr_sim::registry::Registry;
use wmr_sim::tune::Tuning;

/// Arguments of `wmr tune`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Tune file (TOML; docs/sweeps.md), or a built-in example: ct_gains (computed torque's K4 and K_y on the line and
    /// the circle; a few seconds).
    pub file: String,
    /// Where to write the best gains (a `[[controller]]` scenario snippet).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Worker threads for the scenarios of one evaluation (default: RAYON_NUM_THREADS, else all
    /// cores; at most 256, or the CPUs when more, and at most the number of scenarios). The result
    /// does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run even when the estimated work is above the limit (10^10 plant steps; docs/sweeps.md).
    #[arg(long)]
    pub allow_long: bool,
    /// Print only the final result (no line per evaluation).
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn main(args: Args, registry: &Registry) -> Result<Outcome, CliError> {
    let tuning = Tuning::load_any_with(&args.file, registry)?;
    show::warnings(&tuning.warnings);
    wmr_sim::io::check_output_file(&args.out, args.force)?;
    tuning.check_work(&format!("wmr tune {}", show::name(&args.file)), args.allow_long)?;
    let threads = crate::threads::resolve(args.threads, tuning.scenario_count() as u64, "scenarios", args.quiet);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let names: Vec<String> = tuning.gains.iter().map(|g| g.name().to_string()).collect();
    let max = tuning.search.max_evals;
    let quiet = args.quiet;
    let result = pool.install(|| {
        tuning.run(&mut |e, best| {
            if !quiet {
                let gains: Vec<String> = names.iter().zip(&e.gains).map(|(n, v)| format!("{n}={}", num(*v))).collect();
                eprintln!("eval {:>4}/{max} value={:<14.8e} best={:<14.8e} {}", e.number, e.value, best.value, gains.join(" "));
            }
        })
    });
    // Evaluations stopped by a stop request (an interrupt of the Python module) are not results.
    if wmr_sim::runner::stop_requested() {
        return Err("wmr tune: stopped; nothing written".into());
    }
    let snippet = tuning.snippet(&result);
    // Without --force nothing is replaced, not even a file another process wrote meanwhile.
    let write = if args.force { write_atomic } else { write_new_atomic };
    write(&args.out, snippet.as_bytes()).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let improvement = if result.start.value.is_finite() && result.start.value != 0.0 {
        format!("{:.2}%", 100.0 * (result.start.value - result.best.value) / result.start.value)
    } else {
        "n/a".into()
    };
    let best: Vec<String> = names.iter().zip(&result.best.gains).map(|(n, v)| format!("{n}={}", num(*v))).collect();
    println!(
        "tune start_value={} best_value={} improvement={improvement} evals={} converged={} {} out={}",
        num(result.start.value),
        num(result.best.value),
        result.evals,
        result.converged,
        best.join(" "),
        args.out.display()
    );
    if !result.best.value.is_finite() {
        eprintln!("every evaluation diverged or was invalid: no usable gains found");
        return Ok(Outcome::RunFailed);
    }
    Ok(Outcome::Ok)
}
