//! Claim 3 (the seed's conclusion): *online tuning removes the per-trajectory tuning step*,
//! judged on a population of trajectories (docs/study.md, "Claim 3").
//!
//! A **trajectory set** (the built-in [`BUILTIN_SETS`] `trajectories`, or a file of the same
//! form) names a base scenario (robot, model, timing, controllers: `study_trajectories`) and a
//! list of `[[trajectory]]` entries, each a name and a `reference` table (any reference kind:
//! lines, circles, figure-eights, waypoint splines). Each trajectory's start pose is drawn from
//! the master seed (one stream per trajectory): uniformly within `±start_offset = [along m,
//! across m, heading rad]` of the reference's pose at `t = 0`, in the reference's frame.
//!
//! On every trajectory three rows run — the paired replicate of this study is the trajectory:
//!
//! | row | what it is |
//! |---|---|
//! | `computed_torque` | computed torque with its fixed default gains |
//! | `computed_torque_tuned` | computed torque with its gains tuned by `wmr tune` (the tune file [`TUNE`]) for that trajectory and start alone — the step the seed wants to remove |
//! | `nn_gain_tuning` | the online tuner started from the same default gains |
//!
//! Claim 3a: `nn_gain_tuning` is lower than `computed_torque` (superiority); claim 3b: it is not
//! higher than `computed_torque_tuned` (non-inferiority). Each is decided per reference family
//! (the reference kind), with the study's paired intervals (Bonferroni over the families), its
//! margin and its failure rule ([`crate::stats`]).

use crate::error::{InputError, InputIssue};
use crate::experiment::{Comparison, Evidence, StudySettings, Verdict};
use crate::metrics::Metrics;
use crate::par::*;
use crate::registry::Registry;
use crate::run::RunStatus;
use crate::runner::{Prepared, RunOptions};
use crate::scenario::LoadedScenario;
use crate::stats::{self, Claim, DecidedBy, Outcome, RunEnd};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use wmr_core::reference::Reference;
use wmr_core::rng::SplitMix64;

/// The built-in set `wmr compare` runs by default.
pub const DEFAULT_SET: &str = "trajectories";

/// Built-in trajectory sets `(name, TOML)`.
pub const BUILTIN_SETS: &[(&str, &str)] = &[(DEFAULT_SET, include_str!("../trajectories/trajectories.toml"))];

/// The tune file of the offline step (`crates/wmr-sim/tunes/claim3_ct.toml`): its `scenarios`
/// is empty and is replaced by each trajectory's scenario.
pub const TUNE: &str = include_str!("../tunes/claim3_ct.toml");

/// The three rows, in order.
pub const ROWS: [&str; 3] = ["computed_torque", "computed_torque_tuned", "nn_gain_tuning"];

/// Stream of the start-pose draws (apart from the population study's streams).
const START_STREAM: u64 = 0x7261_6a65_6374;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SetFile {
    scenario: String,
    start_offset: [f64; 3],
    #[serde(default)]
    trajectory: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    reference: toml::Table,
}

/// One trajectory of a set, its start pose drawn.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Its name (unique in the set).
    pub name: String,
    /// Its reference family (the reference kind: `line`, `circle`, `figure_eight`, `waypoints`, …).
    pub family: String,
    /// The drawn start pose `[x m, y m, θ rad]`.
    pub start: [f64; 3],
    /// The base scenario with this reference and start pose.
    pub scenario: LoadedScenario,
}

/// A trajectory set, loaded and checked.
#[derive(Clone, Debug)]
pub struct TrajectorySet {
    /// The set file (for messages): a path or `builtin:NAME`.
    pub origin: String,
    /// The base scenario's origin.
    pub base: String,
    /// `±[along m, across m, heading rad]` of the start-pose draws.
    pub start_offset: [f64; 3],
    /// The trajectories, in file order.
    pub trajectories: Vec<Trajectory>,
}

fn issue(origin: &str, key: String, value: Option<String>, expected: String) -> InputError {
    InputError::one(origin, InputIssue { key, value, expected, line: None })
}

