//! The `mpc` controller kind: linear time-varying model predictive control on the
//! tracking-error dynamics, one quadratic programme per control tick — the law and its QP are
//! [`wmr_core::control::mpc`] (no_std; equations and sources there and in docs/model.md §7).
//! This file is the kind's glue: its `[controller.params]`, their validation, the choice of
//! solver, and clarabel as the reference solver.
//!
//! **Solvers** (`solver`): `"active_set"` (the default) is wmr-core's dense dual active-set
//! solver ([`wmr_core::qp`], Goldfarb–Idnani, warm-started from the previous tick's active
//! set), the one that runs on the robot. `"clarabel"` solves the same QP with clarabel, an
//! interior-point solver for conic programmes: the reference that the agreement tests and the
//! benchmark compare with (docs/performance.md). [`ClarabelQp`] converts the QP into
//! clarabel's form `min ½xᵀPx + qᵀx, Ax + s = b, s ≥ 0`.
//!
//! **Clarabel's reuse.** One clarabel `DefaultSolver` per run, set up on the first tick (presolve
//! off, structural zeros kept, so the data may be overwritten); at every later tick `P`, `q` and
//! `b` are overwritten in place (`update_P`, `update_q`, `update_b`; `A` never changes). Reused:
//! the problem's storage, the KKT matrix's sparsity pattern and its symbolic LDLᵀ analysis,
//! all work vectors, and the equilibration computed from the first tick's data. Not reused:
//! the iterate — clarabel starts every solve from its own initial point. A solve that does not
//! end `Solved`/`AlmostSolved` is a controller fault ([`Controller::fault`]).

use crate::registry::{BuildContext, ControllerKind, Registry};
#[cfg(feature = "clarabel")]
use clarabel::algebra::CscMatrix;
#[cfg(feature = "clarabel")]
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use serde::{Deserialize, Serialize};
use std::fmt;
use wmr_core::control::mpc::{self as core_mpc, MpcConfig};
use wmr_core::control::{Command, ControlInput, Controller, Signal};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::{check_non_negative, check_positive, Validate, Violation};
use wmr_core::qp::DenseQp;

/// Longest horizon accepted (the dense condensed QP grows as `N²`).
pub const MAX_HORIZON: usize = 100;

/// The QP solver of an `mpc` entry (`solver = "active_set"` or `"clarabel"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpcSolver {
    /// wmr-core's dense dual active-set solver (Goldfarb–Idnani, warm-started): no_std, what
    /// the firmware runs.
    #[default]
    ActiveSet,
    /// clarabel (interior point), the reference.
    Clarabel,
}

/// `[controller.params]` of `kind = "mpc"`. Every key is optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcParams {
    /// Horizon `N`, prediction steps (1 … 100). Default 10.
    pub horizon: usize,
    /// Prediction step `T_s`, s (> 0): the horizon spans `N T_s`. Default 0.1.
    pub prediction_step: f64,
    /// State weights `Q = diag(q_x 1/m², q_y 1/m², q_θ 1/rad²)` (≥ 0), per prediction step.
    /// Default `[4, 64, 1]`.
    pub q: [f64; 3],
    /// Input weights `R = diag(r_v s²/m², r_ω s²/rad²)` (> 0), per step, on the feedback
    /// `u = (v_r cos e_θ − v, ω_r − ω)`. Default `[1, 1]`.
    pub r: [f64; 2],
    /// Terminal weights `Q_N` (same units as `q`, ≥ 0) on the last predicted error. Default
    /// `[40, 640, 10]` (ten times `q`).
    pub terminal: [f64; 3],
    /// Bound on the commanded speed, `|v_c| ≤ v_max`, m/s (> 0). Default 1.5.
    pub v_max: f64,
    /// Bound on the commanded yaw rate, `|ω_c| ≤ ω_max`, rad/s (> 0). Default 4.
    pub omega_max: f64,
    /// Optional bound on the commanded acceleration, `|Δv_c| ≤ a_max Δt`, m/s² (> 0). Default:
    /// none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a_max: Option<f64>,
    /// Optional bound on the commanded yaw acceleration, `|Δω_c| ≤ α_max Δt`, rad/s² (> 0).
    /// Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_max: Option<f64>,
    /// The QP solver. Default `"active_set"`.
    pub solver: MpcSolver,
    /// Iteration limit per solve (≥ 1): active-set steps, or clarabel's interior-point
    /// iterations; reaching it is a controller fault. Default 200.
    pub max_iter: u32,
    /// Solve the QP on every `solve_every`-th control tick (≥ 1) and hold its first input `u₁`
    /// in between, the feed-forward `(v_r cos e_θ, ω_r)` still updated every tick; the rate
    /// bounds' first step is then `solve_every · T_c`. Default 1 (every tick), as the study runs.
    pub solve_every: u32,
    /// Publish the wall-clock time of each solve as the signal `mpc_solve_time_s`. Off by
    /// default: a time makes the output differ between runs of the same scenario and seed.
    pub log_solve_time: bool,
}

