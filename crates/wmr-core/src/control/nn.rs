//! (c) NN inverse-model controller (seed eqs. S-34 … S-41, Fig. 6; Fierro & Lewis 1998).
//!
//! The controller knows only the geometry (B̄); the inverse dynamics
//! `f = M̄ v̇_c + V̄(ω) v_c + F̄(ν)` (S-37) is learnt online by a two-layer network
//!
//! ```text
//! x  = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω) ∈ R⁷                  input, with a constant 1 (bias)
//! σ̂  = (1, σ(V̂ᵀx))  ∈ R^{N_h+1},   σ(z) = 1/(1 + e^{−z})      hidden layer plus a bias unit
//! f̂  = Ŵᵀ σ̂ ∈ R²                                             (N, N·m)
//! τ̄  = f̂ + K_v e_c + K_Z(‖Ẑ‖_F + Z_B) e_c,   τ = B̄⁻¹ τ̄,   e_c = v_c − ν      (S-38 + robust term)
//! ```
//!
//! with the tuning laws of Fierro & Lewis (1998, Thm. 1), `σ̂′ = diag(σ̂ ∘ (1 − σ̂))` (the bias
//! unit's derivative is 0) and `Ẑ = diag(Ŵ, V̂)`:
//!
//! ```text
//! Ŵ̇ = F σ̂ e_cᵀ − F σ̂′ V̂ᵀx e_cᵀ − κ F ‖e_c‖ Ŵ
//! V̂̇ = G x (σ̂′ᵀ Ŵ e_c)ᵀ − κ G ‖e_c‖ V̂
//! ```
//!
//! integrated by forward Euler over one control period with this tick's quantities (§8 step 4).
//!
//! **Deviation from the seed.** S-38 reuses the computed-torque gain K₄ (1/s) for the NN's
//! feedback, but there it multiplies `e_c` directly to give a force, so its unit must be N·s/m
//! (and N·m·s/rad for yaw). We keep a separate `K_v` with those units; a fair comparison sets
//! `K_v ≈ M̄ K₄` of the nominal robot (the defaults do).

use super::{Command, ControlInput, Controller, KinematicLaw, Signal};
use crate::params::{check_positive, RobotParams, Violation};
use crate::rng::SplitMix64;
use nalgebra::Vector2;

/// Number of network inputs (including the constant 1).
pub const NN_INPUTS: usize = 7;
/// Largest hidden-layer width the fixed-size storage holds.
pub const MAX_HIDDEN: usize = 64;

/// Network weights in fixed-size storage.
///
/// Layout (also that of the JSON weight files): `v[j][i]` is the weight from input `i` to hidden
/// unit `j` (`j < hidden`, `i < 7`, input order `(1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`), i.e. column `j`
/// of the seed's `V̂ ∈ R^{7×N_h}`. `w[k][o]` is the weight from hidden-layer output `k` to network
/// output `o` (`o = 0`: force, N; `o = 1`: yaw torque, N·m), where `k = 0` is the bias unit
/// (constant 1) and `k = j + 1` is hidden unit `j`, i.e. `Ŵ ∈ R^{(N_h+1)×2}`. Entries beyond
/// `hidden` are zero and unused.
#[derive(Clone, Debug, PartialEq)]
pub struct NnWeights {
    /// Hidden-layer width N_h (1 ..= MAX_HIDDEN).
    pub hidden: usize,
    /// Input weights V̂ (by hidden unit).
    pub v: [[f64; NN_INPUTS]; MAX_HIDDEN],
    /// Output weights Ŵ (row 0: bias unit).
    pub w: [[f64; 2]; MAX_HIDDEN + 1],
}

/// Logistic function `1/(1 + e^{−z})`.
#[inline]
pub fn logistic(z: f64) -> f64 {
    1.0 / (1.0 + libm::exp(-z))
}

impl NnWeights {
    /// All-zero weights of width `hidden` (clamped to 1 ..= MAX_HIDDEN).
    pub fn zeros(hidden: usize) -> Self {
        Self { hidden: hidden.clamp(1, MAX_HIDDEN), v: [[0.0; NN_INPUTS]; MAX_HIDDEN], w: [[0.0; 2]; MAX_HIDDEN + 1] }
    }