impl TrajectorySet {
    /// A set file or a built-in set name ([`BUILTIN_SETS`]); start poses from `seed`.
    pub fn load_any(arg: &str, seed: u64, registry: &Registry) -> Result<Self, InputError> {
        // A folder of the same name (the crate's own `trajectories/`) is not a set file.
        if !Path::new(arg).is_file() {
            if let Some((n, text)) = BUILTIN_SETS.iter().find(|(n, _)| *n == arg) {
                return Self::parse(text, &format!("builtin:{n}"), Path::new("."), seed, registry);
            }
        }
        crate::error::file_or_builtin(
            arg,
            BUILTIN_SETS,
            "trajectory set",
            |p| {
                let text = std::fs::read_to_string(p).map_err(|e| InputError::Io { path: p.to_path_buf(), source: e })?;
                let dir = p.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
                Self::parse(&text, &p.display().to_string(), &dir, seed, registry)
            },
            |text, origin| Self::parse(text, origin, Path::new("."), seed, registry),
        )
    }

    /// Parses a set; `dir` resolves a relative base scenario path.
    pub fn parse(text: &str, origin: &str, dir: &Path, seed: u64, registry: &Registry) -> Result<Self, InputError> {
        let f: SetFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| {
                let before = &text[..s.start];
                (before.matches('\n').count() + 1, before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1)
            });
            InputError::one(origin, InputIssue { key: String::new(), value: None, expected: e.message().to_string(), line })
        })?;
        if f.trajectory.is_empty() {
            return Err(issue(origin, "trajectory".into(), None, "at least one [[trajectory]] entry".into()));
        }
        for (i, o) in f.start_offset.iter().enumerate() {
            if !(o.is_finite() && *o >= 0.0) {
                return Err(issue(origin, format!("start_offset[{i}]"), Some(o.to_string()), "a finite number >= 0".into()));
            }
        }
        let base = crate::edit::load_relative(&f.scenario, dir, registry)?;
        let names: Vec<String> = base.controllers().iter().map(|c| c.name().to_string()).collect();
        for need in ["computed_torque", "nn_gain_tuning"] {
            if !names.iter().any(|n| n == need) {
                return Err(issue(
                    origin,
                    "scenario".into(),
                    Some(format!("\"{}\"", f.scenario)),
                    format!("a scenario with a `{need}` controller entry (it has: {})", names.join(", ")),
                ));
            }
        }
        let table = crate::edit::scenario_table(&base)?;
        let mut trajectories: Vec<Trajectory> = Vec::new();
        for (i, e) in f.trajectory.into_iter().enumerate() {
            if trajectories.iter().any(|t| t.name == e.name) || e.name.is_empty() {
                return Err(issue(
                    origin,
                    format!("trajectory[{i}].name"),
                    Some(format!("\"{}\"", e.name)),
                    "a name not used before".into(),
                ));
            }
            let here = format!("{origin}: trajectory[{i}] ({})", e.name);
            let family = e.reference.get("kind").and_then(|k| k.as_str()).unwrap_or("").to_string();
            let mut t = table.clone();
            t.insert("reference".into(), toml::Value::Table(e.reference));
            let s = crate::edit::parse_table(&t, &here, &base.base_dir, registry)?;
            let r0 = crate::build::reference(&s)?.eval(0.0).pose;
            let mut g = SplitMix64::for_stream(seed ^ START_STREAM, i as u64);
            let o = f.start_offset;
            let (along, across, dth) = (g.uniform_in(-o[0], o[0]), g.uniform_in(-o[1], o[1]), g.uniform_in(-o[2], o[2]));
            let (sn, cs) = r0.theta.sin_cos();
            let start = [r0.x + cs * along - sn * across, r0.y + sn * along + cs * across, r0.theta + dth];
            let mut t2 = t.clone();
            let pose = toml::Value::Array(start.iter().map(|x| toml::Value::Float(*x)).collect());
            crate::edit::set_value(&mut t2, &crate::edit::KeyPath::parse("initial.pose").expect("valid"), pose)
                .map_err(|m| issue(&here, "initial.pose".into(), None, m))?;
            let scenario = crate::edit::parse_table(&t2, &here, &base.base_dir, registry)?;
            trajectories.push(Trajectory { name: e.name, family, start, scenario });
        }
        Ok(Self { origin: origin.to_string(), base: base.origin.clone(), start_offset: f.start_offset, trajectories })
    }

    /// `(runs, plant steps)` of [`run`] at most: per trajectory its two rows, the tuned row and
    /// the tune file's evaluation budget.
    pub fn work(&self) -> Result<(u64, u64), InputError> {
        let per = 3 + crate::tune::Tuning::parse_for(TUNE, "builtin:claim3_ct", vec![self.trajectories[0].scenario.clone()])?
            .search
            .max_evals as u64;
        let mut steps = 0u64;
        for t in &self.trajectories {
            steps = steps.saturating_add(Prepared::new(t.scenario.clone())?.plant_steps().saturating_mul(per));
        }
        Ok((per * self.trajectories.len() as u64, steps))
    }

    /// The families in order of first appearance.
    pub fn families(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for t in &self.trajectories {
            if !out.contains(&t.family) {
                out.push(t.family.clone());
            }
        }
        out
    }
}

