//! Validation of a loaded scenario's values ([`LoadedScenario::validate`]): every problem at
//! once, each by key, and the limits it enforces on the time grid ([`MAX_SUBSTEPS`],
//! [`MAX_TICKS`]).

use super::{BuiltinSpec, ControllerSpec, IntegratorKind, LoadedScenario, OpenLoopInput};
use crate::error::{check_finite_all, check_pos, InputIssue};
use wmr_core::params::{Validate, Violation};

/// Most plant steps per control period (`control_period / plant_step`): a run counts them in a
/// `u32`.
pub const MAX_SUBSTEPS: u32 = u32::MAX;

/// Most control ticks in a run (`duration / control_period`): 2⁵³, beyond which the tick times
/// `t_k = k·T_c` are no longer exact (nor distinct) in f64.
pub const MAX_TICKS: u64 = 1 << 53;

/// Pushes core [`Violation`]s as issues under a key prefix.
fn collect<'a>(prefix: &str, issues: &'a mut Vec<InputIssue>) -> impl FnMut(Violation) + 'a {
    let prefix = prefix.to_string();
    move |v: Violation| issues.push(InputIssue::new(format!("{prefix}{}", v.key), v.value, v.expected))
}

impl LoadedScenario {
    /// Every problem with the scenario's values (empty when it is valid). Paths to other files
    /// are checked for existence here; their contents are checked when they are read.
    pub fn validate(&self) -> Vec<InputIssue> {
        let s = &self.scenario;
        let mut issues = Vec::new();
        if s.name.trim().is_empty() {
            issues.push(InputIssue::new("name", "\"\"", "a non-empty name"));
        }
        let sim = &s.simulation;
        check_pos("simulation.duration".into(), sim.duration, &mut issues);
        check_pos("simulation.plant_step".into(), sim.plant_step, &mut issues);
        check_pos("simulation.control_period".into(), sim.control_period, &mut issues);
        if sim.plant_step > 0.0 && sim.control_period > 0.0 && sim.substeps().is_none() {
            issues.push(InputIssue::new(
                "simulation.control_period",
                sim.control_period,
                format!("a whole multiple of simulation.plant_step = {}", sim.plant_step),
            ));
        }
        if sim.duration.is_finite() && sim.control_period > 0.0 && sim.duration < sim.control_period {
            issues.push(InputIssue::new(
                "simulation.duration",
                sim.duration,
                format!("at least one control period ({} s)", sim.control_period),
            ));
        }
        if sim.duration.is_finite()
            && sim.control_period.is_finite()
            && sim.control_period > 0.0
            && sim.duration >= sim.control_period
            && sim.duration / sim.control_period <= MAX_TICKS as f64 // beyond: only the MAX_TICKS issue
            && sim.whole_ticks().is_none()
        {
            let (lo, hi) = sim.nearest_whole_durations();
            issues.push(InputIssue::new(
                "simulation.duration",
                sim.duration,
                format!(
                    "a whole number of control periods (simulation.control_period = {} s; duration / control_period = {}): \
                     the nearest valid durations are {lo} s and {hi} s",
                    sim.control_period,
                    sim.duration / sim.control_period
                ),
            ));
        }
        if sim.substeps().is_some_and(|n| n > u64::from(MAX_SUBSTEPS)) {
            issues.push(InputIssue::new(
                "simulation.plant_step",
                sim.plant_step,
                format!(
                    "at most {MAX_SUBSTEPS} plant steps per control period (control_period / plant_step = {:e})",
                    sim.control_period / sim.plant_step
                ),
            ));
        }
        if sim.duration.is_finite() && sim.ticks() > MAX_TICKS {
            issues.push(InputIssue::new(
                "simulation.duration",
                sim.duration,
                format!("at most {MAX_TICKS} control periods (duration / control_period = {:e})", sim.duration / sim.control_period),
            ));
        }
        if sim.log_every == 0 {
            issues.push(InputIssue::new("simulation.log_every", 0, "an integer >= 1"));
        }
        if let Some(l) = sim.torque_limit {
            check_pos("simulation.torque_limit".into(), l, &mut issues);
        }
        check_pos("simulation.max_speed".into(), sim.max_speed, &mut issues);
        check_pos("simulation.max_yaw_rate".into(), sim.max_yaw_rate, &mut issues);
        check_pos("simulation.rtol".into(), sim.rtol, &mut issues);
        check_pos("simulation.atol".into(), sim.atol, &mut issues);
        sim.velocity_loop.validate(&mut collect("simulation.velocity_loop.", &mut issues));
        s.robot.validate(&mut collect("robot.", &mut issues));
        if let Some(m) = &s.motors {
            m.validate(&mut collect("motors.", &mut issues));
        }
        if s.model.is_some() {
            self.model.validate(&mut collect("model.", &mut issues));
            if let Some(m) = &self.model_motors {
                m.validate(&mut collect("model.motors.", &mut issues));
            }
        }
        check_finite_all("initial.pose", &s.initial.pose, &mut issues);
        check_finite_all("initial.velocity", &s.initial.velocity, &mut issues);
        self.scenario.reference.validate(&self.base_dir, &mut issues);
        let controllers = self.controllers();
        let mut names = std::collections::HashSet::new();
        for (i, c) in controllers.iter().enumerate() {
            let p = format!("controller[{i}].");
            if !names.insert(c.name().to_string()) {
                issues.push(InputIssue::new(
                    format!("{p}name"),
                    format!("\"{}\"", c.name()),
                    "a name not used by another controller of this scenario",
                ));
            }
            let b = match c {
                ControllerSpec::Builtin(b) => b,
                ControllerSpec::Custom(c) => {
                    issues.extend(self.registry.check(&c.kind, &c.params, &format!("controller[{i}]"), true));
                    continue;
                }
            };
            if let Some(k) = c.kinematic() {
                k.validate(&mut collect(&format!("{p}kinematic."), &mut issues));
            }
            match b {
                BuiltinSpec::KinematicPd { gains, .. } => gains.validate(&mut collect(&format!("{p}gains."), &mut issues)),
                BuiltinSpec::ComputedTorque { gains, .. } => gains.validate(&mut collect(&format!("{p}gains."), &mut issues)),
                BuiltinSpec::Nn { gains, network, tuning, kinematic, .. } => {
                    gains.validate(&mut collect(&format!("{p}gains."), &mut issues));
                    if let Some(t) = tuning {
                        let mut v = Vec::new();
                        t.validate(&mut |x| v.push(x));
                        for x in v.into_iter().filter(|x| !x.key.starts_with("k4")) {
                            issues.push(InputIssue::new(format!("{p}tuning.{}", x.key), x.value, x.expected));
                        }
                        let k = [kinematic.kx, kinematic.ky, kinematic.ktheta];
                        for (j, key) in ["kx", "ky", "ktheta"].iter().enumerate() {
                            if !(k[j] >= t.k_min[j] && k[j] <= t.k_max[j]) {
                                issues.push(InputIssue::new(
                                    format!("{p}kinematic.{key}"),
                                    k[j],
                                    format!(
                                        "a gain in the tuning box [{}, {}] (tuning.k_min[{j}], tuning.k_max[{j}])",
                                        t.k_min[j], t.k_max[j]
                                    ),
                                ));
                            }
                        }
                    }
                    if !(1..=wmr_core::control::nn::MAX_HIDDEN).contains(&network.hidden) {
                        issues.push(InputIssue::new(
                            format!("{p}network.hidden"),
                            network.hidden,
                            format!("an integer in 1..={}", wmr_core::control::nn::MAX_HIDDEN),
                        ));
                    }
                    check_pos(format!("{p}network.init_scale"), network.init_scale, &mut issues);
                    if let Some(w) = network.weights.as_ref().filter(|_| !network.wants_trained()) {
                        let path = self.resolve(w);
                        if !path.is_file() {
                            issues.push(InputIssue::new(
                                format!("{p}network.weights"),
                                format!("\"{}\"", w.display()),
                                format!(
                                    "an existing weight file (looked for {}), or \"trained\" for the offline weights `wmr compare` trains",
                                    path.display()
                                ),
                            ));
                        }
                    }
                }
                BuiltinSpec::OpenLoop { path, input, .. } => {
                    let full = self.resolve(path);
                    if !full.is_file() {
                        issues.push(InputIssue::new(
                            format!("{p}path"),
                            format!("\"{}\"", path.display()),
                            format!("an existing CSV file (looked for {})", full.display()),
                        ));
                    }
                    if *input == OpenLoopInput::Voltage && s.motors.is_none() {
                        issues.push(InputIssue::new(
                            format!("{p}input"),
                            "\"voltage\"",
                            "\"torque\", or a [motors] section (voltages need DC motors)",
                        ));
                    }
                }
            }
        }
        // The instants the run samples disturbances at, when the time steps are valid.
        let grid = match (sim.substeps(), sim.whole_ticks()) {
            (Some(n), Some(ticks)) if n <= u64::from(MAX_SUBSTEPS) && ticks <= MAX_TICKS => Some(crate::grid::SampleGrid {
                control_period: sim.plant_step * n as f64,
                plant_step: sim.plant_step,
                substeps: n,
                ticks: sim.ticks(),
                rk4: sim.integrator == IntegratorKind::Rk4,
            }),
            _ => None,
        };
        for (i, d) in s.disturbances.iter().enumerate() {
            d.validate(&format!("disturbance[{i}]."), sim.duration, grid.as_ref(), &mut issues);
        }
        if sim.duration.is_finite() && sim.duration > 0.0 && sim.control_period > 0.0 {
            let m = s.metrics.settings(sim.control_period * sim.log_every.max(1) as f64, sim.duration, sim.torque_limit);
            // Its `control_period`, `duration` and `torque_limit` are [simulation]'s, checked above
            // (an infinite `control_period` reached here as `metrics.control_period`).
            let mut sink = collect("metrics.", &mut issues);
            m.validate(&mut |v: Violation| {
                if ["settling_tolerance", "transient", "steady_state_window"].contains(&v.key) {
                    sink(v)
                }
            });
        }
        issues
    }
}
