//! The population study behind `wmr compare`: each scenario becomes a population of paired
//! replicates ([`crate::population`]); the fair baselines and the NN's ablations are added as
//! rows; every controller family is swept over its gains to trace error against effort; and each
//! claim of the seed is decided with three outcomes from paired confidence intervals and a
//! practical-significance margin ([`crate::stats`]).
//!
//! **Rows added to a scenario** (docs/study.md): the NN rows when it lists an `nn` entry (they
//! are copies of it), `computed_torque_identified` when it lists a `computed_torque` entry and
//! has ideal actuators; a row whose name the scenario already uses is left out, with a note.
//!
//! | row | what it is |
//! |---|---|
//! | `computed_torque_identified` | computed torque with the `[model]` that [`crate::identify`] fits to the excitation logs the NN trains on |
//! | `nn_untrained` | the NN with Ŵ = 0 and V̂ random (no training data) — claim 2, and the "online only" ablation |
//! | `nn_other_robot` | the NN with offline weights trained on excitation runs of the *nominal* robot (the controllers' `[model]`), not the true one — claim 2 |
//! | `nn_offline_only` | the trained NN with `f = g = 0`: no online update |
//! | `nn_no_robust` | the trained NN with `kz = 0`: no robustifying term |
//! | `nn_no_emod` | the trained NN with `kappa = 0`: no e-modification |
//! | `nn_gain_tuned` | the trained NN with its kinematic gains tuned online through an NN direct model (`[controller.tuning]`, defaults) — claim 3's question for the NN |
//!
//! **The headline metric** is the RMS position error after the transient
//! (`pos_rms_after_transient_m`, docs/metrics.md); the effort is `torque_effort_N2m2_s`.

use crate::error::{InputError, InputIssue};
use crate::identify::Identification;
use crate::par::*;
use crate::population::{self, Arm, Front, Role};
use crate::scenario::{BuiltinSpec, ControllerSpec, LoadedScenario};
use crate::stats::{self, Claim, Completion, DecidedBy, Describe, Margin, Outcome, PairedInterval};
use crate::study::{self, StudyError};
use crate::sweep::{PointResult, Sweep};
use serde::Serialize;
use std::path::Path;
use wmr_core::params::RobotParams;

/// The headline metric.
pub const HEADLINE: &str = "pos_rms_after_transient_m";
/// The effort metric.
pub const EFFORT: &str = "torque_effort_N2m2_s";

/// The names of the rows the study adds, in order.
pub const EXTRA_ROWS: [&str; 7] =
    ["computed_torque_identified", "nn_untrained", "nn_other_robot", "nn_offline_only", "nn_no_robust", "nn_no_emod", "nn_gain_tuned"];

/// Settings of the population study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudySettings {
    /// Replicates per scenario (≥ 2). Default 20.
    pub replicates: u64,
    /// Master seed of the replicates' draws (< 2⁶³). Default 1.
    pub seed: u64,
    /// Practical-significance margin. Default max(1 mm, 10 % of the opponent's mean).
    pub margin: Margin,
    /// Family-wise confidence of each claim. Default 0.95.
    pub confidence: f64,
    /// Gain factors of the effort sweeps besides 1. Default 0.25, 0.5, 2, 4, 8.
    pub gain_scales: Vec<f64>,
    /// Replicates of each gain-sweep point (the first ones of the population; 0: no sweeps).
    /// Default 3.
    pub sweep_replicates: u64,
    /// Add the baselines and ablations of the module docs. Default true.
    pub extra_rows: bool,
    /// Share of the replicates by which one controller's failed runs must exceed the other's
    /// to decide a comparison against it ([`crate::stats`], "Failed runs count"). Default 0.05.
    pub failure_share: f64,
}

impl StudySettings {
    /// Replicates each gain-sweep point runs: `sweep_replicates`, at most `replicates` (the
    /// first ones of the population).
    pub fn sweep_count(&self) -> usize {
        self.sweep_replicates.min(self.replicates) as usize
    }
}

/// A row's own point on its gain sweep (gain 1): the means over the first
/// [`StudySettings::sweep_count`] replicates of the population, the replicates every sweep
/// point runs.
pub fn own_point(a: &Arm, settings: &StudySettings) -> population::FrontPoint {
    population::front_point(1.0, &a.rows[..settings.sweep_count().min(a.rows.len())], HEADLINE)
}

impl Default for StudySettings {
    fn default() -> Self {
        Self {
            replicates: 20,
            seed: 1,
            margin: Margin::default(),
            confidence: 0.95,
            gain_scales: vec![0.25, 0.5, 2.0, 4.0, 8.0],
            sweep_replicates: 3,
            extra_rows: true,
            failure_share: stats::FAILURE_SHARE,
        }
    }
}

/// A scenario made ready for the study: NN weights filled in, extra rows added.
#[derive(Clone, Debug)]
pub struct StudyScenario {
    /// The scenario with its rows (those of the file, then the extra NN rows).
    pub main: LoadedScenario,
    /// The identification and the scenario that runs `computed_torque_identified` with it.
    pub identified: Option<(Identification, LoadedScenario)>,
    /// What was done to prepare it (training, identification), for the report.
    pub notes: Vec<String>,
}

fn input_error(origin: &str, key: &str, expected: String) -> InputError {
    InputError::one(origin, InputIssue { key: key.into(), value: None, expected, line: None })
}

fn nn_spec(s: &LoadedScenario) -> Option<ControllerSpec> {
    s.controllers().into_iter().find(|c| c.kind() == "nn")
}

fn with_name(spec: &ControllerSpec, name: &str, edit: impl FnOnce(&mut BuiltinSpec)) -> ControllerSpec {
    let mut spec = spec.clone();
    if let ControllerSpec::Builtin(b) = &mut spec {
        match b {
            BuiltinSpec::KinematicPd { name: n, .. }
            | BuiltinSpec::ComputedTorque { name: n, .. }
            | BuiltinSpec::Nn { name: n, .. }
            | BuiltinSpec::OpenLoop { name: n, .. } => *n = Some(name.to_string()),
        }
        edit(b);
    }
    spec
}

