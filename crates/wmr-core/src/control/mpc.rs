//! Linear time-varying model predictive control on the tracking-error dynamics: the condensed
//! QP of each tick, solved by the dense dual active-set solver of [`crate::qp`] — no_std,
//! allocation-free (the caller's buffers), generic over the scalar.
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
//! `q = 2 Γᵀ Q̄ Φ e₀`, subject to bounds on the resulting velocities
//! `v_j = v_{r,j} cos e_θ(0) − u₁,j` and `ω_j = ω_{r,j} − u₂,j` (cos of the *current* heading error
//! over the whole horizon, exact at `j = 0`): `|v_j| ≤ v_max`, `|ω_j| ≤ ω_max` — simple bounds
//! `c_j − lim ≤ u_j ≤ c_j + lim` on the variables — and optionally the rows
//! `|v_j − v_{j−1}| ≤ a_max Δ_j`, `|ω_j − ω_{j−1}| ≤ α_max Δ_j` with `Δ₀ = T_c` (the control period
//! times `solve_every`: `v_{−1}` is the command applied at the previous solve; on the first tick
//! the measured ν, clamped into the bounds) and `Δ_j = T_s` after. The rows' matrix is
//! therefore constant; only the bounds change. Applied: `v_c = (v_r cos e_θ − u₁,₀, ω_r − u₂,₀)`,
//! as a [`Command::Velocity`] — the error model is kinematic (its inputs are body velocities),
//! so wheel-speed loops track `v_c` (the simulator's `simulation.velocity_loop`; on a robot,
//! [`super::pd::WithWheelPd`]), as the robots of both sources track the MPC's velocities with
//! their drives' speed loops.
//!
//! **Solver.** [`crate::qp::DenseQp`] (Goldfarb–Idnani), warm-started from the previous
//! tick's active set. A solve that does not end [`QpStatus::Solved`] is a controller fault
//! ([`Controller::fault`]); the command is then NaN, never a made-up one. [`Mpc::prepare`] and
//! [`Mpc::conclude`] let another solver (the simulator's clarabel reference) solve the same
//! QP in between.
//!
//! ```
//! use wmr_core::control::mpc::{Mpc, MpcConfig};
//! let cfg = MpcConfig::<f64>::default(); // N = 10
//! let (reals, indices) = (vec![0.0; Mpc::<f64, Vec<f64>, Vec<u16>>::real_len(&cfg)], vec![0; Mpc::<f64, Vec<f64>, Vec<u16>>::index_len(&cfg)]);
//! let mpc = Mpc::new(cfg, 1e-3, reals, indices).unwrap();
//! assert_eq!(mpc.qp().variables(), 20);
//! ```

use super::{Command, ControlInput, Controller, Signal, TrackingError};
use crate::qp::{self, DenseQp, QpSizeError, QpStatus};
use crate::real::{self, Real};
use nalgebra::Vector2;

/// The MPC's configuration (the simulator's `[controller.params]` of `kind = "mpc"`, in `T`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcConfig<T: Real = f64> {
    /// Horizon `N`, prediction steps (≥ 1). Default 10.
    pub horizon: usize,
    /// Prediction step `T_s`, s (> 0): the horizon spans `N T_s`. Default 0.1.
    pub prediction_step: T,
    /// State weights `Q = diag(q_x 1/m², q_y 1/m², q_θ 1/rad²)` (≥ 0), per step. Default `[4, 64, 1]`.
    pub q: [T; 3],
    /// Input weights `R = diag(r_v s²/m², r_ω s²/rad²)` (> 0), per step. Default `[1, 1]`.
    pub r: [T; 2],
    /// Terminal weights `Q_N` (units of `q`, ≥ 0). Default `[40, 640, 10]`.
    pub terminal: [T; 3],
    /// `|v_c| ≤ v_max`, m/s (> 0). Default 1.5.
    pub v_max: T,
    /// `|ω_c| ≤ ω_max`, rad/s (> 0). Default 4.
    pub omega_max: T,
    /// Optional `|Δv_c| ≤ a_max Δt`, m/s² (> 0). Default none.
    pub a_max: Option<T>,
    /// Optional `|Δω_c| ≤ α_max Δt`, rad/s² (> 0). Default none.
    pub alpha_max: Option<T>,
    /// Solver steps per solve (≥ 1); reaching it is a controller fault. Default 200.
    pub max_iter: u32,
    /// Solve on every `solve_every`-th tick (≥ 1), holding `u₀` in between. Default 1.
    pub solve_every: u32,
}