impl Default for MpcParams {
    fn default() -> Self {
        let c = MpcConfig::<f64>::default();
        Self {
            horizon: c.horizon,
            prediction_step: c.prediction_step,
            q: c.q,
            r: c.r,
            terminal: c.terminal,
            v_max: c.v_max,
            omega_max: c.omega_max,
            a_max: None,
            alpha_max: None,
            solver: MpcSolver::ActiveSet,
            max_iter: c.max_iter,
            solve_every: c.solve_every,
            log_solve_time: false,
        }
    }
}

impl MpcParams {
    /// The core's configuration.
    pub fn config(&self) -> MpcConfig<f64> {
        MpcConfig {
            horizon: self.horizon,
            prediction_step: self.prediction_step,
            q: self.q,
            r: self.r,
            terminal: self.terminal,
            v_max: self.v_max,
            omega_max: self.omega_max,
            a_max: self.a_max,
            alpha_max: self.alpha_max,
            max_iter: self.max_iter,
            solve_every: self.solve_every,
        }
    }
}

impl Validate for MpcParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        if !(1..=MAX_HORIZON).contains(&self.horizon) {
            report(Violation { key: "horizon", value: self.horizon as f64, expected: "a whole number from 1 to 100" });
        }
        check_positive("prediction_step", self.prediction_step, report);
        for (key, v) in ["q[0]", "q[1]", "q[2]"].into_iter().zip(self.q) {
            check_non_negative(key, v, report);
        }
        for (key, v) in ["r[0]", "r[1]"].into_iter().zip(self.r) {
            check_positive(key, v, report);
        }
        for (key, v) in ["terminal[0]", "terminal[1]", "terminal[2]"].into_iter().zip(self.terminal) {
            check_non_negative(key, v, report);
        }
        check_positive("v_max", self.v_max, report);
        check_positive("omega_max", self.omega_max, report);
        if let Some(a) = self.a_max {
            check_positive("a_max", a, report);
        }
        if let Some(a) = self.alpha_max {
            check_positive("alpha_max", a, report);
        }
        if self.max_iter == 0 {
            report(Violation { key: "max_iter", value: 0.0, expected: "a whole number >= 1" });
        }
        if self.solve_every == 0 {
            report(Violation { key: "solve_every", value: 0.0, expected: "a whole number >= 1" });
        }
    }
}

/// The code of a clarabel status, as published in the signal `mpc_status` (the table in
/// docs/model.md §7, `mpc`, beside the active-set solver's [`core_mpc::status_code`]): 0
/// unsolved, 1 solved, 2 primal infeasible, 3 dual infeasible, 4 almost solved, 5 almost primal
/// infeasible, 6 almost dual infeasible, 7 max iterations, 8 max time, 9 numerical error, 10
/// insufficient progress, 11 callback terminated, 12 solver setup failed (not a clarabel
/// status).
#[cfg(feature = "clarabel")]
pub fn status_code(s: SolverStatus) -> u8 {
    match s {
        SolverStatus::Unsolved => 0,
        SolverStatus::Solved => 1,
        SolverStatus::PrimalInfeasible => 2,
        SolverStatus::DualInfeasible => 3,
        SolverStatus::AlmostSolved => 4,
        SolverStatus::AlmostPrimalInfeasible => 5,
        SolverStatus::AlmostDualInfeasible => 6,
        SolverStatus::MaxIterations => 7,
        SolverStatus::MaxTime => 8,
        SolverStatus::NumericalError => 9,
        SolverStatus::InsufficientProgress => 10,
        SolverStatus::CallbackTerminated => 11,
    }
}

