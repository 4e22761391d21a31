//! Conversions between Rust values and Python objects, and wmr's errors as Python exceptions.
//!
//! Structured data (reports, parameter tables, metrics) crosses as JSON text, read by Python's
//! own `json` module: one well-tested path for every serde type, with Python's types (`int`,
//! `float`, `str`, `list`, `dict`, `None`) on arrival. Tables of numbers cross as numpy arrays
//! ([`csv_columns`]).

use crate::{Error, InputError};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyList};
use serde::Serialize;
use std::path::Path;

/// A serde value as a Python object (through JSON; NaN and ±∞ become `NaN`/`Infinity`, which
/// Python's `json` reads as floats).
pub fn to_py<'py, T: Serialize + ?Sized>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| Error::new_err(format!("cannot convert to Python: {e}")))?;
    json_to_py(py, &text)
}

/// JSON text as a Python object (Python's `json.loads`).
pub fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A JSON file as a Python object.
pub fn json_file_to_py<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyAny>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::new_err(format!("{}: cannot read: {e}", path.display())))?;
    json_to_py(py, &text)
}

/// A Python value (`bool`, `int`, `float`, `str`, lists and dicts of them) as a TOML value, for
/// scenario keys and controller parameters; `Err` says what could not be converted.
pub fn py_to_toml(py: Python<'_>, value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    let text: String = py
        .import("json")
        .and_then(|json| json.call_method("dumps", (value,), Some(&[("allow_nan", false)].into_py_dict(py)?)))
        .and_then(|s| s.extract())
        .map_err(|e| format!("a TOML value (bool, int, finite float, str, or lists and dicts of them): {}", e.value(py)))?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    toml::Value::try_from(json).map_err(|e| format!("a TOML value (no None): {e}"))
}

/// The Python exception of a bad input: a [`InputError`] whose message is the CLI's, with the
/// first problem's `file`, `line`, `column`, `key`, `value` and `expected` as attributes and every
/// problem in `issues` (a list of dicts with those keys).
pub fn input_error(py: Python<'_>, e: &wmr_sim::error::InputError) -> PyErr {
    use wmr_sim::error::InputError as E;
    let err = InputError::new_err(e.to_string());
    let issues = PyList::empty(py);
    let (file, first): (String, Option<&wmr_sim::error::InputIssue>) = match e {
        E::Invalid { file, issues: list } => {
            for i in list {
                let d = PyDict::new(py);
                let _ = issue_items(&d, file, i);
                let _ = issues.append(d);
            }
            (file.clone(), list.first())
        }
        E::Io { path, .. } => (path.display().to_string(), None),
        E::Builtin { file, .. } => (file.clone(), None),
        other => (other.to_string().split(": ").next().unwrap_or_default().to_string(), None),
    };
    let value = err.value(py);
    let set = |k: &str, v: Bound<'_, PyAny>| {
        let _ = value.setattr(k, v);
    };
    set("file", file.as_str().into_pyobject(py).map(|s| s.into_any()).unwrap_or_else(|_| py.None().into_bound(py)));
    let d = PyDict::new(py);
    if let Some(i) = first {
        let _ = issue_items(&d, &file, i);
    } else {
        for k in ["line", "column", "key", "value", "expected"] {
            let _ = d.set_item(k, py.None());
        }
    }
    for k in ["line", "column", "key", "value", "expected"] {
        if let Ok(Some(v)) = d.get_item(k) {
            set(k, v);
        }
    }
    set("issues", issues.into_any());
    err
}

fn issue_items(d: &Bound<'_, PyDict>, file: &str, i: &wmr_sim::error::InputIssue) -> PyResult<()> {
    d.set_item("file", file)?;
    d.set_item("line", i.line.map(|l| l.0))?;
    d.set_item("column", i.line.map(|l| l.1))?;
    d.set_item("key", if i.key.is_empty() { None } else { Some(i.key.as_str()) })?;
    d.set_item("value", i.value.as_deref())?;
    d.set_item("expected", i.expected.as_str())
}

