//! `wmr sweep SWEEP.toml --out DIR`: a grid or Monte-Carlo sweep over scenario keys, in
//! parallel, streamed to `DIR/runs.csv` (or `DIR/runs.shard-I-of-N.csv` with `--shard I/N`),
//! resumable, with a per-controller summary (`summary.csv`, `summary.json`, and a table on
//! stdout) and `report.html` (heat maps, distributions, the worst runs; `wmr_report::sweep`).
//! `wmr sweep merge DIR FILES…` joins shard files; `--point K` reruns one point alone.
//! Formats: `docs/sweeps.md`.

use crate::{show, CliError, Outcome};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use wmr_report::sweep::{write_sweep_report, AxisRole, SweepReportSpec};
use wmr_sim::io::{write_atomic, OutDir};
use wmr_sim::registry::Registry;
use wmr_sim::sweep::{self, Draw, RunConfig, Shard, Sweep};

/// Arguments of `wmr sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub action: Option<Action>,
    /// Sweep file (TOML; docs/sweeps.md), or a built-in example: payload_mc, ct_gain_grid, nn_width.
    #[arg(required = true)]
    pub sweep: Option<String>,
    /// Output folder (created if absent): runs.csv (or runs.shard-I-of-N.csv), summary.csv, summary.json, report.html
    /// and figures/; with --point K: point-K.csv and point-K.toml.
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
    /// Discard an existing (partial or complete) runs file of this shard and start over; write into a non-empty output
    /// folder that wmr did not make.
    #[arg(long)]
    pub force: bool,
    /// Run only point K (0-based; every replicate and controller of it) into OUT/point-K.csv, its rows byte-identical to
    /// those of runs.csv, and write the point's scenario as OUT/point-K.toml (point-K-rR.toml per replicate R with
    /// `seeds`), for `wmr run`; files it wrote before for this point are replaced. The worst runs in report.html come
    /// with this command.
    #[arg(long, value_name = "K", conflicts_with_all = ["shard", "check"])]
    pub point: Option<u64>,
    /// Do not write report.html and its figures.
    #[arg(long)]
    pub no_report: bool,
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
        /// Overwrite an existing OUT/runs.csv; write into a non-empty folder that wmr did not make.
        #[arg(long)]
        force: bool,
        /// The sweep file (or built-in name) the shards ran, for report.html: its grid and random axes, and commands
        /// that rerun a point (without it the axes are inferred from the values and no command is shown). Its hash must
        /// be the shards'.
        #[arg(long, value_name = "SWEEP")]
        sweep: Option<String>,
        /// Do not write report.html and its figures.
        #[arg(long)]
        no_report: bool,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
}

pub fn main(args: Args, registry: &Registry) -> Result<Outcome, CliError> {
    if let Some(Action::Merge { out, files, force, sweep, no_report, quiet }) = args.action {
        return merge(&out, &files, force, sweep.as_deref(), no_report, quiet, registry);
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
    let mut sw = Sweep::load_any_with(&file, registry)?;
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
    // `weights = "trained"`: the offline weights `wmr compare` trains for the base scenario's
    // true robot, resolved once; every point (a sampled robot too) runs with them.
    let mut base = sw.base.clone();
    crate::trained::resolve_nn_weights(&mut base, Path::new(crate::trained::DEFAULT_CACHE), args.quiet)?;
    if base.scenario.controllers != sw.base.scenario.controllers {
        sw.set_base(base)?;
    }
    if let Some(k) = args.point {
        return run_point(&sw, &file, k, &out, args.force, args.allow_long, args.quiet);
    }
    sw.check_work(shard, &format!("wmr sweep {file}"), args.allow_long)?;
    // Shards of one sweep may share the folder (a cluster job): the lock is on each shard's
    // runs file (sweep::run_to_file), not on the folder. A folder wmr did not make only with
    // --force, a link never (docs/output.md).
    let out_dir = OutDir::claim(&out, args.force, "wmr sweep")?;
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
        let source = (!args.no_report).then_some(ReportSource { sweep: Some((&sw, file.as_str())) });
        write_summary(&path, &out, args.quiet, source)?;
    } else if !args.quiet {
        eprintln!("shard {shard}: {} of {} points; merge all shards with `wmr sweep merge DIR FILES…`", report.points, sw.points());
    }
    out_dir.keep();
    Ok(Outcome::Ok)
}

