//! Controllers written in Python: a class registered as a controller kind
//! ([`register_controller`]) runs in `run`, `compare`, `sweep` and `tune` next to the built-in
//! kinds, through the same [`Controller`] interface (the `Custom` arm of the simulator's
//! controller enum, one virtual call per tick, plus the call into Python).
//!
//! A run builds its controller object anew (the factory is called with the entry's
//! `[controller.params]` as a dict and a [`Context`]); at every control tick the simulator,
//! which runs without the GIL, takes it, calls `step(t, measurement)` with a [`Measurement`] and
//! reads back a [`PyCommand`]. An exception, or a return value that is not a command, stops the
//! run as a controller fault: it is reported like a divergence (`diverged`, when, the true
//! state, and the exception as the cause), never continued with a made-up command. A
//! `BaseException` that is not an `Exception` (`KeyboardInterrupt`, `SystemExit`,
//! `GeneratorExit`) is no fault of the run: it stops the whole call, which re-raises it
//! ([`stopped`]).

use crate::convert::to_py;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use wmr_core::control::{Command, ControlInput, Controller, TrackingError};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::{Validate, Violation};
use wmr_sim::registry::{BuildContext, ControllerKind, Registry};

/// What a Python controller's `step(t, measurement)` receives at each control tick: the
/// measured state, the reference at `t` and the body-frame tracking error of the measured pose.
#[pyclass(frozen, get_all, module = "wmr")]
#[derive(Clone, Debug)]
pub struct Measurement {
    /// Tick time `t_k`, s.
    pub t: f64,
    /// Control period `T_c`, s.
    pub dt: f64,
    /// Measured x of the wheel-axle midpoint A, m.
    pub x: f64,
    /// Measured y, m.
    pub y: f64,
    /// Measured heading θ, rad (continuous, not wrapped).
    pub theta: f64,
    /// Measured forward speed v, m/s.
    pub v: f64,
    /// Measured yaw rate ω, rad/s.
    pub omega: f64,
    /// Reference x_r, m.
    pub x_r: f64,
    /// Reference y_r, m.
    pub y_r: f64,
    /// Reference heading θ_r, rad.
    pub theta_r: f64,
    /// Reference speed v_r, m/s.
    pub v_r: f64,
    /// Reference yaw rate ω_r, rad/s.
    pub omega_r: f64,
    /// Reference acceleration v̇_r, m/s².
    pub v_dot_r: f64,
    /// Reference yaw acceleration ω̇_r, rad/s².
    pub omega_dot_r: f64,
    /// Along-track error e_x of the measured pose in the robot's frame (Kanayama), m.
    pub e_x: f64,
    /// Cross-track error e_y, m.
    pub e_y: f64,
    /// Heading error e_θ = θ_r − θ, wrapped to (−π, π], rad.
    pub e_theta: f64,
}

#[pymethods]
impl Measurement {
    fn __repr__(&self) -> String {
        format!(
            "Measurement(t={}, x={}, y={}, theta={}, v={}, omega={}, e_x={}, e_y={}, e_theta={})",
            self.t, self.x, self.y, self.theta, self.v, self.omega, self.e_x, self.e_y, self.e_theta
        )
    }
}

impl Measurement {
    fn of(input: &ControlInput) -> Self {
        let r = &input.reference;
        let e = TrackingError::between(&input.pose, &r.pose);
        Self {
            t: input.t,
            dt: input.dt,
            x: input.pose.x,
            y: input.pose.y,
            theta: input.pose.theta,
            v: input.nu[0],
            omega: input.nu[1],
            x_r: r.pose.x,
            y_r: r.pose.y,
            theta_r: r.pose.theta,
            v_r: r.v,
            omega_r: r.omega,
            v_dot_r: r.v_dot,
            omega_dot_r: r.omega_dot,
            e_x: e.x,
            e_y: e.y,
            e_theta: e.theta,
        }
    }
}

