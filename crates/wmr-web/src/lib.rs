//! # wmr in the browser
//!
//! The run layer of `wmr-sim` (plant, disturbances, references, integrators, controllers,
//! metrics) behind one JSON-in, JSON-out function, [`handle`], which the playground page
//! (`crates/wmr-web/www`, guide in `docs/playground.md`) calls through the WebAssembly exports
//! of the `abi` module (built for `wasm32-unknown-unknown` only). Natively it is an ordinary
//! library, which is how its tests run.
//!
//! A run here is `wmr run`'s, number for number: the scenario is parsed and checked by the same
//! code (so a bad file gets the CLI's message: file, line, key, expectation), the controllers
//! are built by the same registry and run by `wmr_sim::runner` with the same options, and the
//! metrics are computed over every logged row. The page's settings (payload, friction, gains,
//! disturbances, learning, which controllers) are edits of the scenario's full table
//! ([`wmr_sim::edit`]), so what ran is always a scenario file: [`RunReply::scenario`] is that
//! file, and `wmr run` on it gives the same metrics.
//!
//! Requests (the `op` field) and replies:
//!
//! | `op` | request fields | reply |
//! |---|---|---|
//! | `builtins` | — | [`BuiltinsReply`] |
//! | `describe` | [`Source`] | [`DescribeReply`] |
//! | `run` | [`Source`], [`Settings`], `keep` (points per curve) | [`RunReply`] |
//!
//! A request that cannot be parsed, or a scenario with errors, gives `{"ok": false, "error": …}`
//! ([`ErrorReply`]).
#![deny(missing_docs)]

use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use wmr_sim::edit::{get_value, parse_table, scenario_table, set_value, KeyPath, TomlValue};
use wmr_sim::registry::Registry;
use wmr_sim::runner::{Prepared, RunEntry, RunOptions};
use wmr_sim::scenario::{self, LoadedScenario, BUILTIN};

#[cfg(target_family = "wasm")]
mod abi;

/// Points kept per curve (at most) when a request does not say ([`Request::keep`]).
pub const DEFAULT_KEEP: usize = 600;

/// Most points per curve a request may ask for.
pub const MAX_KEEP: usize = 20_000;

/// Where a scenario comes from: a built-in's name, or the text of a file.
#[derive(Clone, Debug, Default)]
pub struct Source {
    /// A built-in scenario (`wmr scenario list`), when `toml` is absent.
    pub builtin: Option<String>,
    /// A scenario file's text.
    pub toml: Option<String>,
    /// The file name messages give for `toml` (default [`DEFAULT_ORIGIN`]): the CLI's
    /// messages start with the path it was given.
    pub origin: Option<String>,
}

/// The file name of a pasted scenario in messages.
pub const DEFAULT_ORIGIN: &str = "scenario.toml";

/// A payload added to the scenario's true robot: a point mass `mass` (kg) at `offset` (m)
/// ahead of the axle mid-point A. The robot's `platform_mass` m, `com_offset` d and
/// `platform_inertia` I become `m' = m + m_p`, `d' = (m d + m_p d_p)/m'` and
/// `I' = I + m (d − d')² + m_p (d_p − d')²` (the centre of mass of the two, and the parallel-axis
/// theorem: how the study scenarios' true robot is the bare platform with 8 kg at 0.14 m).
/// The model (`[model]`) is not changed: the controllers do not know of the payload.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// m_p, kg (≥ 0).
    pub mass: f64,
    /// d_p, m ahead of A (any sign).
    pub offset: f64,
}

/// One edit of a controller entry: `controller[i].<key> = <value>`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainEdit {
    /// The controller entry's run name (its `name`, else its kind).
    pub controller: String,
    /// A key path inside the entry, e.g. `ky` or `gains.k4[0]` ([`KeyPath`]).
    pub key: String,
    /// The value as a TOML literal (`2.5`, `[10.0, 10.0]`, `true`).
    pub value: String,
}

