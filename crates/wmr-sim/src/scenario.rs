//! Scenario files (TOML): the true robot, what the controllers believe, the reference, the
//! controllers to run side by side, disturbances, and the simulation settings.
//!
//! Every key, its unit and its default is documented in `docs/scenarios.md`. Parsing uses
//! `deny_unknown_fields` everywhere so a typo is an error, not a silently ignored key; defaults
//! are filled in; then [`LoadedScenario::validate`] checks every value and reports all problems at
//! once, each with file, key, value and expectation.

use crate::diag::{self, Document};
use crate::error::{check_finite_all, check_pos, InputError, InputIssue, InputWarning};
pub use crate::reference_spec::ReferenceSpec;
use crate::registry::Registry;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use wmr_core::actuator::DcMotor;
pub use wmr_core::control::computed_torque::CtGains;
use wmr_core::control::nn::NnGains;
use wmr_core::control::pd::PdGains;
use wmr_core::control::KinematicLaw;
use wmr_core::params::{RobotParams, Validate, Violation};

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, used for output file names (sanitised) and report titles.
    pub name: String,
    /// Free text describing the scenario.
    #[serde(default)]
    pub description: String,
    /// Time step, duration and run-wide settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// The true plant.
    #[serde(default)]
    pub robot: RobotParams,
    /// DC motors of the true plant; absent means ideal torque actuators.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motors: Option<DcMotor>,
    /// What model-based controllers believe, as overrides of `[robot]` (and of `[motors]` in a
    /// `[model.motors]` sub-table); absent keys take the robot's values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<toml::Table>,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// The reference trajectory.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Controllers run side by side, one run each; absent means all three of the study.
    #[serde(default, rename = "controller", skip_serializing_if = "Vec::is_empty")]
    pub controllers: Vec<ControllerSpec>,
    /// Disturbances and model changes during the run.
    #[serde(default, rename = "disturbance", skip_serializing_if = "Vec::is_empty")]
    pub disturbances: Vec<crate::disturbance_spec::DisturbanceSpec>,
    /// How the runs are scored (`docs/metrics.md`).
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// `[metrics]`: how runs are scored. Absent keys take the defaults of `docs/metrics.md`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSpec {
    /// Settling band on the position error, m. Default 0.02.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_tolerance: Option<f64>,
    /// Learning transient excluded from `pos_rms_after_transient_m`, s. Default 20 % of the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transient: Option<f64>,
    /// Final window for the steady-state error, s. Default 10 % of the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady_state_window: Option<f64>,
}

impl MetricsSpec {
    /// The metrics settings of a run of this scenario (logged every `log_period` s).
    pub fn settings(&self, log_period: f64, duration: f64, torque_limit: Option<f64>) -> crate::scoring::MetricsSettings {
        let mut m = crate::scoring::MetricsSettings::new(log_period, duration);
        m.settling_tolerance = self.settling_tolerance.unwrap_or(m.settling_tolerance);
        m.transient = self.transient.unwrap_or(m.transient);
        m.steady_state_window = self.steady_state_window.unwrap_or(m.steady_state_window);
        m.torque_limit = torque_limit;
        m
    }
}

/// `[simulation]`: what a run means (§8 of the model page).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// Run length, s. Default 20.
    pub duration: f64,
    /// Plant integration step h (classic RK4), s. Default 0.001.
    pub plant_step: f64,
    /// Control period T_c = n·h, s; must be a whole multiple of `plant_step`. Default 0.001.
    pub control_period: f64,
    /// Write every k-th tick to the log. Default 1.
    pub log_every: u64,
    /// Symmetric limit on commanded wheel torques, N·m (ideal actuators); absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<f64>,
    /// A run whose |v| exceeds this has diverged, m/s. Default 50.
    pub max_speed: f64,
    /// A run whose |ω| exceeds this has diverged, rad/s. Default 500.
    pub max_yaw_rate: f64,
    /// Seed of every random element (noise, random NN weights unless given per controller).
    pub seed: u64,
    /// Plant integrator: `"rk4"` (classic RK4 with step `plant_step`, the default, §8) or
    /// `"dormand_prince"` (adaptive 5(4) with tolerances `rtol`/`atol` over each control
    /// period: the accuracy reference; `plant_step` is then its initial step only).
    pub integrator: IntegratorKind,
    /// Relative tolerance of `dormand_prince`. Default 1e-9.
    pub rtol: f64,
    /// Absolute tolerance of `dormand_prince`. Default 1e-12.
    pub atol: f64,
    /// Wheel-speed PD loops that track the body velocities of a controller commanding them
    /// ([`wmr_core::control::Command::Velocity`]), on the nominal geometry. Default the
    /// `kinematic_pd` defaults, `kp = 3`, `kd = 0.005`.
    pub velocity_loop: PdGains,
}

