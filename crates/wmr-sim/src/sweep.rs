//! Parameter sweeps: a base scenario, axes over any scenario key (grids and random draws), a
//! number of seeds; runs in parallel, one CSV row per run, streamed to disk; resumable and
//! shardable (a Slurm array or a Kubernetes indexed Job runs one shard per task).
//!
//! The file format, the output columns, resume, shards and merge are documented in
//! `docs/sweeps.md`; this page is the reference of the API.
//!
//! **Points.** Grid axes (`values = [...]`) combine as a Cartesian product in file order, the
//! last grid axis varying fastest; each product cell is repeated `samples` times, and every
//! random axis (`dist = ...`) is drawn once per point. Point `i` is cell `i / samples`, sample
//! `i % samples`, and its random draws come from `SplitMix64::for_stream(seed, i)` (or
//! `for_stream(seed, sample)` with `common_random_numbers`), axis by axis in file order: a
//! point's parameters depend only on its index, never on the thread or shard that runs it.
//!
//! **Runs.** Each point is run `seeds` times (replicates; 1 if `seeds` is absent) for every
//! selected controller. With `seeds = N`, replicate `r` of point `i` runs with
//! `simulation.seed = for_stream(!seed, i·N + r).next_u64() >> 1` (63 bits, so it can be written
//! back into a TOML scenario); without `seeds` the base scenario's `simulation.seed` is kept.
//!
//! **Application.** A point is applied by editing the base scenario's TOML table (the base with
//! every default filled in and its controllers listed explicitly) by key path ([`crate::edit`])
//! and re-parsing it with [`scenario::parse`], so every value is validated exactly as in a
//! scenario file; a point that fails validation is recorded as `invalid` rows with the message,
//! never an abort.
//!
//! **Output.** Points are processed in chunks on a local rayon pool; each chunk's rows are
//! written in index order and flushed, so memory is bounded by the chunk (not by the number of
//! runs) and the file is byte-identical whatever the number of threads. The file lives under
//! `NAME.partial` until complete; rerunning the same sweep resumes from it.

use crate::diag::{self, Document, Seg};
use crate::edit::{get_value, load_relative, overlap_issues, parse_table, scenario_table, schema_problem, set_value, KeyPath};
use crate::error::{InputError, InputIssue};
use crate::metrics::{Metrics, METRICS_COUNT};
use crate::run::RunStatus;
use crate::runner::{Prepared, RunOptions};
use crate::scenario::{self, LoadedScenario};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{self, BufRead, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use wmr_core::rng::SplitMix64;

/// Version of the runs-file layout, written in its first line.
pub const FORMAT_VERSION: u32 = 1;

/// Built-in example sweeps (`crates/wmr-sim/sweeps/`), embedded in the binary: `(name, TOML)`.
pub const EXAMPLES: &[(&str, &str)] = &[
    ("payload_mc", include_str!("../sweeps/payload_mc.toml")),
    ("ct_gain_grid", include_str!("../sweeps/ct_gain_grid.toml")),
    ("nn_width", include_str!("../sweeps/nn_width.toml")),
];

/// Default number of points per chunk (rows of a chunk are held in memory, then written).
pub const DEFAULT_CHUNK: usize = 64;

/// Largest number of points a sweep may have.
pub const MAX_POINTS: u64 = 1 << 40;

// ---------------------------------------------------------------------------------------------
// The sweep file
// ---------------------------------------------------------------------------------------------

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
    base_table: toml::Table,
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
    grid: Vec<(usize, u64)>,
    points: u64,
    hash: u64,
}

