//! Populations of a study scenario: replicates that draw the scenario's random parts from
//! documented distributions, run on the sweep engine ([`crate::sweep`]) with the same draws for
//! every controller (a paired design), and gain sweeps of each controller family that trace its
//! error against its control effort.
//!
//! **The distributions** (one draw per replicate, independent, uniform; [`axes`]):
//!
//! | part | draw |
//! |---|---|
//! | initial position `initial.pose[0]`, `[1]` | nominal ± [`START_OFFSET_M`] (each coordinate) |
//! | initial heading `initial.pose[2]` | nominal ± [`START_HEADING_RAD`] |
//! | every disturbance's `start`, `end`, `time` strictly inside the run | nominal ± [`TIME_JITTER_S`], kept inside `(0, duration)` |
//! | every disturbance's size (`amplitude`, `std`, `delta`, `mass`, `viscous`, `coulomb`), each non-zero component | nominal × U[1 − [`SIZE_SPREAD`], 1 + [`SIZE_SPREAD`]] |
//! | `simulation.seed` (sensor and torque noise, the NN's random initial V̂) | a new seed per replicate ([`crate::sweep::Sweep::run_seed`]) |
//!
//! The population of a scenario is a sweep with these random axes, `samples = N` and one seed
//! per point, so replicate `i` of every variant of the scenario (another `[model]`, scaled
//! gains) sees the same draws: they depend only on the master seed and `i`.

use crate::edit::{self, KeyPath};
use crate::error::{InputError, InputIssue};
use crate::metrics::Metrics;
use crate::scenario::LoadedScenario;
use crate::sweep::{PointResult, RowStatus, RunRow, Sweep};
use toml::Value;

/// Half-width of the uniform draw of each initial position coordinate, m.
pub const START_OFFSET_M: f64 = 0.05;
/// Half-width of the uniform draw of the initial heading, rad (≈ 5.7°).
pub const START_HEADING_RAD: f64 = 0.1;
/// Half-width of the uniform draw of every disturbance time, s.
pub const TIME_JITTER_S: f64 = 1.0;
/// Relative half-width of the uniform draw of every disturbance size.
pub const SIZE_SPREAD: f64 = 0.2;

const TIME_KEYS: [&str; 3] = ["start", "end", "time"];
const SIZE_KEYS: [&str; 6] = ["amplitude", "std", "delta", "mass", "viscous", "coulomb"];

