//! `wmr.run`: every controller of a scenario, each run's log as numpy arrays.

use crate::convert::Failure;
use numpy::PyArray1;
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict};
use std::collections::TryReserveError;
use std::ops::ControlFlow;
use std::path::PathBuf;
use wmr_core::control::Controller;
use wmr_sim::log::LogRow;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{EveryKth, Prepared, RunOptions, RunRecord};

/// One controller's run: every logged column (the CSV columns of `wmr run`, docs/output.md) as a
/// numpy array, the run's metrics and how it ended.
#[pyclass(frozen, module = "wmr")]
pub struct Run {
    /// Run name (the controller entry's `name`).
    #[pyo3(get)]
    name: String,
    /// Controller kind.
    #[pyo3(get)]
    kind: String,
    /// `"completed"` or `"diverged"`.
    #[pyo3(get)]
    status: &'static str,
    /// For a diverged run: `{"t": s, "cause": str, "state": [x, y, θ, v, ω, i_R, i_L]}`; else None.
    #[pyo3(get)]
    divergence: Option<Py<PyDict>>,
    /// The metrics over every logged row (up to divergence), by name (docs/metrics.md); None
    /// where a metric is undefined for the run.
    #[pyo3(get)]
    metrics: Py<PyDict>,
    names: Vec<String>,
    arrays: Vec<Py<PyArray1<f64>>>,
    rows: usize,
}

impl Run {
    /// The run's object: its record (status, metrics) and the columns it kept.
    fn of(py: Python<'_>, rec: RunRecord, log: Log) -> PyResult<Self> {
        // The vectors move into numpy (no copy), read-only: a run's log is what was simulated.
        let arrays = log
            .columns
            .into_iter()
            .map(|mut v| {
                v.shrink_to_fit();
                let a = PyArray1::from_vec(py, v);
                a.call_method("setflags", (), Some(&[("write", false)].into_py_dict(py)?))?;
                Ok(a.unbind())
            })
            .collect::<PyResult<_>>()?;
        let metrics = PyDict::new(py);
        for (k, v) in rec.metrics.fields() {
            metrics.set_item(k, v)?;
        }
        let divergence = match &rec.status {
            RunStatus::Diverged { t, cause, state } => {
                let d = PyDict::new(py);
                d.set_item("t", t)?;
                d.set_item("cause", cause.to_string())?;
                d.set_item("state", state.to_vec())?;
                Some(d.unbind())
            }
            _ => None,
        };
        let status = rec.status.label();
        let (names, rows) = (log.names, log.len);
        Ok(Self { name: rec.name, kind: rec.kind, status, divergence, metrics: metrics.unbind(), names, arrays, rows })
    }

    fn index(&self, column: &str) -> PyResult<usize> {
        self.names.iter().position(|n| n == column).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "{column:?}: not a column of run `{}` (columns: {})",
                self.name,
                self.names.join(", ")
            ))
        })
    }
}

#[pymethods]
impl Run {
    /// The column names, in the CSV's order (each ends in its unit: `x_m`, `tau_r_Nm`, …).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.names.clone()
    }

    /// One column as a read-only float64 numpy array (`saturated` is 0/1); copy it to change it.
    fn __getitem__<'py>(&self, py: Python<'py>, column: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.arrays[self.index(column)?].bind(py).clone())
    }

    fn __contains__(&self, column: &str) -> bool {
        self.names.iter().any(|n| n == column)
    }

    /// Logged rows (those kept: `every=`).
    fn __len__(&self) -> usize {
        self.rows
    }

    /// Every column: `{name: array}`, in order.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, a) in self.names.iter().zip(&self.arrays) {
            d.set_item(n, a.bind(py))?;
        }
        Ok(d)
    }

    /// The log as a `pandas.DataFrame` (one column per array; needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!("Run.to_pandas needs pandas (pip install pandas): {}", e.value(py)))
        })?;
        pandas.call_method1("DataFrame", (self.arrays(py)?,))
    }

    fn __repr__(&self) -> String {
        format!("wmr.Run({:?}, kind={:?}, status={:?}, rows={})", self.name, self.kind, self.status, self.rows)
    }
}