fn issue(key: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> InputIssue {
    InputIssue::new(key, value, expected)
}

impl Sweep {
    /// Reads and checks a sweep file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = crate::io::read_text(path).map_err(|e| InputError::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse(&text, &path.display().to_string(), &dir)
    }

    /// Loads a sweep named on the command line: an existing file path (or one ending in
    /// `.toml`), else the name of a built-in example ([`EXAMPLES`]).
    pub fn load_any(arg: &str) -> Result<Self, InputError> {
        let p = Path::new(arg);
        if p.exists() || arg.ends_with(".toml") {
            return Self::load(p);
        }
        match EXAMPLES.iter().find(|(n, _)| *n == arg) {
            Some((n, text)) => Self::parse(text, &format!("builtin:{n}"), Path::new(".")),
            None => {
                let names: Vec<&str> = EXAMPLES.iter().map(|(n, _)| *n).collect();
                Err(InputError::one(
                    arg,
                    InputIssue {
                        key: String::new(),
                        value: None,
                        expected: format!("a sweep file or a built-in example sweep name ({})", names.join(", ")),
                        line: None,
                    },
                ))
            }
        }
    }

    /// Parses and checks sweep text; `origin` names it in messages and `dir` anchors a relative
    /// `base` path. Every problem is reported, with the key, the value and what was expected.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Self, InputError> {
        let doc = Document::parse(text).map_err(|i| InputError::one(origin, i))?;
        let file: SweepFile =
            doc.deserialize(diag::sweep_words).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })?;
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
                load_relative(s, dir)?
            }
            // An inline `[base]`: its problems and warnings are located in this file.
            toml::Value::Table(t) => {
                let mut base = parse_table(t, &format!("{origin} [base]"), dir).map_err(|e| match e {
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
                if let Err(e) = scenario::check_table(&t) {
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

    /// The first line of every runs file of this sweep (without newline), e.g.
    /// `# wmr-sweep v1 hash=0123456789abcdef points=120 rows_per_point=6 shard=0/1`.
    pub fn provenance(&self, shard: Shard) -> String {
        format!(
            "# wmr-sweep v{FORMAT_VERSION} hash={} points={} rows_per_point={} shard={shard}",
            self.hash(),
            self.points,
            self.rows_per_point()
        )
    }

    /// The CSV header of the runs file (without newline):
    /// `index,replicate,seed,controller,<axis columns>,status,<metrics>,message`.
    pub fn header(&self) -> String {
        let mut h = String::from("index,replicate,seed,controller");
        for a in &self.axes {
            h.push(',');
            h.push_str(&csv_field(&a.column));
        }
        h.push_str(",status,");
        h.push_str(Metrics::CSV_HEADER);
        h.push_str(",message");
        h
    }

    /// The parameters of point `i` (`i < points()`): one value per axis.
    pub fn point(&self, i: u64) -> Vec<toml::Value> {
        let cell = i / self.samples;
        let sample = i % self.samples;
        let mut coords = vec![0u64; self.axes.len()];
        let mut rem = cell;
        for &(a, n) in self.grid.iter().rev() {
            coords[a] = rem % n;
            rem /= n;
        }
        let mut rng = SplitMix64::for_stream(self.seed, if self.common_random_numbers { sample } else { i });
        self.axes
            .iter()
            .enumerate()
            .map(|(j, a)| match &a.draw {
                Draw::Grid(v) => v[coords[j] as usize].clone(),
                Draw::Uniform { min, max } => a.value_of(uniform_between(&mut rng, *min, *max)),
                Draw::Normal { mean, std } => a.value_of(mean + std * rng.normal()),
                Draw::LogUniform { min, max } => a.value_of(uniform_between(&mut rng, min.ln(), max.ln()).exp().clamp(*min, *max)),
            })
            .collect()
    }

    /// Estimated work of the runs of `shard` ([`crate::work`]): `(runs, plant steps a run)`,
    /// runs = the shard's points × replicates × selected controllers. Plant steps a run are the
    /// base's ticks × plant steps per tick or, when an axis sets `simulation.duration` or
    /// `simulation.plant_step`, about `E[duration] · E[1/plant_step]` over the axis' values
    /// (the mean over a grid's values, or over a distribution).
    pub fn work_estimate(&self, shard: Shard) -> (u64, u64) {
        let runs = shard.len(self.points).saturating_mul(self.rows_per_point());
        let sim = &self.base.scenario.simulation;
        let base_steps = sim.ticks().saturating_mul(sim.substeps().unwrap_or(1));
        let is = |k: &KeyPath, name: &str| k.segments() == [Seg::Key("simulation".into()), Seg::Key(name.into())];
        let mean_of = |name: &str, f: &dyn Fn(f64) -> f64, dist_mean: &dyn Fn(&Draw) -> Option<f64>| -> Option<f64> {
            let a = self.axes.iter().find(|a| a.keys.iter().any(|k| is(k, name)))?;
            match &a.draw {
                Draw::Grid(v) => {
                    let xs: Vec<f64> =
                        v.iter().filter_map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64))).filter(|x| *x > 0.0).collect();
                    (!xs.is_empty()).then(|| xs.iter().map(|&x| f(x)).sum::<f64>() / xs.len() as f64)
                }
                d => dist_mean(d),
            }
        };
        // E[duration] and E[1/plant_step] of the distributions (only positive values run).
        let duration = mean_of("duration", &|x| x, &|d| match *d {
            Draw::Uniform { min, max } => Some(0.5 * (min.max(0.0) + max.max(0.0))),
            Draw::LogUniform { min, max } => Some((max - min) / (max / min).ln()),
            Draw::Normal { mean, .. } => Some(mean.max(0.0)),
            Draw::Grid(_) => None,
        });
        let rate = mean_of("plant_step", &|x| 1.0 / x, &|d| match *d {
            Draw::Uniform { min, max } if min > 0.0 => Some((max / min).ln() / (max - min)),
            Draw::LogUniform { min, max } => Some((1.0 / min - 1.0 / max) / (max / min).ln()),
            Draw::Normal { mean, .. } if mean > 0.0 => Some(1.0 / mean),
            _ => None,
        });
        let steps = if duration.is_none() && rate.is_none() {
            base_steps
        } else {
            let e = duration.unwrap_or(sim.duration) * rate.unwrap_or(1.0 / sim.plant_step);
            if e.is_finite() {
                e.round().max(0.0) as u64
            } else {
                u64::MAX
            }
        };
        (runs, steps)
    }

    /// Refuses a shard whose [`work_estimate`](Self::work_estimate) is more than
    /// [`crate::work::MAX_PLANT_STEPS`] plant steps, unless `allow` (`--allow-long`).
    pub fn check_work(&self, shard: Shard, what: &str, allow: bool) -> Result<(), crate::work::TooMuchWork> {
        let (runs, steps) = self.work_estimate(shard);
        crate::work::check_plant_steps(
            what,
            runs.saturating_mul(steps),
            &format!(
                "{} points × {} replicates × {} controllers = {runs} runs × about {steps} plant steps a run",
                shard.len(self.points),
                self.replicates(),
                self.controllers.len()
            ),
            "make the sweep smaller (fewer points, seeds or controllers, shorter runs), or split it with --shard I/N",
            allow,
        )
    }

    /// The simulation seed of replicate `r` of point `i` (`None`: the base scenario's own).
    pub fn run_seed(&self, i: u64, r: u64) -> Option<u64> {
        let n = self.seeds?;
        let stream = if self.common_random_numbers { i % self.samples } else { i };
        Some(SplitMix64::for_stream(!self.seed, stream.wrapping_mul(n).wrapping_add(r)).next_u64() >> 1)
    }

    /// The scenario of point `i`, validated (an error is the reason the point is invalid).
    pub fn scenario(&self, i: u64) -> Result<LoadedScenario, InputError> {
        let mut t = self.base_table.clone();
        for (a, v) in self.axes.iter().zip(self.point(i)) {
            for k in &a.keys {
                set_value(&mut t, k, v.clone()).map_err(|e| {
                    InputError::one(
                        format!("{} point {i}", self.origin),
                        InputIssue { key: k.to_string(), value: Some(v.to_string()), expected: e, line: None },
                    )
                })?;
            }
        }
        parse_table(&t, &format!("{} point {i}", self.origin), &self.base.base_dir)
    }

    /// Runs every replicate and selected controller of point `i`.
    pub fn run_point(&self, i: u64) -> PointResult {
        let params = self.point(i);
        let scenario = self.scenario(i);
        let mut rows = Vec::with_capacity(self.rows_per_point() as usize);
        for r in 0..self.replicates() {
            let seed = self.run_seed(i, r);
            let prepared = scenario.as_ref().map_err(|e| e.to_string()).and_then(|s| {
                let mut s = s.clone();
                if let Some(seed) = seed {
                    s.scenario.simulation.seed = seed;
                }
                Prepared::new(s).map_err(|e| e.to_string())
            });
            let seed_used = seed.unwrap_or(self.base.scenario.simulation.seed);
            match prepared {
                Err(msg) => {
                    for (_, name) in &self.controllers {
                        rows.push(RunRow {
                            replicate: r,
                            seed: seed_used,
                            controller: name.clone(),
                            status: RowStatus::Invalid,
                            metrics: None,
                            message: one_line(&msg),
                        });
                    }
                }
                Ok(p) => {
                    let seed_used = p.loaded.scenario.simulation.seed;
                    for (c, base_name) in &self.controllers {
                        let name = p.controllers.get(*c).map_or(base_name.clone(), |(s, _)| s.name().to_string());
                        let row = match p.controllers.get(*c).map(|_| p.run(*c, &RunOptions::default())) {
                            Some(Ok(rec)) => {
                                let (status, message) = match &rec.status {
                                    RunStatus::Completed => (RowStatus::Completed, String::new()),
                                    d @ RunStatus::Diverged { .. } => (RowStatus::Diverged, d.to_string()),
                                };
                                RunRow { replicate: r, seed: seed_used, controller: name, status, metrics: Some(rec.metrics), message }
                            }
                            Some(Err(e)) => RunRow {
                                replicate: r,
                                seed: seed_used,
                                controller: name,
                                status: RowStatus::Invalid,
                                metrics: None,
                                message: one_line(&e.to_string()),
                            },
                            None => RunRow {
                                replicate: r,
                                seed: seed_used,
                                controller: name,
                                status: RowStatus::Invalid,
                                metrics: None,
                                message: format!("the point's scenario has no controller {c}"),
                            },
                        };
                        rows.push(row);
                    }
                }
            }
        }
        PointResult { index: i, params, rows }
    }

    /// The CSV lines of a point's rows (each ending with `\n`).
    pub fn format_point(&self, p: &PointResult) -> String {
        let mut params = String::new();
        for v in &p.params {
            params.push(',');
            params.push_str(&csv_field(&value_text(v)));
        }
        let mut s = String::new();
        for r in &p.rows {
            let _ = write!(s, "{},{},{},{}{params},{}", p.index, r.replicate, r.seed, csv_field(&r.controller), r.status.label());
            match &r.metrics {
                Some(m) => {
                    for (_, v) in m.fields() {
                        s.push(',');
                        if let Some(x) = v {
                            let _ = write!(s, "{x}");
                        }
                    }
                }
                None => s.push_str(&",".repeat(METRICS_COUNT)),
            }
            s.push(',');
            s.push_str(&csv_field(&r.message));
            s.push('\n');
        }
        s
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

/// A draw uniform in `[lo, hi]` (finite bounds, `lo ≤ hi`), always finite and inside the
/// bounds: `lo + (hi − lo)·u` when the width is finite (the draws of every earlier version),
/// else `lo·(1 − u) + hi·u`, which cannot overflow (`hi − lo` does for bounds near ±f64::MAX);
/// rounding is clamped back into `[lo, hi]`.
fn uniform_between(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    let u = rng.uniform();
    let w = hi - lo;
    let x = if w.is_finite() { lo + w * u } else { lo * (1.0 - u) + hi * u };
    x.clamp(lo, hi)
}

/// Largest |z| a Box–Muller draw ([`SplitMix64::normal`]) can reach: `√(−2 ln 2⁻⁵³) ≈ 8.57`,
/// rounded up. A normal axis is accepted only when `mean ± NORMAL_REACH·std` is finite.
pub const NORMAL_REACH: f64 = 9.0;

fn one_line(s: &str) -> String {
    s.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// A parameter value as written in the runs file: numbers in shortest round-trip form, strings
/// as they are, anything else as inline TOML.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

pub use crate::io::{csv_field, split_csv_line};

/// How a run of a sweep ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RowStatus {
    /// All ticks ran.
    Completed,
    /// The run diverged (the message says when and why); metrics cover the rows up to it.
    Diverged,
    /// The point's scenario is invalid (the message says why); no metrics.
    Invalid,
}

impl RowStatus {
    /// `completed`, `diverged` or `invalid`.
    pub fn label(&self) -> &'static str {
        match self {
            RowStatus::Completed => "completed",
            RowStatus::Diverged => "diverged",
            RowStatus::Invalid => "invalid",
        }
    }

    /// Parses a label.
    pub fn from_label(s: &str) -> Option<Self> {
        match s {
            "completed" => Some(RowStatus::Completed),
            "diverged" => Some(RowStatus::Diverged),
            "invalid" => Some(RowStatus::Invalid),
            _ => None,
        }
    }
}

/// One run of a sweep point.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Replicate number, 0-based.
    pub replicate: u64,
    /// The `simulation.seed` it ran with.
    pub seed: u64,
    /// Controller (run) name.
    pub controller: String,
    /// How it ended.
    pub status: RowStatus,
    /// Its metrics (`None` for invalid points).
    pub metrics: Option<Metrics>,
    /// Why it diverged or is invalid; empty when completed.
    pub message: String,
}