/// The true robot of a scenario replaced by its nominal model (the robot the controllers
/// believe they have), for training the `nn_other_robot` row.
pub fn nominal_robot(s: &LoadedScenario) -> LoadedScenario {
    let mut t = s.clone();
    t.scenario.robot = s.model;
    t.scenario.motors = s.model_motors;
    t.scenario.model = None;
    t
}

/// Whether the robot differs from the model, or disturbances act (what claim 1 is about).
pub fn has_mismatch(s: &LoadedScenario) -> bool {
    s.scenario.robot != s.model || s.scenario.motors != s.model_motors || !s.scenario.disturbances.is_empty()
}

/// Runs the excitation runs of `s`'s true robot and identifies its parameters from their logs.
pub fn identify_robot(s: &LoadedScenario) -> Result<Identification, String> {
    if s.scenario.motors.is_some() {
        return Err("identification needs ideal actuators (the scenario has [motors])".into());
    }
    let runs = study::excitation_for(s).map_err(|e| e.to_string())?;
    let mut logs = Vec::new();
    for r in &runs {
        let p = crate::runner::Prepared::new(r.clone()).map_err(|e| e.to_string())?;
        let rec = p.run(0, &crate::runner::RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) }).map_err(|e| e.to_string())?;
        logs.push(rec.rows);
    }
    let refs: Vec<&[crate::log::LogRow]> = logs.iter().map(Vec::as_slice).collect();
    crate::identify::fit(&refs, &s.model).map_err(|e| e.to_string())
}

/// Prepares the scenarios of a study: trains the NN for each true robot (and for the nominal
/// robot, for `nn_other_robot`) through the cache in `cache_dir`, identifies the model for
/// `computed_torque_identified`, and adds the extra rows (when `settings.extra_rows`).
pub fn prepare(
    loaded: Vec<LoadedScenario>,
    settings: &StudySettings,
    cache_dir: &Path,
    retrain: bool,
    on_wait: &dyn Fn(&Path),
) -> Result<Vec<StudyScenario>, StudyError> {
    let train = study::study_train_settings();
    let mut out = Vec::new();
    // Each weight file is described once (the first scenario that needs it trains or loads it).
    let mut seen: Vec<std::path::PathBuf> = Vec::new();
    let mut fits: Vec<(RobotParams, RobotParams, Result<Identification, String>)> = Vec::new();
    let mut note_once = |t: &study::Trained, robot: &str, notes: &mut Vec<String>| {
        if !seen.contains(&t.path) {
            seen.push(t.path.clone());
            notes.push(training_note(t, robot));
        }
    };
    for mut s in loaded {
        let mut notes = Vec::new();
        if study::needs_training(&s) {
            let t = study::trained_weights(&s, &train, cache_dir, retrain, on_wait)?;
            note_once(&t, "the true robot", &mut notes);
            study::use_trained(&mut s, &t);
        }
        let mut identified = None;
        let has_ct = s.controllers().iter().any(|c| c.kind() == "computed_torque");
        if settings.extra_rows {
            let names: Vec<String> = s.controllers().iter().map(|c| c.name().to_string()).collect();
            let taken = |n: &str| names.iter().any(|x| x == n);
            if let Some(nn) = nn_spec(&s) {
                let mut specs = s.controllers();
                let other = nominal_robot(&s);
                let t = study::trained_weights(&other, &train, cache_dir, retrain, on_wait)?;
                note_once(&t, "the nominal robot (the controllers' [model])", &mut notes);
                let other_path = std::path::absolute(&t.path).unwrap_or(t.path.clone());
                let mut extra = vec![
                    with_name(&nn, "nn_untrained", |b| {
                        if let BuiltinSpec::Nn { network, .. } = b {
                            network.weights = None;
                        }
                    }),
                    with_name(&nn, "nn_other_robot", |b| {
                        if let BuiltinSpec::Nn { network, .. } = b {
                            network.weights = Some(other_path.clone());
                            network.hidden = t.weights.hidden;
                        }
                    }),
                ];
                let ablate = |name: &str, f: fn(&mut wmr_core::control::nn::NnGains)| {
                    with_name(&nn, name, |b| {
                        if let BuiltinSpec::Nn { gains, .. } = b {
                            f(gains);
                        }
                    })
                };
                extra.push(ablate("nn_offline_only", |g| {
                    g.f = 0.0;
                    g.g = 0.0;
                }));
                extra.push(ablate("nn_no_robust", |g| g.kz = 0.0));
                extra.push(ablate("nn_no_emod", |g| g.kappa = 0.0));
                extra.push(with_name(&nn, "nn_gain_tuned", |b| {
                    if let BuiltinSpec::Nn { tuning, .. } = b {
                        *tuning = Some(Default::default());
                    }
                }));
                for e in extra {
                    if taken(e.name()) {
                        notes.push(format!(
                            "{}: a controller is already named {}; the study's row of that name is left out",
                            s.scenario.name,
                            e.name()
                        ));
                    } else {
                        specs.push(e);
                    }
                }
                s.scenario.controllers = specs;
            }
            if has_ct && !taken("computed_torque_identified") {
                // Scenarios with the same robot and model share one identification.
                let known = fits.iter().find(|(r, m, _)| *r == s.scenario.robot && *m == s.model).map(|(_, _, id)| id.clone());
                let fit = known.unwrap_or_else(|| identify_robot(&s));
                fits.push((s.scenario.robot, s.model, fit.clone()));
                match fit {
                    Ok(id) => {
                        let scenario = identified_scenario(&s, &id)?;
                        notes.push(identification_note(&s, &id));
                        identified = Some((id, scenario));
                    }
                    Err(e) => notes.push(format!("{}: computed torque with an identified model left out: {e}", s.scenario.name)),
                }
            }
        }
        out.push(StudyScenario { main: s, identified, notes });
    }
    Ok(out)
}