fn uniform_axis(key: String, a: f64, b: f64) -> Value {
    let (min, max) = if a <= b { (a, b) } else { (b, a) };
    let mut t = toml::Table::new();
    t.insert("key".into(), Value::String(key));
    t.insert("dist".into(), Value::String("uniform".into()));
    t.insert("min".into(), Value::Float(min));
    t.insert("max".into(), Value::Float(max));
    t.insert("integer".into(), Value::Boolean(false));
    Value::Table(t)
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The random axes (sweep-file `[[axis]]` tables) of the population of a full scenario table
/// ([`edit::scenario_table`]): the distributions of the module docs.
pub fn axes(table: &toml::Table) -> Vec<Value> {
    let mut out = Vec::new();
    let pose = table.get("initial").and_then(|i| i.get("pose")).and_then(Value::as_array);
    if let Some(pose) = pose {
        for (j, half) in [START_OFFSET_M, START_OFFSET_M, START_HEADING_RAD].into_iter().enumerate() {
            if let Some(x) = pose.get(j).and_then(number) {
                out.push(uniform_axis(format!("initial.pose[{j}]"), x - half, x + half));
            }
        }
    }
    let duration = table.get("simulation").and_then(|s| s.get("duration")).and_then(number).unwrap_or(f64::INFINITY);
    let dists = table.get("disturbance").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    for (i, d) in dists.iter().enumerate() {
        let Some(d) = d.as_table() else { continue };
        for (k, v) in d {
            if TIME_KEYS.contains(&k.as_str()) {
                if let Some(x) = number(v).filter(|x| *x > 0.0 && *x < duration) {
                    let (lo, hi) = ((x - TIME_JITTER_S).max(0.0), (x + TIME_JITTER_S).min(duration));
                    out.push(uniform_axis(format!("disturbance[{i}].{k}"), lo, hi));
                }
            } else if SIZE_KEYS.contains(&k.as_str()) {
                let spread = |key: String, x: f64| uniform_axis(key, x * (1.0 - SIZE_SPREAD), x * (1.0 + SIZE_SPREAD));
                match v {
                    Value::Array(a) => {
                        for (j, x) in a.iter().enumerate() {
                            if let Some(x) = number(x).filter(|x| *x != 0.0) {
                                out.push(spread(format!("disturbance[{i}].{k}[{j}]"), x));
                            }
                        }
                    }
                    other => {
                        if let Some(x) = number(other).filter(|x| *x != 0.0) {
                            out.push(spread(format!("disturbance[{i}].{k}"), x));
                        }
                    }
                }
            }
        }
    }
    out
}

fn not_toml(origin: &str, e: impl std::fmt::Display) -> InputError {
    InputError::one(
        origin,
        InputIssue {
            key: String::new(),
            value: None,
            expected: format!("a scenario that can be written as a sweep base ({e})"),
            line: None,
        },
    )
}

/// The population sweep of `loaded`: `replicates` points with the random axes of [`axes`], one
/// seed each, from master seed `seed` (< 2⁶³), running only `controllers` (by run name; all when
/// `None`).
pub fn sweep(loaded: &LoadedScenario, replicates: u64, seed: u64, controllers: Option<&[String]>) -> Result<Sweep, InputError> {
    sweep_of_table(&edit::scenario_table(loaded)?, loaded, replicates, seed, controllers)
}

/// [`sweep`] of a full scenario table (a variant of `like`'s, resolved against its folder with
/// its registry).
pub fn sweep_of_table(
    table: &toml::Table,
    like: &LoadedScenario,
    replicates: u64,
    seed: u64,
    controllers: Option<&[String]>,
) -> Result<Sweep, InputError> {
    let origin = format!("population of {}", like.origin);
    let seed = i64::try_from(seed).map_err(|_| not_toml(&origin, format!("seed {seed} is above 2^63 - 1")))?;
    let replicates = i64::try_from(replicates).map_err(|_| not_toml(&origin, "too many replicates"))?;
    let mut f = toml::Table::new();
    f.insert("base".into(), Value::Table(table.clone()));
    f.insert("seed".into(), Value::Integer(seed));
    f.insert("seeds".into(), Value::Integer(1));
    f.insert("samples".into(), Value::Integer(replicates));
    if let Some(c) = controllers {
        f.insert("controllers".into(), Value::Array(c.iter().cloned().map(Value::String).collect()));
    }
    f.insert("axis".into(), Value::Array(axes(table)));
    let text = toml::to_string(&f).map_err(|e| not_toml(&origin, e))?;
    Sweep::parse_with(&text, &origin, &like.base_dir, &like.registry)
}

/// The keys, relative to a `[[controller]]` entry, that a gain sweep of a kind scales together:
/// the feedback gain that sets the controller's stiffness (and so its effort). `None` for kinds
/// without a documented knob (user kinds): they get no front.
pub fn gain_knobs(kind: &str) -> Option<&'static [&'static str]> {
    Some(match kind {
        "kinematic_pd" => &["gains.kp", "gains.kd"],
        "computed_torque" => &["gains.k4"],
        "nn" => &["gains.kv"],
        "computed_torque_pi" => &["params.gains.k4", "params.gains.ki"],
        "adaptive_computed_torque" => &["params.gains.k4"],
        "dynamic_feedback_linearization" => &["params.k4"],
        "sliding_mode" => &["params.p", "params.q"],
        "ramsete" => &["params.b"],
        "mpc" => &["params.q", "params.terminal"],
        _ => return None,
    })
}

fn scale_value(v: &mut Value, s: f64) -> bool {
    match v {
        Value::Float(x) => {
            *x *= s;
            true
        }
        Value::Integer(i) => {
            *v = Value::Float(*i as f64 * s);
            true
        }
        Value::Array(a) => a.iter_mut().all(|x| scale_value(x, s)),
        _ => false,
    }
}

/// A copy of the full scenario `table` with the [`gain_knobs`] of controller entry `index`
/// (of kind `kind`) multiplied by `scale`. `None` when the kind has no knobs or a knob is
/// missing or not numeric.
pub fn scaled_gains(table: &toml::Table, index: usize, kind: &str, scale: f64) -> Option<toml::Table> {
    let knobs = gain_knobs(kind)?;
    let mut t = table.clone();
    for k in knobs {
        let path = KeyPath::parse(&format!("controller[{index}].{k}")).ok()?;
        let mut v = edit::get_value(&t, &path)?.clone();
        if !scale_value(&mut v, scale) {
            return None;
        }
        edit::set_value(&mut t, &path, v).ok()?;
    }
    Some(t)
}

/// What a row of a population is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Role {
    /// A controller the scenario lists.
    Scenario,
    /// Computed torque with a model identified from the excitation logs (a fair baseline).
    Identified,
    /// An NN that starts without the true robot's training (claim 2).
    Claim2,
    /// An NN ablation.
    Ablation,
}

