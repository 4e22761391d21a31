//! Issue 27 §1: a failed run is evidence against the controller that failed, not a missing
//! value. Before, `paired_t` dropped every pair with a failed run, so an NN that diverged in
//! every replicate left claims 1 and 2 *inconclusive*, and one that failed in 13 of 20 was
//! judged "reproduced" on the 7 pairs left.

use wmr_sim::experiment::{self, ScenarioStudy, StudySettings};
use wmr_sim::scenario::{self, LoadedScenario};
use wmr_sim::stats::{DecidedBy, Outcome};
use wmr_sim::sweep::RowStatus;

/// `study_line`, shortened to `duration` s, with only computed torque and the NN (whose gains
/// `nn_gains` replace the defaults when given).
fn line(duration: f64, nn_gains: Option<&str>) -> LoadedScenario {
    let s = scenario::builtin("study_line").unwrap().unwrap();
    let mut t = wmr_sim::edit::scenario_table(&s).unwrap();
    t["simulation"].as_table_mut().unwrap().insert("duration".into(), toml::Value::Float(duration));
    let mut list: Vec<toml::Value> = t["controller"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| ["nn", "computed_torque"].contains(&c["kind"].as_str().unwrap()))
        .cloned()
        .collect();
    if let Some(g) = nn_gains {
        let nn = list.iter_mut().find(|c| c["kind"].as_str() == Some("nn")).unwrap().as_table_mut().unwrap();
        let gains: toml::Table = toml::from_str(g).unwrap();
        for (k, v) in gains {
            nn["gains"].as_table_mut().unwrap().insert(k, v);
        }
    }
    t.insert("controller".into(), toml::Value::Array(list));
    wmr_sim::edit::parse_table(&t, "study_line (short)", &s.base_dir, &s.registry).unwrap()
}

fn study(s: LoadedScenario, settings: &StudySettings, tag: &str) -> Vec<ScenarioStudy> {
    let cache = crate::TestDir::new(&format!("issue27-{tag}"));
    let prepared = experiment::prepare(vec![s], settings, &cache, false, &|_| {}).unwrap();
    experiment::run(&prepared, settings, &|_, _| {}).unwrap()
}

fn verdict<'a>(v: &'a [experiment::Verdict], id: &str) -> &'a experiment::Verdict {
    v.iter().find(|x| x.id == id).unwrap_or_else(|| panic!("no verdict {id}"))
}

/// The NN with an absurd K_v diverges at the first tick in every replicate: claim 1 (as written
/// and the extension) and both claim-2 rows are refuted by the failed runs, with the counts.
#[test]
fn issue27_an_nn_that_fails_in_every_replicate_is_refuted() {
    let settings = StudySettings { replicates: 4, sweep_replicates: 0, ..StudySettings::default() };
    let st = study(line(2.0, Some("kv = [1e9, 1e9]")), &settings, "absurd");
    assert_eq!(st[0].arm("nn").unwrap().completed(), 0, "the absurd K_v must make every NN run fail");
    let v = experiment::verdicts(&st, &settings);
    for id in ["claim_1", "claim_1_extension", "claim_2_untrained", "claim_2_other_robot"] {
        let x = verdict(&v, id);
        assert_eq!(x.outcome, Outcome::Refuted, "{id}: {}", x.evidence.summary);
        assert!(!x.evidence.comparisons.is_empty(), "{id}");
        for c in &x.evidence.comparisons {
            assert_eq!((c.outcome, c.decided_by), (Outcome::Refuted, DecidedBy::Failures), "{id}: {c:?}");
            assert_eq!((c.completion.replicates, c.completion.subject_completed, c.completion.subject_only_failed), (4, 0, 4));
            assert_eq!(c.completion.opponent_completed, 4, "{id}: {c:?}");
            assert!(c.interval.is_none());
        }
        assert!(x.evidence.summary.contains("by failed runs") && x.evidence.summary.contains(" 4 of 4 on "), "{}", x.evidence.summary);
    }
}

