//! Dynamic feedback linearisation of the unicycle (Oriolo, De Luca & Vendittelli 2002, "WMR
//! control via dynamic feedback linearization: design, implementation, and experimental
//! validation", IEEE Trans. Control Systems Technology 10(6), 835–852), realised on the
//! Lagrangian plant through the seed's computed-torque velocity loop (S-23, S-30).
//!
//! # The law
//!
//! The flat outputs are the position `p = (x, y)` of point A. With a compensator state `ξ`
//! (the commanded forward speed) the unicycle `ṗ = ξ t(θ)`, `t = (cos θ, sin θ)`,
//! `n = (−sin θ, cos θ)`, has
//!
//! ```text
//! p̈ = ξ̇ t + ξ ω n = [[cos θ, −ξ sin θ], [sin θ, ξ cos θ]] (ξ̇, ω)        (Oriolo et al. eq. 9)
//! ```
//!
//! a matrix invertible for `ξ ≠ 0`. With the new input (per world axis, diagonal gains)
//!
//! ```text
//! u = p̈_r + K_p (p_r − p) + K_d (ṗ_r − ξ t)
//! ξ̇ = u · t = u₁ cos θ + u₂ sin θ,    ω_c = (u · n)/ξ = (u₂ cos θ − u₁ sin θ)/ξ
//! ```
//!
//! a unicycle that follows `(ξ, ω_c)` exactly has `p̈ = u`, so the position error
//! `e_p = p_r − p` obeys the linear, decoupled `ë_p + K_d ė_p + K_p e_p = 0` (exact, not
//! linearised). The reference's world-frame derivatives follow from [`RefPoint`] (MODEL §6):
//! with `t_r = (cos θ_r, sin θ_r)`, `n_r = (−sin θ_r, cos θ_r)`,
//!
//! ```text
//! ṗ_r = v_r t_r,   p̈_r = v̇_r t_r + v_r ω_r n_r,
//! p⃛_r = (v̈_r − v_r ω_r²) t_r + (2 v̇_r ω_r + v_r ω̇_r) n_r.
//! ```
//!
//! # On the Lagrangian plant
//!
//! Here `ν = (v, ω)` are states driven by torques, so `(ξ, ω_c)` is a velocity command
//! `v_c = (ξ, ω_c)` for the seed's computed-torque loop,
//! `τ = B̄⁻¹[M̂ (v̇_c + K₄ (v_c − ν)) + V̂(ω) ν + F̂(ν)]`, with the *analytic* derivative
//! `v̇_c = (ξ̇, ω̇_c)`. Differentiating `ω_c` along the motion, with `ṫ = ω n`, `ṅ = −ω t`,
//! `ṗ = v t` and the measured `(v, ω)`:
//!
//! ```text
//! u̇   = p⃛_r + K_p (ṗ_r − v t) + K_d (p̈_r − ξ̇ t − ξ ω n)
//! ω̇_c = (u̇ · n − ω (u · t) − ω_c ξ̇)/ξ
//! ```
//!
//! No acceleration of the robot is needed: `ṗ` and `θ̇` are the measured `v t` and `ω`, and
//! `ξ̇` is the compensator's own. On the exact model the velocity loop is then
//! `ė_c = −K₄ e_c` (`e_c = v_c − ν`), and the position error obeys
//! `ė_p = ε + e_v t`, `ε̇ = −K_p e_p − K_d ε + ξ e_ω n` with `ε = ṗ_r − ξ t`: the linear error
//! dynamics above, driven by the exponentially decaying `e_c`. That is exact in continuous
//! time; the only approximations are the zero-order hold and the forward-Euler integration of
//! `ξ` over one control period (MODEL §8).
//!
//! # The singularity at ξ = 0
//!
//! `ω_c = (u · n)/ξ` is singular at `ξ = 0`, and the built-in scenarios start at rest. So:
//!
//! - **Initialisation:** `ξ(t₀) = xi0` when given; otherwise the reference speed `v_r(t₀)`, or,
//!   when `|v_r(t₀)| < xi_min`, the measured speed `v`, or, when that is small too, `+xi_min`.
//!   The velocity loop then accelerates the robot to `ξ` (`e_c(0) = ξ(0) − v(0)`).
//! - **Bound:** `|ξ|` is kept at or above `xi_min` with the sign it started with (a projection
//!   of the compensator): when `|ξ| ≤ xi_min` and `ξ̇` points towards zero, `ξ̇` is set to 0
//!   (and so is the `v̇_c` fed to the velocity loop; `ω̇_c` uses the same `ξ̇`). The
//!   linearisation is suspended while the bound is active (the flag is published as a signal);
//!   `ω_c = (u · n)/ξ` keeps turning the robot towards `u`, after which `u · t > 0` and `ξ`
//!   grows again. A consequence: the robot never reverses its direction of travel, so a
//!   reference whose speed changes sign cannot be tracked (it is singular for this law anyway,
//!   Oriolo et al. §III assume `ẋ_r² + ẏ_r² ≠ 0`).
//! - **Fault:** a non-finite compensator state or command is reported through
//!   [`Controller::fault`].