/// The plant integrator of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum IntegratorKind {
    /// Classic fixed-step RK4.
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4).
    DormandPrince,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            duration: 20.0,
            plant_step: 1e-3,
            control_period: 1e-3,
            log_every: 1,
            torque_limit: None,
            max_speed: 50.0,
            max_yaw_rate: 500.0,
            seed: 1,
            integrator: IntegratorKind::Rk4,
            rtol: 1e-9,
            atol: 1e-12,
            velocity_loop: PdGains::default(),
        }
    }
}

impl SimulationSpec {
    /// Plant steps per control period, if `control_period` is a whole multiple of `plant_step`
    /// (to 1e-9 relative).
    pub fn substeps(&self) -> Option<u64> {
        crate::grid::substeps(self.plant_step, self.control_period)
    }

    /// Whether `duration` is a whole number of control periods ([`crate::grid::whole_ticks`]).
    pub fn whole_ticks(&self) -> Option<u64> {
        crate::grid::whole_ticks(self.duration, self.control_period)
    }

    /// The two durations nearest to `duration` that are whole numbers of control periods
    /// (`floor` and `ceil` of `duration / control_period` periods; the lower one is 0 for a
    /// duration under one period), rounded to 12 significant digits for messages.
    pub fn nearest_whole_durations(&self) -> (f64, f64) {
        let tc = self.control_period;
        let r = |x: f64| format!("{x:.11e}").parse::<f64>().unwrap_or(x);
        let q = self.duration / tc;
        (r(q.floor() * tc), r(q.ceil().max(1.0) * tc))
    }

    /// Number of control ticks in the run: `round(duration / T_c)`.
    pub fn ticks(&self) -> u64 {
        crate::grid::ticks(self.duration, self.control_period)
    }
}

/// Most plant steps per control period (`control_period / plant_step`): a run counts them in a
/// `u32`.
pub const MAX_SUBSTEPS: u32 = u32::MAX;

/// Most control ticks in a run (`duration / control_period`): 2⁵³, beyond which the tick times
/// `t_k = k·T_c` are no longer exact (nor distinct) in f64.
pub const MAX_TICKS: u64 = 1 << 53;

/// Wheel radii outside this range (m) get a unit-slip warning ([`LoadedScenario::lint`]).
pub const WHEEL_RADIUS_RANGE: (f64, f64) = (0.01, 1.0);
/// Half-tracks outside this range (m) get a unit-slip warning.
pub const HALF_TRACK_RANGE: (f64, f64) = (0.02, 2.0);
/// Centre-of-mass (and payload) offsets beyond ± this (m) get a unit-slip warning.
pub const COM_OFFSET_MAX: f64 = 2.0;

/// `[initial]`: initial state of the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Pose of A, `[x m, y m, θ rad]`. Default `[0, 0, 0]`.
    pub pose: [f64; 3],
    /// Body velocities `[v m/s, ω rad/s]`. Default `[0, 0]`.
    pub velocity: [f64; 2],
}

impl Default for InitialSpec {
    fn default() -> Self {
        Self { pose: [0.0; 3], velocity: [0.0; 2] }
    }
}

