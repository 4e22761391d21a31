//! The MPC with both solvers on every QP: the agreement tests' and the solver benchmark's
//! instrument (`cargo run --release -p wmr-sim --example mpc_solvers`, docs/performance.md).
//!
//! [`MpcCheckKind`] is a controller kind (`kind = "mpc_check"`, the `mpc` kind's parameters)
//! that is not in [`Registry::builtin`]: a test or a benchmark registers it with a
//! [`QpLog`] and replaces `kind = "mpc"` by it. Its controller runs the MPC with the
//! active-set solver — the command it applies, so the run is the `mpc` kind's run — and solves
//! each tick's QP a second time with clarabel ([`ClarabelQp`]), timing both, and appends a
//! [`QpRecord`] per QP to the log.

use crate::kinds::mpc::{host_mpc, ClarabelQp, HostMpc, MpcParams};
use crate::registry::{BuildContext, ControllerKind, Registry};
use crate::runner::{Prepared, RunOptions};
use clarabel::solver::SolverStatus;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use wmr_core::control::{Command, ControlInput, Controller, Signal};
use wmr_core::nalgebra::Vector2;
use wmr_core::qp::{Kkt, QpStatus};

/// One QP solved by both solvers.
#[derive(Clone, Copy, Debug)]
pub struct QpRecord {
    /// The active set's status.
    pub active_set: QpStatus,
    /// Clarabel's status.
    pub clarabel: SolverStatus,
    /// `max_i |x_i − x_i^clarabel|` (NaN unless both solved).
    pub x_diff: f64,
    /// `max_i |x_i|` of the active set's solution.
    pub x_norm: f64,
    /// The active set's objective `½xᵀPx + qᵀx` minus clarabel's.
    pub objective_diff: f64,
    /// The active set's optimality residuals (from the data and its active set).
    pub kkt: Kkt<f64>,
    /// Active constraints at the active set's solution.
    pub active: usize,
    /// Active-set steps.
    pub iterations_active_set: u32,
    /// Clarabel's interior-point iterations.
    pub iterations_clarabel: u32,
    /// Wall-clock time of building the QP (wmr-core's `Mpc::prepare`: Γ, P, q and the bounds),
    /// s.
    pub time_build: f64,
    /// Wall-clock time of the active set's solve (the QP already in its buffer), s.
    pub time_active_set: f64,
    /// Wall-clock time of clarabel's data update and solve (the first QP of a run: the solve
    /// only, its set-up not counted), s.
    pub time_clarabel: f64,
}

/// Where [`MpcCheck`] controllers append their records (shared by every copy).
pub type QpLog = Arc<Mutex<Vec<QpRecord>>>;

/// The MPC, active set applied, clarabel beside it (see the [module docs](self)).
pub struct MpcCheck {
    core: HostMpc,
    clarabel: Option<Box<ClarabelQp>>,
    max_iter: u32,
    log: QpLog,
}

impl std::fmt::Debug for MpcCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpcCheck").field("config", self.core.config()).finish_non_exhaustive()
    }
}

impl Clone for MpcCheck {
    fn clone(&self) -> Self {
        Self { core: self.core.clone(), clarabel: None, max_iter: self.max_iter, log: Arc::clone(&self.log) }
    }
}