/// An [`InputError`] about `key` of `file` that is not a scenario problem (a malformed key
/// path, an index out of range): the same attributes, no line.
pub fn key_error(py: Python<'_>, file: &str, key: &str, value: Option<String>, expected: String) -> PyErr {
    let issue = wmr_sim::error::InputIssue { key: key.to_string(), value, expected, line: None };
    input_error(py, &wmr_sim::error::InputError::one(file, issue))
}

/// A command's error, made `Send` so it can leave a section that runs without the GIL: bad
/// input (found anywhere in the chain of wmr's error types) or anything else, in words.
pub enum Failure {
    /// Bad input: raised as [`InputError`].
    Input(wmr_sim::error::InputError),
    /// Anything else: raised as [`Error`] with the CLI's message.
    Other(String),
}

impl Failure {
    /// Sorts an error of the CLI or the library.
    pub fn of(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        use wmr_sim::runner::RunError;
        use wmr_sim::study::StudyError;
        let e: Box<dyn std::error::Error> = e.into();
        let e = match e.downcast::<wmr_sim::error::InputError>() {
            Ok(i) => return Failure::Input(*i),
            Err(e) => e,
        };
        let e = match e.downcast::<RunError>() {
            Ok(r) => match *r {
                RunError::Input(i) => return Failure::Input(i),
                other => return Failure::Other(other.to_string()),
            },
            Err(e) => e,
        };
        match e.downcast::<StudyError>() {
            Ok(s) => match *s {
                StudyError::Run(RunError::Input(i)) => Failure::Input(i),
                other => Failure::Other(other.to_string()),
            },
            Err(e) => Failure::Other(e.to_string()),
        }
    }

    /// The Python exception.
    pub fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Input(i) => input_error(py, &i),
            Failure::Other(m) => Error::new_err(m),
        }
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> Self {
        Python::attach(|py| f.into_py(py))
    }
}

/// A CSV file written by wmr (header first; `#` lines skipped; RFC 4180 quoting) as a dict of
/// columns, in the file's order: a column whose every value is an integer is an `int64` (or
/// `uint64`, for seeds above 2⁶³) numpy array, one whose every value is a number or empty a
/// `float64` array (empty: NaN; a column with no value at all is one of NaN), any other a list of `str`.
pub fn csv_columns<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::new_err(format!("{}: cannot read: {e}", path.display())))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#') && !l.is_empty());
    let header = lines.next().map(wmr_sim::io::split_csv_line).unwrap_or_default();
    let mut cols: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for (n, line) in lines.enumerate() {
        let fields = wmr_sim::io::split_csv_line(line);
        if fields.len() != header.len() {
            return Err(Error::new_err(format!(
                "{}: row {} has {} fields, the header {}",
                path.display(),
                n + 1,
                fields.len(),
                header.len()
            )));
        }
        for (c, f) in cols.iter_mut().zip(fields) {
            c.push(f);
        }
    }
    let out = PyDict::new(py);
    for (name, values) in header.iter().zip(cols) {
        out.set_item(name, column(py, values)?)?;
    }
    Ok(out)
}

fn column(py: Python<'_>, values: Vec<String>) -> PyResult<Bound<'_, PyAny>> {
    let integer = |s: &String| !s.is_empty() && s.bytes().enumerate().all(|(i, b)| b.is_ascii_digit() || (i == 0 && b == b'-'));
    if !values.is_empty() && values.iter().all(integer) {
        if let Ok(v) = values.iter().map(|s| s.parse::<i64>()).collect::<Result<Vec<_>, _>>() {
            return Ok(PyArray1::from_vec(py, v).into_any());
        }
        if let Ok(v) = values.iter().map(|s| s.parse::<u64>()).collect::<Result<Vec<_>, _>>() {
            return Ok(PyArray1::from_vec(py, v).into_any());
        }
    }
    let numbers: Option<Vec<f64>> = values.iter().map(|s| if s.is_empty() { Some(f64::NAN) } else { s.parse().ok() }).collect();
    match numbers {
        Some(v) => Ok(PyArray1::from_vec(py, v).into_any()),
        None => Ok(PyList::new(py, values)?.into_any()),
    }
}
