//! Backstepping computed torque with integral action on the velocity error.
//!
//! The seed's computed torque ([`super::computed_torque`]; seed eqs. S-23, S-30, Fig. 3;
//! Fierro & Lewis 1995, "Control of a nonholonomic mobile robot: backstepping kinematics into
//! dynamics") with a PI instead of a P velocity loop — the textbook remedy for a constant model
//! error (e.g. Åström & Hägglund, *Advanced PID Control*, 2006, ch. 3 for the integral action
//! and its anti-windup):
//!
//! - kinematic level (Kanayama, S-19, S-20): `v_c`, `v̇_c`, velocity error `e_c = v_c − ν`;
//! - integral state `z = ∫ e_c dt` (`z_v` in m, `z_ω` in rad), by forward Euler over the
//!   control period: `z_{k+1} = z_k + T_c ż_k`;
//! - auxiliary input `u = v̇_c + K₄ e_c + K_I z`;
//! - linearising feedback with the nominal model (hats): `τ̄ = M̂ u + V̂(ω) ν + F̂(ν)`,
//!   `τ = B̄⁻¹ τ̄`.
//!
//! **Closed loop.** With `M̄ ν̇ + V̄(ω)ν + F̄(ν) = B̄τ + d` (d: what the model misses,
//! generalised force) the velocity error obeys `ė_c = −K₄ e_c − K_I z − M̂⁻¹ Δ` with
//! `Δ = d + (model error terms)`, i.e. per channel `z̈ + K₄ ż + K_I z = −Δ/M̂`. For a constant
//! `Δ` the loop settles at `e_c = 0`, `z = −Δ/(K_I M̂)`: no steady velocity error, hence no
//! steady tracking offset — what plain computed torque cannot do. The defaults
//! `K_I = K₄²/4` make each channel critically damped (double pole at `−K₄/2`). On the exact
//! model and without disturbances `Δ = 0` and the law is exact: `e_c` and `z` decay to zero.
//!
//! **Anti-windup** (both, by design):
//! - *clamping* (always on): after each Euler step `|z_i| ≤ z_max[i]`. It bounds the integral
//!   whatever happens (an actuator limit the law does not know — e.g. the simulator's
//!   `[simulation] torque_limit` or a motor's voltage limit —, a stalled wheel), so the
//!   integral term `K_I z` can never ask for more than `K_I z_max`;
//! - *back-calculation* (when the law is given a `torque_limit`): the law clamps its own wheel
//!   torques to `±τ_max` and feeds the unachieved part of the auxiliary input back into the
//!   integrator, `ż = e_c + (u_sat − u)/(K_I T_t)` per channel, with
//!   `u_sat − u = M̂⁻¹ B̄ (τ_sat − τ)` and tracking time `T_t`. While the command is saturated
//!   the integral therefore stops growing instead of winding up to `z_max`, and it is back at
//!   its equilibrium as soon as the saturation ends — a shorter and smaller overshoot after a
//!   long saturation than clamping alone gives (which only stops at `z_max`). Clamping stays as
//!   the last line of defence. While saturated, `ż = 0` at
//!   `K_I z = u_sat − v̇_c − (K₄ − K_I T_t) e_c`; the default `T_t = K₄/K_I` (the integral time
//!   of the PI) removes the `e_c` term, so `z` neither winds up nor winds the other way.
//!
//! A non-finite torque (a non-finite measurement) is reported through
//! [`Controller::fault`] rather than commanded.

use super::{Command, ControlInput, Controller, KinematicLaw, KinematicOutput, Signal};
use crate::params::{check_positive, RobotParams, Validate, Violation};
use crate::real::{self, Real};
use nalgebra::Vector2;

