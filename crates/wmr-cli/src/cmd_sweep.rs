//! `wmr sweep SWEEP.toml --out DIR`: a grid or Monte-Carlo sweep over scenario keys, in
//! parallel, streamed to `DIR/runs.csv` (or `DIR/runs.shard-I-of-N.csv` with `--shard I/N`),
//! resumable, with a per-controller summary (`summary.csv`, `summary.json`, and a table on
//! stdout). `wmr sweep merge DIR FILES…` joins shard files. Formats: `docs/sweeps.md`.

use crate::{show, CliError, Outcome};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use wmr_sim::io::{write_atomic, OutDir};
use wmr_sim::registry::Registry;
use wmr_sim::sweep::{self, RunConfig, Shard, Sweep};

/// Arguments of `wmr sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub action: Option<Action>,
    /// Sweep file (TOML; docs/sweeps.md), or a built-in example: payload_mc, ct_gain_grid, nn_width.
    #[arg(required = true)]
    pub sweep: Option<String>,
    /// Output folder (created if absent): runs.csv (or runs.shard-I-of-N.csv), summary.csv, summary.json.
    #[arg(long, short, required_unless_present = "check")]
    pub out: Option<PathBuf>,
    /// Only check the sweep file and print its size (points, runs) and hash; write nothing.
    #[arg(long)]
    pub check: bool,
    /// Run only shard I of N (0-based: points with index % N == I), e.g. --shard $SLURM_ARRAY_TASK_ID/8.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads (default: RAYON_NUM_THREADS, else all cores; at most 256, or the CPUs when more, and at most the
    /// points to run). The output does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run even when the estimated work is above the limit (10^10 plant steps; docs/sweeps.md).
    #[arg(long)]
    pub allow_long: bool,
    /// Points per chunk: rows of a chunk are held in memory, then written and flushed.
    #[arg(long, default_value_t = sweep::DEFAULT_CHUNK)]
    pub chunk: usize,
    /// Discard an existing (partial or complete) runs file of this shard and start over.
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors (no progress bar, no summary table).
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Join the shard files of one sweep into OUT/runs.csv (byte-identical to an unsharded run)
    /// and write its summary.
    Merge {
        /// Output folder (created if absent).
        out: PathBuf,
        /// Every shard's runs file (runs.shard-I-of-N.csv), in any order.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Overwrite an existing OUT/runs.csv.
        #[arg(long)]
        force: bool,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
}

pub fn main(args: Args, registry: &Registry) -> Result<Outcome, CliError> {
    if let Some(Action::Merge { out, files, force, quiet }) = args.action {
        return merge(&out, &files, force, quiet);
    }
    let Some(file) = args.sweep else {
        return Err("usage: wmr sweep SWEEP.toml --out DIR (see --help)".into());
    };
    let shard = match &args.shard {
        Some(s) => Shard::parse(s).map_err(|e| format!("--shard {e}"))?,
        None => Shard::ALL,
    };
    if args.chunk == 0 {
        return Err("--chunk 0: expected at least 1 point per chunk".into());
    }
    // Every input check happens here, before anything is created.
    let sw = Sweep::load_any_with(&file, registry)?;
    show::warnings(&sw.base.warnings);
    let Some(out) = args.out.filter(|_| !args.check) else {
        let (runs, steps) = sw.work_estimate(shard);
        println!(
            "sweep {}: ok: {} points x {} rows = {} runs (shard {shard}: {} points); hash={}; about {:.2e} plant steps (limit {:.0e} without --allow-long)",
            show::name(&file),
            sw.points(),
            sw.rows_per_point(),
            sw.points().saturating_mul(sw.rows_per_point()),
            shard.len(sw.points()),
            sw.hash(),
            runs.saturating_mul(steps) as f64,
            wmr_sim::work::MAX_PLANT_STEPS as f64
        );
        return Ok(Outcome::Ok);
    };
    sw.check_work(shard, &format!("wmr sweep {file}"), args.allow_long)?;
    // Shards of one sweep may share the folder (a cluster job): the lock is on each shard's
    // runs file (sweep::run_to_file), not on the folder.
    let out_dir = OutDir::create_shared(&out)?;
    let path = out.join(shard.file_name());
    let total = shard.len(sw.points());
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} points, ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let threads = crate::threads::resolve(args.threads, total, "points", args.quiet);
    let cfg = RunConfig { shard, threads, chunk: args.chunk, restart: args.force };
    let progress = |done: u64, _total: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let t0 = std::time::Instant::now();
    let report = sweep::run_to_file(&sw, &path, &cfg, &progress)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall = t0.elapsed().as_secs_f64();
    if !args.quiet {
        let runs = (report.points - report.already_done) * sw.rows_per_point();
        if report.was_complete {
            eprintln!("{}: already complete ({} points); nothing to run", path.display(), report.points);
        } else {
            if report.already_done > 0 {
                eprintln!("resumed {}: {} of {} points were already done", path.display(), report.already_done, report.points);
            }
            eprintln!("{runs} runs in {wall:.2} s ({:.1} runs/s) -> {}", runs as f64 / wall.max(1e-9), path.display());
        }
    }
    if shard == Shard::ALL {
        write_summary(&path, &out, args.quiet)?;
    } else if !args.quiet {
        eprintln!("shard {shard}: {} of {} points; merge all shards with `wmr sweep merge DIR FILES…`", report.points, sw.points());
    }
    out_dir.keep();
    Ok(Outcome::Ok)
}

fn merge(out: &Path, files: &[PathBuf], force: bool, quiet: bool) -> Result<Outcome, CliError> {
    for f in files {
        if !f.is_file() {
            return Err(format!("{}: no such shard file", f.display()).into());
        }
    }
    let path = out.join(Shard::ALL.file_name());
    if path.exists() && !force {
        return Err(format!("{}: exists; use --force to overwrite it", path.display()).into());
    }
    // Locked for the merge; a refused merge removes the folder again if it created it.
    let out_dir = OutDir::prepare(out, true)?;
    sweep::merge(&path, files)?;
    if !quiet {
        eprintln!("merged {} shard files -> {}", files.len(), path.display());
    }
    write_summary(&path, out, quiet)?;
    out_dir.keep();
    Ok(Outcome::Ok)
}

/// Writes `summary.csv` and `summary.json` beside a complete runs file and prints the table.
fn write_summary(runs: &Path, out: &Path, quiet: bool) -> Result<(), CliError> {
    let s = sweep::summarize(runs)?;
    for (name, text) in [("summary.csv", s.to_csv()), ("summary.json", s.to_json())] {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    if !quiet {
        print!("{}", show::text(&s.table()));
    }
    Ok(())
}
