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
use crate::real::{self, Real};
use crate::rng::SplitMix64;
use nalgebra::Vector2;

/// Number of network inputs (including the constant 1).
pub const NN_INPUTS: usize = 7;
/// Largest hidden-layer width of the simulator's networks: the default capacity `H` of
/// [`NnWeights`] and [`NnController`] (a firmware names its own, `NnController<f32, 10>`).
pub const MAX_HIDDEN: usize = 64;

/// Network weights in fixed-size storage for up to `H` hidden units (the capacity; the width in
/// use, [`hidden`](Self::hidden), may be smaller).
///
/// Layout: `v[j][i]` is the weight from input `i` to hidden unit `j` (`j < hidden`, `i < 7`,
/// input order `(1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`), i.e. column `j` of the seed's
/// `V̂ ∈ R^{7×N_h}`. The seed's `Ŵ ∈ R^{(N_h+1)×2}` maps hidden-layer output `k` to network
/// output `o` (`o = 0`: force, N; `o = 1`: yaw torque, N·m), where `k = 0` is the bias unit
/// (constant 1) and `k = j + 1` is hidden unit `j`; its row 0 is [`w_bias`](Self::w_bias) and
/// its row `j + 1` is `w_hidden[j]`. ([`w_row`](Self::w_row) reads row `k` as the JSON weight
/// files number it. The two are stored apart because an array of `H + 1` rows cannot be sized
/// by a const generic on stable Rust.) Entries beyond `hidden` are zero and unused.
///
/// Size: `(9 H + 2)` scalars and a `usize`: 368 bytes for `NnWeights<f32, 10>`, 4 632 bytes for
/// the simulator's `NnWeights<f64, 64>`.
#[derive(Clone, Debug, PartialEq)]
pub struct NnWeights<T: Real = f64, const H: usize = MAX_HIDDEN> {
    /// Hidden-layer width N_h (1 ..= H).
    pub hidden: usize,
    /// Input weights V̂ (by hidden unit).
    pub v: [[T; NN_INPUTS]; H],
    /// Row 0 of Ŵ: the bias unit's weights to (force, yaw torque).
    pub w_bias: [T; 2],
    /// Rows 1 ..= N_h of Ŵ: `w_hidden[j]` is hidden unit `j`'s weights to (force, yaw torque).
    pub w_hidden: [[T; 2]; H],
}

/// Logistic function `1/(1 + e^{−z})`.
#[inline]
pub fn logistic<T: Real>(z: T) -> T {
    T::one() / (T::one() + real::exp(-z))
}

impl<T: Real, const H: usize> NnWeights<T, H> {
    /// All-zero weights of width `hidden` (clamped to 1 ..= H).
    pub fn zeros(hidden: usize) -> Self {
        Self { hidden: hidden.clamp(1, H), v: [[T::zero(); NN_INPUTS]; H], w_bias: [T::zero(); 2], w_hidden: [[T::zero(); 2]; H] }
    }

    /// Row `k` of Ŵ as the weight files number it: `k = 0` the bias unit, `k = j + 1` hidden
    /// unit `j` (`k ≤ H`; panics beyond).
    #[inline]
    pub fn w_row(&self, k: usize) -> &[T; 2] {
        if k == 0 {
            &self.w_bias
        } else {
            &self.w_hidden[k - 1]
        }
    }

    /// Row `k` of Ŵ, mutable (see [`w_row`](Self::w_row)).
    #[inline]
    pub fn w_row_mut(&mut self, k: usize) -> &mut [T; 2] {
        if k == 0 {
            &mut self.w_bias
        } else {
            &mut self.w_hidden[k - 1]
        }
    }

    /// The rows `0 ..= hidden` of Ŵ in order, bias first.
    pub fn w_rows(&self) -> impl Iterator<Item = &[T; 2]> + Clone {
        core::iter::once(&self.w_bias).chain(&self.w_hidden[..self.hidden])
    }