/// Initial NN weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NnInit {
    /// Hidden-layer width N_h, 1 ..= 64. Default 10.
    pub hidden: usize,
    /// Weight file (JSON, `docs/weights.md`), relative to the scenario file; absent: Ŵ = 0 and
    /// V̂ uniform in ±`init_scale` from `seed`. `wmr compare` fills it with offline-trained weights.
    /// The literal [`NnInit::TRAINED`] (`"trained"`) asks for those offline weights in `wmr run`
    /// and `wmr sweep` too ([`crate::study::resolve_trained`]); a file named `trained` is given
    /// as `./trained`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<PathBuf>,
    /// Half-width of the random V̂ entries. Default 1.
    pub init_scale: f64,
    /// Seed of the random V̂; absent: `simulation.seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

impl Default for NnInit {
    fn default() -> Self {
        Self { hidden: 10, weights: None, init_scale: 1.0, seed: None }
    }
}

impl NnInit {
    /// The value of `weights` that stands for the offline weights `wmr compare` trains for the
    /// scenario's true robot (not a file name: a file named `trained` is written `./trained`).
    pub const TRAINED: &'static str = "trained";

    /// Whether `weights` is the literal [`TRAINED`](Self::TRAINED) (not yet resolved to a file).
    pub fn wants_trained(&self) -> bool {
        self.weights.as_deref().is_some_and(|w| w.as_os_str() == Self::TRAINED)
    }
}

/// What the open-loop controller plays back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum OpenLoopInput {
    /// Wheel torques, N·m.
    Torque,
    /// Motor voltages, V (needs `[motors]`).
    Voltage,
}

crate::diag::tagged_enum! {
/// A `[[controller]]` entry of a built-in kind, selected by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum BuiltinSpec {
    /// (a) Kinematic law + PD wheel loops.
    KinematicPd {
        /// Run name (output file name); default `kinematic_pd`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Kinematic-law gains.
        #[serde(default)]
        kinematic: KinematicLaw,
        /// PD gains.
        #[serde(default)]
        gains: PdGains,
    },
    /// (b) Backstepping computed torque with the nominal `[model]`.
    ComputedTorque {
        /// Run name; default `computed_torque`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Kinematic-law gains.
        #[serde(default)]
        kinematic: KinematicLaw,
        /// Velocity-loop gains.
        #[serde(default)]
        gains: CtGains,
    },
    /// (c) NN inverse-model controller.
    Nn {
        /// Run name; default `nn`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Kinematic-law gains.
        #[serde(default)]
        kinematic: KinematicLaw,
        /// Feedback and tuning-law gains.
        #[serde(default)]
        gains: NnGains,
        /// Network size and initial weights.
        #[serde(default)]
        network: NnInit,
        /// `[controller.tuning]`: the kinematic gains adapt online through an NN direct model
        /// (`wmr_core::control::gain_tuning::NnGainTuned`, wmr's extension; its keys are those
        /// of `nn_gain_tuning`'s `[controller.params.tuning]`, without `k4`, whose last two box
        /// entries are not used). Absent: the seed's NN, fixed gains.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tuning: Option<Box<wmr_core::control::gain_tuning::TuningGains>>,
    },
    /// Playback of logged commands (CSV `t,left,right`, zero-order hold).
    OpenLoop {
        /// Run name; default `open_loop`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// CSV path, relative to the scenario file.
        path: PathBuf,
        /// Torques or voltages. Default torque.
        #[serde(default = "default_open_loop_input")]
        input: OpenLoopInput,
    },
}
}

fn default_open_loop_input() -> OpenLoopInput {
    OpenLoopInput::Torque
}

/// A `[[controller]]` entry of a kind registered by a user's crate
/// ([`crate::registry::Registry::register`]): `kind`, `name` and the kind's own parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomSpec {
    /// The registered kind (`kind = "my_mpc"`).
    #[serde(skip_deserializing)]
    pub kind: String,
    /// Run name (output file name); default the kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `[controller.params]`: the kind's parameters, checked and deserialised by the kind.
    #[serde(default)]
    pub params: toml::Table,
}

