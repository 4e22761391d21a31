//! Gain tuning: the gains of one controller that minimise a metric (or a weighted sum of
//! metrics) over a set of scenarios, by the derivative-free simplex method of Nelder & Mead.
//!
//! **Method.** Nelder, J. A. & Mead, R. (1965), "A simplex method for function minimization",
//! *The Computer Journal* 7(4), 308–313, with the standard coefficients: reflection α = 1,
//! expansion γ = 2, contraction ρ = ½, shrink σ = ½ (the variant of Lagarias et al. 1998,
//! "Convergence properties of the Nelder–Mead simplex method in low dimensions", SIAM J. Optim.
//! 9(1), which is also SciPy's). The search runs over `x_j = ln(g_j / g_j⁰)` — the logarithm of
//! each gain relative to its start — so gains stay positive, steps are relative (a step of 0.5
//! multiplies a gain by e^0.5 ≈ 1.65) and the start point is evaluated exactly. Optional bounds
//! are enforced by projecting every candidate onto the box. The initial simplex is the start
//! and the start moved by `initial_step` along each axis. It stops after `max_evals`
//! evaluations, or when the simplex spans at most `xtol` in every coordinate and the objective
//! values at its vertices differ by at most `ftol`. Everything is deterministic: the same file
//! gives the same evaluations in the same order.
//!
//! **Objective.** For each scenario, the run of the chosen controller gives
//! `J_s = Σ_m w_m · metric_m`; the objective is the mean (or the max, `aggregate = "max"`) of
//! `J_s` over the scenarios. A run that diverges, a point that is invalid, or a metric that is
//! undefined (e.g. `settling_time_s` of a run that never settles) scores +∞, so the simplex moves
//! away from it. The tune file format is documented in `docs/sweeps.md`.

use crate::diag;
use crate::edit::{get_value, load_relative, locate, overlap_issues, parse_table, scenario_table, schema_problem, set_value, KeyPath};
use crate::error::{InputError, InputIssue, InputWarning};
use crate::metrics::Metrics;
use crate::par::*;
use crate::registry::Registry;
use crate::run::RunStatus;
use crate::runner::{Prepared, RunOptions};
use std::path::Path;

/// Built-in example tune files (`crates/wmr-sim/tunes/`), embedded in the binary: `(name, TOML)`.
pub const EXAMPLES: &[(&str, &str)] = &[("ct_gains", include_str!("../tunes/ct_gains.toml"))];

/// Settings of [`nelder_mead`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NelderMead {
    /// Largest number of objective evaluations.
    pub max_evals: usize,
    /// Convergence: largest coordinate difference between the best vertex and the others.
    pub xtol: f64,
    /// Convergence: largest objective difference between the best vertex and the others.
    pub ftol: f64,
}

impl Default for NelderMead {
    fn default() -> Self {
        Self { max_evals: 200, xtol: 1e-3, ftol: 1e-9 }
    }
}

/// Result of [`nelder_mead`].
#[derive(Clone, Debug, PartialEq)]
pub struct NmResult {
    /// The best point found.
    pub x: Vec<f64>,
    /// Its objective value.
    pub f: f64,
    /// Evaluations used.
    pub evals: usize,
    /// Whether the tolerances were met (otherwise the evaluation budget ran out).
    pub converged: bool,
}