/// Runs every controller of a scenario (a `wmr.Scenario`, a file, or a built-in name) and
/// returns `{run name: wmr.Run}` in the scenario's order, each with its logged rows: the same
/// runs, rows and values as `wmr run` writes to its CSVs.
///
/// `controllers` keeps only the named runs. NN entries with `weights = "trained"` use the
/// offline-trained weights of `cache` (trained there first if absent), as `wmr run` does.
/// The simulation runs without the GIL. A run above the work limit (10¹⁰ plant steps) is refused
/// unless `allow_long`.
///
/// Memory: each kept value is 8 bytes, streamed into its column as the run produces it.
/// `every=k` keeps every k-th logged row and the last (the metrics are still those of every
/// row); `columns=[...]` keeps only those columns. Before anything runs, the total — rows ×
/// columns × 8 bytes over the runs — is compared with `max_memory` (bytes; default half the
/// memory the system has available, [`default_max_memory`]): above it, `MemoryError` with the
/// estimate and how to proceed.
///
/// Interrupts: Ctrl-C stops the call with `KeyboardInterrupt` (each run goes through
/// [`crate::controller::interruptible`], which looks for a signal every 50 ms; and between
/// runs), and so does a `BaseException` that is not an
/// `Exception` raised by a Python controller (`KeyboardInterrupt`, `SystemExit`, …), re-raised
/// here.
#[pyfunction]
#[pyo3(signature = (scenario, controllers = None, cache = PathBuf::from(".wmr-cache"), allow_long = false, *, every = 1,
    columns = None, max_memory = None))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Bound<'py, PyAny>,
    controllers: Option<Vec<String>>,
    cache: PathBuf,
    allow_long: bool,
    every: i64,
    columns: Option<Vec<String>>,
    max_memory: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let every = u64::try_from(every)
        .ok()
        .filter(|&k| k >= 1)
        .ok_or_else(|| PyValueError::new_err(format!("every = {every}: expected a whole number of logged rows ≥ 1 (1 keeps every row)")))?;
    let mut loaded = crate::scenario::resolve(py, &scenario)?;
    if let Some(keep) = &controllers {
        let names: Vec<String> = loaded.controllers().iter().map(|c| c.name().to_string()).collect();
        if let Some(m) = keep.iter().find(|k| !names.contains(k)) {
            return Err(crate::convert::key_error(
                py,
                &loaded.origin,
                "controller",
                Some(format!("\"{m}\"")),
                format!("one of {}", names.join(", ")),
            ));
        }
        loaded.scenario.controllers = loaded.controllers().into_iter().filter(|c| keep.iter().any(|k| k == c.name())).collect();
    }
    let prepared = crate::controller::interruptible(py, move || -> Result<Prepared, Failure> {
        wmr_sim::study::resolve_trained(&mut loaded, &cache, &|_| {}).map_err(Failure::of)?;
        let prepared = Prepared::new(loaded).map_err(Failure::Input)?;
        prepared.check_work("wmr.run", allow_long).map_err(Failure::of)?;
        Ok(prepared)
    });
    let prepared = crate::controller::stopped(prepared)?;
    let plans = plans(&prepared, columns.as_deref(), EveryKth::kept(prepared.rows_per_run(), every))?;
    check_memory(&prepared, &plans, every, max_memory)?;
    let out = PyDict::new(py);
    for (i, plan) in plans.into_iter().enumerate() {
        py.check_signals()?;
        let (rec, log) = crate::controller::stopped(crate::controller::interruptible(py, || run_one(&prepared, i, plan, every)))?;
        out.set_item(rec.name.clone(), Run::of(py, rec, log)?)?;
    }
    Ok(out)
}