impl Role {
    /// `scenario`, `identified`, `claim2` or `ablation` (as in `replicates.csv` and the JSON
    /// files).
    pub fn label(self) -> &'static str {
        match self {
            Role::Scenario => "scenario",
            Role::Identified => "identified",
            Role::Claim2 => "claim2",
            Role::Ablation => "ablation",
        }
    }
}

/// One controller's runs over the replicates.
#[derive(Clone, Debug)]
pub struct Arm {
    /// Run name.
    pub name: String,
    /// Controller kind.
    pub kind: String,
    /// Why it is in the study.
    pub role: Role,
    /// One row per replicate, in replicate order.
    pub rows: Vec<RunRow>,
}

impl Arm {
    /// The metric `name` ([`Metrics::fields`]) of every replicate, NaN where the run did not
    /// complete or the metric is undefined.
    pub fn values(&self, name: &str) -> Vec<f64> {
        self.rows
            .iter()
            .map(|r| match (&r.status, &r.metrics) {
                (RowStatus::Completed, Some(m)) => metric(m, name).unwrap_or(f64::NAN),
                _ => f64::NAN,
            })
            .collect()
    }

    /// Replicates that completed.
    pub fn completed(&self) -> usize {
        self.rows.iter().filter(|r| r.status == RowStatus::Completed).count()
    }
}

/// The value of metric `name` (a [`Metrics::CSV_HEADER`] column).
pub fn metric(m: &Metrics, name: &str) -> Option<f64> {
    m.fields().into_iter().find(|(n, _)| *n == name).and_then(|(_, v)| v)
}

/// Splits the points of a population sweep into one [`Arm`] per selected controller.
pub fn arms(sweep: &Sweep, points: &[PointResult], role_of: &dyn Fn(&str) -> Role) -> Vec<Arm> {
    let base = sweep.base.controllers();
    sweep
        .controllers
        .iter()
        .map(|(i, name)| Arm {
            name: name.clone(),
            kind: base.get(*i).map_or(String::new(), |c| c.kind().to_string()),
            role: role_of(name),
            rows: points.iter().filter_map(|p| p.rows.iter().find(|r| &r.controller == name).cloned()).collect(),
        })
        .collect()
}

/// One point of a gain sweep.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FrontPoint {
    /// The gain factor (1 = the scenario's gains).
    pub gain_scale: f64,
    /// Mean effort ∫‖τ‖²dt over the completed replicates, N²m²s.
    pub effort: f64,
    /// Mean headline error over the completed replicates, m.
    pub error: f64,
    /// Replicates that completed (the means use only these; a point with a diverged
    /// replicate is not on the front).
    pub completed: usize,
    /// Replicates run.
    pub replicates: usize,
}

/// A controller's gain sweep: points in order of gain scale.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Front {
    /// Run name of the controller swept.
    pub controller: String,
    /// Its kind.
    pub kind: String,
    /// The points.
    pub points: Vec<FrontPoint>,
}

impl Front {
    /// The error at effort `budget`, interpolated linearly in log–log between the two points
    /// whose efforts bracket it (only points whose every replicate completed). `None` when the
    /// budget is outside the efforts the sweep reached (no extrapolation).
    pub fn error_at(&self, budget: f64) -> Option<f64> {
        let mut pts: Vec<&FrontPoint> =
            self.points.iter().filter(|p| p.completed == p.replicates && p.effort > 0.0 && p.error > 0.0 && p.effort.is_finite()).collect();
        pts.sort_by(|a, b| a.effort.total_cmp(&b.effort));
        if budget.is_nan() || budget <= 0.0 {
            return None;
        }
        // The best (lowest-error) interpolation among the bracketing segments: the front is the
        // lower envelope when a sweep is not monotone in effort.
        let mut best: Option<f64> = None;
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if a.effort <= budget && budget <= b.effort {
                let e = if budget == a.effort {
                    a.error
                } else if budget == b.effort {
                    b.error
                } else {
                    let u = (budget.ln() - a.effort.ln()) / (b.effort.ln() - a.effort.ln());
                    (a.error.ln() + u * (b.error.ln() - a.error.ln())).exp()
                };
                best = Some(best.map_or(e, |x: f64| x.min(e)));
            }
        }
        best.or_else(|| pts.iter().filter(|p| p.effort == budget).map(|p| p.error).reduce(f64::min))
    }
}

