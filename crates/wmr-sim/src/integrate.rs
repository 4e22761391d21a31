//! ODE integrators, generic over the state size: classic fixed-step RK4 (the simulator's plant
//! integrator, §8) and adaptive Dormand–Prince 5(4) (the accuracy reference).
//!
//! Both integrate `ẋ = f(t, x)` with `x ∈ Rᴺ` stored as a `nalgebra::SVector<f64, N>`.
//!
//! The run loop integrates the plant through a [`PlantStepper`]: "integrate the plant over one
//! control period, the command held, the disturbance torques evaluated at the stage times" (§8
//! step 5), one call per tick. [`Rk4Plant`] is the fixed-step RK4 of §8 (with a five-state path
//! for ideal actuators), [`DpPlant`] the adaptive accuracy reference.

use crate::disturbance::{Disturbances, StageTorques, TorqueKind};
use nalgebra::{SVector, Vector2};
use wmr_core::plant::{self, Plant, PlantState, RigidState, RIGID_DIM};

pub use wmr_core::integrate::{rk4_step, rk4_step_at};

/// Integrates from `t0` to `t1` with `n` RK4 steps of equal size.
pub fn rk4<const N: usize, F>(mut f: F, t0: f64, x0: SVector<f64, N>, t1: f64, n: usize) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let h = (t1 - t0) / n as f64;
    let mut x = x0;
    for k in 0..n {
        x = rk4_step(&mut f, t0 + k as f64 * h, &x, h);
    }
    x
}

/// Settings of the adaptive Dormand–Prince 5(4) integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DormandPrince {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// Smallest step allowed before the integration is declared collapsed, s.
    pub h_min: f64,
    /// Largest step, s.
    pub h_max: f64,
    /// Step budget: more accepted+rejected steps than this is a failure.
    pub max_steps: usize,
}

impl Default for DormandPrince {
    fn default() -> Self {
        Self { rtol: 1e-9, atol: 1e-12, h_min: 1e-12, h_max: 0.1, max_steps: 10_000_000 }
    }
}

/// Why an adaptive integration stopped early.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationFailure {
    /// The step size fell below `h_min` (stiffness or a singularity near `t`).
    #[error("step size collapsed to {h:e} s at t = {t} s")]
    StepCollapse {
        /// Time reached, s.
        t: f64,
        /// Step size at failure, s.
        h: f64,
    },
    /// The state became non-finite.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time reached, s.
        t: f64,
    },
    /// More than `max_steps` steps.
    #[error("step budget exhausted at t = {t} s")]
    TooManySteps {
        /// Time reached, s.
        t: f64,
    },
}

/// Statistics of an adaptive integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DpStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

// Dormand & Prince (1980) coefficients (the Butcher tableau of "DOPRI5", Hairer, Nørsett &
// Wanner, Solving ODEs I, Table 5.2). FSAL: the 7th stage is f at the new point.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