fn training_note(t: &study::Trained, robot: &str) -> String {
    match &t.report {
        Some(r) => format!(
            "NN trained offline on {} samples of excitation runs of {robot}: held-out RMSE {:.3} N / {:.3} N m (untrained {:.3} N / {:.3} N m).",
            r.n_train, r.validation_rmse[0], r.validation_rmse[1], r.untrained_validation_rmse[0], r.untrained_validation_rmse[1]
        ),
        None => format!("NN weights for {robot} from the cache ({}).", t.path.display()),
    }
}

fn identification_note(s: &LoadedScenario, id: &Identification) -> String {
    let (m, r) = (&id.model, &s.scenario.robot);
    format!(
        "Model identified from {} samples of the excitation runs (the NN's training data): platform_mass {:.3} kg, com_offset {:.4} m, \
         platform_inertia {:.4} kg m^2, friction viscous {:.4} N m s/rad, coulomb {:.4} N m (true robot: {}, {}, {}, {}, {}).",
        id.samples,
        m.platform_mass,
        m.com_offset,
        m.platform_inertia,
        m.friction.viscous,
        m.friction.coulomb,
        r.platform_mass,
        r.com_offset,
        r.platform_inertia,
        r.friction.viscous,
        r.friction.coulomb
    )
}

/// The scenario that runs `computed_torque_identified`: `s` with the identified `[model]` and
/// only its `computed_torque` entry, renamed.
fn identified_scenario(s: &LoadedScenario, id: &Identification) -> Result<LoadedScenario, InputError> {
    let mut t = crate::edit::scenario_table(s)?;
    let model = toml::Table::try_from(id.model).map_err(|e| input_error(&s.origin, "model", format!("an identified model ({e})")))?;
    t.insert("model".into(), toml::Value::Table(model));
    let ct = s
        .controllers()
        .into_iter()
        .find(|c| c.kind() == "computed_torque")
        .map(|c| with_name(&c, "computed_torque_identified", |_| {}))
        .ok_or_else(|| input_error(&s.origin, "controller", "a computed_torque entry".into()))?;
    let ct = toml::Value::try_from(&ct).map_err(|e| input_error(&s.origin, "controller", e.to_string()))?;
    t.insert("controller".into(), toml::Value::Array(vec![ct]));
    crate::edit::parse_table(&t, &format!("{} (identified model)", s.origin), &s.base_dir, &s.registry)
}

/// The role of a row by its name.
pub fn role_of(name: &str) -> Role {
    match name {
        "computed_torque_identified" => Role::Identified,
        "nn_untrained" | "nn_other_robot" => Role::Claim2,
        "nn_offline_only" | "nn_no_robust" | "nn_no_emod" => Role::Ablation,
        "nn_gain_tuned" => Role::Tuned,
        _ => Role::Scenario,
    }
}

/// One scenario's population, fronts and the scenario as run.
#[derive(Clone, Debug)]
pub struct ScenarioStudy {
    /// The scenario with its rows.
    pub scenario: LoadedScenario,
    /// The population sweep (its axes name the drawn parts).
    pub sweep: Sweep,
    /// The points of the population (rows of the scenario's controllers).
    pub points: Vec<PointResult>,
    /// One arm per row, the identified-model row included.
    pub arms: Vec<Arm>,
    /// One gain sweep per controller family with knobs.
    pub fronts: Vec<Front>,
    /// The identification behind `computed_torque_identified`, if it ran.
    pub identification: Option<Identification>,
}

impl ScenarioStudy {
    /// The arm named `name`.
    pub fn arm(&self, name: &str) -> Option<&Arm> {
        self.arms.iter().find(|a| a.name == name)
    }

    /// The front of the controller named `name`.
    pub fn front(&self, name: &str) -> Option<&Front> {
        self.fronts.iter().find(|f| f.controller == name)
    }
}

/// A job of the study: one point of one sweep.
struct Job {
    sweep: usize,
    point: u64,
}

