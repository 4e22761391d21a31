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
//! | the true robot's `platform_mass`, `com_offset`, `platform_inertia`, `friction.viscous`, `friction.coulomb`, each that differs from `[model]` | its unmodelled part scaled by U[1 − [`MISMATCH_SPREAD`], 1 + [`MISMATCH_SPREAD`]]: `model + (robot − model) · U[0.5, 1.5]` |
//! | the same five, for a scenario without `[model]` (the model is the true robot) | nominal × U[1 − [`ROBOT_SPREAD`], 1 + [`ROBOT_SPREAD`]] (the model follows: still exact) |
//! | the reference's size and speed: `line` `speed`; `circle` `radius`, `speed`; `figure_eight` `amplitude`, `frequency` | nominal × U[1 − [`REFERENCE_SPREAD`], 1 + [`REFERENCE_SPREAD`]] |
//! | `simulation.seed` (sensor and torque noise, the NN's random initial V̂) | a new seed per replicate ([`crate::sweep::Sweep::run_seed`]) |
//!
//! The controllers' nominal model (`[model]`, when the scenario has one), their gains, and the
//! NN's offline weights (trained on the scenario's own true robot) stay fixed: the population is
//! one of robots that differ from what the controllers were given, as a payload or the floor
//! does. A parameter the model already knows (robot = model) is not drawn. A mass or inertia
//! draw is kept above half the smaller of its true and model values, a friction draw above 0.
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

/// Relative half-width of the draw of each unmodelled part of the true robot (robot − model).
pub const MISMATCH_SPREAD: f64 = 0.5;
/// Relative half-width of the draw of the true robot's parameters when the model is exact.
pub const ROBOT_SPREAD: f64 = 0.1;
/// Relative half-width of the draw of the reference's size and speed.
pub const REFERENCE_SPREAD: f64 = 0.1;

/// The true robot's parameters a population draws (the robot table's key paths), and whether
/// each must stay positive (a mass or inertia) rather than non-negative (a friction).
const ROBOT_KEYS: [(&str, bool); 5] =
    [("platform_mass", true), ("com_offset", false), ("platform_inertia", true), ("friction.viscous", false), ("friction.coulomb", false)];