/// How one row's run on one trajectory ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RowResult {
    /// The row ([`ROWS`]).
    pub row: &'static str,
    /// `completed`, `diverged` or `invalid`.
    pub status: String,
    /// The run's stop, in words, when it did not complete.
    pub cause: Option<String>,
    /// The headline metric, m (`None` when the run did not complete).
    pub error: Option<f64>,
    /// Control effort Σ‖τ‖²Δt, N²m²s (`None` when the run did not complete).
    pub effort: Option<f64>,
    /// The gains `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)` the row ran with (for `nn_gain_tuning`: where they
    /// ended, the last kept log row).
    pub gains: Option<[f64; 5]>,
}

/// One trajectory's three rows and the offline step's cost.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrajectoryResult {
    /// The trajectory.
    pub name: String,
    /// Its family.
    pub family: String,
    /// Its drawn start pose.
    pub start: [f64; 3],
    /// The rows, in the order of [`ROWS`].
    pub rows: Vec<RowResult>,
    /// Runs the offline tuning took (evaluations of `wmr tune`).
    pub tune_runs: usize,
    /// Wall-clock seconds the offline tuning took (not deterministic; not in the JSON).
    #[serde(skip)]
    pub tune_seconds: f64,
}

impl TrajectoryResult {
    fn row(&self, name: &str) -> &RowResult {
        self.rows.iter().find(|r| r.row == name).expect("every row is present")
    }
}

fn row_result(row: &'static str, p: &Result<Prepared, InputError>, i: usize, gains: Option<[f64; 5]>) -> RowResult {
    let invalid = |m: String| RowResult { row, status: "invalid".into(), cause: Some(m), error: None, effort: None, gains };
    let Ok(p) = p else { return invalid(p.as_ref().err().map_or(String::new(), |e| e.to_string())) };
    let keep = if row == "nn_gain_tuning" { Some(20) } else { None };
    match p.run(i, &RunOptions { csv_dir: None, keep_rows: keep }) {
        Err(e) => invalid(e.to_string()),
        Ok(rec) => {
            let m: &Metrics = &rec.metrics;
            let gains = if row == "nn_gain_tuning" {
                rec.rows.last().and_then(|r| {
                    let s = r.signals.as_slice();
                    (s.len() >= 5).then(|| [s[0], s[1], s[2], s[3], s[4]])
                })
            } else {
                gains
            };
            match &rec.status {
                RunStatus::Completed => RowResult {
                    row,
                    status: "completed".into(),
                    cause: None,
                    error: m.pos_rms_after_transient_m,
                    effort: Some(m.torque_effort_N2m2_s),
                    gains,
                },
                s @ RunStatus::Diverged { .. } => {
                    RowResult { row, status: "diverged".into(), cause: Some(s.to_string()), error: None, effort: None, gains }
                }
            }
        }
    }
}