/// Every run of one point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// Point index.
    pub index: u64,
    /// The value of each axis.
    pub params: Vec<toml::Value>,
    /// Rows in output order (replicate-major, then controllers).
    pub rows: Vec<RunRow>,
}

// ---------------------------------------------------------------------------------------------
// Shards, running to a file, resume, merge
// ---------------------------------------------------------------------------------------------

/// A share of a sweep's points: those with `index % count == index_of_shard`. 0-based, like
/// `SLURM_ARRAY_TASK_ID` (with `--array=0-(N-1)`) and Kubernetes' `JOB_COMPLETION_INDEX`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0 ≤ index < count`.
    pub index: u64,
    /// Number of shards (≥ 1).
    pub count: u64,
}

impl Shard {
    /// The whole sweep (shard 0 of 1).
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (0-based `I < N`).
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected I/N with 0 <= I < N (0-based, e.g. 0/4 … 3/4)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n) = (i.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if n == 0 || i >= n {
            return Err(bad());
        }
        Ok(Shard { index: i, count: n })
    }

    /// Number of points of a `points`-point sweep in this shard.
    pub fn len(&self, points: u64) -> u64 {
        if points > self.index {
            (points - self.index).div_ceil(self.count)
        } else {
            0
        }
    }

    /// Whether the shard has no points.
    pub fn is_empty(&self, points: u64) -> bool {
        self.len(points) == 0
    }

    /// The sweep index of this shard's `k`-th point.
    pub fn point(&self, k: u64) -> u64 {
        self.index + k * self.count
    }

    /// File name of this shard's runs: `runs.csv` for the whole sweep, else
    /// `runs.shard-I-of-N.csv`.
    pub fn file_name(&self) -> String {
        if *self == Shard::ALL {
            "runs.csv".into()
        } else {
            format!("runs.shard-{}-of-{}.csv", self.index, self.count)
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// How to run a sweep.
#[derive(Clone, Copy, Debug)]
pub struct RunConfig {
    /// Which points.
    pub shard: Shard,
    /// Worker threads (0: rayon's default, `RAYON_NUM_THREADS` or the number of cores).
    pub threads: usize,
    /// Points per chunk (rows of a chunk are held in memory, then written and flushed).
    pub chunk: usize,
    /// Discard an existing partial or complete file and start over.
    pub restart: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self { shard: Shard::ALL, threads: 0, chunk: DEFAULT_CHUNK, restart: false }
    }
}

/// What [`run_to_file`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// The complete runs file.
    pub path: PathBuf,
    /// Points in this shard.
    pub points: u64,
    /// Points already done before this call (resumed from the partial file, or all of them if
    /// the file was already complete).
    pub already_done: u64,
    /// Whether the file was already complete (nothing ran).
    pub was_complete: bool,
}

