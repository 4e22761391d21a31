//! Physics of the plant checked by invariants and closed forms (issue 2's "done when").

use nalgebra::Vector2;
use wmr_core::actuator::{Actuator, DcMotor};
use wmr_core::params::{Friction, RobotParams};
use wmr_core::plant::{self, ix, Plant, PlantState};
use wmr_core::Pose;
use wmr_sim::integrate::{rk4, rk4_step, DormandPrince};

fn robot(d: f64) -> RobotParams {
    RobotParams { com_offset: d, ..RobotParams::default() }
}

/// Integrates the plant with constant input and a time-dependent wheel-torque disturbance.
fn run_plant(p: &Plant, x0: PlantState, input: Vector2<f64>, tau_d: impl Fn(f64) -> Vector2<f64>, t_end: f64, h: f64) -> PlantState {
    let n = (t_end / h).round() as usize;
    rk4(|t, s: &PlantState| p.derivative(s, input, tau_d(t)), 0.0, x0, t_end, n)
}

#[test]
fn passive_robot_conserves_kinetic_energy_for_any_com_offset() {
    for d in [-0.1, 0.0, 0.05, 0.2] {
        let p = Plant { robot: robot(d), actuator: Actuator::Ideal };
        let mut x = plant::state(Pose::new(0.3, -0.2, 1.0), Vector2::new(0.8, 1.5));
        let e0 = p.robot.kinetic_energy(plant::nu(&x));
        let h = 1e-3;
        let mut f = |_t: f64, s: &PlantState| p.derivative(s, Vector2::zeros(), Vector2::zeros());
        let mut worst: f64 = 0.0;
        for k in 0..10_000 {
            x = rk4_step(&mut f, k as f64 * h, &x, h);
            let e = p.robot.kinetic_energy(plant::nu(&x));
            worst = worst.max(((e - e0) / e0).abs());
        }
        assert!(worst < 1e-9, "d = {d}: relative energy drift {worst:e}");
        // The Coriolis coupling really acts when d ≠ 0: ν is not constant, only the energy is.
        let nu = plant::nu(&x);
        if d != 0.0 {
            assert!((nu - Vector2::new(0.8, 1.5)).norm() > 1e-3, "d = {d}: ν did not change ({nu:?})");
        }
    }
}

#[test]
fn friction_dissipates_energy_monotonically() {
    let r = RobotParams { friction: Friction { viscous: 0.02, coulomb: 0.05, smoothing: 0.1 }, ..robot(0.05) };
    let p = Plant { robot: r, actuator: Actuator::Ideal };
    let mut x = plant::state(Pose::default(), Vector2::new(1.0, -2.0));
    let h = 1e-3;
    let mut f = |_t: f64, s: &PlantState| p.derivative(s, Vector2::zeros(), Vector2::zeros());
    let mut e_prev = r.kinetic_energy(plant::nu(&x));
    let e0 = e_prev;
    for k in 0..10_000 {
        x = rk4_step(&mut f, k as f64 * h, &x, h);
        let e = r.kinetic_energy(plant::nu(&x));
        assert!(e <= e_prev, "energy rose at step {k}: {e_prev} -> {e}");
        e_prev = e;
    }
    assert!(e_prev < 0.05 * e0, "friction barely acted: {e0} -> {e_prev}");
}

