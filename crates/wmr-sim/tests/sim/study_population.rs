//! The population study's verdicts: a difference below the margin is inconclusive, a false
//! claim is refuted. (That the default study's outcomes do not depend on the master seed is
//! checked on the CLI's default run, `wmr-cli`'s `study_cli`, so the default study runs once.)

use wmr_sim::experiment::{self, StudySettings};
use wmr_sim::scenario::{self, LoadedScenario};
use wmr_sim::stats::{Claim, Outcome};

fn cache_dir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("population-{tag}"))
}

/// A built-in scenario with only the named controllers (and optionally the model made exact).
fn scenario_with(name: &str, controllers: &[&str], exact: bool) -> LoadedScenario {
    let s = scenario::builtin(name).unwrap().unwrap();
    let mut t = wmr_sim::edit::scenario_table(&s).unwrap();
    if exact {
        t.remove("model");
    }
    let list = t["controller"].as_array().unwrap().iter().filter(|c| controllers.contains(&c["kind"].as_str().unwrap())).cloned().collect();
    t.insert("controller".into(), toml::Value::Array(list));
    wmr_sim::edit::parse_table(&t, name, &s.base_dir, &s.registry).unwrap()
}

fn study(scenarios: Vec<LoadedScenario>, settings: &StudySettings, tag: &str) -> Vec<experiment::ScenarioStudy> {
    let cache = cache_dir(tag);
    let prepared = experiment::prepare(scenarios, settings, &cache, false, &|_| {}).unwrap();
    let out = experiment::run(&prepared, settings, &|_, _| {}).unwrap();
    let _ = std::fs::remove_dir_all(&cache);
    out
}

/// On the line the NN and CT + integral both remove the friction offset: they differ by a few
/// micrometres, far below the 1 mm margin, with a tight interval — inconclusive, not a win.
#[test]
fn a_difference_below_the_margin_is_inconclusive() {
    let settings = StudySettings { replicates: 4, sweep_replicates: 0, extra_rows: false, ..StudySettings::default() };
    let st = study(vec![scenario_with("study_line", &["nn", "computed_torque_pi", "computed_torque"], false)], &settings, "margin");
    let c = experiment::comparison(&st[0], "nn", "computed_torque_pi", Claim::Lower, &settings, 0.95).unwrap();
    let i = c.interval.unwrap();
    assert!(i.high - i.low < c.margin && i.diff.abs() < c.margin, "{c:?}");
    assert_eq!(c.outcome, Outcome::Inconclusive, "{c:?}");
    // Against plain computed torque (a 2 cm friction offset) the same numbers decide.
    let c = experiment::comparison(&st[0], "nn", "computed_torque", Claim::Lower, &settings, 0.95).unwrap();
    assert_eq!(c.outcome, Outcome::Reproduced, "{c:?}");
    let v = experiment::verdicts(&st, &settings);
    // Claim 1 as the paper wrote it (against computed torque) is reproduced; the extension
    // (against every controller) is left undecided by its one inconclusive comparison.
    assert_eq!((v[0].id.as_str(), v[0].outcome), ("claim_1", Outcome::Reproduced), "{:?}", v[0].evidence.summary);
    assert_eq!(v[1].id, "claim_1_extension");
    assert_eq!(
        v[1].outcome,
        Outcome::Inconclusive,
        "one inconclusive comparison leaves the extension undecided: {:?}",
        v[1].evidence.summary
    );
}

/// With the exact model on the figure-eight and no disturbance, computed torque tracks far
/// better than the NN: "the NN tracks at least as well" is refuted, and claim 1 has no scenario
/// with model error to be judged on.
#[test]
fn a_false_claim_is_refuted() {
    let settings = StudySettings { replicates: 3, sweep_replicates: 0, ..StudySettings::default() };
    let st = study(vec![scenario_with("study_eight", &["nn", "computed_torque"], true)], &settings, "exact");
    assert!(!experiment::has_mismatch(&st[0].scenario));
    let c = experiment::comparison(&st[0], "nn", "computed_torque", Claim::NotHigher, &settings, 0.95).unwrap();
    let i = c.interval.unwrap();
    assert!(i.mean_b < 1e-4 && i.mean_a > 2e-3, "CT exact {} m, NN {} m", i.mean_b, i.mean_a);
    assert_eq!(c.outcome, Outcome::Refuted, "{c:?}");
    let v = experiment::verdicts(&st, &settings);
    let by_id = |id: &str| v.iter().find(|x| x.id == id).unwrap();
    for id in ["claim_1", "claim_1_extension"] {
        assert_eq!(by_id(id).outcome, Outcome::Inconclusive);
        assert!(by_id(id).evidence.summary.contains("nothing to be judged"), "{}", by_id(id).evidence.summary);
    }
    // The nominal robot is the true one here, so the NN trained on it is the trained NN.
    assert_eq!(by_id("claim_2_other_robot").outcome, Outcome::Refuted, "{:?}", by_id("claim_2_other_robot").evidence.summary);
    assert!(by_id("claim_2_other_robot").setup.contains("exact model"), "{}", by_id("claim_2_other_robot").setup);
}
