//! The sweep file: its TOML schema, and [`Sweep::parse`], which reads and checks it into a
//! [`Sweep`] (the base scenario, the axes, seeds, samples and controllers, the point count and
//! the hash of everything that determines the output).

use super::{EXAMPLES, FORMAT_VERSION, MAX_POINTS, NORMAL_REACH};
use crate::diag::{self, Document, Seg};
use crate::edit::{get_value, load_relative, overlap_issues, parse_table, scenario_table, schema_problem, set_value, KeyPath};
use crate::error::{InputError, InputIssue};
use crate::metrics::Metrics;
use crate::registry::Registry;
use crate::scenario::{self, LoadedScenario};
use std::fmt::Write as _;
use std::path::Path;

/// `[[axis]]` as written.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: toml::Value,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    values: Option<Vec<toml::Value>>,
    #[serde(default)]
    dist: Option<String>,
    #[serde(default)]
    min: Option<f64>,
    #[serde(default)]
    max: Option<f64>,
    #[serde(default)]
    mean: Option<f64>,
    #[serde(default)]
    std: Option<f64>,
    #[serde(default)]
    integer: Option<bool>,
}

/// A sweep file as written.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    #[allow(dead_code)]
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    base: toml::Value,
    #[serde(default = "one")]
    seed: u64,
    #[serde(default)]
    seeds: Option<u64>,
    #[serde(default = "one")]
    samples: u64,
    #[serde(default)]
    common_random_numbers: bool,
    #[serde(default)]
    controllers: Option<Vec<String>>,
    #[serde(default, rename = "axis")]
    axes: Vec<AxisFile>,
}

fn one() -> u64 {
    1
}

/// How an axis chooses its values.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Draw {
    /// A grid: these values, in order.
    Grid(Vec<toml::Value>),
    /// Uniform in `[min, max)`.
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal with mean `mean` and standard deviation `std` (Box–Muller, not truncated).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// `exp(U[ln min, ln max))`: uniform in the logarithm (both bounds > 0).
    LogUniform {
        /// Lower bound (> 0).
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

/// One axis of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The scenario keys it sets (all to the same value).
    pub keys: Vec<KeyPath>,
    /// Its column name in the output (`name`, or the first key).
    pub column: String,
    /// How its values are chosen.
    pub draw: Draw,
    /// Whether random draws are rounded to integers (`integer = true`, or the base value at the
    /// first key is an integer).
    pub integer: bool,
}

/// A sweep ready to run: the validated base, its axes, and the derived point count.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file (for messages).
    pub origin: String,
    /// The base scenario (its [`LoadedScenario::warnings`] are located in the sweep file for an
    /// inline `[base]`).
    pub base: LoadedScenario,
    pub(super) base_table: toml::Table,
    /// The axes, in file order.
    pub axes: Vec<Axis>,
    /// Seed of the random axes and of the per-replicate simulation seeds.
    pub seed: u64,
    /// Replicates per point with derived seeds (`None`: one run with the base's seed).
    pub seeds: Option<u64>,
    /// Random draws per grid cell.
    pub samples: u64,
    /// Draw random axes and seeds from the sample index only (the same draws in every grid cell).
    pub common_random_numbers: bool,
    /// Selected controllers: `(index into the base's controller list, name)`.
    pub controllers: Vec<(usize, String)>,
    pub(super) grid: Vec<(usize, u64)>,
    pub(super) points: u64,
    pub(super) hash: u64,
}