/// Status code of a failed solver setup (see [`status_code`]).
pub const STATUS_SETUP_FAILED: u8 = 12;

/// The fault message of a clarabel status that is not a solution (`None` for
/// Solved/AlmostSolved).
#[cfg(feature = "clarabel")]
pub fn fault_of(s: SolverStatus) -> Option<&'static str> {
    Some(match s {
        SolverStatus::Solved | SolverStatus::AlmostSolved => return None,
        SolverStatus::Unsolved => "MPC: QP not solved (unsolved)",
        SolverStatus::PrimalInfeasible => "MPC: QP not solved (primal infeasible)",
        SolverStatus::DualInfeasible => "MPC: QP not solved (dual infeasible)",
        SolverStatus::AlmostPrimalInfeasible => "MPC: QP not solved (almost primal infeasible)",
        SolverStatus::AlmostDualInfeasible => "MPC: QP not solved (almost dual infeasible)",
        SolverStatus::MaxIterations => "MPC: QP not solved (max iterations)",
        SolverStatus::MaxTime => "MPC: QP not solved (max time)",
        SolverStatus::NumericalError => "MPC: QP not solved (numerical error)",
        SolverStatus::InsufficientProgress => "MPC: QP not solved (insufficient progress)",
        SolverStatus::CallbackTerminated => "MPC: QP not solved (callback terminated)",
    })
}

/// The host's dense QP (the core's, in `Vec`s).
pub type HostQp = DenseQp<f64, Vec<f64>, Vec<u16>>;

/// The core MPC in `Vec`s.
pub type HostMpc = core_mpc::Mpc<f64, Vec<f64>, Vec<u16>>;

/// The core MPC of validated parameters `p` and control period `dt` (s), in `Vec`s.
pub fn host_mpc(p: &MpcParams, dt: f64) -> HostMpc {
    let cfg = p.config();
    let reals = vec![0.0; HostMpc::real_len(&cfg)];
    let indices = vec![0; HostMpc::index_len(&cfg)];
    HostMpc::new(cfg, dt, reals, indices).expect("buffers of the lengths the core asks for")
}

#[cfg(feature = "clarabel")]
/// A [`HostQp`] in clarabel's form, `min ½xᵀPx + qᵀx` subject to `Ax + s = b`, `s ≥ 0`: per
/// bound `i` the rows `+xᵢ ≤ ubᵢ`, `−xᵢ ≤ −lbᵢ`, per row `r` the rows `+a_r x ≤ hi_r`,
/// `−a_r x ≤ −lo_r`, in that order, a side that is infinite left out. Set up once on a QP's
/// data; [`update`](Self::update) overwrites `P`, `q` and `b` in place for a QP of the same
/// structure (the same finite sides and nonzeros of `A`).
pub struct ClarabelQp {
    solver: DefaultSolver<f64>,
    /// Per clarabel row: (bound-or-row index, upper side?).
    sides: Vec<(usize, bool)>,
    p: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

#[cfg(feature = "clarabel")]
impl fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ClarabelQp").field("rows", &self.sides.len()).finish_non_exhaustive()
    }
}

/// What a clarabel solve gave.
#[cfg(feature = "clarabel")]
#[derive(Clone, Copy, Debug)]
pub struct ClarabelOutcome<'a> {
    /// Its status.
    pub status: SolverStatus,
    /// `x` (meaningful for Solved / AlmostSolved).
    pub x: &'a [f64],
    /// `½xᵀPx + qᵀx`.
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

