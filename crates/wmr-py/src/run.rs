//! `wmr.run`: every controller of a scenario, each run's log as numpy arrays.

use crate::convert::Failure;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict};
use std::path::PathBuf;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};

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
}

impl Run {
    fn of(py: Python<'_>, p: &Prepared, rec: RunRecord) -> PyResult<Self> {
        let cols = p.setup.columns(&rec.signals);
        let names: Vec<String> = wmr_sim::log::csv_header(cols).split(',').map(str::to_string).collect();
        let mut values: Vec<Vec<f64>> = names.iter().map(|_| Vec::with_capacity(rec.rows.len())).collect();
        for row in &rec.rows {
            let mut i = 0;
            wmr_sim::log::row_values(cols, row, |x| {
                values[i].push(x);
                i += 1;
            });
        }
        // The vectors move into numpy (no copy), read-only: a run's log is what was simulated.
        let arrays = values
            .into_iter()
            .map(|v| {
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
                d.set_item("cause", cause)?;
                d.set_item("state", state.to_vec())?;
                Some(d.unbind())
            }
            _ => None,
        };
        Ok(Self { name: rec.name, kind: rec.kind, status: rec.status.label(), divergence, metrics: metrics.unbind(), names, arrays })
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

    /// Logged rows.
    fn __len__(&self, py: Python<'_>) -> usize {
        self.arrays.first().map_or(0, |a| a.bind(py).len().unwrap_or(0))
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

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("wmr.Run({:?}, kind={:?}, status={:?}, rows={})", self.name, self.kind, self.status, self.__len__(py))
    }
}

/// Runs every controller of a scenario (a `wmr.Scenario`, a file, or a built-in name) and
/// returns `{run name: wmr.Run}` in the scenario's order, each with every logged row: the same
/// runs, rows and values as `wmr run` writes to its CSVs.
///
/// `controllers` keeps only the named runs. NN entries with `weights = "trained"` use the
/// offline-trained weights of `cache` (trained there first if absent), as `wmr run` does.
/// The simulation runs without the GIL. A run above the work limit (10¹⁰ plant steps) is refused
/// unless `allow_long`.
#[pyfunction]
#[pyo3(signature = (scenario, controllers = None, cache = PathBuf::from(".wmr-cache"), allow_long = false))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Bound<'py, PyAny>,
    controllers: Option<Vec<String>>,
    cache: PathBuf,
    allow_long: bool,
) -> PyResult<Bound<'py, PyDict>> {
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
    let result = py.detach(move || -> Result<(Prepared, Vec<RunRecord>), Failure> {
        wmr_sim::study::resolve_trained(&mut loaded, &cache, &|_| {}).map_err(Failure::of)?;
        let prepared = Prepared::new(loaded).map_err(Failure::Input)?;
        prepared.check_work("wmr.run", allow_long).map_err(Failure::of)?;
        let opts = RunOptions { csv_dir: None, keep_rows: Some(usize::try_from(prepared.rows_per_run()).unwrap_or(usize::MAX)) };
        let records = prepared.run_all(&opts).map_err(Failure::of)?;
        Ok((prepared, records))
    });
    let (prepared, records) = result.map_err(|e| e.into_py(py))?;
    let out = PyDict::new(py);
    for rec in records {
        let name = rec.name.clone();
        out.set_item(name, Run::of(py, &prepared, rec)?)?;
    }
    Ok(out)
}
