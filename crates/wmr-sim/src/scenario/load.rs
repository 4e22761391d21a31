//! Loading: a scenario from a file, text, a TOML table or a typed [`Scenario`] to a validated
//! [`LoadedScenario`] (its `[model]` resolved over `[robot]`, warnings collected), and the
//! schema check of a table ([`check_table`]).

#[cfg(doc)] // for the doc links
use super::ScenarioBuilder;
use super::{scenario_words, ControllerSpec, Scenario};
use crate::diag::Document;
use crate::error::{InputError, InputIssue, InputWarning};
use crate::registry::Registry;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use wmr_core::actuator::DcMotor;
use wmr_core::params::RobotParams;

/// A scenario with its model resolved and its origin remembered.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedScenario {
    /// The parsed scenario.
    pub scenario: Scenario,
    /// What the controllers believe (`[robot]` overridden by `[model]`).
    pub model: RobotParams,
    /// Nominal motors of the model (`[motors]` overridden by `[model.motors]`).
    pub model_motors: Option<DcMotor>,
    /// File name used in messages (path, or `builtin:NAME`).
    pub origin: String,
    /// Directory that relative paths in the scenario are resolved against.
    pub base_dir: PathBuf,
    /// Values accepted but probably not meant ([`LoadedScenario::lint`]), with their lines;
    /// printed once per file by the CLI (sweep points re-parse the scenario and never print).
    pub warnings: Vec<InputWarning>,
    /// The controller kinds the scenario was parsed with; its controllers are built from it.
    pub registry: Registry,
}

impl LoadedScenario {
    /// Resolves a path written in the scenario relative to the scenario's directory.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// The controllers to run (the study's three when the file lists none).
    pub fn controllers(&self) -> Vec<ControllerSpec> {
        if self.scenario.controllers.is_empty() {
            ControllerSpec::study_set()
        } else {
            self.scenario.controllers.clone()
        }
    }
}

/// Reads and validates a scenario file with the built-in controller kinds.
pub fn load(path: &Path) -> Result<LoadedScenario, InputError> {
    load_with(path, &Registry::builtin())
}

/// Reads and validates a scenario file whose controllers may be of the registry's kinds.
pub fn load_with(path: &Path, registry: &Registry) -> Result<LoadedScenario, InputError> {
    let text = crate::io::read_text(path).map_err(|e| InputError::io(path, e))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_with(&text, &path.display().to_string(), base, registry)
}

/// [`parse_with`] the built-in controller kinds.
pub fn parse(text: &str, origin: &str, base_dir: PathBuf) -> Result<LoadedScenario, InputError> {
    parse_with(text, origin, base_dir, &Registry::builtin())
}

/// Parses and validates scenario text; `origin` names it in messages, `base_dir` anchors
/// relative paths, `registry` says which controller kinds exist. Every problem names its full
/// key path and line ([`crate::diag`]); what is accepted but looks like a unit slip is in
/// [`LoadedScenario::warnings`].
pub fn parse_with(text: &str, origin: &str, base_dir: PathBuf, registry: &Registry) -> Result<LoadedScenario, InputError> {
    let invalid = |issues: Vec<InputIssue>| InputError::Invalid { file: origin.to_string(), issues };
    let doc = Document::parse(text).map_err(|i| InputError::one(origin, i))?;
    let scenario: Scenario = doc.deserialize(scenario_words).map_err(invalid)?;
    check_model(&doc).map_err(invalid)?;
    let mut loaded = from_scenario(scenario, origin, base_dir, registry).map_err(|e| match e {
        InputError::Invalid { file, issues } => InputError::Invalid { file, issues: doc.locate(issues) },
        other => other,
    })?;
    for w in &mut loaded.warnings {
        w.line = doc.line_of(&w.key);
    }
    Ok(loaded)
}

/// Validates a typed scenario — what a file, a table or a [`ScenarioBuilder`] deserialised to
/// — exactly as [`parse_with`] validates a file, without lines: `[model]` resolved over
/// `[robot]`, every value checked (all problems together), warnings collected.
pub fn from_scenario(scenario: Scenario, origin: &str, base_dir: PathBuf, registry: &Registry) -> Result<LoadedScenario, InputError> {
    let model = resolve_model(&scenario).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })?;
    from_resolved(scenario, model, origin, base_dir, registry)
}

/// [`from_scenario`] once `[model]` is resolved over `[robot]`: validation and warnings.
fn from_resolved(
    scenario: Scenario,
    (model, model_motors): (RobotParams, Option<DcMotor>),
    origin: &str,
    base_dir: PathBuf,
    registry: &Registry,
) -> Result<LoadedScenario, InputError> {
    let invalid = |issues: Vec<InputIssue>| InputError::Invalid { file: origin.to_string(), issues };
    let mut loaded = LoadedScenario {
        scenario,
        model,
        model_motors,
        origin: origin.to_string(),
        base_dir,
        warnings: Vec::new(),
        registry: registry.clone(),
    };
    let issues = loaded.validate();
    if !issues.is_empty() {
        return Err(invalid(issues));
    }
    // A registered kind's parameters, completed with the kind's defaults: the loaded scenario
    // says what runs, whether it came from text, a table or a builder (and writing it out and
    // reading it back changes nothing).
    for c in &mut loaded.scenario.controllers {
        if let ControllerSpec::Custom(c) = c {
            if let Some(mut params) = registry.default_params(&c.kind) {
                merge(&mut params, std::mem::take(&mut c.params));
                c.params = params;
            }
        }
    }
    loaded.warnings = loaded.lint();
    Ok(loaded)
}

