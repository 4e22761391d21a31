//! Online tuning of the backstepping gains through a neural-network direct model — the
//! controller the seed's conclusion announces ("an adaptive gain tuning controller using the
//! neural network direct model"; Mohareri, Dhaouadi & Rad 2012, *Neurocomputing* 88, 54–66,
//! whose equations are not available here). **Every equation below is wmr's design**, built
//! from that abstract: an NN identifier learns the robot's forward dynamics online, and its
//! Jacobian carries the tracking error back to the gains of the backstepping computed-torque
//! controller (seed Fig. 3), which adapt by a normalised gradient step inside a box.
//! docs/model.md §7 "nn_gain_tuning" gives the reasons for each choice.
//!
//! **The controller** is computed torque (S-23, S-30) with time-varying gains
//! `K = (k_x, k_y, k_θ, k₄ᵥ, k₄ω)`: `v_c` by Kanayama's law (S-19) at the current gains,
//! `u = v̇_c + K̇ ⊙ ∂v_c/∂K + K₄(v_c − ν)` (the derivative of `v_c` includes the gains' own rate,
//! so `v̇_c` stays the exact derivative of the command), `τ = B̄⁻¹[M̂ u + V̂(ω) ν + F̂(ν)]`.
//!
//! **The identifier (direct model)** predicts the body acceleration from the velocity and the
//! wheel torques, as the nominal model plus a learnt residual:
//!
//! ```text
//! x  = (1, v/s_v, ω/s_ω, τ_R/s_τ, τ_L/s_τ) ∈ R⁵                      scaled input, with a bias
//! h  = (1, tanh(V̂ᵀx)) ∈ R^{1+N_h}                                     N_h = 8 hidden units
//! ν̇̂ = M̂⁻¹(B̄τ − V̂(ω)ν − F̂(ν)) + Ŵᵀh                                 (m/s², rad/s²)
//! ```
//!
//! `V̂` is fixed (drawn once from `identifier.seed`, uniform in [−1, 1]): a random-feature
//! network, linear in its learnt weights `Ŵ ∈ R^{(1+N_h)×2}`, which start at zero — the
//! identifier starts as the nominal model and needs no offline training. After each period
//! the measured mean acceleration `a = (ν_k − ν_{k−1})/T_c` gives the prediction error
//! `ε = a − ν̇̂(ν_{k−1}, τ_{k−1})`; each component is clipped to `±clip` (a velocity jump or a
//! bump gives one huge `ε`, which must not wreck the model) and `Ŵ` takes one normalised-LMS
//! step, `Ŵ ← clamp(Ŵ + μ h εᵀ/(1 + ‖h‖²), ±w_max)`. The filtered error magnitude `ε̄`
//! (first order, 0.2 s) measures how good the model is.
//!
//! **Its Jacobian** with respect to the torques is analytic:
//! `J = ∂ν̇̂/∂τ = M̂⁻¹B̄ + Σ_j Ŵ_{j+1}ᵀ (1 − h_j²) V̂_{j,τ}/s_τ` (2 × 2).
//!
//! **The gains' gradient.** The cost is Kanayama's `V₁` with the initial `K_y⁰` one horizon
//! `h_p` ahead, `J_c = ½(ê_x² + ê_y²) + (1 − cos ê_θ)/K_y⁰`, with the error predicted at the
//! current velocity, `ê = e + h_p ė(e, ν)` (S-20). A change of the torque moves the velocity
//! after `h_p` by `h_p J δτ`, and so the error by `h_p² D J δτ`, with `D = ∂ė/∂ν =
//! [[−1, e_y], [0, −e_x], [0, −1]]`. Through the computed-torque layer `∂τ/∂u = B̄⁻¹M̂`, and
//! `∂u/∂K` is analytic from Kanayama's law (module source, `du_dk`). The relative gradient of
//! gain `j` is `g_j = ∇J_cᵀ φ_j`, `φ_j = K_j h_p² D J B̄⁻¹M̂ ∂u/∂K_j` (m²).
//!
//! **The step** is normalised so that its rate depends neither on the scale of the error nor on
//! the size of the sensitivity: it uses the cosine between the cost's gradient and gain `j`'s
//! effect `φ_j = K_j h_p² D J B̄⁻¹M̂ ∂u/∂K_j` (both in `V₁`'s metric, `e_θ` weighted by `1/K_y⁰`),
//! `cos_j = g_j/(‖∇J_c‖ ‖φ_j‖)`, faded below the tolerated error `e₀` (m) by `J_c/(J_c + J₀)`,
//! `J₀ = ½ e₀²`, scaled down when the identifier is poor (`c = 1/(1 + (ε̄/trust)²)`), and with a
//! leak back to the initial gains `K⁰`:
//!
//! ```text
//! Δ_j = −η T_c c · J_c/(J_c + J₀) · cos_j − σ T_c (K_j − K_j⁰)/K_j⁰
//! K_j ← clamp(K_j (1 + Δ_j), K_min,j, K_max,j)
//! ```
//!
//! So a gain moves by at most `η` (plus the leak) relative per second, never leaves its box, and
//! returns to `K⁰` when the error stays below `e₀`; where the error persists, it settles where
//! the gradient's pull `η c cos_j` balances the leak `σ (K_j − K_j⁰)/K_j⁰`.
//!
//! **The same tuner on the NN** ([`NnGainTuned`]): the seed's NN inverse-model controller whose
//! kinematic gains `(k_x, k_y, k_θ)` adapt by this tuner ([`GainTuner`]), with the NN's velocity
//! loop `K_v/M̂` in place of `K₄` in the chain rule.
//!
//! **Stability.** For every constant `K` in the box (all entries > 0) computed torque with an
//! exact model is Kanayama's closed loop plus `ė_c = −K₄ e_c`, exponentially stable (MODEL §7).
//! The gains here vary, slowly (bounded rate) and inside that box; wmr does not claim a proof
//! for the time-varying loop — the property tests check boundedness over random references,
//! starts and payload steps, and the study measures the rest.

use super::nn::{NnController, NN_SIGNALS};
use super::{Command, ControlInput, Controller, KinematicLaw, Signal, TrackingError};
use crate::params::{check_non_negative, check_positive, RobotParams, Validate, Violation};
use crate::real::{self, Real};
use crate::rng::SplitMix64;
use nalgebra::Vector2;