/// The page's settings: edits of the scenario's full table, applied in the order of the fields.
/// The default changes nothing.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Keep these controller entries (by run name), in the scenario's order; `None`: all.
    #[serde(default)]
    pub controllers: Option<Vec<String>>,
    /// A payload added to the true robot ([`Payload`]).
    #[serde(default)]
    pub payload: Option<Payload>,
    /// `robot.friction.viscous`, N·m·s/rad per wheel.
    #[serde(default)]
    pub viscous: Option<f64>,
    /// `robot.friction.coulomb`, N·m per wheel.
    #[serde(default)]
    pub coulomb: Option<f64>,
    /// `false` removes every `[[disturbance]]`.
    #[serde(default = "yes")]
    pub disturbances: bool,
    /// `false` sets the `nn` entries' learning rates `gains.f` and `gains.g` to 0 (Ŵ and V̂
    /// frozen at their initial values: the study's offline-only ablation).
    #[serde(default = "yes")]
    pub learning: bool,
    /// Edits of controller entries.
    #[serde(default)]
    pub gains: Vec<GainEdit>,
    /// `simulation.duration`, s.
    #[serde(default)]
    pub duration: Option<f64>,
}

fn yes() -> bool {
    true
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            controllers: None,
            payload: None,
            viscous: None,
            coulomb: None,
            disturbances: true,
            learning: true,
            gains: Vec::new(),
            duration: None,
        }
    }
}

/// A request: the operation and its fields (those an operation does not use must be absent
/// or empty).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// `builtins`, `describe` or `run`.
    pub op: String,
    /// [`Source::builtin`].
    #[serde(default)]
    pub builtin: Option<String>,
    /// [`Source::toml`].
    #[serde(default)]
    pub toml: Option<String>,
    /// [`Source::origin`].
    #[serde(default)]
    pub origin: Option<String>,
    /// The settings of a `run`.
    #[serde(default)]
    pub settings: Settings,
    /// At most this many points per curve of a `run` (evenly decimated rows; default
    /// [`DEFAULT_KEEP`], at most [`MAX_KEEP`]). The metrics are computed over every logged row whatever this is.
    #[serde(default)]
    pub keep: Option<usize>,
}

/// The reply to a request that failed: a bad request, or a scenario with errors (the CLI's
/// message, which names the file, line, key, value and expectation).
#[derive(Clone, Debug, Serialize)]
pub struct ErrorReply {
    /// Always `false`.
    pub ok: bool,
    /// The message, as `wmr` prints it after `error: `.
    pub error: String,
}

/// One built-in scenario.
#[derive(Clone, Debug, Serialize)]
pub struct BuiltinInfo {
    /// Its name.
    pub name: String,
    /// Its `description`.
    pub description: String,
    /// Its file, as `wmr scenario show NAME` prints it.
    pub toml: String,
}

/// The reply to `builtins`.
#[derive(Clone, Debug, Serialize)]
pub struct BuiltinsReply {
    /// Always `true`.
    pub ok: bool,
    /// The built-in scenarios, in `wmr scenario list`'s order.
    pub builtins: Vec<BuiltinInfo>,
}

/// One editable number (or array of numbers) of a controller entry.
#[derive(Clone, Debug, Serialize)]
pub struct GainInfo {
    /// Its key path inside the entry ([`GainEdit::key`]).
    pub key: String,
    /// Its value: one number, or an array of them.
    pub value: Vec<f64>,
    /// Whether the value is an array (written `[a, b]`) rather than one number.
    pub array: bool,
}

/// One controller entry of a scenario.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerInfo {
    /// Run name (its `name`, else its kind).
    pub name: String,
    /// Kind.
    pub kind: String,
    /// Its floating-point parameters, defaults filled in, in the table's key order.
    pub gains: Vec<GainInfo>,
}