    /// The rows `0 ..= hidden` of Ŵ in order, bias first, mutable.
    pub fn w_rows_mut(&mut self) -> impl Iterator<Item = &mut [T; 2]> {
        core::iter::once(&mut self.w_bias).chain(&mut self.w_hidden[..self.hidden])
    }

    /// The same network in another scalar type (each weight rounded to nearest), e.g. the
    /// f32 copy of f64 offline-trained weights for a firmware.
    pub fn cast<U: Real>(&self) -> NnWeights<U, H> {
        NnWeights {
            hidden: self.hidden,
            v: self.v.map(|r| r.map(|x| U::of(x.to_f64()))),
            w_bias: self.w_bias.map(|x| U::of(x.to_f64())),
            w_hidden: self.w_hidden.map(|r| r.map(|x| U::of(x.to_f64()))),
        }
    }

    /// The seed's untrained start: `Ŵ = 0`, `V̂` uniform in `[−scale, scale]` from `seed`. Random
    /// V̂ is essential: with equal rows the hidden units receive equal updates and stay identical.
    ///
    /// The draws are f64 ([`SplitMix64`]) rounded to `T`, so an f32 network starts as the f64
    /// one rounded.
    pub fn random(hidden: usize, scale: f64, seed: u64) -> Self {
        let mut n = Self::zeros(hidden);
        let mut g = SplitMix64::new(seed);
        for row in n.v.iter_mut().take(n.hidden) {
            for x in row.iter_mut() {
                *x = T::of(g.uniform_in(-scale, scale));
            }
        }
        n
    }

    /// Hidden units' outputs `σ(V̂ᵀx)` into `sig[..hidden]` (the bias unit's constant 1 is not
    /// stored), pre-activations `V̂ᵀx` into `z[..hidden]`, and returns `f̂ = Ŵᵀσ̂`.
    #[inline]
    pub fn forward(&self, x: &[T; NN_INPUTS], sig: &mut [T; H], z: &mut [T; H]) -> Vector2<T> {
        // Three passes (pre-activations, logistic, output) rather than one per unit: the same
        // operations in the same order for every value, so the same bits, but the `exp` calls
        // no longer wait for each other's dot products and divisions.
        let n = self.hidden.min(H);
        for (zj, row) in z[..n].iter_mut().zip(&self.v[..n]) {
            let mut a = T::zero();
            for i in 0..NN_INPUTS {
                a += row[i] * x[i];
            }
            *zj = a;
        }
        for (s, zj) in sig[..n].iter_mut().zip(&z[..n]) {
            *s = logistic(*zj);
        }
        let mut f = Vector2::new(self.w_bias[0], self.w_bias[1]);
        for (w, s) in self.w_hidden[..n].iter().zip(&sig[..n]) {
            f[0] += w[0] * *s;
            f[1] += w[1] * *s;
        }
        f
    }

    /// `f̂(x)` alone.
    pub fn eval(&self, x: &[T; NN_INPUTS]) -> Vector2<T> {
        let mut sig = [T::zero(); H];
        let mut z = [T::zero(); H];
        self.forward(x, &mut sig, &mut z)
    }

    /// Squared Frobenius norm of Ŵ.
    pub fn w_norm2(&self) -> T {
        self.w_rows().map(|r| r[0] * r[0] + r[1] * r[1]).sum()
    }

    /// Squared Frobenius norm of V̂.
    pub fn v_norm2(&self) -> T {
        self.v[..self.hidden].iter().flat_map(|r| r.iter()).map(|&x| x * x).sum()
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        self.v[..self.hidden].iter().flatten().all(|x| x.is_finite()) && self.w_rows().flatten().all(|x| x.is_finite())
    }
}

/// The network input `x = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`.
#[inline]
pub fn input_vector<T: Real>(v_c: Vector2<T>, v_c_dot: Vector2<T>, nu: Vector2<T>) -> [T; NN_INPUTS] {
    [T::one(), v_c[0], v_c[1], v_c_dot[0], v_c_dot[1], nu[0], nu[1]]
}