use super::{Command, ControlInput, Controller, Signal};
use crate::kinematics::Pose;
use crate::params::{check_positive, RobotParams, Validate, Violation};
use crate::real::{self, Real};
use crate::reference::RefPoint;
use nalgebra::Vector2;

/// Gains of dynamic feedback linearisation (`[controller.params]` of
/// `kind = "dynamic_feedback_linearization"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct DflGains<T: Real = f64> {
    /// `K_p = diag(kp[0], kp[1])`, 1/s²: position gains on the world x and y axes. Default
    /// `[4, 4]` (with `kd`: a double pole at −2 rad/s, critically damped).
    pub kp: [T; 2],
    /// `K_d = diag(kd[0], kd[1])`, 1/s: velocity gains on the world x and y axes. Default
    /// `[4, 4]` (`K_d = 2√K_p`: critical damping).
    pub kd: [T; 2],
    /// `K₄ = diag(k4[0], k4[1])`, 1/s: bandwidth of the computed-torque velocity loop that
    /// tracks `v_c = (ξ, ω_c)`. Default `[20, 20]`: several times the outer loop's 2 rad/s.
    pub k4: [T; 2],
    /// Initial compensator state `ξ(t₀)`, m/s; `|xi0| ≥ xi_min`. Absent (the default): the
    /// reference speed `v_r(t₀)` (see the module docs for the fallbacks).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub xi0: Option<T>,
    /// Smallest `|ξ|`, m/s: the compensator is held at `±xi_min` rather than crossing the
    /// singularity `ξ = 0`. Default 0.05.
    pub xi_min: T,
}

impl<T: Real> Default for DflGains<T> {
    fn default() -> Self {
        Self { kp: [T::of(4.0), T::of(4.0)], kd: [T::of(4.0), T::of(4.0)], k4: [T::of(20.0), T::of(20.0)], xi0: None, xi_min: T::of(0.05) }
    }
}

impl<T: Real> Validate for DflGains<T> {
    /// Every gain finite and > 0; `xi0`, when given, finite with `|xi0| ≥ xi_min`.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("kp[0]", self.kp[0], report);
        check_positive("kp[1]", self.kp[1], report);
        check_positive("kd[0]", self.kd[0], report);
        check_positive("kd[1]", self.kd[1], report);
        check_positive("k4[0]", self.k4[0], report);
        check_positive("k4[1]", self.k4[1], report);
        check_positive("xi_min", self.xi_min, report);
        if let Some(x) = self.xi0 {
            if !(x.is_finite() && (!self.xi_min.is_finite() || x.abs() >= self.xi_min)) {
                report(Violation { key: "xi0", value: x.to_f64(), expected: "a finite number with |xi0| >= xi_min" });
            }
        }
    }
}

/// What the law computes at one instant (for a given compensator state `ξ`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DflOutput<T: Real = f64> {
    /// Linearised input `u = (u₁, u₂)`, m/s² (world frame).
    pub u: Vector2<T>,
    /// Position error `p_r − p`, m (world frame).
    pub e_p: Vector2<T>,
    /// `ξ̇` actually applied, m/s² (0 while the bound `xi_min` holds the compensator).
    pub xi_dot: T,
    /// Velocity command `v_c = (ξ, ω_c)`, (m/s, rad/s).
    pub v_c: Vector2<T>,
    /// Its analytic derivative `v̇_c = (ξ̇, ω̇_c)`, (m/s², rad/s²).
    pub v_c_dot: Vector2<T>,
    /// Whether the bound `|ξ| ≥ xi_min` is active (the linearisation is suspended).
    pub bounded: bool,
}

