//! The study tools — `compare`, `sweep`, `train`, `identify` — and any other command, run by the
//! CLI's own code in this process ([`wmr_cli::run_from`]), without the GIL and with rayon's
//! threads: what they compute, decide and write is the CLI's by construction. Their output
//! folder's files are then read back into Python objects.

use crate::controller::registry;
use crate::convert::{csv_columns, json_file_to_py, Failure};
use crate::Error;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use wmr_sim::scenario::{BuiltinSpec, ControllerSpec, LoadedScenario, NnInit, ReferenceSpec};

/// Runs `wmr ARGS…` (without the program name) in this process, with the Python controller
/// kinds registered so far; the CLI's own printing goes to the process's stdout and stderr.
/// Returns the exit status the `wmr` program would have: 0 success, 1 a run failed (diverged)
/// or `train --strict` refused its weights; bad input raises `wmr.InputError`, other failures
/// `wmr.Error` (the CLI's exit status 2).
#[pyfunction]
pub fn cli(py: Python<'_>, args: Vec<OsString>) -> PyResult<u8> {
    let outcome = run_cli(py, args)?;
    Ok(if outcome { 0 } else { 1 })
}

/// `wmr ARGS…` without the GIL: `true` when every run completed.
fn run_cli(py: Python<'_>, args: Vec<OsString>) -> PyResult<bool> {
    let registry = registry()?;
    let argv: Vec<OsString> = std::iter::once(OsString::from("wmr")).chain(args).collect();
    let r = crate::controller::interruptible(py, move || {
        wmr_cli::run_from(argv, &registry).map(|o| o == wmr_cli::Outcome::Ok).map_err(Failure::of)
    });
    crate::controller::stopped(r)
}

/// Where a command's files go: the folder asked for, or a temporary one (removed when the
/// result object is garbage collected).
struct OutFolder {
    path: PathBuf,
    temp: Option<tempfile::TempDir>,
}

impl OutFolder {
    fn new(out: Option<PathBuf>, leaf: &str) -> PyResult<Self> {
        match out {
            Some(path) => Ok(Self { path, temp: None }),
            None => {
                let t = temp_dir("wmr-")?;
                Ok(Self { path: t.path().join(leaf), temp: Some(t) })
            }
        }
    }
}

/// The scenario arguments of a command: names and paths as given; a `wmr.Scenario` written to a
/// TOML file in `dir` (its relative file paths — a CSV reference, weight files, open-loop logs —
/// made absolute, so that they still name the same files).
fn scenario_args(py: Python<'_>, items: &Bound<'_, PyAny>, dir: &Path) -> PyResult<Vec<OsString>> {
    let list: Vec<Bound<'_, PyAny>> =
        if items.extract::<PyRef<'_, crate::scenario::Scenario>>().is_ok() || items.extract::<PathBuf>().is_ok() {
            vec![items.clone()]
        } else {
            items.try_iter()?.collect::<PyResult<_>>()?
        };
    let mut out = Vec::new();
    for (i, item) in list.iter().enumerate() {
        if let Ok(s) = item.extract::<PyRef<'_, crate::scenario::Scenario>>() {
            let loaded = absolute(s.loaded.clone());
            let table = wmr_sim::edit::scenario_table(&loaded).map_err(|e| crate::convert::input_error(py, &e))?;
            let text = toml::to_string(&table).map_err(|e| Error::new_err(format!("{}: cannot write as TOML: {e}", loaded.origin)))?;
            let path = dir.join(format!("scenario-{i}.toml"));
            std::fs::write(&path, text).map_err(|e| Error::new_err(format!("{}: {e}", path.display())))?;
            out.push(path.into_os_string());
        } else {
            let p: PathBuf = item
                .extract()
                .map_err(|_| pyo3::exceptions::PyTypeError::new_err("scenarios: expected wmr.Scenario objects, paths or built-in names"))?;
            out.push(p.into_os_string());
        }
    }
    Ok(out)
}