/// Runs the populations and gain sweeps of `prepared` on the current rayon pool; `progress` is
/// called with (points done, points in all).
pub fn run(
    prepared: &[StudyScenario],
    settings: &StudySettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<ScenarioStudy>, StudyError> {
    if settings.replicates < 2 {
        return Err(StudyError::from(input_error(
            "wmr compare",
            "replicates",
            format!("at least 2 replicates (got {})", settings.replicates),
        )));
    }
    // Sweeps: per scenario the population, the identified row, then one per (family, scale).
    struct Planned {
        scenario: usize,
        what: Planned2,
        sweep: Sweep,
    }
    enum Planned2 {
        Population,
        Identified,
        Front { controller: String, scale: f64 },
    }
    let mut plan: Vec<Planned> = Vec::new();
    for (k, p) in prepared.iter().enumerate() {
        let table = crate::edit::scenario_table(&p.main)?;
        let sweep = population::sweep_of_table(&table, &p.main, settings.replicates, settings.seed, None)?;
        plan.push(Planned { scenario: k, what: Planned2::Population, sweep });
        if let Some((_, s)) = &p.identified {
            plan.push(Planned {
                scenario: k,
                what: Planned2::Identified,
                // The identified row runs on the main population's draws (its own [model]
                // would centre the robot's draws elsewhere): paired replicate by replicate.
                sweep: population::sweep_drawing(&crate::edit::scenario_table(s)?, &table, s, settings.replicates, settings.seed, None)?,
            });
        }
        let r = settings.sweep_count() as u64;
        if r == 0 {
            continue;
        }
        for (j, c) in p.main.controllers().iter().enumerate() {
            if role_of(c.name()) != Role::Scenario || population::gain_knobs(c.kind()).is_none() {
                continue;
            }
            for &scale in &settings.gain_scales {
                let Some(t) = population::scaled_gains(&table, j, c.kind(), scale) else { continue };
                let names = [c.name().to_string()];
                let sweep = population::sweep_of_table(&t, &p.main, r, settings.seed, Some(&names))?;
                plan.push(Planned { scenario: k, what: Planned2::Front { controller: c.name().to_string(), scale }, sweep });
            }
        }
    }
    let jobs: Vec<Job> =
        plan.iter().enumerate().flat_map(|(i, p)| (0..p.sweep.points()).map(move |point| Job { sweep: i, point })).collect();
    let total = jobs.len() as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let results: Vec<PointResult> = jobs
        .par_iter()
        .map(|j| {
            let r = plan[j.sweep].sweep.run_point(j.point);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            r
        })
        .collect();
    // Runs stopped early by a stop request are not results.
    if crate::runner::stop_requested() {
        return Err(StudyError::Run(crate::runner::RunError::Stopped));
    }
    // Regroup by sweep (jobs are in sweep order, points in index order).
    let mut by_sweep: Vec<Vec<PointResult>> = plan.iter().map(|_| Vec::new()).collect();
    for (j, r) in jobs.iter().zip(results) {
        by_sweep[j.sweep].push(r);
    }
    let mut out: Vec<ScenarioStudy> = Vec::new();
    for (k, p) in prepared.iter().enumerate() {
        let mut arms = Vec::new();
        let mut points = Vec::new();
        let mut sweep = None;
        let mut fronts: Vec<Front> = Vec::new();
        for (pl, pts) in plan.iter().zip(&by_sweep).filter(|(pl, _)| pl.scenario == k) {
            match &pl.what {
                Planned2::Population => {
                    arms.extend(population::arms(&pl.sweep, pts, &role_of));
                    points = pts.clone();
                    sweep = Some(pl.sweep.clone());
                }
                Planned2::Identified => arms.extend(population::arms(&pl.sweep, pts, &role_of)),
                Planned2::Front { controller, scale } => {
                    let rows: Vec<_> = pts.iter().flat_map(|p| p.rows.iter().cloned()).collect();
                    let kind = p.main.controllers().iter().find(|c| c.name() == controller).map_or(String::new(), |c| c.kind().to_string());
                    let point = population::front_point(*scale, &rows, HEADLINE);
                    match fronts.iter_mut().find(|f| &f.controller == controller) {
                        Some(f) => f.points.push(point),
                        None => fronts.push(Front { controller: controller.clone(), kind, points: vec![point] }),
                    }
                }
            }
        }
        // Scale 1 is the population's first replicates.
        for f in &mut fronts {
            if let Some(a) = arms.iter().find(|a| a.name == f.controller) {
                f.points.push(own_point(a, settings));
            }
            f.points.sort_by(|a, b| a.gain_scale.total_cmp(&b.gain_scale));
        }
        let Some(sweep) = sweep else { continue };
        out.push(ScenarioStudy {
            scenario: p.main.clone(),
            sweep,
            points,
            arms,
            fronts,
            identification: p.identified.as_ref().map(|(id, _)| id.clone()),
        });
    }
    Ok(out)
}

/// At matched effort: the opponent's error interpolated on its gain sweep at the subject's
/// effort, against the subject's error (both means of the sweeps' replicates).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MatchedEffort {
    /// The subject's mean effort (the budget), N²m²s.
    pub budget: f64,
    /// The subject's mean error there, m.
    pub subject_error: f64,
    /// The opponent's error at the budget (`None`: its sweep does not reach it).
    pub opponent_error: Option<f64>,
    /// `holds` (the subject is lower by more than the margin), `reversed` (higher by more
    /// than the margin), `within the margin`, or `not reached`.
    pub result: String,
    /// Replicates behind each mean.
    pub replicates: usize,
}

/// One paired comparison of a claim.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Scenario.
    pub scenario: String,
    /// The controller the claim is about.
    pub subject: String,
    /// The controller it is compared with.
    pub opponent: String,
    /// What is asserted of `subject − opponent`.
    pub claim: Claim,
    /// Metric compared.
    pub metric: &'static str,
    /// The paired interval over the replicates both completed (`None`: fewer than two).
    pub interval: Option<PairedInterval>,
    /// The margin, m.
    pub margin: f64,
    /// How the runs of both ended: completions and failures, per replicate pair.
    pub completion: Completion,
    /// Whether the failures or the errors of the completed pairs decided the outcome.
    pub decided_by: DecidedBy,
    /// Outcome.
    pub outcome: Outcome,
    /// At matched effort, where both have gain sweeps.
    pub matched_effort: Option<MatchedEffort>,
}

impl Comparison {
    /// How far the interval is from reproducing the claim, in the metric's unit: for a refuted
    /// comparison the interval's lower end beyond the margin (`low − margin`), otherwise its
    /// upper end beyond the claim's threshold (`high − threshold`: negative when reproduced).
    /// Infinite when failed runs decided or there is no interval.
    fn distance(&self) -> f64 {
        match self.interval {
            Some(i) if self.decided_by == DecidedBy::Errors => {
                if self.outcome == Outcome::Refuted {
                    i.low - self.margin
                } else {
                    let threshold = match self.claim {
                        Claim::NotHigher => self.margin,
                        _ => -self.margin,
                    };
                    i.high - threshold
                }
            }
            _ => f64::INFINITY,
        }
    }
}

/// A claim, its outcome and its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Short identifier: `claim_1` (as the paper wrote it: the NN against computed torque),
    /// `claim_1_extension` (wmr's: against every other controller), `claim_2_untrained`,
    /// `claim_2_other_robot`, or `kind_NAME`.
    pub id: String,
    /// A short title for summaries and figure headings, e.g. `1. NN vs computed torque (the
    /// paper's claim)`; [`Verdict::claim`] is the claim in full.
    pub title: String,
    /// The claim.
    pub claim: String,
    /// Outcome.
    pub outcome: Outcome,
    /// The numbers.
    pub evidence: Evidence,
    /// What the controllers were given and how the experiment was set up: first what is
    /// particular to this claim (who is compared with whom, and where), then, from
    /// [`SCOPE_MARKER`] on, the scope it shares with the other claims of the same study
    /// ([`Verdict::setup_parts`]).
    pub setup: String,
}