/// Number of adapted gains: `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)`.
pub const N_GAINS: usize = 5;
/// Hidden units of the identifier.
pub const ID_HIDDEN: usize = 8;
/// Inputs of the identifier's hidden layer `(1, v, ω, τ_R, τ_L)`.
pub const ID_INPUTS: usize = 5;
/// Time constant of the filtered prediction error `ε̄`, s.
pub const ERROR_FILTER_S: f64 = 0.2;

/// How the gains adapt (`[controller.params.tuning]` of `kind = "nn_gain_tuning"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct TuningGains<T: Real = f64> {
    /// Initial `K₄ = (k₄ᵥ, k₄ω)`, 1/s (the kinematic gains start at `[controller.params.kinematic]`).
    /// Default `[10, 10]`, computed torque's.
    pub k4: [T; 2],
    /// Lower corner of the gain box `(k_x 1/s, k_y 1/m², k_θ 1/m, k₄ᵥ 1/s, k₄ω 1/s)`, every entry
    /// > 0. Default `[0.5, 4, 2, 4, 4]`.
    pub k_min: [T; N_GAINS],
    /// Upper corner of the box, same units. Default `[10, 100, 40, 50, 50]`: `k₄` well inside
    /// the 1 ms period's `2/T_c`. The initial gains must lie in the box.
    pub k_max: [T; N_GAINS],
    /// `η`, 1/s: the largest relative rate of a gain from the gradient. Default 0.3.
    pub rate: T,
    /// `σ`, 1/s: the leak back to the initial gains. Default 0.1 (10 s time constant).
    pub leak: T,
    /// `h_p`, s: the horizon over which the cost is predicted. Default 0.1.
    pub horizon: T,
    /// `e₀`, m: the error below which adaptation fades (`J₀ = ½ e₀²`). Default 0.005.
    pub tolerance: T,
}

impl<T: Real> Default for TuningGains<T> {
    fn default() -> Self {
        Self {
            k4: [T::of(10.0), T::of(10.0)],
            k_min: [T::of(0.5), T::of(4.0), T::of(2.0), T::of(4.0), T::of(4.0)],
            k_max: [T::of(10.0), T::of(100.0), T::of(40.0), T::of(50.0), T::of(50.0)],
            rate: T::of(0.3),
            leak: T::of(0.1),
            horizon: T::of(0.1),
            tolerance: T::of(0.005),
        }
    }
}

const K_MIN_KEYS: [&str; N_GAINS] = ["k_min[0]", "k_min[1]", "k_min[2]", "k_min[3]", "k_min[4]"];
const K_MAX_KEYS: [&str; N_GAINS] = ["k_max[0]", "k_max[1]", "k_max[2]", "k_max[3]", "k_max[4]"];

impl<T: Real> Validate for TuningGains<T> {
    /// `k4`, `k_min`, `horizon`, `tolerance` finite and > 0; `k_max[i] > k_min[i]`; `rate`,
    /// `leak` ≥ 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("k4[0]", self.k4[0], report);
        check_positive("k4[1]", self.k4[1], report);
        for i in 0..N_GAINS {
            check_positive(K_MIN_KEYS[i], self.k_min[i], report);
            let (lo, hi) = (self.k_min[i], self.k_max[i]);
            if !(hi.is_finite() && (!lo.is_finite() || hi > lo)) {
                report(Violation { key: K_MAX_KEYS[i], value: hi.to_f64(), expected: "a finite number > k_min of the same gain" });
            }
        }
        check_non_negative("rate", self.rate, report);
        check_non_negative("leak", self.leak, report);
        check_positive("horizon", self.horizon, report);
        check_positive("tolerance", self.tolerance, report);
    }
}

/// The identifier's settings (`[controller.params.identifier]`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct IdentifierGains<T: Real = f64> {
    /// `μ`, the normalised-LMS step (dimensionless, in (0, 2); 0 freezes the model at the
    /// nominal one). Default 0.01 (the residual follows a change within ~100 periods).
    pub rate: T,
    /// Clip of each component of the acceleration error used in a step, m/s² (and rad/s²).
    /// Default 5.
    pub clip: T,
    /// The filtered prediction error `ε̄` (m/s², as a norm over both components) at which the
    /// gains adapt at half rate. Default 0.1.
    pub trust: T,
    /// Bound on every learnt weight `|Ŵ_ij|`, m/s² (rad/s²). Default 20.
    pub w_max: T,
    /// Input scales `(s_v m/s, s_ω rad/s, s_τ N·m)`. Default `[1, 2, 2]`.
    pub scale: [T; 3],
    /// Seed of the fixed hidden weights `V̂`. Default 7.
    pub seed: u64,
}

impl<T: Real> Default for IdentifierGains<T> {
    fn default() -> Self {
        Self {
            rate: T::of(0.01),
            clip: T::of(5.0),
            trust: T::of(0.1),
            w_max: T::of(20.0),
            scale: [T::one(), T::of(2.0), T::of(2.0)],
            seed: 7,
        }
    }
}

impl<T: Real> Validate for IdentifierGains<T> {
    /// `rate` in [0, 2); `clip`, `trust`, `w_max` and every scale finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        if !(self.rate.is_finite() && self.rate >= T::zero() && self.rate < T::of(2.0)) {
            report(Violation { key: "rate", value: self.rate.to_f64(), expected: "a number in [0, 2)" });
        }
        check_positive("clip", self.clip, report);
        check_positive("trust", self.trust, report);
        check_positive("w_max", self.w_max, report);
        check_positive("scale[0]", self.scale[0], report);
        check_positive("scale[1]", self.scale[1], report);
        check_positive("scale[2]", self.scale[2], report);
    }
}

/// The NN direct model (identifier) of the module docs: the nominal model plus a learnt
/// residual on fixed random features.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectModel<T: Real = f64> {
    /// The nominal model (M̂, V̂(ω), F̂, B̄).
    pub model: RobotParams<T>,
    /// Settings.
    pub gains: IdentifierGains<T>,
    /// Fixed hidden weights `V̂` (by hidden unit, inputs `(1, v, ω, τ_R, τ_L)` scaled).
    v: [[T; ID_INPUTS]; ID_HIDDEN],
    /// Learnt output weights `Ŵ`: row 0 the bias unit, row `j + 1` hidden unit `j`.
    w: [[T; 2]; ID_HIDDEN + 1],
}