/// Errors of a sweep that has started: output, or a partial file that does not belong to it.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// An existing file cannot be continued.
    #[error("{}: {reason}", path.display())]
    Conflict {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

fn io_err(path: &Path) -> impl Fn(io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.to_path_buf(), source }
}

/// The partial file of a runs file: `NAME.partial` beside it.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(".partial");
    PathBuf::from(s)
}

/// Opens a runs file for reading (a regular file; lines capped at [`crate::io::MAX_LINE_BYTES`],
/// no cap on the total: runs files are streamed).
fn open_runs(path: &Path) -> io::Result<crate::io::InputReader> {
    crate::io::open_input(path, u64::MAX, crate::io::MAX_LINE_BYTES)
}

/// Reads the first line (without newline) of a file, if it has a complete one.
fn first_line(path: &Path) -> io::Result<Option<String>> {
    let mut r = open_runs(path)?;
    let mut l = String::new();
    r.read_line(&mut l)?;
    Ok(l.strip_suffix('\n').map(str::to_string))
}

/// Runs a shard of a sweep into `path` (a file in an existing folder), streaming rows in index
/// order, resuming from `path.partial` if it exists, and renaming it to `path` when complete.
///
/// - `path` exists and was written by this sweep and shard: nothing runs (`was_complete`).
/// - `path` or its partial file belongs to another sweep definition: [`SweepError::Conflict`]
///   (use `restart` to start over).
/// - A partial file of this sweep: its complete points are kept (a trailing partial point or
///   line is discarded) and the run continues from the first missing point.
///
/// `progress(done, total)` is called (from the worker threads) after every point with the
/// number of the shard's points computed so far.
pub fn run_to_file(sweep: &Sweep, path: &Path, cfg: &RunConfig, progress: &(dyn Fn(u64, u64) + Sync)) -> Result<RunReport, SweepError> {
    let shard = cfg.shard;
    let total = shard.len(sweep.points());
    let prov = sweep.provenance(shard);
    let header = sweep.header();
    let partial = partial_path(path);
    if cfg.restart {
        for p in [path, partial.as_path()] {
            match fs::remove_file(p) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(p)(e)),
            }
        }
    }
    // Neither file is ever written through a symbolic link (a planted link would send rows
    // outside the output folder, and leave `path` a link).
    for p in [path, partial.as_path()] {
        crate::io::check_destination(p).map_err(io_err(p))?;
    }
    let complete = || -> Result<Option<RunReport>, SweepError> {
        if !path.exists() {
            return Ok(None);
        }
        let first = first_line(path).map_err(io_err(path))?;
        if first.as_deref() == Some(prov.as_str()) {
            return Ok(Some(RunReport { path: path.to_path_buf(), points: total, already_done: total, was_complete: true }));
        }
        Err(SweepError::Conflict {
            path: path.to_path_buf(),
            reason: format!(
                "exists and was not written by this sweep and shard (its first line is {:?}, this sweep's is {prov:?}); remove it or use --force to run again",
                first.unwrap_or_default()
            ),
        })
    };
    if let Some(done) = complete()? {
        return Ok(done);
    }
    let rpp = sweep.rows_per_point();
    // The partial file is opened without following links (or created exclusively), and locked
    // for the whole run: a second process on the same shard and folder stops with a message.
    let (mut file, created) = match crate::io::open_existing_rw(&partial) {
        Ok(f) => (f, false),
        Err(e) if e.kind() == io::ErrorKind::NotFound => (crate::io::create_new(&partial).map_err(io_err(&partial))?, true),
        Err(e) => return Err(io_err(&partial)(e)),
    };
    if !crate::io::FileLock::try_on(&file).map_err(io_err(&partial))? {
        return Err(SweepError::Conflict {
            path: partial.clone(),
            reason: "is being written by another wmr process running this shard into this folder; wait for it to finish".into(),
        });
    }
    // Another process may have finished the shard between the check above and the lock.
    if let Some(done) = complete()? {
        if created {
            let _ = fs::remove_file(&partial);
        }
        return Ok(done);
    }
    let done = if created { None } else { resume(&mut file, &partial, &prov, &header, shard, rpp)? };
    let done = match done {
        Some(d) => d,
        None => {
            file.set_len(0).map_err(io_err(&partial))?;
            file.seek(SeekFrom::Start(0)).map_err(io_err(&partial))?;
            writeln!(file, "{prov}\n{header}").map_err(io_err(&partial))?;
            0
        }
    };
    let mut w = BufWriter::with_capacity(1 << 16, file);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| SweepError::Io { path: partial.clone(), source: io::Error::other(e) })?;
    let chunk = cfg.chunk.max(1) as u64;
    progress(done, total);
    let finished = std::sync::atomic::AtomicU64::new(done);
    let mut k = done;
    while k < total {
        let end = (k + chunk).min(total);
        let texts: Vec<String> = pool.install(|| {
            (k..end)
                .into_par_iter()
                .map(|j| {
                    let text = sweep.format_point(&sweep.run_point(shard.point(j)));
                    progress(finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
                    text
                })
                .collect()
        });
        for t in &texts {
            w.write_all(t.as_bytes()).map_err(io_err(&partial))?;
        }
        w.flush().map_err(io_err(&partial))?;
        k = end;
    }
    let f = w.into_inner().map_err(|e| io_err(&partial)(e.into_error()))?;
    f.sync_all().map_err(io_err(&partial))?;
    crate::io::check_destination(path).map_err(io_err(path))?;
    fs::rename(&partial, path).map_err(io_err(path))?;
    drop(f); // releases the lock, after the rename
    Ok(RunReport { path: path.to_path_buf(), points: total, already_done: done, was_complete: false })
}

