//! The robustness envelope behind `wmr envelope` (docs/envelope.md): which changes to the study
//! scenarios flip which verdict of [`crate::experiment`].
//!
//! A **variant** is a named list of edits of a scenario table ([`crate::edit`]), applied to every
//! scenario of the study: first its `unset` keys are removed, then its `set` keys are written.
//! Each variant runs the whole study pipeline (`experiment::prepare` → `run` → `verdicts`) on its
//! edited scenarios, and [`rows`] turns its verdicts into one [`Row`] per claim.
//!
//! **Key paths** are those of sweeps ([`KeyPath`]: `robot.friction.viscous`,
//! `controller[1].gains.k4`), plus one more form for controller entries: `controller.NAME.…`
//! addresses the entry named `NAME` (an entry's name defaults to its kind), or, when no entry has
//! that name, every entry of kind `NAME`; so `controller.computed_torque.gains.k4` is the
//! computed-torque entry's `k4` whatever its index. Unsetting a key removes it, so the scenario
//! takes its default: `unset = ["model"]` gives the exact model (the controllers' model is the
//! true robot), `unset = ["model.platform_mass"]` gives the model the robot's mass, and
//! `unset = ["controller.mpc"]` removes that controller entry.
//!
//! **The variants file** (`--variants FILE.toml`):
//!
//! ```toml
//! replace = false               # true: run only this file's variants, not the built-in ones
//!
//! [[variant]]
//! name = "light_payload"        # letters, digits, `_`, `-`; unique
//! description = "4 kg payload instead of 8 kg, still unmodelled"
//! unset = []                    # key paths removed first
//! [variant.set]                 # then these keys are set (dotted or quoted keys)
//! robot.platform_mass = 21.0
//! "controller.computed_torque.gains.k4" = [20.0, 20.0]
//! ```
//!
//! ```
//! use wmr_sim::envelope::{apply, builtin_variants, parse_variants};
//!
//! let v = parse_variants("[[variant]]\nname = \"stiff\"\n[variant.set]\ncontroller.computed_torque.gains.k4 = [50.0, 50.0]\n", "v.toml")
//!     .unwrap();
//! let line = wmr_sim::scenario::builtin("study_line").unwrap().unwrap();
//! let edited = apply(&v.variants[0], &line).unwrap();
//! assert!(toml::to_string(&edited.scenario).unwrap().contains("k4 = [50.0, 50.0]"));
//! // The built-in `exact_model` removes `[model]`.
//! let exact = builtin_variants().into_iter().find(|v| v.name == "exact_model").unwrap();
//! assert_eq!(apply(&exact, &line).unwrap().model, line.scenario.robot);
//! // A key the schema does not have names the file, the key and what was expected.
//! let bad = parse_variants("[[variant]]\nname = \"x\"\n[variant.set]\nrobot.platform_mas = 1.0\n", "v.toml").unwrap();
//! let e = apply(&bad.variants[0], &line).unwrap_err().to_string();
//! assert!(e.starts_with("v.toml:4:7: key `variant[0].set.robot.platform_mas` = 1.0: expected"), "{e}");
//! ```

use crate::diag::{key_path, Document, Seg};
use crate::edit::{parse_table, remove_value, scenario_table, schema_problem, set_value, KeyPath};
use crate::error::{InputError, InputIssue};
use crate::experiment::{StudySettings, Verdict};
use crate::scenario::{self, LoadedScenario};
use crate::stats::Outcome;
use serde::Serialize;
use std::path::Path;

/// The built-in variants, in the variants-file format (docs/envelope.md lists their edits).
/// The numbers of `heavy_payload_strong_friction` are those of the study's robot (a 17 kg
/// platform with its centre of mass 0.05 m ahead of the axle and 0.537 kg m², plus a point
/// payload 0.14 m ahead of the axle): a 16 kg payload instead of 8 kg, and twice the friction.
pub const BUILTIN_VARIANTS: &str = r#"
[[variant]]
name = "default"
description = "the study scenarios as written (payload and friction unmodelled)"

[[variant]]
name = "exact_model"
description = "no [model]: the controllers' model is the true robot (payload and friction known)"
unset = ["model"]