/// The columns one run keeps, filled row by row as the run produces them.
struct Log {
    /// The kept columns' names, in the CSV's order.
    names: Vec<String>,
    /// For each of the run's CSV columns, whether it is kept.
    keep: Vec<bool>,
    /// The kept columns' values.
    columns: Vec<Vec<f64>>,
    /// The rows the run keeps when it does not diverge (room is never made for more).
    rows: usize,
    /// The rows kept so far.
    len: usize,
}

impl Log {
    /// The columns of run `i` of `p` — all of them, or those of `only` it has — for `rows` rows.
    fn plan(p: &Prepared, i: usize, only: Option<&[String]>, rows: u64) -> Self {
        let signals = p.controllers[i].1.signals();
        let all = wmr_sim::log::csv_header(p.setup.columns(signals));
        let keep: Vec<bool> = all.split(',').map(|c| only.is_none_or(|o| o.iter().any(|n| n == c))).collect();
        let names = all.split(',').zip(&keep).filter(|(_, k)| **k).map(|(c, _)| c.to_string()).collect::<Vec<_>>();
        let rows = usize::try_from(rows).unwrap_or(usize::MAX);
        Self { columns: names.iter().map(|_| Vec::new()).collect(), names, keep, rows, len: 0 }
    }

    /// Bytes of the run's arrays once it has kept `rows` rows.
    fn bytes(&self, rows: u64) -> u64 {
        rows.saturating_mul(self.names.len() as u64).saturating_mul(8)
    }

    /// Appends one row's kept values, making room first when the columns are full (doubling,
    /// never beyond [`rows`](Self::rows) unless the estimate was short): `Err` when the memory
    /// cannot be had, which leaves the log as it was.
    fn push(&mut self, cols: wmr_sim::log::Columns<'_>, row: &LogRow) -> Result<(), TryReserveError> {
        let len = self.len;
        if self.columns.first().is_some_and(|c| c.capacity() == len) {
            let target = (2 * len).max(1024).min(self.rows).max(len + 1);
            for c in &mut self.columns {
                c.try_reserve_exact(target - len)?;
            }
        }
        let (mut i, mut j) = (0, 0);
        wmr_sim::log::row_values(cols, row, |x| {
            if self.keep[i] {
                self.columns[j].push(x);
                j += 1;
            }
            i += 1;
        });
        self.len += 1;
        Ok(())
    }
}

/// The columns of every run of `p` (all, or `only`), for `rows` rows each: `ValueError` for a
/// name that is no run's column, or for an empty list.
fn plans(p: &Prepared, only: Option<&[String]>, rows: u64) -> PyResult<Vec<Log>> {
    let plans: Vec<Log> = (0..p.controllers.len()).map(|i| Log::plan(p, i, only, rows)).collect();
    if let Some(only) = only {
        if only.is_empty() {
            return Err(PyValueError::new_err("columns = []: expected at least one column name (None keeps every column)"));
        }
        let mut every: Vec<String> = Vec::new();
        for i in 0..p.controllers.len() {
            for c in Log::plan(p, i, None, 0).names {
                if !every.contains(&c) {
                    every.push(c);
                }
            }
        }
        if let Some(m) = only.iter().find(|n| !every.contains(n)) {
            return Err(PyValueError::new_err(format!("columns: {m:?} is not a column of any run (columns: {})", every.join(", "))));
        }
    }
    Ok(plans)
}