fn merge(
    out: &Path,
    files: &[PathBuf],
    force: bool,
    sweep_arg: Option<&str>,
    no_report: bool,
    quiet: bool,
    registry: &Registry,
) -> Result<Outcome, CliError> {
    let sw = match sweep_arg {
        Some(a) => {
            let sw = Sweep::load_any_with(a, registry)?;
            show::warnings(&sw.base.warnings);
            Some(sw)
        }
        None => None,
    };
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
    let mut out_dir = OutDir::claim(out, force, "wmr sweep merge")?;
    out_dir.lock()?;
    sweep::merge(&path, files)?;
    if !quiet {
        eprintln!("merged {} shard files -> {}", files.len(), path.display());
    }
    let source = (!no_report).then(|| ReportSource { sweep: sw.as_ref().zip(sweep_arg) });
    write_summary(&path, out, quiet, source)?;
    out_dir.keep();
    Ok(Outcome::Ok)
}

/// What `report.html` is made from besides the runs file: the sweep and how it was named on
/// the command line, when known (its axes' kinds and the rerun command).
struct ReportSource<'a> {
    sweep: Option<(&'a Sweep, &'a str)>,
}

/// Writes `summary.csv` and `summary.json` beside a complete runs file, prints the table, and
/// writes `report.html` (with `figures/`) unless `report` is `None`.
fn write_summary(runs: &Path, out: &Path, quiet: bool, report: Option<ReportSource>) -> Result<(), CliError> {
    let s = sweep::summarize(runs)?;
    if let Some((sw, _)) = report.as_ref().and_then(|r| r.sweep) {
        if sw.hash() != s.sweep_hash {
            return Err(format!(
                "{}: was written by the sweep with hash {}, not by the given sweep (hash {}); give the sweep file the shards ran",
                runs.display(),
                s.sweep_hash,
                sw.hash()
            )
            .into());
        }
    }
    for (name, text) in [("summary.csv", s.to_csv()), ("summary.json", s.to_json())] {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    if !quiet {
        print!("{}", show::text(&s.table()));
    }
    let Some(source) = report else { return Ok(()) };
    let spec = match source.sweep {
        Some((sw, arg)) => SweepReportSpec {
            title: format!("sweep {}", show::name(arg)),
            description: format!(
                "{} points × {} replicate(s) × {} controller(s) ({}).",
                sw.points(),
                sw.replicates(),
                sw.controllers.len(),
                sw.controllers.iter().map(|c| c.1.as_str()).collect::<Vec<_>>().join(", ")
            ),
            axes: Some(sw.axes.iter().map(|a| if matches!(a.draw, Draw::Grid(_)) { AxisRole::Grid } else { AxisRole::Random }).collect()),
            rerun: Some(format!(
                "wmr sweep {} --point {{point}} --out {}",
                sh_quote(arg),
                sh_quote(&out.join("points").display().to_string())
            )),
            rerun_note: "Run a command from the folder the sweep was run from (the paths are as given then). It writes \
                         points/point-K.csv, the point's rows exactly as in runs.csv, and points/point-K.toml, the point's scenario \
                         with the replicate's seed, for `wmr run` (logs and figures of every controller of it)."
                .into(),
        },
        None => SweepReportSpec {
            title: format!("sweep {}", show::name(&out.display().to_string())),
            description: String::new(),
            axes: None,
            rerun: None,
            rerun_note: "Give the sweep file to `wmr sweep merge --sweep SWEEP` for commands that rerun a point alone.".into(),
        },
    };
    let r = write_sweep_report(runs, out, &spec)?;
    if !quiet {
        eprintln!("report: {}", r.html.display());
    }
    Ok(())
}

/// A word for a POSIX shell: as it is when it holds only `[A-Za-z0-9_./:=@+,-]`, else in
/// single quotes (a quote inside written `'\''`).
fn sh_quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_./:=@+,-".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// `--point K`: runs point `k` alone into `out/point-K.csv` (the provenance line
/// `# wmr-sweep v1 hash=… point=K points=N`, the runs-file header, the point's rows exactly as
/// `runs.csv` has them) and writes its scenario (`point-K.toml`, or `point-K-rR.toml` per
/// replicate with `seeds`) with the replicate's `simulation.seed`. Files it wrote for this point
/// before are replaced; other files at those names only with `--force`.
fn run_point(sw: &Sweep, file: &str, k: u64, out: &Path, force: bool, allow_long: bool, quiet: bool) -> Result<Outcome, CliError> {
    if k >= sw.points() {
        return Err(format!("--point {k}: the sweep {} has {} points (0 … {})", show::name(file), sw.points(), sw.points() - 1).into());
    }
    sw.check_work(Shard { index: k, count: sw.points() }, &format!("wmr sweep {file} --point {k}"), allow_long)?;
    let out_dir = OutDir::claim(out, force, "wmr sweep --point")?;
    let csv = out.join(format!("point-{k}.csv"));
    let n = sw.replicates();
    let toml_path = |r: u64| if n == 1 { out.join(format!("point-{k}.toml")) } else { out.join(format!("point-{k}-r{r}.toml")) };
    let csv_mark = format!("# wmr-sweep v{} hash={} point={k} points={}", sweep::FORMAT_VERSION, sw.hash(), sw.points());
    let toml_mark = |r: u64| format!("# Point {k} of sweep {} (hash {}), replicate {r}:", show::name(file), sw.hash());
    // A file this command wrote for this very point (its first line says so) is replaced; any
    // other file only with --force.
    let ours = |p: &Path, mark: &str| {
        let first = wmr_sim::io::read_text(p).ok().and_then(|t| t.lines().next().map(str::to_string));
        first.is_some_and(|l| l.starts_with(mark))
    };
    let mut replace = vec![force || ours(&csv, &csv_mark)];
    replace.extend((0..n).map(|r| force || ours(&toml_path(r), &toml_mark(r))));
    for (p, &again) in std::iter::once(csv.clone()).chain((0..n).map(toml_path)).zip(&replace) {
        wmr_sim::io::check_output_file(&p, again)?;
    }
    let result = sw.run_point(k);
    let text = format!("{csv_mark}\n{}\n{}", sw.header(), sw.format_point(&result));
    let write = |p: &Path, bytes: &[u8], again: bool| -> Result<(), CliError> {
        let r = if again { write_atomic(p, bytes) } else { wmr_sim::io::write_new_atomic(p, bytes) };
        r.map_err(|e| format!("{}: {e}", p.display()).into())
    };
    write(&csv, text.as_bytes(), replace[0])?;
    match sw.scenario(k) {
        Ok(loaded) => {
            let selected: Vec<&str> = sw.controllers.iter().map(|c| c.1.as_str()).collect();
            for r in 0..n {
                let mut t = wmr_sim::edit::scenario_table(&loaded)?;
                let seed = sw.run_seed(k, r).unwrap_or(loaded.scenario.simulation.seed);
                if let Some(sim) = t.get_mut("simulation").and_then(toml::Value::as_table_mut) {
                    sim.insert("seed".into(), toml::Value::Integer(i64::try_from(seed).unwrap_or(i64::MAX)));
                }
                let body = toml::to_string(&t).map_err(|e| format!("{}: {e}", toml_path(r).display()))?;
                let head = format!(
                    "{} the base scenario with the point's values and the replicate's\n\
                     # simulation.seed. The sweep ran the controllers {}; `wmr run` runs every controller listed below.\n\n",
                    toml_mark(r),
                    selected.join(", ")
                );
                write(&toml_path(r), (head + &body).as_bytes(), replace[1 + r as usize])?;
            }
        }
        Err(e) => eprintln!("point {k} is invalid, so no scenario file was written: {e}"),
    }
    if !quiet {
        println!(
            "point {k}: {} -> {}",
            sw.axes.iter().zip(&result.params).map(|(a, v)| format!("{}={v}", a.column)).collect::<Vec<_>>().join(" "),
            csv.display()
        );
        for row in &result.rows {
            let rms = row.metrics.map_or("-".to_string(), |m| format!("{}", m.pos_rms_m));
            println!(
                "  replicate {} {:<24} {:<9} pos_rms_m={rms} {}",
                row.replicate,
                show::name(&row.controller),
                row.status.label(),
                show::name(&row.message)
            );
        }
    }
    out_dir.keep();
    Ok(Outcome::Ok)
}
