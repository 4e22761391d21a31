//! Adaptive backstepping computed torque (Fukao, Nakagawa & Adachi 2000, "Adaptive tracking
//! control of a nonholonomic mobile robot", IEEE Trans. Robotics and Automation 16(5); the
//! regressor form and the adaptation law of Slotine & Li 1987, "On the adaptive control of
//! robot manipulators", Int. J. Robotics Research 6(3)).
//!
//! **Linear parametrisation.** The reduced dynamics (§4) `M̄ ν̇ + V̄(ω) ν + F̄(ν) = B̄ τ`, with
//! `M̄ = diag(M₁₁, M₂₂)`, `V̄(ω) w = (−m_c d ω w₂, m_c d ω w₁)` and
//! `F̄ = B̄ τ_f(φ̇_R, φ̇_L)`, `τ_f(φ̇) = b φ̇ + c tanh(φ̇/ε)`, are linear in
//! `θ = (M₁₁ kg, M₂₂ kg·m², m_c d kg·m, b N·m·s/rad, c N·m)` once the geometry (`r`, `L`) and
//! the Coulomb smoothing `ε` are known: for any `w`, `a`,
//! `M̄ a + V̄(ω) w + F̄(ν) = Y(ν, w, a) θ` with ([`regressor`])
//!
//! ```text
//! Y = [ a₁  0   −ω w₂   (φ̇_R + φ̇_L)/r     (t_R + t_L)/r    ]     t_i = tanh(φ̇_i/ε),
//!     [ 0   a₂   ω w₁   L(φ̇_R − φ̇_L)/r    L(t_R − t_L)/r   ]     φ̇ = ((v + Lω)/r, (v − Lω)/r).
//! ```
//!
//! **Law.** Kanayama's kinematic law (S-19, S-20) gives `v_c`, `v̇_c` and `e_c = v_c − ν`; then
//!
//! - `τ̄ = Y(ν, v_c, v̇_c) θ̂ + K e_c + k_V (e_x, sin e_θ / K_y)`, `τ = B̄⁻¹ τ̄`,
//! - `θ̂̇ = Proj(Γ Yᵀ e_c)`, `Γ = diag(γ₁ … γ₅) > 0`, projection onto a box
//!   `θ_min ≤ θ̂ ≤ θ_max` that holds the true `θ`,
//!
//! with the velocity-loop damping `K = diag(k₄ᵥ M̂₁₁(0), k₄ω M̂₂₂(0))` (constant: the gain `k₄` in
//! 1/s scaled by the nominal inertias, so it means what computed torque's `K₄` means) and the
//! backstepping cross term weighted by `k_V` (N/m).
//!
//! **Lyapunov function.** With `θ̃ = θ̂ − θ`,
//! `V = k_V V₁ + ½ e_cᵀ M̄ e_c + ½ θ̃ᵀ Γ⁻¹ θ̃`, `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y`.
//! Along the kinematic error dynamics with `ν = v_c − e_c`,
//! `V̇₁ = −K_x e_x² − (K_θ v_r/K_y) sin² e_θ + e_x e_c,v + sin e_θ e_c,ω / K_y`; the dynamics give
//! `M̄ ė_c = Y(ν, v_c, v̇_c) θ − V̄(ω) e_c − τ̄ = −Y θ̃ − V̄(ω) e_c − K e_c − k_V (e_x, sin e_θ/K_y)`.
//! `V̄(ω)` is skew-symmetric, so `e_cᵀ V̄ e_c = 0`, and
//! `V̇ = −k_V K_x e_x² − k_V (K_θ v_r/K_y) sin² e_θ − e_cᵀ K e_c + θ̃ᵀ (Γ⁻¹ θ̂̇ − Yᵀ e_c)`.
//! Without projection the last term vanishes; with it, it is `≤ 0` (standard parameter
//! projection: a component is stopped only at a bound while its update points outward, where
//! `θ̃_i` has the sign of that update). So `V̇ ≤ 0` for `v_r ≥ 0`: `e`, `e_c`, `θ̂` bounded, and
//! (Barbalat) `e_x, e_c → 0`, and `e_y, e_θ → 0` when `v_r` does not vanish. The parameter
//! error itself converges to zero only under persistent excitation of `Y` (a curved, speed-
//! varying reference such as the figure-eight).
//!
//! **Discretisation** (§8): `v̇_c` is the analytic derivative (exact for the measured ν); the
//! estimate advances by forward Euler over `T_c` with this tick's `Y` and `e_c`, then is clamped
//! to the box — for a diagonal `Γ` the clamp is the `Γ⁻¹`-weighted projection onto the box, which
//! never increases `θ̃ᵀ Γ⁻¹ θ̃` (projection onto a convex set that holds θ is non-expansive).
//! Deviation from Fukao et al.: they also adapt the kinematic level (unknown `r`, `L`); here the
//! geometry is taken as known (as in the seed's NN controller) and only the dynamic parameters
//! are estimated.
//!
//! A non-finite torque (a non-finite measurement) is reported through [`Controller::fault`].