#[test]
fn constant_velocity_traces_exact_circle_and_line() {
    // d = 0: no Coriolis term, so ν stays constant with τ = 0 and A moves on an exact circle
    // of radius v/ω about the centre (x₀ − (v/ω) sin θ₀, y₀ + (v/ω) cos θ₀).
    let p = Plant { robot: robot(0.0), actuator: Actuator::Ideal };
    let (v, w, th0) = (0.6, 0.4, 0.7_f64);
    let x0 = plant::state(Pose::new(1.0, 2.0, th0), Vector2::new(v, w));
    let (cx, cy) = (1.0 - (v / w) * th0.sin(), 2.0 + (v / w) * th0.cos());
    let mut x = x0;
    let h = 1e-3;
    let mut f = |_t: f64, s: &PlantState| p.derivative(s, Vector2::zeros(), Vector2::zeros());
    for k in 0..20_000 {
        x = rk4_step(&mut f, k as f64 * h, &x, h);
        let r = ((x[ix::X] - cx).powi(2) + (x[ix::Y] - cy).powi(2)).sqrt();
        assert!((r - v / w).abs() < 1e-10, "radius {r} at step {k}");
    }
    let t = 20.0;
    let th = th0 + w * t;
    assert!((x[ix::X] - (cx + (v / w) * th.sin())).abs() < 1e-9);
    assert!((x[ix::Y] - (cy - (v / w) * th.cos())).abs() < 1e-9);
    // d ≠ 0: torques τ = B̄⁻¹ V̄(ω)ν cancel the coupling and ν stays constant: the same circle.
    let p = Plant { robot: robot(0.1), actuator: Actuator::Ideal };
    let tau = p.robot.b_bar_inv(p.robot.coriolis(w, Vector2::new(v, w)));
    let x = run_plant(&p, x0, tau, |_| Vector2::zeros(), 20.0, 1e-3);
    assert!((x[ix::X] - (cx + (v / w) * th.sin())).abs() < 1e-9 && (x[ix::Y] - (cy - (v / w) * th.cos())).abs() < 1e-9);
    // ω = 0: a straight line at speed v along θ₀.
    let x = run_plant(&p, plant::state(Pose::new(0.0, 0.0, th0), Vector2::new(v, 0.0)), Vector2::zeros(), |_| Vector2::zeros(), 10.0, 1e-3);
    assert!((x[ix::X] - 10.0 * v * th0.cos()).abs() < 1e-12 && (x[ix::Y] - 10.0 * v * th0.sin()).abs() < 1e-12);
    assert!((x[ix::THETA] - th0).abs() < 1e-15);
}

#[test]
fn equal_torques_from_rest_accelerate_straight() {
    for d in [0.0, 0.08] {
        let p = Plant { robot: robot(d), actuator: Actuator::Ideal };
        let tau = 0.4;
        let x = run_plant(&p, PlantState::zeros(), Vector2::new(tau, tau), |_| Vector2::zeros(), 3.0, 1e-3);
        let expected = 2.0 * tau * 3.0 / (p.robot.wheel_radius * p.robot.m_bar()[0]);
        assert!((x[ix::V] - expected).abs() < 1e-12 * expected, "v {} vs {expected}", x[ix::V]);
        assert_eq!(x[ix::OMEGA], 0.0);
        assert!((x[ix::X] - 0.5 * expected * 3.0).abs() < 1e-10);
    }
}

/// Opposite torques τ_R = −τ_L = τ from rest give a pure yaw torque T = 2Lτ/r.
///
/// d = 0: `ω(t) = α t` with `α = T/M̄₂₂` and `v ≡ 0`.
/// d ≠ 0: `M̄₁₁ v̇ = m_c d ω²` and `M̄₂₂ ω̇ = T − m_c d v ω`. With `a = m_c d/M̄₁₁` and
/// `b = m_c d/M̄₂₂`, successive approximation from ω ≈ αt gives `v ≈ a α² t³/3`, then
/// `ω̇ ≈ α − b a α³ t⁴/3` so `ω ≈ α t − a b α³ t⁵/15`, and `v̇ = a ω²` gives
/// `v ≈ a α² t³/3 − 2 a² b α⁴ t⁷/105`. The neglected terms are O((a b α² t⁴)²) relative; at
/// t = 0.3 s that is < 1e-4 for the default robot. The platform drifts forward (sign of d):
/// the centre of mass, turning about A, pulls A along.
#[test]
fn opposite_torques_turn_in_place_only_without_com_offset() {
    let tau = 0.5;
    let p = Plant { robot: robot(0.0), actuator: Actuator::Ideal };
    let x = run_plant(&p, PlantState::zeros(), Vector2::new(tau, -tau), |_| Vector2::zeros(), 2.0, 1e-3);
    let alpha = 2.0 * p.robot.half_track * tau / p.robot.wheel_radius / p.robot.m_bar()[1];
    assert!((x[ix::OMEGA] - alpha * 2.0).abs() < 1e-12);
    assert_eq!(x[ix::V], 0.0);

    for d in [0.05, -0.05] {
        let r = robot(d);
        let p = Plant { robot: r, actuator: Actuator::Ideal };
        let m = r.m_bar();
        let alpha = 2.0 * r.half_track * tau / r.wheel_radius / m[1];
        let a = r.platform_mass * d / m[0];
        let b = r.platform_mass * d / m[1];
        let t: f64 = 0.3;
        let x = run_plant(&p, PlantState::zeros(), Vector2::new(tau, -tau), |_| Vector2::zeros(), t, 1e-4);
        let v_series = a * alpha.powi(2) * t.powi(3) / 3.0 - 2.0 * a * a * b * alpha.powi(4) * t.powi(7) / 105.0;
        let w_series = alpha * t - a * b * alpha.powi(3) * t.powi(5) / 15.0;
        assert!(((x[ix::V] - v_series) / v_series).abs() < 1e-3, "d={d}: v {} vs series {v_series}", x[ix::V]);
        assert!(((x[ix::OMEGA] - w_series) / w_series).abs() < 1e-4, "d={d}: ω {} vs series {w_series}", x[ix::OMEGA]);
        assert_eq!(x[ix::V].signum(), d.signum());
    }
}

