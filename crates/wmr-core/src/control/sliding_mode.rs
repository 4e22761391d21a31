//! Sliding-mode trajectory tracking with a boundary layer, after Yang & Kim (1999, "Sliding
//! mode control for trajectory tracking of nonholonomic wheeled mobile robots", IEEE Trans.
//! Robotics and Automation 15(3), 578–587), realised by computed torque on the nominal model.
//!
//! # The law
//!
//! Body-frame error `e = (e_x, e_y, e_θ)` (S-18) and its rate from the error dynamics (S-20)
//! with the measured `ν = (v, ω)`: `ė_x = ω e_y − v + v_r cos e_θ`,
//! `ė_y = −ω e_x + v_r sin e_θ`, `ė_θ = ω_r − ω`. Sliding surfaces, first order in the
//! errors:
//!
//! ```text
//! s₁ = ė_x − ω e_y + k_x e_x = v_r cos e_θ + k_x e_x − v                          (m/s)
//! s₂ = ė_θ + k_θ v_r sin e_θ + k_y v_r e_y = ω_r + k_y v_r e_y + k_θ v_r sin e_θ − ω   (rad/s)
//! ```
//!
//! i.e. `s = v_c − ν` with `v_c` Kanayama's law (S-19) with gains `(k_x, k_y, k_θ)`. Reaching
//! law (Yang & Kim's `ṡ = −Q sgn(s) − P s`, with the boundary layer):
//! `ṡ = −Q sat(s/φ) − P s`, `sat(z) = clamp(z, −1, 1)`, per surface. Since `ṡ = v̇_c − ν̇`
//! (`v̇_c` analytic, S-20 with the measured ν), the commanded acceleration is
//! `a* = v̇_c + Q sat(s/φ) + P s` and the torques `τ = B̄⁻¹[M̂ a* + V̂(ω) ν + F̂(ν)]` (S-23
//! with the nominal model). On the exact model the surfaces obey the reaching law exactly:
//! outside the layer `|sᵢ|` falls at least at rate `Qᵢ`, inside it `ṡ = −(Q/φ + P) s`, a
//! linear first-order decay (no switching, so no chattering). On `s = 0` the robot follows
//! Kanayama's `v_c`, so `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/k_y` has
//! `V̇₁ = −k_x e_x² − (k_θ v_r/k_y) sin² e_θ ≤ 0` (MODEL §7). With a model error `Δ` (a
//! force), `s` settles at `O(φ Δ/(M̂ Q))` rather than 0: φ trades robustness for smoothness.
//!
//! # Deviation from the source
//!
//! Yang & Kim define the surfaces on the body-frame errors with the along-track surface
//! `s₁ = ė_x + k_x e_x` and a second surface that couples the lateral error in through a
//! discontinuous `k₀ sgn(·)` term; the original text could not be consulted here, so this
//! module does not claim its exact form. What was tried and why it was left:
//!
//! - `s₁ = ė_x + k_x e_x` alone: on `s₁ = 0` the speed is `v = v_r cos e_θ + k_x e_x + ω e_y`,
//!   and with a large lateral error and the fast turn it asks for (the built-in circle starts
//!   2 m off) `ω e_y` demands several m/s; the run did not converge (RMS 0.38 m on the circle).
//!   Subtracting `ω e_y` (the rotation of the error frame) gives the `s₁` above.
//! - A heading surface `ė_θ + k_θ e_θ + k₀ sgn(e_θ)|e_y|`: on it `e_θ` reaches 0 and stays
//!   there with `e_y` frozen at any value (`ė_y = v_r sin e_θ − ω e_x` vanishes) — it does not
//!   make `e_y` converge.
//! - A lateral surface `ė_y + k_y e_y + k₀ sgn(e_y) e_θ`: its derivative contains `ω̇` only
//!   through `−e_x ω̇`, so a torque-level law is singular at `e_x = 0` (Yang & Kim command `ω`
//!   for it, a kinematic-level input this torque-driven plant does not have).
//!
//! The surfaces used make `s = 0` Kanayama's closed loop (with its Lyapunov function), so the
//! design is, honestly stated, the seed's computed torque with `K₄ = P` plus the
//! boundary-layer switching term `Q sat(s/φ)` of the sliding-mode reaching law. The
//! discontinuous `sgn(s)` is replaced by `sat(s/φ)` (Slotine & Li's boundary layer).