/// Minimises `f` from `x0` by Nelder–Mead (standard coefficients 1, 2, ½, ½), with an initial
/// simplex of `x0` and `x0 + step_j e_j`. `project` maps every candidate into the feasible set
/// before it is evaluated (use the identity when unconstrained). NaN values count as +∞.
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    project: &dyn Fn(&mut [f64]),
    opts: &NelderMead,
) -> NmResult {
    const ALPHA: f64 = 1.0;
    const GAMMA: f64 = 2.0;
    const RHO: f64 = 0.5;
    const SIGMA: f64 = 0.5;
    let n = x0.len();
    let mut evals = 0usize;
    let mut eval = |x: &mut Vec<f64>, evals: &mut usize| -> f64 {
        project(x);
        *evals += 1;
        let v = f(x);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let mut sim: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    let mut p = x0.to_vec();
    let f0 = eval(&mut p, &mut evals);
    sim.push((p, f0));
    for j in 0..n {
        if evals >= opts.max_evals {
            break;
        }
        let mut p = x0.to_vec();
        p[j] += step[j];
        let fp = eval(&mut p, &mut evals);
        sim.push((p, fp));
    }
    let mut converged = false;
    if n == 0 || sim.len() < n + 1 {
        sim.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (x, f) = sim.swap_remove(0);
        return NmResult { x, f, evals, converged: n == 0 };
    }
    loop {
        // Stable sort: ties keep their order, so the method is deterministic.
        sim.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, fbest) = (&sim[0].0, sim[0].1);
        let xspread = sim[1..].iter().flat_map(|(x, _)| x.iter().zip(best).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max);
        let fspread = sim[1..].iter().map(|(_, fx)| (fx - fbest).abs()).fold(0.0, f64::max);
        if xspread <= opts.xtol && fspread <= opts.ftol {
            converged = true;
            break;
        }
        if evals >= opts.max_evals {
            break;
        }
        let mut c = vec![0.0; n];
        for (x, _) in &sim[..n] {
            for (ci, xi) in c.iter_mut().zip(x) {
                *ci += xi / n as f64;
            }
        }
        let worst = sim[n].clone();
        let towards = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> { a.iter().zip(b).map(|(ai, bi)| ai + t * (bi - ai)).collect() };
        // Reflection x_r = c + α (c − x_worst).
        let mut xr = towards(&c, &worst.0, -ALPHA);
        let fr = eval(&mut xr, &mut evals);
        if fr < sim[0].1 {
            if evals >= opts.max_evals {
                sim[n] = (xr, fr);
                continue;
            }
            // Expansion x_e = c + γ (x_r − c).
            let mut xe = towards(&c, &xr, GAMMA);
            let fe = eval(&mut xe, &mut evals);
            sim[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < sim[n - 1].1 {
            sim[n] = (xr, fr);
            continue;
        }
        if evals >= opts.max_evals {
            if fr < worst.1 {
                sim[n] = (xr, fr);
            }
            continue;
        }
        // Contraction: outside (towards x_r) if x_r beats the worst, else inside.
        let (mut xc, accept_below) = if fr < worst.1 { (towards(&c, &xr, RHO), fr) } else { (towards(&c, &worst.0, RHO), worst.1) };
        let fc = eval(&mut xc, &mut evals);
        if fc < accept_below || (fr < worst.1 && fc <= fr) {
            sim[n] = (xc, fc);
            continue;
        }
        // Shrink towards the best vertex.
        let b = sim[0].0.clone();
        for v in sim.iter_mut().skip(1) {
            if evals >= opts.max_evals {
                break;
            }
            let mut x = towards(&b, &v.0, SIGMA);
            let fx = eval(&mut x, &mut evals);
            *v = (x, fx);
        }
    }
    sim.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, f) = sim.swap_remove(0);
    NmResult { x, f, evals, converged }
}

// ---------------------------------------------------------------------------------------------
// Tune files
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct GainFile {
    key: toml::Value,
    start: f64,
    #[serde(default)]
    min: Option<f64>,
    #[serde(default)]
    max: Option<f64>,
}

#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TuneFile {
    scenarios: Vec<String>,
    controller: String,
    objective: toml::Value,
    #[serde(default)]
    aggregate: Option<String>,
    #[serde(default = "default_evals")]
    max_evals: usize,
    #[serde(default = "default_step")]
    initial_step: f64,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    xtol: Option<f64>,
    #[serde(default)]
    ftol: Option<f64>,
    #[serde(rename = "gain")]
    gains: Vec<GainFile>,
}

fn default_evals() -> usize {
    100
}
fn default_step() -> f64 {
    0.5
}