/// `loaded` with its relative file paths made absolute (the folder they are relative to made
/// absolute first).
fn absolute(mut l: LoadedScenario) -> LoadedScenario {
    let base = std::path::absolute(&l.base_dir).unwrap_or_else(|_| l.base_dir.clone());
    let fix = |p: &mut PathBuf| {
        if p.is_relative() {
            *p = base.join(&*p);
        }
    };
    if let ReferenceSpec::Csv { path } = &mut l.scenario.reference {
        fix(path);
    }
    for c in &mut l.scenario.controllers {
        match c {
            ControllerSpec::Builtin(BuiltinSpec::Nn { network, .. }) => {
                if let Some(w) = network.weights.as_mut().filter(|w| w.as_os_str() != NnInit::TRAINED) {
                    fix(w);
                }
            }
            ControllerSpec::Builtin(BuiltinSpec::OpenLoop { path, .. }) => fix(path),
            _ => {}
        }
    }
    l.base_dir = base;
    l
}

fn flag(args: &mut Vec<OsString>, name: &str, on: bool) {
    if on {
        args.push(name.into());
    }
}

fn opt(args: &mut Vec<OsString>, name: &str, value: Option<impl ToString>) {
    if let Some(v) = value {
        args.push(name.into());
        args.push(v.to_string().into());
    }
}

/// A new temporary folder (removed when dropped) whose name starts with `prefix`.
fn temp_dir(prefix: &str) -> PyResult<tempfile::TempDir> {
    tempfile::Builder::new().prefix(prefix).tempdir().map_err(|e| Error::new_err(format!("cannot make a temporary folder: {e}")))
}

/// The files of `wmr compare`: the study's metrics, populations, intervals and verdicts.
#[pyclass(frozen, module = "wmr")]
pub struct Study {
    /// The output folder (metrics, replicates, statistics, verdicts, report.html, figures/).
    #[pyo3(get)]
    out: PathBuf,
    /// Whether every showcase run completed (the CLI's exit status 0).
    #[pyo3(get)]
    completed: bool,
    /// `metrics.json`: one dict per scenario and controller (the runs as written).
    #[pyo3(get)]
    metrics: Py<PyAny>,
    /// `statistics.json`: per scenario, controller and metric, the statistics over the replicates.
    #[pyo3(get)]
    statistics: Py<PyAny>,
    /// `verdicts.json`: each claim of the seed paper, its outcome (`reproduced`, `refuted`,
    /// `inconclusive`) and its evidence.
    #[pyo3(get)]
    verdicts: Py<PyAny>,
    /// `replicates.csv` as columns: every run of every replicate.
    #[pyo3(get)]
    replicates: Py<PyDict>,
    /// `differences.csv` as columns: paired differences to each scenario's reference row, with
    /// 95 % intervals.
    #[pyo3(get)]
    differences: Py<PyDict>,
    /// `pareto.csv` as columns: the gain sweeps (effort against error).
    #[pyo3(get)]
    pareto: Py<PyDict>,
    _temp: Option<tempfile::TempDir>,
}

