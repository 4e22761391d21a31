//! Runs every controller of a scenario: CSV logs (optional, full-rate or decimated), streaming
//! metrics (always over every logged row), a decimated copy of the log for figures (optional),
//! and every logged row to a callback that may stop the run ([`Prepared::run_streaming`]).

use crate::build::AnyController;
use crate::error::InputError;
use crate::io::{sanitize, AtomicFile, OutputNames};
use crate::log::{csv_header, decimation_comment, write_csv_row, LogRow};
use crate::metrics::{Metrics, MetricsAccumulator, MetricsSettings};
use crate::run::{RunStatus, Setup};
use crate::scenario::{ControllerSpec, LoadedScenario};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use wmr_core::control::nn::NN_SIGNALS;
use wmr_core::control::Controller;

/// Largest total CSV output of one scenario accepted without `--allow-large-logs`, bytes (2 GB).
pub const MAX_LOG_BYTES: u64 = 2_000_000_000;

/// Most rows per simulated second in a decimated log ([`CsvLogs::decimated`]), Hz: 100 Hz is
/// finer than what the figures draw (at most 4000 points a curve,
/// `wmr_report::MAX_POINTS_PER_SERIES`: about 67 Hz over a 60 s run) and the report's playback
/// (25 Hz). The figures and the report are drawn from rows kept in memory
/// ([`RunOptions::keep_rows`]), not from the CSV, so they are the same whatever the logs keep.
pub const DECIMATED_LOG_HZ: f64 = 100.0;

/// Where the CSV logs go and which logged rows they get.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CsvLogs {
    /// The folder (which must exist): one CSV per controller, named by [`csv_name`].
    pub dir: PathBuf,
    /// Write every `every`-th logged row — the rows whose index `k` (from 0 at t = 0) is a
    /// multiple of `every`, and the run's last logged row (at t = duration, or the last before a
    /// divergence) when it is not one of them; 1 (or 0) writes them all. A decimated log
    /// (`every > 1`) has a comment line that says so right after its header
    /// ([`crate::log::decimation_comment`]).
    pub every: u64,
}

impl CsvLogs {
    /// Full-rate logs: every logged row.
    pub fn full(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), every: 1 }
    }

    /// Logs decimated to at most [`DECIMATED_LOG_HZ`] rows per simulated second
    /// ([`Prepared::decimation`]).
    pub fn decimated(dir: impl Into<PathBuf>, p: &Prepared) -> Self {
        Self { dir: dir.into(), every: p.decimation(DECIMATED_LOG_HZ) }
    }
}

/// What to keep from each run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Write one CSV per controller ([`CsvLogs`]). The metrics are computed from every row of
    /// the run whatever the logs keep.
    pub csv_dir: Option<CsvLogs>,
    /// Keep at most this many log rows in memory per run (evenly decimated); `None` keeps none.
    pub keep_rows: Option<usize>,
}

/// The result of one controller's run.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// Run name (the controller entry's name).
    pub name: String,
    /// Controller kind.
    pub kind: String,
    /// The controller's signals: the names of the values in each kept row's
    /// [`LogRow::signals`].
    pub signals: Vec<wmr_core::control::Signal>,
    /// How the run ended.
    pub status: RunStatus,
    /// Metrics over every logged row (up to divergence, if it diverged), whatever the CSV
    /// keeps ([`CsvLogs::every`]).
    pub metrics: Metrics,
    /// Kept rows (decimated), if asked for.
    pub rows: Vec<LogRow>,
    /// The CSV written, if any.
    pub csv: Option<PathBuf>,
}

/// One run's entry in `wmr run`'s `metrics.json` ([`metrics_json`]) and in the playground's
/// replies (crate `wmr-web`): its name, outcome and metrics, every metric at full precision
/// (serialised as the shortest form that reads back to the same `f64`; a NaN or undefined
/// metric is `null`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RunEntry {
    /// Run name.
    pub name: String,
    /// Controller kind.
    pub kind: String,
    /// `completed` or `diverged` ([`RunStatus::label`]).
    pub status: String,
    /// The status as the console prints it: when and in which state a run diverged.
    pub message: String,
    /// The metrics over every logged row (up to a divergence).
    pub metrics: Metrics,
}