/// A scenario from a TOML table (a sweep point, a tuned gain, a table built in code) without a
/// round trip through TOML text: the table is deserialised straight into the typed
/// [`Scenario`] and validated by [`from_scenario`]. Only when the table does not deserialise is
/// it written out and read as a document, for a message that names the key (issues carry no
/// lines: a table has none).
pub fn from_table(table: &toml::Table, origin: &str, base_dir: PathBuf, registry: &Registry) -> Result<LoadedScenario, InputError> {
    // `[model]` resolved once: a table whose overrides do not resolve takes the text route too.
    let typed = Scenario::deserialize(toml::Value::Table(table.clone())).ok().and_then(|s| resolve_model(&s).ok().map(|m| (s, m)));
    let loaded = match typed {
        Some((scenario, model)) => from_resolved(scenario, model, origin, base_dir, registry),
        None => {
            let text = toml::to_string(table).map_err(|e| InputError::Builtin { file: origin.to_string(), message: e.to_string() })?;
            parse_with(&text, origin, base_dir, registry)
        }
    };
    loaded
        .map(|mut l| {
            l.warnings.iter_mut().for_each(|w| w.line = None);
            l
        })
        .map_err(|e| match e {
            InputError::Invalid { file, mut issues } => {
                issues.iter_mut().for_each(|i| i.line = None);
                InputError::Invalid { file, issues }
            }
            other => other,
        })
}

/// Checks that a scenario table has the schema's keys and types (array lengths included),
/// without checking value ranges: what a sweep axis or a tuned gain must satisfy at every
/// value it may take. The issue's key is the full path in the table.
pub fn check_table(table: &toml::Table) -> Result<(), InputIssue> {
    check_table_with(table, &Registry::builtin())
}

/// [`check_table`] for a scenario whose controllers may be of the registry's kinds: a
/// registered kind's `params` are deserialised as the kind's parameter struct (without
/// checking their values either).
pub fn check_table_with(table: &toml::Table, registry: &Registry) -> Result<(), InputIssue> {
    let text = toml::to_string(table).map_err(|e| InputIssue {
        key: String::new(),
        value: None,
        expected: format!("a table that can be written as TOML ({e})"),
        line: None,
    })?;
    let first = |issues: Vec<InputIssue>| {
        let mut i = issues.into_iter().next().unwrap_or_else(|| InputIssue::new("", "", "a valid scenario table"));
        i.line = None;
        i
    };
    let doc = Document::parse(&text).map_err(|mut i| {
        i.line = None;
        i
    })?;
    let sc = doc.deserialize::<Scenario>(scenario_words).map_err(first)?;
    check_model(&doc).map_err(first)?;
    for (i, c) in sc.controllers.iter().enumerate() {
        if let ControllerSpec::Custom(c) = c {
            // Only the kind and the parameters' schema: `validate()`'s value ranges are left to
            // each point, as for every other key.
            if let Some(i) = registry.check(&c.kind, &c.params, &format!("controller[{i}]"), false).into_iter().next() {
                return Err(i);
            }
        }
    }
    Ok(())
}

/// The `[model]` overrides read as what they override, so their problems name their own key
/// and line (`model.wheel_radius`, `model.motors.resistance`). The merge itself is
/// [`resolve_model`]'s.
fn check_model(doc: &Document<'_>) -> Result<(), Vec<InputIssue>> {
    doc.deserialize_at::<RobotParams>("model", &["motors"], scenario_words)?;
    doc.deserialize_at::<DcMotor>("model.motors", &[], scenario_words)?;
    Ok(())
}

/// Resolves `[model]` over `[robot]` (and `[model.motors]` over `[motors]`).
fn resolve_model(s: &Scenario) -> Result<(RobotParams, Option<DcMotor>), Vec<InputIssue>> {
    let Some(over) = &s.model else {
        return Ok((s.robot, s.motors));
    };
    let fail =
        |key: &str, e: &dyn std::fmt::Display| vec![InputIssue { key: key.into(), value: None, expected: e.to_string(), line: None }];
    let mut over = over.clone();
    let motors_over = over.remove("motors");
    let mut base = toml::Table::try_from(s.robot).map_err(|e| fail("model", &e))?;
    merge(&mut base, over);
    let model = RobotParams::deserialize(toml::Value::Table(base)).map_err(|e| fail("model", &e.message()))?;
    let motors = match motors_over {
        None => s.motors,
        Some(toml::Value::Table(t)) => {
            let mut base = toml::Table::try_from(s.motors.unwrap_or_default()).map_err(|e| fail("model.motors", &e))?;
            merge(&mut base, t);
            Some(DcMotor::deserialize(toml::Value::Table(base)).map_err(|e| fail("model.motors", &e.message()))?)
        }
        Some(v) => return Err(vec![InputIssue::new("model.motors", v, "a table of motor parameters")]),
    };
    Ok((model, motors))
}

/// Deep-merges `over` into `base` (tables merge key by key; other values replace).
pub(crate) fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}