[[variant]]
name = "friction_unmodelled"
description = "the model has the true mass, centre of mass and inertia, but no friction"
unset = ["model.platform_mass", "model.com_offset", "model.platform_inertia"]

[[variant]]
name = "payload_unmodelled"
description = "no friction anywhere; the model lacks the payload"
[variant.set]
robot.friction.viscous = 0.0
robot.friction.coulomb = 0.0

[[variant]]
name = "stiff_k4"
description = "computed torque with K4 = diag(50, 50) instead of the default diag(10, 10)"
[variant.set]
controller.computed_torque.gains.k4 = [50.0, 50.0]

[[variant]]
name = "heavy_payload_strong_friction"
description = "16 kg payload 0.14 m ahead of the axle instead of 8 kg, friction doubled, all unmodelled"
[variant.set]
robot.platform_mass = 33.0
robot.com_offset = 0.0936
robot.platform_inertia = 0.6038
robot.friction.viscous = 0.08
robot.friction.coulomb = 0.3
"#;

/// One edit of a variant.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum Edit {
    /// Remove the key: the scenario takes its default there.
    Unset {
        /// The key path as written.
        key: String,
    },
    /// Write `value` at the key.
    Set {
        /// The key path as written.
        key: String,
        /// The value.
        value: toml::Value,
    },
}

impl Edit {
    /// The key path as written.
    pub fn key(&self) -> &str {
        match self {
            Edit::Unset { key } | Edit::Set { key, .. } => key,
        }
    }
}

impl std::fmt::Display for Edit {
    /// `unset model`, `robot.friction.viscous = 0.0`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Edit::Unset { key } => write!(f, "unset {key}"),
            Edit::Set { key, value } => write!(f, "{key} = {value}"),
        }
    }
}

/// A named set of edits applied to every scenario of the study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Variant {
    /// Its name (`[A-Za-z0-9_-]+`, unique).
    pub name: String,
    /// What it changes, in words.
    pub description: String,
    /// The edits: every `unset` in the order written, then every `set` in key order (they do
    /// not overlap, so their order does not matter).
    pub edits: Vec<Edit>,
    /// The file that defines it (`builtin:variants` for the built-in ones).
    #[serde(skip)]
    pub origin: String,
    /// Where each edit is written in that file, as a key path (`variant[4].set.robot.platform_mass`),
    /// for messages; one per edit.
    #[serde(skip)]
    pub written_at: Vec<String>,
    /// The 1-based line and column of each edit in that file, when known; one per edit.
    #[serde(skip)]
    pub lines: Vec<Option<(usize, usize)>>,
}

impl Variant {
    /// The edits in one line: `unset model; robot.friction.viscous = 0.0` (`none` for none).
    pub fn edits_text(&self) -> String {
        if self.edits.is_empty() {
            "none".into()
        } else {
            self.edits.iter().map(Edit::to_string).collect::<Vec<_>>().join("; ")
        }
    }
}

/// A variants file, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantsFile {
    /// Run only these variants (`replace = true`), not the built-in ones before them.
    pub replace: bool,
    /// The variants, in file order.
    pub variants: Vec<Variant>,
}

/// The origin of the built-in variants in messages.
pub const BUILTIN_ORIGIN: &str = "builtin:variants";

/// The built-in variants ([`BUILTIN_VARIANTS`]).
pub fn builtin_variants() -> Vec<Variant> {
    parse_variants(BUILTIN_VARIANTS, BUILTIN_ORIGIN).expect("the built-in variants parse").variants
}

/// Reads a variants file ([`parse_variants`]).
pub fn load_variants(path: &Path) -> Result<VariantsFile, InputError> {
    let text = crate::io::read_text(path).map_err(|e| InputError::io(path, e))?;
    parse_variants(&text, &path.display().to_string())
}