use super::{Command, ControlInput, Controller, KinematicLaw, KinematicOutput, Signal};
use crate::params::{check_non_negative, check_positive, RobotParams, Validate, Violation};
use crate::real::{self, Real};
use nalgebra::Vector2;

/// Number of estimated parameters.
pub const N_THETA: usize = 5;

/// `θ = (M₁₁ kg, M₂₂ kg·m², m_c d kg·m, b N·m·s/rad, c N·m)` of a robot: `M̄` from
/// [`RobotParams::m_bar`], `m_c d` = platform mass × centre-of-mass offset, `b`, `c` its wheel
/// friction.
pub fn theta_of<T: Real>(p: &RobotParams<T>) -> [T; N_THETA] {
    let m = p.m_bar();
    [m[0], m[1], p.platform_mass * p.com_offset, p.friction.viscous, p.friction.coulomb]
}

/// The regressor `Y(ν, w, a)` (2 × 5, rows = force N and yaw torque N·m) with
/// `M̄ a + V̄(ω) w + F̄(ν) = Y θ` (module docs), on the geometry (`r`, `L`) and Coulomb smoothing
/// `ε` of `model`.
#[inline]
pub fn regressor<T: Real>(model: &RobotParams<T>, nu: Vector2<T>, w: Vector2<T>, a: Vector2<T>) -> [[T; N_THETA]; 2] {
    let (r, l) = (model.wheel_radius, model.half_track);
    let omega = nu[1];
    let phi_r = (nu[0] + l * omega) / r;
    let phi_l = (nu[0] - l * omega) / r;
    let eps = model.friction.smoothing;
    let (t_r, t_l) = (real::tanh(phi_r / eps), real::tanh(phi_l / eps));
    [
        [a[0], T::zero(), -omega * w[1], (phi_r + phi_l) / r, (t_r + t_l) / r],
        [T::zero(), a[1], omega * w[0], l * (phi_r - phi_l) / r, l * (t_r - t_l) / r],
    ]
}