/// A command held over one control period: what a Python controller's `step` returns. Made by
/// [`torque`], [`velocity`] or [`voltage`].
#[pyclass(frozen, name = "Command", module = "wmr")]
#[derive(Clone, Copy, Debug)]
pub struct PyCommand(pub Command);

#[pymethods]
impl PyCommand {
    /// `"torque"`, `"velocity"` or `"voltage"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.0 {
            Command::Torque(_) => "torque",
            Command::Velocity(_) => "velocity",
            Command::Voltage(_) => "voltage",
        }
    }

    /// The two numbers: `(τ_R, τ_L)` N·m, `(v m/s, ω rad/s)` or `(u_R, u_L)` V.
    #[getter]
    fn values(&self) -> (f64, f64) {
        let v = self.0.value();
        (v[0], v[1])
    }

    fn __repr__(&self) -> String {
        let (a, b) = self.values();
        format!("wmr.{}({a}, {b})", self.kind())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyCommand>>().is_ok_and(|o| o.0 == self.0)
    }
}

/// Wheel torques `(τ_R, τ_L)`, N·m (through the nominal inverse motor model when the plant has
/// DC motors).
#[pyfunction]
pub fn torque(tau_r: f64, tau_l: f64) -> PyCommand {
    PyCommand(Command::Torque(Vector2::new(tau_r, tau_l)))
}

/// Body velocities `(v m/s, ω rad/s)`, tracked by the simulator's wheel-speed PD loops
/// (`simulation.velocity_loop`): for kinematic-level laws.
#[pyfunction]
pub fn velocity(v: f64, omega: f64) -> PyCommand {
    PyCommand(Command::Velocity(Vector2::new(v, omega)))
}

/// Motor voltages `(u_R, u_L)`, V: only for robots with `[motors]` (on one without, the run stops
/// as diverged at that tick, as it does for any command that is not finite).
#[pyfunction]
pub fn voltage(u_r: f64, u_l: f64) -> PyCommand {
    PyCommand(Command::Voltage(Vector2::new(u_r, u_l)))
}

/// What a Python controller's factory receives besides its parameters.
#[pyclass(frozen, get_all, module = "wmr")]
#[derive(Debug)]
pub struct Context {
    /// Control period `T_c`, s.
    pub control_period: f64,
    /// The run's seed (`simulation.seed`).
    pub seed: u64,
    /// Folder that relative paths in the scenario are resolved against.
    pub base_dir: String,
    /// What the controllers believe the robot is (`[robot]` overridden by `[model]`), as the
    /// scenario's keys: `wheel_radius` m, `half_track` m, `platform_mass` kg, … (docs/scenarios.md).
    pub model: Py<PyDict>,
}

/// `[controller.params]` of a Python kind: any table, handed to the factory as a dict (the
/// factory checks it; an exception there is reported as a problem of the entry's `params`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct PyParams(toml::Table);

impl Validate for PyParams {
    fn validate(&self, _: &mut dyn FnMut(Violation)) {}
}

/// A registered Python kind: its name, description and factory.
#[derive(Clone)]
struct PyKind {
    kind: &'static str,
    description: &'static str,
    factory: Arc<Py<PyAny>>,
}

/// The controller a Python kind builds: the factory and the entry's parameters; the Python
/// object itself is made at the first step of each run (a clone, which the runner takes for
/// every run, starts without one, so no state leaks from one run into the next).
pub struct PyController {
    kind: &'static str,
    factory: Arc<Py<PyAny>>,
    params: Arc<toml::Table>,
    context: Arc<ContextData>,
    /// The object's bound `step` method, once made.
    step: Option<Py<PyAny>>,
    fault: Option<&'static str>,
}

#[derive(Debug)]
struct ContextData {
    control_period: f64,
    seed: u64,
    base_dir: String,
    model: String,
}