fn issue(key: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> InputIssue {
    InputIssue::new(key, value, expected)
}

impl Sweep {
    /// Reads and checks a sweep file (built-in controller kinds only).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        Self::load_with(path, &Registry::builtin())
    }

    /// Reads and checks a sweep file whose scenario may name the registry's controller kinds.
    pub fn load_with(path: &Path, registry: &Registry) -> Result<Self, InputError> {
        let text = crate::io::read_text(path).map_err(|e| InputError::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse_with(&text, &path.display().to_string(), &dir, registry)
    }

    /// Loads a sweep named on the command line: an existing file path (or one ending in
    /// `.toml`), else the name of a built-in example ([`EXAMPLES`]).
    pub fn load_any(arg: &str) -> Result<Self, InputError> {
        Self::load_any_with(arg, &Registry::builtin())
    }

    /// [`load_any`](Self::load_any) with the registry's controller kinds.
    pub fn load_any_with(arg: &str, registry: &Registry) -> Result<Self, InputError> {
        crate::error::file_or_builtin(
            arg,
            EXAMPLES,
            "sweep",
            |p| Self::load_with(p, registry),
            |text, origin| Self::parse_with(text, origin, Path::new("."), registry),
        )
    }

    /// Parses and checks sweep text; `origin` names it in messages and `dir` anchors a relative
    /// `base` path. Every problem is reported, with the key, the value and what was expected.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Self, InputError> {
        Self::parse_with(text, origin, dir, &Registry::builtin())
    }

    /// [`parse`](Self::parse) with the registry's controller kinds.
    pub fn parse_with(text: &str, origin: &str, dir: &Path, registry: &Registry) -> Result<Self, InputError> {
        let doc = Document::parse(text).map_err(|i| InputError::one(origin, i))?;
        let file: SweepFile = doc.deserialize(sweep_words).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })?;
        let invalid = |issues: Vec<InputIssue>| InputError::Invalid { file: origin.to_string(), issues: doc.locate(issues) };
        // The base scenario.
        let base = match &file.base {
            toml::Value::String(s) => {
                let p = Path::new(s);
                let full = if p.is_absolute() { p.to_path_buf() } else { dir.join(p) };
                if !full.exists() && !s.ends_with(".toml") && scenario::builtin(s).is_none() {
                    let names: Vec<&str> = scenario::BUILTIN.iter().map(|(n, _)| *n).collect();
                    return Err(invalid(vec![issue(
                        "base",
                        format!("\"{s}\""),
                        format!("a built-in scenario name ({}) or a scenario file (looked for {})", names.join(", "), full.display()),
                    )]));
                }
                load_relative(s, dir, registry)?
            }
            // An inline `[base]`: its problems and warnings are located in this file.
            toml::Value::Table(t) => {
                let mut base = parse_table(t, &format!("{origin} [base]"), dir, registry).map_err(|e| match e {
                    InputError::Invalid { issues, .. } => invalid(doc.locate_under("base", issues)),
                    other => other,
                })?;
                for w in &mut base.warnings {
                    w.file = origin.to_string();
                    w.key = format!("base.{}", w.key);
                    w.line = doc.line_of(&w.key);
                }
                base
            }
            other => return Err(invalid(vec![issue("base", other, "a built-in scenario name, a scenario file path, or a [base] table")])),
        };
        let base_table = scenario_table(&base)?;
        let mut issues = Vec::new();
        if file.samples == 0 || file.samples > MAX_POINTS {
            issues.push(issue("samples", file.samples, format!("an integer in 1..={MAX_POINTS}")));
        }
        if let Some(n) = file.seeds {
            if n == 0 || n > 1_000_000 {
                issues.push(issue("seeds", n, "an integer in 1..=1000000 (or absent: keep the base's simulation.seed)"));
            }
        }
        let base_ctrls: Vec<String> = base.controllers().iter().map(|c| c.name().to_string()).collect();
        let controllers: Vec<(usize, String)> = match &file.controllers {
            None => base_ctrls.iter().cloned().enumerate().collect(),
            Some(names) => {
                let mut v = Vec::new();
                for (j, n) in names.iter().enumerate() {
                    match base_ctrls.iter().position(|b| b == n) {
                        Some(i) if !v.iter().any(|(k, _)| *k == i) => v.push((i, n.clone())),
                        Some(_) => issues.push(issue(format!("controllers[{j}]"), format!("\"{n}\""), "a controller not listed twice")),
                        None => issues.push(issue(
                            format!("controllers[{j}]"),
                            format!("\"{n}\""),
                            format!("the name of a controller of the base scenario ({})", base_ctrls.join(", ")),
                        )),
                    }
                }
                if names.is_empty() {
                    issues.push(issue("controllers", "[]", "at least one controller name (or absent: all)"));
                }
                v
            }
        };
        let mut axes = Vec::new();
        let mut axis_index = Vec::new();
        let mut columns = std::collections::HashSet::new();
        for (i, a) in file.axes.iter().enumerate() {
            let p = format!("axis[{i}].");
            match Self::axis(a, &p, &base_table, &base, file.seeds.is_some(), &mut issues) {
                Some(axis) => {
                    if !columns.insert(axis.column.clone()) {
                        issues.push(issue(format!("{p}name"), format!("\"{}\"", axis.column), "a column name not used by another axis"));
                    }
                    axes.push(axis);
                    axis_index.push(i);
                }
                None => continue,
            }
        }
        // Two axes (or two keys of one axis) that set the same value, or one inside the other:
        // the later write wins, and the rows would record a value that did not run.
        let entries: Vec<(usize, &[KeyPath])> = axis_index.iter().zip(&axes).map(|(&i, a)| (i, a.keys.as_slice())).collect();
        issues.extend(overlap_issues(text, origin, "axis", &entries));
        let has_random = axes.iter().any(|a| !matches!(a.draw, Draw::Grid(_)));
        if !has_random && file.samples > 1 {
            issues.push(issue("samples", file.samples, "1 when no axis is random (samples repeats the random draws)"));
        }
        let grid: Vec<(usize, u64)> = axes
            .iter()
            .enumerate()
            .filter_map(|(i, a)| if let Draw::Grid(v) = &a.draw { Some((i, v.len() as u64)) } else { None })
            .collect();
        let mut points: u64 = file.samples.max(1);
        for (_, n) in &grid {
            points = points.saturating_mul(*n);
        }
        if points > MAX_POINTS {
            issues.push(issue("axis", points, format!("at most {MAX_POINTS} points (grid sizes × samples)")));
        }
        if !issues.is_empty() {
            return Err(invalid(issues));
        }
        let mut sweep = Sweep {
            origin: origin.to_string(),
            base,
            base_table,
            axes,
            seed: file.seed,
            seeds: file.seeds,
            samples: file.samples,
            common_random_numbers: file.common_random_numbers,
            controllers,
            grid,
            points,
            hash: 0,
        };
        sweep.hash = sweep.compute_hash();
        Ok(sweep)
    }

    /// Checks one `[[axis]]` entry; pushes its problems and returns it if it is usable.
    fn axis(
        a: &AxisFile,
        p: &str,
        base_table: &toml::Table,
        base: &LoadedScenario,
        seeded: bool,
        issues: &mut Vec<InputIssue>,
    ) -> Option<Axis> {
        let n0 = issues.len();
        let key_strings: Vec<String> = match &a.key {
            toml::Value::String(s) => vec![s.clone()],
            toml::Value::Array(v) if !v.is_empty() && v.iter().all(|x| x.is_str()) => {
                v.iter().map(|x| x.as_str().unwrap_or_default().to_string()).collect()
            }
            other => {
                issues.push(issue(format!("{p}key"), other, "a scenario key such as \"robot.platform_mass\", or an array of them"));
                return None;
            }
        };
        let mut keys = Vec::new();
        for k in &key_strings {
            match KeyPath::parse(k) {
                Ok(kp) => {
                    if kp.starts_with_key("simulation") && matches!(kp.segments().get(1), Some(Seg::Key(s)) if s == "seed") && seeded {
                        issues.push(issue(
                            format!("{p}key"),
                            format!("\"{k}\""),
                            "a key other than simulation.seed when `seeds` is given (seeds derives it)",
                        ));
                    }
                    if kp.starts_with_key("name") {
                        issues.push(issue(format!("{p}key"), format!("\"{k}\""), "a key other than the scenario's name"));
                    }
                    keys.push(kp)
                }
                Err(e) => issues.push(issue(format!("{p}key"), format!("\"{k}\""), format!("a dotted key path: {e}"))),
            }
        }
        let column = a.name.clone().unwrap_or_else(|| key_strings[0].clone());
        if column.is_empty() || column.contains(['\n', '\r']) {
            issues.push(issue(format!("{p}name"), format!("{column:?}"), "a non-empty single-line column name"));
        }
        let reserved = ["index", "replicate", "seed", "controller", "status", "message"];
        if reserved.contains(&column.as_str()) || Metrics::NAMES.contains(&column.as_str()) {
            issues.push(issue(
                format!("{p}name"),
                format!("\"{column}\""),
                "a column name other than the fixed and metric columns (set `name`)",
            ));
        }
        let need = |field: &str, x: Option<f64>, issues: &mut Vec<InputIssue>| -> f64 {
            match x {
                Some(v) if v.is_finite() => v,
                Some(v) => {
                    issues.push(issue(format!("{p}{field}"), v, "a finite number"));
                    f64::NAN
                }
                None => {
                    issues.push(InputIssue {
                        key: format!("{p}{field}"),
                        value: None,
                        expected: format!("`{field}` for this distribution"),
                        line: None,
                    });
                    f64::NAN
                }
            }
        };
        let unused = |fields: &[(&str, bool)], why: &str, issues: &mut Vec<InputIssue>| {
            for (f, present) in fields {
                if *present {
                    issues.push(InputIssue { key: format!("{p}{f}"), value: None, expected: format!("no `{f}` {why}"), line: None });
                }
            }
        };
        let draw = match (&a.values, a.dist.as_deref()) {
            (Some(_), Some(_)) => {
                issues.push(issue(
                    format!("{p}dist"),
                    format!("\"{}\"", a.dist.as_deref().unwrap_or("")),
                    "either `values` (a grid) or `dist` (random), not both",
                ));
                return None;
            }
            (None, None) => {
                issues.push(InputIssue {
                    key: format!("{p}values"),
                    value: None,
                    expected: "`values = [...]` (a grid) or `dist = \"uniform\" | \"normal\" | \"log_uniform\"`".into(),
                    line: None,
                });
                return None;
            }
            (Some(v), None) => {
                if v.is_empty() {
                    issues.push(issue(format!("{p}values"), "[]", "at least one value"));
                }
                unused(
                    &[
                        ("min", a.min.is_some()),
                        ("max", a.max.is_some()),
                        ("mean", a.mean.is_some()),
                        ("std", a.std.is_some()),
                        ("integer", a.integer.is_some()),
                    ],
                    "with `values` (a grid)",
                    issues,
                );
                Draw::Grid(v.clone())
            }
            (None, Some("uniform")) | (None, Some("log_uniform")) => {
                let (lo, hi) = (need("min", a.min, issues), need("max", a.max, issues));
                unused(&[("mean", a.mean.is_some()), ("std", a.std.is_some())], "with this distribution (min/max)", issues);
                if lo.is_finite() && hi.is_finite() && lo >= hi {
                    issues.push(issue(format!("{p}max"), hi, format!("a number > min = {lo}")));
                }
                if a.dist.as_deref() == Some("log_uniform") {
                    if lo.is_finite() && lo <= 0.0 {
                        issues.push(issue(format!("{p}min"), lo, "a number > 0 (log-uniform)"));
                    }
                    Draw::LogUniform { min: lo, max: hi }
                } else {
                    Draw::Uniform { min: lo, max: hi }
                }
            }
            (None, Some("normal")) => {
                let (mean, std) = (need("mean", a.mean, issues), need("std", a.std, issues));
                unused(
                    &[("min", a.min.is_some()), ("max", a.max.is_some())],
                    "with dist = \"normal\" (mean/std; draws outside the valid range become invalid rows)",
                    issues,
                );
                if std.is_finite() && std < 0.0 {
                    issues.push(issue(format!("{p}std"), std, "a number >= 0"));
                } else if mean.is_finite() && std.is_finite() && !(mean.abs() + NORMAL_REACH * std).is_finite() {
                    issues.push(issue(
                        format!("{p}std"),
                        std,
                        format!(
                            "a standard deviation with mean ± {NORMAL_REACH}·std finite (a draw lies within 8.6 std of the mean; \
                             mean = {mean}): these would overflow to inf"
                        ),
                    ));
                }
                Draw::Normal { mean, std }
            }
            (None, Some(other)) => {
                issues.push(issue(format!("{p}dist"), format!("\"{other}\""), "\"uniform\", \"normal\" or \"log_uniform\""));
                return None;
            }
        };
        if issues.len() > n0 {
            return None;
        }
        let integer = a.integer.unwrap_or_else(|| keys.first().and_then(|k| get_value(base_table, k)).is_some_and(|v| v.is_integer()));
        let axis = Axis { keys, column, draw, integer };
        // Structural check: every probe value must fit the schema at every key (a typo in a key
        // or a value of the wrong type is an error in the sweep file, not a column of invalid
        // rows). Value ranges are checked per point.
        let probes: Vec<toml::Value> = match &axis.draw {
            Draw::Grid(v) => v.clone(),
            Draw::Uniform { min, .. } | Draw::LogUniform { min, .. } => vec![axis.value_of(*min)],
            Draw::Normal { mean, .. } => vec![axis.value_of(*mean)],
        };
        for (j, probe) in probes.iter().enumerate() {
            for k in &axis.keys {
                let mut t = base_table.clone();
                if let Err(e) = set_value(&mut t, k, probe.clone()) {
                    issues.push(issue(format!("{p}key"), format!("\"{k}\""), format!("a key of the base scenario ({}): {e}", base.origin)));
                    return None;
                }
                if let Err(e) = scenario::check_table_with(&t, &base.registry) {
                    // A problem without a value is with the key (unknown); else with the value.
                    let what =
                        if matches!(axis.draw, Draw::Grid(_)) && e.value.is_some() { format!("{p}values[{j}]") } else { format!("{p}key") };
                    issues.push(issue(
                        what,
                        format!("{probe} at key \"{k}\""),
                        format!("a key and value the scenario schema accepts (docs/scenarios.md); {}", schema_problem(&e)),
                    ));
                    return None;
                }
            }
        }
        Some(axis)
    }

    /// Number of points.
    pub fn points(&self) -> u64 {
        self.points
    }

    /// Replaces the base scenario — the one every point's scenario is made from — by `base`, an
    /// edit of it that keeps its controllers in order, such as its NN entries' `weights =
    /// "trained"` resolved to a weight file ([`crate::study::resolve_trained`]). The
    /// [`hash`](Self::hash) stays that of the file as written, so shards that resolve the
    /// weights on different machines still merge.
    pub fn set_base(&mut self, base: LoadedScenario) -> Result<(), InputError> {
        self.base_table = scenario_table(&base)?;
        self.base = base;
        Ok(())
    }

    /// Runs per point and controller (`seeds`, or 1).
    pub fn replicates(&self) -> u64 {
        self.seeds.unwrap_or(1)
    }

    /// Output rows per point: replicates × selected controllers.
    pub fn rows_per_point(&self) -> u64 {
        self.replicates() * self.controllers.len() as u64
    }

    /// A 64-bit FNV-1a hash of everything that determines the output (the base scenario with its
    /// defaults, the axes, seeds, samples, controllers, the crate version), as 16 hex digits.
    pub fn hash(&self) -> String {
        format!("{:016x}", self.hash)
    }

    fn compute_hash(&self) -> u64 {
        let mut s = String::new();
        let _ = writeln!(s, "wmr-sweep v{FORMAT_VERSION} wmr {}", env!("CARGO_PKG_VERSION"));
        let _ = writeln!(s, "{}", toml::to_string(&self.base_table).unwrap_or_default());
        for a in &self.axes {
            let _ =
                writeln!(s, "axis {:?} {:?} {:?} {}", a.keys.iter().map(|k| k.as_str()).collect::<Vec<_>>(), a.column, a.draw, a.integer);
        }
        let _ = writeln!(
            s,
            "seed={} seeds={:?} samples={} crn={} controllers={:?}",
            self.seed, self.seeds, self.samples, self.common_random_numbers, self.controllers
        );
        crate::io::fnv1a64(s.as_bytes())
    }
}