    /// The seed's untrained start: `Ŵ = 0`, `V̂` uniform in `[−scale, scale]` from `seed`. Random
    /// V̂ is essential: with equal rows the hidden units receive equal updates and stay identical.
    pub fn random(hidden: usize, scale: f64, seed: u64) -> Self {
        let mut n = Self::zeros(hidden);
        let mut g = SplitMix64::new(seed);
        for row in n.v.iter_mut().take(n.hidden) {
            for x in row.iter_mut() {
                *x = g.uniform_in(-scale, scale);
            }
        }
        n
    }

    /// Hidden-layer outputs `σ̂ = (1, σ(V̂ᵀx))` into `sig[..hidden+1]`, pre-activations `V̂ᵀx`
    /// into `z[..hidden]`, and returns `f̂ = Ŵᵀσ̂`.
    #[inline]
    pub fn forward(&self, x: &[f64; NN_INPUTS], sig: &mut [f64; MAX_HIDDEN + 1], z: &mut [f64; MAX_HIDDEN]) -> Vector2<f64> {
        // Three passes (pre-activations, logistic, output) rather than one per unit: the same
        // operations in the same order for every value, so the same bits, but the `exp` calls
        // no longer wait for each other's dot products and divisions.
        let n = self.hidden.min(MAX_HIDDEN);
        for (zj, row) in z[..n].iter_mut().zip(&self.v[..n]) {
            let mut a = 0.0;
            for i in 0..NN_INPUTS {
                a += row[i] * x[i];
            }
            *zj = a;
        }
        sig[0] = 1.0;
        for (s, zj) in sig[1..=n].iter_mut().zip(&z[..n]) {
            *s = logistic(*zj);
        }
        let mut f = Vector2::new(self.w[0][0], self.w[0][1]);
        for (w, s) in self.w[1..=n].iter().zip(&sig[1..=n]) {
            f[0] += w[0] * s;
            f[1] += w[1] * s;
        }
        f
    }

    /// `f̂(x)` alone.
    pub fn eval(&self, x: &[f64; NN_INPUTS]) -> Vector2<f64> {
        let mut sig = [0.0; MAX_HIDDEN + 1];
        let mut z = [0.0; MAX_HIDDEN];
        self.forward(x, &mut sig, &mut z)
    }

    /// Squared Frobenius norm of Ŵ.
    pub fn w_norm2(&self) -> f64 {
        self.w[..=self.hidden].iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum()
    }

    /// Squared Frobenius norm of V̂.
    pub fn v_norm2(&self) -> f64 {
        self.v[..self.hidden].iter().flat_map(|r| r.iter()).map(|x| x * x).sum()
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        self.v[..self.hidden].iter().flatten().all(|x| x.is_finite()) && self.w[..=self.hidden].iter().flatten().all(|x| x.is_finite())
    }
}

/// The network input `x = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`.
#[inline]
pub fn input_vector(v_c: Vector2<f64>, v_c_dot: Vector2<f64>, nu: Vector2<f64>) -> [f64; NN_INPUTS] {
    [1.0, v_c[0], v_c[1], v_c_dot[0], v_c_dot[1], nu[0], nu[1]]
}

/// Gains of the NN controller and its tuning laws.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NnGains {
    /// `K_v = diag(k_v, k_ω)`: velocity-error feedback, (N·s/m, N·m·s/rad). Default (185, 6.7)
    /// = M̄ K₄ of the default robot with K₄ = 10/s, so the linear part matches computed torque.
    pub kv: [f64; 2],
    /// `F`: learning rate of Ŵ (scalar), units of Ŵ per (unit of σ̂ · m/s · s). Default 50.
    /// Larger learns faster but, with Euler updates, `F T_c ‖σ̂‖²/M̄` must stay ≪ 1. 0 freezes
    /// Ŵ (with `g = 0`: no online learning, the offline weights only — an ablation).
    pub f: f64,
    /// `G`: learning rate of V̂ (scalar). Default 5. 0 freezes V̂.
    pub g: f64,
    /// `κ`: e-modification (leakage) rate, dimensionless (per unit ‖e_c‖). Default 0.1. Keeps
    /// weights bounded without persistent excitation; larger forgets faster. 0 turns the
    /// e-modification off (plain gradient tuning laws — an ablation; Fierro & Lewis need κ > 0
    /// for their boundedness proof).
    pub kappa: f64,
    /// `K_Z`: robustifying gain on `(‖Ẑ‖_F + Z_B) e_c`, (N·s/m per unit weight norm). Default 0.1.
    pub kz: f64,
    /// `Z_B`: assumed bound on the ideal weights' norm, dimensionless. Default 10.
    pub zb: f64,
}