fn name_ok(n: &str) -> bool {
    !n.is_empty() && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Parses a variants file (module docs): every problem found, each with its key and line.
/// Key paths are checked for their grammar here; whether they exist in a scenario, and whether
/// the values fit its schema, is checked by [`apply`].
pub fn parse_variants(text: &str, origin: &str) -> Result<VariantsFile, InputError> {
    let invalid = |issues: Vec<InputIssue>| InputError::Invalid { file: origin.to_string(), issues };
    let doc = Document::parse(text).map_err(|i| invalid(vec![i]))?;
    let table: toml::Table = toml::from_str(text).map_err(|e| {
        invalid(vec![InputIssue { key: String::new(), value: None, expected: format!("valid TOML ({})", e.message()), line: None }])
    })?;
    let mut issues = Vec::new();
    let mut replace = false;
    let mut variants: Vec<Variant> = Vec::new();
    for (k, v) in &table {
        match (k.as_str(), v) {
            ("replace", toml::Value::Boolean(b)) => replace = *b,
            ("replace", other) => issues.push(InputIssue::new("replace", other, "true or false")),
            ("variant", toml::Value::Array(list)) => {
                for (i, entry) in list.iter().enumerate() {
                    if let Some(v) = parse_variant(entry, i, origin, &mut issues) {
                        if variants.iter().any(|o| o.name == v.name) {
                            issues.push(InputIssue::new(
                                format!("variant[{i}].name"),
                                format!("\"{}\"", v.name),
                                "a name no other variant of the file has",
                            ));
                        } else {
                            variants.push(v);
                        }
                    }
                }
            }
            ("variant", other) => issues.push(InputIssue::new("variant", other, "[[variant]] tables")),
            (other, v) => issues.push(InputIssue::new(
                key_path(&[Seg::Key(other.to_string())]),
                v,
                "`replace` or `[[variant]]` tables (docs/envelope.md)",
            )),
        }
    }
    if issues.is_empty() && variants.is_empty() && !table.contains_key("variant") {
        issues.push(InputIssue { key: String::new(), value: None, expected: "at least one [[variant]] table".into(), line: None });
    }
    for v in &mut variants {
        v.lines = v.written_at.iter().map(|k| doc.line_of(k)).collect();
    }
    if issues.is_empty() {
        Ok(VariantsFile { replace, variants })
    } else {
        Err(invalid(doc.locate(issues)))
    }
}

fn parse_variant(entry: &toml::Value, i: usize, origin: &str, issues: &mut Vec<InputIssue>) -> Option<Variant> {
    let p = format!("variant[{i}]");
    let Some(t) = entry.as_table() else {
        issues.push(InputIssue::new(&p, entry, "a table"));
        return None;
    };
    let n0 = issues.len();
    let name = match t.get("name") {
        Some(toml::Value::String(s)) if name_ok(s) => s.clone(),
        Some(other) => {
            issues.push(InputIssue::new(format!("{p}.name"), other, "a name of letters, digits, `_` and `-`"));
            String::new()
        }
        None => {
            issues.push(InputIssue { key: format!("{p}.name"), value: None, expected: "a name (it is missing)".into(), line: None });
            String::new()
        }
    };
    let description = match t.get("description") {
        None => String::new(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(other) => {
            issues.push(InputIssue::new(format!("{p}.description"), other, "a string"));
            String::new()
        }
    };
    let mut edits = Vec::new();
    let mut written_at = Vec::new();
    match t.get("unset") {
        None => {}
        Some(toml::Value::Array(keys)) => {
            for (j, k) in keys.iter().enumerate() {
                let at = format!("{p}.unset[{j}]");
                match k.as_str().map(|s| (s, KeyPath::parse(s))) {
                    Some((s, Ok(_))) => {
                        edits.push(Edit::Unset { key: s.to_string() });
                        written_at.push(at);
                    }
                    Some((s, Err(e))) => issues.push(InputIssue::new(at, format!("\"{s}\""), format!("a key path ({e})"))),
                    None => issues.push(InputIssue::new(at, k, "a key path as a string, e.g. \"model\"")),
                }
            }
        }
        Some(other) => issues.push(InputIssue::new(format!("{p}.unset"), other, "a list of key paths, e.g. [\"model\"]")),
    }
    match t.get("set") {
        None => {}
        Some(toml::Value::Table(set)) => {
            let mut leaves = Vec::new();
            flatten(set, &mut vec![Seg::Key("set".into())], &mut leaves);
            for (segs, value) in leaves {
                let at = format!("{p}.{}", key_path(&segs));
                let key: Vec<&str> = segs[1..].iter().filter_map(|s| if let Seg::Key(k) = s { Some(k.as_str()) } else { None }).collect();
                let key = key.join(".");
                match KeyPath::parse(&key) {
                    Ok(kp) => {
                        let earlier = edits.iter().find_map(|e| match e {
                            Edit::Set { key, .. } => KeyPath::parse(key).ok().filter(|o| o.overlaps(&kp)).map(|_| key.clone()),
                            Edit::Unset { .. } => None,
                        });
                        if let Some(o) = earlier {
                            issues.push(InputIssue::new(
                                at,
                                value,
                                format!("a key that does not overlap `{o}`, set by the same variant (one would overwrite the other)"),
                            ));
                        } else {
                            edits.push(Edit::Set { key, value });
                            written_at.push(at);
                        }
                    }
                    Err(e) => issues.push(InputIssue::new(at, value, format!("a key path ({e})"))),
                }
            }
        }
        Some(other) => issues.push(InputIssue::new(format!("{p}.set"), other, "a table of key paths and values")),
    }
    for k in t.keys().filter(|k| !["name", "description", "unset", "set"].contains(&k.as_str())) {
        issues.push(InputIssue::new(
            format!("{p}.{}", key_path(&[Seg::Key(k.clone())])),
            &t[k],
            "one of name, description, unset, set (docs/envelope.md)",
        ));
    }
    (issues.len() == n0).then(|| Variant { name, description, edits, origin: origin.to_string(), written_at, lines: Vec::new() })
}

/// The leaves of a `set` table: `(path, value)`, a nested table flattened into its leaves (an
/// empty table is a leaf).
fn flatten(t: &toml::Table, prefix: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, toml::Value)>) {
    for (k, v) in t {
        prefix.push(Seg::Key(k.clone()));
        match v {
            toml::Value::Table(sub) if !sub.is_empty() => flatten(sub, prefix, out),
            other => out.push((prefix.clone(), other.clone())),
        }
        prefix.pop();
    }
}

/// The variants to run: the built-in ones then the file's (only the file's when it says
/// `replace = true`), then, when `only` is not empty, those named there, in `only`'s order. A
/// file variant may not take a built-in's name unless the file replaces them.
pub fn select(file: Option<VariantsFile>, only: &[String]) -> Result<Vec<Variant>, InputError> {
    let mut all = Vec::new();
    let replace = file.as_ref().is_some_and(|f| f.replace);
    if !replace {
        all = builtin_variants();
    }
    if let Some(f) = file {
        for v in f.variants {
            if all.iter().any(|b: &Variant| b.name == v.name) {
                return Err(InputError::one(
                    &v.origin,
                    InputIssue::new(
                        "variant.name",
                        format!("\"{}\"", v.name),
                        "a name that no built-in variant has (default, exact_model, friction_unmodelled, payload_unmodelled, \
                         stiff_k4, heavy_payload_strong_friction), or `replace = true` to run only the file's variants",
                    ),
                ));
            }
            all.push(v);
        }
    }
    if only.is_empty() {
        return Ok(all);
    }
    let mut out = Vec::new();
    for n in only {
        match all.iter().find(|v| &v.name == n) {
            Some(v) if !out.iter().any(|o: &Variant| o.name == v.name) => out.push(v.clone()),
            Some(_) => {}
            None => {
                let names: Vec<&str> = all.iter().map(|v| v.name.as_str()).collect();
                return Err(InputError::one(
                    "--variant",
                    InputIssue::new("", format!("\"{n}\""), format!("the name of a variant ({})", names.join(", "))),
                ));
            }
        }
    }
    Ok(out)
}

/// The scenario-table paths `key` addresses in `table`: itself, or for `controller.NAME.…` the
/// entries named `NAME` (else of kind `NAME`), as `controller[i].…`.
fn resolve(table: &toml::Table, key: &str) -> Result<Vec<KeyPath>, String> {
    let kp = KeyPath::parse(key)?;
    let segs = kp.segments();
    let (Some(Seg::Key(first)), Some(Seg::Key(sel))) = (segs.first(), segs.get(1)) else { return Ok(vec![kp]) };
    if first != "controller" {
        return Ok(vec![kp]);
    }
    let entries = table.get("controller").and_then(toml::Value::as_array).map(Vec::as_slice).unwrap_or_default();
    let field = |e: &toml::Value, f: &str| e.get(f).and_then(toml::Value::as_str).map(str::to_string);
    let names: Vec<String> = entries.iter().map(|e| field(e, "name").or_else(|| field(e, "kind")).unwrap_or_default()).collect();
    let mut hits: Vec<usize> = names.iter().enumerate().filter(|(_, n)| *n == sel).map(|(i, _)| i).collect();
    if hits.is_empty() {
        hits = entries.iter().enumerate().filter(|(_, e)| field(e, "kind").as_deref() == Some(sel)).map(|(i, _)| i).collect();
    }
    if hits.is_empty() {
        return Err(format!("a controller entry named or of kind `{sel}` (the scenario's controllers: {})", names.join(", ")));
    }
    let rest = key.split_once('.').map_or("", |(_, r)| r).split_once('.').map_or(String::new(), |(_, r)| format!(".{r}"));
    hits.iter().map(|i| KeyPath::parse(&format!("controller[{i}]{rest}"))).collect()
}

/// Whether unsetting `path`, absent from `table`, is still a key of the schema: `model` and
/// `motors` (optional tables), and a `[model]` key whose robot (or motor) counterpart exists.
fn absent_is_fine(table: &toml::Table, path: &KeyPath) -> bool {
    let segs = path.segments();
    match segs {
        [Seg::Key(k)] if k == "model" || k == "motors" => true,
        [Seg::Key(m), Seg::Key(sub), rest @ ..] if m == "model" && sub == "motors" => {
            rest.is_empty() || crate::edit::get_value(table, &mirror("motors", rest)).is_some()
        }
        [Seg::Key(m), rest @ ..] if m == "model" => crate::edit::get_value(table, &mirror("robot", rest)).is_some(),
        _ => false,
    }
}

fn mirror(root: &str, rest: &[Seg]) -> KeyPath {
    let mut segs = vec![Seg::Key(root.to_string())];
    segs.extend(rest.iter().cloned());
    KeyPath::parse(&crate::diag::key_path(&segs)).unwrap_or_else(|_| KeyPath::parse(root).expect("a bare key"))
}

/// `s` with the variant's edits applied, parsed and validated as a scenario file is (its
/// origin gains ` (variant NAME)`). An error is an [`InputError`] of the variant's file, on the
/// edit's key, naming the scenario and what the schema expected there.
pub fn apply(v: &Variant, s: &LoadedScenario) -> Result<LoadedScenario, InputError> {
    let mut t = scenario_table(s)?;
    let on = |k: usize, value: Option<&toml::Value>, expected: String| {
        let key = v.written_at.get(k).cloned().unwrap_or_else(|| format!("variant {}", v.name));
        let line = v.lines.get(k).copied().flatten();
        InputError::one(&v.origin, InputIssue { key, value: value.map(toml::Value::to_string), expected, line })
    };
    let name = &s.scenario.name;
    let mut set_paths: Vec<(usize, KeyPath)> = Vec::new();
    for (k, e) in v.edits.iter().enumerate() {
        let paths = resolve(&t, e.key()).map_err(|m| on(k, None, format!("{m}, in scenario `{name}` ({})", s.origin)))?;
        match e {
            Edit::Unset { key } => {
                for p in paths.iter().rev() {
                    let removed = remove_value(&mut t, p);
                    if !removed && !absent_is_fine(&t, p) {
                        return Err(on(
                            k,
                            Some(&toml::Value::String(key.clone())),
                            format!("a key of scenario `{name}` ({}) to unset: `{p}` is not in it", s.origin),
                        ));
                    }
                }
            }
            Edit::Set { value, .. } => {
                for p in paths {
                    set_value(&mut t, &p, value.clone())
                        .map_err(|m| on(k, Some(value), format!("a key of scenario `{name}` ({}): {m}", s.origin)))?;
                    if let Err(i) = scenario::check_table_with(&t, &s.registry) {
                        return Err(on(
                            k,
                            Some(value),
                            format!(
                                "a key and value the scenario schema accepts (docs/scenarios.md), in scenario `{name}`: {}",
                                schema_problem(&i)
                            ),
                        ));
                    }
                    set_paths.push((k, p));
                }
            }
        }
    }
    parse_table(&t, &format!("{} (variant {})", s.origin, v.name), &s.base_dir, &s.registry).map_err(|e| {
        let InputError::Invalid { issues, .. } = &e else { return e };
        let Some(first) = issues.first() else { return e };
        // The edit that wrote the offending key, else the variant's first edit.
        let by = KeyPath::parse(&first.key).ok().and_then(|ik| set_paths.iter().find(|(_, p)| p.overlaps(&ik)).map(|(k, _)| *k));
        let value = by.and_then(|k| match &v.edits[k] {
            Edit::Set { value, .. } => Some(value),
            Edit::Unset { .. } => None,
        });
        on(by.unwrap_or(0), value, format!("a valid scenario `{name}` after the variant's edits: {}", schema_problem(first)))
    })
}

/// One paired comparison of a claim, as the envelope reports it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComparisonRow {
    /// Scenario.
    pub scenario: String,
    /// The controller the claim is about.
    pub subject: String,
    /// The controller it is compared with.
    pub opponent: String,
    /// Its outcome.
    pub outcome: Outcome,
    /// The subject's mean of the headline metric, m (`None`: no interval).
    pub subject_mean: Option<f64>,
    /// The opponent's mean, m.
    pub opponent_mean: Option<f64>,
    /// Lower end of the paired interval of `subject − opponent`, m.
    pub ci_low: Option<f64>,
    /// Upper end, m.
    pub ci_high: Option<f64>,
    /// The practical-significance margin, m.
    pub margin: f64,
    /// Replicates the subject completed.
    pub subject_completed: usize,
    /// Replicates the opponent completed.
    pub opponent_completed: usize,
    /// Replicates per scenario.
    pub replicates: u64,
}