/// Positions an open partial file for appending after its last complete point and returns the
/// number of complete points; `None` if it is too short to hold even the header (it is then
/// rewritten). A trailing partial point or line is cut off.
fn resume(file: &mut File, partial: &Path, prov: &str, header: &str, shard: Shard, rpp: u64) -> Result<Option<u64>, SweepError> {
    let mut r = crate::io::InputReader::new(&*file, u64::MAX, crate::io::MAX_LINE_BYTES);
    let mut line = String::new();
    let mut offset: u64 = 0;
    let read = |r: &mut crate::io::InputReader<&File>, line: &mut String| -> Result<usize, SweepError> {
        line.clear();
        r.read_line(line).map_err(io_err(partial))
    };
    // Provenance and header.
    for expected in [prov, header] {
        let n = read(&mut r, &mut line)?;
        if !line.ends_with('\n') {
            return Ok(None); // killed before the header was complete: start over
        }
        if line.trim_end_matches('\n') != expected {
            return Err(SweepError::Conflict {
                path: partial.to_path_buf(),
                reason: format!(
                    "is a partial run of another sweep definition or shard (its line {:?} differs from this sweep's {expected:?}); remove it or use --force to start over",
                    line.trim_end()
                ),
            });
        }
        offset += n as u64;
    }
    let mut keep = offset;
    let mut done = 0u64;
    let mut in_point = 0u64;
    loop {
        let n = read(&mut r, &mut line)?;
        if n == 0 || !line.ends_with('\n') {
            break;
        }
        let idx = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
        if idx != Some(shard.point(done)) {
            return Err(SweepError::Conflict {
                path: partial.to_path_buf(),
                reason: format!(
                    "row {} has index {:?}, expected {}: the file is damaged; remove it or use --force",
                    done * rpp + in_point + 1,
                    idx,
                    shard.point(done)
                ),
            });
        }
        offset += n as u64;
        in_point += 1;
        if in_point == rpp {
            done += 1;
            in_point = 0;
            keep = offset;
        }
    }
    drop(r);
    file.set_len(keep).map_err(io_err(partial))?;
    file.seek(SeekFrom::Start(keep)).map_err(io_err(partial))?;
    Ok(Some(done))
}