/// Where a verdict's [`Verdict::setup`] turns from the claim's own comparison to the scope it
/// shares with the other claims drawn from the same population.
pub const SCOPE_MARKER: &str = "Scope: ";

impl Verdict {
    /// The setup split at [`SCOPE_MARKER`]: `(own, shared)`, where `own` says who is compared
    /// with whom and on what, and `shared` (starting with the marker) is the population's scope,
    /// the same text for every claim drawn from it. With no marker, `shared` is empty.
    ///
    /// ```
    /// use wmr_sim::experiment::Verdict;
    /// # let v = |setup: &str| Verdict { id: "x".into(), title: "x".into(), claim: "x".into(), outcome: Default::default(),
    /// #   evidence: wmr_sim::experiment::Evidence { summary: String::new(), replicates: 0, margin: Default::default(),
    /// #   confidence: 0.95, confidence_each: 0.95, comparisons: vec![] }, setup: setup.into() };
    /// assert_eq!(v("`a` against `b`. Scope: 20 replicates.").setup_parts(), ("`a` against `b`.", "Scope: 20 replicates."));
    /// assert_eq!(v("no scope").setup_parts(), ("no scope", ""));
    /// ```
    pub fn setup_parts(&self) -> (&str, &str) {
        match self.setup.find(SCOPE_MARKER) {
            Some(k) => (self.setup[..k].trim_end(), self.setup[k..].trim_end()),
            None => (self.setup.trim_end(), ""),
        }
    }

    /// The (at most) two comparisons that decided the outcome, the most telling first:
    /// - refuted: the refuting comparisons, furthest beyond the margin first;
    /// - inconclusive: the inconclusive ones, furthest from being reproduced first;
    /// - reproduced: the comparisons that came closest to not being reproduced.
    ///
    /// Comparisons decided by failed runs, or without an interval, count as the furthest.
    pub fn deciding(&self) -> Vec<&Comparison> {
        let side = match self.outcome {
            Outcome::Reproduced | Outcome::Refuted => self.outcome,
            _ => Outcome::Inconclusive,
        };
        let mut cs: Vec<&Comparison> = self.evidence.comparisons.iter().filter(|c| c.outcome == side).collect();
        cs.sort_by(|a, b| b.distance().total_cmp(&a.distance()));
        cs.truncate(2);
        cs
    }
}

/// The numbers behind a verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evidence {
    /// A paragraph summing them up.
    pub summary: String,
    /// Replicates per scenario.
    pub replicates: u64,
    /// The margin rule.
    pub margin: Margin,
    /// Family-wise confidence of the claim.
    pub confidence: f64,
    /// Confidence of each comparison's interval (Bonferroni).
    pub confidence_each: f64,
    /// Every comparison.
    pub comparisons: Vec<Comparison>,
}

/// The paired comparison of `subject − opponent` on the headline metric at `confidence`, with
/// the margin of `settings` and, where the opponent has a gain sweep, at matched effort. Failed
/// runs count first ([`stats::decide_failures`]); the errors of the pairs both completed decide
/// otherwise. `None` when either row is missing.
pub fn comparison(
    st: &ScenarioStudy,
    subject: &str,
    opponent: &str,
    claim: Claim,
    settings: &StudySettings,
    confidence: f64,
) -> Option<Comparison> {
    let (a, b) = (st.arm(subject)?, st.arm(opponent)?);
    let sides = [(a.values(HEADLINE), a.ends()), (b.values(HEADLINE), b.ends())];
    let mut c = paired_comparison(st.scenario.scenario.name.clone(), [subject, opponent], &sides, claim, settings, confidence);
    c.matched_effort = matched_effort(st, a, opponent, settings);
    Some(c)
}

/// The comparison of `names[0] − names[1]` from each side's headline values and run ends,
/// replicate by replicate: failed runs first ([`stats::decide_failures`]), then the paired
/// interval of the pairs both completed, against the margin of `settings`. No matched effort.
pub fn paired_comparison(
    scenario: String,
    names: [&str; 2],
    sides: &[(Vec<f64>, Vec<stats::RunEnd>); 2],
    claim: Claim,
    settings: &StudySettings,
    confidence: f64,
) -> Comparison {
    let [(a, a_ends), (b, b_ends)] = sides;
    let interval = stats::paired_t(a, b, confidence);
    // The opponent's mean over the pairs, or over its own completed runs when no pair is left.
    let reference = interval.map_or_else(|| Describe::of(b).map_or(0.0, |d| d.mean), |i| i.mean_b);
    let margin = settings.margin.of(reference);
    let completion = Completion::of(a_ends, b_ends);
    let (outcome, decided_by) = match stats::decide_failures(&completion, settings.failure_share) {
        Some(o) => (o, DecidedBy::Failures),
        None => (interval.map_or(Outcome::Inconclusive, |i| stats::decide(i.low, i.high, margin, claim)), DecidedBy::Errors),
    };
    Comparison {
        scenario,
        subject: names[0].into(),
        opponent: names[1].into(),
        claim,
        metric: HEADLINE,
        interval,
        margin,
        completion,
        decided_by,
        outcome,
        matched_effort: None,
    }
}

