//! The `mpc` controller kind: linear time-varying model predictive control on the
//! tracking-error dynamics, one quadratic programme per control tick (solved with clarabel).
//!
//! Sources: G. Klančar, I. Škrjanc, "Tracking-error model-based predictive control for mobile
//! robots in real time", *Robotics and Autonomous Systems* 55 (2007) 460–469; F. Kühne,
//! W. F. Lages, J. M. G. da Silva Jr., "Model predictive control of a mobile robot using
//! linearization", *Proc. Mechatronics and Robotics* 2004.
//!
//! **Error model.** With the body-frame error `e = (e_x, e_y, e_θ)` (S-18) and the feedback
//! input `u = (u₁, u₂) = (v_r cos e_θ − v, ω_r − ω)`, the error dynamics (S-20) are exactly
//! `ė_x = ω e_y + u₁`, `ė_y = −ω e_x + v_r sin e_θ`, `ė_θ = u₂`. Linearised about `e = 0, u = 0`:
//! `ė = A(t) e + B u`, `A = [[0, ω_r, 0], [−ω_r, 0, v_r], [0, 0, 0]]`, `B = [[1, 0], [0, 0], [0, 1]]`,
//! discretised by forward Euler with the prediction step `T_s` as in Klančar & Škrjanc:
//! `e_{j+1} = (I + T_s A_j) e_j + T_s B u_j`.
//!
//! **Reference over the horizon.** The controller sees the reference only at the current tick
//! (`RefPoint`: `v_r, ω_r, v̇_r, ω̇_r`); over the horizon it extrapolates to first order,
//! `v_{r,j} = v_r + j T_s v̇_r`, `ω_{r,j} = ω_r + j T_s ω̇_r` (the sources use the known future
//! reference instead). Exact for lines and circles, an `O((N T_s)²)` approximation otherwise.
//!
//! **QP** (condensed: the `2N` inputs are the variables, the predicted errors are eliminated).
//! `E = Φ e₀ + Γ U`, cost `J = Σ_{j=1}^{N−1} e_jᵀ Q e_j + e_Nᵀ Q_N e_N + Σ_{j=0}^{N−1} u_jᵀ R u_j`
//! (diagonal `Q`, `Q_N`, `R`), i.e. `min ½ Uᵀ P U + qᵀ U` with `P = 2(Γᵀ Q̄ Γ + R̄)` and
//! `q = 2 Γᵀ Q̄ Φ e₀`, subject to linear inequalities on the resulting velocities
//! `v_j = v_{r,j} cos e_θ(0) − u₁,j` and `ω_j = ω_{r,j} − u₂,j` (cos of the *current* heading error
//! over the whole horizon, exact at `j = 0`): `|v_j| ≤ v_max`, `|ω_j| ≤ ω_max`, and optionally
//! `|v_j − v_{j−1}| ≤ a_max Δ_j`, `|ω_j − ω_{j−1}| ≤ α_max Δ_j` with `Δ₀ = T_c` (the control period:
//! `v_{−1}` is the command applied at the previous tick; on the first tick the measured ν,
//! clamped into the bounds) and `Δ_j = T_s` after. The constraint matrix is therefore constant;
//! only its right-hand side changes. Applied: `v_c = (v_r cos e_θ − u₁,₀, ω_r − u₂,₀)`, as a
//! `Command::Velocity` — the error model is kinematic (its inputs are body velocities), so
//! the wheel-speed PD loops (`simulation.velocity_loop`) track `v_c`, as the robots of both
//! sources track the MPC's velocities with their drives' speed loops.
//!
//! **Solver reuse.** One clarabel `DefaultSolver` per run, set up on the first tick (presolve
//! off, structural zeros kept, so the data may be overwritten); at every later tick `P`, `q` and
//! `b` are overwritten in place (`update_P`, `update_q`, `update_b`; `A` never changes). Reused:
//! the problem's storage, the KKT matrix's sparsity pattern and its symbolic LDLᵀ analysis
//! (ordering, elimination tree), all work vectors, and the equilibration (diagonal scaling)
//! computed from the first tick's data. Not reused: the iterate — clarabel is an interior-point
//! method and starts every solve from its own initial point (it takes no primal warm start).
//! A solve that does not end `Solved`/`AlmostSolved` is a controller fault ([`Controller::fault`]).

