//! Closed-loop tests of the `mpc` kind on the exact model (built-in scenarios), its input
//! bounds, its fault on a failed solve, and the determinism of its default signals.

use crate::common;

use common::{builtin_text, rms_after, run_builtin, run_text, signal};
use wmr_sim::run::RunStatus;
use wmr_sim::runner::RunRecord;

/// `[[controller]]` entry of kind `mpc` with `params` (TOML lines) as its `[controller.params]`.
fn entry(params: &str) -> String {
    format!("[[controller]]\nkind = \"mpc\"\n[controller.params]\n{params}\n")
}

/// The built-in line, shortened to `duration` s (the transient), with one `mpc` entry.
fn short_line(duration: f64, params: &str) -> RunRecord {
    let text = builtin_text("line").replace("duration = 20.0", &format!("duration = {duration:?}"));
    assert!(text.contains(&format!("duration = {duration:?}")));
    let mut runs = run_text(&format!("{text}\n{}", entry(params)));
    runs.remove(0)
}

fn check(name: &str, duration: f64) -> f64 {
    let rms = check_with(name, duration, "");
    let reference = check_with(name, duration, "solver = \"clarabel\"");
    assert!((rms - reference).abs() < 1e-6 * reference, "{name}: active set {rms} vs clarabel {reference}");
    rms
}

fn check_with(name: &str, duration: f64, params: &str) -> f64 {
    let rec = run_builtin(name, "", &entry(params));
    assert_eq!(rec.status.label(), "completed", "{name}: {}", rec.status);
    let rms = rec.metrics.pos_rms_after_transient_m.expect("metric");
    let own = rms_after(&rec, 0.2 * duration);
    assert!((rms - own).abs() < 1e-3 * own.max(1e-9) + 1e-12, "{name}: metric {rms} vs {own}");
    let status = signal(&rec, "mpc_status");
    assert!(status.iter().all(|&s| s == 1.0 || s == 4.0), "{name}: a tick not solved");
    let it = signal(&rec, "mpc_iterations");
    println!(
        "mpc {name} ({params:?}): pos RMS after transient {rms:.3e} m; iterations mean {:.2}, max {}",
        it.iter().sum::<f64>() / it.len() as f64,
        it.iter().cloned().fold(0.0, f64::max)
    );
    rms
}

#[test]
fn line_tracks_within_a_centimetre() {
    assert!(check("line", 20.0) < 0.01);
}

#[test]
fn circle_tracks_within_a_centimetre() {
    assert!(check("circle", 30.0) < 0.01);
}

#[test]
fn figure_eight_tracks_within_a_centimetre() {
    assert!(check("figure_eight", 40.0) < 0.01);
}

/// Largest |v_c| and |ω_c| over the logged rows.
fn max_abs_vc(rec: &RunRecord) -> (f64, f64) {
    rec.rows.iter().fold((0.0f64, 0.0f64), |(a, b), r| (a.max(r.v_c[0].abs()), b.max(r.v_c[1].abs())))
}

#[test]
fn speed_and_yaw_rate_bounds_hold_on_every_tick_and_are_active() {
    // Without tight bounds the transient of the line (0.5 m to the side, 30° off) commands more
    // than 0.6 m/s and 0.8 rad/s, so the bounds below are active and the test can fail.
    let free = short_line(6.0, "");
    let (v_free, w_free) = max_abs_vc(&free);
    assert!(v_free > 0.65 && w_free > 0.9, "free run: max |v_c| {v_free}, |ω_c| {w_free}");
    let rec = short_line(6.0, "v_max = 0.6\nomega_max = 0.8");
    assert_eq!(rec.status.label(), "completed", "{}", rec.status);
    for r in &rec.rows {
        assert!(r.v_c[0].abs() <= 0.6 + 1e-6 && r.v_c[1].abs() <= 0.8 + 1e-6, "t={}: v_c {:?}", r.t, r.v_c);
    }
    let (v, w) = max_abs_vc(&rec);
    assert!(v > 0.6 - 1e-3 && w > 0.8 - 1e-3, "bounds never active: max |v_c| {v}, |ω_c| {w}");
    println!("bounded: max |v_c| {v:.6} (free {v_free:.3}), max |ω_c| {w:.6} (free {w_free:.3})");
}