#[pymethods]
impl Study {
    /// The study's table for one metric (default the headline, RMS position error after the
    /// transient, m): one dict per scenario and controller with `scenario`, `controller`,
    /// `role`, `n`, `mean`, `std`, `median`, `p5`, `p95` and, against the scenario's reference
    /// row, `diff_ci95` (`(low, high)` of the paired difference, or None).
    #[pyo3(signature = (metric = wmr_sim::experiment::HEADLINE))]
    fn table<'py>(&self, py: Python<'py>, metric: &str) -> PyResult<Bound<'py, PyList>> {
        let rows = PyList::empty(py);
        let diffs = self.differences.bind(py);
        let col = |name: &str| -> PyResult<Bound<'py, PyAny>> {
            diffs.get_item(name)?.ok_or_else(|| Error::new_err(format!("differences.csv has no column {name}")))
        };
        let (d_scn, d_ctl, d_met, d_lo, d_hi) = (col("scenario")?, col("controller")?, col("metric")?, col("ci95_low")?, col("ci95_high")?);
        let n_diffs = d_scn.len()?;
        for entry in self.statistics.bind(py).try_iter()? {
            let e = entry?;
            if e.get_item("metric")?.extract::<String>()? != metric {
                continue;
            }
            let row = PyDict::new(py);
            let (scenario, controller) = (e.get_item("scenario")?, e.get_item("controller")?);
            row.set_item("scenario", &scenario)?;
            row.set_item("controller", &controller)?;
            row.set_item("role", e.get_item("role")?)?;
            let stats = e.get_item("stats")?;
            for k in ["n", "mean", "std", "median", "p5", "p95"] {
                row.set_item(k, if stats.is_none() { py.None().into_bound(py) } else { stats.get_item(k)? })?;
            }
            let mut ci = py.None().into_bound(py);
            for i in 0..n_diffs {
                if d_scn.get_item(i)?.eq(&scenario)? && d_ctl.get_item(i)?.eq(&controller)? && d_met.get_item(i)?.eq(metric)? {
                    let (lo, hi): (f64, f64) = (d_lo.get_item(i)?.extract()?, d_hi.get_item(i)?.extract()?);
                    if lo.is_finite() && hi.is_finite() {
                        ci = (lo, hi).into_pyobject(py)?.into_any();
                    }
                }
            }
            row.set_item("diff_ci95", ci)?;
            rows.append(row)?;
        }
        Ok(rows)
    }

    fn __repr__(&self) -> String {
        format!("wmr.Study(out={:?}, completed={})", self.out, self.completed)
    }
}

/// Reproduces the seed study (`wmr compare`): offline training of the NN (cached in `cache`),
/// every scenario (`wmr.Scenario` objects, files or built-in names; default the study's
/// three) as a population of `replicates` paired replicates with every controller, the gain
/// sweeps, three-outcome verdicts, and (unless `figures=False`) figures and report.html.
///
/// `failure_share`: the share of the replicates by which one controller's failed runs must
/// exceed the other's to decide a comparison (docs/study.md, "Failed runs count").
/// `trajectories`: claim 3's trajectory set (a file or the built-in `"trajectories"`), which
/// runs by default only when no scenarios are given (docs/study.md, "Claim 3").
/// `envelope`: an earlier `wmr envelope` output folder whose outcomes go into report.html
/// (docs/envelope.md, "In the study's report").
/// `out`: the output folder (must be absent or empty unless `force`); None: a temporary folder,
/// removed with the returned `wmr.Study`. `logs`: per-run CSVs under runs/ (`"decimated"`,
/// `"full"` or `"none"`). Runs without the GIL, on every core (RAYON_NUM_THREADS).
#[pyfunction]
#[pyo3(signature = (scenarios = None, out = None, *, replicates = 20, seed = 1, sweep_replicates = 3, extra_rows = true,
    failure_share = wmr_sim::stats::FAILURE_SHARE, trajectories = None, envelope = None, figures = true, logs = "decimated", cache = PathBuf::from(".wmr-cache"), retrain = false, force = false,
    allow_long = false, allow_large_logs = false))]