use crate::registry::{BuildContext, ControllerKind, Registry};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use serde::{Deserialize, Serialize};
use std::fmt;
use wmr_core::control::{Command, ControlInput, Controller, Signal, TrackingError};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::{check_non_negative, check_positive, Validate, Violation};

/// Longest horizon accepted (the dense condensed QP grows as `N²`).
pub const MAX_HORIZON: usize = 100;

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
    /// Interior-point iteration limit per solve (≥ 1); reaching it is a controller fault.
    /// Default 50.
    pub max_iter: u32,
    /// Solve the QP on every `solve_every`-th control tick (≥ 1) and hold its first input `u₁`
    /// in between, the feed-forward `(v_r cos e_θ, ω_r)` still updated every tick; the rate
    /// bounds' first step is then `solve_every · T_c`. Default 1 (every tick). The study runs
    /// the MPC at 50 Hz (`solve_every = 20` at 1 kHz) to keep `wmr compare` under a minute
    /// (docs/study.md gives the measured cost in accuracy).
    pub solve_every: u32,
    /// Publish the wall-clock time of each solve as the signal `mpc_solve_time_s`. Off by
    /// default: a time makes the output differ between runs of the same scenario and seed.
    pub log_solve_time: bool,
}

impl Default for MpcParams {
    fn default() -> Self {
        Self {
            horizon: 10,
            prediction_step: 0.1,
            q: [4.0, 64.0, 1.0],
            r: [1.0, 1.0],
            terminal: [40.0, 640.0, 10.0],
            v_max: 1.5,
            omega_max: 4.0,
            a_max: None,
            alpha_max: None,
            max_iter: 50,
            solve_every: 1,
            log_solve_time: false,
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

/// The code of a clarabel status, as published in the signal `mpc_status` (table in
/// docs/model.md §7, `mpc`): 0 unsolved (no solve yet), 1 solved, 2 primal infeasible, 3 dual
/// infeasible, 4 almost solved, 5 almost primal infeasible, 6 almost dual infeasible, 7 max
/// iterations, 8 max time, 9 numerical error, 10 insufficient progress, 11 callback
/// terminated, 12 solver setup failed (not a clarabel status).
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

/// The fault message of a status that is not a solution (`None` for Solved/AlmostSolved).
fn fault_of(s: SolverStatus) -> Option<&'static str> {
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

/// The signals, in order; the last only with `log_solve_time`.
const SIGNALS: [Signal; 6] = [
    Signal { name: "mpc_iterations", unit: "1", description: "interior-point iterations of this tick's solve" },
    Signal { name: "mpc_status", unit: "1", description: "solver status code (1 solved, 4 almost solved; table in the docs)" },
    Signal { name: "mpc_u_v_mps", unit: "m/s", description: "first predicted input u₁ = v_r cos e_θ − v_c" },
    Signal { name: "mpc_u_omega_radps", unit: "rad/s", description: "first predicted input u₂ = ω_r − ω_c" },
    Signal { name: "mpc_cost", unit: "1", description: "optimal cost J of the horizon" },
    Signal { name: "mpc_solve_time_s", unit: "s", description: "wall-clock time of this tick's solve" },
];

/// `Σ wᵢ xᵢ yᵢ`.
#[inline]
fn weighted_dot(w: &[f64], x: &[f64], y: &[f64]) -> f64 {
    w.iter().zip(x).zip(y).map(|((w, x), y)| w * x * y).sum()
}

/// The MPC controller: its parameters, the constant constraint matrix, the work buffers of the
/// condensed QP, and (after the first tick) the clarabel solver it overwrites in place.
pub struct Mpc {
    p: MpcParams,
    /// Control period `T_c`, s (the first step of the rate bounds).
    dt: f64,
    /// `Γ`, `3N × 2N`, column-major.
    gamma: Vec<f64>,
    /// Free response `Φ e₀` (`e₁ … e_N`), `3N`.
    free: Vec<f64>,
    /// Diagonal of `Q̄` (`Q` … `Q`, `Q_N`), `3N`.
    weights: Vec<f64>,
    /// Upper triangle of `P`, column by column (clarabel's CSC order), `2N(2N+1)/2`.
    p_val: Vec<f64>,
    q_vec: Vec<f64>,
    b_vec: Vec<f64>,
    /// Constant constraint matrix `A` (`Ax ≤ b`).
    a_mat: CscMatrix<f64>,
    solver: Option<Box<DefaultSolver<f64>>>,
    /// The command of the last tick (`v_{−1}` of the rate bounds); `None` before the first.
    prev: Option<Vector2<f64>>,
    v_c: Vector2<f64>,
    u0: Vector2<f64>,
    iterations: u32,
    status: u8,
    cost: f64,
    solve_time: f64,
    fault: Option<&'static str>,
    /// Control ticks since the last reset (the QP is solved when it is a multiple of
    /// `solve_every`).
    tick: u64,
}

impl Clone for Mpc {
    /// A copy without the solver (the copy sets up its own on its first tick).
    fn clone(&self) -> Self {
        Self {
            p: self.p.clone(),
            dt: self.dt,
            gamma: self.gamma.clone(),
            free: self.free.clone(),
            weights: self.weights.clone(),
            p_val: self.p_val.clone(),
            q_vec: self.q_vec.clone(),
            b_vec: self.b_vec.clone(),
            a_mat: self.a_mat.clone(),
            solver: None,
            prev: self.prev,
            v_c: self.v_c,
            u0: self.u0,
            iterations: self.iterations,
            status: self.status,
            cost: self.cost,
            solve_time: self.solve_time,
            fault: self.fault,
            tick: self.tick,
        }
    }
}

impl fmt::Debug for Mpc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Mpc")
            .field("params", &self.p)
            .field("solver_set_up", &self.solver.is_some())
            .field("v_c", &self.v_c)
            .field("status", &self.status)
            .finish_non_exhaustive()
    }
}

impl Mpc {
    /// An MPC with validated parameters and control period `dt` (s).
    pub fn new(p: &MpcParams, dt: f64) -> Self {
        let n = p.horizon;
        let nu = 2 * n;
        let mut weights = Vec::with_capacity(3 * n);
        for j in 0..n {
            weights.extend_from_slice(if j + 1 == n { &p.terminal } else { &p.q });
        }
        // Constraint rows, per step j: +u₁ ≤, −u₁ ≤, +u₂ ≤, −u₂ ≤ (bounds), then with rate
        // bounds ±(u₁,j − u₁,j−1) ≤, ±(u₂,j − u₂,j−1) ≤ (the u_{j−1} term absent at j = 0).
        let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        for j in 0..n {
            for k in 0..2 {
                for s in [1.0, -1.0] {
                    ri.push(row);
                    ci.push(2 * j + k);
                    vi.push(s);
                    row += 1;
                }
            }
        }
        for (k, on) in [p.a_max.is_some(), p.alpha_max.is_some()].into_iter().enumerate() {
            if !on {
                continue;
            }
            for j in 0..n {
                for s in [1.0, -1.0] {
                    ri.push(row);
                    ci.push(2 * j + k);
                    vi.push(s);
                    if j > 0 {
                        ri.push(row);
                        ci.push(2 * (j - 1) + k);
                        vi.push(-s);
                    }
                    row += 1;
                }
            }
        }
        let a_mat = CscMatrix::new_from_triplets(row, nu, ri, ci, vi);
        Self {
            p: p.clone(),
            dt: dt * f64::from(p.solve_every.max(1)),
            gamma: vec![0.0; 3 * n * nu],
            free: vec![0.0; 3 * n],
            weights,
            p_val: vec![0.0; nu * (nu + 1) / 2],
            q_vec: vec![0.0; nu],
            b_vec: vec![0.0; row],
            a_mat,
            solver: None,
            prev: None,
            v_c: Vector2::zeros(),
            u0: Vector2::zeros(),
            iterations: 0,
            status: 0,
            cost: 0.0,
            solve_time: 0.0,
            fault: None,
            tick: 0,
        }
    }