/// One `[[controller]]` entry: a built-in kind ([`BuiltinSpec`], parameters as the entry's
/// keys) or a registered one ([`CustomSpec`], parameters under `params`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
#[non_exhaustive]
pub enum ControllerSpec {
    /// A built-in kind.
    Builtin(BuiltinSpec),
    /// A kind from a [`Registry`].
    Custom(CustomSpec),
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match BuiltinSpec::deserialize_or::<D, CustomSpec>(d)? {
            Ok(b) => ControllerSpec::Builtin(b),
            Err((kind, custom)) => ControllerSpec::Custom(CustomSpec { kind, ..custom }),
        })
    }
}

impl From<BuiltinSpec> for ControllerSpec {
    fn from(b: BuiltinSpec) -> Self {
        ControllerSpec::Builtin(b)
    }
}

impl ControllerSpec {
    /// The three controllers of the study with default gains.
    pub fn study_set() -> Vec<ControllerSpec> {
        vec![
            BuiltinSpec::KinematicPd { name: None, kinematic: KinematicLaw::default(), gains: PdGains::default() }.into(),
            BuiltinSpec::ComputedTorque { name: None, kinematic: KinematicLaw::default(), gains: CtGains::default() }.into(),
            BuiltinSpec::Nn {
                name: None,
                kinematic: KinematicLaw::default(),
                gains: NnGains::default(),
                network: NnInit::default(),
                tuning: None,
            }
            .into(),
        ]
    }

    /// Every closed-loop kind of `registry` with its default parameters: the seed's three
    /// ([`study_set`](Self::study_set)), the library's trackers in the order of
    /// [`crate::kinds::LIBRARY_KINDS`], then any other registered kind by name (what
    /// `wmr bench` times when a scenario lists no controllers).
    pub fn every_kind(registry: &Registry) -> Vec<ControllerSpec> {
        let custom = registry.kinds().into_iter().filter_map(|(kind, _)| {
            let params = registry.default_params(kind)?;
            Some(ControllerSpec::Custom(CustomSpec { kind: kind.to_string(), name: None, params }))
        });
        Self::study_set().into_iter().chain(custom).collect()
    }

    /// The `kind` as written in files.
    pub fn kind(&self) -> &str {
        match self {
            ControllerSpec::Builtin(b) => b.kind(),
            ControllerSpec::Custom(c) => &c.kind,
        }
    }

    /// The run name: `name` if given, else the kind.
    pub fn name(&self) -> &str {
        let n = match self {
            ControllerSpec::Builtin(
                BuiltinSpec::KinematicPd { name, .. }
                | BuiltinSpec::ComputedTorque { name, .. }
                | BuiltinSpec::Nn { name, .. }
                | BuiltinSpec::OpenLoop { name, .. },
            )
            | ControllerSpec::Custom(CustomSpec { name, .. }) => name.as_deref(),
        };
        n.unwrap_or(self.kind())
    }

    /// The kinematic law, for the built-in closed-loop controllers.
    pub fn kinematic(&self) -> Option<&KinematicLaw> {
        match self {
            ControllerSpec::Builtin(
                BuiltinSpec::KinematicPd { kinematic, .. }
                | BuiltinSpec::ComputedTorque { kinematic, .. }
                | BuiltinSpec::Nn { kinematic, .. },
            ) => Some(kinematic),
            _ => None,
        }
    }

    /// `K_y` of the controller's kinematic law, 1/m² (built-in kinds: `kinematic.ky`; a
    /// registered kind: what its [`crate::registry::ControllerKind::lyapunov_ky`] says), for
    /// the logged V₁; `None`: V₁ and V₂ are NaN.
    pub fn lyapunov_ky(&self, registry: &Registry) -> Option<f64> {
        match self {
            ControllerSpec::Custom(c) => registry.lyapunov_ky(&c.kind, &c.params),
            _ => self.kinematic().map(|k| k.ky),
        }
    }

    /// The NN entry's network settings, if this is an NN entry.
    pub fn network(&self) -> Option<&NnInit> {
        match self {
            ControllerSpec::Builtin(BuiltinSpec::Nn { network, .. }) => Some(network),
            _ => None,
        }
    }
}

