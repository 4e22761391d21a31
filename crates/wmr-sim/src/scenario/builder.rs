//! [`ScenarioBuilder`]: a scenario from typed parts, in code, validated as a file is.

use super::{from_scenario, ControllerSpec, CustomSpec, InitialSpec, LoadedScenario, MetricsSpec, ReferenceSpec, Scenario, SimulationSpec};
use crate::error::InputError;
use crate::registry::Registry;
use serde::Serialize;
use std::path::PathBuf;
use wmr_core::actuator::DcMotor;
use wmr_core::params::RobotParams;

/// Builds a scenario from typed parts, in code, without TOML: robot, model, reference,
/// controllers, disturbances and simulation settings; [`build`](Self::build) validates it
/// exactly as a file is validated.
///
/// ```
/// use wmr_sim::scenario::{ReferenceSpec, ScenarioBuilder, SimulationSpec, BuiltinSpec};
/// use wmr_core::control::{computed_torque::CtGains, KinematicLaw};
/// let s = ScenarioBuilder::new("circle_ct")
///     .reference(ReferenceSpec::Circle { centre: [0.0, 0.0], radius: 1.5, speed: 0.4, start_angle: -1.5708, clockwise: false })
///     .controller(BuiltinSpec::ComputedTorque { name: None, kinematic: KinematicLaw::default(), gains: CtGains { k4: [12.0, 12.0] } })
///     .simulation(SimulationSpec { duration: 2.0, ..Default::default() })
///     .build()
///     .unwrap();
/// assert_eq!(s.controllers().len(), 1);
/// // Values are checked as in a file: a negative gain is refused, by key.
/// let bad = ScenarioBuilder::new("bad")
///     .controller(BuiltinSpec::ComputedTorque { name: None, kinematic: KinematicLaw::default(), gains: CtGains { k4: [-1.0, 12.0] } })
///     .build()
///     .unwrap_err();
/// assert!(bad.to_string().contains("key `controller[0].gains.k4[0]` = -1"), "{bad}");
/// ```
#[derive(Clone, Debug)]
pub struct ScenarioBuilder {
    scenario: Scenario,
    registry: Registry,
    base_dir: PathBuf,
}

impl ScenarioBuilder {
    /// A scenario named `name` with every default (a line reference, the study's three
    /// controllers unless some are added, the default robot, 20 s at 1 kHz).
    pub fn new(name: impl Into<String>) -> Self {
        let scenario = Scenario {
            name: name.into(),
            description: String::new(),
            simulation: SimulationSpec::default(),
            robot: RobotParams::default(),
            motors: None,
            model: None,
            initial: InitialSpec::default(),
            reference: ReferenceSpec::default(),
            controllers: Vec::new(),
            disturbances: Vec::new(),
            metrics: MetricsSpec::default(),
        };
        Self { scenario, registry: Registry::builtin(), base_dir: PathBuf::from(".") }
    }

    /// Free text describing the scenario.
    pub fn description(mut self, d: impl Into<String>) -> Self {
        self.scenario.description = d.into();
        self
    }

    /// The true robot.
    pub fn robot(mut self, robot: RobotParams) -> Self {
        self.scenario.robot = robot;
        self
    }

    /// DC motors on the true plant (absent: ideal torque actuators).
    pub fn motors(mut self, motors: DcMotor) -> Self {
        self.scenario.motors = Some(motors);
        self
    }

    /// What the model-based controllers believe the robot is (absent: the true robot).
    pub fn model(mut self, model: RobotParams) -> Self {
        let table = toml::Table::try_from(model).unwrap_or_default();
        let motors = self.scenario.model.as_ref().and_then(|m| m.get("motors").cloned());
        let mut t = table;
        if let Some(m) = motors {
            t.insert("motors".into(), m);
        }
        self.scenario.model = Some(t);
        self
    }

    /// The motors the controllers believe the plant has (absent: the true ones).
    pub fn model_motors(mut self, motors: DcMotor) -> Self {
        let mut t = self.scenario.model.take().unwrap_or_default();
        t.insert("motors".into(), toml::Value::Table(toml::Table::try_from(motors).unwrap_or_default()));
        self.scenario.model = Some(t);
        self
    }

    /// The initial state.
    pub fn initial(mut self, initial: InitialSpec) -> Self {
        self.scenario.initial = initial;
        self
    }

    /// The reference trajectory.
    pub fn reference(mut self, reference: ReferenceSpec) -> Self {
        self.scenario.reference = reference;
        self
    }

    /// Adds a controller (run side by side with the others, in order).
    pub fn controller(mut self, c: impl Into<ControllerSpec>) -> Self {
        self.scenario.controllers.push(c.into());
        self
    }

    /// Adds a controller of a registered kind with typed parameters (serialised into its
    /// `params` table); the kind must be in the builder's [`registry`](Self::registry).
    pub fn custom_controller(mut self, kind: &str, name: Option<&str>, params: &impl Serialize) -> Result<Self, InputError> {
        let params = toml::Table::try_from(params)
            .map_err(|e| InputError::Builtin { file: self.scenario.name.clone(), message: format!("parameters of `{kind}`: {e}") })?;
        self.scenario.controllers.push(ControllerSpec::Custom(CustomSpec { kind: kind.into(), name: name.map(Into::into), params }));
        Ok(self)
    }

    /// Adds a disturbance or model change.
    pub fn disturbance(mut self, d: crate::disturbance_spec::DisturbanceSpec) -> Self {
        self.scenario.disturbances.push(d);
        self
    }

    /// The simulation settings.
    pub fn simulation(mut self, sim: SimulationSpec) -> Self {
        self.scenario.simulation = sim;
        self
    }

    /// How the runs are scored.
    pub fn metrics(mut self, m: MetricsSpec) -> Self {
        self.scenario.metrics = m;
        self
    }

    /// The controller kinds the scenario may name (default the built-in ones).
    pub fn registry(mut self, registry: &Registry) -> Self {
        self.registry = registry.clone();
        self
    }

    /// The folder relative paths (weight files, CSVs) are resolved against (default `.`).
    pub fn base_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.base_dir = dir.into();
        self
    }

    /// Validates the scenario as a file would be ([`from_scenario`]); messages name it
    /// `builder:NAME`.
    pub fn build(self) -> Result<LoadedScenario, InputError> {
        let origin = format!("builder:{}", self.scenario.name);
        from_scenario(self.scenario, &origin, self.base_dir, &self.registry)
    }
}