/// The true robot's values that [`Settings`] edit.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RobotInfo {
    /// `robot.platform_mass`, kg.
    pub platform_mass: f64,
    /// `robot.com_offset`, m.
    pub com_offset: f64,
    /// `robot.platform_inertia`, kg·m².
    pub platform_inertia: f64,
    /// `robot.friction.viscous`, N·m·s/rad.
    pub viscous: f64,
    /// `robot.friction.coulomb`, N·m.
    pub coulomb: f64,
}

/// The reply to `describe`: what the page's controls start from.
#[derive(Clone, Debug, Serialize)]
pub struct DescribeReply {
    /// Always `true`.
    pub ok: bool,
    /// `name`.
    pub name: String,
    /// `description`.
    pub description: String,
    /// `simulation.duration`, s.
    pub duration: f64,
    /// `simulation.plant_step`, s.
    pub plant_step: f64,
    /// The controller entries (the study's three when the file lists none).
    pub controllers: Vec<ControllerInfo>,
    /// The true robot.
    pub robot: RobotInfo,
    /// Number of `[[disturbance]]` entries.
    pub disturbances: usize,
    /// The scenario's warnings, as the CLI prints them after `warning: `.
    pub warnings: Vec<String>,
}

/// Decimated curves of one run (single precision: they are for drawing; the metrics are not
/// computed from them).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Series {
    /// Time, s.
    pub t: Vec<f32>,
    /// True x of A, m.
    pub x: Vec<f32>,
    /// True y of A, m.
    pub y: Vec<f32>,
    /// True heading, rad.
    pub theta: Vec<f32>,
    /// Reference x, m.
    pub x_ref: Vec<f32>,
    /// Reference y, m.
    pub y_ref: Vec<f32>,
    /// Position error `e_p = √(e_x² + e_y²)`, m.
    pub e_p: Vec<f32>,
    /// The NN's ‖Ŵ‖ (signal `nn_w_norm`), for controllers that have it.
    pub w_norm: Option<Vec<f32>>,
}

/// One controller's run.
#[derive(Clone, Debug, Serialize)]
pub struct RunInfo {
    /// Name, kind, status and metrics: an entry of `wmr run`'s `metrics.json`, serialised by
    /// the same code.
    #[serde(flatten)]
    pub entry: RunEntry,
    /// Plant (RK4) steps simulated: `logged_time / plant_step`, rounded.
    pub plant_steps: u64,
    /// Curves for the page.
    pub series: Series,
}

/// The reply to `run`.
#[derive(Clone, Debug, Serialize)]
pub struct RunReply {
    /// Always `true`.
    pub ok: bool,
    /// The scenario that ran, as a file `wmr run` accepts: the full table with the settings
    /// applied (every default written out).
    pub scenario: String,
    /// The scenario's name.
    pub name: String,
    /// The runs, in the scenario's order.
    pub runs: Vec<RunInfo>,
    /// The edited scenario's warnings.
    pub warnings: Vec<String>,
}

/// Handles one request (a JSON object) and returns the reply (a JSON object). Never panics
/// on any input: every failure is an [`ErrorReply`].
pub fn handle(request: &str) -> String {
    let reply = match serde_json::from_str::<Request>(request) {
        Err(e) => Err(format!("the request is not a valid request object ({e})")),
        Ok(r) => dispatch(&r),
    };
    reply.unwrap_or_else(|error| to_json(&ErrorReply { ok: false, error }))
}

fn to_json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|e| format!("{{\"ok\":false,\"error\":\"a reply could not be written ({e})\"}}"))
}

fn dispatch(r: &Request) -> Result<String, String> {
    let source = Source { builtin: r.builtin.clone(), toml: r.toml.clone(), origin: r.origin.clone() };
    match r.op.as_str() {
        "builtins" => Ok(to_json(&builtins())),
        "describe" => describe(&load(&source)?).map(|d| to_json(&d)),
        "run" => run(&source, &r.settings, r.keep.unwrap_or(DEFAULT_KEEP)).map(|d| to_json(&d)),
        other => Err(format!("unknown operation `{other}`: expected `builtins`, `describe` or `run`")),
    }
}