/// Gains of adaptive computed torque (`[controller.params.gains]` of
/// `kind = "adaptive_computed_torque"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AdaptiveGains<T: Real = f64> {
    /// `k₄ = (k₄ᵥ, k₄ω)`, 1/s: velocity-loop bandwidth; the damping is
    /// `K = diag(k₄ᵥ M̂₁₁(0), k₄ω M̂₂₂(0))` with the nominal inertias. Default `[10, 10]`.
    pub k4: [T; 2],
    /// `Γ = diag(gamma)`, adaptation gains of `θ̂̇ = Γ Yᵀ e_c`, in `[θ_i]²/J` (kg²/J, (kg·m²)²/J,
    /// (kg·m)²/J, (N·m·s/rad)²/J, (N·m)²/J). Default `[50000, 300, 600, 0.04, 1.2]`: about
    /// `3/R_ii` with `R = mean(Yᵀ K⁻¹ Y)` along the `study_eight` figure-eight, so that every
    /// parameter adapts at a similar rate (the regressor's columns differ by orders of
    /// magnitude: `a₁ ~ 0.1 m/s²` for `M₁₁`, `2v/r² ~ 100` for `b`). Larger gains adapt faster
    /// but swing the estimates harder in transients.
    pub gamma: [T; N_THETA],
    /// Lower bounds `θ_min` of the projection box, same units as θ. Default
    /// `[5, 0.2, −5, 0, 0]`. `θ_min[0]`, `θ_min[1]` must be > 0 (inertias), `θ_min[3..]` ≥ 0.
    pub theta_min: [T; N_THETA],
    /// Upper bounds `θ_max`. Default `[100, 10, 5, 0.5, 1]` (a robot of 5–100 kg with up to
    /// 0.5 N·m·s/rad viscous and 1 N·m Coulomb friction per wheel). The box must hold the true
    /// θ for the Lyapunov argument, and the nominal model's θ (the initial estimate).
    pub theta_max: [T; N_THETA],
    /// `k_V`, N/m: weight of Kanayama's `V₁` in the Lyapunov function and so of the backstepping
    /// cross term `k_V (e_x, sin e_θ/K_y)` in `τ̄`. Default 1 (the mixed-unit `V₂ = V₁ + ½ e_cᵀ M̄
    /// e_c` of the logs). 0 drops the cross term.
    pub cross_weight: T,
}

impl<T: Real> Default for AdaptiveGains<T> {
    fn default() -> Self {
        Self {
            k4: [T::of(10.0), T::of(10.0)],
            gamma: [T::of(50000.0), T::of(300.0), T::of(600.0), T::of(0.04), T::of(1.2)],
            theta_min: [T::of(5.0), T::of(0.2), T::of(-5.0), T::zero(), T::zero()],
            theta_max: [T::of(100.0), T::of(10.0), T::of(5.0), T::of(0.5), T::one()],
            cross_weight: T::one(),
        }
    }
}

const GAMMA_KEYS: [&str; N_THETA] = ["gamma[0]", "gamma[1]", "gamma[2]", "gamma[3]", "gamma[4]"];
const MIN_KEYS: [&str; N_THETA] = ["theta_min[0]", "theta_min[1]", "theta_min[2]", "theta_min[3]", "theta_min[4]"];
const MAX_KEYS: [&str; N_THETA] = ["theta_max[0]", "theta_max[1]", "theta_max[2]", "theta_max[3]", "theta_max[4]"];

impl<T: Real> Validate for AdaptiveGains<T> {
    /// `k4`, `gamma` finite and > 0; the inertia bounds > 0, the friction bounds ≥ 0, the
    /// `m_c d` bounds finite; every `theta_max[i] > theta_min[i]`; `cross_weight` ≥ 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("k4[0]", self.k4[0], report);
        check_positive("k4[1]", self.k4[1], report);
        for (key, g) in GAMMA_KEYS.iter().zip(self.gamma) {
            check_positive(key, g, report);
        }
        for i in 0..N_THETA {
            let lo = self.theta_min[i];
            match i {
                0 | 1 => check_positive(MIN_KEYS[i], lo, report),
                2 => crate::params::check_finite(MIN_KEYS[i], lo, report),
                _ => check_non_negative(MIN_KEYS[i], lo, report),
            }
            let hi = self.theta_max[i];
            if !(hi.is_finite() && (!lo.is_finite() || hi > lo)) {
                report(Violation { key: MAX_KEYS[i], value: hi.to_f64(), expected: "a finite number > theta_min of the same parameter" });
            }
        }
        check_non_negative("cross_weight", self.cross_weight, report);
    }
}