/// How per-scenario objectives combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Aggregate {
    /// Mean over the scenarios.
    Mean,
    /// Worst (largest) scenario.
    Max,
}

/// One tuned gain: the keys it sets (relative to the controller entry), its start and bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Gain {
    /// Keys inside the controller entry, e.g. `gains.k4[0]` (all set to the same value).
    pub keys: Vec<KeyPath>,
    /// Start value (> 0).
    pub start: f64,
    /// Lower bound (> 0).
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

impl Gain {
    /// The gain's name for messages and output: its first key.
    pub fn name(&self) -> &str {
        self.keys[0].as_str()
    }
}

/// A scenario of a tuning problem with the index of the tuned controller in it.
#[derive(Clone, Debug)]
struct TuneScenario {
    origin: String,
    base_dir: std::path::PathBuf,
    /// The controller kinds the scenario was loaded with.
    registry: Registry,
    table: toml::Table,
    controller: usize,
    /// Plant steps of one run (at the start gains; gains do not change the time steps).
    steps: u64,
}

/// A tuning problem, checked and ready to evaluate.
#[derive(Clone, Debug)]
pub struct Tuning {
    /// The tune file (for messages).
    pub origin: String,
    /// The tuned controller's name.
    pub controller: String,
    /// The gains.
    pub gains: Vec<Gain>,
    /// `(metric name, weight)` of the objective.
    pub objective: Vec<(String, f64)>,
    /// How scenario objectives combine.
    pub aggregate: Aggregate,
    /// Search settings.
    pub search: NelderMead,
    /// Initial simplex step in ln(gain).
    pub initial_step: f64,
    scenarios: Vec<TuneScenario>,
    metric_index: Vec<usize>,
    /// Unit-slip warnings of the scenarios (once per scenario file).
    pub warnings: Vec<InputWarning>,
}

/// One evaluation of the objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// 1-based evaluation number.
    pub number: usize,
    /// Gain values.
    pub gains: Vec<f64>,
    /// Objective (+∞ for a diverged or invalid run).
    pub value: f64,
    /// Per-scenario objectives `J_s`.
    pub per_scenario: Vec<f64>,
}

/// Result of [`Tuning::run`].
#[derive(Clone, Debug, PartialEq)]
pub struct TuneResult {
    /// Start gains and their objective.
    pub start: Evaluation,
    /// Best gains found and their objective.
    pub best: Evaluation,
    /// Evaluations used.
    pub evals: usize,
    /// Whether the simplex converged (otherwise the budget ran out).
    pub converged: bool,
}

