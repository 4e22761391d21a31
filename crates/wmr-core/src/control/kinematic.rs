//! The kinematic tracking law of Kanayama et al. (1990), seed eqs. S-17 … S-20.
//!
//! Tracking error in the body frame (S-17, S-18):
//! `e = (e_x, e_y, e_θ) = T_e(θ)(q_r − q)` with `e_θ` wrapped to (−π, π].
//!
//! Velocity command (S-19):
//! `v_c = (v_r cos e_θ + K_x e_x,  ω_r + K_y v_r e_y + K_θ v_r sin e_θ)`.
//!
//! Its time derivative, computed analytically from the error dynamics (S-20) with the measured ν
//! (never by finite differences):
//! `ė_x = ω e_y − v + v_r cos e_θ`, `ė_y = −ω e_x + v_r sin e_θ`, `ė_θ = ω_r − ω`, so
//! `v̇_c₁ = v̇_r cos e_θ − v_r sin e_θ ė_θ + K_x ė_x` and
//! `v̇_c₂ = ω̇_r + K_y(v̇_r e_y + v_r ė_y) + K_θ(v̇_r sin e_θ + v_r cos e_θ ė_θ)`.
//!
//! Lyapunov function `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y`; for a robot that follows `v_c`
//! exactly, `V̇₁ = −K_x e_x² − (K_θ v_r/K_y) sin² e_θ ≤ 0` (for `v_r ≥ 0`).

use crate::kinematics::Pose;
use crate::real::{self, Real};
use crate::reference::RefPoint;
use crate::wrap_angle;
use nalgebra::Vector2;

/// Body-frame tracking error (S-18).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrackingError<T: Real = f64> {
    /// Along-track error `e_x`, m (positive: the reference is ahead).
    pub x: T,
    /// Cross-track error `e_y`, m (positive: the reference is to the left).
    pub y: T,
    /// Heading error `e_θ = wrap(θ_r − θ)`, rad.
    pub theta: T,
}

impl<T: Real> TrackingError<T> {
    /// `T_e(θ)(q_r − q)` with the heading difference wrapped (S-18).
    #[inline]
    pub fn between(pose: &Pose<T>, reference: &Pose<T>) -> Self {
        let (s, c) = real::sincos(pose.theta);
        let dx = reference.x - pose.x;
        let dy = reference.y - pose.y;
        Self { x: c * dx + s * dy, y: -s * dx + c * dy, theta: wrap_angle(reference.theta - pose.theta) }
    }

    /// Euclidean position error `√(e_x² + e_y²)`, m.
    #[inline]
    pub fn position(&self) -> T {
        real::sqrt(self.x * self.x + self.y * self.y)
    }
}

/// Kanayama's Lyapunov function of the tracking error, `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y`
/// (m²; Kanayama et al. 1990, restated in MODEL §7), for a kinematic law with cross-track
/// gain `ky` (1/m²).
#[inline]
pub fn lyapunov_v1<T: Real>(e: &TrackingError<T>, ky: T) -> T {
    T::of(0.5) * (e.x * e.x + e.y * e.y) + (T::one() - real::cos(e.theta)) / ky
}

/// Gains of the kinematic law (S-19). All must be > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct KinematicLaw<T: Real = f64> {
    /// `K_x`, 1/s: along-track error → speed. Default 2. Typical 1–10.
    pub kx: T,
    /// `K_y`, 1/m²: cross-track error → yaw rate (scaled by v_r). Default 16. Typical 4–100;
    /// the linearised cross-track loop has natural frequency `v_r √K_y`.
    pub ky: T,
    /// `K_θ`, 1/m: heading error → yaw rate (scaled by v_r). Default 8 = 2√K_y, critical damping
    /// of the linearised cross-track loop `ë_y + K_θ v_r ė_y + K_y v_r² e_y = 0`.
    pub ktheta: T,
}

impl<T: Real> Default for KinematicLaw<T> {
    fn default() -> Self {
        Self { kx: T::of(2.0), ky: T::of(16.0), ktheta: T::of(8.0) }
    }
}

/// What the kinematic law computes at a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KinematicOutput<T: Real = f64> {
    /// Tracking error (S-18).
    pub error: TrackingError<T>,
    /// Velocity command `v_c` (S-19), (m/s, rad/s).
    pub v_c: Vector2<T>,
    /// Its analytic time derivative `v̇_c`, (m/s², rad/s²).
    pub v_c_dot: Vector2<T>,
}

impl<T: Real> KinematicLaw<T> {
    /// `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y` ([`lyapunov_v1`] with this law's `K_y`).
    #[inline]
    pub fn lyapunov(&self, e: &TrackingError<T>) -> T {
        lyapunov_v1(e, self.ky)
    }