/// Gains of computed torque with integral action (`[controller.params.gains]` of
/// `kind = "computed_torque_pi"`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CtPiGains<T: Real = f64> {
    /// `K₄ = diag(k4[0], k4[1])`, 1/s: proportional gain of the velocity loop (v and ω), as in
    /// computed torque. Default `[10, 10]`.
    pub k4: [T; 2],
    /// `K_I = diag(ki[0], ki[1])`, 1/s²: integral gain on `z = ∫ e_c`. Default `[25, 25]`
    /// = `K₄²/4`, critical damping of `z̈ + K₄ ż + K_I z = 0`.
    pub ki: [T; 2],
    /// Clamp of the integral state, `|z_v| ≤ z_max[0]` (m) and `|z_ω| ≤ z_max[1]` (rad).
    /// Default `[0.2, 0.2]`: with the default `K_I` the integral can cancel a model error of up
    /// to 5 m/s² (5 rad/s²) of acceleration, several times what an unmodelled payload or
    /// friction needs on the default platform.
    pub z_max: [T; 2],
    /// Wheel-torque limit `τ_max` of the law, N·m: when set, each commanded wheel torque is
    /// clamped to `±τ_max` and the integrator is back-calculated (see the module docs).
    /// Default: none (no limit, clamping of `z` only). Set it to the actuator's limit.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub torque_limit: Option<T>,
    /// Tracking time `T_t` of the back-calculation, s: how fast the integral follows the
    /// saturation, `ż = e_c + (u_sat − u)/(K_I T_t)`. Default 0.4 = `K₄/K_I` (the PI's
    /// integral time): while saturated, `z` then settles within ~`T_t` at `K_I z = u_sat − v̇_c`,
    /// the integral term alone asking for what the wheels can give, whatever `e_c` is. Used
    /// only with a `torque_limit`.
    pub tracking_time: T,
}

impl<T: Real> Default for CtPiGains<T> {
    fn default() -> Self {
        Self {
            k4: [T::of(10.0), T::of(10.0)],
            ki: [T::of(25.0), T::of(25.0)],
            z_max: [T::of(0.2), T::of(0.2)],
            torque_limit: None,
            tracking_time: T::of(0.4),
        }
    }
}

impl<T: Real> Validate for CtPiGains<T> {
    /// Every gain, clamp, the tracking time and (when set) the torque limit finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("k4[0]", self.k4[0], report);
        check_positive("k4[1]", self.k4[1], report);
        check_positive("ki[0]", self.ki[0], report);
        check_positive("ki[1]", self.ki[1], report);
        check_positive("z_max[0]", self.z_max[0], report);
        check_positive("z_max[1]", self.z_max[1], report);
        if let Some(l) = self.torque_limit {
            check_positive("torque_limit", l, report);
        }
        check_positive("tracking_time", self.tracking_time, report);
    }
}

/// The signals of [`ComputedTorquePi`], in the order of its `read_signals`.
pub const CT_PI_SIGNALS: [Signal; 5] = [
    Signal { name: "ctpi_z_v_m", unit: "m", description: "integral state z_v = ∫ e_v dt" },
    Signal { name: "ctpi_z_omega_rad", unit: "rad", description: "integral state z_ω = ∫ e_ω dt" },
    Signal { name: "ctpi_ki_z_v_mps2", unit: "m/s²", description: "integral term K_I,v z_v of u_v" },
    Signal { name: "ctpi_ki_z_omega_radps2", unit: "rad/s²", description: "integral term K_I,ω z_ω of u_ω" },
    Signal { name: "ctpi_saturated_1", unit: "1", description: "1 when the law clamped a wheel torque to its torque_limit" },
];

/// Backstepping computed torque with integral action and anti-windup (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorquePi<T: Real = f64> {
    /// The kinematic law.
    pub law: KinematicLaw<T>,
    /// The gains.
    pub gains: CtPiGains<T>,
    /// What the controller believes the robot is (M̂, V̂, F̂, B̄).
    pub model: RobotParams<T>,
    /// Integral state `z = (z_v m, z_ω rad)`, as of the end of the last step.
    z: Vector2<T>,
    last: KinematicOutput<T>,
    /// The value of `z` the last command used (the logged one).
    z_used: Vector2<T>,
    saturated: bool,
    fault: Option<&'static str>,
}

impl<T: Real> ComputedTorquePi<T> {
    /// A controller with the given law, gains and nominal model; `z = 0`.
    pub fn new(law: KinematicLaw<T>, gains: CtPiGains<T>, model: RobotParams<T>) -> Self {
        let z = Vector2::zeros();
        Self { law, gains, model, z, last: KinematicOutput::default(), z_used: z, saturated: false, fault: None }
    }

    /// The integral state `z = (z_v m, z_ω rad)` the next step will use.
    pub fn integral(&self) -> Vector2<T> {
        self.z
    }

    /// The kinematic law's output at the last step.
    pub fn kinematic(&self) -> &KinematicOutput<T> {
        &self.last
    }
}