#[test]
fn rate_bounds_hold_between_consecutive_ticks() {
    let (a, alpha) = (0.3, 2.0);
    let free = short_line(4.0, "");
    let rec = short_line(4.0, &format!("a_max = {a:?}\nalpha_max = {alpha:?}"));
    assert_eq!(rec.status.label(), "completed", "{}", rec.status);
    let dt = 1e-3;
    let max_rate = |rec: &RunRecord| {
        rec.rows.windows(2).fold((0.0f64, 0.0f64), |(x, y), w| {
            (x.max((w[1].v_c[0] - w[0].v_c[0]).abs() / dt), y.max((w[1].v_c[1] - w[0].v_c[1]).abs() / dt))
        })
    };
    let (fa, falpha) = max_rate(&free);
    assert!(fa > 2.0 * a && falpha > 2.0 * alpha, "free run rates {fa}, {falpha}: the bounds would not be active");
    let (ra, ralpha) = max_rate(&rec);
    assert!(ra <= a * (1.0 + 1e-4) && ralpha <= alpha * (1.0 + 1e-4), "rates {ra} > {a} or {ralpha} > {alpha}");
    // The first command starts from the measured ν = 0 (the robot starts at rest).
    assert!(rec.rows[0].v_c[0].abs() <= a * dt + 1e-9, "first v_c {:?}", rec.rows[0].v_c);
    println!("rate-bounded: max |Δv_c|/T_c {ra:.4} (free {fa:.1}), max |Δω_c|/T_c {ralpha:.4} (free {falpha:.1})");
}

/// Both solvers' iteration limits: the active set's with the speed and yaw-rate bounds active
/// on the first tick (two bounds to add, one step allowed), clarabel's at one interior-point
/// iteration.
#[test]
fn a_failed_solve_stops_the_run_as_a_controller_fault() {
    for params in ["max_iter = 1\nv_max = 0.6\nomega_max = 0.8", "solver = \"clarabel\"\nmax_iter = 1"] {
        failed_solve(params);
    }
}

fn failed_solve(params: &str) {
    let rec = short_line(1.0, params);
    match &rec.status {
        RunStatus::Diverged { t, cause, .. } => {
            assert!(
                matches!(cause, wmr_sim::run::DivergeCause::ControllerFault(f) if f.contains("MPC: QP not solved (max iterations)")),
                "{cause}"
            );
            assert!(cause.to_string().starts_with("controller fault"), "{cause}");
            assert_eq!(*t, 0.0, "the first solve already fails");
        }
        s => panic!("expected a controller fault, got {s}"),
    }
}

#[test]
fn default_signals_are_deterministic_and_solve_time_is_opt_in() {
    let a = short_line(1.0, "");
    let b = short_line(1.0, "");
    let names: Vec<&str> = a.signals.iter().map(|s| s.name).collect();
    assert_eq!(names, ["mpc_iterations", "mpc_status", "mpc_u_v_mps", "mpc_u_omega_radps", "mpc_cost"]);
    assert_eq!(a.rows.len(), b.rows.len());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        let bits = |r: &wmr_sim::log::LogRow| {
            let mut v: Vec<u64> = r.signals.as_slice().iter().map(|s| s.to_bits()).collect();
            v.extend(r.v_c.iter().chain(&r.pose).map(|s| s.to_bits()));
            v
        };
        assert_eq!(bits(x), bits(y), "t={}", x.t);
    }
    let timed = short_line(0.2, "log_solve_time = true");
    let t = signal(&timed, "mpc_solve_time_s");
    assert!(t.iter().all(|&s| s > 0.0 && s < 1.0), "{t:?}");
}

#[test]
fn bad_params_are_reported_with_their_keys() {
    let text = format!(
        "{}\n{}",
        builtin_text("line"),
        entry("horizon = 0\nprediction_step = -0.1\nr = [0.0, 1.0]\nv_max = 0.0\na_max = -1.0\nmax_iter = 0")
    );
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    for key in ["params.horizon", "params.prediction_step", "params.r[0]", "params.v_max", "params.a_max", "params.max_iter"] {
        assert!(err.contains(key), "{key} not reported: {err}");
    }
}

