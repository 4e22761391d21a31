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
    // Claims 1 and 2 are drawn from one population: their setups differ in what is compared and
    // share one scope, which the report states once.
    let scope = by_id("claim_1").setup_parts().1;
    assert!(scope.starts_with(experiment::SCOPE_MARKER) && scope.contains("3 replicates per scenario"), "{scope}");
    for id in ["claim_1_extension", "claim_2_untrained", "claim_2_other_robot"] {
        let (own, shared) = by_id(id).setup_parts();
        assert_eq!(shared, scope, "{id}");
        assert!(!own.is_empty() && !own.contains(experiment::SCOPE_MARKER), "{id}: {own}");
    }
    assert_ne!(by_id("claim_1").setup_parts().0, by_id("claim_2_untrained").setup_parts().0);
    // The refuting comparison decided claim 2 (other robot), and is named as deciding it.
    let d = by_id("claim_2_other_robot").deciding();
    assert_eq!(d.len(), 1);
    assert_eq!((d[0].opponent.as_str(), d[0].outcome), ("computed_torque", Outcome::Refuted));
    assert!(v.iter().all(|x| !x.title.is_empty() && x.title.len() < x.claim.len()), "short titles");
}

fn comparison_with(low: f64, high: f64, margin: f64, claim: Claim, outcome: Outcome) -> experiment::Comparison {
    use wmr_sim::stats::{Completion, DecidedBy, PairedInterval};
    experiment::Comparison {
        scenario: format!("[{low}, {high}]"),
        subject: "a".into(),
        opponent: "b".into(),
        claim,
        metric: "m",
        interval: Some(PairedInterval {
            n: 5,
            mean_a: 0.0,
            mean_b: 0.0,
            diff: 0.5 * (low + high),
            std_diff: 1.0,
            low,
            high,
            confidence: 0.95,
            a_lower: 0,
        }),
        margin,
        completion: Completion::default(),
        decided_by: DecidedBy::Errors,
        outcome,
        matched_effort: None,
    }
}

fn verdict_of(outcome: Outcome, comparisons: Vec<experiment::Comparison>) -> experiment::Verdict {
    experiment::Verdict {
        id: "v".into(),
        title: "v".into(),
        claim: "v".into(),
        outcome,
        evidence: experiment::Evidence {
            summary: String::new(),
            replicates: 5,
            margin: Default::default(),
            confidence: 0.95,
            confidence_each: 0.95,
            comparisons,
        },
        setup: String::new(),
    }
}

/// `Verdict::deciding`: the comparison closest to failing for a reproduced claim, the clearest
/// refutations for a refuted one, the furthest from reproduced for an inconclusive one.
#[test]
fn deciding_comparisons_are_the_closest_or_the_clearest() {
    use Outcome::*;
    let c = comparison_with;
    let names = |v: &experiment::Verdict| v.deciding().iter().map(|c| c.scenario.clone()).collect::<Vec<_>>();
    // Reproduced (lower): the one whose upper end is nearest −margin.
    let v = verdict_of(Reproduced, vec![c(-5.0, -3.0, 1.0, Claim::Lower, Reproduced), c(-2.5, -1.2, 1.0, Claim::Lower, Reproduced)]);
    assert_eq!(names(&v), ["[-2.5, -1.2]", "[-5, -3]"]);
    // Not higher: the threshold is +margin, so an interval ending at 0.9 is the closest.
    let v = verdict_of(Reproduced, vec![c(-3.0, -2.0, 1.0, Claim::NotHigher, Reproduced), c(-1.0, 0.9, 1.0, Claim::NotHigher, Reproduced)]);
    assert_eq!(names(&v)[0], "[-1, 0.9]");
    // Refuted: only the refuting ones, the one furthest beyond the margin first, two at most.
    let v = verdict_of(
        Refuted,
        vec![
            c(-5.0, -3.0, 1.0, Claim::Lower, Reproduced),
            c(1.5, 2.0, 1.0, Claim::Lower, Refuted),
            c(4.0, 5.0, 1.0, Claim::Lower, Refuted),
            c(1.1, 3.0, 1.0, Claim::Lower, Refuted),
        ],
    );
    assert_eq!(names(&v), ["[4, 5]", "[1.5, 2]"]);
    // Inconclusive: the inconclusive ones; one decided by failed runs counts as the furthest.
    let mut failed = c(-9.0, -8.0, 1.0, Claim::Lower, Inconclusive);
    failed.decided_by = wmr_sim::stats::DecidedBy::Failures;
    let v =
        verdict_of(Inconclusive, vec![c(-1.5, 0.5, 1.0, Claim::Lower, Inconclusive), failed, c(-5.0, -3.0, 1.0, Claim::Lower, Reproduced)]);
    assert_eq!(names(&v), ["[-9, -8]", "[-1.5, 0.5]"]);
}