impl<T: Real> DflGains<T> {
    /// Evaluates the law at measured pose and velocity `nu`, reference `r` and compensator
    /// state `xi` (`|xi| ≥ xi_min` is assumed; see the module docs for the equations).
    #[inline]
    pub fn evaluate(&self, pose: &Pose<T>, nu: Vector2<T>, r: &RefPoint<T>, xi: T) -> DflOutput<T> {
        let kp = Vector2::from(self.kp);
        let kd = Vector2::from(self.kd);
        let (sr, cr) = real::sincos(r.pose.theta);
        let tr = Vector2::new(cr, sr);
        let nr = Vector2::new(-sr, cr);
        let pr_d1 = tr * r.v;
        let pr_d2 = tr * r.v_dot + nr * (r.v * r.omega);
        let pr_d3 = tr * (r.v_ddot - r.v * r.omega * r.omega) + nr * (T::of(2.0) * r.v_dot * r.omega + r.v * r.omega_dot);
        let (s, c) = real::sincos(pose.theta);
        let t = Vector2::new(c, s);
        let n = Vector2::new(-s, c);
        let e_p = Vector2::new(r.pose.x - pose.x, r.pose.y - pose.y);
        let u = pr_d2 + kp.component_mul(&e_p) + kd.component_mul(&(pr_d1 - t * xi));
        let ut = u.dot(&t);
        let un = u.dot(&n);
        // The bound: |ξ| stays ≥ xi_min with the sign of ξ.
        let sign = if xi < T::zero() { T::of(-1.0) } else { T::one() };
        let bounded = sign * xi <= self.xi_min && sign * ut < T::zero();
        let xi_dot = if bounded { T::zero() } else { ut };
        let omega_c = un / xi;
        let (v, w) = (nu[0], nu[1]);
        let u_dot = pr_d3 + kp.component_mul(&(pr_d1 - t * v)) + kd.component_mul(&(pr_d2 - t * xi_dot - n * (xi * w)));
        let omega_c_dot = (u_dot.dot(&n) - w * ut - omega_c * xi_dot) / xi;
        DflOutput { u, e_p, xi_dot, v_c: Vector2::new(xi, omega_c), v_c_dot: Vector2::new(xi_dot, omega_c_dot), bounded }
    }

    /// The initial compensator state for a first tick with reference speed `v_r` and measured
    /// speed `v` (module docs: `xi0`, else `v_r`, else `v`, else `+xi_min`).
    #[inline]
    pub fn initial_xi(&self, v_r: T, v: T) -> T {
        match self.xi0 {
            Some(x) => x,
            None if v_r.abs() >= self.xi_min => v_r,
            None if v.abs() >= self.xi_min => v,
            None => self.xi_min,
        }
    }

    /// One forward-Euler step of the compensator over `dt`, projected onto `|ξ| ≥ xi_min`
    /// (keeping the sign of `xi`).
    #[inline]
    pub fn advance_xi(&self, xi: T, xi_dot: T, dt: T) -> T {
        let sign = if xi < T::zero() { T::of(-1.0) } else { T::one() };
        let next = xi + dt * xi_dot;
        if sign * next < self.xi_min {
            sign * self.xi_min
        } else {
            next
        }
    }
}

/// The dynamic-feedback-linearisation controller (state: the compensator `ξ`).
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicFeedbackLinearization<T: Real = f64> {
    /// Gains.
    pub gains: DflGains<T>,
    /// What the controller believes the robot is (M̂, V̂, F̂, B̄).
    pub model: RobotParams<T>,
    xi: T,
    started: bool,
    last: DflOutput<T>,
    fault: Option<&'static str>,
}

/// The published signals.
const SIGNALS: [Signal; 8] = [
    Signal { name: "dfl_xi_mps", unit: "m/s", description: "compensator state ξ (commanded speed)" },
    Signal { name: "dfl_xi_dot_mps2", unit: "m/s²", description: "ξ̇ = u·t applied (0 while bounded)" },
    Signal { name: "dfl_u1_mps2", unit: "m/s²", description: "linearised input u₁ (world x acceleration)" },
    Signal { name: "dfl_u2_mps2", unit: "m/s²", description: "linearised input u₂ (world y acceleration)" },
    Signal { name: "dfl_ex_m", unit: "m", description: "flat-output error x_r − x (world)" },
    Signal { name: "dfl_ey_m", unit: "m", description: "flat-output error y_r − y (world)" },
    Signal { name: "dfl_omega_c_dot_radps2", unit: "rad/s²", description: "analytic ω̇_c" },
    Signal { name: "dfl_bounded_1", unit: "1", description: "1 while |ξ| is held at xi_min, else 0" },
];