/// Gains of the NN controller and its tuning laws.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NnGains<T: Real = f64> {
    /// `K_v = diag(k_v, k_ω)`: velocity-error feedback, (N·s/m, N·m·s/rad). Default (185, 6.7)
    /// = M̄ K₄ of the default robot with K₄ = 10/s, so the linear part matches computed torque.
    pub kv: [T; 2],
    /// `F`: learning rate of Ŵ (scalar), units of Ŵ per (unit of σ̂ · m/s · s). Default 50.
    /// Larger learns faster but, with Euler updates, `F T_c ‖σ̂‖²/M̄` must stay ≪ 1. 0 freezes
    /// Ŵ (with `g = 0`: no online learning, the offline weights only — an ablation).
    pub f: T,
    /// `G`: learning rate of V̂ (scalar). Default 5. 0 freezes V̂.
    pub g: T,
    /// `κ`: e-modification (leakage) rate, dimensionless (per unit ‖e_c‖). Default 0.1. Keeps
    /// weights bounded without persistent excitation; larger forgets faster. 0 turns the
    /// e-modification off (plain gradient tuning laws — an ablation; Fierro & Lewis need κ > 0
    /// for their boundedness proof).
    pub kappa: T,
    /// `K_Z`: robustifying gain on `(‖Ẑ‖_F + Z_B) e_c`, (N·s/m per unit weight norm). Default 0.1.
    pub kz: T,
    /// `Z_B`: assumed bound on the ideal weights' norm, dimensionless. Default 10.
    pub zb: T,
}

impl<T: Real> Default for NnGains<T> {
    fn default() -> Self {
        Self { kv: [T::of(185.0), T::of(6.7)], f: T::of(50.0), g: T::of(5.0), kappa: T::of(0.1), kz: T::of(0.1), zb: T::of(10.0) }
    }
}