/// One (variant, claim) row of `envelope.csv` / `envelope.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// The variant's name.
    pub variant: String,
    /// Its edits in one line ([`Variant::edits_text`]).
    pub edits: String,
    /// The verdict's id (`claim_1`, …).
    pub claim: String,
    /// The verdict's outcome.
    pub outcome: Outcome,
    /// Comparisons behind it.
    pub comparisons: usize,
    /// How many of them were reproduced.
    pub reproduced: usize,
    /// Refuted.
    pub refuted: usize,
    /// Inconclusive.
    pub inconclusive: usize,
    /// The deciding comparisons, those whose outcome is the claim's, as `opponent on scenario`.
    pub deciding: Vec<String>,
    /// Replicates per scenario.
    pub replicates: u64,
    /// The fewest replicates completed by a subject or opponent of any comparison (`None`: no
    /// comparison).
    pub min_completed: Option<usize>,
    /// Comparisons where the subject or the opponent did not complete every replicate.
    pub comparisons_with_failures: usize,
    /// The verdict's summary.
    pub summary: String,
    /// Every comparison.
    pub details: Vec<ComparisonRow>,
}

/// The rows of variant `v`: one per verdict, in the verdicts' order.
pub fn rows(v: &Variant, verdicts: &[Verdict], settings: &StudySettings) -> Vec<Row> {
    verdicts
        .iter()
        .map(|vd| {
            let comps = &vd.evidence.comparisons;
            let details: Vec<ComparisonRow> = comps
                .iter()
                .map(|c| ComparisonRow {
                    scenario: c.scenario.clone(),
                    subject: c.subject.clone(),
                    opponent: c.opponent.clone(),
                    outcome: c.outcome,
                    subject_mean: c.interval.map(|i| i.mean_a),
                    opponent_mean: c.interval.map(|i| i.mean_b),
                    ci_low: c.interval.map(|i| i.low),
                    ci_high: c.interval.map(|i| i.high),
                    margin: c.margin,
                    subject_completed: c.completion.subject_completed,
                    opponent_completed: c.completion.opponent_completed,
                    replicates: settings.replicates,
                })
                .collect();
            let count = |o: Outcome| comps.iter().filter(|c| c.outcome == o).count();
            let n = settings.replicates as usize;
            Row {
                variant: v.name.clone(),
                edits: v.edits_text(),
                claim: vd.id.clone(),
                outcome: vd.outcome,
                comparisons: comps.len(),
                reproduced: count(Outcome::Reproduced),
                refuted: count(Outcome::Refuted),
                inconclusive: count(Outcome::Inconclusive),
                deciding: comps.iter().filter(|c| c.outcome == vd.outcome).map(|c| format!("{} on {}", c.opponent, c.scenario)).collect(),
                replicates: settings.replicates,
                min_completed: details.iter().map(|d| d.subject_completed.min(d.opponent_completed)).min(),
                comparisons_with_failures: details.iter().filter(|d| d.subject_completed < n || d.opponent_completed < n).count(),
                summary: vd.evidence.summary.clone(),
                details,
            }
        })
        .collect()
}