/// What the direct model says at one `(ν, τ)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Prediction<T: Real = f64> {
    /// `ν̇̂`, (m/s², rad/s²).
    pub acceleration: Vector2<T>,
    /// `J = ∂ν̇̂/∂τ`, `jacobian[o][i]` = output `o` (v̇, ω̇) by wheel `i` (R, L), 1/(kg·m), 1/(kg·m²).
    pub jacobian: [[T; 2]; 2],
    /// The hidden layer's outputs `h` (bias unit first), for the learning step.
    pub features: [T; ID_HIDDEN + 1],
}

impl<T: Real> DirectModel<T> {
    /// The identifier with `Ŵ = 0` (the nominal model) and `V̂` drawn from `gains.seed`.
    pub fn new(model: RobotParams<T>, gains: IdentifierGains<T>) -> Self {
        let mut g = SplitMix64::new(gains.seed);
        let mut v = [[T::zero(); ID_INPUTS]; ID_HIDDEN];
        for row in v.iter_mut() {
            for x in row.iter_mut() {
                *x = T::of(g.uniform_in(-1.0, 1.0));
            }
        }
        Self { model, gains, v, w: [[T::zero(); 2]; ID_HIDDEN + 1] }
    }

    /// Back to `Ŵ = 0`.
    pub fn reset(&mut self) {
        self.w = [[T::zero(); 2]; ID_HIDDEN + 1];
    }

    /// `‖Ŵ‖_F`, m/s².
    pub fn weight_norm(&self) -> T {
        real::sqrt(self.w.iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum::<T>())
    }

    /// The prediction and its Jacobian at `(ν, τ)`.
    pub fn predict(&self, nu: Vector2<T>, tau: Vector2<T>) -> Prediction<T> {
        let s = &self.gains.scale;
        let x = [T::one(), nu[0] / s[0], nu[1] / s[1], tau[0] / s[2], tau[1] / s[2]];
        let p = &self.model;
        let m = p.m_bar();
        let (r, l) = (p.wheel_radius, p.half_track);
        let mut acc = crate::dynamics::acceleration(p, nu, tau, Vector2::zeros());
        let mut jac = [[T::one() / (r * m[0]), T::one() / (r * m[0])], [l / (r * m[1]), -l / (r * m[1])]];
        let mut features = [T::one(); ID_HIDDEN + 1];
        for o in 0..2 {
            acc[o] += self.w[0][o];
        }
        for (j, vj) in self.v.iter().enumerate() {
            let z = vj.iter().zip(&x).map(|(a, b)| *a * *b).sum::<T>();
            let hj = real::tanh(z);
            features[j + 1] = hj;
            let d = T::one() - hj * hj;
            for o in 0..2 {
                let wo = self.w[j + 1][o];
                acc[o] += wo * hj;
                jac[o][0] += wo * d * vj[3] / s[2];
                jac[o][1] += wo * d * vj[4] / s[2];
            }
        }
        Prediction { acceleration: acc, jacobian: jac, features }
    }

    /// One normalised-LMS step on the acceleration error `err = a − ν̇̂` of a prediction whose
    /// features were `features`: `Ŵ ← clamp(Ŵ + μ h clip(ε)ᵀ/(1 + ‖h‖²), ±w_max)`.
    pub fn learn(&mut self, features: &[T; ID_HIDDEN + 1], err: Vector2<T>) {
        let g = &self.gains;
        let norm = T::one() + features.iter().map(|h| *h * *h).sum::<T>();
        let e = [real::clamp(err[0], -g.clip, g.clip), real::clamp(err[1], -g.clip, g.clip)];
        for (row, h) in self.w.iter_mut().zip(features) {
            for o in 0..2 {
                row[o] = real::clamp(row[o] + g.rate * *h * e[o] / norm, -g.w_max, g.w_max);
            }
        }
    }
}

/// The signals of [`NnGainTuning`], in the order of its `read_signals`.
pub const GAIN_TUNING_SIGNALS: [Signal; 10] = [
    Signal { name: "gt_kx_1ps", unit: "1/s", description: "adapted k_x" },
    Signal { name: "gt_ky_1pm2", unit: "1/m²", description: "adapted k_y" },
    Signal { name: "gt_ktheta_1pm", unit: "1/m", description: "adapted k_θ" },
    Signal { name: "gt_k4v_1ps", unit: "1/s", description: "adapted k₄ᵥ" },
    Signal { name: "gt_k4w_1ps", unit: "1/s", description: "adapted k₄ω" },
    Signal { name: "id_err_v_mps2", unit: "m/s²", description: "identifier's prediction error of v̇" },
    Signal { name: "id_err_w_radps2", unit: "rad/s²", description: "identifier's prediction error of ω̇" },
    Signal { name: "id_trust_1", unit: "1", description: "c = 1/(1 + (ε̄/trust)²), the adaptation's scale" },
    Signal { name: "gt_v1_m2", unit: "m²", description: "V₁ with the initial k_y (the cost, now)" },
    Signal { name: "id_w_norm", unit: "m/s²", description: "‖Ŵ‖_F of the identifier" },
];

/// What is kept from one tick for the identifier's step at the next.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Last<T: Real> {
    nu: Vector2<T>,
    tau: Vector2<T>,
    prediction: Prediction<T>,
}

/// The tuner shared by [`NnGainTuning`] and [`NnGainTuned`]: the identifier and the gains'
/// normalised gradient step (module docs), without the torque layer.
#[derive(Clone, Debug, PartialEq)]
pub struct GainTuner<T: Real = f64> {
    /// How the gains adapt.
    pub tuning: TuningGains<T>,
    /// The nominal model (the identifier's prior, `∂τ/∂u = B̄⁻¹M̂`).
    pub model: RobotParams<T>,
    identifier: DirectModel<T>,
    k0: [T; N_GAINS],
    k: [T; N_GAINS],
    last: Option<Last<T>>,
    err: Vector2<T>,
    err_filtered: T,
    trust: T,
    v1: T,
}

/// What [`GainTuner::adapt`] computed that the torque layer reuses.
#[derive(Clone, Copy, Debug)]
pub struct Adapted<T: Real> {
    /// The tracking error (S-18).
    pub error: TrackingError<T>,
    /// `(sin e_θ, cos e_θ)`.
    pub sincos: (T, T),
    /// Its rate (S-20) at the measured velocity.
    pub rate: TrackingError<T>,
    /// The gains before this tick's step.
    pub before: [T; N_GAINS],
}

