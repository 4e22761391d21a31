//! `wmr.Scenario`: a scenario loaded from a file or a built-in name, edited by key path from
//! Python with the checks and messages of a scenario file.

use crate::controller::registry;
use crate::convert::{input_error, key_error, py_to_toml, to_py};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use wmr_sim::edit::{self, KeyPath};
use wmr_sim::scenario::{self as sc, LoadedScenario};

/// A validated scenario (docs/scenarios.md). Read a key with `s["robot.platform_mass"]`, set one
/// with `s["robot.platform_mass"] = 12.5` or several at once with `s.update({...})`: every edit
/// is checked as a file would be (the whole scenario is parsed again), and a bad one raises
/// `wmr.InputError` naming the key and leaves the scenario as it was.
#[pyclass(module = "wmr")]
#[derive(Clone)]
pub struct Scenario {
    pub loaded: LoadedScenario,
    /// Every key written out, defaults filled in, controllers explicit ([`edit::scenario_table`]).
    table: toml::Table,
}

impl Scenario {
    pub fn new(py: Python<'_>, loaded: LoadedScenario) -> PyResult<Self> {
        let table = edit::scenario_table(&loaded).map_err(|e| input_error(py, &e))?;
        warn(py, &loaded)?;
        Ok(Self { loaded, table })
    }

    /// Parses an edited table with the scenario's origin and folder; on success it replaces this
    /// scenario.
    fn replace(&mut self, py: Python<'_>, table: toml::Table) -> PyResult<()> {
        let r = registry()?;
        let loaded = edit::parse_table(&table, &self.loaded.origin, &self.loaded.base_dir, &r).map_err(|e| input_error(py, &e))?;
        warn(py, &loaded)?;
        self.table = edit::scenario_table(&loaded).map_err(|e| input_error(py, &e))?;
        self.loaded = loaded;
        Ok(())
    }

    fn path(&self, py: Python<'_>, key: &str) -> PyResult<KeyPath> {
        KeyPath::parse(key).map_err(|e| key_error(py, &self.loaded.origin, key, None, format!("a key path: {e}")))
    }

    fn set_into(&self, py: Python<'_>, table: &mut toml::Table, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = self.path(py, key)?;
        let shown = value.repr().map(|r| r.to_string()).ok();
        let v = py_to_toml(py, value).map_err(|e| key_error(py, &self.loaded.origin, key, shown.clone(), e))?;
        edit::set_value(table, &path, v).map_err(|e| key_error(py, &self.loaded.origin, key, shown, e))
    }
}

/// The scenario's warnings (values accepted but probably not meant, such as an angle in degrees)
/// as Python `UserWarning`s.
fn warn(py: Python<'_>, loaded: &LoadedScenario) -> PyResult<()> {
    for w in &loaded.warnings {
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &std::ffi::CString::new(w.to_string()).unwrap_or_default(), 1)?;
    }
    Ok(())
}