#[allow(clippy::too_many_arguments)]
pub fn compare(
    py: Python<'_>,
    scenarios: Option<Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    replicates: u64,
    seed: u64,
    sweep_replicates: u64,
    extra_rows: bool,
    failure_share: f64,
    trajectories: Option<PathBuf>,
    envelope: Option<PathBuf>,
    figures: bool,
    logs: &str,
    cache: PathBuf,
    retrain: bool,
    force: bool,
    allow_long: bool,
    allow_large_logs: bool,
) -> PyResult<Study> {
    let folder = OutFolder::new(out, "compare")?;
    let inputs = temp_dir("wmr-inputs-")?;
    let mut args: Vec<OsString> = vec!["compare".into()];
    if let Some(s) = &scenarios {
        args.extend(scenario_args(py, s, inputs.path())?);
    }
    args.extend(["--out".into(), folder.path.clone().into_os_string(), "--quiet".into(), "--cache".into(), cache.into_os_string()]);
    opt(&mut args, "--replicates", Some(replicates));
    opt(&mut args, "--seed", Some(seed));
    opt(&mut args, "--sweep-replicates", Some(sweep_replicates));
    opt(&mut args, "--failure-share", Some(failure_share));
    opt(&mut args, "--logs", Some(logs));
    opt(&mut args, "--trajectories", trajectories.as_ref().map(|p| p.display()));
    opt(&mut args, "--envelope", envelope.as_ref().map(|p| p.display()));
    flag(&mut args, "--no-extra-rows", !extra_rows);
    flag(&mut args, "--no-figures", !figures);
    flag(&mut args, "--retrain", retrain);
    flag(&mut args, "--force", force);
    flag(&mut args, "--allow-long", allow_long);
    flag(&mut args, "--allow-large-logs", allow_large_logs);
    let completed = run_cli(py, args)?;
    let o = &folder.path;
    Ok(Study {
        out: o.clone(),
        completed,
        metrics: json_file_to_py(py, &o.join("metrics.json"))?.unbind(),
        statistics: json_file_to_py(py, &o.join("statistics.json"))?.unbind(),
        verdicts: json_file_to_py(py, &o.join("verdicts.json"))?.unbind(),
        replicates: csv_columns(py, &o.join("replicates.csv"))?.unbind(),
        differences: csv_columns(py, &o.join("differences.csv"))?.unbind(),
        pareto: csv_columns(py, &o.join("pareto.csv"))?.unbind(),
        _temp: folder.temp,
    })
}

/// The files of `wmr sweep`.
#[pyclass(frozen, module = "wmr")]
pub struct SweepResult {
    /// The output folder.
    #[pyo3(get)]
    out: PathBuf,
    /// Whether every run completed (the CLI's exit status 0).
    #[pyo3(get)]
    completed: bool,
    /// The runs file (`runs.csv`, or this shard's) as columns: one row per point, replicate and
    /// controller, in the file's order (docs/sweeps.md).
    #[pyo3(get)]
    runs: Py<PyDict>,
    /// `summary.json` (per controller), or None for a shard (merge the shards first).
    #[pyo3(get)]
    summary: Py<PyAny>,
    _temp: Option<tempfile::TempDir>,
}

#[pymethods]
impl SweepResult {
    fn __repr__(&self) -> String {
        format!("wmr.SweepResult(out={:?}, completed={})", self.out, self.completed)
    }
}

/// Runs a sweep (`wmr sweep`): a sweep file or a built-in one (`payload_mc`, `ct_gain_grid`,
/// `nn_width`), over `threads` worker threads (default RAYON_NUM_THREADS, else every core; the
/// rows do not depend on it), optionally one `shard` `"I/N"`. `out`: the output folder (an
/// existing complete run there is kept and read unless `force`); None: a temporary one,
/// removed with the result. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (sweep, out = None, *, threads = None, shard = None, force = false, allow_long = false, report = true))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    sweep: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
    shard: Option<String>,
    force: bool,
    allow_long: bool,
    report: bool,
) -> PyResult<SweepResult> {
    let folder = OutFolder::new(out, "sweep")?;
    let mut args: Vec<OsString> =
        vec!["sweep".into(), sweep.into_os_string(), "--out".into(), folder.path.clone().into_os_string(), "--quiet".into()];
    opt(&mut args, "--threads", threads);
    opt(&mut args, "--shard", shard.as_deref());
    flag(&mut args, "--force", force);
    flag(&mut args, "--allow-long", allow_long);
    flag(&mut args, "--no-report", !report);
    let completed = run_cli(py, args)?;
    let o = &folder.path;
    let runs_file = match &shard {
        Some(s) => {
            let (i, n) = s.split_once('/').unwrap_or((s, ""));
            o.join(format!("runs.shard-{}-of-{}.csv", i.trim(), n.trim()))
        }
        None => o.join("runs.csv"),
    };
    let summary = o.join("summary.json");
    Ok(SweepResult {
        out: o.clone(),
        completed,
        runs: csv_columns(py, &runs_file)?.unbind(),
        summary: if shard.is_none() && summary.exists() { json_file_to_py(py, &summary)?.unbind() } else { py.None() },
        _temp: folder.temp,
    })
}