impl RunEntry {
    /// The summary of a run.
    pub fn of(r: &RunRecord) -> Self {
        Self {
            name: r.name.clone(),
            kind: r.kind.clone(),
            status: r.status.label().into(),
            message: r.status.to_string(),
            metrics: r.metrics,
        }
    }
}

/// `wmr run`'s `metrics.json`: `{"scenario": NAME, "runs": [RunEntry, …]}`, pretty-printed,
/// with a final newline.
pub fn metrics_json(scenario: &str, records: &[RunRecord]) -> String {
    #[derive(serde::Serialize)]
    struct File<'a> {
        scenario: &'a str,
        runs: Vec<RunEntry>,
    }
    let file = File { scenario, runs: records.iter().map(RunEntry::of).collect() };
    let mut s = serde_json::to_string_pretty(&file).unwrap_or_else(|e| unreachable!("metrics serialise to JSON: {e}"));
    s.push('\n');
    s
}

/// The process-wide stop request of [`request_stop`].
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every run in progress in this process to stop: an interrupt that a program embedding
/// wmr saw (the Python module's Ctrl-C) while wmr's own code runs. Each logged run checks it at
/// every logged row and ends with [`RunError::Stopped`]; the batches — a study's populations
/// (`experiment::run`), a sweep's chunks (`sweep::run_to_file`, which keeps the points already
/// written, so that the same command resumes), gain tuning and NN training — return an error
/// instead of using results that runs stopped early. It holds until [`clear_stop`].
pub fn request_stop() {
    STOP_REQUESTED.store(true, Ordering::Relaxed);
}

/// Whether [`request_stop`] was called (and not cleared since).
pub fn stop_requested() -> bool {
    STOP_REQUESTED.load(Ordering::Relaxed)
}

/// Withdraws a stop request, before the next call that should run.
pub fn clear_stop() {
    STOP_REQUESTED.store(false, Ordering::Relaxed);
}

/// Errors of a batch of runs: bad input (before anything ran) or output failure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// Writing output failed.
    #[error("{}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The row callback of [`Prepared::run_streaming`] stopped the run (an interrupt, memory
    /// that could not be had: it knows why), or a stop was requested ([`request_stop`]).
    #[error("the run was stopped by its caller")]
    Stopped,
}

/// A scenario with all its controllers built: everything that can fail on input has been
/// checked when this exists.
pub struct Prepared {
    /// The scenario.
    pub loaded: LoadedScenario,
    /// Its run setup.
    pub setup: Setup,
    /// Controller entries and their built controllers.
    pub controllers: Vec<(ControllerSpec, AnyController)>,
}

impl Prepared {
    /// Builds the setup and every controller of a loaded scenario.
    pub fn new(loaded: LoadedScenario) -> Result<Self, InputError> {
        let setup = crate::build::setup(&loaded)?;
        let mut controllers = Vec::new();
        for spec in loaded.controllers() {
            let c = crate::build::controller(&loaded, &spec)?;
            controllers.push((spec, c));
        }
        Ok(Self { loaded, setup, controllers })
    }

    /// The metrics settings of this scenario's runs.
    pub fn metrics_settings(&self) -> MetricsSettings {
        let s = &self.loaded.scenario;
        s.metrics.settings(self.setup.control_period() * self.setup.log_every as f64, s.simulation.duration, self.setup.torque_limit)
    }

    /// Rows each run's CSV will have, and an estimate of its size in bytes (about 18 bytes a
    /// number).
    pub fn log_estimate(&self) -> (u64, u64) {
        self.log_estimate_every(1)
    }