use super::{Command, ControlInput, Controller, KinematicLaw, Signal, TrackingError};
use crate::params::{check_positive, RobotParams, Validate, Violation};
use crate::real::{self, Real};
use nalgebra::Vector2;

/// Gains of sliding-mode tracking (`[controller.params]` of `kind = "sliding_mode"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SmcGains<T: Real = f64> {
    /// `k_x`, 1/s: along-track gain of `s₁` (Kanayama's `K_x`). Default 2.
    pub kx: T,
    /// `k_y`, 1/m²: lateral-error gain of `s₂`, scaled by `v_r` (Kanayama's `K_y`; the
    /// linearised lateral loop has natural frequency `v_r √k_y`). Default 16.
    pub ky: T,
    /// `k_θ`, 1/m: heading-error gain of `s₂`, scaled by `v_r` (Kanayama's `K_θ`). Default
    /// 8 = 2√k_y (critical damping of the linearised lateral loop).
    pub ktheta: T,
    /// `Q = (q[0] m/s², q[1] rad/s²)`: reaching-law switching gains (the rate at which `|s|`
    /// falls outside the boundary layer). Default `[0.5, 1.0]`.
    pub q: [T; 2],
    /// `P = diag(p[0], p[1])`, 1/s: reaching-law proportional gains. Default `[5, 5]`.
    pub p: [T; 2],
    /// Boundary-layer widths `φ = (phi[0] m/s, phi[1] rad/s)` of `sat(s/φ)`: inside,
    /// `ṡ = −(Q/φ + P) s` (default: 30 1/s on both). Default `[0.02, 0.04]`.
    pub phi: [T; 2],
}

impl<T: Real> Default for SmcGains<T> {
    fn default() -> Self {
        Self {
            kx: T::of(2.0),
            ky: T::of(16.0),
            ktheta: T::of(8.0),
            q: [T::of(0.5), T::one()],
            p: [T::of(5.0), T::of(5.0)],
            phi: [T::of(0.02), T::of(0.04)],
        }
    }
}

impl<T: Real> Validate for SmcGains<T> {
    /// Every gain finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("kx", self.kx, report);
        check_positive("ky", self.ky, report);
        check_positive("ktheta", self.ktheta, report);
        check_positive("q[0]", self.q[0], report);
        check_positive("q[1]", self.q[1], report);
        check_positive("p[0]", self.p[0], report);
        check_positive("p[1]", self.p[1], report);
        check_positive("phi[0]", self.phi[0], report);
        check_positive("phi[1]", self.phi[1], report);
    }
}

/// What the law computes at one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SmcOutput<T: Real = f64> {
    /// Body-frame tracking error.
    pub error: TrackingError<T>,
    /// Kanayama's velocity command `v_c` (the robot's velocity on `s = 0`), (m/s, rad/s).
    pub v_c: Vector2<T>,
    /// Sliding surfaces `(s₁ m/s, s₂ rad/s)` = `v_c − ν`.
    pub s: Vector2<T>,
    /// `sat(s/φ)` per surface (±1 outside the boundary layer).
    pub sat: Vector2<T>,
    /// Commanded acceleration `(v̇* m/s², ω̇* rad/s²)`.
    pub accel: Vector2<T>,
}

impl<T: Real> SmcGains<T> {
    /// Sliding surfaces and commanded acceleration at a measured pose and velocity `nu`
    /// (module docs).
    #[inline]
    pub fn evaluate(&self, pose: &crate::kinematics::Pose<T>, nu: Vector2<T>, r: &crate::reference::RefPoint<T>) -> SmcOutput<T> {
        let law = KinematicLaw { kx: self.kx, ky: self.ky, ktheta: self.ktheta };
        let k = law.evaluate(pose, nu, r);
        let s = k.v_c - nu;
        let (lo, hi) = (T::of(-1.0), T::one());
        let sat = Vector2::new(real::clamp(s[0] / self.phi[0], lo, hi), real::clamp(s[1] / self.phi[1], lo, hi));
        let rr = Vector2::new(self.q[0] * sat[0] + self.p[0] * s[0], self.q[1] * sat[1] + self.p[1] * s[1]);
        SmcOutput { error: k.error, v_c: k.v_c, s, sat, accel: k.v_c_dot + rr }
    }
}