/// The built-in scenarios.
pub fn builtins() -> BuiltinsReply {
    let builtins = BUILTIN
        .iter()
        .map(|(name, text)| BuiltinInfo {
            name: name.to_string(),
            description: scenario::builtin(name).and_then(Result::ok).map(|l| l.scenario.description).unwrap_or_default(),
            toml: text.to_string(),
        })
        .collect();
    BuiltinsReply { ok: true, builtins }
}

/// Loads a scenario: a built-in by name, or a file's text (checked as `wmr run` checks a file).
pub fn load(source: &Source) -> Result<LoadedScenario, String> {
    let loaded = match (&source.toml, &source.builtin) {
        (Some(text), _) => {
            let origin = source.origin.as_deref().unwrap_or(DEFAULT_ORIGIN);
            scenario::parse_with(text, origin, PathBuf::from("."), &Registry::builtin())
        }
        (None, Some(name)) => scenario::builtin(name).unwrap_or_else(|| {
            let names: Vec<String> = BUILTIN.iter().map(|(n, _)| format!("`{n}`")).collect();
            Err(wmr_sim::error::InputError::one(
                name,
                wmr_sim::error::InputIssue {
                    key: String::new(),
                    value: None,
                    expected: format!("the name of a built-in scenario: one of {}", names.join(", ")),
                    line: None,
                },
            ))
        }),
        (None, None) => return Err("the request names no scenario: give `builtin` or `toml`".into()),
    };
    let loaded = loaded.map_err(|e| e.to_string())?;
    // The browser has no files: a weight file (or "trained", a cache of them) cannot be read.
    for c in loaded.controllers() {
        if let Some(w) = c.network().and_then(|n| n.weights.as_ref()) {
            return Err(format!(
                "{}: controller `{}`: key `weights` = {:?}: the playground cannot read weight files; remove `weights` (the NN \
                 starts from Ŵ = 0, as in `wmr run` without it)",
                loaded.origin,
                c.name(),
                w.display().to_string()
            ));
        }
    }
    Ok(loaded)
}

fn number(v: &TomlValue) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn key(path: &str) -> KeyPath {
    KeyPath::parse(path).unwrap_or_else(|e| unreachable!("the key path `{path}` is malformed: {e}"))
}

fn float_at(table: &toml::Table, path: &str) -> f64 {
    get_value(table, &key(path)).and_then(number).unwrap_or(f64::NAN)
}

/// The float parameters of one controller entry, with their key paths (`prefix` for nested
/// tables); `kind`, `name`, integers, strings and booleans are left out.
fn gains_of(entry: &toml::Table, prefix: &str, out: &mut Vec<GainInfo>) {
    for (k, v) in entry {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            TomlValue::Float(x) => out.push(GainInfo { key, value: vec![*x], array: false }),
            TomlValue::Array(a) if !a.is_empty() && a.iter().all(TomlValue::is_float) => {
                out.push(GainInfo { key, value: a.iter().filter_map(TomlValue::as_float).collect(), array: true })
            }
            TomlValue::Table(t) => gains_of(t, &key, out),
            _ => {}
        }
    }
}

/// The run name and kind of each controller entry ([`ControllerSpec::name`], `kind`), in the
/// order of the full table's `controller` array ([`scenario_table`] lists
/// [`LoadedScenario::controllers`]).
///
/// [`ControllerSpec::name`]: wmr_sim::scenario::ControllerSpec::name
fn names_and_kinds(loaded: &LoadedScenario) -> Vec<(String, String)> {
    loaded.controllers().iter().map(|c| (c.name().to_string(), c.kind().to_string())).collect()
}

fn controller_entries(table: &toml::Table) -> &[TomlValue] {
    table.get("controller").and_then(TomlValue::as_array).map_or(&[], Vec::as_slice)
}