impl<T: Real> crate::params::Validate for NnGains<T> {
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

/// The NN inverse-model controller, for networks of up to `H` hidden units.
///
/// Its state is sized by `H`: `NnController<f32, 10>` (a firmware) is about 1 kB,
/// the simulator's `NnController<f64, 64>` about 11 kB.
#[derive(Clone, Debug, PartialEq)]
pub struct NnController<T: Real = f64, const H: usize = MAX_HIDDEN> {
    /// The kinematic law.
    pub law: KinematicLaw<T>,
    /// Controller and tuning gains.
    pub gains: NnGains<T>,
    /// Geometry for B̄⁻¹ (only `wheel_radius` and `half_track` are read).
    pub geometry: RobotParams<T>,
    initial: NnWeights<T, H>,
    weights: NnWeights<T, H>,
    /// Per-tick work space (σ̂, V̂ᵀx, σ̂′ᵀŴe_c), kept here so a step does not zero-fill
    /// `3 H` scalars of stack; only the first N_h entries are read, each after it is written.
    scratch: Scratch<T, H>,
    /// `(‖Ŵ‖², ‖V̂‖²)` of the current weights, accumulated while the tuning laws write them (so
    /// a step does not read every weight a second time).
    norms2: [T; 2],
    /// What the last step computed, for [`Controller::read_signals`] (the norms squared).
    last: NnDiagnostics<T>,
    last_v_c: Vector2<T>,
}

/// Internal signals of the NN controller at a step, before its tuning laws update the weights
/// (seed Figs. 10, 12, 16); published as the signals [`NN_SIGNALS`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NnDiagnostics<T: Real = f64> {
    /// Frobenius norm of the output weights Ŵ.
    pub w_norm: T,
    /// Frobenius norm of the input weights V̂.
    pub v_norm: T,
    /// Selected output weights: `Ŵ[1][0]` (hidden unit 1 → force) and `Ŵ[2][1]` (hidden unit
    /// 2 → yaw torque); row 0 is the bias unit. See [`NnWeights`] for the layout.
    pub w_sel: [T; 2],
    /// Selected input weights: `V̂[0][1]` (hidden unit 1 ← v_c) and `V̂[1][2]` (hidden unit 2 ←
    /// ω_c).
    pub v_sel: [T; 2],
    /// The network's estimate f̂ = Ŵᵀσ̂ of the inverse dynamics, (N, N·m).
    pub f_hat: Vector2<T>,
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

impl<T: Real> NnDiagnostics<T> {
    /// The diagnostics as the values of [`NN_SIGNALS`].
    pub fn to_array(&self) -> [T; 8] {
        [self.w_norm, self.v_norm, self.w_sel[0], self.w_sel[1], self.v_sel[0], self.v_sel[1], self.f_hat[0], self.f_hat[1]]
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Scratch<T: Real, const H: usize> {
    sig: [T; H],
    z: [T; H],
    b: [T; H],
}

impl<T: Real, const H: usize> NnController<T, H> {
    /// A controller starting from `initial` weights (random or offline-trained).
    pub fn new(law: KinematicLaw<T>, gains: NnGains<T>, geometry: RobotParams<T>, initial: NnWeights<T, H>) -> Self {
        let scratch = Scratch { sig: [T::zero(); H], z: [T::zero(); H], b: [T::zero(); H] };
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
    pub fn diagnostics(&self) -> NnDiagnostics<T> {
        let mut d = self.last;
        d.w_norm = real::sqrt(d.w_norm);
        d.v_norm = real::sqrt(d.v_norm);
        d
    }

    /// The current weights.
    pub fn weights(&self) -> &NnWeights<T, H> {
        &self.weights
    }
}

impl<T: Real, const H: usize> Controller<T> for NnController<T, H> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let e_c = k.v_c - input.nu;
        let x = input_vector(k.v_c, k.v_c_dot, input.nu);
        let Scratch { sig, z, b } = &mut self.scratch;
        let nw = &mut self.weights;
        let f_hat = nw.forward(&x, sig, z);
        let [w2, v2] = self.norms2;
        let z_norm = real::sqrt(w2 + v2);
        let g = &self.gains;
        let robust = g.kz * (z_norm + g.zb);
        let tau_bar = f_hat + Vector2::new(g.kv[0] * e_c[0], g.kv[1] * e_c[1]) + e_c * robust;
        let tau = self.geometry.b_bar_inv(tau_bar);
        // What the signals report: the weights before this step's update. The norms are
        // square-rooted only when read.
        self.last = NnDiagnostics {
            w_norm: w2,
            v_norm: v2,
            w_sel: [nw.w_hidden[0][0], nw.w_hidden[1.min(nw.hidden - 1)][1]],
            v_sel: [nw.v[0][1], nw.v[1.min(nw.hidden - 1)][2]],
            f_hat,
        };
        self.last_v_c = k.v_c;

        // Tuning laws, forward Euler over T_c with this tick's σ̂, V̂ᵀx, Ŵ and e_c.
        let dt = input.dt;
        let ec_norm = e_c.norm();
        let n = nw.hidden;
        let fw = g.f * dt;
        let leak_w = T::one() - g.kappa * g.f * ec_norm * dt;
        // The squared norms, accumulated per output (Ŵ) and per input (V̂): independent
        // chains the CPU overlaps, where one running sum over all entries was a chain of
        // 9 N_h + 2 dependent additions on the step's critical path. (The sums differ from a
        // single running sum in the last bits.)
        let mut w2_acc = [T::zero(); 2];
        let mut v2_acc = [T::zero(); NN_INPUTS];
        // Bias row: σ̂₀ = 1, σ̂′₀ = 0.
        for o in 0..2 {
            let w = leak_w * nw.w_bias[o] + fw * e_c[o];
            nw.w_bias[o] = w;
            w2_acc[o] += w * w;
        }
        for j in 0..n {
            let s = sig[j];
            let sp = s * (T::one() - s); // σ̂′_j
                                         // b_j = σ̂′_j (Ŵ e_c)_j for V̂'s law — from Ŵ before its update, so first.
            b[j] = sp * (nw.w_hidden[j][0] * e_c[0] + nw.w_hidden[j][1] * e_c[1]);
            let a = s - sp * z[j]; // σ̂ − σ̂′ V̂ᵀx
            for o in 0..2 {
                let w = leak_w * nw.w_hidden[j][o] + fw * a * e_c[o];
                nw.w_hidden[j][o] = w;
                w2_acc[o] += w * w;
            }
        }
        let gv = g.g * dt;
        let leak_v = T::one() - g.kappa * g.g * ec_norm * dt;
        // `G T_c x_i`, once per input rather than once per weight (the same product, so the
        // same bits).
        let gx = x.map(|xi| gv * xi);
        for (row, bj) in nw.v.iter_mut().zip(b.iter()).take(n) {
            for ((vji, gxi), acc) in row.iter_mut().zip(&gx).zip(v2_acc.iter_mut()) {
                let v = leak_v * *vji + *gxi * *bj;
                *vji = v;
                *acc += v * v;
            }
        }
        self.norms2 = [w2_acc[0] + w2_acc[1], v2_acc.iter().copied().sum()];
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.weights = self.initial.clone();
        self.norms2 = [self.initial.w_norm2(), self.initial.v_norm2()];
        self.last = NnDiagnostics::default();
        self.last_v_c = Vector2::zeros();
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last_v_c)
    }