impl BuiltinSpec {
    /// The `kind` as written in files.
    pub fn kind(&self) -> &'static str {
        match self {
            BuiltinSpec::KinematicPd { .. } => "kinematic_pd",
            BuiltinSpec::ComputedTorque { .. } => "computed_torque",
            BuiltinSpec::Nn { .. } => "nn",
            BuiltinSpec::OpenLoop { .. } => "open_loop",
        }
    }
}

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

    /// Values that are valid but probably a unit slip (`docs/scenarios.md`, "Warnings"): an
    /// angle beyond ±2π rad (degrees meant?), a wheel radius, half-track or centre-of-mass
    /// offset outside the range of wheeled robots (millimetres or centimetres meant?). Only keys
    /// written in the file are checked (`[model]` keys only where `[model]` sets them); without
    /// lines ([`parse`] adds them).
    pub fn lint(&self) -> Vec<InputWarning> {
        let s = &self.scenario;
        let mut out = Vec::new();
        let mut angle = |key: String, x: f64| {
            if x.is_finite() && x.abs() > core::f64::consts::TAU * (1.0 + 1e-12) {
                out.push((
                    key,
                    format!("{} rad", diag::num(x)),
                    format!("more than 2π in magnitude; degrees? write {:.4}", x.to_radians()),
                ));
            }
        };
        angle("initial.pose[2]".into(), s.initial.pose[2]);
        match &s.reference {
            ReferenceSpec::Line { heading, .. } => angle("reference.heading".into(), *heading),
            ReferenceSpec::Circle { start_angle, .. } => angle("reference.start_angle".into(), *start_angle),
            _ => {}
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            match d {
                crate::disturbance_spec::DisturbanceSpec::TorqueSine { phase, .. } => angle(format!("disturbance[{i}].phase"), *phase),
                crate::disturbance_spec::DisturbanceSpec::PoseJump { delta, .. } => angle(format!("disturbance[{i}].delta[2]"), delta[2]),
                crate::disturbance_spec::DisturbanceSpec::SensorNoise { pose_std, .. } => {
                    angle(format!("disturbance[{i}].pose_std[2]"), pose_std[2])
                }
                _ => {}
            }
        }
        let mut length = |key: String, x: f64, (lo, hi): (f64, f64)| {
            let a = x.abs();
            if !x.is_finite() || a == 0.0 || (lo..=hi).contains(&a) {
                return;
            }
            let range = if lo > 0.0 { format!("{lo}–{hi} m") } else { format!("at most {hi} m") };
            // The likelier unit: the one whose value in metres lies nearest the middle of the
            // range (on a log scale, so 95 → 0.095 m for a wheel radius, 24 → 0.24 m for a
            // half-track).
            let mid = if lo > 0.0 { (lo * hi).sqrt() } else { hi / 10.0 };
            let hint = [("millimetres", 1000.0), ("centimetres", 100.0)]
                .into_iter()
                .filter(|(_, per_metre)| a > hi && (lo..=hi).contains(&(a / per_metre)))
                .min_by(|p, q| (a / p.1 / mid).ln().abs().total_cmp(&(a / q.1 / mid).ln().abs()))
                .map_or(String::new(), |(unit, per_metre)| format!("; {unit}? write {}", diag::num(x / per_metre)));
            out.push((key, format!("{} m", diag::num(x)), format!("outside {range}, the range of wheeled robots{hint}")));
        };
        let model_keys: Vec<&str> = s.model.as_ref().map(|m| m.keys().map(String::as_str).collect()).unwrap_or_default();
        for (section, p, only) in [("robot", &s.robot, None), ("model", &self.model, Some(&model_keys))] {
            if section == "model" && s.model.is_none() {
                continue;
            }
            for (key, x, range) in [
                ("wheel_radius", p.wheel_radius, WHEEL_RADIUS_RANGE),
                ("half_track", p.half_track, HALF_TRACK_RANGE),
                ("com_offset", p.com_offset, (0.0, COM_OFFSET_MAX)),
            ] {
                if only.is_none_or(|k| k.contains(&key)) {
                    length(format!("{section}.{key}"), x, range);
                }
            }
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            if let crate::disturbance_spec::DisturbanceSpec::Payload { offset, .. } = d {
                length(format!("disturbance[{i}].offset"), *offset, (0.0, COM_OFFSET_MAX));
            }
        }
        out.into_iter().map(|(key, value, message)| InputWarning { file: self.origin.clone(), key, value, message, line: None }).collect()
    }
}