impl<T: Real> Default for MpcConfig<T> {
    fn default() -> Self {
        Self {
            horizon: 10,
            prediction_step: T::of(0.1),
            q: [T::of(4.0), T::of(64.0), T::of(1.0)],
            r: [T::of(1.0), T::of(1.0)],
            terminal: [T::of(40.0), T::of(640.0), T::of(10.0)],
            v_max: T::of(1.5),
            omega_max: T::of(4.0),
            a_max: None,
            alpha_max: None,
            max_iter: 200,
            solve_every: 1,
        }
    }
}

impl<T: Real> MpcConfig<T> {
    /// Rate bounds configured: 0, 1 or 2 (`a_max`, `alpha_max`).
    pub const fn rate_bounds(&self) -> usize {
        self.a_max.is_some() as usize + self.alpha_max.is_some() as usize
    }

    /// Rows of the QP: `N` (two-sided) per rate bound.
    pub const fn qp_rows(&self) -> usize {
        self.horizon * self.rate_bounds()
    }
}

/// Length of the real buffer of an MPC of horizon `n` with `rate_bounds` (0, 1 or 2) rate
/// bounds: the QP's ([`qp::real_len`]) and `Γ`, `Φ e₀`, `Q̄` (`3N·2N + 6N`).
pub const fn real_len(horizon: usize, rate_bounds: usize) -> usize {
    qp::real_len(2 * horizon, rate_bounds * horizon) + 6 * horizon * horizon + 6 * horizon
}

/// Length of the index buffer of an MPC of horizon `n`.
pub const fn index_len(horizon: usize) -> usize {
    qp::index_len(2 * horizon)
}

/// Codes of the status published as `mpc_status` (docs/model.md §7 lists the simulator's
/// reference solver's codes beside these): 0 unsolved, 1 solved, 2 infeasible, 7 max
/// iterations, 13 Hessian not positive definite, 14 invalid (non-finite) data.
pub fn status_code(s: QpStatus) -> u8 {
    match s {
        QpStatus::Unsolved => 0,
        QpStatus::Solved => 1,
        QpStatus::Infeasible => 2,
        QpStatus::MaxIterations => 7,
        QpStatus::NotConvex => 13,
        QpStatus::InvalidData => 14,
    }
}

/// The fault of a status that is not a solution.
pub fn fault_of(s: QpStatus) -> Option<&'static str> {
    Some(match s {
        QpStatus::Solved => return None,
        QpStatus::Unsolved => "MPC: QP not solved (unsolved)",
        QpStatus::Infeasible => "MPC: QP not solved (primal infeasible)",
        QpStatus::MaxIterations => "MPC: QP not solved (max iterations)",
        QpStatus::NotConvex => "MPC: QP not solved (Hessian not positive definite)",
        QpStatus::InvalidData => "MPC: QP not solved (non-finite data)",
    })
}

/// What a solver made of a tick's QP, for [`Mpc::conclude`]: `Ok((u₀, ½UᵀPU + qᵀU))`, or the
/// fault in words.
pub type Solution<T> = Result<(Vector2<T>, T), &'static str>;

/// The signals, in order.
pub const SIGNALS: [Signal; 5] = [
    Signal { name: "mpc_iterations", unit: "1", description: "solver iterations of this tick's solve" },
    Signal { name: "mpc_status", unit: "1", description: "solver status code (1 solved; table in the docs)" },
    Signal { name: "mpc_u_v_mps", unit: "m/s", description: "first predicted input u₁ = v_r cos e_θ − v_c" },
    Signal { name: "mpc_u_omega_radps", unit: "rad/s", description: "first predicted input u₂ = ω_r − ω_c" },
    Signal { name: "mpc_cost", unit: "1", description: "optimal cost J of the horizon" },
];