    /// [`log_estimate`](Self::log_estimate) for logs that keep every `every`-th row
    /// ([`CsvLogs::every`]).
    pub fn log_estimate_every(&self, every: u64) -> (u64, u64) {
        let rows = self.rows_per_run().div_ceil(every.max(1));
        // The widest log of the scenario's controllers (the NN's weight columns at least, as
        // the estimate has always counted them).
        let signals = self.controllers.iter().map(|(_, c)| c.signals().len()).max().unwrap_or(0).max(NN_SIGNALS.len());
        let cols = crate::log::csv_header(self.setup.columns(&[])).split(',').count() as u64 + signals as u64;
        (rows, rows.saturating_mul(cols).saturating_mul(18))
    }

    /// Refuses (with the estimate) a run whose CSV logs would exceed [`MAX_LOG_BYTES`] in total,
    /// unless `allow` (the CLI's `--allow-large-logs`; `--force`, which only lets a command
    /// write into a non-empty folder, does not lift it): a typo such as `duration = 1e9` must
    /// not fill the disk.
    pub fn check_log_size(&self, allow: bool) -> Result<(), InputError> {
        self.check_log_size_every(allow, 1)
    }

    /// [`check_log_size`](Self::check_log_size) for logs that keep every `every`-th row.
    pub fn check_log_size_every(&self, allow: bool, every: u64) -> Result<(), InputError> {
        let (rows, bytes) = self.log_estimate_every(every);
        let total = bytes.saturating_mul(self.controllers.len() as u64);
        if total > MAX_LOG_BYTES && !allow {
            let sim = &self.loaded.scenario.simulation;
            return Err(InputError::one(
                &self.loaded.origin,
                crate::error::InputIssue::new(
                    "simulation.duration",
                    sim.duration,
                    format!(
                        "a run whose logs fit in {} GB: this one would write about {:.1} GB ({rows} rows per controller, {} controllers); \
                         raise simulation.log_every (now {}), shorten the run, or pass --allow-large-logs",
                        MAX_LOG_BYTES / 1_000_000_000,
                        total as f64 / 1e9,
                        self.controllers.len(),
                        sim.log_every
                    ),
                ),
            ));
        }
        Ok(())
    }

    /// Plant steps of one controller's run: ticks × plant steps per tick (the nominal count
    /// with Dormand–Prince), the unit of [`crate::work`].
    pub fn plant_steps(&self) -> u64 {
        crate::work::plant_steps(&self.loaded.scenario.simulation)
    }

    /// Refuses (with the estimate) running every controller of this scenario once when that is
    /// more than [`crate::work::MAX_PLANT_STEPS`] plant steps, unless `allow` (`--allow-long`).
    pub fn check_work(&self, what: &str, allow: bool) -> Result<(), crate::work::TooMuchWork> {
        let n = self.controllers.len() as u64;
        crate::work::check_plant_steps(
            what,
            self.plant_steps().saturating_mul(n),
            &format!("{n} controllers × {} ticks × {} plant steps a tick", self.setup.ticks, self.setup.substeps),
            "shorten simulation.duration or lengthen simulation.plant_step",
            allow,
        )
    }

    /// Runs controller `i` (see [`run_one`]).
    pub fn run(&self, i: usize, opts: &RunOptions) -> Result<RunRecord, RunError> {
        let (spec, ctrl) = &self.controllers[i];
        run_one_impl(self, spec, ctrl.clone(), opts, None, None)
    }

    /// [`run`](Self::run), calling `progress(n)` as the log rows are produced (with the number
    /// of rows since the last call, every [`PROGRESS_ROWS`] rows and at the end): the run's
    /// rows are `ticks / log_every + 1` (fewer if it diverges).
    pub fn run_with_progress(&self, i: usize, opts: &RunOptions, progress: &dyn Fn(u64)) -> Result<RunRecord, RunError> {
        let (spec, ctrl) = &self.controllers[i];
        run_one_impl(self, spec, ctrl.clone(), opts, Some(progress), None)
    }