impl<T: Real> GainTuner<T> {
    /// A tuner starting from `k0 = (k_x, k_y, k_θ, k₄ᵥ, k₄ω)`. `Err` (in words) when `k0` lies
    /// outside the box `[k_min, k_max]`.
    pub fn new(
        k0: [T; N_GAINS],
        tuning: TuningGains<T>,
        identifier: IdentifierGains<T>,
        model: RobotParams<T>,
    ) -> Result<Self, &'static str> {
        if (0..N_GAINS).any(|i| !(k0[i] >= tuning.k_min[i] && k0[i] <= tuning.k_max[i])) {
            return Err("the initial gains (kinematic.kx, ky, ktheta, tuning.k4) must lie in [tuning.k_min, tuning.k_max]");
        }
        Ok(Self {
            tuning,
            model,
            identifier: DirectModel::new(model, identifier),
            k0,
            k: k0,
            last: None,
            err: Vector2::zeros(),
            err_filtered: T::zero(),
            trust: T::one(),
            v1: T::zero(),
        })
    }

    /// The current gains `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)`.
    pub fn gains(&self) -> [T; N_GAINS] {
        self.k
    }

    /// The identifier.
    pub fn identifier(&self) -> &DirectModel<T> {
        &self.identifier
    }

    /// The identifier's trust `c` (1: good; → 0 while its prediction error is large).
    pub fn trust(&self) -> T {
        self.trust
    }

    /// The last prediction error `ε`, (m/s², rad/s²).
    pub fn prediction_error(&self) -> Vector2<T> {
        self.err
    }

    /// `V₁` with the initial `k_y` at this tick's error, m².
    pub fn v1(&self) -> T {
        self.v1
    }

    /// Back to the initial gains and the nominal model.
    pub fn reset(&mut self) {
        self.identifier.reset();
        self.k = self.k0;
        self.last = None;
        self.err = Vector2::zeros();
        self.err_filtered = T::zero();
        self.trust = T::one();
        self.v1 = T::zero();
    }

    /// Steps 1–2 of a tick: the identifier learns from the last period's prediction, then the
    /// gains take one normalised gradient step. `k4` is the velocity loop's bandwidth (1/s)
    /// through which the command acts: the tuner's own `k₄` for computed torque, `K_v/M̂` for
    /// the NN controller. `gains` is how many of `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)` adapt (5, or 3
    /// to leave the velocity loop alone).
    pub fn adapt(&mut self, input: &ControlInput<T>, k4: Vector2<T>, gains: usize) -> Adapted<T> {
        let dt = input.dt;
        let nu = input.nu;
        let r = &input.reference;
        let jac = match self.last {
            Some(last) => {
                let a = (nu - last.nu) / dt;
                self.err = a - last.prediction.acceleration;
                self.identifier.learn(&last.prediction.features, self.err);
                let g = &self.identifier.gains;
                let clipped = Vector2::new(real::clamp(self.err[0], -g.clip, g.clip), real::clamp(self.err[1], -g.clip, g.clip));
                let alpha = real::clamp(dt / T::of(ERROR_FILTER_S), T::zero(), T::one());
                self.err_filtered += alpha * (clipped.norm() - self.err_filtered);
                let q = self.err_filtered / g.trust;
                self.trust = T::one() / (T::one() + q * q);
                last.prediction.jacobian
            }
            None => self.identifier.predict(nu, Vector2::zeros()).jacobian,
        };
        // One sine and cosine of each angle per tick (on the M4F, libm's f32 sin/cos work in
        // f64 software and dominate the step).
        let e = TrackingError::between(&input.pose, &r.pose);
        let sc = real::sincos(e.theta);
        let (s, c) = sc;
        let ed = KinematicLaw::error_rate_with(&e, sc, nu, r);
        let ky0 = self.k0[1];
        self.v1 = T::of(0.5) * (e.x * e.x + e.y * e.y) + (T::one() - c) / ky0;
        let tg = &self.tuning;
        let hp = tg.horizon;
        let eh = TrackingError { x: e.x + hp * ed.x, y: e.y + hp * ed.y, theta: e.theta + hp * ed.theta };
        let (sh, ch) = real::sincos(eh.theta);
        let cost = T::of(0.5) * (eh.x * eh.x + eh.y * eh.y) + (T::one() - ch) / ky0;
        let grad_e = [eh.x, eh.y, sh / ky0];
        // ∇J_cᵀ D (a row over (v, ω)), D = ∂ė/∂ν.
        let gd = Vector2::new(-grad_e[0], grad_e[0] * e.y - grad_e[1] * e.x - grad_e[2]);
        // · h_p² J B̄⁻¹ M̂: q = h_p² (gdᵀ J) B̄⁻¹ diag(M̂).
        let gj = Vector2::new(gd[0] * jac[0][0] + gd[1] * jac[1][0], gd[0] * jac[0][1] + gd[1] * jac[1][1]);
        let m = self.model.m_bar();
        // (B̄⁻¹)ᵀ applied to a row over wheels: B̄⁻¹ = (r/2)[[1, 1/L], [1, −1/L]].
        let rr = self.model.wheel_radius * T::of(0.5);
        let l = self.model.half_track;
        let q = Vector2::new(rr * (gj[0] + gj[1]) * m[0], rr * (gj[0] - gj[1]) / l * m[1]) * (hp * hp);
        let e_c_old = Vector2::new(r.v * c + self.k[0] * e.x, r.omega + self.k[1] * r.v * e.y + self.k[2] * r.v * s) - nu;
        let du = du_dk(k4, &e, sc, &ed, e_c_old, r);
        let j0 = T::of(0.5) * tg.tolerance * tg.tolerance;
        let fade = cost / (cost + j0);
        // ‖∇J_c‖ over the error, and ‖φ_j‖ = ‖K_j · (∂ê/∂u) ∂u/∂K_j‖ through the same chain,
        // so that g_j/(‖∇J_c‖‖φ_j‖) is the cosine between the gradient and gain j's effect.
        let grad_norm = real::sqrt(grad_e[0] * grad_e[0] + grad_e[1] * grad_e[1] + grad_e[2] * grad_e[2] * ky0);
        let before = self.k;
        for (i, du_i) in du.iter().enumerate().take(gains.min(N_GAINS)) {
            let g = self.k[i] * q.dot(du_i);
            let phi = self.k[i] * sensitivity_norm(&jac, &e, &self.model, hp, *du_i, ky0);
            let cosine = if grad_norm * phi > T::zero() { g / (grad_norm * phi) } else { T::zero() };
            let step = -tg.rate * dt * self.trust * fade * real::clamp(cosine, -T::one(), T::one())
                - tg.leak * dt * (self.k[i] - self.k0[i]) / self.k0[i];
            let next = self.k[i] * (T::one() + step);
            // A non-finite step (a non-finite measurement) keeps the gain; the torque layer
            // then reports the fault.
            if next.is_finite() {
                self.k[i] = real::clamp(next, tg.k_min[i], tg.k_max[i]);
            }
        }
        Adapted { error: e, sincos: sc, rate: ed, before }
    }

    /// Step 4: the identifier's prediction for the next period from the torque `tau` held
    /// over it (a non-finite `tau` forgets the period: the next tick learns nothing).
    pub fn record(&mut self, nu: Vector2<T>, tau: Vector2<T>) {
        self.last = if tau[0].is_finite() && tau[1].is_finite() {
            Some(Last { nu, tau, prediction: self.identifier.predict(nu, tau) })
        } else {
            None
        };
    }
}