    /// Fills `Γ`, `Φ e₀`, `P`, `q` and `b` for this tick.
    fn build_qp(&mut self, e0: &TrackingError, input: &ControlInput) {
        let p = &self.p;
        let n = p.horizon;
        let rows = 3 * n;
        let ts = p.prediction_step;
        let r = &input.reference;
        let vr = |j: usize| r.v + j as f64 * ts * r.v_dot;
        let wr = |j: usize| r.omega + j as f64 * ts * r.omega_dot;
        // A_j x = x + T_s (ω_j x₁, −ω_j x₀ + v_j x₂, 0).
        let step = |j: usize, x: [f64; 3]| {
            let (v, w) = (vr(j), wr(j));
            [x[0] + ts * w * x[1], x[1] + ts * (-w * x[0] + v * x[2]), x[2]]
        };
        // Free response: e_{j+1} = A_j e_j.
        let mut x = [e0.x, e0.y, e0.theta];
        for j in 0..n {
            x = step(j, x);
            self.free[3 * j..3 * j + 3].copy_from_slice(&x);
        }
        // Γ column by column: u_{j,k} enters at e_{j+1} as T_s B_k, then propagates by A_i.
        for c in 0..2 * n {
            let (j, k) = (c / 2, c % 2);
            let col = &mut self.gamma[c * rows..(c + 1) * rows];
            col[..3 * j].fill(0.0);
            let mut g = if k == 0 { [ts, 0.0, 0.0] } else { [0.0, 0.0, ts] };
            col[3 * j..3 * j + 3].copy_from_slice(&g);
            for i in j + 1..n {
                g = step(i, g);
                col[3 * i..3 * i + 3].copy_from_slice(&g);
            }
        }
        // P = 2(Γᵀ Q̄ Γ + R̄) (upper triangle, by columns), q = 2 Γᵀ Q̄ Φ e₀. Column c of Γ is
        // zero above row 3⌊c/2⌋.
        let mut idx = 0;
        for b in 0..2 * n {
            let gb = &self.gamma[b * rows..(b + 1) * rows];
            for a in 0..=b {
                let ga = &self.gamma[a * rows..(a + 1) * rows];
                let start = 3 * (b / 2);
                let mut s = weighted_dot(&self.weights[start..], &ga[start..], &gb[start..]);
                if a == b {
                    s += p.r[b % 2];
                }
                self.p_val[idx] = 2.0 * s;
                idx += 1;
            }
            let start = 3 * (b / 2);
            self.q_vec[b] = 2.0 * weighted_dot(&self.weights[start..], &gb[start..], &self.free[start..]);
        }
        // b: the bounds on v_j = c_j − u₁,j, ω_j = ω_{r,j} − u₂,j (c_j = v_{r,j} cos e_θ(0)).
        let cos0 = libm::cos(e0.theta);
        let c = |j: usize| [vr(j) * cos0, wr(j)];
        let lim = [p.v_max, p.omega_max];
        let mut row = 0;
        for j in 0..n {
            let cj = c(j);
            for k in 0..2 {
                self.b_vec[row] = lim[k] + cj[k]; // u ≤ lim + c   ⇔ v ≥ −lim
                self.b_vec[row + 1] = lim[k] - cj[k]; // −u ≤ lim − c ⇔ v ≤ lim
                row += 2;
            }
        }
        // Rates: v_j − v_{j−1} = (c_j − c_{j−1}) − (u_j − u_{j−1}); at j = 0, c₀ − u₀ − v_prev.
        let prev =
            self.prev.unwrap_or_else(|| Vector2::new(input.nu[0].clamp(-p.v_max, p.v_max), input.nu[1].clamp(-p.omega_max, p.omega_max)));
        for (k, rate) in [p.a_max, p.alpha_max].into_iter().enumerate() {
            let Some(rate) = rate else { continue };
            for j in 0..n {
                let before = if j == 0 { prev[k] } else { c(j - 1)[k] };
                let d = c(j)[k] - before;
                let slack = rate * if j == 0 { self.dt } else { ts };
                self.b_vec[row] = slack + d; // (u_j − u_{j−1}) ≤ slack + d  ⇔ Δv ≥ −slack
                self.b_vec[row + 1] = slack - d; // −(u_j − u_{j−1}) ≤ slack − d ⇔ Δv ≤ slack
                row += 2;
            }
        }
    }