fn matched_effort(st: &ScenarioStudy, subject: &Arm, opponent: &str, settings: &StudySettings) -> Option<MatchedEffort> {
    let front = st.front(opponent)?;
    let p = own_point(subject, settings);
    if p.completed < p.replicates || p.replicates == 0 {
        return None;
    }
    let opp = front.error_at(p.effort);
    let result = match opp {
        None => "not reached".to_string(),
        Some(e) => {
            let m = settings.margin.of(e);
            if p.error < e - m {
                "holds".into()
            } else if p.error > e + m {
                "reversed".into()
            } else {
                "within the margin".into()
            }
        }
    };
    Some(MatchedEffort { budget: p.effort, subject_error: p.error, opponent_error: opp, result, replicates: p.replicates })
}

fn tally(comps: &[Comparison]) -> String {
    let count = |o: Outcome| comps.iter().filter(|c| c.outcome == o).count();
    let list = |o: Outcome| {
        let v: Vec<String> = comps
            .iter()
            .filter(|c| c.outcome == o)
            .map(|c| match c.decided_by {
                DecidedBy::Failures => format!("{} on {}, by failed runs", c.opponent, c.scenario),
                DecidedBy::Errors => format!("{} on {}", c.opponent, c.scenario),
            })
            .collect();
        if v.is_empty() {
            String::new()
        } else {
            format!(" ({})", v.join(", "))
        }
    };
    let mut s = format!(
        "{} comparison{}: reproduced {}, refuted {}{}, inconclusive {}{}.",
        comps.len(),
        if comps.len() == 1 { "" } else { "s" },
        count(Outcome::Reproduced),
        count(Outcome::Refuted),
        list(Outcome::Refuted),
        count(Outcome::Inconclusive),
        list(Outcome::Inconclusive)
    );
    s.push(' ');
    s.push_str(&failures(comps));
    let me: Vec<&MatchedEffort> = comps.iter().filter_map(|c| c.matched_effort.as_ref()).collect();
    if !me.is_empty() {
        let n = |w: &str| me.iter().filter(|m| m.result == w).count();
        s.push_str(&format!(
            " Indication at matched effort, not part of the verdict (gain sweeps, means of {} replicates, no interval): the subject's advantage holds in {}, is reversed in {}, within the margin in {}, not reached in {} of {}.",
            me[0].replicates,
            n("holds"),
            n("reversed"),
            n("within the margin"),
            n("not reached"),
            me.len()
        ));
    }
    s
}

/// The failed runs behind `comps`, in words: each controller's failures per scenario, once.
fn failures(comps: &[Comparison]) -> String {
    let mut seen: Vec<(String, String)> = Vec::new();
    let mut parts = Vec::new();
    for c in comps {
        let n = c.completion.replicates;
        for (name, failed) in [
            (&c.subject, c.completion.subject_only_failed + c.completion.both_failed),
            (&c.opponent, c.completion.opponent_only_failed + c.completion.both_failed),
        ] {
            let key = (name.clone(), c.scenario.clone());
            if failed > 0 && !seen.contains(&key) {
                parts.push(format!("{name} {failed} of {n} on {}", c.scenario));
                seen.push(key);
            }
        }
    }
    if parts.is_empty() {
        "Every run of both rows of every comparison completed.".into()
    } else {
        format!("Failed runs (counted against the controller that failed): {}.", parts.join(", "))
    }
}

/// How the NN of a scenario was set up, in words, from the values used.
fn nn_setup(s: &LoadedScenario) -> String {
    let Some(ControllerSpec::Builtin(BuiltinSpec::Nn { gains, network, .. })) = nn_spec(s) else {
        return String::new();
    };
    let m = &s.model;
    let has = |n: &str| s.controllers().iter().any(|c| c.name() == n);
    let mut t = format!(
        "The NN is given the geometry (wheel radius {} m, half track {} m, for B̄) and K_v = ({}, {}) (by default M̄K₄ of the nominal model); \
         `nn` starts from {}.",
        m.wheel_radius,
        m.half_track,
        gains.kv[0],
        gains.kv[1],
        match &network.weights {
            Some(p) => format!(
                "the offline weights {} (which `wmr compare` trains on excitation runs of the true robot — data of the true dynamics — when the scenario names none)",
                p.file_name().map_or(String::new(), |f| f.to_string_lossy().into_owned())
            ),
            None => format!("Ŵ = 0 and V̂ uniform in ±{}", network.init_scale),
        }
    );
    if has("nn_untrained") {
        t.push_str(&format!(" `nn_untrained` starts from Ŵ = 0 and V̂ uniform in ±{} (no training data).", network.init_scale));
    }
    if has("nn_other_robot") {
        t.push_str(&format!(
            " `nn_other_robot` starts from weights trained on excitation runs of the nominal robot (platform_mass {} kg, friction viscous {} / coulomb {}).",
            m.platform_mass, m.friction.viscous, m.friction.coulomb
        ));
    }
    t.push_str(&format!(
        " Computed torque is given the nominal model (platform_mass {} kg, com_offset {} m, platform_inertia {} kg m², friction viscous {} / coulomb {}).",
        m.platform_mass, m.com_offset, m.platform_inertia, m.friction.viscous, m.friction.coulomb
    ));
    t
}

fn population_setup(studies: &[ScenarioStudy], settings: &StudySettings) -> String {
    let scenarios: Vec<&LoadedScenario> = studies.iter().map(|s| &s.scenario).collect();
    let parts = grouped_setups(&scenarios);
    let draws: Vec<String> =
        studies.iter().map(|s| format!("{}: {}", s.scenario.scenario.name, population::describe_draws(&s.sweep))).collect();
    format!(
        "{SCOPE_MARKER}{} replicates per scenario (master seed {}), each drawing, independently and uniformly (docs/study.md, \
         \"The population\"): {}. The same draws for every controller (paired); fixed: the controllers' nominal model, their \
         gains and the NN's offline weights. The intervals speak of this population of robots, references, starts and \
         disturbances, not of others. Scenarios: {}.",
        settings.replicates,
        settings.seed,
        draws.join(" — "),
        parts.join("; ")
    )
}