/// Computed torque whose gains adapt online through the NN direct model (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct NnGainTuning<T: Real = f64> {
    /// The gains, the identifier and the nominal model (the computed-torque layer's and the
    /// identifier's prior).
    tuner: GainTuner<T>,
    v_c: Vector2<T>,
    fault: Option<&'static str>,
}

impl<T: Real> NnGainTuning<T> {
    /// A controller starting from `law`'s gains and `tuning.k4`. `Err` (in words) when those
    /// lie outside the box `[k_min, k_max]`.
    pub fn new(
        law: KinematicLaw<T>,
        tuning: TuningGains<T>,
        identifier: IdentifierGains<T>,
        model: RobotParams<T>,
    ) -> Result<Self, &'static str> {
        let k0 = [law.kx, law.ky, law.ktheta, tuning.k4[0], tuning.k4[1]];
        Ok(Self { tuner: GainTuner::new(k0, tuning, identifier, model)?, v_c: Vector2::zeros(), fault: None })
    }

    /// The current gains `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)`.
    pub fn gains(&self) -> [T; N_GAINS] {
        self.tuner.k
    }

    /// The tuner (identifier, gains, trust).
    pub fn tuner(&self) -> &GainTuner<T> {
        &self.tuner
    }
}

/// `∂u/∂K_j` for the five gains, `u = v̇_c + K₄(v_c − ν)` of computed torque with Kanayama's
/// law (S-19, S-30): from `v_c = (v_r cos e_θ + k_x e_x, ω_r + k_y v_r e_y + k_θ v_r sin e_θ)`
/// and its derivative (kinematic.rs), at error `e` (with `(sin e_θ, cos e_θ)`), its rate `ed`,
/// velocity error `e_c`, with the velocity loop's bandwidth `k4` (1/s).
#[inline]
fn du_dk<T: Real>(
    k4: Vector2<T>,
    e: &TrackingError<T>,
    (s, c): (T, T),
    ed: &TrackingError<T>,
    e_c: Vector2<T>,
    r: &crate::reference::RefPoint<T>,
) -> [Vector2<T>; N_GAINS] {
    let z = T::zero();
    [
        Vector2::new(ed.x + k4[0] * e.x, z),
        Vector2::new(z, r.v_dot * e.y + r.v * ed.y + k4[1] * r.v * e.y),
        Vector2::new(z, r.v_dot * s + r.v * c * ed.theta + k4[1] * r.v * s),
        Vector2::new(e_c[0], z),
        Vector2::new(z, e_c[1]),
    ]
}

/// `‖φ‖` of the error change `φ = h_p² D J B̄⁻¹M̂ δu` caused by an input change `δu`, in the
/// metric of the cost (`e_θ` weighted by `1/K_y⁰`, as in `V₁`), m.
#[inline]
fn sensitivity_norm<T: Real>(jac: &[[T; 2]; 2], e: &TrackingError<T>, model: &RobotParams<T>, hp: T, du: Vector2<T>, ky0: T) -> T {
    let m = model.m_bar();
    let tau = model.b_bar_inv(Vector2::new(m[0] * du[0], m[1] * du[1]));
    let dnu = Vector2::new(jac[0][0] * tau[0] + jac[0][1] * tau[1], jac[1][0] * tau[0] + jac[1][1] * tau[1]) * (hp * hp);
    let d = [-dnu[0] + e.y * dnu[1], -e.x * dnu[1], -dnu[1]];
    real::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] / ky0)
}

impl<T: Real> Controller<T> for NnGainTuning<T> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let (dt, nu, r) = (input.dt, input.nu, &input.reference);
        // 1–2. The identifier and the gains.
        let k4 = Vector2::new(self.tuner.k[3], self.tuner.k[4]);
        let a = self.tuner.adapt(input, k4, N_GAINS);
        let (e, sc, ed, k_old) = (a.error, a.sincos, a.rate, a.before);
        let k = self.tuner.k;
        // 3. Computed torque at the new gains; v̇_c includes K̇ ∂v_c/∂K.
        let law = KinematicLaw { kx: k[0], ky: k[1], ktheta: k[2] };
        let (v_c, v_c_dot) = law.command(&e, sc, &ed, r);
        let kdot = |i: usize| (k[i] - k_old[i]) / dt;
        let v_c_dot = v_c_dot + Vector2::new(kdot(0) * e.x, kdot(1) * r.v * e.y + kdot(2) * r.v * sc.0);
        let k4 = Vector2::new(k[3], k[4]);
        let u = v_c_dot + k4.component_mul(&(v_c - nu));
        let tau = crate::dynamics::computed_torque(&self.tuner.model, nu, u);
        self.v_c = v_c;
        // 4. The identifier's prediction for the next period.
        self.tuner.record(nu, tau);
        self.fault = if tau[0].is_finite() && tau[1].is_finite() {
            None
        } else {
            Some("nn_gain_tuning: non-finite torque (non-finite measurement or reference)")
        };
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.tuner.reset();
        self.v_c = Vector2::zeros();
        self.fault = None;
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &GAIN_TUNING_SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        let t = &self.tuner;
        out[..N_GAINS].copy_from_slice(&t.k);
        out[5] = t.err[0];
        out[6] = t.err[1];
        out[7] = t.trust;
        out[8] = t.v1;
        out[9] = t.identifier.weight_norm();
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