    /// [`run`](Self::run), handing every logged row to `on_row` as it is produced (after the
    /// metrics, the CSV and the kept rows have taken it), for callers that keep rows their own
    /// way: `ControlFlow::Break` stops the run there and it returns [`RunError::Stopped`]
    /// (nothing is written: a CSV being written is discarded).
    pub fn run_streaming(&self, i: usize, opts: &RunOptions, on_row: &mut RowCallback<'_>) -> Result<RunRecord, RunError> {
        let (spec, ctrl) = &self.controllers[i];
        run_one_impl(self, spec, ctrl.clone(), opts, None, Some(on_row))
    }

    /// The decimation that keeps at most `max_hz` logged rows per simulated second: every
    /// `k`-th logged row with `k = ⌈1 / (max_hz · Δt_log)⌉` (at least 1), `Δt_log =
    /// control_period · log_every`, so a kept row is one every `k · Δt_log` seconds
    /// (1 kHz control, `log_every = 1`, 100 Hz: `k = 10`, every 0.01 s). A ratio within 10⁻⁹
    /// of a whole number counts as that number (`0.01 / 0.001` is 10, not 11).
    pub fn decimation(&self, max_hz: f64) -> u64 {
        let ratio = 1.0 / (max_hz * self.setup.control_period() * self.setup.log_every as f64);
        if !ratio.is_finite() || ratio <= 1.0 {
            return 1;
        }
        let k = ratio.round();
        let k = if (ratio - k).abs() <= 1e-9 * ratio { k } else { ratio.ceil() };
        (k as u64).max(1)
    }

    /// Log rows of one controller's run (`ticks / log_every + 1`).
    pub fn rows_per_run(&self) -> u64 {
        (self.setup.ticks / self.setup.log_every).saturating_add(1)
    }

    /// Runs every controller in order.
    pub fn run_all(&self, opts: &RunOptions) -> Result<Vec<RunRecord>, RunError> {
        (0..self.controllers.len()).map(|i| self.run(i, opts)).collect()
    }
}

/// The stem every file of a scenario's runs starts with — its CSV logs
/// (`STEM_CONTROLLER.csv`, [`csv_name`]), its figures (`STEM_KIND.svg`, `wmr_report::file_stem`),
/// its box plots and its animation (`STEM_animation.gif`): the scenario's name made safe by
/// [`sanitize`] (unchanged when it is already made of `[A-Za-z0-9_-]` and at most 64
/// characters; otherwise with every other character replaced by `_` and `-` plus 8 hex digits
/// of the name's hash appended). The rule depends on the name alone, never on the other
/// scenarios of an invocation, so a scenario's files have the same names in `wmr run`,
/// `wmr compare` and every later run; names that would still clash are refused before anything
/// runs ([`claim_csv_names`], `wmr_sim::study::check_names`).
///
/// ```
/// use wmr_sim::runner::{csv_name, scenario_stem};
/// assert_eq!(scenario_stem("circle"), "circle");
/// let stem = scenario_stem("my heavy circle");
/// assert!(stem.starts_with("my_heavy_circle-") && stem.len() == "my_heavy_circle-".len() + 8);
/// assert!(csv_name("my heavy circle", "nn").starts_with(&format!("{stem}_")));
/// ```
pub fn scenario_stem(scenario: &str) -> String {
    sanitize(scenario)
}

/// The CSV file name of a run: `STEM_CONTROLLER.csv`, the [`scenario_stem`] and the
/// [`sanitize`]d controller name.
pub fn csv_name(scenario: &str, controller: &str) -> String {
    format!("{}_{}.csv", scenario_stem(scenario), sanitize(controller))
}