    /// `ẽ₀ᵀ Φᵀ Q̄ Φ e₀`: the cost's part that does not depend on U.
    fn free_cost(&self) -> f64 {
        self.free.iter().zip(&self.weights).map(|(x, w)| w * x * x).sum()
    }

    /// Sets up the solver on the current data (first tick of a run).
    fn set_up(&mut self) -> Result<(), ()> {
        let nu = 2 * self.p.horizon;
        let mut colptr = Vec::with_capacity(nu + 1);
        let mut rowval = Vec::with_capacity(self.p_val.len());
        colptr.push(0);
        for c in 0..nu {
            rowval.extend(0..=c);
            colptr.push(rowval.len());
        }
        let p_mat = CscMatrix::new(nu, nu, colptr, rowval, self.p_val.clone());
        let settings = DefaultSettings {
            max_iter: self.p.max_iter,
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            // The QP is strictly convex (R > 0) and tiny: iterative refinement of the KKT solves
            // changed neither the iteration counts nor the errors (to 4 digits) on the built-in
            // scenarios and cost 30 % of the solve time.
            iterative_refinement_enable: false,
            ..DefaultSettings::default()
        };
        let cones = [SupportedConeT::NonnegativeConeT(self.b_vec.len())];
        match DefaultSolver::new(&p_mat, &self.q_vec, &self.a_mat, &self.b_vec, &cones, settings) {
            Ok(s) => {
                self.solver = Some(Box::new(s));
                Ok(())
            }
            Err(_) => Err(()),
        }
    }
}

impl Controller for Mpc {
    fn step(&mut self, input: &ControlInput) -> Command {
        let r = &input.reference;
        let e0 = TrackingError::between(&input.pose, &r.pose);
        let solve = self.tick.is_multiple_of(u64::from(self.p.solve_every.max(1)));
        self.tick += 1;
        if !solve {
            // Between solves: the held feedback u₁ on this tick's feed-forward.
            self.v_c = Vector2::new(r.v * libm::cos(e0.theta) - self.u0[0], r.omega - self.u0[1]);
            return Command::Velocity(self.v_c);
        }
        self.build_qp(&e0, input);
        if let Some(s) = self.solver.as_mut() {
            // Same sparsity pattern, presolve off, zeros kept: these cannot fail.
            let updated = s.update_P(&self.p_val).and_then(|()| s.update_q(&self.q_vec)).and_then(|()| s.update_b(&self.b_vec));
            if updated.is_err() {
                self.status = STATUS_SETUP_FAILED;
                self.fault = Some("MPC: QP data update refused");
                self.v_c = Vector2::new(f64::NAN, f64::NAN);
                return Command::Velocity(self.v_c);
            }
        } else if self.set_up().is_err() {
            self.status = STATUS_SETUP_FAILED;
            self.fault = Some("MPC: QP solver setup failed");
            self.v_c = Vector2::new(f64::NAN, f64::NAN);
            return Command::Velocity(self.v_c);
        }
        let free_cost = self.free_cost();
        let s = self.solver.as_mut().expect("set up above");
        let t0 = self.p.log_solve_time.then(std::time::Instant::now);
        s.solve();
        if let Some(t0) = t0 {
            self.solve_time = t0.elapsed().as_secs_f64();
        }
        let sol = &s.solution;
        self.iterations = sol.iterations;
        self.status = status_code(sol.status);
        self.fault = fault_of(sol.status);
        if self.fault.is_some() {
            // Never a made-up command: the run loop stops on the fault before using it.
            self.v_c = Vector2::new(f64::NAN, f64::NAN);
            self.u0 = self.v_c;
            self.cost = f64::NAN;
            return Command::Velocity(self.v_c);
        }
        self.u0 = Vector2::new(sol.x[0], sol.x[1]);
        self.cost = sol.obj_val + free_cost;
        self.v_c = Vector2::new(r.v * libm::cos(e0.theta) - self.u0[0], r.omega - self.u0[1]);
        self.prev = Some(self.v_c);
        Command::Velocity(self.v_c)
    }