impl Axis {
    /// A drawn number as the TOML value this axis sets (rounded for integer axes).
    pub fn value_of(&self, x: f64) -> toml::Value {
        if self.integer {
            toml::Value::Integer(x.round().clamp(i64::MIN as f64, i64::MAX as f64) as i64)
        } else {
            toml::Value::Float(x)
        }
    }
}

/// Words for the keys of sweep files (`docs/sweeps.md`).
pub const SWEEP_WORDS: &[(&str, &str)] = &[
    ("base", "a built-in scenario name, a scenario file path, or a [base] table"),
    ("name", "a string"),
    ("description", "a string"),
    ("seed", "a whole number >= 0"),
    ("seeds", "a whole number in 1..=1000000"),
    ("samples", "a whole number >= 1"),
    ("common_random_numbers", "true or false"),
    ("controllers", "a list of controller names (strings)"),
    ("controllers[*]", "a controller name (a string)"),
    ("axis", "an array of [[axis]] tables"),
    ("axis[*]", "an [[axis]] table"),
    ("axis[*].key", "a scenario key (a string such as \"robot.platform_mass\") or a list of them"),
    ("axis[*].name", "a string (the column name)"),
    ("axis[*].values", "a list of values"),
    ("axis[*].dist", "\"uniform\", \"normal\" or \"log_uniform\""),
    ("axis[*].min", "a number"),
    ("axis[*].max", "a number"),
    ("axis[*].mean", "a number"),
    ("axis[*].std", "a number"),
    ("axis[*].integer", "true or false"),
];

/// [`Words`](crate::diag::Words) of sweep files.
pub fn sweep_words(key: &str) -> Option<&'static str> {
    diag::table_words(SWEEP_WORDS, key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn examples_parse_and_their_first_point_is_valid() {
        for (name, _) in EXAMPLES {
            let s = Sweep::load_any(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(s.points() > 1, "{name}");
            s.scenario(0).unwrap_or_else(|e| panic!("{name} point 0: {e}"));
            s.scenario(s.points() - 1).unwrap_or_else(|e| panic!("{name} last point: {e}"));
        }
    }
}