/// The sliding-mode controller (stateless but for what the last step computed).
#[derive(Clone, Debug, PartialEq)]
pub struct SlidingMode<T: Real = f64> {
    /// Gains.
    pub gains: SmcGains<T>,
    /// What the controller believes the robot is (M̂, V̂, F̂, B̄).
    pub model: RobotParams<T>,
    last: SmcOutput<T>,
    fault: Option<&'static str>,
}

/// The published signals.
const SIGNALS: [Signal; 6] = [
    Signal { name: "smc_s1_mps", unit: "m/s", description: "sliding surface s₁ = ė_x − ω e_y + k_x e_x" },
    Signal { name: "smc_s2_radps", unit: "rad/s", description: "sliding surface s₂ = ė_θ + k_θ v_r sin e_θ + k_y v_r e_y" },
    Signal { name: "smc_sat1_1", unit: "1", description: "sat(s₁/φ₁) (±1 outside the boundary layer)" },
    Signal { name: "smc_sat2_1", unit: "1", description: "sat(s₂/φ₂) (±1 outside the boundary layer)" },
    Signal { name: "smc_vdot_mps2", unit: "m/s²", description: "commanded acceleration v̇*" },
    Signal { name: "smc_omegadot_radps2", unit: "rad/s²", description: "commanded yaw acceleration ω̇*" },
];

impl<T: Real> SlidingMode<T> {
    /// A controller with the given gains and nominal model.
    pub fn new(gains: SmcGains<T>, model: RobotParams<T>) -> Self {
        Self { gains, model, last: SmcOutput::default(), fault: None }
    }

