//! Closed-loop tests of `kind = "computed_torque_pi"`.
use crate::common;

use common::{builtin_text, rms_after, run_builtin, run_text, signal};
use wmr_sim::run::RunStatus;

const ENTRY: &str = "[[controller]]\nkind = \"computed_torque_pi\"\n";

fn after_transient(rec: &wmr_sim::runner::RunRecord) -> f64 {
    assert!(matches!(rec.status, RunStatus::Completed), "{}: {:?}", rec.name, rec.status);
    rec.metrics.pos_rms_after_transient_m.expect("run covers the transient")
}

/// (a) Exact model, offset starts: computed torque with integral action is exact, RMS < 1 mm.
#[test]
fn converges_on_exact_model() {
    for name in ["line", "circle", "figure_eight"] {
        let rec = run_builtin(name, "", ENTRY);
        let rms = after_transient(&rec);
        println!("{name}: RMS after transient {rms:.3e} m");
        assert!(rms < 1e-3, "{name}: {rms}");
        // On the exact model the integral has nothing to cancel: it returns to ~0.
        let z = signal(&rec, "ctpi_z_v_m");
        assert!(z.last().unwrap().abs() < 1e-4, "{name}: final z_v {}", z.last().unwrap());
    }
}

/// (b) `study_line`: 8 kg payload and wheel friction the model does not know. Plain computed
/// torque keeps an offset (≈ 2 cm); the integral removes it.
#[test]
fn removes_the_offset_of_computed_torque_on_study_line() {
    let text = format!("{}\n[[controller]]\nkind = \"computed_torque\"\n{ENTRY}", builtin_text("study_line"));
    let runs = run_text(&text);
    let (ct, pi) = (&runs[0], &runs[1]);
    let (rms_ct, rms_pi) = (after_transient(ct), after_transient(pi));
    println!("study_line: computed_torque {rms_ct:.4e} m, computed_torque_pi {rms_pi:.4e} m");
    assert!(rms_ct > 0.01, "the model error should show in plain computed torque: {rms_ct}");
    assert!(rms_pi < 1e-4, "{rms_pi}");
    // The integral settles where it cancels the unmodelled friction: z_v ≈ −Δ_v/(K_I M̂₁₁)
    // with Δ_v = −F̄_v(true) at 0.5 m/s (the payload needs no force at constant speed).
    let robot = wmr_core::params::RobotParams {
        platform_mass: 25.0,
        com_offset: 0.0788,
        platform_inertia: 0.5811,
        friction: wmr_core::params::Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 },
        ..Default::default()
    };
    let f = robot.friction_force(wmr_core::nalgebra::Vector2::new(0.5, 0.0));
    let model = wmr_core::params::RobotParams::<f64>::default();
    let z_expected = f[0] / (25.0 * model.m_bar()[0]);
    let z = *signal(pi, "ctpi_z_v_m").last().unwrap();
    println!("study_line: final z_v {z:.5} m, closed form {z_expected:.5} m");
    assert!((z - z_expected).abs() < 0.01 * z_expected, "{z} vs {z_expected}");
}

/// (c) Anti-windup: a wheel-torque limit of 1 N·m on `study_line` (the start asks for ~4 N·m;
/// `[simulation] torque_limit`). Three runs of the same law:
/// - `aw`: the law told the limit (back-calculation) plus its default clamp;
/// - `clamp`: the default clamp only (the law does not know the limit);
/// - `free`: neither (a clamp too large to act).
///
/// With anti-windup z stays within `z_max` on every row and the robot recovers to sub-millimetre
/// tracking; back-calculation keeps z well inside the clamp. Without it the integral winds up
/// during the saturation and the robot never recovers (the test that shows the need).
#[test]
fn anti_windup_bounds_the_integral_and_recovers() {
    let lim = 1.0;
    let z_max = 0.2; // the default clamp, both channels
    let base = builtin_text("study_line").replace("[simulation]\n", &format!("[simulation]\ntorque_limit = {lim}\n"));
    let text = format!(
        "{base}\n{ENTRY}name = \"aw\"\n[controller.params.gains]\ntorque_limit = {lim}\n\
         \n{ENTRY}name = \"clamp\"\n\
         \n{ENTRY}name = \"free\"\n[controller.params.gains]\nz_max = [1e6, 1e6]\n"
    );
    let runs = run_text(&text);
    let peak = |rec: &wmr_sim::runner::RunRecord, name: &str| signal(rec, name).iter().fold(0.0f64, |m, z| m.max(z.abs()));
    for rec in &runs {
        let sat = rec.rows.iter().filter(|r| r.saturated).count();
        println!(
            "{}: saturated rows {sat}, peak |z_v| {:.4} m, peak |z_ω| {:.4} rad, RMS after transient {:.3e} m",
            rec.name,
            peak(rec, "ctpi_z_v_m"),
            peak(rec, "ctpi_z_omega_rad"),
            rms_after(rec, 6.0)
        );
    }
    let (aw, clamp, free) = (&runs[0], &runs[1], &runs[2]);
    assert!(aw.rows.iter().filter(|r| r.saturated).count() > 500, "the limit should be hit at the start");
    for rec in [aw, clamp] {
        for name in ["ctpi_z_v_m", "ctpi_z_omega_rad"] {
            assert!(peak(rec, name) <= z_max, "{}: {name} left the clamp", rec.name);
        }
        let rms = after_transient(rec);
        assert!(rms < 1e-3, "{}: did not recover: {rms}", rec.name);
        // Saturation over by 6 s: no saturated row after it.
        assert!(rec.rows.iter().filter(|r| r.t > 6.0).all(|r| !r.saturated), "{}: still saturated", rec.name);
    }
    // Back-calculation stops the integral before the clamp does.
    for name in ["ctpi_z_v_m", "ctpi_z_omega_rad"] {
        assert!(peak(aw, name) < 0.75 * z_max, "aw: {name} reached {}", peak(aw, name));
    }
    // The integral left free winds up and the robot does not recover.
    assert!(peak(free, "ctpi_z_v_m") > 1.0, "free: {}", peak(free, "ctpi_z_v_m"));
    assert!(rms_after(free, 6.0) > 0.01, "free recovered: {}", rms_after(free, 6.0));
}

/// Bad parameters are reported with their full key.
#[test]
fn bad_params_are_reported() {
    let text =
        format!("{}\n{ENTRY}[controller.params.gains]\nki = [0.0, 1.0]\n[controller.params.kinematic]\nky = -1.0\n", builtin_text("line"));
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    assert!(err.contains("params.gains.ki[0]") && err.contains("params.kinematic.ky"), "{err}");
}