/// The parsed first line of a runs file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    /// Sweep hash.
    pub hash: String,
    /// Points of the whole sweep.
    pub points: u64,
    /// Rows per point.
    pub rows_per_point: u64,
    /// Which shard the file holds.
    pub shard: Shard,
}

impl Provenance {
    /// Parses a provenance line as written by [`Sweep::provenance`].
    pub fn parse(line: &str) -> Option<Self> {
        let rest = line.strip_prefix(&format!("# wmr-sweep v{FORMAT_VERSION} "))?;
        let mut hash = None;
        let (mut points, mut rpp, mut shard) = (None, None, None);
        for kv in rest.split_whitespace() {
            let (k, v) = kv.split_once('=')?;
            match k {
                "hash" => hash = Some(v.to_string()),
                "points" => points = v.parse().ok(),
                "rows_per_point" => rpp = v.parse().ok(),
                "shard" => shard = Shard::parse(v).ok(),
                _ => return None,
            }
        }
        Some(Self { hash: hash?, points: points?, rows_per_point: rpp?, shard: shard? })
    }

    /// The line (without newline).
    pub fn line(&self) -> String {
        format!(
            "# wmr-sweep v{FORMAT_VERSION} hash={} points={} rows_per_point={} shard={}",
            self.hash, self.points, self.rows_per_point, self.shard
        )
    }
}

/// Merges complete shard files into `out`, in the order (and bytes) the unsharded sweep would
/// have written: every shard `0..N` exactly once, all from the same sweep. Written atomically.
pub fn merge(out: &Path, shards: &[PathBuf]) -> Result<(), SweepError> {
    let conflict = |p: &Path, reason: String| SweepError::Conflict { path: p.to_path_buf(), reason };
    if shards.is_empty() {
        return Err(conflict(out, "no shard files to merge".into()));
    }
    let mut readers: Vec<Option<(PathBuf, crate::io::InputReader)>> = Vec::new();
    let mut first: Option<(Provenance, String)> = None;
    for p in shards {
        if p.as_os_str().to_string_lossy().ends_with(".partial") {
            return Err(conflict(p, "is an unfinished shard (.partial): run that shard again to complete it".into()));
        }
        let mut r = open_runs(p).map_err(io_err(p))?;
        let mut l1 = String::new();
        let mut l2 = String::new();
        r.read_line(&mut l1).map_err(io_err(p))?;
        r.read_line(&mut l2).map_err(io_err(p))?;
        let prov = Provenance::parse(l1.trim_end())
            .ok_or_else(|| conflict(p, format!("first line {:?} is not a wmr sweep runs-file line", l1.trim_end())))?;
        match &first {
            None => {
                if prov.shard.count > shards.len() as u64 {
                    return Err(conflict(
                        p,
                        format!(
                            "is shard {} of {}, but only {} shard files were given (give every shard file)",
                            prov.shard.index,
                            prov.shard.count,
                            shards.len()
                        ),
                    ));
                }
                readers = (0..prov.shard.count).map(|_| None).collect();
                first = Some((prov.clone(), l2.clone()));
            }
            Some((f, h)) => {
                if f.hash != prov.hash
                    || f.points != prov.points
                    || f.rows_per_point != prov.rows_per_point
                    || f.shard.count != prov.shard.count
                {
                    return Err(conflict(
                        p,
                        format!("belongs to another sweep or shard count ({}) than {} ({})", prov.line(), shards[0].display(), f.line()),
                    ));
                }
                if *h != l2 {
                    return Err(conflict(p, "has another CSV header than the first shard".into()));
                }
            }
        }
        let slot = &mut readers[prov.shard.index as usize];
        if slot.is_some() {
            return Err(conflict(p, format!("shard {} is given twice", prov.shard)));
        }
        *slot = Some((p.clone(), r));
    }
    let (prov, header) = first.expect("at least one shard");
    if let Some(missing) = readers.iter().position(Option::is_none) {
        return Err(conflict(out, format!("shard {missing}/{} is missing (give every shard file)", prov.shard.count)));
    }
    let mut readers: Vec<(PathBuf, crate::io::InputReader)> = readers.into_iter().flatten().collect();
    let mut f = crate::io::AtomicFile::create(out).map_err(io_err(out))?;
    let whole = Provenance { shard: Shard::ALL, ..prov.clone() };
    write!(f, "{}\n{header}", whole.line()).map_err(io_err(out))?;
    let n = prov.shard.count;
    let mut line = String::new();
    for i in 0..prov.points {
        let (p, r) = &mut readers[(i % n) as usize];
        for _ in 0..prov.rows_per_point {
            line.clear();
            let got = r.read_line(&mut line).map_err(io_err(p))?;
            let idx = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
            if got == 0 || !line.ends_with('\n') || idx != Some(i) {
                return Err(conflict(p, format!("is incomplete or damaged: expected a row of point {i}")));
            }
            f.write_all(line.as_bytes()).map_err(io_err(out))?;
        }
    }
    for (p, r) in &mut readers {
        let mut rest = Vec::new();
        r.read_to_end(&mut rest).map_err(io_err(p))?;
        if !rest.is_empty() {
            return Err(conflict(p, "has rows beyond its share of the sweep".into()));
        }
    }
    f.commit().map_err(io_err(out))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Summary
// ---------------------------------------------------------------------------------------------

/// Statistics of one metric of one controller over its completed runs (non-finite and empty
/// values left out).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stat {
    /// Number of values.
    pub n: u64,
    /// Mean.
    pub mean: f64,
    /// Median (p50).
    pub median: f64,
    /// 5th percentile.
    pub p5: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stat {
    /// Statistics of `v` (sorted in place). Percentiles interpolate linearly between order
    /// statistics (Hyndman & Fan 1996 definition 7, numpy's default): `q(p) = x[⌊h⌋] + (h −
    /// ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋])`, `h = (n − 1) p`. NaN for an empty set.
    pub fn of(v: &mut [f64]) -> Self {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let q = |p: f64| {
            if n == 0 {
                return f64::NAN;
            }
            let h = (n - 1) as f64 * p;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            v[lo] + (h - lo as f64) * (v[hi] - v[lo])
        };
        let mean = if n == 0 { f64::NAN } else { v.iter().sum::<f64>() / n as f64 };
        Stat { n: n as u64, mean, median: q(0.5), p5: q(0.05), p95: q(0.95) }
    }
}

/// The summary of one controller.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ControllerSummary {
    /// Controller (run) name.
    pub controller: String,
    /// Completed runs.
    pub completed: u64,
    /// Diverged runs.
    pub diverged: u64,
    /// Invalid runs.
    pub invalid: u64,
    /// Per metric (in [`Metrics::NAMES`] order): statistics over the completed runs.
    pub metrics: Vec<(String, Stat)>,
}

