//! The study pipeline: offline training helps the NN, and verdicts follow the metrics.

use std::path::PathBuf;
use wmr_sim::metrics::{Metrics, MetricsSettings};
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};
use wmr_sim::scenario;
use wmr_sim::study::{self, ScenarioResult};

fn cache_dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("wmr-study-{tag}-{}", std::process::id()))
}

/// The seed's NN starts from offline-trained weights. On the study robot (payload + friction
/// the nominal model lacks), starting exactly on a figure-eight, any tracking error is the
/// controller's ignorance of the dynamics: the trained start must give a smaller peak error than
/// the random one (Ŵ = 0, V̂ random) on the same scenario.
#[test]
fn trained_start_has_smaller_peak_transient_error_than_random_start() {
    let target = scenario::builtin("study_eight").unwrap().unwrap();
    let trained = study::trained_weights(&target, &study::study_train_settings(), &cache_dir("peak"), true, &|_| {}).unwrap();
    let report = trained.report.as_ref().expect("trained now");
    // Held-out (a different excitation run) force error well below the untrained network's.
    assert!(
        report.validation_rmse[0] * 10.0 < report.untrained_validation_rmse[0],
        "force RMSE {} vs untrained {}",
        report.validation_rmse[0],
        report.untrained_validation_rmse[0]
    );
    let text = format!(
        r#"
        name = "peak"
        [simulation]
        duration = 25.0
        [robot]
        platform_mass = 25.0
        com_offset = 0.0788
        platform_inertia = 0.5811
        [robot.friction]
        viscous = 0.04
        coulomb = 0.15
        [model]
        platform_mass = 17.0
        com_offset = 0.05
        platform_inertia = 0.537
        [model.friction]
        viscous = 0.0
        coulomb = 0.0
        [initial]
        pose = [0.0, 0.0, 0.7854]
        velocity = [0.7071, 0.0]
        [reference]
        kind = "figure_eight"
        amplitude = 2.0
        frequency = 0.25
        [[controller]]
        kind = "nn"
        name = "trained"
        [controller.network]
        weights = "{}"
        [[controller]]
        kind = "nn"
        name = "random"
        "#,
        trained.path.display()
    );
    let p = Prepared::new(scenario::parse(&text, "peak.toml", PathBuf::from("/")).unwrap()).unwrap();
    let recs = p.run_all(&RunOptions::default()).unwrap();
    let (t, r) = (recs[0].metrics.pos_max_m, recs[1].metrics.pos_max_m);
    assert!(t < r, "peak position error: trained start {t:.4} m, random start {r:.4} m");
    eprintln!("peak position error: trained start {t:.4} m, random start {r:.4} m");
}

fn record(kind: &'static str, rms: f64) -> RunRecord {
    let mut metrics = Metrics::from_rows(MetricsSettings::new(1e-3, 1.0), std::iter::empty());
    metrics.pos_rms_after_transient_m = Some(rms);
    RunRecord {
        name: kind.into(),
        kind: kind.into(),
        signals: Vec::new(),
        status: RunStatus::Completed,
        metrics,
        rows: Vec::new(),
        csv: None,
    }
}

/// The verdicts are computed from the metrics: flipping the numbers flips the verdict.
#[test]
fn verdicts_follow_the_metrics() {
    let s = scenario::builtin("study_line").unwrap().unwrap(); // robot ≠ model
    let result =
        |nn: f64, ct: f64| vec![ScenarioResult { scenario: s.clone(), runs: vec![record("computed_torque", ct), record("nn", nn)] }];
    let v = study::verdicts(&result(0.01, 0.02));
    assert_eq!(v.len(), 2);
    assert_eq!(v[0].reproduced, Some(true));
    assert_eq!(v[1].reproduced, Some(true));
    assert!(
        v[0].evidence.contains("0.0100") && v[0].evidence.contains("0.0200") && v[0].evidence.contains("50.0 % lower"),
        "{}",
        v[0].evidence
    );
    let v = study::verdicts(&result(0.03, 0.02));
    assert_eq!(v[0].reproduced, Some(false));
    assert_eq!(v[1].reproduced, Some(false));
    // A diverged NN run cannot decide.
    let mut r = result(0.01, 0.02);
    r[0].runs[1].status = RunStatus::Diverged { t: 1.0, cause: "test".into(), state: [0.0; 7] };
    assert_eq!(study::verdicts(&r)[0].reproduced, None);
    // Without model error or disturbances, conclusion 1 has nothing to judge.
    let exact = scenario::builtin("line").unwrap().unwrap();
    let r = vec![ScenarioResult { scenario: exact, runs: vec![record("computed_torque", 0.02), record("nn", 0.01)] }];
    let v = study::verdicts(&r);
    assert_eq!(v[0].reproduced, None);
    assert_eq!(v[1].reproduced, Some(true));
}

/// Cached weights are reused (same key), and the key changes with the robot.
#[test]
fn trained_weights_are_cached_by_robot() {
    let dir = cache_dir("cache");
    let a = scenario::builtin("study_line").unwrap().unwrap();
    let settings = wmr_sim::train::TrainSettings { epochs: 5, ..study::study_train_settings() };
    let first = study::trained_weights(&a, &settings, &dir, false, &|_| {}).unwrap();
    assert!(first.report.is_some());
    let again = study::trained_weights(&a, &settings, &dir, false, &|_| {}).unwrap();
    assert!(again.report.is_none(), "second call should hit the cache");
    assert_eq!(first.path, again.path);
    assert_eq!(first.weights, again.weights);
    let b = scenario::builtin("line").unwrap().unwrap();
    assert_ne!(study::cache_key(&a, &settings), study::cache_key(&b, &settings));
}