/// [`scenario_setup`] of each scenario, scenarios with the same text grouped:
/// `"a, b (exact model; no disturbances)"`, in order of first appearance.
pub fn grouped_setups(scenarios: &[&LoadedScenario]) -> Vec<String> {
    let mut groups: Vec<(Vec<&str>, String)> = Vec::new();
    for s in scenarios {
        let text = scenario_setup(s);
        match groups.iter_mut().find(|(_, t)| *t == text) {
            Some((names, _)) => names.push(&s.scenario.name),
            None => groups.push((vec![&s.scenario.name], text)),
        }
    }
    groups.into_iter().map(|(names, text)| format!("{} ({text})", names.join(", "))).collect()
}

/// What differs between a scenario's robot and its model, and its disturbances, in words.
pub fn scenario_setup(s: &LoadedScenario) -> String {
    let (r, m) = (&s.scenario.robot, &s.model);
    let mut diffs = Vec::new();
    let mut add = |name: &str, a: f64, b: f64, unit: &str| {
        if a != b {
            diffs.push(format!("{name} {a} {unit} (model {b})"));
        }
    };
    add("platform_mass", r.platform_mass, m.platform_mass, "kg");
    add("com_offset", r.com_offset, m.com_offset, "m");
    add("platform_inertia", r.platform_inertia, m.platform_inertia, "kg m²");
    add("friction.viscous", r.friction.viscous, m.friction.viscous, "N m s/rad");
    add("friction.coulomb", r.friction.coulomb, m.friction.coulomb, "N m");
    add("wheel_radius", r.wheel_radius, m.wheel_radius, "m");
    add("half_track", r.half_track, m.half_track, "m");
    add("wheel_mass", r.wheel_mass, m.wheel_mass, "kg");
    add("wheel_spin_inertia", r.wheel_spin_inertia, m.wheel_spin_inertia, "kg m²");
    let model = if s.scenario.robot == s.model && s.scenario.motors == s.model_motors {
        "exact model (the controllers' model is the true robot)".to_string()
    } else if diffs.is_empty() {
        "model error in the motors".to_string()
    } else {
        format!("model error: {}", diffs.join(", "))
    };
    let n = s.scenario.disturbances.len();
    let dist = if n == 0 { "no disturbances".to_string() } else { format!("{n} disturbance{}", if n == 1 { "" } else { "s" }) };
    format!("{model}; {dist}")
}

/// The opponents of a claim-1 verdict.
#[derive(Clone, Copy)]
enum Opponents {
    /// `computed_torque` only (the paper's comparison).
    ComputedTorque,
    /// Every row that is not `nn` or one of its variants.
    Every,
}

impl Opponents {
    fn includes(self, a: &Arm) -> bool {
        match self {
            Opponents::ComputedTorque => a.name == "computed_torque",
            Opponents::Every => a.name != "nn" && matches!(a.role, Role::Scenario | Role::Identified) && a.kind != "nn",
        }
    }
}