#[pymethods]
impl Scenario {
    /// A scenario from TOML text; `origin` names it in messages and `base_dir` anchors its
    /// relative paths.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>", base_dir = PathBuf::from(".")))]
    fn from_toml(py: Python<'_>, text: &str, origin: &str, base_dir: PathBuf) -> PyResult<Self> {
        let loaded = sc::parse_with(text, origin, base_dir, &registry()?).map_err(|e| input_error(py, &e))?;
        Self::new(py, loaded)
    }

    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.scenario.name
    }

    /// The scenario's `description`.
    #[getter]
    fn description(&self) -> &str {
        &self.loaded.scenario.description
    }

    /// The file it was read from (or `builtin:NAME`), as in messages.
    #[getter]
    fn origin(&self) -> &str {
        &self.loaded.origin
    }

    /// The controllers it runs, `(name, kind)`, in order (the study's three when the file lists
    /// none).
    #[getter]
    fn controllers(&self) -> Vec<(String, String)> {
        self.loaded.controllers().iter().map(|c| (c.name().to_string(), c.kind().to_string())).collect()
    }

    /// The value at a key path (`robot.platform_mass`, `controller[1].gains.k4[0]`), as Python
    /// values (tables are dicts); `KeyError` if the scenario has no such key.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let path = self.path(py, key)?;
        match edit::get_value(&self.table, &path) {
            Some(v) => to_py(py, v),
            None => Err(pyo3::exceptions::PyKeyError::new_err(key.to_string())),
        }
    }

    /// Sets the value at a key path; the scenario is checked again as a whole.
    fn __setitem__(&mut self, py: Python<'_>, key: &str, value: Bound<'_, PyAny>) -> PyResult<()> {
        let mut table = self.table.clone();
        self.set_into(py, &mut table, key, &value)?;
        self.replace(py, table)
    }

    /// Sets several keys at once (`{key path: value}`), checked together: for edits that are only
    /// valid jointly. Nothing changes if any is refused.
    fn update(&mut self, py: Python<'_>, values: Bound<'_, PyDict>) -> PyResult<()> {
        let mut table = self.table.clone();
        for (k, v) in values.iter() {
            self.set_into(py, &mut table, &k.extract::<String>()?, &v)?;
        }
        self.replace(py, table)
    }

    /// Appends a `[[controller]]` entry of `kind` (built-in, library or registered Python kind)
    /// with an optional run `name` and its parameters: for a registered kind the
    /// `[controller.params]` table, for a built-in kind the entry's own keys (`gains`,
    /// `kinematic`, `network`).
    #[pyo3(signature = (kind, name = None, params = None))]
    fn add_controller(&mut self, py: Python<'_>, kind: &str, name: Option<&str>, params: Option<Bound<'_, PyDict>>) -> PyResult<()> {
        let origin = self.loaded.origin.clone();
        let n = self.loaded.controllers().len();
        let key = format!("controller[{n}]");
        let mut entry = toml::Table::new();
        entry.insert("kind".into(), kind.into());
        if let Some(name) = name {
            entry.insert("name".into(), name.into());
        }
        if let Some(p) = params {
            let shown = p.repr().map(|r| r.to_string()).ok();
            let v = py_to_toml(py, p.as_any()).map_err(|e| key_error(py, &origin, &key, shown, e))?;
            match (is_builtin_kind(kind), v) {
                (true, toml::Value::Table(t)) => entry.extend(t),
                (_, v) => {
                    entry.insert("params".into(), v);
                }
            }
        }
        let mut table = self.table.clone();
        let list = table.entry("controller").or_insert_with(|| toml::Value::Array(Vec::new()));
        match list {
            toml::Value::Array(a) => a.push(toml::Value::Table(entry)),
            _ => return Err(key_error(py, &origin, "controller", None, "an array of tables".into())),
        }
        self.replace(py, table)
    }

    /// Removes the controller entries whose run name is not in `names` (in the scenario's order).
    fn keep_controllers(&mut self, py: Python<'_>, names: Vec<String>) -> PyResult<()> {
        let origin = self.loaded.origin.clone();
        let all = self.controllers();
        if let Some(missing) = names.iter().find(|n| !all.iter().any(|(a, _)| a == *n)) {
            let have: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
            return Err(key_error(py, &origin, "controller", Some(format!("\"{missing}\"")), format!("one of {}", have.join(", "))));
        }
        let mut table = self.table.clone();
        if let Some(toml::Value::Array(a)) = table.get_mut("controller") {
            let mut i = 0;
            a.retain(|_| {
                let keep = names.contains(&all[i].0);
                i += 1;
                keep
            });
        }
        self.replace(py, table)
    }

    /// The whole scenario as TOML (every default written out): `wmr run` reads it back as the
    /// same scenario.
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.table).map_err(|e| crate::Error::new_err(format!("{}: cannot write as TOML: {e}", self.loaded.origin)))
    }

    /// Writes [`to_toml`](Self::to_toml) to `path` (atomically: complete or not at all).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let text = self.to_toml()?;
        wmr_sim::io::write_atomic(&path, text.as_bytes()).map_err(|e| crate::Error::new_err(format!("{}: {e}", path.display())))
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let names: Vec<String> = self.controllers().into_iter().map(|(n, _)| n).collect();
        format!("wmr.Scenario({:?}, origin={:?}, controllers=[{}])", self.loaded.scenario.name, self.loaded.origin, names.join(", "))
    }
}

/// Whether `kind` is one of the seed's built-in kinds, whose parameters are the entry's own keys.
fn is_builtin_kind(kind: &str) -> bool {
    wmr_sim::registry::BUILTIN_KINDS.iter().any(|(k, _)| *k == kind)
}

/// A scenario by name or path: a `wmr.Scenario` as is, an existing file (or any name ending in
/// `.toml`), else a built-in name (`wmr.scenarios()`).
pub fn resolve(py: Python<'_>, arg: &Bound<'_, PyAny>) -> PyResult<LoadedScenario> {
    if let Ok(s) = arg.extract::<PyRef<'_, Scenario>>() {
        return Ok(s.loaded.clone());
    }
    let name: PathBuf = arg
        .extract()
        .map_err(|_| pyo3::exceptions::PyTypeError::new_err("scenario: expected a wmr.Scenario, a path or a built-in name"))?;
    let text = name.to_string_lossy().into_owned();
    sc::load_any_with(&text, &registry()?).map_err(|e| input_error(py, &e))
}

/// Loads a scenario: a TOML file, or a built-in scenario's name (`wmr.scenarios()`).
#[pyfunction]
pub fn scenario(py: Python<'_>, name_or_path: Bound<'_, PyAny>) -> PyResult<Scenario> {
    let loaded = resolve(py, &name_or_path)?;
    Scenario::new(py, loaded)
}

/// The built-in scenarios: `(name, description)`.
#[pyfunction]
pub fn scenarios() -> Vec<(&'static str, String)> {
    sc::BUILTIN
        .iter()
        .map(|(n, text)| (*n, sc::parse(text, n, PathBuf::from(".")).map(|s| s.scenario.description).unwrap_or_default()))
        .collect()
}