/// Claims the CSV file of every controller of `s` (as `{dir}{csv_name}`; `dir` is a prefix
/// such as `"runs/"` or `""`) in `names`, before anything runs. Two runs of one invocation that
/// would write the same file — names that differ only in characters [`sanitize`] replaces
/// beyond its hash suffix, in letter case, or across scenarios (`a` + `b_c` and `a_b` + `c`) —
/// are a bad-input error naming both entries.
pub fn claim_csv_names(s: &LoadedScenario, dir: &str, names: &mut OutputNames) -> Result<(), InputError> {
    for (i, c) in s.controllers().iter().enumerate() {
        let file = format!("{dir}{}", csv_name(&s.scenario.name, c.name()));
        let owner = format!("{} controller[{i}] \"{}\" of scenario \"{}\"", s.origin, c.name(), s.scenario.name);
        names.claim(&file, owner).map_err(|e| {
            InputError::one(
                &s.origin,
                crate::error::InputIssue::new(
                    format!("controller[{i}].name"),
                    format!("\"{}\"", c.name()),
                    format!(
                        "a name whose log file differs from every other run's: `{}` is also the file of {} \
                         (names must still differ after sanitising to [A-Za-z0-9_-] and ignoring letter case)",
                        e.file, e.first
                    ),
                ),
            )
        })?;
    }
    Ok(())
}

/// Every `every`-th row of a stream of logged rows, and its last one: the rows a decimated log
/// keeps ([`CsvLogs::every`]) — those whose index `k` (from 0) is a multiple of `every`, plus the
/// stream's last row when it is not one of them.
///
/// ```
/// use wmr_sim::runner::EveryKth;
/// // 10 rows, every 4th: rows 0, 4, 8 and the last, 9.
/// assert_eq!(EveryKth::kept(10, 4), 4);
/// assert_eq!((EveryKth::kept(0, 4), EveryKth::kept(1, 4), EveryKth::kept(9, 4), EveryKth::kept(10, 1)), (0, 1, 3, 10));
/// ```
#[derive(Clone, Debug)]
pub struct EveryKth {
    every: u64,
    index: u64,
    pending: Option<LogRow>,
}

impl EveryKth {
    /// Keeps every `every`-th row (0 counts as 1: every row).
    pub fn new(every: u64) -> Self {
        Self { every: every.max(1), index: 0, pending: None }
    }

    /// The stream's next row: `true` when it is kept now (its index is a multiple of `every`);
    /// otherwise it is held as the possible last row, for [`finish`](Self::finish).
    #[inline]
    pub fn keep(&mut self, row: &LogRow) -> bool {
        let keep = self.index.is_multiple_of(self.every);
        self.index += 1;
        self.pending = if keep { None } else { Some(*row) };
        keep
    }

    /// The end of the stream: its last row, when [`keep`](Self::keep) did not keep it.
    pub fn finish(self) -> Option<LogRow> {
        self.pending
    }

    /// How many of a stream of `rows` rows are kept: `⌈(rows − 1)/every⌉ + 1` (none of none).
    pub fn kept(rows: u64, every: u64) -> u64 {
        match rows {
            0 => 0,
            n => (n - 1).div_ceil(every.max(1)) + 1,
        }
    }
}

/// Most rows [`RunOptions::keep_rows`] reserves room for before a run; more are made room for
/// as they come, so that a run that diverges early, or a huge one, does not reserve its whole
/// log up front.
const RESERVED_ROWS: usize = 4096;

/// Rows between two calls of a [`Prepared::run_with_progress`] callback.
pub const PROGRESS_ROWS: u64 = 4096;

/// Runs one controller of a prepared scenario.
pub fn run_one(p: &Prepared, spec: &ControllerSpec, ctrl: AnyController, opts: &RunOptions) -> Result<RunRecord, RunError> {
    run_one_impl(p, spec, ctrl, opts, None, None)
}