impl Clone for PyController {
    fn clone(&self) -> Self {
        Self {
            kind: self.kind,
            factory: self.factory.clone(),
            params: self.params.clone(),
            context: self.context.clone(),
            step: None,
            fault: None,
        }
    }
}

impl std::fmt::Debug for PyController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyController").field("kind", &self.kind).field("params", &self.params).finish_non_exhaustive()
    }
}

impl PyController {
    /// Calls the factory: the controller object's bound `step` method.
    fn make(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let params = to_py(py, &*self.params)?;
        let c = &self.context;
        let model = crate::convert::json_to_py(py, &c.model)?.cast_into::<PyDict>()?.unbind();
        let ctx = Context { control_period: c.control_period, seed: c.seed, base_dir: c.base_dir.clone(), model };
        let obj = self.factory.call1(py, (params, ctx))?;
        obj.getattr(py, "step")
    }

    fn step_py(&mut self, py: Python<'_>, input: &ControlInput) -> PyResult<Command> {
        let step = match &self.step {
            Some(s) => s,
            None => self.step.insert(self.make(py)?),
        };
        let out = step.call1(py, (input.t, Measurement::of(input)))?;
        match out.extract::<PyRef<'_, PyCommand>>(py) {
            Ok(c) => Ok(c.0),
            Err(_) => {
                let ty = out.bind(py).get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
                Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "step returned a {ty}: expected a wmr.Command (wmr.torque(tau_r, tau_l), wmr.velocity(v, omega) or wmr.voltage(u_r, u_l))"
                )))
            }
        }
    }
}

impl Controller for PyController {
    fn step(&mut self, input: &ControlInput) -> Command {
        if self.fault.is_none() {
            if STOPPING.load(Ordering::Relaxed) {
                self.fault = Some(STOPPED);
            } else {
                let r = Python::attach(|py| self.step_py(py, input).map_err(|e| fault_or_stop(py, e)));
                match r {
                    Ok(c) => return c,
                    Err(None) => self.fault = Some(STOPPED),
                    Err(Some(msg)) => self.fault = Some(intern(format!("Python controller `{}`: {msg}", self.kind))),
                }
            }
        }
        Command::Torque(Vector2::zeros())
    }

    fn reset(&mut self) {
        self.step = None;
        self.fault = None;
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

/// An exception in words: `Type: message (file:line)`, the innermost frame of its traceback;
/// at most [`MAX_MESSAGE`] bytes of the message and [`MAX_FRAME`] of the frame are kept
/// ([`cut`]).
fn describe(py: Python<'_>, e: &PyErr) -> String {
    let mut s = cut(&e.to_string(), MAX_MESSAGE);
    if let Some(frame) = e
        .traceback(py)
        .and_then(|tb| tb.format().ok())
        .and_then(|t| t.lines().rfind(|l| l.trim_start().starts_with("File ")).map(|l| l.trim().to_string()))
    {
        s.push_str(&format!(" ({})", cut(&frame, MAX_FRAME)));
    }
    s
}

/// Most bytes of an exception's message a fault keeps ([`describe`]).
const MAX_MESSAGE: usize = 1000;

/// Most bytes of the traceback's innermost frame a fault keeps.
const MAX_FRAME: usize = 300;

/// `text` when it has at most `max` bytes; else its first `max` bytes (back to a character
/// boundary) and ` … [cut: the first MAX of N bytes]`.
fn cut(text: &str, max: usize) -> String {
    if text.len() <= max {
        return text.to_string();
    }
    let end = (0..=max).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
    format!("{} … [cut: the first {max} of {} bytes]", &text[..end], text.len())
}

/// A failed call into Python: the fault's words (`Some`), or `None` for a `BaseException` that
/// is not an `Exception`, which is kept to stop the call ([`stop`]).
fn fault_or_stop(py: Python<'_>, e: PyErr) -> Option<String> {
    if e.is_instance_of::<PyException>(py) {
        Some(describe(py, &e))
    } else {
        stop(e);
        None
    }
}

/// The run loop reports a fault as a `&'static str`: each distinct message is stored once for
/// the life of the process (a fault stops its run, so there is at most one per run), at most
/// [`MAX_FAULTS`] of them, each at most [`MAX_MESSAGE`] + [`MAX_FRAME`] bytes and its prefix
/// (about 1.5 MB in all).
fn intern(msg: String) -> &'static str {
    static FAULTS: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());
    let mut set = lock(&FAULTS);
    if let Some(s) = set.get(msg.as_str()) {
        return s;
    }
    if set.len() >= MAX_FAULTS {
        return "Python controller raised an exception (its message is not kept: more than 1000 distinct faults in this process)";
    }
    let s: &'static str = Box::leak(msg.into_boxed_str());
    set.insert(s);
    s
}