/// A non-trivial run: d ≠ 0, friction, DC motors with inductance, smooth voltage-like forcing
/// through a sinusoidal disturbance torque. RK4's global error falls 16× per halving of h.
#[test]
fn rk4_converges_at_fourth_order_and_agrees_with_dormand_prince() {
    let r = RobotParams { friction: Friction { viscous: 0.01, coulomb: 0.03, smoothing: 0.5 }, ..robot(0.07) };
    let p = Plant { robot: r, actuator: Actuator::Motor(DcMotor { inductance: 5e-3, ..DcMotor::default() }) };
    let u = Vector2::new(6.0, 3.0);
    let dist = |t: f64| Vector2::new(0.3 * (2.0 * t).sin(), -0.2 * (3.0 * t).cos());
    let x0 = plant::state(Pose::new(0.0, 0.0, 0.3), Vector2::new(0.1, 0.0));
    let t_end = 2.0;
    let reference = run_plant(&p, x0, u, dist, t_end, 5e-5);
    let err = |h: f64| (run_plant(&p, x0, u, dist, t_end, h) - reference).norm();
    let (e1, e2, e3) = (err(2e-3), err(1e-3), err(5e-4));
    for (a, b) in [(e1, e2), (e2, e3)] {
        let ratio = a / b;
        assert!((14.5..17.5).contains(&ratio), "error ratio {ratio} ({a:e} / {b:e})");
    }
    let dp = DormandPrince { rtol: 1e-12, atol: 1e-12, ..Default::default() };
    let (x_dp, _) = dp.integrate(|t, s: &PlantState| p.derivative(s, u, dist(t)), 0.0, x0, t_end).unwrap();
    let diff = (x_dp - reference).abs().max();
    assert!(diff < 1e-8, "Dormand–Prince vs RK4(h = 5e-5): {diff:e}");
}

#[test]
fn dc_motor_closed_forms() {
    let m = DcMotor::default();
    let r = robot(0.05);
    let u = 12.0;
    // Steady no-load speed: both wheels at U/(K_b N) once the current has died out
    // (no friction, so no load); mechanical time constant ≈ 50 ms, run 3 s.
    for inductance in [0.0, m.inductance] {
        let p = Plant { robot: r, actuator: Actuator::Motor(DcMotor { inductance, ..m }) };
        let x = run_plant(&p, PlantState::zeros(), Vector2::new(u, u), |_| Vector2::zeros(), 3.0, 1e-4);
        let phi = wmr_core::kinematics::wheel_speeds(&r, plant::nu(&x));
        let expect = u / (m.back_emf_constant * m.gear_ratio);
        assert!(((phi[0] - expect) / expect).abs() < 1e-6, "L_a = {inductance}: {} vs {expect}", phi[0]);
        assert!(((phi[1] - expect) / expect).abs() < 1e-6);
    }
    // Stall torque at zero speed: η N K_t U/R_a (algebraic current).
    let p = Plant { robot: r, actuator: Actuator::Motor(DcMotor { inductance: 0.0, ..m }) };
    let out = p.actuate(&PlantState::zeros(), Vector2::new(u, -u));
    let stall = m.efficiency * m.gear_ratio * m.torque_constant * u / m.resistance;
    assert!(((out.torque[0] - stall) / stall).abs() < 1e-12 && ((out.torque[1] + stall) / stall).abs() < 1e-12);
    assert!((m.stall_torque(u) - stall).abs() < 1e-12 * stall);
    // Current time constant L_a/R_a with the rotor held (φ̇ = 0): i(t) = (U/R_a)(1 − e^{−t R_a/L_a}).
    let tau_e = m.inductance / m.resistance;
    let i = rk4(
        |_t, i: &nalgebra::Vector1<f64>| nalgebra::Vector1::new(m.current_rate(u, i[0], 0.0)),
        0.0,
        nalgebra::Vector1::zeros(),
        tau_e,
        1000,
    );
    let expect = (u / m.resistance) * (1.0 - (-1.0f64).exp());
    assert!(((i[0] - expect) / expect).abs() < 1e-6, "i(τ_e) {} vs {expect}", i[0]);
}