#[cfg(feature = "clarabel")]
impl ClarabelQp {
    /// Sets clarabel up on `qp`'s current data with an iteration limit (its settings as the
    /// `mpc` kind uses them: presolve off, zeros kept, no iterative refinement). `None` if
    /// clarabel refuses the data.
    pub fn new(qp: &HostQp, max_iter: u32) -> Option<Self> {
        let n = qp.variables();
        let (h, f, _, _, a, _, _) = qp.data();
        let mut sides = Vec::new();
        for i in 0..n + qp.rows() {
            let (l, u) = qp.limits(i);
            if u.is_finite() {
                sides.push((i, true));
            }
            if l.is_finite() {
                sides.push((i, false));
            }
        }
        let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
        for (row, &(i, upper)) in sides.iter().enumerate() {
            let s = if upper { 1.0 } else { -1.0 };
            if i < n {
                ri.push(row);
                ci.push(i);
                vi.push(s);
            } else {
                for (c, &v) in a[(i - n) * n..(i - n + 1) * n].iter().enumerate() {
                    if v != 0.0 {
                        ri.push(row);
                        ci.push(c);
                        vi.push(s * v);
                    }
                }
            }
        }
        let a_mat = CscMatrix::new_from_triplets(sides.len(), n, ri, ci, vi);
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(h.len());
        colptr.push(0);
        for c in 0..n {
            rowval.extend(0..=c);
            colptr.push(rowval.len());
        }
        let p_mat = CscMatrix::new(n, n, colptr, rowval, h.to_vec());
        let settings = DefaultSettings {
            max_iter,
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            // The QP is strictly convex (R > 0) and tiny: iterative refinement of the KKT solves
            // changed neither the iteration counts nor the errors (to 4 digits) on the built-in
            // scenarios and cost 30 % of the solve time.
            iterative_refinement_enable: false,
            ..DefaultSettings::default()
        };
        let mut b = Vec::with_capacity(sides.len());
        Self::fill_b(&sides, qp, &mut b);
        let cones = [SupportedConeT::NonnegativeConeT(sides.len())];
        // Set up on this QP's own data: clarabel's equilibration is computed from it.
        let solver = DefaultSolver::new(&p_mat, f, &a_mat, &b, &cones, settings).ok()?;
        Some(Self { solver, sides, p: h.to_vec(), q: f.to_vec(), b })
    }

    /// `b` of `qp` for the rows `sides`.
    fn fill_b(sides: &[(usize, bool)], qp: &HostQp, b: &mut Vec<f64>) {
        b.clear();
        for &(i, upper) in sides {
            let (l, u) = qp.limits(i);
            b.push(if upper { u } else { -l });
        }
    }

    /// Overwrites `P`, `q` and `b` with `qp`'s current data.
    pub fn update(&mut self, qp: &HostQp) -> Result<(), &'static str> {
        let (h, f, ..) = qp.data();
        Self::fill_b(&self.sides, qp, &mut self.b);
        // clarabel's update takes a `Vec` (its trait is not implemented for unsized slices).
        self.p.clear();
        self.p.extend_from_slice(h);
        self.q.clear();
        self.q.extend_from_slice(f);
        let s = &mut self.solver;
        s.update_P(&self.p)
            .and_then(|()| s.update_q(&self.q))
            .and_then(|()| s.update_b(&self.b))
            .map_err(|_| "clarabel refused the data update (a changed structure)")
    }

    /// Solves.
    pub fn solve(&mut self) -> ClarabelOutcome<'_> {
        self.solver.solve();
        let s = &self.solver.solution;
        ClarabelOutcome { status: s.status, x: &s.x, objective: s.obj_val, iterations: s.iterations }
    }
}

/// The signals, in order: the core MPC's, then `mpc_solve_time_s` (only with `log_solve_time`).
const SIGNALS: [Signal; 6] = [
    core_mpc::SIGNALS[0],
    core_mpc::SIGNALS[1],
    core_mpc::SIGNALS[2],
    core_mpc::SIGNALS[3],
    core_mpc::SIGNALS[4],
    Signal { name: "mpc_solve_time_s", unit: "s", description: "wall-clock time of this tick's solve" },
];