    /// What the law computed at the last step.
    pub fn output(&self) -> &SmcOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for SlidingMode<T> {
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let o = self.gains.evaluate(&input.pose, input.nu, &input.reference);
        let tau = crate::dynamics::computed_torque(&self.model, input.nu, o.accel);
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            self.fault = Some("sliding mode: non-finite command");
        }
        self.last = o;
        Command::Torque(tau)
    }

    fn reset(&mut self) {
        self.last = SmcOutput::default();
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
        out.copy_from_slice(&[o.s[0], o.s[1], o.sat[0], o.sat[1], o.accel[0], o.accel[1]]);
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Pose;
    use crate::reference::{FigureEight, Reference};
    use crate::test_support::{circle_rows, worst_deviation};

    /// A point-mass unicycle whose acceleration is the commanded one (`ν̇ = a*`, what computed
    /// torque achieves on the exact model), integrated by RK4: the surfaces then follow the
    /// reaching law `ṡ = −Q sat(s/φ) − P s`. Inside the layer that is linear, so
    /// `s(t) = s(t₀) e^{−(Q/φ+P)(t−t₀)}`; outside, `|s|` falls at least at rate `Q`. Checked
    /// against the closed form once both surfaces are inside their layers.
    #[test]
    fn surfaces_follow_the_reaching_law() {
        let g = SmcGains::default();
        let r = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.2 };
        let f = |t: f64, x: [f64; 5]| -> [f64; 5] {
            let a = g.evaluate(&Pose::new(x[0], x[1], x[2]), Vector2::new(x[3], x[4]), &r.eval(t)).accel;
            [x[3] * libm::cos(x[2]), x[3] * libm::sin(x[2]), x[4], a[0], a[1]]
        };
        let add = |a: [f64; 5], k: [f64; 5], h: f64| core::array::from_fn::<f64, 5, _>(|i| a[i] + h * k[i]);
        let mut x = [-0.2, -0.2, 0.3, 0.0, 0.0];
        let (h, mut t) = (1e-3, 0.0);
        let s_of = |t: f64, x: [f64; 5]| g.evaluate(&Pose::new(x[0], x[1], x[2]), Vector2::new(x[3], x[4]), &r.eval(t)).s;
        let mut entered: Option<(f64, Vector2<f64>)> = None;
        let mut prev = s_of(0.0, x);
        for _ in 0..20_000 {
            let k1 = f(t, x);
            let k2 = f(t + h / 2.0, add(x, k1, h / 2.0));
            let k3 = f(t + h / 2.0, add(x, k2, h / 2.0));
            let k4 = f(t + h, add(x, k3, h));
            x = core::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
            t += h;
            let s = s_of(t, x);
            let inside = s[0].abs() < g.phi[0] && s[1].abs() < g.phi[1];
            match entered {
                None if inside => entered = Some((t, s)),
                None => {
                    // Reaching: each surface outside its layer shrinks by at least Q h.
                    for i in 0..2 {
                        if prev[i].abs() >= g.phi[i] {
                            assert!(s[i].abs() <= prev[i].abs() - 0.99 * g.q[i] * h, "t={t}: |s{i}| {} -> {}", prev[i], s[i]);
                        }
                    }
                }
                Some((t0, s0)) => {
                    for i in 0..2 {
                        let want = s0[i] * libm::exp(-(g.q[i] / g.phi[i] + g.p[i]) * (t - t0));
                        assert!((s[i] - want).abs() < 1e-9 + 1e-6 * s0[i].abs(), "t={t}: s{i} = {} vs {want}", s[i]);
                    }
                }
            }
            prev = s;
        }
        assert!(entered.is_some_and(|(t0, _)| t0 < 2.0), "never entered the layer: {entered:?}");
        let e = g.evaluate(&Pose::new(x[0], x[1], x[2]), Vector2::new(x[3], x[4]), &r.eval(t)).error;
        assert!(e.position() < 1e-6 && e.theta.abs() < 1e-6, "final error {e:?}");
    }

    #[test]
    fn validation_reports_every_bad_value() {
        let g = SmcGains { ky: -1.0, phi: [0.0, 0.1], ..SmcGains::default() };
        let mut keys = [""; 4];
        let mut n = 0;
        g.validate(&mut |v| {
            keys[n] = v.key;
            n += 1;
        });
        assert_eq!(&keys[..n], &["ky", "phi[0]"]);
    }

    /// The f32 instance against the f64 one on the same closed loop
    /// ([`ClosedLoop`](crate::closed_loop::ClosedLoop), ideal actuators, RK4): a circle started
    /// 0.3 m off (the surfaces start outside their boundary layers and enter them), a true robot
    /// 3 kg heavier than the model, 3 s at 1 kHz.
    ///
    /// Tolerance, relative to each column's scale `1 + max |x|`: 1e-4 for the state, 1e-3 for the
    /// torques and signals. f32 rounds at `u = 6e-8`; over 3000 ticks the rounding accumulates
    /// in the state to ~100 u (the loop is contracting), and the law multiplies state
    /// deviations by its gains (`Q/φ + P` = 30 1/s inside the layer, `K_y`, …), so the commands
    /// deviate ~10× more. Measured: 3e-6 (state), 7e-5 (torques, signals): a margin above 10,
    /// while a wrong term or literal gives ≥ 1e-2.
    #[test]
    fn f32_instance_agrees_with_f64_on_a_closed_loop() {
        fn run<T: Real>() -> std::vec::Vec<[f64; 13]> {
            let model = RobotParams::<T>::default();
            let truth = RobotParams { platform_mass: T::of(20.0), ..model };
            let c = SlidingMode::new(SmcGains::default(), model);
            let pose = Pose::new(T::zero(), T::of(-2.3), T::of(0.2));
            circle_rows(truth, c, pose, Vector2::zeros(), |_, _, _| {})
        }
        let (a, b) = (run::<f64>(), run::<f32>());
        assert!(a[0][9].abs() == 1.0 && a[2999][9].abs() < 1.0, "s₁ must start outside its layer and end inside");
        let (state, commands) = (worst_deviation(&a, &b, 0..5), worst_deviation(&a, &b, 5..13));
        std::println!("f32 vs f64: state {state:?}, commands and signals {commands:?}");
        assert!(state.0 < 1e-4 && commands.0 < 1e-3, "(deviation, column): state {state:?}, commands and signals {commands:?}");
    }
}
