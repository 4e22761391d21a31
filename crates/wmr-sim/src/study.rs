//! The seed study's inputs: offline training of the NN on excitation runs (cached), the
//! scenarios' output names, and one run of every controller of a scenario as written (the
//! figures). The population study and the verdicts are in [`crate::experiment`].
//!
//! **Training data are kept apart from the test scenarios**: the excitation runs
//! ([`EXCITATION`]) use other references (a tight clockwise circle, a slalom with speed changes,
//! a tight counter-clockwise circle, a wide fast figure-eight), driven by the model-free kinematic + PD controller, on the *true*
//! robot of the scenario being trained for — as one would log a real robot before deploying the
//! NN. The last (the figure-eight) is the validation set, the others the training set (whole
//! runs are held out). Trained weights are cached under a key that hashes everything they depend on.

use crate::error::{InputError, InputIssue};
use crate::runner::{Prepared, RunError, RunOptions, RunRecord};
use crate::scenario::{self, BuiltinSpec, ControllerSpec, LoadedScenario, NnInit};
use crate::train::{self, Sample, TrainReport, TrainSettings};
use std::path::{Path, PathBuf};
use wmr_core::control::nn::NnWeights;

/// Built-in excitation scenarios `(name, TOML)`; their robot sections are replaced by the
/// target scenario's.
pub const EXCITATION: &[(&str, &str)] = &[
    ("excite_circle", include_str!("../scenarios/training/excite_circles.toml")),
    ("excite_slalom", include_str!("../scenarios/training/excite_slalom.toml")),
    ("excite_tight", include_str!("../scenarios/training/excite_tight.toml")),
    ("excite_eight", include_str!("../scenarios/training/excite_eight.toml")),
];

/// Samples are taken every this many control ticks (neighbouring ticks carry almost the same
/// information; this keeps training to seconds).
pub const SAMPLE_EVERY: usize = 10;

/// Training settings of the study: the defaults of [`TrainSettings`] with the NN controller's
/// default width (10 hidden units).
pub fn study_train_settings() -> TrainSettings {
    TrainSettings { hidden: 10, ..TrainSettings::default() }
}

/// The excitation scenarios on the true robot (and motors) of `target`.
pub fn excitation_for(target: &LoadedScenario) -> Result<Vec<LoadedScenario>, InputError> {
    let mut out = Vec::new();
    let builtin = |file: String| move |e: &dyn std::fmt::Display| InputError::Builtin { file: file.clone(), message: e.to_string() };
    let to_table = |v: Result<toml::Table, toml::ser::Error>| v.map_err(|e| builtin(target.origin.clone())(&e));
    let robot = to_table(toml::Table::try_from(target.scenario.robot))?;
    let motors = target.scenario.motors.map(|m| to_table(toml::Table::try_from(m))).transpose()?;
    for (name, text) in EXCITATION {
        let fail = builtin(format!("builtin:{name}"));
        let mut t: toml::Table = toml::from_str(text).map_err(|e| fail(&e))?;
        t.insert("robot".into(), toml::Value::Table(robot.clone()));
        if let Some(m) = &motors {
            t.insert("motors".into(), toml::Value::Table(m.clone()));
        }
        let text = toml::to_string(&t).map_err(|e| fail(&e))?;
        out.push(scenario::parse(&text, &format!("builtin:{name} (robot of {})", target.origin), PathBuf::from("."))?);
    }
    Ok(out)
}

/// Runs a scenario's first controller and turns its log into training samples (one every
/// [`SAMPLE_EVERY`] ticks; the model's geometry gives B̄).
pub fn record_samples(s: &LoadedScenario) -> Result<Vec<Sample>, RunError> {
    let p = Prepared::new(s.clone())?;
    let rec = p.run(0, &RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) })?;
    Ok(samples_from_rows(&rec.rows, &s.model))
}

/// Training samples of one logged run, one every [`SAMPLE_EVERY`] ticks (`geometry` gives B̄).
pub fn samples_from_rows(rows: &[crate::log::LogRow], geometry: &wmr_core::params::RobotParams) -> Vec<Sample> {
    train::samples_from_log(rows, geometry).into_iter().step_by(SAMPLE_EVERY).collect()
}

/// Splits per-run sample sets into `(training, validation)`: the last run is held out whole.
pub fn hold_out_last(mut sets: Vec<Vec<Sample>>) -> (Vec<Sample>, Vec<Sample>) {
    let validation = sets.pop().unwrap_or_default();
    (sets.into_iter().flatten().collect(), validation)
}

/// `(training, validation)` samples of the excitation runs on `target`'s robot.
pub fn excitation_samples(target: &LoadedScenario) -> Result<(Vec<Sample>, Vec<Sample>), RunError> {
    let sets = excitation_for(target)?.iter().map(record_samples).collect::<Result<Vec<_>, _>>()?;
    Ok(hold_out_last(sets))
}