/// Built-in scenarios, embedded in the binary: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("line", include_str!("../scenarios/line.toml")),
    ("circle", include_str!("../scenarios/circle.toml")),
    ("figure_eight", include_str!("../scenarios/figure_eight.toml")),
    ("motors", include_str!("../scenarios/motors.toml")),
    ("waypoints", include_str!("../scenarios/waypoints.toml")),
    ("study_line", include_str!("../scenarios/study_line.toml")),
    ("study_eight", include_str!("../scenarios/study_eight.toml")),
    ("study_disturbed", include_str!("../scenarios/study_disturbed.toml")),
    ("study_trajectories", include_str!("../scenarios/study_trajectories.toml")),
];

/// The built-in scenarios of the seed study (`wmr compare` with no arguments).
pub const STUDY: [&str; 3] = ["study_line", "study_eight", "study_disturbed"];

/// Loads a built-in scenario by name.
pub fn builtin(name: &str) -> Option<Result<LoadedScenario, InputError>> {
    builtin_with(name, &Registry::builtin())
}

/// Loads a built-in scenario by name, its controllers built with `registry`'s kinds.
pub fn builtin_with(name: &str, registry: &Registry) -> Option<Result<LoadedScenario, InputError>> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(n, text)| parse_with(text, &format!("builtin:{n}"), PathBuf::from("."), registry))
}

/// Loads a scenario given on the command line: an existing file path, or a built-in name.
pub fn load_any(arg: &str) -> Result<LoadedScenario, InputError> {
    load_any_with(arg, &Registry::builtin())
}

/// [`load_any`] with the registry's controller kinds.
pub fn load_any_with(arg: &str, registry: &Registry) -> Result<LoadedScenario, InputError> {
    crate::error::file_or_builtin(
        arg,
        BUILTIN,
        "scenario",
        |p| load_with(p, registry),
        |text, origin| parse_with(text, origin, PathBuf::from("."), registry),
    )
}

// ---------------------------------------------------------------------------------------------
// Words for every key
// ---------------------------------------------------------------------------------------------

/// Words for the value expected at a scenario key (see [`Words`](crate::diag::Words); `model.*`
/// keys take those of `robot.*`, `model.motors.*` those of `motors.*`). Units as in
/// `docs/scenarios.md`.
pub fn scenario_words(key: &str) -> Option<&'static str> {
    let mapped;
    let key = if key == "model" || key == "model.motors" {
        key
    } else if let Some(rest) = key.strip_prefix("model.motors.") {
        mapped = format!("motors.{rest}");
        &mapped
    } else if let Some(rest) = key.strip_prefix("model.") {
        mapped = format!("robot.{rest}");
        &mapped
    } else {
        key
    };
    SCENARIO_WORDS.iter().find(|(k, _)| *k == key).map(|(_, w)| *w)
}

/// Whether `key` (as in an issue: `controller[1].gains.k4[0]`) is a key of the scenario
/// schema, whatever the entries' kinds, or an element of a list-valued key; any key under a
/// controller's `params` counts (the registered kind checks them).
pub fn is_scenario_key(key: &str) -> bool {
    let mut k = crate::diag::star(key);
    // A registered controller kind's parameters are its own schema (checked by the kind).
    if k.starts_with("controller[*].params.") || k.starts_with("controller[*].params[") {
        return true;
    }
    loop {
        if k.is_empty() {
            return false;
        }
        let known = |k: &str| {
            scenario_words(k).is_some()
                || SCENARIO_WORDS.iter().any(|(p, _)| {
                    let p = crate::diag::star(p);
                    p == k || (p.starts_with(k) && p[k.len()..].starts_with(['.', '[']))
                })
        };
        if known(&k) {
            return true;
        }
        match k.strip_suffix("[*]") {
            Some(rest) => k = rest.to_string(),
            None => return false,
        }
    }
}

