//! The typed form of a scenario file: the serde structs and enums every section deserialises to
//! ([`Scenario`], [`SimulationSpec`], [`MetricsSpec`], [`InitialSpec`], [`NnInit`],
//! [`BuiltinSpec`], [`CustomSpec`], [`ControllerSpec`], …) and the small methods that read them.

#[cfg(doc)] // for the doc links
use super::LoadedScenario;
use super::ReferenceSpec;
use crate::registry::Registry;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use wmr_core::actuator::DcMotor;
use wmr_core::control::computed_torque::CtGains;
use wmr_core::control::nn::NnGains;
use wmr_core::control::pd::PdGains;
use wmr_core::control::KinematicLaw;
use wmr_core::params::RobotParams;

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