impl Tuning {
    /// Reads and checks a tune file (built-in controller kinds only).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        Self::load_with(path, &Registry::builtin())
    }

    /// Reads and checks a tune file whose scenarios may name the registry's controller kinds.
    pub fn load_with(path: &Path, registry: &Registry) -> Result<Self, InputError> {
        let text = crate::io::read_text(path).map_err(|e| InputError::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse_with(&text, &path.display().to_string(), &dir, registry)
    }

    /// Loads a tune file named on the command line: an existing file path (or one ending in
    /// `.toml`), else the name of a built-in example ([`EXAMPLES`]).
    pub fn load_any(arg: &str) -> Result<Self, InputError> {
        Self::load_any_with(arg, &Registry::builtin())
    }

    /// [`load_any`](Self::load_any) with the registry's controller kinds.
    pub fn load_any_with(arg: &str, registry: &Registry) -> Result<Self, InputError> {
        crate::error::file_or_builtin(
            arg,
            EXAMPLES,
            "tune",
            |p| Self::load_with(p, registry),
            |text, origin| Self::parse_with(text, origin, Path::new("."), registry),
        )
    }

    /// Parses and checks tune text; `dir` anchors relative scenario paths.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Self, InputError> {
        Self::parse_with(text, origin, dir, &Registry::builtin())
    }

    /// [`parse`](Self::parse) with the registry's controller kinds.
    pub fn parse_with(text: &str, origin: &str, dir: &Path, registry: &Registry) -> Result<Self, InputError> {
        Self::parse_inner(text, origin, dir, registry, None)
    }

    /// A tune file whose problem runs on `scenarios` (already loaded, e.g. made in memory)
    /// instead of the file's own `scenarios` list, which must be empty (`scenarios = []`).
    pub fn parse_for(text: &str, origin: &str, scenarios: Vec<crate::scenario::LoadedScenario>) -> Result<Self, InputError> {
        let registry = scenarios.first().map_or_else(Registry::builtin, |s| s.registry.clone());
        Self::parse_inner(text, origin, Path::new("."), &registry, Some(scenarios))
    }

    fn parse_inner(
        text: &str,
        origin: &str,
        dir: &Path,
        registry: &Registry,
        given: Option<Vec<crate::scenario::LoadedScenario>>,
    ) -> Result<Self, InputError> {
        let f: TuneFile = diag::from_str(text, origin, tune_words)?;
        let mut issues = Vec::new();
        let iss = |k: String, v: &dyn std::fmt::Display, e: String| InputIssue::new(k, v, e);
        if let Some(g) = &given {
            if !f.scenarios.is_empty() || g.is_empty() {
                issues.push(iss("scenarios".into(), &format!("{:?}", f.scenarios), "[] (the scenarios are given by the caller)".into()));
            }
        } else if f.scenarios.is_empty() {
            issues.push(iss("scenarios".into(), &"[]", "at least one scenario (built-in name or path)".into()));
        }
        if f.gains.is_empty() {
            issues.push(InputIssue { key: "gain".into(), value: None, expected: "at least one [[gain]] entry".into(), line: None });
        }
        if f.max_evals == 0 || f.max_evals > 1_000_000 {
            issues.push(iss("max_evals".into(), &f.max_evals, "an integer in 1..=1000000".into()));
        }
        if !(f.initial_step.is_finite() && f.initial_step > 0.0) {
            issues.push(iss("initial_step".into(), &f.initial_step, "a finite number > 0 (a step in ln(gain))".into()));
        }
        for (k, v) in [("xtol", f.xtol), ("ftol", f.ftol)] {
            if let Some(x) = v {
                if !(x.is_finite() && x >= 0.0) {
                    issues.push(iss(k.into(), &x, "a finite number >= 0".into()));
                }
            }
        }
        if let Some(d) = f.duration {
            if !(d.is_finite() && d > 0.0) {
                issues.push(iss("duration".into(), &d, "a finite number of seconds > 0".into()));
            }
        }
        let aggregate = match f.aggregate.as_deref() {
            None | Some("mean") => Aggregate::Mean,
            Some("max") => Aggregate::Max,
            Some(o) => {
                issues.push(iss("aggregate".into(), &format!("\"{o}\""), "\"mean\" or \"max\"".into()));
                Aggregate::Mean
            }
        };
        let known = || format!("a metric name ({})", Metrics::NAMES.join(", "));
        let objective: Vec<(String, f64)> = match &f.objective {
            toml::Value::String(m) => vec![(m.clone(), 1.0)],
            toml::Value::Table(t) if !t.is_empty() => t
                .iter()
                .map(|(m, w)| {
                    let w = w.as_float().or_else(|| w.as_integer().map(|i| i as f64)).unwrap_or(f64::NAN);
                    (m.clone(), w)
                })
                .collect(),
            other => {
                issues.push(iss("objective".into(), other, format!("{} or a table of weights {{ metric = weight, … }}", known())));
                Vec::new()
            }
        };
        let mut metric_index = Vec::new();
        for (m, w) in &objective {
            let key = if matches!(f.objective, toml::Value::String(_)) { "objective".to_string() } else { format!("objective.{m}") };
            match Metrics::NAMES.iter().position(|n| n == m) {
                Some(i) => metric_index.push(i),
                None => issues.push(iss(key.clone(), &format!("\"{m}\""), known())),
            }
            if !(w.is_finite() && *w >= 0.0) {
                issues.push(iss(key, w, "a finite weight >= 0".into()));
            }
        }
        let mut gains = Vec::new();
        let mut gain_index = Vec::new();
        for (i, g) in f.gains.iter().enumerate() {
            let p = format!("gain[{i}].");
            let keys: Vec<String> = match &g.key {
                toml::Value::String(s) => vec![s.clone()],
                toml::Value::Array(v) if !v.is_empty() && v.iter().all(|x| x.is_str()) => {
                    v.iter().filter_map(|x| x.as_str().map(str::to_string)).collect()
                }
                other => {
                    issues.push(iss(
                        format!("{p}key"),
                        other,
                        "a key inside the controller entry such as \"gains.k4[0]\", or an array of them".into(),
                    ));
                    continue;
                }
            };
            let mut kps = Vec::new();
            for k in &keys {
                match KeyPath::parse(k) {
                    Ok(kp) => kps.push(kp),
                    Err(e) => issues.push(iss(format!("{p}key"), &format!("\"{k}\""), format!("a dotted key path: {e}"))),
                }
            }
            if !(g.start.is_finite() && g.start > 0.0) {
                issues.push(iss(format!("{p}start"), &g.start, "a finite number > 0 (gains are searched in log space)".into()));
            }
            let min = g.min.unwrap_or(0.0);
            let max = g.max.unwrap_or(f64::INFINITY);
            if g.min.is_some() && !(min.is_finite() && min > 0.0 && min <= g.start) {
                issues.push(iss(format!("{p}min"), &min, format!("a finite number in (0, start = {}]", g.start)));
            }
            if g.max.is_some() && !(max.is_finite() && max >= g.start) {
                issues.push(iss(format!("{p}max"), &max, format!("a finite number >= start = {}", g.start)));
            }
            if kps.len() == keys.len() {
                gains.push(Gain { keys: kps, start: g.start, min, max });
                gain_index.push(i);
            }
        }
        // The same gain twice (or one key inside another): one value would overwrite the other,
        // and the result would report two values for one gain.
        let entries: Vec<(usize, &[KeyPath])> = gain_index.iter().zip(&gains).map(|(&i, g)| (i, g.keys.as_slice())).collect();
        issues.extend(overlap_issues(text, origin, "gain", &entries));
        if !issues.is_empty() {
            return Err(InputError::Invalid { file: origin.to_string(), issues: locate(text, issues) });
        }
        let located = |issue: InputIssue| InputError::Invalid { file: origin.to_string(), issues: locate(text, vec![issue]) };
        let mut scenarios = Vec::new();
        let mut warnings: Vec<InputWarning> = Vec::new();
        let loaded_all = match given {
            Some(g) => g,
            None => f.scenarios.iter().map(|s| load_relative(s, dir, registry)).collect::<Result<Vec<_>, _>>()?,
        };
        for (i, loaded) in loaded_all.into_iter().enumerate() {
            for w in &loaded.warnings {
                if !warnings.contains(w) {
                    warnings.push(w.clone());
                }
            }
            let names: Vec<String> = loaded.controllers().iter().map(|c| c.name().to_string()).collect();
            let Some(ci) = names.iter().position(|n| *n == f.controller) else {
                return Err(located(iss(
                    "controller".into(),
                    &format!("\"{}\"", f.controller),
                    format!("the name of a controller of scenarios[{i}] = {} ({})", loaded.origin, names.join(", ")),
                )));
            };
            let mut table = scenario_table(&loaded)?;
            if let Some(d) = f.duration {
                let _ = set_value(&mut table, &KeyPath::parse("simulation.duration").expect("valid"), toml::Value::Float(d));
            }
            scenarios.push(TuneScenario {
                origin: loaded.origin.clone(),
                base_dir: loaded.base_dir.clone(),
                registry: loaded.registry.clone(),
                table,
                controller: ci,
                steps: 0,
            });
        }
        let mut t = Tuning {
            origin: origin.to_string(),
            controller: f.controller,
            gains,
            objective,
            aggregate,
            search: NelderMead { max_evals: f.max_evals, xtol: f.xtol.unwrap_or(1e-3), ftol: f.ftol.unwrap_or(1e-9) },
            initial_step: f.initial_step,
            scenarios,
            metric_index,
            warnings,
        };
        // Every gain key must exist in (or be accepted by) every scenario's controller entry,
        // and the start gains must give valid scenarios.
        let start: Vec<f64> = t.gains.iter().map(|g| g.start).collect();
        let mut steps = Vec::with_capacity(t.scenarios.len());
        for (si, s) in t.scenarios.iter().enumerate() {
            let mut table = s.table.clone();
            for (gi, g) in t.gains.iter().enumerate() {
                for k in &g.keys {
                    let full = t.full_key(s.controller, k);
                    if let Err(e) = set_value(&mut table, &full, toml::Value::Float(g.start)) {
                        return Err(located(iss(
                            format!("gain[{gi}].key"),
                            &format!("\"{k}\""),
                            format!("a key of the controller entry in {}: {e}", s.origin),
                        )));
                    }
                    if get_value(&s.table, &full).is_none() {
                        if let Err(e) = crate::scenario::check_table_with(&table, registry) {
                            return Err(located(iss(
                                format!("gain[{gi}].key"),
                                &format!("\"{k}\""),
                                format!("a key the `{}` entry accepts: {}", t.controller, schema_problem(&e)),
                            )));
                        }
                    }
                }
            }
            match t.prepare(si, &start) {
                Ok(p) => steps.push(p.plant_steps()),
                Err(e) => {
                    return Err(located(InputIssue {
                        key: "gain".into(),
                        value: None,
                        expected: format!("start gains that give a valid scenario ({}): {e}", s.origin),
                        line: None,
                    }))
                }
            }
        }
        for (s, n) in t.scenarios.iter_mut().zip(steps) {
            s.steps = n;
        }
        Ok(t)
    }

    /// Number of scenarios run per evaluation (they run in parallel: what `--threads` can use).
    pub fn scenario_count(&self) -> usize {
        self.scenarios.len()
    }

    /// Estimated plant steps of the whole search ([`crate::work`]): `max_evals` × the plant
    /// steps of one run of the tuned controller in every scenario.
    pub fn work_estimate(&self) -> u64 {
        let per_eval = self.scenarios.iter().fold(0u64, |a, s| a.saturating_add(s.steps));
        per_eval.saturating_mul(self.search.max_evals as u64)
    }

    /// Refuses a search whose [`work_estimate`](Self::work_estimate) is more than
    /// [`crate::work::MAX_PLANT_STEPS`] plant steps, unless `allow` (`--allow-long`).
    pub fn check_work(&self, what: &str, allow: bool) -> Result<(), crate::work::TooMuchWork> {
        let per: Vec<String> = self.scenarios.iter().map(|s| s.steps.to_string()).collect();
        crate::work::check_plant_steps(
            what,
            self.work_estimate(),
            &format!("max_evals = {} evaluations × ({}) plant steps of the scenarios' runs", self.search.max_evals, per.join(" + ")),
            "lower max_evals, or shorten the runs (the tune file's `duration`)",
            allow,
        )
    }

    fn full_key(&self, controller: usize, k: &KeyPath) -> KeyPath {
        KeyPath::parse(&format!("controller[{controller}].{k}")).expect("valid by construction")
    }

    /// Scenario `si` (in the order of the tune file's `scenarios`) with the gains set, ready to
    /// run: what each evaluation runs, and what a caller runs again at the best gains.
    pub fn prepare(&self, si: usize, gains: &[f64]) -> Result<Prepared, InputError> {
        let s = &self.scenarios[si];
        let mut table = s.table.clone();
        for (g, v) in self.gains.iter().zip(gains) {
            for k in &g.keys {
                set_value(&mut table, &self.full_key(s.controller, k), toml::Value::Float(*v)).map_err(|e| {
                    InputError::one(&s.origin, InputIssue { key: k.to_string(), value: Some(v.to_string()), expected: e, line: None })
                })?;
            }
        }
        Prepared::new(parse_table(&table, &s.origin, &s.base_dir, &s.registry)?)
    }

    /// The objective `J_s` of scenario `si` (+∞ if invalid, diverged or a metric undefined).
    fn scenario_objective(&self, si: usize, gains: &[f64]) -> f64 {
        let Ok(p) = self.prepare(si, gains) else { return f64::INFINITY };
        let Ok(rec) = p.run(self.scenarios[si].controller, &RunOptions::default()) else { return f64::INFINITY };
        if !matches!(rec.status, RunStatus::Completed) {
            return f64::INFINITY;
        }
        let fields = rec.metrics.fields();
        let mut j = 0.0;
        for (&mi, (_, w)) in self.metric_index.iter().zip(&self.objective) {
            match fields[mi].1 {
                Some(v) if v.is_finite() => j += w * v,
                _ => return f64::INFINITY,
            }
        }
        j
    }

    /// Evaluates the objective at `gains` (scenarios run in parallel on the current rayon pool;
    /// the result does not depend on the number of threads).
    pub fn evaluate(&self, gains: &[f64]) -> (f64, Vec<f64>) {
        let per: Vec<f64> = (0..self.scenarios.len()).into_par_iter().map(|si| self.scenario_objective(si, gains)).collect();
        let v = match self.aggregate {
            Aggregate::Mean => per.iter().sum::<f64>() / per.len() as f64,
            Aggregate::Max => per.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        };
        (if v.is_nan() { f64::INFINITY } else { v }, per)
    }

    /// Runs the search, calling `on_eval` after every evaluation.
    pub fn run(&self, on_eval: &mut dyn FnMut(&Evaluation, &Evaluation)) -> TuneResult {
        let n = self.gains.len();
        let lo: Vec<f64> = self.gains.iter().map(|g| if g.min > 0.0 { (g.min / g.start).ln() } else { f64::NEG_INFINITY }).collect();
        let hi: Vec<f64> = self.gains.iter().map(|g| (g.max / g.start).ln()).collect();
        let to_gains =
            |x: &[f64]| -> Vec<f64> { self.gains.iter().zip(x).map(|(g, xi)| (g.start * xi.exp()).clamp(g.min, g.max)).collect() };
        let mut history: Vec<Evaluation> = Vec::new();
        let mut best: Option<Evaluation> = None;
        let mut f = |x: &[f64]| -> f64 {
            let gains = to_gains(x);
            let (value, per_scenario) = self.evaluate(&gains);
            let e = Evaluation { number: history.len() + 1, gains, value, per_scenario };
            if best.as_ref().is_none_or(|b| e.value < b.value) {
                best = Some(e.clone());
            }
            on_eval(&e, best.as_ref().expect("set"));
            history.push(e);
            value
        };
        let project = |x: &mut [f64]| {
            for (j, xi) in x.iter_mut().enumerate() {
                *xi = xi.clamp(lo[j], hi[j]);
            }
        };
        let step = vec![self.initial_step; n];
        let r = nelder_mead(&mut f, &vec![0.0; n], &step, &project, &self.search);
        let start = history[0].clone();
        let best = best.expect("at least one evaluation");
        TuneResult { start, best, evals: r.evals, converged: r.converged }
    }

    /// A scenario snippet with the tuned controller entry (every key, the best gains set):
    /// a `[[controller]]` table to paste into a scenario file, preceded by comments on how it
    /// was found.
    pub fn snippet(&self, r: &TuneResult) -> String {
        let s = &self.scenarios[0];
        let mut table = s.table.clone();
        for (g, v) in self.gains.iter().zip(&r.best.gains) {
            for k in &g.keys {
                let _ = set_value(&mut table, &self.full_key(s.controller, k), toml::Value::Float(*v));
            }
        }
        let entry = table
            .get("controller")
            .and_then(|c| c.as_array())
            .and_then(|a| a.get(s.controller))
            .cloned()
            .unwrap_or(toml::Value::Table(Default::default()));
        let mut out = toml::Table::new();
        out.insert("controller".into(), toml::Value::Array(vec![entry]));
        let objective: Vec<String> = self.objective.iter().map(|(m, w)| format!("{w} * {m}")).collect();
        let scen: Vec<&str> = self.scenarios.iter().map(|s| s.origin.as_str()).collect();
        let mut text = format!(
            "# Tuned by `wmr tune {}` (Nelder–Mead over ln(gain), {} evaluations, {}).\n\
             # Objective: {} of [{}] over {}.\n# Start value {} -> best value {}.\n",
            self.origin,
            r.evals,
            if r.converged { "converged" } else { "evaluation budget used" },
            match self.aggregate {
                Aggregate::Mean => "mean",
                Aggregate::Max => "max",
            },
            objective.join(" + "),
            scen.join(", "),
            r.start.value,
            r.best.value
        );
        for (g, v) in self.gains.iter().zip(&r.best.gains) {
            text.push_str(&format!(
                "#   {} = {v} (start {})\n",
                g.keys.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(" = "),
                g.start
            ));
        }
        text.push_str(&toml::to_string(&out).unwrap_or_default());
        text
    }
}