/// Words for every scenario key (patterns: `[kind]` names the entry's kind, `[*]` any).
pub const SCENARIO_WORDS: &[(&str, &str)] = &[
    ("name", "a string (the scenario's name)"),
    ("description", "a string"),
    ("simulation", "a table ([simulation])"),
    ("simulation.duration", "a number of seconds [s]"),
    ("simulation.plant_step", "a number of seconds [s]"),
    ("simulation.control_period", "a number of seconds [s]"),
    ("simulation.log_every", "a whole number of control ticks >= 1"),
    ("simulation.torque_limit", "a number [N·m]"),
    ("simulation.max_speed", "a number [m/s]"),
    ("simulation.max_yaw_rate", "a number [rad/s]"),
    ("simulation.seed", "a whole number >= 0"),
    ("simulation.integrator", "\"rk4\" or \"dormand_prince\""),
    ("simulation.rtol", "a number (relative tolerance)"),
    ("simulation.atol", "a number (absolute tolerance)"),
    ("simulation.velocity_loop", "a table of wheel-speed PD gains (kp, kd)"),
    ("simulation.velocity_loop.kp", "a number [N·m·s/rad]"),
    ("simulation.velocity_loop.kd", "a number [N·m·s²/rad]"),
    ("robot", "a table of robot parameters ([robot])"),
    ("robot.platform_mass", "a number [kg]"),
    ("robot.wheel_mass", "a number [kg]"),
    ("robot.platform_inertia", "a number [kg·m²]"),
    ("robot.wheel_spin_inertia", "a number [kg·m²]"),
    ("robot.wheel_yaw_inertia", "a number [kg·m²]"),
    ("robot.com_offset", "a number [m]"),
    ("robot.half_track", "a number [m]"),
    ("robot.wheel_radius", "a number [m]"),
    ("robot.friction", "a table of friction coefficients"),
    ("robot.friction.viscous", "a number [N·m·s/rad]"),
    ("robot.friction.coulomb", "a number [N·m]"),
    ("robot.friction.smoothing", "a number [rad/s]"),
    ("motors", "a table of DC-motor parameters ([motors])"),
    ("motors.resistance", "a number [Ω]"),
    ("motors.inductance", "a number [H]"),
    ("motors.torque_constant", "a number [N·m/A]"),
    ("motors.back_emf_constant", "a number [V·s/rad]"),
    ("motors.gear_ratio", "a number (dimensionless)"),
    ("motors.efficiency", "a number in (0, 1]"),
    ("motors.voltage_limit", "a number [V]"),
    ("model", "a table of [robot] keys the controllers believe otherwise"),
    ("model.motors", "a table of [motors] keys the controllers believe otherwise"),
    ("initial", "a table ([initial])"),
    ("initial.pose", "a list of three numbers [m, m, rad]"),
    ("initial.velocity", "a list of two numbers [m/s, rad/s]"),
    ("reference", "a table ([reference]) with a `kind`"),
    ("reference.kind", "one of \"line\", \"circle\", \"figure_eight\", \"waypoints\", \"csv\""),
    ("reference.start", "a list of two numbers [m, m]"),
    ("reference.heading", "a number [rad]"),
    ("reference.speed", "a number [m/s]"),
    ("reference.centre", "a list of two numbers [m, m]"),
    ("reference.radius", "a number [m]"),
    ("reference.start_angle", "a number [rad]"),
    ("reference.clockwise", "true or false"),
    ("reference.amplitude", "a number [m]"),
    ("reference.frequency", "a number [rad/s]"),
    ("reference.points", "a list of waypoints [[t, x, y], …] in [s, m, m]"),
    ("reference.points[*]", "a list of three numbers [s, m, m]"),
    ("reference.path", "a CSV file path (a string)"),
    ("controller", "an array of [[controller]] tables"),
    ("controller[*]", "a [[controller]] table with a `kind`"),
    ("controller[*].kind", "one of \"kinematic_pd\", \"computed_torque\", \"nn\", \"open_loop\""),
    ("controller[*].name", "a string (the run's name)"),
    ("controller[*].params", "a table of the registered controller kind's parameters"),
    ("controller[*].kinematic", "a table of kinematic-law gains"),
    ("controller[*].kinematic.kx", "a number [1/s]"),
    ("controller[*].kinematic.ky", "a number [1/m²]"),
    ("controller[*].kinematic.ktheta", "a number [1/m]"),
    ("controller[*].gains", "a table of the controller's gains"),
    ("controller[kinematic_pd].gains.kp", "a number [N·m·s/rad]"),
    ("controller[kinematic_pd].gains.kd", "a number [N·m·s²/rad]"),
    ("controller[computed_torque].gains.k4", "a list of two numbers [1/s, 1/s]"),
    ("controller[nn].gains.kv", "a list of two numbers [N·s/m, N·m·s/rad]"),
    ("controller[nn].gains.f", "a number (learning rate of Ŵ)"),
    ("controller[nn].gains.g", "a number (learning rate of V̂)"),
    ("controller[nn].gains.kappa", "a number (e-modification rate)"),
    ("controller[nn].gains.kz", "a number [N·s/m]"),
    ("controller[nn].gains.zb", "a number (bound on the ideal weights' norm)"),
    ("controller[nn].network", "a table of network settings"),
    ("controller[nn].network.hidden", "a whole number in 1..=64"),
    ("controller[nn].network.weights", "a weight-file path (a string)"),
    ("controller[nn].network.init_scale", "a number"),
    ("controller[nn].network.seed", "a whole number >= 0"),
    ("controller[nn].tuning", "a table of gain-tuning settings (docs/scenarios.md)"),
    ("controller[nn].tuning.k4", "a list of two numbers [1/s] (not used by the NN)"),
    ("controller[nn].tuning.k_min", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.k_max", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.rate", "a number [1/s]"),
    ("controller[nn].tuning.leak", "a number [1/s]"),
    ("controller[nn].tuning.horizon", "a number [s]"),
    ("controller[nn].tuning.tolerance", "a number [m]"),
    ("controller[open_loop].path", "a CSV file path (a string)"),
    ("controller[open_loop].input", "\"torque\" or \"voltage\""),
    ("disturbance", "an array of [[disturbance]] tables"),
    ("disturbance[*]", "a [[disturbance]] table with a `kind`"),
    (
        "disturbance[*].kind",
        "one of \"torque_step\", \"torque_pulse\", \"torque_sine\", \"torque_noise\", \"friction\", \"velocity_jump\", \
         \"pose_jump\", \"payload\", \"sensor_noise\", \"delay\"",
    ),
    ("disturbance[*].start", "a number of seconds [s]"),
    ("disturbance[*].end", "a number of seconds [s]"),
    ("disturbance[*].time", "a number of seconds [s]"),
    ("disturbance[*].amplitude", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].period", "a number of seconds [s]"),
    ("disturbance[*].width", "a number of seconds [s]"),
    ("disturbance[*].frequency", "a number [Hz]"),
    ("disturbance[*].phase", "a number [rad]"),
    ("disturbance[*].std", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].bandwidth", "a number [Hz]"),
    ("disturbance[*].seed", "a whole number >= 0"),
    ("disturbance[*].viscous", "a number [N·m·s/rad]"),
    ("disturbance[*].coulomb", "a number [N·m]"),
    ("disturbance[*].smoothing", "a number [rad/s]"),
    ("disturbance[velocity_jump].delta", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[pose_jump].delta", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].mass", "a number [kg]"),
    ("disturbance[*].offset", "a number [m]"),
    ("disturbance[*].inertia", "a number [kg·m²]"),
    ("disturbance[*].pose_std", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].velocity_std", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[*].ticks", "a whole number of control ticks in 1..=10000"),
    ("metrics", "a table ([metrics])"),
    ("metrics.settling_tolerance", "a number [m]"),
    ("metrics.transient", "a number of seconds [s]"),
    ("metrics.steady_state_window", "a number of seconds [s]"),
];