    /// Error dynamics (S-20) at measured body velocities `nu`: `(ė_x, ė_y, ė_θ)`.
    #[inline]
    pub fn error_rate(e: &TrackingError<T>, nu: Vector2<T>, r: &RefPoint<T>) -> TrackingError<T> {
        Self::error_rate_with(e, real::sincos(e.theta), nu, r)
    }

    /// [`error_rate`](Self::error_rate) with `(sin e_θ, cos e_θ)` already computed.
    #[inline(always)]
    pub fn error_rate_with(e: &TrackingError<T>, (s, c): (T, T), nu: Vector2<T>, r: &RefPoint<T>) -> TrackingError<T> {
        TrackingError { x: nu[1] * e.y - nu[0] + r.v * c, y: -nu[1] * e.x + r.v * s, theta: r.omega - nu[1] }
    }

    /// Evaluates the law (S-19) and its analytic derivative at a measured pose and velocity.
    #[inline(always)]
    pub fn evaluate(&self, pose: &Pose<T>, nu: Vector2<T>, r: &RefPoint<T>) -> KinematicOutput<T> {
        let e = TrackingError::between(pose, &r.pose);
        let sc = real::sincos(e.theta);
        let ed = Self::error_rate_with(&e, sc, nu, r);
        let (v_c, v_c_dot) = self.command(&e, sc, &ed, r);
        // V₁ is not part of the output: no controller needs it at every tick (a `cos`); the
        // logs compute it from the true error ([`lyapunov_v1`]).
        KinematicOutput { error: e, v_c, v_c_dot }
    }

    /// `v_c` (S-19) and `v̇_c` from the error `e`, `(sin e_θ, cos e_θ)` and the error rate `ed`
    /// ([`error_rate`](Self::error_rate)): what [`evaluate`](Self::evaluate) computes, for a
    /// controller that has those already.
    #[inline(always)]
    pub fn command(&self, e: &TrackingError<T>, (s, c): (T, T), ed: &TrackingError<T>, r: &RefPoint<T>) -> (Vector2<T>, Vector2<T>) {
        let v_c = Vector2::new(r.v * c + self.kx * e.x, r.omega + self.ky * r.v * e.y + self.ktheta * r.v * s);
        let v_c_dot = Vector2::new(
            r.v_dot * c - r.v * s * ed.theta + self.kx * ed.x,
            r.omega_dot + self.ky * (r.v_dot * e.y + r.v * ed.y) + self.ktheta * (r.v_dot * s + r.v * c * ed.theta),
        );
        (v_c, v_c_dot)
    }
}