/// Per-tick cost, for the report (no assertion): the built-in line (20 s, 20 000 ticks) with
/// the MPC at horizon 10, minus the same run with `kinematic_pd` (the plant and the loop).
/// `cargo test --release -p wmr-sim --test kind_mpc -- --ignored --nocapture measure`.
#[test]
#[ignore]
fn measure_per_tick_cost() {
    let time = |entry: &str| {
        let t = std::time::Instant::now();
        let rec = run_builtin("line", "", entry);
        (t.elapsed().as_secs_f64(), rec.rows.len())
    };
    let _ = time(&entry("")); // warm-up
    let (t_mpc, n) = time(&entry("horizon = 10"));
    let (t_pd, _) = time("[[controller]]\nkind = \"kinematic_pd\"\n");
    println!(
        "line 20 s, {n} ticks: mpc run {:.1} µs/tick, kinematic_pd run {:.1} µs/tick, MPC step ≈ {:.1} µs/tick",
        1e6 * t_mpc / n as f64,
        1e6 * t_pd / n as f64,
        1e6 * (t_mpc - t_pd) / n as f64
    );
}

/// A controller reset after a run runs the next one exactly as a fresh copy does (the solver,
/// which keeps the scaling of its first tick's data, is set up again): a run from another start
/// after a reset gives the fresh controller's rows bit for bit.
#[test]
fn reset_gives_a_fresh_controllers_run() {
    reset_case("");
    reset_case("solver = \"clarabel\"");
}

/// The closed loop with either solver is the same run: on the line's transient (speed, yaw-rate
/// and acceleration bounds active at the start) the positions agree to 1e-7 m on every logged
/// row, the commands to 1e-4 (measured 7.0e-5 and 9.3e-8 m: clarabel's interior point stops
/// within its tolerances of a bound that the active set meets exactly; the agreement test on
/// recorded QPs measures this per QP).
#[test]
fn both_solvers_run_the_same_loop() {
    let bounds = "v_max = 0.6\nomega_max = 0.8\na_max = 3.0";
    let a = short_line(3.0, bounds);
    let c = short_line(3.0, &format!("{bounds}\nsolver = \"clarabel\""));
    assert_eq!((a.status.label(), c.status.label()), ("completed", "completed"));
    let mut worst = (0.0f64, 0.0f64);
    for (x, y) in a.rows.iter().zip(&c.rows) {
        worst.0 = worst.0.max((x.v_c[0] - y.v_c[0]).abs().max((x.v_c[1] - y.v_c[1]).abs()));
        worst.1 = worst.1.max((x.pose[0] - y.pose[0]).abs().max((x.pose[1] - y.pose[1]).abs()));
    }
    assert!(worst.0 < 1e-4 && worst.1 < 1e-7, "largest difference of v_c {:e}, of the position {:e}", worst.0, worst.1);
    println!("active set vs clarabel, line 3 s: largest |Δv_c| {:e}, |Δposition| {:e} m", worst.0, worst.1);
}

fn reset_case(params: &str) {
    use wmr_core::control::Controller;
    let load = |pose: &str| {
        let text = builtin_text("line").replace("duration = 20.0", "duration = 2.0").replace("pose = [0.0, -0.5, 0.5236]", pose);
        assert!(text.contains(pose));
        let s = wmr_sim::scenario::parse(&format!("{text}\n{}", entry(params)), "t.toml", std::path::PathBuf::from(".")).unwrap();
        let c = wmr_sim::build::controller(&s, &s.controllers()[0]).unwrap();
        (wmr_sim::build::setup(&s).unwrap(), c)
    };
    let rows = |setup: &wmr_sim::run::Setup, c: &mut wmr_sim::build::AnyController| {
        let mut out = Vec::new();
        c.simulate(setup, wmr_sim::run::LyapunovObserver::none(), |r| {
            out.push(format!("{r:?}"));
            Ok::<(), ()>(())
        })
        .unwrap();
        out
    };
    let (far, mut used) = load("pose = [-1.0, 2.0, -2.0]");
    let (near, fresh) = load("pose = [0.0, -0.05, 0.05]");
    rows(&far, &mut used);
    used.reset();
    let again = rows(&near, &mut used);
    let expected = rows(&near, &mut fresh.clone());
    assert_eq!(again.len(), 2001);
    let first_diff = again.iter().zip(&expected).position(|(a, b)| a != b);
    assert!(first_diff.is_none(), "the reset controller's run differs from a fresh one's at row {first_diff:?}");
}