/// Trains the NN inverse model offline (`wmr train`) and writes the weight file `out`
/// (docs/weights.md): on the built-in excitation runs of `robot`'s true robot, or on logged
/// runs `csv` (CSV logs of `wmr run`; the last is the validation set). Returns the weight file
/// as a dict (`meta` holds the training report: RMSEs, epochs, settings), or None when
/// `strict` refused weights worse than the untrained network. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (out, *, robot = "study_line", csv = Vec::new(), settings = None, hidden = None, epochs = None, seed = None,
    force = false, strict = false, allow_long = false))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    out: PathBuf,
    robot: &str,
    csv: Vec<PathBuf>,
    settings: Option<PathBuf>,
    hidden: Option<usize>,
    epochs: Option<usize>,
    seed: Option<u64>,
    force: bool,
    strict: bool,
    allow_long: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut args: Vec<OsString> =
        vec!["train".into(), "--out".into(), out.clone().into_os_string(), "--quiet".into(), "--robot".into(), robot.into()];
    if !csv.is_empty() {
        args.push("--csv".into());
        args.extend(csv.into_iter().map(PathBuf::into_os_string));
    }
    opt(&mut args, "--settings", settings.map(|p| p.display().to_string()));
    opt(&mut args, "--hidden", hidden);
    opt(&mut args, "--epochs", epochs);
    opt(&mut args, "--seed", seed);
    flag(&mut args, "--force", force);
    flag(&mut args, "--strict", strict);
    flag(&mut args, "--allow-long", allow_long);
    if run_cli(py, args)? {
        json_file_to_py(py, &out)
    } else {
        Ok(py.None().into_bound(py))
    }
}

/// Identifies the robot's dynamic parameters — m, I, m_c d, each wheel's viscous and Coulomb
/// friction — by least squares (`wmr identify`, docs/identify.md) from logged runs (`logs`: CSV
/// logs of `wmr run`, every tick, ideal actuators) or, without logs, from the built-in
/// excitation runs on `robot`'s true robot. Returns the full report as a dict (estimates, 95 %
/// intervals, fit quality, warnings, the identified `model`); `out` also writes the `[model]`
/// table as TOML. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (logs = Vec::new(), *, robot = "study_line", out = None, smoothing = None, block_duration = None, force = false))]
pub fn identify<'py>(
    py: Python<'py>,
    logs: Vec<PathBuf>,
    robot: &str,
    out: Option<PathBuf>,
    smoothing: Option<f64>,
    block_duration: Option<f64>,
    force: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let inputs = temp_dir("wmr-inputs-")?;
    let json = inputs.path().join("identify.json");
    let mut args: Vec<OsString> = vec!["identify".into()];
    args.extend(logs.into_iter().map(PathBuf::into_os_string));
    args.extend(["--robot".into(), robot.into(), "--json".into(), json.clone().into_os_string()]);
    opt(&mut args, "--out", out.map(|p| p.display().to_string()));
    opt(&mut args, "--smoothing", smoothing);
    opt(&mut args, "--block-duration", block_duration);
    flag(&mut args, "--force", force);
    run_cli(py, args)?;
    json_file_to_py(py, &json)
}