impl<T: Real> crate::params::Validate for KinematicLaw<T> {
    /// Every gain finite and > 0.
    fn validate(&self, report: &mut dyn FnMut(crate::params::Violation)) {
        crate::params::check_positive("kx", self.kx, report);
        crate::params::check_positive("ky", self.ky, report);
        crate::params::check_positive("ktheta", self.ktheta, report);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::kinematics::pose_rate;
    use crate::reference::{Circle, FigureEight, Reference};
    use proptest::prelude::*;

    /// Integrates the unicycle `q̇ = S(q) ν` with ν held over `[t, t+h]`, exactly (arc); shared
    /// by the tests of the kinematic-level laws.
    pub(crate) fn unicycle_step(p: &Pose, nu: Vector2<f64>, h: f64) -> Pose {
        let (v, w) = (nu[0], nu[1]);
        if w.abs() < 1e-9 {
            let q = pose_rate(p.theta, nu);
            return Pose::new(p.x + q[0] * h, p.y + q[1] * h, p.theta + w * h);
        }
        let th = p.theta + w * h;
        Pose::new(p.x + (v / w) * (libm::sin(th) - libm::sin(p.theta)), p.y - (v / w) * (libm::cos(th) - libm::cos(p.theta)), th)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// A robot that follows v_c exactly (ν := v_c, held for one tick): V₁ never increases
        /// between ticks by more than the discretisation allows, and the error converges — to
        /// < 1e-6 on references of constant curvature (lines and circles, which a held ν
        /// follows exactly), and to the O(T_c) residual of the zero-order hold on the
        /// figure-eight, whose curvature changes within a tick.
        ///
        /// Bound: with ZOH over h the exact V̇₁ ≤ 0 holds at the tick; inside the tick V̇₁ drifts
        /// by at most `h · sup|V̈₁|`, so `V₁(k+1) − V₁(k) ≤ ½ h² sup|V̈₁|`. We bound `|V̈₁|` by a
        /// generous `C (1 + V₁)` with C = 50 for the gains and speeds sampled here.
        #[test]
        fn lyapunov_decreases_and_errors_converge(
            kx in 0.5..5.0f64, ky in 4.0..40.0f64, kth_rel in 0.7..1.5f64,
            ex in -1.0..1.0f64, ey in -1.0..1.0f64, eth in -1.2..1.2f64,
            radius in 1.5..400.0f64, speed in 0.3..0.8f64, eight in any::<bool>(), clockwise in any::<bool>(),
        ) {
            let law = KinematicLaw { kx, ky, ktheta: kth_rel * 2.0 * libm::sqrt(ky) };
            let circle = Circle { centre: [0.0, 0.0], radius, speed, start_angle: 0.0, clockwise };
            let fig = FigureEight { centre: [0.0, 0.0], amplitude: radius.min(4.0), frequency: speed / radius.min(4.0) };
            let reference: &dyn Reference = if eight { &fig } else { &circle };
            let r0 = reference.eval(0.0);
            // Start pose: the reference pose displaced by the body-frame error (ex, ey, eθ).
            let th = r0.pose.theta - eth;
            let (s, c) = libm::sincos(th);
            let mut pose = Pose::new(r0.pose.x - (c * ex - s * ey), r0.pose.y - (s * ex + c * ey), th);
            let h = 1e-3;
            let mut nu = Vector2::zeros();
            let mut v1_prev = f64::INFINITY;
            let mut t = 0.0;
            for _ in 0..120_000 {
                let out = law.evaluate(&pose, nu, &reference.eval(t));
                let v1 = law.lyapunov(&out.error);
                let slack = 0.5 * h * h * 50.0 * (1.0 + v1);
                prop_assert!(v1 <= v1_prev + slack, "V1 rose at t={t}: {} -> {}", v1_prev, v1);
                v1_prev = v1;
                nu = out.v_c;
                pose = unicycle_step(&pose, nu, h);
                t += h;
            }
            let e = law.evaluate(&pose, nu, &reference.eval(t)).error;
            let tol = if eight { 2e-4 } else { 1e-6 };
            prop_assert!(e.x.abs() < tol && e.y.abs() < tol && e.theta.abs() < tol, "final error {:?}", e);
        }
    }

    /// The analytic v̇_c equals the time derivative of v_c along a trajectory where the measured
    /// ν is the true velocity: checked with a central difference on a smooth (non-ZOH) motion.
    #[test]
    fn analytic_vc_dot_matches_central_difference() {
        let law = KinematicLaw::default();
        let reference = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.3 };
        // A smooth robot motion: pose(t) from a chosen smooth ν(t) = (0.5 + 0.1 sin t, 0.3 cos 2t),
        // integrated with a fine RK-free exact-enough stepper (h = 1e-5) so ν is known exactly.
        let nu_of = |t: f64| Vector2::new(0.5 + 0.1 * libm::sin(t), 0.3 * libm::cos(2.0 * t));
        let h = 1e-5;
        let mut pose = Pose::new(0.3, -0.4, 0.2);
        let mut poses = [(0.0, pose); 3];
        let mut t = 0.0;
        let checks = [1.0, 2.5, 4.0];
        let mut ci = 0;
        while ci < checks.len() {
            // Midpoint rule for the unicycle: second order, ample at h = 1e-5.
            let nm = nu_of(t + 0.5 * h);
            let thm = pose.theta + 0.5 * h * nm[1];
            pose = Pose::new(pose.x + h * nm[0] * libm::cos(thm), pose.y + h * nm[0] * libm::sin(thm), pose.theta + h * nm[1]);
            t += h;
            poses[0] = poses[1];
            poses[1] = poses[2];
            poses[2] = (t, pose);
            if poses[0].0 > 0.0 && (poses[1].0 - checks[ci]).abs() < 0.5 * h {
                let (ta, pa) = poses[0];
                let (tm, pm) = poses[1];
                let (tb, pb) = poses[2];
                let a = law.evaluate(&pa, nu_of(ta), &reference.eval(ta)).v_c;
                let b = law.evaluate(&pb, nu_of(tb), &reference.eval(tb)).v_c;
                let fd = (b - a) / (tb - ta);
                let an = law.evaluate(&pm, nu_of(tm), &reference.eval(tm)).v_c_dot;
                assert!((fd - an).norm() < 1e-4 * (1.0 + an.norm()), "t={tm}: fd {fd:?} analytic {an:?}");
                ci += 1;
            }
        }
    }

    #[test]
    fn heading_error_wraps_across_pi() {
        let p = Pose::new(0.0, 0.0, 3.1);
        let r = Pose::new(0.0, 0.0, -3.1);
        let e = TrackingError::between(&p, &r);
        assert!((e.theta - (2.0 * core::f64::consts::PI - 6.2)).abs() < 1e-12);
    }
}