impl Controller for MpcCheck {
    fn step(&mut self, input: &ControlInput) -> Command {
        let tb = Instant::now();
        if let Some(held) = self.core.prepare(input) {
            return held;
        }
        let time_build = tb.elapsed().as_secs_f64();
        let qp = self.core.qp_mut();
        let t0 = Instant::now();
        let status = qp.solve();
        let time_active_set = t0.elapsed().as_secs_f64();
        let (solution, iterations, code) = self.core.active_set_solution();
        let qp = self.core.qp();
        let (x, objective) = (qp.solution().to_vec(), qp.objective());
        let (kkt, active) = (qp.kkt(), qp.active().count());
        let t1;
        match self.clarabel.as_mut() {
            Some(c) => {
                t1 = Instant::now();
                c.update(qp).expect("an MPC QP keeps its structure");
            }
            None => {
                self.clarabel = Some(Box::new(ClarabelQp::new(qp, self.max_iter).expect("clarabel sets up on an MPC QP")));
                t1 = Instant::now();
            }
        }
        let out = self.clarabel.as_mut().expect("set up above").solve();
        let time_clarabel = t1.elapsed().as_secs_f64();
        let both = status == QpStatus::Solved && matches!(out.status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        let x_diff = if both { x.iter().zip(out.x).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) } else { f64::NAN };
        let record = QpRecord {
            active_set: status,
            clarabel: out.status,
            x_diff,
            x_norm: x.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            objective_diff: objective - out.objective,
            kkt,
            active,
            iterations_active_set: iterations,
            iterations_clarabel: out.iterations,
            time_build,
            time_active_set,
            time_clarabel,
        };
        self.log.lock().unwrap_or_else(|e| e.into_inner()).push(record);
        self.core.conclude(solution, iterations, code)
    }

    fn reset(&mut self) {
        self.core.reset();
        self.clarabel = None;
    }

    fn velocity_command(&self) -> Option<Vector2<f64>> {
        self.core.velocity_command()
    }

    fn signals(&self) -> &[Signal] {
        self.core.signals()
    }

    fn read_signals(&self, out: &mut [f64]) {
        self.core.read_signals(out)
    }

    fn fault(&self) -> Option<&'static str> {
        self.core.fault()
    }
}

/// `kind = "mpc_check"`: the `mpc` kind's parameters (`solver` is ignored: both run), its
/// records appended to `log`.
pub struct MpcCheckKind {
    /// The shared log.
    pub log: QpLog,
}

impl ControllerKind for MpcCheckKind {
    type Params = MpcParams;
    type Controller = MpcCheck;

    fn kind(&self) -> &'static str {
        "mpc_check"
    }

    fn description(&self) -> &'static str {
        "the mpc kind with its QP solved by the active set (applied) and by clarabel (compared), every QP recorded"
    }

    fn build(&self, params: &MpcParams, ctx: &BuildContext<'_>) -> Result<MpcCheck, String> {
        Ok(MpcCheck { core: host_mpc(params, ctx.control_period), clarabel: None, max_iter: params.max_iter, log: Arc::clone(&self.log) })
    }
}

/// The study's three scenarios, whose QPs [`record`] records by default.
pub const STUDY_SCENARIOS: [&str; 3] = ["study_line", "study_eight", "study_disturbed"];

/// Runs the built-in scenarios `names` as written, with their controllers replaced by one
/// `mpc_check` entry (`params`: TOML lines of its `[controller.params]`, e.g. `"v_max = 0.6"`),
/// every QP appended to `log`. An error if a scenario is unknown or a run does not complete.
pub fn record(log: &QpLog, names: &[&str], params: &str) -> Result<(), String> {
    let mut registry = Registry::builtin();
    registry.register(MpcCheckKind { log: Arc::clone(log) }).map_err(|e| e.to_string())?;
    for name in names {
        let full = crate::scenario::BUILTIN.iter().find(|(n, _)| n == name).ok_or(format!("no built-in scenario {name}"))?.1;
        let head = full.find("\n[[controller]]").map_or(full, |i| &full[..i]);
        let text = format!("{head}\n[[controller]]\nkind = \"mpc_check\"\n[controller.params]\n{params}\n");
        let s = crate::scenario::parse_with(&text, name, ".".into(), &registry).map_err(|e| e.to_string())?;
        let runs = Prepared::new(s)
            .map_err(|e| e.to_string())?
            .run_all(&RunOptions { csv_dir: None, keep_rows: None })
            .map_err(|e| e.to_string())?;
        for r in runs {
            if r.status.label() != "completed" {
                return Err(format!("{name}: {}", r.status));
            }
        }
    }
    Ok(())
}
