//! Closed-loop tests of `kind = "adaptive_computed_torque"`.
use crate::common;

use common::{builtin_text, run_builtin, run_text, signal};
use wmr_core::control::adaptive_ct::{theta_of, AdaptiveGains};
use wmr_core::params::{Friction, RobotParams};
use wmr_sim::run::RunStatus;

const ENTRY: &str = "[[controller]]\nkind = \"adaptive_computed_torque\"\n";
const NAMES: [&str; 5] = ["theta_m11_kg", "theta_m22_kgm2", "theta_mcd_kgm", "theta_b_nmsprad", "theta_c_nm"];

fn after_transient(rec: &wmr_sim::runner::RunRecord) -> f64 {
    assert!(matches!(rec.status, RunStatus::Completed), "{}: {:?}", rec.name, rec.status);
    rec.metrics.pos_rms_after_transient_m.expect("run covers the transient")
}

/// The true robot of the study scenarios (`[robot]` of study_line / study_eight /
/// study_disturbed): the platform with an 8 kg payload, and wheel friction.
fn study_robot() -> RobotParams {
    RobotParams {
        platform_mass: 25.0,
        com_offset: 0.0788,
        platform_inertia: 0.5811,
        friction: Friction { viscous: 0.04, coulomb: 0.15, smoothing: 0.1 },
        ..Default::default()
    }
}

/// (a) Exact model, offset starts: RMS after the transient < 1 mm (the issue asks < 1 cm).
#[test]
fn converges_on_exact_model() {
    for name in ["line", "circle", "figure_eight"] {
        let rec = run_builtin(name, "", ENTRY);
        let rms = after_transient(&rec);
        println!("{name}: RMS after transient {rms:.3e} m");
        assert!(rms < 1e-3, "{name}: {rms}");
    }
}

/// (b) Persistent excitation: `study_eight` (figure-eight; true robot +8 kg payload and wheel
/// friction, model the bare platform without friction), run for 300 s instead of 60 s (the
/// slowest direction of the regressor, viscous against Coulomb friction, has a time constant
/// of ~40 s). Every estimate ends within 5 % of the TRUE robot's parameter.
#[test]
fn estimates_converge_to_the_true_robot_on_study_eight() {
    let text = builtin_text("study_eight");
    assert!(!text.contains("[[disturbance]]"), "study_eight is expected to have no disturbances");
    let text = format!("{}\n{ENTRY}", text.replace("duration = 60.0", "duration = 300.0"));
    let runs = run_text(&text);
    let rec = &runs[0];
    let rms = after_transient(rec);
    let truth = theta_of(&study_robot());
    let nominal = theta_of(&RobotParams::<f64>::default());
    // Sanity of the closed forms: the payload and friction make every parameter differ from
    // the nominal model's by more than the 5 % band.
    for i in 0..5 {
        assert!((nominal[i] - truth[i]).abs() > 0.15 * truth[i], "{i}: nominal {} truth {}", nominal[i], truth[i]);
    }
    println!("study_eight (300 s): RMS after transient {rms:.3e} m");
    for (i, name) in NAMES.iter().enumerate() {
        let s = signal(rec, name);
        let end = *s.last().unwrap();
        let at60 = s[60_000];
        let rel = (end - truth[i]) / truth[i];
        println!("{name}: nominal {:.4}, at 60 s {at60:.4}, end {end:.4}, true {:.4} ({:+.2} %)", nominal[i], truth[i], 100.0 * rel);
        assert!(rel.abs() < 0.05, "{name}: {end} vs true {}", truth[i]);
    }
}

/// (c) Disturbances (`study_disturbed`: torque steps, pulses, noise, a slip, a bump): the run
/// completes and every logged estimate stays inside its projection box on every row.
#[test]
fn estimates_stay_in_their_box_under_disturbances() {
    let text = format!("{}\n[[controller]]\nkind = \"computed_torque\"\n{ENTRY}", builtin_text("study_disturbed"));
    let runs = run_text(&text);
    let (ct, ad) = (&runs[0], &runs[1]);
    let g = AdaptiveGains::default();
    let rms = after_transient(ad);
    println!("study_disturbed: RMS after transient: computed_torque {:.4e} m, adaptive {rms:.4e} m", after_transient(ct));
    assert!(ad.rows.len() >= 60_000);
    for (i, name) in NAMES.iter().enumerate() {
        let s = signal(ad, name);
        let (lo, hi) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        println!("{name}: [{lo:.4}, {hi:.4}] in [{}, {}]", g.theta_min[i], g.theta_max[i]);
        assert!(
            s.iter().all(|&x| x >= g.theta_min[i] && x <= g.theta_max[i]),
            "{name} left [{}, {}]: [{lo}, {hi}]",
            g.theta_min[i],
            g.theta_max[i]
        );
    }
    let at_bound = signal(ad, "adct_at_bound_1");
    assert!(at_bound.iter().all(|&n| (0.0..=5.0).contains(&n) && n.fract() == 0.0));
}

/// A box that does not hold the nominal model (the initial estimate) is refused when the
/// controller is built, naming the keys; bad values are reported with their full key.
#[test]
fn bad_params_are_reported() {
    let text = format!("{}\n{ENTRY}[controller.params.gains]\ntheta_max = [10.0, 10.0, 5.0, 0.5, 1.0]\n", builtin_text("line"));
    let s = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap();
    let err = wmr_sim::runner::Prepared::new(s).err().expect("M11 = 18.5 kg is outside [5, 10]").to_string();
    assert!(err.contains("theta_min/theta_max"), "{err}");
    let text = format!("{}\n{ENTRY}[controller.params.gains]\ngamma = [1.0, 1.0, 0.0, 1.0, 1.0]\n", builtin_text("line"));
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    assert!(err.contains("params.gains.gamma[2]"), "{err}");
}