/// Most distinct fault messages kept ([`intern`]).
const MAX_FAULTS: usize = 1000;

/// The fault of a run stopped because a `BaseException` stops its call.
const STOPPED: &str = "Python controller stopped: a KeyboardInterrupt, SystemExit or other BaseException stops the call";

/// The `BaseException` (not an `Exception`) a Python controller raised, first one first, until
/// the call that ran it re-raises it ([`stopped`]); [`STOPPING`] says one is pending, so that
/// every Python controller stops at its next step (the other runs of a sweep or study).
static STOP: Mutex<Option<PyErr>> = Mutex::new(None);
static STOPPING: AtomicBool = AtomicBool::new(false);

/// Keeps `e` to stop the call ([`STOP`]), unless one is kept already.
fn stop(e: PyErr) {
    let mut s = lock(&STOP);
    s.get_or_insert(e);
    STOPPING.store(true, Ordering::Relaxed);
}

/// The result of a call that may have run Python controllers: `r`, unless one of them raised a
/// `BaseException` that is not an `Exception` (`KeyboardInterrupt`, `SystemExit`, …) since the
/// last call returned — then that exception, whatever the call computed. The exception is kept
/// per process: with wmr calls running in several Python threads at once, the first of them to
/// return raises it.
pub fn stopped<T, E: Into<PyErr>>(r: Result<T, E>) -> PyResult<T> {
    let pending = {
        let mut s = lock(&STOP);
        STOPPING.store(false, Ordering::Relaxed);
        s.take()
    };
    match pending {
        Some(e) => Err(e),
        None => r.map_err(Into::into),
    }
}

/// How often a call that runs wmr's own code ([`interruptible`]) looks for a pending signal.
const SIGNAL_CHECK: std::time::Duration = std::time::Duration::from_millis(50);

/// Runs `f` — wmr's own code: the CLI's commands, training, `wmr.run`'s runs — without the GIL on a thread of its
/// own, while this thread looks for a pending signal every 50 ms. On one (Ctrl-C: the
/// `KeyboardInterrupt` of Python's handler), the exception is kept to stop the call
/// ([`stopped`] raises it) and a stop is requested from wmr's runs
/// (`wmr_sim::runner::request_stop`): each run stops at its next logged row, and the command
/// returns without writing results of runs cut short (a sweep keeps the points it wrote).
pub fn interruptible<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> T {
    wmr_sim::runner::clear_stop();
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (done, finished) = std::sync::mpsc::channel::<()>();
            let worker = s.spawn(move || {
                let r = f();
                let _ = done.send(());
                r
            });
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(SIGNAL_CHECK) {
                if wmr_sim::runner::stop_requested() {
                    continue;
                }
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    stop(e);
                    wmr_sim::runner::request_stop();
                }
            }
            worker.join()
        })
    });
    wmr_sim::runner::clear_stop();
    out.unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl ControllerKind for PyKind {
    type Params = PyParams;
    type Controller = PyController;
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn description(&self) -> &'static str {
        self.description
    }
    fn build(&self, params: &PyParams, ctx: &BuildContext<'_>) -> Result<PyController, String> {
        let model = serde_json::to_string(ctx.model).map_err(|e| e.to_string())?;
        let c = PyController {
            kind: self.kind,
            factory: self.factory.clone(),
            params: Arc::new(params.0.clone()),
            context: Arc::new(ContextData {
                control_period: ctx.control_period,
                seed: ctx.seed,
                base_dir: ctx.base_dir.display().to_string(),
                model,
            }),
            step: None,
            fault: None,
        };
        // The factory runs once here, so that bad parameters are reported before anything runs.
        Python::attach(|py| {
            c.make(py).map(drop).map_err(|e| match fault_or_stop(py, e) {
                Some(msg) => format!("parameters the Python factory accepts ({msg})"),
                None => STOPPED.to_string(),
            })
        })?;
        Ok(c)
    }
}