/// The summary of a runs file: per controller, counts and statistics of every metric.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Sweep hash (from the runs file).
    pub sweep_hash: String,
    /// Controllers in order of first appearance.
    pub controllers: Vec<ControllerSummary>,
}

/// Memory the summary may use for metric values at once; larger files take several passes.
const SUMMARY_BUDGET_BYTES: u64 = 64 << 20;

/// Summarises a runs file (complete or merged). Exact percentiles need the values, so metric
/// columns are read in as many passes over the file as keep them under 64 MiB at once.
pub fn summarize(path: &Path) -> Result<Summary, SweepError> {
    let open = || open_runs(path).map_err(io_err(path));
    let bad = |reason: String| SweepError::Conflict { path: path.to_path_buf(), reason };
    let mut r = open()?;
    let (mut l1, mut l2) = (String::new(), String::new());
    r.read_line(&mut l1).map_err(io_err(path))?;
    r.read_line(&mut l2).map_err(io_err(path))?;
    let prov = Provenance::parse(l1.trim_end()).ok_or_else(|| bad("is not a wmr sweep runs file".into()))?;
    let header = split_csv_line(l2.trim_end_matches('\n'));
    let col = |name: &str| header.iter().position(|h| h == name).ok_or_else(|| bad(format!("has no `{name}` column")));
    let (c_ctrl, c_status) = (col("controller")?, col("status")?);
    let c_metrics: Vec<usize> = Metrics::NAMES.iter().map(|n| col(n)).collect::<Result<_, _>>()?;
    // Pass 0: counts.
    let mut order: Vec<String> = Vec::new();
    let mut counts: Vec<[u64; 3]> = Vec::new();
    let mut line = String::new();
    let mut completed_rows = 0u64;
    loop {
        line.clear();
        if r.read_line(&mut line).map_err(io_err(path))? == 0 {
            break;
        }
        let f = split_csv_line(line.trim_end_matches('\n'));
        let (Some(c), Some(s)) = (f.get(c_ctrl), f.get(c_status).and_then(|s| RowStatus::from_label(s))) else {
            return Err(bad(format!("has a malformed row: {}", line.trim_end())));
        };
        let k = match order.iter().position(|o| o == c) {
            Some(k) => k,
            None => {
                order.push(c.clone());
                counts.push([0; 3]);
                order.len() - 1
            }
        };
        counts[k][s as usize] += 1;
        completed_rows += u64::from(s == RowStatus::Completed);
    }
    let per_pass = (SUMMARY_BUDGET_BYTES / (8 * completed_rows.max(1))).clamp(1, METRICS_COUNT as u64) as usize;
    let mut stats: Vec<Vec<(String, Stat)>> = vec![Vec::new(); order.len()];
    for first in (0..METRICS_COUNT).step_by(per_pass) {
        let cols = first..(first + per_pass).min(METRICS_COUNT);
        let mut values: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); cols.len()]; order.len()];
        let mut r = open()?;
        for _ in 0..2 {
            line.clear();
            r.read_line(&mut line).map_err(io_err(path))?;
        }
        loop {
            line.clear();
            if r.read_line(&mut line).map_err(io_err(path))? == 0 {
                break;
            }
            let f = split_csv_line(line.trim_end_matches('\n'));
            if f.get(c_status).map(String::as_str) != Some("completed") {
                continue;
            }
            let Some(k) = f.get(c_ctrl).and_then(|c| order.iter().position(|o| o == c)) else {
                return Err(bad("changed while it was being summarised".into()));
            };
            for (j, m) in cols.clone().enumerate() {
                if let Some(x) = f.get(c_metrics[m]).and_then(|s| s.parse::<f64>().ok()).filter(|x| x.is_finite()) {
                    values[k][j].push(x);
                }
            }
        }
        for (k, per_ctrl) in values.iter_mut().enumerate() {
            for (j, m) in cols.clone().enumerate() {
                stats[k].push((Metrics::NAMES[m].to_string(), Stat::of(&mut per_ctrl[j])));
            }
        }
    }
    let controllers = order
        .into_iter()
        .zip(counts)
        .zip(stats)
        .map(|((controller, [completed, diverged, invalid]), metrics)| ControllerSummary {
            controller,
            completed,
            diverged,
            invalid,
            metrics,
        })
        .collect();
    Ok(Summary { sweep_hash: prov.hash, controllers })
}