impl DormandPrince {
    /// Integrates `ẋ = f(t, x)` from `(t0, x0)` to `t1` (≥ t0) with error control
    /// `‖err_i / (atol + rtol max(|x_i|, |x⁺_i|))‖_RMS ≤ 1` and the standard step-size
    /// controller (safety 0.9, factor limits 0.2 … 5). Returns the state at `t1` exactly.
    pub fn integrate<const N: usize, F>(
        &self,
        mut f: F,
        t0: f64,
        x0: SVector<f64, N>,
        t1: f64,
    ) -> Result<(SVector<f64, N>, DpStats), IntegrationFailure>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        let mut stats = DpStats::default();
        let mut t = t0;
        let mut x = x0;
        if t1 <= t0 {
            return Ok((x, stats));
        }
        let mut k1 = f(t, &x);
        let mut h = (self.h_max).min(1e-3 * (t1 - t0).max(1e-6));
        while t < t1 {
            if stats.accepted + stats.rejected >= self.max_steps {
                return Err(IntegrationFailure::TooManySteps { t });
            }
            let last = t + h >= t1;
            if last {
                h = t1 - t;
            }
            let k2 = f(t + C2 * h, &(x + k1 * (A21 * h)));
            let k3 = f(t + C3 * h, &(x + (k1 * A31 + k2 * A32) * h));
            let k4 = f(t + C4 * h, &(x + (k1 * A41 + k2 * A42 + k3 * A43) * h));
            let k5 = f(t + C5 * h, &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h));
            let k6 = f(t + h, &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h));
            let xn = x + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
            let k7 = f(t + h, &xn);
            let err = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let mut sum = 0.0;
            for i in 0..N {
                let sc = self.atol + self.rtol * x[i].abs().max(xn[i].abs());
                let r = err[i] / sc;
                sum += r * r;
            }
            let en = (sum / N as f64).sqrt();
            if !en.is_finite() {
                if !xn.iter().all(|v| v.is_finite()) && h <= self.h_min {
                    return Err(IntegrationFailure::NonFinite { t });
                }
                stats.rejected += 1;
                h *= 0.2;
                if h < self.h_min {
                    return Err(IntegrationFailure::StepCollapse { t, h });
                }
                continue;
            }
            let factor = (0.9 * libm::pow(en, -0.2)).clamp(0.2, 5.0);
            if en <= 1.0 {
                stats.accepted += 1;
                t = if last { t1 } else { t + h };
                x = xn;
                k1 = k7;
                h = (h * factor).min(self.h_max);
            } else {
                stats.rejected += 1;
                h *= factor.min(1.0);
                if h < self.h_min {
                    return Err(IntegrationFailure::StepCollapse { t, h });
                }
            }
        }
        Ok((x, stats))
    }
}

/// What one control period's integration needs; fixed over the period `[t, t + dt)`.
#[derive(Clone, Copy, Debug)]
pub struct Period<'a> {
    /// The true plant (after this tick's events).
    pub plant: &'a Plant,
    /// Its reduced inertia `diag(M̄)`, kg and kg·m² (`plant.robot.m_bar()`, computed once).
    pub m_bar: Vector2<f64>,
    /// The plant input held over the period (zero-order hold): wheel torques (N·m) for ideal
    /// actuators, voltages (V) for motors.
    pub input: Vector2<f64>,
    /// The run's disturbances (their wheel torques are evaluated at the stage times).
    pub dist: &'a Disturbances,
    /// Tick time `t_k`, s.
    pub t: f64,
    /// Control period `T_c`, s.
    pub dt: f64,
}

/// Integrates the plant over one control period: `x(t_k) → x(t_k + T_c)` with the command held
/// and the disturbance torques evaluated at each stage time (§8 step 5).
///
/// The run loop is generic over it (one monomorphised instantiation per stepper, `run.rs`), so
/// the RK4 loop carries no trace of the adaptive path: as a run-time branch inside it, the
/// Dormand–Prince path once cost the RK4 loop 20 %.
pub trait PlantStepper {
    /// The integrator's name, for a failure's message.
    const NAME: &'static str;

    /// Called once before the run's first period, with the run's disturbances (may allocate).
    fn start(&mut self, _dist: &Disturbances) {}

    /// Advances `x` from `p.t` to `p.t + p.dt`. On failure `x` is left as it was.
    fn advance(&mut self, p: &Period<'_>, x: &mut PlantState) -> Result<(), IntegrationFailure>;
}

/// The classic RK4 of §8: `substeps` steps of size `h` per control period, disturbance windows
/// gated on each step's bounds `[t0, t0 + h)` (see [`Disturbances::torque`]).
///
/// `RIGID = true` (ideal actuators only): integrates the five rigid-body states
/// ([`RigidState`], right-hand side [`plant::rigid_rate`]) instead of all seven. With ideal
/// actuators the currents' rate is exactly `+0` and nothing else depends on them, so the seven-
/// state RK4 leaves the first five entries exactly as the five-state one computes them (RK4 is
/// component-wise) and adds `(+0 + 2(+0 + +0) + +0)·h/6 = +0` to each current per step; this
/// path adds `+0.0` once per period, which is the same (`(x + 0) + 0 = x + 0` for every `x`).
/// Without disturbance torques the generalised input force `B̄(τ + 0)` is computed once per
/// period instead of at every stage (the same value each time). Tested against `RIGID = false`.
///
/// Disturbance torques that depend on time alone ([`TorqueKind::TimeOnly`]) are evaluated once
/// per stage time ([`StageTorques`]: RK4's stages 2 and 3 share theirs), band-limited noise by
/// rotating phasors on the half-step grid.
#[derive(Clone, Debug)]
pub struct Rk4Plant<const RIGID: bool> {
    h: f64,
    substeps: u32,
    torques: TorqueKind,
    grid: StageTorques,
}

impl<const RIGID: bool> Rk4Plant<RIGID> {
    /// A stepper with plant step `h` (s), `substeps` steps per control period, and the run's
    /// kind of disturbance torques.
    pub fn new(h: f64, substeps: u32, torques: TorqueKind) -> Self {
        Self { h, substeps, torques, grid: StageTorques::default() }
    }
}

impl PlantStepper for Rk4Plant<true> {
    const NAME: &'static str = "RK4";