impl Default for NnGains {
    fn default() -> Self {
        Self { kv: [185.0, 6.7], f: 50.0, g: 5.0, kappa: 0.1, kz: 0.1, zb: 10.0 }
    }
}

impl crate::params::Validate for NnGains {
    /// Reports every out-of-range gain (all must be finite; K_v > 0; F, G, κ, K_Z, Z_B ≥ 0).
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("kv[0]", self.kv[0], report);
        check_positive("kv[1]", self.kv[1], report);
        crate::params::check_non_negative("f", self.f, report);
        crate::params::check_non_negative("g", self.g, report);
        crate::params::check_non_negative("kappa", self.kappa, report);
        crate::params::check_non_negative("kz", self.kz, report);
        crate::params::check_non_negative("zb", self.zb, report);
    }
}

/// The NN inverse-model controller.
#[derive(Clone, Debug, PartialEq)]
pub struct NnController {
    /// The kinematic law.
    pub law: KinematicLaw,
    /// Controller and tuning gains.
    pub gains: NnGains,
    /// Geometry for B̄⁻¹ (only `wheel_radius` and `half_track` are read).
    pub geometry: RobotParams,
    initial: NnWeights,
    weights: NnWeights,
    /// Per-tick work space (σ̂, V̂ᵀx, σ̂′ᵀŴe_c), kept here so a step does not zero-fill
    /// 1.5 kB of stack; only the first N_h (+1) entries are read, each after it is written.
    scratch: Scratch,
    /// `(‖Ŵ‖², ‖V̂‖²)` of the current weights, accumulated while the tuning laws write them (so
    /// a step does not read every weight a second time).
    norms2: [f64; 2],
    /// What the last step computed, for [`Controller::read_signals`] (the norms squared).
    last: NnDiagnostics,
    last_v_c: Vector2<f64>,
}

/// Internal signals of the NN controller at a step, before its tuning laws update the weights
/// (seed Figs. 10, 12, 16); published as the signals [`NN_SIGNALS`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NnDiagnostics {
    /// Frobenius norm of the output weights Ŵ.
    pub w_norm: f64,
    /// Frobenius norm of the input weights V̂.
    pub v_norm: f64,
    /// Selected output weights: `Ŵ[1][0]` (hidden unit 1 → force) and `Ŵ[2][1]` (hidden unit
    /// 2 → yaw torque); row 0 is the bias unit. See [`NnWeights`] for the layout.
    pub w_sel: [f64; 2],
    /// Selected input weights: `V̂[0][1]` (hidden unit 1 ← v_c) and `V̂[1][2]` (hidden unit 2 ←
    /// ω_c).
    pub v_sel: [f64; 2],
    /// The network's estimate f̂ = Ŵᵀσ̂ of the inverse dynamics, (N, N·m).
    pub f_hat: Vector2<f64>,
}

/// The NN controller's signals (log columns `nn_*`), in the order of [`NnDiagnostics`]'s fields.
pub const NN_SIGNALS: [Signal; 8] = [
    Signal { name: "nn_w_norm", unit: "1", description: "‖Ŵ‖ (Frobenius)" },
    Signal { name: "nn_v_norm", unit: "1", description: "‖V̂‖ (Frobenius)" },
    Signal { name: "nn_w_1_0", unit: "1", description: "Ŵ[1][0], hidden unit 1 → force" },
    Signal { name: "nn_w_2_1", unit: "1", description: "Ŵ[2][1], hidden unit 2 → yaw torque" },
    Signal { name: "nn_v_0_1", unit: "1", description: "V̂[0][1], hidden unit 1 ← v_c" },
    Signal { name: "nn_v_1_2", unit: "1", description: "V̂[1][2], hidden unit 2 ← ω_c" },
    Signal { name: "nn_fhat_F_N", unit: "N", description: "f̂ force component" },
    Signal { name: "nn_fhat_T_Nm", unit: "N·m", description: "f̂ yaw-torque component" },
];