    fn reset(&mut self) {
        // The solver goes too: it keeps the equilibration (scaling) of the data of its first
        // tick, so a reused one would not give a fresh controller's bits. The next tick sets up
        // a new one.
        self.solver = None;
        self.prev = None;
        self.v_c = Vector2::zeros();
        self.u0 = Vector2::zeros();
        self.iterations = 0;
        self.status = 0;
        self.cost = 0.0;
        self.solve_time = 0.0;
        self.fault = None;
        self.tick = 0;
    }

    fn velocity_command(&self) -> Option<Vector2<f64>> {
        Some(self.v_c)
    }

    fn signals(&self) -> &[Signal] {
        if self.p.log_solve_time {
            &SIGNALS
        } else {
            &SIGNALS[..5]
        }
    }

    fn read_signals(&self, out: &mut [f64]) {
        let values = [self.iterations as f64, self.status as f64, self.u0[0], self.u0[1], self.cost, self.solve_time];
        out.copy_from_slice(&values[..out.len()]);
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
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
        "linear time-varying MPC on the tracking-error model (Klančar & Škrjanc 2007), a QP per tick (clarabel), with the PD wheel loops"
    }

    fn build(&self, params: &MpcParams, ctx: &BuildContext<'_>) -> Result<Mpc, String> {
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

    fn input(e: [f64; 3], r: RefPoint) -> (TrackingError, ControlInput) {
        // A pose whose body-frame error to r.pose is e.
        let th = r.pose.theta - e[2];
        let (s, c) = th.sin_cos();
        let pose = Pose::new(r.pose.x - (c * e[0] - s * e[1]), r.pose.y - (s * e[0] + c * e[1]), th);
        let ci = ControlInput { t: 0.0, dt: 1e-3, pose, nu: Vector2::zeros(), reference: r };
        (TrackingError::between(&pose, &r.pose), ci)
    }

    fn reference() -> RefPoint {
        RefPoint { pose: Pose::new(1.0, 2.0, 0.4), v: 0.5, omega: 0.3, v_dot: 0.2, omega_dot: -0.1, v_ddot: 0.0 }
    }

    /// The condensed QP is the horizon's cost: for arbitrary inputs U, simulating the
    /// discretised error model step by step and summing the weighted errors and inputs gives
    /// `½ Uᵀ P U + qᵀ U + e₀ᵀ Φᵀ Q̄ Φ e₀`.
    #[test]
    fn condensed_qp_equals_the_simulated_horizon_cost() {
        let p = MpcParams {
            horizon: 7,
            prediction_step: 0.07,
            q: [3.0, 5.0, 0.7],
            r: [0.3, 1.7],
            terminal: [11.0, 13.0, 2.0],
            ..MpcParams::default()
        };
        let mut mpc = Mpc::new(&p, 1e-3);
        let r = reference();
        let (e0, ci) = input([0.2, -0.3, 0.5], r);
        mpc.build_qp(&e0, &ci);
        let n = p.horizon;
        let nu = 2 * n;
        // Full symmetric P from the upper triangle.
        let mut pf = vec![0.0; nu * nu];
        let mut idx = 0;
        for b in 0..nu {
            for a in 0..=b {
                pf[a * nu + b] = mpc.p_val[idx];
                pf[b * nu + a] = mpc.p_val[idx];
                idx += 1;
            }
        }
        for trial in 0..5 {
            let u: Vec<f64> = (0..nu).map(|i| ((i * 7 + trial * 3) % 11) as f64 / 5.0 - 1.0).collect();
            let mut e = [e0.x, e0.y, e0.theta];
            let mut cost = 0.0;
            for j in 0..n {
                let (v, w) = (r.v + j as f64 * p.prediction_step * r.v_dot, r.omega + j as f64 * p.prediction_step * r.omega_dot);
                let ts = p.prediction_step;
                let (u1, u2) = (u[2 * j], u[2 * j + 1]);
                e = [e[0] + ts * (w * e[1] + u1), e[1] + ts * (-w * e[0] + v * e[2]), e[2] + ts * u2];
                let qw = if j + 1 == n { p.terminal } else { p.q };
                cost += qw[0] * e[0] * e[0] + qw[1] * e[1] * e[1] + qw[2] * e[2] * e[2];
                cost += p.r[0] * u1 * u1 + p.r[1] * u2 * u2;
            }
            let mut quad = 0.0;
            for a in 0..nu {
                for b in 0..nu {
                    quad += 0.5 * u[a] * pf[a * nu + b] * u[b];
                }
                quad += mpc.q_vec[a] * u[a];
            }
            let qp = quad + mpc.free_cost();
            assert!((qp - cost).abs() < 1e-12 * (1.0 + cost), "trial {trial}: QP {qp} vs simulated {cost}");
        }
    }

    /// The bounds' right-hand sides are those of `|v_j| ≤ v_max`, `|ω_j| ≤ ω_max` with
    /// `v_j = v_{r,j} cos e_θ − u₁,j`: at the boundary inputs each row is tight.
    #[test]
    fn bound_rows_are_tight_exactly_at_the_velocity_limits() {
        let p = MpcParams { horizon: 3, a_max: Some(0.7), alpha_max: Some(1.1), ..MpcParams::default() };
        let mut mpc = Mpc::new(&p, 1e-3);
        let r = reference();
        let (e0, ci) = input([0.1, 0.2, -0.6], r);
        mpc.build_qp(&e0, &ci);
        // Row 0 of step 0: u₁ ≤ v_max + v_r cos e_θ ⇔ v₀ ≥ −v_max.
        assert!((mpc.b_vec[0] - (p.v_max + r.v * e0.theta.cos())).abs() < 1e-15);
        assert!((mpc.b_vec[1] - (p.v_max - r.v * e0.theta.cos())).abs() < 1e-15);
        assert!((mpc.b_vec[2] - (p.omega_max + r.omega)).abs() < 1e-15);
        assert!((mpc.b_vec[3] - (p.omega_max - r.omega)).abs() < 1e-15);
        // Rate rows at step 0 against the (clamped) measured ν = 0, over one control period.
        let rate0 = 4 * p.horizon;
        assert!((mpc.b_vec[rate0] - (0.7e-3 + r.v * e0.theta.cos())).abs() < 1e-15);
        assert!((mpc.b_vec[rate0 + 1] - (0.7e-3 - r.v * e0.theta.cos())).abs() < 1e-15);
        // A has one row per bound, 4N box rows + 2N rows per rate bound.
        assert_eq!(mpc.a_mat.m, 4 * p.horizon + 4 * p.horizon);
    }

    /// On the reference (e = 0) the optimal feedback is zero and v_c is the reference's
    /// velocity, to the solver's tolerance.
    #[test]
    fn zero_error_gives_the_feed_forward() {
        let mut mpc = Mpc::new(&MpcParams::default(), 1e-3);
        let r = reference();
        let (_, ci) = input([0.0, 0.0, 0.0], r);
        let ci = ControlInput { pose: r.pose, ..ci };
        let cmd = mpc.step(&ci);
        assert_eq!(mpc.fault(), None);
        assert!((cmd.value() - Vector2::new(r.v, r.omega)).norm() < 1e-7, "{cmd:?}");
        // Again (the solver now updated in place, not set up): the same.
        let cmd2 = mpc.step(&ci);
        assert!((cmd2.value() - cmd.value()).norm() < 1e-9);
    }

    /// Inactive bounds: the solution is the unconstrained minimiser, so the cost's gradient
    /// `P U* + q` vanishes there (to the solver's tolerance), and the applied input is its first
    /// pair.
    #[test]
    fn unconstrained_solution_satisfies_the_optimality_condition() {
        let mut mpc = Mpc::new(&MpcParams { v_max: 100.0, omega_max: 100.0, ..MpcParams::default() }, 1e-3);
        let (_, ci) = input([0.05, -0.04, 0.1], reference());
        mpc.step(&ci);
        assert_eq!(mpc.fault(), None);
        let x = mpc.solver.as_ref().unwrap().solution.x.clone();
        let nu = x.len();
        let mut idx = 0;
        let mut grad = mpc.q_vec.clone();
        for b in 0..nu {
            for a in 0..=b {
                grad[a] += mpc.p_val[idx] * x[b];
                if a != b {
                    grad[b] += mpc.p_val[idx] * x[a];
                }
                idx += 1;
            }
        }
        let scale = mpc.q_vec.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(grad.iter().all(|g| g.abs() < 1e-6 * scale), "{grad:?}");
        assert_eq!(mpc.u0, Vector2::new(x[0], x[1]));
    }
}