/// The reference keys a population draws, by reference kind.
const REFERENCE_KEYS: [(&str, &[&str]); 3] =
    [("line", &["speed"]), ("circle", &["radius", "speed"]), ("figure_eight", &["amplitude", "frequency"])];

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
    let at = |t: &toml::Table, path: &str| KeyPath::parse(path).ok().and_then(|p| edit::get_value(t, &p)).and_then(number);
    if let Some(Value::Table(robot)) = table.get("robot") {
        let model = table.get("model").and_then(Value::as_table);
        for (key, positive) in ROBOT_KEYS {
            let Some(truth) = at(robot, key) else { continue };
            let (lo, hi, floor) = match model.map(|m| at(m, key)) {
                // The model names the parameter: draw its unmodelled part.
                Some(Some(nominal)) if nominal != truth => {
                    let d = truth - nominal;
                    let floor = if positive { 0.5 * truth.min(nominal) } else { 0.0 };
                    (nominal + d * (1.0 - MISMATCH_SPREAD), nominal + d * (1.0 + MISMATCH_SPREAD), floor)
                }
                // No model: the model is the robot, and follows the draw.
                None if truth != 0.0 => (truth * (1.0 - ROBOT_SPREAD), truth * (1.0 + ROBOT_SPREAD), f64::NEG_INFINITY),
                _ => continue,
            };
            let (lo, hi) = (lo.min(hi).max(floor), hi.max(lo).max(floor));
            if lo < hi {
                out.push(uniform_axis(format!("robot.{key}"), lo, hi));
            }
        }
    }
    if let Some(Value::Table(reference)) = table.get("reference") {
        let kind = reference.get("kind").and_then(Value::as_str).unwrap_or("");
        for (_, keys) in REFERENCE_KEYS.iter().filter(|(k, _)| *k == kind) {
            for key in *keys {
                if let Some(x) = reference.get(*key).and_then(number).filter(|x| *x != 0.0) {
                    out.push(uniform_axis(format!("reference.{key}"), x * (1.0 - REFERENCE_SPREAD), x * (1.0 + REFERENCE_SPREAD)));
                }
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
    sweep_drawing(table, table, like, replicates, seed, controllers)
}

/// [`sweep_of_table`] with the draws of another table's population: replicate `i` runs `table`
/// on the robot, reference, start and disturbances that replicate `i` of `draws_of`'s population
/// draws (a variant with another `[model]`, such as an identified one, paired with the study's).
pub fn sweep_drawing(
    table: &toml::Table,
    draws_of: &toml::Table,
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
    f.insert("axis".into(), Value::Array(axes(draws_of)));
    let text = toml::to_string(&f).map_err(|e| not_toml(&origin, e))?;
    Sweep::parse_with(&text, &origin, &like.base_dir, &like.registry)
}

/// What a population draws, in words, from its axes: `"robot.platform_mass in [21, 29]; …"`.
pub fn describe_draws(sweep: &Sweep) -> String {
    // Four decimals, trailing zeros trimmed: 21, 0.0644, 0.5591.
    let g = |x: f64| {
        let t = format!("{x:.4}");
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let mut robot = Vec::new();
    let mut reference = Vec::new();
    let (mut start, mut disturbance) = (0, 0);
    for a in &sweep.axes {
        let key = a.column.as_str();
        let range = match a.draw {
            crate::sweep::Draw::Uniform { min, max } => format!("[{}, {}]", g(min), g(max)),
            _ => String::new(),
        };
        if let Some(k) = key.strip_prefix("robot.") {
            robot.push(format!("{k} {range}"));
        } else if let Some(k) = key.strip_prefix("reference.") {
            reference.push(format!("{k} {range}"));
        } else if key.starts_with("initial.") {
            start += 1;
        } else if key.starts_with("disturbance[") {
            disturbance += 1;
        }
    }
    let mut parts = Vec::new();
    if !robot.is_empty() {
        parts.push(format!("the true robot's {}", robot.join(", ")));
    }
    if !reference.is_empty() {
        parts.push(format!("the reference's {}", reference.join(", ")));
    }
    if start > 0 {
        parts.push(format!("the start pose (±{START_OFFSET_M} m, ±{START_HEADING_RAD} rad)"));
    }
    if disturbance > 0 {
        parts.push(format!("{disturbance} disturbance times and sizes (±{TIME_JITTER_S} s, ±{} %)", SIZE_SPREAD * 100.0));
    }
    parts.push("the noise seed".into());
    parts.join("; ")
}

/// The keys, relative to a `[[controller]]` entry, that a gain sweep of a kind scales together:
/// the feedback gain that sets the controller's stiffness (and so its effort). `None` for kinds
/// without a documented knob (user kinds, and `nn_gain_tuning`, which adapts its gains itself:
/// scaling where it starts says little, and 8× K₄ would leave its box): they get no front.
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
    /// The NN with its kinematic gains tuned online (claim 3's question for the NN).
    Tuned,
}

impl Role {
    /// `scenario`, `identified`, `claim2`, `ablation` or `tuned` (as in `replicates.csv` and the
    /// JSON files).
    pub fn label(self) -> &'static str {
        match self {
            Role::Scenario => "scenario",
            Role::Identified => "identified",
            Role::Claim2 => "claim2",
            Role::Ablation => "ablation",
            Role::Tuned => "tuned",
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

    /// How each replicate's run ended, in replicate order: a diverged run is a failure of the
    /// controller; an invalid scenario (the same for every controller) is no run.
    pub fn ends(&self) -> Vec<crate::stats::RunEnd> {
        use crate::stats::RunEnd;
        self.rows
            .iter()
            .map(|r| match r.status {
                RowStatus::Completed => RunEnd::Completed,
                RowStatus::Diverged => RunEnd::Failed,
                RowStatus::Invalid => RunEnd::NotRun,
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

    /// The true robot's unmodelled parts are drawn around the study's mismatch (payload 4–12 kg
    /// instead of 8, friction 50–150 %), the reference's size and speed ±10 %; parameters the
    /// model knows are not drawn; without `[model]` the robot is drawn ±10 % and the model follows.
    #[test]
    fn populations_draw_robots_and_references() {
        let range = |ax: &[Value], k: &str| {
            let a = ax.iter().find(|a| a["key"].as_str() == Some(k)).unwrap_or_else(|| panic!("{k} not drawn"));
            (a["min"].as_float().unwrap(), a["max"].as_float().unwrap())
        };
        let close = |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() < 1e-12 && (b - d).abs() < 1e-12;
        let t = table("study_line");
        let ax = axes(&t);
        assert!(close(range(&ax, "robot.platform_mass"), (21.0, 29.0)), "{:?}", range(&ax, "robot.platform_mass"));
        assert!(close(range(&ax, "robot.com_offset"), (0.0644, 0.0932)));
        assert!(close(range(&ax, "robot.friction.viscous"), (0.02, 0.06)));
        assert!(close(range(&ax, "robot.friction.coulomb"), (0.075, 0.225)));
        assert!(close(range(&ax, "reference.speed"), (0.45, 0.55)));
        let keys: Vec<&str> = ax.iter().filter_map(|a| a["key"].as_str()).collect();
        for k in ["robot.wheel_radius", "robot.half_track", "robot.friction.smoothing", "model.platform_mass"] {
            assert!(!keys.contains(&k), "{k} must stay fixed: {keys:?}");
        }
        assert!(close(range(&axes(&table("study_eight")), "reference.amplitude"), (1.8, 2.2)));
        assert!(close(range(&axes(&table("study_disturbed")), "reference.radius"), (1.8, 2.2)));
        // The model known exactly for the mass: not drawn.
        let mut known = t.clone();
        known["model"].as_table_mut().unwrap().insert("platform_mass".into(), Value::Float(25.0));
        assert!(!axes(&known).iter().any(|a| a["key"].as_str() == Some("robot.platform_mass")));
        let mut exact = t.clone();
        exact.remove("model");
        assert!(close(range(&axes(&exact), "robot.platform_mass"), (22.5, 27.5)));
        // The identified-model variant runs on the main population's robots.
        let s = crate::scenario::builtin("study_line").unwrap().unwrap();
        let mut other = t.clone();
        other["model"].as_table_mut().unwrap().insert("platform_mass".into(), Value::Float(24.9));
        let a = sweep(&s, 3, 5, None).unwrap();
        let b = sweep_drawing(&other, &t, &s, 3, 5, None).unwrap();
        for i in 0..3 {
            assert_eq!(a.point(i), b.point(i));
        }
        assert!(describe_draws(&a).contains("platform_mass [21, 29]"), "{}", describe_draws(&a));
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