/// The signals of [`NnGainTuned`]: the NN's ([`NN_SIGNALS`]), then the three adapted gains, the
/// identifier's prediction errors and its trust.
pub const NN_GAIN_TUNED_SIGNALS: [Signal; 14] = {
    let mut out = [NN_SIGNALS[0]; 14];
    let mut i = 0;
    while i < NN_SIGNALS.len() {
        out[i] = NN_SIGNALS[i];
        i += 1;
    }
    let mut j = 0;
    while j < 3 {
        out[8 + j] = GAIN_TUNING_SIGNALS[j];
        j += 1;
    }
    out[11] = GAIN_TUNING_SIGNALS[5];
    out[12] = GAIN_TUNING_SIGNALS[6];
    out[13] = GAIN_TUNING_SIGNALS[7];
    out
};

/// The seed's NN inverse-model controller (S-34 … S-41) whose kinematic gains `(k_x, k_y, k_θ)`
/// adapt by the same tuner: the question whether tuning the NN's own kinematic law helps it.
///
/// The chain rule is computed torque's with the NN's velocity loop in place of `K₄`: the NN's
/// torque depends on `v_c` through `K_v e_c` and, once trained, through `f̂ ≈ M̄ v̇_c`, so
/// `∂τ̄/∂v_c ≈ K_v` and `∂τ̄/∂v̇_c ≈ M̂`, i.e. `k₄ = K_v/M̂` (diagonal). `K_v` itself and the
/// network's learning are the NN's own and do not adapt. Unlike [`NnGainTuning`], the NN's `v̇_c`
/// leaves out `K̇ ∂v_c/∂K` (it is computed inside the NN from the law, which sees constant gains
/// within a tick).
#[derive(Clone, Debug, PartialEq)]
pub struct NnGainTuned<T: Real = f64, const H: usize = { super::nn::MAX_HIDDEN }> {
    /// The NN controller; its `law` is set to the adapted gains before each step.
    pub nn: NnController<T, H>,
    tuner: GainTuner<T>,
    k4: Vector2<T>,
}

impl<T: Real, const H: usize> NnGainTuned<T, H> {
    /// Tunes `nn`'s kinematic gains from `nn.law`, in `tuning`'s box (its `k4` and the last
    /// two entries of the box are not used), with the nominal `model` as the identifier's prior.
    /// `Err` (in words) when `nn.law` lies outside the box.
    pub fn new(
        nn: NnController<T, H>,
        tuning: TuningGains<T>,
        identifier: IdentifierGains<T>,
        model: RobotParams<T>,
    ) -> Result<Self, &'static str> {
        let m = model.m_bar();
        let k4 = Vector2::new(nn.gains.kv[0] / m[0], nn.gains.kv[1] / m[1]);
        let l = &nn.law;
        // The velocity-loop entries are not adapted: they sit at their own values, in the box.
        let k0 = [l.kx, l.ky, l.ktheta, tuning.k_min[3], tuning.k_min[4]];
        Ok(Self { tuner: GainTuner::new(k0, tuning, identifier, model)?, nn, k4 })
    }

    /// The current kinematic gains `(k_x, k_y, k_θ)`.
    pub fn gains(&self) -> [T; 3] {
        let k = self.tuner.k;
        [k[0], k[1], k[2]]
    }
}