/// Words for the keys of tune files (`docs/sweeps.md`).
pub const TUNE_WORDS: &[(&str, &str)] = &[
    ("scenarios", "a list of scenario names or paths (strings)"),
    ("scenarios[*]", "a scenario name or path (a string)"),
    ("controller", "a controller name (a string)"),
    ("objective", "a metric name (a string) or a table of weights { metric = weight, … }"),
    ("aggregate", "\"mean\" or \"max\""),
    ("max_evals", "a whole number in 1..=1000000"),
    ("initial_step", "a number (a step in ln(gain))"),
    ("duration", "a number of seconds [s]"),
    ("xtol", "a number"),
    ("ftol", "a number"),
    ("gain", "an array of [[gain]] tables"),
    ("gain[*]", "a [[gain]] table"),
    ("gain[*].key", "a key inside the controller entry (a string such as \"gains.k4[0]\") or a list of them"),
    ("gain[*].start", "a number > 0"),
    ("gain[*].min", "a number > 0"),
    ("gain[*].max", "a number"),
];

/// [`Words`](crate::diag::Words) of tune files.
pub fn tune_words(key: &str) -> Option<&'static str> {
    diag::table_words(TUNE_WORDS, key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_rosenbrock_minimum() {
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let r = nelder_mead(&mut f, &[-1.2, 1.0], &[0.5, 0.5], &|_| {}, &NelderMead { max_evals: 2000, xtol: 1e-8, ftol: 1e-12 });
        assert!(r.converged, "{r:?}");
        assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4, "{r:?}");
        assert!(r.evals <= 2000);
    }

    #[test]
    fn nelder_mead_respects_budget_projection_and_infinities() {
        let mut calls = 0;
        let mut f = |x: &[f64]| {
            calls += 1;
            if x[0] > 2.0 {
                f64::INFINITY
            } else {
                (x[0] - 3.0).powi(2) + x[1] * x[1]
            }
        };
        let proj = |x: &mut [f64]| x[1] = x[1].max(0.5);
        let r = nelder_mead(&mut f, &[0.0, 1.0], &[1.0, 1.0], &proj, &NelderMead { max_evals: 60, xtol: 1e-9, ftol: 1e-12 });
        assert_eq!(calls, r.evals);
        assert!(r.evals <= 60);
        assert!(r.x[1] >= 0.5 && r.x[0] <= 2.0 && r.f.is_finite(), "{r:?}");
        assert!(r.f < 1.0 + 0.25 + 0.1, "{r:?}");
    }
}