/// Partial failures, counted by the rule: the NN failing in 13 of 20 replicates where the
/// identified-model CT completes all 20 loses that comparison (it was "reproduced" on the 7
/// pairs left); `nn_other_robot` failing in 15 of 20 loses claim 2 (it was "reproduced" on
/// n = 5); one failure of 20 is within the 5 % share, and the 19 completed pairs decide.
#[test]
#[ignore = "a 20-replicate study (about 5 s): .ci/run runs it with --ignored"]
fn issue27_partial_failures_count_against_the_controller_that_failed() {
    let settings = StudySettings { replicates: 20, sweep_replicates: 0, ..StudySettings::default() };
    let clean = study(line(10.0, None), &settings, "partial");
    let v = experiment::verdicts(&clean, &settings);
    // On the clean runs the NN beats both computed torques, and nn_other_robot is as good as CT.
    for (id, opponent) in [("claim_1_extension", "computed_torque_identified"), ("claim_2_other_robot", "computed_torque")] {
        let c = verdict(&v, id).evidence.comparisons.iter().find(|c| c.opponent == opponent).unwrap();
        assert_eq!((c.outcome, c.decided_by), (Outcome::Reproduced, DecidedBy::Errors), "{id}: {c:?}");
        assert!(!c.completion.any_failed());
    }
    let fail = |st: &mut [ScenarioStudy], row: &str, replicates: std::ops::Range<usize>| {
        let arm = st[0].arms.iter_mut().find(|a| a.name == row).unwrap();
        for r in &mut arm.rows[replicates] {
            r.status = RowStatus::Diverged;
        }
    };
    let mut st = clean.clone();
    fail(&mut st, "nn", 0..13);
    fail(&mut st, "nn_other_robot", 0..15);
    let v = experiment::verdicts(&st, &settings);
    let c = verdict(&v, "claim_1_extension").evidence.comparisons.iter().find(|c| c.opponent == "computed_torque_identified").unwrap();
    assert_eq!((c.outcome, c.decided_by), (Outcome::Refuted, DecidedBy::Failures), "{c:?}");
    assert_eq!((c.completion.subject_completed, c.completion.opponent_completed, c.completion.subject_only_failed), (7, 20, 13));
    assert_eq!(c.interval.unwrap().n, 7, "the interval is still over the completed pairs");
    assert_eq!(verdict(&v, "claim_1").outcome, Outcome::Refuted);
    let c = &verdict(&v, "claim_2_other_robot").evidence.comparisons[0];
    assert_eq!((c.outcome, c.decided_by, c.completion.subject_completed), (Outcome::Refuted, DecidedBy::Failures, 5), "{c:?}");
    assert_eq!(verdict(&v, "claim_2_other_robot").outcome, Outcome::Refuted);
    // One failure of twenty: within the share, the completed pairs decide.
    let mut st = clean.clone();
    fail(&mut st, "nn", 4..5);
    let v = experiment::verdicts(&st, &settings);
    let c = &verdict(&v, "claim_1").evidence.comparisons[0];
    assert_eq!((c.outcome, c.decided_by), (Outcome::Reproduced, DecidedBy::Errors), "{c:?}");
    assert_eq!((c.completion.subject_only_failed, c.interval.unwrap().n), (1, 19));
    assert!(verdict(&v, "claim_1").evidence.summary.contains("nn 1 of 20 on"), "{}", verdict(&v, "claim_1").evidence.summary);
    // A failure of the opponent where the NN completes counts for the NN.
    let mut st = clean.clone();
    fail(&mut st, "computed_torque", 0..3);
    let v = experiment::verdicts(&st, &settings);
    let c = &verdict(&v, "claim_1").evidence.comparisons[0];
    assert_eq!((c.outcome, c.decided_by, c.completion.opponent_only_failed), (Outcome::Reproduced, DecidedBy::Failures, 3), "{c:?}");
}