/// What the page's controls start from.
pub fn describe(loaded: &LoadedScenario) -> Result<DescribeReply, String> {
    let table = scenario_table(loaded).map_err(|e| e.to_string())?;
    let controllers = controller_entries(&table)
        .iter()
        .zip(names_and_kinds(loaded))
        .map(|(e, (name, kind))| {
            let mut gains = Vec::new();
            if let Some(e) = e.as_table() {
                gains_of(e, "", &mut gains);
            }
            ControllerInfo { name, kind, gains }
        })
        .collect();
    let s = &loaded.scenario;
    Ok(DescribeReply {
        ok: true,
        name: s.name.clone(),
        description: s.description.clone(),
        duration: s.simulation.duration,
        plant_step: s.simulation.plant_step,
        controllers,
        robot: RobotInfo {
            platform_mass: float_at(&table, "robot.platform_mass"),
            com_offset: float_at(&table, "robot.com_offset"),
            platform_inertia: float_at(&table, "robot.platform_inertia"),
            viscous: float_at(&table, "robot.friction.viscous"),
            coulomb: float_at(&table, "robot.friction.coulomb"),
        },
        disturbances: table.get("disturbance").and_then(TomlValue::as_array).map_or(0, Vec::len),
        warnings: loaded.warnings.iter().map(ToString::to_string).collect(),
    })
}

fn set(table: &mut toml::Table, path: &str, v: TomlValue) -> Result<(), String> {
    set_value(table, &key(path), v).map_err(|e| format!("key `{path}`: {e}"))
}

/// A finite value of a setting, or an error naming the setting, the value and what was expected.
fn finite(what: &str, v: f64, at_least: Option<f64>) -> Result<f64, String> {
    match at_least {
        _ if !v.is_finite() => Err(format!("setting `{what}` = {v}: expected a finite number")),
        Some(lo) if v < lo => Err(format!("setting `{what}` = {v}: expected a number ≥ {lo}")),
        _ => Ok(v),
    }
}

/// The scenario's full table with the settings applied ([`Settings`]), in the order of its
/// fields.
pub fn apply(loaded: &LoadedScenario, s: &Settings) -> Result<toml::Table, String> {
    let mut table = scenario_table(loaded).map_err(|e| e.to_string())?;
    // The entries' names and kinds, kept in step with the table's `controller` array.
    let mut names = names_and_kinds(loaded);
    if let Some(keep) = &s.controllers {
        if let Some(unknown) = keep.iter().find(|k| !names.iter().any(|(n, _)| n == *k)) {
            let all: Vec<String> = names.iter().map(|(n, _)| format!("`{n}`")).collect();
            return Err(format!("setting `controllers`: `{unknown}` is not a controller of the scenario: one of {}", all.join(", ")));
        }
        if keep.is_empty() {
            return Err("setting `controllers`: expected at least one controller".into());
        }
        let (kept, kept_names): (Vec<TomlValue>, Vec<(String, String)>) =
            controller_entries(&table).iter().cloned().zip(names).filter(|(_, (n, _))| keep.contains(n)).unzip();
        table.insert("controller".into(), TomlValue::Array(kept));
        names = kept_names;
    }
    if let Some(p) = s.payload {
        let mp = finite("payload.mass", p.mass, Some(0.0))?;
        let dp = finite("payload.offset", p.offset, None)?;
        let (m, d, i) =
            (float_at(&table, "robot.platform_mass"), float_at(&table, "robot.com_offset"), float_at(&table, "robot.platform_inertia"));
        let m2 = m + mp;
        let d2 = (m * d + mp * dp) / m2;
        let i2 = i + m * (d - d2) * (d - d2) + mp * (dp - d2) * (dp - d2);
        set(&mut table, "robot.platform_mass", TomlValue::Float(m2))?;
        set(&mut table, "robot.com_offset", TomlValue::Float(d2))?;
        set(&mut table, "robot.platform_inertia", TomlValue::Float(i2))?;
    }
    if let Some(b) = s.viscous {
        set(&mut table, "robot.friction.viscous", TomlValue::Float(finite("viscous", b, Some(0.0))?))?;
    }
    if let Some(c) = s.coulomb {
        set(&mut table, "robot.friction.coulomb", TomlValue::Float(finite("coulomb", c, Some(0.0))?))?;
    }
    if !s.disturbances {
        table.remove("disturbance");
    }
    if !s.learning {
        for (i, (_, kind)) in names.iter().enumerate() {
            if kind == "nn" {
                set(&mut table, &format!("controller[{i}].gains.f"), TomlValue::Float(0.0))?;
                set(&mut table, &format!("controller[{i}].gains.g"), TomlValue::Float(0.0))?;
            }
        }
    }
    for g in &s.gains {
        let Some(i) = names.iter().position(|(n, _)| *n == g.controller) else {
            return Err(format!("setting `gains`: `{}` is not a controller of the run", g.controller));
        };
        let path = KeyPath::parse(&g.key).map_err(|e| format!("setting `gains` of `{}`: {e}", g.controller))?;
        let value = toml::from_str::<toml::Table>(&format!("v = {}", g.value)).ok().and_then(|mut t| t.remove("v")).ok_or_else(|| {
            format!("setting `{}` of `{}` = {:?}: expected a number or an array of numbers", g.key, g.controller, g.value)
        })?;
        set(&mut table, &format!("controller[{i}].{path}"), value)?;
    }
    if let Some(d) = s.duration {
        set(&mut table, "simulation.duration", TomlValue::Float(finite("duration", d, None)?))?;
    }
    Ok(table)
}