impl NnDiagnostics {
    /// The diagnostics as the values of [`NN_SIGNALS`].
    pub fn to_array(&self) -> [f64; 8] {
        [self.w_norm, self.v_norm, self.w_sel[0], self.w_sel[1], self.v_sel[0], self.v_sel[1], self.f_hat[0], self.f_hat[1]]
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Scratch {
    sig: [f64; MAX_HIDDEN + 1],
    z: [f64; MAX_HIDDEN],
    b: [f64; MAX_HIDDEN],
}

impl NnController {
    /// A controller starting from `initial` weights (random or offline-trained).
    pub fn new(law: KinematicLaw, gains: NnGains, geometry: RobotParams, initial: NnWeights) -> Self {
        let scratch = Scratch { sig: [0.0; MAX_HIDDEN + 1], z: [0.0; MAX_HIDDEN], b: [0.0; MAX_HIDDEN] };
        let norms2 = [initial.w_norm2(), initial.v_norm2()];
        Self {
            law,
            gains,
            geometry,
            weights: initial.clone(),
            initial,
            scratch,
            norms2,
            last: NnDiagnostics::default(),
            last_v_c: Vector2::zeros(),
        }
    }

    /// The diagnostics of the last step (before its weight update).
    pub fn diagnostics(&self) -> NnDiagnostics {
        let mut d = self.last;
        d.w_norm = libm::sqrt(d.w_norm);
        d.v_norm = libm::sqrt(d.v_norm);
        d
    }

    /// The current weights.
    pub fn weights(&self) -> &NnWeights {
        &self.weights
    }
}

impl Controller for NnController {
    fn step(&mut self, input: &ControlInput) -> Command {
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let e_c = k.v_c - input.nu;
        let x = input_vector(k.v_c, k.v_c_dot, input.nu);
        let Scratch { sig, z, b } = &mut self.scratch;
        let nw = &mut self.weights;
        let f_hat = nw.forward(&x, sig, z);
        let [w2, v2] = self.norms2;
        let z_norm = libm::sqrt(w2 + v2);
        let g = &self.gains;
        let robust = g.kz * (z_norm + g.zb);
        let tau_bar = f_hat + Vector2::new(g.kv[0] * e_c[0], g.kv[1] * e_c[1]) + e_c * robust;
        let tau = self.geometry.b_bar_inv(tau_bar);
        // What the signals report: the weights before this step's update. The norms are
        // square-rooted only when read.
        self.last = NnDiagnostics {
            w_norm: w2,
            v_norm: v2,
            w_sel: [nw.w[1][0], nw.w[2.min(nw.hidden)][1]],
            v_sel: [nw.v[0][1], nw.v[1.min(nw.hidden - 1)][2]],
            f_hat,
        };
        self.last_v_c = k.v_c;

        // Tuning laws, forward Euler over T_c with this tick's σ̂, V̂ᵀx, Ŵ and e_c.
        let dt = input.dt;
        let ec_norm = e_c.norm();
        let n = nw.hidden;
        let fw = g.f * dt;
        let leak_w = 1.0 - g.kappa * g.f * ec_norm * dt;
        // The squared norms, accumulated per output (Ŵ) and per input (V̂): independent
        // chains the CPU overlaps, where one running sum over all entries was a chain of
        // 9 N_h + 2 dependent additions on the step's critical path. (The sums differ from a
        // single running sum in the last bits.)
        let mut w2_acc = [0.0; 2];
        let mut v2_acc = [0.0; NN_INPUTS];
        // Bias row: σ̂₀ = 1, σ̂′₀ = 0.
        for o in 0..2 {
            let w = leak_w * nw.w[0][o] + fw * e_c[o];
            nw.w[0][o] = w;
            w2_acc[o] += w * w;
        }
        for j in 0..n {
            let s = sig[j + 1];
            let sp = s * (1.0 - s); // σ̂′_j
                                    // b_j = σ̂′_j (Ŵ e_c)_j for V̂'s law — from Ŵ before its update, so first.
            b[j] = sp * (nw.w[j + 1][0] * e_c[0] + nw.w[j + 1][1] * e_c[1]);
            let a = s - sp * z[j]; // σ̂ − σ̂′ V̂ᵀx
            for o in 0..2 {
                let w = leak_w * nw.w[j + 1][o] + fw * a * e_c[o];
                nw.w[j + 1][o] = w;
                w2_acc[o] += w * w;
            }
        }
        let gv = g.g * dt;
        let leak_v = 1.0 - g.kappa * g.g * ec_norm * dt;
        // `G T_c x_i`, once per input rather than once per weight (the same product, so the
        // same bits).
        let gx = x.map(|xi| gv * xi);
        for (row, bj) in nw.v.iter_mut().zip(b.iter()).take(n) {
            for ((vji, gxi), acc) in row.iter_mut().zip(&gx).zip(v2_acc.iter_mut()) {
                let v = leak_v * *vji + gxi * bj;
                *vji = v;
                *acc += v * v;
            }
        }
        self.norms2 = [w2_acc[0] + w2_acc[1], v2_acc.iter().sum()];
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.weights = self.initial.clone();
        self.norms2 = [self.initial.w_norm2(), self.initial.v_norm2()];
        self.last = NnDiagnostics::default();
        self.last_v_c = Vector2::zeros();
    }

    fn velocity_command(&self) -> Option<Vector2<f64>> {
        Some(self.last_v_c)
    }

    fn signals(&self) -> &[Signal] {
        &NN_SIGNALS
    }

    fn read_signals(&self, out: &mut [f64]) {
        for (o, x) in out.iter_mut().zip(self.diagnostics().to_array()) {
            *o = x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Pose;
    use crate::reference::RefPoint;

    /// With Ŵ = 0 and V̂ random the hidden units receive different updates; with all rows of V̂
    /// equal they would stay identical forever (why the seed insists on random V̂).
    #[test]
    fn hidden_units_do_not_stay_identical() {
        let law = KinematicLaw::default();
        let run = |w0: NnWeights| {
            let mut c = NnController::new(law, NnGains::default(), RobotParams::default(), w0);
            let r = RefPoint { pose: Pose::new(1.0, 0.5, 0.3), v: 0.5, omega: 0.2, ..Default::default() };
            for k in 0..200 {
                let input = ControlInput { t: k as f64 * 1e-3, dt: 1e-3, pose: Pose::default(), nu: Vector2::new(0.1, 0.0), reference: r };
                c.step(&input);
            }
            c.weights().clone()
        };
        let w = run(NnWeights::random(10, 1.0, 3));
        let spread: f64 = (2..=10).map(|k| (w.w[k][0] - w.w[1][0]).abs()).sum();
        assert!(spread > 1e-6, "hidden units' output weights collapsed: {spread}");
        // Counter-check: identical rows stay identical.
        let mut same = NnWeights::zeros(10);
        for j in 0..10 {
            same.v[j] = [0.3, -0.2, 0.1, 0.05, -0.4, 0.2, 0.7];
        }
        let w = run(same);
        for k in 2..=10 {
            assert_eq!(w.w[k], w.w[1]);
            assert_eq!(w.v[k - 1], w.v[0]);
        }
    }

    /// The norms the controller accumulates while updating equal the norms recomputed from the
    /// weights (they feed the robust term K_Z(‖Ẑ‖ + Z_B) and the logs).
    #[test]
    fn accumulated_norms_match_recomputed_ones() {
        let mut c = NnController::new(KinematicLaw::default(), NnGains::default(), RobotParams::default(), NnWeights::random(12, 1.0, 5));
        let r = RefPoint { pose: Pose::new(1.0, 0.5, 0.3), v: 0.5, omega: 0.2, ..Default::default() };
        for k in 0..500 {
            let input =
                ControlInput { t: k as f64 * 1e-3, dt: 1e-3, pose: Pose::new(0.0, 0.1, 0.0), nu: Vector2::new(0.2, 0.1), reference: r };
            c.step(&input);
            let w = c.weights();
            assert!((c.norms2[0] - w.w_norm2()).abs() <= 1e-12 * (1.0 + w.w_norm2()));
            assert!((c.norms2[1] - w.v_norm2()).abs() <= 1e-12 * (1.0 + w.v_norm2()));
        }
        c.reset();
        assert_eq!(c.norms2, [c.weights().w_norm2(), c.weights().v_norm2()]);
    }
}