/// The signals of [`AdaptiveComputedTorque`], in the order of its `read_signals`.
pub const ADAPTIVE_SIGNALS: [Signal; 6] = [
    Signal { name: "theta_m11_kg", unit: "kg", description: "estimate of M̄₁₁ = m + 2 I_w/r²" },
    Signal { name: "theta_m22_kgm2", unit: "kg·m²", description: "estimate of M̄₂₂ = I + 2 L² I_w/r²" },
    Signal { name: "theta_mcd_kgm", unit: "kg·m", description: "estimate of m_c d (Coriolis)" },
    Signal { name: "theta_b_nmsprad", unit: "N·m·s/rad", description: "estimate of the viscous friction b per wheel" },
    Signal { name: "theta_c_nm", unit: "N·m", description: "estimate of the Coulomb friction c per wheel" },
    Signal { name: "adct_at_bound_1", unit: "1", description: "how many estimates sit on a bound of the box" },
];

/// Adaptive backstepping computed torque (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveComputedTorque<T: Real = f64> {
    /// The kinematic law.
    pub law: KinematicLaw<T>,
    /// The gains.
    pub gains: AdaptiveGains<T>,
    /// The nominal model: geometry (r, L), Coulomb smoothing ε, and θ̂(0).
    pub model: RobotParams<T>,
    theta0: [T; N_THETA],
    theta: [T; N_THETA],
    theta_used: [T; N_THETA],
    damping: Vector2<T>,
    last: KinematicOutput<T>,
    fault: Option<&'static str>,
}