/// The gains `(k_x, k_y, k_θ, k₄ᵥ, k₄ω)` of `s`'s `computed_torque` entry, as written.
fn ct_gains(s: &LoadedScenario) -> Option<[f64; 5]> {
    s.controllers().into_iter().find(|c| c.name() == "computed_torque").and_then(|c| match c {
        crate::scenario::ControllerSpec::Builtin(crate::scenario::BuiltinSpec::ComputedTorque { kinematic: k, gains: g, .. }) => {
            Some([k.kx, k.ky, k.ktheta, g.k4[0], g.k4[1]])
        }
        _ => None,
    })
}

/// The controller entry index of `name` in `s`.
fn index_of(s: &LoadedScenario, name: &str) -> usize {
    s.controllers().iter().position(|c| c.name() == name).expect("checked when the set was loaded")
}

/// The offline step on one trajectory: the tuned scenario, the gains found, the runs taken.
struct Tuned {
    prepared: Result<Prepared, InputError>,
    gains: [f64; 5],
    runs: usize,
}

/// Runs `wmr tune`'s search ([`TUNE`]) on `s` alone and prepares `s` at the best gains.
fn tune_for(s: &LoadedScenario) -> Result<Tuned, InputError> {
    let tuning = crate::tune::Tuning::parse_for(TUNE, "builtin:claim3_ct", vec![s.clone()])?;
    let r = tuning.run(&mut |_, _| {});
    let b = &r.best.gains;
    // The tune file's gains: kx, ky, ktheta, then k4 with both entries linked.
    Ok(Tuned { prepared: tuning.prepare(0, b), gains: [b[0], b[1], b[2], b[3], b[3]], runs: r.evals })
}

/// Runs one trajectory: the default and online rows, the offline tuning, the tuned row.
fn run_one(t: &Trajectory) -> TrajectoryResult {
    let s = &t.scenario;
    let prepared = Prepared::new(s.clone());
    let ct = row_result("computed_torque", &prepared, index_of(s, "computed_torque"), ct_gains(s));
    let gt = row_result("nn_gain_tuning", &prepared, index_of(s, "nn_gain_tuning"), None);
    let started = std::time::Instant::now();
    let tuned = tune_for(s);
    let tune_seconds = started.elapsed().as_secs_f64();
    let (tuned_row, tune_runs) = match tuned {
        Ok(t) => (row_result("computed_torque_tuned", &t.prepared, index_of(s, "computed_torque"), Some(t.gains)), t.runs),
        Err(e) => (
            RowResult {
                row: "computed_torque_tuned",
                status: "invalid".into(),
                cause: Some(e.to_string()),
                error: None,
                effort: None,
                gains: None,
            },
            0,
        ),
    };
    TrajectoryResult {
        name: t.name.clone(),
        family: t.family.clone(),
        start: t.start,
        rows: vec![ct, tuned_row, gt],
        tune_runs,
        tune_seconds,
    }
}

/// Runs every trajectory of `set` on the current rayon pool (the results do not depend on the
/// number of threads); `progress` is called with (done, all).
pub fn run(set: &TrajectorySet, progress: &(dyn Fn(u64, u64) + Sync)) -> Vec<TrajectoryResult> {
    let total = set.trajectories.len() as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    set.trajectories
        .par_iter()
        .map(|t| {
            let r = run_one(t);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
            r
        })
        .collect()
}

fn end_of(r: &RowResult) -> RunEnd {
    match r.status.as_str() {
        "completed" => RunEnd::Completed,
        "diverged" => RunEnd::Failed,
        _ => RunEnd::NotRun,
    }
}