/// The Python kinds registered in this process, by name.
static KINDS: Mutex<BTreeMap<&'static str, PyKind>> = Mutex::new(BTreeMap::new());

/// The registry every scenario is parsed with: the built-in kinds and the Python ones registered
/// so far.
pub fn registry() -> PyResult<Registry> {
    let kinds = lock(&KINDS);
    let mut r = Registry::builtin();
    for k in kinds.values() {
        r.register(k.clone()).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    }
    Ok(r)
}

/// Registers a controller written in Python as the kind `kind` (`[a-z0-9_]`, not a built-in
/// kind's name): a scenario entry `kind = "…"` (with its `[controller.params]`) then runs it.
///
/// `factory(params: dict, context: wmr.Context)` — typically a class — returns an object whose
/// `step(t, measurement) -> wmr.Command` is called at every control tick (t in s, a
/// `wmr.Measurement`). Registering a name again replaces the factory (for notebooks that rerun a
/// cell); scenarios parsed before keep the kinds they were parsed with.
///
/// Cost: each tick takes the GIL and calls into Python (see docs/python.md for the measured
/// cost per step); runs of a sweep or study that use a Python controller are serialised on the
/// GIL while in Python, the rest of each tick runs in parallel.
#[pyfunction]
#[pyo3(signature = (kind, factory, description = None))]
pub fn register_controller(kind: &str, factory: Bound<'_, PyAny>, description: Option<&str>) -> PyResult<()> {
    if !factory.is_callable() {
        return Err(pyo3::exceptions::PyTypeError::new_err("factory: expected a callable (a class, or a function of (params, context))"));
    }
    let description = match description {
        Some(d) => d.to_string(),
        None => factory
            .getattr("__doc__")
            .ok()
            .and_then(|d| d.extract::<String>().ok())
            .and_then(|d| d.lines().map(str::trim).find(|l| !l.is_empty()).map(str::to_string))
            .unwrap_or_else(|| "a controller written in Python".to_string()),
    };
    let name = intern_name(kind);
    let new = PyKind { kind: name, description: intern_name(&description), factory: Arc::new(factory.unbind()) };
    // Checked against the built-in kinds (and the name rules) before it replaces anything.
    let mut trial = Registry::builtin();
    trial.register(new.clone()).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    lock(&KINDS).insert(name, new);
    Ok(())
}

/// Kind names and descriptions must be `&'static str` (the registry's): each distinct one is
/// stored once for the life of the process.
fn intern_name(s: &str) -> &'static str {
    static NAMES: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());
    let mut set = lock(&NAMES);
    if let Some(n) = set.get(s) {
        return n;
    }
    let n: &'static str = Box::leak(s.to_string().into_boxed_str());
    set.insert(n);
    n
}

/// The controller kinds a scenario may name: `(kind, description)`, the built-in ones first,
/// then the library's trackers and the registered Python ones.
#[pyfunction]
pub fn controller_kinds() -> PyResult<Vec<(&'static str, &'static str)>> {
    Ok(registry()?.kinds())
}
