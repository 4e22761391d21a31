//! The study pipeline: offline training helps the NN, and trained weights are cached by robot.

use std::path::PathBuf;

use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;
use wmr_sim::study;

fn cache_dir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("study-{tag}"))
}

/// The seed's NN starts from offline-trained weights. On the study robot (payload + friction
/// the nominal model lacks), starting exactly on a figure-eight, any tracking error is the
/// controller's ignorance of the dynamics: the trained start must give a smaller peak error than
/// the random one (Ŵ = 0, V̂ random) on the same scenario.
#[test]
fn trained_start_has_smaller_peak_transient_error_than_random_start() {
    let target = scenario::builtin("study_eight").unwrap().unwrap();
    let cache = cache_dir("peak");
    let trained = study::trained_weights(&target, &study::study_train_settings(), &cache, true, &|_| {}).unwrap();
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