/// Refuses, before anything runs, a call whose arrays would take more than `max_memory` bytes
/// (default [`default_max_memory`]): `MemoryError` with the estimate and how to proceed.
fn check_memory(p: &Prepared, plans: &[Log], every: u64, max_memory: Option<u64>) -> PyResult<()> {
    let rows = p.rows_per_run();
    let need = |every: u64| plans.iter().map(|l| l.bytes(EveryKth::kept(rows, every))).fold(0u64, u64::saturating_add);
    let (cap, whose) = match max_memory {
        Some(m) => (m, String::new()),
        None => (default_max_memory(), " (the default: half the memory the system has available)".to_string()),
    };
    let bytes = need(every);
    if bytes <= cap {
        return Ok(());
    }
    // The smallest `every` that fits, if one does (the kept rows fall as `every` grows).
    let fits = (need(rows.max(1)) <= cap).then(|| {
        let (mut lo, mut hi) = (every, rows.max(1));
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if need(mid) <= cap {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        hi
    });
    let cols: usize = plans.iter().map(|l| l.names.len()).sum();
    let thin = match fits {
        Some(k) => format!("keep every k-th row with every= (every={k} fits)"),
        None => "keep fewer rows with every=".to_string(),
    };
    Err(PyMemoryError::new_err(format!(
        "wmr.run would keep about {} of logs in memory ({} rows a run × {cols} columns over the {} runs × 8 bytes = {bytes} bytes), \
         more than max_memory = {cap} bytes{whose}: {thin}, fewer columns with columns=[...], fewer runs with controllers=[...], \
         or raise simulation.log_every (now {}); or pass a larger max_memory= (bytes)",
        human_bytes(bytes),
        EveryKth::kept(rows, every),
        plans.len(),
        p.setup.log_every,
    )))
}

/// `n` bytes for a reader: `12.3 GB`, `4.5 MB` (decimal units) or `n bytes`.
fn human_bytes(n: u64) -> String {
    match n as f64 {
        x if x >= 1e9 => format!("{:.1} GB", x / 1e9),
        x if x >= 1e6 => format!("{:.1} MB", x / 1e6),
        _ => format!("{n} bytes"),
    }
}

/// The default `max_memory` of `wmr.run`: half the memory the system has available now
/// (`MemAvailable` of /proc/meminfo), or 4 GB where it does not say (not Linux).
fn default_max_memory() -> u64 {
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        let line = t.lines().find(|l| l.starts_with("MemAvailable:"))?;
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb.saturating_mul(1024))
    });
    available.map_or(4_000_000_000, |b| b / 2)
}

/// Why a run of `wmr.run` did not finish: the runner's error (a stop request after Ctrl-C
/// among them, which [`crate::controller::stopped`] turns into the `KeyboardInterrupt`), or
/// memory that could not be had.
enum Halt {
    Failure(Failure),
    Memory(String),
}

impl From<Halt> for PyErr {
    fn from(h: Halt) -> Self {
        match h {
            Halt::Failure(f) => f.into(),
            Halt::Memory(m) => PyMemoryError::new_err(m),
        }
    }
}

/// Runs controller `i` of `p` (without the GIL), streaming its rows into `log` — every
/// `every`-th and the last.
fn run_one(p: &Prepared, i: usize, mut log: Log, every: u64) -> Result<(RunRecord, Log), Halt> {
    let signals = p.controllers[i].1.signals().to_vec();
    let cols = p.setup.columns(&signals);
    let mut kept = EveryKth::new(every);
    let mut halt = None;
    let mut on_row = |row: &LogRow| {
        if kept.keep(row) {
            if let Err(e) = log.push(cols, row) {
                halt = Some(out_of_memory(p, i, &log, e));
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    };
    let rec = p.run_streaming(i, &RunOptions::default(), &mut on_row);
    if let Some(h) = halt {
        return Err(h);
    }
    let rec = rec.map_err(|e| Halt::Failure(Failure::of(e)))?;
    if let Some(row) = kept.finish() {
        log.push(cols, &row).map_err(|e| out_of_memory(p, i, &log, e))?;
    }
    Ok((rec, log))
}

/// The message of a run whose log could not grow.
fn out_of_memory(p: &Prepared, i: usize, log: &Log, e: TryReserveError) -> Halt {
    Halt::Memory(format!(
        "wmr.run: run `{}` could not keep its log in memory ({e}; {} rows of {} columns kept so far, {} expected): \
         keep fewer rows with every=, fewer columns with columns=[...], or raise simulation.log_every",
        p.controllers[i].0.name(),
        log.len,
        log.names.len(),
        log.rows,
    ))
}