impl<T: Real> AdaptiveComputedTorque<T> {
    /// A controller with the given law, gains and nominal model; `θ̂(0) = θ(model)`
    /// ([`theta_of`]). `Err` (in words) when that lies outside the box.
    pub fn new(law: KinematicLaw<T>, gains: AdaptiveGains<T>, model: RobotParams<T>) -> Result<Self, &'static str> {
        let theta0 = theta_of(&model);
        if (0..N_THETA).any(|i| !(theta0[i] >= gains.theta_min[i] && theta0[i] <= gains.theta_max[i])) {
            return Err("the nominal model's parameters (the initial estimate) must lie in [theta_min, theta_max]");
        }
        let m = model.m_bar();
        let damping = Vector2::new(gains.k4[0] * m[0], gains.k4[1] * m[1]);
        Ok(Self { law, gains, model, theta0, theta: theta0, theta_used: theta0, damping, last: KinematicOutput::default(), fault: None })
    }

    /// The current estimate `θ̂` (the next step's).
    pub fn theta(&self) -> [T; N_THETA] {
        self.theta
    }

    /// The kinematic law's output at the last step.
    pub fn kinematic(&self) -> &KinematicOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for AdaptiveComputedTorque<T> {
    #[inline]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let g = &self.gains;
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let e_c = k.v_c - input.nu;
        let y = regressor(&self.model, input.nu, k.v_c, k.v_c_dot);
        let th = &self.theta;
        let dot = |row: &[T; N_THETA]| row.iter().zip(th).map(|(a, b)| *a * *b).sum::<T>();
        let cross = Vector2::new(k.error.x, real::sin(k.error.theta) / self.law.ky) * g.cross_weight;
        let tau_bar = Vector2::new(dot(&y[0]), dot(&y[1])) + self.damping.component_mul(&e_c) + cross;
        let tau = self.model.b_bar_inv(tau_bar);
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            self.fault = Some("adaptive_computed_torque: non-finite torque (non-finite measurement or reference)");
            return Command::Torque(tau);
        }
        self.fault = None;
        self.theta_used = self.theta;
        // θ̂ ← clamp_box(θ̂ + T_c Γ Yᵀ e_c).
        for (i, th) in self.theta.iter_mut().enumerate() {
            let grad = y[0][i] * e_c[0] + y[1][i] * e_c[1];
            *th = real::clamp(*th + input.dt * g.gamma[i] * grad, g.theta_min[i], g.theta_max[i]);
        }
        self.last = k;
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.theta = self.theta0;
        self.theta_used = self.theta0;
        self.last = KinematicOutput::default();
        self.fault = None;
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &ADAPTIVE_SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        out[..N_THETA].copy_from_slice(&self.theta_used);
        let g = &self.gains;
        let at_bound = (0..N_THETA).filter(|&i| self.theta_used[i] <= g.theta_min[i] || self.theta_used[i] >= g.theta_max[i]).count();
        out[N_THETA] = T::of(at_bound as f64);
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Pose;
    use crate::params::Friction;
    use crate::reference::RefPoint;
    use crate::test_support::{circle_rows, worst_deviation};

    fn robot() -> RobotParams {
        RobotParams {
            platform_mass: 25.0,
            com_offset: 0.0788,
            platform_inertia: 0.5811,
            friction: Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 },
            ..Default::default()
        }
    }

    /// `Y(ν, w, a) θ` equals the inverse model of `dynamics` (an independent implementation of
    /// §4) for several states, including wheels turning in opposite directions.
    #[test]
    fn regressor_reproduces_the_inverse_model() {
        let p = robot();
        let th = theta_of(&p);
        for (nu, w, a) in [
            (Vector2::new(0.4, 0.9), Vector2::new(0.5, 0.7), Vector2::new(0.3, -1.2)),
            (Vector2::new(0.05, 2.0), Vector2::new(-0.2, 1.1), Vector2::new(-0.6, 0.4)),
            (Vector2::new(-0.3, -0.1), Vector2::new(0.0, 0.3), Vector2::new(0.0, 0.0)),
        ] {
            let y = regressor(&p, nu, w, a);
            let yt = Vector2::new((0..5).map(|i| y[0][i] * th[i]).sum(), (0..5).map(|i| y[1][i] * th[i]).sum());
            let f = crate::dynamics::generalised_force(&p, nu, w, a);
            assert!((yt - f).norm() < 1e-12 * (1.0 + f.norm()), "{yt:?} vs {f:?}");
        }
    }

    /// With θ̂ = the true θ, `k_V = 0` and a robot already on the reference at the reference
    /// velocity, the command is exactly the inverse model at (ν, v_r, v̇_r) and θ̂ stays put
    /// (e_c = 0).
    #[test]
    fn exact_estimate_on_track_is_the_inverse_model() {
        let p = robot();
        let gains = AdaptiveGains { cross_weight: 0.0, ..Default::default() };
        let mut c = AdaptiveComputedTorque::new(KinematicLaw::default(), gains, p).unwrap();
        let nu = Vector2::new(0.5, 0.25);
        let reference = RefPoint { pose: Pose::new(1.0, 2.0, 0.3), v: 0.5, omega: 0.25, v_dot: 0.2, omega_dot: -0.1, ..Default::default() };
        let tau = c.step(&ControlInput { t: 0.0, dt: 1e-3, pose: reference.pose, nu, reference }).value();
        let f = crate::dynamics::generalised_force(&p, nu, nu, Vector2::new(0.2, -0.1));
        assert!((tau - p.b_bar_inv(f)).norm() < 1e-12, "{tau:?}");
        assert_eq!(c.theta(), theta_of(&p));
    }

    /// One adaptation step is `θ̂ + T_c Γ Yᵀ e_c` (unclamped), and the box clamps it.
    #[test]
    fn adaptation_step_and_projection() {
        let p = RobotParams::default();
        let law = KinematicLaw::default();
        let reference = RefPoint { pose: Pose::new(0.2, 0.1, 0.2), v: 0.5, omega: 0.3, ..Default::default() };
        let nu = Vector2::new(0.3, 0.1);
        let inp = ControlInput { t: 0.0, dt: 1e-3, pose: Pose::default(), nu, reference };
        let mut c = AdaptiveComputedTorque::new(law, AdaptiveGains::default(), p).unwrap();
        c.step(&inp);
        let k = law.evaluate(&inp.pose, nu, &reference);
        let e_c = k.v_c - nu;
        let y = regressor(&p, nu, k.v_c, k.v_c_dot);
        let th0 = theta_of(&p);
        let g: AdaptiveGains = AdaptiveGains::default();
        for i in 0..5 {
            let expected = (th0[i] + 1e-3 * g.gamma[i] * (y[0][i] * e_c[0] + y[1][i] * e_c[1])).clamp(g.theta_min[i], g.theta_max[i]);
            assert!((c.theta()[i] - expected).abs() < 1e-12 * (1.0 + expected.abs()), "{i}");
        }
        // Friction estimates start at their lower bound 0; this e_c (the robot too slow, v > 0)
        // pushes them up, and a large Γ would push M̂₁₁ past its bound: clamped.
        assert!(c.theta()[3] > 0.0 && c.theta()[4] > 0.0);
        let big = AdaptiveGains { gamma: [1e9; 5], ..Default::default() };
        let mut c = AdaptiveComputedTorque::new(law, big, p).unwrap();
        for _ in 0..10 {
            c.step(&inp);
            for i in 0..5 {
                assert!(c.theta()[i] >= big.theta_min[i] && c.theta()[i] <= big.theta_max[i]);
            }
        }
        let mut s = [0.0; 6];
        c.read_signals(&mut s);
        assert!(s[5] >= 1.0, "something must sit on a bound with Γ = 1e9: {s:?}");
    }

    /// The Lyapunov function `V = k_V V₁ + ½ e_cᵀ M̄ e_c + ½ θ̃ᵀ Γ⁻¹ θ̃` never increases (beyond
    /// the O(T_c²) of the discretisation) on the true dynamics with a wrong initial model, and
    /// the position error converges.
    #[test]
    fn lyapunov_function_decreases_on_the_true_plant() {
        let truth = robot();
        let model = RobotParams::default();
        let law = KinematicLaw::default();
        // A heavy weight on V₁ (N/m) so that the cross term matters: with the cross term of the
        // wrong sign V rises by tens of per cent in a tick.
        let gains = AdaptiveGains { cross_weight: 2000.0, ..Default::default() };
        let mut c = AdaptiveComputedTorque::new(law, gains, model).unwrap();
        let th = theta_of(&truth);
        let mut worst: f64 = 0.0;
        let reference = crate::reference::Circle {
            centre: [0.0, 0.0],
            radius: 2.0,
            speed: 0.5,
            start_angle: -core::f64::consts::FRAC_PI_2,
            clockwise: false,
        };
        use crate::reference::Reference;
        let mut pose = Pose::new(0.0, -2.3, 0.2);
        let mut nu = Vector2::zeros();
        let h = 1e-3;
        let m = truth.m_bar();
        let mut v_prev = f64::INFINITY;
        let mut t = 0.0;
        let mut e_end = 0.0;
        for _ in 0..20_000 {
            let r = reference.eval(t);
            let tau = c.step(&ControlInput { t, dt: h, pose, nu, reference: r }).value();
            // V at this tick, from the state the step saw and the estimate it used.
            let k = *c.kinematic();
            let e_c = k.v_c - nu;
            let th_hat = c.theta_used;
            let param: f64 = (0..5).map(|i| (th_hat[i] - th[i]).powi(2) / gains.gamma[i]).sum();
            let v = gains.cross_weight * law.lyapunov(&k.error) + 0.5 * (m[0] * e_c[0] * e_c[0] + m[1] * e_c[1] * e_c[1]) + 0.5 * param;
            if v_prev.is_finite() {
                worst = worst.max((v - v_prev) / (1.0 + v_prev));
            }
            v_prev = v;
            e_end = k.error.position();
            // True plant, RK-free fine Euler substeps.
            for _ in 0..20 {
                let a = crate::dynamics::acceleration(&truth, nu, tau, Vector2::zeros());
                let (s, co) = libm::sincos(pose.theta);
                pose = Pose::new(pose.x + 5e-5 * nu[0] * co, pose.y + 5e-5 * nu[0] * s, pose.theta + 5e-5 * nu[1]);
                nu += a * 5e-5;
            }
            t += h;
        }
        std::println!("worst relative rise of V per tick: {worst:e}");
        assert!(worst < 1e-6, "V rose by {worst:e} (relative) in a tick");
        assert!(e_end < 2e-3, "position error at 20 s: {e_end}");
    }

    #[test]
    fn validate_reports_every_bad_value_and_box_must_hold_the_model() {
        let g = AdaptiveGains {
            k4: [0.0, 1.0],
            gamma: [1.0, 1.0, -1.0, 1.0, 1.0],
            theta_min: [0.0, 0.2, -5.0, -0.1, 0.0],
            theta_max: [100.0, 0.1, 5.0, 0.5, 1.0],
            cross_weight: -1.0,
        };
        let mut keys = std::vec::Vec::new();
        g.validate(&mut |v| keys.push(v.key));
        assert_eq!(keys, ["k4[0]", "gamma[2]", "theta_min[0]", "theta_max[1]", "theta_min[3]", "cross_weight"]);
        let mut n = 0;
        AdaptiveGains::<f64>::default().validate(&mut |_| n += 1);
        assert_eq!(n, 0);
        let tight = AdaptiveGains { theta_max: [10.0, 10.0, 5.0, 0.5, 1.0], ..Default::default() };
        assert!(AdaptiveComputedTorque::new(KinematicLaw::default(), tight, RobotParams::default()).is_err());
    }

    /// The f32 instance against the f64 one on the same closed loop
    /// ([`ClosedLoop`](crate::closed_loop::ClosedLoop), ideal actuators, RK4): a circle started
    /// 5 cm off at its speed, a true robot 4 kg heavier with wheel friction the nominal model
    /// (θ̂(0)) lacks, so every estimate adapts (and one touches its bound), 3 s at 1 kHz.
    ///
    /// Tolerance, relative to each column's scale `1 + max |x|`: 1e-4 for the state, 1e-3 for the
    /// torques and the estimates θ̂. f32 rounds at `u = 6e-8`; over 3000 ticks the rounding
    /// accumulates in the state to ~100 u (the loop is contracting), and the law multiplies
    /// state deviations by its gains (`B̄⁻¹ K`, `K_y`, … ~10 N·m per m/s or per m). The estimates
    /// integrate `T_c Γ Yᵀ e_c` with `Γ` up to 5e4: their increments are small against θ̂, so
    /// f32 rounds each one relative to θ̂, and those roundings add up over the run.
    /// Measured: 4e-6 (state), 3e-5 (torques, estimates): a margin above 20, while a wrong term
    /// or literal gives ≥ 1e-2.
    #[test]
    fn f32_instance_agrees_with_f64_on_a_closed_loop() {
        fn run<T: Real>() -> std::vec::Vec<[f64; 12]> {
            let model = RobotParams::<T>::default();
            let friction = Friction { viscous: T::of(0.03), coulomb: T::of(0.1), smoothing: T::of(0.1) };
            let truth = RobotParams { platform_mass: T::of(21.0), friction, ..model };
            let c = AdaptiveComputedTorque::new(KinematicLaw::default(), AdaptiveGains::default(), model).unwrap();
            let pose = Pose::new(T::zero(), T::of(-2.05), T::of(0.05));
            let nu = Vector2::new(T::of(0.5), T::of(0.25));
            // The rows keep the first N_THETA signals: the estimates.
            circle_rows(truth, c, pose, nu, |_, _, _| {})
        }
        let (a, b) = (run::<f64>(), run::<f32>());
        let th0 = theta_of(&RobotParams::<f64>::default());
        assert!((0..N_THETA).all(|i| a.iter().any(|r| r[7 + i] != th0[i])), "every estimate must adapt");
        let (state, commands) = (worst_deviation(&a, &b, 0..5), worst_deviation(&a, &b, 5..12));
        std::println!("f32 vs f64: state {state:?}, commands and estimates {commands:?}");
        assert!(state.0 < 1e-4 && commands.0 < 1e-3, "(deviation, column): state {state:?}, commands and estimates {commands:?}");
    }
}