    fn start(&mut self, dist: &Disturbances) {
        self.grid = dist.stage_torques(self.h);
    }

    #[inline(always)]
    fn advance(&mut self, p: &Period<'_>, x: &mut PlantState) -> Result<(), IntegrationFailure> {
        debug_assert!(matches!(p.plant.actuator, wmr_core::actuator::Actuator::Ideal));
        let (h, t, robot, m_bar, input) = (self.h, p.t, &p.plant.robot, p.m_bar, p.input);
        let nu = |s: &RigidState| Vector2::new(s[plant::ix::V], s[plant::ix::OMEGA]);
        let mut r: RigidState = x.fixed_rows::<RIGID_DIM>(0).into_owned();
        match self.torques {
            TorqueKind::None => {
                let f_b = robot.b_bar(input + Vector2::zeros());
                let mut f = |_: f64, s: &RigidState| plant::rigid_rate(robot, m_bar, s[plant::ix::THETA], nu(s), f_b);
                for j in 0..self.substeps {
                    r = rk4_step(&mut f, t + j as f64 * h, &r, h);
                }
            }
            TorqueKind::TimeOnly => {
                self.grid.begin_period(p.dist, t);
                for j in 0..self.substeps {
                    let t0 = t + j as f64 * h;
                    let td = self.grid.stage_torques(p.dist, t0, h, robot);
                    let mut f = |i: usize, _: f64, s: &RigidState| {
                        plant::rigid_rate(robot, m_bar, s[plant::ix::THETA], nu(s), robot.b_bar(input + td[i]))
                    };
                    r = rk4_step_at(&mut f, t0, &r, h);
                }
            }
            TorqueKind::StateDependent => {
                for j in 0..self.substeps {
                    let t0 = t + j as f64 * h;
                    let mut f = |ts: f64, s: &RigidState| {
                        let td = p.dist.torque(ts, t0, t0 + h, robot, nu(s));
                        plant::rigid_rate(robot, m_bar, s[plant::ix::THETA], nu(s), robot.b_bar(input + td))
                    };
                    r = rk4_step(&mut f, t0, &r, h);
                }
            }
        }
        x.fixed_rows_mut::<RIGID_DIM>(0).copy_from(&r);
        x[plant::ix::I_R] += 0.0;
        x[plant::ix::I_L] += 0.0;
        Ok(())
    }
}

impl PlantStepper for Rk4Plant<false> {
    const NAME: &'static str = "RK4";

    fn start(&mut self, dist: &Disturbances) {
        self.grid = dist.stage_torques(self.h);
    }