/// The MPC controller in the buffers `B` (reals, [`real_len`]) and `I` (indices,
/// [`index_len`]): a `Vec` on the host, arrays on a micro-controller.
#[derive(Clone, Debug)]
pub struct Mpc<T: Real, B, I> {
    cfg: MpcConfig<T>,
    /// First step of the rate bounds, `solve_every · T_c`, s.
    dt: T,
    qp: DenseQp<T, B, I>,
    /// The command of the last solve (`v_{−1}` of the rate bounds); `None` before the first.
    prev: Option<Vector2<T>>,
    /// Feed-forward `(v_r cos e_θ, ω_r)` of this tick.
    ff: Vector2<T>,
    v_c: Vector2<T>,
    u0: Vector2<T>,
    iterations: u32,
    status: u8,
    cost: T,
    fault: Option<&'static str>,
    /// Ticks since the last reset.
    tick: u64,
    /// The reference's `(v_r, ω_r, v̇_r, ω̇_r)` that `Γ` and `P` in the buffers were built for.
    built: Option<[T; 4]>,
}

impl<T: Real, B: AsRef<[T]> + AsMut<[T]>, I: AsRef<[u16]> + AsMut<[u16]>> Mpc<T, B, I> {
    /// Length of the real buffer for `cfg`.
    pub const fn real_len(cfg: &MpcConfig<T>) -> usize {
        real_len(cfg.horizon, cfg.rate_bounds())
    }

    /// Length of the index buffer for `cfg`.
    pub const fn index_len(cfg: &MpcConfig<T>) -> usize {
        index_len(cfg.horizon)
    }