impl Summary {
    /// CSV: `controller,metric,completed,diverged,invalid,n,mean,median,p5,p95`, one line per
    /// controller and metric (empty statistics for metrics without values).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("controller,metric,completed,diverged,invalid,n,mean,median,p5,p95\n");
        for c in &self.controllers {
            for (m, st) in &c.metrics {
                let _ = write!(s, "{},{m},{},{},{},{}", csv_field(&c.controller), c.completed, c.diverged, c.invalid, st.n);
                for x in [st.mean, st.median, st.p5, st.p95] {
                    s.push(',');
                    if st.n > 0 {
                        let _ = write!(s, "{x}");
                    }
                }
                s.push('\n');
            }
        }
        s
    }

    /// JSON: `{"sweep_hash": …, "controllers": [{"controller", "completed", "diverged",
    /// "invalid", "metrics": {NAME: {"n", "mean", "median", "p5", "p95"}}}]}` (null for no value).
    pub fn to_json(&self) -> String {
        let controllers: Vec<serde_json::Value> = self
            .controllers
            .iter()
            .map(|c| {
                let metrics: serde_json::Map<String, serde_json::Value> =
                    c.metrics.iter().map(|(m, st)| (m.clone(), serde_json::to_value(st).unwrap_or_default())).collect();
                serde_json::json!({
                    "controller": c.controller, "completed": c.completed, "diverged": c.diverged, "invalid": c.invalid,
                    "metrics": metrics,
                })
            })
            .collect();
        let v = serde_json::json!({ "sweep_hash": self.sweep_hash, "controllers": controllers });
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    }

    /// An aligned plain-text table: a count line per controller, then the statistics of every
    /// metric that has values.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let w = self.controllers.iter().map(|c| c.controller.len()).max().unwrap_or(10).max(10);
        let _ = writeln!(s, "{:<w$}  {:>9}  {:>8}  {:>7}", "controller", "completed", "diverged", "invalid");
        for c in &self.controllers {
            let _ = writeln!(s, "{:<w$}  {:>9}  {:>8}  {:>7}", c.controller, c.completed, c.diverged, c.invalid);
        }
        let mw = Metrics::NAMES.iter().map(|n| n.len()).max().unwrap_or(10);
        for c in &self.controllers {
            let _ = writeln!(s, "\n{:<mw$}  {:>7}  {:>11}  {:>11}  {:>11}  {:>11}", c.controller, "n", "mean", "median", "p5", "p95");
            for (m, st) in c.metrics.iter().filter(|(_, st)| st.n > 0) {
                let _ = writeln!(
                    s,
                    "{m:<mw$}  {:>7}  {:>11}  {:>11}  {:>11}  {:>11}",
                    st.n,
                    sig(st.mean),
                    sig(st.median),
                    sig(st.p5),
                    sig(st.p95)
                );
            }
        }
        s
    }
}

/// Five significant digits, fixed or exponent form.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor();
    if (-3.0..6.0).contains(&e) {
        format!("{:.*}", (4.0 - e).max(0.0) as usize, x)
    } else {
        format!("{x:.4e}")
    }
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

    #[test]
    fn csv_fields_round_trip() {
        let fields = ["plain", "a,b", "say \"hi\"", "", "x\"", "[1, 2]"];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f).into_owned()).collect();
        assert_eq!(split_csv_line(&line.join(",")), fields);
    }

    #[test]
    fn percentiles_follow_definition_7() {
        let mut v: Vec<f64> = (1..=11).map(f64::from).rev().collect();
        let s = Stat::of(&mut v);
        assert_eq!((s.n, s.mean, s.median), (11, 6.0, 6.0));
        assert!((s.p5 - 1.5).abs() < 1e-12 && (s.p95 - 10.5).abs() < 1e-12, "{s:?}");
        assert!(Stat::of(&mut []).median.is_nan());
    }

    #[test]
    fn shards_partition_the_points() {
        let n = 10;
        let mut seen = vec![0; n as usize];
        for i in 0..3 {
            let s = Shard { index: i, count: 3 };
            for k in 0..s.len(n) {
                seen[s.point(k) as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert_eq!(Shard { index: 5, count: 8 }.len(3), 0);
        assert!(Shard::parse("3/3").is_err() && Shard::parse("1/0").is_err() && Shard::parse("x").is_err());
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
    }
}
