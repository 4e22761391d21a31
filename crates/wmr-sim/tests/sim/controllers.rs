//! Closed-loop behaviour of the three controllers (issue 3's "done when").

use std::path::PathBuf;
use wmr_core::control::{Command, ControlInput, Controller, KinematicOutput};
use wmr_sim::build::AnyController;
use wmr_sim::log::LogRow;
use wmr_sim::run::{simulate, LyapunovObserver};
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};
use wmr_sim::scenario;

fn prepare(toml: &str) -> Prepared {
    Prepared::new(scenario::parse(toml, "test.toml", PathBuf::from(".")).unwrap_or_else(|e| panic!("{e}"))).unwrap()
}

fn run_all(toml: &str) -> Vec<RunRecord> {
    prepare(toml).run_all(&RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).unwrap()
}

fn rms_pos(rows: &[LogRow], t0: f64) -> f64 {
    let v: Vec<f64> = rows.iter().filter(|r| r.t >= t0).map(|r| r.error[0].powi(2) + r.error[1].powi(2)).collect();
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

/// Worst deviation of e_c from e_c(0) e^{−k t} (per channel, relative to |e_c(0)|) over the first
/// 1.5 s of a computed-torque run with an exact model, at control period = plant step = `dt`.
fn ct_exponential_deviation(dt: f64) -> (f64, RunRecord) {
    let rec = run_all(&format!(
        r#"
        name = "ct"
        [simulation]
        duration = 15.0
        plant_step = {dt}
        control_period = {dt}
        [initial]
        pose = [0.0, -0.3, 0.2]
        velocity = [0.8, -0.5]
        [reference]
        kind = "circle"
        radius = 2.0
        [[controller]]
        kind = "computed_torque"
        [controller.gains]
        k4 = [6.0, 11.0]
        "#
    ))
    .remove(0);
    let e0 = rec.rows[0].e_c;
    assert!(e0[0].abs() > 0.1 && e0[1].abs() > 0.1, "test needs a real initial mismatch: {e0:?}");
    let mut worst: f64 = 0.0;
    for r in rec.rows.iter().filter(|r| r.t <= 1.5) {
        for (i, k) in [6.0f64, 11.0].iter().enumerate() {
            worst = worst.max((r.e_c[i] - e0[i] * (-k * r.t).exp()).abs() / e0[i].abs());
        }
    }
    (worst, rec)
}

/// Exact model, no disturbance: the velocity loop is ė_c = −K₄ e_c, so each component of e_c
/// decays as e_c(0) e^{−k t} — checked per channel with different gains. The zero-order hold
/// makes the discrete loop deviate by O(T_c): the deviation is small at 1 ms and halves with
/// T_c, which shows it is discretisation, not a modelling error. Tracking converges.
#[test]
fn computed_torque_velocity_error_decays_exponentially() {
    let (w1, rec) = ct_exponential_deviation(1e-3);
    let (w2, _) = ct_exponential_deviation(5e-4);
    assert!(w1 < 1e-2, "e_c deviates from e_c(0) e^(-K4 t) by {w1:e} of |e_c(0)| at T_c = 1 ms");
    assert!((1.7..2.3).contains(&(w1 / w2)), "deviation is not O(T_c): {w1:e} at 1 ms, {w2:e} at 0.5 ms");
    let last = rec.rows.last().unwrap();
    assert!(last.error.iter().all(|e| e.abs() < 1e-4), "tracking did not converge: {:?}", last.error);
}

/// Records the kinematic law's output of a wrapped PD controller at every tick (to compare
/// v̇_c with a difference of v_c).
struct Recorder {
    inner: AnyController,
    outputs: Vec<(f64, KinematicOutput)>,
}

impl Controller for Recorder {
    fn step(&mut self, input: &ControlInput) -> Command {
        let o = self.inner.step(input);
        let AnyController::KinematicPd(pd) = &self.inner else { panic!("a kinematic_pd controller") };
        self.outputs.push((input.t, *pd.kinematic()));
        o
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
}

/// Worst relative mismatch between the analytic v̇_c and the central difference of v_c over
/// two ticks, along a PD-controlled run at control period = plant step = `dt`.
fn vc_dot_mismatch(dt: f64) -> f64 {
    let p = prepare(&format!(
        r#"
        name = "vcdot"
        [simulation]
        duration = 8.0
        plant_step = {dt}
        control_period = {dt}
        [initial]
        pose = [0.2, -0.4, 0.3]
        [reference]
        kind = "figure_eight"
        [[controller]]
        kind = "kinematic_pd"
        "#
    ));
    let mut rec = Recorder { inner: p.controllers[0].1.clone(), outputs: Vec::new() };
    simulate(&p.setup, &mut rec, LyapunovObserver::none(), |_| Ok::<(), ()>(())).unwrap();
    let o = &rec.outputs;
    (1..o.len() - 1)
        .map(|k| {
            let fd = (o[k + 1].1.v_c - o[k - 1].1.v_c) / (o[k + 1].0 - o[k - 1].0);
            let an = o[k].1.v_c_dot;
            (fd - an).norm() / (1.0 + an.norm())
        })
        .fold(0.0, f64::max)
}

/// v_c depends only on the pose and the reference, so along a simulated run it is C¹ and its
/// central difference must match the analytic v̇_c (S-20 with the measured ν). The held
/// torque makes ν̇ jump at ticks, so the difference is O(T_c) accurate there: the mismatch is
/// small and shrinks at least linearly with T_c (a wrong formula would leave an O(1) mismatch).
#[test]
fn analytic_vc_dot_matches_central_difference_along_a_run() {
    let (m1, m2) = (vc_dot_mismatch(1e-3), vc_dot_mismatch(5e-4));
    assert!(m1 < 2e-2, "worst relative mismatch {m1:e} at T_c = 1 ms");
    assert!((1.7..4.5).contains(&(m1 / m2)), "mismatch does not shrink at first order or better: {m1:e} at 1 ms, {m2:e} at 0.5 ms");
}

const WRONG_MODEL: &str = r#"
name = "wrong_model"
description = "10 kg unmodelled payload, unmodelled wheel friction, sinusoidal torque disturbance."
[simulation]
duration = 120.0
[robot.friction]
viscous = 0.05
coulomb = 0.2
[model.friction]
viscous = 0.0
coulomb = 0.0
[initial]
pose = [0.0, -0.5, 0.0]
[reference]
kind = "figure_eight"
[[disturbance]]
kind = "payload"
mass = 10.0
[[disturbance]]
kind = "torque_sine"
amplitude = [0.5, 0.5]
frequency = 0.3
[[disturbance]]
kind = "torque_step"
amplitude = [1.0, -1.0]
start = 60.0
end = 62.0
[[controller]]
kind = "computed_torque"
[[controller]]
kind = "nn"
"#;

/// The study's central claim, under model error: after its learning transient the NN's RMS
/// tracking error is below computed torque's, and every weight stays bounded over 120 s.
#[test]
fn nn_beats_computed_torque_under_model_error_with_bounded_weights() {
    let recs = run_all(WRONG_MODEL);
    let (ct, nn) = (&recs[0], &recs[1]);
    let (rms_ct, rms_nn) = (rms_pos(&ct.rows, 24.0), rms_pos(&nn.rows, 24.0));
    assert!(rms_nn < rms_ct, "RMS after 24 s: NN {rms_nn:.5} m vs computed torque {rms_ct:.5} m");
    // The NN's signals start with ‖Ŵ‖ and ‖V̂‖ (`NN_SIGNALS`).
    assert_eq!((nn.signals[0].name, nn.signals[1].name), ("nn_w_norm", "nn_v_norm"));
    let z = |r: &wmr_sim::log::LogRow| r.signals.get(0).unwrap().hypot(r.signals.get(1).unwrap());
    let z_max = nn.rows.iter().map(z).fold(0.0, f64::max);
    assert!(z_max.is_finite() && z_max < 50.0, "weights unbounded: max ‖Z‖ = {z_max}");
    // No growth trend: the second half's largest norm is not above the first half's by more
    // than the disturbance step at 60 s can explain (e-modification bounds the weights).
    let max_in = |a: f64, b: f64| nn.rows.iter().filter(|r| r.t >= a && r.t < b).map(z).fold(0.0, f64::max);
    let (first, second) = (max_in(0.0, 60.0), max_in(60.0, 120.1));
    assert!(second < 1.5 * first, "weights grow: max ‖Z‖ {first} in [0, 60) s, {second} in [60, 120] s");
    eprintln!("RMS after 24 s: NN {rms_nn:.5} m, computed torque {rms_ct:.5} m; max ‖Z‖ = {z_max:.3}");
}

/// The circle's heading crosses ±π every lap. The wrapped e_θ must stay small and the robot
/// must turn exactly as much as the reference (no extra full turn).
#[test]
fn heading_crossing_pi_produces_no_spin() {
    for rec in run_all(
        r#"
        name = "pi"
        [simulation]
        duration = 40.0
        [initial]
        pose = [0.0, -2.0, 0.0]
        [reference]
        kind = "circle"
        radius = 2.0
        speed = 0.5
        "#,
    ) {
        let max_eth = rec.rows.iter().map(|r| r.error[2].abs()).fold(0.0, f64::max);
        assert!(max_eth < 0.05, "{}: max |e_theta| = {max_eth}", rec.name);
        let (first, last) = (rec.rows.first().unwrap(), rec.rows.last().unwrap());
        let turned = last.pose[2] - first.pose[2];
        let expected = 0.25 * 40.0; // ω_r = v/R
        assert!((turned - expected).abs() < 0.1, "{}: turned {turned} rad, reference {expected} rad", rec.name);
    }
}

/// Why computed torque loses under model error, in closed form. On a straight line at constant
/// v_r, in steady state (v̇ = 0, ω = 0) the velocity loop balances the unmodelled friction force
/// `F_f = (2/r) τ_f(v_r/r)` with its feedback `M̂₁₁ K₄ e_c`, so `e_c = F_f/(M̂₁₁ K₄)`; the kinematic
/// law then settles where `K_x e_x = e_c` (with e_y = e_θ = 0): `e_x = F_f/(M̂₁₁ K₄ K_x)`. The
/// true mass does not enter. The NN, which learns F_f, has no such offset.
#[test]
fn computed_torque_steady_state_error_matches_closed_form() {
    let recs = run_all(
        r#"
        name = "ss"
        [simulation]
        duration = 30.0
        [robot]
        platform_mass = 25.0
        [robot.friction]
        viscous = 0.04
        coulomb = 0.15
        [model]
        platform_mass = 17.0
        [model.friction]
        viscous = 0.0
        coulomb = 0.0
        [initial]
        pose = [0.0, -0.2, 0.0]
        [reference]
        kind = "line"
        speed = 0.5
        [[controller]]
        kind = "computed_torque"
        [[controller]]
        kind = "nn"
        "#,
    );
    let model = wmr_core::params::RobotParams::<f64>::default();
    let f = wmr_core::params::Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 };
    let phi = 0.5 / model.wheel_radius;
    let force = 2.0 * f.torque(phi) / model.wheel_radius;
    let expected = force / (model.m_bar()[0] * 10.0 * 2.0);
    let last = recs[0].rows.last().unwrap();
    assert!((last.error[0] - expected).abs() < 1e-3 * expected, "CT e_x = {} m, closed form {expected} m", last.error[0]);
    assert!(last.error[1].abs() < 1e-6 && last.error[2].abs() < 1e-6);
    let nn = recs[1].rows.last().unwrap();
    assert!(nn.error[0].abs() < 0.1 * expected, "NN keeps an offset: {} m", nn.error[0]);
}

/// The adaptive Dormand–Prince integrator as the accuracy reference of a whole closed-loop run
/// (ZOH commands, disturbance torques): RK4 at h = 1 ms agrees with it to 1e-8 in the final
/// pose. A plant too stiff for it (armature time constant 1e-15 s) ends the run with a
/// `diverged` status naming the integrator, not a hang or garbage.
#[test]
fn dormand_prince_runs_are_the_reference_and_report_collapse() {
    let text = |extra: &str| {
        format!(
            "name = 'dp'\n[simulation]\nduration = 5.0\n{extra}\n[robot.friction]\nviscous = 0.02\ncoulomb = 0.05\n\
             [initial]\npose = [0.0, -0.3, 0.2]\n[reference]\nkind = 'figure_eight'\n\
             [[disturbance]]\nkind = 'torque_sine'\namplitude = [0.3, -0.2]\nfrequency = 0.7\n[[controller]]\nkind = 'computed_torque'\n"
        )
    };
    let rk = run_all(&text("")).remove(0);
    let dp = run_all(&text("integrator = 'dormand_prince'\nrtol = 1e-11\natol = 1e-12")).remove(0);
    let (a, b) = (rk.rows.last().unwrap(), dp.rows.last().unwrap());
    let diff = (0..3).map(|i| (a.pose[i] - b.pose[i]).abs()).fold(0.0, f64::max);
    assert!(diff < 1e-8, "RK4 vs Dormand-Prince final pose differ by {diff:e}");
    assert!(diff > 0.0, "the two integrators cannot agree to the bit");

    let stiff = run_all(&text("integrator = 'dormand_prince'\n[motors]\ninductance = 1e-15")).remove(0);
    match &stiff.status {
        wmr_sim::run::RunStatus::Diverged { cause, t, .. } => {
            assert!(matches!(cause, wmr_sim::run::DivergeCause::Integration { integrator: "Dormand-Prince", .. }), "{cause}");
            assert!(*t < 0.01, "collapse detected late: t = {t}");
        }
        s => panic!("stiff plant not reported: {s:?}"),
    }
}

/// The metrics cover exactly the run `[0, duration)`: the final logged row (the state at
/// t = duration) does not add a period after the end.
#[test]
fn metrics_cover_exactly_the_run() {
    for (dur, every) in [(3.0, 1), (3.0, 10)] {
        let rec = run_all(&format!(
            "name = 'm'\n[simulation]\nduration = {dur}\nlog_every = {every}\n[[controller]]\nkind = 'computed_torque'\n"
        ))
        .remove(0);
        assert!((rec.metrics.logged_time_s - dur).abs() < 1e-9, "logged_time_s = {} for a {dur} s run", rec.metrics.logged_time_s);
        assert_eq!(rec.rows.last().unwrap().t, dur, "the final state is still logged");
    }
}

/// Kanayama's law as a kinematic-level controller: it commands the body velocities `v_c`
/// ([`Command::Velocity`]) and leaves the wheels to the simulator's velocity loop.
#[derive(Clone, Debug)]
struct KanayamaVelocity {
    law: wmr_core::control::KinematicLaw,
    last: wmr_core::nalgebra::Vector2<f64>,
}

impl Controller for KanayamaVelocity {
    fn step(&mut self, input: &ControlInput) -> Command {
        self.last = self.law.evaluate(&input.pose, input.nu, &input.reference).v_c;
        Command::Velocity(self.last)
    }
    fn reset(&mut self) {}
    fn velocity_command(&self) -> Option<wmr_core::nalgebra::Vector2<f64>> {
        Some(self.last)
    }
}

/// A velocity command goes through `simulation.velocity_loop`, the wheel-speed PD loops of
/// seed Fig. 2 on the nominal geometry: with the same gains, the kinematic-level law plus the
/// simulator's loops *is* `kinematic_pd`, row for row and bit for bit (with sensor noise, a
/// payload the model does not know, and a torque limit that clips).
#[test]
fn velocity_commands_are_tracked_by_the_velocity_loop() {
    let text = |loop_gains: &str| {
        format!(
            r#"
            name = "vel"
            [simulation]
            duration = 6.0
            torque_limit = 1.5
            {loop_gains}
            [initial]
            pose = [0.3, -0.5, 0.4]
            [reference]
            kind = "figure_eight"
            [[controller]]
            kind = "kinematic_pd"
            gains = {{ kp = 2.5, kd = 0.004 }}
            [[disturbance]]
            kind = "sensor_noise"
            pose_std = [0.002, 0.002, 0.002]
            velocity_std = [0.005, 0.01]
            [[disturbance]]
            kind = "payload"
            time = 2.0
            mass = 4.0
            "#
        )
    };
    let rows = |p: &Prepared, c: &mut dyn Controller| {
        let mut rows = Vec::new();
        let observer = wmr_sim::build::observer(&p.loaded, &p.controllers[0].0);
        simulate(&p.setup, c, observer, |r| {
            rows.push(*r);
            Ok::<(), ()>(())
        })
        .unwrap();
        rows
    };
    let p = prepare(&text("velocity_loop = { kp = 2.5, kd = 0.004 }"));
    let pd = rows(&p, &mut p.controllers[0].1.clone());
    let law = *p.controllers[0].0.kinematic().unwrap();
    let vel = rows(&p, &mut KanayamaVelocity { law, last: Default::default() });
    assert_eq!(pd.len(), 6001);
    assert!(pd.iter().any(|r| r.saturated), "the torque limit should clip somewhere");
    for (a, b) in pd.iter().zip(&vel) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "at t = {}", a.t);
    }
    // Other loop gains give another trajectory that still tracks.
    let p2 = prepare(&text("velocity_loop = { kp = 6.0, kd = 0.0 }"));
    let other = rows(&p2, &mut KanayamaVelocity { law, last: Default::default() });
    assert_ne!(format!("{:?}", other[3000]), format!("{:?}", vel[3000]));
    assert!(rms_pos(&other, 4.0) < 0.05, "RMS {}", rms_pos(&other, 4.0));
}