/// The MPC controller of the kind: wmr-core's [`core_mpc::Mpc`] in `Vec`s and, with
/// `solver = "clarabel"`, the clarabel solver it overwrites in place (after the first tick).
pub struct Mpc {
    core: HostMpc,
    solver: MpcSolver,
    #[cfg(feature = "clarabel")]
    clarabel: Option<Box<ClarabelQp>>,
    log_solve_time: bool,
    solve_time: f64,
}

impl Clone for Mpc {
    /// A copy without clarabel's solver (the copy sets up its own on its first tick).
    fn clone(&self) -> Self {
        Self {
            core: self.core.clone(),
            solver: self.solver,
            #[cfg(feature = "clarabel")]
            clarabel: None,
            log_solve_time: self.log_solve_time,
            solve_time: self.solve_time,
        }
    }
}

impl fmt::Debug for Mpc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("Mpc");
        d.field("config", self.core.config()).field("solver", &self.solver);
        #[cfg(feature = "clarabel")]
        d.field("clarabel_set_up", &self.clarabel.is_some());
        d.field("v_c", &self.core.velocity_command()).finish_non_exhaustive()
    }
}

impl Mpc {
    /// An MPC with validated parameters and control period `dt` (s).
    pub fn new(p: &MpcParams, dt: f64) -> Self {
        Self {
            core: host_mpc(p, dt),
            solver: p.solver,
            #[cfg(feature = "clarabel")]
            clarabel: None,
            log_solve_time: p.log_solve_time,
            solve_time: 0.0,
        }
    }

    /// The core MPC (its QP of the last solving tick, its configuration).
    pub fn core(&self) -> &HostMpc {
        &self.core
    }

    /// This tick's QP with clarabel; `Err` with the status code and fault if clarabel fails to
    /// set up or to solve.
    #[cfg(feature = "clarabel")]
    fn solve_clarabel(&mut self) -> (core_mpc::Solution<f64>, u32, u8) {
        let qp = self.core.qp();
        match self.clarabel.as_mut() {
            Some(c) => {
                if c.update(qp).is_err() {
                    return (Err("MPC: QP data update refused"), 0, STATUS_SETUP_FAILED);
                }
            }
            None => match ClarabelQp::new(qp, self.core.config().max_iter) {
                Some(c) => self.clarabel = Some(Box::new(c)),
                None => return (Err("MPC: QP solver setup failed"), 0, STATUS_SETUP_FAILED),
            },
        }
        let out = self.clarabel.as_mut().expect("set up above").solve();
        let code = status_code(out.status);
        match fault_of(out.status) {
            Some(f) => (Err(f), out.iterations, code),
            None => (Ok((Vector2::new(out.x[0], out.x[1]), out.objective)), out.iterations, code),
        }
    }
}

impl Controller for Mpc {
    fn step(&mut self, input: &ControlInput) -> Command {
        if let Some(held) = self.core.prepare(input) {
            return held;
        }
        let t0 = self.log_solve_time.then(std::time::Instant::now);
        let (solution, iterations, code) = match self.solver {
            #[cfg(feature = "clarabel")]
            MpcSolver::Clarabel => self.solve_clarabel(),
            // Refused when the controller is built (MpcKind::build).
            #[cfg(not(feature = "clarabel"))]
            MpcSolver::Clarabel => (Err("MPC: no clarabel in this build"), 0, STATUS_SETUP_FAILED),
            MpcSolver::ActiveSet => self.core.solve_active_set(),
        };
        if let Some(t0) = t0 {
            self.solve_time = t0.elapsed().as_secs_f64();
        }
        self.core.conclude(solution, iterations, code)
    }

    fn reset(&mut self) {
        // Clarabel's solver goes too: it keeps the equilibration (scaling) of the data of its
        // first tick, so a reused one would not give a fresh controller's bits. The next tick
        // sets up a new one.
        #[cfg(feature = "clarabel")]
        {
            self.clarabel = None;
        }
        self.core.reset();
        self.solve_time = 0.0;
    }

    fn velocity_command(&self) -> Option<Vector2<f64>> {
        self.core.velocity_command()
    }

    fn signals(&self) -> &[Signal] {
        if self.log_solve_time {
            &SIGNALS
        } else {
            &SIGNALS[..5]
        }
    }