impl<T: Real> Controller<T> for ComputedTorquePi<T> {
    #[inline]
    fn step(&mut self, input: &ControlInput<T>) -> Command<T> {
        let g = &self.gains;
        let k = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let e_c = k.v_c - input.nu;
        let k4 = Vector2::from(g.k4);
        let ki = Vector2::from(g.ki);
        let u = k.v_c_dot + k4.component_mul(&e_c) + ki.component_mul(&self.z);
        let tau = crate::dynamics::computed_torque(&self.model, input.nu, u);
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            self.fault = Some("computed_torque_pi: non-finite torque (non-finite measurement or reference)");
            return Command::Torque(tau);
        }
        self.fault = None;
        // ż = e_c, plus the back-calculation term when the law's own torque limit is active.
        let mut z_dot = e_c;
        let mut tau_cmd = tau;
        self.saturated = false;
        if let Some(l) = g.torque_limit {
            tau_cmd = tau.map(|t| real::clamp(t, -l, l));
            if tau_cmd != tau {
                self.saturated = true;
                // u_sat − u = M̂⁻¹ B̄ (τ_sat − τ).
                let m = self.model.m_bar();
                let df = self.model.b_bar(tau_cmd - tau);
                let du = Vector2::new(df[0] / m[0], df[1] / m[1]);
                z_dot += Vector2::new(du[0] / (ki[0] * g.tracking_time), du[1] / (ki[1] * g.tracking_time));
            }
        }
        self.z_used = self.z;
        let z = self.z + z_dot * input.dt;
        self.z = Vector2::new(real::clamp(z[0], -g.z_max[0], g.z_max[0]), real::clamp(z[1], -g.z_max[1], g.z_max[1]));
        self.last = k;
        Command::Torque(tau_cmd)
    }

    fn reset(&mut self) {
        self.z = Vector2::zeros();
        self.z_used = Vector2::zeros();
        self.last = KinematicOutput::default();
        self.saturated = false;
        self.fault = None;
    }

    fn velocity_command(&self) -> Option<Vector2<T>> {
        Some(self.last.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &CT_PI_SIGNALS
    }

    fn read_signals(&self, out: &mut [T]) {
        let z = self.z_used;
        out[0] = z[0];
        out[1] = z[1];
        out[2] = self.gains.ki[0] * z[0];
        out[3] = self.gains.ki[1] * z[1];
        out[4] = if self.saturated { T::one() } else { T::zero() };
    }

    fn fault(&self) -> Option<&'static str> {
        self.fault
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::computed_torque::{ComputedTorque, CtGains};
    use crate::kinematics::Pose;
    use crate::params::Friction;
    use crate::reference::RefPoint;
    use crate::test_support::{circle_rows, worst_deviation};

    fn input(nu: Vector2<f64>) -> ControlInput {
        let reference = RefPoint { pose: Pose::new(0.3, -0.2, 0.1), v: 0.5, omega: 0.2, v_dot: 0.1, ..Default::default() };
        ControlInput { t: 0.0, dt: 1e-3, pose: Pose::default(), nu, reference }
    }

    /// With z = 0 the first command is exactly computed torque's, and z then holds T_c e_c.
    #[test]
    fn first_step_is_computed_torque_and_z_is_one_euler_step() {
        let model = RobotParams::default();
        let law = KinematicLaw::default();
        let mut pi = ComputedTorquePi::new(law, CtPiGains::default(), model);
        let mut ct = ComputedTorque::new(law, CtGains { k4: [10.0, 10.0] }, model);
        let inp = input(Vector2::new(0.1, -0.05));
        assert_eq!(pi.step(&inp), ct.step(&inp));
        let e_c = ct.kinematic().v_c - inp.nu;
        assert!((pi.integral() - e_c * 1e-3).norm() < 1e-15);
    }

    /// The integral term adds exactly B̄⁻¹ M̂ K_I z to the torque (linearity of the law in u).
    #[test]
    fn integral_term_adds_b_inv_m_ki_z() {
        let model = RobotParams::default();
        let g = CtPiGains::default();
        let mut a = ComputedTorquePi::new(KinematicLaw::default(), g, model);
        let mut b = a.clone();
        b.z = Vector2::new(0.01, -0.02);
        let inp = input(Vector2::new(0.2, 0.1));
        let (ta, tb) = (a.step(&inp).value(), b.step(&inp).value());
        let m = model.m_bar();
        let expected = model.b_bar_inv(Vector2::new(m[0] * g.ki[0] * 0.01, m[1] * g.ki[1] * -0.02));
        assert!((tb - ta - expected).norm() < 1e-12, "{:?} vs {:?}", tb - ta, expected);
    }

    /// The velocity loop alone, on a plant with an unmodelled constant force and friction:
    /// e_c → 0 and z → the closed form −Δ/(K_I M̂) (in u units), where plain computed torque
    /// keeps e_c = Δ/(K₄ M̂).
    #[test]
    fn integral_cancels_a_constant_model_error() {
        let model = RobotParams::default();
        let truth = RobotParams { friction: Friction { viscous: 0.0, coulomb: 0.2, smoothing: 0.1 }, ..model };
        let mut c = ComputedTorquePi::new(KinematicLaw::default(), CtPiGains::default(), model);
        // Reference: a straight line at constant 0.5 m/s, robot on it (e = 0), so only the
        // velocity loop acts. Simulate ν with the true dynamics (Euler, 1e-4 substeps).
        let d = Vector2::new(-3.0, 0.4); // extra generalised force the model does not know (N, N·m)
        let mut pose = Pose::default();
        let mut nu = Vector2::new(0.5, 0.0);
        let h = 1e-3;
        for k in 0..20_000 {
            let t = k as f64 * h;
            let reference = RefPoint { pose: Pose::new(0.5 * t, 0.0, 0.0), v: 0.5, ..Default::default() };
            let tau = c.step(&ControlInput { t, dt: h, pose, nu, reference }).value();
            for _ in 0..10 {
                let a = crate::dynamics::acceleration_from_force(&truth, truth.m_bar(), nu, truth.b_bar(tau) + d);
                pose = Pose::new(
                    pose.x + 1e-4 * nu[0] * pose.theta.cos(),
                    pose.y + 1e-4 * nu[0] * pose.theta.sin(),
                    pose.theta + 1e-4 * nu[1],
                );
                nu += a * 1e-4;
            }
        }
        // Total unmodelled force at the final speed: d minus the true friction (model has none).
        let delta = d - truth.friction_force(nu);
        let m = model.m_bar();
        let z_expected = Vector2::new(-delta[0] / (25.0 * m[0]), -delta[1] / (25.0 * m[1]));
        let e_c = c.kinematic().v_c - nu;
        assert!(e_c.norm() < 1e-5, "e_c = {e_c:?}");
        assert!((c.integral() - z_expected).norm() < 1e-3 * z_expected.norm(), "z {:?} vs {:?}", c.integral(), z_expected);
    }

    /// Clamping: a huge persistent velocity error drives z to ±z_max and no further.
    #[test]
    fn clamp_bounds_the_integral() {
        let g = CtPiGains { z_max: [0.05, 0.03], ..Default::default() };
        let mut c = ComputedTorquePi::new(KinematicLaw::default(), g, RobotParams::default());
        let inp = input(Vector2::new(-5.0, 5.0)); // e_c = v_c − ν: large positive v, negative ω
        for _ in 0..10_000 {
            c.step(&inp);
            assert!(c.integral()[0].abs() <= 0.05 && c.integral()[1].abs() <= 0.03);
        }
        assert_eq!(c.integral(), Vector2::new(0.05, -0.03));
    }

    /// Back-calculation: with a torque limit, the command stays within it, and while saturated
    /// the integral settles at the closed-form fixed point `K_I z = u_sat − v̇_c` (default
    /// `T_t = K₄/K_I`) instead of winding up to z_max.
    #[test]
    fn back_calculation_stops_windup() {
        let model = RobotParams::default();
        let lim = 0.5;
        let g = CtPiGains { torque_limit: Some(lim), z_max: [10.0, 10.0], ..Default::default() };
        let mut aw = ComputedTorquePi::new(KinematicLaw::default(), g, model);
        let mut plain = ComputedTorquePi::new(KinematicLaw::default(), CtPiGains { z_max: [10.0, 10.0], ..Default::default() }, model);
        let inp = input(Vector2::new(-0.5, 0.0)); // far too slow: both wheels saturate at +lim
        for _ in 0..5_000 {
            let tau = aw.step(&inp).value();
            assert_eq!(tau, Vector2::new(lim, lim));
            plain.step(&inp);
        }
        let e_c = aw.kinematic().v_c - inp.nu;
        // Without back-calculation z = 5 s · e_c and growing.
        assert!((plain.integral() - e_c * 5.0).norm() < 1e-9, "{:?}", plain.integral());
        // With it: u_sat = M̂⁻¹(B̄ τ_sat − V̂(ω)ν − F̂) = (2 lim/(r M̂₁₁), 0) here (ω = 0, no friction).
        let m = model.m_bar();
        let u_sat = Vector2::new(2.0 * lim / (model.wheel_radius * m[0]), 0.0);
        let z_fixed = (u_sat - aw.kinematic().v_c_dot) / 25.0;
        assert!((aw.integral() - z_fixed).norm() < 1e-6, "{:?} vs {:?}", aw.integral(), z_fixed);
    }

    #[test]
    fn validate_reports_every_bad_value() {
        let g = CtPiGains { k4: [0.0, 1.0], ki: [-1.0, f64::NAN], z_max: [0.0, 1.0], torque_limit: Some(0.0), tracking_time: 0.0 };
        let mut keys = std::vec::Vec::new();
        g.validate(&mut |v| keys.push(v.key));
        assert_eq!(keys, ["k4[0]", "ki[0]", "ki[1]", "z_max[0]", "torque_limit", "tracking_time"]);
        let mut n = 0;
        CtPiGains::<f64>::default().validate(&mut |_| n += 1);
        assert_eq!(n, 0);
    }

    #[test]
    fn non_finite_measurement_is_a_fault() {
        let mut c = ComputedTorquePi::new(KinematicLaw::default(), CtPiGains::default(), RobotParams::default());
        c.step(&input(Vector2::new(f64::NAN, 0.0)));
        assert!(c.fault().is_some());
        c.step(&input(Vector2::new(0.1, 0.0)));
        assert!(c.fault().is_none());
    }

    /// The f32 instance against the f64 one on the same closed loop
    /// ([`ClosedLoop`](crate::closed_loop::ClosedLoop), ideal actuators, RK4): a circle started
    /// 0.3 m off, a true robot 3 kg heavier with wheel friction the model lacks (so the integral
    /// works) and a torque limit that saturates in the transient (so the back-calculation
    /// works), 3 s at 1 kHz.
    ///
    /// Tolerance, relative to each column's scale `1 + max |x|`: 1e-4 for the state, 1e-3 for the
    /// torques and signals. f32 rounds at `u = 6e-8`; over 3000 ticks (4 RK4 stages each) the
    /// rounding accumulates in the state to ~100 u (the loop is contracting, so it does not
    /// grow), and the law multiplies state deviations by its gains (`B̄⁻¹ M̂ K₄`, `K_y`, … ~10 N·m
    /// per m/s or per m), so the commands deviate ~10× more. Measured: 6e-6 (state), 3e-5
    /// (torques, signals): a margin above 15, while a wrong term or literal gives ≥ 1e-2.
    #[test]
    fn f32_instance_agrees_with_f64_on_a_closed_loop() {
        fn run<T: Real>() -> (std::vec::Vec<[f64; 11]>, usize) {
            let model = RobotParams::<T>::default();
            let friction = Friction { viscous: T::of(0.02), coulomb: T::of(0.2), smoothing: T::of(0.1) };
            let truth = RobotParams { platform_mass: T::of(20.0), friction, ..model };
            let gains = CtPiGains { torque_limit: Some(T::of(1.5)), ..CtPiGains::default() };
            let c = ComputedTorquePi::new(KinematicLaw::default(), gains, model);
            let pose = Pose::new(T::zero(), T::of(-2.3), T::of(0.2));
            let mut saturated = 0;
            let rows = circle_rows(truth, c, pose, Vector2::zeros(), |_, _, sig| saturated += usize::from(sig[4] == T::one()));
            (rows, saturated)
        }
        let ((a, sat_a), (b, sat_b)) = (run::<f64>(), run::<f32>());
        assert!(sat_a > 100, "the torque limit must act: {sat_a} saturated ticks");
        let (state, commands) = (worst_deviation(&a, &b, 0..5), worst_deviation(&a, &b, 5..11));
        std::println!("f32 vs f64: state {state:?}, commands {commands:?}, saturated ticks {sat_a} / {sat_b}");
        assert!(state.0 < 1e-4 && commands.0 < 1e-3, "(deviation, column): state {state:?}, commands {commands:?}");
        assert!(sat_a.abs_diff(sat_b) <= 3, "saturated ticks: f64 {sat_a}, f32 {sat_b}");
    }
}