    fn signals(&self) -> &[Signal] {
        &NN_SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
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
            let mut c: NnController = NnController::new(law, NnGains::default(), RobotParams::default(), w0);
            let r = RefPoint { pose: Pose::new(1.0, 0.5, 0.3), v: 0.5, omega: 0.2, ..Default::default() };
            for k in 0..200 {
                let input = ControlInput { t: k as f64 * 1e-3, dt: 1e-3, pose: Pose::default(), nu: Vector2::new(0.1, 0.0), reference: r };
                c.step(&input);
            }
            c.weights().clone()
        };
        let w = run(NnWeights::random(10, 1.0, 3));
        let spread: f64 = (1..10).map(|j| (w.w_hidden[j][0] - w.w_hidden[0][0]).abs()).sum();
        assert!(spread > 1e-6, "hidden units' output weights collapsed: {spread}");
        // Counter-check: identical rows stay identical.
        let mut same = NnWeights::zeros(10);
        for j in 0..10 {
            same.v[j] = [0.3, -0.2, 0.1, 0.05, -0.4, 0.2, 0.7];
        }
        let w = run(same);
        for k in 2..=10 {
            assert_eq!(w.w_hidden[k - 1], w.w_hidden[0]);
            assert_eq!(w.v[k - 1], w.v[0]);
        }
    }

    /// `cast` rounds every active weight to the other type and keeps the layout; back to f64
    /// it gives the f32 values exactly.
    #[test]
    fn cast_rounds_each_weight_and_keeps_the_layout() {
        let mut w: NnWeights<f64, 10> = NnWeights::random(7, 1.0, 11);
        w.w_bias = [0.1, -1.0 / 3.0];
        w.w_hidden[6] = [2.5e-3, 7.0];
        let single: NnWeights<f32, 10> = w.cast();
        assert_eq!(single.hidden, 7);
        for (a, b) in w.v.iter().flatten().zip(single.v.iter().flatten()) {
            assert_eq!(*b, *a as f32);
        }
        for (a, b) in w.w_rows().flatten().zip(single.w_rows().flatten()) {
            assert_eq!(*b, *a as f32);
        }
        let back: NnWeights<f64, 10> = single.cast();
        assert!(back.w_rows().flatten().zip(single.w_rows().flatten()).all(|(a, b)| *a == f64::from(*b)));
        assert_eq!(back.w_row(0), &[f64::from(0.1_f32), f64::from(-1.0_f32 / 3.0)]);
    }

    /// The norms the controller accumulates while updating equal the norms recomputed from the
    /// weights (they feed the robust term K_Z(‖Ẑ‖ + Z_B) and the logs).
    #[test]
    fn accumulated_norms_match_recomputed_ones() {
        let mut c: NnController =
            NnController::new(KinematicLaw::default(), NnGains::default(), RobotParams::default(), NnWeights::random(12, 1.0, 5));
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
