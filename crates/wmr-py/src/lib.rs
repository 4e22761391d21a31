//! # wmr — Python bindings
//!
//! The `wmr` Python module (an abi3 wheel built with maturin; `docs/python.md` is the guide,
//! `wmr.pyi` the typed API): scenarios loaded and edited from Python with the checks and
//! messages of scenario files (module `scenario`), runs whose every logged column is a numpy
//! array (`run`), the study tools run by the CLI's own code without the GIL (`cli`), and
//! controllers written in Python registered as controller kinds (`controller`); conversions and
//! errors in `convert`.
#![deny(missing_docs)]

use pyo3::create_exception;
use pyo3::prelude::*;

mod cli;
mod controller;
mod convert;
mod run;
mod scenario;

create_exception!(
    wmr,
    InputError,
    pyo3::exceptions::PyValueError,
    "Bad input: a scenario, sweep, weight or log file (or a value set from Python) that is invalid. The message is the CLI's \
     (file:line:column: key `…` = value: expected …); the attributes `file`, `line`, `column`, `key`, `value` and `expected` \
     describe the first problem (None where unknown: a value set from Python has no line) and `issues` lists every problem as \
     dicts with those keys."
);
create_exception!(
    wmr,
    Error,
    pyo3::exceptions::PyRuntimeError,
    "A failure that is not bad input: output that cannot be written, training that cannot run (the CLI's exit status 2)."
);

/// The `wmr` module.
#[pymodule]
fn wmr(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // numpy and its array API now, not lazily at the first array a run makes: a Ctrl-C pending
    // then would fail that import, which rust-numpy reports as a panic.
    py.import("numpy")?;
    drop(numpy::PyArray1::<f64>::from_vec(py, Vec::new()));
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("Error", py.get_type::<Error>())?;
    m.add("HEADLINE", wmr_sim::experiment::HEADLINE)?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<run::Run>()?;
    m.add_class::<controller::Measurement>()?;
    m.add_class::<controller::PyCommand>()?;
    m.add_class::<controller::Context>()?;
    m.add_class::<cli::Study>()?;
    m.add_class::<cli::SweepResult>()?;
    m.add_function(wrap_pyfunction!(scenario::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(controller::register_controller, m)?)?;
    m.add_function(wrap_pyfunction!(controller::controller_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(controller::torque, m)?)?;
    m.add_function(wrap_pyfunction!(controller::velocity, m)?)?;
    m.add_function(wrap_pyfunction!(controller::voltage, m)?)?;
    m.add_function(wrap_pyfunction!(cli::compare, m)?)?;
    m.add_function(wrap_pyfunction!(cli::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(cli::train, m)?)?;
    m.add_function(wrap_pyfunction!(cli::identify, m)?)?;
    m.add_function(wrap_pyfunction!(cli::cli, m)?)?;
    Ok(())
}