/// The comparison of `subject − opponent` over the trajectories of one family.
fn comparison(
    family: &str,
    results: &[&TrajectoryResult],
    subject: &'static str,
    opponent: &'static str,
    claim: Claim,
    settings: &StudySettings,
    confidence: f64,
) -> Comparison {
    let side = |row: &str| -> (Vec<f64>, Vec<RunEnd>) {
        (results.iter().map(|r| r.row(row).error.unwrap_or(f64::NAN)).collect(), results.iter().map(|r| end_of(r.row(row))).collect())
    };
    crate::experiment::paired_comparison(
        format!("trajectories: {family}"),
        [subject, opponent],
        &[side(subject), side(opponent)],
        claim,
        settings,
        confidence,
    )
}

/// What the trajectories drew and what stayed fixed, for the setup text.
pub fn setup(set: &TrajectorySet, results: &[TrajectoryResult]) -> String {
    let fams: Vec<String> =
        set.families().iter().map(|f| format!("{} {f}", set.trajectories.iter().filter(|t| &t.family == f).count())).collect();
    let runs: usize = results.iter().map(|r| r.tune_runs).sum();
    let o = set.start_offset;
    let robot = set.trajectories.first().map_or(String::new(), |t| crate::experiment::scenario_setup(&t.scenario));
    let gains =
        set.trajectories.first().and_then(|t| ct_gains(&t.scenario)).map_or("as its entry sets them".to_string(), |g| {
            format!("kx {}, ky {}, ktheta {}, K4 [{}, {}]", g[0], g[1], g[2], g[3], g[4])
        });
    format!(
        "{}{} trajectories of the set {} ({}), the claim's replicates (paired, one per trajectory), on the robot, model and timing of {} ({robot}; \
         the same robot on every trajectory, fixed). Each start pose is drawn within ±{} m along, ±{} m across and ±{} rad of the \
         reference's start pose. `computed_torque` runs its fixed gains ({gains}); \
         `computed_torque_tuned` runs the gains `wmr tune` found for that trajectory and start alone (Nelder–Mead on kx, ky, \
         ktheta and K4 in nn_gain_tuning's gain box, for the headline metric, at most 40 runs: {runs} runs in all); \
         `nn_gain_tuning` starts from its entry's initial gains. Compared per reference family, Bonferroni over the families.",
        crate::experiment::SCOPE_MARKER,
        set.trajectories.len(),
        set.origin,
        fams.join(", "),
        set.base,
        o[0],
        o[1],
        o[2],
    )
}

fn tally(comps: &[Comparison]) -> String {
    let mut parts = Vec::new();
    for c in comps {
        let what = match (&c.interval, c.decided_by) {
            (_, DecidedBy::Failures) => format!(
                "{} by failed runs ({} of {} vs {} of {})",
                c.outcome.label(),
                c.completion.subject_only_failed,
                c.completion.replicates,
                c.completion.opponent_only_failed,
                c.completion.replicates
            ),
            (Some(i), _) => format!(
                "{}: {:.2} vs {:.2} mm, difference {:+.2} mm [{:+.2}, {:+.2}], margin {:.2} mm",
                c.outcome.label(),
                i.mean_a * 1e3,
                i.mean_b * 1e3,
                i.diff * 1e3,
                i.low * 1e3,
                i.high * 1e3,
                c.margin * 1e3
            ),
            (None, _) => format!("{}: fewer than two completed pairs", c.outcome.label()),
        };
        parts.push(format!("{}: {what}", c.scenario.trim_start_matches("trajectories: ")));
    }
    parts.join("; ")
}