    #[inline(always)]
    fn advance(&mut self, p: &Period<'_>, x: &mut PlantState) -> Result<(), IntegrationFailure> {
        let (h, t, pl, m_bar, input) = (self.h, p.t, p.plant, p.m_bar, p.input);
        match self.torques {
            TorqueKind::None => {
                let mut f = |_: f64, s: &PlantState| pl.derivative_with(m_bar, s, input, Vector2::zeros());
                for j in 0..self.substeps {
                    *x = rk4_step(&mut f, t + j as f64 * h, x, h);
                }
            }
            TorqueKind::TimeOnly => {
                self.grid.begin_period(p.dist, t);
                for j in 0..self.substeps {
                    let t0 = t + j as f64 * h;
                    let td = self.grid.stage_torques(p.dist, t0, h, &pl.robot);
                    let mut f = |i: usize, _: f64, s: &PlantState| pl.derivative_with(m_bar, s, input, td[i]);
                    *x = rk4_step_at(&mut f, t0, x, h);
                }
            }
            TorqueKind::StateDependent => {
                for j in 0..self.substeps {
                    let t0 = t + j as f64 * h;
                    let mut f = |ts: f64, s: &PlantState| {
                        pl.derivative_with(m_bar, s, input, p.dist.torque(ts, t0, t0 + h, &pl.robot, plant::nu(s)))
                    };
                    *x = rk4_step(&mut f, t0, x, h);
                }
            }
        }
        Ok(())
    }
}

/// The accuracy reference: adaptive Dormand–Prince steps over the whole control period, the
/// disturbance windows gated on the period's bounds `[t_k, t_k + T_c)`. A collapsing step is a
/// result (the run stops as diverged).
#[derive(Clone, Copy, Debug)]
pub struct DpPlant {
    dp: DormandPrince,
    torques: bool,
}

impl DpPlant {
    /// A stepper with these settings; `torques`: whether the run has disturbance torques.
    pub fn new(dp: DormandPrince, torques: TorqueKind) -> Self {
        Self { dp, torques: torques != TorqueKind::None }
    }
}

impl PlantStepper for DpPlant {
    const NAME: &'static str = "Dormand-Prince";

    fn advance(&mut self, p: &Period<'_>, x: &mut PlantState) -> Result<(), IntegrationFailure> {
        let (t, t1, pl) = (p.t, p.t + p.dt, p.plant);
        let f = |ts: f64, s: &PlantState| {
            let td = if self.torques { p.dist.torque(ts, t, t1, &pl.robot, plant::nu(s)) } else { Vector2::zeros() };
            pl.derivative_with(p.m_bar, s, p.input, td)
        };
        *x = self.dp.integrate(f, t, *x, t1)?.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Harmonic oscillator: exact solution known; RK4 error ratio per halving ≈ 2⁴ = 16.
    #[test]
    fn rk4_is_fourth_order_on_oscillator() {
        let f = |_t: f64, x: &Vector2<f64>| Vector2::new(x[1], -x[0]);
        let exact = Vector2::new(5.0f64.cos(), -5.0f64.sin());
        let err = |n: usize| (rk4(f, 0.0, Vector2::new(1.0, 0.0), 5.0, n) - exact).norm();
        for n in [50, 100, 200] {
            let ratio = err(n) / err(2 * n);
            assert!((ratio - 16.0).abs() < 1.0, "n={n}: ratio {ratio}");
        }
    }

    /// Dormand–Prince at tight tolerance reproduces a closed form (time-varying, nonlinear:
    /// ẋ = −2 t x², x(0)=1 → x = 1/(1+t²)) to near its tolerance.
    #[test]
    fn dopri_matches_closed_form() {
        let dp = DormandPrince { rtol: 1e-11, atol: 1e-13, ..Default::default() };
        let f = |t: f64, x: &nalgebra::Vector1<f64>| nalgebra::Vector1::new(-2.0 * t * x[0] * x[0]);
        let (x, stats) = dp.integrate(f, 0.0, nalgebra::Vector1::new(1.0), 3.0).unwrap();
        assert!((x[0] - 0.1).abs() < 1e-10, "{}", x[0]);
        assert!(stats.accepted > 10);
    }

    /// A finite-time blow-up (ẋ = x², x(0) = 1, singular at t = 1) is reported, not hidden.
    #[test]
    fn dopri_reports_step_collapse() {
        let dp = DormandPrince::default();
        let f = |_t: f64, x: &nalgebra::Vector1<f64>| nalgebra::Vector1::new(x[0] * x[0]);
        let r = dp.integrate(f, 0.0, nalgebra::Vector1::new(1.0), 2.0);
        match r {
            Err(IntegrationFailure::StepCollapse { t, .. })
            | Err(IntegrationFailure::NonFinite { t })
            | Err(IntegrationFailure::TooManySteps { t }) => {
                assert!((t - 1.0).abs() < 1e-3, "stopped at {t}")
            }
            Ok((x, _)) => panic!("blow-up not detected: {x}"),
        }
    }
}