/// The front point of replicates' rows of one controller at one gain scale.
pub fn front_point(gain_scale: f64, rows: &[RunRow], error_metric: &str) -> FrontPoint {
    let done: Vec<&Metrics> = rows.iter().filter(|r| r.status == RowStatus::Completed).filter_map(|r| r.metrics.as_ref()).collect();
    let mean = |f: &dyn Fn(&Metrics) -> f64| done.iter().map(|m| f(m)).sum::<f64>() / done.len().max(1) as f64;
    FrontPoint {
        gain_scale,
        effort: if done.is_empty() { f64::NAN } else { mean(&|m| m.torque_effort_N2m2_s) },
        error: if done.is_empty() { f64::NAN } else { mean(&|m| metric(m, error_metric).unwrap_or(f64::NAN)) },
        completed: done.len(),
        replicates: rows.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(name: &str) -> toml::Table {
        let s = crate::scenario::builtin(name).unwrap().unwrap();
        edit::scenario_table(&s).unwrap()
    }

    #[test]
    fn axes_follow_the_documented_distributions() {
        let t = table("study_disturbed");
        let ax = axes(&t);
        let keys: Vec<&str> = ax.iter().map(|a| a["key"].as_str().unwrap()).collect();
        for k in [
            "initial.pose[0]",
            "initial.pose[2]",
            "disturbance[0].start",
            "disturbance[0].end",
            "disturbance[0].amplitude[1]",
            "disturbance[2].std[0]",
            "disturbance[3].time",
            "disturbance[4].delta[2]",
        ] {
            assert!(keys.contains(&k), "{k} missing from {keys:?}");
        }
        // The pulse train's left amplitude is 0: not drawn (a size, not an offset).
        assert!(!keys.contains(&"disturbance[1].amplitude[1]"), "{keys:?}");
        let get = |k: &str| ax.iter().find(|a| a["key"].as_str() == Some(k)).unwrap();
        let y0 = get("initial.pose[1]");
        assert_eq!((y0["min"].as_float(), y0["max"].as_float()), (Some(-2.3 - START_OFFSET_M), Some(-2.3 + START_OFFSET_M)));
        let a = get("disturbance[0].amplitude[0]");
        assert!((a["min"].as_float().unwrap() + 1.8).abs() < 1e-12 && (a["max"].as_float().unwrap() + 1.2).abs() < 1e-12);
        let t15 = get("disturbance[0].start");
        assert_eq!((t15["min"].as_float(), t15["max"].as_float()), (Some(14.0), Some(16.0)));
    }

    #[test]
    fn replicates_are_paired_across_variants() {
        let s = crate::scenario::builtin("study_line").unwrap().unwrap();
        let a = sweep(&s, 4, 9, Some(&["computed_torque".to_string()])).unwrap();
        let scaled = scaled_gains(&edit::scenario_table(&s).unwrap(), 1, "computed_torque", 2.0).unwrap();
        let b = sweep_of_table(&scaled, &s, 4, 9, Some(&["computed_torque".to_string()])).unwrap();
        for i in 0..4 {
            assert_eq!(a.point(i), b.point(i), "draw {i} differs between variants");
            assert_eq!(a.run_seed(i, 0), b.run_seed(i, 0));
        }
        assert_ne!(a.point(0), a.point(1));
        let c = sweep(&s, 4, 10, None).unwrap();
        assert_ne!(a.point(0), c.point(0), "another master seed draws other replicates");
        // The scaled copy has twice the gain.
        let k4 = edit::get_value(&scaled, &KeyPath::parse("controller[1].gains.k4[0]").unwrap()).unwrap().as_float().unwrap();
        assert_eq!(k4, 20.0);
    }

    #[test]
    fn role_labels_are_the_serialised_names() {
        for r in [Role::Scenario, Role::Identified, Role::Claim2, Role::Ablation] {
            assert_eq!(serde_json::to_value(r).unwrap(), r.label());
        }
    }

    #[test]
    fn front_interpolates_in_log_log_and_never_extrapolates() {
        let p = |s: f64, effort: f64, error: f64| FrontPoint { gain_scale: s, effort, error, completed: 3, replicates: 3 };
        let f = Front { controller: "x".into(), kind: "x".into(), points: vec![p(0.5, 10.0, 0.1), p(1.0, 100.0, 0.01)] };
        // Halfway in log effort is halfway in log error.
        assert!((f.error_at(10f64.powf(1.5)).unwrap() - 10f64.powf(-1.5)).abs() < 1e-12);
        assert_eq!(f.error_at(10.0), Some(0.1));
        assert_eq!(f.error_at(5.0), None);
        assert_eq!(f.error_at(1000.0), None);
        let mut g = f.clone();
        g.points[1].completed = 2;
        assert_eq!(g.error_at(50.0), None, "a point with a failed replicate is not on the front");
    }
}