/// Claims 3a and 3b on the results of [`run`].
pub fn verdicts(set: &TrajectorySet, results: &[TrajectoryResult], settings: &StudySettings) -> Vec<Verdict> {
    let families = set.families();
    let each = stats::bonferroni(settings.confidence, families.len());
    let base_setup = setup(set, results);
    let mut out = Vec::new();
    for (id, title, opponent, claim, text, scope) in [
        (
            "claim_3a",
            "3a. Online gain tuning beats the fixed default gains",
            "computed_torque",
            Claim::Lower,
            "3a. Online tuning through the NN direct model improves on the fixed default gains: nn_gain_tuning's tracking \
             error is lower than computed torque's with its default gains, by more than the margin, on every family of \
             trajectories",
            "The seed's conclusion, superiority: `nn_gain_tuning` against `computed_torque` with the default gains it starts from.",
        ),
        (
            "claim_3b",
            "3b. Online gain tuning is no worse than gains tuned offline per trajectory",
            "computed_torque_tuned",
            Claim::NotHigher,
            "3b. Online tuning removes the per-trajectory tuning step: nn_gain_tuning's tracking error is not higher than \
             computed torque's with gains tuned offline for each trajectory and start, by more than the margin, on every \
             family of trajectories",
            "The seed's conclusion, non-inferiority: `nn_gain_tuning` against `computed_torque_tuned` (the step the seed wants to remove).",
        ),
    ] {
        let comps: Vec<Comparison> = families
            .iter()
            .map(|f| {
                let rs: Vec<&TrajectoryResult> = results.iter().filter(|r| &r.family == f).collect();
                comparison(f, &rs, "nn_gain_tuning", opponent, claim, settings, each)
            })
            .collect();
        out.push(Verdict {
            id: id.into(),
            title: title.into(),
            claim: text.into(),
            outcome: Outcome::all(comps.iter().map(|c| c.outcome)),
            evidence: Evidence {
                summary: tally(&comps),
                replicates: results.len() as u64,
                margin: settings.margin,
                confidence: settings.confidence,
                confidence_each: each,
                comparisons: comps,
            },
            setup: format!("{scope} {base_setup}"),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_set_loads_with_every_family_and_drawn_starts() {
        let set = TrajectorySet::load_any("trajectories", 1, &Registry::builtin()).unwrap();
        assert_eq!(set.families(), ["line", "circle", "figure_eight", "waypoints"]);
        assert_eq!(set.trajectories.len(), 32);
        let again = TrajectorySet::load_any("trajectories", 1, &Registry::builtin()).unwrap();
        let other = TrajectorySet::load_any("trajectories", 2, &Registry::builtin()).unwrap();
        for ((a, b), c) in set.trajectories.iter().zip(&again.trajectories).zip(&other.trajectories) {
            assert_eq!(a.start, b.start);
            assert_ne!(a.start, c.start);
            assert_eq!(a.scenario.scenario.initial.pose, a.start);
        }
    }

    #[test]
    fn bad_sets_name_the_key() {
        let r = Registry::builtin();
        let e = TrajectorySet::parse("scenario = \"study_trajectories\"\nstart_offset = [0.1, 0.1, -1.0]\n[[trajectory]]\nname = \"a\"\nreference = { kind = \"line\" }\n", "t.toml", Path::new("."), 1, &r).unwrap_err().to_string();
        assert!(e.contains("start_offset[2]") && e.contains("-1"), "{e}");
        let e = TrajectorySet::parse(
            "scenario = \"line\"\nstart_offset = [0.1, 0.1, 0.1]\n[[trajectory]]\nname = \"a\"\nreference = { kind = \"line\" }\n",
            "t.toml",
            Path::new("."),
            1,
            &r,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("nn_gain_tuning"), "{e}");
        let e = TrajectorySet::parse("scenario = \"study_trajectories\"\nstart_offset = [0.1, 0.1, 0.1]\n[[trajectory]]\nname = \"a\"\nreference = { kind = \"circle\", radius = -2.0 }\n", "t.toml", Path::new("."), 1, &r).unwrap_err().to_string();
        assert!(e.contains("trajectory[0] (a)") && e.contains("reference.radius"), "{e}");
        let e = TrajectorySet::parse(
            "scenario = \"study_trajectories\"\nstart_offset = [0.1, 0.1, 0.1]\nspeed = 3\n",
            "t.toml",
            Path::new("."),
            1,
            &r,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("t.toml") && e.contains("speed"), "{e}");
    }
}