/// The header of `envelope.csv`.
pub const CSV_HEADER: &str =
    "variant,edits,claim,outcome,comparisons,reproduced,refuted,inconclusive,deciding,replicates,min_completed,comparisons_with_failures";

/// `envelope.csv`: [`CSV_HEADER`], then one line per row (`deciding` joined with `; `).
pub fn csv(rows: &[Row]) -> String {
    use crate::io::csv_field;
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            csv_field(&r.variant),
            csv_field(&r.edits),
            csv_field(&r.claim),
            r.outcome.label(),
            r.comparisons,
            r.reproduced,
            r.refuted,
            r.inconclusive,
            csv_field(&r.deciding.join("; ")),
            r.replicates,
            r.min_completed.map_or(String::new(), |m| m.to_string()),
            r.comparisons_with_failures
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study_line() -> LoadedScenario {
        scenario::builtin("study_line").unwrap().unwrap()
    }

    #[test]
    fn builtin_variants_apply_to_the_study_scenarios() {
        let vs = builtin_variants();
        assert_eq!(vs.len(), 6);
        for name in scenario::STUDY {
            let s = scenario::builtin(name).unwrap().unwrap();
            for v in &vs {
                let e = apply(v, &s).unwrap_or_else(|e| panic!("{} on {name}: {e}", v.name));
                assert_eq!(e.scenario.name, s.scenario.name);
            }
        }
        let s = study_line();
        let get = |n: &str| apply(vs.iter().find(|v| v.name == n).unwrap(), &s).unwrap();
        let mut as_written = s.scenario.clone();
        as_written.controllers = s.controllers();
        assert_eq!(get("default").scenario, as_written);
        let f = get("friction_unmodelled");
        assert_eq!((f.model.platform_mass, f.model.com_offset, f.model.platform_inertia), (25.0, 0.0788, 0.5811));
        assert_eq!(f.model.friction.viscous, 0.0);
        let p = get("payload_unmodelled");
        assert_eq!((p.scenario.robot.friction.viscous, p.scenario.robot.friction.coulomb, p.model.platform_mass), (0.0, 0.0, 17.0));
        let h = get("heavy_payload_strong_friction");
        assert_eq!((h.scenario.robot.platform_mass, h.scenario.robot.friction.viscous, h.model.platform_mass), (33.0, 0.08, 17.0));
        let k = get("stiff_k4");
        let ct = toml::to_string(&k.controllers()[1]).unwrap();
        assert!(ct.contains("k4 = [50.0, 50.0]"), "{ct}");
        let others = toml::to_string(&k.controllers()[3]).unwrap();
        assert!(!others.contains("50.0"), "only the computed_torque entry: {others}");
    }

    #[test]
    fn bad_variants_name_the_file_key_and_value() {
        let e = parse_variants("[[variant]]\nname = \"a\"\nsett = 1\n", "v.toml").unwrap_err().to_string();
        assert!(e.contains("v.toml:3:1: key `variant[0].sett` = 1: expected one of name"), "{e}");
        let e = parse_variants("[[variant]]\nname = \"a b\"\n", "v.toml").unwrap_err().to_string();
        assert!(e.contains("variant[0].name") && e.contains("\"a b\""), "{e}");
        let e = parse_variants("[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n", "v.toml").unwrap_err().to_string();
        assert!(e.contains("variant[1].name"), "{e}");
        let e = parse_variants("[[variant]]\nname = \"a\"\nunset = [\"model..x\"]\n", "v.toml").unwrap_err().to_string();
        assert!(e.contains("variant[0].unset[0]"), "{e}");
        let e = parse_variants("[[variant]]\nname = \"a\"\n[variant.set]\nrobot.platform_mass = 1.0\n\"robot\" = {x = 1}\n", "v.toml");
        assert!(e.is_err());
        let s = study_line();
        let one = |text: &str| {
            let v = parse_variants(text, "v.toml").unwrap();
            apply(&v.variants[0], &s).unwrap_err().to_string()
        };
        let e = one("[[variant]]\nname = \"a\"\n[variant.set]\nmodel.platform_mass = \"heavy\"\n");
        assert!(e.contains("v.toml:4:7: key `variant[0].set.model.platform_mass` = \"heavy\"") && e.contains("a number"), "{e}");
        let e = one("[[variant]]\nname = \"a\"\n[variant.set]\nrobot.platform_mass = -3.0\n");
        assert!(e.contains("variant[0].set.robot.platform_mass") && e.contains("> 0"), "{e}");
        let e = one("[[variant]]\nname = \"a\"\n[variant.set]\ncontroller.pid.gains.k4 = [1.0, 1.0]\n");
        assert!(e.contains("controller entry named or of kind `pid`") && e.contains("study_line"), "{e}");
        let e = one("[[variant]]\nname = \"a\"\nunset = [\"robot.no_such\"]\n");
        assert!(e.contains("variant[0].unset[0]") && e.contains("robot.no_such"), "{e}");
        let e = one("[[variant]]\nname = \"a\"\n[variant.set]\n\"controller[20].gains.k4\" = [1.0, 1.0]\n");
        assert!(e.contains("out of range"), "{e}");
    }

    #[test]
    fn controllers_are_addressed_by_name_or_kind_and_can_be_removed() {
        let s = study_line();
        let v = parse_variants("[[variant]]\nname = \"a\"\nunset = [\"controller.mpc\", \"controller.ramsete\"]\n", "v.toml").unwrap();
        let e = apply(&v.variants[0], &s).unwrap();
        let names: Vec<String> = e.controllers().iter().map(|c| c.name().to_string()).collect();
        assert_eq!(names.len(), s.controllers().len() - 2);
        assert!(!names.iter().any(|n| n == "mpc" || n == "ramsete"), "{names:?}");
        // Unsetting a [model] key the scenario does not override is no change, not an error.
        let v = parse_variants("[[variant]]\nname = \"a\"\nunset = [\"model.wheel_radius\", \"model\", \"model\"]\n", "v.toml").unwrap();
        assert_eq!(apply(&v.variants[0], &s).unwrap().model, s.scenario.robot);
    }

    #[test]
    fn selection_adds_replaces_and_picks() {
        let file = parse_variants("[[variant]]\nname = \"mine\"\n", "v.toml").unwrap();
        let all = select(Some(file.clone()), &[]).unwrap();
        assert_eq!(all.len(), 7);
        assert_eq!(all.last().unwrap().name, "mine");
        let only = select(Some(VariantsFile { replace: true, ..file.clone() }), &[]).unwrap();
        assert_eq!(only.len(), 1);
        let picked = select(None, &["stiff_k4".into(), "default".into()]).unwrap();
        assert_eq!(picked.iter().map(|v| v.name.as_str()).collect::<Vec<_>>(), ["stiff_k4", "default"]);
        assert!(select(None, &["nope".into()]).unwrap_err().to_string().contains("exact_model"));
        let clash = parse_variants("[[variant]]\nname = \"default\"\n", "v.toml").unwrap();
        assert!(select(Some(clash), &[]).unwrap_err().to_string().contains("replace = true"));
    }
}