impl<T: Real> DynamicFeedbackLinearization<T> {
    /// A controller with the given gains and nominal model (`ξ` is set at the first step).
    pub fn new(gains: DflGains<T>, model: RobotParams<T>) -> Self {
        Self { gains, model, xi: T::zero(), started: false, last: DflOutput::default(), fault: None }
    }

    /// The compensator state `ξ` (m/s) for the next step.
    pub fn xi(&self) -> T {
        self.xi
    }

    /// What the law computed at the last step.
    pub fn output(&self) -> &DflOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for DynamicFeedbackLinearization<T> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        if !self.started {
            self.xi = self.gains.initial_xi(input.reference.v, input.nu[0]);
            self.started = true;
        }
        let o = self.gains.evaluate(&input.pose, input.nu, &input.reference, self.xi);
        let a = o.v_c_dot + Vector2::from(self.gains.k4).component_mul(&(o.v_c - input.nu));
        let tau = crate::dynamics::computed_torque(&self.model, input.nu, a);
        self.xi = self.gains.advance_xi(self.xi, o.xi_dot, input.dt);
        self.last = o;
        if !(tau[0].is_finite() && tau[1].is_finite() && self.xi.is_finite()) {
            self.fault = Some("dynamic feedback linearisation: non-finite command or compensator state ξ");
        }
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.xi = T::zero();
        self.started = false;
        self.last = DflOutput::default();
        self.fault = None;
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        let o = &self.last;
        let vals = [o.v_c[0], o.xi_dot, o.u[0], o.u[1], o.e_p[0], o.e_p[1], o.v_c_dot[1], if o.bounded { T::one() } else { T::zero() }];
        out.copy_from_slice(&vals);
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Circle, FigureEight, Reference};
    use crate::test_support::{circle_rows, worst_deviation};

    /// Closed loop of the *pure* unicycle `ṗ = v t`, `θ̇ = ω` with `ν = v_c = (ξ, ω_c)` and
    /// `ξ̇` from the law, integrated by RK4 with a fine step: state `(x, y, θ, ξ)`.
    fn rhs(g: &DflGains, r: &dyn Reference, t: f64, s: [f64; 4]) -> [f64; 4] {
        let pose = Pose::new(s[0], s[1], s[2]);
        // ν is the commanded one: ω = ω_c; v = ξ.
        let probe = g.evaluate(&pose, Vector2::new(s[3], 0.0), &r.eval(t), s[3]);
        let (v, w) = (probe.v_c[0], probe.v_c[1]);
        [v * libm::cos(s[2]), v * libm::sin(s[2]), w, probe.xi_dot]
    }

    fn rk4(g: &DflGains, r: &dyn Reference, t: f64, s: [f64; 4], h: f64) -> [f64; 4] {
        let add = |a: [f64; 4], k: [f64; 4], f: f64| [a[0] + f * k[0], a[1] + f * k[1], a[2] + f * k[2], a[3] + f * k[3]];
        let k1 = rhs(g, r, t, s);
        let k2 = rhs(g, r, t + h / 2.0, add(s, k1, h / 2.0));
        let k3 = rhs(g, r, t + h / 2.0, add(s, k2, h / 2.0));
        let k4 = rhs(g, r, t + h, add(s, k3, h));
        let mut o = s;
        for i in 0..4 {
            o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        o
    }

    /// Closed form of `ë + K_d ė + K_p e = 0` for distinct real roots, repeated root or a
    /// complex pair.
    fn closed_form(kp: f64, kd: f64, e0: f64, de0: f64, t: f64) -> f64 {
        let disc = kd * kd - 4.0 * kp;
        if disc.abs() < 1e-12 {
            let l = -kd / 2.0;
            (e0 + (de0 - l * e0) * t) * libm::exp(l * t)
        } else if disc > 0.0 {
            let (l1, l2) = ((-kd + libm::sqrt(disc)) / 2.0, (-kd - libm::sqrt(disc)) / 2.0);
            let b = (de0 - l1 * e0) / (l2 - l1);
            (e0 - b) * libm::exp(l1 * t) + b * libm::exp(l2 * t)
        } else {
            let (a, w) = (-kd / 2.0, libm::sqrt(-disc) / 2.0);
            libm::exp(a * t) * (e0 * libm::cos(w * t) + (de0 - a * e0) / w * libm::sin(w * t))
        }
    }

    /// On a pure unicycle following `(ξ, ω_c)`, each world axis of the position error follows
    /// `ë + K_d ė + K_p e = 0` exactly: compare with the closed form, with different gains per
    /// axis (under-damped x, over-damped y) so a swapped or dropped term shows.
    #[test]
    fn position_error_obeys_the_linear_dynamics() {
        let g = DflGains { kp: [9.0, 2.0], kd: [2.0, 4.0], ..DflGains::default() };
        let fig = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.2 };
        let circle = Circle { centre: [0.0, 0.0], radius: 2.0, speed: 0.5, start_angle: 0.3, clockwise: true };
        for r in [&fig as &dyn Reference, &circle] {
            let r0 = r.eval(0.0);
            let mut s = [r0.pose.x - 0.2, r0.pose.y + 0.15, r0.pose.theta + 0.3, 0.6];
            // Initial error and its rate: e = p_r − p, ė = ṗ_r − ξ t.
            let e0 = [0.2, -0.15];
            let de0 = [r0.v * libm::cos(r0.pose.theta) - s[3] * libm::cos(s[2]), r0.v * libm::sin(r0.pose.theta) - s[3] * libm::sin(s[2])];
            let h = 1e-3;
            let mut t = 0.0;
            let mut worst: f64 = 0.0;
            for _ in 0..6000 {
                s = rk4(&g, r, t, s, h);
                t += h;
                let rt = r.eval(t);
                for ax in 0..2 {
                    let e = if ax == 0 { rt.pose.x - s[0] } else { rt.pose.y - s[1] };
                    worst = worst.max((e - closed_form(g.kp[ax], g.kd[ax], e0[ax], de0[ax], t)).abs());
                }
                assert!(s[3].abs() > g.xi_min, "the bound must not act in this test (ξ = {})", s[3]);
            }
            assert!(worst < 1e-7, "deviation from the closed form: {worst:e}");
        }
    }

    /// The analytic `ω̇_c` is the time derivative of `ω_c` along a smooth motion whose measured
    /// `ν` is the true velocity and whose `ξ` follows `ξ̇` (central difference).
    #[test]
    fn analytic_omega_c_dot_matches_central_difference() {
        let g = DflGains { kp: [0.5, 0.3], kd: [0.4, 0.6], xi_min: 1e-3, ..DflGains::default() };
        let r = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.3 };
        let nu_of = |t: f64| Vector2::new(0.5 + 0.1 * libm::sin(t), 0.3 * libm::cos(2.0 * t));
        // Integrate (pose, ξ) with a midpoint rule at h = 1e-5.
        let h = 1e-5;
        let (mut pose, mut xi, mut t) = (Pose::new(0.3, -0.4, 0.2), 1.2, 0.0);
        let mut hist: [(f64, Pose, f64); 3] = [(0.0, pose, xi); 3];
        let checks = [0.4, 1.0, 1.7];
        let mut ci = 0;
        while ci < checks.len() {
            let nm = nu_of(t + 0.5 * h);
            let thm = pose.theta + 0.5 * h * nm[1];
            let pm = Pose::new(pose.x + 0.5 * h * nm[0] * libm::cos(pose.theta), pose.y + 0.5 * h * nm[0] * libm::sin(pose.theta), thm);
            let xim = xi + 0.5 * h * g.evaluate(&pose, nu_of(t), &r.eval(t), xi).xi_dot;
            xi += h * g.evaluate(&pm, nm, &r.eval(t + 0.5 * h), xim).xi_dot;
            pose = Pose::new(pose.x + h * nm[0] * libm::cos(thm), pose.y + h * nm[0] * libm::sin(thm), pose.theta + h * nm[1]);
            t += h;
            hist = [hist[1], hist[2], (t, pose, xi)];
            if hist[0].0 > 0.0 && (hist[1].0 - checks[ci]).abs() < 0.5 * h {
                let w = |k: usize| g.evaluate(&hist[k].1, nu_of(hist[k].0), &r.eval(hist[k].0), hist[k].2);
                let fd = (w(2).v_c - w(0).v_c) / (hist[2].0 - hist[0].0);
                let an = w(1).v_c_dot;
                assert!(!w(1).bounded && hist[1].2 > 0.2, "ξ = {} near the bound", hist[1].2);
                assert!((fd - an).norm() < 1e-4 * (1.0 + an.norm()), "t={}: fd {fd:?} analytic {an:?}", hist[1].0);
                ci += 1;
            }
        }
    }

    /// The bound: ξ never enters (−xi_min, xi_min), keeps its sign, and ξ̇ is zeroed only when
    /// it points towards zero at the bound.
    #[test]
    fn compensator_bound_holds() {
        let g: DflGains = DflGains::default();
        assert_eq!(g.advance_xi(0.06, -100.0, 1e-3), 0.05);
        assert_eq!(g.advance_xi(-0.06, 100.0, 1e-3), -0.05);
        assert!((g.advance_xi(0.05, 1.0, 1e-3) - 0.051).abs() < 1e-15);
        // Reference behind the robot: u·t < 0 at ξ = xi_min → bounded, ξ̇ = 0.
        let r = RefPoint { pose: Pose::new(-1.0, 0.0, 0.0), ..RefPoint::default() };
        let o = g.evaluate(&Pose::default(), Vector2::new(0.05, 0.0), &r, 0.05);
        assert!(o.bounded && o.xi_dot == 0.0 && o.v_c_dot[0] == 0.0);
        let o = g.evaluate(&Pose::default(), Vector2::new(0.5, 0.0), &r, 0.5);
        assert!(!o.bounded && o.xi_dot < 0.0);
        assert_eq!(g.initial_xi(0.0, 0.0), 0.05);
        assert_eq!(g.initial_xi(-0.3, 0.0), -0.3);
        assert_eq!(g.initial_xi(0.01, 0.2), 0.2);
    }

    #[test]
    fn validation_reports_every_bad_value() {
        let g = DflGains { kp: [0.0, 1.0], kd: [1.0, f64::NAN], xi0: Some(0.01), ..DflGains::default() };
        let mut keys = [""; 4];
        let mut n = 0;
        g.validate(&mut |v| {
            keys[n] = v.key;
            n += 1;
        });
        assert_eq!(&keys[..n], &["kp[0]", "kd[1]", "xi0"]);
    }

    /// The f32 instance against the f64 one on the same closed loop
    /// ([`ClosedLoop`](crate::closed_loop::ClosedLoop), ideal actuators, RK4): the robot at
    /// rest, 0.3 m off a circle (so ξ starts at `v_r` and the velocity loop accelerates the
    /// robot), a true robot 3 kg heavier than the model, 3 s at 1 kHz.
    ///
    /// Tolerance, relative to each column's scale `1 + max |x|`: 1e-4 for the state, 1e-3 for the
    /// torques and signals. f32 rounds at `u = 6e-8`; over 3000 ticks the rounding accumulates
    /// in the state and in ξ to ~100 u (the loop is contracting), and the law multiplies state
    /// deviations by its gains (`B̄⁻¹ M̂ K₄` with `K₄ = 20`, `K_p`, `K_d`, and `1/ξ`), so the
    /// commands deviate ~10× more. Measured: 5e-6 (state), 6e-6 (torques, signals): a margin
    /// above 20, while a wrong term or literal gives ≥ 1e-2. The bound `|ξ| ≥ xi_min` (a switch)
    /// must not act here, or one tick's switching could differ: checked.
    #[test]
    fn f32_instance_agrees_with_f64_on_a_closed_loop() {
        fn run<T: Real>() -> std::vec::Vec<[f64; 15]> {
            let model = RobotParams::<T>::default();
            let truth = RobotParams { platform_mass: T::of(20.0), ..model };
            let c = DynamicFeedbackLinearization::new(DflGains::default(), model);
            let pose = Pose::new(T::zero(), T::of(-2.3), T::of(0.2));
            circle_rows(truth, c, pose, Vector2::zeros(), |input, c, sig| {
                assert!(c.fault().is_none());
                assert!(sig[7] == T::zero(), "the bound on ξ acted at t = {:?}", input.t);
            })
        }
        let (a, b) = (run::<f64>(), run::<f32>());
        let (state, commands) = (worst_deviation(&a, &b, 0..5), worst_deviation(&a, &b, 5..15));
        std::println!("f32 vs f64: state {state:?}, commands and signals {commands:?}");
        assert!(state.0 < 1e-4 && commands.0 < 1e-3, "(deviation, column): state {state:?}, commands and signals {commands:?}");
    }
}