fn run_one_impl(
    p: &Prepared,
    spec: &ControllerSpec,
    mut ctrl: AnyController,
    opts: &RunOptions,
    progress: Option<&dyn Fn(u64)>,
    mut on_row: Option<&mut RowCallback<'_>>,
) -> Result<RunRecord, RunError> {
    let setup = &p.setup;
    let signals = ctrl.signals().to_vec();
    let cols = setup.columns(&signals);
    let out_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RunError::Output { path: path.clone(), source }
    };
    let csv_every = opts.csv_dir.as_ref().map_or(1, |l| l.every.max(1));
    let mut file = match &opts.csv_dir {
        Some(logs) => {
            let path = logs.dir.join(csv_name(&p.loaded.scenario.name, spec.name()));
            let mut f = AtomicFile::create(&path).map_err(out_err(&path))?;
            writeln!(f, "{}", csv_header(cols)).map_err(out_err(&path))?;
            if csv_every > 1 {
                let spacing = csv_every.saturating_mul(setup.log_every) as f64 * setup.control_period();
                writeln!(f, "{}", decimation_comment(csv_every, spacing)).map_err(out_err(&path))?;
            }
            Some((f, path, EveryKth::new(csv_every)))
        }
        None => None,
    };
    let settings = p.metrics_settings().with_signals(cols.signals);
    let mut acc = MetricsAccumulator::new(settings);
    let logged = p.rows_per_run();
    let keep_every = opts.keep_rows.map(|n| logged.div_ceil(n.max(1) as u64).max(1));
    let mut rows = Vec::with_capacity(opts.keep_rows.map_or(0, |n| n.min(logged as usize).min(RESERVED_ROWS)));
    let mut index = 0u64;
    let observer = crate::build::observer(&p.loaded, spec);
    if stop_requested() {
        return Err(RunError::Stopped);
    }
    let summary = ctrl.simulate(setup, observer, |row: &LogRow| {
        if stop_requested() {
            return Err(Stop::Caller);
        }
        if settings.covers(row.t) {
            acc.push(row);
        }
        if let Some(k) = keep_every {
            if index.is_multiple_of(k) {
                rows.push(*row);
            }
        }
        index += 1;
        if let Some(f) = progress {
            if index.is_multiple_of(PROGRESS_ROWS) {
                f(PROGRESS_ROWS);
            }
        }
        if let Some((f, _, every)) = &mut file {
            if every.keep(row) {
                write_csv_row(f.writer(), cols, row).map_err(Stop::Io)?;
            }
        }
        match on_row.as_mut().map(|o| o(row)) {
            Some(ControlFlow::Break(())) => Err(Stop::Caller),
            _ => Ok(()),
        }
    });
    if let Some(f) = progress {
        f(index % PROGRESS_ROWS);
    }
    let summary = match summary {
        Ok(s) => s,
        Err(Stop::Caller) => return Err(RunError::Stopped),
        Err(Stop::Io(source)) => return Err(RunError::Output { path: file.map(|(_, path, _)| path).unwrap_or_default(), source }),
    };
    let csv = match file {
        Some((mut f, path, every)) => {
            // A decimated log's last row, when it was not written: the run's last logged row always is.
            if let Some(row) = every.finish() {
                write_csv_row(f.writer(), cols, &row).map_err(out_err(&path))?;
            }
            if let RunStatus::Diverged { .. } = summary.status {
                writeln!(f, "# status: {}", summary.status).map_err(out_err(&path))?;
            }
            Some(f.commit().map_err(out_err(&path))?)
        }
        None => None,
    };
    Ok(RunRecord {
        name: spec.name().to_string(),
        kind: spec.kind().to_string(),
        signals,
        status: summary.status,
        metrics: acc.finish(),
        rows,
        csv,
    })
}

/// The row callback of [`Prepared::run_streaming`]: `Break` stops the run.
pub type RowCallback<'a> = dyn FnMut(&LogRow) -> ControlFlow<()> + 'a;

/// Why a run's row sink stopped it: writing its CSV failed, or the caller's row callback said so.
enum Stop {
    Io(std::io::Error),
    Caller,
}