    fn read_signals(&self, out: &mut [f64]) {
        self.core.read_signals(&mut out[..5]);
        if self.log_solve_time {
            out[5] = self.solve_time;
        }
    }

    fn fault(&self) -> Option<&'static str> {
        self.core.fault()
    }
}

/// The kind: `kind = "mpc"` in a scenario.
pub struct MpcKind;

impl ControllerKind for MpcKind {
    type Params = MpcParams;
    type Controller = Mpc;

    fn kind(&self) -> &'static str {
        "mpc"
    }

    fn description(&self) -> &'static str {
        "linear time-varying MPC on the tracking-error model (Klančar & Škrjanc 2007), a QP per tick (dense active set, or clarabel), with the PD wheel loops"
    }

    fn build(&self, params: &MpcParams, ctx: &BuildContext<'_>) -> Result<Mpc, String> {
        if cfg!(not(feature = "clarabel")) && params.solver == MpcSolver::Clarabel {
            return Err("solver = \"clarabel\": this build of wmr has no clarabel (wmr-sim's feature `clarabel`, off in the \
                        browser's build): use \"active_set\""
                .into());
        }
        // WebAssembly in a browser has no std clock (`Instant::now` would abort the run).
        if cfg!(target_family = "wasm") && params.log_solve_time {
            return Err("log_solve_time = true: this build (WebAssembly) has no clock to time solves with".into());
        }
        Ok(Mpc::new(params, ctx.control_period))
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(MpcKind).expect("`mpc` is a new, valid kind name");
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_core::reference::RefPoint;
    use wmr_core::Pose;

    fn input(e: [f64; 3], r: RefPoint) -> ControlInput {
        // A pose whose body-frame error to r.pose is e.
        let th = r.pose.theta - e[2];
        let (s, c) = th.sin_cos();
        let pose = Pose::new(r.pose.x - (c * e[0] - s * e[1]), r.pose.y - (s * e[0] + c * e[1]), th);
        ControlInput { t: 0.0, dt: 1e-3, pose, nu: Vector2::zeros(), reference: r }
    }

    fn reference() -> RefPoint {
        RefPoint { pose: Pose::new(1.0, 2.0, 0.4), v: 0.5, omega: 0.3, v_dot: 0.2, omega_dot: -0.1, v_ddot: 0.0 }
    }

    /// Both solvers on the same ticks, with active speed, yaw-rate and rate bounds: the same
    /// command to 1e-6 and the same cost to 1e-6 relative; the active set's cost is never
    /// above clarabel's by more than that (it is the exact optimum of the same QP).
    #[test]
    fn the_two_solvers_give_the_same_command() {
        let p = MpcParams { v_max: 0.6, omega_max: 0.8, a_max: Some(2.0), alpha_max: Some(5.0), ..MpcParams::default() };
        let mut a = Mpc::new(&p, 1e-3);
        let mut c = Mpc::new(&MpcParams { solver: MpcSolver::Clarabel, ..p.clone() }, 1e-3);
        let mut active_ticks = 0;
        for k in 0..50 {
            let e = [0.3 * (k as f64 * 0.3).sin(), 0.5 - 0.01 * k as f64, 0.6 * (k as f64 * 0.2).cos()];
            let ci = input(e, reference());
            let (va, vc) = (a.step(&ci).value(), c.step(&ci).value());
            assert_eq!((a.fault(), c.fault()), (None, None), "tick {k}");
            assert!((va - vc).norm() < 1e-6, "tick {k}: {va:?} vs {vc:?}");
            let mut sa = [0.0; 5];
            let mut sc = [0.0; 5];
            a.read_signals(&mut sa);
            c.read_signals(&mut sc);
            assert!((sa[4] - sc[4]).abs() < 1e-6 * (1.0 + sc[4].abs()), "tick {k}: cost {} vs {}", sa[4], sc[4]);
            active_ticks += usize::from(a.core().qp().active().count() > 0);
        }
        assert!(active_ticks > 25, "bounds active on only {active_ticks} of 50 ticks");
    }
}