impl<T: Real, const H: usize> Controller<T> for NnGainTuned<T, H> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        self.tuner.adapt(input, self.k4, 3);
        let k = self.tuner.k;
        self.nn.law = KinematicLaw { kx: k[0], ky: k[1], ktheta: k[2] };
        let cmd = self.nn.step(input);
        self.tuner.record(input.nu, cmd.value());
        cmd
    }

    fn reset(&mut self) {
        self.tuner.reset();
        self.nn.reset();
        let k = self.tuner.k;
        self.nn.law = KinematicLaw { kx: k[0], ky: k[1], ktheta: k[2] };
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        self.nn.velocity_command()
    }

    fn signals(&self) -> &[Signal] {
        &NN_GAIN_TUNED_SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        self.nn.read_signals(&mut out[..NN_SIGNALS.len()]);
        let t = &self.tuner;
        out[8..11].copy_from_slice(&t.k[..3]);
        out[11] = t.err[0];
        out[12] = t.err[1];
        out[13] = t.trust;
    }

    fn fault(&self) -> Option<&'static str> {
        self.nn.fault()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::ClosedLoop;
    use crate::kinematics::Pose;
    use crate::params::Friction;
    use crate::reference::{Circle, FigureEight, Line, PreparedLine, Reference};
    use proptest::prelude::*;

    fn nominal() -> RobotParams {
        RobotParams::default()
    }

    /// The study's true robot: 8 kg payload ahead of A and unmodelled friction.
    fn loaded() -> RobotParams {
        RobotParams {
            platform_mass: 25.0,
            com_offset: 0.0788,
            platform_inertia: 0.5811,
            friction: Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 },
            ..Default::default()
        }
    }

    fn controller(law: KinematicLaw, tuning: TuningGains) -> NnGainTuning {
        NnGainTuning::new(law, tuning, IdentifierGains::default(), nominal()).unwrap()
    }

    /// With `Ŵ = 0` the direct model is the nominal forward model, and its Jacobian equals a
    /// central difference of its prediction — also with learnt (nonzero) weights.
    #[test]
    fn direct_model_prior_and_jacobian() {
        let p = RobotParams { friction: Friction { viscous: 0.03, coulomb: 0.1, smoothing: 0.1 }, ..nominal() };
        let mut id = DirectModel::new(p, IdentifierGains { rate: 1.0, ..IdentifierGains::default() });
        let (nu, tau) = (Vector2::new(0.4, -0.7), Vector2::new(0.8, -0.3));
        let a = id.predict(nu, tau).acceleration;
        assert_eq!(a, crate::dynamics::acceleration(&p, nu, tau, Vector2::zeros()));
        let mut g = SplitMix64::new(3);
        for _ in 0..50 {
            let f = id
                .predict(
                    Vector2::new(g.uniform_in(-1.0, 1.0), g.uniform_in(-2.0, 2.0)),
                    Vector2::new(g.uniform_in(-3.0, 3.0), g.uniform_in(-3.0, 3.0)),
                )
                .features;
            id.learn(&f, Vector2::new(g.uniform_in(-4.0, 4.0), g.uniform_in(-4.0, 4.0)));
        }
        assert!(id.weight_norm() > 0.1);
        let pr = id.predict(nu, tau);
        let h = 1e-6;
        for i in 0..2 {
            let mut tp = tau;
            let mut tm = tau;
            tp[i] += h;
            tm[i] -= h;
            let fd = (id.predict(nu, tp).acceleration - id.predict(nu, tm).acceleration) / (2.0 * h);
            for o in 0..2 {
                assert!((fd[o] - pr.jacobian[o][i]).abs() < 1e-6 * (1.0 + fd[o].abs()), "J[{o}][{i}] = {} vs {}", pr.jacobian[o][i], fd[o]);
            }
        }
    }

    /// Online, on a robot heavier than its prior and with unmodelled friction, the prediction
    /// error falls: its mean magnitude over the last second of a 20 s circle is below a quarter
    /// of the first second's, and the learnt Jacobian moves toward the true robot's `M̄⁻¹B̄`.
    #[test]
    fn identifier_learns_the_true_robot() {
        let truth = loaded();
        let mut l = ClosedLoop::new(
            truth,
            crate::test_support::circle(),
            controller(KinematicLaw::default(), TuningGains::default()),
            Pose::new(0.0, -2.0, 0.0),
            Vector2::zeros(),
            1e-3,
            1,
        );
        let (mut first, mut last) = (0.0, 0.0);
        for k in 0..20_000 {
            l.tick().unwrap();
            let e = l.controller.tuner.err.norm();
            if (1..1000).contains(&k) {
                first += e;
            } else if k >= 19_000 {
                last += e;
            }
        }
        assert!(last < 0.25 * first, "mean |ε| first second {} last second {}", first / 999.0, last / 1000.0);
        let jac = l.controller.tuner.last.unwrap().prediction.jacobian;
        let true_j00 = 1.0 / (truth.wheel_radius * truth.m_bar()[0]);
        let prior_j00 = 1.0 / (nominal().wheel_radius * nominal().m_bar()[0]);
        assert!((jac[0][0] - true_j00).abs() < 0.5 * (prior_j00 - true_j00).abs(), "J00 {} true {true_j00} prior {prior_j00}", jac[0][0]);
    }

    /// `∂u/∂K` (du_dk) equals a central difference of computed torque's `u = v̇_c + K₄(v_c − ν)`
    /// in each gain.
    #[test]
    fn du_dk_matches_finite_differences() {
        let r = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.3 }.eval(1.3);
        let pose = Pose::new(r.pose.x - 0.2, r.pose.y + 0.1, r.pose.theta + 0.4);
        let nu = Vector2::new(0.3, -0.2);
        let u = |k: &[f64; N_GAINS]| {
            let out = KinematicLaw { kx: k[0], ky: k[1], ktheta: k[2] }.evaluate(&pose, nu, &r);
            out.v_c_dot + Vector2::new(k[3], k[4]).component_mul(&(out.v_c - nu))
        };
        let k = [2.0, 16.0, 8.0, 10.0, 12.0];
        let e = TrackingError::between(&pose, &r.pose);
        let ed = KinematicLaw::error_rate(&e, nu, &r);
        let out = KinematicLaw { kx: k[0], ky: k[1], ktheta: k[2] }.evaluate(&pose, nu, &r);
        let an = du_dk(Vector2::new(k[3], k[4]), &e, libm::sincos(e.theta), &ed, out.v_c - nu, &r);
        for j in 0..N_GAINS {
            let h = 1e-6 * k[j];
            let (mut kp, mut km) = (k, k);
            kp[j] += h;
            km[j] -= h;
            let fd = (u(&kp) - u(&km)) / (2.0 * h);
            assert!((fd - an[j]).norm() < 1e-6 * (1.0 + fd.norm()), "gain {j}: {fd:?} vs {:?}", an[j]);
        }
    }

    /// Poor default gains move: with `k_x`, `K₄` a quarter of computed torque's on the loaded
    /// robot, the gradient raises them (by more than 30 % within 10 s), and the tracking error
    /// at 10 s is below the fixed poor gains' error.
    #[test]
    fn poor_gains_rise_and_help() {
        let law = KinematicLaw { kx: 0.5, ky: 16.0, ktheta: 8.0 };
        let tuning = TuningGains { k4: [4.0, 4.0], ..TuningGains::default() };
        let fixed = TuningGains { rate: 0.0, ..tuning };
        let run = |t: TuningGains| {
            let mut l = ClosedLoop::new(
                loaded(),
                crate::test_support::circle(),
                controller(law, t),
                Pose::new(0.3, -2.3, 0.3),
                Vector2::zeros(),
                1e-3,
                1,
            );
            for _ in 0..10_000 {
                l.tick().unwrap();
            }
            (l.controller.gains(), l.rms_position_error())
        };
        let (k, rms) = run(tuning);
        let (k_fixed, rms_fixed) = run(fixed);
        assert_eq!(k_fixed, [0.5, 16.0, 8.0, 4.0, 4.0]);
        assert!(k[0] > 1.3 * 0.5 && k[3] > 1.3 * 4.0, "gains after 10 s: {k:?}");
        assert!(rms < rms_fixed, "RMS tuned {rms} vs fixed {rms_fixed}");
    }

    /// A poor identifier does not run the gains away. The first seconds (a start 0.4 m off
    /// the reference, the prior 8 kg light): with the default or no learning the trust falls
    /// while the prediction error is large (a fast identifier is good within a fraction of a
    /// second). A payload of 20 kg added at 5 s, with the identifier frozen at its prior (rate 0,
    /// a model that stays wrong) or learning fast (rate 0.5): the gains stay in the box at every
    /// tick and the loop ends on the reference.
    #[test]
    fn poor_identifier_keeps_the_gains_bounded() {
        for rate in [0.0, 0.01, 0.5] {
            let ident = IdentifierGains { rate, ..IdentifierGains::default() };
            let c = NnGainTuning::new(KinematicLaw::default(), TuningGains::default(), ident, nominal()).unwrap();
            let mut l = ClosedLoop::new(loaded(), crate::test_support::circle(), c, Pose::new(0.3, -2.3, 0.3), Vector2::zeros(), 1e-3, 1);
            let mut min_trust: f64 = 1.0;
            for k in 0..30_000 {
                if k == 5000 {
                    l.robot = RobotParams { platform_mass: 45.0, com_offset: 0.12, platform_inertia: 0.9, ..loaded() };
                }
                l.tick().unwrap();
                let g = l.controller.gains();
                let t = &l.controller.tuner.tuning;
                assert!((0..N_GAINS).all(|i| g[i] >= t.k_min[i] && g[i] <= t.k_max[i]), "rate {rate}: {g:?}");
                if k < 3000 {
                    min_trust = min_trust.min(l.controller.tuner.trust);
                }
            }
            // A fast identifier is good within a fraction of a second; the others are not.
            assert!(rate > 0.1 || min_trust < 0.7, "rate {rate}: the trust never fell in the first seconds: {min_trust}");
            assert!(l.position_error() < 0.05, "rate {rate}: final error {}", l.position_error());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Over random references (lines, circles of either direction, figure-eights), starts
        /// and payload steps, every gain stays in its box at every tick, the loop never faults,
        /// and the final position error is small (the closed loop converges).
        #[test]
        fn gains_never_leave_the_box(
            kind in 0..3u8, radius in 1.0..5.0f64, speed in 0.2..0.8f64, clockwise in any::<bool>(),
            dx in -0.5..0.5f64, dy in -0.5..0.5f64, dth in -1.0..1.0f64,
            payload in 0.0..15.0f64, at in 1.0..15.0f64,
        ) {
            let line = PreparedLine::new(Line { start: [0.0, 0.0], heading: 0.3, speed });
            let circle = Circle { centre: [0.0, 0.0], radius, speed, start_angle: 0.0, clockwise };
            let eight = FigureEight { centre: [0.0, 0.0], amplitude: radius, frequency: speed / radius / 1.5 };
            let reference: &dyn Reference = match kind { 0 => &line, 1 => &circle, _ => &eight };
            let r0 = reference.eval(0.0).pose;
            let c = controller(KinematicLaw::default(), TuningGains::default());
            let mut l = ClosedLoop::new(nominal(), reference, c, Pose::new(r0.x + dx, r0.y + dy, r0.theta + dth), Vector2::zeros(), 1e-3, 1);
            for k in 0..20_000 {
                if k == (at * 1000.0) as usize {
                    let p = nominal();
                    let m = p.platform_mass + payload;
                    l.robot = RobotParams { platform_mass: m, com_offset: (p.platform_mass * p.com_offset + payload * 0.14) / m, ..p };
                }
                prop_assert!(l.tick().is_ok());
                let g = l.controller.gains();
                let t = &l.controller.tuner.tuning;
                prop_assert!((0..N_GAINS).all(|i| g[i] >= t.k_min[i] && g[i] <= t.k_max[i]), "{:?}", g);
            }
            prop_assert!(l.position_error() < 0.05, "final error {}", l.position_error());
        }
    }

    /// The NN wrapper changes nothing but the gains: with the tuner frozen (`rate = leak = 0`) it
    /// is the seed's NN to the bit; tuning, its gains move, stay in the box, and the loop ends on
    /// the reference.
    #[test]
    fn nn_gain_tuned_is_the_nn_when_frozen() {
        use crate::control::nn::{NnController, NnGains, NnWeights};
        let nn = || NnController::<f64, 10>::new(KinematicLaw::default(), NnGains::default(), nominal(), NnWeights::random(10, 1.0, 3));
        let frozen = TuningGains { rate: 0.0, leak: 0.0, ..TuningGains::default() };
        let start = Pose::new(0.2, -2.2, 0.3);
        let a: std::vec::Vec<[f64; 9]> = crate::test_support::circle_rows(loaded(), nn(), start, Vector2::zeros(), |_, _, _| {});
        let tuned = NnGainTuned::new(nn(), frozen, IdentifierGains::default(), nominal()).unwrap();
        let b: std::vec::Vec<[f64; 9]> = crate::test_support::circle_rows(loaded(), tuned, start, Vector2::zeros(), |_, _, _| {});
        assert_eq!(a, b);
        let tuned = NnGainTuned::new(nn(), TuningGains::default(), IdentifierGains::default(), nominal()).unwrap();
        let mut l = ClosedLoop::new(loaded(), crate::test_support::circle(), tuned, start, Vector2::zeros(), 1e-3, 1);
        for _ in 0..20_000 {
            l.tick().unwrap();
            let g = l.controller.gains();
            let t = TuningGains::<f64>::default();
            assert!((0..3).all(|i| g[i] >= t.k_min[i] && g[i] <= t.k_max[i]), "{g:?}");
        }
        assert_ne!(l.controller.gains(), [2.0, 16.0, 8.0]);
        assert!(l.position_error() < 0.05, "final error {}", l.position_error());
    }

    /// The f32 instance follows the f64 one on the loaded robot's circle (the firmware's type).
    #[test]
    fn f32_follows_f64() {
        let c64 = controller(KinematicLaw::default(), TuningGains::default());
        let c32: NnGainTuning<f32> =
            NnGainTuning::new(KinematicLaw::default(), TuningGains::default(), IdentifierGains::default(), RobotParams::default()).unwrap();
        let start = Pose::new(0.1, -2.1, 0.2);
        let a: std::vec::Vec<[f64; 12]> = crate::test_support::circle_rows(loaded(), c64, start, Vector2::zeros(), |_, _, _| {});
        let truth32 = RobotParams::<f32> {
            platform_mass: 25.0,
            com_offset: 0.0788,
            platform_inertia: 0.5811,
            friction: Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 },
            ..Default::default()
        };
        let b: std::vec::Vec<[f64; 12]> =
            crate::test_support::circle_rows(truth32, c32, Pose::new(0.1, -2.1, 0.2), Vector2::zeros(), |_, _, _| {});
        let (d, col) = crate::test_support::worst_deviation(&a, &b, 0..12);
        assert!(d < 1e-2, "worst relative deviation {d} in column {col}");
    }
}