    /// An MPC with a valid configuration (the simulator validates it), control period `dt` (s)
    /// and its buffers, which must have the lengths [`Self::real_len`] and [`Self::index_len`].
    pub fn new(cfg: MpcConfig<T>, dt: T, reals: B, indices: I) -> Result<Self, QpSizeError> {
        let n = cfg.horizon;
        let nu = 2 * n;
        let need = Self::real_len(&cfg);
        if reals.as_ref().len() != need {
            return Err(QpSizeError { buffer: "reals", len: reals.as_ref().len(), expected: need });
        }
        let mut qp = DenseQp::new(nu, cfg.qp_rows(), reals, indices)?;
        qp.settings.max_iter = cfg.max_iter;
        let (d, spare) = qp.parts_mut();
        // Rows, per rate bound (v, then ω) and step j: u_j,k − u_{j−1},k (the second term
        // absent at j = 0).
        d.a.fill(T::zero());
        let mut row = 0;
        for (k, on) in [cfg.a_max.is_some(), cfg.alpha_max.is_some()].into_iter().enumerate() {
            if !on {
                continue;
            }
            for j in 0..n {
                d.a[row * nu + 2 * j + k] = T::one();
                if j > 0 {
                    d.a[row * nu + 2 * (j - 1) + k] = -T::one();
                }
                row += 1;
            }
        }
        let weights = &mut spare[3 * n * nu + 3 * n..];
        for j in 0..n {
            weights[3 * j..3 * j + 3].copy_from_slice(if j + 1 == n { &cfg.terminal } else { &cfg.q });
        }
        let zero = Vector2::zeros();
        Ok(Self {
            cfg,
            dt: dt * T::of(f64::from(cfg.solve_every.max(1))),
            qp,
            prev: None,
            ff: zero,
            v_c: zero,
            u0: zero,
            iterations: 0,
            status: 0,
            cost: T::zero(),
            fault: None,
            tick: 0,
            built: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MpcConfig<T> {
        &self.cfg
    }

    /// The QP of the last tick that solved one (its data and, after [`Controller::step`], its
    /// solution).
    pub fn qp(&self) -> &DenseQp<T, B, I> {
        &self.qp
    }

    /// The QP, mutably (its settings).
    pub fn qp_mut(&mut self) -> &mut DenseQp<T, B, I> {
        &mut self.qp
    }

    /// The first half of a tick: on a tick between solves the held command (`Some`); else
    /// `None`, with this tick's QP in [`qp`](Self::qp), to be solved and passed to
    /// [`conclude`](Self::conclude).
    pub fn prepare(&mut self, input: &ControlInput<T>) -> Option<Command<T>> {
        let r = &input.reference;
        let e0 = TrackingError::between(&input.pose, &r.pose);
        let solve = self.tick.is_multiple_of(u64::from(self.cfg.solve_every.max(1)));
        self.tick += 1;
        let cos0 = real::cos(e0.theta);
        self.ff = Vector2::new(r.v * cos0, r.omega);
        if !solve {
            // Between solves: the held feedback u₀ on this tick's feed-forward.
            self.v_c = self.ff - self.u0;
            return Some(Command::Velocity(self.v_c));
        }
        self.build_qp(&e0, cos0, input);
        None
    }

    /// The second half of a solving tick: `solution` is `Ok((u₀, ½UᵀPU + qᵀU))` of the QP of
    /// [`prepare`](Self::prepare), or `Err(fault)`; `iterations` and `status` are published.
    pub fn conclude(&mut self, solution: Solution<T>, iterations: u32, status: u8) -> Command<T> {
        self.iterations = iterations;
        self.status = status;
        match solution {
            Ok((u0, objective)) => {
                self.fault = None;
                self.u0 = u0;
                self.cost = objective + self.free_cost();
                self.v_c = self.ff - u0;
                self.prev = Some(self.v_c);
            }
            Err(fault) => {
                self.fault = Some(fault);
                let nan = T::zero() / T::zero();
                self.v_c = Vector2::new(nan, nan);
                self.u0 = self.v_c;
                self.cost = nan;
            }
        }
        Command::Velocity(self.v_c)
    }

    /// Solves the QP of [`prepare`](Self::prepare) with the active set: the solution for
    /// [`conclude`](Self::conclude), the solver's steps and the status code
    /// ([`status_code`]).
    pub fn solve_active_set(&mut self) -> (Solution<T>, u32, u8) {
        self.qp.solve();
        self.active_set_solution()
    }

    /// What the last [`DenseQp::solve`] of [`qp`](Self::qp) gave, as
    /// [`solve_active_set`](Self::solve_active_set) returns it (for a caller that times the
    /// solve alone).
    pub fn active_set_solution(&self) -> (Solution<T>, u32, u8) {
        let status = self.qp.status();
        let solution = match fault_of(status) {
            None => {
                let x = self.qp.solution();
                Ok((Vector2::new(x[0], x[1]), self.qp.objective()))
            }
            Some(f) => Err(f),
        };
        (solution, self.qp.iterations(), status_code(status))
    }

    /// Fills `Γ`, `Φ e₀`, `P`, `q`, the bounds and the rows' bounds for this tick.
    // Out of line: keeps the f64 firmware's functions within Thumb-2's pc-relative reach.
    #[inline(never)]
    /// `cos0` is `cos e_θ(0)`, computed once by [`prepare`](Self::prepare).
    fn build_qp(&mut self, e0: &TrackingError<T>, cos0: T, input: &ControlInput<T>) {
        let p = &self.cfg;
        let n = p.horizon;
        let nu = 2 * n;
        let rows = 3 * n;
        let ts = p.prediction_step;
        let r = &input.reference;
        let vr = |j: usize| r.v + T::of(j as f64) * ts * r.v_dot;
        let wr = |j: usize| r.omega + T::of(j as f64) * ts * r.omega_dot;
        // A_j x = x + T_s (ω_j x₁, −ω_j x₀ + v_j x₂, 0).
        let step = |j: usize, x: [T; 3]| {
            let (v, w) = (vr(j), wr(j));
            [x[0] + ts * w * x[1], x[1] + ts * (-w * x[0] + v * x[2]), x[2]]
        };
        let (d, spare) = self.qp.parts_mut();
        let (gamma, rest) = spare.split_at_mut(rows * nu);
        let (free, weights) = rest.split_at_mut(rows);
        // Free response: e_{j+1} = A_j e_j.
        let mut x = [e0.x, e0.y, e0.theta];
        for j in 0..n {
            x = step(j, x);
            free[3 * j..3 * j + 3].copy_from_slice(&x);
        }
        // P = 2(Γᵀ Q̄ Γ + R̄) (lower triangle by rows = upper by columns), q = 2 Γᵀ Q̄ Φ e₀, by
        // backward recursions over the blocks (block l is e_{l+1}; block l+1 = A_{l+1} block l):
        // with W_{N−1} = Q_N, W_l = Q_l + A_{l+1}ᵀ W_{l+1} A_{l+1}, every column a ≤ b of an input
        // b = (l, m) that enters at block l as T_s B_m gives P_ab = 2 (Γ_{l,a}ᵀ W_l T_s B_m + R_m δ_ab),
        // and with λ_{N−1} = Q_N Φe₀_{N−1}, λ_l = Q_l Φe₀_l + A_{l+1}ᵀ λ_{l+1}, q_b = 2 T_s B_mᵀ λ_l.
        // 3 products per entry of P instead of a dot over the horizon. Γ and P depend on the
        // reference's (v_r, ω_r, v̇_r, ω̇_r) only: on a tick where those equal the last built
        // tick's (a line, a circle), they are kept.
        let two = T::of(2.0);
        let cols = [0usize, 2]; // B_m = e_{cols[m]}
                                // A_{j} = I + T_s [[0, ω_j, 0], [−ω_j, 0, v_j], [0, 0, 0]].
        let a_of = |j: usize| {
            let (v, om) = (vr(j), wr(j));
            [[T::one(), ts * om, T::zero()], [-(ts * om), T::one(), ts * v], [T::zero(), T::zero(), T::one()]]
        };
        let key = [r.v, r.omega, r.v_dot, r.omega_dot];
        if self.built != Some(key) {
            // Γ column by column: u_{j,k} enters at e_{j+1} as T_s B_k, then propagates by A_i.
            for c in 0..nu {
                let (j, k) = (c / 2, c % 2);
                let col = &mut gamma[c * rows..(c + 1) * rows];
                col[..3 * j].fill(T::zero());
                let mut g = if k == 0 { [ts, T::zero(), T::zero()] } else { [T::zero(), T::zero(), ts] };
                col[3 * j..3 * j + 3].copy_from_slice(&g);
                for i in j + 1..n {
                    g = step(i, g);
                    col[3 * i..3 * i + 3].copy_from_slice(&g);
                }
            }
            let mut w = [[T::zero(); 3]; 3];
            for l in (0..n).rev() {
                let qw = &weights[3 * l..3 * l + 3];
                if l + 1 < n {
                    let a = a_of(l + 1);
                    let mut wa = [[T::zero(); 3]; 3]; // W A
                    for i in 0..3 {
                        for j in 0..3 {
                            wa[i][j] = w[i][0] * a[0][j] + w[i][1] * a[1][j] + w[i][2] * a[2][j];
                        }
                    }
                    for i in 0..3 {
                        for j in 0..3 {
                            w[i][j] = a[0][i] * wa[0][j] + a[1][i] * wa[1][j] + a[2][i] * wa[2][j];
                        }
                        w[i][i] += qw[i];
                    }
                } else {
                    w = [[qw[0], T::zero(), T::zero()], [T::zero(), qw[1], T::zero()], [T::zero(), T::zero(), qw[2]]];
                }
                for (m, &cm) in cols.iter().enumerate() {
                    let b = 2 * l + m;
                    let wc = [ts * w[0][cm], ts * w[1][cm], ts * w[2][cm]];
                    let row = b * (b + 1) / 2;
                    for a in 0..=b {
                        let g = &gamma[a * rows + 3 * l..a * rows + 3 * l + 3];
                        let mut s = g[0] * wc[0] + g[1] * wc[1] + g[2] * wc[2];
                        if a == b {
                            s += p.r[m];
                        }
                        d.h[row + a] = two * s;
                    }
                }
            }
            self.built = Some(key);
        }
        let mut lam = [T::zero(); 3];
        for l in (0..n).rev() {
            let qw = &weights[3 * l..3 * l + 3];
            let fr = &free[3 * l..3 * l + 3];
            lam = if l + 1 < n {
                let a = a_of(l + 1);
                // Aᵀ λ with A's zeros left out.
                let at = [lam[0] + a[1][0] * lam[1], a[0][1] * lam[0] + lam[1], a[1][2] * lam[1] + lam[2]];
                [qw[0] * fr[0] + at[0], qw[1] * fr[1] + at[1], qw[2] * fr[2] + at[2]]
            } else {
                [qw[0] * fr[0], qw[1] * fr[1], qw[2] * fr[2]]
            };
            d.f[2 * l] = two * ts * lam[cols[0]];
            d.f[2 * l + 1] = two * ts * lam[cols[1]];
        }
        // Bounds on v_j = c_j − u₁,j, ω_j = ω_{r,j} − u₂,j (c_j = v_{r,j} cos e_θ(0)).
        let c = |j: usize| [vr(j) * cos0, wr(j)];
        let lim = [p.v_max, p.omega_max];
        for j in 0..n {
            let cj = c(j);
            for k in 0..2 {
                d.ub[2 * j + k] = lim[k] + cj[k]; // u ≤ lim + c ⇔ v ≥ −lim
                d.lb[2 * j + k] = cj[k] - lim[k]; // u ≥ c − lim ⇔ v ≤ lim
            }
        }
        // Rates: v_j − v_{j−1} = (c_j − c_{j−1}) − (u_j − u_{j−1}); at j = 0, c₀ − u₀ − v_prev.
        let prev = self.prev.unwrap_or_else(|| {
            Vector2::new(real::clamp(input.nu[0], -p.v_max, p.v_max), real::clamp(input.nu[1], -p.omega_max, p.omega_max))
        });
        let mut row = 0;
        for (k, rate) in [p.a_max, p.alpha_max].into_iter().enumerate() {
            let Some(rate) = rate else { continue };
            for j in 0..n {
                let before = if j == 0 { prev[k] } else { c(j - 1)[k] };
                let dj = c(j)[k] - before;
                let slack = rate * if j == 0 { self.dt } else { ts };
                d.hi[row] = slack + dj; // (u_j − u_{j−1}) ≤ slack + d ⇔ Δv ≥ −slack
                d.lo[row] = dj - slack; // (u_j − u_{j−1}) ≥ d − slack ⇔ Δv ≤ slack
                row += 1;
            }
        }
    }

    /// `e₀ᵀ Φᵀ Q̄ Φ e₀`: the cost's part that does not depend on U.
    fn free_cost(&self) -> T {
        let spare = self.qp.spare();
        let rows = 3 * self.cfg.horizon;
        let (free, weights) = spare[rows * 2 * self.cfg.horizon..].split_at(rows);
        let mut s = T::zero();
        for (x, w) in free.iter().zip(&weights[..rows]) {
            s += *w * *x * *x;
        }
        s
    }
}

impl<T: Real, B: AsRef<[T]> + AsMut<[T]>, I: AsRef<[u16]> + AsMut<[u16]>> Controller<T> for Mpc<T, B, I> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        if let Some(held) = self.prepare(input) {
            return held;
        }
        let (solution, iterations, status) = self.solve_active_set();
        self.conclude(solution, iterations, status)
    }

    fn reset(&mut self) {
        self.qp.forget_warm_start();
        self.prev = None;
        let zero = Vector2::zeros();
        self.ff = zero;
        self.v_c = zero;
        self.u0 = zero;
        self.iterations = 0;
        self.status = 0;
        self.cost = T::zero();
        self.fault = None;
        self.tick = 0;
        self.built = None;
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        let values = [T::of(f64::from(self.iterations)), T::of(f64::from(self.status)), self.u0[0], self.u0[1], self.cost];
        out.copy_from_slice(&values[..out.len()]);
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::RefPoint;
    use crate::Pose;
    use std::vec;
    use std::vec::Vec;

    type HostMpc = Mpc<f64, Vec<f64>, Vec<u16>>;

    fn mpc(cfg: MpcConfig<f64>) -> HostMpc {
        Mpc::new(cfg, 1e-3, vec![0.0; HostMpc::real_len(&cfg)], vec![0; HostMpc::index_len(&cfg)]).unwrap()
    }

    fn input(e: [f64; 3], r: RefPoint) -> (TrackingError, ControlInput) {
        // A pose whose body-frame error to r.pose is e.
        let th = r.pose.theta - e[2];
        let (s, c) = (libm::sin(th), libm::cos(th));
        let pose = Pose::new(r.pose.x - (c * e[0] - s * e[1]), r.pose.y - (s * e[0] + c * e[1]), th);
        let ci = ControlInput { t: 0.0, dt: 1e-3, pose, nu: Vector2::zeros(), reference: r };
        (TrackingError::between(&pose, &r.pose), ci)
    }

    fn reference() -> RefPoint {
        RefPoint { pose: Pose::new(1.0, 2.0, 0.4), v: 0.5, omega: 0.3, v_dot: 0.2, omega_dot: -0.1, v_ddot: 0.0 }
    }

    /// The condensed QP is the horizon's cost: for arbitrary inputs U, simulating the
    /// discretised error model step by step and summing the weighted errors and inputs gives
    /// `½ Uᵀ P U + qᵀ U + e₀ᵀ Φᵀ Q̄ Φ e₀` (so the backward recursion that builds P and q is the
    /// sum over the horizon).
    #[test]
    fn condensed_qp_equals_the_simulated_horizon_cost() {
        let cfg = MpcConfig {
            horizon: 7,
            prediction_step: 0.07,
            q: [3.0, 5.0, 0.7],
            r: [0.3, 1.7],
            terminal: [11.0, 13.0, 2.0],
            ..MpcConfig::default()
        };
        let mut m = mpc(cfg);
        let r = reference();
        let (e0, ci) = input([0.2, -0.3, 0.5], r);
        m.build_qp(&e0, libm::cos(e0.theta), &ci);
        let n = cfg.horizon;
        let nu = 2 * n;
        let (h, f, ..) = m.qp().data();
        let pf = |a: usize, b: usize| if a <= b { h[b * (b + 1) / 2 + a] } else { h[a * (a + 1) / 2 + b] };
        for trial in 0..5 {
            let u: Vec<f64> = (0..nu).map(|i| ((i * 7 + trial * 3) % 11) as f64 / 5.0 - 1.0).collect();
            let mut e = [e0.x, e0.y, e0.theta];
            let mut cost = 0.0;
            for j in 0..n {
                let ts = cfg.prediction_step;
                let (v, w) = (r.v + j as f64 * ts * r.v_dot, r.omega + j as f64 * ts * r.omega_dot);
                let (u1, u2) = (u[2 * j], u[2 * j + 1]);
                e = [e[0] + ts * (w * e[1] + u1), e[1] + ts * (-w * e[0] + v * e[2]), e[2] + ts * u2];
                let qw = if j + 1 == n { cfg.terminal } else { cfg.q };
                cost += qw[0] * e[0] * e[0] + qw[1] * e[1] * e[1] + qw[2] * e[2] * e[2];
                cost += cfg.r[0] * u1 * u1 + cfg.r[1] * u2 * u2;
            }
            let mut quad = 0.0;
            for a in 0..nu {
                for b in 0..nu {
                    quad += 0.5 * u[a] * pf(a, b) * u[b];
                }
                quad += f[a] * u[a];
            }
            let qp = quad + m.free_cost();
            assert!((qp - cost).abs() < 1e-12 * (1.0 + cost), "trial {trial}: QP {qp} vs simulated {cost}");
        }
    }

    /// A tick whose reference has the same (v_r, ω_r, v̇_r, ω̇_r) keeps Γ and P: its QP is
    /// the one a fresh controller builds, bit for bit; a changed reference rebuilds them.
    #[test]
    fn kept_hessian_equals_a_fresh_build() {
        let cfg = MpcConfig { a_max: Some(1.0), ..MpcConfig::default() };
        let mut kept = mpc(cfg);
        let r = reference();
        let (e0, ci) = input([0.2, -0.1, 0.3], r);
        kept.build_qp(&e0, libm::cos(e0.theta), &ci);
        let other = RefPoint { omega: 0.31, ..r };
        for (rr, e) in [(r, [0.05, 0.02, -0.1]), (other, [0.05, 0.02, -0.1]), (r, [0.0, 0.1, 0.0])] {
            let (e0, ci) = input(e, rr);
            kept.build_qp(&e0, libm::cos(e0.theta), &ci);
            let mut fresh = mpc(cfg);
            fresh.build_qp(&e0, libm::cos(e0.theta), &ci);
            let bits = |m: &HostMpc| {
                let (h, f, lb, ub, _, lo, hi) = m.qp().data();
                [h, f, lb, ub, lo, hi].iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect::<Vec<u64>>()
            };
            assert_eq!(bits(&kept), bits(&fresh));
        }
    }

    /// The bounds are those of `|v_j| ≤ v_max`, `|ω_j| ≤ ω_max` with `v_j = v_{r,j} cos e_θ − u₁,j`,
    /// and the rate rows those of `|Δv| ≤ a_max Δ`: each is tight exactly at its limit.
    #[test]
    fn bounds_are_tight_exactly_at_the_velocity_limits() {
        let cfg = MpcConfig { horizon: 3, a_max: Some(0.7), alpha_max: Some(1.1), ..MpcConfig::default() };
        let mut m = mpc(cfg);
        let r = reference();
        let (e0, ci) = input([0.1, 0.2, -0.6], r);
        m.build_qp(&e0, libm::cos(e0.theta), &ci);
        let (_, _, lb, ub, a, lo, hi) = m.qp().data();
        let c = r.v * libm::cos(e0.theta);
        assert!((ub[0] - (cfg.v_max + c)).abs() < 1e-15 && (lb[0] - (c - cfg.v_max)).abs() < 1e-15);
        assert!((ub[1] - (cfg.omega_max + r.omega)).abs() < 1e-15 && (lb[1] - (r.omega - cfg.omega_max)).abs() < 1e-15);
        // Rate rows at step 0 against the (clamped) measured ν = 0, over one control period.
        assert!((hi[0] - (0.7e-3 + c)).abs() < 1e-15 && (lo[0] - (c - 0.7e-3)).abs() < 1e-15);
        // 2N rows per rate bound; row 1 (step 1 of v) is u₁,₁ − u₁,₀.
        assert_eq!(m.qp().rows(), 2 * cfg.horizon);
        assert_eq!(&a[6..12], &[-1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    }

    /// On the reference (e = 0) the optimal feedback is zero and v_c is the reference's
    /// velocity.
    #[test]
    fn zero_error_gives_the_feed_forward() {
        let mut m = mpc(MpcConfig::default());
        let r = reference();
        let (_, ci) = input([0.0, 0.0, 0.0], r);
        let ci = ControlInput { pose: r.pose, ..ci };
        let cmd = m.step(&ci);
        assert_eq!(m.fault(), None);
        assert!((cmd.value() - Vector2::new(r.v, r.omega)).norm() < 1e-12, "{cmd:?}");
        let cmd2 = m.step(&ci);
        assert_eq!(cmd2.value(), cmd.value());
    }

    /// Inactive bounds: the solution is the unconstrained minimiser, where the cost's gradient
    /// `P U* + q` vanishes, and the applied input is its first pair.
    #[test]
    fn unconstrained_solution_satisfies_the_optimality_condition() {
        let mut m = mpc(MpcConfig { v_max: 100.0, omega_max: 100.0, ..MpcConfig::default() });
        let (_, ci) = input([0.05, -0.04, 0.1], reference());
        m.step(&ci);
        assert_eq!(m.fault(), None);
        assert_eq!(m.qp().active().count(), 0);
        let k = m.qp().kkt();
        let scale = m.qp().data().1.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(k.stationarity < 1e-12 * scale, "{k:?}");
        let x = m.qp().solution();
        assert_eq!(m.u0, Vector2::new(x[0], x[1]));
    }

    /// Tight bounds on a large error: the QP's solution meets the optimality conditions with
    /// bounds active, and the command respects the bounds.
    #[test]
    fn active_bounds_are_met_and_optimal() {
        let mut m = mpc(MpcConfig { v_max: 0.6, omega_max: 0.8, a_max: Some(2.0), ..MpcConfig::default() });
        let (_, ci) = input([0.4, -0.5, 0.6], reference());
        let cmd = m.step(&ci).value();
        assert_eq!(m.fault(), None);
        assert!(m.qp().active().count() >= 2);
        let k = m.qp().kkt();
        assert!(k.stationarity < 1e-9 && k.primal < 1e-12 && k.dual == 0.0 && k.complementarity < 1e-12, "{k:?}");
        assert!(cmd[0].abs() <= 0.6 + 1e-12 && cmd[1].abs() <= 0.8 + 1e-12 && cmd[0].abs() <= 2.0e-3 + 1e-12, "{cmd:?}");
    }
}