fn series(rec: &wmr_sim::runner::RunRecord) -> Series {
    let w = rec.signals.iter().position(|s| s.name == "nn_w_norm");
    let mut s = Series { w_norm: w.map(|_| Vec::with_capacity(rec.rows.len())), ..Series::default() };
    for r in &rec.rows {
        s.t.push(r.t as f32);
        s.x.push(r.pose[0] as f32);
        s.y.push(r.pose[1] as f32);
        s.theta.push(r.pose[2] as f32);
        s.x_ref.push(r.ref_pose[0] as f32);
        s.y_ref.push(r.ref_pose[1] as f32);
        s.e_p.push((r.error[0] * r.error[0] + r.error[1] * r.error[1]).sqrt() as f32);
        if let (Some(out), Some(i)) = (s.w_norm.as_mut(), w) {
            out.push(r.signals.as_slice().get(i).copied().unwrap_or(f64::NAN) as f32);
        }
    }
    s
}

/// Runs the scenario with the settings applied: every kept controller, as `wmr run` does.
pub fn run(source: &Source, settings: &Settings, keep: usize) -> Result<RunReply, String> {
    if !(2..=MAX_KEEP).contains(&keep) {
        return Err(format!("`keep` = {keep}: expected 2 to {MAX_KEEP} points per curve"));
    }
    let loaded = load(source)?;
    let table = apply(&loaded, settings)?;
    let text = toml::to_string(&table).map_err(|e| format!("the edited scenario could not be written as TOML ({e})"))?;
    let edited = parse_table(&table, &loaded.origin, &loaded.base_dir, &loaded.registry).map_err(|e| e.to_string())?;
    let warnings = edited.warnings.iter().map(ToString::to_string).collect();
    let name = edited.scenario.name.clone();
    let plant_step = edited.scenario.simulation.plant_step;
    let prepared = Prepared::new(edited).map_err(|e| e.to_string())?;
    let opts = RunOptions { csv_dir: None, keep_rows: Some(keep) };
    let mut runs = Vec::new();
    for i in 0..prepared.controllers.len() {
        let rec = prepared.run_with_progress(i, &opts, &|_| {}).map_err(|e| e.to_string())?;
        runs.push(RunInfo {
            series: series(&rec),
            plant_steps: (rec.metrics.logged_time_s / plant_step).round() as u64,
            entry: RunEntry::of(&rec),
        });
    }
    Ok(RunReply { ok: true, scenario: text, name, runs, warnings })
}