/// The verdicts on the seed's claims (module docs of [`crate::stats`] for the rules).
pub fn verdicts(studies: &[ScenarioStudy], settings: &StudySettings) -> Vec<Verdict> {
    let mut out = Vec::new();
    let base_setup = population_setup(studies, settings);
    let nn_words = studies.iter().map(|s| nn_setup(&s.scenario)).find(|t| !t.is_empty()).unwrap_or_default();
    // Claim 1 as the paper wrote it (NN against the backstepping computed torque of its Fig. 7),
    // then wmr's extension (against every other controller of the study that is not an NN
    // variant), on every scenario with model error or disturbances.
    let mismatch: Vec<&ScenarioStudy> = studies.iter().filter(|s| has_mismatch(&s.scenario) && s.arm("nn").is_some()).collect();
    let judged_on = {
        let names: Vec<&str> = studies.iter().filter(|s| has_mismatch(&s.scenario)).map(|s| s.scenario.scenario.name.as_str()).collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    };
    let nothing = if studies.iter().any(|s| has_mismatch(&s.scenario)) {
        "No scenario with model error or disturbances runs an `nn` row and the opponents of this claim."
    } else {
        "No scenario has model error or disturbances, so the claim has nothing to be judged on."
    };
    for (id, title, claim, scope, opponents) in [
        (
            "claim_1",
            "1. NN vs computed torque, under model error and disturbances (the paper's claim)",
            "1. As the paper wrote it: the NN controller deals with unmodelled bounded disturbances and unstructured unmodelled \
             dynamics better than the backstepping computed-torque controller it was compared with (seed Figs. 6–7): its tracking \
             error is lower than computed torque's, by more than the margin, wherever the robot differs from the model or is disturbed",
            "The paper's own comparison: `nn` against `computed_torque` (backstepping computed torque given the nominal model).",
            Opponents::ComputedTorque,
        ),
        (
            "claim_1_extension",
            "1 (extension). NN vs every other controller, under model error and disturbances",
            "1 (extension, wmr's, beyond the paper). The NN controller's tracking error is lower than every other controller's of \
             the study (the seed's kinematic + PD and computed torque, computed torque with an identified model, and the trackers \
             of the wider field), by more than the margin, wherever the robot differs from the model or is disturbed",
            "wmr's extension, a stronger claim than the paper makes: `nn` against every other row that is not an NN variant \
             (kinematic + PD, computed torque, computed torque with the identified model, and the six trackers of the wider field).",
            Opponents::Every,
        ),
    ] {
        let mut pairs = Vec::new();
        for st in &mismatch {
            for a in st.arms.iter().filter(|a| opponents.includes(a)) {
                pairs.push((*st, a.name.clone()));
            }
        }
        let each = stats::bonferroni(settings.confidence, pairs.len());
        let comps: Vec<Comparison> = pairs.iter().filter_map(|(st, o)| comparison(st, "nn", o, Claim::Lower, settings, each)).collect();
        let summary = if comps.is_empty() { nothing.to_string() } else { tally(&comps) };
        out.push(Verdict {
            id: id.into(),
            title: title.into(),
            claim: claim.into(),
            outcome: Outcome::all(comps.iter().map(|c| c.outcome)),
            evidence: evidence(summary, comps, settings, each),
            setup: format!("{scope} Judged on: {judged_on}. {base_setup} {nn_words}"),
        });
    }
    // Claim 2: NNs that start without the true robot's training against computed torque.
    for (id, row, words, title) in [
        (
            "claim_2_untrained",
            "nn_untrained",
            "an NN without any training (Ŵ = 0)",
            "2. An untrained NN (Ŵ = 0) is no worse than computed torque",
        ),
        (
            "claim_2_other_robot",
            "nn_other_robot",
            "an NN trained offline on the nominal robot (not on the true one)",
            "2. An NN trained on the nominal robot is no worse than computed torque",
        ),
    ] {
        let pairs: Vec<&ScenarioStudy> = studies.iter().filter(|s| s.arm(row).is_some() && s.arm("computed_torque").is_some()).collect();
        let each = stats::bonferroni(settings.confidence, pairs.len());
        let comps: Vec<Comparison> =
            pairs.iter().filter_map(|st| comparison(st, row, "computed_torque", Claim::NotHigher, settings, each)).collect();
        let summary = if comps.is_empty() { format!("No scenario runs both `{row}` and `computed_torque`.") } else { tally(&comps) };
        out.push(Verdict {
            id: id.into(),
            title: title.into(),
            claim: format!(
                "2. No knowledge of the system dynamics and parameters is needed: {words} tracks at least as well as computed torque \
                 given the nominal model (its error is not higher by more than the margin), on every scenario"
            ),
            outcome: Outcome::all(comps.iter().map(|c| c.outcome)),
            evidence: evidence(summary, comps, settings, each),
            setup: format!("As the paper compares: `{row}` against `computed_torque` (backstepping computed torque given the nominal model). {base_setup} {nn_words}"),
        });
    }
    // Registered kinds of users (not the library's, which claim 1 covers): at least as good as
    // computed torque with the nominal model.
    let builtin = |k: &str| crate::registry::BUILTIN_KINDS.iter().any(|(b, _)| *b == k) || crate::kinds::LIBRARY_KINDS.contains(&k);
    let mut names: Vec<(String, String)> = Vec::new();
    for a in studies.iter().flat_map(|s| &s.arms) {
        if !builtin(&a.kind) && !names.iter().any(|(n, _)| n == &a.name) {
            names.push((a.name.clone(), a.kind.clone()));
        }
    }
    for (name, kind) in names {
        let pairs: Vec<&ScenarioStudy> = studies.iter().filter(|s| s.arm(&name).is_some() && s.arm("computed_torque").is_some()).collect();
        let each = stats::bonferroni(settings.confidence, pairs.len());
        let comps: Vec<Comparison> =
            pairs.iter().filter_map(|st| comparison(st, &name, "computed_torque", Claim::NotHigher, settings, each)).collect();
        let summary = if comps.is_empty() { "No scenario runs both.".to_string() } else { tally(&comps) };
        out.push(Verdict {
            id: format!("kind_{name}"),
            title: format!("{name} is no worse than computed torque"),
            claim: format!("{name} (registered kind `{kind}`) tracks at least as well as computed torque with the nominal model"),
            outcome: Outcome::all(comps.iter().map(|c| c.outcome)),
            evidence: evidence(summary, comps, settings, each),
            setup: base_setup.clone(),
        });
    }
    out
}

fn evidence(summary: String, comparisons: Vec<Comparison>, settings: &StudySettings, each: f64) -> Evidence {
    Evidence {
        summary,
        replicates: settings.replicates,
        margin: settings.margin,
        confidence: settings.confidence,
        confidence_each: each,
        comparisons,
    }
}

/// Descriptive statistics of every metric of every arm (`(arm, metric, stats)`).
pub fn statistics(st: &ScenarioStudy) -> Vec<(&Arm, &'static str, Option<Describe>)> {
    let mut out = Vec::new();
    for a in &st.arms {
        for name in crate::metrics::Metrics::NAMES {
            out.push((a, name, Describe::of(&a.values(name))));
        }
    }
    out
}

/// The common effort budget of a scenario: the `nn` row's mean effort over the sweeps'
/// replicates, else the median of the families' own (gain 1) efforts. `None` without sweeps.
pub fn budget(st: &ScenarioStudy, settings: &StudySettings) -> Option<f64> {
    if settings.sweep_count() == 0 || st.fronts.is_empty() {
        return None;
    }
    if let Some(a) = st.arm("nn") {
        let p = own_point(a, settings);
        if p.completed == settings.sweep_count() && p.effort.is_finite() {
            return Some(p.effort);
        }
    }
    let own: Vec<f64> = st.fronts.iter().filter_map(|f| f.points.iter().find(|p| p.gain_scale == 1.0)).map(|p| p.effort).collect();
    Describe::of(&own).map(|d| d.median)
}

/// The row the population's paired differences are taken against: `nn` when the scenario runs
/// it (the seed's subject), else `computed_torque`, else the first row.
pub fn reference_row(st: &ScenarioStudy) -> Option<&Arm> {
    st.arm("nn").or_else(|| st.arm("computed_torque")).or_else(|| st.arms.first())
}

/// For every other row, the paired 95 % interval of `row − reference` of metric `name` over the
/// replicates (one comparison each, no multiplicity correction; `None` with fewer than two
/// completed pairs).
pub fn differences<'a>(st: &'a ScenarioStudy, reference: &Arm, name: &str) -> Vec<(&'a Arm, Option<PairedInterval>)> {
    let r = reference.values(name);
    st.arms.iter().filter(|a| a.name != reference.name).map(|a| (a, stats::paired_t(&a.values(name), &r, 0.95))).collect()
}