/// Weights and where they came from.
#[derive(Clone, Debug)]
pub struct Trained {
    /// The weights.
    pub weights: NnWeights,
    /// Their file (in the cache).
    pub path: PathBuf,
    /// The training report, when they were trained now (None: loaded from the cache).
    pub report: Option<TrainReport>,
}

/// Errors of the study pipeline.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// Bad input or a failed run.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Training could not run.
    #[error("training: {0}")]
    Train(#[from] train::TrainError),
    /// The weight file could not be written or read.
    #[error(transparent)]
    Weights(#[from] crate::weights::WeightsError),
}

impl From<InputError> for StudyError {
    fn from(e: InputError) -> Self {
        StudyError::Run(RunError::Input(e))
    }
}

/// The cache key of the weights trained for `target`: a hash of its robot and motors, the
/// excitation scenarios, the sampling and the training settings.
pub fn cache_key(target: &LoadedScenario, settings: &TrainSettings) -> String {
    let mut s = format!("{:?}|{:?}|{SAMPLE_EVERY}|{:?}|v1", target.scenario.robot, target.scenario.motors, settings);
    for (_, text) in EXCITATION {
        s.push_str(text);
    }
    format!("{:016x}", crate::io::fnv1a64(s.as_bytes()))
}

/// Offline-trained weights for `target`'s robot: from the cache in `cache_dir` if present
/// (unless `retrain`), else trained on the excitation runs and saved there.
///
/// Several processes may share a cache: the entry is filled under an exclusive lock on its lock
/// file (`nn-KEY.lock` beside `nn-KEY.json`), so a second process that needs the same entry
/// waits — `on_wait` is called once, before it waits — and then loads what the first trained.
pub fn trained_weights(
    target: &LoadedScenario,
    settings: &TrainSettings,
    cache_dir: &Path,
    retrain: bool,
    on_wait: &dyn Fn(&Path),
) -> Result<Trained, StudyError> {
    let key = cache_key(target, settings);
    let path = cache_dir.join(format!("nn-{key}.json"));
    let write_err = |e| crate::weights::WeightsError::Write { file: cache_dir.display().to_string(), source: e };
    std::fs::create_dir_all(cache_dir).map_err(write_err)?;
    let lock_path = cache_dir.join(format!("nn-{key}.lock"));
    let _lock = crate::io::FileLock::acquire(&lock_path, || on_wait(&path))
        .map_err(|e| crate::weights::WeightsError::Write { file: lock_path.display().to_string(), source: e })?;
    if !retrain {
        if let Ok(w) = crate::weights::load(&path) {
            return Ok(Trained { weights: w, path, report: None });
        }
    }
    let (training, validation) = excitation_samples(target)?;
    let report = train::train_split(&training, &validation, settings)?;
    let mut meta = report.meta(settings);
    meta.insert("trained_on".into(), serde_json::Value::from(EXCITATION.iter().map(|(n, _)| *n).collect::<Vec<_>>()));
    meta.insert("robot_of".into(), serde_json::Value::from(target.origin.clone()));
    crate::weights::save(&path, &report.weights, &meta)?;
    Ok(Trained { weights: report.weights.clone(), path, report: Some(report) })
}

/// Points every NN controller of `s` that has no weight file, or asks for
/// [`NnInit::TRAINED`](crate::scenario::NnInit::TRAINED), at `trained` (and its width) — what
/// `wmr compare` does, where `weights = "trained"` means the same as no `weights`.
/// The path is made absolute: a scenario resolves relative paths against its own folder, not
/// the working directory the cache path is relative to.
pub fn use_trained(s: &mut LoadedScenario, trained: &Trained) {
    point_nn_at(s, trained, takes_offline_weights);
}

/// Whether `wmr compare` gives an NN entry the offline weights: no `weights`, or
/// `weights = "trained"`.
fn takes_offline_weights(n: &NnInit) -> bool {
    n.weights.is_none() || n.wants_trained()
}

/// Points the NN entries of `s` for which `which` holds at `trained`'s file and width.
fn point_nn_at(s: &mut LoadedScenario, trained: &Trained, which: impl Fn(&NnInit) -> bool) {
    let path = std::path::absolute(&trained.path).unwrap_or_else(|_| trained.path.clone());
    edit_nn(s, which, |network| {
        network.weights = Some(path.clone());
        network.hidden = trained.weights.hidden;
    });
}

/// Applies `edit` to the NN entries of `s` for which `which` holds (the controller list is
/// left untouched when there are none).
fn edit_nn(s: &mut LoadedScenario, which: impl Fn(&NnInit) -> bool, mut edit: impl FnMut(&mut NnInit)) {
    if !s.controllers().iter().any(|c| c.network().is_some_and(&which)) {
        return;
    }
    let mut specs = s.controllers();
    for c in &mut specs {
        if let ControllerSpec::Builtin(BuiltinSpec::Nn { network, .. }) = c {
            if which(network) {
                edit(network);
            }
        }
    }
    s.scenario.controllers = specs;
}

/// Whether a scenario has an NN controller without its own weight file (so it needs training
/// in `wmr compare`): no `weights`, or `weights = "trained"`.
pub fn needs_training(s: &LoadedScenario) -> bool {
    s.controllers().iter().any(|c| c.network().is_some_and(takes_offline_weights))
}

/// Whether a scenario has an NN controller with `weights = "trained"` (not yet resolved).
pub fn wants_trained(s: &LoadedScenario) -> bool {
    s.controllers().iter().any(|c| c.network().is_some_and(NnInit::wants_trained))
}

/// Resolves `weights = "trained"` of `s`'s NN entries (`wmr run`, `wmr sweep`): the offline
/// weights [`crate::experiment::prepare`] uses for the same scenario in `wmr compare` — trained
/// by [`trained_weights`] for `s`'s true robot with [`study_train_settings`], through the same
/// cache in `cache_dir` (the same file, byte for byte) — and the entries' width set to theirs.
/// NN entries without `weights` keep Ŵ = 0 (see [`untrained_note`]). `None` when no entry asks
/// for them (nothing is trained or read).
pub fn resolve_trained(s: &mut LoadedScenario, cache_dir: &Path, on_wait: &dyn Fn(&Path)) -> Result<Option<Trained>, StudyError> {
    if !wants_trained(s) {
        return Ok(None);
    }
    let t = trained_weights(s, &study_train_settings(), cache_dir, false, on_wait)?;
    point_nn_at(s, &t, NnInit::wants_trained);
    Ok(Some(t))
}

/// What [`resolve_trained`] did, in one line for the console: trained now (with the held-out
/// RMSE against the untrained network's) or read from the cache.
pub fn trained_note(t: &Trained) -> String {
    match &t.report {
        Some(r) => format!(
            "note: weights = \"trained\": trained the NN offline on the excitation runs ({} samples; held-out RMSE {} N / {} N m, \
             untrained {} N / {} N m) into {}",
            r.n_train,
            r.validation_rmse[0],
            r.validation_rmse[1],
            r.untrained_validation_rmse[0],
            r.untrained_validation_rmse[1],
            t.path.display()
        ),
        None => format!("note: weights = \"trained\": the offline NN weights from the cache ({})", t.path.display()),
    }
}

/// `weights = "trained"` replaced by no `weights` in every NN entry: what the literal means in
/// `wmr compare`, which trains every NN without a weight file ([`crate::experiment::prepare`]).
pub fn trained_as_absent(mut s: LoadedScenario) -> LoadedScenario {
    edit_nn(&mut s, NnInit::wants_trained, |network| network.weights = None);
    s
}

/// A note for `wmr run` and `wmr sweep` when `s` has NN entries without `weights`: they start
/// from Ŵ = 0 (no offline training), unlike the `nn` row of `wmr compare`, and how to get
/// compare's weights. `None` when there are none.
pub fn untrained_note(s: &LoadedScenario) -> Option<String> {
    let names: Vec<String> =
        s.controllers().iter().filter(|c| c.network().is_some_and(|n| n.weights.is_none())).map(|c| format!("`{}`", c.name())).collect();
    (!names.is_empty()).then(|| {
        format!(
            "note: NN controller {} starts from Ŵ = 0 (untrained; V̂ random), while `wmr compare` trains it offline first, so its \
             numbers differ from compare's; set `weights = \"trained\"` under [controller.network] for the weights compare uses \
             (docs/training.md)",
            names.join(", ")
        )
    })
}

/// The outcome of one scenario of the study.
#[derive(Clone, Debug)]
pub struct ScenarioResult {
    /// The scenario as run (NN pointed at its trained weights).
    pub scenario: LoadedScenario,
    /// One record per controller, in the scenario's order.
    pub runs: Vec<RunRecord>,
}

/// A length with 3 significant digits (scientific below 1 mm, so small errors do not read as 0).
pub fn sig(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:.2e}")
    } else {
        format!("{x:.4}")
    }
}

/// Checks, before anything runs, that every output file of a comparison of `scenarios` is
/// distinct: each scenario's figure stem (its [`crate::io::sanitize`]d name, which prefixes its
/// figure files) and each run's log `runs/SCENARIO_CONTROLLER.csv` (see
/// [`crate::runner::claim_csv_names`]). A collision is a bad-input error naming both entries.
pub fn check_names(scenarios: &[LoadedScenario]) -> Result<(), InputError> {
    let mut names = crate::io::OutputNames::default();
    for s in scenarios {
        let stem = format!("figures/{}", crate::io::sanitize(&s.scenario.name));
        names.claim(&stem, format!("{} (scenario \"{}\")", s.origin, s.scenario.name)).map_err(|e| {
            InputError::one(
                &s.origin,
                InputIssue::new(
                    "name",
                    format!("\"{}\"", s.scenario.name),
                    format!(
                        "a scenario name whose figure files differ from those of {} (names must still differ after sanitising \
                         to [A-Za-z0-9_-] and ignoring letter case)",
                        e.first
                    ),
                ),
            )
        })?;
    }
    for s in scenarios {
        crate::runner::claim_csv_names(s, "runs/", &mut names)?;
    }
    Ok(())
}
